/*
 * A small FMI 3.0 Co-Simulation master in plain C (no Python in the process), for the platform tests
 * (tests/test_fmi3_platforms.py):
 *
 *     c_master3 <unzipped_fmu_dir> <modelIdentifier> <instantiationToken> <N> <H> <INPUTS> <OUTPUTS>
 *
 * INPUTS is "vr=value,vr=value,..." (values via strtod, set in initialization mode and before every step),
 * OUTPUTS is "vr:count,vr:count,..." (count = the variable's element count: 1 for a scalar, 4N for an array).
 *
 * It loads <dir>/binaries/x86_64-linux/<id>.so (dlopen, RTLD_NOW | RTLD_LOCAL) or, built for Windows,
 * <dir>\binaries\x86_64-windows\<id>.dll (LoadLibraryEx; give it the Windows form of the folder under wine:
 * Z:\...), instantiates with resourcePath "<dir>/resources/" (FMI 3.0: a native path ending in the separator),
 * enters and exits initialization mode at t = 0, does N steps of H from 0 (t_k = k*H), reads the outputs once
 * after initialization and after every step, terminates and frees the instance.
 * H = @FILE: the steps are FILE's numbers instead (one per line, N of them at most, N = 0: all), and the
 * master adds up its time (t += h), as OMSimulator does: ragged grids and tiny steps (tests/test_grid.py).
 *
 * stdout: one line per communication point, "<time> <value> <value> ..." (%.17g, the outputs in OUTPUTS'
 * order, arrays element by element), N + 1 lines. stderr: the FMU's messages ("LOG <status> <category>
 * <message>"), a failing call ("FAIL <call> status <s> at step <k>") and "STATS steps=N us_per_step=X".
 * Exit 0: every call answered fmi3OK or fmi3Warning; 3: an FMI call failed; 2: bad arguments; 1: the library
 * or a symbol cannot be loaded, or out of memory.
 * Loading the binary, its symbols, the clock and the communication points: fmu_master.h (beside this file).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"
#include "fmu_master.h"

#ifdef _WIN32
#define SEP "\\"
#else
#define SEP "/"
#endif

#define MAX_VARS 64

static const char *STATUS[] = {"OK", "Warning", "Discard", "Error", "Fatal"};

static const char *status_name(fmi3Status s) { return (s >= 0 && s <= 4) ? STATUS[s] : "?"; }

static void log_message(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "LOG %s %s %s\n", status_name(status), category ? category : "-", message ? message : "");
}

/* "a<sep>b<sep>..." of unsigned value references and the number after each one's ``mark`` (= or :). */
static int parse_pairs(const char *text, char mark, int as_count, fmi3ValueReference *vr, double *value,
                       size_t *count, size_t *n) {
    const char *p = text;
    char *end;
    *n = 0;
    if (strcmp(text, "-") == 0) return 1;
    while (*p) {
        if (*n >= MAX_VARS) return 0;
        vr[*n] = (fmi3ValueReference)strtoul(p, &end, 10);
        if (end == p || *end != mark) return 0;
        p = end + 1;
        if (as_count) {
            count[*n] = (size_t)strtoul(p, &end, 10);
            if (end == p || count[*n] == 0) return 0;
        } else {
            value[*n] = strtod(p, &end);
            if (end == p) return 0;
        }
        (*n)++;
        p = end;
        if (*p == ',') p++;
        else if (*p) return 0;
    }
    return 1;
}

/* The command line, parsed. */
typedef struct {
    const char *dir, *model_identifier, *token;
    long n_steps;
    double h;
    double *steps; /* H = @FILE: the steps (malloc'd, n_steps of them), else NULL */
    fmi3ValueReference in_vr[MAX_VARS], out_vr[MAX_VARS];
    double in_val[MAX_VARS];
    size_t out_count[MAX_VARS], n_in, n_out, n_values; /* n_values: the outputs' elements, all together */
} Args;

/* The fmi3* functions the master calls. */
typedef struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter_init;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3SetFloat64TYPE *set_f64;
    fmi3GetFloat64TYPE *get_f64;
    fmi3DoStepTYPE *do_step;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *free_instance;
} Api;

/* H = @FILE: FILE's numbers, at most *n_steps of them (0: all), into *steps; *n_steps = how many.
 * 0, or the exit code: 2 when FILE cannot be read, 1 out of memory. */
static int read_steps(const char *file, long *n_steps, double **steps) {
    FILE *f = fopen(file, "r");
    long cap = 1024, m = 0;
    double x;
    *steps = (double *)malloc((size_t)cap * sizeof(double));
    if (f == NULL || *steps == NULL) {
        fprintf(stderr, "cannot read %s\n", file);
        return 2;
    }
    while ((*n_steps == 0 || m < *n_steps) && fscanf(f, "%lf", &x) == 1) {
        if (m == cap) {
            double *more = (double *)realloc(*steps, (size_t)(cap *= 2) * sizeof(double));
            if (more == NULL) return 1;
            *steps = more;
        }
        (*steps)[m++] = x;
    }
    fclose(f);
    *n_steps = m;
    return 0;
}

/* 0, or the exit code (2: bad arguments, 1: out of memory), the message printed. */
static int parse_args(int argc, char **argv, Args *a) {
    size_t i;
    int code;
    if (argc != 8) {
        fprintf(stderr, "usage: %s DIR MODEL_IDENTIFIER TOKEN N H VR=VALUE,... VR:COUNT,...\n", argv[0]);
        return 2;
    }
    a->dir = argv[1];
    a->model_identifier = argv[2];
    a->token = argv[3];
    a->steps = NULL;
    a->n_steps = strtol(argv[4], NULL, 10);
    if (argv[5][0] == '@') { /* the steps from a file: the master's time is their running sum */
        if ((code = read_steps(argv[5] + 1, &a->n_steps, &a->steps)) != 0) return code;
        a->h = 1.0;
    } else {
        a->h = strtod(argv[5], NULL);
    }
    if (a->n_steps < 0 || !(a->h > 0.0) || !parse_pairs(argv[6], '=', 0, a->in_vr, a->in_val, NULL, &a->n_in) ||
        !parse_pairs(argv[7], ':', 1, a->out_vr, NULL, a->out_count, &a->n_out)) {
        fprintf(stderr, "bad N, H, INPUTS or OUTPUTS\n");
        return 2;
    }
    a->n_values = 0;
    for (i = 0; i < a->n_out; i++) a->n_values += a->out_count[i];
    return 0;
}

/* The library of <dir>/binaries/<platform>/, or NULL (the message printed). */
static FmLibrary open_library(const Args *a) {
    char *path = fm_library_path(a->dir, FM_FMI3_PLATFORM, a->model_identifier);
    FmLibrary lib;
    if (path == NULL) return NULL;
    lib = fm_open(path);
    if (lib == NULL) fprintf(stderr, "cannot load %s\n", path);
    free(path);
    return lib;
}

#define LOAD(field, type, name)                                                \
    api->field = (type *)fm_symbol(lib, name);                                 \
    if (api->field == NULL) {                                                  \
        fprintf(stderr, "symbol %s not found\n", name);                        \
        return 1;                                                              \
    }

/* 0, or 1 with the first missing symbol printed. */
static int load_api(FmLibrary lib, Api *api) {
    LOAD(instantiate, fmi3InstantiateCoSimulationTYPE, "fmi3InstantiateCoSimulation")
    LOAD(enter_init, fmi3EnterInitializationModeTYPE, "fmi3EnterInitializationMode")
    LOAD(exit_init, fmi3ExitInitializationModeTYPE, "fmi3ExitInitializationMode")
    LOAD(set_f64, fmi3SetFloat64TYPE, "fmi3SetFloat64")
    LOAD(get_f64, fmi3GetFloat64TYPE, "fmi3GetFloat64")
    LOAD(do_step, fmi3DoStepTYPE, "fmi3DoStep")
    LOAD(terminate, fmi3TerminateTYPE, "fmi3Terminate")
    LOAD(free_instance, fmi3FreeInstanceTYPE, "fmi3FreeInstance")
    return 0;
}

/* A failing call (worse than fmi3Warning): its FAIL line, and the function returns 3. */
#define CHECK(call, what, k)                                                                    \
    do {                                                                                        \
        fmi3Status s_ = (call);                                                                 \
        if (s_ > fmi3Warning) {                                                                 \
            fprintf(stderr, "FAIL %s status %s at step %ld\n", what, status_name(s_), (long)(k)); \
            return 3;                                                                           \
        }                                                                                       \
    } while (0)

/* Initialization mode at t = 0 with the inputs set. 0, or 3 (FAIL printed). */
static int initialize(const Api *api, const Args *a, fmi3Instance instance) {
    CHECK(api->enter_init(instance, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode", -1);
    if (a->n_in) CHECK(api->set_f64(instance, a->in_vr, a->n_in, a->in_val, a->n_in), "fmi3SetFloat64", -1);
    CHECK(api->exit_init(instance), "fmi3ExitInitializationMode", -1);
    return 0;
}

/* Step k (from k*H, or from *t_now with steps from a file) with the inputs set; *t_now = its end.
 * 0, or 3 (FAIL printed) when a call fails or the FMU ends the step early. */
static int step(const Api *api, const Args *a, fmi3Instance instance, long k, double *t_now) {
    fmi3Boolean event = fmi3False, stop = fmi3False, early = fmi3False;
    fmi3Float64 last = 0.0;
    if (a->n_in) CHECK(api->set_f64(instance, a->in_vr, a->n_in, a->in_val, a->n_in), "fmi3SetFloat64", k);
    double tk = a->steps ? *t_now : fm_point(0.0, k, a->h), hk = a->steps ? a->steps[k] : a->h;
    CHECK(api->do_step(instance, tk, hk, fmi3True, &event, &stop, &early, &last), "fmi3DoStep", k);
    *t_now = tk + hk;
    if (stop || early) {
        fprintf(stderr, "FAIL fmi3DoStep ended early (terminate %d, early %d) at step %ld\n", (int)stop, (int)early,
                k);
        return 3;
    }
    return 0;
}

/* Initialize, then the outputs after it and after each of the N steps (one stdout line each), the STATS line
 * and fmi3Terminate. 0, or 3 at the first failing call. */
static int simulate(const Api *api, const Args *a, fmi3Instance instance, double *values) {
    double t0, t1, t_now = 0.0;
    long k = -1;
    size_t i;
    int code;
    if ((code = initialize(api, a, instance)) != 0) return code;
    t0 = fm_now_s();
    for (k = -1; k < a->n_steps; k++) {
        if (k >= 0 && (code = step(api, a, instance, k, &t_now)) != 0) return code;
        if (a->n_out) CHECK(api->get_f64(instance, a->out_vr, a->n_out, values, a->n_values), "fmi3GetFloat64", k);
        printf("%.17g", k < 0 ? 0.0 : a->steps ? t_now : fm_point(0.0, k + 1, a->h));
        for (i = 0; i < a->n_values; i++) printf(" %.17g", values[i]);
        printf("\n");
    }
    t1 = fm_now_s();
    fprintf(stderr, "STATS steps=%ld us_per_step=%.3f\n", a->n_steps,
            a->n_steps ? 1e6 * (t1 - t0) / a->n_steps : 0.0);
    CHECK(api->terminate(instance), "fmi3Terminate", k);
    return 0;
}

int main(int argc, char **argv) {
    static Args a;
    char resources[4096];
    double *values;
    fmi3Instance instance;
    FmLibrary lib;
    Api api;
    int code;

    if ((code = parse_args(argc, argv, &a)) != 0) return code;
    snprintf(resources, sizeof resources, "%s" SEP "resources" SEP, a.dir);
    if ((lib = open_library(&a)) == NULL) return 1;
    if (load_api(lib, &api) != 0) {
        fm_close(lib);
        return 1;
    }
    values = (double *)malloc((a.n_values ? a.n_values : 1) * sizeof(double));
    if (values == NULL) {
        fm_close(lib);
        return 1;
    }
    instance = api.instantiate("b2b", a.token, resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL,
                               log_message, NULL);
    if (instance == NULL) {
        fprintf(stderr, "FAIL fmi3InstantiateCoSimulation returned NULL\n");
        code = 3;
    } else {
        code = simulate(&api, &a, instance, values);
        api.free_instance(instance);
    }
    free(values);
    free(a.steps);
    fflush(stdout);
    fm_close(lib);
    return code;
}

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

#define LOAD(var, type, name)                                                  \
    type *var = (type *)fm_symbol(lib, name);                                  \
    if (var == NULL) {                                                         \
        fprintf(stderr, "symbol %s not found\n", name);                        \
        fm_close(lib);                                                         \
        return 1;                                                              \
    }

#define CHECK(call, what, k)                                                                    \
    do {                                                                                        \
        fmi3Status s_ = (call);                                                                 \
        if (s_ > fmi3Warning) {                                                                 \
            fprintf(stderr, "FAIL %s status %s at step %ld\n", what, status_name(s_), (long)(k)); \
            code = 3;                                                                           \
            goto done;                                                                          \
        }                                                                                       \
    } while (0)

int main(int argc, char **argv) {
    fmi3ValueReference in_vr[MAX_VARS], out_vr[MAX_VARS];
    double in_val[MAX_VARS];
    size_t out_count[MAX_VARS], n_in = 0, n_out = 0, n_values = 0, i;
    char *path, resources[4096];
    double h, *values = NULL, t0, t1, t_now = 0.0, *steps = NULL;
    long n_steps, k = -1;
    fmi3Instance instance = NULL;
    FmLibrary lib;
    int code = 0;

    if (argc != 8) {
        fprintf(stderr, "usage: %s DIR MODEL_IDENTIFIER TOKEN N H VR=VALUE,... VR:COUNT,...\n", argv[0]);
        return 2;
    }
    n_steps = strtol(argv[4], NULL, 10);
    if (argv[5][0] == '@') { /* the steps from a file: the master's time is their running sum */
        FILE *f = fopen(argv[5] + 1, "r");
        long cap = 1024, m = 0;
        double x;
        steps = (double *)malloc((size_t)cap * sizeof(double));
        if (f == NULL || steps == NULL) {
            fprintf(stderr, "cannot read %s\n", argv[5] + 1);
            return 2;
        }
        while ((n_steps == 0 || m < n_steps) && fscanf(f, "%lf", &x) == 1) {
            if (m == cap) {
                double *more = (double *)realloc(steps, (size_t)(cap *= 2) * sizeof(double));
                if (more == NULL) return 1;
                steps = more;
            }
            steps[m++] = x;
        }
        fclose(f);
        n_steps = m;
        h = 1.0;
    } else {
        h = strtod(argv[5], NULL);
    }
    if (n_steps < 0 || !(h > 0.0) || !parse_pairs(argv[6], '=', 0, in_vr, in_val, NULL, &n_in) ||
        !parse_pairs(argv[7], ':', 1, out_vr, NULL, out_count, &n_out)) {
        fprintf(stderr, "bad N, H, INPUTS or OUTPUTS\n");
        return 2;
    }
    for (i = 0; i < n_out; i++) n_values += out_count[i];
    path = fm_library_path(argv[1], FM_FMI3_PLATFORM, argv[2]);
    snprintf(resources, sizeof resources, "%s" SEP "resources" SEP, argv[1]);
    if (path == NULL) return 1;
    lib = fm_open(path);
    if (lib == NULL) {
        fprintf(stderr, "cannot load %s\n", path);
        free(path);
        return 1;
    }
    free(path);
    {
        LOAD(instantiate, fmi3InstantiateCoSimulationTYPE, "fmi3InstantiateCoSimulation")
        LOAD(enter_init, fmi3EnterInitializationModeTYPE, "fmi3EnterInitializationMode")
        LOAD(exit_init, fmi3ExitInitializationModeTYPE, "fmi3ExitInitializationMode")
        LOAD(set_f64, fmi3SetFloat64TYPE, "fmi3SetFloat64")
        LOAD(get_f64, fmi3GetFloat64TYPE, "fmi3GetFloat64")
        LOAD(do_step, fmi3DoStepTYPE, "fmi3DoStep")
        LOAD(terminate, fmi3TerminateTYPE, "fmi3Terminate")
        LOAD(free_instance, fmi3FreeInstanceTYPE, "fmi3FreeInstance")

        values = (double *)malloc((n_values ? n_values : 1) * sizeof(double));
        if (values == NULL) {
            fm_close(lib);
            return 1;
        }
        instance = instantiate("b2b", argv[3], resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0, NULL,
                               log_message, NULL);
        if (instance == NULL) {
            fprintf(stderr, "FAIL fmi3InstantiateCoSimulation returned NULL\n");
            code = 3;
            goto done;
        }
        CHECK(enter_init(instance, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode", k);
        if (n_in) CHECK(set_f64(instance, in_vr, n_in, in_val, n_in), "fmi3SetFloat64", k);
        CHECK(exit_init(instance), "fmi3ExitInitializationMode", k);
        t0 = fm_now_s();
        for (k = -1; k < n_steps; k++) {
            if (k >= 0) {
                fmi3Boolean event = fmi3False, stop = fmi3False, early = fmi3False;
                fmi3Float64 last = 0.0;
                if (n_in) CHECK(set_f64(instance, in_vr, n_in, in_val, n_in), "fmi3SetFloat64", k);
                double tk = steps ? t_now : fm_point(0.0, k, h), hk = steps ? steps[k] : h;
                CHECK(do_step(instance, tk, hk, fmi3True, &event, &stop, &early, &last), "fmi3DoStep", k);
                t_now = tk + hk;
                if (stop || early) {
                    fprintf(stderr, "FAIL fmi3DoStep ended early (terminate %d, early %d) at step %ld\n", (int)stop,
                            (int)early, k);
                    code = 3;
                    goto done;
                }
            }
            if (n_out) CHECK(get_f64(instance, out_vr, n_out, values, n_values), "fmi3GetFloat64", k);
            printf("%.17g", k < 0 ? 0.0 : steps ? t_now : fm_point(0.0, k + 1, h));
            for (i = 0; i < n_values; i++) printf(" %.17g", values[i]);
            printf("\n");
        }
        t1 = fm_now_s();
        fprintf(stderr, "STATS steps=%ld us_per_step=%.3f\n", n_steps, n_steps ? 1e6 * (t1 - t0) / n_steps : 0.0);
        CHECK(terminate(instance), "fmi3Terminate", k);
    done:
        if (instance != NULL) free_instance(instance);
    }
    free(values);
    free(steps);
    fflush(stdout);
    fm_close(lib);
    return code;
}

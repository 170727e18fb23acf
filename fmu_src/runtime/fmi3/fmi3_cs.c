/*
 * The generic FMI 3.0 Co-Simulation layer of the C run time: every fmi3* function of the standard, on the
 * same model hooks as the FMI 2.0 layer (fmu_src/runtime/fmi2/fmu_model.h), so the model's glue
 * (b2b_fmu.c) and the model are shared between the two versions.
 *
 * What differs from fmi2_cs.c:
 *   - variables: an FMI 3.0 variable is a scalar or an array of the glue's consecutive value references.
 *     The table resources/fmi3_variables.txt (written by build_fmu.py) gives, one variable a line,
 *     "<fmi3 valueReference> <first glue valueReference> <element count> <causality> <name>"; fmi3Get/
 *     SetFloat64 map their value references through it (nValues must be the sum of the element counts);
 *   - no memory callbacks (calloc/free); the logger takes the message itself (no format); the glue's
 *     messages name the FMI 2.0 calls, the logger renames them (fmi2SetReal -> fmi3SetFloat64, ...);
 *   - fmi3EnterInitializationMode takes the start time (fmi2SetupExperiment's checks);
 *   - intermediate update: with an intermediateUpdate callback, fmi3DoStep cuts the communication step
 *     into the internal steps itself (n = ceil(h / internal_step - 1e-9) equal steps, the inputs ramped
 *     linearly from their values at the step's start as the model does inside one call) and calls the
 *     callback after each, with intermediateVariableGetAllowed (fmi3GetFloat64 gives the outputs and the
 *     ramped inputs there); no early return (canReturnEarly false), no intermediate setting. A step that
 *     fails part way leaves the FMU at the communication point (the state is restored), as one call does;
 *   - the FMU state also holds the inputs at the FMU's time (the ramp's start; version 1 below).
 *   - no event mode, clocks, Model Exchange or Scheduled Execution: those calls answer fmi3Error.
 *
 * The phases, the latched error state (every call but fmi3Reset, fmi3FreeInstance, fmi3SetFMUState and
 * fmi3FreeFMUState answers fmi3Error after an error, "<call> refused: ..."), the communication-time checks
 * and the state's validation are those of fmi2_cs.c; statuses map one to one (fmi2OK..fmi2Fatal ->
 * fmi3OK..fmi3Fatal).
 *
 * Serialized FMU state (native byte order, 8-byte aligned fields; version 1):
 *   0  magic "B2BFMU3S" (8 bytes)
 *   8  uint32 version (1), uint32 G = bytes of the instantiation token
 *   16 uint64 total size (bytes, the checksum included)
 *   24 the token (G bytes, no NUL), zero-padded to 8
 *   .. int32 phase, int32 error flag, int32 last fmi3DoStep status, uint32 L = bytes of the error message
 *   .. float64 start time, float64 FMU time
 *   .. the error message (L bytes), zero-padded to 8
 *   .. uint64 P = inputs kept, then P float64 (the ramp's start values)
 *   .. uint64 K = bytes of the model's part, then the model's part, zero-padded to 8
 *   end-8 uint64 FNV-1a (64-bit) of every byte before it
 *
 * No global is ever written: instances are independent.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_model.h"

#define FMU_STATE_MAGIC "B2BFMU3S"
#define FMU_STATE_VERSION 1u
#define FMU_STATE_TAG 0x42324246534d5533ull
#define MAX_MESSAGE 2048
#define MAX_ERROR 1024
#define MAX_NAME 128
#define VARIABLE_TABLE "fmi3_variables.txt"
#define INTERNAL_STEP_NAME "internal_step"
#define MAX_INTERNAL_STEPS 10000000.0 /* the glue refuses more (B2B_MAX_INTERNAL_STEPS) */

#define IN_INSTANTIATED (1u << FMU_INSTANTIATED)
#define IN_INITIALIZATION (1u << FMU_INITIALIZATION)
#define IN_STEPPING (1u << FMU_STEPPING)
#define IN_TERMINATED (1u << FMU_TERMINATED)
#define IN_ANY (IN_INSTANTIATED | IN_INITIALIZATION | IN_STEPPING | IN_TERMINATED)
#define GETTERS IN_ANY
#define SETTERS (IN_INSTANTIATED | IN_INITIALIZATION | IN_STEPPING)

static const char *const CATEGORIES[] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                         "logStatusFatal", "logAll"};
#define N_CATEGORIES 5
#define CATEGORY_ALL 4

enum { CAUSALITY_INPUT, CAUSALITY_PARAMETER, CAUSALITY_OUTPUT, CAUSALITY_INDEPENDENT, CAUSALITY_OTHER };

typedef struct {
    uint32_t vr, first, count;
    int causality;
    char name[MAX_NAME];
} Var;

struct FmuContext {
    char *name;
    char *token;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    fmi3IntermediateUpdateCallback intermediate;
    int logging_on;
    unsigned categories;
    FmuPhase phase;
    int in_update; /* inside an intermediateUpdate callback */
    int error;
    char error_msg[MAX_ERROR];
    double start_time;
    double time;
    double update_time; /* the intermediate update's time (in_update) */
    int has_independent; /* the table has the independent variable (time, answered here) */
    fmi3Status last_step_status;
    void *model;
    Var *vars;
    size_t n_vars;
    uint32_t *by_vr; /* fmi3 vr -> index in vars + 1 (0: none) */
    uint32_t max_vr;
    size_t n_elements; /* every element of every variable */
    fmi2ValueReference *scratch_vr; /* (n_elements) */
    uint32_t internal_step_vr; /* glue vr, or UINT32_MAX */
    size_t n_inputs;            /* input elements (ramped) */
    fmi2ValueReference *input_vr; /* (n_inputs) glue vrs */
    double *prev_in;            /* (n_inputs) the inputs at the FMU's time */
    double *cur_in, *ramp_in;   /* (n_inputs) scratch */
    unsigned char *snapshot;    /* (fmu_model_state_size) the model before an intermediate-update step */
};

typedef struct {
    uint64_t tag;
    uint64_t size;
    unsigned char data[];
} FmuState;

/* ------------------------------------------------------------------------------------------- */
/* Memory, strings.                                                                             */

void *fmu_alloc(FmuContext *c, size_t bytes) {
    (void)c;
    return calloc(1, bytes ? bytes : 1);
}

void fmu_free(FmuContext *c, void *p) {
    (void)c;
    free(p);
}

static char *dup_n(const char *s, size_t n) {
    char *out = calloc(1, n + 1);
    if (out != NULL) memcpy(out, s, n);
    return out;
}

/* ------------------------------------------------------------------------------------------- */
/* Logging and the error state.                                                                 */

static const char *category_of(int status) {
    switch (status) {
    case fmi3Warning: return CATEGORIES[0];
    case fmi3Discard: return CATEGORIES[1];
    case fmi3Error: return CATEGORIES[2];
    case fmi3Fatal: return CATEGORIES[3];
    default: return CATEGORIES[CATEGORY_ALL];
    }
}

/* The glue names the FMI 2.0 calls; the FMI 3.0 names (the longest match first, then fmi2 -> fmi3). */
static const char *const RENAMES[][2] = {
    {"fmi2ExitInitializationMode", "fmi3ExitInitializationMode"},
    {"fmi2EnterInitializationMode", "fmi3EnterInitializationMode"},
    {"fmi2SetupExperiment", "fmi3EnterInitializationMode"},
    {"fmi2Instantiate", "fmi3InstantiateCoSimulation"},
    {"fmi2SetFMUstate", "fmi3SetFMUState"},
    {"fmi2GetFMUstate", "fmi3GetFMUState"},
    {"fmi2SetReal", "fmi3SetFloat64"},
    {"fmi2GetReal", "fmi3GetFloat64"},
};

static void rename_calls(const char *in, char *out, size_t size) {
    size_t o = 0, k;
    while (*in && o + 1 < size) {
        int done = 0;
        if (in[0] == 'f' && strncmp(in, "fmi2", 4) == 0) {
            for (k = 0; k < sizeof RENAMES / sizeof RENAMES[0]; k++) {
                size_t n = strlen(RENAMES[k][0]);
                if (strncmp(in, RENAMES[k][0], n) == 0) {
                    size_t m = strlen(RENAMES[k][1]);
                    if (o + m >= size) m = size - o - 1;
                    memcpy(out + o, RENAMES[k][1], m);
                    o += m;
                    in += n;
                    done = 1;
                    break;
                }
            }
            if (!done && o + 4 < size) {
                memcpy(out + o, "fmi3", 4);
                o += 4;
                in += 4;
                done = 1;
            }
        }
        if (!done) out[o++] = *in++;
    }
    out[o] = '\0';
}

static void log_raw(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, int status, const char *msg) {
    if (logger != NULL) logger(env, (fmi3Status)status, category_of(status), msg);
}

static int quiet(const FmuContext *c, int status) {
    if (status != fmi3OK) return 0;
    if (!c->logging_on) return 1;
    return c->categories != 0 && !(c->categories & (1u << CATEGORY_ALL));
}

static void vlog(FmuContext *c, int status, const char *fmt, va_list ap) {
    char msg[MAX_MESSAGE], renamed[MAX_MESSAGE];
    if (quiet(c, status)) return;
    vsnprintf(msg, sizeof msg, fmt, ap);
    rename_calls(msg, renamed, sizeof renamed);
    log_raw(c->logger, c->env, status, renamed);
}

void fmu_log(FmuContext *c, fmi2Status status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, (int)status, fmt, ap);
    va_end(ap);
}

static void log3(FmuContext *c, fmi3Status status, const char *fmt, ...)
#if defined(__GNUC__) || defined(__clang__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void log3(FmuContext *c, fmi3Status status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, (int)status, fmt, ap);
    va_end(ap);
}

fmi2Status fmu_fail(FmuContext *c, const char *fmt, ...) {
    char msg[MAX_MESSAGE], renamed[MAX_MESSAGE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    rename_calls(msg, renamed, sizeof renamed);
    log_raw(c->logger, c->env, fmi3Error, renamed);
    if (!c->error) {
        c->error = 1;
        snprintf(c->error_msg, sizeof c->error_msg, "%s", renamed);
    }
    return fmi2Error;
}

int fmu_in_error(const FmuContext *c) { return c->error; }
FmuPhase fmu_phase(const FmuContext *c) { return c->phase; }
double fmu_start_time(const FmuContext *c) { return c->start_time; }

static fmi3Status settle(FmuContext *c, fmi2Status s) { return c->error ? fmi3Error : (fmi3Status)s; }

static const char *phase_name(FmuPhase p) {
    switch (p) {
    case FMU_INSTANTIATED: return "Instantiated";
    case FMU_INITIALIZATION: return "Initialization Mode";
    case FMU_STEPPING: return "Step Mode";
    default: return "Terminated";
    }
}

/* May ``fn`` run now? Logs why not (Error, not latched). */
static int allowed(FmuContext *c, const char *fn, unsigned phases) {
    if (c == NULL) return 0;
    if (c->error) {
        log3(c, fmi3Error, "%s refused: the instance is in the error state; call fmi3Reset", fn);
        return 0;
    }
    if (c->in_update) {
        log3(c, fmi3Error, "%s is not allowed in Intermediate Update Mode (only fmi3GetFloat64 is)", fn);
        return 0;
    }
    if (!(phases & (1u << c->phase))) {
        log3(c, fmi3Error, "%s must not be called in %s", fn, phase_name(c->phase));
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------------------------------------- */
/* The variable table.                                                                          */

static const Var *var_of(const FmuContext *c, fmi3ValueReference vr) {
    if (vr > c->max_vr || c->by_vr[vr] == 0) return NULL;
    return &c->vars[c->by_vr[vr] - 1];
}

static void free_tables(FmuContext *c) {
    free(c->vars);
    free(c->by_vr);
    free(c->scratch_vr);
    free(c->input_vr);
    free(c->prev_in);
    free(c->cur_in);
    free(c->ramp_in);
    free(c->snapshot);
}

/* Read ``dir``/fmi3_variables.txt; 0 after logging why not. */
static int read_table(FmuContext *c, const char *dir) {
    char path[4096], line[512];
    FILE *f;
    size_t cap = 0, i, k;
    if (snprintf(path, sizeof path, "%s/%s", dir, VARIABLE_TABLE) >= (int)sizeof path) {
        log_raw(c->logger, c->env, fmi3Error, "fmi3InstantiateCoSimulation: the resource path is too long");
        return 0;
    }
    f = fopen(path, "r");
    if (f == NULL) {
        snprintf(line, sizeof line, "fmi3InstantiateCoSimulation: cannot open the variable table %s", path);
        log_raw(c->logger, c->env, fmi3Error, line);
        return 0;
    }
    c->internal_step_vr = UINT32_MAX;
    while (fgets(line, sizeof line, f) != NULL) {
        unsigned long vr, first, count;
        char causality[32], name[MAX_NAME];
        Var *v;
        if (line[0] == '#' || line[0] == '\n' || line[0] == '\r') continue;
        if (sscanf(line, "%lu %lu %lu %31s %127s", &vr, &first, &count, causality, name) != 5 || count == 0 ||
            vr > 1000000ul || first > 1000000ul || count > 1000000ul) {
            fclose(f);
            snprintf(path, sizeof path, "fmi3InstantiateCoSimulation: malformed line in %s: %.200s", VARIABLE_TABLE,
                     line);
            log_raw(c->logger, c->env, fmi3Error, path);
            return 0;
        }
        if (c->n_vars == cap) {
            Var *grown;
            cap = cap ? 2 * cap : 32;
            grown = realloc(c->vars, cap * sizeof *grown);
            if (grown == NULL) {
                fclose(f);
                return 0;
            }
            c->vars = grown;
        }
        v = &c->vars[c->n_vars++];
        memset(v, 0, sizeof *v);
        v->vr = (uint32_t)vr;
        v->first = (uint32_t)first;
        v->count = (uint32_t)count;
        v->causality = strcmp(causality, "input") == 0       ? CAUSALITY_INPUT
                       : strcmp(causality, "parameter") == 0 ? CAUSALITY_PARAMETER
                       : strcmp(causality, "output") == 0    ? CAUSALITY_OUTPUT
                       : strcmp(causality, "independent") == 0 ? CAUSALITY_INDEPENDENT
                                                             : CAUSALITY_OTHER;
        if (v->causality == CAUSALITY_INDEPENDENT && count != 1) v->causality = CAUSALITY_OTHER;
        snprintf(v->name, sizeof v->name, "%s", name);
        if (v->vr > c->max_vr) c->max_vr = v->vr;
        c->n_elements += count;
        if (v->causality == CAUSALITY_INPUT) c->n_inputs += count;
        if (v->causality == CAUSALITY_INDEPENDENT) c->has_independent = 1;
        if (strcmp(name, INTERNAL_STEP_NAME) == 0 && count == 1) c->internal_step_vr = v->first;
    }
    fclose(f);
    if (c->n_vars == 0) {
        log_raw(c->logger, c->env, fmi3Error, "fmi3InstantiateCoSimulation: the variable table is empty");
        return 0;
    }
    c->by_vr = calloc((size_t)c->max_vr + 1, sizeof *c->by_vr);
    c->scratch_vr = calloc(c->n_elements, sizeof *c->scratch_vr);
    c->input_vr = calloc(c->n_inputs + 1, sizeof *c->input_vr);
    c->prev_in = calloc(c->n_inputs + 1, sizeof(double));
    c->cur_in = calloc(c->n_inputs + 1, sizeof(double));
    c->ramp_in = calloc(c->n_inputs + 1, sizeof(double));
    if (c->by_vr == NULL || c->scratch_vr == NULL || c->input_vr == NULL || c->prev_in == NULL ||
        c->cur_in == NULL || c->ramp_in == NULL)
        return 0;
    for (i = 0, k = 0; i < c->n_vars; i++) {
        uint32_t e;
        if (c->by_vr[c->vars[i].vr] != 0) {
            log_raw(c->logger, c->env, fmi3Error, "fmi3InstantiateCoSimulation: two variables share a valueReference");
            return 0;
        }
        c->by_vr[c->vars[i].vr] = (uint32_t)i + 1;
        if (c->vars[i].causality == CAUSALITY_INPUT)
            for (e = 0; e < c->vars[i].count; e++) c->input_vr[k++] = c->vars[i].first + e;
    }
    return 1;
}

/* The resource folder from resourcePath; NULL if none. FMI 3.0 gives a native path, taken as it is (a folder
 * may be called "a%20b"). Some masters pass a file URI instead, as FMI 2.0 did: decoded as the FMI 2.0 layer
 * decodes it (fmu_resource_path, fmu_common.c). Trailing separators dropped. */
static char *resource_dir(const char *path) {
    char *out;
    if (path == NULL || *path == '\0') return NULL;
    out = calloc(1, strlen(path) + 3);
    if (out == NULL) return NULL;
    if (fmu_resource_path(path, out) == 0) {
        free(out);
        return NULL;
    }
    return out;
}

/* ------------------------------------------------------------------------------------------- */
/* Inquiry, life cycle.                                                                         */

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                           const fmi3String categories[]) {
    FmuContext *c = (FmuContext *)instance;
    unsigned mask = 0;
    size_t i;
    if (!allowed(c, "fmi3SetDebugLogging", IN_ANY)) return fmi3Error;
    if (nCategories > 0 && categories == NULL) {
        log3(c, fmi3Error, "fmi3SetDebugLogging: %lu categories but no array", (unsigned long)nCategories);
        return fmi3Error;
    }
    for (i = 0; i < nCategories; i++) {
        int k, found = -1;
        for (k = 0; k < N_CATEGORIES; k++)
            if (categories[i] != NULL && strcmp(categories[i], CATEGORIES[k]) == 0) found = k;
        if (found < 0) {
            log3(c, fmi3Error,
                 "fmi3SetDebugLogging: unknown log category '%s'; this FMU has logAll, logStatusDiscard, "
                 "logStatusError, logStatusFatal, logStatusWarning",
                 categories[i] ? categories[i] : "(null)");
            return fmi3Error;
        }
        mask |= 1u << found;
    }
    c->logging_on = loggingOn ? 1 : 0;
    c->categories = mask;
    return fmi3OK;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    log_raw(logMessage, instanceEnvironment, fmi3Error,
            "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    log_raw(logMessage, instanceEnvironment, fmi3Error,
            "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
    return NULL;
}

static void destroy(FmuContext *c) {
    if (c == NULL) return;
    if (c->model != NULL) fmu_model_free(c, c->model);
    free_tables(c);
    free(c->name);
    free(c->token);
    free(c);
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
    FmuContext *c;
    char *res;
    const char *name = instanceName ? instanceName : "";
    const char *token = instantiationToken ? instantiationToken : "";
    (void)visible, (void)earlyReturnAllowed; /* no early return: the request is legal and simply unused */
    (void)requiredIntermediateVariables, (void)nRequiredIntermediateVariables; /* every variable is available */
    if (eventModeUsed) {
        log_raw(logMessage, instanceEnvironment, fmi3Error,
                "fmi3InstantiateCoSimulation: eventModeUsed is true, but this FMU has no event mode "
                "(hasEventMode=\"false\")");
        return NULL;
    }
    c = calloc(1, sizeof *c);
    if (c == NULL) {
        log_raw(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    c->env = instanceEnvironment;
    c->logger = logMessage;
    c->intermediate = intermediateUpdate;
    c->logging_on = loggingOn ? 1 : 0;
    c->phase = FMU_INSTANTIATED;
    c->last_step_status = fmi3OK;
    c->name = dup_n(name, strlen(name));
    c->token = dup_n(token, strlen(token));
    res = resource_dir(resourcePath);
    if (c->name == NULL || c->token == NULL) {
        log_raw(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateCoSimulation: out of memory");
    } else if (res == NULL) {
        log_raw(logMessage, instanceEnvironment, fmi3Error,
                "fmi3InstantiateCoSimulation: no resourcePath given (the FMU's resources folder)");
    } else if (read_table(c, res)) {
        c->model = fmu_model_instantiate(c, c->token, res);
        if (c->model != NULL) {
            c->snapshot = calloc(1, fmu_model_state_size(c->model) + 8);
            if (c->snapshot == NULL) {
                log_raw(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateCoSimulation: out of memory");
                fmu_model_free(c, c->model);
                c->model = NULL;
            }
        }
    }
    free(res);
    if (c->model == NULL) {
        destroy(c);
        return NULL;
    }
    return c;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance) { destroy((FmuContext *)instance); }

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    FmuContext *c = (FmuContext *)instance;
    char b[32];
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (!allowed(c, "fmi3EnterInitializationMode", IN_INSTANTIATED)) return fmi3Error;
    if (!(isfinite(startTime) && startTime >= 0.0))
        return (fmi3Status)fmu_fail(c, "fmi3EnterInitializationMode: startTime = %s s must be finite and >= 0",
                                    fmu_repr_double(startTime, b, sizeof b));
    c->start_time = startTime;
    c->time = startTime;
    c->phase = FMU_INITIALIZATION;
    return settle(c, fmu_model_enter_init(c, c->model, c->start_time));
}

/* The glue's current input values into ``out`` (n_inputs). */
static fmi2Status read_inputs(FmuContext *c, double *out) {
    if (c->n_inputs == 0) return fmi2OK;
    return fmu_model_get_real(c, c->model, c->input_vr, c->n_inputs, out);
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    FmuContext *c = (FmuContext *)instance;
    fmi3Status s;
    if (!allowed(c, "fmi3ExitInitializationMode", IN_INITIALIZATION)) return fmi3Error;
    s = settle(c, fmu_model_exit_init(c, c->model, c->start_time));
    if (s <= fmi3Warning) {
        c->phase = FMU_STEPPING;
        c->time = c->start_time;
        read_inputs(c, c->prev_in);
    }
    return s;
}

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    FmuContext *c = (FmuContext *)instance;
    if (!allowed(c, "fmi3EnterEventMode", IN_ANY)) return fmi3Error;
    log3(c, fmi3Error, "fmi3EnterEventMode: this FMU has no event mode (hasEventMode=\"false\")");
    return fmi3Error;
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance) {
    FmuContext *c = (FmuContext *)instance;
    if (!allowed(c, "fmi3Terminate", IN_ANY)) return fmi3Error;
    c->phase = FMU_TERMINATED;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) {
    FmuContext *c = (FmuContext *)instance;
    size_t i;
    if (c == NULL) return fmi3Error;
    if (c->in_update) {
        log3(c, fmi3Error, "fmi3Reset is not allowed in Intermediate Update Mode (only fmi3GetFloat64 is)");
        return fmi3Error;
    }
    c->error = 0;
    c->error_msg[0] = '\0';
    c->phase = FMU_INSTANTIATED;
    c->start_time = 0.0;
    c->time = 0.0;
    c->last_step_status = fmi3OK;
    for (i = 0; i < c->n_inputs; i++) c->prev_in[i] = 0.0;
    return settle(c, fmu_model_reset(c, c->model));
}

/* ------------------------------------------------------------------------------------------- */
/* Variables.                                                                                   */

/* "[1, 2, 3]" (at most the first 16) */
static void vr_list(const fmi3ValueReference vr[], size_t nvr, char *buf, size_t size) {
    size_t i, o = 0;
    buf[o++] = '[';
    for (i = 0; i < nvr && vr != NULL && o + 24 < size; i++) {
        if (i == 16) {
            o += (size_t)snprintf(buf + o, size - o, ", ...");
            break;
        }
        o += (size_t)snprintf(buf + o, size - o, "%s%lu", i ? ", " : "", (unsigned long)vr[i]);
    }
    snprintf(buf + o, size - o, "]");
}

/* The glue's value references of ``vr`` (nvr variables that exist, at most n_elements elements) into
 * c->scratch_vr; their number. */
static size_t expand(FmuContext *c, const fmi3ValueReference vr[], size_t nvr) {
    size_t i, n = 0;
    for (i = 0; i < nvr; i++) {
        const Var *v = var_of(c, vr[i]);
        uint32_t e;
        for (e = 0; e < v->count; e++) c->scratch_vr[n++] = v->first + e;
    }
    return n;
}

/* The number of values of ``vr`` (each must exist); (size_t)-1 after logging (latched for a setter). */
static size_t count_values(FmuContext *c, const char *fn, int setter, const fmi3ValueReference vr[], size_t nvr,
                           size_t nValues) {
    size_t i, n = 0;
    for (i = 0; i < nvr; i++) {
        const Var *v = var_of(c, vr[i]);
        if (v == NULL) {
            if (setter)
                fmu_fail(c, "%s: valueReference %lu does not exist (not a Float64 variable of this FMU)", fn,
                         (unsigned long)vr[i]);
            else
                log3(c, fmi3Error, "%s: valueReference %lu does not exist (not a Float64 variable of this FMU)", fn,
                     (unsigned long)vr[i]);
            return (size_t)-1;
        }
        n += v->count;
    }
    if (n != nValues) {
        if (setter)
            fmu_fail(c, "%s: nValues = %lu, but the %lu valueReferences hold %lu values", fn, (unsigned long)nValues,
                     (unsigned long)nvr, (unsigned long)n);
        else
            log3(c, fmi3Error, "%s: nValues = %lu, but the %lu valueReferences hold %lu values", fn,
                 (unsigned long)nValues, (unsigned long)nvr, (unsigned long)n);
        return (size_t)-1;
    }
    return n;
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    FmuContext *c = (FmuContext *)instance;
    size_t n, i, done = 0;
    fmi2Status s = fmi2OK;
    if (c == NULL) return fmi3Error;
    if (c->in_update ? c->error : !allowed(c, "fmi3GetFloat64", GETTERS)) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    if (valueReferences == NULL || values == NULL) {
        log3(c, fmi3Error, "fmi3GetFloat64: %lu values but no array", (unsigned long)nValueReferences);
        return fmi3Error;
    }
    n = count_values(c, "fmi3GetFloat64", 0, valueReferences, nValueReferences, nValues);
    if (n == (size_t)-1) return fmi3Error;
    if (c->has_independent)
        for (i = 0; i < nValueReferences; i++)
            if (var_of(c, valueReferences[i])->causality == CAUSALITY_INDEPENDENT) n = c->n_elements + 1;
    if (n <= c->n_elements) /* one call to the glue */
        return settle(c, fmu_model_get_real(c, c->model, c->scratch_vr, expand(c, valueReferences, nValueReferences),
                                            values));
    for (i = 0; i < nValueReferences; i++) { /* time, or references repeated past the scratch: one at a time */
        size_t m;
        if (var_of(c, valueReferences[i])->causality == CAUSALITY_INDEPENDENT) {
            values[done++] = c->in_update ? c->update_time : c->time;
            continue;
        }
        m = expand(c, &valueReferences[i], 1);
        fmi2Status si = fmu_model_get_real(c, c->model, c->scratch_vr, m, values + done);
        if (si > s) s = si;
        done += m;
    }
    return settle(c, s);
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    FmuContext *c = (FmuContext *)instance;
    fmi2Status s = fmi2OK;
    size_t i, done = 0;
    if (!allowed(c, "fmi3SetFloat64", SETTERS)) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    if (valueReferences == NULL || values == NULL)
        return (fmi3Status)fmu_fail(c, "fmi3SetFloat64: %lu values but no array", (unsigned long)nValueReferences);
    if (count_values(c, "fmi3SetFloat64", 1, valueReferences, nValueReferences, nValues) == (size_t)-1)
        return fmi3Error;
    for (i = 0, done = 0; i < nValueReferences && !c->error; i++) {
        const Var *v = var_of(c, valueReferences[i]);
        uint32_t e;
        if (v->causality == CAUSALITY_INDEPENDENT)
            return (fmi3Status)fmu_fail(c, "fmi3SetFloat64: %s cannot be set (the independent variable)", v->name);
        for (e = 0; e < v->count && !c->error; e++) {
            fmi2Status si = fmu_model_set_real(c, c->model, v->first + e, values[done + e]);
            if (si > s) s = si;
        }
        done += v->count;
    }
    return settle(c, s);
}

static fmi3Status not_float64(FmuContext *c, const char *fn, int setter, const fmi3ValueReference vr[], size_t nvr) {
    char list[256];
    if (!allowed(c, fn, setter ? SETTERS : GETTERS)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    vr_list(vr, nvr, list, sizeof list);
    if (setter)
        return (fmi3Status)fmu_fail(c, "%s: this FMU has only Float64 variables (valueReferences %s)", fn, list);
    log3(c, fmi3Error, "%s: this FMU has only Float64 variables (valueReferences %s)", fn, list);
    return fmi3Error;
}

#define GETTER(Type, CType, zero)                                                                               \
    FMI3_Export fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                                         size_t nValueReferences, CType values[], size_t nValues) {            \
        size_t i;                                                                                               \
        for (i = 0; values != NULL && i < nValues; i++) values[i] = zero;                                       \
        return not_float64((FmuContext *)instance, "fmi3Get" #Type, 0, valueReferences, nValueReferences);     \
    }
#define SETTER(Type, CType)                                                                                     \
    FMI3_Export fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                                         size_t nValueReferences, const CType values[], size_t nValues) {      \
        (void)values, (void)nValues;                                                                            \
        return not_float64((FmuContext *)instance, "fmi3Set" #Type, 1, valueReferences, nValueReferences);     \
    }

GETTER(Float32, fmi3Float32, 0.0f)
GETTER(Int8, fmi3Int8, 0)
GETTER(UInt8, fmi3UInt8, 0)
GETTER(Int16, fmi3Int16, 0)
GETTER(UInt16, fmi3UInt16, 0)
GETTER(Int32, fmi3Int32, 0)
GETTER(UInt32, fmi3UInt32, 0)
GETTER(Int64, fmi3Int64, 0)
GETTER(UInt64, fmi3UInt64, 0)
GETTER(Boolean, fmi3Boolean, fmi3False)
GETTER(String, fmi3String, "")
SETTER(Float32, fmi3Float32)
SETTER(Int8, fmi3Int8)
SETTER(UInt8, fmi3UInt8)
SETTER(Int16, fmi3Int16)
SETTER(UInt16, fmi3UInt16)
SETTER(Int32, fmi3Int32)
SETTER(UInt32, fmi3UInt32)
SETTER(Int64, fmi3Int64)
SETTER(UInt64, fmi3UInt64)
SETTER(Boolean, fmi3Boolean)
SETTER(String, fmi3String)

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                                     size_t nValues) {
    size_t i;
    for (i = 0; values != NULL && valueSizes != NULL && i < nValues; i++) {
        values[i] = NULL;
        valueSizes[i] = 0;
    }
    return not_float64((FmuContext *)instance, "fmi3GetBinary", 0, valueReferences, nValueReferences);
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                                     size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return not_float64((FmuContext *)instance, "fmi3SetBinary", 1, valueReferences, nValueReferences);
}

/* ------------------------------------------------------------------------------------------- */
/* Not provided.                                                                                */

static fmi3Status unsupported(fmi3Instance instance, const char *fn, const char *why) {
    FmuContext *c = (FmuContext *)instance;
    if (!allowed(c, fn, IN_ANY)) return fmi3Error;
    log3(c, fmi3Error, "%s: %s", fn, why);
    return fmi3Error;
}

#define NO_CLOCKS "this FMU has no clocks"
#define NO_ME "this FMU supports Co-Simulation only (no Model Exchange)"

FMI3_Export fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences, (void)nValueReferences, (void)values;
    return unsupported(instance, "fmi3GetClock", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences, (void)nValueReferences, (void)values;
    return unsupported(instance, "fmi3SetClock", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                                           size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies",
                       "providesPerElementDependencies is false for this FMU (the model description's "
                       "ModelStructure has the dependencies)");
}
FMI3_Export fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                                   size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[],
                                                   size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies",
                       "providesPerElementDependencies is false for this FMU");
}
FMI3_Export fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative",
                       "providesDirectionalDerivatives is false for this FMU");
}
FMI3_Export fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                                size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                                const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                                size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives is false for this FMU");
}
FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}
FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}
FMI3_Export fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                              size_t nValueReferences, fmi3Float64 intervals[],
                                              fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences, (void)nValueReferences, (void)intervals, (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                               size_t nValueReferences, fmi3UInt64 counters[],
                                               fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                           size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                              size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences, (void)nValueReferences, (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                               size_t nValueReferences, const fmi3UInt64 counters[],
                                               const fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                           size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, const fmi3UInt64 counters[],
                                            const fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}
FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates", "this FMU has no event mode (hasEventMode=\"false\")");
}
FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates", "this FMU has no event mode (hasEventMode=\"false\")");
}
FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterContinuousTimeMode", NO_ME);
}
FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep", NO_ME);
}
FMI3_Export fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return unsupported(instance, "fmi3SetTime", NO_ME);
}
FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                               size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return unsupported(instance, "fmi3SetContinuousStates", NO_ME);
}
FMI3_Export fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                                         size_t nContinuousStates) {
    (void)derivatives, (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStateDerivatives", NO_ME);
}
FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                              size_t nEventIndicators) {
    (void)eventIndicators, (void)nEventIndicators;
    return unsupported(instance, "fmi3GetEventIndicators", NO_ME);
}
FMI3_Export fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                               size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStates", NO_ME);
}
FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                         size_t nContinuousStates) {
    (void)nominals, (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates", NO_ME);
}
FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetNumberOfEventIndicators", NO_ME);
}
FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNumberOfContinuousStates", NO_ME);
}
FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode",
                       "this FMU has no event mode (hasEventMode=\"false\"): it is in Step Mode after "
                       "fmi3ExitInitializationMode");
}
FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                                size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                                size_t nValues) {
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0 for this FMU");
}
FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition", "this FMU supports Co-Simulation only");
}

/* ------------------------------------------------------------------------------------------- */
/* Stepping.                                                                                    */

/* The step [t, t + h] cut into the internal steps, the callback after each (see the header). */
static fmi3Status step_with_updates(FmuContext *c, double t, double h) {
    double dt = NAN, t1 = t + h, span, hs, q, t_prev, grid;
    fmi2ValueReference vr;
    int64_t n, i;
    size_t k;
    fmi2Status s = fmi2OK;
    if (c->internal_step_vr != UINT32_MAX) {
        vr = c->internal_step_vr;
        if (fmu_model_get_real(c, c->model, &vr, 1, &dt) != fmi2OK) dt = NAN;
    }
    span = t1 - t;
    q = isfinite(dt) && dt > 0.0 ? floor(span / dt + 0.5) : 1.0;
    /* the update points: a whole number of internal steps from a grid point, q equal ones (as one call takes
     * them); else the run time's own grid points inside the step, then t1 (dense output, docs/runtime.md) */
    grid = fmu_model_grid_time(c->model);
    if (isfinite(dt) && dt > 0.0 && isnan(grid) && q >= 1.0 && fabs(span / dt - q) <= 1e-9) {
        grid = NAN; /* on the grid, a whole number of steps */
    } else if (isfinite(dt) && dt > 0.0) {
        if (isnan(grid)) grid = t;
        q = ceil((t1 - grid) / dt - 1e-9); /* the grid points inside (t, t1), then t1 */
        if (q < 1.0) q = 1.0;
    } else {
        grid = NAN;
        q = 1.0;
    }
    if (!(q <= MAX_INTERNAL_STEPS) || q < 1.0) q = 1.0; /* the glue refuses a step too long itself */
    n = (int64_t)q;
    hs = span / (double)n;
    if (read_inputs(c, c->cur_in) != fmi2OK) return settle(c, fmi2Error);
    fmu_model_state_save(c->model, c->snapshot);
    t_prev = t;
    for (i = 1; i <= n; i++) {
        double t_i = i == n ? t1 : isnan(grid) ? t + (double)i * hs : grid + (double)i * dt;
        fmi3Boolean early = fmi3False;
        fmi3Float64 early_time = t_i;
        if (n > 1) { /* the inputs on the model's own ramp (w0 + wdot·i·hs), the target at the end */
            for (k = 0; k < c->n_inputs; k++) {
                double w0 = c->prev_in[k], w1 = c->cur_in[k], w;
                if (i == n) {
                    w = w1;
                } else if (!isnan(grid)) { /* the one ramp, at a grid point */
                    w = w0 + (w1 - w0) * ((t_i - t) / span);
                } else {
                    double wdot = (w1 - w0) / span;
                    w = w0 + wdot * (double)i * hs;
                    if (w < fmin(w0, w1)) w = fmin(w0, w1);
                    if (w > fmax(w0, w1)) w = fmax(w0, w1);
                }
                c->ramp_in[k] = w;
                s = fmu_model_set_real(c, c->model, c->input_vr[k], w);
                if (s > fmi2Warning || c->error) break;
            }
            if (s > fmi2Warning || c->error) break;
        }
        s = fmu_model_do_step(c, c->model, t_prev, t_i - t_prev);
        if (s > fmi2Warning || c->error) break;
        c->in_update = 1;
        c->update_time = t_i;
        c->intermediate(c->env, t_i, fmi3False, fmi3True, fmi3True, fmi3False, &early, &early_time);
        c->in_update = 0;
        t_prev = t_i;
    }
    if (c->error) return fmi3Error;
    if (s > fmi2Warning) { /* back at t, as one call leaves it */
        char bt[32];
        fmu_model_state_restore(c, c->model, c->snapshot);
        log3(c, (fmi3Status)s, "fmi3DoStep: internal step %ld of %ld failed; the FMU is back at t = %s s", (long)i,
             (long)n, fmu_repr_double(t, bt, sizeof bt));
        return settle(c, s);
    }
    return settle(c, s);
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    FmuContext *c = (FmuContext *)instance;
    double t = currentCommunicationPoint, h = communicationStepSize;
    char bt[32], bh[32];
    fmi3Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (c == NULL) return fmi3Error;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = c->time;
    if (c->error || c->in_update) {
        allowed(c, "fmi3DoStep", IN_ANY); /* logs the refusal */
        return fmi3Error;
    }
    if (c->phase == FMU_INSTANTIATED || c->phase == FMU_INITIALIZATION)
        return (fmi3Status)fmu_fail(c, "fmi3DoStep called before fmi3ExitInitializationMode");
    if (!allowed(c, "fmi3DoStep", IN_STEPPING)) return fmi3Error;
    if (!(isfinite(h) && h > 0.0))
        return (fmi3Status)fmu_fail(c,
                                    "fmi3DoStep: communication step size h = %s s must be finite and > 0 (allowed "
                                    "range (0, inf) s); step refused",
                                    fmu_repr_double(h, bh, sizeof bh));
    if (!(fabs(c->time - t) <= 1e-9 * fmax(1.0, fabs(t))))
        return (fmi3Status)fmu_fail(c, "fmi3DoStep: currentCommunicationPoint = %s s does not match the FMU's time %s s",
                                    fmu_repr_double(t, bt, sizeof bt), fmu_repr_double(c->time, bh, sizeof bh));
    if (c->intermediate != NULL)
        s = step_with_updates(c, t, h);
    else
        s = settle(c, fmu_model_do_step(c, c->model, t, h));
    if (s <= fmi3Warning) {
        c->time = t + h;
        read_inputs(c, c->prev_in);
    }
    c->last_step_status = s;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = c->time;
    return s;
}

/* ------------------------------------------------------------------------------------------- */
/* FMU states.                                                                                  */

#define PAD8(n) (((n) + 7u) & ~(size_t)7u)
#define HEAD_BYTES 24u

static size_t msg_len(const FmuContext *c) { return c->error ? strlen(c->error_msg) : 0; }

static size_t state_bytes(const FmuContext *c) {
    return HEAD_BYTES + PAD8(strlen(c->token)) + 16 + 16 + PAD8(msg_len(c)) + 8 + 8 * c->n_inputs + 8 +
           PAD8(fmu_model_state_size(c->model)) + 8;
}

static void put(unsigned char **p, const void *v, size_t n) {
    memcpy(*p, v, n);
    *p += n;
}

static void save(const FmuContext *c, unsigned char *out, size_t size) {
    unsigned char *p = out;
    uint32_t version = FMU_STATE_VERSION, g = (uint32_t)strlen(c->token), l = (uint32_t)msg_len(c);
    uint64_t total = size, k = fmu_model_state_size(c->model), np = c->n_inputs, sum;
    int32_t phase = (int32_t)c->phase, error = c->error, last = (int32_t)c->last_step_status;
    put(&p, FMU_STATE_MAGIC, 8);
    put(&p, &version, 4);
    put(&p, &g, 4);
    put(&p, &total, 8);
    put(&p, c->token, g);
    p = out + HEAD_BYTES + PAD8(g);
    put(&p, &phase, 4);
    put(&p, &error, 4);
    put(&p, &last, 4);
    put(&p, &l, 4);
    put(&p, &c->start_time, 8);
    put(&p, &c->time, 8);
    put(&p, c->error_msg, l);
    p += PAD8(l) - l;
    put(&p, &np, 8);
    put(&p, c->prev_in, 8 * c->n_inputs);
    put(&p, &k, 8);
    fmu_model_state_save(c->model, p);
    p += PAD8(k);
    sum = fmu_fnv1a(out, (size_t)(p - out));
    put(&p, &sum, 8);
}

static int check(FmuContext *c, const char *fn, const unsigned char *data, size_t size) {
    uint32_t version, g, l;
    uint64_t total, sum, k, np;
    int32_t phase;
    size_t off;
    if (data == NULL || size < HEAD_BYTES + 8 || memcmp(data, FMU_STATE_MAGIC, 8) != 0) {
        fmu_fail(c, "%s: not a serialized FMU state of this FMU (%lu bytes, no B2BFMU3S header)", fn,
                 (unsigned long)size);
        return 0;
    }
    memcpy(&version, data + 8, 4);
    memcpy(&g, data + 12, 4);
    memcpy(&total, data + 16, 8);
    if (version != FMU_STATE_VERSION) {
        fmu_fail(c, "%s: serialized FMU state version %lu, this FMU reads version %u", fn, (unsigned long)version,
                 FMU_STATE_VERSION);
        return 0;
    }
    if (total != size) {
        fmu_fail(c, "%s: serialized FMU state size mismatch (%lu bytes given, its header says %lu): the data is "
                 "truncated or corrupt", fn, (unsigned long)size, (unsigned long)total);
        return 0;
    }
    memcpy(&sum, data + size - 8, 8);
    if (sum != fmu_fnv1a(data, size - 8)) {
        fmu_fail(c, "%s: serialized FMU state checksum mismatch (%lu bytes): the data is corrupt", fn,
                 (unsigned long)size);
        return 0;
    }
    if (g != strlen(c->token) || HEAD_BYTES + (size_t)g > size || memcmp(data + HEAD_BYTES, c->token, g) != 0) {
        char other[128];
        size_t n = g < size - HEAD_BYTES ? g : size - HEAD_BYTES;
        if (n > sizeof other - 1) n = sizeof other - 1;
        memcpy(other, data + HEAD_BYTES, n);
        other[n] = '\0';
        fmu_fail(c, "%s: the state was saved by another model (instantiation token %s, this FMU %s)", fn, other,
                 c->token);
        return 0;
    }
    off = HEAD_BYTES + PAD8(g);
    if (off + 40 > size) goto bad;
    memcpy(&phase, data + off, 4);
    memcpy(&l, data + off + 12, 4);
    if (phase < FMU_INSTANTIATED || phase > FMU_TERMINATED || l >= MAX_ERROR) goto bad;
    off += 32 + PAD8(l);
    if (off + 8 > size) goto bad;
    memcpy(&np, data + off, 8);
    if (np != c->n_inputs) goto bad;
    off += 8 + 8 * (size_t)np;
    if (off + 8 > size) goto bad;
    memcpy(&k, data + off, 8);
    if (k != fmu_model_state_size(c->model) || off + 8 + PAD8(k) + 8 != size) {
        fmu_fail(c, "%s: the state holds %lu bytes of model data, this FMU %lu", fn, (unsigned long)k,
                 (unsigned long)fmu_model_state_size(c->model));
        return 0;
    }
    return 1;
bad:
    fmu_fail(c, "%s: the serialized FMU state is malformed (%lu bytes)", fn, (unsigned long)size);
    return 0;
}

static fmi3Status restore(FmuContext *c, const unsigned char *data) {
    uint32_t g, l;
    int32_t phase, error, last;
    const unsigned char *p;
    memcpy(&g, data + 12, 4);
    p = data + HEAD_BYTES + PAD8(g);
    memcpy(&phase, p, 4);
    memcpy(&error, p + 4, 4);
    memcpy(&last, p + 8, 4);
    memcpy(&l, p + 12, 4);
    memcpy(&c->start_time, p + 16, 8);
    memcpy(&c->time, p + 24, 8);
    c->phase = (FmuPhase)phase;
    c->error = error != 0;
    memcpy(c->error_msg, p + 32, l);
    c->error_msg[l] = '\0';
    c->last_step_status = (fmi3Status)last;
    p += 32 + PAD8(l) + 8;
    memcpy(c->prev_in, p, 8 * c->n_inputs);
    p += 8 * c->n_inputs + 8;
    return settle(c, fmu_model_state_restore(c, c->model, p));
}

static FmuState *as_state(fmi3FMUState s) {
    FmuState *st = (FmuState *)s;
    return st != NULL && st->tag == FMU_STATE_TAG ? st : NULL;
}

static FmuState *state_of_size(fmi3FMUState *slot, size_t size) {
    FmuState *st = as_state(*slot);
    if (st != NULL && st->size == size) return st;
    if (st != NULL) {
        st->tag = 0;
        free(st);
    }
    *slot = NULL;
    st = calloc(1, sizeof(FmuState) + size);
    if (st == NULL) return NULL;
    st->tag = FMU_STATE_TAG;
    st->size = size;
    *slot = st;
    return st;
}

FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    FmuContext *c = (FmuContext *)instance;
    FmuState *st;
    size_t size;
    if (!allowed(c, "fmi3GetFMUState", IN_ANY)) return fmi3Error;
    if (FMUState == NULL) {
        log3(c, fmi3Error, "fmi3GetFMUState: FMUState is NULL");
        return fmi3Error;
    }
    size = state_bytes(c);
    st = state_of_size(FMUState, size);
    if (st == NULL) return (fmi3Status)fmu_fail(c, "fmi3GetFMUState: out of memory (%lu bytes)", (unsigned long)size);
    memset(st->data, 0, size);
    save(c, st->data, size);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    FmuContext *c = (FmuContext *)instance; /* allowed in the error state: the standard's way back */
    FmuState *st = as_state(FMUState);
    if (c == NULL) return fmi3Error;
    if (c->in_update) {
        log3(c, fmi3Error, "fmi3SetFMUState is not allowed in Intermediate Update Mode (only fmi3GetFloat64 is)");
        return fmi3Error;
    }
    if (st == NULL) return (fmi3Status)fmu_fail(c, "fmi3SetFMUState: not a state of this FMU");
    if (c->error) {
        c->error = 0;
        c->error_msg[0] = '\0';
    }
    if (!check(c, "fmi3SetFMUState", st->data, (size_t)st->size)) return fmi3Error;
    return restore(c, st->data);
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    FmuContext *c = (FmuContext *)instance;
    FmuState *st;
    if (c == NULL || FMUState == NULL || *FMUState == NULL) return fmi3OK;
    st = as_state(*FMUState);
    if (st == NULL) {
        log3(c, fmi3Error, "fmi3FreeFMUState: not a state of this FMU");
        return fmi3Error;
    }
    st->tag = 0;
    free(st);
    *FMUState = NULL;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    FmuContext *c = (FmuContext *)instance;
    FmuState *st = as_state(FMUState);
    if (!allowed(c, "fmi3SerializedFMUStateSize", IN_ANY)) return fmi3Error;
    if (st == NULL || size == NULL) {
        log3(c, fmi3Error, "fmi3SerializedFMUStateSize: not a state of this FMU");
        return fmi3Error;
    }
    *size = (size_t)st->size;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                             size_t size) {
    FmuContext *c = (FmuContext *)instance;
    FmuState *st = as_state(FMUState);
    if (!allowed(c, "fmi3SerializeFMUState", IN_ANY)) return fmi3Error;
    if (st == NULL) {
        log3(c, fmi3Error, "fmi3SerializeFMUState: not a state of this FMU");
        return fmi3Error;
    }
    if (serializedState == NULL || size < st->size) {
        log3(c, fmi3Error, "fmi3SerializeFMUState: size %lu given, the state needs %lu bytes", (unsigned long)size,
             (unsigned long)st->size);
        return fmi3Error;
    }
    memcpy(serializedState, st->data, (size_t)st->size);
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *FMUState) {
    FmuContext *c = (FmuContext *)instance;
    FmuState *st;
    if (!allowed(c, "fmi3DeserializeFMUState", IN_ANY)) return fmi3Error;
    if (FMUState == NULL) {
        log3(c, fmi3Error, "fmi3DeserializeFMUState: FMUState is NULL");
        return fmi3Error;
    }
    if (!check(c, "fmi3DeserializeFMUState", (const unsigned char *)serializedState, size)) return fmi3Error;
    st = state_of_size(FMUState, size);
    if (st == NULL)
        return (fmi3Status)fmu_fail(c, "fmi3DeserializeFMUState: out of memory (%lu bytes)", (unsigned long)size);
    memcpy(st->data, serializedState, size);
    return fmi3OK;
}

/*
 * Layer: the FMI 3.0 Co-Simulation API (every fmi3* function of the standard) over the Co-Simulation core
 * (cosim/cosim.h), on the same model hooks as FMI 2.0 (cosim/fmu_model.h), so the model's glue (b2b_fmu.c)
 * and the model are shared between the two versions. May use: the FMI 3.0 headers, cosim.h and the C
 * library (calloc/free: FMI 3.0 gives no memory callbacks); nothing of the model but the core's hooks.
 *
 * What is FMI 3.0's here and nowhere else:
 *   - variables: an FMI 3.0 variable is a scalar or an array of the glue's consecutive value references.
 *     The table resources/fmi3_variables.txt (written by build_fmu.py) gives, one variable a line,
 *     "<fmi3 valueReference> <first glue valueReference> <element count> <causality> <name>"; fmi3Get/
 *     SetFloat64 map their value references through it (nValues must be the sum of the element counts);
 *     the independent variable (time) is answered here;
 *   - the logger takes the message itself (no format, no instance name); the glue's messages name the
 *     FMI 2.0 calls, the layer renames them (fmi2SetReal -> fmi3SetFloat64, ...) before the core logs or
 *     latches them;
 *   - fmi3EnterInitializationMode takes the start time (the core's checks);
 *   - intermediate update: with an intermediateUpdate callback, fmi3DoStep cuts the communication step
 *     into the internal steps itself (n = ceil(h / internal_step - 1e-9) equal steps, the inputs ramped
 *     linearly from their values at the step's start as the model does inside one call) and calls the
 *     callback after each, with intermediateVariableGetAllowed (fmi3GetFloat64 gives the outputs and the
 *     ramped inputs there; every other call is refused: the core's busy); no early return (canReturnEarly
 *     false), no intermediate setting. A step that fails part way leaves the FMU at the communication point
 *     (the state is restored), as one call does;
 *   - FMU states "B2BFMU3S" that also keep the inputs at the FMU's time (the ramp's start: the core's kept
 *     values; the layout in cosim_state.c);
 *   - no event mode, clocks, Model Exchange or Scheduled Execution: those calls answer fmi3Error.
 * The phases, the latched error state (every call but fmi3Reset, fmi3FreeInstance, fmi3SetFMUState and
 * fmi3FreeFMUState answers fmi3Error after an error, "<call> refused: ..."), the communication-time checks
 * and the states' validation are the core's; statuses map one to one (fmi2OK..fmi2Fatal -> fmi3OK..fmi3Fatal).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "cosim.h"

#define MAX_NAME 128
#define VARIABLE_TABLE "fmi3_variables.txt"
#define INTERNAL_STEP_NAME "internal_step"
#define MAX_INTERNAL_STEPS 10000000.0 /* the glue refuses more (B2B_MAX_INTERNAL_STEPS) */

enum { CAUSALITY_INPUT, CAUSALITY_PARAMETER, CAUSALITY_OUTPUT, CAUSALITY_INDEPENDENT, CAUSALITY_OTHER };

typedef struct {
    uint32_t vr, first, count;
    int causality;
    char name[MAX_NAME];
} Var;

typedef struct {
    FmuContext core; /* first: the core's view of the instance; core.kept: the inputs at the FMU's time */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    fmi3IntermediateUpdateCallback intermediate;
    double update_time;  /* the intermediate update's time (core.busy) */
    int has_independent; /* the table has the independent variable (time, answered here) */
    Var *vars;
    size_t n_vars;
    uint32_t *by_vr; /* fmi3 vr -> index in vars + 1 (0: none) */
    uint32_t max_vr;
    size_t n_elements;              /* every element of every variable */
    fmi2ValueReference *scratch_vr; /* (n_elements) */
    uint32_t internal_step_vr;      /* glue vr, or UINT32_MAX */
    fmi2ValueReference *input_vr;   /* (core.n_kept) glue vrs of the input elements (ramped) */
    double *cur_in, *ramp_in;       /* (core.n_kept) scratch */
    unsigned char *snapshot;        /* (fmu_model_state_size) the model before an intermediate-update step */
} Fmi3Instance;

#define I3(instance) ((Fmi3Instance *)(instance))
#define C(instance) ((FmuContext *)(instance))

/* ------------------------------------------------------------------------------------------- */
/* Logging.                                                                                     */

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

/* The FMI 3.0 name at ``in`` (which starts with "fmi2") into ``out`` + *o; the characters of ``in`` it
 * replaced. */
static size_t rename_one(const char *in, char *out, size_t *o, size_t size) {
    size_t k;
    for (k = 0; k < sizeof RENAMES / sizeof RENAMES[0]; k++) {
        size_t n = strlen(RENAMES[k][0]);
        if (strncmp(in, RENAMES[k][0], n) == 0) {
            size_t m = strlen(RENAMES[k][1]);
            if (*o + m >= size) m = size - *o - 1;
            memcpy(out + *o, RENAMES[k][1], m);
            *o += m;
            return n;
        }
    }
    if (*o + 4 < size) {
        memcpy(out + *o, "fmi3", 4);
        *o += 4;
        return 4;
    }
    return 0;
}

static void rename_calls(const char *in, char *out, size_t size) {
    size_t o = 0;
    while (*in && o + 1 < size) {
        size_t used = in[0] == 'f' && strncmp(in, "fmi2", 4) == 0 ? rename_one(in, out, &o, size) : 0;
        if (used == 0)
            out[o++] = *in++;
        else
            in += used;
    }
    out[o] = '\0';
}

static void emit(const FmuContext *c, fmi2Status status, const char *category, const char *msg) {
    const Fmi3Instance *i3 = (const Fmi3Instance *)c;
    if (i3->logger != NULL) i3->logger(i3->env, (fmi3Status)status, category, msg);
}

static void free_tables(FmuContext *c) {
    Fmi3Instance *i3 = I3(c);
    free(i3->vars);
    free(i3->by_vr);
    free(i3->scratch_vr);
    free(i3->input_vr);
    free(c->kept);
    free(i3->cur_in);
    free(i3->ramp_in);
    free(i3->snapshot);
}

static const CosimLayer FMI3 = {
    "fmi3InstantiateCoSimulation",
    "fmi3Reset",
    "fmi3ExitInitializationMode",
    "instantiation token",
    "FMUState",
    {"Instantiated", "Initialization Mode", "Step Mode", "Terminated"},
    "is not allowed in Intermediate Update Mode (only fmi3GetFloat64 is)",
    "B2BFMU3S",
    0x42324246534d5533ull,
    1,
    sizeof(Fmi3Instance),
    rename_calls,
    emit,
    free_tables,
};

/* ------------------------------------------------------------------------------------------- */
/* The variable table.                                                                          */

static const Var *var_of(const Fmi3Instance *i3, fmi3ValueReference vr) {
    if (vr > i3->max_vr || i3->by_vr[vr] == 0) return NULL;
    return &i3->vars[i3->by_vr[vr] - 1];
}

static void table_error(FmuContext *c, const char *what, const char *detail) {
    char msg[512];
    snprintf(msg, sizeof msg, "fmi3InstantiateCoSimulation: %s%s", what, detail);
    cosim_emit(c, fmi2Error, msg);
}

static int causality_of(const char *s) {
    return strcmp(s, "input") == 0         ? CAUSALITY_INPUT
           : strcmp(s, "parameter") == 0   ? CAUSALITY_PARAMETER
           : strcmp(s, "output") == 0      ? CAUSALITY_OUTPUT
           : strcmp(s, "independent") == 0 ? CAUSALITY_INDEPENDENT
                                           : CAUSALITY_OTHER;
}

/* One line of the table into a new Var; 0 after logging (a malformed line) or when out of memory. */
static int add_var(Fmi3Instance *i3, const char *line, size_t *cap) {
    unsigned long vr, first, count;
    char causality[32], name[MAX_NAME];
    Var *v;
    if (sscanf(line, "%lu %lu %lu %31s %127s", &vr, &first, &count, causality, name) != 5 || count == 0 ||
        vr > 1000000ul || first > 1000000ul || count > 1000000ul) {
        char detail[256];
        snprintf(detail, sizeof detail, "%s: %.200s", VARIABLE_TABLE, line);
        table_error(&i3->core, "malformed line in ", detail);
        return 0;
    }
    if (i3->n_vars == *cap) {
        Var *grown;
        *cap = *cap ? 2 * *cap : 32;
        grown = realloc(i3->vars, *cap * sizeof *grown);
        if (grown == NULL) return 0;
        i3->vars = grown;
    }
    v = &i3->vars[i3->n_vars++];
    memset(v, 0, sizeof *v);
    v->vr = (uint32_t)vr;
    v->first = (uint32_t)first;
    v->count = (uint32_t)count;
    v->causality = causality_of(causality);
    if (v->causality == CAUSALITY_INDEPENDENT && count != 1) v->causality = CAUSALITY_OTHER;
    snprintf(v->name, sizeof v->name, "%s", name);
    if (v->vr > i3->max_vr) i3->max_vr = v->vr;
    i3->n_elements += count;
    if (v->causality == CAUSALITY_INPUT) i3->core.n_kept += count;
    if (v->causality == CAUSALITY_INDEPENDENT) i3->has_independent = 1;
    if (strcmp(name, INTERNAL_STEP_NAME) == 0 && count == 1) i3->internal_step_vr = v->first;
    return 1;
}

/* The look-up by value reference and the input lists of a read table; 0 if not. */
static int index_table(Fmi3Instance *i3) {
    size_t i, k, n_in = i3->core.n_kept;
    i3->by_vr = calloc((size_t)i3->max_vr + 1, sizeof *i3->by_vr);
    i3->scratch_vr = calloc(i3->n_elements, sizeof *i3->scratch_vr);
    i3->input_vr = calloc(n_in + 1, sizeof *i3->input_vr);
    i3->core.kept = calloc(n_in + 1, sizeof(double));
    i3->cur_in = calloc(n_in + 1, sizeof(double));
    i3->ramp_in = calloc(n_in + 1, sizeof(double));
    if (i3->by_vr == NULL || i3->scratch_vr == NULL || i3->input_vr == NULL || i3->core.kept == NULL ||
        i3->cur_in == NULL || i3->ramp_in == NULL)
        return 0;
    for (i = 0, k = 0; i < i3->n_vars; i++) {
        uint32_t e;
        if (i3->by_vr[i3->vars[i].vr] != 0) {
            table_error(&i3->core, "two variables share a valueReference", "");
            return 0;
        }
        i3->by_vr[i3->vars[i].vr] = (uint32_t)i + 1;
        if (i3->vars[i].causality == CAUSALITY_INPUT)
            for (e = 0; e < i3->vars[i].count; e++) i3->input_vr[k++] = i3->vars[i].first + e;
    }
    return 1;
}

/* Read ``dir``/fmi3_variables.txt (the core's prepare); 0 after logging why not. */
static int read_table(FmuContext *c, const char *dir) {
    Fmi3Instance *i3 = I3(c);
    char path[4096], line[512];
    FILE *f;
    size_t cap = 0;
    if (snprintf(path, sizeof path, "%s/%s", dir, VARIABLE_TABLE) >= (int)sizeof path) {
        table_error(c, "the resource path is too long", "");
        return 0;
    }
    f = fopen(path, "r");
    if (f == NULL) {
        table_error(c, "cannot open the variable table ", path);
        return 0;
    }
    i3->internal_step_vr = UINT32_MAX;
    while (fgets(line, sizeof line, f) != NULL) {
        if (line[0] == '#' || line[0] == '\n' || line[0] == '\r') continue;
        if (!add_var(i3, line, &cap)) {
            fclose(f);
            return 0;
        }
    }
    fclose(f);
    if (i3->n_vars == 0) {
        table_error(c, "the variable table is empty", "");
        return 0;
    }
    return index_table(i3);
}

/* ------------------------------------------------------------------------------------------- */
/* Inquiry, life cycle.                                                                         */

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                           const fmi3String categories[]) {
    return (fmi3Status)cosim_set_debug_logging(C(instance), "fmi3SetDebugLogging", loggingOn ? 1 : 0, nCategories,
                                               categories);
}

static void log_to(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, const char *msg) {
    if (logger != NULL) logger(env, fmi3Error, "logStatusError", msg);
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    log_to(logMessage, instanceEnvironment, "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    log_to(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean visible,
    fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference requiredIntermediateVariables[], size_t nRequiredIntermediateVariables,
    fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
    fmi3IntermediateUpdateCallback intermediateUpdate) {
    Fmi3Instance proto;
    FmuContext *c;
    Fmi3Instance *i3;
    (void)visible, (void)earlyReturnAllowed; /* no early return: the request is legal and simply unused */
    (void)requiredIntermediateVariables, (void)nRequiredIntermediateVariables; /* every variable is available */
    if (eventModeUsed) {
        log_to(logMessage, instanceEnvironment,
               "fmi3InstantiateCoSimulation: eventModeUsed is true, but this FMU has no event mode "
               "(hasEventMode=\"false\")");
        return NULL;
    }
    memset(&proto, 0, sizeof proto);
    proto.core.layer = &FMI3;
    proto.core.logging_on = loggingOn ? 1 : 0;
    proto.env = instanceEnvironment;
    proto.logger = logMessage;
    proto.intermediate = intermediateUpdate;
    c = cosim_new(&proto.core, instanceName ? instanceName : "", instantiationToken ? instantiationToken : "");
    if (c == NULL) return NULL;
    i3 = I3(c);
    if (cosim_attach_model(c, resourcePath, "resourcePath", read_table)) {
        i3->snapshot = calloc(1, fmu_model_state_size(c->model) + 8);
        if (i3->snapshot != NULL) return c;
        cosim_emit(c, fmi2Error, "fmi3InstantiateCoSimulation: out of memory");
    }
    cosim_destroy(c);
    return NULL;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance) { cosim_destroy(C(instance)); }

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    FmuContext *c = C(instance);
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (!cosim_allowed(c, "fmi3EnterInitializationMode", COSIM_IN_INSTANTIATED)) return fmi3Error;
    if (cosim_set_start_time(c, "fmi3EnterInitializationMode", startTime) != fmi2OK) return fmi3Error;
    return (fmi3Status)cosim_enter_init(c);
}

/* The glue's current input values into ``out`` (core.n_kept). */
static fmi2Status read_inputs(Fmi3Instance *i3, double *out) {
    if (i3->core.n_kept == 0) return fmi2OK;
    return fmu_model_get_real(&i3->core, i3->core.model, i3->input_vr, i3->core.n_kept, out);
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    FmuContext *c = C(instance);
    fmi2Status s;
    if (!cosim_allowed(c, "fmi3ExitInitializationMode", COSIM_IN_INITIALIZATION)) return fmi3Error;
    s = cosim_exit_init(c);
    if (s <= fmi2Warning) read_inputs(I3(c), c->kept);
    return (fmi3Status)s;
}

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return (fmi3Status)cosim_unsupported(C(instance), "fmi3EnterEventMode",
                                         "this FMU has no event mode (hasEventMode=\"false\")");
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance) {
    return (fmi3Status)cosim_terminate(C(instance), "fmi3Terminate");
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)cosim_reset(C(instance)); }

/* ------------------------------------------------------------------------------------------- */
/* Variables: Float64 scalars and arrays over the glue's value references.                      */

/* The glue's value references of ``vr`` (nvr variables that exist, at most n_elements elements) into
 * scratch_vr; their number. */
static size_t expand(Fmi3Instance *i3, const fmi3ValueReference vr[], size_t nvr) {
    size_t i, n = 0;
    for (i = 0; i < nvr; i++) {
        const Var *v = var_of(i3, vr[i]);
        uint32_t e;
        for (e = 0; e < v->count; e++) i3->scratch_vr[n++] = v->first + e;
    }
    return n;
}

/* The number of values of ``vr`` (each must exist); (size_t)-1 after logging (latched for a setter). */
static size_t count_values(Fmi3Instance *i3, const char *fn, int setter, const fmi3ValueReference vr[], size_t nvr,
                           size_t nValues) {
    FmuContext *c = &i3->core;
    size_t i, n = 0;
    for (i = 0; i < nvr; i++) {
        const Var *v = var_of(i3, vr[i]);
        if (v == NULL) {
            if (setter)
                fmu_fail(c, "%s: valueReference %lu does not exist (not a Float64 variable of this FMU)", fn,
                         (unsigned long)vr[i]);
            else
                fmu_log(c, fmi2Error, "%s: valueReference %lu does not exist (not a Float64 variable of this FMU)",
                        fn, (unsigned long)vr[i]);
            return (size_t)-1;
        }
        n += v->count;
    }
    if (n != nValues) {
        if (setter)
            fmu_fail(c, "%s: nValues = %lu, but the %lu valueReferences hold %lu values", fn, (unsigned long)nValues,
                     (unsigned long)nvr, (unsigned long)n);
        else
            fmu_log(c, fmi2Error, "%s: nValues = %lu, but the %lu valueReferences hold %lu values", fn,
                    (unsigned long)nValues, (unsigned long)nvr, (unsigned long)n);
        return (size_t)-1;
    }
    return n;
}

/* fmi3GetFloat64 of references repeated past the scratch, or with time: one variable at a time. */
static fmi2Status get_one_by_one(Fmi3Instance *i3, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[]) {
    FmuContext *c = &i3->core;
    fmi2Status s = fmi2OK;
    size_t i, done = 0;
    for (i = 0; i < nvr; i++) {
        size_t m;
        fmi2Status si;
        if (var_of(i3, vr[i])->causality == CAUSALITY_INDEPENDENT) {
            values[done++] = c->busy ? i3->update_time : c->time;
            continue;
        }
        m = expand(i3, &vr[i], 1);
        si = fmu_model_get_real(c, c->model, i3->scratch_vr, m, values + done);
        if (si > s) s = si;
        done += m;
    }
    return s;
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    FmuContext *c = C(instance);
    Fmi3Instance *i3 = I3(instance);
    size_t n, i;
    if (c == NULL) return fmi3Error;
    if (c->busy ? c->error : !cosim_allowed(c, "fmi3GetFloat64", COSIM_GETTERS)) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    if (valueReferences == NULL || values == NULL) {
        fmu_log(c, fmi2Error, "fmi3GetFloat64: %lu values but no array", (unsigned long)nValueReferences);
        return fmi3Error;
    }
    n = count_values(i3, "fmi3GetFloat64", 0, valueReferences, nValueReferences, nValues);
    if (n == (size_t)-1) return fmi3Error;
    if (i3->has_independent)
        for (i = 0; i < nValueReferences; i++)
            if (var_of(i3, valueReferences[i])->causality == CAUSALITY_INDEPENDENT) n = i3->n_elements + 1;
    if (n <= i3->n_elements) /* one call to the glue */
        return (fmi3Status)cosim_settle(c, fmu_model_get_real(c, c->model, i3->scratch_vr,
                                                              expand(i3, valueReferences, nValueReferences), values));
    return (fmi3Status)cosim_settle(c, get_one_by_one(i3, valueReferences, nValueReferences, values));
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                      size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    FmuContext *c = C(instance);
    fmi2Status s = fmi2OK;
    size_t i, done;
    if (!cosim_allowed(c, "fmi3SetFloat64", COSIM_SETTERS)) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    if (valueReferences == NULL || values == NULL)
        return (fmi3Status)fmu_fail(c, "fmi3SetFloat64: %lu values but no array", (unsigned long)nValueReferences);
    if (count_values(I3(c), "fmi3SetFloat64", 1, valueReferences, nValueReferences, nValues) == (size_t)-1)
        return fmi3Error;
    for (i = 0, done = 0; i < nValueReferences && !c->error; i++) {
        const Var *v = var_of(I3(c), valueReferences[i]);
        uint32_t e;
        if (v->causality == CAUSALITY_INDEPENDENT)
            return (fmi3Status)fmu_fail(c, "fmi3SetFloat64: %s cannot be set (the independent variable)", v->name);
        for (e = 0; e < v->count && !c->error; e++) {
            fmi2Status si = fmu_model_set_real(c, c->model, v->first + e, values[done + e]);
            if (si > s) s = si;
        }
        done += v->count;
    }
    return (fmi3Status)cosim_settle(c, s);
}

/* The other types: zeros out, Error. */
static fmi3Status not_float64(fmi3Instance instance, const char *fn, int setter, const fmi3ValueReference vr[],
                              size_t nvr) {
    return (fmi3Status)cosim_not_of_type(C(instance), fn, setter, vr, nvr, "Float64");
}

#define GETTER(Type, CType, zero)                                                                               \
    FMI3_Export fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                                         size_t nValueReferences, CType values[], size_t nValues) {            \
        size_t i;                                                                                               \
        for (i = 0; values != NULL && i < nValues; i++) values[i] = zero;                                       \
        return not_float64(instance, "fmi3Get" #Type, 0, valueReferences, nValueReferences);                   \
    }
#define SETTER(Type, CType)                                                                                     \
    FMI3_Export fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                                         size_t nValueReferences, const CType values[], size_t nValues) {      \
        (void)values, (void)nValues;                                                                            \
        return not_float64(instance, "fmi3Set" #Type, 1, valueReferences, nValueReferences);                   \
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
    return not_float64(instance, "fmi3GetBinary", 0, valueReferences, nValueReferences);
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                     size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                                     size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return not_float64(instance, "fmi3SetBinary", 1, valueReferences, nValueReferences);
}

/* ------------------------------------------------------------------------------------------- */
/* Not provided.                                                                                */

static fmi3Status unsupported(fmi3Instance instance, const char *fn, const char *why) {
    return (fmi3Status)cosim_unsupported(C(instance), fn, why);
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

/* How the step [t, t1] is cut (see the header): the number of update points; *grid the run time's grid
 * they are on (NaN: equal steps of (t1 - t)/n), *dt the internal step. */
static int64_t update_points(Fmi3Instance *i3, double t, double t1, double *grid_out, double *dt_out) {
    FmuContext *c = &i3->core;
    double dt = NAN, span = t1 - t, q, grid;
    if (i3->internal_step_vr != UINT32_MAX) {
        fmi2ValueReference vr = i3->internal_step_vr;
        if (fmu_model_get_real(c, c->model, &vr, 1, &dt) != fmi2OK) dt = NAN;
    }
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
    *grid_out = grid;
    *dt_out = dt;
    return (int64_t)q;
}

/* The inputs at update point i of n (t_i) on the model's own ramp (w0 + wdot·i·hs), the target at the end. */
static fmi2Status ramp_inputs(Fmi3Instance *i3, int64_t i, int64_t n, double t, double t_i, double span, double hs,
                              double grid) {
    FmuContext *c = &i3->core;
    fmi2Status s = fmi2OK;
    size_t k;
    for (k = 0; k < c->n_kept; k++) {
        double w0 = c->kept[k], w1 = i3->cur_in[k], w;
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
        i3->ramp_in[k] = w;
        s = fmu_model_set_real(c, c->model, i3->input_vr[k], w);
        if (s > fmi2Warning || c->error) break;
    }
    return s;
}

/* The step [t, t + h] cut into the internal steps, the callback after each (see the header). */
static fmi2Status step_with_updates(Fmi3Instance *i3, double t, double h) {
    FmuContext *c = &i3->core;
    double t1 = t + h, span = t1 - t, grid, dt, hs, t_prev = t;
    int64_t n = update_points(i3, t, t1, &grid, &dt), i;
    fmi2Status s = fmi2OK;
    hs = span / (double)n;
    if (read_inputs(i3, i3->cur_in) != fmi2OK) return cosim_settle(c, fmi2Error);
    fmu_model_state_save(c->model, i3->snapshot);
    for (i = 1; i <= n; i++) {
        double t_i = i == n ? t1 : isnan(grid) ? t + (double)i * hs : grid + (double)i * dt;
        fmi3Boolean early = fmi3False;
        fmi3Float64 early_time = t_i;
        if (n > 1) {
            s = ramp_inputs(i3, i, n, t, t_i, span, hs, grid);
            if (s > fmi2Warning || c->error) break;
        }
        s = fmu_model_do_step(c, c->model, t_prev, t_i - t_prev);
        if (s > fmi2Warning || c->error) break;
        c->busy = 1;
        i3->update_time = t_i;
        i3->intermediate(i3->env, t_i, fmi3False, fmi3True, fmi3True, fmi3False, &early, &early_time);
        c->busy = 0;
        t_prev = t_i;
    }
    if (c->error) return fmi2Error;
    if (s > fmi2Warning) { /* back at t, as one call leaves it */
        char bt[32];
        fmu_model_state_restore(c, c->model, i3->snapshot);
        fmu_log(c, s, "fmi3DoStep: internal step %ld of %ld failed; the FMU is back at t = %s s", (long)i, (long)n,
                fmu_repr_double(t, bt, sizeof bt));
    }
    return cosim_settle(c, s);
}

/* The core's stepper: the model's step (cut for the intermediate updates), then the inputs kept. */
static fmi2Status step(FmuContext *c, double t, double h) {
    Fmi3Instance *i3 = I3(c);
    fmi2Status s = i3->intermediate != NULL ? step_with_updates(i3, t, h)
                                            : cosim_settle(c, fmu_model_do_step(c, c->model, t, h));
    if (s <= fmi2Warning) read_inputs(i3, c->kept);
    return s;
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                                  fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    FmuContext *c = C(instance);
    fmi3Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (c == NULL) return fmi3Error;
    s = (fmi3Status)cosim_do_step(c, "fmi3DoStep", currentCommunicationPoint, communicationStepSize, step);
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = c->time;
    return s;
}

/* ------------------------------------------------------------------------------------------- */
/* FMU states (cosim_state.c; the inputs at the FMU's time kept in them).                        */

FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return (fmi3Status)cosim_get_state(C(instance), "fmi3GetFMUState", FMUState);
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return (fmi3Status)cosim_set_state(C(instance), "fmi3SetFMUState", FMUState);
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return (fmi3Status)cosim_free_state(C(instance), "fmi3FreeFMUState", FMUState);
}

FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    return (fmi3Status)cosim_serialized_size(C(instance), "fmi3SerializedFMUStateSize", FMUState, size);
}

FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                             size_t size) {
    return (fmi3Status)cosim_serialize(C(instance), "fmi3SerializeFMUState", FMUState, serializedState, size);
}

FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *FMUState) {
    return (fmi3Status)cosim_deserialize(C(instance), "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/*
 * The generic FMI 2.0 Co-Simulation layer of the C run time: every fmi2* function of the standard.
 *
 * Split between this file and a model's glue (the hooks are declared in fmu_model.h):
 *   fmi2_cs.c (generic, shared by the gearbox FMU and the companion FMUs)
 *     - the instance: the master's callbacks (all memory through allocateMemory/freeMemory, calloc/free
 *       when the master gives none), its name, the GUID given by the master, the resource folder
 *       decoded from fmuResourceLocation (file URIs, percent-encoding, plain paths);
 *     - the state machine: phases instantiated -> initialization -> stepping -> terminated, each call
 *       checked against the phases it is allowed in (a wrong phase: fmi2Error, not latched);
 *     - the latched error state: after fmu_fail every call but fmi2Reset, fmi2FreeInstance,
 *       fmi2SetFMUstate (and fmi2FreeFMUstate, which only frees) answers fmi2Error with
 *       "<call> refused: the instance is in the error state; call fmi2Reset";
 *     - logging: the message is passed to the logger as its format with '%' doubled (loggers that
 *       cannot read C varargs, e.g. fmpy's ctypes callback, see only the format); categories
 *       logStatusWarning/Discard/Error/Fatal and logAll; non-OK messages always, OK ones only with
 *       loggingOn (and logAll among the selected categories, if any were selected);
 *     - the communication time: startTime (finite, >= 0), fmi2DoStep's checks (h finite and > 0,
 *       t equal to the FMU's time within 1e-9·max(1, |t|)), fmi2LastSuccessfulTime, fmi2DoStepStatus;
 *     - FMU states: a state is its own serialized form (below), so get/set/serialize/deserialize
 *       share one validation; the model's part is opaque bytes of fmu_model_state_size;
 *     - the non-Real getters/setters (Error: the run time's FMUs have only Real variables),
 *       fmi2GetDirectionalDerivative, fmi2SetRealInputDerivatives, fmi2GetRealOutputDerivatives,
 *       fmi2CancelStep (Error: not provided) and the status inquiries.
 *   the glue (b2b_fmu.c for the gearbox)
 *     - the model: loading it from the resource folder, the GUID check, the variables (values,
 *       ranges, messages), provisional outputs, initialization, the step, its part of a state.
 *
 * Serialized FMU state (native byte order, 8-byte aligned fields; version 1):
 *   0  magic "B2BFMUST" (8 bytes)
 *   8  uint32 version (1), uint32 G = bytes of the GUID
 *   16 uint64 total size (bytes, the checksum included)
 *   24 the GUID (G bytes, no NUL), zero-padded to 8
 *   .. int32 phase, int32 error flag, int32 last fmi2DoStep status, uint32 L = bytes of the error message
 *   .. float64 start time, float64 FMU time (the last successful time)
 *   .. the error message (L bytes, no NUL), zero-padded to 8
 *   .. uint64 K = bytes of the model's part, then the model's part, zero-padded to 8
 *   end-8 uint64 FNV-1a (64-bit) of every byte before it (the same hash as the data image's)
 *
 * No global is ever written: instances are independent, and calls may come from any thread (one
 * thread per instance at a time).
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_model.h"

#define FMU_STATE_MAGIC "B2BFMUST"
#define FMU_STATE_VERSION 1u
#define FMU_STATE_TAG 0x42324246534d5531ull /* an in-memory state of this layer */
#define MAX_MESSAGE 2048
#define MAX_ERROR 1024

/* Phases as a bit mask for the allowed-in checks. */
#define IN_INSTANTIATED (1u << FMU_INSTANTIATED)
#define IN_INITIALIZATION (1u << FMU_INITIALIZATION)
#define IN_STEPPING (1u << FMU_STEPPING)
#define IN_TERMINATED (1u << FMU_TERMINATED)
#define IN_ANY (IN_INSTANTIATED | IN_INITIALIZATION | IN_STEPPING | IN_TERMINATED)

/* The log categories (fmi2SetDebugLogging); their bit in FmuContext.categories. */
static const char *const CATEGORIES[] = {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                         "logStatusFatal", "logAll"};
#define N_CATEGORIES 5
#define CATEGORY_ALL 4

struct FmuContext {
    fmi2CallbackFunctions cb;
    char *name;
    char *guid;
    int logging_on;
    unsigned categories; /* bit i: CATEGORIES[i] selected; 0: all */
    FmuPhase phase;
    int error;
    char error_msg[MAX_ERROR];
    double start_time;
    double time; /* the FMU's time: the last successful communication point */
    fmi2Status last_step_status;
    void *model;
};

typedef struct {
    uint64_t tag; /* FMU_STATE_TAG while alive */
    uint64_t size; /* bytes of data */
    unsigned char data[];
} FmuState;

/* ------------------------------------------------------------------------------------------- */
/* Memory, strings.                                                                             */

static void *cb_alloc(const fmi2CallbackFunctions *cb, size_t bytes) {
    if (bytes == 0) bytes = 1;
    if (cb->allocateMemory != NULL) return cb->allocateMemory(1, bytes);
    return calloc(1, bytes);
}

static void cb_free(const fmi2CallbackFunctions *cb, void *p) {
    if (p == NULL) return;
    if (cb->freeMemory != NULL)
        cb->freeMemory(p);
    else
        free(p);
}

void *fmu_alloc(FmuContext *c, size_t bytes) {
    void *p = cb_alloc(&c->cb, bytes);
    if (p != NULL) memset(p, 0, bytes); /* a master's allocateMemory may not zero (the standard says it does) */
    return p;
}

void fmu_free(FmuContext *c, void *p) { cb_free(&c->cb, p); }

static char *cb_strdup(const fmi2CallbackFunctions *cb, const char *s, size_t n) {
    char *out = cb_alloc(cb, n + 1);
    if (out != NULL) {
        memcpy(out, s, n);
        out[n] = '\0';
    }
    return out;
}

/* ------------------------------------------------------------------------------------------- */
/* Logging and the error state.                                                                 */

static const char *category_of(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return CATEGORIES[0];
    case fmi2Discard: return CATEGORIES[1];
    case fmi2Error: return CATEGORIES[2];
    case fmi2Fatal: return CATEGORIES[3];
    default: return CATEGORIES[CATEGORY_ALL];
    }
}

/* Hand ``msg`` to the logger as the format, '%' doubled. */
static void log_raw(const fmi2CallbackFunctions *cb, const char *name, fmi2Status status, const char *msg) {
    char fmt[2 * MAX_MESSAGE + 1];
    size_t o = 0;
    if (cb->logger == NULL) return;
    for (; *msg && o + 2 < sizeof fmt; msg++) {
        fmt[o++] = *msg;
        if (*msg == '%') fmt[o++] = '%';
    }
    fmt[o] = '\0';
    cb->logger(cb->componentEnvironment, name ? name : "", status, category_of(status), fmt);
}

static int quiet(const FmuContext *c, fmi2Status status) {
    if (status != fmi2OK && status != fmi2Pending) return 0;
    if (!c->logging_on) return 1;
    return c->categories != 0 && !(c->categories & (1u << CATEGORY_ALL));
}

static void vlog(FmuContext *c, fmi2Status status, const char *fmt, va_list ap) {
    char msg[MAX_MESSAGE];
    if (quiet(c, status)) return;
    vsnprintf(msg, sizeof msg, fmt, ap);
    log_raw(&c->cb, c->name, status, msg);
}

void fmu_log(FmuContext *c, fmi2Status status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vlog(c, status, fmt, ap);
    va_end(ap);
}

fmi2Status fmu_fail(FmuContext *c, const char *fmt, ...) {
    char msg[MAX_MESSAGE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    log_raw(&c->cb, c->name, fmi2Error, msg);
    if (!c->error) {
        c->error = 1;
        size_t n = strlen(msg);
        if (n >= sizeof c->error_msg) n = sizeof c->error_msg - 1;
        memcpy(c->error_msg, msg, n);
        c->error_msg[n] = '\0';
    }
    return fmi2Error;
}

int fmu_in_error(const FmuContext *c) { return c->error; }
FmuPhase fmu_phase(const FmuContext *c) { return c->phase; }

static const char *phase_name(FmuPhase p) {
    switch (p) {
    case FMU_INSTANTIATED: return "the instantiated state";
    case FMU_INITIALIZATION: return "initialization mode";
    case FMU_STEPPING: return "step mode";
    default: return "the terminated state";
    }
}

/* May ``fn`` run now? Logs why not (an error state refuses; a wrong phase is an error, not latched). */
static int allowed(FmuContext *c, const char *fn, unsigned phases) {
    if (c == NULL) return 0;
    if (c->error) {
        fmu_log(c, fmi2Error, "%s refused: the instance is in the error state; call fmi2Reset", fn);
        return 0;
    }
    if (!(phases & (1u << c->phase))) {
        fmu_log(c, fmi2Error, "%s must not be called in %s", fn, phase_name(c->phase));
        return 0;
    }
    return 1;
}

/* The status of a call whose hooks answered ``s``: Error whenever the error state is latched. */
static fmi2Status settle(const FmuContext *c, fmi2Status s) { return c->error ? fmi2Error : s; }

/* ------------------------------------------------------------------------------------------- */
/* The resource folder from fmuResourceLocation.                                                */

/* The resource folder of fmuResourceLocation (fmu_resource_path: a file URI percent-decoded, a plain path as it
 * is, trailing separators dropped). Allocated through the callbacks; NULL if empty. */
static char *resource_dir(const fmi2CallbackFunctions *cb, const char *uri) {
    char *out;
    if (uri == NULL || *uri == '\0') return NULL;
    out = cb_alloc(cb, strlen(uri) + 3);
    if (out == NULL) return NULL;
    if (fmu_resource_path(uri, out) == 0) {
        cb_free(cb, out);
        return NULL;
    }
    return out;
}

/* ------------------------------------------------------------------------------------------- */
/* Inquiry, life cycle.                                                                         */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]) {
    FmuContext *c = (FmuContext *)comp;
    unsigned mask = 0;
    size_t i;
    if (!allowed(c, "fmi2SetDebugLogging", IN_ANY)) return fmi2Error;
    if (nCategories > 0 && categories == NULL) {
        fmu_log(c, fmi2Error, "fmi2SetDebugLogging: %lu categories but no array", (unsigned long)nCategories);
        return fmi2Error;
    }
    for (i = 0; i < nCategories; i++) {
        int k, found = -1;
        for (k = 0; k < N_CATEGORIES; k++)
            if (categories[i] != NULL && strcmp(categories[i], CATEGORIES[k]) == 0) found = k;
        if (found < 0) {
            fmu_log(c, fmi2Error,
                    "fmi2SetDebugLogging: unknown log category '%s'; this FMU has logAll, logStatusDiscard, "
                    "logStatusError, logStatusFatal, logStatusWarning",
                    categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        mask |= 1u << found;
    }
    c->logging_on = loggingOn != fmi2False;
    c->categories = mask;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackFunctions cb;
    FmuContext *c;
    char *res;
    const char *name = instanceName ? instanceName : "";
    (void)visible;
    memset(&cb, 0, sizeof cb);
    if (functions != NULL) cb = *functions;
    if (fmuType != fmi2CoSimulation) {
        log_raw(&cb, name, fmi2Error, "fmi2Instantiate: this FMU supports Co-Simulation only");
        return NULL;
    }
    c = cb_alloc(&cb, sizeof *c);
    if (c == NULL) {
        log_raw(&cb, name, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memset(c, 0, sizeof *c);
    c->cb = cb;
    c->logging_on = loggingOn != fmi2False;
    c->phase = FMU_INSTANTIATED;
    c->last_step_status = fmi2OK;
    c->name = cb_strdup(&cb, name, strlen(name));
    c->guid = cb_strdup(&cb, fmuGUID ? fmuGUID : "", strlen(fmuGUID ? fmuGUID : ""));
    res = resource_dir(&cb, fmuResourceLocation);
    if (c->name == NULL || c->guid == NULL) {
        log_raw(&cb, name, fmi2Error, "fmi2Instantiate: out of memory");
    } else if (res == NULL) {
        log_raw(&cb, name, fmi2Error, "fmi2Instantiate: no fmuResourceLocation given (the FMU's resources folder)");
    } else {
        c->model = fmu_model_instantiate(c, c->guid, res);
    }
    cb_free(&cb, res);
    if (c->model == NULL) {
        cb_free(&cb, c->name);
        cb_free(&cb, c->guid);
        cb_free(&cb, c);
        return NULL;
    }
    return c;
}

FMI2_Export void fmi2FreeInstance(fmi2Component comp) {
    FmuContext *c = (FmuContext *)comp;
    fmi2CallbackFunctions cb;
    if (c == NULL) return;
    cb = c->cb;
    if (c->model != NULL) fmu_model_free(c, c->model);
    cb_free(&cb, c->name);
    cb_free(&cb, c->guid);
    cb_free(&cb, c);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    FmuContext *c = (FmuContext *)comp;
    char b[32];
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (!allowed(c, "fmi2SetupExperiment", IN_INSTANTIATED)) return fmi2Error;
    if (!(isfinite(startTime) && startTime >= 0.0))
        return fmu_fail(c, "fmi2SetupExperiment: startTime = %s s must be finite and >= 0",
                        fmu_repr_double(startTime, b, sizeof b));
    c->start_time = startTime;
    c->time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    FmuContext *c = (FmuContext *)comp;
    fmi2Status s;
    if (!allowed(c, "fmi2EnterInitializationMode", IN_INSTANTIATED)) return fmi2Error;
    c->phase = FMU_INITIALIZATION;
    s = settle(c, fmu_model_enter_init(c, c->model, c->start_time));
    return s;
}

double fmu_start_time(const FmuContext *c) { return c->start_time; }

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    FmuContext *c = (FmuContext *)comp;
    fmi2Status s;
    if (!allowed(c, "fmi2ExitInitializationMode", IN_INITIALIZATION)) return fmi2Error;
    s = settle(c, fmu_model_exit_init(c, c->model, c->start_time));
    if (s <= fmi2Warning) {
        c->phase = FMU_STEPPING;
        c->time = c->start_time;
    }
    return s;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component comp) {
    FmuContext *c = (FmuContext *)comp;
    /* any phase: masters end an instance whose initialization failed or never ran the same way (the
     * former Python slave allowed it too) */
    if (!allowed(c, "fmi2Terminate", IN_ANY)) return fmi2Error;
    c->phase = FMU_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component comp) {
    FmuContext *c = (FmuContext *)comp;
    fmi2Status s;
    if (c == NULL) return fmi2Error;
    c->error = 0;
    c->error_msg[0] = '\0';
    c->phase = FMU_INSTANTIATED;
    c->start_time = 0.0;
    c->time = 0.0;
    c->last_step_status = fmi2OK;
    s = fmu_model_reset(c, c->model);
    return settle(c, s);
}

/* ------------------------------------------------------------------------------------------- */
/* Variables.                                                                                   */

#define GETTERS (IN_INSTANTIATED | IN_INITIALIZATION | IN_STEPPING | IN_TERMINATED)
#define SETTERS (IN_INSTANTIATED | IN_INITIALIZATION | IN_STEPPING)

FMI2_Export fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    FmuContext *c = (FmuContext *)comp;
    fmi2Status s = fmi2OK;
    size_t i;
    if (!allowed(c, "fmi2SetReal", SETTERS)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) return fmu_fail(c, "fmi2SetReal: %lu values but no array", (unsigned long)nvr);
    for (i = 0; i < nvr && !c->error; i++) {
        fmi2Status si = fmu_model_set_real(c, c->model, vr[i], value[i]);
        if (si > s) s = si;
    }
    return settle(c, s);
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    FmuContext *c = (FmuContext *)comp;
    if (!allowed(c, "fmi2GetReal", GETTERS)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) {
        fmu_log(c, fmi2Error, "fmi2GetReal: %lu values but no array", (unsigned long)nvr);
        return fmi2Error;
    }
    return settle(c, fmu_model_get_real(c, c->model, vr, nvr, value));
}

/* "[1, 2, 3]" (at most the first 16) */
static void vr_list(const fmi2ValueReference vr[], size_t nvr, char *buf, size_t size) {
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

static fmi2Status non_real(FmuContext *c, const char *fn, int setter, const fmi2ValueReference vr[], size_t nvr) {
    char list[256];
    if (!allowed(c, fn, setter ? SETTERS : GETTERS)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    vr_list(vr, nvr, list, sizeof list);
    if (setter) return fmu_fail(c, "%s: this FMU has only Real variables (valueReferences %s)", fn, list);
    fmu_log(c, fmi2Error, "%s: this FMU has only Real variables (valueReferences %s)", fn, list);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[]) {
    size_t i;
    for (i = 0; value != NULL && i < nvr; i++) value[i] = 0;
    return non_real((FmuContext *)c, "fmi2GetInteger", 0, vr, nvr);
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[]) {
    size_t i;
    for (i = 0; value != NULL && i < nvr; i++) value[i] = fmi2False;
    return non_real((FmuContext *)c, "fmi2GetBoolean", 0, vr, nvr);
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[]) {
    size_t i;
    for (i = 0; value != NULL && i < nvr; i++) value[i] = "";
    return non_real((FmuContext *)c, "fmi2GetString", 0, vr, nvr);
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[]) {
    (void)value;
    return non_real((FmuContext *)c, "fmi2SetInteger", 1, vr, nvr);
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[]) {
    (void)value;
    return non_real((FmuContext *)c, "fmi2SetBoolean", 1, vr, nvr);
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[]) {
    (void)value;
    return non_real((FmuContext *)c, "fmi2SetString", 1, vr, nvr);
}

/* ------------------------------------------------------------------------------------------- */
/* Not provided.                                                                                */

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    FmuContext *c = (FmuContext *)comp;
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    if (!allowed(c, "fmi2GetDirectionalDerivative", IN_ANY)) return fmi2Error;
    fmu_log(c, fmi2Error, "fmi2GetDirectionalDerivative: providesDirectionalDerivative is false for this FMU");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    FmuContext *c = (FmuContext *)comp;
    (void)vr, (void)nvr, (void)order, (void)value;
    if (!allowed(c, "fmi2SetRealInputDerivatives", IN_ANY)) return fmi2Error;
    fmu_log(c, fmi2Error, "fmi2SetRealInputDerivatives: canInterpolateInputs is false for this FMU");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    FmuContext *c = (FmuContext *)comp;
    (void)vr, (void)nvr, (void)order, (void)value;
    if (!allowed(c, "fmi2GetRealOutputDerivatives", IN_ANY)) return fmi2Error;
    fmu_log(c, fmi2Error, "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0 for this FMU");
    return fmi2Error;
}

/* ------------------------------------------------------------------------------------------- */
/* Stepping and status.                                                                         */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    FmuContext *c = (FmuContext *)comp;
    char bt[32], bh[32];
    fmi2Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c == NULL) return fmi2Error;
    if (c->error) {
        allowed(c, "fmi2DoStep", IN_ANY); /* logs the refusal */
        return fmi2Error;
    }
    if (c->phase == FMU_INSTANTIATED || c->phase == FMU_INITIALIZATION)
        return fmu_fail(c, "fmi2DoStep called before fmi2ExitInitializationMode");
    if (!allowed(c, "fmi2DoStep", IN_STEPPING)) return fmi2Error;
    if (!(isfinite(h) && h > 0.0))
        return fmu_fail(c,
                        "fmi2DoStep: communication step size h = %s s must be finite and > 0 (allowed range (0, inf) "
                        "s); step refused",
                        fmu_repr_double(h, bh, sizeof bh));
    if (!(fabs(c->time - t) <= 1e-9 * fmax(1.0, fabs(t))))
        return fmu_fail(c, "fmi2DoStep: currentCommunicationPoint = %s s does not match the FMU's time %s s",
                        fmu_repr_double(t, bt, sizeof bt), fmu_repr_double(c->time, bh, sizeof bh));
    s = settle(c, fmu_model_do_step(c, c->model, t, h));
    if (s <= fmi2Warning) c->time = t + h;
    c->last_step_status = s;
    return s;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component comp) {
    FmuContext *c = (FmuContext *)comp;
    if (!allowed(c, "fmi2CancelStep", IN_ANY)) return fmi2Error;
    fmu_log(c, fmi2Error, "fmi2CancelStep: fmi2DoStep is synchronous here (it never returns fmi2Pending)");
    return fmi2Error;
}

static fmi2Status not_provided(FmuContext *c, const char *fn, fmi2StatusKind s) {
    fmu_log(c, fmi2Error, "%s: status kind %d is not provided", fn, (int)s);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    FmuContext *c = (FmuContext *)comp;
    if (!allowed(c, "fmi2GetStatus", IN_ANY)) return fmi2Error;
    if (s == fmi2DoStepStatus && value != NULL) {
        *value = c->last_step_status;
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetStatus", s);
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    FmuContext *c = (FmuContext *)comp;
    if (!allowed(c, "fmi2GetRealStatus", IN_ANY)) return fmi2Error;
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = c->time;
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetRealStatus", s);
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    FmuContext *c = (FmuContext *)comp;
    (void)value;
    if (!allowed(c, "fmi2GetIntegerStatus", IN_ANY)) return fmi2Error;
    return not_provided(c, "fmi2GetIntegerStatus", s);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    FmuContext *c = (FmuContext *)comp;
    if (!allowed(c, "fmi2GetBooleanStatus", IN_ANY)) return fmi2Error;
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False; /* the slave never ends the simulation by itself */
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetBooleanStatus", s);
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    FmuContext *c = (FmuContext *)comp;
    (void)value;
    if (!allowed(c, "fmi2GetStringStatus", IN_ANY)) return fmi2Error;
    return not_provided(c, "fmi2GetStringStatus", s);
}

/* ------------------------------------------------------------------------------------------- */
/* FMU states.                                                                                  */

#define PAD8(n) (((n) + 7u) & ~(size_t)7u)
#define HEAD_BYTES 24u

static size_t msg_len(const FmuContext *c) { return c->error ? strlen(c->error_msg) : 0; }

static size_t state_bytes(const FmuContext *c) {
    return HEAD_BYTES + PAD8(strlen(c->guid)) + 16 + 16 + PAD8(msg_len(c)) + 8 + PAD8(fmu_model_state_size(c->model)) +
           8;
}

static void put(unsigned char **p, const void *v, size_t n) {
    memcpy(*p, v, n);
    *p += n;
}

/* The instance as a serialized state into ``out`` (state_bytes(c) bytes, zeroed). */
static void save(const FmuContext *c, unsigned char *out, size_t size) {
    unsigned char *p = out;
    uint32_t version = FMU_STATE_VERSION, g = (uint32_t)strlen(c->guid), l = (uint32_t)msg_len(c);
    uint64_t total = size, k = fmu_model_state_size(c->model), sum;
    int32_t phase = (int32_t)c->phase, error = c->error, last = (int32_t)c->last_step_status;
    put(&p, FMU_STATE_MAGIC, 8);
    put(&p, &version, 4);
    put(&p, &g, 4);
    put(&p, &total, 8);
    put(&p, c->guid, g);
    p = out + HEAD_BYTES + PAD8(g);
    put(&p, &phase, 4);
    put(&p, &error, 4);
    put(&p, &last, 4);
    put(&p, &l, 4);
    put(&p, &c->start_time, 8);
    put(&p, &c->time, 8);
    put(&p, c->error_msg, l);
    p += PAD8(l) - l;
    put(&p, &k, 8);
    fmu_model_state_save(c->model, p);
    p += PAD8(k);
    sum = fmu_fnv1a(out, (size_t)(p - out));
    put(&p, &sum, 8);
}

/* Is ``data`` (``size`` bytes) a usable serialized state for ``c``? Latches the error (named after
 * ``fn``) if not. */
static int check(FmuContext *c, const char *fn, const unsigned char *data, size_t size) {
    uint32_t version, g, l;
    uint64_t total, sum, k;
    int32_t phase;
    size_t off;
    if (data == NULL || size < HEAD_BYTES + 8 || memcmp(data, FMU_STATE_MAGIC, 8) != 0) {
        fmu_fail(c, "%s: not a serialized FMU state of this FMU (%lu bytes, no B2BFMUST header)", fn,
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
    if (g != strlen(c->guid) || HEAD_BYTES + (size_t)g > size || memcmp(data + HEAD_BYTES, c->guid, g) != 0) {
        char other[128];
        size_t n = g < size - HEAD_BYTES ? g : size - HEAD_BYTES;
        if (n > sizeof other - 1) n = sizeof other - 1;
        memcpy(other, data + HEAD_BYTES, n);
        other[n] = '\0';
        fmu_fail(c, "%s: the state was saved by another model (GUID %s, this FMU %s)", fn, other, c->guid);
        return 0;
    }
    off = HEAD_BYTES + PAD8(g);
    if (off + 40 > size) goto bad;
    memcpy(&phase, data + off, 4);
    memcpy(&l, data + off + 12, 4);
    if (phase < FMU_INSTANTIATED || phase > FMU_TERMINATED || l >= MAX_ERROR) goto bad;
    off += 32 + PAD8(l);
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

/* Restore a checked state. */
static fmi2Status restore(FmuContext *c, const unsigned char *data) {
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
    c->last_step_status = (fmi2Status)last;
    p += 32 + PAD8(l) + 8;
    return settle(c, fmu_model_state_restore(c, c->model, p));
}

static FmuState *as_state(fmi2FMUstate s) {
    FmuState *st = (FmuState *)s;
    return st != NULL && st->tag == FMU_STATE_TAG ? st : NULL;
}

/* A state of ``size`` bytes: ``*slot``'s if it has that size, else a new one (the old one freed). */
static FmuState *state_of_size(FmuContext *c, fmi2FMUstate *slot, size_t size) {
    FmuState *st = as_state(*slot);
    if (st != NULL && st->size == size) return st;
    if (st != NULL) {
        st->tag = 0;
        cb_free(&c->cb, st);
    }
    *slot = NULL;
    st = cb_alloc(&c->cb, sizeof(FmuState) + size);
    if (st == NULL) return NULL;
    memset(st, 0, sizeof(FmuState) + size);
    st->tag = FMU_STATE_TAG;
    st->size = size;
    *slot = st;
    return st;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    FmuContext *c = (FmuContext *)comp;
    FmuState *st;
    size_t size;
    if (!allowed(c, "fmi2GetFMUstate", IN_ANY)) return fmi2Error;
    if (FMUstate == NULL) {
        fmu_log(c, fmi2Error, "fmi2GetFMUstate: FMUstate is NULL");
        return fmi2Error;
    }
    size = state_bytes(c);
    st = state_of_size(c, FMUstate, size);
    if (st == NULL) return fmu_fail(c, "fmi2GetFMUstate: out of memory (%lu bytes)", (unsigned long)size);
    memset(st->data, 0, size);
    save(c, st->data, size);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    FmuContext *c = (FmuContext *)comp; /* allowed in the error state: the standard's way back */
    FmuState *st = as_state(FMUstate);
    if (c == NULL) return fmi2Error;
    if (st == NULL) return fmu_fail(c, "fmi2SetFMUstate: not a state of this FMU");
    if (c->error) { /* the state decides: clear, then restore (a check failure latches again) */
        c->error = 0;
        c->error_msg[0] = '\0';
    }
    if (!check(c, "fmi2SetFMUstate", st->data, (size_t)st->size)) return fmi2Error;
    return restore(c, st->data);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    FmuContext *c = (FmuContext *)comp;
    FmuState *st;
    if (c == NULL || FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    st = as_state(*FMUstate);
    if (st == NULL) {
        fmu_log(c, fmi2Error, "fmi2FreeFMUstate: not a state of this FMU");
        return fmi2Error;
    }
    st->tag = 0;
    cb_free(&c->cb, st);
    *FMUstate = NULL;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate, size_t *size) {
    FmuContext *c = (FmuContext *)comp;
    FmuState *st = as_state(FMUstate);
    if (!allowed(c, "fmi2SerializedFMUstateSize", IN_ANY)) return fmi2Error;
    if (st == NULL || size == NULL) {
        fmu_log(c, fmi2Error, "fmi2SerializedFMUstateSize: not a state of this FMU");
        return fmi2Error;
    }
    *size = (size_t)st->size;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                             size_t size) {
    FmuContext *c = (FmuContext *)comp;
    FmuState *st = as_state(FMUstate);
    if (!allowed(c, "fmi2SerializeFMUstate", IN_ANY)) return fmi2Error;
    if (st == NULL) {
        fmu_log(c, fmi2Error, "fmi2SerializeFMUstate: not a state of this FMU");
        return fmi2Error;
    }
    if (serializedState == NULL || size < st->size) {
        fmu_log(c, fmi2Error, "fmi2SerializeFMUstate: size %lu given, the state needs %lu bytes",
                (unsigned long)size, (unsigned long)st->size);
        return fmi2Error;
    }
    memcpy(serializedState, st->data, (size_t)st->size);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    FmuContext *c = (FmuContext *)comp;
    FmuState *st;
    if (!allowed(c, "fmi2DeSerializeFMUstate", IN_ANY)) return fmi2Error;
    if (FMUstate == NULL) {
        fmu_log(c, fmi2Error, "fmi2DeSerializeFMUstate: FMUstate is NULL");
        return fmi2Error;
    }
    if (!check(c, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size)) return fmi2Error;
    st = state_of_size(c, FMUstate, size);
    if (st == NULL) return fmu_fail(c, "fmi2DeSerializeFMUstate: out of memory (%lu bytes)", (unsigned long)size);
    memcpy(st->data, serializedState, size);
    return fmi2OK;
}

/*
 * Floor: the smallest useful FMI 2.0 Co-Simulation FMU, the cost floor for the FMU benchmarks.
 *
 * One state x, input u (vr 1), output y = x (vr 2), fixed parameter tau (vr 0, default 0.01 s).
 * fmi2DoStep integrates dx/dt = (u - x) / tau exactly over the step: x = u + (x - u) * exp(-h / tau).
 *
 * Built by build_floor.py against the FMI 2.0 headers shipped with FMPy (fmi2Functions.h marks
 * every fmi2 function FMI2_Export, i.e. visibility("default"), so -fvisibility=hidden exports
 * exactly the FMI API). No globals: every instance owns its data, so instances are independent
 * and calls from any thread are fine (one thread per instance at a time, as FMI requires).
 *
 * Rejected calls (bad value reference, call in a state that does not allow it, bad argument)
 * return fmi2Error with a log message and leave the instance unchanged; the standard obliges the
 * master, not the FMU, to stop using an instance after fmi2Error.
 */

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"

#define FLOOR_GUID "{5f1c0b7e-6a2d-4c1e-9b8f-0f1007000001}"

#define VR_TAU 0u
#define VR_U 1u
#define VR_Y 2u

#define TAU_DEFAULT 0.01

/* Bit flags of the FMI 2.0 Co-Simulation state machine, so "allowed in" checks are one AND. */
typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_TERMINATED = 1 << 3,
    ST_ERROR = 1 << 4
} Phase;

#define ST_ANY (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR)
#define ST_READABLE (ST_INIT | ST_STEP_COMPLETE | ST_TERMINATED | ST_ERROR)

/* Log categories (same names and order as <LogCategories> in modelDescription.xml). */
#define CAT_ERROR 0
#define CAT_CALLS 1
#define N_CATEGORIES 2
static const char *const CATEGORY_NAMES[N_CATEGORIES] = {"logStatusError", "logCalls"};

/* Everything an FMU state snapshot must restore. */
typedef struct {
    double x;
    double u;
    double tau;
    double time;
    double start_time;
    double stop_time;
    int32_t stop_time_defined;
    int32_t phase;
} Model;

typedef struct {
    Model m;
    fmi2CallbackFunctions cb;
    char *name;
    fmi2Boolean logging_on;
    fmi2Boolean category_on[N_CATEGORIES];
} Instance;

/* Heap snapshot behind an fmi2FMUstate; the magic word catches foreign or freed pointers. */
#define STATE_MAGIC 0x464c4f4f52535431ull /* "FLOORST1" */
typedef struct {
    uint64_t magic;
    Model m;
} Snapshot;

/* Serialized layout: magic, version, 6 doubles, 2 int32, then an FNV-1a hash of the bytes before it. */
#define SER_MAGIC 0x524f4f4cu /* "LOOR" little-endian */
#define SER_VERSION 1u
#define SER_PAYLOAD (4 + 4 + 6 * 8 + 2 * 4)
#define SER_SIZE (SER_PAYLOAD + 8)

static void log_msg(Instance *inst, fmi2Status status, int category, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    if (inst->cb.logger == NULL) return;
    /* Errors are always reported (the master needs the reason); call traces only when asked for. */
    if (category != CAT_ERROR && !(inst->logging_on && inst->category_on[category])) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* Passed through "%s": the logger is printf-style and buf may contain '%'. */
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, CATEGORY_NAMES[category], "%s", buf);
}

/* NULL-safe entry check: the instance exists and the current phase allows the call. */
static int allowed(fmi2Component c, const char *fn, int phases) {
    Instance *inst = (Instance *)c;
    if (inst == NULL) return 0;
    if (!(inst->m.phase & phases)) {
        log_msg(inst, fmi2Error, CAT_ERROR, "%s: not allowed in the current state", fn);
        return 0;
    }
    log_msg(inst, fmi2OK, CAT_CALLS, "%s", fn);
    return 1;
}

static void model_defaults(Model *m) {
    m->x = 0.0;
    m->u = 0.0;
    m->tau = TAU_DEFAULT;
    m->time = 0.0;
    m->start_time = 0.0;
    m->stop_time = 0.0;
    m->stop_time_defined = 0;
    m->phase = ST_INSTANTIATED;
}

/* ---------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *inst = (Instance *)c;
    fmi2Boolean wanted[N_CATEGORIES] = {fmi2False, fmi2False};
    if (!allowed(c, "fmi2SetDebugLogging", ST_ANY)) return fmi2Error;
    if (nCategories > 0 && categories == NULL) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SetDebugLogging: categories is NULL");
        return fmi2Error;
    }
    for (size_t i = 0; i < nCategories; i++) {
        int found = 0;
        for (int k = 0; k < N_CATEGORIES; k++) {
            if (categories[i] != NULL && strcmp(categories[i], CATEGORY_NAMES[k]) == 0) {
                wanted[k] = fmi2True;
                found = 1;
            }
        }
        if (!found) {
            log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SetDebugLogging: unknown category \"%s\"",
                    categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
    }
    inst->logging_on = loggingOn ? fmi2True : fmi2False;
    for (int k = 0; k < N_CATEGORIES; k++) {
        /* No categories listed means all of them (FMI 2.0 section 2.1.5). */
        if (nCategories == 0 || wanted[k]) inst->category_on[k] = inst->logging_on;
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance tmp;
    Instance *inst;
    size_t len;
    (void)fmuResourceLocation; /* no resources */
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    memset(&tmp, 0, sizeof tmp);
    tmp.cb = *functions;
    tmp.name = (char *)(instanceName ? instanceName : "");
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_msg(&tmp, fmi2Error, CAT_ERROR, "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_msg(&tmp, fmi2Error, CAT_ERROR, "fmi2Instantiate: Floor supports Co-Simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, FLOOR_GUID) != 0) {
        log_msg(&tmp, fmi2Error, CAT_ERROR, "fmi2Instantiate: GUID \"%s\" does not match %s",
                fmuGUID ? fmuGUID : "(null)", FLOOR_GUID);
        return NULL;
    }
    inst = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    len = strlen(instanceName) + 1;
    tmp.name = (char *)functions->allocateMemory(len, 1);
    if (inst == NULL || tmp.name == NULL) {
        if (inst) functions->freeMemory(inst);
        if (tmp.name) functions->freeMemory(tmp.name);
        return NULL;
    }
    memcpy(tmp.name, instanceName, len);
    tmp.logging_on = loggingOn ? fmi2True : fmi2False;
    /* loggingOn at instantiation switches on error reports only; call traces need fmi2SetDebugLogging. */
    tmp.category_on[CAT_ERROR] = tmp.logging_on;
    model_defaults(&tmp.m);
    *inst = tmp;
    log_msg(inst, fmi2OK, CAT_CALLS, "fmi2Instantiate");
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    fmi2CallbackFreeMemory release;
    if (inst == NULL) return;
    log_msg(inst, fmi2OK, CAT_CALLS, "fmi2FreeInstance");
    release = inst->cb.freeMemory; /* read before the instance memory goes */
    release(inst->name);
    release(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *inst = (Instance *)c;
    (void)toleranceDefined; /* exact integration: nothing to tune */
    (void)tolerance;
    if (!allowed(c, "fmi2SetupExperiment", ST_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SetupExperiment: bad start %g / stop %g", startTime, stopTime);
        return fmi2Error;
    }
    inst->m.start_time = startTime;
    inst->m.time = startTime;
    inst->m.stop_time_defined = stopTimeDefined ? 1 : 0;
    inst->m.stop_time = stopTimeDefined ? stopTime : 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    if (!allowed(c, "fmi2EnterInitializationMode", ST_INSTANTIATED)) return fmi2Error;
    ((Instance *)c)->m.phase = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    if (!allowed(c, "fmi2ExitInitializationMode", ST_INIT)) return fmi2Error;
    ((Instance *)c)->m.phase = ST_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (!allowed(c, "fmi2Terminate", ST_STEP_COMPLETE)) return fmi2Error;
    ((Instance *)c)->m.phase = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (!allowed(c, "fmi2Reset", ST_ANY)) return fmi2Error;
    model_defaults(&((Instance *)c)->m);
    return fmi2OK;
}

/* ---------------------------------------------------------------- values */

static fmi2Status bad_vr(Instance *inst, const char *fn, fmi2ValueReference vr) {
    log_msg(inst, fmi2Error, CAT_ERROR, "%s: unknown value reference %u", fn, vr);
    return fmi2Error;
}

static int check_arrays(Instance *inst, const char *fn, const void *vr, size_t nvr, const void *value) {
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        log_msg(inst, fmi2Error, CAT_ERROR, "%s: NULL array for %zu values", fn, nvr);
        return 0;
    }
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    if (!allowed(c, "fmi2GetReal", ST_READABLE)) return fmi2Error;
    if (!check_arrays(inst, "fmi2GetReal", vr, nvr, value)) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TAU: value[i] = inst->m.tau; break;
        case VR_U: value[i] = inst->m.u; break;
        case VR_Y: value[i] = inst->m.x; break;
        default: return bad_vr(inst, "fmi2GetReal", vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    if (!allowed(c, "fmi2SetReal", ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)) return fmi2Error;
    if (!check_arrays(inst, "fmi2SetReal", vr, nvr, value)) return fmi2Error;
    /* Validate everything first so a rejected call changes nothing. */
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TAU:
            if (!(inst->m.phase & (ST_INSTANTIATED | ST_INIT))) {
                log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SetReal: tau is fixed after initialization");
                return fmi2Error;
            }
            if (!(value[i] > 0.0) || !isfinite(value[i])) {
                log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SetReal: tau = %g must be finite and > 0", value[i]);
                return fmi2Error;
            }
            break;
        case VR_U:
            if (!isfinite(value[i])) {
                log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SetReal: u = %g is not finite", value[i]);
                return fmi2Error;
            }
            break;
        case VR_Y:
            log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SetReal: y (vr 2) is an output");
            return fmi2Error;
        default: return bad_vr(inst, "fmi2SetReal", vr[i]);
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_TAU) inst->m.tau = value[i];
        else inst->m.u = value[i];
    }
    return fmi2OK;
}

/* The model has no Integer, Boolean or String variables: empty calls succeed, any vr is unknown. */
#define NO_VARIABLES(fn, value_t, value_const, phases)                                                        \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, value_const value_t value[]) { \
        Instance *inst = (Instance *)c;                                                                      \
        if (!allowed(c, #fn, phases)) return fmi2Error;                                                      \
        if (!check_arrays(inst, #fn, vr, nvr, value)) return fmi2Error;                                      \
        if (nvr > 0) return bad_vr(inst, #fn, vr[0]);                                                        \
        return fmi2OK;                                                                                       \
    }

#define ST_WRITABLE (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)
NO_VARIABLES(fmi2GetInteger, fmi2Integer, , ST_READABLE)
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean, , ST_READABLE)
NO_VARIABLES(fmi2GetString, fmi2String, , ST_READABLE)
NO_VARIABLES(fmi2SetInteger, fmi2Integer, const, ST_WRITABLE)
NO_VARIABLES(fmi2SetBoolean, fmi2Boolean, const, ST_WRITABLE)
NO_VARIABLES(fmi2SetString, fmi2String, const, ST_WRITABLE)

/* ---------------------------------------------------------------- FMU state */

static Snapshot *snapshot_of(Instance *inst, const char *fn, fmi2FMUstate s) {
    Snapshot *snap = (Snapshot *)s;
    if (snap == NULL || snap->magic != STATE_MAGIC) {
        log_msg(inst, fmi2Error, CAT_ERROR, "%s: not an FMU state of this FMU", fn);
        return NULL;
    }
    return snap;
}

/* Reuse *FMUstate when the master hands a previous one back (allowed by FMI 2.0), else allocate. */
static Snapshot *snapshot_slot(Instance *inst, const char *fn, fmi2FMUstate *FMUstate) {
    Snapshot *snap;
    if (FMUstate == NULL) {
        log_msg(inst, fmi2Error, CAT_ERROR, "%s: FMUstate is NULL", fn);
        return NULL;
    }
    if (*FMUstate != NULL) return snapshot_of(inst, fn, *FMUstate);
    snap = (Snapshot *)inst->cb.allocateMemory(1, sizeof(Snapshot));
    if (snap == NULL) {
        log_msg(inst, fmi2Error, CAT_ERROR, "%s: out of memory", fn);
        return NULL;
    }
    snap->magic = STATE_MAGIC;
    *FMUstate = snap;
    return snap;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    Snapshot *snap;
    if (!allowed(c, "fmi2GetFMUstate", ST_ANY)) return fmi2Error;
    snap = snapshot_slot(inst, "fmi2GetFMUstate", FMUstate);
    if (snap == NULL) return fmi2Error;
    snap->m = inst->m;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *inst = (Instance *)c;
    Snapshot *snap;
    if (!allowed(c, "fmi2SetFMUstate", ST_ANY)) return fmi2Error;
    snap = snapshot_of(inst, "fmi2SetFMUstate", FMUstate);
    if (snap == NULL) return fmi2Error;
    inst->m = snap->m; /* the phase too: restoring a pre-error state is how a master recovers */
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    Snapshot *snap;
    if (!allowed(c, "fmi2FreeFMUstate", ST_ANY)) return fmi2Error;
    if (FMUstate == NULL) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2FreeFMUstate: FMUstate is NULL");
        return fmi2Error;
    }
    if (*FMUstate == NULL) return fmi2OK; /* nothing to free, like free(NULL) */
    snap = snapshot_of(inst, "fmi2FreeFMUstate", *FMUstate);
    if (snap == NULL) return fmi2Error;
    snap->magic = 0; /* a later use of the dangling pointer is then likely caught */
    inst->cb.freeMemory(snap);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    Instance *inst = (Instance *)c;
    if (!allowed(c, "fmi2SerializedFMUstateSize", ST_ANY)) return fmi2Error;
    if (snapshot_of(inst, "fmi2SerializedFMUstateSize", FMUstate) == NULL) return fmi2Error;
    if (size == NULL) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SerializedFMUstateSize: size is NULL");
        return fmi2Error;
    }
    *size = SER_SIZE;
    return fmi2OK;
}

static uint64_t fnv1a(const unsigned char *p, size_t n) {
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

/* Little-endian byte by byte: the same bytes on any host, and the buffer needs no alignment. */
static unsigned char *put_u32(unsigned char *p, uint32_t v) {
    for (int i = 0; i < 4; i++) *p++ = (unsigned char)(v >> (8 * i));
    return p;
}

static unsigned char *put_u64(unsigned char *p, uint64_t v) {
    for (int i = 0; i < 8; i++) *p++ = (unsigned char)(v >> (8 * i));
    return p;
}

static unsigned char *put_f64(unsigned char *p, double d) {
    uint64_t v;
    memcpy(&v, &d, sizeof v);
    return put_u64(p, v);
}

static const unsigned char *get_u32(const unsigned char *p, uint32_t *v) {
    *v = 0;
    for (int i = 0; i < 4; i++) *v |= (uint32_t)p[i] << (8 * i);
    return p + 4;
}

static const unsigned char *get_u64(const unsigned char *p, uint64_t *v) {
    *v = 0;
    for (int i = 0; i < 8; i++) *v |= (uint64_t)p[i] << (8 * i);
    return p + 8;
}

static const unsigned char *get_f64(const unsigned char *p, double *d) {
    uint64_t v;
    p = get_u64(p, &v);
    memcpy(d, &v, sizeof v);
    return p;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    Instance *inst = (Instance *)c;
    Snapshot *snap;
    unsigned char *p = (unsigned char *)serializedState;
    if (!allowed(c, "fmi2SerializeFMUstate", ST_ANY)) return fmi2Error;
    snap = snapshot_of(inst, "fmi2SerializeFMUstate", FMUstate);
    if (snap == NULL) return fmi2Error;
    if (serializedState == NULL || size < SER_SIZE) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2SerializeFMUstate: buffer of %zu bytes, need %d", size, SER_SIZE);
        return fmi2Error;
    }
    p = put_u32(p, SER_MAGIC);
    p = put_u32(p, SER_VERSION);
    p = put_f64(p, snap->m.x);
    p = put_f64(p, snap->m.u);
    p = put_f64(p, snap->m.tau);
    p = put_f64(p, snap->m.time);
    p = put_f64(p, snap->m.start_time);
    p = put_f64(p, snap->m.stop_time);
    p = put_u32(p, (uint32_t)snap->m.stop_time_defined);
    p = put_u32(p, (uint32_t)snap->m.phase);
    put_u64(p, fnv1a((const unsigned char *)serializedState, SER_PAYLOAD));
    return fmi2OK;
}

static int valid_phase(uint32_t phase) {
    return phase == ST_INSTANTIATED || phase == ST_INIT || phase == ST_STEP_COMPLETE || phase == ST_TERMINATED ||
           phase == ST_ERROR;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    const unsigned char *p = (const unsigned char *)serializedState;
    uint32_t magic, version, stop_defined, phase;
    uint64_t hash;
    Model m;
    Snapshot *snap;
    if (!allowed(c, "fmi2DeSerializeFMUstate", ST_ANY)) return fmi2Error;
    if (serializedState == NULL || size != SER_SIZE) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2DeSerializeFMUstate: %zu bytes, expected %d", size, SER_SIZE);
        return fmi2Error;
    }
    get_u64(p + SER_PAYLOAD, &hash);
    if (hash != fnv1a(p, SER_PAYLOAD)) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2DeSerializeFMUstate: checksum mismatch (corrupt buffer)");
        return fmi2Error;
    }
    p = get_u32(p, &magic);
    p = get_u32(p, &version);
    p = get_f64(p, &m.x);
    p = get_f64(p, &m.u);
    p = get_f64(p, &m.tau);
    p = get_f64(p, &m.time);
    p = get_f64(p, &m.start_time);
    p = get_f64(p, &m.stop_time);
    p = get_u32(p, &stop_defined);
    get_u32(p, &phase);
    if (magic != SER_MAGIC || version != SER_VERSION || stop_defined > 1 || !valid_phase(phase) ||
        !(m.tau > 0.0) || !isfinite(m.tau) || !isfinite(m.time)) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2DeSerializeFMUstate: not a Floor state (version %u)", version);
        return fmi2Error;
    }
    m.stop_time_defined = (int32_t)stop_defined;
    m.phase = (int32_t)phase;
    snap = snapshot_slot(inst, "fmi2DeSerializeFMUstate", FMUstate);
    if (snap == NULL) return fmi2Error;
    snap->m = m;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    if (c == NULL) return fmi2Error;
    log_msg((Instance *)c, fmi2Error, CAT_ERROR, "fmi2GetDirectionalDerivative: not provided");
    return fmi2Error;
}

/* ---------------------------------------------------------------- Co-Simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    if (c == NULL) return fmi2Error;
    log_msg((Instance *)c, fmi2Error, CAT_ERROR, "fmi2SetRealInputDerivatives: canInterpolateInputs is false");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    if (c == NULL) return fmi2Error;
    log_msg((Instance *)c, fmi2Error, CAT_ERROR, "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *inst = (Instance *)c;
    Model *m;
    double t = currentCommunicationPoint, h = communicationStepSize;
    (void)noSetFMUStatePriorToCurrentPoint; /* snapshots are independent of the instance */
    if (!allowed(c, "fmi2DoStep", ST_STEP_COMPLETE)) return fmi2Error;
    m = &inst->m;
    if (!(h > 0.0) || !isfinite(h) || !isfinite(t)) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2DoStep: bad step t = %g, h = %g", t, h);
        return fmi2Error;
    }
    /* Masters compute their time grid in different ways (t0 + k*h, t += h): allow rounding, not a skip. */
    if (fabs(t - m->time) > 1e-9 * fmax(1.0, fabs(m->time))) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2DoStep: communication point %.17g, FMU is at %.17g", t, m->time);
        return fmi2Error;
    }
    if (m->stop_time_defined && t + h > m->stop_time + 1e-9 * fmax(1.0, fabs(m->stop_time))) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2DoStep: step to %.17g passes the stop time %.17g", t + h,
                m->stop_time);
        return fmi2Error;
    }
    m->x = m->u + (m->x - m->u) * exp(-h / m->tau);
    m->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    if (c == NULL) return fmi2Error;
    /* Steps are synchronous: there is never a step in progress to cancel. */
    log_msg((Instance *)c, fmi2Error, CAT_ERROR, "fmi2CancelStep: no asynchronous step in progress");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Instance *inst = (Instance *)c;
    (void)value;
    if (!allowed(c, "fmi2GetStatus", ST_ANY)) return fmi2Error;
    /* fmi2DoStepStatus / fmi2PendingStatus only mean something after fmi2Pending, which never happens. */
    log_msg(inst, fmi2Discard, CAT_ERROR, "fmi2GetStatus: status kind %d not available (no asynchronous steps)",
            (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = (Instance *)c;
    if (!allowed(c, "fmi2GetRealStatus", ST_ANY)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) {
        log_msg(inst, fmi2Discard, CAT_ERROR, "fmi2GetRealStatus: status kind %d is not a Real status", (int)s);
        return fmi2Discard;
    }
    if (value == NULL) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2GetRealStatus: value is NULL");
        return fmi2Error;
    }
    *value = inst->m.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    Instance *inst = (Instance *)c;
    (void)value;
    if (!allowed(c, "fmi2GetIntegerStatus", ST_ANY)) return fmi2Error;
    /* FMI 2.0 defines no Integer status kind. */
    log_msg(inst, fmi2Discard, CAT_ERROR, "fmi2GetIntegerStatus: status kind %d is not an Integer status", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = (Instance *)c;
    if (!allowed(c, "fmi2GetBooleanStatus", ST_ANY)) return fmi2Error;
    if (s != fmi2Terminated) {
        log_msg(inst, fmi2Discard, CAT_ERROR, "fmi2GetBooleanStatus: status kind %d is not a Boolean status", (int)s);
        return fmi2Discard;
    }
    if (value == NULL) {
        log_msg(inst, fmi2Error, CAT_ERROR, "fmi2GetBooleanStatus: value is NULL");
        return fmi2Error;
    }
    *value = fmi2False; /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    Instance *inst = (Instance *)c;
    (void)value;
    if (!allowed(c, "fmi2GetStringStatus", ST_ANY)) return fmi2Error;
    log_msg(inst, fmi2Discard, CAT_ERROR, "fmi2GetStringStatus: status kind %d not available (no asynchronous steps)",
            (int)s);
    return fmi2Discard;
}

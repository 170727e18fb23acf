/*
 * Layer: the FMI 2.0 Co-Simulation API (every fmi2* function of the standard) over the Co-Simulation core
 * (cosim/cosim.h). May use: the FMI 2.0 headers and cosim.h; nothing of the model but the core's hooks.
 *
 * What is FMI 2.0's here and nowhere else:
 *   - the instance: fmi2Instantiate's arguments (Co-Simulation only), the master's memory callbacks for
 *     every allocation, fmuResourceLocation (a file URI, percent-decoded, or a plain path);
 *   - logging: the message is passed to the logger as its format with '%' doubled (loggers that cannot
 *     read C varargs, e.g. fmpy's ctypes callback, see only the format), with the instance's name;
 *   - fmi2SetupExperiment (the start time) apart from fmi2EnterInitializationMode;
 *   - fmi2SetReal/fmi2GetReal of the glue's value references one to one; the other types answer Error
 *     (the run time's FMUs have only Real variables);
 *   - the status inquiries (fmi2DoStepStatus, fmi2LastSuccessfulTime, fmi2Terminated), and Error for
 *     fmi2GetDirectionalDerivative, fmi2SetRealInputDerivatives, fmi2GetRealOutputDerivatives,
 *     fmi2CancelStep (not provided);
 *   - FMU states "B2BFMUST" (the layout in cosim_state.c, no kept values).
 * The phases, the latched error state, the step's checks and the states' validation are the core's.
 */
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "cosim.h"

#define MAX_MESSAGE COSIM_MAX_MESSAGE

typedef struct {
    FmuContext core; /* first: the core's view of the instance */
    fmi2CallbackFunctions cb;
} Fmi2Instance;

/* Hand ``msg`` to the logger as the format, '%' doubled. */
static void emit(const FmuContext *c, fmi2Status status, const char *category, const char *msg) {
    const fmi2CallbackFunctions *cb = &((const Fmi2Instance *)c)->cb;
    char fmt[2 * MAX_MESSAGE + 1];
    size_t o = 0;
    if (cb->logger == NULL) return;
    for (; *msg && o + 2 < sizeof fmt; msg++) {
        fmt[o++] = *msg;
        if (*msg == '%') fmt[o++] = '%';
    }
    fmt[o] = '\0';
    cb->logger(cb->componentEnvironment, c->name ? c->name : "", status, category, fmt);
}

static const CosimLayer FMI2 = {
    "fmi2Instantiate",
    "fmi2Reset",
    "fmi2ExitInitializationMode",
    "GUID",
    "FMUstate",
    {"the instantiated state", "initialization mode", "step mode", "the terminated state"},
    NULL,
    "B2BFMUST",
    0x42324246534d5531ull,
    0,
    sizeof(Fmi2Instance),
    NULL,
    emit,
    NULL,
};

#define C(comp) ((FmuContext *)(comp))

/* ------------------------------------------------------------------------------------------- */
/* Inquiry, life cycle.                                                                         */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]) {
    return cosim_set_debug_logging(C(comp), "fmi2SetDebugLogging", loggingOn != fmi2False, nCategories, categories);
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    Fmi2Instance proto;
    FmuContext *c;
    (void)visible;
    memset(&proto, 0, sizeof proto);
    if (functions != NULL) proto.cb = *functions;
    proto.core.layer = &FMI2;
    proto.core.allocate = proto.cb.allocateMemory;
    proto.core.release = proto.cb.freeMemory;
    proto.core.logging_on = loggingOn != fmi2False;
    proto.core.name = (char *)(instanceName ? instanceName : "");
    if (fmuType != fmi2CoSimulation) {
        cosim_emit(&proto.core, fmi2Error, "fmi2Instantiate: this FMU supports Co-Simulation only");
        return NULL;
    }
    c = cosim_new(&proto.core, proto.core.name, fmuGUID ? fmuGUID : "");
    if (c == NULL) return NULL;
    if (!cosim_attach_model(c, fmuResourceLocation, "fmuResourceLocation", NULL)) {
        cosim_destroy(c);
        return NULL;
    }
    return c;
}

FMI2_Export void fmi2FreeInstance(fmi2Component comp) { cosim_destroy(C(comp)); }

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    if (!cosim_allowed(C(comp), "fmi2SetupExperiment", COSIM_IN_INSTANTIATED)) return fmi2Error;
    return cosim_set_start_time(C(comp), "fmi2SetupExperiment", startTime);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    if (!cosim_allowed(C(comp), "fmi2EnterInitializationMode", COSIM_IN_INSTANTIATED)) return fmi2Error;
    return cosim_enter_init(C(comp));
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    if (!cosim_allowed(C(comp), "fmi2ExitInitializationMode", COSIM_IN_INITIALIZATION)) return fmi2Error;
    return cosim_exit_init(C(comp));
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component comp) { return cosim_terminate(C(comp), "fmi2Terminate"); }
FMI2_Export fmi2Status fmi2Reset(fmi2Component comp) { return cosim_reset(C(comp)); }

/* ------------------------------------------------------------------------------------------- */
/* Variables: Real, the glue's value references one to one.                                     */

FMI2_Export fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    FmuContext *c = C(comp);
    fmi2Status s = fmi2OK;
    size_t i;
    if (!cosim_allowed(c, "fmi2SetReal", COSIM_SETTERS)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) return fmu_fail(c, "fmi2SetReal: %lu values but no array", (unsigned long)nvr);
    for (i = 0; i < nvr && !c->error; i++) {
        fmi2Status si = fmu_model_set_real(c, c->model, vr[i], value[i]);
        if (si > s) s = si;
    }
    return cosim_settle(c, s);
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    FmuContext *c = C(comp);
    if (!cosim_allowed(c, "fmi2GetReal", COSIM_GETTERS)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    if (vr == NULL || value == NULL) {
        fmu_log(c, fmi2Error, "fmi2GetReal: %lu values but no array", (unsigned long)nvr);
        return fmi2Error;
    }
    return cosim_settle(c, fmu_model_get_real(c, c->model, vr, nvr, value));
}

/* The other types: zeros out, Error. */
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[]) {
    size_t i;
    for (i = 0; value != NULL && i < nvr; i++) value[i] = 0;
    return cosim_not_of_type(C(c), "fmi2GetInteger", 0, vr, nvr, "Real");
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[]) {
    size_t i;
    for (i = 0; value != NULL && i < nvr; i++) value[i] = fmi2False;
    return cosim_not_of_type(C(c), "fmi2GetBoolean", 0, vr, nvr, "Real");
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[]) {
    size_t i;
    for (i = 0; value != NULL && i < nvr; i++) value[i] = "";
    return cosim_not_of_type(C(c), "fmi2GetString", 0, vr, nvr, "Real");
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[]) {
    (void)value;
    return cosim_not_of_type(C(c), "fmi2SetInteger", 1, vr, nvr, "Real");
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[]) {
    (void)value;
    return cosim_not_of_type(C(c), "fmi2SetBoolean", 1, vr, nvr, "Real");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[]) {
    (void)value;
    return cosim_not_of_type(C(c), "fmi2SetString", 1, vr, nvr, "Real");
}

/* ------------------------------------------------------------------------------------------- */
/* Not provided.                                                                                */

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return cosim_unsupported(C(comp), "fmi2GetDirectionalDerivative",
                             "providesDirectionalDerivative is false for this FMU");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return cosim_unsupported(C(comp), "fmi2SetRealInputDerivatives", "canInterpolateInputs is false for this FMU");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return cosim_unsupported(C(comp), "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0 for this FMU");
}

/* ------------------------------------------------------------------------------------------- */
/* Stepping and status.                                                                         */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return cosim_do_step(C(comp), "fmi2DoStep", t, h, NULL);
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component comp) {
    return cosim_unsupported(C(comp), "fmi2CancelStep",
                             "fmi2DoStep is synchronous here (it never returns fmi2Pending)");
}

static fmi2Status not_provided(FmuContext *c, const char *fn, fmi2StatusKind s) {
    fmu_log(c, fmi2Error, "%s: status kind %d is not provided", fn, (int)s);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    FmuContext *c = C(comp);
    if (!cosim_allowed(c, "fmi2GetStatus", COSIM_IN_ANY)) return fmi2Error;
    if (s == fmi2DoStepStatus && value != NULL) {
        *value = c->last_step_status;
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetStatus", s);
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    FmuContext *c = C(comp);
    if (!cosim_allowed(c, "fmi2GetRealStatus", COSIM_IN_ANY)) return fmi2Error;
    if (s == fmi2LastSuccessfulTime && value != NULL) {
        *value = c->time;
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetRealStatus", s);
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    (void)value;
    if (!cosim_allowed(C(comp), "fmi2GetIntegerStatus", COSIM_IN_ANY)) return fmi2Error;
    return not_provided(C(comp), "fmi2GetIntegerStatus", s);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    FmuContext *c = C(comp);
    if (!cosim_allowed(c, "fmi2GetBooleanStatus", COSIM_IN_ANY)) return fmi2Error;
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False; /* the slave never ends the simulation by itself */
        return fmi2OK;
    }
    return not_provided(c, "fmi2GetBooleanStatus", s);
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    (void)value;
    if (!cosim_allowed(C(comp), "fmi2GetStringStatus", COSIM_IN_ANY)) return fmi2Error;
    return not_provided(C(comp), "fmi2GetStringStatus", s);
}

/* ------------------------------------------------------------------------------------------- */
/* FMU states (cosim_state.c).                                                                  */

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return cosim_get_state(C(c), "fmi2GetFMUstate", FMUstate);
}
FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return cosim_set_state(C(c), "fmi2SetFMUstate", FMUstate);
}
FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return cosim_free_state(C(c), "fmi2FreeFMUstate", FMUstate);
}
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    return cosim_serialized_size(C(c), "fmi2SerializedFMUstateSize", FMUstate, size);
}
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                             size_t size) {
    return cosim_serialize(C(c), "fmi2SerializeFMUstate", FMUstate, (unsigned char *)serializedState, size);
}
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    return cosim_deserialize(C(c), "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size, FMUstate);
}

/*
 * The generic FMI 2.0 CS layer (fmu_src/runtime/fmi2/fmi2_cs.c, included verbatim) with the two things the
 * companions need that fmu_model.h does not provide yet:
 *   - a hook at fmi2EnterInitializationMode (fmu_model_enter_init): the Python companions compute their
 *     initial outputs there and refuse bad data with fmi2Error (the arm-load profile's decreasing
 *     breakpoints, tests/test_system_companions.py);
 *   - the start time of fmi2SetupExperiment (fmu_start_time): the profile's provisional output in
 *     initialization mode is the profile at the start time.
 * The generic fmi2EnterInitializationMode is renamed (b2b_generic_fmi2EnterInitializationMode, still
 * exported: FMI2_Export is in its definition) and wrapped. Once fmi2_cs.c calls such a hook itself, compile
 * fmi2_cs.c instead of this file.
 */
#include "fmi2Functions.h"

#undef fmi2EnterInitializationMode
#define fmi2EnterInitializationMode b2b_generic_fmi2EnterInitializationMode
#include "fmi2_cs.c"
#undef fmi2EnterInitializationMode

#include "companion.h"

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    FmuContext *c = (FmuContext *)comp;
    fmi2Status s = b2b_generic_fmi2EnterInitializationMode(comp);
    if (c == NULL || s > fmi2Warning) return s;
    return settle(c, fmu_model_enter_init(c, c->model, c->start_time));
}

double fmu_start_time(const FmuContext *c) { return c->start_time; }

/*
 * Layer: the version-independent Co-Simulation core (cosim.c, cosim_state.c), between the FMI API layers
 * (fmi2/fmi2_cs.c, fmi3/fmi3_cs.c) and a model's glue (fmu_model.h). May use: the C library, fmu_model.h
 * (the glue's hooks and fmu_common.c). Never an FMI header's functions or callbacks: what a standard
 * calls and how it logs is the layer's (CosimLayer). Statuses are fmi2Status (the hooks' type, fmu_model.h),
 * whose values OK..Fatal (0..4) are FMI 3.0's too.
 *
 * What the core does, once for both standards:
 *   - the instance: its memory through the host's callbacks (calloc/free when there are none: FMI 3.0),
 *     its name, the GUID / instantiation token, the resource folder from a resource location, the model;
 *   - the state machine: phases instantiated -> initialization -> stepping -> terminated, every call
 *     checked against the phases it is allowed in (a wrong phase: Error, not latched) and refused while the
 *     layer is inside a callback of its own (busy: FMI 3.0's intermediate update);
 *   - the latched error state: after fmu_fail every call but Reset, FreeInstance, SetFMUState and
 *     FreeFMUState answers Error with "<call> refused: the instance is in the error state; call <Reset>";
 *   - logging: categories logStatusWarning/Discard/Error/Fatal and logAll; non-OK messages always, OK ones
 *     only with logging on (and logAll among the selected categories, if any were selected); a message is
 *     formatted here, rewritten by the layer (FMI 3.0 renames the glue's FMI 2.0 calls) and handed to the
 *     layer's emit;
 *   - the communication time: the start time (finite, >= 0), the step's checks (h finite and > 0, t equal
 *     to the FMU's time within 1e-9·max(1, |t|)), the last successful time and step status;
 *   - FMU states and their serialized form (cosim_state.c; the layout in its header);
 *   - the answers to what this run time does not provide (other variable types, unsupported calls).
 *
 * A layer's instance is a struct whose first member is the FmuContext (cosim_new copies the layer's
 * prototype of it), so the layer reaches its own fields by a cast and the glue sees only FmuContext.
 *
 * No global is ever written: instances are independent, and calls may come from any thread (one thread per
 * instance at a time).
 */
#ifndef COSIM_H
#define COSIM_H

#include <stddef.h>
#include <stdint.h>

#include "fmu_model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define COSIM_MAX_MESSAGE 2048
#define COSIM_MAX_ERROR 1024

/* Phases as a bit mask for the allowed-in checks. */
#define COSIM_IN_INSTANTIATED (1u << FMU_INSTANTIATED)
#define COSIM_IN_INITIALIZATION (1u << FMU_INITIALIZATION)
#define COSIM_IN_STEPPING (1u << FMU_STEPPING)
#define COSIM_IN_TERMINATED (1u << FMU_TERMINATED)
#define COSIM_IN_ANY (COSIM_IN_INSTANTIATED | COSIM_IN_INITIALIZATION | COSIM_IN_STEPPING | COSIM_IN_TERMINATED)
#define COSIM_GETTERS COSIM_IN_ANY
#define COSIM_SETTERS (COSIM_IN_INSTANTIATED | COSIM_IN_INITIALIZATION | COSIM_IN_STEPPING)

/* What a standard's layer tells the core: its names in messages, its state format, how it logs. */
typedef struct {
    const char *instantiate_call; /* "fmi2Instantiate" */
    const char *reset_call;       /* "fmi2Reset" */
    const char *exit_init_call;   /* "fmi2ExitInitializationMode" */
    const char *token_name;       /* "GUID": what the master's model identity is called */
    const char *state_arg;        /* "FMUstate": the state argument's name */
    const char *phase_names[4];   /* by FmuPhase */
    const char *busy_why;         /* "<call> " + this while busy (NULL: never busy) */
    const char *state_magic;      /* 8 characters, the serialized state's first bytes */
    uint64_t state_tag;           /* marks a live in-memory state of this layer */
    int state_keeps_values;       /* the serialized state holds FmuContext.kept (its count, then the values) */
    size_t instance_bytes;        /* sizeof the layer's instance (FmuContext first) */
    /* The message as the master reads it (NULL: as it is). */
    void (*rewrite)(const char *in, char *out, size_t size);
    /* Hand a message to the master's logger. */
    void (*emit)(const FmuContext *c, fmi2Status status, const char *category, const char *msg);
    /* Free the layer's own parts of an instance (NULL: none); the model is already freed. */
    void (*cleanup)(FmuContext *c);
} CosimLayer;

struct FmuContext {
    const CosimLayer *layer;
    void *(*allocate)(size_t nobj, size_t size); /* the host's (NULL: calloc) */
    void (*release)(void *p);                    /* the host's (NULL: free) */
    char *name;
    char *token; /* the GUID / instantiation token the master gave */
    int logging_on;
    unsigned categories; /* bit i: the i-th category selected; 0: all */
    FmuPhase phase;
    int busy; /* inside a callback of the layer: only what the layer allows itself */
    int error;
    char error_msg[COSIM_MAX_ERROR];
    double start_time;
    double time; /* the FMU's time: the last successful communication point */
    fmi2Status last_step_status;
    void *model;
    size_t n_kept; /* values the layer keeps in FMU states (FMI 3.0: the inputs at the FMU's time) */
    double *kept;  /* (n_kept) the layer's, zeroed by cosim_reset */
};

/* -- instance ------------------------------------------------------------------------------------ */
/* A new instance: ``proto`` (layer, allocate/release, logging_on and the layer's own fields, instance_bytes
 * of it) copied into memory of the callbacks, with copies of ``name`` and ``token``. NULL after logging. */
FmuContext *cosim_new(FmuContext *proto, const char *name, const char *token);
/* The model of the FMU at ``location`` (a file URI or a path; ``arg`` names it when it is missing):
 * ``prepare`` (NULL: none) first reads what the layer needs from the resource folder (0: give up, logged),
 * then fmu_model_instantiate. 1 when the instance has its model. */
int cosim_attach_model(FmuContext *c, const char *location, const char *arg,
                       int (*prepare)(FmuContext *c, const char *resource_dir));
/* Free the model, the layer's parts (cleanup), the instance. */
void cosim_destroy(FmuContext *c);
/* Memory of the instance's callbacks (zeroed), or NULL. */
void *cosim_alloc(const FmuContext *c, size_t bytes);
void cosim_release(const FmuContext *c, void *p);

/* -- logging and the state machine --------------------------------------------------------------- */
/* ``msg`` to the layer's emit as it is (no rewrite, not quieted). */
void cosim_emit(const FmuContext *c, fmi2Status status, const char *msg);
/* May ``fn`` run now (not in the error state, not busy, in one of ``phases``)? Logs why not. */
int cosim_allowed(FmuContext *c, const char *fn, unsigned phases);
/* ``s``, or Error when the error state is latched. */
fmi2Status cosim_settle(const FmuContext *c, fmi2Status s);
fmi2Status cosim_set_debug_logging(FmuContext *c, const char *fn, int logging_on, size_t n,
                                   const char *const categories[]);
/* Error, logged: ``fn``: ``why`` (what this FMU does not provide). */
fmi2Status cosim_unsupported(FmuContext *c, const char *fn, const char *why);
/* Error, logged (latched for a setter): this FMU has only ``type`` variables. */
fmi2Status cosim_not_of_type(FmuContext *c, const char *fn, int setter, const fmi2ValueReference vr[], size_t nvr,
                             const char *type);

/* -- life cycle and time ------------------------------------------------------------------------- */
/* The start time (``fn`` names the call in the message: finite and >= 0, else latched). */
fmi2Status cosim_set_start_time(FmuContext *c, const char *fn, double start_time);
fmi2Status cosim_enter_init(FmuContext *c);
fmi2Status cosim_exit_init(FmuContext *c);
fmi2Status cosim_terminate(FmuContext *c, const char *fn);
/* Back to instantiated: the error cleared, the times 0, kept zeroed, the model's start values. */
fmi2Status cosim_reset(FmuContext *c);
/* The model from t by h (a layer's own stepping; NULL: fmu_model_do_step). */
typedef fmi2Status (*CosimStepper)(FmuContext *c, double t, double h);
/* ``fn``'s checks of phase, h and t, then ``step``; the FMU's time is t + h after OK or Warning. */
fmi2Status cosim_do_step(FmuContext *c, const char *fn, double t, double h, CosimStepper step);

/* -- FMU states (cosim_state.c) ------------------------------------------------------------------ */
fmi2Status cosim_get_state(FmuContext *c, const char *fn, void **slot);
fmi2Status cosim_set_state(FmuContext *c, const char *fn, void *state);
fmi2Status cosim_free_state(FmuContext *c, const char *fn, void **slot);
fmi2Status cosim_serialized_size(FmuContext *c, const char *fn, void *state, size_t *size);
fmi2Status cosim_serialize(FmuContext *c, const char *fn, void *state, unsigned char *out, size_t size);
fmi2Status cosim_deserialize(FmuContext *c, const char *fn, const unsigned char *data, size_t size, void **slot);

#ifdef __cplusplus
}
#endif
#endif

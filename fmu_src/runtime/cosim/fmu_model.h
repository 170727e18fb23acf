/*
 * Layer: the hooks between the Co-Simulation core (cosim.h: cosim.c, cosim_state.c, whatever FMI version
 * is on top of it) and a model's glue (glue/b2b_fmu.c for the gearbox, companions/companion_base.c for the
 * companion FMUs), and the helpers of fmu_common.c. May use: the C library; the FMI 2.0 headers for the
 * hooks' types only (fmi2Status, fmi2ValueReference, fmi2Real; FMI 3.0's statuses have the same values).
 *
 * The core and the FMI layers own everything FMI: the instance, the callbacks, the state machine (phases),
 * the latched error state, logging, the communication time and its checks (h finite and > 0, t equal to the
 * FMU's time), the FMU-state container and its serialization (magic, version, GUID, checksum), the other
 * variable types and the status inquiries.
 * The glue owns the model: its variables (one double per value reference), their checks, the
 * initialization and the step, and the bytes of its part of an FMU state. It names the FMI 2.0 calls in its
 * messages (the FMI 3.0 layer renames them).
 *
 * The glue reports through the FmuContext it is given (logging, latching an error, memory). Every
 * hook returns an fmi2Status; a hook that latches an error (fmu_fail) makes the call fmi2Error
 * whatever it returns. No hook is called while the instance is in the error state, except
 * fmu_model_free, fmu_model_reset and fmu_model_state_restore.
 */
#ifndef FMU_MODEL_H
#define FMU_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "fmi2Functions.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The instance as the glue sees it (opaque). */
typedef struct FmuContext FmuContext;

/* Phases of an instance (what the glue may ask with fmu_phase). */
typedef enum {
    FMU_INSTANTIATED = 0, /* after fmi2Instantiate / fmi2Reset */
    FMU_INITIALIZATION,   /* between fmi2EnterInitializationMode and fmi2ExitInitializationMode */
    FMU_STEPPING,         /* after fmi2ExitInitializationMode (slaveInitialized) */
    FMU_TERMINATED        /* after fmi2Terminate */
} FmuPhase;

/* -- what the generic layer gives the glue --------------------------------------------------- */
/* Memory through the master's callbacks (zeroed; calloc/free when the master gives none: FMI 3.0). */
void *fmu_alloc(FmuContext *c, size_t bytes);
void fmu_free(FmuContext *c, void *p);
/* A message to the master's logger (printf-style): Warning/Discard/Error/Fatal always, OK only with
 * logging on (category logAll). */
void fmu_log(FmuContext *c, fmi2Status status, const char *fmt, ...)
#if defined(__GNUC__) || defined(__clang__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* Log with status Error and latch the error state (the first message is kept); returns fmi2Error. */
fmi2Status fmu_fail(FmuContext *c, const char *fmt, ...)
#if defined(__GNUC__) || defined(__clang__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* 1 when the instance is in the (latched) error state. */
int fmu_in_error(const FmuContext *c);
FmuPhase fmu_phase(const FmuContext *c);
/* The start time of fmi2SetupExperiment (s; 0 before it). */
double fmu_start_time(const FmuContext *c);
/* Python's repr() of a double (shortest round trip: "20000.0", "1e-08", "inf", "nan") into buf. */
const char *fmu_repr_double(double x, char *buf, size_t size);
/* FNV-1a (64-bit) of ``n`` bytes: the checksum of a serialized FMU state (fmu_common.c). */
uint64_t fmu_fnv1a(const unsigned char *p, size_t n);
/* The resource folder of a resource ``location`` into ``out`` (room for strlen(location) + 3 chars); returns its
 * length. A plain path is taken as it is; a file URI ("file:///abs", "file:/abs", "file://localhost/abs",
 * "file://host/share" -> "//host/share", "file:///C:/dir" -> "C:/dir") is percent-decoded. Trailing separators
 * dropped. */
size_t fmu_resource_path(const char *location, char *out);
/* The file at ``path`` (UTF-8) read whole into memory of fmu_alloc, ``pad`` zero bytes after it; its size in
 * *size (set before the memory is asked for). NULL, nothing logged, with *why one of: */
#define FMU_FILE_UNOPENED 1   /* it cannot be opened */
#define FMU_FILE_UNREADABLE 2 /* its size or its bytes cannot be read */
#define FMU_FILE_NO_MEMORY 3  /* no memory for it */
unsigned char *fmu_read_file(FmuContext *c, const char *path, size_t pad, size_t *size, int *why);

/* -- what the glue provides (one model per FMU binary) ------------------------------------------ */
/* A new model for the FMU unpacked at ``resource_dir`` (a plain path, no trailing '/'); checks the
 * master's ``guid``. NULL after logging why (fmu_log with fmi2Error). */
void *fmu_model_instantiate(FmuContext *c, const char *guid, const char *resource_dir);
void fmu_model_free(FmuContext *c, void *model);
/* Back to the start values, as freshly instantiated (the error state is cleared by the caller). */
fmi2Status fmu_model_reset(FmuContext *c, void *model);
/* fmi2SetReal of one variable (the phase from fmu_phase). */
fmi2Status fmu_model_set_real(FmuContext *c, void *model, fmi2ValueReference vr, fmi2Real value);
/* fmi2GetReal of nvr variables. */
fmi2Status fmu_model_get_real(FmuContext *c, void *model, const fmi2ValueReference vr[], size_t nvr,
                              fmi2Real value[]);
/* fmi2EnterInitializationMode (the phase is already initialization): the run will start at ``start_time``. */
fmi2Status fmu_model_enter_init(FmuContext *c, void *model, double start_time);
/* fmi2ExitInitializationMode: the run starts at ``start_time`` (s). */
fmi2Status fmu_model_exit_init(FmuContext *c, void *model, double start_time);
/* fmi2DoStep from t (the FMU's time, checked) by h (> 0, finite, checked). fmi2OK: now at t + h;
 * fmi2Discard: the model is as it was at t (logged by the glue); fmi2Error: fmu_fail was called. */
fmi2Status fmu_model_do_step(FmuContext *c, void *model, double t, double h);
/* The time (s) of the run time's last grid point before the model's time (dense output, docs/runtime.md);
 * NaN when the model's time is on the grid. */
double fmu_model_grid_time(const void *model);
/* The model's part of an FMU state: a fixed number of bytes, saved and restored verbatim (the
 * generic layer checks size, version, GUID and checksum of a serialized state first). */
size_t fmu_model_state_size(const void *model);
void fmu_model_state_save(const void *model, void *bytes);
/* Restore a saved part; fmi2Error (after fmu_fail) if it is unusable. */
fmi2Status fmu_model_state_restore(FmuContext *c, void *model, const void *bytes);

#ifdef __cplusplus
}
#endif
#endif

/*
 * Minimal declarations of the part of OSP libcosimc's C API that cosim_master.c uses.
 *
 * Written for the libcosimc.so shipped in the libcosimpy 0.0.6 wheel, which reports
 * libcosimc 0.11.2 / libcosim 0.11.2 (cosim_libcosimc_version / cosim_libcosim_version).
 * Checked against the public cosim.h of libcosimc 0.11.x and libcosimpy's ctypes bindings:
 *   - time points and durations are int64 nanoseconds;
 *   - a slave index is an int, a value reference a uint32;
 *   - functions returning int give 0 on success and -1 on error (pointer-returning ones NULL);
 *   - enums are plain C enums (4-byte ints on x86-64), declared here as int32_t with the
 *     numeric values of the library's enumerators;
 *   - the variable description struct is char[1024] followed by four 4-byte fields.
 * Only x86-64 Linux (LP64, System V ABI) is intended.
 */
#ifndef COSIM_MASTER_COSIM_API_H
#define COSIM_MASTER_COSIM_API_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef int64_t cosim_time_point; /* nanoseconds */
typedef int64_t cosim_duration;   /* nanoseconds */
typedef int64_t cosim_step_number;
typedef uint32_t cosim_value_reference;
typedef int cosim_slave_index;

/* Opaque handles. */
typedef struct cosim_execution_s cosim_execution;
typedef struct cosim_slave_s cosim_slave;
typedef struct cosim_observer_s cosim_observer;
typedef struct cosim_manipulator_s cosim_manipulator;

/* cosim_variable_type */
enum {
    CM_VARIABLE_TYPE_REAL = 0,
    CM_VARIABLE_TYPE_INTEGER = 1,
    CM_VARIABLE_TYPE_STRING = 2,
    CM_VARIABLE_TYPE_BOOLEAN = 3
};

/* cosim_variable_causality */
enum {
    CM_CAUSALITY_INPUT = 0,
    CM_CAUSALITY_PARAMETER = 1,
    CM_CAUSALITY_OUTPUT = 2,
    CM_CAUSALITY_CALCULATED_PARAMETER = 3,
    CM_CAUSALITY_LOCAL = 4,
    CM_CAUSALITY_INDEPENDENT = 5
};

/* cosim_log_severity_level */
enum {
    CM_LOG_TRACE = 0,
    CM_LOG_DEBUG = 1,
    CM_LOG_INFO = 2,
    CM_LOG_WARNING = 3,
    CM_LOG_ERROR = 4,
    CM_LOG_FATAL = 5
};

#define CM_NAME_MAX_SIZE 1024 /* SLAVE_NAME_MAX_SIZE in the library */

/* cosim_variable_description */
typedef struct {
    char name[CM_NAME_MAX_SIZE];
    cosim_value_reference reference;
    int32_t type;        /* CM_VARIABLE_TYPE_* */
    int32_t causality;   /* CM_CAUSALITY_* */
    int32_t variability; /* 0 constant, 1 fixed, 2 tunable, 3 discrete, 4 continuous */
} cosim_variable_description;

/* cosim_version (returned by value: 12 bytes, in registers) */
typedef struct {
    int major;
    int minor;
    int patch;
} cosim_version;

_Static_assert(sizeof(cosim_variable_description) == CM_NAME_MAX_SIZE + 16, "variable description layout");
_Static_assert(sizeof(cosim_version) == 12, "version layout");

/* Errors (thread-local in the library: read them from the thread that made the failing call). */
int cosim_last_error_code(void);
const char* cosim_last_error_message(void);

/* Versions. */
cosim_version cosim_libcosim_version(void);
cosim_version cosim_libcosimc_version(void);

/* Logging (Boost.Log underneath). */
int cosim_log_setup_simple_console_logging(void);
void cosim_log_set_output_level(int level);

/* Execution with the fixed-step algorithm. */
cosim_execution* cosim_execution_create(cosim_time_point start_time, cosim_duration step_size);
int cosim_execution_destroy(cosim_execution* execution);
int cosim_execution_step(cosim_execution* execution, size_t num_steps);

/* Slaves. The execution keeps its own reference to an added slave; the handle from
 * cosim_local_slave_create must still be released with cosim_local_slave_destroy. */
cosim_slave* cosim_local_slave_create(const char* fmu_path, const char* instance_name);
int cosim_local_slave_destroy(cosim_slave* slave);
cosim_slave_index cosim_execution_add_slave(cosim_execution* execution, cosim_slave* slave);
int cosim_slave_get_num_variables(cosim_execution* execution, cosim_slave_index slave);
int cosim_slave_get_variables(cosim_execution* execution, cosim_slave_index slave,
                              cosim_variable_description variables[], size_t num_variables);
int cosim_execution_set_real_initial_value(cosim_execution* execution, cosim_slave_index slave,
                                           cosim_value_reference vr, double value);

/* Observers. */
cosim_observer* cosim_last_value_observer_create(void);
cosim_observer* cosim_buffered_time_series_observer_create(size_t buffer_size);
int cosim_execution_add_observer(cosim_execution* execution, cosim_observer* observer);
int cosim_observer_start_observing(cosim_observer* observer, cosim_slave_index slave, int type,
                                   cosim_value_reference vr);
int cosim_observer_stop_observing(cosim_observer* observer, cosim_slave_index slave, int type,
                                  cosim_value_reference vr);
int cosim_observer_slave_get_real(cosim_observer* observer, cosim_slave_index slave,
                                  const cosim_value_reference variables[], size_t nv, double values[]);
/* Returns the number of samples read. */
int64_t cosim_observer_slave_get_real_samples(cosim_observer* observer, cosim_slave_index slave,
                                              cosim_value_reference vr, cosim_step_number from_step,
                                              size_t n_samples, double values[], cosim_step_number steps[],
                                              cosim_time_point times[]);
int cosim_observer_destroy(cosim_observer* observer);

/* Override manipulator (real-value overrides applied before every step). */
cosim_manipulator* cosim_override_manipulator_create(void);
int cosim_execution_add_manipulator(cosim_execution* execution, cosim_manipulator* manipulator);
int cosim_manipulator_slave_set_real(cosim_manipulator* manipulator, cosim_slave_index slave,
                                     const cosim_value_reference variables[], size_t nv, const double values[]);
int cosim_manipulator_destroy(cosim_manipulator* manipulator);

#ifdef __cplusplus
}
#endif

#endif

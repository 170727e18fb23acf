/*
 * Layer: a companion's physics (CompanionModel, companion.h) under companion_base.c. May use: the C library
 * (libm) and companion.h (fmu_repr_double of fmu_model.h for messages).
 *
 * The ArmLoadProfile FMU's physics: the arm torque through four breakpoints (time_k, torque_k) joined by
 * raised-cosine segments, held before the first and after the last:
 *
 *   T(t) = T_{i-1} + (T_i - T_{i-1}) * 0.5 * (1 - cos(pi * s)),  s = (t - t_{i-1}) / (t_i - t_{i-1})
 *
 * The output after fmi2DoStep(t, h) is T(t + h); in initialization, T(start time). The breakpoints are FMI
 * parameters; their per-build defaults are the start values of the variable table (resources/companion.bin).
 * Decreasing breakpoint times are refused at fmi2EnterInitializationMode (fmi2Error, latched).
 */
#include <math.h>
#include <stdio.h>

#include "companion.h"

#define N_POINTS 4
#define N_VARS (2 * N_POINTS + 1)
#define PI 3.141592653589793 /* math.pi */

static const char *const NAMES[N_VARS] = {"time_1",   "time_2",   "time_3",   "time_4",    "torque_1",
                                          "torque_2", "torque_3", "torque_4", "arm_torque"};

/* b2b_companion_profile.check_breakpoints */
static int check_breakpoints(const double *times, char *why, size_t size) {
    char a[32], b[32];
    int i;
    for (i = 1; i < N_POINTS; i++)
        if (times[i] < times[i - 1]) {
            snprintf(why, size, "breakpoint time_%d = %s s is before time_%d = %s s (the times must not decrease)",
                     i + 1, fmu_repr_double(times[i], a, sizeof a), i, fmu_repr_double(times[i - 1], b, sizeof b));
            return 1;
        }
    return 0;
}

/* b2b_companion_profile.arm_torque */
static double arm_torque(double t, const double *times, const double *torques) {
    int i;
    if (t <= times[0]) return torques[0];
    for (i = 1; i < N_POINTS; i++)
        if (t < times[i]) {
            double s = (t - times[i - 1]) / (times[i] - times[i - 1]);
            return torques[i - 1] + (torques[i] - torques[i - 1]) * 0.5 * (1.0 - cos(PI * s));
        }
    return torques[N_POINTS - 1];
}

static int initialize(Companion *m, double start_time, char *why, size_t size) {
    double *v = m->value;
    if (check_breakpoints(v, why, size)) return 1;
    v[2 * N_POINTS] = arm_torque(start_time, v, v + N_POINTS);
    return 0;
}

static void advance(Companion *m, double t, double h) {
    double *v = m->value;
    v[2 * N_POINTS] = arm_torque(t + h, v, v + N_POINTS);
}

const CompanionModel COMPANION_MODEL = {"ArmLoadProfile", N_VARS, NAMES, 0, initialize, advance};

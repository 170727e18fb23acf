/*
 * Layer: the companion FMUs' glue interface. May use: the C library and fmu_model.h (the Co-Simulation core's
 * hooks, under the FMI 2.0 layer fmi2_cs.c).
 *
 * The companion FMUs' common glue (companion_base.c): the hooks of fmu_model.h for a model with a table of
 * Real variables (value reference = table index); each companion (motor_fmu.c, load_profile_fmu.c) brings
 * only its physics: a CompanionModel.
 *
 * Per-build data (the variable table: names, causalities, units, start values, ranges; and the GUID) is in
 * the FMU's resources/companion.bin, written by fmu_src/b2b_export/companions.py from its
 * variable tables (KINDS, one source of truth). Little-endian:
 *   "B2BCOMP1", uint32 version (1), uint32 n_vars, uint32 G, the GUID (G bytes),
 *   n_vars x { uint32 causality (0 input, 1 parameter, 2 output), uint32 N, name (N bytes),
 *              uint32 U, unit (U bytes), float64 start, float64 lo, float64 hi (NaN: an output) }.
 *
 * The model's part of an FMU state: float64 values[n_vars], then the model's own bytes (state_size).
 */
#ifndef COMPANION_H
#define COMPANION_H

#include <stddef.h>

#include "fmu_model.h"

#define COMPANION_INPUT 0
#define COMPANION_PARAMETER 1
#define COMPANION_OUTPUT 2
#define COMPANION_WHY 512

typedef struct {
    char name[64];
    char unit[32];
    int causality;
    double start, lo, hi;
} CompanionVar;

typedef struct {
    int n;
    CompanionVar *vars;
    double *value; /* (n) by value reference */
    void *priv;    /* the model's own bytes (CompanionModel.state_size), saved in FMU states verbatim */
} Companion;

typedef struct {
    const char *model_identifier;
    int n_vars;
    const char *const *names; /* the variable names the glue expects, by value reference */
    size_t state_size;        /* bytes of the model's own part (plain data) */
    /* The initial state and outputs from the inputs and parameters at ``start_time``; 0, or 1 with the
     * problem in ``why`` (then the error is latched). */
    int (*initialize)(Companion *m, double start_time, char *why, size_t size);
    /* From t to t + h with the inputs held; updates the outputs. */
    void (*advance)(Companion *m, double t, double h);
} CompanionModel;

/* Defined by each companion's glue. */
extern const CompanionModel COMPANION_MODEL;


#endif

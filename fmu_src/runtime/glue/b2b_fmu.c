/*
 * Layer: the gearbox FMU's model glue, the hooks of fmu_model.h over the model run time (b2b_model.h), under
 * both FMI layers (fmi2_cs.c, fmi3_cs.c) through the Co-Simulation core. May use: the C library, b2b_model.h
 * and fmu_model.h (what the core gives the glue); nothing FMI but the hooks' types.
 *
 * What the gearbox FMU does in both versions: one double per value reference
 * (start values from the data image's interface table), range checks with the messages of
 * b2b_planetary/solvers/interface.py problem(), provisional outputs in initialization mode, the ISO 6336
 * warning (once per instance, the flag part of the FMU state), the step and its failure messages
 * (b2b_planetary/solvers/solver.py Solver.failure).
 *
 * The model's part of an FMU state (fmu_model_state_size bytes, native byte order):
 *   int64 has_state (1 after fmi2ExitInitializationMode), int64 warned (the ISO 6336 warning given),
 *   float64 initial motor speed, float64 initial arm torque (the inputs of the initial state),
 *   float64 values[n_vars] (every variable by value reference), float64 state[b2b_state_size].
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "b2b_model.h"
#include "fmu_model.h"

#define MODEL_FILE "b2b_model.bin"
#define NEWTON_TOL 1e-10
#define NEWTON_MAX_ITER 30
#define PROBLEM_BYTES 512
#define STATE_HEAD 4 /* int64/float64 fields before the values */

typedef struct {
    unsigned char *image;
    size_t image_size;
    B2BData d;
    void *model_block; /* as allocated (the model sits 16-byte aligned inside) */
    B2BModel *m;
    int64_t n_vars, n_state, first_out, vr_w, vr_tq, vr_p;
    double *values;  /* (n_vars) */
    double *state;   /* (n_state) the solver state once initialized */
    double *scratch; /* (n_state) the provisional state */
    int64_t has_state, warned;
    double init_w, init_tq;
    int provisional_valid;
    double provisional_key[2 + B2B_N_PARAMS];
} Glue;

/* ------------------------------------------------------------------------------------------- */
/* Loading.                                                                                     */

/* The image at ``path`` into memory of the callbacks; NULL after logging. */
static unsigned char *read_image(FmuContext *c, const char *path, size_t *size) {
    int why = 0;
    unsigned char *buf = fmu_read_file(c, path, 8, size, &why);
    if (buf == NULL && why == FMU_FILE_NO_MEMORY)
        fmu_log(c, fmi2Error, "fmi2Instantiate: out of memory reading %s (%ld bytes)", path, (long)*size);
    else if (buf == NULL)
        fmu_log(c, fmi2Error, "fmi2Instantiate: cannot %s the model data %s",
                why == FMU_FILE_UNOPENED ? "open" : "read", path);
    return buf;
}

static void release(FmuContext *c, Glue *g) {
    if (g == NULL) return;
    fmu_free(c, g->values);
    fmu_free(c, g->state);
    fmu_free(c, g->scratch);
    fmu_free(c, g->model_block);
    fmu_free(c, g->image);
    fmu_free(c, g);
}

static void start_values(Glue *g) {
    int64_t i;
    for (i = 0; i < g->n_vars; i++) g->values[i] = g->d.var_start[i];
    for (i = 0; i < g->n_state; i++) g->state[i] = g->scratch[i] = 0.0;
    g->has_state = 0;
    g->warned = 0;
    g->init_w = g->init_tq = NAN;
    g->provisional_valid = 0;
}

void *fmu_model_instantiate(FmuContext *c, const char *guid, const char *resource_dir) {
    char path[4096], err[512];
    Glue *g;
    size_t bytes;
    const B2BData *d;
    if (snprintf(path, sizeof path, "%s/%s", resource_dir, MODEL_FILE) >= (int)sizeof path) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: the resource path is too long");
        return NULL;
    }
    g = fmu_alloc(c, sizeof *g);
    if (g == NULL) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    g->image = read_image(c, path, &g->image_size);
    if (g->image == NULL) {
        release(c, g);
        return NULL;
    }
    err[0] = '\0';
    if (b2b_data_parse(&g->d, g->image, g->image_size, err, sizeof err) != 0) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: %s: %s", path, err);
        release(c, g);
        return NULL;
    }
    d = &g->d;
    if (guid == NULL || d->guid == NULL || strcmp(guid, d->guid) != 0) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: GUID mismatch: the master gives %s, this FMU's model data is %s",
                guid ? guid : "(null)", d->guid ? d->guid : "(none)");
        release(c, g);
        return NULL;
    }
    g->n_vars = d->n_vars;
    g->n_state = b2b_state_size(d);
    g->first_out = d->vr_first_output;
    g->vr_w = d->vr_motor_speed;
    g->vr_tq = d->vr_arm_torque;
    g->vr_p = d->vr_first_param;
    if (g->n_vars <= 0 || g->first_out < 0 || g->first_out + b2b_n_outputs(d) != g->n_vars || g->vr_w < 0 ||
        g->vr_w >= g->n_vars || g->vr_tq < 0 || g->vr_tq >= g->n_vars || g->vr_p < 0 ||
        g->vr_p + B2B_N_PARAMS > g->n_vars || g->n_state <= B2B_I_U) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: %s: the interface table does not fit the model (%ld variables, "
                "%ld outputs from %ld)", path, (long)g->n_vars, (long)b2b_n_outputs(d), (long)g->first_out);
        release(c, g);
        return NULL;
    }
    bytes = b2b_model_bytes(d);
    g->model_block = fmu_alloc(c, bytes + 16);
    g->values = fmu_alloc(c, (size_t)g->n_vars * sizeof(double));
    g->state = fmu_alloc(c, (size_t)g->n_state * sizeof(double));
    g->scratch = fmu_alloc(c, (size_t)g->n_state * sizeof(double));
    if (g->model_block == NULL || g->values == NULL || g->state == NULL || g->scratch == NULL) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: out of memory (model of %lu bytes)", (unsigned long)bytes);
        release(c, g);
        return NULL;
    }
    {
        uintptr_t a = ((uintptr_t)g->model_block + 15u) & ~(uintptr_t)15u;
        g->m = b2b_model_init((void *)a, d);
    }
    if (g->m == NULL) {
        fmu_log(c, fmi2Error, "fmi2Instantiate: the model could not be set up");
        release(c, g);
        return NULL;
    }
    start_values(g);
    return g;
}

void fmu_model_free(FmuContext *c, void *model) { release(c, (Glue *)model); }

fmi2Status fmu_model_reset(FmuContext *c, void *model) {
    (void)c;
    start_values((Glue *)model);
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------- */
/* Variables.                                                                                   */

static int is_switch(const Glue *g, int64_t vr) {
    return vr == g->vr_p + B2B_P_HUNG_MASS || vr == g->vr_p + B2B_P_OUTPUT_FILTER;
}
static int is_param(const Glue *g, int64_t vr) { return g->d.var_causality[vr] == B2B_CAUSALITY_PARAMETER; }

/* Why ``value`` is not acceptable for ``vr`` (interface.py problem()); 0 if it is. */
static int problem(const Glue *g, int64_t vr, double value, char *buf, size_t size) {
    const B2BData *d = &g->d;
    double lo = d->var_lo[vr], hi = d->var_hi[vr];
    /* the every-step path (an input inside its range): no name look-up, no formatting */
    if (d->var_causality[vr] != B2B_CAUSALITY_OUTPUT && lo <= value && value <= hi &&
        (!is_switch(g, vr) || value == lo || value == hi))
        return 0;
    const char *name = b2b_data_var_name(d, vr), *unit = b2b_data_var_unit(d, vr);
    char v[32];
    if (d->var_causality[vr] == B2B_CAUSALITY_OUTPUT || isnan(lo) || isnan(hi)) {
        snprintf(buf, size, "%s is an output and cannot be set", name);
        return 1;
    }
    fmu_repr_double(value, v, sizeof v);
    if (!isfinite(value)) {
        snprintf(buf, size, "%s = %s %s is not a finite number (allowed range [%.10g, %.10g] %s)", name, v, unit, lo,
                 hi, unit);
        return 1;
    }
    if (!(lo <= value && value <= hi)) {
        const char *why = b2b_data_var_reason(d, vr);
        snprintf(buf, size, "%s = %s %s is outside the allowed range [%.10g, %.10g] %s%s%s%s", name, v, unit, lo, hi,
                 unit, why && *why ? " (" : "", why && *why ? why : "", why && *why ? ")" : "");
        return 1;
    }
    if (is_switch(g, vr) && value != lo && value != hi) {
        int filter = vr == g->vr_p + B2B_P_OUTPUT_FILTER;
        snprintf(buf, size, "%s = %s is a switch: %g (%s) or %g (%s)", name, v, lo, filter ? "sample" : "off", hi,
                 filter ? "mean" : "on");
        return 1;
    }
    return 0;
}

fmi2Status fmu_model_set_real(FmuContext *c, void *model, fmi2ValueReference vr, fmi2Real value) {
    Glue *g = (Glue *)model;
    char why[PROBLEM_BYTES], v[32];
    int64_t i = (int64_t)vr;
    if (i >= g->n_vars) return fmu_fail(c, "fmi2SetReal: valueReference %lu cannot be set (not an input or parameter)",
                                        (unsigned long)vr);
    if (g->d.var_causality[i] == B2B_CAUSALITY_OUTPUT)
        return fmu_fail(c, "fmi2SetReal: %s cannot be set (not an input or parameter)", b2b_data_var_name(&g->d, i));
    if (is_param(g, i) && fmu_phase(c) >= FMU_STEPPING) {
        const char *name = b2b_data_var_name(&g->d, i);
        return fmu_fail(c, "fmi2SetReal(%s = %s): parameter %s is fixed and cannot change after initialization",
                        name, fmu_repr_double(value, v, sizeof v), name);
    }
    g->values[i] = value; /* kept even when refused, as the Python slave did */
    if (problem(g, i, value, why, sizeof why)) return fmu_fail(c, "fmi2SetReal: %s", why);
    return fmi2OK;
}

static void current_params(const Glue *g, B2BParams *p) {
    int k;
    memset(p, 0, sizeof *p);
    for (k = 0; k < B2B_N_PARAMS; k++) p->value[k] = g->values[g->vr_p + k];
    p->tol = NEWTON_TOL;
    p->max_iter = NEWTON_MAX_ITER;
}

/* Make the model's parameters the variables' (no work when they already are). */
static void use_params(Glue *g) {
    B2BParams want, have;
    current_params(g, &want);
    b2b_model_get_params(g->m, &have);
    if (memcmp(want.value, have.value, sizeof want.value) != 0 || want.tol != have.tol ||
        want.max_iter != have.max_iter)
        b2b_model_set_params(g->m, &want);
}

/* What a solver failure means (solver.py Solver.failure). */
static void describe(const Glue *g, int rc, const B2BInfo *info, char *buf, size_t size) {
    const char *coord = info->coordinate >= 0 && info->coordinate < g->d.n
                            ? b2b_data_coordinate_name(&g->d, info->coordinate)
                            : "?";
    switch (rc) {
    case B2B_NEWTON_FAILED:
        snprintf(buf, size, "Newton iterations did not converge at t = %.9g s, coordinate %s", info->time, coord);
        break;
    case B2B_NOT_FINITE:
        snprintf(buf, size,
                 "state diverged (non-finite, or a relative displacement beyond %g m) at t = %.9g s, coordinate %s",
                 B2B_U_LIMIT, info->time, coord);
        break;
    case B2B_STATICS_FAILED:
        snprintf(buf, size, "the static equilibrium did not converge (coordinate %s)", coord);
        break;
    case B2B_BAD_INPUT:
        snprintf(buf, size,
                 "the solver refused the step (status %d: its end is before the state's time t = %.17g s, not finite, "
                 "or more than %d internal steps)",
                 rc, info->time, B2B_MAX_INTERNAL_STEPS);
        break;
    default: snprintf(buf, size, "solver status %d", rc); break;
    }
}

/* The inputs' and parameters' first problem (0: none). */
static int first_problem(const Glue *g, char *buf, size_t size) {
    int k;
    if (problem(g, g->vr_w, g->values[g->vr_w], buf, size)) return 1;
    if (problem(g, g->vr_tq, g->values[g->vr_tq], buf, size)) return 1;
    for (k = 0; k < B2B_N_PARAMS; k++)
        if (problem(g, g->vr_p + k, g->values[g->vr_p + k], buf, size)) return 1;
    return 0;
}

/* Outputs in initialization mode: those of the initial state for the current inputs and parameters. */
static void provisional_outputs(FmuContext *c, Glue *g) {
    double key[2 + B2B_N_PARAMS];
    char why[PROBLEM_BYTES];
    B2BInfo info;
    int k, rc;
    key[0] = g->values[g->vr_w];
    key[1] = g->values[g->vr_tq];
    for (k = 0; k < B2B_N_PARAMS; k++) key[2 + k] = g->values[g->vr_p + k];
    if (g->provisional_valid && memcmp(key, g->provisional_key, sizeof key) == 0) return;
    if (first_problem(g, why, sizeof why)) {
        fmu_log(c, fmi2Warning, "outputs not yet computable in initialization mode: %s", why);
        return;
    }
    use_params(g);
    memset(&info, 0, sizeof info);
    rc = b2b_initial_state(g->m, key[0], key[1], g->scratch, &info);
    if (rc != B2B_OK) {
        describe(g, rc, &info, why, sizeof why);
        fmu_log(c, fmi2Warning, "outputs not yet computable in initialization mode: %s", why);
        return;
    }
    b2b_outputs(g->m, g->scratch, g->values + g->first_out);
    memcpy(g->provisional_key, key, sizeof key);
    g->provisional_valid = 1;
}

fmi2Status fmu_model_get_real(FmuContext *c, void *model, const fmi2ValueReference vr[], size_t nvr,
                              fmi2Real value[]) {
    Glue *g = (Glue *)model;
    fmi2Status s = fmi2OK;
    size_t i;
    if (!g->has_state) {
        for (i = 0; i < nvr; i++)
            if ((int64_t)vr[i] >= g->first_out && (int64_t)vr[i] < g->n_vars) {
                provisional_outputs(c, g);
                break;
            }
    }
    for (i = 0; i < nvr; i++) {
        if ((int64_t)vr[i] < g->n_vars) {
            value[i] = g->values[vr[i]];
        } else {
            value[i] = NAN;
            if (s != fmi2Error)
                fmu_log(c, fmi2Error, "fmi2GetReal: valueReference %lu does not exist (this FMU has %ld variables)",
                        (unsigned long)vr[i], (long)g->n_vars);
            s = fmi2Error;
        }
    }
    return s;
}

/* ------------------------------------------------------------------------------------------- */
/* Initialization and stepping.                                                                 */

static void check_iso(FmuContext *c, Glue *g, double tq) {
    char v[32];
    if (tq > g->d.iso_limit && !g->warned) {
        g->warned = 1;
        fmu_log(c, fmi2Warning,
                "%s = %s %s exceeds the ISO 6336 limit of %g %s for these gears (still inside the mesh tables; "
                "warned once)",
                b2b_data_var_name(&g->d, g->vr_tq), fmu_repr_double(tq, v, sizeof v),
                b2b_data_var_unit(&g->d, g->vr_tq), g->d.iso_limit, b2b_data_var_unit(&g->d, g->vr_tq));
    }
}

fmi2Status fmu_model_enter_init(FmuContext *c, void *model, double start_time) {
    (void)c;
    (void)model;
    (void)start_time;
    return fmi2OK; /* the gearbox initializes at fmi2ExitInitializationMode */
}

fmi2Status fmu_model_exit_init(FmuContext *c, void *model, double start_time) {
    Glue *g = (Glue *)model;
    char why[PROBLEM_BYTES];
    B2BInfo info;
    double w = g->values[g->vr_w], tq = g->values[g->vr_tq];
    int rc;
    if (first_problem(g, why, sizeof why)) return fmu_fail(c, "fmi2ExitInitializationMode: %s", why);
    use_params(g);
    memset(&info, 0, sizeof info);
    rc = b2b_initial_state(g->m, w, tq, g->state, &info);
    if (rc != B2B_OK) {
        describe(g, rc, &info, why, sizeof why);
        return fmu_fail(c, "fmi2ExitInitializationMode failed: the initial state: %s", why);
    }
    g->state[B2B_I_T] = start_time;
    g->has_state = 1;
    g->init_w = w;
    g->init_tq = tq;
    check_iso(c, g, tq);
    b2b_outputs(g->m, g->state, g->values + g->first_out);
    return fmi2OK;
}

fmi2Status fmu_model_do_step(FmuContext *c, void *model, double t, double h) {
    Glue *g = (Glue *)model;
    double w = g->values[g->vr_w], tq = g->values[g->vr_tq];
    char why[PROBLEM_BYTES], bt[32], bh[32];
    B2BInfo info;
    int rc;
    if (!g->has_state) return fmu_fail(c, "fmi2DoStep called before fmi2ExitInitializationMode");
    {
        double dt = g->values[g->vr_p + B2B_P_INTERNAL_STEP], most = dt * (double)B2B_MAX_INTERNAL_STEPS;
        if (!(h <= most)) {
            char bm[32], bd[32];
            fmu_repr_double(h, bh, sizeof bh);
            fmu_repr_double(most, bm, sizeof bm);
            fmu_repr_double(dt, bd, sizeof bd);
            return fmu_fail(c,
                            "fmi2DoStep: communication step size h = %s s needs more than %d internal steps of "
                            "internal_step = %s s (allowed range (0, %s] s); step refused",
                            bh, B2B_MAX_INTERNAL_STEPS, bd, bm);
        }
    }
    check_iso(c, g, tq);
    g->state[B2B_I_T] = t;
    memset(&info, 0, sizeof info);
    rc = b2b_step(g->m, g->state, w, tq, t + h, g->values + g->first_out, &info);
    if (rc == B2B_OK) return fmi2OK;
    describe(g, rc, &info, why, sizeof why);
    fmu_repr_double(t, bt, sizeof bt);
    fmu_repr_double(h, bh, sizeof bh);
    if (rc == B2B_NEWTON_FAILED || rc == B2B_NOT_FINITE) { /* the state is the step's start: a retry may work */
        fmu_log(c, fmi2Discard, "fmi2DoStep(t = %s s, h = %s s): solver failed: %s; the state is the one at t = %s s",
                bt, bh, why, bt);
        return fmi2Discard;
    }
    return fmu_fail(c, "fmi2DoStep(t = %s s, h = %s s): %s", bt, bh, why);
}

double fmu_model_grid_time(const void *model) {
    const Glue *g = (const Glue *)model;
    int64_t base = b2b_base_size(&g->d); /* then the grid flag and the grid state (b2b_model.h) */
    return g->state[base] != 0.0 ? g->state[base + 1 + B2B_I_T] : NAN;
}

/* ------------------------------------------------------------------------------------------- */
/* The model's part of an FMU state.                                                            */

size_t fmu_model_state_size(const void *model) {
    const Glue *g = (const Glue *)model;
    return (size_t)(STATE_HEAD + g->n_vars + g->n_state) * 8u;
}

void fmu_model_state_save(const void *model, void *bytes) {
    const Glue *g = (const Glue *)model;
    unsigned char *p = (unsigned char *)bytes;
    memcpy(p, &g->has_state, 8);
    memcpy(p + 8, &g->warned, 8);
    memcpy(p + 16, &g->init_w, 8);
    memcpy(p + 24, &g->init_tq, 8);
    memcpy(p + 32, g->values, (size_t)g->n_vars * 8u);
    memcpy(p + 32 + (size_t)g->n_vars * 8u, g->state, (size_t)g->n_state * 8u);
}

fmi2Status fmu_model_state_restore(FmuContext *c, void *model, const void *bytes) {
    Glue *g = (Glue *)model;
    const unsigned char *p = (const unsigned char *)bytes;
    int64_t has_state, warned;
    memcpy(&has_state, p, 8);
    memcpy(&warned, p + 8, 8);
    if ((has_state != 0 && has_state != 1) || (warned != 0 && warned != 1))
        return fmu_fail(c, "fmi2SetFMUstate: the state is not valid for this FMU (flags %ld, %ld)", (long)has_state,
                        (long)warned);
    g->has_state = has_state;
    g->warned = warned;
    memcpy(&g->init_w, p + 16, 8);
    memcpy(&g->init_tq, p + 24, 8);
    memcpy(g->values, p + 32, (size_t)g->n_vars * 8u);
    memcpy(g->state, p + 32 + (size_t)g->n_vars * 8u, (size_t)g->n_state * 8u);
    g->provisional_valid = 0;
    /* The parameters are the state's (it may come from an instance set up differently); the damping
     * follows from the state array (b2b_step takes it at state[5 + 3n]). */
    if (g->has_state) use_params(g);
    return fmi2OK;
}

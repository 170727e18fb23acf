/* The model instance's layout, shared by the model's C files only (callers see B2BModel as opaque).
 *
 * Layer: the model run time (model/): the rig's physics, the bottom of the C run time; the instance's layout,
 * private to the model's C files. May use: b2b_model.h; nothing FMI and nothing of the run time's other parts.
 */
#ifndef B2B_INTERNAL_H
#define B2B_INTERNAL_H

#include "b2b_model.h"

/* Columns of a mesh's manufacturing-error row (b2b_planetary/mesh/mesh_errors.py). */
#define B2B_COEF_OFFSET 0
#define B2B_COEF_RUNOUT 1
#define B2B_COEF_RUNOUT_PHASE 2
#define B2B_COEF_PITCH 3
#define B2B_COEF_PITCH_ANGLE 4
#define B2B_COEF_TEETH 5
#define B2B_COEF_HALF_BASE 6
#define B2B_COEF_HALF_TOP 7
#define B2B_N_COEFS 8
#define B2B_DOF_RUNOUT 0
#define B2B_DOF_PITCH 1
#define B2B_DOF_CARRIER 2

#define B2B_PI 3.141592653589793
#define B2B_TWO_PI 6.283185307179586

struct B2BModel {
    B2BData d; /* a copy of the views (the image itself is the caller's) */
    B2BParams p;
    double damping_torque; /* the torque of ``damping`` (NaN: not yet taken) */
    /* the integrator's scheme (b2b_newmark.c): ga_on 0 Newmark, 1 generalized-alpha with these coefficients */
    int ga_on;
    double ga_am, ga_af, ga_beta, ga_gamma;
    /* parameter-dependent model data */
    double *mass_per_torque; /* (n) kg per N·m, the hung mass */
    double *damping;         /* (n, n) N·s/m */
    /* integrator scratch */
    double *linear, *jacobian, *core_matrix;
    double *u, *u_prev, *v_prev, *a_prev, *rhs_fixed, *rhs, *solution, *damped, *core_rhs;
    double *phases, *force_offset, *tangent, *mesh_error;
    double *mesh_force, *mesh_stiffness, *mesh_deflection, *mesh_phase;
    double *backup; /* (state size) the state before a step */
    double *provisional; /* (base size) the dense output's step beyond the communication point */
    double *out_scratch; /* (outputs) the "mean" filter's samples */
    /* the "mean" filter within one call: the last node's time and accelerations, their integral since t0 */
    double mean_t, mean_last[B2B_MAX_ACCEL_OUTPUTS], mean_sum[B2B_MAX_ACCEL_OUTPUTS];
    double *leaf_work; /* (leaf_block·(n_core + 1)) a planet block's inverse times its couplings */
    /* (blocks, n_core) the core positions each planet block couples to (its own set's central members), from the
     * structural non-zeros, ascending; leaf_ncols (blocks) how many. Set once at b2b_model_init. */
    int64_t *leaf_cols, *leaf_ncols;
    int64_t *cells; /* (meshes) table cell of each mesh deflection, -1: no contact */
    /* statics and mean-stiffness scratch */
    double *st_jac, *st_rhs, *st_k, *st_f, *st_kmean;
    double *ms_lo, *ms_hi, *ms_k; /* (mean_stiffness_phases) */
    int64_t *st_free;
};

/* b2b_data.c: where the state's blocks are (b2b_model.h) */

int64_t b2b_flag_offset(const B2BData *d);
int64_t b2b_grid_offset(const B2BData *d);
int64_t b2b_filter_offset(const B2BData *d);

/* b2b_sensors.c: the outputs of a base block (no filter); the acceleration outputs' indices (their count) */
void b2b_sample_outputs(B2BModel *m, const double *state, double *out);
int64_t b2b_accel_outputs(const B2BData *d, int64_t *idx);

/* b2b_mesh.c */
double b2b_table_force(const B2BData *d, int64_t mt, double phase, double delta, double *k);
int64_t b2b_table_locate_cell(const B2BData *d, int64_t mt, double delta, int64_t guess);
void b2b_table_cell_affine(const B2BData *d, int64_t mt, double phase, int64_t cell, double *c, double *k);
void b2b_mesh_phases(const B2BData *d, const double *u, double s, double *ph_out);
double b2b_mesh_deflection(const B2BData *d, const double *u, int64_t j);
void b2b_mesh_errors(const B2BData *d, const double *u, double s, double *e_out);
int b2b_errors_turn(const B2BData *d);
int b2b_has_errors(const B2BData *d);
void b2b_mesh_state(const B2BData *d, const double *u, double s, double *f_out, double *k_out, double *d_out,
                    double *ph_out, double *e_out);

#endif

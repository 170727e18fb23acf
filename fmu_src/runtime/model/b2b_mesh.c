/* The mesh law and the meshes' state: the LTCA force tables F(phase, delta), the mesh phases from the
 * gear angles, the manufacturing errors along the lines of action, the phase-averaged stiffness.
 * The operations follow b2b_planetary/mesh/mesh_law.py and mesh_errors.py one for one (their numpy
 * versions are the independent reference). docs/model.md §2 gives the physics.
 *
 * Layer: the model run time (model/): the rig's physics, the bottom of the C run time. May use: the C library
 * (libm) and b2b_internal.h (b2b_model.h); nothing FMI and nothing of the run time's other parts.
 */
#include <math.h>

#include "b2b_internal.h"

/* The two phase rows around ``phase`` (cycles, periodic) and the weight of the second. */
static void phase_cell(double phase, int64_t n_phi, int64_t *i0, int64_t *i1, double *w) {
    double p = (phase - floor(phase)) * (double)n_phi;
    int64_t a = (int64_t)p;
    if (a > n_phi - 1) a = n_phi - 1;
    int64_t b = a + 1;
    if (b == n_phi) b = 0;
    *i0 = a;
    *i1 = b;
    *w = p - (double)a;
}

/* Force (N) of mesh type ``mt`` at ``phase`` and deflection ``delta`` (m), tangent stiffness in *k.
 * Bilinear in (phase, delta) on a deflection grid with nodes at dmax·(j/(D-1))². */
double b2b_table_force(const B2BData *d, int64_t mt, double phase, double delta, double *k) {
    if (delta <= 0.0) {
        *k = 0.0;
        return 0.0;
    }
    int64_t nd = d->n_delta, i0, i1;
    double w;
    phase_cell(phase, d->n_phase, &i0, &i1, &w);
    double dmax = d->delta_max[mt];
    double sx = sqrt(delta / dmax) * (double)(nd - 1);
    int64_t j0 = (int64_t)sx;
    if (j0 > nd - 2) j0 = nd - 2;
    double q0 = (double)j0 / ((double)nd - 1.0), q1 = (double)(j0 + 1) / ((double)nd - 1.0);
    double d0 = dmax * (q0 * q0);
    double d1 = dmax * (q1 * q1);
    const double *f = d->force_table + mt * d->n_phase * nd;
    double f00 = f[i0 * nd + j0], f10 = f[i1 * nd + j0];
    double k0 = (f[i0 * nd + j0 + 1] - f00) / (d1 - d0);
    double k1 = (f[i1 * nd + j0 + 1] - f10) / (d1 - d0);
    *k = (1.0 - w) * k0 + w * k1;
    return (1.0 - w) * (f00 + k0 * (delta - d0)) + w * (f10 + k1 * (delta - d0));
}

/* Affine law f = c + k·delta of the table on deflection cell ``cell`` at ``phase``. */
void b2b_table_cell_affine(const B2BData *d, int64_t mt, double phase, int64_t cell, double *c, double *k) {
    int64_t i0, i1, nd = d->n_delta;
    double w;
    phase_cell(phase, d->n_phase, &i0, &i1, &w);
    const double *slope = d->slope_table + mt * d->n_phase * (nd - 1);
    const double *f = d->force_table + mt * d->n_phase * nd;
    double kk = (1.0 - w) * slope[i0 * (nd - 1) + cell] + w * slope[i1 * (nd - 1) + cell];
    *c = (1.0 - w) * f[i0 * nd + cell] + w * f[i1 * nd + cell] - kk * d->delta_nodes[mt * nd + cell];
    *k = kk;
}

/* Deflection cell of ``delta`` (-1: contact lost): ``guess`` when it holds it (no square root). */
int64_t b2b_table_locate_cell(const B2BData *d, int64_t mt, double delta, int64_t guess) {
    if (delta <= 0.0) return -1;
    int64_t nd = d->n_delta;
    const double *node = d->delta_nodes + mt * nd;
    if (guess >= 0 && node[guess] <= delta && (guess == nd - 2 || delta < node[guess + 1])) return guess;
    int64_t j0 = (int64_t)(sqrt(delta / node[nd - 1]) * ((double)nd - 1.0));
    return j0 > nd - 2 ? nd - 2 : j0;
}

/* Mesh phases (cycles) from the gear angles at (u, s). */
void b2b_mesh_phases(const B2BData *d, const double *u, double s, double *ph_out) {
    for (int64_t j = 0; j < d->n_meshes; j++) {
        double ph = d->phase_offsets[j];
        for (int q = 0; q < 2; q++) {
            int64_t i = d->phase_dofs[2 * j + q];
            ph += d->phase_coefs[2 * j + q] * (d->rigid[i] * s + u[i]) * d->inv_radii[i];
        }
        ph_out[j] = ph;
    }
}

/* Deflection (m) of mesh j at u, without the errors. */
double b2b_mesh_deflection(const B2BData *d, const double *u, int64_t j) {
    double x = 0.0;
    int64_t w = d->mesh_width;
    for (int64_t q = 0; q < w; q++) x += d->mesh_coefs[w * j + q] * u[d->mesh_dofs[w * j + q]];
    return x;
}

/* Error displacement (m) of one mesh with error row c at the absolute angles (rad) of its central member,
 * of the member with the pitch error and of its carrier: run-out as a sine, a pitch error as a trapezoid
 * pulse in tooth pitches of the member. */
static double error_displacement(double theta_runout, double theta_pitch, double theta_carrier, const double *c) {
    double e = c[B2B_COEF_OFFSET];
    if (c[B2B_COEF_RUNOUT] != 0.0) e += c[B2B_COEF_RUNOUT] * sin(theta_runout - theta_carrier + c[B2B_COEF_RUNOUT_PHASE]);
    if (c[B2B_COEF_PITCH] != 0.0) {
        double x = theta_pitch - theta_carrier + c[B2B_COEF_PITCH_ANGLE];
        x -= B2B_TWO_PI * floor(x / B2B_TWO_PI + 0.5); /* wrap to [-pi, pi) */
        double y = fabs(x) * c[B2B_COEF_TEETH] / B2B_TWO_PI; /* pitches from the line of centres */
        double hb = c[B2B_COEF_HALF_BASE], ht = c[B2B_COEF_HALF_TOP];
        if (y <= ht)
            e += c[B2B_COEF_PITCH];
        else if (y < hb)
            e += c[B2B_COEF_PITCH] * (hb - y) / (hb - ht);
    }
    return e;
}

static double angle_of(const B2BData *d, const double *u, double s, int64_t i) {
    return (d->rigid[i] * s + u[i]) * d->inv_radii[i];
}

void b2b_mesh_errors(const B2BData *d, const double *u, double s, double *e_out) {
    for (int64_t j = 0; j < d->n_meshes; j++) {
        const double *c = d->error_coefs + B2B_N_COEFS * j;
        if (c[B2B_COEF_RUNOUT] != 0.0 || c[B2B_COEF_PITCH] != 0.0) {
            const int64_t *dof = d->error_dofs + 3 * j;
            e_out[j] = error_displacement(angle_of(d, u, s, dof[B2B_DOF_RUNOUT]), angle_of(d, u, s, dof[B2B_DOF_PITCH]),
                                          angle_of(d, u, s, dof[B2B_DOF_CARRIER]), c);
        } else {
            e_out[j] = c[B2B_COEF_OFFSET];
        }
    }
}

/* True if any mesh's error turns with the gears (only then are errors evaluated per step). */
int b2b_errors_turn(const B2BData *d) {
    for (int64_t j = 0; j < d->n_meshes; j++) {
        const double *c = d->error_coefs + B2B_N_COEFS * j;
        if (c[B2B_COEF_RUNOUT] != 0.0 || c[B2B_COEF_PITCH] != 0.0) return 1;
    }
    return 0;
}

/* True if the rig has any manufacturing error. */
int b2b_has_errors(const B2BData *d) {
    for (int64_t j = 0; j < d->n_meshes; j++) {
        const double *c = d->error_coefs + B2B_N_COEFS * j;
        if (c[B2B_COEF_OFFSET] != 0.0 || c[B2B_COEF_RUNOUT] != 0.0 || c[B2B_COEF_PITCH] != 0.0) return 1;
    }
    return 0;
}

/* Deflection (without the errors), phase, force, tangent stiffness and error displacement of the meshes. */
void b2b_mesh_state(const B2BData *d, const double *u, double s, double *f_out, double *k_out, double *d_out,
                    double *ph_out, double *e_out) {
    b2b_mesh_phases(d, u, s, ph_out);
    b2b_mesh_errors(d, u, s, e_out);
    for (int64_t j = 0; j < d->n_meshes; j++) {
        double x = b2b_mesh_deflection(d, u, j);
        f_out[j] = b2b_table_force(d, d->mesh_type[j], ph_out[j], x + e_out[j], &k_out[j]);
        d_out[j] = x;
    }
}

/* numpy's pairwise summation (so that the mean equals numpy.mean's to the last bit). */
static double pairwise_sum(const double *a, int64_t n) {
    if (n < 8) {
        double s = 0.0; /* numpy starts from -0.0; equal for these sums of positive numbers */
        for (int64_t i = 0; i < n; i++) s += a[i];
        return s;
    }
    if (n <= 128) {
        double r[8];
        for (int q = 0; q < 8; q++) r[q] = a[q];
        int64_t i;
        for (i = 8; i < n - (n % 8); i += 8)
            for (int q = 0; q < 8; q++) r[q] += a[i + q];
        double s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) s += a[i];
        return s;
    }
    int64_t n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
}

/* Phase-averaged tangent stiffness (N/m) of mesh type mt at a quasi-static load (N): at each of the
 * phases (k + 1/2)/P the deflection that carries the load (bracket grown by doubling, then bisection
 * of every phase together until the widest bracket is below 1e-16 m), then the stiffness there. */
double b2b_mean_mesh_stiffness(const B2BModel *mc, int64_t mt, double load) {
    B2BModel *m = (B2BModel *)mc; /* scratch only */
    const B2BData *d = &m->d;
    int64_t np_ = d->mean_stiffness_phases;
    double *lo = m->ms_lo, *hi = m->ms_hi, *k = m->ms_k, kk;
    for (int64_t i = 0; i < np_; i++) {
        lo[i] = 0.0;
        hi[i] = d->delta_max[mt];
    }
    if (load > 0.0) {
        for (int it = 0; it < 60; it++) {
            int any = 0;
            for (int64_t i = 0; i < np_; i++) {
                double ph = ((double)i + 0.5) / (double)np_;
                if (b2b_table_force(d, mt, ph, hi[i], &kk) < load) {
                    hi[i] *= 2.0;
                    any = 1;
                }
            }
            if (!any) break;
        }
        for (int it = 0; it < 200; it++) {
            double widest = 0.0;
            for (int64_t i = 0; i < np_; i++) {
                double ph = ((double)i + 0.5) / (double)np_;
                double mid = 0.5 * (lo[i] + hi[i]);
                if (b2b_table_force(d, mt, ph, mid, &kk) < load)
                    lo[i] = mid;
                else
                    hi[i] = mid;
                if (hi[i] - lo[i] > widest) widest = hi[i] - lo[i];
            }
            if (widest < 1e-16) break;
        }
    }
    for (int64_t i = 0; i < np_; i++) {
        double ph = ((double)i + 0.5) / (double)np_;
        double delta = load > 0.0 ? 0.5 * (lo[i] + hi[i]) : 0.0;
        b2b_table_force(d, mt, ph, delta > 1e-15 ? delta : 1e-15, &k[i]);
    }
    return pairwise_sum(k, np_) / (double)np_;
}

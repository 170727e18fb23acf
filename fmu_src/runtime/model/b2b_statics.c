/* Initialization: the Rayleigh damping matrix from the mean mesh stiffness at a torque, the static
 * equilibrium under the initial arm torque on the non-linear mesh law with the manufacturing errors,
 * and the initial state. b2b_planetary/solvers/solver.py (Solver.static_equilibrium, damping_matrix) is the
 * numpy reference of the same equations.
 *
 * Layer: the model run time (model/): the rig's physics, the bottom of the C run time. May use: the C library
 * (libm) and b2b_internal.h (b2b_model.h); nothing FMI and nothing of the run time's other parts.
 */
#include <math.h>

#include "b2b_internal.h"

/* Mean mesh stiffness of every mesh (N/m) at the quasi-static load of arm torque tq: T/(N·r_br). */
static void mean_stiffness_at(B2BModel *m, double tq, double *k_out) {
    const B2BData *d = &m->d;
    double load = tq / ((double)d->n_planets * d->rb_ring);
    double k[2];
    for (int t = 0; t < 2; t++) k[t] = b2b_mean_mesh_stiffness(m, t, load);
    for (int64_t j = 0; j < d->n_meshes; j++) k_out[j] = k[d->mesh_type[j]];
}

/* a <- K_struct + G^T diag(k) G (n·n). */
static void stiffness_matrix(const B2BData *d, const double *k, double *a) {
    int64_t n = d->n, w = d->mesh_width;
    for (int64_t i = 0; i < n * n; i++) a[i] = d->stiffness[i];
    for (int64_t j = 0; j < d->n_meshes; j++)
        for (int64_t q = 0; q < w; q++)
            for (int64_t p = 0; p < w; p++)
                a[d->mesh_dofs[w * j + q] * n + d->mesh_dofs[w * j + p]] +=
                    k[j] * d->mesh_coefs[w * j + q] * d->mesh_coefs[w * j + p];
}

void b2b_model_use_damping(B2BModel *m, double tq) {
    if (m->damping_torque == tq) return;
    const B2BData *d = &m->d;
    int64_t n = d->n;
    double ref = d->damping_reference_torque;
    mean_stiffness_at(m, tq > ref ? tq : ref, m->st_kmean);
    stiffness_matrix(d, m->st_kmean, m->damping);
    double alpha = m->p.value[B2B_P_RAYLEIGH_MASS], beta = m->p.value[B2B_P_RAYLEIGH_STIFFNESS];
    for (int64_t i = 0; i < n; i++)
        for (int64_t j = 0; j < n; j++) {
            double mij = i == j ? d->mass[i] + m->mass_per_torque[i] * tq : 0.0;
            m->damping[i * n + j] = alpha * mij + beta * m->damping[i * n + j];
        }
    int64_t w = d->mesh_width;
    if (d->mesh_damping_ratio > 0.0) /* c_j = 2·zeta·sqrt(k_j·m_eq,j) along each mesh's line of action */
        for (int64_t j = 0; j < d->n_meshes; j++) {
            const int64_t *dof = d->mesh_dofs + w * j;
            const double *g = d->mesh_coefs + w * j;
            double inv = 0.0;
            for (int64_t q = 0; q < w; q++)
                if (dof[q] != d->motor_dof) inv += g[q] * g[q] / (d->mass[dof[q]] + m->mass_per_torque[dof[q]] * tq);
            double c = 2.0 * d->mesh_damping_ratio * sqrt(m->st_kmean[j] / inv);
            for (int64_t q = 0; q < w; q++)
                for (int64_t p = 0; p < w; p++) m->damping[dof[q] * n + dof[p]] += c * g[q] * g[p];
        }
    if (d->lateral) /* the bearings' and pins' dashpots */
        for (int64_t i = 0; i < n * n; i++) m->damping[i] += d->support_damping[i];
    m->damping_torque = tq;
}

const double *b2b_model_damping(const B2BModel *m, double *tq) {
    if (tq != NULL) *tq = m->damping_torque;
    return m->damping;
}

/* Solve a·x = b in place (a: nf·nf row major, overwritten; x in b): Gaussian elimination with
 * partial pivoting; 0 if singular. */
static int solve_dense(double *a, double *b, int64_t nf) {
    for (int64_t c = 0; c < nf; c++) {
        int64_t piv = c;
        for (int64_t r = c + 1; r < nf; r++)
            if (fabs(a[r * nf + c]) > fabs(a[piv * nf + c])) piv = r;
        if (!(a[piv * nf + c] != 0.0)) return 0;
        if (piv != c) {
            for (int64_t k = 0; k < nf; k++) {
                double t = a[c * nf + k];
                a[c * nf + k] = a[piv * nf + k];
                a[piv * nf + k] = t;
            }
            double t = b[c];
            b[c] = b[piv];
            b[piv] = t;
        }
        for (int64_t r = c + 1; r < nf; r++) {
            double f = a[r * nf + c] / a[c * nf + c];
            if (f == 0.0) continue;
            for (int64_t k = c; k < nf; k++) a[r * nf + k] -= f * a[c * nf + k];
            b[r] -= f * b[c];
        }
    }
    for (int64_t r = nf - 1; r >= 0; r--) {
        double s = b[r];
        for (int64_t k = r + 1; k < nf; k++) s -= a[r * nf + k] * b[k];
        b[r] = s / a[r * nf + r];
    }
    return 1;
}

/* The free-coordinate block of the n·n matrix ``full`` into ``out`` (nf·nf). */
static void free_block(const double *full, int64_t n, const int64_t *free_, int64_t nf, double *out) {
    for (int64_t i = 0; i < nf; i++)
        for (int64_t j = 0; j < nf; j++) out[i * nf + j] = full[free_[i] * n + free_[j]];
}

int b2b_static_equilibrium(B2BModel *m, double tq, double motor_angle, double *u, B2BInfo *info) {
    const B2BData *d = &m->d;
    int64_t n = d->n, nf = 0;
    double *jac = m->st_jac, *rhs = m->st_rhs, *k = m->st_k, *f = m->st_f, *full = m->linear;
    info->status = B2B_OK;
    info->time = 0.0;
    info->coordinate = -1;
    info->iterations = 0;
    for (int64_t i = 0; i < n; i++) {
        u[i] = 0.0;
        if (i != d->motor_dof) m->st_free[nf++] = i;
    }
    if (tq == 0.0 && !b2b_has_errors(d)) return B2B_OK; /* unloaded ideal teeth: every mesh just touching */
    /* first guess: the linear system at the mean stiffness (at 0 N·m, with errors only, the floor's) */
    mean_stiffness_at(m, tq > 0.0 ? tq : d->damping_reference_torque, m->st_kmean);
    stiffness_matrix(d, m->st_kmean, full);
    free_block(full, n, m->st_free, nf, jac);
    for (int64_t i = 0; i < nf; i++) rhs[i] = d->force_per_torque[m->st_free[i]] * tq;
    if (!solve_dense(jac, rhs, nf)) goto failed;
    for (int64_t i = 0; i < nf; i++) u[m->st_free[i]] = rhs[i];
    for (int it = 0; it < 100; it++) {
        info->iterations = it + 1;
        b2b_mesh_state(d, u, motor_angle, f, k, m->mesh_deflection, m->mesh_phase, m->mesh_error);
        /* residual K·u + G^T f - F and Jacobian K + G^T diag(max(k, 1e3)) G */
        for (int64_t i = 0; i < n; i++) {
            double r = 0.0;
            for (int64_t j = 0; j < n; j++) r += d->stiffness[i * n + j] * u[j];
            m->rhs[i] = r - d->force_per_torque[i] * tq;
        }
        for (int64_t j = 0; j < d->n_meshes; j++) {
            for (int64_t q = 0; q < d->mesh_width; q++)
                m->rhs[d->mesh_dofs[d->mesh_width * j + q]] += d->mesh_coefs[d->mesh_width * j + q] * f[j];
            k[j] = k[j] > 1e3 ? k[j] : 1e3;
        }
        stiffness_matrix(d, k, full);
        free_block(full, n, m->st_free, nf, jac);
        for (int64_t i = 0; i < nf; i++) rhs[i] = -m->rhs[m->st_free[i]];
        if (!solve_dense(jac, rhs, nf)) goto failed;
        double du_max = 0.0, u_max = 0.0;
        int64_t worst = 0;
        for (int64_t i = 0; i < nf; i++) {
            u[m->st_free[i]] += rhs[i];
            if (!(fabs(rhs[i]) <= du_max)) {
                du_max = fabs(rhs[i]);
                worst = m->st_free[i];
            }
        }
        for (int64_t i = 0; i < n; i++)
            if (fabs(u[i]) > u_max) u_max = fabs(u[i]);
        if (!(du_max == du_max) || !(u_max < 1e300)) {
            info->coordinate = worst;
            break;
        }
        if (du_max <= 1e-13 * (u_max + 1e-15)) return B2B_OK;
        info->coordinate = worst;
    }
failed:
    info->status = B2B_STATICS_FAILED;
    return B2B_STATICS_FAILED;
}

int b2b_initial_state(B2BModel *m, double w, double tq, double *state, B2BInfo *info) {
    const B2BData *d = &m->d;
    int64_t size = b2b_state_size(d);
    for (int64_t i = 0; i < size; i++) state[i] = 0.0;
    state[B2B_I_W] = w;
    state[B2B_I_TQ] = tq;
    state[B2B_I_U + 3 * d->n] = tq;
    b2b_model_use_damping(m, tq);
    return b2b_static_equilibrium(m, tq, 0.0, state + B2B_I_U, info);
}

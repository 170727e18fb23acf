/* The integrator: implicit Newmark, average acceleration (gamma = 1/2, beta = 1/4), with Newton on the
 * non-linear mesh forces (docs/model.md §3). b2b_planetary/solvers/newmark_reference.py is its numpy reference.
 *
 * Within one call the inputs ramp linearly from the values in the state to the targets, reached at t1
 * (first-order hold); the interval is cut into equal internal steps no longer than the internal step.
 * The table law is affine in the deflection inside one table cell, so each internal step is one linear
 * solve per set of cells: Newton linearises every mesh on the cell its deflection lies in and stops when
 * the solution stays in the same cells (then it is exact) or the update is below the tolerance, after
 * max_iter iterations at most. The mesh phases are taken at the predicted position of the step. The
 * mass follows the arm torque (the hung weights): M = mass + mpt·T at the step's end torque; the
 * dM/dt·du/dt term of a varying inertia is left out. No allocation: every array is the instance's.
 *
 * Numerical dissipation (parameter rho_inf, the spectral radius at infinite frequency): rho_inf = 1 is the
 * average-acceleration rule above, which keeps every mode undamped, the ~10 kHz ones the coarse internal step
 * barely resolves included; rho_inf < 1 is generalized-alpha (Chung & Hulbert 1993: am = (2ρ - 1)/(ρ + 1),
 * af = ρ/(ρ + 1), gamma = 1/2 - am + af, beta = (1 - am + af)²/4), second order, damping those high modes
 * and hardly the low ones. The same Newton, cells and solves serve both (predict, store_step).
 *
 * Layer: the model run time (model/): the rig's physics, the bottom of the C run time. May use: the C library
 * (libm) and b2b_internal.h (b2b_model.h); nothing FMI and nothing of the run time's other parts.
 */
#include <math.h>

#include "b2b_internal.h"

/* Solve a·x = b in place for symmetric positive definite a (n·n, overwritten); x in b; 0 if not SPD. */
static int cholesky_solve(double *a, double *b, int64_t n) {
    for (int64_t j = 0; j < n; j++) {
        double dj = a[j * n + j];
        for (int64_t k = 0; k < j; k++) dj -= a[j * n + k] * a[j * n + k];
        if (!(dj > 0.0)) return 0;
        dj = sqrt(dj);
        a[j * n + j] = dj;
        for (int64_t i = j + 1; i < n; i++) {
            double s = a[i * n + j];
            for (int64_t k = 0; k < j; k++) s -= a[i * n + k] * a[j * n + k];
            a[i * n + j] = s / dj;
        }
    }
    for (int64_t i = 0; i < n; i++) {
        double s = b[i];
        for (int64_t k = 0; k < i; k++) s -= a[i * n + k] * b[k];
        b[i] = s / a[i * n + i];
    }
    for (int64_t i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (int64_t k = i + 1; k < n; k++) s -= a[k * n + i] * b[k];
        b[i] = s / a[i * n + i];
    }
    return 1;
}

/* Solve the 3x3 symmetric positive definite a·x = b for several right-hand sides: ``b`` is 3 rows of
 * ``cols`` values (row stride ``stride``), overwritten by x; 0 if not SPD. Cholesky, unrolled. */
static int solve3(const double *a, double *b, int64_t cols, int64_t stride) {
    double l00 = a[0];
    if (!(l00 > 0.0)) return 0;
    l00 = sqrt(l00);
    double l10 = a[3] / l00, l20 = a[6] / l00;
    double l11 = a[4] - l10 * l10;
    if (!(l11 > 0.0)) return 0;
    l11 = sqrt(l11);
    double l21 = (a[7] - l20 * l10) / l11;
    double l22 = a[8] - l20 * l20 - l21 * l21;
    if (!(l22 > 0.0)) return 0;
    l22 = sqrt(l22);
    for (int64_t c = 0; c < cols; c++) {
        double y0 = b[c] / l00;
        double y1 = (b[stride + c] - l10 * y0) / l11;
        double y2 = (b[2 * stride + c] - l20 * y0 - l21 * y1) / l22;
        double x2 = y2 / l22;
        double x1 = (y1 - l21 * x2) / l11;
        b[c] = (y0 - l10 * x1 - l20 * x2) / l00;
        b[stride + c] = x1;
        b[2 * stride + c] = x2;
    }
    return 1;
}

/* The lateral-torsional form of schur_solve: each planet a 3x3 block (u, radial, tangential) coupled only to
 * the core; S = J_cc - sum_p J_cp J_pp^-1 J_pc, then the planets back from the core's solution. A planet
 * couples to its own set's central members only (9 of the rig's 17 core coordinates, found once by
 * leaf_couplings): the sums run over those (the others' terms are exact zeros). */
static int schur_solve_blocks(B2BModel *m) {
    const B2BData *d = &m->d;
    int64_t n = d->n, nc = d->n_core, nb = d->leaf_block;
    const double *jac = m->jacobian, *b = m->rhs;
    double *s = m->core_matrix, *bc = m->core_rhs, *x = m->solution, *work = m->leaf_work;
    int64_t stride = nc + 1; /* work: 3 rows of [J_pc | b_p] */
    for (int64_t i = 0; i < nc; i++) {
        bc[i] = b[d->core[i]];
        for (int64_t j = 0; j < nc; j++) s[i * nc + j] = jac[d->core[i] * n + d->core[j]];
    }
    double pp[9];
    for (int64_t l = 0; l < d->n_leaves; l += nb) {
        const int64_t *p = d->leaves + l;
        /* the coupled core coordinates (leaf_couplings), packed: work row a = [J_pc(cols) | b_p] */
        const int64_t *cols = m->leaf_cols + (l / nb) * nc;
        int64_t k = m->leaf_ncols[l / nb];
        for (int a = 0; a < 3; a++) {
            for (int c = 0; c < 3; c++) pp[3 * a + c] = jac[p[a] * n + p[c]];
            for (int64_t q = 0; q < k; q++) work[a * stride + q] = jac[p[a] * n + d->core[cols[q]]];
            work[a * stride + k] = b[p[a]];
        }
        if (!solve3(pp, work, k + 1, stride)) return 0;
        for (int64_t qi = 0; qi < k; qi++) {
            int64_t i = cols[qi], ci = d->core[i];
            double c0 = jac[ci * n + p[0]], c1 = jac[ci * n + p[1]], c2 = jac[ci * n + p[2]];
            for (int64_t qj = 0; qj < k; qj++)
                s[i * nc + cols[qj]] -= c0 * work[qj] + c1 * work[stride + qj] + c2 * work[2 * stride + qj];
            bc[i] -= c0 * work[k] + c1 * work[stride + k] + c2 * work[2 * stride + k];
        }
    }
    if (!cholesky_solve(s, bc, nc)) return 0;
    for (int64_t i = 0; i < nc; i++) x[d->core[i]] = bc[i];
    for (int64_t l = 0; l < d->n_leaves; l += nb) {
        const int64_t *p = d->leaves + l, *cols = m->leaf_cols + (l / nb) * nc;
        int64_t k = m->leaf_ncols[l / nb];
        for (int a = 0; a < 3; a++) {
            double acc = b[p[a]];
            for (int c = 0; c < 3; c++) pp[3 * a + c] = jac[p[a] * n + p[c]];
            for (int64_t q = 0; q < k; q++) acc -= jac[p[a] * n + d->core[cols[q]]] * bc[cols[q]];
            work[a] = acc;
        }
        if (!solve3(pp, work, 1, 1)) return 0;
        for (int a = 0; a < 3; a++) x[p[a]] = work[a];
    }
    return 1;
}

/* Solve jac·x = b: the planets (mutually uncoupled ``leaves``) eliminated first, then a dense Cholesky on
 * the ``core`` (Schur complement); 0 if not SPD. */
static int schur_solve(B2BModel *m) {
    const B2BData *d = &m->d;
    if (d->leaf_block == 3) return schur_solve_blocks(m);
    int64_t n = d->n, nc = d->n_core;
    const double *jac = m->jacobian, *b = m->rhs;
    double *s = m->core_matrix, *bc = m->core_rhs, *x = m->solution;
    for (int64_t i = 0; i < nc; i++) {
        bc[i] = b[d->core[i]];
        for (int64_t j = 0; j < nc; j++) s[i * nc + j] = jac[d->core[i] * n + d->core[j]];
    }
    for (int64_t l = 0; l < d->n_leaves; l++) {
        int64_t p = d->leaves[l];
        double inv = 1.0 / jac[p * n + p];
        double bp = b[p] * inv;
        for (int64_t i = 0; i < nc; i++) {
            double cip = jac[d->core[i] * n + p];
            if (cip != 0.0) {
                bc[i] -= cip * bp;
                double f = cip * inv;
                for (int64_t j = 0; j < nc; j++) s[i * nc + j] -= f * jac[p * n + d->core[j]];
            }
        }
    }
    if (!cholesky_solve(s, bc, nc)) return 0;
    for (int64_t i = 0; i < nc; i++) x[d->core[i]] = bc[i];
    for (int64_t l = 0; l < d->n_leaves; l++) {
        int64_t p = d->leaves[l];
        double acc = b[p];
        for (int64_t j = 0; j < nc; j++) acc -= jac[p * n + d->core[j]] * bc[j];
        x[p] = acc / jac[p * n + p];
    }
    return 1;
}

static void report(B2BInfo *info, int64_t status, double time, int64_t coordinate, int64_t iterations) {
    info->status = status;
    info->time = time;
    info->coordinate = coordinate;
    info->iterations = iterations;
}

/* linear <- c0·M + c1·C + K without the hung mass (fixed within a call), on the structural non-zeros;
 * the rest of the Jacobian is zeroed once (only the non-zeros are touched later). */
static void assemble_linear_part(B2BModel *m, double c0, double c1) {
    const B2BData *d = &m->d;
    int64_t n = d->n;
    for (int64_t i = 0; i < n * n; i++) m->jacobian[i] = 0.0;
    for (int64_t q = 0; q < d->nnz; q++) {
        int64_t i = d->nz_rows[q], j = d->nz_cols[q];
        m->linear[i * n + j] = c1 * m->damping[i * n + j] + d->stiffness[i * n + j];
        if (i == j) m->linear[i * n + j] += c0 * d->mass[i];
    }
}

/* The step's start (u_prev, v_prev, a_prev), the predicted unknown and the right-hand side without the
 * mesh forces. Newmark: (c0 M + c1 C + K) u + f_mesh(u) = F + M (c0 (un + h vn) + an) + C (c1 un + vn).
 * Generalized-alpha (Chung & Hulbert 1993): the unknown is u_a = (1 - af) u(t + h) + af un, at which the
 * stiffness and the mesh forces are taken; with the Newmark updates of a and v (beta, gamma) the balance
 * M a_(1-am) + C v_(1-af) + K u_a + f_mesh(u_a) = F_(1-af) has the same Jacobian form, c0 = (1 - am)/(beta h²
 * (1 - af)), c1 = gamma/(beta h), and the start's terms below. ``tq_new`` sets the hung mass, ``tq_force``
 * the load (the step's end, or its alpha point). */
static void predict(B2BModel *m, const double *state, double tq_new, double tq_force, double wdot, double h,
                    double c0, double c1) {
    const B2BData *d = &m->d;
    int64_t n = d->n;
    double *u = m->u, *un = m->u_prev, *vn = m->v_prev, *an = m->a_prev, *tmp = m->damped, *rhs0 = m->rhs_fixed;
    if (!m->ga_on) {
        for (int64_t i = 0; i < n; i++) {
            un[i] = state[B2B_I_U + i];
            vn[i] = state[B2B_I_U + n + i];
            an[i] = state[B2B_I_U + 2 * n + i];
            u[i] = un[i] + h * vn[i] + 0.5 * h * h * an[i];
            tmp[i] = c1 * un[i] + vn[i];
        }
        u[d->motor_dof] = 0.0;
        for (int64_t i = 0; i < n; i++) {
            double m_i = d->mass[i] + m->mass_per_torque[i] * tq_new;
            rhs0[i] = (d->force_per_torque[i] * tq_force - m_i * d->rigid[i] * wdot + m_i * (c0 * (un[i] + h * vn[i]) + an[i]));
        }
    } else {
        double af = m->ga_af, am = m->ga_am, be = m->ga_beta, ga = m->ga_gamma;
        double ka = (1.0 - am) * (0.5 / be - 1.0) - am;         /* M: the start's acceleration */
        double kv = -((1.0 - af) * (1.0 - ga / be) + af);       /* C: the start's velocity */
        double kva = -(1.0 - af) * h * (1.0 - 0.5 * ga / be);   /* C: the start's acceleration */
        for (int64_t i = 0; i < n; i++) {
            un[i] = state[B2B_I_U + i];
            vn[i] = state[B2B_I_U + n + i];
            an[i] = state[B2B_I_U + 2 * n + i];
            u[i] = un[i] + (1.0 - af) * (h * vn[i] + 0.5 * h * h * an[i]);
            tmp[i] = c1 * un[i] + kv * vn[i] + kva * an[i];
        }
        u[d->motor_dof] = 0.0;
        for (int64_t i = 0; i < n; i++) {
            double m_i = d->mass[i] + m->mass_per_torque[i] * tq_new;
            rhs0[i] = (d->force_per_torque[i] * tq_force - m_i * d->rigid[i] * wdot +
                       m_i * (c0 * (un[i] + (1.0 - af) * h * vn[i]) + ka * an[i]));
        }
    }
    for (int64_t q = 0; q < d->nnz; q++)
        rhs0[d->nz_rows[q]] += m->damping[d->nz_rows[q] * n + d->nz_cols[q]] * tmp[d->nz_cols[q]];
}

/* c0, c1 of a step of h: Newmark's 4/h², 2/h, or generalized-alpha's (predict). */
static void coefficients(const B2BModel *m, double h, double *c0, double *c1) {
    if (!m->ga_on) {
        *c0 = 4.0 / (h * h);
        *c1 = 2.0 / h;
    } else {
        *c0 = (1.0 - m->ga_am) / (m->ga_beta * h * h * (1.0 - m->ga_af));
        *c1 = m->ga_gamma / (m->ga_beta * h);
    }
}

/* The system linearised on the current cells: jacobian·u = rhs. */
static void assemble_step(B2BModel *m, double tq_new, double c0) {
    const B2BData *d = &m->d;
    int64_t n = d->n;
    double *cm = m->force_offset, *km = m->tangent, *jac = m->jacobian, *b = m->rhs;
    for (int64_t j = 0; j < d->n_meshes; j++) {
        if (m->cells[j] < 0) { /* contact lost */
            cm[j] = 0.0;
            km[j] = 0.0;
        } else {
            b2b_table_cell_affine(d, d->mesh_type[j], m->phases[j], m->cells[j], &cm[j], &km[j]);
            if (m->mesh_error[j] != 0.0) cm[j] += km[j] * m->mesh_error[j]; /* f = cm + km·(delta + e) */
        }
    }
    for (int64_t i = 0; i < n; i++) b[i] = m->rhs_fixed[i];
    for (int64_t q = 0; q < d->nnz; q++) {
        int64_t idx = d->nz_rows[q] * n + d->nz_cols[q];
        jac[idx] = m->linear[idx];
    }
    for (int64_t i = 0; i < n; i++)
        if (m->mass_per_torque[i] != 0.0) jac[i * n + i] += c0 * m->mass_per_torque[i] * tq_new;
    int64_t w = d->mesh_width;
    for (int64_t j = 0; j < d->n_meshes; j++)
        for (int64_t q = 0; q < w; q++) {
            int64_t dq = d->mesh_dofs[w * j + q];
            double cq = d->mesh_coefs[w * j + q];
            b[dq] -= cq * cm[j];
            for (int64_t p = 0; p < w; p++) jac[dq * n + d->mesh_dofs[w * j + p]] += km[j] * cq * d->mesh_coefs[w * j + p];
        }
}

/* u <- the solution; the largest change and the largest |u| (NaN-propagating). */
static void take_solution(B2BModel *m, double *du_max, double *u_max) {
    double dmax = 0.0, umax = 0.0;
    for (int64_t i = 0; i < m->d.n; i++) {
        double du = fabs(m->solution[i] - m->u[i]);
        if (du > dmax || du != du) dmax = du;
        m->u[i] = m->solution[i];
        if (fabs(m->u[i]) > umax) umax = fabs(m->u[i]);
    }
    *du_max = dmax;
    *u_max = umax;
}

/* Move the cells to those of the deflections at u; 1 if none moved. */
static int relocate_cells(B2BModel *m) {
    const B2BData *d = &m->d;
    int same = 1;
    for (int64_t j = 0; j < d->n_meshes; j++) {
        int64_t c = b2b_table_locate_cell(d, d->mesh_type[j], b2b_mesh_deflection(d, m->u, j) + m->mesh_error[j],
                                          m->cells[j]);
        if (c != m->cells[j]) {
            same = 0;
            m->cells[j] = c;
        }
    }
    return same;
}

static int64_t largest_coordinate(const B2BModel *m) {
    int64_t worst = 0;
    for (int64_t i = 0; i < m->d.n; i++)
        if (fabs(m->u[i]) > fabs(m->u[worst]) || m->u[i] != m->u[i]) worst = i;
    return worst;
}

/* Newton on the cells from ``cells`` and ``u``: 1 if converged; iterations added to *iters. */
static int newton(B2BModel *m, double tq_new, double c0, int64_t *iters) {
    for (int64_t it = 0; it < m->p.max_iter; it++) {
        (*iters)++;
        assemble_step(m, tq_new, c0);
        m->solution[m->d.motor_dof] = 0.0;
        if (!schur_solve(m)) return 0;
        double du_max, u_max;
        take_solution(m, &du_max, &u_max);
        if (!(du_max == du_max && u_max < 1e300)) return 0;
        int same = relocate_cells(m);
        if (same || du_max <= m->p.tol * (u_max + 1e-15)) return 1;
    }
    return 0;
}

/* Newmark update of u, du/dt, d²u/dt² into the state (generalized-alpha: u from the unknown u_a first, then
 * a and v by Newmark's beta and gamma); -1, or the first coordinate whose value is non-finite or beyond
 * B2B_U_LIMIT (the state is then partly written). */
static int64_t store_step(B2BModel *m, double *state, double h, double c0, double c1) {
    int64_t n = m->d.n;
    const double *u = m->u, *un = m->u_prev, *vn = m->v_prev, *an = m->a_prev;
    if (m->ga_on) {
        double af = m->ga_af, be = m->ga_beta, ga = m->ga_gamma;
        for (int64_t i = 0; i < n; i++) {
            double u_i = (u[i] - af * un[i]) / (1.0 - af);
            double a_i = (u_i - un[i] - h * vn[i]) / (be * h * h) - (0.5 / be - 1.0) * an[i];
            double v_i = vn[i] + h * ((1.0 - ga) * an[i] + ga * a_i);
            if (!(fabs(u_i) < B2B_U_LIMIT && isfinite(v_i) && isfinite(a_i))) return i;
            state[B2B_I_U + i] = u_i;
            state[B2B_I_U + n + i] = v_i;
            state[B2B_I_U + 2 * n + i] = a_i;
        }
        return -1;
    }
    for (int64_t i = 0; i < n; i++) {
        double a_i = c0 * (u[i] - un[i] - h * vn[i]) - an[i];
        double v_i = c1 * (u[i] - un[i]) - vn[i];
        if (!(fabs(u[i]) < B2B_U_LIMIT && isfinite(v_i) && isfinite(a_i))) return i;
        state[B2B_I_U + i] = u[i];
        state[B2B_I_U + n + i] = v_i;
        state[B2B_I_U + 2 * n + i] = a_i;
    }
    return -1;
}

/* The "mean" output filter: each acceleration output's mean over the communication step, the trapezoidal
 * integral of its values at the step's start, at every internal grid point inside it and at its end (the
 * outputs are linear between grid points, so that is their exact box-car mean). A box-car of length h has
 * nulls at multiples of 1/h: content near them (the ~10 kHz housing modes read every 1e-4 s) does not fold. */
static int filter_on(const B2BModel *m) { return m->p.value[B2B_P_OUTPUT_FILTER] != 0.0; }

static void mean_node(B2BModel *m, const double *st, double t, int first) {
    int64_t idx[B2B_MAX_ACCEL_OUTPUTS], k = b2b_accel_outputs(&m->d, idx);
    b2b_sample_outputs(m, st, m->out_scratch);
    for (int64_t i = 0; i < k; i++) {
        double v = m->out_scratch[idx[i]];
        if (first)
            m->mean_sum[i] = 0.0;
        else
            m->mean_sum[i] += 0.5 * (t - m->mean_t) * (m->mean_last[i] + v);
        m->mean_last[i] = v;
    }
    m->mean_t = t;
}

static void mean_store(B2BModel *m, double *state, double t0) {
    int64_t idx[B2B_MAX_ACCEL_OUTPUTS], k = b2b_accel_outputs(&m->d, idx), f = b2b_filter_offset(&m->d);
    mean_node(m, state, state[B2B_I_T], 0);
    for (int64_t i = 0; i < k; i++) state[f + 1 + i] = m->mean_sum[i] / (state[B2B_I_T] - t0);
    state[f] = 1.0;
}

/* One internal step of ``g`` (a state array, base layout) to t_new with the inputs at its end (w_new, tq_new),
 * the prescribed acceleration wdot over it and the motor angle s_new; c0, c1 of h (assemble_linear_part done).
 * ``first``: no previous cells to start Newton from. B2B_OK, or the failure reported in info. */
static int internal_step(B2BModel *m, double *g, double h, double c0, double c1, double t_new, double w_new,
                         double tq_new, double wdot, double s_new, int first, int turning, int64_t *iters,
                         B2BInfo *info) {
    const B2BData *d = &m->d;
    double s_at = s_new, tq_force = tq_new; /* where the balance is taken: the step's end, or its alpha point */
    if (m->ga_on) {
        s_at = (1.0 - m->ga_af) * s_new + m->ga_af * g[B2B_I_S];
        tq_force = (1.0 - m->ga_af) * tq_new + m->ga_af * g[B2B_I_TQ];
    }
    predict(m, g, tq_new, tq_force, wdot, h, c0, c1);
    b2b_mesh_phases(d, m->u, s_at, m->phases);
    if (turning) b2b_mesh_errors(d, m->u, s_at, m->mesh_error); /* like the phases, at the predicted position */
    for (int64_t j = 0; j < d->n_meshes; j++)
        /* the previous step's cells are the guess (within this call only: deterministic in the state) */
        m->cells[j] = b2b_table_locate_cell(d, d->mesh_type[j], b2b_mesh_deflection(d, m->u, j) + m->mesh_error[j],
                                            first ? -1 : m->cells[j]);
    if (!newton(m, tq_new, c0, iters)) {
        report(info, B2B_NEWTON_FAILED, t_new, largest_coordinate(m), *iters);
        return B2B_NEWTON_FAILED;
    }
    int64_t bad = store_step(m, g, h, c0, c1);
    if (bad >= 0) {
        report(info, B2B_NOT_FINITE, t_new, bad, *iters);
        return B2B_NOT_FINITE;
    }
    g[B2B_I_T] = t_new;
    g[B2B_I_S] = s_new;
    g[B2B_I_W] = w_new;
    g[B2B_I_TQ] = tq_new;
    g[B2B_I_SDD] = wdot;
    return B2B_OK;
}

/* A communication interval that is a whole number of internal steps from a state on the run time's grid:
 * |span/dt - q| <= 1e-9 for an integer q >= 1. Those are cut into q equal steps ending exactly on t1, as
 * before the dense output existed (the ordinary master's case keeps its numbers bit for bit). */
static int whole_steps(double span, double dt, double *q) {
    double x = span / dt, r = floor(x + 0.5);
    *q = r;
    return r >= 1.0 && fabs(x - r) <= 1e-9;
}

/* The first-order hold the inputs follow since the grid state: linear from (tg, vg) to (tc, vc), then from
 * (tc, vc) to (t1, v1), held at v1 after t1 (the next target is not known yet). */
typedef struct {
    double tg, tc, t1;
} Knots;

static double hold_at(const Knots *k, double vg, double vc, double v1, double t) {
    if (t >= k->t1) return v1;
    if (t <= k->tc) return k->tc > k->tg ? vg + (vc - vg) * ((t - k->tg) / (k->tc - k->tg)) : vc;
    return vc + (v1 - vc) * ((t - k->tc) / (k->t1 - k->tc));
}

/* The integral of the held input over [a, b] (exact: trapezoids between the knots). */
static double hold_integral(const Knots *k, double vg, double vc, double v1, double a, double b) {
    double cuts[4];
    int nc = 0;
    cuts[nc++] = a;
    if (k->tc > a && k->tc < b) cuts[nc++] = k->tc;
    if (k->t1 > a && k->t1 < b) cuts[nc++] = k->t1;
    cuts[nc++] = b;
    double sum = 0.0;
    for (int i = 0; i + 1 < nc; i++)
        sum += 0.5 * (cuts[i + 1] - cuts[i]) * (hold_at(k, vg, vc, v1, cuts[i]) + hold_at(k, vg, vc, v1, cuts[i + 1]));
    return sum;
}

/* What every advance needs before its first internal step of size h (c0, c1 its Newmark coefficients): the
 * linear part of the iteration matrix, and the mesh errors at the state ``at`` (for good if no error turns,
 * else replaced at each step). Returns whether an error turns. */
static int prepare_steps(B2BModel *m, double c0, double c1, const double *at) {
    const B2BData *d = &m->d;
    assemble_linear_part(m, c0, c1);
    int turning = b2b_errors_turn(d);
    b2b_mesh_errors(d, at + B2B_I_U, at[B2B_I_S], m->mesh_error);
    return turning;
}

/* Dense output (docs/runtime.md, "Communication steps"): the internal steps stay on the grid tg + k·dt of the
 * last grid state, whatever the master's cut; a communication point between two grid points is served by
 * interpolating linearly between the grid state before it and a step beyond it taken with the inputs held
 * at their targets. That step is provisional: the next call takes it again from the grid state with the
 * inputs it then knows. A step far shorter than dt thus costs one internal step and corrupts nothing (the
 * Newmark update 4/h²·(u − u_pred) of a step of 1e-16 s amplified round-off by 1e32). */
static int advance_dense(B2BModel *m, double *state, double w1, double tq1, double t1, double dt, B2BInfo *info) {
    const B2BData *d = &m->d;
    int64_t n = d->n, base = b2b_base_size(d);
    double *g = state + b2b_grid_offset(d), *next = m->provisional;
    if (state[b2b_flag_offset(d)] == 0.0)
        for (int64_t i = 0; i < base; i++) g[i] = state[i]; /* on the grid: the grid state is the state */
    Knots k = {g[B2B_I_T], state[B2B_I_T], t1};
    double wg = g[B2B_I_W], tqg = g[B2B_I_TQ], wc = state[B2B_I_W], tqc = state[B2B_I_TQ];
    double q, span = t1 - k.tg;
    int land = whole_steps(span, dt, &q);
    double full = land ? q : floor(span / dt);
    if (!(full + 1.0 <= (double)B2B_MAX_INTERNAL_STEPS + 1.0)) {
        report(info, B2B_BAD_INPUT, k.tc, -1, 0);
        return B2B_BAD_INPUT;
    }
    int64_t n_full = (int64_t)full;
    double h = land ? span / q : dt, c0, c1;
    coefficients(m, h, &c0, &c1);
    int turning = prepare_steps(m, c0, c1, g);
    int64_t iters = 0;
    int mean = filter_on(m);
    if (mean) mean_node(m, state, k.tc, 1);
    for (int64_t step = 0; step < n_full; step++) {
        double ta = g[B2B_I_T], tb = land && step == n_full - 1 ? t1 : k.tg + (double)(step + 1) * h;
        double w_new = hold_at(&k, wg, wc, w1, tb), tq_new = hold_at(&k, tqg, tqc, tq1, tb);
        double wdot = (w_new - g[B2B_I_W]) / (tb - ta);
        double s_new = g[B2B_I_S] + hold_integral(&k, wg, wc, w1, ta, tb);
        int rc = internal_step(m, g, h, c0, c1, tb, w_new, tq_new, wdot, s_new, step == 0, turning, &iters, info);
        if (rc != B2B_OK) return rc;
        if (mean && tb > k.tc && !(land && step == n_full - 1)) mean_node(m, g, tb, 0);
    }
    if (land) { /* on the grid again: the state is the grid state */
        for (int64_t i = 0; i < base; i++) state[i] = g[i];
        state[b2b_flag_offset(d)] = 0.0;
        if (mean) mean_store(m, state, k.tc);
        report(info, B2B_OK, t1, -1, iters);
        return B2B_OK;
    }
    /* the provisional step beyond t1, and the state at t1 between the two */
    for (int64_t i = 0; i < base; i++) next[i] = g[i];
    double ta = g[B2B_I_T], tb = ta + dt;
    double s_b = g[B2B_I_S] + hold_integral(&k, wg, wc, w1, ta, tb);
    int rc = internal_step(m, next, h, c0, c1, tb, w1, tq1, (w1 - g[B2B_I_W]) / dt, s_b, n_full == 0, turning,
                           &iters, info);
    if (rc != B2B_OK) return rc;
    double theta = (t1 - ta) / dt;
    for (int64_t i = B2B_I_U; i < B2B_I_U + 3 * n; i++) state[i] = g[i] + theta * (next[i] - g[i]);
    state[B2B_I_T] = t1;
    state[B2B_I_S] = g[B2B_I_S] + hold_integral(&k, wg, wc, w1, ta, t1);
    state[B2B_I_W] = w1;
    state[B2B_I_TQ] = tq1;
    state[B2B_I_SDD] = t1 > k.tc ? (w1 - wc) / (t1 - k.tc) : g[B2B_I_SDD];
    state[b2b_flag_offset(d)] = 1.0;
    if (mean) mean_store(m, state, k.tc);
    report(info, B2B_OK, t1, -1, iters);
    return B2B_OK;
}

int b2b_advance(B2BModel *m, double *state, double w_target, double tq_target, double t1, B2BInfo *info) {
    const B2BData *d = &m->d;
    b2b_model_use_damping(m, state[B2B_I_U + 3 * d->n]);
    double dt_max = m->p.value[B2B_P_INTERNAL_STEP];
    double t0 = state[B2B_I_T];
    double span = t1 - t0;
    if (!(span >= 0.0) || !isfinite(span) || !(dt_max > 0.0)) {
        report(info, B2B_BAD_INPUT, t0, -1, 0);
        return B2B_BAD_INPUT;
    }
    if (span == 0.0) { /* t + h == t in floating point: nothing to do (the inputs apply from the next step) */
        report(info, B2B_OK, t0, -1, 0);
        return B2B_OK;
    }
    double q;
    if (state[b2b_flag_offset(d)] != 0.0 || !whole_steps(span, dt_max, &q))
        return advance_dense(m, state, w_target, tq_target, t1, dt_max, info);
    if (!(q <= (double)B2B_MAX_INTERNAL_STEPS)) {
        report(info, B2B_BAD_INPUT, t0, -1, 0);
        return B2B_BAD_INPUT;
    }
    int64_t n_sub = (int64_t)q;
    double h = span / (double)n_sub;
    double w0 = state[B2B_I_W], tq0 = state[B2B_I_TQ];
    double wdot = (w_target - w0) / span;
    double tqdot = (tq_target - tq0) / span;
    double c0, c1;
    coefficients(m, h, &c0, &c1);
    int turning = prepare_steps(m, c0, c1, state);
    int64_t iters = 0;
    int mean = filter_on(m);
    if (mean) mean_node(m, state, t0, 1);
    for (int64_t step = 0; step < n_sub; step++) {
        double t_new, w_new, tq_new;
        if (step == n_sub - 1) {
            t_new = t1;
            w_new = w_target;
            tq_new = tq_target;
        } else {
            t_new = t0 + (double)(step + 1) * h;
            w_new = w0 + wdot * (double)(step + 1) * h;
            tq_new = tq0 + tqdot * (double)(step + 1) * h;
        }
        double s_new = state[B2B_I_S] + 0.5 * h * (state[B2B_I_W] + w_new);
        int rc = internal_step(m, state, h, c0, c1, t_new, w_new, tq_new, wdot, s_new, step == 0, turning, &iters,
                               info);
        if (rc != B2B_OK) return rc;
        if (mean && step < n_sub - 1) mean_node(m, state, t_new, 0);
    }
    if (mean) mean_store(m, state, t0);
    report(info, B2B_OK, state[B2B_I_T], -1, iters);
    return B2B_OK;
}

int b2b_step(B2BModel *m, double *state, double w, double tq, double t1, double *out, B2BInfo *info) {
    int64_t size = b2b_state_size(&m->d);
    for (int64_t i = 0; i < size; i++) m->backup[i] = state[i];
    int status = b2b_advance(m, state, w, tq, t1, info);
    if (status != B2B_OK) {
        for (int64_t i = 0; i < size; i++) state[i] = m->backup[i];
        return status;
    }
    b2b_outputs(m, state, out);
    return B2B_OK;
}

int64_t b2b_run(B2BModel *m, double *state, const double *w, const double *tq, const double *t_grid, int64_t n_grid,
                double *out, B2BInfo *info) {
    int64_t n_out = b2b_n_outputs(&m->d);
    report(info, B2B_OK, state[B2B_I_T], -1, 0);
    if (n_grid < 1) return 0;
    b2b_outputs(m, state, out);
    for (int64_t k = 0; k + 1 < n_grid; k++) {
        if (b2b_advance(m, state, w[k], tq[k], t_grid[k + 1], info) != B2B_OK) return k + 1;
        b2b_outputs(m, state, out + (k + 1) * n_out);
    }
    return n_grid;
}

/*
 * Layer: a companion's physics (CompanionModel, companion.h) under companion_base.c. May use: the C library
 * (libm) and companion.h (fmu_repr_double of fmu_model.h for messages).
 *
 * The SpeedControlledMotor FMU's physics: the PI speed-controlled DC motor (docs/harness.md, the SSP system;
 * tests/test_system_companions.py checks it against its closed-form responses):
 *
 *   x = (w, z), u = (w_set, T_load), dx/dt = A x + B u,  A = [[-kp/J, ki/J], [-1, 0]], B = [[kp/J, -1/J], [1, 0]]
 *   step: x(t + h) = Phi x(t) + Gamma u with [Phi Gamma] the top rows of expm([[A, B], [0, 0]] h)
 *   T_em = kp (w_set - w) + ki z,  i = T_em / k_t,  P_el = T_em w + R i^2,  P_shaft = T_load w
 *
 * expm as scipy.linalg.expm computes it for this 4x4 matrix: the scaling and squaring algorithm of Al-Mohy and
 * Higham (SIAM J. Matrix Anal. Appl. 31(3), 2009, Algorithm 5.1) with exact 1-norms (n = 4), Pade degree
 * 3/5/7/9/13, an LU solve with partial pivoting and s squarings. (Phi, Gamma) are kept for the last h
 * (PIMotor caches them by h; the values are the same). No per-build data beyond the variable table: the
 * parameters are FMI parameters (start values in the table).
 */
#include <math.h>
#include <string.h>

#include "companion.h"

enum { W_SET, T_LOAD, J, KP, KI, KT, R, W_OUT, T_EM, I_A, P_EL, P_SH, N_VARS };

static const char *const NAMES[N_VARS] = {
    "speed_setpoint", "load_torque", "rotor_inertia", "speed_gain", "integral_gain", "torque_constant",
    "armature_resistance", "shaft_speed", "electromagnetic_torque", "armature_current", "electrical_power",
    "shaft_power"};

typedef struct {
    double x[2];
    double j, kp, ki, kt, r; /* the parameters at initialization (PIMotor) */
    double cache_h;          /* the step of phi/gamma; 0: none */
    double phi[4], gamma[4]; /* row-major 2x2 */
} Motor;

/* -- expm of a 4x4 matrix (row-major) ------------------------------------------------------------ */
#define N 4
#define NN (N * N)

static void mul(const double *a, const double *b, double *c) {
    int i, j, k;
    for (i = 0; i < N; i++)
        for (j = 0; j < N; j++) {
            double s = 0.0;
            for (k = 0; k < N; k++) s += a[i * N + k] * b[k * N + j];
            c[i * N + j] = s;
        }
}

/* 1-norm: the largest column sum of absolute values. */
static double norm1(const double *a) {
    double best = 0.0;
    int i, j;
    for (j = 0; j < N; j++) {
        double s = 0.0;
        for (i = 0; i < N; i++) s += fabs(a[i * N + j]);
        if (s > best) best = s;
    }
    return best;
}

/* v <- |A|^T v, k times (after k spins from ones, max(v) = || |A|^k ||_1). */
static void spin(const double *absa, double *v, int k) {
    double w[N];
    int i, j;
    while (k-- > 0) {
        for (j = 0; j < N; j++) {
            double s = 0.0;
            for (i = 0; i < N; i++) s += absa[i * N + j] * v[i];
            w[j] = s;
        }
        memcpy(v, w, sizeof w);
    }
}

static double vmax(const double *v) {
    double best = 0.0;
    int i;
    for (i = 0; i < N; i++)
        if (v[i] > best) best = v[i];
    return best;
}

/* ell(A, m) of the algorithm: the extra squarings that bound the backward error's relative rounding. */
static int ell(double power_norm, double norm_a, double coeff, int two_m) {
    double x;
    if (!(power_norm > 0.0) || !(norm_a > 0.0)) return 0;
    x = ceil(log2(power_norm / norm_a / coeff) / two_m);
    return x > 0.0 ? (int)x : 0;
}

/* out <- sum_k c[k] * P[k] (P[k] NULL: the identity), n terms. */
static void combo(double *out, const double *const *p, const double *c, int n) {
    int i, k;
    for (i = 0; i < NN; i++) out[i] = 0.0;
    for (k = 0; k < n; k++)
        for (i = 0; i < NN; i++) {
            if (p[k] != NULL) out[i] += c[k] * p[k][i];
            else if (i % (N + 1) == 0) out[i] += c[k];
        }
}

/* x <- solve(a, b) (4 right-hand sides), Gaussian elimination with partial pivoting; 0 if singular. */
static int solve(double *a, double *b) {
    int i, j, k, p;
    for (k = 0; k < N; k++) {
        p = k;
        for (i = k + 1; i < N; i++)
            if (fabs(a[i * N + k]) > fabs(a[p * N + k])) p = i;
        if (a[p * N + k] == 0.0) return 0;
        if (p != k)
            for (j = 0; j < N; j++) {
                double t = a[k * N + j];
                a[k * N + j] = a[p * N + j];
                a[p * N + j] = t;
                t = b[k * N + j];
                b[k * N + j] = b[p * N + j];
                b[p * N + j] = t;
            }
        for (i = k + 1; i < N; i++) {
            double f = a[i * N + k] / a[k * N + k];
            a[i * N + k] = f;
            for (j = k + 1; j < N; j++) a[i * N + j] -= f * a[k * N + j];
            for (j = 0; j < N; j++) b[i * N + j] -= f * b[k * N + j];
        }
    }
    for (k = N - 1; k >= 0; k--)
        for (j = 0; j < N; j++) {
            double s = b[k * N + j];
            for (i = k + 1; i < N; i++) s -= a[k * N + i] * b[i * N + j];
            b[k * N + j] = s / a[k * N + k];
        }
    return 1;
}

/* The Pade degree m (3, 5, 7, 9 or 13) and, for 13, the scaling 2^-s (*s_out) of the scaling-and-squaring
 * method for A (Al-Mohy & Higham 2009); a8 = A^8 is computed when the degree needs it. */
static int pade_degree(const double *a, const double *a4, const double *a6, double *a8,
                       int *s_out) {
    static const double theta[5] = {1.495585217958292e-2, 2.539398330063230e-1, 9.504178996162932e-1,
                                    2.097847961257068e0, 5.371920351148152e0};
    static const double inv_c[5] = {100800.0, 10059033600.0, 4487938430976000.0, 5914384781877411840000.0,
                                    113250775606021113483283660800000000.0};
    const double u = ldexp(1.0, -53);
    double absa[NN], v[N], t1[NN];
    double norm_a, d4, d6, d8, d10, eta1, eta2, eta3, eta4;
    int i, s = 0;
    *s_out = 0;
    for (i = 0; i < NN; i++) absa[i] = fabs(a[i]);
    for (i = 0; i < N; i++) v[i] = 1.0;
    spin(absa, v, 1);
    norm_a = vmax(v);
    d4 = pow(norm1(a4), 0.25);
    d6 = pow(norm1(a6), 1.0 / 6.0);
    eta1 = fmax(d4, d6);
    spin(absa, v, 6); /* |A|^7 */
    if (eta1 < theta[0] && ell(vmax(v), norm_a, u * inv_c[0], 6) == 0) return 3;
    spin(absa, v, 4); /* |A|^11 */
    if (eta1 < theta[1] && ell(vmax(v), norm_a, u * inv_c[1], 10) == 0) return 5;
    mul(a4, a4, a8);
    d8 = pow(norm1(a8), 0.125);
    eta2 = fmax(d6, d8);
    spin(absa, v, 4); /* |A|^15 */
    if (eta2 < theta[2] && ell(vmax(v), norm_a, u * inv_c[2], 14) == 0) return 7;
    spin(absa, v, 4); /* |A|^19 */
    if (eta2 < theta[3] && ell(vmax(v), norm_a, u * inv_c[3], 18) == 0) return 9;
    mul(a6, a4, t1); /* A^10 */
    d10 = pow(norm1(t1), 0.1);
    eta3 = fmax(d8, d10);
    eta4 = fmin(eta2, eta3);
    {
        double x = ceil(log2(eta4 / theta[4]));
        s = x > 0.0 ? (int)x : 0;
    }
    if (s != 0) {
        double f = ldexp(1.0, -s);
        for (i = 0; i < NN; i++) absa[i] *= f;
        for (i = 0; i < N; i++) v[i] *= ldexp(1.0, -19 * s);
        norm_a *= f;
    }
    spin(absa, v, 8); /* |2^-s A|^27 */
    s += ell(vmax(v), norm_a, u * inv_c[4], 26);
    *s_out = s;
    return 13;
}

/* The Pade approximant's odd and even parts U, V of degree m (A scaled by 2^-s for m = 13). */
static void pade_terms(int m, int s, double *a, double *a2, double *a4, double *a6, const double *a8,
                       double *uu, double *vv) {
    static const double b3[4] = {120.0, 60.0, 12.0, 1.0};
    static const double b5[6] = {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0};
    static const double b7[8] = {17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0};
    static const double b9[10] = {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0,
                                  2162160.0, 110880.0, 3960.0, 90.0, 1.0};
    static const double b13[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                   1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
                                   33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0};
    double t1[NN], t2[NN];
    int i;
    switch (m) {
    case 3: {
        const double *pu[2] = {a2, NULL}, cu[2] = {b3[3], b3[1]};
        const double *pv[2] = {a2, NULL}, cv[2] = {b3[2], b3[0]};
        combo(t1, pu, cu, 2);
        mul(a, t1, uu);
        combo(vv, pv, cv, 2);
        break;
    }
    case 5: {
        const double *pu[3] = {a4, a2, NULL}, cu[3] = {b5[5], b5[3], b5[1]};
        const double *pv[3] = {a4, a2, NULL}, cv[3] = {b5[4], b5[2], b5[0]};
        combo(t1, pu, cu, 3);
        mul(a, t1, uu);
        combo(vv, pv, cv, 3);
        break;
    }
    case 7: {
        const double *pu[4] = {a6, a4, a2, NULL}, cu[4] = {b7[7], b7[5], b7[3], b7[1]};
        const double *pv[4] = {a6, a4, a2, NULL}, cv[4] = {b7[6], b7[4], b7[2], b7[0]};
        combo(t1, pu, cu, 4);
        mul(a, t1, uu);
        combo(vv, pv, cv, 4);
        break;
    }
    case 9: {
        const double *pu[5] = {a8, a6, a4, a2, NULL}, cu[5] = {b9[9], b9[7], b9[5], b9[3], b9[1]};
        const double *pv[5] = {a8, a6, a4, a2, NULL}, cv[5] = {b9[8], b9[6], b9[4], b9[2], b9[0]};
        combo(t1, pu, cu, 5);
        mul(a, t1, uu);
        combo(vv, pv, cv, 5);
        break;
    }
    default: {
        const double *p3[3] = {a6, a4, a2}, *p4[4] = {a6, a4, a2, NULL};
        const double cu1[3] = {b13[13], b13[11], b13[9]}, cu2[4] = {b13[7], b13[5], b13[3], b13[1]};
        const double cv1[3] = {b13[12], b13[10], b13[8]}, cv2[4] = {b13[6], b13[4], b13[2], b13[0]};
        if (s != 0) {
            for (i = 0; i < NN; i++) {
                a[i] = ldexp(a[i], -s);
                a2[i] = ldexp(a2[i], -2 * s);
                a4[i] = ldexp(a4[i], -4 * s);
                a6[i] = ldexp(a6[i], -6 * s);
            }
        }
        combo(t1, p3, cu1, 3);
        mul(a6, t1, t2);
        combo(t1, p4, cu2, 4);
        for (i = 0; i < NN; i++) t2[i] += t1[i];
        mul(a, t2, uu);
        combo(t1, p3, cv1, 3);
        mul(a6, t1, vv);
        combo(t1, p4, cv2, 4);
        for (i = 0; i < NN; i++) vv[i] += t1[i];
        break;
    }
    }
}

static int expm4(const double *a0, double *e) {
    double a[NN], a2[NN], a4[NN], a6[NN], a8[NN];
    double uu[NN], vv[NN], t1[NN], num[NN], den[NN];
    int i, m, s;
    memcpy(a, a0, sizeof a);
    mul(a, a, a2);
    mul(a2, a2, a4);
    mul(a4, a2, a6);
    m = pade_degree(a, a4, a6, a8, &s);
    pade_terms(m, s, a, a2, a4, a6, a8, uu, vv);
    for (i = 0; i < NN; i++) {
        den[i] = vv[i] - uu[i];
        num[i] = vv[i] + uu[i];
    }
    if (!solve(den, num)) return 0;
    for (i = 0; i < s; i++) {
        mul(num, num, t1);
        memcpy(num, t1, sizeof t1);
    }
    memcpy(e, num, sizeof num);
    return 1;
}

/* -- the motor ----------------------------------------------------------------------------------- */

static void transition(Motor *mo, double h) {
    double aug[NN], e[NN];
    int i;
    if (mo->cache_h == h) return;
    memset(aug, 0, sizeof aug);
    aug[0] = -mo->kp / mo->j;
    aug[1] = mo->ki / mo->j;
    aug[2] = mo->kp / mo->j;
    aug[3] = -1.0 / mo->j;
    aug[4] = -1.0;
    aug[5] = 0.0;
    aug[6] = 1.0;
    aug[7] = 0.0;
    for (i = 0; i < NN; i++) aug[i] *= h;
    if (!expm4(aug, e)) { /* cannot happen: V - U is nonsingular for these degrees; keep the state */
        e[0] = e[5] = 1.0;
        e[1] = e[2] = e[3] = e[4] = e[6] = e[7] = 0.0;
    }
    mo->phi[0] = e[0], mo->phi[1] = e[1], mo->phi[2] = e[4], mo->phi[3] = e[5];
    mo->gamma[0] = e[2], mo->gamma[1] = e[3], mo->gamma[2] = e[6], mo->gamma[3] = e[7];
    mo->cache_h = h;
}

static void publish(Companion *m) {
    Motor *mo = (Motor *)m->priv;
    double *v = m->value;
    double w = mo->x[0];
    double torque = mo->kp * (v[W_SET] - mo->x[0]) + mo->ki * mo->x[1];
    double current = torque / mo->kt;
    double power = torque * w + mo->r * current * current;
    v[W_OUT] = w;
    v[T_EM] = torque;
    v[I_A] = current;
    v[P_EL] = power;
    v[P_SH] = v[T_LOAD] * w;
}

static int initialize(Companion *m, double start_time, char *why, size_t size) {
    Motor *mo = (Motor *)m->priv;
    const double *v = m->value;
    (void)start_time, (void)why, (void)size;
    mo->j = v[J];
    mo->kp = v[KP];
    mo->ki = v[KI];
    mo->kt = v[KT];
    mo->r = v[R];
    mo->cache_h = 0.0; /* a new PIMotor: an empty cache */
    if (mo->ki > 0.0) {
        mo->x[0] = v[W_SET];
        mo->x[1] = v[T_LOAD] / mo->ki;
    } else { /* P control: the speed droops */
        mo->x[0] = v[W_SET] - v[T_LOAD] / mo->kp;
        mo->x[1] = 0.0;
    }
    publish(m);
    return 0;
}

static void advance(Companion *m, double t, double h) {
    Motor *mo = (Motor *)m->priv;
    const double *v = m->value;
    double x0, x1;
    (void)t;
    transition(mo, h);
    x0 = (mo->phi[0] * mo->x[0] + mo->phi[1] * mo->x[1]) + (mo->gamma[0] * v[W_SET] + mo->gamma[1] * v[T_LOAD]);
    x1 = (mo->phi[2] * mo->x[0] + mo->phi[3] * mo->x[1]) + (mo->gamma[2] * v[W_SET] + mo->gamma[3] * v[T_LOAD]);
    mo->x[0] = x0;
    mo->x[1] = x1;
    publish(m);
}

const CompanionModel COMPANION_MODEL = {"SpeedControlledMotor", N_VARS, NAMES, sizeof(Motor), initialize, advance};

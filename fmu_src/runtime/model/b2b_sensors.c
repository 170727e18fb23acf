/* The sensor model and the other outputs (docs/model.md §2, "Sensors"; b2b_planetary/solvers/sensors.py has the
 * numpy reference and the output names).
 *
 * An accelerometer fixed on a ring sees planet n's ring mesh through a path whose gain depends on the
 * angle between the planet and the sensor (McFadden & Smith 1985; Inalpolat & Kahraman 2009):
 *     a_sensor(t) = sum_n w(theta_c(t) + psi_n - theta_sensor) · (F_rn(t) - T_arm/(N·r_br)) / m_eff
 * with w a Hann window of full width ``sensor_window_width`` peaking when the planet passes the sensor.
 * The tachometer reads the mean of the two carriers' speeds; the motor torque is the constraint force
 * of the prescribed sun coordinate times its radius.
 *
 * Layer: the model run time (model/): the rig's physics, the bottom of the C run time. May use: the C library
 * (libm) and b2b_internal.h (b2b_model.h); nothing FMI and nothing of the run time's other parts.
 */
#include <math.h>

#include "b2b_internal.h"

static double hann(double angle, double width) {
    double x = angle - B2B_TWO_PI * floor(angle / B2B_TWO_PI + 0.5); /* wrap to [-pi, pi) */
    if (fabs(x) >= 0.5 * width) return 0.0;
    double c = cos(B2B_PI * x / width);
    return c * c;
}

static double motor_torque(const B2BModel *m, const double *state, const double *u, const double *v, const double *a,
                           const double *fm) {
    const B2BData *d = &m->d;
    int64_t k = d->motor_dof, n = d->n;
    double m_motor = d->mass[k] + m->mass_per_torque[k] * state[B2B_I_TQ];
    double lam = m_motor * (d->rigid[k] * state[B2B_I_SDD] + a[k]) - d->force_per_torque[k] * state[B2B_I_TQ];
    for (int64_t j = 0; j < n; j++) lam += m->damping[k * n + j] * v[j] + d->stiffness[k * n + j] * u[j];
    int64_t w = d->mesh_width;
    for (int64_t j = 0; j < d->n_meshes; j++)
        for (int64_t q = 0; q < w; q++)
            if (d->mesh_dofs[w * j + q] == k) lam += d->mesh_coefs[w * j + q] * fm[j];
    return lam * d->radii[k];
}

/* The lateral-torsional model's housing accelerometers (sensors.py, housing_accelerations): the fixed-frame
 * acceleration of each ring's rim point (radius R) at the sensor angle, from the ring centre's carrier-frame
 * translation q: A = R(theta_c)·(q'' + 2W·J·q' + W'·J·q - W²·q); radial A·e_r - R·theta_r'², tangential
 * A·e_t + R·theta_r''. out: test radial, tangential, reaction radial, tangential. */
static void housing(const B2BModel *m, const double *state, double *out) {
    const B2BData *d = &m->d;
    int64_t n = d->n, np_ = d->n_planets;
    const double *u = state + B2B_I_U, *v = u + n, *a = v + n;
    double s = state[B2B_I_S], w = state[B2B_I_W], wdot = state[B2B_I_SDD];
    double th_s = m->p.value[B2B_P_SENSOR_ANGLE], radius = d->sensor_radius;
    double erx = cos(th_s), ery = sin(th_s);
    /* the rig: the test set's ring (set 1) then the reaction set's; a stage: its one ring (ring_xy[2..3]) */
    static const int sets[2] = {1, 0};
    for (int q = 0; q < d->n_sets; q++) {
        int set = d->n_sets == 2 ? sets[q] : 0, k = d->n_sets == 2 ? q : 1;
        int64_t c = (3 + np_) * set, r = c + 1, ix = d->ring_xy[2 * k], iy = d->ring_xy[2 * k + 1];
        double theta = (d->rigid[c] * s + u[c]) / d->radii[c];
        double om = (d->rigid[c] * w + v[c]) / d->radii[c];
        double om_dot = (d->rigid[c] * wdot + a[c]) / d->radii[c];
        double bx = a[ix] - 2.0 * om * v[iy] - om_dot * u[iy] - om * om * u[ix];
        double by = a[iy] + 2.0 * om * v[ix] + om_dot * u[ix] - om * om * u[iy];
        double ct = cos(theta), st = sin(theta);
        double ax = ct * bx - st * by, ay = st * bx + ct * by;
        double ring_w = (d->rigid[r] * w + v[r]) / d->radii[r];
        double ring_a = (d->rigid[r] * wdot + a[r]) / d->radii[r];
        out[2 * q] = ax * erx + ay * ery - radius * ring_w * ring_w;
        out[2 * q + 1] = -ax * ery + ay * erx + radius * ring_a;
    }
}

int64_t b2b_accel_outputs(const B2BData *d, int64_t *idx) {
    int64_t k = 0, house = B2B_OUT_MESH + 3 * d->n_meshes;
    idx[k++] = B2B_OUT_TEST_RING_ACCEL; /* a stage's ring_accel */
    if (d->n_sets == 2) idx[k++] = B2B_OUT_REACTION_RING_ACCEL;
    if (d->lateral)
        for (int64_t q = 0; q < 2 * d->n_sets; q++) idx[k++] = house + q;
    return k;
}

void b2b_outputs(B2BModel *m, const double *state, double *out) {
    b2b_sample_outputs(m, state, out);
    int64_t f = b2b_filter_offset(&m->d), idx[B2B_MAX_ACCEL_OUTPUTS];
    if (m->p.value[B2B_P_OUTPUT_FILTER] != 0.0 && state[f] != 0.0) { /* "mean": the last step's means */
        int64_t k = b2b_accel_outputs(&m->d, idx);
        for (int64_t i = 0; i < k; i++) out[idx[i]] = state[f + 1 + i];
    }
}

void b2b_sample_outputs(B2BModel *m, const double *state, double *out) {
    const B2BData *d = &m->d;
    b2b_model_use_damping(m, state[B2B_I_U + 3 * d->n]);
    int64_t n = d->n, nm = d->n_meshes, np_ = d->n_planets, o_mesh = B2B_OUT_MESH;
    int stage = d->n_sets == 1;
    double s = state[B2B_I_S];
    const double *u = state + B2B_I_U, *v = u + n, *a = v + n;
    double *fm = m->mesh_force;
    b2b_mesh_state(d, u, s, fm, m->mesh_stiffness, m->mesh_deflection, m->mesh_phase, m->mesh_error);
    double f_static = state[B2B_I_TQ] / ((double)np_ * d->rb_ring);
    double angle = m->p.value[B2B_P_SENSOR_ANGLE], width = m->p.value[B2B_P_SENSOR_WINDOW_WIDTH];
    double m_eff = m->p.value[B2B_P_SENSOR_EFFECTIVE_MASS];
    /* the accelerometers: set 1 (test) then set 0 (reaction), or a stage's one; a set's coordinates: carrier
     * first, 3 + N of them; its meshes: N sun then N ring */
    static const int sets[2] = {1, 0}, cols[2] = {B2B_OUT_TEST_RING_ACCEL, B2B_OUT_REACTION_RING_ACCEL};
    double *house = out + o_mesh + 3 * nm;
    if (d->lateral) housing(m, state, house);
    for (int q = 0; q < d->n_sets; q++) {
        int st = stage ? 0 : sets[q], col = stage ? 0 : cols[q];
        if (d->lateral && !d->sensor_window) { /* the housing's tangential acceleration */
            out[col] = house[2 * q + 1];
            continue;
        }
        int64_t c = (3 + np_) * st;
        double theta_c = (d->rigid[c] * s + u[c]) / d->radii[c];
        double acc = 0.0;
        for (int64_t p = 0; p < np_; p++)
            acc += hann(theta_c + d->planet_angles[st * np_ + p] - angle, width) * (fm[2 * np_ * st + np_ + p] - f_static);
        out[col] = acc / m_eff;
    }
    double w = state[B2B_I_W];
    if (stage) { /* the output member's speed, the input member's torque, the carrier's speed */
        int64_t o = d->load_dof;
        out[1] = (d->rigid[o] * w + v[o]) / d->radii[o];
        out[2] = motor_torque(m, state, u, v, a, fm);
        out[3] = (d->rigid[0] * w + v[0]) / d->radii[0];
    } else {
        int64_t t = 3 + np_; /* the test carrier */
        out[B2B_OUT_CARRIER_SPEED] = 0.5 * ((d->rigid[0] * w + v[0]) / d->radii[0] + (d->rigid[t] * w + v[t]) / d->radii[t]);
        out[B2B_OUT_MOTOR_TORQUE] = motor_torque(m, state, u, v, a, fm);
    }
    for (int64_t j = 0; j < nm; j++) {
        out[o_mesh + j] = fm[j];
        out[o_mesh + nm + j] = m->mesh_stiffness[j];
        out[o_mesh + 2 * nm + j] = m->mesh_deflection[j];
    }
}

"""The sensor model: what the ring accelerometers and the tachometer see, and the other outputs.

An accelerometer fixed on a ring sees planet n's ring mesh through a path whose gain depends on
the angle between the planet and the sensor (McFadden & Smith 1985; Inalpolat & Kahraman 2009)::

    a_sensor(t) = sum_n w(theta_c(t) + psi_n - theta_sensor) · (F_rn(t) - T_arm/(N·r_br)) / m_eff

with ``w`` a Hann window of full width ``window_width`` peaking when the planet passes the sensor
and ``m_eff`` the effective mass (``parameters.SensorParams``). The tachometer on the hollow shaft
reads the mean of the two carriers' speeds. The motor torque is the constraint force of the
prescribed sun coordinate. Output layout: ``solver.OUTPUT_NAMES``.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .newmark import (
    I_A,
    I_S,
    I_SDD,
    I_TQ,
    I_U,
    I_V,
    I_W,
    MOTOR,
    N,
    _mesh_state,
    _unpack_jit,
    _ws_unpack,
    mesh_state_numpy,
)

__all__ = ["outputs", "outputs_kernel", "outputs_numpy"]


@kernel
def _hann(angle, width):
    x = angle - 2.0 * math.pi * math.floor(angle / (2.0 * math.pi) + 0.5)  # wrap to [-pi, pi)
    if abs(x) >= 0.5 * width:
        return 0.0
    c = math.cos(math.pi * x / width)
    return c * c


@kernel
def outputs_kernel(state, fb, ib, out, wf, wi):
    """Scalar outputs of ``state`` into ``out`` (layout: see ``OUTPUT_NAMES`` in solver.py)."""
    data, sensor = _unpack_jit(fb, ib)
    outputs(state, data, sensor, out, _ws_unpack(wf, wi)[3])


@kernel
def outputs(state, data, sensor, out, vecs):
    """:func:`outputs_kernel` on unpacked data; sensor = (angle, window width, effective mass,
    n_planets, rb_ring, psi (2, 3)); ``vecs``: scratch rows (12..15 are used)."""
    (mass, damp, stiff, mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets,
     radii, rigid, fpt, mpt, force_tbl, delta_max, slope_tbl, dnode, leaves, core, inv_radii, nz_rows, nz_cols) = data
    angle, width, m_eff, n_pl, rb_ring, psi = sensor
    s = state[I_S]
    u = state[I_U:I_U + N]
    v = state[I_V:I_V + N]
    a = state[I_A:I_A + N]
    fm, km, dm, pm = vecs[12], vecs[13], vecs[14], vecs[15]
    _mesh_state(u, s, data, fm, km, dm, pm)
    f_static = state[I_TQ] / (n_pl * rb_ring)
    # accelerometers: test ring (out[0]) then reaction ring (out[1]); ring meshes are 3..5 of a set
    for k in range(2):
        st = 1 - k  # set index: test = 1, reaction = 0
        c = 6 * st
        theta_c = (rigid[c] * s + u[c]) / radii[c]
        acc = 0.0
        for n in range(3):
            acc += _hann(theta_c + psi[st, n] - angle, width) * (fm[6 * st + 3 + n] - f_static)
        out[k] = acc / m_eff
    out[2] = 0.5 * ((rigid[0] * state[I_W] + v[0]) / radii[0] + (rigid[6] * state[I_W] + v[6]) / radii[6])
    m_motor = mass[MOTOR] + mpt[MOTOR] * state[I_TQ]
    lam = m_motor * (rigid[MOTOR] * state[I_SDD] + a[MOTOR]) - fpt[MOTOR] * state[I_TQ]
    for j in range(N):
        lam += damp[MOTOR, j] * v[j] + stiff[MOTOR, j] * u[j]
    for j in range(12):
        for q in range(3):
            if mesh_dofs[j, q] == MOTOR:
                lam += mesh_coefs[j, q] * fm[j]
    out[3] = lam * radii[MOTOR]
    for j in range(12):
        out[4 + j] = fm[j]
        out[16 + j] = km[j]
        out[28 + j] = dm[j]


def outputs_numpy(state, data, sensor, out):
    """Reference implementation of :func:`outputs_kernel`."""
    (mass, damp, stiff, mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets,
     radii, rigid, fpt, mpt, force_tbl, delta_max, slope_tbl, dnode, leaves, core, inv_radii, nz_rows, nz_cols) = data
    angle, width, m_eff, n_pl, rb_ring, psi = sensor
    s, w = state[I_S], state[I_W]
    u, v, a = state[I_U:I_U + N], state[I_V:I_V + N], state[I_A:I_A + N]
    f, k, d, _ = mesh_state_numpy(u, s, data)
    f_static = state[I_TQ] / (n_pl * rb_ring)
    for col, st in ((0, 1), (1, 0)):
        theta_c = (rigid[6 * st] * s + u[6 * st]) / radii[6 * st]
        x = theta_c + psi[st] - angle
        x = x - 2 * np.pi * np.floor(x / (2 * np.pi) + 0.5)
        win = np.where(np.abs(x) < 0.5 * width, np.cos(np.pi * x / width) ** 2, 0.0)
        out[col] = np.sum(win * (f[6 * st + 3:6 * st + 6] - f_static)) / m_eff
    out[2] = 0.5 * ((rigid[0] * w + v[0]) / radii[0] + (rigid[6] * w + v[6]) / radii[6])
    g = np.zeros((12, N))
    np.add.at(g, (np.repeat(np.arange(12), 3), mesh_dofs.ravel()), mesh_coefs.ravel())
    lam = ((mass[MOTOR] + mpt[MOTOR] * state[I_TQ]) * (rigid[MOTOR] * state[I_SDD] + a[MOTOR])
           + damp[MOTOR] @ v + stiff[MOTOR] @ u + g[:, MOTOR] @ f - fpt[MOTOR] * state[I_TQ])
    out[3] = lam * radii[MOTOR]
    out[4:16], out[16:28], out[28:40] = f, k, d

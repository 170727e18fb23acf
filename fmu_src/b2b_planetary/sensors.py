"""The sensor model: what the ring accelerometers and the tachometer see, and the other outputs.

An accelerometer fixed on a ring sees planet n's ring mesh through a path whose gain depends on
the angle between the planet and the sensor (McFadden & Smith 1985; Inalpolat & Kahraman 2009)::

    a_sensor(t) = sum_n w(theta_c(t) + psi_n - theta_sensor) · (F_rn(t) - T_arm/(N·r_br)) / m_eff

with ``w`` a Hann window of full width ``window_width`` peaking when the planet passes the sensor
and ``m_eff`` the effective mass (``parameters.SensorParams``). The tachometer on the hollow shaft
reads the mean of the two carriers' speeds. The motor torque is the constraint force of the
prescribed sun coordinate. Output layout: :data:`OUTPUT_NAMES` (re-exported by ``solver``).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .kernel_data import N_MESHES, unpack_data_jit, workspace_views
from .model import MESH_NAMES, MOTOR_DOF, mesh_load, projection_matrix
from .newmark import I_A, I_S, I_SDD, I_TQ, I_U, I_V, I_W, N, _mesh_state
from .newmark_reference import mesh_state_numpy

__all__ = ["outputs", "outputs_kernel", "outputs_numpy", "OUTPUT_NAMES", "OUTPUT_UNITS", "OUTPUT_BLOCKS"]

OUTPUT_NAMES = (
    ("test_ring_accel", "reaction_ring_accel", "carrier_speed", "motor_torque")
    + tuple(f"mesh_force_{m}" for m in MESH_NAMES)
    + tuple(f"mesh_stiffness_{m}" for m in MESH_NAMES)
    + tuple(f"transmission_error_{m}" for m in MESH_NAMES)
)
OUTPUT_UNITS = {"test_ring_accel": "m/s2", "reaction_ring_accel": "m/s2", "carrier_speed": "rad/s",
                "motor_torque": "N.m", **{f"mesh_force_{m}": "N" for m in MESH_NAMES},
                **{f"mesh_stiffness_{m}": "N/m" for m in MESH_NAMES},
                **{f"transmission_error_{m}": "m" for m in MESH_NAMES}}
# Positions in OUTPUT_NAMES (ints: the kernels compile them as constants).
OUT_TEST_RING_ACCEL = OUTPUT_NAMES.index("test_ring_accel")
OUT_REACTION_RING_ACCEL = OUTPUT_NAMES.index("reaction_ring_accel")
OUT_CARRIER_SPEED = OUTPUT_NAMES.index("carrier_speed")
OUT_MOTOR_TORQUE = OUTPUT_NAMES.index("motor_torque")
OUT_MESH_FORCE = OUTPUT_NAMES.index(f"mesh_force_{MESH_NAMES[0]}")
OUT_MESH_STIFFNESS = OUTPUT_NAMES.index(f"mesh_stiffness_{MESH_NAMES[0]}")
OUT_TRANSMISSION_ERROR = OUTPUT_NAMES.index(f"transmission_error_{MESH_NAMES[0]}")
#: The per-mesh blocks of the outputs (columns: MESH_NAMES), by the key ``simulate`` returns them under.
OUTPUT_BLOCKS = {key: slice(start, start + N_MESHES) for key, start in (
    ("mesh_force", OUT_MESH_FORCE), ("mesh_stiffness", OUT_MESH_STIFFNESS),
    ("transmission_error", OUT_TRANSMISSION_ERROR))}
assert all(OUTPUT_NAMES[b] == tuple(f"{k}_{m}" for m in MESH_NAMES) for k, b in OUTPUT_BLOCKS.items())
# The accelerometers: test ring then reaction ring; set index (reaction 0, test 1) and output.
_ACCELEROMETERS = ((1, OUT_TEST_RING_ACCEL), (0, OUT_REACTION_RING_ACCEL))
_mesh_load = kernel(mesh_load)


@kernel
def _hann(angle, width):
    x = angle - 2.0 * math.pi * math.floor(angle / (2.0 * math.pi) + 0.5)  # wrap to [-pi, pi)
    if abs(x) >= 0.5 * width:
        return 0.0
    c = math.cos(math.pi * x / width)
    return c * c


@kernel
def outputs_kernel(state, float_blob, int_blob, out, work_floats, work_ints):
    """Scalar outputs of ``state`` into ``out`` (layout: :data:`OUTPUT_NAMES`)."""
    data, sensor = unpack_data_jit(float_blob, int_blob)
    outputs(state, data, sensor, out, workspace_views(work_floats, work_ints))


@kernel
def outputs(state, data, sensor, out, ws):
    """:func:`outputs_kernel` on unpacked data (``KernelData``, ``SensorData``); ``ws``: the
    ``Workspace``, whose mesh_* vectors are used."""
    s = state[I_S]
    u = state[I_U:I_U + N]
    v = state[I_V:I_V + N]
    a = state[I_A:I_A + N]
    fm = ws.mesh_force
    _mesh_state(u, s, data, fm, ws.mesh_stiffness, ws.mesh_deflection, ws.mesh_phase, ws.mesh_error)
    f_static = _mesh_load(state[I_TQ], sensor.n_planets, sensor.rb_ring)
    # ring meshes are 3..5 of a set; the carrier is a set's first coordinate
    for st, col in _ACCELEROMETERS:
        c = 6 * st
        theta_c = (data.rigid[c] * s + u[c]) / data.radii[c]
        acc = 0.0
        for n in range(3):
            acc += (_hann(theta_c + sensor.planet_angles[st, n] - sensor.angle, sensor.window_width)
                    * (fm[6 * st + 3 + n] - f_static))
        out[col] = acc / sensor.effective_mass
    out[OUT_CARRIER_SPEED] = 0.5 * ((data.rigid[0] * state[I_W] + v[0]) / data.radii[0]
                                    + (data.rigid[6] * state[I_W] + v[6]) / data.radii[6])
    out[OUT_MOTOR_TORQUE] = _motor_torque(state, data, u, v, a, fm)
    for j in range(N_MESHES):
        out[OUT_MESH_FORCE + j] = fm[j]
        out[OUT_MESH_STIFFNESS + j] = ws.mesh_stiffness[j]
        out[OUT_TRANSMISSION_ERROR + j] = ws.mesh_deflection[j]


@kernel
def _motor_torque(state, data, u, v, a, fm):
    """Torque (N·m) of the motor: the constraint force of the prescribed coordinate times its radius."""
    m = MOTOR_DOF
    m_motor = data.mass[m] + data.mass_per_torque[m] * state[I_TQ]
    lam = m_motor * (data.rigid[m] * state[I_SDD] + a[m]) - data.force_per_torque[m] * state[I_TQ]
    for j in range(N):
        lam += data.damping[m, j] * v[j] + data.stiffness[m, j] * u[j]
    for j in range(N_MESHES):
        for q in range(3):
            if data.mesh_dofs[j, q] == m:
                lam += data.mesh_coefs[j, q] * fm[j]
    return lam * data.radii[m]


def outputs_numpy(state, data, sensor, out):
    """Reference implementation of :func:`outputs_kernel`."""
    s, w = state[I_S], state[I_W]
    u, v, a = state[I_U:I_U + N], state[I_V:I_V + N], state[I_A:I_A + N]
    f, k, d, _ = mesh_state_numpy(u, s, data)
    f_static = mesh_load(state[I_TQ], sensor.n_planets, sensor.rb_ring)
    for st, col in _ACCELEROMETERS:
        theta_c = (data.rigid[6 * st] * s + u[6 * st]) / data.radii[6 * st]
        x = theta_c + sensor.planet_angles[st] - sensor.angle
        x = x - 2 * np.pi * np.floor(x / (2 * np.pi) + 0.5)
        width = sensor.window_width
        win = np.where(np.abs(x) < 0.5 * width, np.cos(np.pi * x / width) ** 2, 0.0)
        out[col] = np.sum(win * (f[6 * st + 3:6 * st + 6] - f_static)) / sensor.effective_mass
    out[OUT_CARRIER_SPEED] = 0.5 * ((data.rigid[0] * w + v[0]) / data.radii[0]
                                    + (data.rigid[6] * w + v[6]) / data.radii[6])
    g = projection_matrix(data.mesh_dofs, data.mesh_coefs)
    m = MOTOR_DOF
    lam = ((data.mass[m] + data.mass_per_torque[m] * state[I_TQ]) * (data.rigid[m] * state[I_SDD] + a[m])
           + data.damping[m] @ v + data.stiffness[m] @ u + g[:, m] @ f - data.force_per_torque[m] * state[I_TQ])
    out[OUT_MOTOR_TORQUE] = lam * data.radii[m]
    out[OUTPUT_BLOCKS["mesh_force"]] = f
    out[OUTPUT_BLOCKS["mesh_stiffness"]] = k
    out[OUTPUT_BLOCKS["transmission_error"]] = d

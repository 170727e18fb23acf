"""The sensor model: what the ring accelerometers and the tachometer see, and the other outputs.

An accelerometer fixed on a ring sees planet n's ring mesh through a path whose gain depends on
the angle between the planet and the sensor (McFadden & Smith 1985; Inalpolat & Kahraman 2009)::

    a_sensor(t) = sum_n w(theta_c(t) + psi_n - theta_sensor) · (F_rn(t) - T_arm/(N·r_br)) / m_eff

with ``w`` a Hann window of full width ``window_width`` peaking when the planet passes the sensor
and ``m_eff`` the effective mass (``parameters.SensorParams``). The tachometer on the hollow shaft
reads the mean of the two carriers' speeds. The motor torque is the constraint force of the
prescribed sun coordinate. The FMU and the library compute them in the C run time
(``fmu_src/runtime/model/b2b_sensors.c``); :func:`outputs_numpy` is the reference. Output layout:
:func:`output_names` (4 + 3·4N outputs for N planets per set; :data:`OUTPUT_NAMES` is the paper's
rig's, re-exported by ``solver``).

Layer: solvers (solvers and references). Uses: geometry, models, runtime, solvers.
"""

from __future__ import annotations

import numpy as np

from ..geometry.kinematics import mesh_load
from ..models.model import SETS, STAGE_SETS, mesh_names, projection_matrix
from ..runtime.kernel_data import ST_LATERAL, ST_LOAD, ST_MOTOR, ST_N_SETS, ST_WINDOW
from ..runtime.newmark import I_S, I_SDD, I_TQ, I_U, I_W
from .newmark_reference import mesh_state_numpy

__all__ = ["outputs_numpy", "OUTPUT_NAMES", "OUTPUT_UNITS", "OUTPUT_BLOCKS",
           "output_names", "output_units", "output_blocks"]

#: The outputs before the per-mesh blocks (the same for every planet count).
SCALAR_OUTPUTS = ("test_ring_accel", "reaction_ring_accel", "carrier_speed", "motor_torque")
#: The per-mesh blocks, in output order: (key ``simulate`` returns the block under, unit).
MESH_BLOCKS = (("mesh_force", "N"), ("mesh_stiffness", "N/m"), ("transmission_error", "m"))
_SCALAR_UNITS = {"test_ring_accel": "m/s2", "reaction_ring_accel": "m/s2", "carrier_speed": "rad/s",
                 "motor_torque": "N.m"}


#: The lateral-torsional model's housing accelerometers, after the mesh blocks (fixed frame, m/s²).
HOUSING_OUTPUTS = ("test_ring_accel_radial", "test_ring_accel_tangential", "reaction_ring_accel_radial",
                   "reaction_ring_accel_tangential")
#: A single stage's (layout "single-stage"): the ring's accelerometer, the output member's speed, the torque
#: the input member takes, the carrier's speed; the lateral-torsional model's housing accelerometers of its ring.
STAGE_SCALAR_OUTPUTS = ("ring_accel", "output_speed", "input_torque", "carrier_speed")
STAGE_HOUSING_OUTPUTS = ("ring_accel_radial", "ring_accel_tangential")
_STAGE_UNITS = {"ring_accel": "m/s2", "output_speed": "rad/s", "input_torque": "N.m", "carrier_speed": "rad/s"}


def _layout_names(model: str, layout: str) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """(scalar outputs, sets, housing outputs) of a ``model`` in a ``layout``."""
    lateral = model == "lateral-torsional"
    if layout == "single-stage":
        return STAGE_SCALAR_OUTPUTS, STAGE_SETS, STAGE_HOUSING_OUTPUTS if lateral else ()
    return SCALAR_OUTPUTS, SETS, HOUSING_OUTPUTS if lateral else ()


def output_names(n_planets: int, model: str = "torsional", layout: str = "back-to-back") -> tuple[str, ...]:
    """The outputs of a rig with ``n_planets`` planets per set, in output order (``model``, ``layout``: the Rig's)."""
    scalars, sets, extra = _layout_names(model, layout)
    return scalars + tuple(f"{key}_{m}" for key, _ in MESH_BLOCKS for m in mesh_names(n_planets, sets)) + extra


def output_units(n_planets: int, model: str = "torsional", layout: str = "back-to-back") -> dict[str, str]:
    """Output name -> unit for ``n_planets`` planets per set."""
    scalars, sets, extra = _layout_names(model, layout)
    units = {**_SCALAR_UNITS, **_STAGE_UNITS}
    return {**{name: units[name] for name in scalars},
            **{f"{key}_{m}": unit for key, unit in MESH_BLOCKS for m in mesh_names(n_planets, sets)},
            **{name: "m/s2" for name in extra}}


def n_outputs(n_meshes: int) -> int:
    """Number of outputs of a model with ``n_meshes`` meshes."""
    return len(SCALAR_OUTPUTS) + len(MESH_BLOCKS) * n_meshes


def output_blocks(n_planets: int, layout: str = "back-to-back") -> dict[str, slice]:
    """The per-mesh blocks of the outputs (columns: ``mesh_names(n_planets)``), by their ``simulate`` key."""
    scalars, sets, _ = _layout_names("torsional", layout)
    n_meshes = len(mesh_names(n_planets, sets))
    return {key: slice(len(scalars) + b * n_meshes, len(scalars) + (b + 1) * n_meshes)
            for b, (key, _) in enumerate(MESH_BLOCKS)}


#: The paper's rig (N = 3).
OUTPUT_NAMES = output_names(3)
OUTPUT_UNITS = output_units(3)
OUTPUT_BLOCKS = output_blocks(3)
# Positions in the outputs (ints: the kernels compile them as constants); the mesh blocks start
# at OUT_MESH_FORCE + b·(meshes).
OUT_TEST_RING_ACCEL = SCALAR_OUTPUTS.index("test_ring_accel")
OUT_REACTION_RING_ACCEL = SCALAR_OUTPUTS.index("reaction_ring_accel")
OUT_CARRIER_SPEED = SCALAR_OUTPUTS.index("carrier_speed")
OUT_MOTOR_TORQUE = SCALAR_OUTPUTS.index("motor_torque")
OUT_MESH_FORCE = len(SCALAR_OUTPUTS)
assert all(OUTPUT_NAMES[b] == tuple(f"{k}_{m}" for m in mesh_names(3)) for k, b in OUTPUT_BLOCKS.items())


def housing_accelerations(state, data, sensor) -> np.ndarray:
    """The lateral-torsional model's housing accelerometers (m/s², :data:`HOUSING_OUTPUTS` order): the
    fixed-frame acceleration of each ring's rim point (radius R) at the sensor angle theta_s. With the ring
    centre's carrier-frame translation q = (x, y), the carrier angle theta_c, speed W and acceleration W':
    A = R(theta_c)·(q'' + 2W·J·q' + W'·J·q − W²·q) (J the quarter turn); radial = A·e_r(theta_s) − R·theta_r'²,
    tangential = A·e_t(theta_s) + R·theta_r'' (theta_r the ring's rotation)."""
    s, w, wdot = state[I_S], state[I_W], state[I_SDD]
    n = data.mass.size
    u, v, a = state[I_U:I_U + n], state[I_U + n:I_U + 2 * n], state[I_U + 2 * n:I_U + 3 * n]
    st = data.structure
    n_sets = int(st[ST_N_SETS])
    n_p = data.mesh_type.size // (2 * n_sets)
    out = np.zeros(2 * n_sets)
    er = np.array([np.cos(sensor.angle), np.sin(sensor.angle)])
    et = np.array([-np.sin(sensor.angle), np.cos(sensor.angle)])
    rings = ((1, st[4], st[5]), (0, st[6], st[7])) if n_sets == 2 else ((0, st[6], st[7]),)
    for q, (set_index, ix, iy) in enumerate(rings):
        c, r = (3 + n_p) * set_index, (3 + n_p) * set_index + 1
        theta = (data.rigid[c] * s + u[c]) / data.radii[c]
        om = (data.rigid[c] * w + v[c]) / data.radii[c]
        om_dot = (data.rigid[c] * wdot + a[c]) / data.radii[c]
        x, y, vx, vy, ax, ay = u[ix], u[iy], v[ix], v[iy], a[ix], a[iy]
        bx = ax - 2.0 * om * vy - om_dot * y - om * om * x
        by = ay + 2.0 * om * vx + om_dot * x - om * om * y
        big = np.array([np.cos(theta) * bx - np.sin(theta) * by, np.sin(theta) * bx + np.cos(theta) * by])
        ring_w = (data.rigid[r] * w + v[r]) / data.radii[r]
        ring_a = (data.rigid[r] * wdot + a[r]) / data.radii[r]
        out[2 * q] = big @ er - sensor.radius * ring_w * ring_w
        out[2 * q + 1] = big @ et + sensor.radius * ring_a
    return out


def outputs_numpy(state, data, sensor, out):
    """The outputs of ``state`` into ``out`` in numpy: the reference of the C run time's
    ``b2b_sensors.c`` (the same equations)."""
    s, w = state[I_S], state[I_W]
    n, n_sets = data.mass.size, int(data.structure[ST_N_SETS])
    n_p = data.mesh_type.size // (2 * n_sets)
    u, v, a = state[I_U:I_U + n], state[I_U + n:I_U + 2 * n], state[I_U + 2 * n:I_U + 3 * n]
    f, k, d, _ = mesh_state_numpy(u, s, data)
    f_static = mesh_load(state[I_TQ], sensor.n_planets, sensor.rb_ring)
    lateral = bool(data.structure[ST_LATERAL])
    stage = n_sets == 1
    if lateral:
        housing = housing_accelerations(state, data, sensor)
        out[-housing.size:] = housing
    # the accelerometers: (set, output, its housing's tangential output)
    meters = ((0, 0, 1),) if stage else ((1, OUT_TEST_RING_ACCEL, 1), (0, OUT_REACTION_RING_ACCEL, 3))
    for st, col, tangential in meters:
        if lateral and not data.structure[ST_WINDOW]:
            out[col] = housing[tangential]
            continue
        c = (3 + n_p) * st
        theta_c = (data.rigid[c] * s + u[c]) / data.radii[c]
        x = theta_c + sensor.planet_angles[st] - sensor.angle
        x = x - 2 * np.pi * np.floor(x / (2 * np.pi) + 0.5)
        width = sensor.window_width
        win = np.where(np.abs(x) < 0.5 * width, np.cos(np.pi * x / width) ** 2, 0.0)
        ring = slice(2 * n_p * st + n_p, 2 * n_p * (st + 1))
        out[col] = np.sum(win * (f[ring] - f_static)) / sensor.effective_mass
    if stage:  # the output member's speed, the carrier's
        o = int(data.structure[ST_LOAD])
        out[1] = (data.rigid[o] * w + v[o]) / data.radii[o]
        out[3] = (data.rigid[0] * w + v[0]) / data.radii[0]
    else:
        t = 3 + n_p
        out[OUT_CARRIER_SPEED] = 0.5 * ((data.rigid[0] * w + v[0]) / data.radii[0]
                                        + (data.rigid[t] * w + v[t]) / data.radii[t])
    g = projection_matrix(data.mesh_dofs, data.mesh_coefs, n)
    m = int(data.structure[ST_MOTOR])
    lam = ((data.mass[m] + data.mass_per_torque[m] * state[I_TQ]) * (data.rigid[m] * state[I_SDD] + a[m])
           + data.damping[m] @ v + data.stiffness[m] @ u + g[:, m] @ f - data.force_per_torque[m] * state[I_TQ])
    out[2 if stage else OUT_MOTOR_TORQUE] = lam * data.radii[m]
    blocks = output_blocks(n_p, "single-stage" if stage else "back-to-back")
    out[blocks["mesh_force"]] = f
    out[blocks["mesh_stiffness"]] = k
    out[blocks["transmission_error"]] = d

"""What the harness takes from the model library: mesh stiffness curves (from a mesh law, the FMU's own
table in the paper job, or else the library's tooth contact analysis) and the modal analysis.

Layer: jobs (the paper job). Uses: paper (values); b2b_planetary (public API, geometry, mesh); numpy.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from b2b_planetary import DEFAULT_RIG
from b2b_planetary.geometry import kinematics

from . import values as pv

__all__ = ["planet_phase_offsets", "stiffness_over_time", "stiffness_summary", "stiffness_harmonics", "modal_rows",
           "library_run"]

def planet_phase_offsets(mesh: str, rig=None) -> tuple[float, ...]:
    """Mesh phase offset (cycles, in [0, 1)) of the test-set planets relative to planet 1 of ``rig`` (default
    the paper's), whose curve the library gives: ring mesh Z_r·ψ_n/2π, sun mesh −Z_s·ψ_n/2π (docs/model.md §2)."""
    rig = DEFAULT_RIG if rig is None else rig
    angles = rig.planet_angles_test
    z = rig.teeth_ring if mesh == "ring-planet" else -rig.teeth_sun
    base = z * angles[0] / (2 * math.pi)
    return tuple((z * psi / (2 * math.pi) - base) % 1.0 for psi in angles)


@functools.lru_cache(maxsize=64)  # one evaluation per (mesh, load, law): figures and table share it
def _mesh_stiffness(mesh: str, arm_torque: float, mesh_law=None, n_phase: int = 400,
                    rig=None) -> tuple[np.ndarray, np.ndarray]:
    """(phase cycles, tangent stiffness N/m) of planet 1's ``mesh`` under ``arm_torque`` (N·m) at phases
    i/n_phase: from ``mesh_law`` (a b2b_planetary MeshLaw, e.g. the table an FMU ships) at the quasi-static
    mesh load, or, when None, from the library's contact analysis (b2b_planetary.mesh_stiffness)."""
    from b2b_planetary import mesh_stiffness
    from b2b_planetary.mesh.mesh_law import RING_PLANET, SUN_PLANET
    from b2b_planetary.mesh.mesh_tables import mesh_load

    if mesh_law is None:
        phase, k = mesh_stiffness(mesh, arm_torque, n_phase=n_phase, rig=rig)
    else:
        phase = np.arange(n_phase) / n_phase
        mesh_type = SUN_PLANET if mesh == "sun-planet" else RING_PLANET
        _, k = mesh_law.stiffness_at_load(mesh_type, phase, mesh_load(arm_torque))
    return np.asarray(phase, dtype=float), np.asarray(k, dtype=float)


def stiffness_over_time(
    mesh: str,
    arm_torque: float,
    *,
    planets: tuple[int, ...] = (1, 2, 3),
    t_end: float = 0.02,
    motor_rpm: float = pv.SPEED_RPM,
    mesh_law=None,
    rig=None,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Mesh stiffness (N/m) of test-set planets of ``rig`` (default the paper's) against time (s) at a constant
    speed (rpm): planet 1's curve over mesh phase (from ``mesh_law``, see :func:`_mesh_stiffness`), planet n
    shifted by its phase offset, t = phase / fm."""
    phase, k = _mesh_stiffness(mesh, arm_torque, mesh_law, rig=rig)
    fm = kinematics.mesh_frequency(motor_rpm * kinematics.RAD_S_PER_RPM, DEFAULT_RIG if rig is None else rig)
    t = np.linspace(0.0, t_end, int(round(t_end * fm * 200)) + 1)
    offsets = planet_phase_offsets(mesh, rig)
    label = "Sun" if mesh == "sun-planet" else "Ring"
    curves = {}
    # Periodic interpolation over one mesh cycle; planet n leads planet 1 by its offset.
    xp, fp = np.concatenate((phase, phase[:1] + 1.0)), np.concatenate((k, k[:1]))
    for n in (p for p in planets if p <= len(offsets)):
        curves[f"{label}-Planet{n}"] = (t, np.interp(np.mod(t * fm + offsets[n - 1], 1.0), xp, fp))
    return curves


def stiffness_summary(arm_torque: float, mesh_law=None, rig=None) -> list[dict]:
    """Min/mean/max (N/m) of planet 1's mesh stiffness per mesh at ``arm_torque`` (N·m), from ``mesh_law``
    (None: the library's contact analysis of ``rig``, default the paper's)."""
    rows = []
    for mesh in ("sun-planet", "ring-planet"):
        phase, k = _mesh_stiffness(mesh, arm_torque, mesh_law, rig=rig)
        rows.append(
            {
                "mesh": mesh,
                "arm_torque": arm_torque,
                "k_min": float(k.min()),
                "k_mean": float(k.mean()),
                "k_max": float(k.max()),
                # fraction of the mesh cycle stiffer than the mid-range: the double-contact share
                "double_contact_share": float(np.mean(k > 0.5 * (k.min() + k.max()))),
            }
        )
    return rows


def stiffness_harmonics(mesh: str, arm_torque: float, mesh_law=None) -> tuple[float, float]:
    """Amplitudes (N/m) of the 1st and 2nd mesh-frequency harmonics of planet 1's stiffness (from
    ``mesh_law``, None: the library's contact analysis): the paper explains Fig. 11 by the first
    decreasing and the second growing with load (§4.1.2)."""
    _, k = _mesh_stiffness(mesh, float(arm_torque), mesh_law)
    c = np.abs(np.fft.rfft(k)) * 2.0 / k.size
    return float(c[1]), float(c[2])


def modal_rows(arm_torque: float = 100.0, rel_tol: float = 1e-4, rig=None) -> list[dict]:
    """Modes of ``rig`` (default the paper's) at ``arm_torque`` (N·m): frequency (Hz), multiplicity, dominant
    coordinates and springs."""
    from b2b_planetary import modal_analysis

    res = modal_analysis(arm_torque=arm_torque, rig=rig)
    f = np.asarray(res.frequencies, dtype=float)
    rows = []
    for i, fi in enumerate(f):
        same = np.abs(f - fi) <= rel_tol * max(fi, 1.0)
        ke = np.asarray(res.kinetic_share[i])
        se = np.asarray(res.strain_share[i])
        top_k = np.argsort(ke)[::-1][:3]
        top_s = np.argsort(se)[::-1][:2]
        names = res.coordinate_names
        test_share = float(sum(ke[j] for j, c in enumerate(names) if c.startswith("test")))
        rows.append(
            {
                "mode": i + 1,
                "frequency_hz": float(fi),
                "multiplicity": int(same.sum()),
                "rigid_body": bool(fi < 1.0),
                # which planetary set holds most of the kinetic energy (>= 90 %), else "both"
                "set": "test" if test_share >= 0.9 else ("reaction" if test_share <= 0.1 else "both"),
                # kinetic-energy share in the test set: summed over a repeated group it counts how many
                # of the group's modes belong to each set, whatever basis the eigensolver picked
                "test_share": test_share,
                "kinetic": [(res.coordinate_names[j], float(ke[j])) for j in top_k if ke[j] >= 0.05],
                "strain": [(res.spring_names[j], float(se[j])) for j in top_s if se[j] >= 0.05],
            }
        )
    return rows


def library_run(scenario, solver=None) -> dict[str, np.ndarray]:
    """The columns the FMU run of ``scenario`` (a :class:`harness.scenario.Scenario` on the paper's rig)
    writes, from the model library instead: ``time`` and every output, with the inputs the harness sets
    (initialization at t = 0, the step from t_i towards the value at t_i + h; ``harness.fmu.slave.drive``). The
    library runs the FMU's compiled step, so the numbers are the FMU's (fmpy against the library, bit for
    bit: tests/test_fmu_simulation.py). ``solver``: a :class:`b2b_planetary.Solver` (default: the
    paper's rig with its LTCA tables)."""
    from b2b_planetary import Solver
    from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM

    if scenario.parameters:
        raise ValueError(f"{scenario.name}: FMU parameters are not mapped onto the library here")
    solver = Solver() if solver is None else solver
    t = scenario.time_grid()
    h = scenario.output_step
    speed = scenario.speed_rpm.at(t + h) * RAD_S_PER_RPM
    torque = scenario.torque.at(t + h)
    state = solver.initial_state(float(scenario.speed_rpm.at(0.0)) * RAD_S_PER_RPM, float(scenario.torque.at(0.0)))
    names = solver.output_names
    out = np.zeros((t.size, len(names)))
    solver.output_array(state, out[0])
    row = np.zeros(len(names))
    for k in range(t.size - 1):
        solver.step(state, float(speed[k]), float(torque[k]), float(t[k + 1]), row)
        out[k + 1] = row
    return {"time": t, **{n: out[:, i] for i, n in enumerate(names)}}

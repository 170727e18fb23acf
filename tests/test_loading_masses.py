"""The loading masses: the weights that make the arm torque, hung on the arm of the reaction ring
(``Rig.arm_length``, ``Rig.hung_mass``): inertia T·L/g added to the reaction ring, following the
arm torque; checked against the same inertia put into ``Rig.inertia_ring``, against solve_ivp on a
load ramp, and through the FMU."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmu_fixtures import (
    Recorder,
    input_table,
    library_solver_with_fmu_table,
    open_slave,
    speed_ramp,
    torque_ramp,
)

from b2b_planetary import COORDINATE_NAMES, DEFAULT_RIG, AnalyticMeshLaw, Rig, Solver, modal_analysis, simulate
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.rig.parameters import ARM_LENGTH_RANGE, GRAVITY
from b2b_planetary.runtime import newmark as nm
from b2b_planetary.solvers.interface import PARAMETERS, problem, variables
from b2b_planetary.solvers.ode_reference import solve_reference

W = 1500.0 * RAD_S_PER_RPM
LAW = AnalyticMeshLaw()
RING = COORDINATE_NAMES.index("reaction_ring")
WITH = dataclasses.replace(DEFAULT_RIG, hung_mass=True)
WITHOUT = dataclasses.replace(DEFAULT_RIG, hung_mass=False)


@pytest.fixture
def heavier_ring(monkeypatch):
    """``heavier_ring(T)``: a rig without hung mass whose models (in the solver and the modal analysis)
    carry the inertia T·L/g in the reaction ring itself, as a constant (``Rig.inertia_ring`` cannot
    do it: both sets share it)."""
    from b2b_planetary.models import model as model_mod
    from b2b_planetary.modes import modal
    from b2b_planetary.solvers import solver

    added: dict[int, float] = {}  # id of a rig made here -> its torque

    def build(rig, law):
        m = model_mod.build_model(rig, law)
        if id(rig) not in added:
            return m
        mass = m.mass.copy()
        mass[RING] = (rig.inertia_ring + added[id(rig)] * rig.arm_length / GRAVITY) / m.radii[RING] ** 2
        return dataclasses.replace(m, mass=mass)

    monkeypatch.setattr(solver, "build_model", build)
    monkeypatch.setattr(modal, "build_model", build)
    made = []

    def make(torque: float) -> Rig:
        rig = dataclasses.replace(WITHOUT)  # a new object: only this one is built heavier
        made.append(rig)  # (kept alive: ids stay unique)
        added[id(rig)] = torque
        return rig

    return make


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def test_hung_mass_is_the_torque_over_g_l_on_the_reaction_ring():
    law = LAW
    with_m = Solver(rig=WITH, mesh_law=law).model
    without = Solver(rig=WITHOUT, mesh_law=law).model
    np.testing.assert_array_equal(with_m.mass, without.mass)  # the ring's own inertia unchanged
    added = with_m.mass_at(500.0) - without.mass_at(500.0)
    rb = with_m.radii[RING]
    # m = T/(g·L) at radius L: inertia m·L² = T·L/g, in x = r_br·theta the mass T·L/(g·r_br²)
    assert added[RING] * rb**2 == pytest.approx(500.0 / (GRAVITY * WITH.arm_length) * WITH.arm_length**2, rel=1e-12)
    assert np.count_nonzero(added) == 1
    assert with_m.rigid[RING] == 0.0  # the ring takes no part in the nominal rotation: dI/dt meets vibration only


@pytest.mark.parametrize("torque", [100.0, 500.0, 900.0])
def test_modes_with_hung_mass_equal_those_of_a_heavier_ring(torque, heavier_ring):
    hung = modal_analysis(torque, rig=WITH, mesh_law=LAW)
    ring = modal_analysis(torque, rig=heavier_ring(torque), mesh_law=LAW)
    np.testing.assert_allclose(hung.frequencies, ring.frequencies, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(hung.kinetic_share, ring.kinetic_share, atol=1e-9)


def test_added_mass_lowers_every_mode_and_most_the_reaction_ring_mode():
    """M grows, K does not: no natural frequency can rise (Rayleigh quotient); the rigid-body mode
    (rings still) stays at 0; the reaction-ring mode falls further with every torque step."""
    ring_modes = []
    for torque in (0.0, 100.0, 500.0, 900.0):
        hung = modal_analysis(torque, rig=WITH, mesh_law=LAW)
        free = modal_analysis(torque, rig=WITHOUT, mesh_law=LAW)
        assert hung.frequencies[0] == 0.0 and free.frequencies[0] == 0.0
        assert np.all(hung.frequencies <= free.frequencies * (1 + 1e-12))
        i = int(np.argmax(hung.kinetic_share[:, RING]))
        j = int(np.argmax(free.kinetic_share[:, RING]))
        ring_modes.append((hung.frequencies[i], free.frequencies[j]))
        if torque == 0.0:  # no torque, no weights
            np.testing.assert_array_equal(hung.frequencies, free.frequencies)
    hung_f = [h for h, _ in ring_modes]
    assert np.all(np.diff(hung_f) < 0)
    for h, f in ring_modes[1:]:
        assert h < 0.5 * f  # ring inertia ×15 and more: the ring mode drops far (×1/2 would be ×4 only)


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_constant_torque_run_equals_a_heavier_ring(backend, heavier_ring):
    torque = 500.0
    t_end, step = 0.02, 1e-4
    hung = simulate(t_end, W, torque, step, rig=WITH, mesh_law=LAW, backend=backend)
    ring = simulate(t_end, W, torque, step, rig=heavier_ring(torque), mesh_law=LAW, backend=backend)
    free = simulate(t_end, W, torque, step, rig=WITHOUT, mesh_law=LAW, backend=backend)
    for name in ("test_ring_accel", "reaction_ring_accel", "motor_torque", "mesh_force", "transmission_error"):
        assert _rel_err(hung[name], ring[name]) < 1e-9, name  # round-off: I/r² + T·L/(g·r²) vs (I + T·L/g)/r²
    assert _rel_err(free["reaction_ring_accel"], hung["reaction_ring_accel"]) > 1e-3  # the mass does matter


def test_kernel_and_numpy_reference_agree_on_a_load_ramp_with_hung_mass():
    t = np.arange(0, 101) * 1e-4
    torque = 100.0 + 8000.0 * t  # 100 -> 180 N·m in 10 ms: the mass changes within every step
    runs = {b: Solver(rig=WITH, mesh_law=LAW, backend=b).run(t, W, torque) for b in ("c", "numpy")}
    free = Solver(rig=WITHOUT, mesh_law=LAW).run(t, W, torque)
    for name in ("reaction_ring_accel", "test_ring_accel", "motor_torque", "transmission_error"):
        assert _rel_err(runs["c"][name], runs["numpy"][name]) < 1e-9, name
    assert _rel_err(free["reaction_ring_accel"], runs["c"]["reaction_ring_accel"]) > 1e-3


@pytest.mark.slow
def test_load_ramp_follows_the_varying_mass_like_solve_ivp(heavier_ring):
    """On a steep ramp (300 -> 900 N·m in 3 ms: the hung inertia triples) Newmark with M(T) at each
    step's torque agrees with solve_ivp on M(T(t)); freezing the mass at the start would not. solve_ivp
    is independent in the time stepping, the statics and the damping matrix; it shares the model arrays
    (M(T) included), the mesh law and the excitation with the kernel."""
    law = AnalyticMeshLaw(n_phase=64)  # coarse phase table: keeps LSODA's step count reasonable
    t0, rate = 300.0, 2e5
    t_eval = np.linspace(0.0, 0.003, 31)

    def newmark(rig: Rig) -> np.ndarray:
        s = Solver(rig=rig, mesh_law=law, dt=5e-6)
        state = s.initial_state(W, t0)
        u = [state[nm.I_U:nm.I_U + 12].copy()]
        for k in range(t_eval.size - 1):  # torque reached at each step's end: T(t) = t0 + rate·t exactly
            state = s.advance(state, (W, t0 + rate * t_eval[k + 1]), t_eval[k], t_eval[k + 1])
            u.append(state[nm.I_U:nm.I_U + 12].copy())
        return np.array(u)

    ref = solve_reference(Solver(rig=WITH, mesh_law=law), W, t0, t_eval, torque_rate=rate)
    varying, frozen = newmark(WITH), newmark(heavier_ring(t0))
    swing = np.max(np.abs(ref[:, RING] - ref[0, RING]))
    err = np.max(np.abs(varying[:, RING] - ref[:, RING])) / swing
    err_frozen = np.max(np.abs(frozen[:, RING] - ref[:, RING])) / swing
    assert err < 1e-4, err
    assert err_frozen > 100 * err, (err, err_frozen)
    g = Solver(rig=WITH, mesh_law=law).model.projection
    te, te_ref = varying @ g.T, ref @ g.T
    assert np.max(np.abs(te - te_ref)) < 2e-3 * np.max(np.abs(te_ref - te_ref[0]))


@pytest.mark.parametrize("value", [0.0, 0.05, 20.0, float("nan"), float("inf"), True, "1.0"])
def test_bad_arm_length_is_refused(value):
    lo, hi = ARM_LENGTH_RANGE
    with pytest.raises(ValueError, match=rf"Rig\.arm_length must be a length in \[{lo:g}, {hi:g}\] m"):
        dataclasses.replace(DEFAULT_RIG, arm_length=value)


@pytest.mark.parametrize("value", [1, 0.0, "yes", None])
def test_bad_hung_mass_switch_is_refused(value):
    with pytest.raises(ValueError, match=r"Rig\.hung_mass must be True or False"):
        dataclasses.replace(DEFAULT_RIG, hung_mass=value)


def test_fmu_parameters_map_to_the_rig():
    by_name = {v.name: v for v in variables(Solver(mesh_law=LAW))}
    arm, switch = by_name["arm_length"], by_name["hung_mass"]
    assert (arm.causality, arm.unit, arm.lo, arm.hi, arm.start) == ("parameter", "m", *ARM_LENGTH_RANGE,
                                                                     DEFAULT_RIG.arm_length)
    assert (switch.causality, switch.lo, switch.hi, switch.start) == ("parameter", 0.0, 1.0,
                                                                      float(DEFAULT_RIG.hung_mass))
    assert problem(switch, 0.0) is None and problem(switch, 1.0) is None
    assert "hung_mass = 0.5 is a switch: 0 (off) or 1 (on)" in problem(switch, 0.5)
    assert "arm_length = 0.0 m is outside the allowed range [0.1, 10] m" in problem(arm, 0.0)
    assert set(PARAMETERS) >= {"arm_length", "hung_mass"}


def test_fmu_declares_the_parameters(fmu):
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    svs = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    for name, start in (("arm_length", DEFAULT_RIG.arm_length), ("hung_mass", float(DEFAULT_RIG.hung_mass))):
        sv, real = svs[name], svs[name].find("Real")
        assert (sv.get("causality"), sv.get("variability")) == ("parameter", "fixed"), name
        assert float(real.get("start")) == start, name
        assert (float(real.get("min")), float(real.get("max"))) == PARAMETERS[name][1:3], name
    assert svs["arm_length"].find("Real").get("unit") == "m"


def test_fmu_runs_with_and_without_the_masses_like_the_library(fmu):
    from fmpy import simulate_fmu

    h, t_end = 1e-4, 0.01
    law = library_solver_with_fmu_table(fmu).mesh_law
    names = ["test_ring_accel", "reaction_ring_accel", "motor_torque"]
    runs = {}
    for key, params, rig in (("default", {}, DEFAULT_RIG),
                             ("long arm", {"arm_length": 2.0}, dataclasses.replace(DEFAULT_RIG, arm_length=2.0)),
                             ("off", {"hung_mass": 0.0}, WITHOUT)):
        res = simulate_fmu(str(fmu), stop_time=t_end, step_size=h, output_interval=h, input=input_table(t_end, h),
                           output=names, start_values=params)
        lib = simulate(t_end, speed_ramp, torque_ramp, h, rig=rig, mesh_law=law)
        for name in names:
            assert _rel_err(res[name], lib[name]) <= 1e-9, (key, name)
        runs[key] = res
    for key in ("long arm", "off"):
        assert _rel_err(runs[key]["reaction_ring_accel"], runs["default"]["reaction_ring_accel"]) > 1e-4, key


def test_fmu_refuses_a_half_switched_hung_mass(fmu):
    from fmpy.fmi1 import FMICallException

    rec = Recorder()
    slave, vrs = open_slave(fmu, recorder=rec)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        with pytest.raises(FMICallException):
            slave.setReal([vrs["hung_mass"]], [0.5])
        assert "hung_mass = 0.5 is a switch: 0 (off) or 1 (on)" in rec.text()
    finally:
        slave.freeInstance()

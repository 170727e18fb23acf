"""The public API: simulate's outputs, bad inputs named, solver errors located."""


import numpy as np
import pytest

import b2b_planetary as b
from b2b_planetary import AnalyticMeshLaw, Solver, SolverError, simulate
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.models.model import MOTOR_DOF
from b2b_planetary.runtime import newmark as nm

W = 1500 * RAD_S_PER_RPM


def test_simulate_returns_every_output_on_the_grid():
    r = simulate(0.01, W, 100.0, 1e-4, mesh_law=AnalyticMeshLaw())
    assert r["time"].shape == (101,) and r["time"][-1] == pytest.approx(0.01)
    for name in ("test_ring_accel", "reaction_ring_accel", "carrier_speed", *b.OUTPUT_NAMES):
        assert r[name].shape == (101,) and np.all(np.isfinite(r[name])), name
    assert r["mesh_force"].shape == (101, 12)


def test_simulate_accepts_callables_vectorised_or_not():
    law = AnalyticMeshLaw()
    a = simulate(0.005, lambda t: W + 0 * t, lambda t: 100.0 + 1e4 * t, 1e-4, mesh_law=law)
    c = simulate(0.005, lambda t: W, lambda t: 100.0 + 1e4 * float(t), 1e-4, mesh_law=law)
    np.testing.assert_array_equal(a["test_ring_accel"], c["test_ring_accel"])


def test_t_end_not_a_multiple_of_the_step_ends_exactly():
    r = simulate(0.00125, W, 100.0, 1e-4, mesh_law=AnalyticMeshLaw())
    assert r["time"][-1] == 0.00125


@pytest.mark.parametrize(
    "kwargs, name",
    [({"motor_speed": float("nan")}, "motor_speed"), ({"motor_speed": -1.0}, "motor_speed"),
     ({"arm_torque": float("inf")}, "arm_torque"), ({"arm_torque": -5.0}, "arm_torque"),
     ({"arm_torque": 1e9}, "arm_torque"), ({"output_step": 0.0}, "output_step"),
     ({"t_end": -1.0}, "t_end"), ({"motor_speed": "fast"}, "motor_speed")],
)
def test_bad_inputs_are_named_with_their_range(kwargs, name):
    args = {"t_end": 0.001, "motor_speed": W, "arm_torque": 100.0, "output_step": 1e-4} | kwargs
    with pytest.raises(ValueError, match=name):
        simulate(mesh_law=AnalyticMeshLaw(), **args)


def test_non_finite_input_in_a_time_table_names_the_time():
    with pytest.raises(ValueError, match=r"arm_torque .* at t = 0.0005"):
        simulate(0.001, W, lambda t: np.where(t > 4e-4, np.nan, 100.0), 1e-4, mesh_law=AnalyticMeshLaw())


def test_advance_rejects_bad_step_and_inputs():
    s = Solver(mesh_law=AnalyticMeshLaw())
    st = s.initial_state(W, 100.0)
    with pytest.raises(ValueError, match="communication step"):
        s.advance(st, (W, 100.0), 0.0, 0.0)
    with pytest.raises(ValueError, match="arm_torque"):
        s.advance(st, (W, float("nan")), 0.0, 1e-4)
    with pytest.raises(ValueError, match="state"):
        s.check_state(np.zeros(3))


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_newton_failure_raises_solver_error_with_time_and_coordinate(backend):
    """From rest at no load, 900 N·m applied within one step: the first internal step's predictor
    has every mesh out of contact, so one Newton iteration cannot settle the contact set. With a
    budget of one iteration the step fails (SolverError at that step's time); two suffice."""
    s = Solver(mesh_law=AnalyticMeshLaw(), max_iter=1, backend=backend)
    st = s.initial_state(W, 0.0)
    with pytest.raises(SolverError, match="did not converge") as exc:
        s.advance(st, (W, 900.0), 0.0, 1e-4)
    assert exc.value.time == pytest.approx(s.dt, rel=1e-12)  # the first internal step
    assert exc.value.coordinate in b.COORDINATE_NAMES and f"t = {exc.value.time:.9g} s" in str(exc.value)
    assert exc.value.coordinate != b.COORDINATE_NAMES[MOTOR_DOF]  # prescribed: it never moves
    # the fast path reports the same failure and leaves the state as it was
    before = st.copy()
    with pytest.raises(SolverError) as fast:
        s.step(st, W, 900.0, 1e-4, np.zeros(len(b.OUTPUT_NAMES)))
    assert (fast.value.time, fast.value.coordinate) == (exc.value.time, exc.value.coordinate)
    np.testing.assert_array_equal(st, before)
    # and so does a whole run
    with pytest.raises(SolverError):
        simulate(2e-4, W, lambda t: np.where(t > 0.0, 900.0, 0.0), 1e-4, solver=s)
    # the same step with a budget of two iterations succeeds: the failure is Newton's budget
    ok = Solver(mesh_law=AnalyticMeshLaw(), max_iter=2, backend=backend)
    assert ok.advance(ok.initial_state(W, 0.0), (W, 900.0), 0.0, 1e-4)[nm.I_T] == 1e-4


def test_solver_rejects_bad_options():
    with pytest.raises(ValueError, match="dt"):
        Solver(mesh_law=AnalyticMeshLaw(), dt=0.0)
    with pytest.raises(ValueError, match="backend"):
        Solver(mesh_law=AnalyticMeshLaw(), backend="fortran")


def test_step_fast_path_equals_advance_and_outputs():
    s = Solver(mesh_law=AnalyticMeshLaw())
    a = s.initial_state(W, 200.0)
    b_state = a.copy()
    out = np.zeros(len(b.OUTPUT_NAMES))
    t = 0.0
    for _ in range(20):
        a = s.advance(a, (W * 1.01, 250.0), t, t + 1e-4)
        s.step(b_state, W * 1.01, 250.0, t + 1e-4, out)
        t += 1e-4
    np.testing.assert_array_equal(a, b_state)
    np.testing.assert_array_equal(s.output_array(a, np.zeros_like(out)), out)


def test_failed_step_leaves_the_state_untouched():
    s = Solver(mesh_law=AnalyticMeshLaw())
    st = s.initial_state(W, 100.0)
    before = st.copy()
    out = np.zeros(len(b.OUTPUT_NAMES))
    for bad in ((float("nan"), 100.0), (W, -1.0), (W, float("inf"))):
        with pytest.raises(ValueError):
            s.step(st, *bad, 1e-4, out)
    with pytest.raises(ValueError, match="communication step"):
        s.step(st, W, 100.0, 0.0, out)
    blown = st.copy()
    blown[17:29] = 1e300  # absurd velocities: the step must fail cleanly (no ZeroDivisionError, no 1e295 m)
    kept = blown.copy()
    with pytest.raises(SolverError):
        s.step(blown, W, 100.0, 1e-4, out)
    np.testing.assert_array_equal(blown, kept)
    np.testing.assert_array_equal(st, before)


def test_a_state_carries_its_damping():
    """A state started at 500 N·m continues identically in a solver last used at 100 N·m."""
    law = AnalyticMeshLaw()
    s1, s2 = Solver(mesh_law=law), Solver(mesh_law=law)
    st = s1.initial_state(W, 500.0)
    s2.initial_state(W, 100.0)
    a = s1.advance(st, (W, 500.0), 0.0, 1e-3)
    b_state = s2.advance(st, (W, 500.0), 0.0, 1e-3)
    np.testing.assert_array_equal(a, b_state)


def test_a_range_error_prints_a_plain_number():
    """The sampled-input check names the value as a user typed it (-157.0), not numpy's repr (np.float64(...))."""
    for speed in (-157.0, lambda t: -157.0 + 0.0 * t):
        with pytest.raises(ValueError) as info:
            b.simulate(0.01, motor_speed=speed, arm_torque=100.0, output_step=1e-4)
        assert "motor_speed = -157.0 at t = 0 s is outside" in str(info.value), str(info.value)

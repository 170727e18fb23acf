"""The Newmark integrator: energy, order of convergence, another ODE solver (solve_ivp: independent in
the time stepping, the statics and the damping matrix, sharing the model arrays, the mesh law and the
excitation; see b2b_planetary.solvers.ode_reference), exact coverage of any interval, the compiled kernel against
the numpy reference."""

import dataclasses

import numpy as np
import pytest

from b2b_planetary import DEFAULT_RIG, AnalyticMeshLaw, Solver, constant_mesh_law, default_mesh_law
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.runtime import newmark as nm
from b2b_planetary.solvers.ode_reference import solve_reference

W = 1500 * RAD_S_PER_RPM
UNDAMPED = dataclasses.replace(DEFAULT_RIG, rayleigh_stiffness=0.0, rayleigh_mass=0.0)


def _energy(solver: Solver, state: np.ndarray, torque: float, k_mesh: np.ndarray) -> float:
    m = solver.model
    u, v = state[nm.I_U:nm.I_U + 12], state[nm.I_V:nm.I_V + 12]
    kk = m.stiffness_matrix(k_mesh)
    return 0.5 * v @ (m.mass_at(torque) * v) + 0.5 * u @ kk @ u - (m.force_per_torque * torque) @ u


def test_undamped_constant_stiffness_conserves_energy():
    law = constant_mesh_law()
    s = Solver(rig=UNDAMPED, mesh_law=law, dt=2e-5)
    k_mesh = s.model.mean_mesh_stiffness(law, 100.0)
    state = s.initial_state(W, 100.0)
    state = s.advance(state, (W, 300.0), 0.0, 1e-4)  # load step: the system now vibrates
    e0 = _energy(s, state, 300.0, k_mesh)
    e_ref = abs(_energy(s, s.initial_state(W, 300.0), 300.0, k_mesh))  # energy scale of the load
    t = 1e-4
    for _ in range(200):
        state = s.advance(state, (W, 300.0), t, t + 5e-4)
        t += 5e-4
    drift = abs(_energy(s, state, 300.0, k_mesh) - e0)
    kinetic = 0.5 * state[nm.I_V:nm.I_V + 12] @ (s.model.mass_at(300.0) * state[nm.I_V:nm.I_V + 12])
    assert kinetic > 0.0
    assert drift < 1e-9 * e_ref


def _te(dt: float, t_end: float = 0.01) -> np.ndarray:
    s = Solver(mesh_law=AnalyticMeshLaw(), dt=dt)
    return s.run(np.linspace(0.0, t_end, 11), W, 300.0)["transmission_error"]


def test_newmark_converges_at_order_two():
    ref = _te(6.25e-7)
    errors = [np.max(np.abs(_te(dt) - ref)) for dt in (2e-5, 1e-5, 5e-6)]
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    for r in ratios:
        assert 3.3 < r < 4.7, (errors, ratios)


def test_short_run_agrees_with_solve_ivp():
    """Newmark against LSODA on the same equations: checks the time stepping (and the C statics and damping
    against numpy's), not the model arrays, the mesh law or the excitation, which both routes share."""
    law = AnalyticMeshLaw(n_phase=64)  # coarse phase table: keeps LSODA's step count reasonable
    t_eval = np.linspace(0.0, 0.003, 31)
    s = Solver(mesh_law=law, dt=5e-6)
    te = s.run(t_eval, W, 300.0)["transmission_error"]
    ref = solve_reference(Solver(mesh_law=law), W, 300.0, t_eval, rtol=1e-9, atol=1e-15) @ s.model.projection.T
    dynamic = np.max(np.abs(ref - ref[0]))
    assert dynamic > 1e-9  # the meshes really vibrate
    assert np.max(np.abs(te - ref)) < 2e-3 * dynamic


def test_any_interval_is_covered_exactly_and_splitting_does_not_matter():
    s = Solver(mesh_law=AnalyticMeshLaw(), dt=1e-5)
    st0 = s.initial_state(W, 100.0)
    one = s.advance(st0, (W, 100.0), 0.0, 3.7e-4)       # 37 internal steps
    assert one[nm.I_T] == 3.7e-4
    # the same internal steps taken in two calls give the same result (to rounding, on each block's
    # scale: v and a are differences of u over h and h², so an element near zero has no relative precision)
    two = s.advance(s.advance(st0, (W, 100.0), 0.0, 2e-4), (W, 100.0), 2e-4, 3.7e-4)
    for block in (slice(nm.I_U, nm.I_V), slice(nm.I_V, nm.I_A), slice(nm.I_A, nm.I_DAMP)):
        np.testing.assert_allclose(two[block], one[block], rtol=0.0, atol=1e-9 * np.max(np.abs(one[block])))
    assert two[nm.I_DAMP] == one[nm.I_DAMP]
    tiny = s.advance(st0, (W, 100.0), 0.0, 1e-9)          # far shorter than dt
    assert tiny[nm.I_T] == 1e-9 and np.all(np.isfinite(tiny))


def test_imposed_speed_holds_and_carrier_speed_follows_the_ratio():
    s = Solver(mesh_law=AnalyticMeshLaw(), dt=2e-5)
    t = np.arange(0, 2001) * 1e-4
    speed = np.where(t < 0.1, W, 0.6 * W)
    r = s.run(t, speed, 200.0)
    # the prescribed coordinate never moves; the motor reaches each sampled speed one step later
    np.testing.assert_array_equal(r["motor_speed"][:-1], speed[:-1])
    late = t > 0.12
    ratio = 16 / (16 + 65)
    assert np.mean(r["carrier_speed"][late]) == pytest.approx(0.6 * W * ratio, rel=1e-4)
    early = (t > 0.02) & (t < 0.1)
    assert np.mean(r["carrier_speed"][early]) == pytest.approx(W * ratio, rel=1e-4)


@pytest.mark.parametrize("law", ["analytic", "ltca"])
def test_c_run_time_agrees_with_numpy_reference(law):
    """Same algorithm, two implementations; the LTCA table exercises the cell search."""
    mesh_law = AnalyticMeshLaw() if law == "analytic" else default_mesh_law()
    t = np.arange(0, 201) * 1e-4
    speed = W * (1.0 + 0.2 * t / t[-1])
    torque = 100.0 + 400.0 * t / t[-1]
    ref = Solver(mesh_law=mesh_law, dt=2e-5, backend="numpy").run(t, speed, torque)
    fast = Solver(mesh_law=mesh_law, dt=2e-5, backend="c").run(t, speed, torque)
    for name in ("test_ring_accel", "reaction_ring_accel", "carrier_speed", "motor_torque", "mesh_force",
                 "transmission_error", "mesh_stiffness"):
        scale = np.max(np.abs(ref[name]))
        np.testing.assert_allclose(fast[name], ref[name], rtol=0, atol=1e-9 * scale, err_msg=name)


def test_mean_motor_torque_is_near_zero_without_losses():
    s = Solver(mesh_law=AnalyticMeshLaw(), dt=2e-5)
    r = s.run(np.arange(0, 3001) * 1e-4, W, 300.0)
    mt = r["motor_torque"][1000:]
    assert abs(mt.mean()) < 0.02 * np.std(mt) + 1e-3 * 300.0


@pytest.mark.parametrize("rho", [1.0, 0.8])
def test_dense_output_agrees_with_numpy_reference_on_a_ragged_grid(rho):
    """Steps that are no whole number of internal steps (dense output, docs/runtime.md), tiny ones among them,
    and a ramped input: the C run time and the numpy reference give the same states."""
    law = AnalyticMeshLaw()
    steps = [1e-16, 3.3e-5, 1e-4, 2.7e-5, 4e-5, 1e-12, 7.7e-5, 1e-4, 5e-6] * 3
    states = {}
    for backend in ("c", "numpy"):
        s = Solver(mesh_law=law, dt=2e-5, backend=backend, rho_inf=rho)
        st, out, t = s.initial_state(W, 100.0), np.zeros(len(s.output_names)), 0.0
        rows = []
        for k, h in enumerate(steps):
            s.step(st, W * (1.0 + 0.01 * k), 100.0 + 20.0 * k, t + h, out)
            t = t + h
            rows.append(st.copy())
        states[backend] = np.array(rows)
    assert np.any(states["c"][:, nm.I_GRID_FLAG] == 1.0)  # the dense path was taken
    for block in (slice(nm.I_U, nm.I_V), slice(nm.I_V, nm.I_A), slice(nm.I_A, nm.I_DAMP)):
        scale = np.max(np.abs(states["numpy"][:, block]))
        np.testing.assert_allclose(states["c"][:, block], states["numpy"][:, block], rtol=0, atol=1e-9 * scale)
    np.testing.assert_array_equal(states["c"][:, nm.I_GRID_FLAG], states["numpy"][:, nm.I_GRID_FLAG])

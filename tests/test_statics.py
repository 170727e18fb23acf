"""Static equilibrium: load per mesh, test-ring reaction, motor torque, the initial state."""


import numpy as np
import pytest

from b2b_planetary import COORDINATE_NAMES, DEFAULT_RIG, AnalyticMeshLaw, Solver, constant_mesh_law
from b2b_planetary.geometry.gear_geometry import set_geometry
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.runtime.newmark import I_A, I_U, I_V, N

W = 1500 * RAD_S_PER_RPM
RB_RING = set_geometry(DEFAULT_RIG).rb_ring


@pytest.mark.parametrize("torque", [100.0, 500.0, 900.0])
def test_constant_stiffness_meshes_share_load_equally(torque):
    s = Solver(mesh_law=constant_mesh_law())
    y = s.outputs(s.initial_state(W, torque))
    expected = torque / (3 * RB_RING)
    for name in [n for n in y if n.startswith("mesh_force_")]:
        assert y[name] == pytest.approx(expected, rel=1e-9), name


@pytest.mark.parametrize("torque", [100.0, 700.0])
def test_varying_stiffness_shares_load_by_series_stiffness(torque):
    """Each planet's path (sun mesh and ring mesh in series) takes load in proportion to its
    series stiffness; the ring meshes together carry T_arm / r_br."""
    s = Solver(mesh_law=AnalyticMeshLaw())
    y = s.outputs(s.initial_state(W, torque))
    for group in ("reaction", "test"):
        f_ring = np.array([y[f"mesh_force_{group}_ring_planet{n}"] for n in (1, 2, 3)])
        f_sun = np.array([y[f"mesh_force_{group}_sun_planet{n}"] for n in (1, 2, 3)])
        k_ring = np.array([y[f"mesh_stiffness_{group}_ring_planet{n}"] for n in (1, 2, 3)])
        k_sun = np.array([y[f"mesh_stiffness_{group}_sun_planet{n}"] for n in (1, 2, 3)])
        assert f_ring.sum() == pytest.approx(torque / RB_RING, rel=1e-9)
        np.testing.assert_allclose(f_sun, f_ring, rtol=1e-9)  # planet torque balance
        series = 1.0 / (1.0 / k_ring + 1.0 / k_sun)
        np.testing.assert_allclose(f_ring / f_ring.sum(), series / series.sum(), rtol=1e-6)
        assert np.ptp(f_ring) > 1e-3 * f_ring.mean()  # the phases really differ


def test_test_ring_support_reacts_minus_arm_torque_and_motor_carries_none():
    torque = 400.0
    s = Solver(mesh_law=AnalyticMeshLaw())
    state = s.initial_state(W, torque)
    u = state[I_U:I_U + N]
    i = COORDINATE_NAMES.index("test_ring")
    support_torque = -DEFAULT_RIG.k_test_ring_support * u[i] / s.model.radii[i]
    assert support_torque == pytest.approx(-torque, rel=1e-9)
    assert abs(s.outputs(state)["motor_torque"]) < 1e-9 * torque


def test_start_is_at_rest_relative_to_the_rigid_rotation():
    s = Solver(mesh_law=AnalyticMeshLaw())
    state = s.initial_state(W, 300.0)
    assert np.all(state[I_V:I_V + N] == 0.0) and np.all(state[I_A:I_A + N] == 0.0)  # relative v and a
    y = s.outputs(state)
    assert y["carrier_speed"] == pytest.approx(W * 16 / (16 + 65), rel=1e-12)


def test_zero_torque_is_the_undeformed_state():
    s = Solver(mesh_law=AnalyticMeshLaw())
    assert np.all(s.initial_state(W, 0.0)[I_U:I_U + N] == 0.0)

"""The viscous damping ratio per mesh (Rig.mesh_damping_ratio, the gearbox file's damping.mesh_damping_ratio):
c_j = 2·zeta·sqrt(k_j·m_eq,j) along each mesh's line of action, beside Rayleigh's; the C run time's matrix
against numpy's, a mesh's dashpot against its definition from the rig's own data, and the file key."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from b2b_planetary import DEFAULT_RIG, Solver
from b2b_planetary.gearbox.gearbox_file import GearboxFileError, gearbox_toml, parse_gearbox
from b2b_planetary.geometry.gear_geometry import set_geometry

ZETA = 0.05


@pytest.fixture(scope="module")
def solvers():
    law = Solver().mesh_law
    damped = dataclasses.replace(DEFAULT_RIG, mesh_damping_ratio=ZETA, rayleigh_stiffness=0.0, rayleigh_mass=0.0)
    return Solver(rig=damped, mesh_law=law), Solver(rig=DEFAULT_RIG, mesh_law=law)


@pytest.mark.parametrize("torque", [100.0, 500.0])
def test_the_run_times_damping_is_numpys(solvers, torque):
    s, plain = solvers
    for solver in (s, plain):
        c_py = solver.damping_matrix(torque)
        assert np.max(np.abs(solver.runtime_model.damping(torque) - c_py)) <= 1e-12 * np.max(np.abs(c_py))


def test_a_test_ring_mesh_dashpot_from_the_rigs_own_data(solvers):
    """The test set's ring-planet 1 mesh couples the test ring (clamped), planet 1 and the carrier; its dashpot
    along the line of action is 2·zeta·sqrt(k·m_eq), m_eq from the Table 2 inertias on their base radii (the
    carrier's with the planets' orbital inertia N·m_p·a²)."""
    s, _ = solvers
    torque = 300.0
    m = s.model
    j = m.mesh_names.index("test_ring_planet1")
    geo = set_geometry(DEFAULT_RIG)
    r = DEFAULT_RIG
    k = m.damping_mesh_stiffness(s.mesh_law, torque)[j]
    carrier_mass = (r.inertia_carrier + r.n_planets * r.mass_planet * geo.centre_distance**2) / geo.centre_distance**2
    inv = (1.0 / (r.inertia_ring / geo.rb_ring**2) + 1.0 / (r.inertia_planet / geo.rb_planet**2)
           + geo.cos_alpha_rp**2 / carrier_mass)
    c = 2.0 * ZETA * math.sqrt(k / inv)
    g = m.projection[j]
    expected = c * np.outer(g, g)
    others = np.zeros_like(expected)
    for i in range(len(m.mesh_names)):
        if i != j:
            gi = m.projection[i]
            ki = m.damping_mesh_stiffness(s.mesh_law, torque)[i]
            invi = ((gi * gi) @ np.where(np.arange(gi.size) == 2, 0.0, 1.0 / m.mass_at(torque)))
            others += 2.0 * ZETA * math.sqrt(ki / invi) * np.outer(gi, gi)
    assert np.allclose(s.damping_matrix(torque), expected + others, rtol=1e-12, atol=0.0)
    assert expected[m.coordinate_names.index("test_planet1"), m.coordinate_names.index("test_planet1")] == \
        pytest.approx(c * 1.0)  # the planet's coefficient is ±1 on its own coordinate


def test_mesh_damping_damps_the_response(solvers):
    s, _ = solvers
    undamped = Solver(rig=dataclasses.replace(DEFAULT_RIG, rayleigh_stiffness=0.0, rayleigh_mass=0.0),
                      mesh_law=s.mesh_law)
    t = np.arange(0, 2001) * 1e-4
    a = s.run(t, 157.08, 300.0)["mesh_force"][1000:]
    b = undamped.run(t, 157.08, 300.0)["mesh_force"][1000:]
    assert np.std(a - a.mean(axis=0)) < np.std(b - b.mean(axis=0))


def test_the_gearbox_file_carries_the_ratio_and_refuses_a_bad_one():
    rig = dataclasses.replace(DEFAULT_RIG, mesh_damping_ratio=0.08)
    text = gearbox_toml(rig)
    assert "mesh_damping_ratio = 0.08" in text
    assert parse_gearbox(text, "mine.toml") == rig
    with pytest.raises(GearboxFileError, match=r"damping.mesh_damping_ratio = 2.*\[0, 1\]"):
        parse_gearbox(text.replace("mesh_damping_ratio = 0.08", "mesh_damping_ratio = 2"), "mine.toml")

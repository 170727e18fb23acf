"""Checks that benchmarks/mutants.py found missing: each fails on its mutation (py_pitch_phase_swapped,
py_error_ring_planet_sign, analysis_first_period), by a route independent of the code it checks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from b2b_planetary import DEFAULT_RIG, AnalyticMeshLaw
from b2b_planetary.mesh.mesh_errors import COEF_PITCH
from b2b_planetary.mesh.mesh_law import RING_PLANET, SUN_PLANET
from b2b_planetary.rig.parameters import SetErrors


@pytest.mark.parametrize("mesh_type", [SUN_PLANET, RING_PLANET])
def test_the_analytic_laws_pitch_point_is_the_centre_of_its_single_contact_span(mesh_type):
    """The pitch point sits in the middle of single contact: the stiffness wave is k_min there and symmetric
    about it (its double-contact box spans [0, eps - 1) of each cycle), for each mesh type's own ratio."""
    law = AnalyticMeshLaw()
    pitch = law.table.pitch_phase[mesh_type]
    x = np.linspace(0.0, 0.5, 501)
    left, right = law.stiffness(mesh_type, pitch - x), law.stiffness(mesh_type, pitch + x)
    span = law.k_max[mesh_type] - law.k_min[mesh_type]
    assert np.max(np.abs(left - right)) < 1e-9 * span
    assert law.stiffness(mesh_type, np.array([pitch]))[0] == pytest.approx(law.k_min[mesh_type], rel=1e-9)


def test_a_planet_pitch_error_loads_its_two_meshes_as_the_planets_own_rotation_does():
    """A planet tooth moved along its pitch circle acts on both of its meshes as a turn of that planet: the
    ring-mesh pulse over the sun-mesh pulse is the ratio of the planet's coefficients in the projection G
    (-1: the sun and the ring load opposite flanks), taken from the model, not from the error table."""
    rig = dataclasses.replace(DEFAULT_RIG, errors_test=SetErrors(pitch_error=2e-6, pitch_error_member="planet2"))
    from b2b_planetary import Solver

    model = Solver(rig=rig, mesh_law=AnalyticMeshLaw()).model
    coefs, dofs = model.error_tables()
    planet = model.coordinate_names.index("test_planet2")
    meshes = [j for j in range(len(model.mesh_names)) if model.mesh_dofs[j, 1] == planet]
    sun = next(j for j in meshes if "sun" in model.mesh_names[j])
    ring = next(j for j in meshes if "ring" in model.mesh_names[j])
    g = model.projection
    assert coefs[sun, COEF_PITCH] != 0.0 and coefs[ring, COEF_PITCH] != 0.0
    assert coefs[ring, COEF_PITCH] / coefs[sun, COEF_PITCH] == pytest.approx(g[ring, planet] / g[sun, planet])


def test_the_first_period_peak_is_taken_after_the_settling_time():
    """A synthetic run: a large transient before the settling time, then a known sine. The first-period peak
    is the sine's extremes (the transient must not show), from analyse's own segment start."""
    from harness.analysis import analyse

    fs, settle = 20000.0, 0.3
    time = np.arange(int(0.8 * fs)) / fs
    wc = 2 * math.pi * 10.0  # a 10 Hz carrier: 0.1 s periods
    accel = 3.0 * np.sin(2 * math.pi * 250.0 * time) + 0.5
    accel[time < settle] += 80.0 * np.exp(-time[time < settle] / 0.05)
    data = {"time": time, "test_ring_accel": accel, "carrier_speed": np.full(time.size, wc)}
    a = analyse(None, data, settle=settle)
    assert a.peak_period[0] == pytest.approx(3.5, abs=1e-3)
    assert a.peak_period[1] == pytest.approx(-2.5, abs=1e-3)


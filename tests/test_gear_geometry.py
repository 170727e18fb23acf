"""Gear geometry: Table 2 base circles, no-backlash centre distance, tip rounding, interference."""

import math

import numpy as np
import pytest

from b2b_planetary.geometry.gear_geometry import (
    MESHES,
    inverse_involute,
    involute,
    mesh_geometry,
    set_geometry,
    tooth_profiles,
)
from b2b_planetary.rig.parameters import DEFAULT_RIG

RIG = DEFAULT_RIG
GEO = set_geometry(RIG)
PROF = tooth_profiles(RIG)


def test_base_diameters_match_table_2():
    for rb, table in ((GEO.rb_sun, 61.3e-3), (GEO.rb_planet, 92.0e-3), (GEO.rb_ring, 249.3e-3)):
        assert 2 * rb == pytest.approx(table, rel=2e-3)


def test_involute_inverse_roundtrip():
    for a in np.radians([5.0, 17.0, 20.0, 23.5, 30.0]):
        assert inverse_involute(involute(a)) == pytest.approx(a, abs=1e-13)


def test_both_meshes_share_the_centre_distance_without_backlash():
    """Tooth thicknesses from the profiles (not the x_ring formula) close each mesh exactly."""
    a = GEO.centre_distance
    sun, planet, ring = PROF["sun"], PROF["planet"], PROF["ring"]
    # sun–planet: operating pitch radii split a in the ratio of the base radii.
    rws, rwp = a * sun.rb / (sun.rb + planet.rb), a * planet.rb / (sun.rb + planet.rb)
    arc = 2 * rws * sun.flank_angle(rws) + 2 * rwp * planet.flank_angle(rwp)
    assert arc == pytest.approx(2 * math.pi * rws / sun.teeth, rel=1e-9)
    # ring–planet: the planet tooth fills the ring's tooth space at the operating pitch circles.
    rwr, rwp2 = a * ring.rb / (ring.rb - planet.rb), a * planet.rb / (ring.rb - planet.rb)
    space = 2 * rwr * (math.pi / ring.teeth - ring.flank_angle(rwr))
    assert 2 * rwp2 * planet.flank_angle(rwp2) == pytest.approx(space, rel=1e-9)
    assert a * GEO.cos_alpha_sp == pytest.approx(sun.rb + planet.rb)
    assert a * GEO.cos_alpha_rp == pytest.approx(ring.rb - planet.rb)


def test_tip_root_clearances():
    a, m = GEO.centre_distance, GEO.module
    sun, planet, ring = PROF["sun"], PROF["planet"], PROF["ring"]
    clearances = (a - sun.ra - planet.rf, a - planet.ra - sun.rf, ring.rf - a - planet.ra, ring.ra - a - planet.rf)
    assert min(clearances) > 0.15 * m


@pytest.mark.parametrize("name", ["sun", "planet", "ring"])
def test_tip_rounding_is_tangent_to_flank_and_tip_circle(name):
    p = PROF[name]
    c, s, e = (np.asarray(v) for v in (p.round_centre, p.round_start, p.round_end))
    assert np.hypot(*(s - c)) == pytest.approx(p.tip_radius, rel=1e-9)
    assert np.hypot(*(e - c)) == pytest.approx(p.tip_radius, rel=1e-9)
    assert np.hypot(*e) == pytest.approx(p.ra, rel=1e-12)
    rho = np.hypot(*s)
    assert math.atan2(s[0], s[1]) == pytest.approx(float(p.flank_angle(rho)), abs=1e-12)  # start is on the involute
    # The arc leaves the involute tangentially: the involute normal at the start points to the centre.
    d = 1e-7
    t = np.array([(rho + d) * math.sin(p.flank_angle(rho + d)), (rho + d) * math.cos(p.flank_angle(rho + d))]) - s
    assert abs(np.dot(t / np.hypot(*t), (c - s) / p.tip_radius)) < 1e-5
    # The rounding lies inside the nominal tooth.
    pts = p.rounding_points(50)
    r = np.hypot(pts[:, 0], pts[:, 1])
    assert np.all(np.arctan2(pts[:, 0], pts[:, 1]) <= p.flank_angle(r) + 1e-12)


@pytest.mark.parametrize("mesh", MESHES)
def test_textbook_contact_ratio_and_pitch_phase(mesh):
    mg = mesh_geometry(RIG, mesh)
    a, pb = GEO.centre_distance, GEO.base_pitch
    d, n = mg.driver, mg.driven
    if mesh == "sun-planet":
        eps = (math.sqrt(d.ra**2 - d.rb**2) + math.sqrt(n.ra**2 - n.rb**2) - a * math.sin(GEO.alpha_sp)) / pb
        assert mg.contact_ratio == pytest.approx(GEO.contact_ratio_sp, rel=1e-12)
        assert mg.pitch_phase == pytest.approx(GEO.pitch_phase_sp, rel=1e-12)
    else:
        eps = (math.sqrt(d.ra**2 - d.rb**2) - math.sqrt(n.ra**2 - n.rb**2) + a * math.sin(GEO.alpha_rp)) / pb
        assert mg.contact_ratio == pytest.approx(GEO.contact_ratio_rp, rel=1e-12)
        assert mg.pitch_phase == pytest.approx(GEO.pitch_phase_rp, rel=1e-12)
    assert mg.contact_ratio == pytest.approx(eps, rel=1e-12)
    assert 1.2 < mg.contact_ratio_form < mg.contact_ratio < 2.0
    assert 0.0 < mg.pitch_phase < mg.contact_ratio


@pytest.mark.parametrize("mesh", MESHES)
def test_active_profile_stays_on_the_generated_involute(mesh):
    """No tip interference: contact from tip to tip stays above each flank's form circle."""
    mg = mesh_geometry(RIG, mesh)
    o1, o2 = np.asarray(mg.centre_driver), np.asarray(mg.centre_driven)
    start, end = mg.point(mg.s_start), mg.point(mg.s_end)
    r_drv_low = np.hypot(*(start - o1))
    r_dvn_low = np.hypot(*(end - o2))
    assert r_drv_low > mg.driver.r_form
    if mg.driven.internal:
        assert r_dvn_low < mg.driven.r_form
    else:
        assert r_dvn_low > mg.driven.r_form


def test_bad_mesh_name():
    with pytest.raises(ValueError, match="mesh must be one of"):
        mesh_geometry(RIG, "sun-ring")

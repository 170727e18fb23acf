"""Gear design soundness and the identification score (b2b_planetary.design.gear_design, harness.paper.identify)."""

import math
from dataclasses import replace

import pytest

from b2b_planetary import DEFAULT_RIG
from b2b_planetary.design import gear_design as gd
from b2b_planetary.geometry.gear_geometry import tooth_profiles


def _rig(alpha_deg: float, x_sun: float, x_planet: float, **changes):
    return replace(DEFAULT_RIG, gears=gd.gear_data(alpha_deg, x_sun, x_planet, **changes))


def test_default_gears_are_sound_and_on_the_papers_base_circles():
    g = DEFAULT_RIG.gears
    assert gd.design_problems(DEFAULT_RIG) == []
    assert g.module * math.cos(g.pressure_angle) == pytest.approx(gd.BASE_MODULE, rel=1e-12)


def test_undercut_limit_agrees_with_the_generated_profile():
    """Second route: the rack's straight flank ends below the base circle exactly when x < x_min."""
    a = 17.5
    alpha = math.radians(a)
    g0 = gd.gear_data(a, 0.4, 0.4)
    h = g0.dedendum - g0.root_radius_coeff * (1.0 - math.sin(alpha))
    x_min = h - DEFAULT_RIG.teeth_sun * math.sin(alpha) ** 2 / 2.0
    for x, undercut in ((x_min - 0.01, True), (x_min + 0.01, False)):
        rig = _rig(a, x, 0.4)
        sun = tooth_profiles(rig)["sun"]
        assert (sun.r_form <= sun.rb * (1 + 1e-12)) == undercut
        assert any("sun undercut" in p for p in gd.design_problems(rig)) == undercut


def test_unsound_designs_are_named():
    assert any("tip thickness" in p for p in gd.design_problems(_rig(25.0, 0.8, 0.4)))
    assert any("form circle" in p for p in gd.design_problems(_rig(17.5, 0.0, 0.0)))


def test_a_tip_that_does_not_clear_its_mates_root_is_unsound():
    """Shifts of +0.3/+0.6 with 1.15·m addenda put the sun's tip 0.019·m into the planet's root circle (the
    centre distance grows by less than the shifts): refused, with the clearance named; the same design with its
    tips shortened to 0.95·m clears 0.15·m (standard 1.0·m leaves 0.131·m). Independent route: the radii from
    the tooth profiles."""
    long_teeth = _rig(18.5, 0.3, 0.6, addendum_sun=1.15, addendum_planet=1.15, addendum_ring=1.0)
    prof, a = tooth_profiles(long_teeth), gd.set_geometry(long_teeth).centre_distance
    assert a - prof["sun"].ra - prof["planet"].rf < 0.0
    assert any(p.startswith("clearance sun tip to planet root") for p in gd.design_problems(long_teeth))
    short = _rig(18.5, 0.3, 0.6, addendum_sun=0.95, addendum_planet=0.95, addendum_ring=1.0)
    assert not any(p.startswith("clearance") for p in gd.design_problems(short))


def test_score_is_zero_at_the_interval_centres_and_one_per_term_at_an_edge():
    centre = {n: math.sqrt(lo * hi) for n, _, _, _, lo, hi in gd.TARGETS}
    lo_r, hi_r = gd.RATIO_TARGET
    centre["rp_max_100"] = centre["sp_max_100"] * math.sqrt(lo_r * hi_r)   # keep the ratio centred too
    ratios = {"sp_100": 1.2, "rp_100": 1.2, "sp_900": 1.3, "rp_900": 1.3}
    s = gd.StiffnessSummary(extremes=centre, contact_ratio=ratios)
    total, terms = gd.score(s)
    assert abs(terms["ratio"]) < 1e-12
    edge = dict(centre, sp_min_100=gd.TARGETS[0][4])
    _, terms_edge = gd.score(gd.StiffnessSummary(extremes=edge, contact_ratio=ratios))
    assert terms_edge["sp_min_100"] == pytest.approx(-1.0)
    shrinking = dict(ratios, rp_900=1.1)
    assert gd.score(gd.StiffnessSummary(extremes=centre, contact_ratio=shrinking))[0] == math.inf


def test_stiffness_scales_with_face_width_as_the_fit_assumes():
    """The closed-form width fit treats k ∝ b, a first guess that identify then re-analyses at the
    rounded width: over the search's range of widths (+20 %) the LTCA agrees to 1.5 % (Weber's
    contact term is not linear in b; ×2 gives 1.93)."""
    a = gd.stiffness_summary(DEFAULT_RIG, n_phase=64)
    b = gd.stiffness_summary(replace(DEFAULT_RIG, gears=replace(DEFAULT_RIG.gears,
                                                                 face_width=1.2 * DEFAULT_RIG.gears.face_width)), 64)
    for name in a.extremes:
        assert b.extremes[name] / a.extremes[name] == pytest.approx(1.2, rel=0.015)

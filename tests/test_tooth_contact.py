"""Tooth compliance, contact search and load sharing (quasi-static LTCA)."""

import dataclasses

import numpy as np
import pytest

from b2b_planetary.geometry.gear_geometry import MESHES, mesh_geometry, tooth_profiles
from b2b_planetary.geometry.iso6336 import iso_stiffness
from b2b_planetary.geometry.tooth_compliance import tooth_compliance, weber_approach
from b2b_planetary.geometry.tooth_contact import (
    CONTACT_DRIVEN_TIP,
    CONTACT_DRIVER_TIP,
    CONTACT_INVOLUTE,
    pair_states,
    solve_load_sharing,
)
from b2b_planetary.mesh.mesh_tables import mesh_load
from b2b_planetary.rig.parameters import DEFAULT_RIG

RIG = DEFAULT_RIG
N = 1000
PHASE = np.arange(N) / N


@pytest.fixture(scope="module", params=MESHES)
def mesh_states(request):
    return request.param, pair_states(RIG, request.param, PHASE)


def test_gap_zero_on_the_involute_path_and_positive_elsewhere(mesh_states):
    mesh, st = mesh_states
    mg = mesh_geometry(RIG, mesh)
    s = mg.s_start + (PHASE[:, None] + np.array([-1, 0, 1, 2])[None, :]) * mg.base_pitch
    inside = (s > mg.s_start_form + 1e-9) & (s < mg.s_end_form - 1e-9)
    assert np.all(st.gap[inside] == 0.0) and np.all(st.kind[inside] == CONTACT_INVOLUTE)
    outside = (s < mg.s_start_form - 1e-9) | (s > mg.s_end_form + 1e-9)
    assert np.all(st.gap[outside] > 0.0)
    # The separation opens monotonically away from the involute path on either side.
    for j in range(st.gap.shape[1]):
        g = st.gap[:, j]
        before, after = outside[:, j] & (s[:, j] < mg.s_start_form), outside[:, j] & (s[:, j] > mg.s_end_form)
        assert np.all(np.diff(g[before][np.isfinite(g[before])]) <= 1e-15)
        assert np.all(np.diff(g[after][np.isfinite(g[after])]) >= -1e-15)


@pytest.mark.parametrize("mesh", MESHES)
def test_zero_load_contact_ratio_is_the_textbook_value(mesh):
    """Sharp tips: the nominal-tip formula; rounded tips: the same formula on the tip form radii."""
    sharp = dataclasses.replace(RIG, gears=dataclasses.replace(RIG.gears, tip_radius_coeff=0.0))
    for rig, textbook in ((sharp, mesh_geometry(sharp, mesh).contact_ratio),
                          (RIG, mesh_geometry(RIG, mesh).contact_ratio_form)):
        st = pair_states(rig, mesh, PHASE)
        ecr = float(np.mean(np.sum(st.gap <= 0.0, axis=1)))
        assert ecr == pytest.approx(textbook, rel=0.01)
        ls = solve_load_sharing(st, 1e-3)   # a vanishing load sees the same pairs
        assert ls.effective_contact_ratio == pytest.approx(textbook, rel=0.01)


def test_single_pair_region_where_the_textbook_says(mesh_states):
    mesh, st = mesh_states
    mg = mesh_geometry(RIG, mesh)
    eps = mg.contact_ratio_form
    phi_a = (mg.s_start_form - mg.s_start) / mg.base_pitch   # involute contact starts here
    n0 = np.sum(st.gap <= 0.0, axis=1)
    u = (PHASE - phi_a) % 1.0                                  # phase from the start of involute contact
    margin = 3.0 / N
    assert np.all(n0[(u > margin) & (u < eps - 1 - margin)] == 2)
    assert np.all(n0[(u > eps - 1 + margin) & (u < 1 - margin)] == 1)


@pytest.mark.parametrize("torque", [100.0, 900.0, 2000.0])
def test_load_sharing_sums_to_the_load_and_is_compatible(mesh_states, torque):
    _, st = mesh_states
    load = mesh_load(torque)
    ls = solve_load_sharing(st, load)
    np.testing.assert_allclose(ls.pair_force.sum(axis=1), load, rtol=1e-8)
    assert np.all(ls.pair_force >= 0.0)
    loaded = ls.pair_force > 0.0
    te = ls.transmission_error[:, None]
    assert np.all(st.gap[loaded] < te.repeat(st.gap.shape[1], 1)[loaded])       # loaded pairs closed
    assert np.all(st.gap[~loaded] >= te.repeat(st.gap.shape[1], 1)[~loaded])    # the others still open
    assert np.all(ls.stiffness_tangent > 0) and np.all(ls.stiffness_secant > 0)


@pytest.mark.parametrize("torque", [100.0, 900.0])
def test_loaded_transmission_error_is_continuous_in_phase(mesh, torque):
    """The largest phase-to-phase jump of the loaded TE halves when the phase step halves."""
    jumps = []
    for n in (1000, 2000, 4000):
        ph = np.arange(n) / n
        te = solve_load_sharing(pair_states(RIG, mesh, ph), mesh_load(torque)).transmission_error
        jumps.append(np.max(np.abs(np.diff(np.r_[te, te[0]]))))
    assert jumps[1] < 0.6 * jumps[0] and jumps[2] < 0.6 * jumps[1]


@pytest.fixture(params=MESHES)
def mesh(request):
    return request.param


def test_compliance_converged_in_tooth_integration_points(mesh):
    default = pair_states(RIG, mesh, PHASE[::10])            # n_gauss = 16
    fine = pair_states(RIG, mesh, PHASE[::10], n_gauss=64)
    np.testing.assert_allclose(default.compliance, fine.compliance, rtol=1e-5)
    for p in tooth_profiles(RIG).values():
        lo, hi = p.involute_range
        rho = np.linspace(lo, hi, 7)
        args = (RIG.gears.face_width, RIG.gears.young_modulus, RIG.gears.poisson_ratio, 0.175 if p.internal else 0.02)
        c = [tooth_compliance(p, rho, *args, n_gauss=n).total for n in (4, 8, 16, 64)]
        err = [np.max(np.abs(ci / c[-1] - 1)) for ci in c[:-1]]
        assert err[2] < 1e-5 and err[2] <= err[1] <= err[0]   # converging, converged at 16


def test_converged_in_tip_rounding_samples(mesh):
    """The default sampling of the tip rounding (96 points) against four times as many."""
    ks = []
    for n_round in (96, 384):
        st = pair_states(RIG, mesh, PHASE, n_round=n_round)
        ks.append(solve_load_sharing(st, mesh_load(900.0)).stiffness_tangent)
    np.testing.assert_allclose(ks[0], ks[1], rtol=5e-3)


def test_weber_contact_is_nonlinear_stiffening():
    g = RIG.gears
    f = np.array([10.0, 100.0, 1000.0, 5000.0])
    d, dd = weber_approach(f, 5e-3, 3e-3, 3e-3, g.face_width, g.young_modulus, g.poisson_ratio)
    secant, tangent = f / d, 1.0 / dd
    assert np.all(np.diff(secant) > 0) and np.all(np.diff(tangent) > 0)   # stiffer under load
    assert np.all(tangent > secant)
    # Smaller curvature radius (tip rounding) -> softer contact.
    d_tip, _ = weber_approach(f, 0.2e-3, 3e-3, 3e-3, g.face_width, g.young_modulus, g.poisson_ratio)
    assert np.all(d_tip > d)


def test_ring_tooth_is_stiffer_at_its_root_than_at_its_tip():
    ring = tooth_profiles(RIG)["ring"]
    lo, hi = ring.involute_range
    g = RIG.gears
    c = tooth_compliance(ring, np.array([lo, hi]), g.face_width, g.young_modulus, g.poisson_ratio,
                         g.rim_radius_ring).total
    assert c[0] > 2 * c[1]   # load at the tip (smallest radius) bends the tooth most


@pytest.mark.parametrize("mesh", MESHES)
def test_stiffness_per_face_width_matches_iso_6336_order(mesh):
    """At the ISO reference load (F_t/b >= 100 N/mm): LTCA vs ISO 6336-1 method B c', c_gamma_alpha."""
    b = RIG.gears.face_width
    torque = 100.0 * b * 1e3 / np.cos(RIG.gears.pressure_angle) * RIG.n_planets * 0.1246032  # F_t/b = 100 N/mm
    iso = iso_stiffness(mesh, torque)
    assert iso.load_per_width == pytest.approx(100.0, rel=1e-3)
    ls = solve_load_sharing(pair_states(RIG, mesh, PHASE), mesh_load(torque))
    c_single = ls.stiffness_tangent[ls.n_contact == 1].max() / b * 1e-9   # N/(mm·µm)
    c_mesh = ls.stiffness_tangent.mean() / b * 1e-9
    assert 8.0 < c_single < 20.0 and 12.0 < c_mesh < 30.0              # the ISO 14 / 20 order
    assert c_single / iso.c_single == pytest.approx(1.0, abs=0.3)
    assert c_mesh / iso.c_mesh == pytest.approx(1.0, abs=0.3)


@pytest.mark.parametrize("mesh", MESHES)
def test_tip_rounding_transition_is_visible(mesh):
    """Under load a pair is carried on its tip rounding at the edges of double contact, with a
    stiffness between one and two involute pairs, over a phase span that widens with load. (With
    the identified 0.1·m rounding its median is 2–3.4 % below two involute pairs.)"""
    st = pair_states(RIG, mesh, PHASE)
    spans = []
    for torque in (100.0, 900.0):
        ls = solve_load_sharing(st, mesh_load(torque))
        on_tip = np.any((ls.pair_force > 0) & np.isin(st.kind, (CONTACT_DRIVER_TIP, CONTACT_DRIVEN_TIP)), axis=1)
        two_involute = np.sum((ls.pair_force > 0) & (st.kind == CONTACT_INVOLUTE), axis=1) == 2
        one = ls.n_contact == 1
        spans.append(on_tip.mean())
        k = ls.stiffness_tangent
        assert on_tip.any()
        assert np.median(k[on_tip]) < np.median(k[two_involute])
        assert np.median(k[on_tip]) > 1.03 * np.median(k[one])
    assert spans[1] > spans[0]



def _tooth_polygon(p, n: int = 4000) -> np.ndarray:
    """Closed tooth-frame polygon of the active half tooth: root-side arc, flank, rounding, tip land
    (the centreline closes it)."""
    lo, hi = p.involute_range
    r_root, r_tip = (hi, lo) if p.internal else (lo, hi)
    rho = np.linspace(r_root, r_tip, n)
    arc = lambda r, a, b: np.stack([r * np.sin(np.linspace(a, b, 200)), r * np.cos(np.linspace(a, b, 200))], -1)  # noqa: E731
    flank = np.stack([rho * np.sin(p.flank_angle(rho)), rho * np.cos(p.flank_angle(rho))], axis=-1)
    th_end = np.arctan2(p.round_end[0], p.round_end[1])
    return np.vstack([arc(r_root, 0.0, float(p.flank_angle(r_root))), flank, p.rounding_points(n),
                      arc(p.ra, th_end, 0.0)])


def _first_overlap(mg, poses, polys, s: float, turn: int, upper: float) -> float:
    """Smallest rotation (rad) of gear ``turn`` (0 driver forward, 1 driven back) that makes the
    two real tooth polygons overlap, by bisection; the other gear stays in its rigid position."""
    from matplotlib.path import Path

    paths = [Path(p) for p in polys]
    gam = [pose.gamma(np.array(s)) for pose in poses]

    def overlap(d_angle: float) -> bool:
        g = list(gam)
        g[turn] = g[turn] + poses[turn].o * d_angle      # both: tooth-frame angles of the other gear drop
        for a, b in ((0, 1), (1, 0)):
            th, rr = poses[b].tooth_polar(poses[a].to_fixed(polys[a], g[a]), g[b])
            if paths[b].contains_points(np.stack([rr * np.sin(th), rr * np.cos(th)], -1)).any():
                return True
        return False

    lo, hi = 0.0, upper
    assert not overlap(lo) and overlap(hi)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if overlap(mid) else (mid, hi)
    return hi


@pytest.mark.parametrize("mesh", MESHES)
def test_separation_matches_a_brute_force_profile_intersection(mesh):
    """Independent check of the contact search off the involute path: turn the gear whose involute
    flank is touched (the separation is its roll length, the flank moving along its own normal)
    rigidly until the real tooth polygons first overlap."""
    from b2b_planetary.geometry.tooth_contact import _Pose

    mg = mesh_geometry(RIG, mesh)
    poses = (_Pose(mg, mg.driver, mg.centre_driver, True), _Pose(mg, mg.driven, mg.centre_driven, False))
    polys = (_tooth_polygon(mg.driver, 1000), _tooth_polygon(mg.driven, 1000))
    st = pair_states(RIG, mesh, PHASE)
    rows, cols = np.where((st.gap > 0.05e-6) & (st.gap < 30e-6))
    picks = list(zip(rows, cols, strict=True))[:: max(1, len(rows) // 6)]
    for r, c in picks:
        s = mg.s_start + (PHASE[r] + [-1, 0, 1, 2][c]) * mg.base_pitch
        turn = 1 if st.kind[r, c] == CONTACT_DRIVER_TIP else 0     # the gear that owns the flank
        rb = (mg.driver, mg.driven)[turn].rb
        brute = rb * _first_overlap(mg, poses, polys, s, turn, 3.0 * st.gap[r, c] / rb)
        assert brute == pytest.approx(st.gap[r, c], rel=0.01, abs=0.03e-6), (PHASE[r], c, st.kind[r, c])
    assert len(picks) >= 6

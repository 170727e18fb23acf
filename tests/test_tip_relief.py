"""Tip relief in the LTCA: separations along the path, a brute-force check, load and stiffness effects."""

import dataclasses

import numpy as np
import pytest
from test_tooth_contact import _first_overlap, _tooth_polygon

from b2b_planetary.design.gear_design import design_problems
from b2b_planetary.geometry.gear_geometry import MESHES, mesh_geometry, tooth_profiles
from b2b_planetary.geometry.tooth_contact import (
    CONTACT_DRIVEN_TIP,
    CONTACT_DRIVER_TIP,
    CONTACT_INVOLUTE,
    PAIRS,
    pair_states,
    solve_load_sharing,
)
from b2b_planetary.mesh.mesh_tables import (
    _cache_key,
    build_tables,
    design_tip_relief,
    load_sharing,
    mesh_load,
    transmission_error,
)
from b2b_planetary.rig.parameters import DEFAULT_RIG, RELIEF_SHAPES, TipRelief

RIG = DEFAULT_RIG
PHASE = np.arange(400) / 400
DESIGN_TORQUE = 500.0   # N·m, the paper's reference load
N_PHASE = 128           # the PP and mean stiffness below move < 1 % from 128 to 1000 phases


def _relieved(rig=RIG, **reliefs):
    gears = dataclasses.replace(rig.gears, **{f"relief_{k}": v for k, v in reliefs.items()})
    return dataclasses.replace(rig, gears=gears)


def _pair_s(mg, phase=PHASE):
    return mg.s_start + (phase[:, None] + np.asarray(PAIRS)[None, :]) * mg.base_pitch


def _tip_form_s(mg):
    """s of the driven and the driver tip form points on the line of action (where the relief is largest)."""
    sign_dvn = +1 if mg.driven.internal else -1    # the planet unwinds toward -s in the sun–planet mesh
    s_dvn = mg.s_tangent_driven + sign_dvn * np.sqrt(mg.driven.r_tip_form**2 - mg.driven.rb**2)
    s_drv = mg.s_tangent_driver + np.sqrt(mg.driver.r_tip_form**2 - mg.driver.rb**2)
    return s_dvn, s_drv


@pytest.mark.parametrize("shape", sorted(RELIEF_SHAPES))
@pytest.mark.parametrize("mesh", MESHES)
def test_separation_on_the_path_is_the_relief_of_both_tips(mesh, shape):
    """To first order in the relief, the separation at line-of-action position s is the driven
    tip's relief falling from the path start plus the driver tip's rising toward the path end
    (the roll length of either gear changes one for one with s): amount at each tip form point,
    0 beyond ``length``, the shape between. The relieved flanks touch slightly off the line of
    action, lower by R'^2/2K (second order): the difference quarters when the relief halves."""
    mg = mesh_geometry(RIG, mesh)
    s = _pair_s(mg)
    s_dvn, s_drv = _tip_form_s(mg)
    # The involute path of the default rig is limited by both tip form radii (not by a form circle).
    assert mg.s_start_form == pytest.approx(s_dvn, abs=1e-12) and mg.s_end_form == pytest.approx(s_drv, abs=1e-12)
    span = mg.s_end_form - mg.s_start_form
    p = RELIEF_SHAPES[shape]
    path = (s > mg.s_start_form) & (s < mg.s_end_form)
    rel_dev = []
    for scale in (1.0, 0.5, 0.25, 0.125):
        relief_dvn = TipRelief(6e-6 * scale, 0.30 * span, shape)
        relief_drv = TipRelief(9e-6 * scale, 0.25 * span, shape)
        rig = _relieved(**{mg.driven.name: relief_dvn, mg.driver.name: relief_drv})
        st = pair_states(rig, mesh, PHASE)
        first_order = (relief_dvn.amount * np.clip((s_dvn + relief_dvn.length - s) / relief_dvn.length, 0, 1) ** p
                       + relief_drv.amount * np.clip((s - (s_drv - relief_drv.length)) / relief_drv.length, 0, 1) ** p)
        on_path = path & (st.kind == CONTACT_INVOLUTE)
        assert on_path.sum() == path.sum()
        dev = first_order[on_path] - st.gap[on_path]
        assert dev.min() > -1e-15                       # the line-of-action point is one candidate
        rel_dev.append(dev.max() / relief_drv.amount)
        middle = path & (s > s_dvn + relief_dvn.length) & (s < s_drv - relief_drv.length)
        assert middle.any() and np.all(st.gap[middle] == 0.0)
    rel_dev = np.array(rel_dev)
    assert np.all(rel_dev[-1] < 0.03) and np.all(rel_dev > 0)
    np.testing.assert_allclose(rel_dev[:-1] / rel_dev[1:], 2.0, rtol=0.12)   # relative error ∝ amount
    # Just inside the path ends: the tip's amount; halfway along the length, amount / 2**p (smallest relief).
    ds = 1e-9
    at = np.array([mg.s_start_form + ds, mg.s_end_form - ds, s_dvn + 0.5 * relief_dvn.length])
    st_at = pair_states(rig, mesh, (at - mg.s_start) / mg.base_pitch)
    j0 = PAIRS.index(0)
    assert np.all(st_at.kind[:, j0] == CONTACT_INVOLUTE)
    tol = 1.5 * rel_dev[-1]
    np.testing.assert_allclose(st_at.gap[:2, j0], [relief_dvn.amount, relief_drv.amount], rtol=tol)
    assert st_at.gap[2, j0] == pytest.approx(relief_dvn.amount * 0.5**p, rel=tol)


def test_the_ring_tip_is_its_smallest_radius():
    """The ring's relief sits at its tooth tip (inner radius), the planet's at its outer radius."""
    prof = tooth_profiles(_relieved(ring=TipRelief(5e-6, 1e-3), planet=TipRelief(5e-6, 1e-3)))
    ring, planet = prof["ring"], prof["planet"]
    for p in (ring, planet):
        lo, hi = p.involute_range
        tip, root = (lo, hi) if p.internal else (hi, lo)
        assert p.relief(tip) == pytest.approx(5e-6) and p.relief(root) == 0.0
    assert prof["sun"].relief(prof["sun"].ra) == 0.0   # unrelieved gear


@pytest.mark.parametrize("mesh", MESHES)
def test_a_relief_elsewhere_leaves_the_mesh_bit_identical(mesh):
    """A relief on the gear that is not in this mesh changes nothing in it (the relief code is skipped)."""
    other = "ring" if mesh == "sun-planet" else "sun"
    a = pair_states(RIG, mesh, PHASE[::4])
    b = pair_states(_relieved(**{other: TipRelief(20e-6, 2e-3, "parabolic")}), mesh, PHASE[::4])
    for f in dataclasses.fields(a):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        assert np.asarray(va).tobytes() == np.asarray(vb).tobytes(), f.name


def _relieved_polygon(p, n: int = 1000) -> np.ndarray:
    """Tooth polygon with the flank points moved by ``p.relief`` along the polygon's own normal
    into the material (finite differences, not the LTCA's roll-length measure) and the tip
    rounding turned by amount/rb as the LTCA defines it."""
    poly = _tooth_polygon(p, n)
    rho = np.hypot(poly[:, 0], poly[:, 1])
    on_flank = np.zeros(len(poly), bool)
    on_flank[200:200 + n] = True                    # _tooth_polygon: 200 root-arc points, then the flank
    tangent = np.gradient(poly, axis=0)
    normal = np.stack([tangent[:, 1], -tangent[:, 0]], -1) / np.hypot(*tangent.T)[:, None]
    inward = np.stack([-poly[:, 1], poly[:, 0]], -1)    # toward smaller tooth-frame angle theta
    normal *= np.sign(np.sum(normal * inward, axis=1))[:, None]
    out = poly.copy()
    out[on_flank] += p.relief(rho[on_flank])[:, None] * normal[on_flank]
    rounding = slice(200 + n, 200 + 2 * n)
    phi = p.relief_amount / p.rb
    th, r = np.arctan2(poly[rounding, 0], poly[rounding, 1]) - phi, rho[rounding]
    out[rounding] = np.stack([r * np.sin(th), r * np.cos(th)], -1)
    return out


@pytest.mark.parametrize("mesh", MESHES)
def test_relieved_separation_matches_a_brute_force_profile_intersection(mesh):
    """Turn one gear rigidly until the relieved tooth polygons first overlap: on the path and on
    the tip roundings, the separation is the LTCA's within 1 % (0.03 µm)."""
    from b2b_planetary.geometry.tooth_contact import _Pose

    mg0 = mesh_geometry(RIG, mesh)
    span = mg0.s_end_form - mg0.s_start_form
    rig = _relieved(**{mg0.driven.name: TipRelief(8e-6, 0.3 * span, "parabolic"),
                       mg0.driver.name: TipRelief(12e-6, 0.3 * span, "linear")})
    mg = mesh_geometry(rig, mesh)
    poses = (_Pose(mg, mg.driver, mg.centre_driver, True), _Pose(mg, mg.driven, mg.centre_driven, False))
    polys = (_relieved_polygon(mg.driver, 500), _relieved_polygon(mg.driven, 500))
    st = pair_states(rig, mesh, PHASE)
    picks = []
    for kind in (CONTACT_INVOLUTE, CONTACT_DRIVER_TIP, CONTACT_DRIVEN_TIP):
        rows, cols = np.where((st.kind == kind) & (st.gap > 0.5e-6) & (st.gap < 30e-6))
        picks += list(zip(rows, cols, strict=True))[:: max(1, len(rows) // 2)][:2]
    assert len(picks) == 6
    for r, c in picks:
        s = mg.s_start + (PHASE[r] + PAIRS[c]) * mg.base_pitch
        turn = 0 if st.kind[r, c] == CONTACT_DRIVEN_TIP else 1     # the gear that owns the flank
        rb = (mg.driver, mg.driven)[turn].rb
        brute = rb * _first_overlap(mg, poses, polys, s, turn, 3.0 * st.gap[r, c] / rb)
        assert brute == pytest.approx(st.gap[r, c], rel=0.01, abs=0.03e-6), (PHASE[r], c, st.kind[r, c])


@pytest.fixture(scope="module")
def design():
    return design_tip_relief(DESIGN_TORQUE)


def test_design_relief_is_the_long_relief(design):
    g = design.gears
    for mesh in MESHES:
        mg = mesh_geometry(RIG, mesh)
        single_zone = (mg.contact_ratio_form - 1.0) * mg.base_pitch
        for name in (mg.driver.name, mg.driven.name):
            r = getattr(g, f"relief_{name}")
            assert r.shape == "linear" and 0.0 < r.length <= single_zone + 1e-15
        ls = load_sharing(mesh, DESIGN_TORQUE, N_PHASE)
        single = ls.transmission_error[ls.n_contact == 1]
        own = g.relief_sun if mesh == "sun-planet" else g.relief_ring
        assert single.min() < own.amount < single.max()
    assert design_problems(design) == design_problems(RIG)    # relief does not touch soundness
    with pytest.raises(ValueError, match="arm_torque"):
        design_tip_relief(0.0)


def _pp(mesh, torque, rig):
    return float(np.ptp(transmission_error(mesh, torque, N_PHASE, rig)[1]))


@pytest.mark.parametrize("mesh", MESHES)
def test_design_relief_flattens_the_loaded_transmission_error(mesh, design):
    """At its design load the long relief cuts the TE's peak-to-peak to under half (measured:
    0.31× sun–planet, 0.24× ring–planet); at a fifth of it the uncovered relief raises it."""
    assert _pp(mesh, DESIGN_TORQUE, design) < 0.5 * _pp(mesh, DESIGN_TORQUE, RIG)
    assert _pp(mesh, 900.0, design) < _pp(mesh, 900.0, RIG)
    assert _pp(mesh, 100.0, design) > 2.0 * _pp(mesh, 100.0, RIG)


@pytest.mark.parametrize("mesh", MESHES)
def test_relief_softens_the_mesh_and_shortens_double_contact(mesh, design):
    """Less of the cycle in double contact: the mean tangent stiffness at the design load falls
    (measured −3 % sun–planet, −9 % ring–planet), and much more at light load."""
    for torque, most in ((DESIGN_TORQUE, 0.15), (100.0, 0.25)):
        a, b = load_sharing(mesh, torque, N_PHASE), load_sharing(mesh, torque, N_PHASE, design)
        drop = 1.0 - b.stiffness_tangent.mean() / a.stiffness_tangent.mean()
        assert 0.01 < drop < most, (torque, drop)
        assert b.effective_contact_ratio < a.effective_contact_ratio
    # It is still a mesh of one and two pairs: the tangent stiffness fluctuation stays of the same size.
    a, b = load_sharing(mesh, DESIGN_TORQUE, N_PHASE), load_sharing(mesh, DESIGN_TORQUE, N_PHASE, design)
    assert np.ptp(b.stiffness_tangent) == pytest.approx(np.ptp(a.stiffness_tangent), rel=0.15)


@pytest.mark.parametrize("mesh", MESHES)
def test_transmission_error_api(mesh, design):
    phase, te = transmission_error(mesh, DESIGN_TORQUE, 64, design)
    np.testing.assert_array_equal(phase, np.arange(64) / 64)
    np.testing.assert_array_equal(te, load_sharing(mesh, DESIGN_TORQUE, 64, design).transmission_error)
    st = pair_states(design, mesh, phase)
    _, te0 = transmission_error(mesh, 0.0, 64, design)
    np.testing.assert_array_equal(te0, st.gap.min(axis=1))          # unloaded: the kinematic TE
    assert te0.max() > 0.2 * design.gears.relief_sun.amount
    assert np.all(transmission_error(mesh, 0.0, 64)[1] == 0.0)       # perfect involutes
    # Loaded: above the unloaded TE by at least the compliance of one pair (all pairs in parallel at most).
    assert np.all(te > te0)
    with pytest.raises(ValueError, match="arm_torque"):
        transmission_error(mesh, -1.0, 64, design)


def test_tables_of_a_relieved_rig(design):
    """The relief is in the cache key, and the force table is zero until the smallest separation closes."""
    torques = np.array([0.0, DESIGN_TORQUE, 2000.0])
    assert _cache_key(design, 32, 16, torques) != _cache_key(RIG, 32, 16, torques)
    data = build_tables(design, n_phase=32, n_delta=24, torques=torques)
    delta = data["delta_max"][:, None] * (np.arange(24) / 23.0)[None, :] ** 2
    for i, mesh in enumerate(MESHES):
        st = pair_states(design, mesh, np.arange(32) / 32)
        gap0 = st.gap.min(axis=1)
        closed = delta[i][None, :] > gap0[:, None]
        assert np.all(data["force"][i][~closed] == 0.0) and np.all(data["force"][i][closed] > 0.0)
        np.testing.assert_array_equal(data["transmission_error"][i, 0], gap0)
        ls = solve_load_sharing(st, mesh_load(DESIGN_TORQUE))
        np.testing.assert_array_equal(data["transmission_error"][i, 1], ls.transmission_error)


@pytest.mark.parametrize("mesh", MESHES)
def test_relieved_loaded_transmission_error_is_continuous_in_phase(mesh, design):
    """No jump where the contact moves between relieved flank and tip rounding: the largest
    phase-to-phase step of the loaded TE halves when the phase step halves (light load: the
    relief is open)."""
    jumps = []
    for n in (500, 1000, 2000):
        ph = np.arange(n) / n
        te = solve_load_sharing(pair_states(design, mesh, ph), mesh_load(100.0)).transmission_error
        jumps.append(np.max(np.abs(np.diff(np.r_[te, te[0]]))))
    assert jumps[1] < 0.6 * jumps[0] and jumps[2] < 0.6 * jumps[1]

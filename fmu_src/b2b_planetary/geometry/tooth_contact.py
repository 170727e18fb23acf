"""Contact search and load sharing of one spur mesh (quasi-static LTCA).

At each mesh phase every tooth pair that can touch (``PAIRS``: the one entering, the one in the
theoretical zone, the next one and the one leaving) gets its unloaded separation along the line
of action, from the real profiles of both teeth in their rigid (perfect-involute) positions:

* both flanks are involute at the line-of-action point (within form and tip-form radii): 0;
* otherwise the tip rounding (or the bare tip corner) of one tooth against the involute flank of
  the other: the smallest rotation, as roll length on the flank's base circle, that brings a
  point of the rounding arc onto the flank. That is the separation in the line-of-action
  measure of the transmission error; it covers contact before/after the theoretical path.
* tip relief (``ToothProfile.relief``, only when a gear of the mesh has one): the relieved flank
  is the involute turned into the material by relief(r)/rb, the rounding turned by amount/rb
  with it; the flank–flank separation is searched along the relieved flank
  (``_relieved_flank_gap``: off the line of action, and beyond the involute path near a
  relieved tip), the rounding search measures against the relieved flank. To first order the
  separation is the sum of both reliefs at the line-of-action point.

Compatibility: all loaded pairs share one approach delta (the loaded transmission error); pair j
carries F_j with ``c_j F_j + delta_Hertz,j(F_j) = delta - gap_j`` (c_j: both teeth's bending,
shear, compression and fillet foundation; Hertz: Weber, non-linear) and
``sum_j F_j = transmitted force``. Off the line of action (tip-rounding contact) the force is
normal to the mating involute, so its arm about the gear owning that flank is exactly that gear's
base radius; the separation is that gear's roll. Measured by turning the other (rounded) gear
instead, the separation is 0.5–4 % larger at the loaded range (< 10 µm, checked against a brute
force polygon intersection in the tests): that change of arm on the rounded tooth is neglected.

Layer: geometry (gear geometry and tooth contact). Uses: rig, geometry.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..rig.parameters import Rig
from .gear_geometry import MeshGeometry, ToothProfile, mesh_geometry
from .tooth_compliance import tooth_compliance

# The pairs' data and their load sharing (compatibility) live in tooth_load_sharing, below this module;
# re-exported here, the module of the LTCA's public names.
from .tooth_load_sharing import LoadSharing, PairStates, pair_force, solve_load_sharing

__all__ = ["PAIRS", "PairStates", "pair_states", "pair_force", "solve_load_sharing", "LoadSharing",
           "CONTACT_INVOLUTE", "CONTACT_DRIVER_TIP", "CONTACT_DRIVEN_TIP", "CONTACT_NONE"]

#: Tooth pairs examined at each phase: pair j sits at s_start + (phase + j)·base_pitch.
PAIRS = (-1, 0, 1, 2)
CONTACT_NONE, CONTACT_INVOLUTE, CONTACT_DRIVER_TIP, CONTACT_DRIVEN_TIP = -1, 0, 1, 2


class _Pose:
    """Rigid pose of one gear's active tooth as a function of the line-of-action position s."""

    def __init__(self, mg: MeshGeometry, p: ToothProfile, centre: tuple[float, float], driver: bool) -> None:
        self.p, self.c = p, np.asarray(centre)
        d = np.asarray(mg.direction)
        s_ref = mg.s_start + mg.pitch_phase * mg.base_pitch       # the operating pitch point
        x = mg.point(s_ref)
        rho = float(np.hypot(*(x - self.c)))
        phi_x = math.atan2(*(x - self.c)[::-1])
        # Orientation of the tooth frame: the driver's material lies behind the contact (-d).
        probe = x + (-1.0 if driver else 1.0) * 1e-6 * d
        for o in (1, -1):
            gamma = phi_x - o * float(p.flank_angle(rho))
            th, r = self._tooth_polar(probe, gamma, o)
            if th < p.flank_angle(r):
                self.o = o
                break
        else:  # pragma: no cover - geometry guarantees one orientation works
            raise RuntimeError("no tooth orientation puts the material on the right side")
        self.gamma_ref, self.s_ref = gamma, s_ref
        x2 = mg.point(s_ref + 1e-5)
        g2 = math.atan2(*(x2 - self.c)[::-1]) - self.o * float(p.flank_angle(float(np.hypot(*(x2 - self.c)))))
        self.slope = math.copysign(1.0 / p.rb, g2 - gamma)   # rigid kinematics: rb·dGamma = ds

    def gamma(self, s: np.ndarray) -> np.ndarray:
        return self.gamma_ref + self.slope * (s - self.s_ref)

    def _tooth_polar(self, q: np.ndarray, gamma, o) -> tuple[np.ndarray, np.ndarray]:
        v = q - self.c
        r = np.hypot(v[..., 0], v[..., 1])
        th = o * (np.arctan2(v[..., 1], v[..., 0]) - gamma)
        return (th + math.pi) % (2 * math.pi) - math.pi, r

    def tooth_polar(self, q: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tooth-frame (theta, rho) of fixed points q (..., 2) with the tooth at ``gamma``."""
        return self._tooth_polar(q, gamma, self.o)

    def to_fixed(self, pts: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """Fixed-frame positions of tooth-frame points pts (n, 2) at poses gamma (...): (..., n, 2)."""
        th = np.arctan2(pts[:, 0], pts[:, 1])
        r = np.hypot(pts[:, 0], pts[:, 1])
        ang = np.asarray(gamma)[..., None] + self.o * th
        return self.c + np.stack([r * np.cos(ang), r * np.sin(ang)], axis=-1)

    def flank_gap(self, q: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roll length (m) the flank must advance to reach fixed points q; inf off the involute."""
        th, r = self.tooth_polar(q, gamma)
        lo, hi = self.p.involute_range
        g = self.p.rb * (th - self.p.flank_angle(np.maximum(r, self.p.rb)))
        if self.p.relief_amount > 0.0:
            g = g + self.p.relief(r)     # the relieved flank lies that much further into the material
        return np.where((r >= lo) & (r <= hi), g, np.inf), r


def _min_refined(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum over the last axis with a parabola through the smallest sample and its neighbours:
    (value, index of the smallest sample, fractional offset of the parabola's vertex)."""
    i = np.argmin(g, axis=-1)
    n = g.shape[-1]
    gi = np.take_along_axis(g, i[..., None], -1)[..., 0]
    im, ip = np.clip(i - 1, 0, n - 1), np.clip(i + 1, 0, n - 1)
    gm = np.take_along_axis(g, im[..., None], -1)[..., 0]
    gp = np.take_along_axis(g, ip[..., None], -1)[..., 0]
    inner = (i > 0) & (i < n - 1) & np.isfinite(gm) & np.isfinite(gp)
    with np.errstate(invalid="ignore", divide="ignore"):
        den = gm - 2 * gi + gp
        t = np.where(inner & (den > 0), 0.5 * (gm - gp) / np.where(den > 0, den, 1.0), 0.0)
        refined = gi - 0.25 * (gm - gp) * t
    frac = np.where(inner & (den > 0), np.clip(t, -0.5, 0.5), 0.0)
    return np.where(inner & (den > 0), np.minimum(refined, gi), gi), i, frac


def _relieved_flank_gap(mg: MeshGeometry, drv: _Pose, dvn: _Pose, roll1: np.ndarray, g1: np.ndarray,
                        g2: np.ndarray, n_iter: int = 48) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unloaded flank–flank separation (m, the driven gear's roll) of relieved teeth whose line of
    action point is at driver roll length ``roll1``: (separation, inf if none; the driver's roll
    length and the driven's radius (m) where they touch).

    The relieved flank is the involute turned by relief(rho)/rb into the material at each radius
    (a normal offset by the relief). The pair first touches where the summed relief plus the
    flanks' relative curvature is smallest, off the line of action point by about R'/K (R' the
    relief's slope along the flank, K the relative curvature): the separation there is R - R'^2/2K,
    not R. That matters in the conformal internal mesh (K = 1/rho_planet - 1/rho_ring). Near a
    relieved tip the flank below the tip form point, not the rounding, touches first. The
    separation is unimodal in the driver's roll length, so a golden-section search over half a
    base pitch either side (within the driver's involute) finds it.
    """
    p1 = mg.driver
    lo, hi = (math.sqrt(max(r * r - p1.rb**2, 0.0)) for r in p1.involute_range)
    w = 0.5 * mg.base_pitch

    def separation(roll: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rho = np.hypot(p1.rb, roll)
        theta = p1.flank_angle(rho) - p1.relief(rho) / p1.rb
        ang = g1 + drv.o * theta
        q = drv.c + np.stack([rho * np.cos(ang), rho * np.sin(ang)], axis=-1)
        return dvn.flank_gap(q, g2)

    a, b = np.maximum(roll1 - w, lo), np.minimum(roll1 + w, hi)
    empty = a > b
    b = np.where(empty, a, b)
    inv_phi = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - inv_phi * (b - a), a + inv_phi * (b - a)
    fc, fd = separation(c)[0], separation(d)[0]
    for _ in range(n_iter):
        left = fc < fd               # the minimum lies in [a, d]: d becomes b, c the new d
        a, b = np.where(left, a, c), np.where(left, d, b)
        keep_x, keep_f = np.where(left, c, d), np.where(left, fc, fd)
        new_x = np.where(left, b - inv_phi * (b - a), a + inv_phi * (b - a))
        new_f = separation(new_x)[0]
        c, fc = np.where(left, new_x, keep_x), np.where(left, new_f, keep_f)
        d, fd = np.where(left, keep_x, new_x), np.where(left, keep_f, new_f)
    roll = np.where(fc < fd, c, d)
    gap, r2 = separation(roll)
    return np.where(empty, np.inf, gap), roll, r2


def _turned_into_material(pts: np.ndarray, angle: float) -> np.ndarray:
    """Tooth-frame points (n, 2) turned by ``angle`` (rad) toward smaller theta, into the material."""
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([c * pts[:, 0] - s * pts[:, 1], s * pts[:, 0] + c * pts[:, 1]], axis=-1)


@lru_cache(maxsize=8)
def _compliance_tables(rig: Rig, mesh: str, n_gauss: int):
    """Linear tooth compliance and Weber depth of driver and driven vs contact radius (grids)."""
    mg = mesh_geometry(rig, mesh)
    g = rig.gears
    out = []
    for p in (mg.driver, mg.driven):
        body = {"sun": g.bore_radius_sun, "planet": g.bore_radius_planet, "ring": g.rim_radius_ring}[p.name]
        lo, hi = p.involute_range
        lo, hi = (min(lo, p.ra), hi) if p.internal else (lo, max(hi, p.ra))
        rho = np.linspace(lo, hi, 801)
        c = tooth_compliance(p, rho, g.face_width, g.young_modulus, g.poisson_ratio, body, n_gauss=n_gauss)
        out.append((rho, c.total, c.depth))
    return tuple(out)


def _involute_contact(mg: MeshGeometry, drv: _Pose, dvn: _Pose, s: np.ndarray, g1: np.ndarray, g2: np.ndarray,
                      sign2: float) -> dict[str, np.ndarray]:
    """(a) Involute against involute on the line of action (relieved flanks: where the search finds it), per
    (phase, pair): separation ``gap`` (m, inf: none), ``kind``, contact radii ``rho1``/``rho2`` (m), the nearer
    tip's profile distance ``xi`` (m) and the curvatures ``kappa_inv``/``kappa_tip`` (1/m)."""
    t1 = mg.point(mg.s_tangent_driver)
    t2 = mg.point(mg.s_tangent_driven)
    x = mg.point(s)
    th1, r1 = drv.tooth_polar(x, g1)
    th2, r2 = dvn.tooth_polar(x, g2)
    (lo1, hi1), (lo2, hi2) = mg.driver.involute_range, mg.driven.involute_range
    on1 = np.abs(th1 - mg.driver.flank_angle(r1)) < 1e-9
    on2 = np.abs(th2 - mg.driven.flank_angle(r2)) < 1e-9
    ok_a = on1 & on2 & (r1 >= lo1) & (r1 <= hi1) & (r2 >= lo2) & (r2 <= hi2)
    gap = np.where(ok_a, 0.0, np.inf)
    roll1 = np.maximum(np.hypot(*(x - t1).transpose(2, 0, 1)), 1e-9)
    roll2 = np.maximum(np.hypot(*(x - t2).transpose(2, 0, 1)), 1e-9)
    if mg.driver.relief_amount > 0.0 or mg.driven.relief_amount > 0.0:
        # Relieved flanks touch off the line of action, and a relieved tip's flank can touch beyond
        # the involute path: the contact is where the search finds it, on both flanks.
        # The line-of-action point stays a candidate: its separation is exact where no relief
        # reaches it (0, not the search's round-off), and perfect involutes never overlap (>= 0).
        on_loa = np.where(ok_a, mg.driver.relief(r1) + mg.driven.relief(r2), np.inf)
        found, roll_f, r2_f = _relieved_flank_gap(mg, drv, dvn, roll1, g1, g2)
        off = found < on_loa
        gap = np.maximum(np.where(off, found, on_loa), 0.0)
        ok_a = np.isfinite(gap)
        roll1, r2 = np.where(off, roll_f, roll1), np.where(off, r2_f, r2)
        r1 = np.where(off, np.hypot(mg.driver.rb, roll_f), r1)
        roll2 = np.where(off, np.sqrt(np.maximum(r2_f**2 - mg.driven.rb**2, 1e-18)), roll2)
    kind = np.where(ok_a, CONTACT_INVOLUTE, CONTACT_NONE)
    rho1, rho2 = np.where(ok_a, r1, np.nan), np.where(ok_a, r2, np.nan)
    # The tooth nearer to its tip rounding: profile distance (involute arc, L²/2rb) to the tangency.
    lt1 = math.sqrt(mg.driver.r_tip_form**2 - mg.driver.rb**2)
    lt2 = math.sqrt(mg.driven.r_tip_form**2 - mg.driven.rb**2)
    xi1 = -np.abs(lt1**2 - roll1**2) / (2 * mg.driver.rb)
    xi2 = -np.abs(lt2**2 - roll2**2) / (2 * mg.driven.rb)
    near1 = xi1 >= xi2
    rt = max(mg.driver.tip_radius, 1e-5)      # a bare corner counts as a 10 µm edge radius
    k_inv = 1.0 / roll1 + sign2 / roll2
    k_tip = np.where(near1, 1.0 / rt + sign2 / roll2, 1.0 / rt + 1.0 / roll1)
    xi = np.where(ok_a, np.where(near1, xi1, xi2), -np.inf)
    kappa_inv, kappa_tip = np.where(ok_a, k_inv, 1.0), np.where(ok_a, k_tip, 1.0)
    return {"gap": gap, "kind": kind, "rho1": rho1, "rho2": rho2, "xi": xi, "kappa_inv": kappa_inv,
            "kappa_tip": kappa_tip}


def _tip_rounding_contact(c: dict[str, np.ndarray], code: int, tip: _Pose, flank: _Pose, g_tip: np.ndarray,
                          g_flank: np.ndarray, tip_is_driver: bool, sign2: float, n_round: int) -> None:
    """(b)/(c) The tip rounding of ``tip`` (``n_round`` points; a bare corner: one) against the flank of
    ``flank``: where it is closer than the contact ``c`` found so far (:func:`_involute_contact`), it replaces
    it there (``c`` is updated in place)."""
    pts = tip.p.rounding_points(n_round if tip.p.tip_radius > 0 else 1)
    if tip.p.relief_amount > 0.0:
        pts = _turned_into_material(pts, tip.p.relief_amount / tip.p.rb)
    q = tip.to_fixed(pts, g_tip)                          # (n_phase, n_pairs, n_round, 2)
    gq, rq = flank.flank_gap(q, g_flank[..., None])
    gmin, imin, frac = _min_refined(gq)
    take = gmin < c["gap"]
    if not np.any(take):
        return
    r_on_flank = np.take_along_axis(rq, imin[..., None], -1)[..., 0]
    r_on_tip = np.hypot(*(pts[imin] - 0.0).transpose(2, 0, 1))
    roll_flank = np.sqrt(np.maximum(r_on_flank**2 - flank.p.rb**2, 1e-30))
    sgn_flank = sign2 if tip_is_driver else 1.0         # mating flank: concave if it is the ring's
    sgn_own = -1.0 if tip.p.internal else 1.0           # the rounded tooth's own involute
    rt = max(tip.p.tip_radius, 1e-5)                     # a bare corner: a 10 µm edge radius
    l_t = math.sqrt(tip.p.r_tip_form**2 - tip.p.rb**2)
    arc = np.hypot(*np.diff(pts, axis=0).T).sum() if len(pts) > 1 else 0.0
    xi_here = arc * np.clip(imin + frac, 0.0, None) / max(len(pts) - 1, 1)
    c["gap"] = np.where(take, gmin, c["gap"])
    c["kind"] = np.where(take, code, c["kind"])
    c["kappa_inv"] = np.where(take, sgn_own / l_t + sgn_flank / roll_flank, c["kappa_inv"])
    c["kappa_tip"] = np.where(take, 1.0 / rt + sgn_flank / roll_flank, c["kappa_tip"])
    c["xi"] = np.where(take, xi_here, c["xi"])
    if tip_is_driver:
        c["rho1"], c["rho2"] = np.where(take, r_on_tip, c["rho1"]), np.where(take, r_on_flank, c["rho2"])
    else:
        c["rho1"], c["rho2"] = np.where(take, r_on_flank, c["rho1"]), np.where(take, r_on_tip, c["rho2"])


def pair_states(rig: Rig, mesh: str, phase: np.ndarray, n_round: int = 96, n_gauss: int = 16) -> PairStates:
    """Unloaded separations and pair compliances at mesh phases ``phase`` (cycles)."""
    mg = mesh_geometry(rig, mesh)
    g = rig.gears
    phase = np.atleast_1d(np.asarray(phase, float))
    s = mg.s_start + (phase[:, None] + np.asarray(PAIRS)[None, :]) * mg.base_pitch
    drv = _Pose(mg, mg.driver, mg.centre_driver, True)
    dvn = _Pose(mg, mg.driven, mg.centre_driven, False)
    g1, g2 = drv.gamma(s), dvn.gamma(s)
    sign2 = -1.0 if mg.driven.internal else 1.0     # concave ring flank
    c = _involute_contact(mg, drv, dvn, s, g1, g2, sign2)
    for code, tip, flank, g_tip, g_flank, tip_is_driver in (
        (CONTACT_DRIVER_TIP, drv, dvn, g1, g2, True),
        (CONTACT_DRIVEN_TIP, dvn, drv, g2, g1, False),
    ):
        _tip_rounding_contact(c, code, tip, flank, g_tip, g_flank, tip_is_driver, sign2, n_round)

    gap, rho1, rho2, xi = c["gap"], c["rho1"], c["rho2"], c["xi"]
    (rg1, c1, h1), (rg2, c2, h2) = _compliance_tables(rig, mesh, n_gauss)
    valid = np.isfinite(gap)
    q1, q2 = np.where(valid, rho1, rg1[0]), np.where(valid, rho2, rg2[0])
    comp = np.interp(q1, rg1, c1) + np.interp(q2, rg2, c2)
    return PairStates(phase=phase, gap=gap, kind=c["kind"], rho_driver=rho1, rho_driven=rho2,
                      kappa_inv=np.where(valid, c["kappa_inv"], 1.0), kappa_tip=np.where(valid, c["kappa_tip"], 1.0),
                      xi=np.where(valid & np.isfinite(xi), xi, -1.0), compliance=np.where(valid, comp, 1.0),
                      depth_driver=np.interp(q1, rg1, h1), depth_driven=np.interp(q2, rg2, h2),
                      face_width=g.face_width, young=g.young_modulus, poisson=g.poisson_ratio)

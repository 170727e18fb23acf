"""Involute spur gear geometry of one planetary set (both sets are identical): the set's derived geometry
(:func:`set_geometry`, from ``involute``), the tooth profiles and the meshes' layout for the contact analysis.

Layer: geometry (gear geometry and tooth contact). Uses: rig.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..rig.involute import SetGeometry, inverse_involute, involute, set_geometry, set_geometry_of
from ..rig.parameters import RELIEF_SHAPES, Rig

__all__ = ["involute", "inverse_involute", "SetGeometry", "set_geometry"]


# ---------------------------------------------------------------------------------------------
# Tooth profiles and mesh geometry for the loaded tooth contact analysis (LTCA).
#
# Tooth frame: origin at the gear centre, +y along the tooth centreline (radially outward), the
# active flank on the +x side; a point at radius rho and angle theta from the centreline is
# (rho sin theta, rho cos theta). The material of the tooth lies at theta < flank_angle(rho) on
# the active side, for external and internal teeth alike.
# ---------------------------------------------------------------------------------------------

__all__ += ["ToothProfile", "MeshGeometry", "tooth_profiles", "mesh_geometry", "MESHES"]

#: The two mesh types, named as in the public API (index = mesh_law mesh_type).
MESHES = ("sun-planet", "ring-planet")


def _inv_at(rb: float, rho: np.ndarray | float) -> np.ndarray:
    """inv(alpha_rho) with cos(alpha_rho) = rb/rho (0 at and below the base circle)."""
    c = np.clip(rb / np.asarray(rho, float), -1.0, 1.0)
    a = np.arccos(c)
    return np.tan(a) - a


@dataclass(frozen=True)
class ToothProfile:
    """One gear's tooth: involute flank, root circle, involute form limit and tip rounding.

    Lengths in m, angles in rad, tooth frame as in the section comment above.
    """

    name: str
    teeth: int
    internal: bool
    rb: float            # base radius
    r_ref: float         # reference radius z·m/2
    x: float             # profile shift coefficient
    ra: float            # nominal tip circle (internal: the smallest radius of the teeth)
    rf: float            # root circle (internal: the largest radius of the tooth spaces)
    r_form: float        # where the generated involute ends on the root side (form radius)
    tip_radius: float    # tip rounding radius
    theta_base: float    # tooth-frame angle of the flank at the base circle
    kappa: int           # d(flank angle)/d(inv alpha): -1 external (narrows outward), +1 internal
    r_tip_form: float    # where the involute meets the tip rounding (tip form radius)
    round_centre: tuple[float, float]   # tooth-frame centre of the tip rounding circle
    round_start: tuple[float, float]    # rounding tangency on the involute
    round_end: tuple[float, float]      # rounding tangency on the tip circle
    #: Tip relief (``parameters.TipRelief``): amount at the tip form point (m, normal to the flank),
    #: length (m of roll length from the tip form point), exponent (1 linear, 2 parabolic). 0: none.
    relief_amount: float = 0.0
    relief_length: float = 0.0
    relief_exponent: int = 1

    def flank_angle(self, rho: np.ndarray | float) -> np.ndarray:
        """Tooth-frame angle (rad) of the involute flank at radius ``rho`` (m)."""
        return self.theta_base + self.kappa * _inv_at(self.rb, rho)

    @property
    def involute_range(self) -> tuple[float, float]:
        """(lowest, highest) radius (m) of the real involute flank (form to tip form radius)."""
        if self.internal:
            return self.r_tip_form, self.r_form
        return self.r_form, self.r_tip_form

    @property
    def roll_tip_form(self) -> float:
        """Roll length (m) sqrt(r² - rb²) of the tip form point, where the tip relief is largest."""
        return math.sqrt(self.r_tip_form**2 - self.rb**2)

    def relief(self, rho: np.ndarray | float) -> np.ndarray:
        """Material removed normal to the flank (m) at radius ``rho`` (m) by the tip relief.

        ``amount·(1 - u/length)**exponent`` for a roll distance ``u`` from the tip form point into
        the flank below ``length``, else 0; ``amount`` on the tip rounding (u < 0). The tip is at the
        largest roll length of an external tooth and at the smallest of the internal ring's.
        Normal to an involute is along the line of action, so this is also the pair's separation
        in roll length on this gear's base circle.
        """
        roll = np.sqrt(np.maximum(np.asarray(rho, float) ** 2 - self.rb**2, 0.0))
        u = (roll - self.roll_tip_form) if self.internal else (self.roll_tip_form - roll)
        t = np.clip(1.0 - u / self.relief_length, 0.0, 1.0) if self.relief_amount > 0.0 else np.zeros_like(u)
        return self.relief_amount * t**self.relief_exponent

    def rounding_points(self, n: int) -> np.ndarray:
        """(n, 2) tooth-frame points (m) of the tip rounding arc, from the involute to the tip."""
        cx, cy = self.round_centre
        a0 = math.atan2(self.round_start[1] - cy, self.round_start[0] - cx)
        a1 = math.atan2(self.round_end[1] - cy, self.round_end[0] - cx)
        da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi  # the short way round
        t = a0 + da * np.linspace(0.0, 1.0, n)
        r = self.tip_radius
        return np.stack([cx + r * np.cos(t), cy + r * np.sin(t)], axis=-1)


def _involute_point(p_rb: float, theta_base: float, kappa: int, rho: float) -> np.ndarray:
    th = theta_base + kappa * float(_inv_at(p_rb, rho))
    return np.array([rho * math.sin(th), rho * math.cos(th)])


def _into_material_normal(p_rb: float, theta_base: float, kappa: int, rho: float) -> np.ndarray:
    """Unit normal of the flank at radius rho pointing into the tooth material (tooth frame)."""
    th = theta_base + kappa * float(_inv_at(p_rb, rho))
    dth = kappa * math.tan(math.acos(min(p_rb / rho, 1.0))) / rho   # d(inv alpha)/d rho = tan(alpha)/rho
    tangent = np.array([math.sin(th) + rho * math.cos(th) * dth, math.cos(th) - rho * math.sin(th) * dth])
    n = np.array([tangent[1], -tangent[0]]) / math.hypot(*tangent)
    toward_smaller_theta = np.array([-math.cos(th), math.sin(th)])
    return n if n @ toward_smaller_theta > 0 else -n


def _tip_rounding(p_rb: float, theta_base: float, kappa: int, ra: float, r_t: float, internal: bool,
                  rho_lo: float, rho_hi: float):
    """Circle of radius r_t tangent to the flank and to the tip circle, inside the material."""
    from scipy.optimize import brentq

    if r_t <= 0.0:
        corner = _involute_point(p_rb, theta_base, kappa, ra)
        return ra, tuple(corner), tuple(corner), tuple(corner)
    rc = ra + r_t if internal else ra - r_t

    def residual(rho: float) -> float:
        c = _involute_point(p_rb, theta_base, kappa, rho) + r_t * _into_material_normal(p_rb, theta_base, kappa, rho)
        return math.hypot(*c) - rc

    rho_t = brentq(residual, rho_lo, rho_hi, xtol=1e-14)
    start = _involute_point(p_rb, theta_base, kappa, rho_t)
    centre = start + r_t * _into_material_normal(p_rb, theta_base, kappa, rho_t)
    end = centre * (ra / math.hypot(*centre))
    return rho_t, tuple(centre), tuple(start), tuple(end)


def _profile(name: str, z: int, m: float, alpha: float, x: float, ha: float, hf: float, rho_f: float,
             r_t: float, internal: bool) -> ToothProfile:
    r = z * m / 2.0
    rb = r * math.cos(alpha)
    # Angle of the involute at the reference circle from the centreline of the tooth (external) or
    # of the tooth space (internal): ISO 21771 thickness (pi/2 + 2 x tan alpha)/z for both.
    half_ref = (math.pi / 2.0 + 2.0 * x * math.tan(alpha)) / z
    # Form limit of the generated involute: end of the straight flank of the ISO 53 basic rack
    # (dedendum hf, root radius rho_f): (hf - rho_f(1 - sin alpha) - x)·m from the reference line,
    # measured along the line of action of generation from the reference pitch point.
    h_straight = hf - rho_f * (1.0 - math.sin(alpha))
    if internal:
        # The ring's tooth space is an externally toothed shape: its involute starts at the tooth
        # space half angle half_ref, widening outward. (The ring is shaper cut; the rack form limit
        # is a close stand-in for the pinion cutter's, see MODEL notes in mesh_tables.)
        theta_base = math.pi / z - (half_ref + involute(alpha))
        kappa = +1
        ra = r - (ha - x) * m
        rf = r + (hf + x) * m
        lf = r * math.sin(alpha) + (h_straight + x) * m / math.sin(alpha)
        r_form = math.sqrt(rb**2 + lf**2)
        rho_t, centre, start, end = _tip_rounding(rb, theta_base, kappa, ra, r_t, True, ra, r_form)
    else:
        theta_base = half_ref + involute(alpha)
        kappa = -1
        ra = r + (ha + x) * m
        rf = r - (hf - x) * m
        lf = r * math.sin(alpha) - (h_straight - x) * m / math.sin(alpha)
        r_form = math.sqrt(rb**2 + max(lf, 0.0) ** 2)   # lf <= 0: undercut-free limit at the base circle
        rho_t, centre, start, end = _tip_rounding(rb, theta_base, kappa, ra, r_t, False, max(rb, r_form), ra)
    return ToothProfile(name=name, teeth=z, internal=internal, rb=rb, r_ref=r, x=x, ra=ra, rf=rf,
                        r_form=r_form, tip_radius=r_t, theta_base=theta_base, kappa=kappa,
                        r_tip_form=rho_t, round_centre=centre, round_start=start, round_end=end)


@lru_cache(maxsize=16)
def _profiles(zs: int, zp: int, zr: int, g_key: tuple) -> dict[str, ToothProfile]:
    m, alpha, xs, xp, has, hap, har, hf, rho_f, rt_coeff = g_key
    xr = set_geometry_of(zs, zp, zr, m, alpha, xs, xp, has, hap, har).x_ring
    r_t = rt_coeff * m
    return {
        "sun": _profile("sun", zs, m, alpha, xs, has, hf, rho_f, r_t, False),
        "planet": _profile("planet", zp, m, alpha, xp, hap, hf, rho_f, r_t, False),
        "ring": _profile("ring", zr, m, alpha, xr, har, hf, rho_f, r_t, True),
    }


def tooth_profiles(rig: Rig) -> dict[str, ToothProfile]:
    """Tooth profiles of ``"sun"``, ``"planet"`` and ``"ring"`` (cached), with their tip reliefs.

    The relief leaves the nominal involute, its form and tip form radii and the tip rounding's
    geometry as they are (the soundness checks of ``gear_design`` see the unmodified tooth); the
    contact analysis applies it through :meth:`ToothProfile.relief`.
    """
    g = rig.gears
    key = (g.module, g.pressure_angle, g.x_sun, g.x_planet, g.addendum_sun, g.addendum_planet,
           g.addendum_ring, g.dedendum, g.root_radius_coeff, g.tip_radius_coeff)
    prof = _profiles(rig.teeth_sun, rig.teeth_planet, rig.teeth_ring, key)
    reliefs = {"sun": g.relief_sun, "planet": g.relief_planet, "ring": g.relief_ring}
    if not any(r.active for r in reliefs.values()):
        return prof
    return {name: (replace(p, relief_amount=reliefs[name].amount, relief_length=reliefs[name].length,
                           relief_exponent=RELIEF_SHAPES[reliefs[name].shape]) if reliefs[name].active else p)
            for name, p in prof.items()}


@dataclass(frozen=True)
class MeshGeometry:
    """One mesh laid out in a fixed plane (m, rad) for the contact analysis.

    The line of action (LOA) is ``X(s) = origin + s·direction``; s grows in the sense the contact
    travels (test set: sun drives planet, planet drives ring in the carrier frame), so the force on
    the driven tooth points along ``direction``. Pair j at mesh phase phi sits at
    ``s = s_start + (phi + j)·base_pitch`` (rigid kinematics of perfect involutes).
    """

    name: str
    driver: ToothProfile
    driven: ToothProfile
    centre_driver: tuple[float, float]
    centre_driven: tuple[float, float]
    origin: tuple[float, float]
    direction: tuple[float, float]
    s_tangent_driver: float   # s of the driver's base-circle tangency point
    s_tangent_driven: float
    s_start: float            # start of the theoretical path (driven tip circle), phase 0
    s_end: float              # end of the theoretical path (driver tip circle)
    s_start_form: float       # start/end of the involute–involute path (tip form radii, form radii)
    s_end_form: float
    base_pitch: float
    pitch_phase: float

    @property
    def contact_ratio(self) -> float:
        """Textbook transverse contact ratio from the nominal tip circles."""
        return (self.s_end - self.s_start) / self.base_pitch

    @property
    def contact_ratio_form(self) -> float:
        """Textbook contact ratio from the tip form radii (tip rounding excluded, ISO 21771 d_Fa)."""
        return (self.s_end_form - self.s_start_form) / self.base_pitch

    def point(self, s: np.ndarray | float) -> np.ndarray:
        """Fixed-frame point(s) X(s) on the line of action, shape (..., 2)."""
        s = np.asarray(s, float)[..., None]
        return np.asarray(self.origin) + s * np.asarray(self.direction)


def _s_at_radius(s_tangent: float, rb: float, rho: float, sign: int) -> float:
    """s of the LOA point at radius rho from a gear whose involutes unwind in direction ``sign``."""
    return s_tangent + sign * math.sqrt(max(rho**2 - rb**2, 0.0))


@lru_cache(maxsize=16)
def _mesh_geometry(rig: Rig, name: str) -> MeshGeometry:
    geo = set_geometry(rig)
    prof = tooth_profiles(rig)
    a = geo.centre_distance
    if name == "sun-planet":
        drv, dvn = prof["sun"], prof["planet"]
        alpha_w = geo.alpha_sp
        # Sun at the origin, planet on +y. s is measured from the sun's tangency point T1 toward T2.
        c1, c2 = np.array([0.0, 0.0]), np.array([0.0, a])
        t1 = drv.rb * np.array([math.sin(alpha_w), math.cos(alpha_w)])
        d = np.array([-math.cos(alpha_w), math.sin(alpha_w)])
        s_t1, s_t2 = 0.0, a * math.sin(alpha_w)
        # Driver unwinds toward +s from T1, driven toward -s from T2.
        s_start = _s_at_radius(s_t2, dvn.rb, dvn.ra, -1)
        s_end = _s_at_radius(s_t1, drv.rb, drv.ra, +1)
        s_start_f = max(_s_at_radius(s_t2, dvn.rb, dvn.r_tip_form, -1), _s_at_radius(s_t1, drv.rb, drv.r_form, +1))
        s_end_f = min(_s_at_radius(s_t1, drv.rb, drv.r_tip_form, +1), _s_at_radius(s_t2, dvn.rb, dvn.r_form, -1))
    elif name == "ring-planet":
        drv, dvn = prof["planet"], prof["ring"]
        alpha_w = geo.alpha_rp
        # Ring at the origin, planet on +y; s from the ring's tangency point T_r, through T_p.
        c2, c1 = np.array([0.0, 0.0]), np.array([0.0, a])
        t_r = dvn.rb * np.array([math.sin(alpha_w), math.cos(alpha_w)])
        d = np.array([-math.cos(alpha_w), math.sin(alpha_w)])
        t1 = t_r
        s_t2, s_t1 = 0.0, a * math.sin(alpha_w)
        # Both unwind toward +s (from T_r and T_p respectively).
        s_start = _s_at_radius(s_t2, dvn.rb, dvn.ra, +1)
        s_end = _s_at_radius(s_t1, drv.rb, drv.ra, +1)
        s_start_f = max(_s_at_radius(s_t2, dvn.rb, dvn.r_tip_form, +1), _s_at_radius(s_t1, drv.rb, drv.r_form, +1))
        s_end_f = min(_s_at_radius(s_t1, drv.rb, drv.r_tip_form, +1), _s_at_radius(s_t2, dvn.rb, dvn.r_form, +1))
    else:
        raise ValueError(f"mesh must be one of {MESHES}, got {name!r}")
    pb = geo.base_pitch
    s_pitch = (s_t1 + drv.rb * math.tan(alpha_w)) if name == "sun-planet" else dvn.rb * math.tan(alpha_w)
    return MeshGeometry(name=name, driver=drv, driven=dvn, centre_driver=tuple(c1), centre_driven=tuple(c2),
                        origin=tuple(t1), direction=tuple(d), s_tangent_driver=s_t1, s_tangent_driven=s_t2,
                        s_start=s_start, s_end=s_end, s_start_form=s_start_f, s_end_form=s_end_f,
                        base_pitch=pb, pitch_phase=(s_pitch - s_start) / pb)


def mesh_geometry(rig: Rig, mesh: str) -> MeshGeometry:
    """Layout of the ``"sun-planet"`` or ``"ring-planet"`` mesh of ``rig`` (cached)."""
    if mesh not in MESHES:
        raise ValueError(f"mesh must be one of {MESHES}, got {mesh!r}")
    return _mesh_geometry(rig, mesh)

"""Involute functions and the derived geometry of one planetary set (both sets are identical), from its tooth
counts and gear data: what the rig's own checks (``parameters.Rig``) and every geometry above them use.

Conventions (ISO 21771 / KHK): an internal gear's tip radius is ``r - (h_a - x)·m``; the operating
pressure angle of the internal mesh follows ``inv(a_w) = inv(a) + 2 tan(a) (x_r - x_p)/(z_r - z_p)``.
The sun–planet and ring–planet meshes share one operating centre distance ``a`` (the carrier
radius): ``x_sun`` and ``x_planet`` fix it, and the ring shift ``x_ring`` that fits is solved here.

Layer: rig (the rig's numbers). Uses: nothing of the library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

__all__ = ["involute", "inverse_involute", "SetGeometry", "set_geometry", "set_geometry_of"]


def involute(alpha: float) -> float:
    """inv(alpha) = tan(alpha) - alpha (rad)."""
    return math.tan(alpha) - alpha


def inverse_involute(value: float) -> float:
    """The angle (rad) whose involute is ``value`` (Newton; converges for value in [0, 0.5])."""
    if not (math.isfinite(value) and 0.0 <= value <= 0.5):
        raise ValueError(f"inverse_involute: value must be in [0, 0.5], got {value!r}")
    alpha = (3.0 * value) ** (1.0 / 3.0) if value > 0 else 0.0  # inv(a) ~ a^3/3 for small a
    for _ in range(60):
        t = math.tan(alpha)
        step = (t - alpha - value) / (t * t) if t != 0.0 else 0.0
        alpha -= step
        if abs(step) < 1e-15:
            break
    return alpha


@dataclass(frozen=True)
class SetGeometry:
    """Derived geometry of one planetary set (lengths in m, angles in rad)."""

    module: float
    pressure_angle: float
    base_pitch: float
    rb_sun: float
    rb_planet: float
    rb_ring: float
    r_sun: float           # reference radii z·m/2
    r_planet: float
    r_ring: float
    ra_sun: float          # tip radii
    ra_planet: float
    ra_ring: float         # internal: the smallest radius of the ring teeth
    x_sun: float
    x_planet: float
    x_ring: float
    centre_distance: float  # operating; the carrier radius used for x_c
    alpha_sp: float        # operating pressure angle, sun–planet
    alpha_rp: float        # operating pressure angle, ring–planet
    contact_ratio_sp: float
    contact_ratio_rp: float
    #: Where, in mesh cycles from the start of active contact, a pair is at the operating pitch point.
    pitch_phase_sp: float
    pitch_phase_rp: float
    #: Half angular tooth thickness of the planet at the operating pitch circle of each mesh (rad).
    planet_half_tooth_sp: float
    planet_half_tooth_rp: float

    @property
    def cos_alpha_sp(self) -> float:
        return (self.rb_sun + self.rb_planet) / self.centre_distance

    @property
    def cos_alpha_rp(self) -> float:
        return (self.rb_ring - self.rb_planet) / self.centre_distance


@lru_cache(maxsize=32)
def set_geometry_of(zs: int, zp: int, zr: int, m: float, alpha: float, xs: float, xp: float,
                    has: float, hap: float, har: float) -> SetGeometry:
    """Geometry of a set of ``zs``, ``zp``, ``zr`` teeth, module ``m`` (m), pressure angle ``alpha`` (rad),
    profile shifts ``xs``, ``xp`` and addendum coefficients ``has``, ``hap``, ``har`` (cached)."""
    cos_a, tan_a = math.cos(alpha), math.tan(alpha)
    rs, rp, rr = zs * m / 2, zp * m / 2, zr * m / 2
    rbs, rbp, rbr = rs * cos_a, rp * cos_a, rr * cos_a
    pb = math.pi * m * cos_a
    alpha_sp = inverse_involute(involute(alpha) + 2.0 * tan_a * (xs + xp) / (zs + zp))
    a = (rbs + rbp) / math.cos(alpha_sp)
    cos_rp = (rbr - rbp) / a
    if not 0.0 < cos_rp < 1.0:
        raise ValueError(f"no ring-planet mesh fits the centre distance {a:.6g} m (x_sun, x_planet)")
    alpha_rp = math.acos(cos_rp)
    xr = xp + (involute(alpha_rp) - involute(alpha)) * (zr - zp) / (2.0 * tan_a)
    ras = rs + (has + xs) * m
    rap = rp + (hap + xp) * m
    rar = rr - (har - xr) * m
    if rar <= rbr:
        raise ValueError("ring tip circle falls inside its base circle: reduce GearData.addendum_ring")
    la_s = math.sqrt(ras**2 - rbs**2)
    la_p = math.sqrt(rap**2 - rbp**2)
    la_r = math.sqrt(rar**2 - rbr**2)
    eps_sp = (la_s + la_p - a * math.sin(alpha_sp)) / pb
    eps_rp = (la_p - la_r + a * math.sin(alpha_rp)) / pb
    # Sun drives the planet (test set): contact starts where the planet tip meets the line of action.
    pitch_sp = (la_p - rbp * math.tan(alpha_sp)) / pb
    # Planet drives the ring (test set, carrier frame): contact starts at the ring tip.
    pitch_rp = (rbp * math.tan(alpha_rp) - (la_r - a * math.sin(alpha_rp))) / pb
    # Planet tooth half-thickness angle at a circle of pressure angle aw (ISO 21771 thickness).
    half_ref = (math.pi / 2 + 2 * xp * tan_a) / zp
    tau_sp = half_ref + involute(alpha) - involute(alpha_sp)
    tau_rp = half_ref + involute(alpha) - involute(alpha_rp)
    return SetGeometry(
        module=m, pressure_angle=alpha, base_pitch=pb, rb_sun=rbs, rb_planet=rbp, rb_ring=rbr,
        r_sun=rs, r_planet=rp, r_ring=rr, ra_sun=ras, ra_planet=rap, ra_ring=rar,
        x_sun=xs, x_planet=xp, x_ring=xr, centre_distance=a, alpha_sp=alpha_sp, alpha_rp=alpha_rp,
        contact_ratio_sp=eps_sp, contact_ratio_rp=eps_rp, pitch_phase_sp=pitch_sp,
        pitch_phase_rp=pitch_rp, planet_half_tooth_sp=tau_sp, planet_half_tooth_rp=tau_rp,
    )


def set_geometry(rig) -> SetGeometry:
    """Geometry of one planetary set of ``rig`` (cached): a ``parameters.Rig``, or anything with its
    ``teeth_sun``, ``teeth_planet``, ``teeth_ring`` and ``gears`` (this module sits below the parameters,
    whose own checks use it)."""
    g = rig.gears
    return set_geometry_of(rig.teeth_sun, rig.teeth_planet, rig.teeth_ring, g.module, g.pressure_angle,
                     g.x_sun, g.x_planet, g.addendum_sun, g.addendum_planet, g.addendum_ring)

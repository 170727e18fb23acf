"""Compliance of one tooth pair at a contact point (lengths m, forces N, compliances m/N).

* tooth body: bending, shear and axial compression by the potential energy method (Yang & Lin
  1987; Tian 2004), the tooth a cantilever of the real thickness, integrated (Gauss–Legendre)
  from the root circle to the load point; the thickness follows the involute (external teeth:
  a radial line below the base circle, the usual stand-in for the trochoid fillet whose own
  flexibility is the next term). Plane strain (wide face, b/m ≈ 6): E' = E/(1-nu²).
  The straight radial flank below the base circle (Yang & Lin; Chen & Shao 2011) is also what
  Sainsot's root thickness S_f = 2 r_f theta_f refers to in that combination, so it is kept
  rather than the trochoid. Checked offline against the rack-generated trochoid (0.38·m rack
  root radius): the real fillet is thicker below the form circle and lowers the body
  compliance by 2–5 % (sun, planet), the whole tooth compliance by 1–2.3 %.
* fillet foundation: Sainsot, Velex & Duverger (2004), the polynomial fit of the disc/rim
  under a loaded tooth; the ring uses the same fit with its own root thickness and an
  equivalent rim ratio (see ``foundation_ratio``).
* internal (ring) tooth: the same cantilever, in its own frame: root at the ring's root circle
  (the largest radius), tip inward, thickness from the ring's involute (the tooth widens toward
  its root: the tooth space is an external-tooth shape), the load normal to the ring involute
  pushing the tooth outward, i.e. at alpha_rho + psi to the centreline normal instead of
  alpha_rho - psi. The load point, load direction and moment arms are all taken from vectors in
  the tooth frame, so one routine serves both.
* local contact: non-linear line contact of Weber (1949, in Cornell 1981):
  ``delta = 2F(1-nu²)/(pi E b) · sum_i [ln(2 h_i / a) - nu/(2(1-nu))]`` with a the Hertz half
  width. Chosen over Palmgren's empirical ``F^0.9`` law because it carries the curvature of the
  contacting profiles (through a), so the change from a tip-rounding contact (radius 0.2 mm) to
  the involute is in the stiffness, as in the paper's Figs. 9–10, and because it is consistent
  with a 2-D tooth model (the approach measured to the tooth centreline, depth h_i).

Layer: geometry (gear geometry and tooth contact). Uses: geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .gear_geometry import ToothProfile

__all__ = ["ToothCompliance", "tooth_compliance", "sainsot_coefficients", "weber_approach",
           "weber_compliance"]

# Sainsot et al. (2004), Table 1: X* = A/theta_f² + B h_fi² + C h_fi/theta_f + D/theta_f + E h_fi + F.
_SAINSOT = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}


def sainsot_coefficients(h_fi: float, theta_f: float) -> dict[str, float]:
    """L*, M*, P*, Q* of Sainsot's fillet-foundation formula (h_fi = r_f/r_int, theta_f rad)."""
    out = {}
    for key, (a, b, c, d, e, f) in _SAINSOT.items():
        out[key] = a / theta_f**2 + b * h_fi**2 + c * h_fi / theta_f + d / theta_f + e * h_fi + f
    return out


@dataclass(frozen=True)
class ToothCompliance:
    """Linear compliances (m/N) of one tooth at the contact radii, and the Weber depth h (m)."""

    bending: np.ndarray
    shear: np.ndarray
    axial: np.ndarray
    fillet: np.ndarray
    depth: np.ndarray     # distance from the contact point to the tooth centreline along the load

    @property
    def total(self) -> np.ndarray:
        return self.bending + self.shear + self.axial + self.fillet


def _load_point(p: ToothProfile, rho: np.ndarray) -> tuple[np.ndarray, ...]:
    """Tooth-frame load point (x, y) at radius rho and the unit force into the material."""
    th = p.flank_angle(rho)
    x, y = rho * np.sin(th), rho * np.cos(th)
    alpha = np.arccos(np.clip(p.rb / rho, -1.0, 1.0))
    dth = p.kappa * np.tan(alpha) / rho
    tx = np.sin(th) + rho * np.cos(th) * dth
    ty = np.cos(th) - rho * np.sin(th) * dth
    nrm = np.hypot(tx, ty)
    nx, ny = ty / nrm, -tx / nrm
    flip = (nx * -np.cos(th) + ny * np.sin(th)) < 0.0   # make it point to smaller theta (material)
    return x, y, np.where(flip, -nx, nx), np.where(flip, -ny, ny)


def foundation_ratio(p: ToothProfile, inner_radius: float) -> float:
    """Sainsot's h_fi = r_f / r_int. For the ring (rim outside the root) the external-gear
    ratio of the same rim thickness t = r_out - r_f is used: h_fi = r_f / (r_f - t)."""
    if p.internal:
        t = inner_radius - p.rf
        return p.rf / max(p.rf - t, 1e-6)
    return p.rf / inner_radius


def tooth_compliance(p: ToothProfile, rho: np.ndarray | float, face_width: float, young: float,
                     poisson: float, body_radius: float, n_gauss: int = 24) -> ToothCompliance:
    """Compliances of tooth ``p`` loaded normal to its involute at contact radius ``rho`` (m).

    ``body_radius``: bore radius (external) or rim outer radius (ring) for the foundation term.
    Radii on the tip rounding are treated at the same radius on the (extended) involute.
    """
    rho = np.atleast_1d(np.asarray(rho, float))
    e_ps = young / (1.0 - poisson**2)
    g_mod = young / (2.0 * (1.0 + poisson))
    b = face_width
    xc, yc, fx, fy = _load_point(p, rho)
    gx, gw = np.polynomial.legendre.leggauss(n_gauss)

    def integrate(r0: np.ndarray, r1: np.ndarray, radial: bool) -> tuple[np.ndarray, ...]:
        # Gauss nodes on [r0, r1] per contact point: shape (n_points, n_gauss)
        half = 0.5 * (r1 - r0)[:, None]
        r = 0.5 * (r1 + r0)[:, None] + half * gx[None, :]
        w = half * gw[None, :]
        if radial:
            th = np.full_like(r, p.theta_base)
            dth = np.zeros_like(r)
        else:
            th = p.flank_angle(r)
            dth = p.kappa * np.tan(np.arccos(np.clip(p.rb / r, -1.0, 1.0))) / r
        y = r * np.cos(th)
        h = r * np.sin(th)                    # half thickness at this section
        dy = np.abs(np.cos(th) - r * np.sin(th) * dth)
        area = 2.0 * h * b
        inertia = (2.0 * h) ** 3 * b / 12.0
        moment = xc[:, None] * fy[:, None] - (yc[:, None] - y) * fx[:, None]
        cb = np.sum(w * dy * moment**2 / (e_ps * inertia), axis=1)
        cs = np.sum(w * dy * 1.2 * fx[:, None] ** 2 / (g_mod * area), axis=1)
        ca = np.sum(w * dy * fy[:, None] ** 2 / (e_ps * area), axis=1)
        return cb, cs, ca

    if p.internal:
        cb, cs, ca = integrate(rho, np.full_like(rho, p.rf), radial=False)
        theta_f = float(p.flank_angle(p.rf))
    else:
        r_inv0 = max(p.rb, p.rf)
        cb, cs, ca = integrate(np.full_like(rho, r_inv0), np.maximum(rho, r_inv0), radial=False)
        theta_f = float(p.flank_angle(r_inv0))
        if p.rf < p.rb:   # radial flank from the root circle to the base circle
            b2, s2, a2 = integrate(np.full_like(rho, p.rf), np.full_like(rho, p.rb), radial=True)
            cb, cs, ca = cb + b2, cs + s2, ca + a2
    # Sainsot fillet foundation.
    y_int = yc - xc * fy / fx
    u_f = (p.rf - y_int) if p.internal else (y_int - p.rf)
    s_f = 2.0 * p.rf * theta_f
    h_fi = foundation_ratio(p, body_radius)
    c = sainsot_coefficients(h_fi, theta_f)
    tan_phi2 = (fy / fx) ** 2
    cf = fx**2 / (young * b) * (c["L"] * (u_f / s_f) ** 2 + c["M"] * (u_f / s_f) + c["P"] * (1.0 + c["Q"] * tan_phi2))
    depth = np.abs(xc / fx)
    return ToothCompliance(bending=cb, shear=cs, axial=ca, fillet=cf, depth=depth)


def weber_approach(force: np.ndarray, r_eq: np.ndarray, h1: np.ndarray, h2: np.ndarray, face_width: float,
                   young: float, poisson: float) -> tuple[np.ndarray, np.ndarray]:
    """Weber's non-linear contact approach (m) and its derivative d(delta)/dF (m/N).

    ``r_eq``: equivalent radius of curvature (m, 1/r_eq = 1/R1 ± 1/R2); h1, h2: depths (m).
    """
    f = np.maximum(np.asarray(force, float), 1e-30)
    c = 2.0 * (1.0 - poisson**2) / (math.pi * young * face_width)
    a2 = 8.0 * f * r_eq * (1.0 - poisson**2) / (math.pi * young * face_width)   # (half width)²
    log_term = np.log(4.0 * h1 * h2 / a2) - poisson / (1.0 - poisson)
    return c * f * log_term, c * (log_term - 1.0)


def weber_compliance(force, r_eq, h1, h2, face_width, young, poisson) -> np.ndarray:
    """Secant compliance delta_H/F (m/N) of Weber's contact law."""
    d, _ = weber_approach(force, r_eq, h1, h2, face_width, young, poisson)
    return d / np.maximum(np.asarray(force, float), 1e-30)


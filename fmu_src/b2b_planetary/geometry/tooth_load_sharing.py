"""Load sharing of one spur mesh (quasi-static LTCA): the compatibility of the loaded tooth pairs.

All loaded pairs share one approach delta (the loaded transmission error); pair j carries F_j with
``c_j F_j + delta_Hertz,j(F_j) = delta - gap_j`` (c_j: both teeth's bending, shear, compression and
fillet foundation; Hertz: Weber, non-linear) and ``sum_j F_j = transmitted force``. The pairs' unloaded
gaps and compliances come from :func:`b2b_planetary.geometry.tooth_contact.pair_states`.

Layer: geometry (gear geometry and tooth contact). Uses: nothing of the library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PairStates", "pair_force", "solve_load_sharing", "LoadSharing"]


@dataclass(frozen=True)
class PairStates:
    """Per (phase, pair) contact data, as ``tooth_contact.pair_states`` finds them; arrays of shape
    (n_phase, len(tooth_contact.PAIRS))."""

    phase: np.ndarray
    gap: np.ndarray          # unloaded separation along the line of action (m), inf: cannot touch
    kind: np.ndarray         # tooth_contact.CONTACT_* code
    rho_driver: np.ndarray   # contact radius on each tooth (m)
    rho_driven: np.ndarray
    kappa_inv: np.ndarray    # pair curvature (1/m) with the rounding-side tooth taken as involute
    kappa_tip: np.ndarray    # pair curvature (1/m) with that tooth on its tip rounding
    xi: np.ndarray           # contact position on that tooth from its involute–rounding tangency
    #                          point along the profile (m): < 0 on the involute, > 0 on the rounding
    compliance: np.ndarray   # linear compliance of the pair (m/N): both teeth, body + foundation
    depth_driver: np.ndarray  # Weber depths (m)
    depth_driven: np.ndarray
    face_width: float
    young: float
    poisson: float


class _PairLaw:
    """delta(F) = c F + C F [ln(4 h1 h2 / a²) - nu/(1-nu)] per pair (Weber), a² = K0 F / kappa.

    Near the tangency of involute and tip rounding the Hertz band [-a, a] (a from the involute
    curvature) straddles both curvatures: the contact approach is taken as the band-share average
    of the involute and the rounding approaches, i.e. ln(kappa) blended linearly by the share w
    of the band on the rounding. The stiffness then changes steeply but continuously there; a
    sharp switch of curvature would make the loaded transmission error jump.
    """

    def __init__(self, st: PairStates, expand: bool = False) -> None:
        nu, e, b = st.poisson, st.young, st.face_width
        ax = (lambda v: v[..., None]) if expand else (lambda v: v)
        self.c = ax(st.compliance)
        self.c_h = 2.0 * (1.0 - nu**2) / (math.pi * e * b)
        self.k0 = 8.0 * (1.0 - nu**2) / (math.pi * e * b)
        self.log4h = ax(np.log(4.0 * st.depth_driver * st.depth_driven)) - nu / (1.0 - nu)
        self.k_inv, self.k_tip, self.xi = ax(st.kappa_inv), ax(st.kappa_tip), ax(st.xi)

    def curvature(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pair curvature (1/m) and its log-derivative F·dkappa/dF / kappa at force f."""
        a = np.sqrt(self.k0 * f / self.k_inv)
        # zero load: a zero-width band lies wholly on one side of the rounding boundary (xi = 0: on it)
        xi, a = np.broadcast_arrays(self.xi, a)
        zero_load = np.where(xi > 0.0, np.inf, np.where(xi < 0.0, -np.inf, 0.0))
        t = 0.5 * (np.divide(xi, a, out=zero_load, where=a > 0.0) + 1.0)
        inside = (t > 0.0) & (t < 1.0)
        w = np.clip(t, 0.0, 1.0)
        log_ratio = np.log(self.k_tip / self.k_inv)
        kappa = self.k_inv * np.exp(w * log_ratio)
        with np.errstate(divide="ignore", invalid="ignore"):  # masked where the band is not split
            dlog = np.where(inside, log_ratio * (-0.25 * xi / a), 0.0)   # d ln(kappa) / d ln(F)
        return kappa, dlog

    def delta(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Approach (m) and its derivative d(delta)/dF (m/N) at pair force f > 0 (N)."""
        kappa, dlog = self.curvature(f)
        lt = self.log4h + np.log(kappa / (self.k0 * f))
        return self.c * f + self.c_h * f * lt, self.c + self.c_h * (lt - 1.0 + dlog)

    def invert(self, approach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pair force (N) and tangent stiffness (N/m) for an approach (m); zero when <= 0."""
        approach = np.asarray(approach, float)
        pos = approach > 0.0
        dlt = np.where(pos, approach, 1.0)
        f_hi = dlt / self.c                 # the Weber term only adds approach: F < delta / c
        u = np.log(0.8 * f_hi)
        for _ in range(60):
            f = np.exp(u)
            d, dd = self.delta(f)
            step = (d - dlt) / (f * dd)
            u = np.minimum(u - step, np.log(f_hi))
            if np.max(np.abs(step)) < 1e-12:
                break
        f = np.exp(u)
        _, dd = self.delta(f)
        return np.where(pos, f, 0.0), np.where(pos, 1.0 / dd, 0.0)


def pair_force(st: PairStates, approach: np.ndarray, expand: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Force (N) and tangent stiffness dF/d(approach) (N/m) of each pair for its approach (m).

    ``approach`` = delta - gap with shape (n_phase, n_pairs), or (n_phase, n_pairs, n) with
    ``expand=True``. Zero force for approach <= 0.
    """
    return _PairLaw(st, expand).invert(approach)


@dataclass(frozen=True)
class LoadSharing:
    """Quasi-static result at each phase for one transmitted force."""

    phase: np.ndarray                # mesh cycles
    load: float                      # transmitted normal force (N)
    pair_force: np.ndarray           # (n_phase, n_pairs) N; columns are PAIRS
    transmission_error: np.ndarray   # loaded TE = mesh approach delta (m)
    stiffness_secant: np.ndarray     # load / delta (N/m)
    stiffness_tangent: np.ndarray    # d(load)/d(delta) (N/m)
    n_contact: np.ndarray            # number of loaded pairs
    kind: np.ndarray                 # CONTACT_* of each pair

    @property
    def effective_contact_ratio(self) -> float:
        """Mean number of loaded pairs over the mesh cycle."""
        return float(np.mean(self.n_contact))


def solve_load_sharing(st: PairStates, load: float) -> LoadSharing:
    """Compatibility solve: one approach for all pairs, pair forces summing to ``load`` (N)."""
    if not (math.isfinite(load) and load > 0.0):
        raise ValueError(f"load must be a finite force > 0 (N), got {load!r}")
    law = _PairLaw(st)
    finite_gap = np.where(np.isfinite(st.gap), st.gap, 1.0)
    # Upper bound: the closest pair alone carrying the whole load.
    alone, _ = law.delta(np.full_like(finite_gap, load))
    hi = np.min(np.where(np.isfinite(st.gap), finite_gap + alone, np.inf), axis=1)
    lo = np.min(np.where(np.isfinite(st.gap), finite_gap, np.inf), axis=1)
    delta = hi.copy()
    for _ in range(100):
        f, k = law.invert(np.where(np.isfinite(st.gap), delta[:, None] - finite_gap, -1.0))
        res = f.sum(axis=1) - load
        lo = np.where(res < 0, delta, lo)
        hi = np.where(res >= 0, delta, hi)
        done = np.abs(res) <= 1e-10 * load
        if np.all(done):
            break
        newton = delta - res / np.maximum(k.sum(axis=1), 1e-30)
        step = np.where((newton > lo) & (newton < hi), newton, 0.5 * (lo + hi))
        delta = np.where(done, delta, step)   # converged phases stay put (no bisection past them)
    f, k = law.invert(np.where(np.isfinite(st.gap), delta[:, None] - finite_gap, -1.0))
    return LoadSharing(phase=st.phase, load=load, pair_force=f, transmission_error=delta,
                       stiffness_secant=load / delta, stiffness_tangent=k.sum(axis=1),
                       n_contact=np.sum(f > 0.0, axis=1), kind=st.kind)

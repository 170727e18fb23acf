"""Which gear designs fit the paper's rig: soundness checks, the paper's stiffness statements and the score.

The paper gives tooth counts and base diameters (``m·cos α0 = 3.833 mm``), not module, pressure
angle, profile shifts, addenda, tip rounding or face width; its stiffness figures and its text about
them are the only data on them. A design is *sound* when both meshes run at one centre distance (built
in: the ring shift follows from the sun's and planet's), no external tooth is undercut, no tip meets
its mate below the mate's involute form circle (interference), every tip clears its mate's root circle by
at least 0.15·m, every tooth tip is at least 0.25·m thick and each mesh's contact ratio is at least 1.2.

Everything the identification is held to is one table, :data:`IDENTIFICATION_TARGETS`, each row with its
source in the paper. Rows of kind "stiffness" are the paper's account of its own mesh stiffness (Figs.
5–6, 9–10 and §4.1.2's text): each is a pass/fail *constraint* on the LTCA of a design. The extremes and
the ring/sun ratio also give the continuous *score* (a term is 0 at its interval's centre and ±1 at its
edges, log scale; the score is the sum of squares). Rows of kind "calibration" (Fig. 8 at 100 N·m) are
read from a dynamic run; the harness (``harness.paper.identify``) uses them to choose among the designs
the stiffness data leave open. Nothing is taken from Fig. 11, Fig. 14 or the run-up: those stay
predictions.

Layer: design (designs). Uses: rig, geometry, mesh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..geometry.gear_geometry import _s_at_radius, mesh_geometry, set_geometry, tooth_profiles
from ..geometry.tooth_contact import CONTACT_DRIVEN_TIP, CONTACT_DRIVER_TIP, CONTACT_INVOLUTE
from ..mesh.mesh_tables import load_sharing
from ..rig.parameters import GearData, Rig

__all__ = ["BASE_MODULE", "TARGETS", "RATIO_TARGET", "IDENTIFICATION_TARGETS", "Target", "CONSTRAINTS", "STATEMENTS",
           "READINGS", "CONSTRAINT_TEXT", "LOADS",
           "StiffnessSummary", "design_problems", "stiffness_summary", "score", "constraints", "best_face_width",
           "gear_data", "stiffness_harmonics"]

#: m·cos(alpha0) (m): Table 2's base diameters 61.3 / 92.0 / 249.3 mm over 16 / 24 / 65 teeth.
BASE_MODULE = 3.833e-3
#: Minimum tooth-tip thickness, × module (usual design limit for case-hardened gears).
MIN_TIP_THICKNESS = 0.25
#: Minimum tip-to-root clearance of every tooth against its mate's root circle, × module (the standard
#: clearance is 0.25·m; tip shortening of shifted gears usually keeps at least 0.15·m).
MIN_CLEARANCE = 0.15
#: Minimum transverse contact ratio (involute to involute, tip rounding excluded): the usual floor for
#: spur gears (e.g. AGMA 913 / Niemann: at least 1.2 so that tolerances and tip relief leave overlap).
#: Without it the paper's stiffness extremes pull the search to ever shorter contact (1.13 at x_p = 1).
MIN_CONTACT_RATIO = 1.2


@dataclass(frozen=True)
class Target:
    """One thing the paper says that a design is held to.

    ``kind``: "stiffness" (a constraint on the design's LTCA) or "calibration" (a line of the 100 N·m
    spectrum, read from a dynamic run). ``lo``/``hi``: the interval a number must lie in (None: the row
    is a statement about a trend, checked by :func:`constraints`)."""

    name: str
    source: str
    kind: str
    text: str
    lo: float | None = None
    hi: float | None = None


#: Everything the identification uses, and where in the paper it is. The extremes are read off the
#: figures' axes (automatic limits on 0.5e8 N/m ticks: each extreme lies in the last tick interval);
#: Fig. 8's lines likewise (0.5 m/s² ticks on the 0–4 and 0–3 axes; the 0–1 axis's ticks are lost, so its
#: line is only known to exceed 0.5, where an automatic axis would have stopped; docs/model.md §4).
IDENTIFICATION_TARGETS = (
    Target("sp_min_100", "Fig. 5", "stiffness", "sun–planet minimum at 100 N·m (N/m)", 2.5e8, 3.0e8),
    Target("sp_max_100", "Fig. 5", "stiffness", "sun–planet maximum at 100 N·m (N/m)", 5.0e8, 5.5e8),
    Target("rp_min_100", "Fig. 6", "stiffness", "ring–planet minimum at 100 N·m (N/m)", 3.5e8, 4.0e8),
    Target("rp_max_100", "Fig. 6", "stiffness", "ring–planet maximum at 100 N·m (N/m)", 7.5e8, 8.0e8),
    Target("sp_max_900", "Fig. 9", "stiffness", "sun–planet maximum at 900 N·m (N/m)", 5.5e8, 6.0e8),
    Target("rp_max_900", "Fig. 10", "stiffness", "ring–planet maximum at 900 N·m (N/m)", 8.0e8, 8.5e8),
    Target("ratio", "Figs. 5–6", "stiffness", "ring/sun ratio of the maxima at 100 N·m", 7.5 / 5.5, 8.0 / 5.0),
    Target("widening", "Figs. 9–10, §4.1.2", "stiffness",
           "the double-contact period widens from 100 to 900 N·m (both meshes)"),
    Target("fourier_sp", "§4.1.2", "stiffness",
           "sun–planet: the 1st Fourier coefficient of the stiffness falls and the 2nd rises, 100 → 900 N·m"),
    Target("fourier_rp", "§4.1.2", "stiffness",
           "ring–planet: the 1st Fourier coefficient of the stiffness falls and the 2nd rises, 100 → 900 N·m"),
    Target("tip_rounding", "§4.1.2 (Figs. 9–10)", "stiffness",
           "a sharp increase of the stiffness where the contact passes from tip rounding to involute (both "
           "meshes, 900 N·m)"),
    Target("line_1x_100", "Fig. 8a (250–400 Hz zoom, 0–4 axis)", "calibration",
           "largest line near 1×fm at 100 N·m (m/s²)", 3.5, 4.0),
    Target("line_2x_100", "Fig. 8a (630–700 Hz zoom, 0–3 axis)", "calibration",
           "largest line near 2×fm at 100 N·m (m/s²)", 2.5, 3.0),
    Target("line_3x_100", "Fig. 8a (900–1000 Hz zoom, 0–1 axis)", "calibration",
           "largest line near 3×fm at 100 N·m (m/s²)", 0.5, 1.0),
)
_BY_NAME = {t.name: t for t in IDENTIFICATION_TARGETS}
#: The extremes (name, load N·m, mesh, "min"/"max", lo, hi N/m) and the ratio interval, as tuples.
TARGETS = tuple((t.name, float(t.name.rsplit("_", 1)[1]), "sun-planet" if t.name.startswith("sp") else "ring-planet",
                 t.name.split("_")[1], t.lo, t.hi) for t in IDENTIFICATION_TARGETS
                if t.kind == "stiffness" and t.name[:3] in ("sp_", "rp_"))
RATIO_TARGET = (_BY_NAME["ratio"].lo, _BY_NAME["ratio"].hi)
#: The stiffness constraints: the paper's statements in words (§4.1.2 on Figs. 9–10), then its figures' readings.
STATEMENTS = ("widening", "fourier_sp", "fourier_rp", "tip_rounding")
READINGS = ("fig5", "fig6", "fig9", "fig10", "ratio")
CONSTRAINTS = STATEMENTS + READINGS
#: Each constraint's source in the paper and what it asks.
CONSTRAINT_TEXT = {
    "widening": ("Figs. 9–10, §4.1.2", "the double-contact period widens from 100 to 900 N·m (both meshes)"),
    "fourier_sp": ("§4.1.2", "sun–planet: 1st Fourier coefficient of the stiffness falls, 2nd rises (100 → 900 N·m)"),
    "fourier_rp": ("§4.1.2", "ring–planet: 1st Fourier coefficient of the stiffness falls, 2nd rises (100 → 900 N·m)"),
    "tip_rounding": ("§4.1.2 (Figs. 9–10)", "a sharp increase where the contact passes from tip rounding to involute "
                     "(both meshes, 900 N·m)"),
    "fig5": ("Fig. 5", "sun–planet minimum and maximum at 100 N·m in their tick intervals"),
    "fig6": ("Fig. 6", "ring–planet minimum and maximum at 100 N·m in their tick intervals"),
    "fig9": ("Fig. 9", "sun–planet maximum at 900 N·m in its tick interval"),
    "fig10": ("Fig. 10", "ring–planet maximum at 900 N·m in its tick interval"),
    "ratio": ("Figs. 5–6", "ring/sun ratio of the maxima at 100 N·m"),
}
#: Loads (N·m) of the stiffness analysis: the figures' 100 and 900, and 500 for the report's harmonics.
LOADS = (100.0, 500.0, 900.0)
#: "A sharp increase" (§4.1.2): within SHARP_SPAN of the mesh cycle after a loaded pair passes from a tip
#: rounding to its involute, the tangent stiffness rises by at least SHARP_RISE of the mesh's stiffness range
#: (2 % of a ~3e8 N/m range in 2 % of the cycle: a step as steep as the whole single-to-double swing spread over
#: the cycle; the LTCA blends the two curvatures over the Hertz band, so the step is steep but not a jump).
SHARP_RISE = 0.02
SHARP_SPAN = 0.02


def gear_data(pressure_angle_deg: float, x_sun: float, x_planet: float, **changes) -> GearData:
    """A :class:`GearData` on Table 2's base circles: module = BASE_MODULE / cos(alpha0)."""
    alpha = math.radians(pressure_angle_deg)
    return replace(GearData(), module=BASE_MODULE / math.cos(alpha), pressure_angle=alpha,
                   x_sun=x_sun, x_planet=x_planet, **changes)


def design_problems(rig: Rig) -> list[str]:
    """Every reason why ``rig``'s gears are not a sound design (empty: sound)."""
    g = rig.gears
    try:
        set_geometry(rig)
        prof = tooth_profiles(rig)
    except ValueError as exc:
        return [str(exc)]
    problems = []
    h_straight = g.dedendum - g.root_radius_coeff * (1.0 - math.sin(g.pressure_angle))
    for name, z, x in (("sun", rig.teeth_sun, g.x_sun), ("planet", rig.teeth_planet, g.x_planet)):
        x_min = h_straight - z * math.sin(g.pressure_angle) ** 2 / 2.0
        if x < x_min - 1e-12:
            problems.append(f"{name} undercut: x = {x:.3f} < {x_min:.3f}")
    for name, p in prof.items():
        thickness = 2.0 * p.ra * float(p.flank_angle(p.ra)) / g.module   # flank angle = half tooth angle
        if thickness < MIN_TIP_THICKNESS:
            problems.append(f"{name} tip thickness {thickness:.3f}·m < {MIN_TIP_THICKNESS}·m")
    a = set_geometry(rig).centre_distance
    sun, planet, ring = prof["sun"], prof["planet"], prof["ring"]
    clearances = (("sun tip to planet root", a - sun.ra - planet.rf),
                  ("planet tip to sun root", a - planet.ra - sun.rf),
                  ("planet tip to ring root", ring.rf - a - planet.ra),
                  ("ring tip to planet root", ring.ra - a - planet.rf))
    for what, gap in clearances:
        if gap < MIN_CLEARANCE * g.module:
            problems.append(f"clearance {what} {gap / g.module:.3f}·m < {MIN_CLEARANCE}·m")
    for mesh in ("sun-planet", "ring-planet"):
        mg = mesh_geometry(rig, mesh)
        # The tips' path must stay on both involutes: its ends at the form circles at the latest.
        sign_dvn = -1 if mesh == "sun-planet" else +1
        s_form_drv = _s_at_radius(mg.s_tangent_driver, mg.driver.rb, mg.driver.r_form, +1)
        s_form_dvn = _s_at_radius(mg.s_tangent_driven, mg.driven.rb, mg.driven.r_form, sign_dvn)
        if mg.s_start < s_form_drv - 1e-9:
            problems.append(f"{mesh}: the {mg.driven.name} tip meets the {mg.driver.name} below its form circle")
        if mg.s_end > s_form_dvn + 1e-9:
            problems.append(f"{mesh}: the {mg.driver.name} tip meets the {mg.driven.name} below its form circle")
        if mg.contact_ratio_form < MIN_CONTACT_RATIO:
            problems.append(f"{mesh}: contact ratio {mg.contact_ratio_form:.3f} < {MIN_CONTACT_RATIO}")
    return problems


@dataclass(frozen=True)
class StiffnessSummary:
    """What the LTCA of a design says at :data:`LOADS`; keys "sp_100", "rp_900", ... unless said.

    ``extremes``: TARGETS' names plus the minima at 900 N·m (N/m); ``contact_ratio``: mean number of loaded
    pairs; ``harmonics``: amplitudes (N/m) of the 1st and 2nd mesh-frequency harmonics of the tangent
    stiffness; ``rounding_share``: share of the mesh cycle with a loaded contact on a tip rounding;
    ``rounding_rise``: the largest rise of the tangent stiffness (over its range) within SHARP_SPAN of the
    cycle after a loaded pair passes from a tip rounding to its involute."""

    extremes: dict[str, float]
    contact_ratio: dict[str, float]
    harmonics: dict[str, tuple[float, float]] | None = None
    rounding_share: dict[str, float] | None = None
    rounding_rise: dict[str, float] | None = None


def stiffness_harmonics(k: np.ndarray) -> tuple[float, float]:
    """Amplitudes (same unit as ``k``) of the 1st and 2nd harmonics of ``k`` sampled evenly over one mesh cycle."""
    c = np.abs(np.fft.rfft(np.asarray(k, dtype=float))) * 2.0 / len(k)
    return float(c[1]), float(c[2])


def _rounding(ls) -> tuple[float, float]:
    """(share of the cycle with a loaded contact on a tip rounding, the largest rise of the tangent stiffness
    over the mesh's range within SHARP_SPAN after a loaded pair passes from a tip rounding to its involute)."""
    k, loaded = ls.stiffness_tangent, ls.pair_force > 0.0
    on_tip = loaded & np.isin(ls.kind, (CONTACT_DRIVER_TIP, CONTACT_DRIVEN_TIP))
    nxt = np.roll(np.arange(k.size), -1)
    passage = np.any(on_tip & loaded[nxt] & (ls.kind[nxt] == CONTACT_INVOLUTE), axis=1)
    span = float(np.ptp(k))
    if not passage.any() or span <= 0.0:
        return float(on_tip.any(axis=1).mean()), 0.0
    w = max(1, int(round(SHARP_SPAN * k.size)))
    ahead = np.max(np.stack([np.roll(k, -j) for j in range(1, w + 1)]), axis=0)
    return float(on_tip.any(axis=1).mean()), float(np.max((ahead - k)[passage]) / span)


def stiffness_summary(rig: Rig, n_phase: int = 256) -> StiffnessSummary:
    """Run the LTCA of ``rig`` at :data:`LOADS` (``n_phase`` phases per mesh cycle)."""
    extremes, ratio, harmonics, share, rise = {}, {}, {}, {}, {}
    for load in LOADS:
        for mesh, key in (("sun-planet", "sp"), ("ring-planet", "rp")):
            ls = load_sharing(mesh, load, n_phase, rig)
            k = ls.stiffness_tangent
            tag = f"{key}_{load:.0f}"
            extremes[f"{key}_min_{load:.0f}"] = float(k.min())
            extremes[f"{key}_max_{load:.0f}"] = float(k.max())
            ratio[tag] = ls.effective_contact_ratio
            harmonics[tag] = stiffness_harmonics(k)
            share[tag], rise[tag] = _rounding(ls)
    return StiffnessSummary(extremes=extremes, contact_ratio=ratio, harmonics=harmonics, rounding_share=share,
                            rounding_rise=rise)


def _term(value: float, lo: float, hi: float) -> float:
    return (math.log(value) - 0.5 * math.log(lo * hi)) / (0.5 * math.log(hi / lo))


def score(summary: StiffnessSummary, scale: float = 1.0) -> tuple[float, dict[str, float]]:
    """(score, its terms) of a design whose stiffnesses are ``scale`` × the summary's (a face width ``scale`` ×
    the one analysed): the extremes and the ring/sun ratio of the maxima against their intervals. The double-
    contact share must grow with load in both meshes; a design where it does not scores inf."""
    terms = {name: _term(scale * summary.extremes[name], lo, hi) for name, _, _, _, lo, hi in TARGETS}
    terms["ratio"] = _term(summary.extremes["rp_max_100"] / summary.extremes["sp_max_100"], *RATIO_TARGET)
    total = float(sum(t * t for t in terms.values())) if _widens(summary) else math.inf
    return total, terms


def _widens(summary: StiffnessSummary) -> bool:
    return all(summary.contact_ratio[f"{m}_900"] > summary.contact_ratio[f"{m}_100"] for m in ("sp", "rp"))


def _fourier(summary: StiffnessSummary, mesh: str) -> bool:
    (c1_lo, c2_lo), (c1_hi, c2_hi) = summary.harmonics[f"{mesh}_100"], summary.harmonics[f"{mesh}_900"]
    return c1_hi < c1_lo and c2_hi > c2_lo


def constraints(summary: StiffnessSummary, scale: float = 1.0) -> dict[str, bool]:
    """Which of the paper's stiffness statements and readings (:data:`CONSTRAINTS`) a design meets, its
    stiffnesses ``scale`` × the summary's. The statements compare one design at two loads, so they do not depend
    on ``scale``; the readings are :data:`IDENTIFICATION_TARGETS`' intervals."""
    _, terms = score(summary, scale)
    inside = {name: abs(t) <= 1.0 for name, t in terms.items()}
    return {
        "widening": _widens(summary),
        "fourier_sp": _fourier(summary, "sp"),
        "fourier_rp": _fourier(summary, "rp"),
        "tip_rounding": all(summary.rounding_rise[f"{m}_900"] >= SHARP_RISE for m in ("sp", "rp")),
        "fig5": inside["sp_min_100"] and inside["sp_max_100"],
        "fig6": inside["rp_min_100"] and inside["rp_max_100"],
        "fig9": inside["sp_max_900"],
        "fig10": inside["rp_max_900"],
        "ratio": inside["ratio"],
    }


def best_face_width(summary: StiffnessSummary, face_width: float) -> float:
    """Face width (m) that minimises the score if the stiffnesses scaled with it (first guess)."""
    # The extremes' terms are linear in log(scale): least squares in closed form.
    weights = [(math.log(summary.extremes[n]) - 0.5 * math.log(lo * hi), 0.5 * math.log(hi / lo))
               for n, _, _, _, lo, hi in TARGETS]
    num = sum(-c / (w * w) for c, w in weights)
    den = sum(1.0 / (w * w) for _, w in weights)
    return face_width * float(np.exp(num / den))

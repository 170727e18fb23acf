"""Which gear designs fit the paper's rig: soundness checks and the score against its stiffness data.

The paper gives tooth counts and base diameters (``m·cos α0 = 3.833 mm``), not module, pressure
angle, profile shifts, addenda, tip rounding or face width; its stiffness figures are the only
data on them. A design is *sound* when both meshes run at one centre distance (built in: the ring
shift follows from the sun's and planet's), no external tooth is undercut, no tip meets its mate
below the mate's involute form circle (interference), every tooth tip is at least 0.25·m thick
and each mesh's contact ratio is at least 1.2. It is *scored* on the paper's stiffness data only
(docs/model.md §1): the four extremes of the LTCA tangent stiffness at 100 N·m (Figs. 5–6), the
ring/sun ratio of the maxima, the maxima at 900 N·m (Figs. 9–10), and the double-contact share
growing with load. Each extreme is read off a figure as "inside one 0.5e8 N/m tick interval"; a
term is 0 at the interval's centre and 1 at its edges (log scale); the score is the sum of squares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .gear_geometry import _s_at_radius, mesh_geometry, set_geometry, tooth_profiles
from .mesh_tables import load_sharing
from .parameters import GearData, Rig

__all__ = ["BASE_MODULE", "TARGETS", "StiffnessSummary", "design_problems", "stiffness_summary", "score",
           "best_face_width", "gear_data"]

#: m·cos(alpha0) (m): Table 2's base diameters 61.3 / 92.0 / 249.3 mm over 16 / 24 / 65 teeth.
BASE_MODULE = 3.833e-3
#: Minimum tooth-tip thickness, × module (usual design limit for case-hardened gears).
MIN_TIP_THICKNESS = 0.25
#: Minimum transverse contact ratio (involute to involute, tip rounding excluded): the usual floor for
#: spur gears (e.g. AGMA 913 / Niemann: at least 1.2 so that tolerances and tip relief leave overlap).
#: Without it the paper's stiffness data pull the search to ever shorter contact (1.13 at x_p = 1).
MIN_CONTACT_RATIO = 1.2

#: (name, load N·m, mesh, "min"/"max", interval lo, hi in N/m): what the paper's axes allow.
TARGETS = (
    ("sp_min_100", 100.0, "sun-planet", "min", 2.5e8, 3.0e8),
    ("sp_max_100", 100.0, "sun-planet", "max", 5.0e8, 5.5e8),
    ("rp_min_100", 100.0, "ring-planet", "min", 3.5e8, 4.0e8),
    ("rp_max_100", 100.0, "ring-planet", "max", 7.5e8, 8.0e8),
    ("sp_max_900", 900.0, "sun-planet", "max", 5.5e8, 6.0e8),
    ("rp_max_900", 900.0, "ring-planet", "max", 8.0e8, 8.5e8),
)
#: Ring/sun ratio of the maxima at 100 N·m that the two figures allow: 7.5/5.5 to 8.0/5.0.
RATIO_TARGET = (7.5 / 5.5, 8.0 / 5.0)
LOADS = (100.0, 900.0)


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
    """LTCA tangent stiffness extremes (N/m) and effective contact ratios of a design."""

    extremes: dict[str, float]          # TARGETS' names
    contact_ratio: dict[str, float]     # "sp_100", "rp_100", "sp_900", "rp_900": mean loaded pairs


def stiffness_summary(rig: Rig, n_phase: int = 128) -> StiffnessSummary:
    """Run the LTCA of ``rig`` at the target loads (``n_phase`` phases per mesh cycle)."""
    extremes, ratio = {}, {}
    for load in LOADS:
        for mesh, key in (("sun-planet", "sp"), ("ring-planet", "rp")):
            ls = load_sharing(mesh, load, n_phase, rig)
            k = ls.stiffness_tangent
            extremes[f"{key}_min_{load:.0f}"] = float(k.min())
            extremes[f"{key}_max_{load:.0f}"] = float(k.max())
            ratio[f"{key}_{load:.0f}"] = ls.effective_contact_ratio
    return StiffnessSummary(extremes=extremes, contact_ratio=ratio)


def _term(value: float, lo: float, hi: float) -> float:
    return (math.log(value) - 0.5 * math.log(lo * hi)) / (0.5 * math.log(hi / lo))


def score(summary: StiffnessSummary, scale: float = 1.0) -> tuple[float, dict[str, float]]:
    """(score, its terms) of a design whose stiffnesses are ``scale`` × the summary's (a face
    width ``scale`` × the one analysed). The double-contact share must grow with load in both
    meshes; a design where it does not scores inf."""
    terms = {name: _term(scale * summary.extremes[name], lo, hi) for name, _, _, _, lo, hi in TARGETS}
    terms["ratio"] = _term(summary.extremes["rp_max_100"] / summary.extremes["sp_max_100"], *RATIO_TARGET)
    grows = all(summary.contact_ratio[f"{m}_900"] > summary.contact_ratio[f"{m}_100"] for m in ("sp", "rp"))
    total = float(sum(t * t for t in terms.values())) if grows else math.inf
    return total, terms


def best_face_width(summary: StiffnessSummary, face_width: float) -> float:
    """Face width (m) that minimises the score if the stiffnesses scaled with it (first guess)."""
    # The extremes' terms are linear in log(scale): least squares in closed form.
    weights = [(math.log(summary.extremes[n]) - 0.5 * math.log(lo * hi), 0.5 * math.log(hi / lo))
               for n, _, _, _, lo, hi in TARGETS]
    num = sum(-c / (w * w) for c, w in weights)
    den = sum(1.0 / (w * w) for _, w in weights)
    return face_width * float(np.exp(num / den))

"""``python -m harness identify``: search the gear designs that fit the paper's rig.

Spans the designs on Table 2's base circles (``b2b_planetary.gear_design``), keeps the sound ones,
scores each on the paper's stiffness data alone and writes every design with its score to
``OUT/designs.csv`` and the ranking to ``OUT/identify.md``. Two passes: a coarse grid with the face
width fitted in closed form (stiffness ∝ width), then the best designs on a finer grid around
them, each re-analysed at its fitted width rounded to 1 mm.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

from tqdm import tqdm

from b2b_planetary import DEFAULT_RIG
from b2b_planetary import gear_design as gd

from ..results import write_atomic

__all__ = ["Design", "coarse_grid", "evaluate", "identify"]

#: Reference face width (m) of the first analysis of a design (the fit then rescales it).
REFERENCE_WIDTH = 30e-3


@dataclass(frozen=True)
class Design:
    """One point of the search: pressure angle (deg), shifts, addenda, tip rounding (× module)."""

    pressure_angle: float
    x_sun: float
    x_planet: float
    addendum: float = 1.0        # sun and planet
    addendum_ring: float = 0.85
    tip_radius: float = 0.05
    face_width: float = REFERENCE_WIDTH

    def rig(self):
        g = gd.gear_data(self.pressure_angle, self.x_sun, self.x_planet, addendum_sun=self.addendum,
                         addendum_planet=self.addendum, addendum_ring=self.addendum_ring,
                         tip_radius_coeff=self.tip_radius, face_width=self.face_width)
        return replace(DEFAULT_RIG, gears=g)


COARSE = {
    "pressure_angle": (17.5, 19.0, 20.0, 21.0, 22.5, 25.0),
    "x_sun": (-0.2, 0.0, 0.2, 0.4, 0.6, 0.8),
    "x_planet": (-0.2, 0.0, 0.2, 0.4, 0.6, 0.8),
    "addenda": ((1.0, 0.85), (1.0, 1.0), (0.9, 0.8), (0.8, 0.8)),
}


def coarse_grid() -> list[Design]:
    """The first pass's designs (deterministic order)."""
    return [Design(a, xs, xp, ha, har) for a, xs, xp, (ha, har) in itertools.product(
        COARSE["pressure_angle"], COARSE["x_sun"], COARSE["x_planet"], COARSE["addenda"])]


def refined_grid(centre: Design) -> list[Design]:
    """Designs around ``centre``: ±1 deg, ±0.1 in each shift (0.05 steps), tip rounding 0.05 or 0.1."""
    out = []
    for da, dxs, dxp, rt in itertools.product((-1.0, 0.0, 1.0), (-0.1, -0.05, 0.0, 0.05, 0.1),
                                               (-0.1, -0.05, 0.0, 0.05, 0.1), (0.05, 0.1)):
        a = centre.pressure_angle + da
        if 17.5 <= a <= 25.0:
            out.append(replace(centre, pressure_angle=a, x_sun=round(centre.x_sun + dxs, 3),
                               x_planet=round(centre.x_planet + dxp, 3), tip_radius=rt, face_width=REFERENCE_WIDTH))
    return out


def evaluate(design: Design, exact_width: bool = False) -> dict:
    """Soundness, fitted face width and score of ``design`` (a CSV row).

    ``exact_width``: analyse again at the fitted width rounded to 1 mm (the score is then exact).
    """
    row = {k: getattr(design, k) for k in Design.__dataclass_fields__}
    rig = design.rig()
    problems = gd.design_problems(rig)
    row["problems"] = "; ".join(problems)
    row["score"] = math.inf
    if problems:
        return row
    summary = gd.stiffness_summary(rig)
    width = gd.best_face_width(summary, design.face_width)
    scale = width / design.face_width
    if exact_width:
        width = max(round(width * 1e3), 1) * 1e-3
        design = replace(design, face_width=width)
        summary = gd.stiffness_summary(design.rig())
        scale = 1.0
    total, terms = gd.score(summary, scale)
    row.update(face_width=width, score=total, **{f"term_{k}": v for k, v in terms.items()},
               **{f"k_{k}": scale * v for k, v in summary.extremes.items()},
               **{f"eps_{k}": v for k, v in summary.contact_ratio.items()})
    return row


def _evaluate_exact(design: Design) -> dict:
    return evaluate(design, exact_width=True)


def _run(fn, designs: list[Design], jobs: int, label: str) -> list[dict]:
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(tqdm(pool.map(fn, designs, chunksize=4), total=len(designs), desc=label, unit="design"))


def _design_of(row: dict) -> Design:
    return Design(**{k: float(row[k]) for k in Design.__dataclass_fields__})


def identify(out: Path, jobs: int = 2, top: int = 2) -> dict:
    """Run both passes; write ``out/designs.csv`` and ``out/identify.md``; return the best row."""
    coarse = _run(evaluate, coarse_grid(), jobs, "coarse")
    ranked = sorted((r for r in coarse if math.isfinite(r["score"])), key=lambda r: r["score"])
    if not ranked:
        raise RuntimeError("no sound design in the coarse grid scores finitely")
    fine_designs = sorted({d for r in ranked[:top] for d in refined_grid(_design_of(r))},
                          key=lambda d: tuple(getattr(d, k) for k in Design.__dataclass_fields__))
    fine = _run(_evaluate_exact, fine_designs, jobs, "fine")
    rows = [dict(r, stage="coarse") for r in coarse] + [dict(r, stage="fine") for r in fine]
    best = min((r for r in fine if math.isfinite(r["score"])), key=lambda r: r["score"])
    out.mkdir(parents=True, exist_ok=True)
    names = sorted({k for r in rows for k in r}, key=lambda k: (k not in Design.__dataclass_fields__, k))

    def write_csv(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=names)
            w.writeheader()
            w.writerows(rows)

    write_atomic(out / "designs.csv", write_csv)
    write_atomic(out / "identify.md", lambda tmp: tmp.write_text(_report(coarse, fine, best)))
    return best


def _fmt_row(r: dict) -> str:
    k = [r.get(f"k_{n}", math.nan) / 1e8 for n, *_ in gd.TARGETS]
    return (f"| {r['pressure_angle']:g} | {r['x_sun']:g} | {r['x_planet']:g} | {r['addendum']:g} / "
            f"{r['addendum_ring']:g} | {r['tip_radius']:g} | {r['face_width'] * 1e3:.0f} | "
            + " | ".join(f"{v:.2f}" for v in k) + f" | {r['k_rp_max_100'] / r['k_sp_max_100']:.2f} | "
            f"{r['eps_sp_100']:.2f}→{r['eps_sp_900']:.2f} | {r['eps_rp_100']:.2f}→{r['eps_rp_900']:.2f} | "
            f"{r['score']:.2f} |")


def _report(coarse: list[dict], fine: list[dict], best: dict) -> str:
    sound = sum(1 for r in coarse if not r["problems"])
    head = ("| α0 (°) | x_s | x_p | h_a / h_a,r | ρ_a/m | b (mm) | "
            + " | ".join(n for n, *_ in gd.TARGETS) + " | rp/sp max | ε_sp 100→900 | ε_rp 100→900 | score |\n"
            + "|" + "---|" * (11 + len(gd.TARGETS)) + "\n")
    targets = " | ".join(f"{lo / 1e8:g}–{hi / 1e8:g}" for *_, lo, hi in gd.TARGETS)
    lo, hi = gd.RATIO_TARGET
    lines = [
        "# Gear design identification (paper's stiffness data only)\n",
        f"Coarse grid: {len(coarse)} designs, {sound} sound; fine grid: {len(fine)} designs around the best "
        "coarse ones, each re-analysed at its fitted face width rounded to 1 mm.\n",
        f"Targets (1e8 N/m): {targets}; ring/sun ratio of the maxima {lo:.2f}–{hi:.2f}.\n",
        "## Best designs (fine grid)\n", head,
    ]
    ranked = sorted((r for r in fine if math.isfinite(r["score"])), key=lambda r: r["score"])
    lines += [_fmt_row(r) + "\n" for r in ranked[:10]]
    lines.append(f"\nChosen: {_fmt_row(best)}\n")
    return "".join(lines)


def default_jobs() -> int:
    return max(1, min(os.cpu_count() or 1, 4))

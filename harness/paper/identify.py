"""``python -m harness identify``: the gear designs that fit the paper's rig, from everything it says of them.

Three stages, each declared (the targets: ``b2b_planetary.design.gear_design.IDENTIFICATION_TARGETS``):

1. **Stiffness** (the paper's account of its own mesh stiffness: Figs. 5–6, 9–10, §4.1.2). Every design of
   the grid on Table 2's base circles is checked for soundness; each sound one is analysed at a reference
   face width, its width fitted in closed form (stiffness ∝ width), analysed again at the fitted width
   rounded to 1 mm, and checked against each stiffness constraint. A constraint that no sound design meets
   is reported as unmet (never dropped). The *admissible* designs meet every constraint that some sound
   design meets; if no design meets all of those at once, those in the best tier (:func:`ranked`: the
   statements in words first, then the figures' readings). The best designs seed a finer grid around them,
   which joins the pool.
2. **Calibration** (Fig. 8, 100 N·m): every admissible design (and the next best, up to
   :data:`CALIBRATION_POOL`, for the spread) runs the paper's 100 N·m scenario through the model library (the
   FMU's own compiled step). The 2×/1× and 3×/1× line ratios are scored against the intervals Fig. 8's zoom
   axes allow; the absolute level is reported, not fitted (the sensor's effective mass scales every line
   alike and is not calibrated). The admissible design with the lowest calibration score is the choice.
3. **Prediction** (Fig. 11's loads, nothing fitted): the same designs run the other four stationary loads;
   their 2×/1× against load is the spread that shows whether the paper's account implies its load effect
   or merely allows it.

Writes ``OUT/designs.csv`` (every design), ``OUT/spread.csv`` (the calibrated designs' predictions),
``OUT/identify.md`` (the constraint table, the choice, the spread's summary) and ``OUT/spread.png``.
``quick=True`` runs the same stages on a small grid around the default design (the CI check that the
default is reproducible).

Layer: jobs (the paper job). Uses: base (analysis, results, scenario), paper (identify_report, identify_rows,
library, values); b2b_planetary (public API, design); tqdm.
"""

from __future__ import annotations

import csv
import functools
import itertools
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

from tqdm import tqdm

from b2b_planetary import DEFAULT_RIG
from b2b_planetary.design import gear_design as gd

from ..results import write_atomic
from . import values as pv
from .identify_report import identify_markdown, spread_figure
from .identify_rows import calibration_intervals, flag

__all__ = ["Design", "coarse_grid", "refined_grid", "quick_grid", "evaluate", "admissible", "calibrate",
           "predict", "identify", "tier", "ranked", "flag", "calibration_intervals", "CALIBRATION_POOL"]

#: Reference face width (m) of the first analysis of a design (the fit then rescales it).
REFERENCE_WIDTH = 30e-3
#: The best designs (:func:`ranked`) that run the 100 N·m calibration and the loads: every admissible one, and
#: the next best up to this many, so that the spread shows the neighbouring tiers too.
CALIBRATION_POOL = 40
#: The best coarse designs (:func:`ranked`) that seed the fine grid.
REFINE_SEEDS = 3


@dataclass(frozen=True)
class Design:
    """One point of the search: pressure angle (deg), shifts, addenda, tip rounding (× module), width (m)."""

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

    @classmethod
    def of_rig(cls, rig=DEFAULT_RIG) -> Design:
        """The design of ``rig``'s gears (sun and planet addenda must be equal)."""
        g = rig.gears
        return cls(round(math.degrees(g.pressure_angle), 9), g.x_sun, g.x_planet, g.addendum_sun, g.addendum_ring,
                   g.tip_radius_coeff, g.face_width)


#: The first pass. Long addenda and low pressure angles reach the contact ratios above 1.5 that the
#: Fourier statement needs (a rectangular stiffness wave of double-contact share d has c1 ∝ sin πd, which
#: falls as d grows only beyond d = 0.5); tip rounding spans what the paper stresses.
COARSE = {
    "pressure_angle": (17.5, 18.5, 20.0, 21.0, 22.5, 25.0),
    "x_sun": (-0.2, 0.0, 0.2, 0.4, 0.6, 0.8),
    "x_planet": (-0.2, 0.0, 0.2, 0.4, 0.6, 0.8),
    "addenda": ((0.9, 0.8), (1.0, 0.85), (1.0, 1.0), (1.1, 1.0), (1.2, 1.0), (1.25, 1.1)),
    "tip_radius": (0.05, 0.15, 0.25, 0.4),
}


def coarse_grid() -> list[Design]:
    """The first pass's designs (deterministic order)."""
    return [Design(a, xs, xp, ha, har, rt) for a, xs, xp, (ha, har), rt in itertools.product(
        COARSE["pressure_angle"], COARSE["x_sun"], COARSE["x_planet"], COARSE["addenda"], COARSE["tip_radius"])]


def refined_grid(centre: Design) -> list[Design]:
    """Designs around ``centre``: ±1 deg, ±0.1 in each shift, ±0.05 in the addendum (sun and planet) and ±0.05·m
    in tip rounding."""
    out = []
    for da, dxs, dxp, dha, drt in itertools.product((-1.0, 0.0, 1.0), (-0.1, 0.0, 0.1), (-0.1, 0.0, 0.1),
                                                     (-0.05, 0.0, 0.05), (-0.05, 0.0, 0.05)):
        a, rt = centre.pressure_angle + da, round(centre.tip_radius + drt, 3)
        if 17.5 <= a <= 25.0 and 0.05 <= rt <= 0.4:
            out.append(replace(centre, pressure_angle=a, x_sun=round(centre.x_sun + dxs, 3),
                               x_planet=round(centre.x_planet + dxp, 3), addendum=round(centre.addendum + dha, 3),
                               tip_radius=rt, face_width=REFERENCE_WIDTH))
    return out


def quick_grid(centre: Design | None = None) -> list[Design]:
    """The CI check's grid: the default design and its neighbours one fine-grid step away in each dimension
    (:func:`refined_grid`'s steps, so every one was also analysed by the full search)."""
    c = replace(centre or Design.of_rig(), face_width=REFERENCE_WIDTH)
    out = [c]
    for field, step, digits in (("pressure_angle", 1.0, 9), ("x_sun", 0.1, 3), ("x_planet", 0.1, 3),
                                ("addendum", 0.05, 3), ("tip_radius", 0.05, 3)):
        for s in (-step, step):
            v = round(getattr(c, field) + s, digits)
            if field != "tip_radius" or 0.05 <= v <= 0.4:
                out.append(replace(c, **{field: v}))
    return out


def _summary_columns(summary: gd.StiffnessSummary, scale: float) -> dict:
    cols = {f"k_{k}": scale * v for k, v in summary.extremes.items()}
    cols.update({f"eps_{k}": v for k, v in summary.contact_ratio.items()})
    for k, (c1, c2) in summary.harmonics.items():
        cols[f"c1_{k}"], cols[f"c2_{k}"] = scale * c1, scale * c2
    cols.update({f"rise_{k}": v for k, v in summary.rounding_rise.items()})
    return cols


def evaluate(design: Design, exact_width: bool = True) -> dict:
    """Soundness, fitted face width, stiffness score and constraints of ``design`` (a CSV row).

    ``exact_width``: analyse again at the fitted width rounded to 1 mm (score and constraints exact)."""
    row = {k: getattr(design, k) for k in Design.__dataclass_fields__}
    problems = gd.design_problems(design.rig())
    row.update(problems="; ".join(problems), score=math.inf, n_met=0)
    if problems:
        return row
    summary = gd.stiffness_summary(design.rig())
    width = gd.best_face_width(summary, design.face_width)
    scale = width / design.face_width
    if exact_width:
        width = max(round(width * 1e3), 1) * 1e-3
        summary = gd.stiffness_summary(replace(design, face_width=width).rig())
        scale = 1.0
    total, terms = gd.score(summary, scale)
    met = gd.constraints(summary, scale)
    row.update(face_width=width, score=total, n_met=sum(met.values()), **{f"ok_{k}": v for k, v in met.items()},
               **{f"term_{k}": v for k, v in terms.items()}, **_summary_columns(summary, scale))
    return row


def _met(row: dict, name: str) -> bool:
    return flag(row, f"ok_{name}")


def tier(row: dict, attainable: tuple[str, ...] = gd.CONSTRAINTS) -> tuple[int, int]:
    """(statements met, readings met) of a row, counting the ``attainable`` constraints only."""
    return (sum(_met(row, c) for c in gd.STATEMENTS if c in attainable),
            sum(_met(row, c) for c in gd.READINGS if c in attainable))


def ranked(rows: list[dict]) -> tuple[list[dict], list[str]]:
    """(the sound rows, best first: by :func:`tier`, then the lowest stiffness score; the constraints no sound
    design meets). The paper's statements in words rank first (§4.1.2: its own explanation of its load effect),
    its figures' readings second (tick intervals of FE + Hertz curves, which a different contact model reproduces
    less closely than a trend)."""
    sound = [r for r in rows if not r["problems"] and math.isfinite(r["score"])]
    unmet = [c for c in gd.CONSTRAINTS if not any(_met(r, c) for r in sound)]
    attainable = tuple(c for c in gd.CONSTRAINTS if c not in unmet)
    return sorted(sound, key=lambda r: (tuple(-n for n in tier(r, attainable)), r["score"])), unmet


def admissible(rows: list[dict]) -> tuple[list[dict], list[str]]:
    """(the admissible rows: the sound designs in the best tier, lowest stiffness score first; the constraints no
    sound design meets)."""
    order, unmet = ranked(rows)
    attainable = tuple(c for c in gd.CONSTRAINTS if c not in unmet)
    best = tier(order[0], attainable) if order else None
    return [r for r in order if tier(r, attainable) == best], unmet


# --- dynamics: calibration and prediction ------------------------------------------------------------------

@functools.lru_cache(maxsize=1)  # calibration and prediction run one design's loads one after another
def _solver(design: Design):
    from b2b_planetary import Solver

    return Solver(design.rig())


def _lines(design: Design, arm_torque: float) -> dict:
    """The paper's stationary scenario at ``arm_torque`` (N·m) through the library (the FMU's step) for
    ``design``: the largest line near 1, 2, 3 × fm (m/s²) and the 2×/1× ratio."""
    from ..analysis import analyse
    from ..scenario import bundled_scenarios, load_scenario
    from .library import library_run

    scenario = load_scenario(bundled_scenarios()[f"stationary-{arm_torque:.0f}"])
    a = analyse(scenario, library_run(scenario, _solver(design)))
    amp = {fam.harmonic: fam.largest.amp for fam in a.families}
    return {"line_1x": amp.get(1, math.nan), "line_2x": amp.get(2, math.nan), "line_3x": amp.get(3, math.nan),
            "ratio_2x_1x": a.ratio_2x_1x, "peak": max(abs(a.peak_period[0]), abs(a.peak_period[1]))}


def _ratio_term(value: float, lo: float, hi: float) -> float:
    if not (value > 0 and math.isfinite(value)):
        return math.inf
    return (math.log(value) - 0.5 * math.log(lo * hi)) / (0.5 * math.log(hi / lo))


def calibrate(row: dict) -> dict:
    """The 100 N·m lines of a design row and its calibration score (sum of squared ratio terms)."""
    lines = _lines(_design_of(row), 100.0)
    iv = calibration_intervals()
    t2 = _ratio_term(lines["line_2x"] / lines["line_1x"], *iv["2x/1x"])
    t3 = _ratio_term(lines["line_3x"] / lines["line_1x"], *iv["3x/1x"])
    cal = {f"cal_{k}": v for k, v in lines.items()}
    cal.update(cal_term_2x=t2, cal_term_3x=t3, cal_score=t2 * t2 + t3 * t3, cal_ok=abs(t2) <= 1.0 and abs(t3) <= 1.0)
    return cal


def predict(row: dict, loads: tuple[float, ...] = pv.LOADS_NM) -> dict:
    """The predicted 2×/1× ratio and lines at each of ``loads`` (N·m) for a design row."""
    out = {}
    for load in loads:
        lines = _lines(_design_of(row), load)
        out.update({f"{k}_{load:.0f}": v for k, v in lines.items()})
    return out


def _design_of(row: dict) -> Design:
    return Design(**{k: float(row[k]) for k in Design.__dataclass_fields__})


def _run(fn, items: list, jobs: int, label: str) -> list:
    if jobs <= 1:
        return [fn(x) for x in tqdm(items, desc=label, unit="design")]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(tqdm(pool.map(fn, items, chunksize=1 if len(items) < 64 else 4), total=len(items),
                         desc=label, unit="design"))


def _calibrate_and_predict(row: dict) -> dict:
    cal = calibrate(row)
    return dict(cal, **predict(row, tuple(x for x in pv.LOADS_NM if x != 100.0)), **{
        f"{k[4:]}_100": v for k, v in cal.items() if k[4:] in ("line_1x", "line_2x", "line_3x", "ratio_2x_1x",
                                                                 "peak")})


def identify(out: Path, jobs: int = 2, quick: bool = False) -> dict:
    """Run the stages; write ``out/designs.csv``, ``out/spread.csv``, ``out/identify.md``, ``out/spread.png``;
    return the chosen design's row. ``quick``: the small grid around the default (:func:`quick_grid`)."""
    grid = quick_grid() if quick else coarse_grid()
    rows = [dict(r, stage="coarse") for r in _run(evaluate, grid, jobs, "stiffness")]
    pool, unmet = admissible(rows)
    if not pool:
        raise RuntimeError("no sound design in the grid scores finitely")
    if not quick:
        seen = {_design_of(r) for r in rows}
        seeds = [_design_of(r) for r in ranked(rows)[0][:REFINE_SEEDS]]
        fine = sorted({replace(d, face_width=REFERENCE_WIDTH) for s in seeds for d in refined_grid(s)} - {
            replace(d, face_width=REFERENCE_WIDTH) for d in seen},
            key=lambda d: tuple(getattr(d, k) for k in Design.__dataclass_fields__))
        rows += [dict(r, stage="fine") for r in _run(evaluate, fine, jobs, "stiffness, fine")]
        pool, unmet = admissible(rows)
    order, _ = ranked(rows)
    admitted = {id(r) for r in pool}
    candidates = order[:max(CALIBRATION_POOL, len(pool))]
    dyn = _run(_calibrate_and_predict, candidates, jobs, "calibration and prediction")
    calibrated = [dict(r, **d, admissible=id(r) in admitted) for r, d in zip(candidates, dyn, strict=True)]
    best = min((r for r in calibrated if r["admissible"]), key=lambda r: (r["cal_score"], r["score"]))
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(out / "designs.csv", rows)
    _write_csv(out / "spread.csv", calibrated)
    spread_figure(calibrated, best, out / "spread.png")
    write_atomic(out / "identify.md", lambda tmp: tmp.write_text(identify_markdown(rows, pool, unmet, calibrated,
                                                                                   best, quick)))
    return best


def _write_csv(path: Path, rows: list[dict]) -> None:
    names = sorted({k for r in rows for k in r}, key=lambda k: (k not in Design.__dataclass_fields__, k))

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=names)
            w.writeheader()
            w.writerows(rows)

    write_atomic(path, write)


"""What ``python -m harness identify`` writes for a reader: the constraint table, the calibration, the chosen
design and the spread of the predictions (``identify.md``, ``spread.png``).

Layer: jobs (the paper job). Uses: base (plotting), paper (identify_rows, values); b2b_planetary (design);
matplotlib.
"""

from __future__ import annotations

import math
from pathlib import Path

from b2b_planetary.design import gear_design as gd

from . import values as pv
from .identify_rows import calibration_intervals, flag

__all__ = ["identify_markdown", "spread_figure", "spread_summary", "spread_table", "constraint_counts"]


def _met(row: dict, name: str) -> bool:
    return flag(row, f"ok_{name}")


def constraint_counts(rows: list[dict]) -> dict[str, int]:
    """How many sound designs meet each stiffness constraint, all of them, and all the attainable ones."""
    sound = [r for r in rows if not r["problems"]]
    counts = {c: sum(_met(r, c) for r in sound) for c in gd.CONSTRAINTS}
    attainable = [c for c in gd.CONSTRAINTS if counts[c]]
    counts["all"] = sum(all(_met(r, c) for c in gd.CONSTRAINTS) for r in sound)
    counts["all attainable"] = sum(all(_met(r, c) for c in attainable) for r in sound)
    counts["sound"] = len(sound)
    return counts


def _ratios(row: dict) -> list[float]:
    return [float(row.get(f"ratio_2x_1x_{load:.0f}", math.nan)) for load in pv.LOADS_NM]


def _admitted(row: dict) -> bool:
    return flag(row, "admissible")


def spread_summary(calibrated: list[dict]) -> dict[str, dict[str, int]]:
    """Of the designs that ran the loads (all; the admissible ones; those also within Fig. 8's ratios): how many
    have 2×/1× rising from 100 to 900 N·m, rising at every step, and above 1 (2× dominant) at 900 N·m."""
    out = {}
    sets = (("all", calibrated), ("admissible", [r for r in calibrated if _admitted(r)]),
            ("calibration", [r for r in calibrated if _admitted(r) and _cal_ok(r)]))
    for label, rows in sets:
        r = [_ratios(x) for x in rows]
        out[label] = {"designs": len(r), "rises": sum(v[-1] > v[0] for v in r),
                      "rises at every load": sum(all(b > a for a, b in zip(v, v[1:], strict=False)) for v in r),
                      "2x dominant at 900": sum(v[-1] > 1.0 for v in r),
                      "1x dominant at 100": sum(v[0] < 1.0 for v in r)}
    return out


def _cal_ok(row: dict) -> bool:
    return flag(row, "cal_ok")


def _design_text(r: dict) -> str:
    return (f"α0 = {float(r['pressure_angle']):g}°, x_s = {float(r['x_sun']):g}, x_p = {float(r['x_planet']):g}, "
            f"h_a = {float(r['addendum']):g} (sun, planet) / {float(r['addendum_ring']):g} (ring), "
            f"tip rounding {float(r['tip_radius']):g}·m, face width {float(r['face_width']) * 1e3:.0f} mm")


def _constraint_section(rows: list[dict], unmet: list[str]) -> list[str]:
    counts = constraint_counts(rows)
    lines = ["## Stiffness constraints (the paper's account of its own mesh stiffness)", "",
             f"{counts['sound']} sound designs, each at its fitted face width (rounded to 1 mm). The statements in "
             "words rank first, the figures' readings second.", "",
             "| constraint | source | sound designs meeting it |", "|---|---|---|"]
    for c in gd.CONSTRAINTS:
        source, text = gd.CONSTRAINT_TEXT[c]
        lines.append(f"| {text} | {source} | {counts[c]}{' (unmet)' if c in unmet else ''} |")
    lines += [f"| **all of them** | | {counts['all']} |",
              f"| **all the attainable ones** | | {counts['all attainable']} |", ""]
    if unmet:
        lines += _unmet_note(rows, unmet)
    return lines


def _unmet_note(rows: list[dict], unmet: list[str]) -> list[str]:
    """Why a constraint is met by no design: the contact ratios the sound designs reach."""
    sound = [r for r in rows if not r["problems"]]
    out = [f"Met by no sound design, and counted as unmet: {', '.join(unmet)}.", ""]
    for c in unmet:
        if not c.startswith("fourier_"):
            continue
        m = c.split("_")[1]
        eps = [(float(r[f"eps_{m}_100"]), float(r[f"eps_{m}_900"])) for r in sound if f"eps_{m}_100" in r]
        lo, hi = max(e[0] for e in eps), max(e[1] for e in eps)
        out += [f"- {m}: the largest loaded contact ratio of a sound design is {lo:.3f} at 100 N·m and {hi:.3f} at "
                "900 N·m. A stiffness alternating between one and two pairs with a double-contact share d = ε − 1 has "
                "a first harmonic ∝ sin(π·d), which falls as d grows only for d > 0.5, and a second harmonic "
                "∝ |sin(2π·d)|, which rises for d < 0.25 or 0.5 < d < 0.75: with d below 0.5 the first harmonic "
                "rises with load (and the Hertzian stiffening lifts both), so the statement needs ε > 1.5 loaded, "
                "and more to outweigh the stiffening.", ""]
    return out


def _chosen_section(best: dict) -> list[str]:
    lines = ["## Chosen design", "", _design_text(best) + ".", "",
             "| load (N·m) | mesh | loaded contact ratio | k₁ (MN/m) | k₂ (MN/m) | k₂/k₁ |",
             "|---|---|---|---|---|---|"]
    for load in gd.LOADS:
        for m, label in (("sp", "sun–planet"), ("rp", "ring–planet")):
            c1, c2 = float(best[f"c1_{m}_{load:.0f}"]), float(best[f"c2_{m}_{load:.0f}"])
            lines.append(f"| {load:g} | {label} | {float(best[f'eps_{m}_{load:.0f}']):.3f} | {c1 / 1e6:.1f} | "
                         f"{c2 / 1e6:.1f} | {c2 / c1:.2f} |")
    met = ", ".join(c for c in gd.CONSTRAINTS if _met(best, c)) or "none"
    miss = ", ".join(c for c in gd.CONSTRAINTS if not _met(best, c)) or "none"
    lines += ["", f"Stiffness constraints met: {met}; not met: {miss}. Stiffness score {float(best['score']):.3f}.", ""]
    return lines


def _calibration_section(calibrated: list[dict], best: dict) -> list[str]:
    iv = calibration_intervals()
    cal = [t for t in gd.IDENTIFICATION_TARGETS if t.kind == "calibration"]
    lines = ["## Calibration: Fig. 8 at 100 N·m (declared)", "",
             "The 100 N·m spectrum chooses among the admissible designs, nothing else: "
             + "; ".join(f"{t.text} in {t.lo:g}–{t.hi:g} ({t.source})" for t in cal)
             + f". Scored on the ratios these allow (2×/1× {iv['2x/1x'][0]:.3f}–{iv['2x/1x'][1]:.3f}, 3×/1× at "
             f"most {iv['3x/1x'][1]:.3f}); the absolute level is reported, not fitted: the sensor's effective mass "
             "scales every line alike and is not calibrated.", "",
             "| design | 1× | 2× | 3× (m/s²) | 2×/1× | 3×/1× | calibration score |", "|---|---|---|---|---|---|---|"]
    for r in sorted((r for r in calibrated if _admitted(r)), key=lambda r: r["cal_score"])[:10]:
        one = float(r["cal_line_1x"])
        mark = " **(chosen)**" if r is best else ""
        lines.append(f"| {_design_text(r)}{mark} | {one:.2f} | {float(r['cal_line_2x']):.2f} | "
                     f"{float(r['cal_line_3x']):.2f} | {float(r['cal_line_2x']) / one:.3f} | "
                     f"{float(r['cal_line_3x']) / one:.3f} | {float(r['cal_score']):.3f} |")
    admitted = [r for r in calibrated if _admitted(r)]
    lines += ["", f"{sum(_cal_ok(r) for r in admitted)} of the {len(admitted)} admissible designs meet both "
              "calibration intervals.", ""]
    return lines


def spread_table(calibrated: list[dict]) -> list[str]:
    """The spread's summary (:func:`spread_summary`) as Markdown table lines."""
    s = spread_summary(calibrated)
    lines = ["| designs | count | 1× dominant at 100 N·m | 2×/1× rises 100→900 | rises at every load | "
             "2× dominant at 900 N·m |", "|---|---|---|---|---|---|"]
    for label, text in (("all", "the best-ranked (every tier)"), ("admissible", "admissible (stiffness data)"),
                        ("calibration", "admissible and within Fig. 8's ratios")):
        v = s[label]
        lines.append(f"| {text} | {v['designs']} | {v['1x dominant at 100']} | {v['rises']} | "
                     f"{v['rises at every load']} | {v['2x dominant at 900']} |")
    return lines


def _spread_section(calibrated: list[dict], best: dict) -> list[str]:
    loads = " | ".join(f"{x:g}" for x in pv.LOADS_NM)
    lines = ["## Predictions: Fig. 11's loads (nothing fitted)", "",
             "The designs that ran the calibration also ran the other four stationary loads (`spread.csv`, "
             "`spread.png`). Fig. 11 says the spectral weight moves from 1×fm to 2×fm as the load grows; Fig. 8 "
             "has 1×fm dominant at 100 N·m.", ""] + spread_table(calibrated)
    lines += ["", f"| chosen design, load (N·m) | {loads} |", "|---|" + "---|" * len(pv.LOADS_NM),
              "| 2×/1× | " + " | ".join(f"{v:.3f}" for v in _ratios(best)) + " |",
              "| 1× line (m/s²) | " + " | ".join(f"{float(best[f'line_1x_{x:.0f}']):.2f}" for x in pv.LOADS_NM) + " |",
              "", "![2×/1× against load](spread.png)", ""]
    return lines


def identify_markdown(rows: list[dict], pool: list[dict], unmet: list[str], calibrated: list[dict], best: dict,
                      quick: bool = False) -> str:
    """The identification report (Markdown)."""
    n_coarse = sum(r.get("stage") == "coarse" for r in rows)
    head = ["# Gear design identification", "",
            ("Quick check: the default design and its neighbours only (`identify --quick`)." if quick else
             f"Grid: {n_coarse} designs, then {len(rows) - n_coarse} around the best admissible ones."),
            "Calibration: Fig. 8 (100 N·m). Predictions, nothing fitted to them: Fig. 11 (300–900 N·m), Fig. 14 "
            "(variable load) and the run-up.", "",
            f"Admissible designs (every attainable stiffness constraint, else the best tier: statements in words "
            f"first, then the figures' readings): {len(pool)}. They and the next best, {len(calibrated)} designs in "
            "all, ran the calibration and the loads.", ""]
    body = (_constraint_section(rows, unmet) + _calibration_section(calibrated, best) + _chosen_section(best)
            + _spread_section(calibrated, best))
    return "\n".join(head + body)


def spread_figure(calibrated: list[dict], best: dict, path: Path) -> Path:
    """2×/1× against load of every design that ran the loads, those within Fig. 8's ratios and the chosen one."""
    from matplotlib.ticker import FormatStrFormatter, LogLocator

    from ..plotting import plt, save
    fig, ax = plt.subplots(figsize=(7.5, 5.2), layout="constrained")
    loads = list(pv.LOADS_NM)
    for r in calibrated:
        admitted, ok = _admitted(r), _admitted(r) and _cal_ok(r)
        color = "tab:green" if ok else ("tab:blue" if admitted else "0.75")
        ax.plot(loads, _ratios(r), color=color, lw=1.2 if admitted else 0.7, alpha=0.9 if admitted else 0.7,
                marker="o" if admitted else None, ms=3, zorder=2 if admitted else 1)
    ax.plot(loads, _ratios(best), color="tab:red", lw=2.5, marker="o", zorder=3, label="chosen (the default)")
    ax.plot([], [], color="0.75", label="next tiers of the stiffness ranking")
    ax.plot([], [], color="tab:blue", marker="o", ms=3, label="admissible on the stiffness data")
    ax.plot([], [], color="tab:green", marker="o", ms=3, label="… and within Fig. 8's line ratios")
    ax.axhline(1.0, color="k", ls="--", lw=0.8, label="2× = 1×")
    lo, hi = calibration_intervals()["2x/1x"]
    ax.errorbar([100.0], [(lo * hi) ** 0.5], yerr=[[(lo * hi) ** 0.5 - lo], [hi - (lo * hi) ** 0.5]], color="k",
                capsize=5, lw=2, fmt="none", zorder=4, label="Fig. 8's 2×/1× at 100 N·m (calibration)")
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 3.0, 5.0)))
    ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(FormatStrFormatter(""))
    ax.set_xlabel("arm torque (N·m)")
    ax.set_ylabel("largest line near 2×fm / near 1×fm")
    ax.set_title("Predicted load effect (Fig. 11's loads) of the best-ranked designs")
    fig.legend(loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    return save(fig, path)

"""The comparison of our numbers with the paper's, and the Markdown report that shows it.

Layer: jobs (the paper job). Uses: base (analysis, signal), paper (values); b2b_planetary (public API); numpy,
scipy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis import CaseAnalysis
from ..signal import line_at_order
from . import values as pv

__all__ = ["Comparison", "stationary_rows", "variable_load_rows", "run_up_rows", "stiffness_rows", "modes_rows",
           "markdown_table", "modal_markdown", "write_report"]


@dataclass(frozen=True)
class Comparison:
    """One row: what is compared, the paper's value, ours, and how far apart (text)."""

    quantity: str
    paper: str
    ours: str
    deviation: str
    source: str = ""


def _dev(ours: float, paper: float, unit: str = "", digits: int = 2) -> str:
    d = ours - paper
    rel = f" ({100 * d / paper:+.2f} %)" if paper else ""
    return f"{d:+.{digits}f}{unit}{rel}"


def _envelope_frequency(a: CaseAnalysis) -> float:
    """Frequency (Hz) of the strongest modulation of the ring signal's envelope (1-50 Hz)."""
    from scipy.signal import hilbert

    from ..signal import amplitude_spectrum, largest_line

    x = a.accel[a.segment]
    env = np.abs(hilbert(x - x.mean()))
    fs = 1.0 / float(a.time[1] - a.time[0])
    return largest_line(amplitude_spectrum(env, fs), 1.0, 50.0)[0]


def _frequency_rows(base: CaseAnalysis) -> list[Comparison]:
    """fc, Tc and fm of the 100 N·m run (§4.1.1)."""
    return [
        Comparison("carrier frequency fc (Hz), 100 N·m", f"{pv.FC_HZ:.2f}", f"{base.fc:.3f}",
             _dev(base.fc, pv.FC_HZ, digits=3), "§4.1.1"),
        Comparison("carrier period Tc (s)", f"{pv.TC_S:.4f}", f"{1 / base.fc:.4f}",
             _dev(1 / base.fc, pv.TC_S, digits=4), "§4.1.1"),
        Comparison("mesh frequency fm = Z_r·fc (Hz)", f"{pv.FM_HZ:.2f}", f"{base.fm:.2f}", _dev(base.fm, pv.FM_HZ),
             "§4.1.1"),
    ]


def _line_rows(base: CaseAnalysis, n_planets: int) -> list[Comparison]:
    """Fig. 8's lines at 100 N·m: the largest near each k·fm, the paper's other labelled lines, and the
    listed lines off the multiples of N·fc."""
    rows = []
    for fam in base.families:
        f_paper = pv.LARGEST_NEAR_HARMONIC_HZ.get(fam.harmonic)
        if f_paper is None:
            continue
        ok = "" if fam.largest_is_expected else f"; expected order {fam.expected_order}"
        rows.append(Comparison(f"largest line near {fam.harmonic}×fm (Hz), 100 N·m", f"{f_paper:g}",
                         f"{fam.largest.freq:.1f} (order {fam.largest.order}{ok})", _dev(fam.largest.freq, f_paper),
                         "Fig. 8"))
    largest = {fam.harmonic: fam.largest.amp for fam in base.families}
    for k, freqs in pv.OTHER_LINES_HZ.items():
        for f_paper in freqs:
            # Our line at the multiple of N·fc nearest the paper's line, listed or not: the
            # paper labels small lines the finder's 5 % threshold leaves out.
            order = n_planets * round(f_paper / (n_planets * base.fc))
            f_ours, amp = line_at_order(base.spectrum, base.fc, order)
            share = f", {100 * amp / largest[k]:.0f} % of the largest" if largest.get(k) else ""
            rows.append(Comparison(f"sideband near {k}×fm (Hz)", f"{f_paper:g}",
                             f"{f_ours:.1f} (order {order}, {amp:.2f} m/s²{share})", _dev(f_ours, f_paper), "Fig. 8"))
    non_mult = sorted({ln.order for fam in base.families for ln in fam.lines if not ln.multiple_of_n})
    rows.append(Comparison("listed lines that are not multiples of N·fc, 100 N·m", "lines at 3·n·fc (and m·fc)",
                     ", ".join(map(str, non_mult)) or "none",
                     f"{len(non_mult)} of {sum(len(f.lines) for f in base.families)} lines", "§4.1.1"))
    return rows


def _time_rows(base: CaseAnalysis) -> list[Comparison]:
    """Fig. 7: the peak over one carrier period and the envelope's modulation period."""
    hi, lo = base.peak_period
    sim, exp = pv.PEAK_ACCEL_SIM, pv.PEAK_ACCEL_EXP
    f_env = _envelope_frequency(base)
    return [
        Comparison("peak ring acceleration over one Tc (m/s²), 100 N·m",
             f"sim ±{sim[0]:g}; exp +{exp[0]:g}/{exp[1]:g}", f"{hi:+.1f} / {lo:+.1f}",
             f"{hi - sim[0]:+.1f} / {lo - sim[1]:+.1f} vs sim ({hi / sim[0]:.2f}× / {lo / sim[1]:.2f}×)", "Fig. 7"),
        Comparison("envelope modulation period (s), 100 N·m", f"Tc/3 = {pv.TC_S / 3:.4f}",
             f"{1 / f_env:.4f} ({f_env:.2f} Hz)", _dev(1 / f_env, pv.TC_S / 3, digits=4), "Fig. 7"),
    ]


def _ratio_rows(stationary: dict[float, CaseAnalysis]) -> list[Comparison]:
    """Fig. 11: the 2×/1× fm ratio at each load and its trend."""
    rows = [Comparison(f"2×fm / 1×fm ratio, {load:g} N·m: largest lines (band RMS)", "grows with load (Fig. 11)",
                 f"{a.ratio_2x_1x:.3f} ({a.band_ratio_2x_1x:.3f})", "—", "Fig. 11")
            for load, a in sorted(stationary.items())]
    vals = [a.ratio_2x_1x for _, a in sorted(stationary.items())]
    if len(vals) >= 2:
        monotonic = all(b >= a for a, b in zip(vals, vals[1:], strict=False))
        trend = "increases monotonically" if monotonic else "does not increase monotonically"
        rows.append(Comparison("trend of the 2×/1× ratio, 100 → 900 N·m", "weight moves from 1×fm to 2×fm",
                         f"{trend} ({vals[0]:.2f} → {vals[-1]:.2f})",
                         "agrees" if monotonic and vals[-1] > vals[0] else "disagrees", "Fig. 11"))
    return rows


def stationary_rows(stationary: dict[float, CaseAnalysis], n_planets: int | None = None) -> list[Comparison]:
    """The stationary study (analyses keyed by arm torque, N·m): frequencies, lines and time signal at
    100 N·m (Figs. 7-8), the 2×/1× ratio over load (Fig. 11). ``n_planets``: default b2b_planetary's rig."""
    from b2b_planetary import DEFAULT_RIG

    base = stationary.get(100.0)
    rows = []
    if base is not None:
        n = n_planets if n_planets is not None else DEFAULT_RIG.n_planets
        rows += _frequency_rows(base) + _line_rows(base, n) + _time_rows(base)
    return rows + _ratio_rows(stationary)


def variable_load_rows(variable: CaseAnalysis, stationary: dict[float, CaseAnalysis]) -> list[Comparison]:
    """The variable-load study (§4.2, Fig. 14): its dominant line and the stationary load it resembles."""
    f_dom, a_dom = variable.dominant
    rows = [Comparison("dominant line, variable load (Hz)", f"{pv.VARIABLE_LOAD_DOMINANT_HZ:g} (nearest 2·fm)",
                 f"{f_dom:.1f} (order {f_dom / variable.fc:.1f}, {a_dom:.2f} m/s²)",
                 _dev(f_dom, pv.VARIABLE_LOAD_DOMINANT_HZ), "Fig. 14")]
    ratios = {load: a.ratio_2x_1x for load, a in sorted(stationary.items())}
    if ratios:
        nearest = min(ratios, key=lambda load: abs(math.log(ratios[load] / variable.ratio_2x_1x)))
        rows.append(Comparison("stationary load whose 2×/1× ratio is nearest the variable-load run's", "≈ 500 N·m",
                         f"{nearest:g} N·m (ratio {variable.ratio_2x_1x:.3f})", f"{nearest - 500.0:+.0f} N·m", "§4.2"))
    return rows


def run_up_rows(run_up: CaseAnalysis) -> list[Comparison]:
    """The run-up study (beyond the paper): the largest line's order near each k·Z_r, order-tracked."""
    return [Comparison(f"run-up: order of the largest line near {fam.harmonic}×Z_r (order-tracked)",
                 f"{fam.expected_order} (docs/model.md §4: any speed)", f"{fam.largest.order}",
                 "agrees" if fam.largest_is_expected else "disagrees", "beyond the paper")
            for fam in run_up.families]


def stiffness_rows(stiffness: list[dict], harmonics: dict[float, dict[str, tuple[float, float]]]) -> list[Comparison]:
    """The stiffness study (Figs. 5-6, §4.1.2): ranges at 100 N·m, harmonics k₁, k₂ per load."""
    rows = []
    for row in stiffness:
        paper = pv.STIFFNESS_RANGE_SUN_PLANET if row["mesh"] == "sun-planet" else pv.STIFFNESS_RANGE_RING_PLANET
        rows.append(Comparison(f"{row['mesh']} stiffness range at 100 N·m (N/m)", f"{paper[0]:.2e} – {paper[1]:.2e}",
                         f"{row['k_min']:.2e} – {row['k_max']:.2e}",
                         f"{100 * (row['k_min'] / paper[0] - 1):+.0f} % / {100 * (row['k_max'] / paper[1] - 1):+.0f} %",
                         "Figs. 5–6"))
    loads = sorted(harmonics)
    for mesh in sorted({m for by_mesh in harmonics.values() for m in by_mesh}, reverse=True):
        c1 = [harmonics[x][mesh][0] for x in loads]
        c2 = [harmonics[x][mesh][1] for x in loads]
        text = "; ".join(f"{x:g} N·m: k₁ {a / 1e6:.0f}, k₂ {b / 1e6:.0f} MN/m"
                         for x, a, b in zip(loads, c1, c2, strict=True))
        falls, rises = c1[-1] < c1[0], c2[-1] > c2[0]
        verdict = "agrees" if falls and rises else "disagrees: " + ", ".join(
            w for w, bad in ((f"k₁ ×{c1[-1] / c1[0]:.2f}", not falls), (f"k₂ ×{c2[-1] / c2[0]:.2f}", not rises)) if bad)
        rows.append(Comparison(f"planet-1 {mesh} stiffness harmonics, {loads[0]:g} → {loads[-1]:g} N·m",
                               "k₁ falls, k₂ grows with load (§4.1.2)", text, verdict, "§4.1.2"))
    return rows


def modes_rows(modal: list[dict], n_planets: int | None = None) -> list[Comparison]:
    """The modal study: one rigid-body mode, N−1 repeated planet modes in each set."""
    from b2b_planetary import DEFAULT_RIG

    n = n_planets if n_planets is not None else DEFAULT_RIG.n_planets
    n_rigid = sum(r["rigid_body"] for r in modal)
    rows = [Comparison("rigid-body modes", "1 (docs/model.md §4)", f"{n_rigid}",
                       "agrees" if n_rigid == 1 else "disagrees", "modal")]
    groups: dict[float, list[dict]] = {}
    for r in modal:
        if r["multiplicity"] > 1:
            groups.setdefault(round(r["frequency_hz"], 1), []).append(r)
    parts, ok = [], bool(groups)
    for f, members in groups.items():
        n_test = sum(m["test_share"] for m in members)
        n_reac = len(members) - n_test
        parts.append(f"{f:g} Hz ×{len(members)}: test {n_test:.1f}, reaction {n_reac:.1f}")
        ok &= all(abs(k - (n - 1)) < 0.05 or k < 0.05 for k in (n_test, n_reac))
    rows.append(Comparison("repeated (planet) modes: multiplicity per set", f"N−1 = {n - 1} in each set",
                     "; ".join(parts) or "none", "agrees" if ok else "disagrees", "modal"))
    return rows


def markdown_table(rows: list[Comparison]) -> str:
    out = ["| quantity | paper | ours | deviation | where |", "|---|---|---|---|---|"]
    out += [f"| {r.quantity} | {r.paper} | {r.ours} | {r.deviation} | {r.source} |" for r in rows]
    return "\n".join(out)


def modal_markdown(modal: list[dict], arm_torque: float) -> str:
    out = [
        f"Modes at the mean mesh stiffness under {arm_torque:g} N·m (`b2b_planetary.modal_analysis`):",
        "",
        "| mode | f (Hz) | multiplicity | set | kinetic energy (≥ 5 %) | strain energy (top 2, ≥ 5 %) |",
        "|---|---|---|---|---|---|",
    ]
    for r in modal:
        ke = ", ".join(f"{n} {100 * s:.0f} %" for n, s in r["kinetic"])
        se = ", ".join(f"{n} {100 * s:.0f} %" for n, s in r["strain"]) or "— (rigid body)"
        out.append(
            f"| {r['mode']} | {r['frequency_hz']:.1f} | {r['multiplicity']} | {r['set']} | {ke} | {se} |"
        )
    return "\n".join(out)


def write_report(
    path: Path,
    *,
    rows: list[Comparison],
    figures: list[tuple[str, Path]],
    runs: list[dict],
    modal_md: str | None,
    notes: list[str],
    wall_time: float,
    sections: list[str] | None = None,
) -> Path:
    """Write report.md (figures referenced relative to the report), atomically. ``sections``: Markdown sections
    (each with its own ``##`` heading) placed after the comparison with the paper."""
    path = Path(path)
    lines = [
        "# Back-to-back planetary rig: the paper's studies through the FMU",
        "",
        "Hammami et al., *Effects of variable loading conditions on the dynamic behaviour of planetary "
        "gear with power recirculation*. Every number below comes from a run of the FMU through fmpy "
        "(`python -m harness paper`), except the stiffness curves, which the model library evaluates on the "
        "mesh table the FMU ships (see the figures' titles), and the modal table, which comes from the model "
        "library the FMU is built from.",
        "",
        "Spectra: test-ring acceleration, Hann window, one-sided peak amplitude (a sine of amplitude A "
        "reads A on its bin), over a whole number of carrier periods after the settling time; "
        "fc from the measured carrier speed, fm = Z_r·fc.",
        "",
        "## Our numbers against the paper's",
        "",
        markdown_table(rows),
        "",
    ]
    if notes:
        lines += ["Notes:", ""] + [f"- {n}" for n in notes] + [""]
    for section in sections or []:
        lines += [section.rstrip("\n"), ""]
    lines += [
        "## Runs",
        "",
        "| scenario | simulated (s) | rows | wall time (s) | simulated s per wall s |",
        "|---|---|---|---|---|",
    ]
    for r in runs:
        lines.append(
            f"| {r['name']} | {r['duration_s']:g} | {r['rows']} | {r['wall_time_s']:.1f} | "
            f"{r.get('realtime_factor') or 0:.2f} |"
        )
    lines += ["", f"Whole `paper` job: {wall_time:.0f} s wall time.", "", "## Figures", ""]
    for title, fig in figures:
        rel = Path(fig).relative_to(path.parent) if Path(fig).is_relative_to(path.parent) else Path(fig)
        lines += [f"### {title}", "", f"![{title}]({rel.as_posix()})", ""]
    if modal_md:
        lines += ["## Modal analysis", "", modal_md, ""]
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text("\n".join(lines), encoding="utf-8")
    tmp.replace(path)
    return path

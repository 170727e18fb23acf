"""The documentation site's results page, written by the paper job from its own analyses.

``python -m harness paper`` writes ``<out>/results.md`` and ``<out>/results.json`` next to ``report.md``
(always: no flag). The documentation build (``docs/hooks.py``) puts ``results.md`` into the site's
*Results* page when a run's results are there (``results/``, or ``$B2B_RESULTS_DIR``), and the page says
how to produce them when they are not. Every number on the page comes from the data handed in here —
the run's analyses (:class:`harness.analysis.CaseAnalysis`), its JSON summaries and the modal rows —
never from parsing Markdown, so none can drift from what the job produced. The README quotes only
numbers the page holds (``tests/test_docs.py``).

Layer: jobs (the paper job). Uses: base (analysis, results), fmu (archive), paper (library, models, report,
scenarios); b2b_planetary (public API).
"""

from __future__ import annotations

import json
import math
import platform
from datetime import UTC, datetime
from pathlib import Path

from ..analysis import CaseAnalysis
from ..results import jsonable, write_atomic
from .report import Comparison, markdown_table, modal_markdown

__all__ = ["results_data", "results_markdown", "write_results_page", "library_results_data", "signed"]


def signed(x: float, digits: int = 1) -> str:
    """``x`` with its sign and a true minus sign: +7.1, −4.4."""
    return f"{x:+.{digits}f}".replace("-", "−")


def _line(fam) -> dict:
    return {"harmonic": fam.harmonic, "freq_hz": fam.largest.freq, "order": fam.largest.order,
            "expected_order": fam.expected_order, "amp_m_s2": fam.largest.amp}


def results_data(
    *,
    stationary: dict[float, CaseAnalysis],
    variable: CaseAnalysis | None = None,
    run_up: CaseAnalysis | None = None,
    modal: list[dict] | None = None,
    modal_torque: float = 100.0,
    runs: list[dict] | None = None,
    wall_time: float | None = None,
    source: str = "python -m harness paper",
    fmu: Path | None = None,
    models: dict[str, dict] | None = None,
) -> dict:
    """The page's numbers as JSON-ready data: the stationary runs keyed by arm torque (N·m), the
    variable-load and run-up analyses, the modal rows (:func:`harness.paper.library.modal_rows`), the runs'
    summaries, the whole job's wall time (s; None: not a timed job) and where they came from. ``models``: each
    model's numbers (:func:`harness.paper.models.model_numbers`, by model) when the job compared the models."""
    from ..fmu.archive import fmu_build_info

    info = fmu_build_info(Path(fmu)) if fmu is not None and Path(fmu).exists() else None
    data: dict = {
        "source": source,
        "generated_utc": datetime.now(UTC).strftime("%Y-%m-%d %H:%M"),
        "machine": f"{platform.system()} {platform.machine()}, Python {platform.python_version()}",
        "fmu": Path(fmu).name if fmu is not None else None,
        "tables": (info or {}).get("tables"),
        "git_commit": (info or {}).get("git_commit"),
        "job_wall_time_s": wall_time,
        "loads": [],
    }
    for load, a in sorted(stationary.items()):
        data["loads"].append({
            "arm_torque_Nm": load, "carrier_frequency_hz": a.fc, "mesh_frequency_hz": a.fm,
            "lines": [_line(f) for f in a.families], "ratio_2x_1x": a.ratio_2x_1x,
            "band_ratio_2x_1x": a.band_ratio_2x_1x, "peak_first_period_m_s2": list(a.peak_period),
            "peak_segment_m_s2": list(a.peak_segment),
        })
    base = stationary.get(100.0)
    data["peak_100_Nm_m_s2"] = list(base.peak_period) if base is not None else None
    if variable is not None:
        ratios = {load: a.ratio_2x_1x for load, a in stationary.items()}
        nearest = (min(ratios, key=lambda load: abs(math.log(ratios[load] / variable.ratio_2x_1x)))  # as the report
                   if ratios else None)
        data["variable_load"] = {
            "dominant_hz": variable.dominant[0], "dominant_order": variable.dominant_order,
            "dominant_amp_m_s2": variable.dominant[1], "lines": [_line(f) for f in variable.families],
            "ratio_2x_1x": variable.ratio_2x_1x, "nearest_stationary_ratio_Nm": nearest,
            "peak_segment_m_s2": list(variable.peak_segment),
        }
    if run_up is not None:
        data["run_up"] = {"lines": [{"harmonic": f.harmonic, "order": f.largest.order,
                                     "expected_order": f.expected_order} for f in run_up.families]}
    if modal is not None:
        data["modal_torque_Nm"] = modal_torque
        data["modes"] = modal
    if models:
        data["models"] = models
    data["runs"] = [{k: r.get(k) for k in ("name", "duration_s", "rows", "wall_time_s", "realtime_factor")}
                    for r in (runs or [])]
    return jsonable(data)


def _line_cell(line: dict) -> str:
    return f"{line['freq_hz']:.1f} Hz (order {line['order']}), {line['amp_m_s2']:.2f} m/s²"


def _provenance(data: dict) -> list[str]:
    prov = f"Generated {data['generated_utc']} UTC by `{data['source']}`"
    if data.get("fmu"):
        prov += f" through `{data['fmu']}`"
        if data.get("tables"):
            prov += f" ({data['tables']} mesh tables"
            prov += f", commit `{str(data['git_commit'])[:10]}`)" if data.get("git_commit") else ")"
    prov += f" on {data['machine']}."
    return [prov + " Every number on this page comes from that run; the page is rewritten by each run.", ""]


def _key_numbers(data: dict) -> list[str]:
    out = ["## Key numbers", ""]
    if data.get("peak_100_Nm_m_s2"):
        hi, lo = data["peak_100_Nm_m_s2"]
        out.append(f"- Test-ring peak acceleration over one carrier period at 100 N·m: **{signed(hi)} / "
                   f"{signed(lo)} m/s²** (Fig. 7).")
    base = next((row for row in data["loads"] if row["arm_torque_Nm"] == 100.0), None)
    if base is not None:
        for line in base["lines"][:2]:
            out.append(f"- Largest line near {line['harmonic']}×fm at 100 N·m: **{line['amp_m_s2']:.2f} m/s² at "
                       f"{line['freq_hz']:.1f} Hz** (order {line['order']}).")
        out.append(f"- 2×fm / 1×fm ratio at 100 N·m: **{base['ratio_2x_1x']:.3f}**.")
    v = data.get("variable_load")
    if v is not None:
        out.append(f"- Variable load, dominant line: **{v['dominant_amp_m_s2']:.2f} m/s² at "
                   f"{v['dominant_hz']:.1f} Hz** (order {v['dominant_order']:.1f}); its 2×/1× ratio "
                   f"{v['ratio_2x_1x']:.3f} is nearest the {v['nearest_stationary_ratio_Nm']:g} N·m run's.")
    modes = data.get("modes") or []
    if modes:
        distinct = sorted({round(m["frequency_hz"], 1) for m in modes if not m["rigid_body"]})
        out.append(f"- Natural frequencies at {data['modal_torque_Nm']:g} N·m: {len(distinct)} distinct, "
                   f"lowest elastic **{distinct[0]:.1f} Hz**, highest {distinct[-1]:.1f} Hz.")
    if data.get("job_wall_time_s") is not None:
        out.append(f"- Whole job: **{data['job_wall_time_s']:.0f} s** wall time on this machine.")
    out.append("")
    return out


def _stationary_section(data: dict) -> list[str]:
    if not data["loads"]:
        return []
    out = ["## Stationary loads (1500 rpm)", "",
           "Largest line near each harmonic of the mesh frequency, test-ring acceleration (Hann window, "
           "one-sided peak amplitude):", "",
           "| arm torque (N·m) | fc (Hz) | near 1×fm | near 2×fm | near 3×fm | 2×/1× "
           "| peak over the segment (m/s²) |",
           "|---|---|---|---|---|---|---|"]
    for row in data["loads"]:
        cells = [_line_cell(ln) for ln in row["lines"][:3]] + ["—"] * (3 - len(row["lines"][:3]))
        hi, lo = row["peak_segment_m_s2"]
        out.append(f"| {row['arm_torque_Nm']:g} | {row['carrier_frequency_hz']:.3f} | " + " | ".join(cells)
                   + f" | {row['ratio_2x_1x']:.3f} | {signed(hi)} / {signed(lo)} |")
    out.append("")
    return out


def _scenario_sections(data: dict) -> list[str]:
    """The variable load, the run-up, the natural frequencies and the two models' comparison."""
    out: list[str] = []
    v = data.get("variable_load")
    if v is not None:
        out += ["## Variable load", "", "| harmonic | largest line |", "|---|---|"]
        out += [f"| {ln['harmonic']}×fm | {_line_cell(ln)} |" for ln in v["lines"]]
        out.append("")
    if data.get("run_up"):
        out += ["## Run-up 600 → 1500 rpm (order-tracked)", "", "| harmonic | order of the largest line | expected |",
                "|---|---|---|"]
        out += [f"| {ln['harmonic']}×Z_r | {ln['order']} | {ln['expected_order']} |" for ln in data["run_up"]["lines"]]
        out.append("")
    if data.get("modes"):
        out += ["## Natural frequencies", "", modal_markdown(data["modes"], data["modal_torque_Nm"]), ""]
    if data.get("models") and len(data["models"]) > 1:
        from .models import comparison_markdown

        out += ["## Torsional and lateral–torsional models", "",
                "The same stationary and variable-load scenarios through the lateral–torsional model's FMU "
                "(every member also translates on its bearings; bearings chosen, the paper gives none), against "
                "the torsional model's runs above; the report (`report.md`) has the whole comparison, with the "
                "lines per load and the natural frequencies.", "",
                comparison_markdown(data["models"], detailed=False), ""]
    return out


def results_markdown(data: dict, rows: list[Comparison] | None = None,
                     figures: list[tuple[str, str]] | None = None) -> str:
    """The results page (Markdown) from :func:`results_data`; ``rows``: the report's comparison with the
    paper (optional); ``figures``: (title, path relative to the page) pairs."""
    out = ["# Results", "", *_provenance(data), *_key_numbers(data), *_stationary_section(data),
           *_scenario_sections(data)]
    if rows:
        out += ["## Against the paper", "", markdown_table(rows), ""]
    if data["runs"]:
        out += ["## Runs", "", "| scenario | simulated (s) | wall time (s) |", "|---|---|---|"]
        out += [f"| {r['name']} | {r['duration_s']:g} | {r['wall_time_s'] or 0:.1f} |" for r in data["runs"]]
        out.append("")
    if figures:
        out += ["## Figures", ""]
        for title, rel in figures:
            out += [f"### {title}", "", f"![{title}]({rel})", ""]
    return "\n".join(out)


def write_results_page(out: Path, data: dict, rows: list[Comparison] | None = None,
                       figures: list[tuple[str, Path]] | None = None) -> Path:
    """Write ``out/results.md`` (figures linked relative to ``out``) and ``out/results.json``, atomically;
    returns the Markdown's path."""
    out = Path(out)
    rel = []
    for title, fig in figures or []:
        fig = Path(fig)
        rel.append((title, (fig.relative_to(out) if fig.is_relative_to(out) else fig).as_posix()))
    page = out / "results.md"
    write_atomic(out / "results.json", lambda tmp: tmp.write_text(json.dumps(data, indent=2) + "\n"))
    write_atomic(page, lambda tmp: tmp.write_text(results_markdown(data, rows, rel), encoding="utf-8"))
    return page


def library_results_data(names: tuple[str, ...] | None = None) -> dict:
    """:func:`results_data` of the paper's bundled scenarios (``names``: a subset; default all) run
    through the model library (:func:`harness.paper.library.library_run`) instead of the FMU, with the modal
    rows at 100 N·m: the page's numbers in seconds, without the FMU, fmpy or figures (no wall times)."""
    from b2b_planetary import Solver

    from ..analysis import analyse
    from .library import library_run, modal_rows
    from .scenarios import STATIONARY, paper_scenarios

    scenarios = paper_scenarios()
    names = tuple(scenarios) if names is None else names
    solver = Solver()
    analysed = {n: analyse(scenarios[n], library_run(scenarios[n], solver)) for n in names}
    stationary = {load: analysed[n] for load, n in STATIONARY.items() if n in analysed}
    return results_data(stationary=stationary, variable=analysed.get("variable-load"), run_up=analysed.get("run-up"),
                        modal=modal_rows(100.0),
                        source="harness.paper.results_page.library_results_data (model library)")

"""The main job: run every bundled scenario through the FMU, redraw the paper's figures from the
results and write ``<out>/report.md`` with our numbers against the paper's.

One function per study (stiffness, stationary loads, variable load, run-up, modes) draws its figures
and makes its rows of the comparison; :func:`make_report` puts them together. Each run is analysed once,
in the process that ran it; the report takes that analysis (:class:`harness.results.RunResult`)."""

from __future__ import annotations

import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import signal as sig
from ..analysis import CaseAnalysis
from ..fmu.archive import fmu_mesh_law, resolve_fmu
from ..fmu.runner import run_scenarios
from ..progress import Progress, ltca_note
from ..results import RunResult, load_run
from ..scenario import Scenario, bundled_scenarios, load_scenario
from . import figures
from . import values as pv
from .library import modal_rows, stiffness_harmonics, stiffness_over_time, stiffness_summary
from .report import (
    Comparison,
    modal_markdown,
    modes_rows,
    run_up_rows,
    stationary_rows,
    stiffness_rows,
    variable_load_rows,
    write_report,
)
from .results_page import results_data, write_results_page

__all__ = ["Study", "paper_scenarios", "paper_job", "make_report", "stiffness_study", "stationary_study",
           "variable_load_study", "run_up_study", "modes_study"]

STATIONARY = {load: f"stationary-{load:.0f}" for load in pv.LOADS_NM}
MESHES = ("sun-planet", "ring-planet")


@dataclass
class Study:
    """What one study adds to the report: figures (title, path), comparison rows, notes, a Markdown section,
    and data for the results page (:mod:`harness.paper.results_page`)."""

    figures: list[tuple[str, Path]] = field(default_factory=list)
    rows: list[Comparison] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    markdown: str | None = None
    data: dict = field(default_factory=dict)


def paper_scenarios() -> dict[str, Scenario]:
    """The bundled scenarios, by name (input ranges are checked against the FMU's, once, when they run)."""
    return {name: load_scenario(p, limits=None) for name, p in bundled_scenarios().items()}


def paper_job(
    out: Path, *, jobs: int = 2, fmu: Path | None = None, build: bool = True, tables: str | None = None,
    fmi_version: int = 2,
) -> Path:
    """Run everything (through the FMI ``fmi_version`` FMU: 2 or 3) and write the report; returns its path."""
    start = wallclock.perf_counter()
    out = Path(out)
    scenarios = paper_scenarios()
    ltca_note()  # the modes study (and a build of the FMU) need the paper rig's tables: say so on a first run
    fmu_path = resolve_fmu(fmu, build=build, tables=tables, fmi_version=fmi_version)
    print(f"running {len(scenarios)} scenarios through {fmu_path} with {jobs} job(s) ...", flush=True)
    since = wallclock.time()
    # The worker processes draw their own bars on a terminal; redirected, a line every 10 s counts the
    # scenarios whose summary this run has written.
    with Progress(len(scenarios), "paper", "scenarios", poll=lambda: _written_since(out, scenarios, since),
                  bar=False):
        results = run_scenarios(list(scenarios.values()), fmu_path, out, jobs=jobs, keep_columns=True)
    return make_report(out, scenarios, {r.name: r for r in results}, started=start,
                       stiffness_from=fmu_path)


def _written_since(out: Path, names, since: float) -> int:
    """How many of the scenarios ``names`` have a JSON summary in ``out`` written at or after ``since`` (epoch s)."""
    count = 0
    for name in names:
        try:
            count += (out / f"{name}.json").stat().st_mtime >= since - 1.0
        except OSError:
            pass
    return count


def stiffness_study(figdir: Path, fmu: Path | None = None) -> Study:
    """Figs. 5-6 and 9-10 (mesh stiffness of the test-set planets, at 100 N·m and over the loads), the
    stiffness ranges and harmonics: from the mesh table ``fmu`` ships (the FMU that ran), or, when None,
    from the library's contact analysis."""
    law = fmu_mesh_law(fmu, "the stiffness figures") if fmu is not None else None
    source = f"the mesh table of {Path(fmu).name}" if fmu is not None else "library LTCA (b2b_planetary.mesh_stiffness)"
    panels = [(f"{m.capitalize()} meshes, test set, 100 N·m", stiffness_over_time(m, 100.0, mesh_law=law))
              for m in MESHES]
    label = {"sun-planet": "Sun-Planet1", "ring-planet": "Ring-Planet1"}
    load_panels = [
        (f"{m.capitalize()} 1, test set",
         {f"{load:g} N·m": stiffness_over_time(m, load, planets=(1,), t_end=0.01, mesh_law=law)[label[m]]
          for load in pv.LOADS_NM})
        for m in MESHES
    ]
    harmonics = {load: {m: stiffness_harmonics(m, load, law) for m in MESHES} for load in pv.LOADS_NM}
    study = Study(rows=stiffness_rows(stiffness_summary(100.0, law), harmonics))
    if fmu is None:
        study.notes.append("Stiffness figures and rows from the library's contact analysis: the FMU that ran "
                           "was not at hand.")
    study.figures.append(("Figs. 5–6: mesh stiffness of the three test-set planets, 100 N·m, 1500 rpm",
                          figures.stiffness_curves(panels, figdir / "fig5_6_stiffness_planets.png",
                                                   suptitle=f"Mesh stiffness, 1500 rpm ({source})",
                                                   paper_ranges=[pv.STIFFNESS_RANGE_SUN_PLANET,
                                                                 pv.STIFFNESS_RANGE_RING_PLANET])))
    study.figures.append(("Figs. 9–10: planet-1 mesh stiffness for the five loads",
                          figures.stiffness_curves(load_panels, figdir / "fig9_10_stiffness_loads.png",
                                                   suptitle=f"Mesh stiffness of planet 1 against load, 1500 rpm "
                                                            f"({source})")))
    return study


def stationary_study(stationary: dict[float, CaseAnalysis], figdir: Path) -> Study:
    """Figs. 7, 8 (100 N·m) and 11 (the five loads) from the stationary runs, keyed by arm torque (N·m)."""
    study = Study(rows=stationary_rows(stationary))
    base = stationary.get(100.0)
    if base is not None:
        seg = base.segment
        n_tc = int(round(1.0 / base.fc / (base.time[1] - base.time[0])))
        study.figures.append(("Fig. 7: test-ring acceleration over one carrier period, 100 N·m",
                              figures.ring_accel_period(base.time[seg][:n_tc], base.accel[seg][:n_tc], base.fc,
                                                        figdir / "fig7_ring_accel.png",
                                                        title="Test-ring acceleration, 100 N·m, 1500 rpm (Fig. 7)")))
        study.figures.append(("Fig. 8: spectrum at 100 N·m with the paper's zooms",
                              figures.spectrum_zooms(base.spectrum, base.families, figdir / "fig8_spectrum.png",
                                                     title="Test-ring acceleration spectrum, 100 N·m, 1500 rpm "
                                                           "(Fig. 8)")))
    if len(stationary) >= 2:
        loads, freq, amp = sig.waterfall({k: a.spectrum for k, a in stationary.items()}, f_max=2500.0)
        fm = next(iter(stationary.values())).fm
        study.figures.append(("Fig. 11: spectra for the five loads",
                              figures.load_waterfall(loads, freq, amp, fm, figdir / "fig11_waterfall.png")))
    return study


def variable_load_study(scenario: Scenario, run: RunResult, stationary: dict[float, CaseAnalysis],
                        figdir: Path) -> Study:
    """Figs. 12-14 from the variable-load run: its torque, the sun–planet 1 stiffness the FMU reports, its
    spectrum; compared with the stationary runs' 2×/1× ratios."""
    variable = run.analysis
    study = Study(rows=variable_load_rows(variable, stationary))
    tt = np.linspace(0, scenario.duration, 1001)
    study.figures.append((
        "Fig. 12: the arm torque of the variable-load run (shape chosen, see the scenario file)",
        figures.torque_profile(tt, scenario.torque.at(tt), figdir / "fig12_torque.png",
                               note="raised cosine 100 → 750 → 100 N·m: the paper's curve is lost, "
                               "only its axes (0–5 s, 0–800 N·m) survive")))
    key = "mesh_stiffness_test_sun_planet1"
    columns = run.columns or {}
    if key in columns:
        study.figures.append(("Fig. 13: sun–planet 1 mesh stiffness through the variable-load run (FMU output)",
                              figures.stiffness_variable_load(columns["time"], columns[key],
                                                              figdir / "fig13_stiffness_variable.png")))
    else:
        study.notes.append(f"Fig. 13 not drawn: the FMU has no output `{key}`.")
    study.figures.append(("Fig. 14: spectrum of the variable-load run",
                          figures.variable_load_spectrum(variable.spectrum, variable.fm,
                                                         figdir / "fig14_spectrum_variable.png")))
    return study


def run_up_study(scenario: Scenario, run_up: CaseAnalysis, figdir: Path) -> Study:
    """The run-up 600 → 1500 rpm (beyond the paper): spectrogram and order-tracked spectrum."""
    seg = run_up.segment
    t = run_up.time[seg]
    fig = figures.run_up_orders(t, run_up.accel[seg], scenario.speed_rpm.at(t), run_up.spectrum, run_up.families,
                                figdir / "run_up_orders.png")
    return Study(figures=[("Run-up 600 → 1500 rpm (beyond the paper): spectrogram and order-tracked spectrum",
                           fig)], rows=run_up_rows(run_up))


def modes_study(arm_torque: float = 100.0) -> Study:
    """The modal table at ``arm_torque`` (N·m) and its rows: the rigid-body mode, the repeated planet modes."""
    modal = modal_rows(arm_torque)
    return Study(rows=modes_rows(modal), markdown=modal_markdown(modal, arm_torque), data={"modal": modal})


def make_report(out: Path, scenarios: dict[str, Scenario], runs: dict[str, RunResult] | None = None, *,
                started: float | None = None, stiffness_from: Path | None = None) -> Path:
    """Draw the figures into ``out/figures`` and write ``out/report.md`` from ``runs`` (by scenario name; None:
    the results on disk in ``out``, analysed from their CSVs), and the documentation's results page
    ``out/results.md`` (+ ``results.json``) from the same analyses. ``stiffness_from``: the FMU whose mesh
    table the stiffness study shows (None: the library's contact analysis)."""
    out = Path(out)
    figdir = out / "figures"
    start = started if started is not None else wallclock.perf_counter()
    if runs is None:
        runs = {name: r for name, s in scenarios.items() if (r := load_run(out, s)) is not None}
    analysed = {name: r.analysis for name, r in runs.items() if r.analysis is not None}
    stationary = {load: analysed[name] for load, name in STATIONARY.items() if name in analysed}
    ltca_note()  # the modes study needs the paper rig's tables (and the stiffness study without an FMU)
    todo = {"stiffness": lambda: stiffness_study(figdir, stiffness_from),
            "stationary": lambda: stationary_study(stationary, figdir)}
    if "variable-load" in analysed:
        todo["variable"] = lambda: variable_load_study(scenarios["variable-load"], runs["variable-load"], stationary,
                                                       figdir)
    if "run-up" in analysed:
        todo["run-up"] = lambda: run_up_study(scenarios["run-up"], analysed["run-up"], figdir)
    todo["modes"] = modes_study
    studies = {}
    with Progress(len(todo), "report", "studies") as progress:
        for key, study in todo.items():
            studies[key] = study()
            progress.update()
    figs = [f for s in studies.values() for f in s.figures]
    row_order = ("stationary", "variable", "run-up", "stiffness", "modes")  # the report's table, as before
    rows = [r for key in row_order if key in studies for r in studies[key].rows]
    notes = [n for s in studies.values() for n in s.notes]
    missing = [n for n in scenarios if n not in runs]
    if missing:
        notes.append(f"Scenarios without results: {', '.join(missing)}.")
    summaries = [runs[n].summary for n in scenarios if n in runs]
    wall_time = wallclock.perf_counter() - start
    report = write_report(out / "report.md", rows=rows, figures=figs, runs=summaries,
                          modal_md=studies["modes"].markdown, notes=notes, wall_time=wall_time)
    fmu = next((Path(s["fmu"]) for s in summaries if s.get("fmu")), stiffness_from)
    data = results_data(stationary=stationary, variable=analysed.get("variable-load"), run_up=analysed.get("run-up"),
                        modal=studies["modes"].data["modal"], runs=summaries,
                        wall_time=wall_time if started is not None else None, fmu=fmu)
    page = write_results_page(out, data, rows, figs)
    print(f"report: {report}")
    print(f"results page: {page} (the documentation's Results page: mkdocs build)")
    return report

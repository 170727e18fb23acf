"""The main job: run every bundled scenario through the FMU, redraw the paper's figures from the
results and write ``<out>/report.md`` with our numbers against the paper's.

One function per study (stiffness, stationary loads, variable load, run-up, modes) draws its figures
and makes its rows of the comparison; :func:`make_report` puts them together. Each run is analysed once,
in the process that ran it; the report takes that analysis (:class:`harness.results.RunResult`).

Layer: jobs (the paper job). Uses: base (analysis, errors, progress, results, scenario, signal), fmu (archive,
runner), paper (amplitude, figures, identify_report, library, models, report, results_page, scenarios, values);
b2b_planetary (public API, design, modes); numpy.
"""

from __future__ import annotations

import time as wallclock
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import signal as sig
from ..analysis import CaseAnalysis
from ..errors import HarnessError
from ..fmu.archive import fmu_mesh_law, gearbox_fmu_path, resolve_fmu
from ..fmu.runner import load_run, run_scenarios
from ..progress import Progress, ltca_note
from ..results import RunResult
from ..scenario import Scenario
from . import figures
from . import models as pm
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
from .scenarios import STATIONARY, paper_scenarios

__all__ = ["Study", "paper_scenarios", "paper_job", "make_report", "stiffness_study", "stationary_study",
           "variable_load_study", "run_up_study", "modes_study", "models_study", "DEFAULT_MODELS", "MODEL_DIRS",
           "COMPARED_SCENARIOS", "load_model_runs"]

MESHES = ("sun-planet", "ring-planet")
#: The models ``python -m harness paper`` runs without ``--models``: both, so that the report holds the section
#: comparing them (issue 19). On the 2-core development machine (LTCA tables, FMUs built, load average ~1.1) the
#: lateral–torsional runs, read every 2e-5 s (MODEL_OUTPUT_STEP), take the job from 19 s to 58 s; read every
#: 1e-4 s they took it from 15–18 s to 27–34 s. ``--models torsional`` leaves them out.
DEFAULT_MODELS = ("torsional", "lateral-torsional")
#: Where each model's runs go, under the job's output folder (the torsional model's: the folder itself).
MODEL_DIRS = {"torsional": ".", "lateral-torsional": "lateral-torsional"}
#: The scenarios the models' comparison uses: the stationary loads and the variable load (not the run-up).
COMPARED_SCENARIOS = (*STATIONARY.values(), "variable-load")
#: The output step (s) each model's runs are read at (None: the scenario's) and the FMU parameters their
#: reading adds: the lateral–torsional housing outputs carry ~10 kHz content that a 1e-4 s sample folds onto
#: the test ring's weak 1×fm lines (docs/lateral-torsional.md, "Sample the housing outputs finely"); read every
#: 1e-4 s through the FMU's "mean" output filter (docs/runtime.md, "The output filter") it no longer folds, and
#: the lines come out as the 2e-5 s sample's times the box-car's gain (0.998 at 1×fm, 0.985 at 3×fm), in a
#: fifth of the rows (the job's output: 513 MB of CSV before, 2e-5 s samples).
MODEL_OUTPUT_STEP = {"torsional": None, "lateral-torsional": 1e-4}
MODEL_PARAMETERS = {"torsional": {}, "lateral-torsional": {"output_filter": 1.0}}


def model_scenario(scenario: Scenario, model: str) -> Scenario:
    """``scenario`` as ``model``'s runs read it (:data:`MODEL_OUTPUT_STEP`, :data:`MODEL_PARAMETERS`)."""
    step, params = MODEL_OUTPUT_STEP.get(model), MODEL_PARAMETERS.get(model) or {}
    if step is None and not params:
        return scenario
    return replace(scenario, output_step=scenario.output_step if step is None else step,
                   parameters={**scenario.parameters, **params})


@dataclass
class Study:
    """What one study adds to the report: figures (title, path), comparison rows, notes, a Markdown section,
    and data for the results page (:mod:`harness.paper.results_page`)."""

    figures: list[tuple[str, Path]] = field(default_factory=list)
    rows: list[Comparison] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    markdown: str | None = None
    data: dict = field(default_factory=dict)


def paper_job(
    out: Path, *, jobs: int = 2, fmu: Path | None = None, build: bool = True, tables: str | None = None,
    fmi_version: int = 2, models: tuple[str, ...] = DEFAULT_MODELS, build_torsional: bool | None = None,
) -> Path:
    """Run everything (through the FMI ``fmi_version`` FMU: 2 or 3) and write the report; returns its path.
    ``build``: build the FMUs when missing or stale; ``build_torsional``: the same for ``fmu`` alone (None: as
    ``build``; the command line never builds an FMU at a path the user typed unless asked).

    ``models``: "torsional" (the paper's model, always run: the report is about it) and optionally
    "lateral-torsional": then the scenarios of :data:`COMPARED_SCENARIOS` also run through the FMU of
    :data:`harness.paper.models.LT_GEARBOX` (next to ``fmu``, named after the file, built when missing or
    stale), into ``out/lateral-torsional/``, and the report gets the section comparing the two models."""
    start = wallclock.perf_counter()
    out = Path(out)
    models = _checked_models(models)
    scenarios = paper_scenarios()
    ltca_note()  # the modes study (and a build of the FMU) need the paper rig's tables: say so on a first run
    fmu_path = resolve_fmu(fmu, build=build if build_torsional is None else build_torsional, tables=tables,
                           fmi_version=fmi_version)
    fmus = {"torsional": fmu_path}
    if "lateral-torsional" in models:  # built (when stale) before any run: a failed build fails the job early
        try:
            fmus["lateral-torsional"] = resolve_fmu(gearbox_fmu_path(pm.LT_GEARBOX, fmu_path, fmi_version),
                                                    build=build, tables=tables, gearbox=pm.LT_GEARBOX,
                                                    fmi_version=fmi_version)
        except HarnessError as exc:
            raise HarnessError(f"{exc} (the lateral-torsional model's FMU; --models torsional runs without it)"
                               ) from None
    model_runs: dict[str, dict[str, RunResult]] = {}
    for model in models:
        todo = scenarios if model == "torsional" else {n: model_scenario(scenarios[n], model)
                                                        for n in COMPARED_SCENARIOS}
        where = out / MODEL_DIRS[model]
        label = "" if model == "torsional" else f" ({model} model, into {where})"
        print(f"running {len(todo)} scenarios through {fmus[model]} with {jobs} job(s){label} ...", flush=True)
        since = wallclock.time()
        # The worker processes draw their own bars on a terminal; redirected, a line every 10 s counts the
        # scenarios whose summary this run has written.
        with Progress(len(todo), "paper" if model == "torsional" else model, "scenarios",
                      poll=lambda w=where, t=todo, s=since: _written_since(w, t, s), bar=False):
            results = run_scenarios(list(todo.values()), fmus[model], where, jobs=jobs, keep_columns=True,
                                    compress=True)
        model_runs[model] = {r.name: r for r in results}
    return make_report(out, scenarios, model_runs["torsional"], started=start, stiffness_from=fmu_path,
                       model_runs={m: r for m, r in model_runs.items() if m != "torsional"}, model_fmus=fmus)


def _checked_models(models) -> tuple[str, ...]:
    """``models`` in :data:`harness.paper.models.MODELS` order, each known, "torsional" among them."""
    models = tuple(models)
    unknown = [m for m in models if m not in pm.MODELS]
    if unknown or "torsional" not in models:
        from ..scenario import ScenarioError

        why = f"unknown model(s) {', '.join(unknown)}" if unknown else "'torsional' missing"
        raise ScenarioError(f"--models: {why}; give torsional or torsional,lateral-torsional")
    return tuple(m for m in pm.MODELS if m in models)


def load_model_runs(out: Path, scenarios: dict[str, Scenario]) -> dict[str, dict[str, RunResult]]:
    """The other models' runs on disk under ``out`` (``out/lateral-torsional/``, :data:`MODEL_DIRS`), by model
    and scenario name: those of :data:`COMPARED_SCENARIOS` that are there (a model with none is left out)."""
    found = {}
    for model, sub in MODEL_DIRS.items():
        if model == "torsional" or not (Path(out) / sub).is_dir():
            continue
        runs = {n: r for n in COMPARED_SCENARIOS if n in scenarios
                and (r := load_run(Path(out) / sub, model_scenario(scenarios[n], model))) is not None}
        if runs:
            found[model] = runs
    return found


def _fmu_of(runs: dict[str, RunResult]) -> Path | None:
    """The FMU the summaries of ``runs`` name (the first that names one), or None."""
    return next((Path(r.summary["fmu"]) for r in runs.values() if (r.summary or {}).get("fmu")), None)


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


def identification_study(stationary: dict[float, CaseAnalysis], out: Path | None = None) -> Study:
    """The sections "Calibration and predictions" (which of the paper's figures chose the gear design, which
    are predictions; the spread of the predictions when ``out/identify`` holds a run of ``python -m harness
    identify``) and "Amplitude against load" (the static transmission error, :mod:`harness.paper.amplitude`)."""
    from b2b_planetary import DEFAULT_RIG
    from b2b_planetary.design import gear_design as gd

    from .amplitude import amplitude_markdown

    targets = gd.IDENTIFICATION_TARGETS
    lines = ["## Calibration and predictions", "",
             "The gear design (not in the paper) is identified by `python -m harness identify` "
             "(docs/model.md §1). What it was held to, and nothing else:", "",
             "| role | what | source |", "|---|---|---|"]
    lines += [f"| {'constraint' if t.kind == 'stiffness' else 'calibration'} | {t.text} | {t.source} |"
              for t in targets]
    lines += ["", "Predictions, nothing fitted to them: Fig. 11 (the spectra at 300–900 N·m and the move of the "
              "spectral weight from 1×fm to 2×fm), Fig. 14 (the variable load), the run-up, Fig. 7's peak.", ""]
    study = Study()
    lines += _spread_lines(out / "identify" if out is not None else None, study)
    lines_1x = {load: next((f.largest.amp for f in a.families if f.harmonic == 1), float("nan"))
                for load, a in stationary.items()}
    study.markdown = "\n".join(lines) + "\n" + amplitude_markdown(DEFAULT_RIG, lines_1x)
    return study


def _spread_lines(folder: Path | None, study: Study) -> list[str]:
    """The spread of the predicted 2×/1× over the identification's best-ranked designs, from its spread.csv."""
    import csv

    from .identify_report import spread_table

    table = folder / "spread.csv" if folder is not None else None
    if table is None or not table.is_file():
        return ["The spread of these predictions over the designs the paper's account allows: run "
                "`python -m harness identify --out OUT/identify` (5–10 min) and this report shows it.", ""]
    with table.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = [f"The spread of the predictions (`{folder.name}/{table.name}`): the 2×/1× ratio against load of the "
           "identification's best-ranked designs.", ""] + spread_table(rows)
    if (folder / "spread.png").is_file():
        study.figures.append(("The spread: predicted 2×/1× against load of the identification's best-ranked "
                              "designs, the default highlighted", folder / "spread.png"))
    return out + [""]


def models_study(stationary: dict[float, CaseAnalysis], variable: CaseAnalysis | None,
                 model_runs: dict[str, dict[str, RunResult]], fmus: dict[str, Path | None]) -> Study:
    """The section "Torsional and lateral–torsional models": the torsional runs' analyses (``stationary`` keyed
    by arm torque, ``variable``) beside each other model's runs (``model_runs``: by model, by scenario name), the
    quantities of :mod:`harness.paper.models`, each model's modes from the mesh table of the FMU that ran
    (``fmus``: by model; None or missing: the library's default mesh law, said in a note)."""
    from b2b_planetary import default_mesh_law

    analyses = {"torsional": (stationary, variable)}
    for model, runs in model_runs.items():
        done = {n: r.analysis for n, r in runs.items() if r.analysis is not None}
        analyses[model] = ({load: done[n] for load, n in STATIONARY.items() if n in done}, done.get("variable-load"))
    numbers, notes, rigs, laws = {}, [], {}, {}
    for model, (stat, var) in analyses.items():
        rigs[model] = pm.model_rig(model)
        fmu = fmus.get(model)
        if fmu is not None and Path(fmu).exists():
            laws[model] = fmu_mesh_law(Path(fmu), f"the {model} model's modes")
        else:
            laws[model] = default_mesh_law(rigs[model])
            notes.append(f"{pm.MODEL_TITLES[model].capitalize()} modes from the library's default mesh law: the FMU "
                         "that ran was not at hand.")
        numbers[model] = pm.model_numbers(stat, var, pm.mode_rows(model, rigs[model], laws[model], 100.0))
        numbers[model]["fmu"] = Path(fmu).name if fmu is not None else None
        filters = {(r.summary.get("parameters") or {}).get("output_filter", 0.0)
                   for r in model_runs.get(model, {}).values()}
        numbers[model]["output_filter"] = "mean" if filters == {1.0} else "sample"
        if model == "lateral-torsional":
            from b2b_planetary.modes.modal import torsional_limit

            f = torsional_limit(rigs[model], laws[model], 100.0)
            numbers[model]["torsional_limit_hz"] = [float(x) for x in f if x < pm.F_MAX_HZ]
    md = _models_markdown(numbers, rigs)
    return Study(markdown=md, notes=notes, data={"models": numbers})


def _bearings_text(rig) -> str:
    """The lateral–torsional rig's bearing stiffnesses (N/m) and damping ratios, in words."""
    parts = [("sun", "sun"), ("carrier", "carrier"), ("planet pins", "planet"), ("reaction ring", "ring"),
             ("clamped test ring", "ring_clamped")]
    k = ", ".join(f"{name} {getattr(rig, 'k_bearing_' + key):.3g}" for name, key in parts)
    zetas = sorted({getattr(rig, "zeta_bearing_" + key) for _, key in parts})
    return f"{k} N/m; bearing damping ratio {', '.join(f'{z:g}' for z in zetas)}"


def _output_step_text(numbers: dict) -> str:
    """The output step the runs behind ``numbers`` read ("1e-4 s"; :func:`harness.paper.models.model_numbers`)."""
    step = numbers.get("output_step_s")
    return f"{step:.0e} s".replace("e-0", "e-") if step else "output step"


def _aliasing_text(numbers: dict) -> str:
    """What the reading step of a lateral–torsional run means for its weak test-ring lines."""
    step = numbers.get("output_step_s")
    if numbers.get("output_filter") == "mean":
        return (f"Its outputs are read every {_output_step_text(numbers)} through the FMU's \"mean\" output filter "
                "(each acceleration averaged over the communication step, docs/runtime.md, \"The output filter\"): "
                "the housing outputs' ~10 kHz content, which a sample at that step folds onto the test ring's weak "
                "lines near 1×fm, sits at the box-car's nulls and does not fold; the lines carry the box-car's gain "
                "(0.998 at 1×fm, 0.993 at 2×fm).")
    if step is not None and step <= 2e-5 * (1 + 1e-9):
        return ("Its outputs are read at every internal step (2e-5 s): the housing outputs' ~10 kHz content, which a "
                "1e-4 s reading folds onto the test ring's weak lines near 1×fm (docs/lateral-torsional.md, \"Sample "
                "the housing outputs finely\"), stays where it is.")
    return ("Its test-ring lines near 1×fm are weak enough that the housing output's ~10 kHz content, read every "
            f"{_output_step_text(numbers)}, folds onto them (docs/lateral-torsional.md, \"Sample the housing outputs "
            "finely\"): its 1×/2×fm lines and ratios here carry that aliasing, which can raise or lower them; "
            "`benchmarks/model_comparison.py` gives them read every 2e-5 s as well.")


def _lowest_elastic(numbers: dict) -> float:
    """The lowest natural frequency above 1 Hz of a model's modes (:func:`harness.paper.models.mode_rows`)."""
    return next((m["frequency_hz"] for m in numbers.get("modes") or [] if m["frequency_hz"] >= 1.0), float("nan"))


def _models_markdown(numbers: dict[str, dict], rigs: dict) -> str:
    """The report's section comparing the models: what ran, the side-by-side table, what it says."""
    lt = rigs.get("lateral-torsional")
    t = rigs["torsional"]
    lines = ["## Torsional and lateral–torsional models", ""]
    lines.append(
        f"The paper's model is torsional: every number above comes from it (`{numbers['torsional']['fmu']}`). "
        + ("" if lt is None else
           "The lateral–torsional model (Lin & Parker 1999: every member also translates on its bearings) ran the "
           f"same stationary and variable-load scenarios through `{numbers['lateral-torsional']['fmu']}`, built from "
           f"`gearboxes/{pm.LT_GEARBOX.name}` — the paper's rig, masses and Rayleigh damping "
           f"(β = {lt.rayleigh_stiffness:g} s, α = {lt.rayleigh_mass:g} 1/s), bearings and pins chosen (the paper "
           f"gives none): {_bearings_text(lt)}. Its CSVs are in `lateral-torsional/`. In it `test_ring_accel` is the "
           "housing's fixed-frame tangential acceleration at the sensor angle (no modelling window); in the "
           "torsional model it is the planets' ring-mesh force fluctuations seen through the sensor's window "
           "(`b2b_planetary.solvers.sensors`). ")
        + f"The torsional runs have β = {t.rayleigh_stiffness:g} s, α = {t.rayleigh_mass:g} 1/s, no mesh dashpots.")
    lines += ["", f"Lines: the largest within ±{pm.HALF_WIDTH} carrier orders of 1×fm and 2×fm (orders "
              f"{65 - pm.HALF_WIDTH}–{65 + pm.HALF_WIDTH}, {130 - pm.HALF_WIDTH}–{130 + pm.HALF_WIDTH}), "
              "Hann window, peak amplitude. Modes: at the mean mesh stiffness under 100 N·m, from the model "
              "library on the mesh table each FMU ships — torsional `b2b_planetary.modal_analysis` (typed by "
              "kinetic energy: rotational when the planets of each set move alike, planet when the central members "
              "are still), lateral–torsional `b2b_planetary.models.lateral_torsional.modes`.", "",
              pm.comparison_markdown(numbers), ""]
    sim, exp = pv.PEAK_ACCEL_SIM[0], pv.PEAK_ACCEL_EXP
    peaks = [f"{pm.signed(numbers[m]['peak_100_Nm_m_s2'][0])} / {pm.signed(numbers[m]['peak_100_Nm_m_s2'][1])} m/s² "
             f"({pm.MODEL_TITLES[m]}, {max(abs(x) for x in numbers[m]['peak_100_Nm_m_s2']) / sim:.2f} of the paper's "
             f"simulated ±{sim:g})" for m in numbers if numbers[m].get("peak_100_Nm_m_s2")]
    if peaks:
        lines.append(f"- **Peak at 100 N·m**: {'; '.join(peaks)}; measured {pm.signed(exp[0])} / "
                     f"{pm.signed(exp[1])} m/s².")
    for m, n in numbers.items():
        if len(n["loads"]) < 2:
            continue
        first, last = n["loads"][0], n["loads"][-1]
        e = n["load_effect"]
        l1 = ", ".join(pm.amp_text(r["line_1x"]["amp_m_s2"]) for r in n["loads"])
        l2 = ", ".join(pm.amp_text(r["line_2x"]["amp_m_s2"]) for r in n["loads"])
        ratio = ", ".join(f"{r['ratio_2x_1x']:.3f}" for r in n["loads"])
        scale = "" if e["on_paper_scale"] else (f", but far below its scale: < {pm.PAPER_LINE_SCALE_M_S2:g} m/s² at "
                                                "the lightest load")
        lines.append(
            f"- **Load effect, {pm.MODEL_TITLES[m]} model: {'reproduced' if e['reproduced'] else 'not reproduced'}.** "
            f"From {first['arm_torque_Nm']:g} to {last['arm_torque_Nm']:g} N·m the 1×fm line is {l1} m/s² "
            f"({'within' if e['1x_within_paper_range'] else 'not within'} the paper's 0–4 m/s²{scale}), the 2×fm line "
            f"{l2} m/s² ({'rising' if e['2x_rises'] else 'not rising at every step'}), the ratio {ratio} "
            f"({'rising' if e['ratio_rises'] else 'not rising at every step'}); the paper's 2×fm line grows with "
            "load while its 1×fm line stays within 0–4 m/s².")
    t100 = next((r for r in numbers["torsional"]["loads"] if r["arm_torque_Nm"] == 100.0), None)
    for m, n in numbers.items():
        o100 = next((r for r in n["loads"] if r["arm_torque_Nm"] == 100.0), None)
        if m == "torsional" or o100 is None or t100 is None:
            continue
        lines.append(
            f"- **Line scale**: at 100 N·m the {pm.MODEL_TITLES[m]} model's 1×fm line is "
            f"{o100['line_1x']['amp_m_s2'] / t100['line_1x']['amp_m_s2']:.2g} of the torsional model's "
            f"({pm.amp_text(o100['line_1x']['amp_m_s2'])} against {pm.amp_text(t100['line_1x']['amp_m_s2'])} m/s²), "
            f"its 2×fm line {o100['line_2x']['amp_m_s2'] / t100['line_2x']['amp_m_s2']:.2g}. In the torsional model "
            "the planets' 1×/2×fm mesh forces cancel on the ring (docs/model.md §5), so its lines at the sensor come "
            "from the sensor's window; the lateral–torsional sensor has no window and reads the housing. "
            + _aliasing_text(n))
    limit = {m: n["torsional_limit_hz"] for m, n in numbers.items() if n.get("torsional_limit_hz")}
    for m, f in limit.items():
        elastic = ", ".join(f"{x:.1f}" for x in f if x >= 1.0)
        lines.append(f"- **Modes**: with every bearing and pin made rigid, the {pm.MODEL_TITLES[m]} model's elastic "
                     f"modes below {pm.F_MAX_HZ:g} Hz tend to {elastic} Hz "
                     "(`modal.torsional_limit`: the torsional model's with the planets' orbital inertia "
                     "on the carriers); the chosen bearings and pins bring the lowest elastic one down to "
                     f"{_lowest_elastic(numbers[m]):.1f} Hz.")
    dom = [f"{n['variable_load']['dominant_hz']:.1f} Hz, order {n['variable_load']['dominant_order']:.1f} "
           f"({pm.MODEL_TITLES[m]})" for m, n in numbers.items() if n.get("variable_load")]
    if dom:
        lines.append(f"- **Variable load**: dominant line {'; '.join(dom)}; the paper's is "
                     f"{pv.VARIABLE_LOAD_DOMINANT_HZ:g} Hz, the 2×fm sideband order 129.")
    if len(numbers) > 1 and not any(n["load_effect"]["reproduced"] for n in numbers.values()):
        lines.append("- Neither model reproduces the paper's load effect: the strict xfail of "
                     "`tests/test_load_dependence.py` stays.")
    return "\n".join(lines) + "\n"


def make_report(out: Path, scenarios: dict[str, Scenario], runs: dict[str, RunResult] | None = None, *,
                started: float | None = None, stiffness_from: Path | None = None,
                model_runs: dict[str, dict[str, RunResult]] | None = None,
                model_fmus: dict[str, Path | None] | None = None) -> Path:
    """Draw the figures into ``out/figures`` and write ``out/report.md`` from ``runs`` (by scenario name; None:
    the results on disk in ``out``, analysed from their CSVs), and the documentation's results page
    ``out/results.md`` (+ ``results.json``) from the same analyses. ``stiffness_from``: the FMU whose mesh
    table the stiffness study shows (None: the library's contact analysis). ``model_runs``: the other models'
    runs by model and scenario name (None: those on disk, :func:`load_model_runs`, when ``runs`` is None too;
    empty: no comparison of the models); ``model_fmus``: the FMU each model ran (by model; default: the one
    the runs' summaries name, and ``stiffness_from`` for the torsional model)."""
    out = Path(out)
    figdir = out / "figures"
    start = started if started is not None else wallclock.perf_counter()
    if model_runs is None:
        model_runs = load_model_runs(out, scenarios) if runs is None else {}
    if runs is None:
        runs = {name: r for name, s in scenarios.items() if (r := load_run(out, s)) is not None}
    fmus = {"torsional": stiffness_from, **{m: _fmu_of(r) for m, r in model_runs.items()}, **(model_fmus or {})}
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
    todo["identification"] = lambda: identification_study(stationary, out)
    if model_runs:
        todo["models"] = lambda: models_study(stationary, analysed.get("variable-load"), model_runs, fmus)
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
    fmu = next((Path(s["fmu"]) for s in summaries if s.get("fmu")), stiffness_from)
    for model, model_run in model_runs.items():  # the other models' runs, named by model in the runs tables
        summaries += [{**model_run[n].summary, "name": f"{n} ({pm.MODEL_TITLES[model]})"}
                      for n in scenarios if n in model_run]
    wall_time = wallclock.perf_counter() - start
    sections = [studies["identification"].markdown] + ([studies["models"].markdown] if "models" in studies else [])
    report = write_report(out / "report.md", rows=rows, figures=figs, runs=summaries,
                          modal_md=studies["modes"].markdown, notes=notes, wall_time=wall_time, sections=sections)
    data = results_data(stationary=stationary, variable=analysed.get("variable-load"), run_up=analysed.get("run-up"),
                        modal=studies["modes"].data["modal"], runs=summaries,
                        wall_time=wall_time if started is not None else None, fmu=fmu,
                        models=studies["models"].data["models"] if "models" in studies else None)
    page = write_results_page(out, data, rows, figs)
    print(f"report: {report}")
    print(f"results page: {page} (the documentation's Results page: mkdocs build)")
    return report

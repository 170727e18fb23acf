"""Run scenarios through the FMU with fmpy, as any user's script would, and write the results (and read a
written run back, analysed with its FMU's gearbox: :func:`load_run`).

For each scenario: ``<out>/<name>.csv`` (``time`` then every FMU output, one row per output step)
and ``<out>/<name>.json`` (what ran, how long it took, the key numbers). Both are written to
temporary files and renamed, so a failed run leaves no partial result. The model description is read
and every scenario checked once per job, before any run starts; each run is analysed once, and the
analysis goes back to the caller with the files (:class:`RunResult`).

The pieces live in their own modules (:mod:`harness.fmu.archive`, :mod:`harness.fmu.checks`,
:mod:`harness.fmu.slave`, :mod:`harness.results`); they are importable from here too.

Layer: fmu (the FMU plumbing). Uses: base (analysis, errors, results, scenario), fmu (archive, checks, slave);
numpy.
"""

from __future__ import annotations

import json
import multiprocessing
import time as wallclock
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ..analysis import summary_of, try_analyse
from ..errors import HarnessError
from ..results import RunResult, jsonable, load_result, write_atomic, write_run
from ..scenario import Scenario
from .archive import (
    DEFAULT_FMU,
    REPO_ROOT,
    ensure_fmu,
    fmu_build_info,
    fmu_fixed_member,
    fmu_gearbox,
    fmu_is_stale,
    resolve_fmu,
    stale_reason,
)
from .checks import (
    CONTRACT_OUTPUTS,
    check_parameters,
    check_scenarios,
    fmu_ranges,
    model_description,
    output_names,
    read_limits,
    scenario_problems,
)
from .slave import close_slave, drive, input_table, message_collector, open_slave, progress_callback, simulate

__all__ = [
    "HarnessError",
    "RunResult",
    "REPO_ROOT",
    "DEFAULT_FMU",
    "CONTRACT_OUTPUTS",
    "fmu_build_info",
    "stale_reason",
    "fmu_is_stale",
    "ensure_fmu",
    "resolve_fmu",
    "read_limits",
    "input_table",
    "open_slave",
    "close_slave",
    "drive",
    "run_scenario",
    "run_scenarios",
    "load_result",
    "load_run",
    "model_description",
    "output_names",
    "check_parameters",
    "scenario_problems",
    "message_collector",
    "write_atomic",
    "jsonable",
]


def _checked_run(scenario: Scenario, result: np.ndarray, names: list[str], problems: list[str]) -> None:
    """HarnessError when the FMU stopped early or gave non-finite values (fmpy may return normally)."""
    if result.size != scenario.n_steps + 1:
        t_end = float(result["time"][-1]) if result.size else 0.0
        said = f": {problems[-1]}" if problems else ""
        raise HarnessError(
            f"scenario '{scenario.name}': the FMU stopped at t = {t_end:g} s of {scenario.duration:g} s{said}"
        )
    bad = [n for n in names if not np.all(np.isfinite(result[n]))]
    if bad:
        raise HarnessError(f"scenario '{scenario.name}': non-finite values in output(s) {', '.join(bad[:5])}")


def run_scenario(
    scenario: Scenario,
    fmu: Path,
    out_dir: Path,
    *,
    progress: bool = True,
    position: int = 0,
    md=None,
    check: bool = True,
    keep_columns: bool = False,
    compress: bool = False,
) -> RunResult:
    """Simulate ``scenario`` through ``fmu`` with fmpy; write CSV and JSON summary; analyse it once.

    ``md``: the FMU's model description when the caller has read it; ``check`` False: the caller has checked
    the scenario (:func:`run_scenarios`). ``keep_columns``: hand the outputs back at full precision."""
    fmu, out_dir = Path(fmu), Path(out_dir)
    md = md if md is not None else model_description(fmu)
    if check:
        check_scenarios([scenario], fmu_ranges(fmu, md))
    names = output_names(md)
    out_dir.mkdir(parents=True, exist_ok=True)
    callback, bar = progress_callback(scenario, progress, position)
    problems, logger = message_collector()
    start = wallclock.perf_counter()
    try:
        result = simulate(scenario, fmu, md, names, callback, logger)
    except Exception as exc:  # the FMU or fmpy failing: one line, no partial result
        said = f" (FMU: {problems[-1]})" if problems else ""
        raise HarnessError(f"scenario '{scenario.name}': simulation failed: {exc}{said}") from None
    finally:
        if bar is not None:
            bar.close()
    wall = wallclock.perf_counter() - start
    _checked_run(scenario, result, names, problems)
    columns = {n: result[n] for n in ("time", *names)}
    analysis, why = try_analyse(scenario, columns, fmu_gearbox(fmu), fmu_fixed_member(fmu))
    summary = {
        "name": scenario.name,
        "description": scenario.description,
        "scenario_file": scenario.source,
        "fmu": str(fmu),
        "duration_s": scenario.duration,
        "output_step_s": scenario.output_step,
        "rows": int(result.size),
        "columns": ["time", *names],
        "wall_time_s": round(wall, 3),
        "realtime_factor": round(scenario.duration / wall, 3) if wall > 0 else None,
        "parameters": scenario.parameters,
        "analysis": summary_of(analysis) if analysis is not None else {"skipped": why},
    }
    csv_name = f"{scenario.name}.csv.gz" if compress else f"{scenario.name}.csv"  # gzip: the paper job's
    csv_path, json_path = out_dir / csv_name, out_dir / f"{scenario.name}.json"
    write_run(csv_path, json_path, result, names, summary)
    return RunResult(scenario.name, csv_path, json_path, wall, jsonable(summary), analysis,
                     columns if keep_columns else None)


def _run_one(args: tuple) -> RunResult:
    scenario, fmu, out_dir, progress, position, md, keep_columns, compress = args
    return run_scenario(scenario, fmu, out_dir, progress=progress, position=position, md=md, check=False,
                        keep_columns=keep_columns, compress=compress)


def run_scenarios(
    scenarios: list[Scenario], fmu: Path, out_dir: Path, *, jobs: int = 1, progress: bool = True,
    keep_columns: bool = False, compress: bool = False,
) -> list[RunResult]:
    """Run several scenarios, ``jobs`` at a time in separate processes (longest first). The model
    description is read once and every scenario checked against it before any run starts. ``compress``:
    each CSV gzip-compressed, ``<name>.csv.gz``."""
    md = model_description(Path(fmu))
    check_scenarios(scenarios, fmu_ranges(fmu, md))
    order = sorted(range(len(scenarios)), key=lambda i: -scenarios[i].duration)
    if jobs <= 1 or len(scenarios) == 1:
        return [_run_one((s, fmu, out_dir, progress, 0, md, keep_columns, compress)) for s in scenarios]
    results: dict[int, RunResult] = {}
    # spawn: each worker loads the FMU in a fresh interpreter (no forked FMU or numba state).
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = {
            i: pool.submit(_run_one, (scenarios[i], fmu, out_dir, progress, slot % jobs, md, keep_columns, compress))
            for slot, i in enumerate(order)
        }
        try:
            for i, fut in futures.items():
                results[i] = fut.result()
        except BaseException:
            # One failed: do not start the ones still queued (the report needs them all anyway).
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return [results[i] for i in range(len(scenarios))]


def load_run(out: Path, scenario: Scenario) -> RunResult | None:
    """The run of ``scenario`` as written in ``out`` (None when its CSV or JSON is missing), analysed from
    the CSV: for redrawing a report from results on disk."""
    csv_path, json_path = Path(out) / f"{scenario.name}.csv", Path(out) / f"{scenario.name}.json"
    if not csv_path.exists():
        csv_path = csv_path.with_name(csv_path.name + ".gz")
    if not (csv_path.exists() and json_path.exists()):
        return None
    columns = load_result(csv_path)
    summary = json.loads(json_path.read_text())
    fmu = Path(summary["fmu"]) if summary.get("fmu") else None
    gearbox = fmu_gearbox(fmu) if fmu is not None else None
    fixed = fmu_fixed_member(fmu) if fmu is not None else "ring"
    return RunResult(scenario.name, csv_path, json_path, float(summary.get("wall_time_s", 0.0)), summary,
                     try_analyse(scenario, columns, gearbox, fixed)[0], columns)

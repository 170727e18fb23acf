"""Reference runs of sweep points for tests/test_sweep.py and benchmarks/bench_sweep.py: the points
without Dask, as a user's script would run them (not part of the harness's API)."""

from __future__ import annotations

from pathlib import Path

from harness.fmu.runner import close_slave, drive, message_collector, model_description, open_slave, output_names
from harness.sweep.point import register_fmu, release_fmu, run_point, summarize_point, wanted_outputs
from harness.sweep.spec import SweepPoint


def run_points_plain(points: list[SweepPoint], fmus: dict[Path, str]) -> list[dict]:
    """The points one after another in this process, on the same cached slaves as a worker (no Dask,
    fmi2Reset between points): the baseline of the per-point overhead."""
    for path, sha in fmus.items():
        register_fmu(sha, path)
    try:
        return [run_point(p)[0] for p in points]
    finally:
        for sha in fmus.values():
            release_fmu(sha)


def reference_point(point: SweepPoint, fmu: Path) -> dict:
    """One point the way ``python -m harness run`` runs a scenario: a fresh FMU instance of its own
    (harness.fmu.runner), no cache, no reset; the summary columns (or ``{"status": "failed", "message"}``)."""
    md = model_description(Path(fmu))
    names = wanted_outputs(point, output_names(md))
    messages, logger = message_collector()
    scenario = point.scenario()
    slave, unzipdir = open_slave(Path(fmu), md, point.stem, logger)
    try:
        rows = drive(slave, scenario, md, names)
    except RuntimeError as exc:
        return {"status": "failed", "message": f"{exc} (FMU: {messages[-1]})" if messages else str(exc)}
    finally:
        close_slave(slave, unzipdir)
    data = {"time": scenario.time_grid(), **{n: rows[:, j] for j, n in enumerate(names)}}
    return {"status": "ok", **summarize_point(point, data)}

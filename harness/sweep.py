"""Operating-map sweeps on Dask: every point of a sweep file's grid through the FMU, resumable.

By default a local cluster of worker processes (one thread each) sized to the machine; given a
scheduler address, the same sweep runs on that existing cluster unchanged (its workers need this
package and its dependencies installed; the FMU itself travels). The FMU files go to every worker as
bytes in a worker plugin, which writes them into the worker's local directory: no shared filesystem
is assumed. Each worker instantiates each FMU once and reuses it (:mod:`harness.sweep_point`).

The client writes each point's row as it arrives (:class:`~harness.sweep_store.SweepStore`), so an
interrupted sweep keeps every finished point and a rerun runs only the rest; failed points stay failed
until ``retry_failed``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time as wallclock
import zipfile
from dataclasses import dataclass
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

from .runner import HarnessError, _model_description, _output_names, _write_atomic, close_slave
from .sweep_point import _wanted, failed_row, register_fmu, release_fmu, run_point, summarize_point
from .sweep_spec import Sweep, SweepPoint
from .sweep_store import SweepStore

__all__ = ["SweepOutcome", "FmuUpload", "fmu_sha256", "build_info", "pending_points", "run_sweep", "run_points_plain",
           "reference_point"]


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep run did: points of the grid, run now (ok / failed), skipped as finished before."""

    name: str
    total: int
    ran_ok: int
    ran_failed: int
    skipped: int
    failed_total: int
    summary: Path
    figures: tuple[Path, ...]
    wall_s: float


def fmu_sha256(path: Path) -> str:
    """Content hash of an FMU file (names it on the workers and in the table)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def build_info(path: Path) -> dict:
    """``resources/build_info.json`` of an FMU (empty when it has none)."""
    try:
        with zipfile.ZipFile(path) as z:
            return json.loads(z.read("resources/build_info.json"))
    except (KeyError, OSError, ValueError, zipfile.BadZipFile):
        return {}


class FmuUpload(WorkerPlugin):
    """Ships one FMU to every worker (present and future): written to the worker's local directory under
    its content hash, then registered for :func:`harness.sweep_point.run_point`."""

    def __init__(self, data: bytes, sha256: str) -> None:
        self.data, self.sha256 = data, sha256
        self.name = f"b2b-fmu-{sha256[:16]}"

    def setup(self, worker) -> None:
        target = Path(worker.local_directory) / "b2b_fmus" / f"{self.sha256}.fmu"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            _write_atomic(target, lambda tmp: tmp.write_bytes(self.data))
        register_fmu(self.sha256, target)

    def teardown(self, worker) -> None:
        release_fmu(self.sha256)


def pending_points(points: list[SweepPoint], store: SweepStore, *, retry_failed: bool = False) -> list[SweepPoint]:
    """The points still to run: not stored, stored with another config (stale), or failed when retrying."""
    rows = store.rows_by_key()
    todo = []
    for p in points:
        row = rows.get(p.key)
        if row is None or row["config"] != p.config or (retry_failed and row["status"] != "ok"):
            todo.append(p)
    return todo


def _client(workers: int | None, scheduler: str | None):
    """(client, cluster or None): a connection to ``scheduler``, or a new local cluster of ``workers``."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise HarnessError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    n = workers or os.cpu_count() or 1
    # One thread per worker: the FMU step is compiled code under the GIL-holding ctypes loop, processes scale.
    # No dashboard: a fixed port would clash with other sweeps on the machine.
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _progress(total: int, show: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="pt", desc="sweep", disable=not show or None, leave=True, dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n}/{total} points [{elapsed}<{remaining}] {postfix}")


def _write_manifest(store: SweepStore, sweep: Sweep, fmus: dict[Path, str]) -> None:
    manifest = {
        "name": sweep.name, "description": sweep.description, "sweep_file": sweep.source,
        "speeds_rpm": list(sweep.speeds_rpm), "torques_nm": list(sweep.torques_nm),
        "gearboxes": [{"name": g.name, "fmu": str(sweep.fmu_of(g, next(iter(fmus)))), "parameters": g.parameters}
                      for g in sweep.gearboxes],
        "duration_s": sweep.duration, "settle_s": sweep.settle, "output_step_s": sweep.output_step,
        "channel": sweep.channel, "parameters": sweep.parameters,
        "fmus": [{"path": str(p), "sha256": s, "build_info": build_info(p)} for p, s in fmus.items()],
    }
    store.directory.mkdir(parents=True, exist_ok=True)
    _write_atomic(store.directory / "sweep.json", lambda tmp: tmp.write_text(json.dumps(manifest, indent=2) + "\n"))


def run_sweep(
    sweep: Sweep,
    fmu: Path,
    out_dir: Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    retry_failed: bool = False,
    limit: int | None = None,
    progress: bool = True,
    figures: bool = True,
) -> SweepOutcome:
    """Run the points of ``sweep`` not finished yet in ``out_dir/<name>/`` on Dask; ``fmu`` is the FMU of
    gearboxes without their own. ``limit``: stop after that many points finished in this run (the rest
    are cancelled and stay for a rerun, as after an interruption)."""
    start = wallclock.perf_counter()
    paths = [Path(fmu)] + [g.fmu for g in sweep.gearboxes if g.fmu is not None]
    fmus = {p: fmu_sha256(p) for p in dict.fromkeys(paths)}
    points = sweep.points(fmus, fmu)
    store = SweepStore(Path(out_dir) / sweep.name)
    _write_manifest(store, sweep, fmus)
    todo = pending_points(points, store, retry_failed=retry_failed)
    ok = failed = 0
    if todo:
        client, cluster = _client(workers, scheduler)
        bar = _progress(min(len(todo), limit) if limit else len(todo), progress)
        futures = []
        try:
            needed = {p.fmu_sha256 for p in todo}
            for path, sha in fmus.items():
                if sha in needed:
                    client.register_plugin(FmuUpload(path.read_bytes(), sha))
            from distributed import as_completed

            by_future = {}
            for p in todo:
                fut = client.submit(run_point, p, pure=False)
                by_future[fut.key] = p
                futures.append(fut)
            for fut in as_completed(futures):
                point = by_future[fut.key]
                try:
                    row, series = fut.result()
                except Exception as exc:  # the task itself failed (e.g. its worker died): record it, go on
                    row, series = failed_row(point, f"task failed on the cluster: {type(exc).__name__}: {exc}"), None
                store.write_point(point, row, series)
                ok, failed = ok + (row["status"] == "ok"), failed + (row["status"] != "ok")
                bar.set_postfix_str(f"done {ok}, failed {failed}", refresh=False)
                bar.update(1)
                if limit is not None and ok + failed >= limit:
                    break
        finally:
            bar.close()
            client.cancel([f for f in futures if not f.done()])
            client.close()
            if cluster is not None:
                cluster.close()
    summary, table = store.write_summary(points)
    failed_total = sum(1 for s in table.column("status").to_pylist() if s != "ok")
    drawn: tuple[Path, ...] = ()
    if figures and table.num_rows:
        from .sweep_figures import draw_sweep

        drawn = tuple(draw_sweep(table, sweep, {g.name: sweep.fmu_of(g, fmu) for g in sweep.gearboxes},
                                 store.directory / "figures"))
    return SweepOutcome(sweep.name, len(points), ok, failed, len(points) - len(todo), failed_total, summary, drawn,
                        wallclock.perf_counter() - start)


def run_points_plain(points: list[SweepPoint], fmus: dict[Path, str]) -> list[dict]:
    """The points one after another in this process, on the same cached slaves as a worker (no Dask):
    the baseline of the per-point overhead."""
    for path, sha in fmus.items():
        register_fmu(sha, path)
    try:
        return [run_point(p)[0] for p in points]
    finally:
        for sha in fmus.values():
            release_fmu(sha)


def reference_point(point: SweepPoint, fmu: Path) -> dict:
    """One point the way ``python -m harness run`` runs a scenario: a fresh FMU instance of its own
    (harness.runner), no cache, no reset; the summary columns (or ``{"status": "failed", "message"}``)."""
    from .runner import drive, open_slave

    md = _model_description(Path(fmu))
    names = _wanted(point, _output_names(md))
    messages: list[str] = []

    def logger(env, instance, status, category, message) -> None:
        if status >= 1:
            messages.append(message.decode(errors="replace") if isinstance(message, bytes) else str(message))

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

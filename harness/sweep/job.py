"""Operating-map sweeps on Dask: every point of a sweep file's grid through the FMU, resumable.

By default a local cluster of worker processes (one thread each) sized to the machine; given a
scheduler address, the same sweep runs on that existing cluster unchanged (its workers need this
package and its dependencies installed; the FMU itself travels). The FMU files go to every worker as
bytes in a worker plugin, which writes them into the worker's local directory: no shared filesystem
is assumed. Each worker instantiates each FMU once and reuses it (:mod:`harness.sweep.point`).

The client writes each point's row as it arrives (:class:`~harness.sweep.store.SweepStore`), so an
interrupted sweep keeps every finished point and a rerun runs only the rest; failed points (the FMU or
the analysis failed) stay failed until ``retry_failed``, points lost to the cluster (status "error": a
worker died, the task was cancelled, the FMU did not reach the worker) run again on every rerun.

External clusters: start the workers with ``--nthreads 1`` (one FMU step at a time per process; the
per-step loop is Python and holds the GIL, so threads do not add speed), and let each process see one
FMU build at a time (:mod:`harness.sweep.point`).

Layer: jobs (the sweep job). Uses: base (errors, progress, results), fmu (archive), sweep (figures, point, spec,
store); b2b_planetary (public API); dask, distributed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
import time as wallclock
from dataclasses import dataclass
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import HarnessError
from ..fmu.archive import fmu_build_info
from ..progress import Progress
from ..results import write_atomic
from .point import error_row, register_fmu, release_fmu, run_point
from .spec import Sweep, SweepPoint
from .store import SweepStore

__all__ = ["SweepOutcome", "FmuUpload", "fmu_sha256", "build_info", "pending_points", "run_sweep"]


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
    stale: int = 0  # of the points run now, those stored before with another config


def fmu_sha256(path: Path) -> str:
    """Content hash of an FMU file (names it on the workers and in the table)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def build_info(path: Path) -> dict:
    """``resources/build_info.json`` of an FMU (empty when it has none)."""
    return fmu_build_info(path) or {}


class FmuUpload(WorkerPlugin):
    """Ships one FMU to every worker (present and future): written to the worker's local directory under
    its content hash, then registered for :func:`harness.sweep.point.run_point`."""

    def __init__(self, data: bytes, sha256: str) -> None:
        self.data, self.sha256 = data, sha256
        self.name = f"b2b-fmu-{sha256[:16]}"

    def setup(self, worker) -> None:
        target = Path(worker.local_directory) / "b2b_fmus" / f"{self.sha256}.fmu"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(target, lambda tmp: tmp.write_bytes(self.data))
        register_fmu(self.sha256, target)

    def teardown(self, worker) -> None:
        release_fmu(self.sha256)


def pending_points(points: list[SweepPoint], store: SweepStore, *, retry_failed: bool = False,
                   rows: dict | None = None) -> list[SweepPoint]:
    """The points still to run: not stored, stored with another config (stale), lost to the cluster
    (status "error"), or failed when retrying."""
    rows = store.rows_by_key() if rows is None else rows
    todo = []
    for p in points:
        row = rows.get(p.key)
        if (row is None or row["config"] != p.config or row["status"] == "error"
                or (retry_failed and row["status"] != "ok")):
            todo.append(p)
    return todo


def _client(workers: int | None, scheduler: str | None):
    """(client, cluster or None): a connection to ``scheduler`` (with at least one worker whose packages
    match the client's), or a new local cluster of ``workers``."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise HarnessError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        try:
            client.wait_for_workers(1, timeout=60)
            client.get_versions(check=True)
        except (TimeoutError, ValueError) as exc:
            client.close()
            why = "no worker joined within 60 s" if isinstance(exc, TimeoutError) else str(exc).splitlines()[0]
            raise HarnessError(f"the Dask cluster at {scheduler} cannot run the sweep: {why}") from None
        return client, None
    n = workers or os.cpu_count() or 1
    # One thread per worker: drive's per-step loop is Python and holds the GIL (the FMU's step itself
    # releases it), so threads in one process do not scale; processes do.
    # No dashboard: a fixed port would clash with other sweeps on the machine.
    # The workers' scratch goes into a folder of this run's (removed when the cluster closes), not
    # Dask's default /tmp/dask-scratch-space, which outlives every command.
    scratch = tempfile.mkdtemp(prefix="b2b-sweep-dask-")
    try:
        import dask

        with dask.config.set({"temporary-directory": scratch}):  # the scheduler's scratch too
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR, local_directory=scratch)
        cluster.b2b_scratch = scratch
    except Exception as exc:
        shutil.rmtree(scratch, ignore_errors=True)
        raise HarnessError(f"cannot start a local Dask cluster of {n} workers: {type(exc).__name__}: {exc}") from None
    return Client(cluster), cluster


class _SweepProgress(Progress):
    """The project's one progress style (a bar on a terminal, a line every few seconds when redirected), with
    the bar's postfix ("done 5, failed 0") where there is a bar."""

    def set_postfix_str(self, text: str, refresh: bool = False) -> None:
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=refresh)


def _progress(total: int, show: bool) -> _SweepProgress:
    return _SweepProgress(total, "sweep", "points", enabled=show)


def _write_manifest(store: SweepStore, sweep: Sweep, fmu: Path, fmus: dict[Path, str]) -> None:
    manifest = {
        "name": sweep.name, "description": sweep.description, "sweep_file": sweep.source,
        "speeds_rpm": list(sweep.speeds_rpm), "torques_nm": list(sweep.torques_nm),
        "gearboxes": [{"name": g.name, "fmu": str(sweep.fmu_of(g, fmu)), "parameters": g.parameters}
                      for g in sweep.gearboxes],
        "duration_s": sweep.duration, "settle_s": sweep.settle, "output_step_s": sweep.output_step,
        "channel": sweep.channel, "parameters": sweep.parameters,
        "fmus": [{"path": str(p), "sha256": s, "build_info": build_info(p)} for p, s in fmus.items()],
    }
    store.directory.mkdir(parents=True, exist_ok=True)
    write_atomic(store.directory / "sweep.json", lambda tmp: tmp.write_text(json.dumps(manifest, indent=2) + "\n"))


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
    _check_tooth_counts(paths)
    fmus = {p: fmu_sha256(p) for p in dict.fromkeys(paths)}
    points = sweep.points(fmus, fmu)
    store = SweepStore(Path(out_dir) / sweep.name)
    try:
        store.lock()
    except FileExistsError as exc:
        raise HarnessError(str(exc)) from None
    except OSError as exc:
        raise HarnessError(f"cannot write the sweep's results to {store.directory}: {exc}") from None
    try:
        return _run_locked(sweep, fmu, fmus, points, store, start, workers=workers, scheduler=scheduler,
                           retry_failed=retry_failed, limit=limit, progress=progress, figures=figures)
    finally:
        store.unlock()


def _check_tooth_counts(fmus: list[Path]) -> None:
    """A sweep's rows hold the amplitudes at the carrier orders of the paper's Z_r and N
    (``harness.sweep.reduction.order_range``): refuse, in one line, an FMU built for a gearbox of other counts."""
    from b2b_planetary import DEFAULT_RIG

    from ..fmu.archive import fmu_fixed_member, fmu_gearbox

    paper = (DEFAULT_RIG.teeth_ring, DEFAULT_RIG.n_planets)
    for path in fmus:
        fixed = fmu_fixed_member(path)
        if fixed != "ring":
            raise HarnessError(f"{path}: a stage that holds its {fixed} still; a sweep's carrier orders (fm = Z_r·fc) "
                               "need a fixed ring")
        counts = fmu_gearbox(path)
        if counts is not None and counts != paper:
            raise HarnessError(f"{path}: built for a gearbox of Z_r = {counts[0]}, N = {counts[1]}; a sweep's "
                               f"order columns are those of Z_r = {paper[0]}, N = {paper[1]} (the paper's rig); "
                               "sweeps of other tooth counts are not supported yet")


def _run_locked(sweep: Sweep, fmu: Path, fmus: dict[Path, str], points: list[SweepPoint], store: SweepStore,
                start: float, *, workers, scheduler, retry_failed, limit, progress, figures) -> SweepOutcome:
    try:
        _write_manifest(store, sweep, fmu, fmus)
        store.remove_stale_temporaries()
    except OSError as exc:
        raise HarnessError(f"cannot write the sweep's results to {store.directory}: {exc}") from None
    stored = store.rows_by_key()
    todo = pending_points(points, store, retry_failed=retry_failed, rows=stored)
    stale = sum(1 for p in todo if p.key in stored and stored[p.key]["config"] != p.config)
    ok = failed = 0
    if todo:
        ok, failed = _run_on_cluster(todo, fmus, store, workers=workers, scheduler=scheduler, limit=limit,
                                     progress=progress)
    try:
        summary, table = store.write_summary(points)
    except OSError as exc:
        raise HarnessError(f"cannot write {store.summary}: {exc}") from None
    failed_total = sum(1 for s in table.column("status").to_pylist() if s != "ok")
    drawn: tuple[Path, ...] = ()
    if figures and table.num_rows:
        from .figures import draw_sweep

        drawn = tuple(draw_sweep(table, sweep, {g.name: sweep.fmu_of(g, fmu) for g in sweep.gearboxes},
                                 store.directory / "figures"))
    return SweepOutcome(sweep.name, len(points), ok, failed, len(points) - len(todo), failed_total, summary, drawn,
                        wallclock.perf_counter() - start, stale)


def _outcome(future, point: SweepPoint) -> tuple[dict, dict | None]:
    """(row, series) of a finished future; a task lost to the cluster, or a worker whose harness reduces
    differently (another config), gives an "error" row (run again by the next rerun)."""
    try:
        row, series = future.result()
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:  # worker died (KilledWorker), cancelled, lost: not the point's outcome
        return error_row(point, f"task lost on the cluster: {type(exc).__name__}: {exc}"), None
    if row["config"] != point.config:
        return error_row(point, f"the worker {row['worker']} runs another harness version (config {row['config']} "
                                f"!= {point.config}): install the client's on the workers"), None
    return row, series


def _run_on_cluster(todo: list[SweepPoint], fmus: dict[Path, str], store: SweepStore, *, workers: int | None,
                    scheduler: str | None, limit: int | None, progress: bool) -> tuple[int, int]:
    """Run ``todo`` on Dask and store each row as it arrives; returns (ok, not ok) of this run."""
    import uuid

    from distributed import as_completed

    client, cluster = _client(workers, scheduler)
    bar = _progress(min(len(todo), limit) if limit else len(todo), progress)
    plugins: list[str] = []
    pending: dict[str, tuple[object, SweepPoint]] = {}
    ok = failed = 0
    try:
        needed = {p.fmu_sha256 for p in todo}
        for path, sha in fmus.items():
            if sha in needed:
                plugin = FmuUpload(path.read_bytes(), sha)
                client.register_plugin(plugin)
                plugins.append(plugin.name)
        run = uuid.uuid4().hex[:8]  # keys unique per run: a rerun on the same scheduler gets new tasks
        futures = client.map(run_point, todo, key=[f"sweep-{run}-{p.stem}" for p in todo], pure=False)
        pending = {f.key: (f, p) for f, p in zip(futures, todo, strict=True)}
        del futures
        for fut in as_completed(list(f for f, _ in pending.values())):
            _, point = pending.pop(fut.key)
            row, series = _outcome(fut, point)
            fut.release()  # the row (and its series) leaves the worker's memory
            try:
                store.write_point(point, row, series)
            except OSError as exc:
                raise HarnessError(f"cannot write the row of {point.stem} to {store.points_dir}: {exc}") from None
            ok, failed = ok + (row["status"] == "ok"), failed + (row["status"] != "ok")
            bar.set_postfix_str(f"done {ok}, failed {failed}", refresh=False)
            bar.update(1)
            if limit is not None and ok + failed >= limit:
                break
    finally:
        bar.close()
        client.cancel([f for f, _ in pending.values()])
        for name in plugins:  # the FMU bytes leave the scheduler's memory
            try:
                client.unregister_worker_plugin(name)
            except Exception:  # a lost connection: nothing left to free
                pass
        client.close()
        if cluster is not None:
            cluster.close()
            shutil.rmtree(getattr(cluster, "b2b_scratch", ""), ignore_errors=True)
    return ok, failed


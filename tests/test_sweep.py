"""Operating-map sweeps (``python -m harness sweep``): the distributed result equals the points run one by
one, reruns do no work, interrupted sweeps resume, diverging points are recorded, bad files get one line."""

from __future__ import annotations

import logging
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from fmu_fixtures import ROOT
from sweep_reference import reference_point, run_points_plain

from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from harness.cli import main
from harness.signal import expected_largest_order
from harness.sweep import job as sweep_mod
from harness.sweep.job import fmu_sha256
from harness.sweep.spec import load_sweep

#: Short points at speeds where 0.3 s minus the settling holds whole carrier revolutions (>= 1 at 3000 rpm).
GRID_3X3 = """
name = "grid"
duration = 0.3
settle = 0.1
output_step = 1e-4
[speed]
start = 3000.0
stop = 5000.0
count = 3
[torque]
values = [100.0, 300.0, 500.0]
"""

#: Without damping the mesh excitation drives the faster, more loaded points unstable within 0.3 s;
#: the damped gearbox is the control, run after the undamped one (each worker's reset then has to undo
#: the undamped parameters and the Discards). Which points diverge is taken from the one-by-one runs.
GRID_DIVERGING = """
name = "diverging"
duration = 0.3
settle = 0.1
output_step = 1e-4
[speed]
values = [2000.0, 4000.0]
[torque]
values = [100.0, 1000.0]
[[gearbox]]
name = "undamped"
parameters = { rayleigh_mass = 0.0, rayleigh_stiffness = 0.0 }
[[gearbox]]
name = "damped"
"""

#: Every summary column; compared exactly (same FMU, same inputs, fmi2Reset = a fresh instance).
SUMMARY_COLUMNS = ("fc_hz", "fm_hz", "fc_nominal_hz", "fm_nominal_hz", "segment_start_s", "segment_revolutions",
                   "rms", "peak", "ratio_2x_1x", "amp_1x", "order_1x", "amp_2x", "order_2x", "amp_3x", "order_3x",
                   "order_lo", "order_amp")


def _write(tmp: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp / name
    path.write_text(text)
    return path


def _sweep(path: Path, fmu: Path, out: Path, *extra: str) -> int:
    return main(["sweep", str(path), "--fmu", str(fmu), "--no-build", "--out", str(out), "--quiet", *extra])


def _table(out: Path, name: str) -> dict:
    return {(r["gearbox"], r["speed_rpm"], r["torque_nm"]): r
            for r in pq.read_table(out / name / "summary.parquet").to_pylist()}


def _reference(path: Path, fmu: Path) -> dict:
    sweep = load_sweep(path)
    return {p.key: reference_point(p, fmu) for p in sweep.points({fmu: fmu_sha256(fmu)}, fmu)}


def _assert_same_summaries(rows: dict, ref: dict) -> None:
    assert set(rows) == set(ref)
    for key, want in ref.items():
        got = rows[key]
        assert got["status"] == want["status"], (key, got["message"], want.get("message"))
        if want["status"] != "ok":
            continue
        for col in SUMMARY_COLUMNS:
            assert got[col] == want[col], (key, col, got[col], want[col])


@pytest.fixture(scope="module")
def grid_run(fmu, tmp_path_factory):
    """The 3×3 sweep on a 2-worker local cluster, and the same points run one by one (fresh instances)."""
    tmp = tmp_path_factory.mktemp("sweep_grid")
    path = _write(tmp, GRID_3X3)
    out = tmp / "out"
    assert _sweep(path, fmu, out, "--workers", "2") == 0
    return path, out, _reference(path, fmu)


def test_local_cluster_sweep_equals_points_run_one_by_one(grid_run):
    path, out, ref = grid_run
    rows = _table(out, "grid")
    assert len(rows) == 9 and all(r["status"] == "ok" for r in rows.values())
    _assert_same_summaries(rows, ref)
    # The grid is what the file says, and the summaries are physical, checked by other routes: the measured
    # carrier and mesh frequencies against the set speed (b2b_planetary.geometry.kinematics here, the tachometer
    # output in the row); the largest lines where the sideband rule puts them, equal to the order list's entry
    # there (line_at_order, not the harmonic window); the ratio from the order list.
    from b2b_planetary import DEFAULT_RIG
    from b2b_planetary.geometry import kinematics

    z_r = DEFAULT_RIG.teeth_ring
    assert sorted({k[1] for k in rows}) == [3000.0, 4000.0, 5000.0]
    for (_, rpm, _), r in rows.items():
        w = rpm * RAD_S_PER_RPM
        assert r["fc_hz"] == pytest.approx(kinematics.carrier_frequency(w), rel=1e-3)
        assert r["fm_hz"] == pytest.approx(kinematics.mesh_frequency(w), rel=1e-3)
        amps = r["order_amp"]
        for k in (1, 2, 3):
            # McFadden & Smith: the largest line near k·fm sits at the multiple of N nearest k·Z_r (66, 129, 195)
            order = r[f"order_{k}x"]
            assert round(order) == expected_largest_order(k, z_r, DEFAULT_RIG.n_planets), (k, order)
            assert abs(order - round(order)) < 0.1, (k, order)  # a bin off the order: fc measured, not set
            assert r[f"amp_{k}x"] == amps[round(order) - r["order_lo"]]
        window = {k: amps[k * z_r - 12 - r["order_lo"]:k * z_r + 13 - r["order_lo"]] for k in (1, 2)}
        assert r["ratio_2x_1x"] == pytest.approx(max(window[2]) / max(window[1]), rel=1e-12)
        assert r["peak"] >= r["rms"] > 0


def test_workers_share_the_grid_and_reuse_one_instance_each(grid_run):
    _, out, _ = grid_run
    by_worker: dict[str, list[int]] = {}
    for r in _table(out, "grid").values():
        by_worker.setdefault(r["worker"], []).append(r["slave_run"])
    assert len(by_worker) == 2, by_worker
    for runs in by_worker.values():  # 1 = instantiated, 2, 3, ... = after fmi2Reset: one instance per worker
        assert sorted(runs) == list(range(1, len(runs) + 1))


def test_rerun_does_no_work(grid_run, fmu, monkeypatch, capsys):
    path, out, _ = grid_run
    parts = sorted((out / "grid" / "points").glob("*.parquet"))
    stamps = [p.stat().st_mtime_ns for p in parts]

    def no_cluster(*args, **kwargs):
        raise AssertionError("a rerun of a finished sweep started a cluster")

    monkeypatch.setattr(sweep_mod, "_client", no_cluster)
    assert _sweep(path, fmu, out, "--no-figures") == 0
    assert "ran 0 now" in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in parts] == stamps


def test_interrupted_sweep_resumes_with_the_rest(grid_run, fmu, tmp_path, capsys):
    path, full, ref = grid_run
    out = tmp_path / "out"
    assert _sweep(path, fmu, out, "--workers", "2", "--limit", "4", "--no-figures") == 0
    first = _table(out, "grid")
    assert len(first) == 4
    capsys.readouterr()
    assert _sweep(path, fmu, out, "--workers", "2", "--no-figures") == 0
    said = capsys.readouterr().out
    assert "ran 5 now (0 failed), 4 finished before" in said
    rows = _table(out, "grid")
    assert all(rows[k]["finished_at"] == first[k]["finished_at"] for k in first)  # not run again
    _assert_same_summaries(rows, ref)


def test_sweep_on_an_existing_scheduler(grid_run, fmu, tmp_path):
    from distributed import LocalCluster

    path, _, ref = grid_run
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        assert _sweep(path, fmu, tmp_path, "--scheduler", cluster.scheduler_address, "--no-figures") == 0
    _assert_same_summaries(_table(tmp_path, "grid"), ref)


def test_diverging_points_are_recorded_failed_and_not_retried(fmu, tmp_path, capsys):
    path = _write(tmp_path, GRID_DIVERGING)
    ref = _reference(path, fmu)
    failed_ref = sorted(k for k, r in ref.items() if r["status"] != "ok")
    assert failed_ref and all(k[0] == "undamped" for k in failed_ref), ref
    assert any(r["status"] == "ok" for k, r in ref.items() if k[0] == "undamped"), "every undamped point diverged"
    out = tmp_path / "out"
    assert _sweep(path, fmu, out, "--workers", "2") == 0
    rows = _table(out, "diverging")
    _assert_same_summaries(rows, ref)
    for key in failed_ref:
        msg = rows[key]["message"]
        assert "status 2" in msg and "solver failed" in msg and "t = " in msg, msg  # fmi2Discard, the FMU's reason
        assert all(rows[key][c] is None for c in ("rms", "ratio_2x_1x", "order_amp"))
    figures = sorted(p.name for p in (out / "diverging" / "figures").glob("*.png"))
    assert figures == sorted(f"{f}_{g}.png" for f in ("campbell", "order_map", "ratio_2x_1x")
                             for g in ("damped", "undamped"))
    capsys.readouterr()
    assert _sweep(path, fmu, out, "--no-figures") == 0
    assert "ran 0 now" in capsys.readouterr().out  # failed points stay failed
    assert _sweep(path, fmu, out, "--workers", "1", "--retry-failed", "--no-figures") == 0
    assert f"ran {len(failed_ref)} now ({len(failed_ref)} failed)" in capsys.readouterr().out


#: field -> (text replaced in GRID_3X3, its replacement ("" appends), what the error line says)
BAD = {
    "speed.values": ("start = 3000.0\nstop = 5000.0\ncount = 3", "values = [3000.0, 6000.0]",
                     "'speed' value 6000.0 rpm is out of range"),
    "speed.count": ("count = 3", "count = 2.5", "'speed.count' must be an integer"),
    "speed.unknown": ("count = 3", "count = 3\nvalue = 1.0", "unknown key 'speed.value'"),
    "torque.stop": ("values = [100.0, 300.0, 500.0]", "start = 500.0\nstop = 100.0\ncount = 3",
                    "'torque.stop' 100.0 N·m must be greater"),
    "duration": ("duration = 0.3", "duration = 0.15", "less than one carrier revolution"),
    "gearbox.parameters": ("", '[[gearbox]]\nname = "a"\nparameters = { rayleigh_mas = 0.0 }',
                           "unknown key 'gearbox[0].parameters.rayleigh_mas'"),
    "gearbox.range": ("", '[[gearbox]]\nname = "a"\nparameters = { internal_step = 1.0 }',
                      "'gearbox[0].parameters.internal_step' = 1.0 s is out of range"),
    "channel": ('name = "grid"', 'name = "grid"\nchannel = "ring_accel"', "'channel' must be an output of the FMU"),
}


@pytest.mark.parametrize("field", sorted(BAD))
def test_bad_sweep_file_gets_one_line_naming_the_field(field, fmu, tmp_path, capsys):
    old, new, expected = BAD[field]
    assert old in GRID_3X3
    path = _write(tmp_path, GRID_3X3.replace(old, new, 1) if old else GRID_3X3 + new + "\n")
    assert _sweep(path, fmu, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {path}") and "Traceback" not in err, err
    assert expected in err, err
    assert not (tmp_path / "out").exists()


#: A Dask worker preload (``distributed.worker.preload``) for the kill test: each worker takes a numbered
#: ticket (an exclusive file) before it runs a point; the first ``ALLOWED`` tickets run, a worker holding a
#: later one says so in a file and waits there, its point in flight. The sweep cannot finish, so the test
#: kills it when the files say so, with no race against the sweep's progress. Dask may run a preload more
#: than once in a worker: it wraps once. A worker left waiting (the test gone) ends itself after 15 min.
_GATE = """
import os, time
from pathlib import Path

from harness.sweep import point as sweep_point

GATE = Path(os.environ["B2B_TEST_SWEEP_GATE"])
ALLOWED = int(os.environ["B2B_TEST_SWEEP_ALLOWED"])


def _gate(run_on):
    def gated(cached, point, start):
        i = 0
        while True:
            try:
                os.close(os.open(GATE / f"ticket-{i}", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
                break
            except FileExistsError:
                i += 1
        if i >= ALLOWED:
            (GATE / f"in-flight-{i}").write_text(point.stem)
            end = time.monotonic() + 900
            while time.monotonic() < end:
                time.sleep(0.5)
            os._exit(3)
        return run_on(cached, point, start)

    gated.gated = True
    return gated


if not getattr(sweep_point._run_on, "gated", False):
    sweep_point._run_on = _gate(sweep_point._run_on)
"""


@pytest.mark.slow
def test_killed_sweep_loses_only_points_in_flight(fmu, tmp_path):
    """SIGKILL to the whole sweep (client, scheduler, workers) mid-run, with 4 points stored and both workers
    in the middle of a point (held there by a worker preload, :data:`_GATE`): exactly the 4 rows are stored,
    each whole, and a rerun runs exactly the 14 points not stored. The test waits on the files the sweep
    writes (its rows) and the gate writes (the points in flight); the 600 s bound is a safety net that fails
    with what was seen, not a schedule."""
    grid = GRID_3X3.replace('name = "grid"', 'name = "killed"').replace("count = 3", "count = 6")
    path = _write(tmp_path, grid)
    out = tmp_path / "out"
    gate = tmp_path / "gate"
    gate.mkdir()
    (tmp_path / "gate_preload.py").write_text(_GATE)
    allowed = 4
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "fmu_src"), str(ROOT)])}
    gated = {**env, "B2B_TEST_SWEEP_GATE": str(gate), "B2B_TEST_SWEEP_ALLOWED": str(allowed),
             "DASK_DISTRIBUTED__WORKER__PRELOAD": repr([str(tmp_path / "gate_preload.py")])}
    cmd = [sys.executable, "-m", "harness", "sweep", str(path), "--fmu", str(fmu), "--no-build", "--out", str(out),
           "--workers", "2", "--quiet", "--no-figures"]
    proc = subprocess.Popen(cmd, env=gated, cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    points = out / "killed" / "points"
    safety_net = time.monotonic() + 600
    try:
        while not (len(list(points.glob("*.parquet"))) == allowed and len(list(gate.glob("in-flight-*"))) == 2):
            if proc.poll() is not None:
                pytest.fail(f"the gated sweep ended (exit {proc.returncode}) before it could be killed: "
                            f"{proc.stderr.read()[-2000:]}")
            if time.monotonic() > safety_net:
                pytest.fail(f"after 600 s: {len(list(points.glob('*.parquet')))} rows stored, in flight: "
                            f"{sorted(p.name for p in gate.glob('in-flight-*'))} (want {allowed} rows, 2 in flight)")
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep's own process group: client, cluster, workers
        proc.wait(30)
        proc.stderr.close()
    stored = {p.name: pq.read_table(p).to_pylist()[0] for p in points.glob("*.parquet")}
    assert len(stored) == allowed and all(r["status"] == "ok" for r in stored.values())
    assert all(not math.isnan(r["rms"]) for r in stored.values())
    in_flight = {p.read_text() for p in gate.glob("in-flight-*")}
    assert len(in_flight) == 2 and not in_flight & {name.removesuffix(".parquet") for name in stored}
    done = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"ran {18 - allowed} now (0 failed), {allowed} finished before" in done.stdout
    assert len(_table(out, "killed")) == 18


# --- the worker's slave cache, time series, store, spec (no cluster) -------------------------------------------

def _points(text: str, fmu: Path, tmp: Path, name: str = "sweep.toml"):
    sweep = load_sweep(_write(tmp, text, name))
    return {p.key: p for p in sweep.points({fmu: fmu_sha256(fmu)}, fmu)}


class _StubSlave:
    freed = False

    def freeInstance(self) -> None:
        self.freed = True


def test_failed_reset_replaces_only_this_threads_slave(fmu, tmp_path):
    """fmpy raises for a reset answered Discard/Error: the point still runs, on a fresh instance of this
    thread, and another thread's cached slave of the same FMU is not touched."""
    from fmpy.fmi1 import FMICallException

    from harness.sweep import point as sp

    point = _points(GRID_3X3, fmu, tmp_path)[("default", 3000.0, 100.0)]
    sp.register_fmu(point.fmu_sha256, fmu)
    other = (point.fmu_sha256, -1)  # a slave of the same FMU cached by another worker thread
    sp._SLAVES[other] = sp._CachedSlave(_StubSlave(), str(tmp_path / "none"), None, [])
    try:
        first, _ = sp.run_point(point)
        broken = sp._SLAVES[(point.fmu_sha256, threading.get_ident())]

        def reset_fails():
            raise FMICallException("fmi2Reset", 3)

        broken.slave.reset = reset_fails
        again, _ = sp.run_point(point)
        fresh = sp._SLAVES[(point.fmu_sha256, threading.get_ident())]
        assert fresh is not broken and again["status"] == "ok" and again["slave_run"] == 1, again
        assert all(again[c] == first[c] for c in SUMMARY_COLUMNS)
        assert not sp._SLAVES[other].slave.freed
    finally:
        sp._SLAVES.pop(other, None)
        sp.release_fmu(point.fmu_sha256)
    assert not any(k[0] == point.fmu_sha256 for k in sp._SLAVES)


def test_reset_gives_a_clean_instance_after_other_parameters_and_a_discard(fmu, tmp_path):
    """One reused instance over [undamped diverging, damped, undamped] equals fresh instances bit for bit:
    fmi2Reset restores the start values after an undamped run and after a Discard."""
    points = _points(GRID_DIVERGING, fmu, tmp_path)
    order = [points[k] for k in (("undamped", 4000.0, 1000.0), ("damped", 2000.0, 100.0),
                                 ("undamped", 2000.0, 100.0))]
    rows = run_points_plain(order, {fmu: fmu_sha256(fmu)})
    assert [r["slave_run"] for r in rows] == [1, 2, 3]
    ref = [reference_point(p, fmu) for p in order]
    assert ref[0]["status"] == "failed" and rows[0]["status"] == "failed", (ref[0], rows[0]["message"])
    for got, want in zip(rows[1:], ref[1:], strict=True):
        assert got["status"] == want["status"] == "ok", got["message"]
        assert all(got[c] == want[c] for c in SUMMARY_COLUMNS)


def test_time_series_holds_the_analysed_channel(fmu, tmp_path):
    from harness.fmu.runner import CONTRACT_OUTPUTS, model_description, output_names
    from harness.sweep import point as sp
    from harness.sweep.store import SweepStore

    channel = output_names(model_description(fmu))[len(CONTRACT_OUTPUTS)]  # an output outside the contract
    text = GRID_3X3.replace('name = "grid"', f'name = "series"\nchannel = "{channel}"\ntime_series = true')
    point = _points(text, fmu, tmp_path)[("default", 3000.0, 100.0)]
    row, series = run_points_plain_with_series(point, fmu)
    assert row["status"] == "ok", row["message"]
    store = SweepStore(tmp_path / "out")
    store.write_point(point, row, series)
    back = pq.read_table(store.series_dir / f"{point.stem}.parquet")
    assert back.column_names == ["time", *CONTRACT_OUTPUTS, channel]
    assert back.num_rows == point.scenario().n_steps + 1
    assert back.column("time").to_pylist() == pytest.approx(point.scenario().time_grid().tolist(), abs=1e-12)
    assert sp.wanted_outputs(point, output_names(model_description(fmu)))[-1] == channel


def run_points_plain_with_series(point, fmu: Path):
    from harness.sweep import point as sp

    sp.register_fmu(point.fmu_sha256, fmu)
    try:
        return sp.run_point(point)
    finally:
        sp.release_fmu(point.fmu_sha256)


def test_lost_points_are_errors_and_run_again(fmu, tmp_path):
    """A point that cannot start (its FMU not on the worker) or whose task the cluster lost is stored as
    "error" and is due again on a plain rerun; a "failed" point (the FMU's outcome) is not."""
    from concurrent.futures import CancelledError

    from harness.sweep import point as sp
    from harness.sweep.job import _outcome, pending_points
    from harness.sweep.store import SweepStore

    points = list(_points(GRID_3X3, fmu, tmp_path).values())
    row, _ = sp.run_point(points[0])  # the FMU was never registered in this process
    assert row["status"] == "error" and "is not on this worker" in row["message"], row

    class Lost:
        def result(self):
            raise CancelledError("lost")

    lost, _ = _outcome(Lost(), points[1])
    assert lost["status"] == "error" and "CancelledError" in lost["message"]
    store = SweepStore(tmp_path / "out")
    store.write_point(points[0], row)
    store.write_point(points[1], lost)
    store.write_point(points[2], sp.failed_row(points[2], "the FMU answered status 2"))
    due = {p.key for p in pending_points(points, store)}
    assert points[0].key in due and points[1].key in due and points[2].key not in due
    assert points[2].key in {p.key for p in pending_points(points, store, retry_failed=True)}


def test_unreadable_part_file_counts_as_not_stored(fmu, tmp_path, capsys):
    from harness.sweep import point as sp
    from harness.sweep.job import pending_points
    from harness.sweep.store import SweepStore

    points = list(_points(GRID_3X3, fmu, tmp_path).values())
    store = SweepStore(tmp_path / "out")
    for p in points[:2]:
        store.write_point(p, {**sp.failed_row(p, "x"), "status": "ok"})
    (store.points_dir / f"{points[0].stem}.parquet").write_bytes(b"not parquet")
    rows = store.rows_by_key()
    assert set(rows) == {points[1].key}
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unreadable" in err and points[0].stem in err, err
    assert points[0].key in {p.key for p in pending_points(points, store)}


def test_stale_temporaries_are_removed_and_writes_are_synced(fmu, tmp_path, monkeypatch):
    from harness import results
    from harness.sweep import point as sp
    from harness.sweep.store import SweepStore

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    store = SweepStore(tmp_path / "out")
    store.points_dir.mkdir(parents=True)
    left = store.points_dir / f".x.parquet.{dead.pid}.tmp"
    mine = store.points_dir / f".y.parquet.{os.getpid()}.tmp"  # a live writer's
    left.write_bytes(b"half")
    mine.write_bytes(b"half")
    assert store.remove_stale_temporaries() == [left]
    assert not left.exists() and mine.exists()
    synced = []
    real = results.os.fsync
    monkeypatch.setattr(results.os, "fsync", lambda fd: synced.append(fd) or real(fd))
    point = next(iter(_points(GRID_3X3, fmu, tmp_path).values()))
    store.write_point(point, sp.failed_row(point, "x"))
    assert len(synced) == 2  # the part file, then its directory after the rename


def test_grid_values_equal_to_ten_digits_get_their_own_part_files(fmu, tmp_path):
    text = GRID_3X3.replace("start = 3000.0\nstop = 5000.0\ncount = 3", "values = [3000.0, 3000.0000000001]")
    points = _points(text, fmu, tmp_path)
    stems = {p.stem for p in points.values()}
    assert len(stems) == len(points) == 6
    assert points[("default", 3000.0, 100.0)].stem == "default__3000rpm__100Nm"  # plain values read as before


def test_config_covers_the_reduction(fmu, tmp_path, monkeypatch):
    from harness.sweep import reduction as sp

    point = next(iter(_points(GRID_3X3, fmu, tmp_path).values()))
    before = point.config
    monkeypatch.setattr(sp, "SUMMARY_VERSION", sp.SUMMARY_VERSION + 1)
    assert point.config != before
    monkeypatch.undo()
    monkeypatch.setattr(sp, "ORDER_HALF_WIDTH", sp.ORDER_HALF_WIDTH + 1)
    assert point.config != before


def test_stale_config_runs_again(grid_run, fmu, tmp_path, capsys):
    """Another settle makes every stored point stale: the rerun says so and rewrites the rows it runs."""
    path, full, _ = grid_run
    out = tmp_path / "out"
    shutil.copytree(full, out)
    old = _table(out, "grid")
    changed = _write(tmp_path, path.read_text().replace("settle = 0.1", "settle = 0.12"), "changed.toml")
    capsys.readouterr()
    assert _sweep(changed, fmu, out, "--workers", "1", "--limit", "2", "--no-figures") == 0
    said = capsys.readouterr().out
    assert "ran 2 now (0 failed), 0 finished before" in said and "9 of the points due were stale" in said, said
    rows = _table(out, "grid")  # the summary holds only rows of the current config
    assert len(rows) == 2
    for key, r in rows.items():
        assert r["config"] != old[key]["config"] and r["segment_start_s"] >= 0.12 - 1e-9


# --- figures -------------------------------------------------------------------------------------------------

def test_campbell_markers_sit_at_the_measured_line():
    from harness.sweep.figures import measured_lines

    ok = [{"speed_rpm": 3000.0, "fc_hz": 10.0, "order_1x": 66.0, "amp_1x": 2.0}]
    assert measured_lines(ok, 1) == ([3000.0], [660.0], [2.0])


def test_natural_frequencies_follow_the_gearbox_parameters(fmu):
    """The direction, not only a difference (Rayleigh: added mass raises no natural frequency, added stiffness
    lowers none): the hung weights (51 kg·m² on the reaction ring at 500 N·m and a 1 m arm) lower the
    frequencies, the lowest mode (the reaction ring's) by far; a longer arm lowers them further; a stiffer sun
    shaft raises them, most the mode with the largest sun-shaft strain energy."""
    import dataclasses

    from b2b_planetary import modal_analysis, natural_frequencies
    from harness.sweep.figures import CAMPBELL, fmu_mesh_law, fmu_natural_frequencies, gearbox_rig

    assert gearbox_rig(fmu, {"hung_mass": 0.0}).hung_mass is False
    assert gearbox_rig(fmu, {"hung_mass": 1.0}).hung_mass is True
    off = fmu_natural_frequencies(fmu, [500.0], {"hung_mass": 0.0})[500.0]
    on = fmu_natural_frequencies(fmu, [500.0], {"hung_mass": 1.0})[500.0]
    longer = fmu_natural_frequencies(fmu, [500.0], {"hung_mass": 1.0, "arm_length": 2.0})[500.0]
    assert off.shape == on.shape == longer.shape
    assert np.all(on <= off * (1 + 1e-9)) and on[0] < 0.5 * off[0], (on, off)
    assert np.all(longer <= on * (1 + 1e-9)) and longer[0] < 0.9 * on[0], (longer, on)
    law = fmu_mesh_law(fmu, CAMPBELL)
    rig = gearbox_rig(fmu, {}, law)
    stiffer = dataclasses.replace(rig, k_sun_shaft=2 * rig.k_sun_shaft)
    base = natural_frequencies(500.0, rig=rig, mesh_law=law)[1:]
    raised = natural_frequencies(500.0, rig=stiffer, mesh_law=law)[1:]
    assert np.all(raised >= base * (1 - 1e-9)), (raised, base)
    share = modal_analysis(500.0, rig=rig, mesh_law=law).strain_share[1:, 0]  # sun shaft, per vibration mode
    i = int(np.argmax(share))
    # first order, doubling k raises omega² by share·omega²: at least a quarter of that for the mode it dominates
    assert share[i] > 0.3 and raised[i] ** 2 > base[i] ** 2 * (1 + 0.25 * share[i]), (i, share[i], raised[i], base[i])


def test_fmu_without_mesh_table_gets_one_line(tmp_path):
    import zipfile

    from harness.fmu.runner import HarnessError
    from harness.sweep.figures import fmu_mesh_law

    bare = tmp_path / "bare.fmu"
    with zipfile.ZipFile(bare, "w") as z:
        z.writestr("modelDescription.xml", "<x/>")
    with pytest.raises(HarnessError, match="no readable resources/mesh_table.npz"):
        fmu_mesh_law(bare)


# --- command line --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("option", ["--workers", "--limit"])
def test_zero_workers_or_limit_named_in_the_error(option, fmu, tmp_path, capsys):
    path = _write(tmp_path, GRID_3X3)
    with pytest.raises(SystemExit):
        _sweep(path, fmu, tmp_path / "out", option, "0")
    assert f"{option} must be >= 1, got 0" in capsys.readouterr().err


def test_channel_checked_against_the_fmu_built_after_parsing(fmu, tmp_path, monkeypatch, capsys):
    """When the FMU does not exist at parse time (it is built after), the channel is checked against it."""
    import harness.cli as cli

    later = tmp_path / "later.fmu"
    monkeypatch.setattr(cli, "_resolve_fmu", lambda args: fmu)
    path = _write(tmp_path, GRID_3X3.replace('name = "grid"', 'name = "grid"\nchannel = "ring_accel"'))
    assert main(["sweep", str(path), "--fmu", str(later), "--build", "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"'channel' must be an output of {fmu.name}" in err, err


def test_two_self_contained_builds_share_a_worker_process(fmu, tmp_path):
    """Two builds of the self-contained FMU carry no Python code (nothing is imported by name in the host), so
    they can share a worker process: both give "ok" rows, each from its own binary."""
    import zipfile

    from harness.sweep import point as sp

    other = tmp_path / "other.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(other, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "documentation/index.html":
                data += b"\n<!-- another build -->\n"
            dst.writestr(item, data)
    assert not any(n.endswith(".py") for n in zipfile.ZipFile(other).namelist())
    a = _points(GRID_3X3, fmu, tmp_path)[("default", 3000.0, 100.0)]
    b = _points(GRID_3X3, other, tmp_path, "other.toml")[("default", 3000.0, 100.0)]
    assert a.fmu_sha256 != b.fmu_sha256
    saved = dict(sp._CODE)
    sp._CODE.clear()
    for p, path in ((a, fmu), (b, other)):
        sp.register_fmu(p.fmu_sha256, path)
    try:
        row_a, row_b = sp.run_point(a)[0], sp.run_point(b)[0]
        assert row_a["status"] == "ok" and row_b["status"] == "ok", (row_a, row_b)
    finally:
        for p in (a, b):
            sp.release_fmu(p.fmu_sha256)
        sp._CODE.clear()
        sp._CODE.update(saved)


def test_a_sweep_row_agrees_with_harness_run(grid_run, fmu, tmp_path):
    """Two routes to the row's numbers. (1) ``harness run``'s runner and analysis.summary_of on the same point
    give the row's carrier frequency, 2×/1× ratio and peak: the sweep's driver against the runner's (both
    analyse with harness.analysis.analyse, so this says nothing about ``analyse``). (2) Without
    harness.analysis or harness.signal: the signal the run stored (its CSV), the segment recomputed as the
    analysis documents it (from the settling time, the largest whole number of carrier revolutions by the
    tachometer), and the lines near 1×fm and 2×fm from a direct single-bin DFT,
    ``A = 2·|sum((x - mean)·w·exp(-2πi f t))| / sum(w)`` with w the Hann window (signal.py's conventions), at
    the bin nearest the order McFadden & Smith put the largest line on (N·round(k·Z_r/N))."""
    import json

    from b2b_planetary import DEFAULT_RIG
    from harness.fmu.runner import run_scenario

    path, out, _ = grid_run
    point = _points(path.read_text(), fmu, tmp_path)[("default", 4000.0, 300.0)]
    row = _table(out, "grid")[point.key]
    res = run_scenario(point.scenario(), fmu, tmp_path / "run", progress=False)
    analysis = json.loads(res.json.read_text())["analysis"]
    assert row["fc_hz"] == analysis["carrier_frequency_hz"]
    assert row["ratio_2x_1x"] == analysis["ratio_2x_1x"]
    assert row["peak"] == max(abs(v) for v in analysis["peak_accel_segment_m_s2"])
    assert row["segment_start_s"] == analysis["segment_s"][0]

    # (2) the stored signal, by hand (10 significant digits in the CSV: agreement to ~1e-7)
    header = res.csv.read_text().split("\n", 1)[0].split(",")
    table = np.loadtxt(res.csv, delimiter=",", skiprows=1)
    t, x, w = (table[:, header.index(c)] for c in ("time", "test_ring_accel", "carrier_speed"))
    dt = point.output_step
    i0 = int(np.argmax(t >= point.scenario().settle - 1e-12))
    turned = np.concatenate(([0.0], np.cumsum(0.5 * (w[i0 + 1:] + w[i0:-1]) * dt))) / (2 * np.pi)  # revolutions
    revolutions = math.floor(turned[-1])
    n = int(np.count_nonzero(turned < revolutions - 1e-9))  # n samples span n·dt = the whole revolutions
    x, w = x[i0:i0 + n], w[i0:i0 + n]
    fc = float(np.mean(w)) / (2 * np.pi)
    assert t[i0] == pytest.approx(row["segment_start_s"], abs=1e-12)
    assert fc * n * dt == pytest.approx(row["segment_revolutions"], abs=2e-6)
    assert fc == pytest.approx(row["fc_hz"], rel=1e-8)
    window = np.hanning(n + 2)[1:-1]
    tk = np.arange(n) * dt
    z_r, n_p = DEFAULT_RIG.teeth_ring, DEFAULT_RIG.n_planets
    amp = {}
    for k in (1, 2):
        order = n_p * round(k * z_r / n_p)                 # 66, 129: the largest line near k·fm
        f = round(order * fc * n * dt) / (n * dt)          # the DFT line nearest order·fc
        amp[k] = 2 * abs(np.sum((x - x.mean()) * window * np.exp(-2j * np.pi * f * tk))) / window.sum()
        assert amp[k] == pytest.approx(row[f"amp_{k}x"], rel=1e-6), k
    assert amp[2] / amp[1] == pytest.approx(row["ratio_2x_1x"], rel=1e-6)
    assert float(np.max(np.abs(x))) == pytest.approx(row["peak"], rel=1e-8)


def test_second_sweep_on_one_directory_is_refused(fmu, tmp_path, capsys):
    from harness.sweep.store import SweepStore

    path = _write(tmp_path, GRID_3X3)
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        store = SweepStore(tmp_path / "out" / "grid")
        store.directory.mkdir(parents=True)
        (store.directory / ".lock").write_text(f"{holder.pid}\n")
        assert _sweep(path, fmu, tmp_path / "out", "--no-figures") == 1
        err = capsys.readouterr().err
        assert f"another sweep (pid {holder.pid}) is running" in err and err.count("\n") == 1, err
    finally:
        holder.kill()
        holder.wait()
    assert store.lock().read_text() == f"{os.getpid()}\n"  # a dead holder's lock is taken over
    store.unlock()
    assert not (store.directory / ".lock").exists()


def test_cluster_start_and_write_failures_get_one_line(fmu, tmp_path, monkeypatch, capsys):
    import distributed

    path = _write(tmp_path, GRID_3X3)
    (tmp_path / "out" / "grid" / "sweep.json").mkdir(parents=True)  # the manifest cannot be renamed there
    assert _sweep(path, fmu, tmp_path / "out", "--no-figures") == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write the sweep's results to" in err, err

    def no_cluster(*args, **kwargs):
        raise OSError("no ports left")

    monkeypatch.setattr(distributed, "LocalCluster", no_cluster)
    assert _sweep(path, fmu, tmp_path / "out2", "--workers", "1", "--no-figures") == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot start a local Dask cluster of 1 workers: OSError: no ports left" in err


def test_a_sweep_refuses_an_fmu_of_other_tooth_counts(tmp_path):
    """The summary's order columns are the paper's Z_r and N: an FMU built for a four-planet gearbox is
    refused in one line, before any point runs; one that records no gearbox (or the paper's) passes."""
    import json as _json
    import zipfile

    from harness.errors import HarnessError
    from harness.sweep.job import _check_tooth_counts

    def fake(name: str, info: dict) -> Path:
        path = tmp_path / name
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("resources/build_info.json", _json.dumps(info))
        return path

    four = fake("four.fmu", {"gearbox": {"rig": {"teeth_ring": 64, "planet_angles_reaction": [0, 1, 2, 3]}}})
    paper = fake("paper.fmu", {"gearbox": {"rig": {"teeth_ring": 65, "planet_angles_reaction": [0, 1, 2]}}})
    _check_tooth_counts([paper, fake("old.fmu", {})])
    with pytest.raises(HarnessError) as info:
        _check_tooth_counts([paper, four])
    assert "\n" not in str(info.value) and "Z_r = 64, N = 4" in str(info.value)

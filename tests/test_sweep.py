"""Operating-map sweeps (``python -m harness sweep``): the distributed result equals the points run one by
one, reruns do no work, interrupted sweeps resume, diverging points are recorded, bad files get one line."""

from __future__ import annotations

import logging
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from fmu_fixtures import ROOT, build_once

from harness import sweep as sweep_mod
from harness.cli import main
from harness.sweep import fmu_sha256, reference_point
from harness.sweep_spec import load_sweep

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
#: the damped gearbox is the control. Which points diverge is taken from the one-by-one runs.
GRID_DIVERGING = """
name = "diverging"
duration = 0.3
settle = 0.1
output_step = 1e-4
[speed]
values = [2000.0, 3000.0]
[torque]
values = [100.0, 1000.0]
[[gearbox]]
name = "damped"
[[gearbox]]
name = "undamped"
parameters = { rayleigh_mass = 0.0, rayleigh_stiffness = 0.0 }
"""

#: Every summary column; compared exactly (same FMU, same inputs, fmi2Reset = a fresh instance).
SUMMARY_COLUMNS = ("fc_hz", "fm_hz", "fc_nominal_hz", "fm_nominal_hz", "segment_start_s", "segment_revolutions",
                   "rms", "peak", "ratio_2x_1x", "amp_1x", "order_1x", "amp_2x", "order_2x", "amp_3x", "order_3x",
                   "order_lo", "order_amp")


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> Path:
    return build_once(tmp_path_factory, "analytic")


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
    # The grid is what the file says, and the summaries are physical: fm = Z_r·fc, the nominal fc close to
    # the measured one, 1×fm the largest of the three harmonics' lines is not assumed.
    from b2b_planetary import DEFAULT_RIG

    assert sorted({k[1] for k in rows}) == [3000.0, 4000.0, 5000.0]
    for r in rows.values():
        assert r["fm_hz"] == pytest.approx(DEFAULT_RIG.teeth_ring * r["fc_hz"], rel=1e-12)
        assert r["fc_hz"] == pytest.approx(r["fc_nominal_hz"], rel=1e-3)
        assert r["ratio_2x_1x"] == pytest.approx(r["amp_2x"] / r["amp_1x"], rel=1e-12)
        assert abs(r["order_1x"] - DEFAULT_RIG.teeth_ring) <= 12 and r["peak"] >= r["rms"] > 0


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
                           "unknown key 'parameters.rayleigh_mas'"),
    "gearbox.range": ("", '[[gearbox]]\nname = "a"\nparameters = { internal_step = 1.0 }',
                      "'parameters.internal_step' = 1.0 s is out of range"),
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


@pytest.mark.slow
def test_killed_sweep_loses_only_points_in_flight(fmu, tmp_path):
    """SIGKILL to the whole sweep (client, scheduler, workers) mid-run: every stored row is whole, and a
    rerun runs exactly the points not stored."""
    grid = GRID_3X3.replace('name = "grid"', 'name = "killed"').replace("count = 3", "count = 6")
    path = _write(tmp_path, grid)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "fmu_src"), str(ROOT)])}
    cmd = [sys.executable, "-m", "harness", "sweep", str(path), "--fmu", str(fmu), "--no-build", "--out", str(out),
           "--workers", "2", "--quiet", "--no-figures"]
    proc = subprocess.Popen(cmd, env=env, cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    points = out / "killed" / "points"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and len(list(points.glob("*.parquet"))) < 4:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep's own process group: client, cluster, workers
        proc.wait(30)
    stored = {p.name: pq.read_table(p).to_pylist()[0] for p in points.glob("*.parquet")}
    assert 4 <= len(stored) < 18 and all(r["status"] == "ok" for r in stored.values())
    assert all(not math.isnan(r["rms"]) for r in stored.values())
    done = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"ran {18 - len(stored)} now (0 failed), {len(stored)} finished before" in done.stdout
    assert len(_table(out, "killed")) == 18

"""Sweep throughput: points per minute on a Dask local cluster of 1 and 2 workers, against plain loops.

One grid of ``--points`` stationary points (speeds 3000-5000 rpm × loads, ``--duration`` s each at a
1e-4 s communication step, as the tests use), run, in this one invocation, round-robin ``--repeat``
times (best of; the machine is shared and noisy):

1. plain loop, cached instance: :func:`tests/sweep_reference.run_points_plain` in this process, one FMU
   instance reused through fmi2Reset as a worker does (the instance is created once per round, timed);
2. plain loop, fresh instance per point: :func:`tests/sweep_reference.reference_point`, what running each point
   as its own ``harness run`` scenario costs (extract + instantiate + free per point);
3. ``run_sweep`` on a new local cluster of 1 worker, then of 2 workers (one thread each), everything
   included (cluster start, FMU upload, first instantiation, the Parquet part files; no figures).

Printed per case: wall time, points per minute end to end, points per minute in steady state (per
worker, its points after the first over the span between its first and last finished point, from the
rows' ``finished_at``, summed over workers: cluster start and first instantiation excluded), and the
per-point overhead against the plain cached loop
(steady-state seconds per point × workers − the plain loop's seconds per point). Scaling = the 2-worker
over the 1-worker points per minute. The last line is
``ppm_plain=<x> ppm_1w=<x> ppm_2w=<x> scaling_2w=<r> overhead_ms_per_point=<x>`` (steady state).

Usage::

    python benchmarks/bench_sweep.py [--fmu dist/BackToBackPlanetary.fmu] [--tables analytic|ltca]
                                     [--points 24] [--duration 0.3] [--repeat 2]

Layer: benchmark (a client of the harness's sweep job; nothing imports it). Uses: build_fmu (build), harness.sweep
(job, spec, store), the test helper tests/sweep_reference.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "fmu_src", ROOT / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from sweep_reference import reference_point, run_points_plain  # noqa: E402

from harness.sweep.job import fmu_sha256, run_sweep  # noqa: E402
from harness.sweep.spec import parse_sweep  # noqa: E402
from harness.sweep.store import SweepStore  # noqa: E402


def _sweep(points: int, duration: float):
    n_speed = 6 if points % 6 == 0 else points
    n_torque = points // n_speed
    torques = [100.0 + 800.0 * i / max(n_torque - 1, 1) for i in range(n_torque)]
    return parse_sweep({"name": "bench", "duration": duration, "settle": 0.1, "output_step": 1e-4,
                        "speed": {"start": 3000.0, "stop": 5000.0, "count": n_speed},
                        "torque": {"values": torques}}, source="bench")


def _steady_ppm(out: Path, name: str) -> float:
    """Sum over workers of (points after its first) / (its first to last finish): start-up excluded."""
    by_worker: dict[str, list[float]] = {}
    for r in SweepStore(out / name).read().to_pylist():
        by_worker.setdefault(r["worker"], []).append(r["finished_at"])
    rates = [60.0 * (len(t) - 1) / (max(t) - min(t)) for t in by_worker.values() if len(t) > 1 and max(t) > min(t)]
    return sum(rates) if rates else math.nan


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", type=Path, default=None, help="FMU to run (default: build one with --tables)")
    parser.add_argument("--tables", default="analytic", help="tables of the FMU built when --fmu is not given")
    parser.add_argument("--points", type=int, default=24, help="grid points (default 24 = 6 speeds x 4 loads)")
    parser.add_argument("--duration", type=float, default=0.3, help="simulated seconds per point (default 0.3)")
    parser.add_argument("--repeat", type=int, default=2, help="rounds, best of (default 2)")
    args = parser.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    try:
        fmu = args.fmu
        if fmu is None:
            from build_fmu import build

            print(f"building the FMU (tables {args.tables}) ...", file=sys.stderr, flush=True)
            fmu = build(tmp / "B2B.fmu", tables=args.tables)
        sweep = _sweep(args.points, args.duration)
        fmus = {Path(fmu): fmu_sha256(fmu)}
        points = sweep.points(fmus, Path(fmu))
        run_points_plain(points[:1], fmus)  # the FMU unpacked and its library loaded once before any timing
        best: dict[str, tuple[float, float]] = {}
        for r in range(args.repeat):
            print(f"round {r + 1}/{args.repeat} ...", file=sys.stderr, flush=True)
            start = time.perf_counter()
            rows = run_points_plain(points, fmus)
            wall = time.perf_counter() - start
            assert all(row["status"] == "ok" for row in rows)
            steady = sorted(row["finished_at"] for row in rows)
            cases = {"plain loop, cached instance": (wall, 60.0 * (len(steady) - 1) / (steady[-1] - steady[0]))}
            start = time.perf_counter()
            for p in points:
                reference_point(p, Path(fmu))
            wall = time.perf_counter() - start
            cases["plain loop, fresh instance per point"] = (wall, 60.0 * len(points) / wall)
            for workers in (1, 2):
                out = tmp / f"out_{r}_{workers}"
                start = time.perf_counter()
                res = run_sweep(sweep, Path(fmu), out, workers=workers, progress=False, figures=False)
                wall = time.perf_counter() - start
                assert res.ran_ok == len(points), res
                cases[f"dask local cluster, {workers} worker{'s' * (workers > 1)}"] = (wall, _steady_ppm(out, "bench"))
            for name, (wall, ppm) in cases.items():  # both numbers of a case from its fastest round
                if name not in best or wall < best[name][0]:
                    best[name] = (wall, ppm)
        n = len(points)
        plain_s = 60.0 / best["plain loop, cached instance"][1]
        print(f"\nsweep of {n} points, {args.duration:g} s simulated each (h = 1e-4 s), FMU {Path(fmu).name}; "
              f"best of {args.repeat}")
        head = f"{'case':<40}{'wall s':>8}{'pts/min':>9}{'steady pts/min':>16}{'overhead ms/pt':>16}"
        print(head)
        print("-" * len(head))
        for name, (wall, ppm) in best.items():
            workers = 2 if "2 workers" in name else 1
            over = (60.0 / ppm * workers - plain_s) * 1e3 if "dask" in name else math.nan
            print(f"{name:<40}{wall:>8.2f}{60.0 * n / wall:>9.0f}{ppm:>16.0f}"
                  f"{'' if math.isnan(over) else f'{over:+.0f}':>16}")
        p1, p2 = best["dask local cluster, 1 worker"][1], best["dask local cluster, 2 workers"][1]
        e1, e2 = (60.0 * n / best[f"dask local cluster, {k}"][0] for k in ("1 worker", "2 workers"))
        print(f"scaling 2 / 1 workers: steady {p2 / p1:.2f}, end to end {e2 / e1:.2f}")
        over1 = (60.0 / p1 - plain_s) * 1e3
        print(f"ppm_plain={60.0 / plain_s:.0f} ppm_1w={p1:.0f} ppm_2w={p2:.0f} scaling_2w={p2 / p1:.2f} "
              f"overhead_ms_per_point={over1:.0f}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The C run time's speed, side by side with the numba kernel it replaced and with the FMU in a fresh process.

Prints, best of ``--repeat`` (the machines are shared and noisy; ratios of runs made side by side are what
count):

1. the library's step on the C run time (``Solver.run``: one ctypes call for the whole run), µs per internal
   step, 1 s at 1500 rpm and 100 N·m, h = 1e-4 s, the paper's LTCA tables;
2. the same run on the last numba commit (``--numba-checkout``: a checkout of the commit before the C run
   time, run in a subprocess with its own source tree first on the path; numba must be installed), and the
   ratio C / numba;
3. the FMU in a fresh process with an empty HOME: instantiate + initialize (s) and the per-communication-step
   cost of fmpy's FMU2Slave loop against the library's ``Solver.step`` loop on the same run time;
4. the FMU's size;
5. (``--schemes``, first) the integrator's options side by side in one process, rounds interleaved: Newmark
   (rho_inf = 1) against generalized-alpha (rho_inf = 0.8), the "mean" output filter, and a communication step
   that is no whole number of internal steps (1.1e-4 s: dense output, one provisional step per call), µs per
   internal step on the torsional and the lateral-torsional rig, and each one's ratio to Newmark.

    python benchmarks/bench_runtime.py [--numba-checkout DIR] [--repeat 3] [--seconds 1] [--schemes-only]

Layer: benchmark (a client of the library's C run time, and of the FMU through fmpy in a fresh process; nothing
imports it). Uses: b2b_planetary (public API); the subprocesses, fmpy and numpy (and, with --numba-checkout, that
checkout's b2b_planetary).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
W = 1500 * 2 * math.pi / 60

_RUN = """
import json, sys, time
import numpy as np
import b2b_planetary as b
solver = b.Solver()
b.simulate(0.01, {w!r}, 100.0, 1e-4, solver=solver)  # warm-up: compile or cache load, tables
best = 1e9
for _ in range({repeat}):
    t0 = time.perf_counter()
    r = b.simulate({seconds!r}, {w!r}, 100.0, 1e-4, solver=solver)
    best = min(best, time.perf_counter() - t0)
print("RESULT " + json.dumps({{"wall": best, "steps": {seconds!r} / solver.dt, "file": b.__file__,
                               "accel_rms": float(np.sqrt(np.mean(r["test_ring_accel"] ** 2)))}}))
"""

_FMU = """
import json, time
t0 = time.perf_counter()
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
md = read_model_description({fmu!r})
vr = {{v.name: v.valueReference for v in md.modelVariables}}
d = extract({fmu!r})
t1 = time.perf_counter()
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
s.instantiate()
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.setReal([vr["arm_torque"]], [100.0])
s.exitInitializationMode()
t2 = time.perf_counter()
ins = [vr["motor_speed"], vr["arm_torque"]]
outs = [vr["test_ring_accel"], vr["reaction_ring_accel"], vr["carrier_speed"]]
n = int(round({seconds!r} / 1e-4))
t3 = time.perf_counter()
for k in range(n):
    s.setReal(ins, [{w!r}, 100.0])
    s.doStep(currentCommunicationPoint=k * 1e-4, communicationStepSize=1e-4)
    s.getReal(outs)
t4 = time.perf_counter()
s.terminate()
s.freeInstance()
print("RESULT " + json.dumps({{"init": t2 - t1, "per_step": (t4 - t3) / n, "load": t1 - t0}}))
"""

_LIB_STEP = """
import json, time
import numpy as np
import b2b_planetary as b
solver = b.Solver()
state = solver.initial_state({w!r}, 100.0)
out = np.zeros(len(solver.output_names))
n = int(round({seconds!r} / 1e-4))
t0 = time.perf_counter()
for k in range(n):
    solver.step(state, {w!r}, 100.0, (k + 1) * 1e-4, out)
print("RESULT " + json.dumps({{"per_step": (time.perf_counter() - t0) / n}}))
"""


def _run(code: str, env: dict | None = None, cwd: Path = ROOT) -> dict:
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env=env, cwd=str(cwd), timeout=3600)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"benchmark subprocess failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}")


def schemes(seconds: float, repeat: int) -> None:
    """Newmark, generalized-alpha, the mean filter and dense output, side by side (rounds interleaved)."""
    import b2b_planetary as b

    rigs = {"torsional": b.DEFAULT_RIG,
            "lateral-torsional": b.load_gearbox(ROOT / "gearboxes" / "hammami-2016-lateral-torsional.toml")}
    cases = {"Newmark (rho_inf 1)": ({}, 1e-4), "generalized-alpha (rho_inf 0.8)": ({"rho_inf": 0.8}, 1e-4),
             "mean output filter": ({"output_filter": "mean"}, 1e-4), "dense output (h = 1.1e-4 s)": ({}, 1.1e-4)}
    for name, rig in rigs.items():
        law = b.default_mesh_law(rig)
        solvers = {case: b.Solver(rig, law, **opts) for case, (opts, _) in cases.items()}
        best = dict.fromkeys(cases, math.inf)
        for case, s in solvers.items():  # warm-up
            b.simulate(0.01, W, 100.0, cases[case][1], solver=s)
        for _ in range(repeat):
            for case, s in solvers.items():
                t0 = time.perf_counter()
                b.simulate(seconds, W, 100.0, cases[case][1], solver=s)
                best[case] = min(best[case], time.perf_counter() - t0)
        base = best["Newmark (rho_inf 1)"]
        print(f"{name} rig, {seconds:g} s at 1500 rpm, 100 N.m, best of {repeat} (us per internal step of 2e-5 s):")
        for case, wall in best.items():
            us = wall / (seconds / solvers[case].dt) * 1e6
            print(f"  {case:34s} {us:7.2f} us   ratio to Newmark {wall / base:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--numba-checkout", type=Path, default=None,
                    help="a checkout of the last numba commit (e.g. git worktree add /tmp/numba 50a8291)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--fmu", type=Path, default=None, help="the FMU (default: build one with build_fmu.py)")
    ap.add_argument("--schemes-only", action="store_true", help="only the integrator's options side by side")
    args = ap.parse_args()
    fmt = {"w": W, "seconds": args.seconds, "repeat": args.repeat}
    schemes(args.seconds, args.repeat)
    if args.schemes_only:
        return

    c = _run(_RUN.format(**fmt))
    c_us = c["wall"] / c["steps"] * 1e6
    print(f"C run time (library, one call):  {c_us:.2f} us per internal step  ({c['file']})")
    if args.numba_checkout is not None:
        old = args.numba_checkout.resolve()
        env = {**os.environ, "PYTHONPATH": f"{old / 'fmu_src'}{os.pathsep}{old}"}
        nb = _run(_RUN.format(**fmt), env=env, cwd=old)
        nb_us = nb["wall"] / nb["steps"] * 1e6
        print(f"numba kernel (last numba commit): {nb_us:.2f} us per internal step  ({nb['file']})")
        print(f"ratio C / numba = {c_us / nb_us:.2f}   (goal: <= 1)   test-ring RMS {c['accel_rms']:.12g} vs "
              f"{nb['accel_rms']:.12g} m/s2")

    fmu = args.fmu
    with tempfile.TemporaryDirectory() as tmp:
        if fmu is None:
            fmu = Path(tmp) / "BackToBackPlanetary.fmu"
            subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out", str(fmu)], check=True,
                           capture_output=True)
        home = Path(tmp) / "home"
        home.mkdir()
        env = {**os.environ, "HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache")}
        runs = [_run(_FMU.format(fmu=str(fmu), **fmt), env=env) for _ in range(args.repeat)]
        init = min(r["init"] for r in runs)
        fmu_step = min(r["per_step"] for r in runs)
        lib_step = min(_run(_LIB_STEP.format(**fmt))["per_step"] for _ in range(args.repeat))
        print(f"FMU first instantiate + initialize, fresh process, empty HOME: {init * 1e3:.1f} ms   (goal: < 100 ms)")
        print(f"per communication step (h = 1e-4): fmpy FMU2Slave {fmu_step * 1e6:.1f} us, library Solver.step "
              f"{lib_step * 1e6:.1f} us, ratio {fmu_step / lib_step:.2f}")
        print(f"FMU size: {fmu.stat().st_size / 1024:.0f} KiB ({fmu.name})")
        written = list(home.rglob("*"))
        print(f"files written under the empty HOME: {len(written)}")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"(benchmark wall time {time.perf_counter() - t0:.0f} s)")

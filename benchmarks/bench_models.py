"""The C run time's cost per internal step for each model and layout, side by side.

Each case runs ``--seconds`` of simulated time at constant inputs (the rig: 1500 rpm, 100 N·m; a stage: its
input at 1500 rpm, 100 N·m on its output) through ``Solver.run`` (one ctypes call for the whole run, the
paper's LTCA tables, dt = 2e-5 s, outputs every 1e-4 s). The cases take turns ``--repeat`` times and the best
CPU time of each is kept (the machines are shared and noisy: the ratios to the torsional rig, measured side by
side, are what count).

    python benchmarks/bench_models.py [--repeat 5] [--seconds 0.5]

Layer: benchmark (a client of the library's C run time; nothing imports it). Uses: b2b_planetary (public API).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import b2b_planetary as b

ROOT = Path(__file__).resolve().parents[1]
W = 1500 * 2 * math.pi / 60


def cases() -> dict[str, b.Rig]:
    files = ROOT / "gearboxes"
    stage = b.load_gearbox(files / "single-stage-example.toml")
    return {"torsional rig (12 DOF)": b.load_gearbox(files / "hammami-2016.toml"),
            "lateral-torsional rig (36 DOF)": b.load_gearbox(files / "hammami-2016-lateral-torsional.toml"),
            "torsional stage (6 DOF)": dataclasses.replace(stage, model="torsional"),
            "lateral-torsional stage (18 DOF)": stage}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=0.5)
    args = parser.parse_args()
    solvers = {name: b.Solver(rig, b.default_mesh_law(rig)) for name, rig in cases().items()}
    for s in solvers.values():
        b.simulate(0.01, W, 100.0, 1e-4, solver=s)  # warm-up: the run time's build, the tables
    best = dict.fromkeys(solvers, math.inf)
    for _ in range(args.repeat):
        for name, s in solvers.items():
            t0 = time.process_time()
            b.simulate(args.seconds, W, 100.0, 1e-4, solver=s)
            best[name] = min(best[name], time.process_time() - t0)
    base = next(iter(best.values()))
    print(f"{'case':34s} {'us/internal step':>17s} {'ratio':>7s}")
    for name, cpu in best.items():
        per_step = cpu / (args.seconds / solvers[name].dt) * 1e6
        print(f"{name:34s} {per_step:17.2f} {cpu / base:7.2f}")


if __name__ == "__main__":
    main()

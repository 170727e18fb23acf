"""Solver speed: real-time factor of the Newmark kernel, and speed-up over scipy's solve_ivp.

Runs 5 s of simulated time at the default internal step (1500 rpm, 100 N·m), then LSODA with the
analytic Jacobian on the same equations over a shorter span, at an accuracy matched to the Newmark
run's (both measured against a fine Newmark reference). Prints as its last line
``rtf=<simulated s per wall s> speedup_vs_solve_ivp=<ratio>``. Wall times are the best of
``--repeat`` runs: the machines are shared and noisy.

    python benchmarks/bench_solver.py [--seconds 5] [--ivp-span 0.002] [--repeat 3] [--law ltca|analytic]

Layer: benchmark (a client of the library; nothing imports it). Uses: b2b_planetary (public API, geometry, solvers);
numpy.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import b2b_planetary as b
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.solvers.ode_reference import solve_reference

W = 1500 * RAD_S_PER_RPM


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated time of the Newmark run (s)")
    ap.add_argument("--ivp-span", type=float, default=0.002, help="simulated time of the solve_ivp run (s)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--law", choices=("ltca", "analytic"), default="ltca")
    args = ap.parse_args()

    law = b.default_mesh_law() if args.law == "ltca" else b.AnalyticMeshLaw()
    solver = b.Solver(mesh_law=law)
    b.simulate(0.01, W, 100.0, 1e-4, solver=solver)  # JIT warm-up (compile or cache load)
    wall, _ = _best(lambda: b.simulate(args.seconds, W, 100.0, 1e-4, solver=solver), args.repeat)
    rtf = args.seconds / wall
    steps = args.seconds / solver.dt
    print(f"newmark: {args.seconds:g} s simulated in {wall:.3f} s (dt = {solver.dt:g} s, "
          f"{wall / steps * 1e6:.2f} us/step), rtf = {rtf:.2f}")

    # Accuracy of the Newmark run at the default step, against a fine-step Newmark reference.
    t_eval = np.linspace(0.0, args.ivp_span, 21)
    g = solver.model.projection
    fine = b.Solver(mesh_law=law, dt=solver.dt / 16).run(t_eval, W, 100.0)["transmission_error"]
    ours = solver.run(t_eval, W, 100.0)["transmission_error"]
    scale = np.max(np.abs(fine - fine[0]))
    err_newmark = np.max(np.abs(ours - fine)) / scale
    # LSODA tolerance matched: loosen rtol until its error reaches the Newmark run's.
    chosen = None
    for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        t0 = time.perf_counter()
        u = solve_reference(solver, W, 100.0, t_eval, method="LSODA", rtol=rtol, atol=1e-16)
        wall_ivp = time.perf_counter() - t0
        err_ivp = np.max(np.abs(u @ g.T - fine)) / scale
        print(f"solve_ivp LSODA rtol={rtol:g}: {args.ivp_span:g} s in {wall_ivp:.2f} s, error {err_ivp:.2e} "
              f"(newmark {err_newmark:.2e})")
        if err_ivp <= err_newmark:
            chosen = wall_ivp
            break
        chosen = wall_ivp
    rtf_ivp = args.ivp_span / chosen
    print(f"rtf={rtf:.2f} speedup_vs_solve_ivp={rtf / rtf_ivp:.0f}")


if __name__ == "__main__":
    main()

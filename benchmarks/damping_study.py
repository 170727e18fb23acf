"""Damping study (issue 19): the paper's Rayleigh damping against viscous mesh damping (zeta = 0.02, 0.05, 0.1,
Rayleigh off) on the paper's scenarios, through the library (the FMU's compiled step, the harness's input
timing) and the harness's analysis: the first-period peak, the largest lines near 1x and 2x fm (orders
65 +- 3 and 130 +- 3) and their ratio at 100-900 N·m, and the variable-load run's dominant line. Nothing is
tuned. About a minute.

    python benchmarks/damping_study.py [OUT.json]

Layer: benchmark (a client of the library and the harness; nothing imports it). Uses: b2b_planetary (public API),
harness (analysis, scenario, paper.library); numpy.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from b2b_planetary import DEFAULT_RIG, Solver
from harness.analysis import analyse
from harness.paper.library import library_run
from harness.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "harness" / "scenarios"
LOADS = (100, 300, 500, 700, 900)


def line(a, order: float) -> tuple[float, float]:
    """(amplitude m/s², carrier order) of the largest spectral line within 3 orders of ``order``."""
    orders = a.spectrum.freq if a.in_orders else a.spectrum.freq / a.fc
    amp = np.where(np.abs(orders - order) <= 3, a.spectrum.amp, -1.0)
    i = int(np.argmax(amp))
    return float(a.spectrum.amp[i]), float(orders[i])


def main() -> None:
    law = Solver().mesh_law
    cases = {"rayleigh (paper)": DEFAULT_RIG}
    for zeta in (0.02, 0.05, 0.1):
        cases[f"mesh zeta={zeta}"] = dataclasses.replace(DEFAULT_RIG, rayleigh_stiffness=0.0, rayleigh_mass=0.0,
                                                         mesh_damping_ratio=zeta)
    results = {}
    for name, rig in cases.items():
        solver = Solver(rig=rig, mesh_law=law)
        res: dict = {}
        for tq in LOADS:
            scenario = load_scenario(SCENARIOS / f"stationary-{tq}.toml")
            a = analyse(scenario, library_run(scenario, solver))
            (l1, o1), (l2, o2) = line(a, 65), line(a, 130)
            res[tq] = {"peak_period": a.peak_period, "line_1x": l1, "order_1x": o1, "line_2x": l2, "order_2x": o2,
                       "ratio_2x_1x": a.ratio_2x_1x}
        scenario = load_scenario(SCENARIOS / "variable-load.toml")
        a = analyse(scenario, library_run(scenario, solver))
        res["variable"] = {"dominant_hz_amp": a.dominant, "ratio_2x_1x": a.ratio_2x_1x}
        results[name] = res
        peak = res[100]["peak_period"]
        ratios = " / ".join(f"{res[tq]['ratio_2x_1x']:.3f}" for tq in LOADS)
        growth = res[900]["line_1x"] / res[100]["line_1x"]
        print(f"{name:18s} peak at 100 N·m {peak[0]:+.1f}/{peak[1]:+.1f} m/s²; 2x/1x at 100..900 N·m {ratios}; "
              f"1x line x{growth:.1f} from 100 to 900 N·m; variable-load dominant "
              f"{res['variable']['dominant_hz_amp'][0]:.1f} Hz, {res['variable']['dominant_hz_amp'][1]:.2f} m/s²",
              flush=True)
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("damping_study.json")
    out.write_text(json.dumps(results, default=float, indent=1))
    print(f"written {out}")


if __name__ == "__main__":
    main()

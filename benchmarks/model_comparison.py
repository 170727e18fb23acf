"""Model comparison (issue 19): the torsional model and the lateral–torsional (LT) model of the paper's rig, each
with four damping cases — (i) the paper's Rayleigh, (ii)–(iv) viscous mesh damping zeta = 0.02, 0.05, 0.1 with
Rayleigh off; the LT model keeps the bearing dashpots of gearboxes/hammami-2016-lateral-torsional.toml in all
four — on the paper's scenarios (stationary 100–900 N·m, variable load), through the library (the FMU's compiled
step, the harness's input timing: harness.paper.library.library_run) and the harness's analysis. Per case: the
test-ring peak over the first carrier period at 100 N·m; the largest lines near 1×fm and 2×fm (orders 65 ± 3,
130 ± 3) and their ratio at each load; the 1×fm line's growth 100 → 900 N·m; the variable-load run's dominant
line; whether the paper's load effect shows. The LT cases run twice: with the scenarios' 1e-4 s output step
(what the paper job's FMU runs read) and with the outputs read every 2e-5 s (the internal step), because the LT
housing outputs carry ~10 kHz content that 1e-4 s sampling folds near 1×fm, where the clamped test ring's lines
are weak (docs/lateral-torsional.md). Per model: the natural frequencies below 3 kHz at 100 N·m with their
types. The quantities are harness.paper.models's, the paper job's comparison section's. Nothing is tuned.

In the LT model ``test_ring_accel`` is the housing's fixed-frame tangential acceleration at the sensor angle (no
modelling window). Supersedes benchmarks/damping_study.py (kept as it was: its torsional numbers are this
script's torsional cases, number for number). About three minutes (the LT step costs ~5x the torsional one).

    python benchmarks/model_comparison.py [OUT.json] [--md OUT.md] [--models torsional,lateral-torsional] [--jobs N]
                                          [--no-fine]

Layer: benchmark (a client of the library and the harness's paper job; nothing imports it). Uses: b2b_planetary
(public API), harness (analysis, paper.job, paper.library, paper.models, paper.values).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from harness.paper import models as pm

LOADS = (100.0, 300.0, 500.0, 700.0, 900.0)
SCENARIOS = tuple(f"stationary-{load:.0f}" for load in LOADS) + ("variable-load",)


#: The lateral–torsional cases again with every output read at the internal step (2e-5 s), not the scenarios'
#: 1e-4 s: the housing outputs carry content near 10 kHz that a 1e-4 s sampling folds near 1×fm, where the test
#: ring's lines are weak (docs/lateral-torsional.md, "Sample the housing outputs finely").
FINE = ("lateral-torsional", 2e-5)
FINE_KEY = "lateral-torsional, sampled every 2e-5 s"


def run_case(model: str, case: str, output_step: float | None = None) -> dict:
    """The numbers of one (model, damping case): every scenario of :data:`SCENARIOS` through the library
    (``output_step``: the outputs read at this step instead of the scenarios' 1e-4 s)."""
    import dataclasses

    from b2b_planetary import Solver, default_mesh_law
    from harness.analysis import analyse
    from harness.paper.job import paper_scenarios
    from harness.paper.library import library_run

    start = time.perf_counter()
    rig = pm.damping_cases(pm.model_rig(model))[case]
    solver = Solver(rig=rig, mesh_law=default_mesh_law())  # the paper's gears: one LTCA table for both models
    scenarios = paper_scenarios()
    if output_step is not None:
        scenarios = {n: dataclasses.replace(s, output_step=output_step) for n, s in scenarios.items()}
    analysed = {name: analyse(scenarios[name], library_run(scenarios[name], solver)) for name in SCENARIOS}
    stationary = {load: analysed[f"stationary-{load:.0f}"] for load in LOADS}
    numbers = pm.model_numbers(stationary, analysed["variable-load"], None)
    numbers["wall_time_s"] = time.perf_counter() - start
    return numbers


def run_modes(model: str) -> list[dict]:
    from b2b_planetary import default_mesh_law

    return pm.mode_rows(model, pm.model_rig(model), default_mesh_law(), 100.0)


def _fmt_peak(p) -> str:
    return f"{p[0]:+.1f} / {p[1]:+.1f}"


def _amp(x: float) -> str:
    """m/s², small lines kept readable: 3 decimals from 0.1 up, else 2 significant digits."""
    return f"{x:.3f}" if abs(x) >= 0.1 else f"{x:.2g}"


def tables(results: dict) -> str:
    """The Markdown tables, one per quantity, of ``results`` (:func:`main`'s JSON)."""
    from harness.paper import values as pv

    cases = [(m, c) for m, by_case in results["cases"].items() for c in by_case]
    title = {**pm.MODEL_TITLES, FINE_KEY: "lateral–torsional sampled every 2e-5 s"}
    name = {(m, c): f"{title[m]}, {c}" for m, c in cases}
    num = {(m, c): results["cases"][m][c] for m, c in cases}
    by_load = {k: {r["arm_torque_Nm"]: r for r in v["loads"]} for k, v in num.items()}
    loads = " | ".join(f"{load:g} N·m" for load in LOADS)
    sep = "|---|" + "---|" * len(LOADS)
    sim, exp = results["paper"]["peak_sim_m_s2"], results["paper"]["peak_exp_m_s2"]
    out = ["### Test-ring peak over the first carrier period, 100 N·m (m/s²)", "",
           f"Paper: simulated ±{sim[0]:g}, measured +{exp[0]:g} / {exp[1]:g}.", "",
           "| case | peak (max / min) |", "|---|---|"]
    out += [f"| {name[k]} | {_fmt_peak(num[k]['peak_100_Nm_m_s2'])} |" for k in cases]
    for key, title in (("line_1x", f"Largest line near 1×fm (orders {65 - pm.HALF_WIDTH}–{65 + pm.HALF_WIDTH}), "
                                   "m/s² (order)"),
                       ("line_2x", f"Largest line near 2×fm (orders {130 - pm.HALF_WIDTH}–{130 + pm.HALF_WIDTH}), "
                                   "m/s² (order)")):
        out += ["", f"### {title}", ""]
        if key == "line_1x":
            out += ["Paper (Fig. 11): the 1×fm line stays within 0–4 m/s² at every load, the 2×fm line grows with "
                    "load.", ""]
        out += [f"| case | {loads} |", sep]
        out += [f"| {name[k]} | " + " | ".join(f"{_amp(by_load[k][load][key]['amp_m_s2'])} "
                                                 f"({by_load[k][load][key]['order']:.0f})" for load in LOADS) + " |"
                for k in cases]
    out += ["", "### Largest line below 2.5 kHz at each load, Hz (order) m/s²", "",
            f"Paper (Fig. 8, 100 N·m): {pv.LARGEST_NEAR_HARMONIC_HZ[1]:g} Hz, order 66.", "",
            f"| case | {loads} |", sep]
    out += [f"| {name[k]} | " + " | ".join(f"{by_load[k][load]['dominant']['freq_hz']:.1f} "
                                             f"({by_load[k][load]['dominant']['order']:.0f}) "
                                             f"{_amp(by_load[k][load]['dominant']['amp_m_s2'])}" for load in LOADS)
            + " |" for k in cases]
    out += ["", "### 2×fm / 1×fm ratio of those lines (in brackets: the harness's ±12-order ratio)", "",
            f"| case | {loads} |", sep]
    out += [f"| {name[k]} | " + " | ".join(f"{by_load[k][load]['ratio_2x_1x']:.3f} "
                                             f"({by_load[k][load]['harness_ratio_2x_1x']:.3f})" for load in LOADS)
            + " |" for k in cases]
    out += ["", "### Line growth 100 → 900 N·m and the paper's load effect", "",
            f"| case | 1×fm line | 2×fm line | 1×fm ≥ {pm.PAPER_LINE_SCALE_M_S2:g} m/s² at 100 N·m | "
            "1×fm in 0–4 m/s² | 2×fm rises | 2×/1× rises | load effect |",
            "|---|---|---|---|---|---|---|---|"]
    yes = {True: "yes", False: "no"}
    for k in cases:
        e = num[k]["load_effect"]
        flags = " | ".join(yes[e[c]] for c in ("on_paper_scale", "1x_within_paper_range", "2x_rises", "ratio_rises"))
        out.append(f"| {name[k]} | ×{num[k]['growth_1x_100_to_900']:.2f} | ×{num[k]['growth_2x_100_to_900']:.2f} | "
                   f"{flags} | {'reproduced' if e['reproduced'] else 'not reproduced'} |")
    out += ["", "### Variable-load run: dominant line", "",
            f"Paper (Fig. 14): {results['paper']['variable_dominant_hz']:g} Hz, the 2×fm sideband order 129.", "",
            "| case | Hz | order | m/s² |", "|---|---|---|---|"]
    for k in cases:
        v = num[k]["variable_load"]
        out.append(f"| {name[k]} | {v['dominant_hz']:.1f} | {v['dominant_order']:.1f} | "
                   f"{_amp(v['dominant_amp_m_s2'])} |")
    for m, modes in results["modes"].items():
        out += ["", f"### Natural frequencies below {pm.F_MAX_HZ:g} Hz at 100 N·m: {pm.MODEL_TITLES[m]} model", "",
                "| f (Hz) | multiplicity | type |", "|---|---|---|"]
        out += [f"| {r['frequency_hz']:.1f} | {r['multiplicity']} | {r['type']} |" for r in modes]
    per_case = ", ".join(f"{name[k]} {num[k]['wall_time_s']:.0f} s" for k in cases)
    out += ["", f"Wall time: {results['wall_time_s']:.0f} s ({per_case})."]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", nargs="?", type=Path, default=Path("model_comparison.json"), help="JSON written")
    p.add_argument("--md", type=Path, default=None, help="also write the Markdown tables here")
    p.add_argument("--models", default=",".join(pm.MODELS), help="comma-separated: torsional, lateral-torsional")
    p.add_argument("--jobs", type=int, default=1, help="cases run in parallel processes (default 1)")
    p.add_argument("--no-fine", action="store_true",
                   help="skip the lateral-torsional cases sampled every 2e-5 s (FINE)")
    args = p.parse_args(argv)
    models = [m.strip() for m in args.models.split(",") if m.strip()]
    bad = [m for m in models if m not in pm.MODELS]
    if bad:
        p.error(f"unknown model(s) {', '.join(bad)}: one of {', '.join(pm.MODELS)}")
    start = time.perf_counter()
    from b2b_planetary import DEFAULT_RIG

    cases = list(pm.damping_cases(DEFAULT_RIG))
    keys = [(m, c, None) for m in models for c in cases]
    if FINE[0] in models and not args.no_fine:
        keys += [(FINE[0], c, FINE[1]) for c in cases]
    if args.jobs > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            futures = {k: pool.submit(run_case, *k) for k in keys}
            done = {k: f.result() for k, f in futures.items()}
    else:
        done = {}
        for k in keys:
            done[k] = run_case(*k)
            print(f"{k[0]}, {k[1]}{'' if k[2] is None else f', outputs every {k[2]:g} s'}: "
                  f"{done[k]['wall_time_s']:.1f} s", flush=True)
    by_model: dict[str, dict] = {}
    for (m, c, step), numbers in done.items():
        by_model.setdefault(m if step is None else FINE_KEY, {})[c] = numbers
    from harness.paper import values as pv

    results = {
        "paper": {"peak_sim_m_s2": pv.PEAK_ACCEL_SIM, "peak_exp_m_s2": pv.PEAK_ACCEL_EXP,
                  "variable_dominant_hz": pv.VARIABLE_LOAD_DOMINANT_HZ, "line_1x_range_m_s2": pm.PAPER_1X_RANGE_M_S2},
        "cases": by_model,
        "modes": {m: run_modes(m) for m in models},
    }
    results["wall_time_s"] = time.perf_counter() - start
    md = tables(results)
    print(md)
    args.out.write_text(json.dumps(results, indent=1, default=float) + "\n")
    print(f"written {args.out}")
    if args.md is not None:
        args.md.write_text(md + "\n")
        print(f"written {args.md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

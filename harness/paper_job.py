"""The main job: run every bundled scenario through the FMU, redraw the paper's figures from the
results and write ``<out>/report.md`` with our numbers against the paper's."""

from __future__ import annotations

import json
import time as wallclock
from pathlib import Path

import numpy as np

from . import figures
from . import paper_values as pv
from . import signal as sig
from .analysis import CaseAnalysis, analyse
from .library import modal_rows, stiffness_harmonics, stiffness_over_time, stiffness_summary
from .report import compare, modal_markdown, write_report
from .runner import HarnessError, ensure_fmu, load_result, read_limits, run_scenarios
from .scenario import Scenario, bundled_scenarios, load_scenario

__all__ = ["paper_scenarios", "paper_job", "make_report"]

STATIONARY = {load: f"stationary-{load:.0f}" for load in pv.LOADS_NM}


def paper_scenarios(limits=None) -> dict[str, Scenario]:
    """The bundled scenarios, by name."""
    kwargs = {} if limits is None else {"limits": limits}
    return {name: load_scenario(p, **kwargs) for name, p in bundled_scenarios().items()}


def paper_job(
    out: Path, *, jobs: int = 2, fmu: Path | None = None, build: bool = True, tables: str | None = None
) -> Path:
    """Run everything and write the report; returns the report path."""
    start = wallclock.perf_counter()
    out = Path(out)
    scenarios = paper_scenarios()  # checked against the harness limits before any build
    fmu_path = _given_fmu(fmu, build, tables)
    limits = read_limits(fmu_path)
    for s in scenarios.values():
        s.check_limits(limits)
    print(f"running {len(scenarios)} scenarios through {fmu_path} with {jobs} job(s) ...", flush=True)
    run_scenarios(list(scenarios.values()), fmu_path, out, jobs=jobs)
    return make_report(out, scenarios, started=start)


def _given_fmu(fmu: Path | None, build: bool, tables: str | None) -> Path:
    from .runner import DEFAULT_FMU

    path = Path(fmu) if fmu is not None else DEFAULT_FMU
    if build:
        return ensure_fmu(path, tables=tables)
    if not path.exists():
        raise HarnessError(f"no FMU at {path} (and --no-build given)")
    return path


def make_report(out: Path, scenarios: dict[str, Scenario], *, started: float | None = None) -> Path:
    """Analyse the results in ``out``, draw the figures into ``out/figures``, write report.md."""
    out = Path(out)
    figdir = out / "figures"
    start = started if started is not None else wallclock.perf_counter()
    notes: list[str] = []
    figs: list[tuple[str, Path]] = []

    data = {name: load_result(out / f"{name}.csv") for name in scenarios if (out / f"{name}.csv").exists()}
    runs = [
        json.loads((out / f"{name}.json").read_text())
        for name in scenarios
        if (out / f"{name}.json").exists()
    ]
    stationary: dict[float, CaseAnalysis] = {
        load: analyse(scenarios[name], data[name]) for load, name in STATIONARY.items() if name in data
    }

    # Figs. 5-6 and 9-10: mesh stiffness, from the library's contact analysis.
    panels = [
        (f"{m.capitalize()} meshes, test set, 100 N·m", stiffness_over_time(m, 100.0))
        for m in ("sun-planet", "ring-planet")
    ]
    source = "library LTCA (b2b_planetary.mesh_stiffness)"
    load_panels = [
        (
            f"{m.capitalize()} 1, test set",
            {
                f"{load:g} N·m": stiffness_over_time(m, load, planets=(1,), t_end=0.01)[
                    f"{'Sun' if m == 'sun-planet' else 'Ring'}-Planet1"
                ]
                for load in pv.LOADS_NM
            },
        )
        for m in ("sun-planet", "ring-planet")
    ]
    stiff_rows = stiffness_summary(100.0)
    harmonics = {load: {m: stiffness_harmonics(m, load) for m in ("sun-planet", "ring-planet")}
                 for load in pv.LOADS_NM}
    figs.append(
        (
            "Figs. 5–6: mesh stiffness of the three test-set planets, 100 N·m, 1500 rpm",
            figures.stiffness_curves(
                panels,
                figdir / "fig5_6_stiffness_planets.png",
                suptitle=f"Mesh stiffness, 1500 rpm ({source})",
                paper_ranges=[pv.STIFFNESS_RANGE_SUN_PLANET, pv.STIFFNESS_RANGE_RING_PLANET],
            ),
        )
    )
    figs.append(
        (
            "Figs. 9–10: planet-1 mesh stiffness for the five loads",
            figures.stiffness_curves(
                load_panels,
                figdir / "fig9_10_stiffness_loads.png",
                suptitle=f"Mesh stiffness of planet 1 against load, 1500 rpm ({source})",
            ),
        )
    )

    base = stationary.get(100.0)
    if base is not None:
        seg = base.segment
        n_tc = int(round(1.0 / base.fc / (base.time[1] - base.time[0])))
        t1 = base.time[seg][:n_tc]
        figs.append(
            (
                "Fig. 7: test-ring acceleration over one carrier period, 100 N·m",
                figures.ring_accel_period(
                    t1,
                    base.accel[seg][:n_tc],
                    base.fc,
                    figdir / "fig7_ring_accel.png",
                    title="Test-ring acceleration, 100 N·m, 1500 rpm (Fig. 7)",
                ),
            )
        )
        figs.append(
            (
                "Fig. 8: spectrum at 100 N·m with the paper's zooms",
                figures.spectrum_zooms(
                    base.spectrum,
                    base.families,
                    figdir / "fig8_spectrum.png",
                    title="Test-ring acceleration spectrum, 100 N·m, 1500 rpm (Fig. 8)",
                ),
            )
        )
    if len(stationary) >= 2:
        loads, freq, amp = sig.waterfall({k: a.spectrum for k, a in stationary.items()}, f_max=2500.0)
        fm = next(iter(stationary.values())).fm
        figs.append(
            (
                "Fig. 11: spectra for the five loads",
                figures.load_waterfall(loads, freq, amp, fm, figdir / "fig11_waterfall.png"),
            )
        )

    variable = None
    if "variable-load" in data:
        sc, d = scenarios["variable-load"], data["variable-load"]
        variable = analyse(sc, d)
        tt = np.linspace(0, sc.duration, 1001)
        figs.append(
            (
                "Fig. 12: the arm torque of the variable-load run (shape chosen, see the scenario file)",
                figures.torque_profile(
                    tt,
                    sc.torque.at(tt),
                    figdir / "fig12_torque.png",
                    note="raised cosine 100 → 750 → 100 N·m: the paper's curve is lost, "
                    "only its axes (0–5 s, 0–800 N·m) survive",
                ),
            )
        )
        key = "mesh_stiffness_test_sun_planet1"
        if key in d:
            figs.append(
                (
                    "Fig. 13: sun–planet 1 mesh stiffness through the variable-load run (FMU output)",
                    figures.stiffness_variable_load(
                        d["time"], d[key], figdir / "fig13_stiffness_variable.png"
                    ),
                )
            )
        else:
            notes.append(f"Fig. 13 not drawn: the FMU has no output `{key}`.")
        figs.append(
            (
                "Fig. 14: spectrum of the variable-load run",
                figures.variable_load_spectrum(
                    variable.spectrum, variable.fm, figdir / "fig14_spectrum_variable.png"
                ),
            )
        )

    run_up = None
    if "run-up" in data:
        sc, d = scenarios["run-up"], data["run-up"]
        run_up = analyse(sc, d)
        seg = run_up.segment
        figs.append(
            (
                "Run-up 600 → 1500 rpm (beyond the paper): spectrogram and order-tracked spectrum",
                figures.run_up_orders(
                    d["time"][seg],
                    d["test_ring_accel"][seg],
                    sc.speed_rpm.at(d["time"][seg]),
                    run_up.spectrum,
                    run_up.families,
                    figdir / "run_up_orders.png",
                ),
            )
        )

    modal = modal_rows(100.0)
    modal_md = modal_markdown(modal, 100.0)

    rows = compare(stationary, variable, run_up, modal, stiff_rows, harmonics)
    missing = [n for n in scenarios if n not in data]
    if missing:
        notes.append(f"Scenarios without results: {', '.join(missing)}.")
    report = write_report(
        out / "report.md",
        rows=rows,
        figures=figs,
        runs=runs,
        modal_md=modal_md,
        notes=notes,
        wall_time=wallclock.perf_counter() - start,
    )
    print(f"report: {report}")
    return report

"""Command line: ``python -m harness COMMAND ...`` (paper, run, report, modes, stiffness, identify, sweep,
system; ``--help`` on each).

Layer: cli (the command line). Uses: base (errors, scenario), fmu (archive, checks, runner), paper (figures,
identify, job, library, models, values), sweep (job, spec), system (job); b2b_planetary (public API, geometry,
solvers), build_fmu; libcosimpy.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time as wallclock
from pathlib import Path

from .errors import HarnessError
from .fmu.archive import DEFAULT_FMU
from .scenario import ScenarioError, bundled_scenarios

__all__ = ["main", "build_parser"]


def _torque(text: str) -> float:
    """argparse type: an arm torque >= 0 (N·m); its upper bound is the gearbox's own (:func:`_check_torque`)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"torque must be a finite number >= 0 N·m, got {text}")
    return value


def _at_least_one(option: str):
    """argparse type: an integer >= 1; the error names ``option``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"{option} must be >= 1, got {value}")
        return value

    return parse


_jobs = _at_least_one("--jobs")

#: What ``paper --models`` accepts (harness.paper.models.MODELS, not imported here: the CLI starts light).
MODEL_NAMES = ("torsional", "lateral-torsional")


def _models(text: str) -> tuple[str, ...]:
    """argparse type: comma-separated model names, "torsional" among them."""
    names = tuple(dict.fromkeys(part.strip() for part in text.split(",") if part.strip()))
    unknown = [n for n in names if n not in MODEL_NAMES]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown model(s) {', '.join(unknown)}: give {', '.join(MODEL_NAMES)}")
    if "torsional" not in names:
        raise argparse.ArgumentTypeError("--models must include torsional (the paper's model, the report's subject)")
    return names


#: What ``--tables`` accepts (build_fmu.TABLE_CHOICES, not imported here: the CLI starts light).
TABLE_CHOICES = ("ltca", "analytic")


class _Parser(argparse.ArgumentParser):
    """argparse with the harness's bad-input contract: one line naming the option, exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (--help for usage)\n")


def _add_fmu_options(p: argparse.ArgumentParser, columns: str = "the CSV columns") -> None:
    p.add_argument(
        "--fmu",
        type=Path,
        default=None,
        help=f"FMU to run, as it is: it must exist unless --build (default "
        f"{DEFAULT_FMU.relative_to(DEFAULT_FMU.parent.parent)}; "
        "with --fmi-version 3 dist/BackToBackPlanetary-fmi3.fmu; the default FMU is built with build_fmu.py "
        "when missing, built with other --tables or from other sources)",
    )
    build = p.add_mutually_exclusive_group()
    build.add_argument("--build", action="store_true",
                       help="build the --fmu FMU too when it is missing or stale (the default FMU is built anyway)")
    build.add_argument("--no-build", action="store_true", help="never build: fail if the FMU is missing")
    p.add_argument(
        "--tables",
        choices=TABLE_CHOICES,
        default=None,
        help="mesh-law tables when building: 'ltca' (the contact analysis, default) or 'analytic' (fast)",
    )
    p.add_argument(
        "--fmi-version",
        type=int,
        choices=(2, 3),
        default=2,
        help="drive the FMI 2.0 FMU (default) or the FMI 3.0 one (default dist/BackToBackPlanetary-fmi3.fmu, "
        f"built with build_fmu.py --fmi-version 3); {columns} are the same",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="python -m harness",
        description="Drive the back-to-back planetary FMU through fmpy and reproduce the studies of "
        "Hammami et al. (stationary loads, variable load, run-up), with figures and a report.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    _add_run_commands(sub)
    _add_library_commands(sub)
    _add_sweep_and_system_commands(sub)
    return parser


#: Where ``harness run`` writes without --out: a folder per scenario (never the paper job's results/).
RUNS_DIR = Path("runs")


def _add_run_commands(sub) -> None:
    """paper, run, report: the scenarios through the FMU."""
    p = sub.add_parser(
        "paper",
        help="the main job: every bundled scenario, all figures, report.md",
        description="Run every bundled scenario through the FMU (in parallel), draw the paper's "
        "figures and write OUT/report.md with our numbers against the paper's.",
    )
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results)")
    p.add_argument("--jobs", type=_jobs, default=2, help="scenarios run in parallel processes (default: 2)")
    p.add_argument("--models", type=_models, default=None,
                   help="comma-separated models: torsional (the paper's; always) and lateral-torsional (the "
                   "stationary and variable-load scenarios also through the FMU of "
                   "gearboxes/hammami-2016-lateral-torsional.toml, into OUT/lateral-torsional/, and the report's "
                   "section comparing them; read every 2e-5 s, they take the job from ~20 s to ~60 s); default: "
                   "torsional,lateral-torsional")
    _add_fmu_options(p)

    p = sub.add_parser(
        "run",
        help="run scenario file(s): OUT/<name>.csv and OUT/<name>.json",
        description="Run one or more scenario TOML files (or bundled names: "
        f"{', '.join(bundled_scenarios())}) through the FMU. Units: a scenario's speed in rpm (the FMU's "
        "motor_speed input and the library take rad/s: 1500 rpm = 157.08 rad/s), torque in N·m, times in s.",
    )
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO.toml", help="scenario file or bundled name")
    p.add_argument("--out", type=Path, default=None,
                   help=f"output directory (default: {RUNS_DIR}/<scenario name>/, one folder per scenario)")
    p.add_argument("--jobs", type=_jobs, default=1, help="scenarios run in parallel processes (default: 1)")
    _add_fmu_options(p)

    p = sub.add_parser(
        "report",
        help="redraw figures and report.md from the results already in OUT",
        description="Analyse the CSVs of the bundled scenarios in OUT and rewrite the figures and "
        "OUT/report.md, without running anything.",
    )
    p.add_argument("--out", type=Path, default=Path("results"), help="results directory (default: results)")


def _add_torque_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--gearbox", type=Path, default=None, metavar="FILE",
                   help="gearbox description file (TOML; default gearboxes/hammami-2016.toml, the paper's rig)")
    p.add_argument("--torque", type=_torque, default=100.0,
                   help="arm torque in N·m, within the range the gearbox's mesh tables cover, the FMU's declared "
                   "arm_torque range (default: 100)")


def _add_library_commands(sub) -> None:
    """modes, stiffness, identify: the model library itself."""
    p = sub.add_parser(
        "modes",
        help="natural frequencies and modal energy shares (model library)",
        description="Modal analysis of a torsional back-to-back rig (the paper's, or the --gearbox file's) at the "
        "mean mesh stiffness under an arm torque (b2b_planetary.modal_analysis): frequencies in Hz.",
    )
    _add_torque_options(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")

    p = sub.add_parser(
        "stiffness",
        help="mesh stiffness of the test-set planets at one torque (model library)",
        description="Sun-planet and ring-planet mesh stiffness from the tooth contact analysis "
        "(b2b_planetary.mesh_stiffness): a summary table in N/m and OUT/stiffness_<T>.png (over time in s at "
        "1500 rpm).",
    )
    _add_torque_options(p)
    p.add_argument("--out", type=Path, default=Path("results"), help="where the PNG goes (default: results)")

    p = sub.add_parser(
        "identify",
        help="identify the gear design from the paper's stiffness account and Fig. 8 (model library)",
        description="Span the gear designs on Table 2's base circles, keep the sound ones, check them against "
        "the paper's stiffness statements and figures, calibrate on Fig. 8's 100 N·m lines, and predict the "
        "other loads: OUT/designs.csv, OUT/spread.csv, OUT/identify.md, OUT/spread.png (5-10 min on 2 cores).",
    )
    p.add_argument("--out", type=Path, default=Path("results/identify"),
                   help="output directory (default: results/identify)")
    p.add_argument("--jobs", type=_jobs, default=2, help="designs analysed in parallel processes (default: 2)")
    p.add_argument("--quick", action="store_true",
                   help="the default design and its neighbours only (about 1 min): checks the default is reproduced")


def _add_sweep_and_system_commands(sub) -> None:
    """sweep (operating map on Dask) and system (the gearbox in an SSP system)."""
    p = sub.add_parser(
        "sweep",
        help="operating-map sweep (speed × torque grid) on Dask: OUT/<name>/summary.parquet, figures",
        description="Run every point of a sweep file's grid (speeds in rpm, torques in N·m) through the FMU on a "
        "Dask cluster (a local one by default), write one Parquet row per point and the order-map, 2x/1x and "
        "Campbell figures. "
        "A rerun runs only the points not finished yet.",
    )
    p.add_argument("sweep", metavar="SWEEP.toml", help="sweep file or bundled name (e.g. operating-map)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results)")
    p.add_argument("--workers", type=_at_least_one("--workers"), default=None,
                   help="local cluster workers (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://host:8786 (--workers is then ignored)")
    p.add_argument("--retry-failed", action="store_true", help="run the points recorded as failed again")
    p.add_argument("--limit", type=_at_least_one("--limit"), default=None, metavar="K",
                   help="stop after K points finished in this run (a rerun resumes with the rest)")
    p.add_argument("--no-figures", action="store_true", help="write the table only")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_fmu_options(p, columns="the Parquet columns (summary.parquet)")

    p = sub.add_parser(
        "system",
        help="the gearbox in a system of FMUs (systems/rig.ssp) in libcosim and fmpy",
        description="Run the SSP system (speed-controlled motor, gearbox, arm-load profile) in libcosim and in "
        "an fmpy loop: master agreement, stiff/weak controllers, speed dip, power, ripple, a co-simulation step "
        "study at 1500 rpm and an arm load of 100 -> 500 N·m; CSVs, system.json, figures/system.png and report.md "
        "in OUT.",
    )
    p.add_argument("--out", type=Path, default=Path("results/system"),
                   help="output directory (default: results/system)")
    p.add_argument("--duration", type=_positive, default=1.0, help="s of each main case (default 1.0, at least 0.7)")
    p.add_argument("--step", type=_positive, default=1e-4, help="communication step in s (default 1e-4)")
    p.add_argument("--convergence-steps", type=_steps, default=None,
                   help="comma-separated communication steps of the step study (default 4e-4,2e-4,1e-4,4e-5,2e-5; "
                   "'none' skips it)")
    p.add_argument("--ssp", type=Path, default=None, help="SSP archive (default systems/rig.ssp, built when missing "
                   "or when its gearbox FMU or system description no longer matches the sources)")
    p.add_argument("--no-build", action="store_true", help="never build: fail if the archive is missing")
    p.add_argument("--tables", choices=TABLE_CHOICES, default=None,
                   help="gearbox mesh-law tables when building: 'ltca' (default) or 'analytic' (fast)")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _steps(text: str) -> tuple[float, ...]:
    if text.strip().lower() == "none":
        return ()
    return tuple(_positive(part) for part in text.split(","))


def _builds_named(args) -> bool:
    """Whether the command may build the FMU it runs: the default FMU unless --no-build, one named by --fmu only
    with --build (a mistyped path must not get the paper's FMU)."""
    return not args.no_build and (args.fmu is None or args.build)


def _check_fmu(args, fmu: Path | None = None, what: str | None = None) -> None:
    """ScenarioError (bad input, exit 2) before anything is built, run or written, when the FMU a command runs
    (``fmu``, default ``--fmu`` or the default FMU; ``what`` names it) cannot serve: a ``--fmu`` that does not
    exist (without --build), a file that is not an FMU (not a zip archive), a missing FMU with --no-build, or one
    of the other FMI version that will not be rebuilt."""
    import zipfile

    from .fmu.archive import default_fmu, fmu_build_info, fmu_fmi_version

    named = fmu is None and args.fmu is not None
    path = Path(fmu) if fmu is not None else (args.fmu if named else default_fmu(args.fmi_version))
    what = what or (f"--fmu {path}" if named else str(path))
    builds = _builds_named(args) if fmu is None else not args.no_build
    if path.exists():
        if not zipfile.is_zipfile(path) and (named or not builds):
            raise ScenarioError(f"{what}: not an FMU (not a zip archive)")
        info = fmu_build_info(path)
        if not builds and info is not None and fmu_fmi_version(info) != int(args.fmi_version):
            raise ScenarioError(f"{what} is an FMI {fmu_fmi_version(info)}.0 FMU, --fmi-version {args.fmi_version} "
                                "given" + (" (and --no-build)" if args.no_build else " (--build rebuilds it)"))
    elif args.no_build:
        raise ScenarioError(f"{what}: no such FMU (--no-build given: build it with python build_fmu.py, "
                            "or drop --no-build)")
    elif not builds:
        raise ScenarioError(f"{what}: no such FMU (--build builds one there; without --fmu the default FMU runs)")


def _check_out(args) -> None:
    """ScenarioError when ``--out`` (a folder) is a file or lies under one."""
    out = getattr(args, "out", None)
    if out is None:
        return
    for folder in (Path(out), *Path(out).parents):
        if folder.exists():
            if not folder.is_dir():
                what = "is a file" if folder == Path(out) else f"lies under the file {folder}"
                raise ScenarioError(f"--out {out}: {what}, not a directory")
            return


def _resolve_fmu(args) -> Path:
    from .fmu.archive import resolve_fmu

    _check_fmu(args)
    return resolve_fmu(args.fmu, build=_builds_named(args), tables=args.tables, fmi_version=args.fmi_version)


def _gearbox_limits(gearbox: Path | None):
    """The rig of ``gearbox`` (None: the paper's) and its arm-torque range (N·m): what the mesh tables of its
    library model cover, the range its FMU declares (``Solver.arm_torque_range``)."""
    from b2b_planetary import DEFAULT_RIG, GearboxFileError, load_gearbox
    from b2b_planetary.solvers.solver import Solver

    try:
        rig = DEFAULT_RIG if gearbox is None else load_gearbox(gearbox)
    except GearboxFileError as exc:
        raise ScenarioError(str(exc)) from None
    return rig, Solver(rig=rig).arm_torque_range


def _limits_to_build(tables: str | None, gearbox: Path | None = None):
    """The input ranges (rpm, N·m) the FMU built now for ``gearbox`` (None: the paper's) with ``tables`` (None:
    build_fmu's default) will declare: the library's Solver on the mesh law it would ship. Scenarios are checked
    against them before a build, so that a range error names the FMU's limits, not a harness constant."""
    import build_fmu
    from b2b_planetary.geometry.kinematics import RPM_PER_RAD_S
    from b2b_planetary.solvers.solver import Solver

    from .scenario import Limits

    rig, _ = _gearbox_limits(gearbox)
    law = build_fmu.shipped_mesh_law(build_fmu.DEFAULT_TABLES if tables is None else tables, rig)
    solver = Solver(rig=rig, mesh_law=law)
    (w_lo, w_hi), (t_lo, t_hi) = solver.motor_speed_range, solver.arm_torque_range
    name = "the FMU to build" if gearbox is None else f"the FMU to build for {Path(gearbox).name}"
    return Limits(round(w_lo * RPM_PER_RAD_S, 6), round(w_hi * RPM_PER_RAD_S, 6), float(t_lo), float(t_hi),
                  source=f"min/max of {name}")


def _check_torque(args):
    """The rig of ``--gearbox``; ScenarioError when ``--torque`` is outside its range."""
    rig, (lo, hi) = _gearbox_limits(args.gearbox)
    if not lo <= args.torque <= hi:
        name = args.gearbox.name if args.gearbox is not None else "hammami-2016.toml"
        raise ScenarioError(f"--torque {args.torque:g}: outside {lo:g} to {hi:g} N·m, the range the mesh tables "
                            f"of {name} cover (its FMU's arm_torque min/max)")
    return rig


def _by_gearbox(scenarios: list, default_fmu: Path, fmi_version: int = 2) -> dict[tuple[Path, Path | None], list]:
    """The scenarios grouped by the FMU that runs them: ``default_fmu`` for those naming no gearbox file,
    ``<its folder>/<gearbox stem>.fmu`` (FMI 3.0: ``<stem>-fmi3.fmu``) for each gearbox file (two different
    files of one name refused)."""
    from .fmu.archive import gearbox_fmu_path

    groups: dict[tuple[Path, Path | None], list] = {}
    for s in scenarios:
        key = ((Path(default_fmu), None) if s.gearbox is None
               else (gearbox_fmu_path(s.gearbox, default_fmu, fmi_version), s.gearbox))
        other = next((g for f, g in groups if f == key[0] and g != key[1]), None)
        if other is not None or (key[1] is not None and key[0] == Path(default_fmu)):
            raise ScenarioError(f"{s.source}: gearbox {s.gearbox} would share the FMU {key[0]} with "
                                f"{other or 'the default gearbox'}: rename one of the files")
        groups.setdefault(key, []).append(s)
    return groups


def _cmd_paper(args) -> int:
    from .fmu.archive import default_fmu, gearbox_fmu_path
    from .paper.job import DEFAULT_MODELS, paper_job
    from .paper.models import LT_GEARBOX

    models = args.models or DEFAULT_MODELS
    _check_fmu(args)
    if "lateral-torsional" in models:
        lt = gearbox_fmu_path(LT_GEARBOX, args.fmu or default_fmu(args.fmi_version), args.fmi_version)
        _check_fmu(args, lt, f"{lt} (the lateral-torsional model's FMU; --models torsional runs without it)")
    start = wallclock.perf_counter()
    report = paper_job(args.out, jobs=args.jobs, fmu=args.fmu, build=not args.no_build, tables=args.tables,
                       fmi_version=args.fmi_version, models=models, build_torsional=_builds_named(args))
    print(f"paper job done in {wallclock.perf_counter() - start:.0f} s: {report}")
    return 0


def _cmd_run(args) -> int:
    from .fmu.archive import default_fmu, fmu_is_stale, resolve_fmu
    from .fmu.runner import run_scenarios
    from .scenario import load_scenario, raise_problems

    bundled = bundled_scenarios()
    for s in args.scenarios:
        if not Path(s).exists() and s not in bundled:
            raise ScenarioError(f"{s}: no such scenario file, nor a bundled scenario (bundled: {', '.join(bundled)})")
    paths = [Path(s) if Path(s).exists() else bundled[s] for s in args.scenarios]
    # Ranges are checked once, against the FMU that runs (run_scenarios), with every problem listed.
    scenarios = [load_scenario(p, limits=None) for p in paths]
    names = [s.name for s in scenarios]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ScenarioError(
            f"two scenarios share the name '{dupes[0]}': their results would overwrite each other"
        )
    existing = args.fmu if args.fmu is not None else default_fmu(args.fmi_version)
    groups = _by_gearbox(scenarios, existing, args.fmi_version)
    # The FMU of the scenarios without a gearbox file is the one typed (or the default); a gearbox file's
    # FMU is the harness's own (built when missing or stale, unless --no-build).
    builds = {(f, g): _builds_named(args) if g is None else not args.no_build for f, g in groups}
    for f, g in groups:
        _check_fmu(args) if g is None else _check_fmu(args, f)
    to_build = [(f, g) for f, g in groups if builds[f, g] and fmu_is_stale(f, args.tables, g, args.fmi_version)]
    if to_build:  # fail before a build
        limits = {g: _limits_to_build(args.tables, g) for _, g in to_build}
        raise_problems([p for f, g in to_build for s in groups[f, g] for p in s.range_problems(limits[g])])
    results = []
    for (path, gearbox), group in groups.items():
        fmu = resolve_fmu(path, build=builds[path, gearbox], tables=args.tables, gearbox=gearbox,
                          fmi_version=args.fmi_version)
        if args.out is not None:
            results += run_scenarios(group, fmu, args.out, jobs=args.jobs)
        else:  # a folder per scenario: a run never overwrites the paper job's results/ (or another run's)
            for scenario in group:
                results += run_scenarios([scenario], fmu, RUNS_DIR / scenario.name, jobs=1)
    for res in results:
        summary = json.loads(res.json.read_text())
        a = summary.get("analysis", {})
        extra = ""
        if "carrier_frequency_hz" in a:
            hi, lo = a["peak_accel_segment_m_s2"]
            extra = (
                f"; fc {a['carrier_frequency_hz']:.3f} Hz, peak {hi:+.1f}/{lo:+.1f} m/s², "
                f"2x/1x {a['ratio_2x_1x']:.3f}, dominant order {a['dominant_line_order']:.1f}"
            )
        print(f"{res.name}: {res.csv} ({summary['rows']} rows, {res.wall_time:.1f} s){extra}")
    return 0


def _cmd_report(args) -> int:
    from .paper.job import make_report, paper_scenarios

    if not args.out.is_dir():  # bad input (exit 2), not a failed run
        raise ScenarioError(f"--out {args.out}: no such results directory (run `python -m harness paper` first)")
    # The stiffness study shows the mesh table of the FMU the runs name, when it is still there.
    ran = {json.loads(p.read_text()).get("fmu") for p in args.out.glob("*.json") if p.stem in bundled_scenarios()}
    fmu = Path(ran.pop()) if len(ran) == 1 and None not in ran else None
    make_report(args.out, paper_scenarios(), stiffness_from=fmu if fmu is not None and fmu.exists() else None)
    return 0


def _cmd_modes(args) -> int:
    from .paper.library import modal_rows

    rig = _check_torque(args)
    if (rig.model, rig.layout) != ("torsional", "back-to-back"):  # what b2b_planetary.modal_analysis covers
        raise ScenarioError(f"--gearbox {args.gearbox}: the modal analysis covers the torsional back-to-back rig "
                            f"only, this file is a {rig.model} {rig.layout} gearbox")
    rows = modal_rows(args.torque, rig=rig)
    if args.json:
        print(json.dumps({"arm_torque": args.torque, "modes": rows}, indent=2))
        return 0
    print(f"modes at {args.torque:g} N·m (mean mesh stiffness):")
    print(f"{'mode':>4} {'f (Hz)':>11} {'mult':>4} {'set':>8}  dominant kinetic energy / strain energy")
    for r in rows:
        ke = ", ".join(f"{n} {100 * s:.0f}%" for n, s in r["kinetic"])
        se = ", ".join(f"{n} {100 * s:.0f}%" for n, s in r["strain"]) or "rigid body"
        print(f"{r['mode']:>4} {r['frequency_hz']:>11.1f} {r['multiplicity']:>4} {r['set']:>8}  {ke} / {se}")
    return 0


def _cmd_stiffness(args) -> int:
    from .paper import figures
    from .paper import values as pv
    from .paper.library import stiffness_over_time, stiffness_summary

    rig = _check_torque(args)
    rows = stiffness_summary(args.torque, rig=rig)
    print(f"test-set planet-1 mesh stiffness at {args.torque:g} N·m (N/m):")
    print(f"{'mesh':>12} {'min':>10} {'mean':>10} {'max':>10}  double-contact share")
    for r in rows:
        print(
            f"{r['mesh']:>12} {r['k_min']:>10.3e} {r['k_mean']:>10.3e} {r['k_max']:>10.3e}  "
            f"{r['double_contact_share']:.2f}"
        )
    panels = [
        (f"{m.capitalize()} meshes, test set", stiffness_over_time(m, args.torque, rig=rig))
        for m in ("sun-planet", "ring-planet")
    ]
    paper = args.torque == 100.0 and args.gearbox is None  # the paper's ranges are of its rig at 100 N·m
    ranges = [pv.STIFFNESS_RANGE_SUN_PLANET, pv.STIFFNESS_RANGE_RING_PLANET] if paper else None
    path = figures.stiffness_curves(
        panels,
        args.out / f"stiffness_{args.torque:g}.png",
        suptitle=f"Mesh stiffness at {args.torque:g} N·m, 1500 rpm",
        paper_ranges=ranges,
    )
    print(f"figure: {path}")
    return 0


def _cmd_identify(args) -> int:
    from .paper.identify import identify

    best = identify(args.out, jobs=args.jobs, quick=args.quick)
    print(f"chosen design: alpha0 = {best['pressure_angle']:g} deg, x_sun = {best['x_sun']:g}, "
          f"x_planet = {best['x_planet']:g}, addenda {best['addendum']:g}/{best['addendum_ring']:g}, "
          f"tip rounding {best['tip_radius']:g}·m, face width {best['face_width'] * 1e3:.0f} mm, "
          f"stiffness score {best['score']:.3f}, calibration score {best['cal_score']:.3f}")
    print(f"tables: {args.out / 'designs.csv'}, {args.out / 'spread.csv'}; report: {args.out / 'identify.md'}")
    return 0


def _cmd_sweep(args) -> int:
    from .fmu.archive import default_fmu
    from .fmu.checks import check_parameters, limits_of, model_description, output_names, read_limits
    from .sweep.job import run_sweep
    from .sweep.spec import bundled_sweeps, load_sweep

    bundled = bundled_sweeps()
    path = Path(args.sweep) if (Path(args.sweep).exists() or args.sweep not in bundled) else bundled[args.sweep]
    _check_fmu(args)  # before its limits are read from it
    existing = args.fmu if args.fmu is not None else default_fmu(args.fmi_version)
    limits = read_limits(existing) if existing.exists() else _limits_to_build(args.tables)
    outputs = tuple(output_names(model_description(existing))) if existing.exists() else None
    sweep = load_sweep(path, limits, outputs)
    fmu = _resolve_fmu(args)
    for i, (gearbox, scenario) in enumerate(sweep.scenarios()):  # every gearbox against its own FMU
        own = sweep.fmu_of(gearbox, fmu)
        md = model_description(own)
        scenario.check_limits(limits_of(md, own.name))
        check_parameters(sweep.parameters, md, source=sweep.source, fmu_name=own.name)
        check_parameters(gearbox.parameters, md, source=sweep.source, fmu_name=own.name,
                         prefix=f"gearbox[{i}].parameters")
        if sweep.channel not in output_names(md):
            raise ScenarioError(f"{sweep.source}: 'channel' must be an output of {own.name} "
                                f"({', '.join(output_names(md)[:4])}, ...), got {sweep.channel!r}")
    res = run_sweep(sweep, fmu, args.out, workers=args.workers, scheduler=args.scheduler,
                    retry_failed=args.retry_failed, limit=args.limit, progress=not args.quiet,
                    figures=not args.no_figures)
    stale = f"; {res.stale} of the points due were stale (stored with another config)" if res.stale else ""
    print(f"sweep {res.name}: {res.total} points; ran {res.ran_ok + res.ran_failed} now ({res.ran_failed} failed), "
          f"{res.skipped} finished before; {res.failed_total} failed in the table; {res.summary} "
          f"({res.wall_s:.1f} s){stale}")
    for fig in res.figures:
        print(f"figure: {fig}")
    return 0


def _cmd_system(args) -> int:
    try:  # the system's second master; checked before any build or run
        import libcosimpy  # noqa: F401
    except ImportError:
        raise ScenarioError("python -m harness system needs libcosimpy (OSP libcosim), which the main install does "
                            "not carry: pip install -e '.[test]' (or pip install libcosimpy)") from None
    from .system.job import CONVERGENCE_STEPS, DEFAULT_SSP, MIN_DURATION, system_job

    if args.duration < MIN_DURATION:
        raise ScenarioError(f"--duration must be >= {MIN_DURATION} s (load step, settling, one carrier "
                            f"revolution), got {args.duration:g}")
    if args.no_build and not Path(args.ssp or DEFAULT_SSP).exists():
        raise ScenarioError(f"{args.ssp or DEFAULT_SSP}: no such SSP archive (--no-build given: build it with "
                            "python build_system.py, or drop --no-build)")
    steps = CONVERGENCE_STEPS if args.convergence_steps is None else args.convergence_steps
    start = wallclock.perf_counter()
    report = system_job(args.out, ssp=args.ssp or DEFAULT_SSP, duration=args.duration, step=args.step,
                        convergence_steps=steps, build=not args.no_build, tables=args.tables)
    print(f"system job done in {wallclock.perf_counter() - start:.0f} s: {report}")
    return 0


COMMANDS = {
    "paper": _cmd_paper,
    "run": _cmd_run,
    "report": _cmd_report,
    "modes": _cmd_modes,
    "stiffness": _cmd_stiffness,
    "identify": _cmd_identify,
    "sweep": _cmd_sweep,
    "system": _cmd_system,
}


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 1 run failure, 2 bad input, 130 interrupted)."""
    args = build_parser().parse_args(argv)
    try:
        _check_out(args)
        return COMMANDS[args.command](args)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130

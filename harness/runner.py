"""Run scenarios through the FMU with fmpy, as any user's script would, and write the results.

For each scenario: ``<out>/<name>.csv`` (``time`` then every FMU output, one row per output step)
and ``<out>/<name>.json`` (what ran, how long it took, the key numbers). Both are written to
temporary files and renamed, so a failed run leaves no partial result.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import shutil
import time as wallclock
import zipfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import build_fmu

from .scenario import DEFAULT_LIMITS, RPM_TO_RAD_S, Limits, Scenario, ScenarioError

__all__ = [
    "HarnessError",
    "RunResult",
    "REPO_ROOT",
    "DEFAULT_FMU",
    "CONTRACT_OUTPUTS",
    "fmu_build_info",
    "stale_reason",
    "fmu_is_stale",
    "ensure_fmu",
    "read_limits",
    "input_table",
    "open_slave",
    "close_slave",
    "drive",
    "run_scenario",
    "run_scenarios",
    "load_result",
    "model_description",
    "output_names",
    "check_parameters",
    "message_collector",
    "write_atomic",
]

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_FMU = REPO_ROOT / "dist" / "BackToBackPlanetary.fmu"
#: Outputs every FMU of the contract has (docs/model.md §3); they lead the CSV columns in this order.
CONTRACT_OUTPUTS = ("test_ring_accel", "reaction_ring_accel", "carrier_speed")


class HarnessError(RuntimeError):
    """A failure to report in one line (no traceback): missing builder, failed run, bad FMU."""


@dataclass(frozen=True)
class RunResult:
    name: str
    csv: Path
    json: Path
    wall_time: float


def fmu_build_info(fmu: Path) -> dict | None:
    """``resources/build_info.json`` of ``fmu`` (what build_fmu.py recorded), or None when the FMU is
    missing, not a zip archive, or has no readable build info."""
    try:
        with zipfile.ZipFile(fmu) as z:
            info = json.loads(z.read("resources/build_info.json"))
    except (KeyError, OSError, ValueError, zipfile.BadZipFile):
        return None
    return info if isinstance(info, dict) else None


def stale_reason(fmu: Path, tables: str | None = None) -> str | None:
    """Why ``fmu`` does not serve a run with ``tables`` (None: build_fmu's default choice), in one line,
    or None when it does: it must exist and its build_info.json must record that table choice and the
    digest of the sources build_fmu builds from (contents, not file ages)."""
    fmu = Path(fmu)
    if not fmu.exists():
        return f"{fmu} does not exist"
    info = fmu_build_info(fmu)
    if info is None:
        return f"{fmu} has no readable resources/build_info.json"
    wanted = build_fmu.DEFAULT_TABLES if tables is None else tables
    if info.get("tables") != wanted:
        return f"{fmu} was built with tables={info.get('tables')!r}, tables={wanted!r} is asked for"
    if info.get("sources_sha256") != build_fmu.sources_digest():
        return f"{fmu} was built from other sources (build_fmu.py or fmu_src/ changed since)"
    return None


def fmu_is_stale(fmu: Path, tables: str | None = None) -> bool:
    """True when ``fmu`` must be (re)built for a run with ``tables`` (see :func:`stale_reason`)."""
    return stale_reason(fmu, tables) is not None


def ensure_fmu(fmu: Path = DEFAULT_FMU, *, tables: str | None = None, force: bool = False) -> Path:
    """Build ``fmu`` with build_fmu.build unless it serves ``tables`` from the current sources
    (:func:`stale_reason`); say in one line why it is (re)built."""
    fmu = Path(fmu)
    reason = "a rebuild was forced" if force else stale_reason(fmu, tables)
    if reason is None:
        return fmu
    fmu.parent.mkdir(parents=True, exist_ok=True)
    tables = build_fmu.DEFAULT_TABLES if tables is None else tables
    print(f"building {fmu} (tables={tables}): {reason} ...", flush=True)
    start = wallclock.perf_counter()
    try:
        result = build_fmu.build(fmu, tables=tables)
    except SystemExit as exc:  # build_fmu reports some problems by SystemExit(message)
        raise HarnessError(f"building the FMU failed: {exc}") from None
    except Exception as exc:
        raise HarnessError(f"building the FMU failed: {type(exc).__name__}: {exc}") from None
    built = Path(result) if result is not None else fmu
    if not built.exists():
        raise HarnessError(f"build_fmu.build did not produce {built}")
    print(f"built {built} in {wallclock.perf_counter() - start:.0f} s", flush=True)
    return built


def model_description(fmu: Path):
    """fmpy's model description of ``fmu``; a broken archive raises HarnessError (one line)."""
    from fmpy import read_model_description

    try:
        return read_model_description(str(fmu))
    except Exception as exc:  # fmpy raises bare Exceptions for broken archives
        raise HarnessError(f"cannot read the model description of {fmu}: {exc}") from None


_model_description = model_description


def read_limits(fmu: Path | None) -> Limits:
    """Input ranges from the FMU's min/max attributes (speed converted to rpm); harness defaults
    for what the FMU does not declare, or when there is no FMU yet."""
    if fmu is None or not Path(fmu).exists():
        return DEFAULT_LIMITS
    md = _model_description(Path(fmu))
    by_name = {v.name: v for v in md.modelVariables}
    limits = {}
    for name, prefix, scale in (("motor_speed", "speed", 1.0 / RPM_TO_RAD_S), ("arm_torque", "torque", 1.0)):
        var = by_name.get(name)
        for end in ("min", "max"):
            raw = getattr(var, end, None) if var is not None else None
            if raw not in (None, ""):
                limits[f"{prefix}_{end}"] = float(raw) * scale
    if not limits:
        return DEFAULT_LIMITS
    merged = {**DEFAULT_LIMITS.__dict__, **limits, "source": f"min/max of {Path(fmu).name}"}
    # rad/s -> rpm conversion leaves 4999.999...; round to what a user would type.
    for key in ("speed_min", "speed_max"):
        merged[key] = round(merged[key], 6)
    return Limits(**merged)


def _inputs_at(scenario: Scenario, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The scenario's (motor_speed rad/s, arm_torque N·m) at ``times`` (s)."""
    return scenario.speed_rpm.at(times) * RPM_TO_RAD_S, scenario.torque.at(times)


def input_table(scenario: Scenario) -> np.ndarray:
    """fmpy input signal: ``motor_speed`` (rad/s) and ``arm_torque`` (N·m) on the output grid.

    The FMU reaches a value set before doStep(t, h) at t + h (linear ramp), so the row at t_i
    holds the scenario's value at t_i + h: the FMU then follows the scenario without a one-step
    lag. A duplicated row at t = 0 (an fmpy input event) gives initialization the value at t = 0
    and the first step the value at h; the extra row at -h keeps fmpy from holding row 0.
    """
    t = scenario.time_grid()
    h = scenario.output_step
    times = np.concatenate(([-h, 0.0], t))
    speed, torque = _inputs_at(scenario, np.concatenate(([0.0, 0.0], t + h)))
    table = np.zeros(times.size, dtype=[("time", float), ("motor_speed", float), ("arm_torque", float)])
    table["time"], table["motor_speed"], table["arm_torque"] = times, speed, torque
    return table


def output_names(md) -> list[str]:
    """The FMU's outputs, the contract's first; HarnessError when a contract output is missing."""
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    missing = [n for n in CONTRACT_OUTPUTS if n not in outputs]
    if missing:
        raise HarnessError(f"the FMU lacks the output(s) {', '.join(missing)} of the contract")
    return list(CONTRACT_OUTPUTS) + [n for n in outputs if n not in CONTRACT_OUTPUTS]


_output_names = output_names


def check_parameters(parameters: dict[str, float], md, *, source: str, fmu_name: str = "the FMU",
                     prefix: str = "parameters") -> None:
    """``parameters`` must be FMU parameters, within their declared min/max; the error line names
    ``source`` and the field ``<prefix>.<name>``."""
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    for key, value in parameters.items():
        var = params.get(key)
        if var is None:
            raise ScenarioError(
                f"{source}: unknown key '{prefix}.{key}'; "
                f"FMU parameters: {', '.join(sorted(params)) or 'none'}"
            )
        lo = float(var.min) if var.min not in (None, "") else -math.inf
        hi = float(var.max) if var.max not in (None, "") else math.inf
        if not lo <= value <= hi:
            unit = f" {var.unit}" if var.unit else ""
            raise ScenarioError(
                f"{source}: '{prefix}.{key}' = {value!r}{unit} is out of range: "
                f"allowed {lo:g} to {hi:g}{unit} (min/max of {fmu_name})"
            )


def _check_parameters(scenario: Scenario, md, fmu_name: str = "the FMU") -> None:
    """Scenario parameters must be FMU parameters, within their declared min/max."""
    check_parameters(scenario.parameters, md, source=scenario.source, fmu_name=fmu_name)


def message_collector() -> tuple[list[str], object]:
    """(messages, logger): an fmpy logger callback that keeps what the FMU says when it warns or fails
    (status >= fmi2Warning), for the error line of a failed run."""
    messages: list[str] = []

    def logger(env, instance, status, category, message) -> None:
        if status >= 1:
            messages.append(message.decode(errors="replace") if isinstance(message, bytes) else str(message))

    return messages, logger


def _progress_callback(scenario: Scenario, show: bool, position: int):
    """An fmpy step_finished callback driving a tqdm bar over simulated time (long runs only)."""
    if not show or scenario.n_steps < 2000:
        return None, None
    from tqdm import tqdm

    bar = tqdm(
        total=round(scenario.duration, 6),
        desc=scenario.name,
        unit="s sim",
        position=position,
        # Sizes from shutil (80×24 fallback): where tqdm's own probe reads a pty of size -1 it
        # draws nothing at all.
        ncols=min(shutil.get_terminal_size().columns, 100),
        nrows=max(shutil.get_terminal_size().lines, 4),
        leave=True,
        disable=None,
        bar_format="{desc:>16}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]",
    )
    def step_finished(time: float, recorder) -> bool:  # called ~200 times a run
        bar.n = min(round(time, 6), bar.total)
        bar.refresh()
        return True

    return step_finished, bar


def open_slave(fmu: Path, md, instance_name: str, logger):
    """Extract ``fmu`` and instantiate it with fmpy's FMU2Slave (``logger(env, instance, status, category,
    message)`` gets the FMU's messages); returns (slave, unzip directory). Free it with :func:`close_slave`."""
    from fmpy import extract
    from fmpy.fmi2 import (
        FMU2Slave,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.fmi2 import calloc as fmi_calloc
    from fmpy.fmi2 import free as fmi_free

    unzipdir = extract(str(fmu))
    slave = None
    try:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=instance_name)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmi_calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmi_free)
        slave.instantiate(callbacks=callbacks, loggingOn=True)
    except BaseException:
        close_slave(slave, unzipdir)
        raise
    return slave, unzipdir


def close_slave(slave, unzipdir: str) -> None:
    """Free the instance (if any) and remove its unzip directory."""
    if slave is not None:
        try:
            slave.freeInstance()
        except Exception:  # an instance that failed to instantiate has nothing to free
            pass
    shutil.rmtree(unzipdir, ignore_errors=True)


def drive(slave, scenario: Scenario, md, names: list[str], step_finished=None) -> np.ndarray:
    """Run an instantiated slave (fresh or after fmi2Reset) over the scenario's grid, as a co-simulation
    master does: set both inputs, doStep, get the outputs, once per output step; terminate. Returns the
    outputs ``names`` as an array (one row per grid point).

    Inputs: initialization gets the scenario's values at t = 0, the step from t_i the values at
    t_i + h (the FMU reaches a value set before doStep(t, h) at t + h: no one-step lag). The calls go
    through preallocated ctypes arrays: fmpy's list-based setReal/getReal cost more per step than the
    FMU's own step. A step answered fmi2Discard or worse raises RuntimeError (the slave is left as it is).
    """
    import ctypes

    from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

    t = scenario.time_grid()
    h = scenario.output_step
    speed, torque = _inputs_at(scenario, np.concatenate(([0.0], t[:-1] + h)))  # as input_table's rows
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave.setupExperiment(startTime=0.0, stopTime=scenario.duration)
    slave.enterInitializationMode()
    if scenario.parameters:
        slave.setReal([vr[k] for k in scenario.parameters], [float(v) for v in scenario.parameters.values()])
    slave.setReal([vr["motor_speed"], vr["arm_torque"]], [float(speed[0]), float(torque[0])])
    slave.exitInitializationMode()
    c, m = slave.component, len(names)
    in_vr = (fmi2ValueReference * 2)(vr["motor_speed"], vr["arm_torque"])
    in_val = (fmi2Real * 2)()
    out_vr = (fmi2ValueReference * m)(*[vr[n] for n in names])
    out_val = (fmi2Real * m)()
    view = np.ctypeslib.as_array(ctypes.cast(out_val, ctypes.POINTER(ctypes.c_double)), shape=(m,))
    rows = np.empty((t.size, m))
    slave.fmi2GetReal(c, out_vr, m, out_val)
    rows[0] = view
    # fmpy's own ctypes functions (argument types set by FMU2Slave), without its per-call wrapper
    set_real, do_step, get_real = (getattr(slave.dll, f"fmi2{f}") for f in ("SetReal", "DoStep", "GetReal"))
    every = max(1, (t.size - 1) // 200)
    for k in range(t.size - 1):
        in_val[0], in_val[1] = speed[k + 1], torque[k + 1]
        status = set_real(c, in_vr, 2, in_val) or do_step(c, t[k], t[k + 1] - t[k], fmi2True)
        status = status or get_real(c, out_vr, m, out_val)
        if status > 1:  # fmi2Discard or worse (fmi2Warning: logged, goes on)
            raise RuntimeError(f"the FMU answered status {status} in the step from t = {t[k]:.10g} s")
        rows[k + 1] = view
        if step_finished is not None and ((k + 1) % every == 0 or k + 2 == t.size):
            step_finished(t[k + 1], None)
    slave.terminate()
    return rows


def _simulate(scenario: Scenario, fmu: Path, md, names: list[str], step_finished, logger) -> np.ndarray:
    """Run the FMU over the scenario's grid in a fresh instance (:func:`drive`). Returns a structured
    array (``time`` then ``names``), one row per grid point."""
    slave, unzipdir = open_slave(fmu, md, scenario.name, logger)
    try:
        rows = drive(slave, scenario, md, names, step_finished)
    finally:
        close_slave(slave, unzipdir)
    result = np.zeros(rows.shape[0], dtype=[("time", float)] + [(n, float) for n in names])
    result["time"] = scenario.time_grid()
    for j, n in enumerate(names):
        result[n] = rows[:, j]
    return result


def write_atomic(path: Path, writer, *, durable: bool = False) -> None:
    """``writer(tmp)`` writes a hidden temporary next to ``path``, which is then renamed to ``path``: a
    reader never sees half a file. ``durable``: fsync the file and its directory, so a result reported
    written survives a power cut (the sweep's part files)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        writer(tmp)
        if durable:
            _fsync(tmp)
        os.replace(tmp, path)
        if durable:
            _fsync(path.parent)
    finally:
        tmp.unlink(missing_ok=True)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


_write_atomic = write_atomic


def _write_csv(path: Path, result: np.ndarray, names: list[str]) -> None:
    columns = ["time", *names]
    data = np.column_stack([result[c] for c in columns])

    def writer(tmp: Path) -> None:
        np.savetxt(tmp, data, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")

    _write_atomic(path, writer)


def run_scenario(
    scenario: Scenario,
    fmu: Path,
    out_dir: Path,
    *,
    progress: bool = True,
    position: int = 0,
    limits: Limits | None = None,
) -> RunResult:
    """Simulate ``scenario`` through ``fmu`` with fmpy; write CSV and JSON summary."""
    from .analysis import summarize

    fmu, out_dir = Path(fmu), Path(out_dir)
    md = _model_description(fmu)
    scenario.check_limits(limits if limits is not None else read_limits(fmu))
    _check_parameters(scenario, md, fmu.name)
    names = _output_names(md)
    out_dir.mkdir(parents=True, exist_ok=True)
    callback, bar = _progress_callback(scenario, progress, position)
    problems, logger = message_collector()

    start = wallclock.perf_counter()
    try:
        result = _simulate(scenario, fmu, md, names, callback, logger)
    except Exception as exc:  # the FMU or fmpy failing: one line, no partial result
        said = f" (FMU: {problems[-1]})" if problems else ""
        raise HarnessError(f"scenario '{scenario.name}': simulation failed: {exc}{said}") from None
    finally:
        if bar is not None:
            bar.close()
    wall = wallclock.perf_counter() - start
    if result.size != scenario.n_steps + 1:
        # fmpy returns normally when the FMU discards a step and terminates: say where and why.
        t_end = float(result["time"][-1]) if result.size else 0.0
        said = f": {problems[-1]}" if problems else ""
        raise HarnessError(
            f"scenario '{scenario.name}': the FMU stopped at t = {t_end:g} s of {scenario.duration:g} s{said}"
        )
    bad = [n for n in names if not np.all(np.isfinite(result[n]))]
    if bad:
        raise HarnessError(f"scenario '{scenario.name}': non-finite values in output(s) {', '.join(bad[:5])}")

    csv_path, json_path = out_dir / f"{scenario.name}.csv", out_dir / f"{scenario.name}.json"
    summary = {
        "name": scenario.name,
        "description": scenario.description,
        "scenario_file": scenario.source,
        "fmu": str(fmu),
        "duration_s": scenario.duration,
        "output_step_s": scenario.output_step,
        "rows": int(result.size),
        "columns": ["time", *names],
        "wall_time_s": round(wall, 3),
        "realtime_factor": round(scenario.duration / wall, 3) if wall > 0 else None,
        "parameters": scenario.parameters,
        "analysis": summarize(scenario, {n: result[n] for n in ("time", *names)}),
    }
    _write_csv(csv_path, result, names)
    try:
        _write_atomic(json_path, lambda tmp: tmp.write_text(json.dumps(_jsonable(summary), indent=2) + "\n"))
    except BaseException:
        csv_path.unlink(missing_ok=True)  # no CSV without its summary
        raise
    return RunResult(scenario.name, csv_path, json_path, wall)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _run_one(args: tuple) -> RunResult:
    scenario, fmu, out_dir, progress, position, limits = args
    return run_scenario(scenario, fmu, out_dir, progress=progress, position=position, limits=limits)


def run_scenarios(
    scenarios: list[Scenario], fmu: Path, out_dir: Path, *, jobs: int = 1, progress: bool = True
) -> list[RunResult]:
    """Run several scenarios, ``jobs`` at a time in separate processes (longest first)."""
    limits = read_limits(fmu)
    md = _model_description(Path(fmu))
    for s in scenarios:  # fail before any run starts
        s.check_limits(limits)
        _check_parameters(s, md, Path(fmu).name)
    order = sorted(range(len(scenarios)), key=lambda i: -scenarios[i].duration)
    if jobs <= 1 or len(scenarios) == 1:
        return [run_scenario(s, fmu, out_dir, progress=progress, limits=limits) for s in scenarios]
    results: dict[int, RunResult] = {}
    # spawn: each worker loads the FMU in a fresh interpreter (no forked FMU or numba state).
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = {
            i: pool.submit(_run_one, (scenarios[i], fmu, out_dir, progress, slot % jobs, limits))
            for slot, i in enumerate(order)
        }
        try:
            for i, fut in futures.items():
                results[i] = fut.result()
        except BaseException:
            # One failed: do not start the ones still queued (the report needs them all anyway).
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return [results[i] for i in range(len(scenarios))]


def load_result(csv: Path) -> dict[str, np.ndarray]:
    """A result CSV as columns by name."""
    csv = Path(csv)
    with csv.open() as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, j] for j, name in enumerate(header)}

"""One FMU instance driven through fmpy as a co-simulation master does: instantiate, set inputs, doStep, get
outputs on the scenario's grid; the messages it logs; a progress bar over simulated time.

Layer: fmu (the FMU plumbing). Uses: base (scenario), fmu (checks); b2b_planetary (geometry); fmpy, numpy, tqdm.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ..scenario import Scenario
from .checks import RIG_INPUTS, fmi_version_of, input_names, output_elements

__all__ = ["input_table", "message_collector", "progress_callback", "open_slave", "close_slave", "drive",
           "simulate"]


def _inputs_at(scenario: Scenario, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The scenario's (motor_speed rad/s, arm_torque N·m) at ``times`` (s)."""
    from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM  # here: the command line starts without the library

    return scenario.speed_rpm.at(times) * RAD_S_PER_RPM, scenario.torque.at(times)


def input_table(scenario: Scenario, names: tuple[str, str] = RIG_INPUTS) -> np.ndarray:
    """fmpy input signal: ``motor_speed`` (rad/s) and ``arm_torque`` (N·m) on the output grid (``names``: the
    FMU's two inputs, a single stage's ``input_speed`` and ``output_torque``).

    The FMU reaches a value set before doStep(t, h) at t + h (linear ramp), so the row at t_i
    holds the scenario's value at t_i + h: the FMU then follows the scenario without a one-step
    lag. A duplicated row at t = 0 (an fmpy input event) gives initialization the value at t = 0
    and the first step the value at h; the extra row at -h keeps fmpy from holding row 0.
    """
    t = scenario.time_grid()
    h = scenario.output_step
    times = np.concatenate(([-h, 0.0], t))
    speed, torque = _inputs_at(scenario, np.concatenate(([0.0, 0.0], t + h)))
    table = np.zeros(times.size, dtype=[("time", float), (names[0], float), (names[1], float)])
    table["time"], table[names[0]], table[names[1]] = times, speed, torque
    return table


def message_collector() -> tuple[list[str], object]:
    """(messages, logger): an fmpy logger callback that keeps what the FMU says when it warns or fails
    (status >= fmi2Warning), for the error line of a failed run."""
    messages: list[str] = []

    def logger(env, instance, status, category, message) -> None:
        if status >= 1:
            messages.append(message.decode(errors="replace") if isinstance(message, bytes) else str(message))

    return messages, logger


def progress_callback(scenario: Scenario, show: bool, position: int):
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
    """Extract ``fmu`` and instantiate it with fmpy's FMU2Slave, or FMU3Slave for an FMI 3.0 ``md``
    (``logger(env, instance, status, category, message)`` gets the FMU's messages, instance None for FMI 3.0);
    returns (slave, unzip directory). Free it with :func:`close_slave`."""
    if fmi_version_of(md) == 3:
        return _open_slave3(fmu, md, instance_name, logger)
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


def _open_slave3(fmu: Path, md, instance_name: str, logger):
    """:func:`open_slave` for an FMI 3.0 FMU: fmpy's FMU3Slave, no intermediate update, no early return."""
    from fmpy import extract
    from fmpy.fmi3 import FMU3Slave

    unzipdir = extract(str(fmu))
    slave = None
    try:
        slave = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=instance_name)
        slave.instantiate(loggingOn=True,
                          logMessage=lambda env, status, category, message: logger(env, None, status, category,
                                                                                   message))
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

    if fmi_version_of(md) == 3:
        return _drive3(slave, scenario, md, names, step_finished)
    t = scenario.time_grid()
    h = scenario.output_step
    speed, torque = _inputs_at(scenario, np.concatenate(([0.0], t[:-1] + h)))  # as input_table's rows
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inputs = input_names(md)
    slave.setupExperiment(startTime=0.0, stopTime=scenario.duration)
    slave.enterInitializationMode()
    if scenario.parameters:
        slave.setReal([vr[k] for k in scenario.parameters], [float(v) for v in scenario.parameters.values()])
    slave.setReal([vr[inputs[0]], vr[inputs[1]]], [float(speed[0]), float(torque[0])])
    slave.exitInitializationMode()
    c, m = slave.component, len(names)
    in_vr = (fmi2ValueReference * 2)(vr[inputs[0]], vr[inputs[1]])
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


def _output_plan(md, names: list[str]) -> tuple[list[int], int, np.ndarray]:
    """How to read the outputs ``names`` (:func:`output_names` columns) from an FMI 3.0 FMU in one
    fmi3GetFloat64: (value references of the variables they belong to, their total element count, the index
    of each name in the values read)."""
    where = {name: (vr, i) for name, vr, i in output_elements(md)}
    missing = [n for n in names if n not in where]
    if missing:
        raise RuntimeError(f"the FMU has no output {missing[0]!r}")
    sizes = {vr: 0 for vr, _ in (where[n] for n in names)}  # the variables read, in order of first use
    for vr, i in where.values():
        if vr in sizes:
            sizes[vr] = max(sizes[vr], i + 1)
    offset, total = {}, 0
    for vr, size in sizes.items():
        offset[vr], total = total, total + size
    return list(sizes), total, np.array([offset[vr] + i for vr, i in (where[n] for n in names)], dtype=np.intp)


def _drive3(slave, scenario: Scenario, md, names: list[str], step_finished=None) -> np.ndarray:
    """:func:`drive` for fmpy's FMU3Slave: the same calls and inputs (fmi3EnterInitializationMode takes the
    start time, fmi3SetFloat64 / fmi3DoStep / fmi3GetFloat64 through preallocated ctypes arrays), the
    array outputs read whole and spread into the FMI 2.0 FMU's columns: the same numbers."""
    import ctypes

    from fmpy.fmi3 import fmi3Boolean, fmi3Float64, fmi3ValueReference

    t = scenario.time_grid()
    h = scenario.output_step
    speed, torque = _inputs_at(scenario, np.concatenate(([0.0], t[:-1] + h)))  # as drive's
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inputs = input_names(md)
    slave.enterInitializationMode(startTime=0.0, stopTime=scenario.duration)
    if scenario.parameters:
        slave.setFloat64([vr[k] for k in scenario.parameters], [float(v) for v in scenario.parameters.values()])
    slave.setFloat64([vr[inputs[0]], vr[inputs[1]]], [float(speed[0]), float(torque[0])])
    slave.exitInitializationMode()
    read, n_values, index = _output_plan(md, names)
    c, m = slave.component, len(read)
    in_vr = (fmi3ValueReference * 2)(vr[inputs[0]], vr[inputs[1]])
    in_val = (fmi3Float64 * 2)()
    out_vr = (fmi3ValueReference * m)(*read)
    out_val = (fmi3Float64 * n_values)()
    view = np.ctypeslib.as_array(ctypes.cast(out_val, ctypes.POINTER(ctypes.c_double)), shape=(n_values,))
    event, stop, early, last = fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64()
    flags = [ctypes.pointer(x) for x in (event, stop, early, last)]
    rows = np.empty((t.size, len(names)))
    slave.fmi3GetFloat64(c, out_vr, m, out_val, n_values)
    rows[0] = view[index]
    set_f64, do_step, get_f64 = (getattr(slave.dll, f"fmi3{f}") for f in ("SetFloat64", "DoStep", "GetFloat64"))
    every = max(1, (t.size - 1) // 200)
    for k in range(t.size - 1):
        in_val[0], in_val[1] = speed[k + 1], torque[k + 1]
        status = set_f64(c, in_vr, 2, in_val, 2) or do_step(c, t[k], t[k + 1] - t[k], True, *flags)
        status = status or get_f64(c, out_vr, m, out_val, n_values)
        if status > 1:  # fmi3Discard or worse (fmi3Warning: logged, goes on)
            raise RuntimeError(f"the FMU answered status {status} in the step from t = {t[k]:.10g} s")
        if stop.value or early.value:
            raise RuntimeError(f"the FMU ended the step from t = {t[k]:.10g} s at {last.value:.10g} s "
                               f"(terminateSimulation {bool(stop.value)}, earlyReturn {bool(early.value)})")
        rows[k + 1] = view[index]
        if step_finished is not None and ((k + 1) % every == 0 or k + 2 == t.size):
            step_finished(t[k + 1], None)
    slave.terminate()
    return rows


def simulate(scenario: Scenario, fmu: Path, md, names: list[str], step_finished, logger) -> np.ndarray:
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

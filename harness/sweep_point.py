"""One sweep point on a worker: run the FMU through fmpy (:func:`harness.runner.drive`) and reduce the
run to a small summary row.

Each worker process keeps one instantiated slave per FMU (by content hash) and thread, and reuses it
for the next point after ``fmi2Reset`` (a fresh instance with start values, docs/native-fmi.md), so a
point costs its simulation, not an extraction and an instantiation. The FMU file reaches the worker
through :func:`register_fmu` (called by the sweep's worker plugin, or directly for a plain loop).
"""

from __future__ import annotations

import math
import os
import socket
import threading
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import signal as sig
from .analysis import analyse
from .runner import CONTRACT_OUTPUTS, _model_description, _output_names, close_slave, drive, open_slave
from .sweep_spec import SweepPoint

__all__ = ["HARMONICS", "ORDER_HALF_WIDTH", "order_range", "register_fmu", "release_fmu", "run_point",
           "summarize_point", "failed_row"]

#: Mesh harmonics the summary keeps (k·fm), and the carrier orders kept around them (±, as the sideband finder).
HARMONICS = (1, 2, 3)
ORDER_HALF_WIDTH = sig.NEAR_HALF_WIDTH_ORDERS

_FMU_FILES: dict[str, Path] = {}
_SLAVES: dict[tuple[str, int], _CachedSlave] = {}
_LOCK = threading.Lock()


def order_range() -> tuple[int, int]:
    """(first, last) carrier order of a row's ``order_amp``: 1·Z_r − 12 to 3·Z_r + 12."""
    from b2b_planetary import DEFAULT_RIG

    z_r = DEFAULT_RIG.teeth_ring
    return HARMONICS[0] * z_r - ORDER_HALF_WIDTH, HARMONICS[-1] * z_r + ORDER_HALF_WIDTH


@dataclass
class _CachedSlave:
    slave: object
    unzipdir: str
    md: object
    names: list[str]
    messages: list[str] = field(default_factory=list)
    runs: int = 0


def register_fmu(sha256: str, path: Path) -> None:
    """Make the FMU with content hash ``sha256`` available to :func:`run_point` in this process."""
    _FMU_FILES[sha256] = Path(path)


def release_fmu(sha256: str) -> None:
    """Free this process's cached slaves of that FMU (worker teardown)."""
    with _LOCK:
        for key in [k for k in _SLAVES if k[0] == sha256]:
            cached = _SLAVES.pop(key)
            close_slave(cached.slave, cached.unzipdir)


def _slave_for(sha256: str) -> _CachedSlave:
    key = (sha256, threading.get_ident())  # FMU instances are not shared between threads
    cached = _SLAVES.get(key)
    if cached is None:
        path = _FMU_FILES.get(sha256)
        if path is None or not path.exists():
            raise RuntimeError(f"FMU {sha256[:12]} is not on this worker ({socket.gethostname()}, pid {os.getpid()})")
        md = _model_description(path)
        messages: list[str] = []

        def logger(env, instance, status, category, message) -> None:
            if status >= 1:  # warnings and errors: the failure message of a point
                messages.append(message.decode(errors="replace") if isinstance(message, bytes) else str(message))

        slave, unzipdir = open_slave(path, md, f"sweep-{os.getpid()}-{key[1]}", logger)
        cached = _CachedSlave(slave, unzipdir, md, _output_names(md), messages)
        with _LOCK:
            _SLAVES[key] = cached
    return cached


def summarize_point(point: SweepPoint, data: dict[str, np.ndarray]) -> dict:
    """The summary columns of a finished run (``data``: time and outputs by name): carrier and mesh
    frequency (measured, and nominal from b2b_planetary.kinematics), RMS and peak of the channel over the
    analysed segment (whole carrier revolutions after settle), the largest line near k·fm (k = 1, 2, 3),
    the 2×/1× ratio, and the amplitude at every integer carrier order of :func:`order_range` (m/s²)."""
    from b2b_planetary import DEFAULT_RIG, kinematics

    a = analyse(point.scenario(), data, channel=point.channel)
    x = a.accel[a.segment]
    lo, hi = order_range()
    order_amp = [sig.line_at_order(a.spectrum, a.fc, k)[1] for k in range(lo, hi + 1)]
    w = point.speed_rpm * (2.0 * math.pi / 60.0)
    row = {
        "fc_hz": a.fc,
        "fm_hz": DEFAULT_RIG.teeth_ring * a.fc,
        "fc_nominal_hz": kinematics.carrier_frequency(w),
        "fm_nominal_hz": kinematics.mesh_frequency(w),
        "segment_start_s": float(a.time[a.segment.start]),
        "segment_revolutions": round(float(a.fc * x.size * point.output_step), 6),
        "rms": float(np.sqrt(np.mean((x - x.mean()) ** 2))),
        "peak": float(np.max(np.abs(x))),
        "ratio_2x_1x": a.ratio_2x_1x,
        "order_lo": lo,
        "order_amp": order_amp,
    }
    hw = ORDER_HALF_WIDTH * a.fc
    for k in HARMONICS:
        f, amp = sig.largest_line(a.spectrum, k * a.fm - hw, k * a.fm + hw)
        row[f"amp_{k}x"], row[f"order_{k}x"] = amp, f / a.fc
    return row


def _wanted(point: SweepPoint, outputs: list[str]) -> list[str]:
    """The outputs a point reads per step: the contract's and its channel (all 40 cost ~2x the step)."""
    if point.channel not in outputs:
        raise RuntimeError(f"the FMU has no output {point.channel!r}")
    return list(dict.fromkeys((*CONTRACT_OUTPUTS, point.channel)))


def _base_row(point: SweepPoint) -> dict:
    return {"gearbox": point.gearbox, "speed_rpm": point.speed_rpm, "torque_nm": point.torque_nm,
            "config": point.config, "fmu_sha256": point.fmu_sha256, "worker": f"{socket.gethostname()}:{os.getpid()}",
            "finished_at": wallclock.time()}


def failed_row(point: SweepPoint, message: str, wall: float = 0.0) -> dict:
    """The row of a point that did not finish: its key, status "failed" and the message."""
    return {**_base_row(point), "status": "failed", "message": message, "wall_s": wall}


def run_point(point: SweepPoint) -> tuple[dict, dict[str, np.ndarray] | None]:
    """Run one point on this process's cached slave; returns (row, time series or None).

    A failure (the FMU answering Discard for a diverging step, Error, non-finite outputs, too short to
    analyse) gives a row with status "failed" and the FMU's message, never an exception: the sweep goes on.
    """
    start = wallclock.perf_counter()
    try:
        cached = _slave_for(point.fmu_sha256)
    except Exception as exc:
        return failed_row(point, f"cannot load the FMU: {exc}"), None
    if cached.runs:
        status = cached.slave.reset()
        if status != 0:  # a slave that cannot reset is replaced by a fresh one
            release_fmu(point.fmu_sha256)
            cached = _slave_for(point.fmu_sha256)
    cached.runs += 1
    cached.messages.clear()
    scenario = point.scenario()
    try:
        names = _wanted(point, cached.names)
        rows = drive(cached.slave, scenario, cached.md, names)
    except Exception as exc:
        said = f" (FMU: {cached.messages[-1]})" if cached.messages else ""
        return {**failed_row(point, f"{exc}{said}", wallclock.perf_counter() - start), "slave_run": cached.runs}, None
    data = {"time": scenario.time_grid(), **{n: rows[:, j] for j, n in enumerate(names)}}
    bad = [n for n in (point.channel, "carrier_speed") if not np.all(np.isfinite(data[n]))]
    if bad:
        return failed_row(point, f"non-finite values in {', '.join(bad)}", wallclock.perf_counter() - start), None
    try:
        summary = summarize_point(point, data)
    except (ValueError, IndexError) as exc:
        return failed_row(point, f"not analysed: {exc}", wallclock.perf_counter() - start), None
    row = {**_base_row(point), "status": "ok", "message": "; ".join(dict.fromkeys(cached.messages)),
           **summary, "wall_s": wallclock.perf_counter() - start, "slave_run": cached.runs}
    series = {n: data[n] for n in ("time", *CONTRACT_OUTPUTS)} if point.time_series else None
    return row, series

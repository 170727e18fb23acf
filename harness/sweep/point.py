"""One sweep point on a worker: run the FMU through fmpy (:func:`harness.fmu.runner.drive`) and reduce the
run to a small summary row.

Each worker process keeps one instantiated slave per FMU (by content hash) and thread, and reuses it
for the next point after ``fmi2Reset`` (a fresh instance with start values, docs/native-fmi.md), so a
point costs its simulation, not an extraction and an instantiation. The FMU file reaches the worker
through :func:`register_fmu` (called by the sweep's worker plugin, or directly for a plain loop).

Layer: jobs (the sweep job). Uses: base (analysis, signal), fmu (checks, slave), sweep (reduction, spec);
b2b_planetary (geometry); numpy.
"""

from __future__ import annotations

import hashlib
import os
import socket
import threading
import time as wallclock
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import signal as sig
from ..analysis import analyse
from ..fmu.checks import CONTRACT_OUTPUTS, STAGE_OUTPUTS, model_description, output_names
from ..fmu.slave import close_slave, drive, message_collector, open_slave
from . import reduction
from .spec import SweepPoint

__all__ = ["register_fmu", "release_fmu", "run_point", "summarize_point", "failed_row", "error_row", "wanted_outputs",
           "code_digest"]

_FMU_FILES: dict[str, Path] = {}
_SLAVES: dict[tuple[str, int], _CachedSlave] = {}
_CODE: dict[str, str] = {}  # FMU sha256 -> code_digest, of the FMUs this process loaded
_LOCK = threading.Lock()


@dataclass
class _CachedSlave:
    slave: object
    unzipdir: str
    md: object
    names: list[str]
    messages: list[str] = field(default_factory=list)
    runs: int = 0
    busy: bool = False


class _Infrastructure(RuntimeError):
    """The point could not start (FMU missing on the worker, not instantiable): not the point's outcome."""


def register_fmu(sha256: str, path: Path) -> None:
    """Make the FMU with content hash ``sha256`` available to :func:`run_point` in this process."""
    _FMU_FILES[sha256] = Path(path)


def release_fmu(sha256: str) -> None:
    """Forget that FMU in this process and free its idle cached slaves (worker teardown). A slave some
    thread is stepping is freed by that thread when its point ends: freeing it under the thread would
    crash the process."""
    with _LOCK:
        _FMU_FILES.pop(sha256, None)
        idle = [_SLAVES.pop(k) for k, c in list(_SLAVES.items()) if k[0] == sha256 and not c.busy]
    for cached in idle:
        close_slave(cached.slave, cached.unzipdir)


def _release(key: tuple[str, int]) -> None:
    """Free one thread's cached slave (the caller's own)."""
    with _LOCK:
        cached = _SLAVES.pop(key, None)
    if cached is not None:
        close_slave(cached.slave, cached.unzipdir)


def code_digest(fmu: Path) -> str:
    """Hash of the Python code an FMU runs in its host's interpreter (resources/**.py: the pythonfmu FMU's slave
    module and pythonfmu, imported once per process, by name; none for the self-contained FMU)."""
    h = hashlib.sha256()
    with zipfile.ZipFile(fmu) as z:
        for name in sorted(n for n in z.namelist() if n.startswith("resources/") and n.endswith(".py")):
            h.update(name.encode() + b"\0" + z.read(name))
    return h.hexdigest()


def _check_isolation(sha256: str, path: Path) -> None:
    """Refuse an FMU whose Python code differs from one this process already runs: its slave would run
    the other build's modules (already imported under the same names)."""
    digest = _CODE[sha256] if sha256 in _CODE else code_digest(path)
    other = next((s for s, d in _CODE.items() if d != digest), None)  # imported modules stay: no unloading
    if other is None:
        _CODE[sha256] = digest
    else:
        raise _Infrastructure(f"FMU {sha256[:12]} carries other Python code than FMU {other[:12]}, already "
                              f"loaded in this worker (pid {os.getpid()}): its modules would be the other's; "
                              f"run each build on its own workers")


def _slave_for(sha256: str) -> _CachedSlave:
    key = (sha256, threading.get_ident())  # FMU instances are not shared between threads
    cached = _SLAVES.get(key)
    if cached is None:
        path = _FMU_FILES.get(sha256)
        if path is None or not path.exists():
            raise _Infrastructure(f"FMU {sha256[:12]} is not on this worker ({socket.gethostname()}, "
                                  f"pid {os.getpid()})")
        _check_isolation(sha256, path)
        md = model_description(path)
        messages, logger = message_collector()
        slave, unzipdir = open_slave(path, md, f"sweep-{os.getpid()}-{key[1]}", logger)
        cached = _CachedSlave(slave, unzipdir, md, output_names(md), messages)
        with _LOCK:
            _SLAVES[key] = cached
    return cached


def _ready_slave(sha256: str) -> _CachedSlave:
    """This thread's slave of the FMU, fresh: a used one is reset (fmi2Reset); one whose reset fails
    (fmpy raises for Discard and worse) is freed and replaced by a new instance."""
    cached = _slave_for(sha256)
    if cached.runs:
        try:
            status = cached.slave.reset()
        except Exception:
            status = None
        if status is None or status > 1:  # fmi2Warning still gives a reset instance
            _release((sha256, threading.get_ident()))
            cached = _slave_for(sha256)
    return cached


def summarize_point(point: SweepPoint, data: dict[str, np.ndarray]) -> dict:
    """The summary columns of a finished run (``data``: time and outputs by name): carrier and mesh
    frequency (measured, and nominal from b2b_planetary.geometry.kinematics), RMS and peak of the channel over the
    analysed segment (whole carrier revolutions after settle), the largest line near k·fm (k = 1, 2, 3),
    the 2×/1× ratio, and the amplitude at every integer carrier order of
    :func:`harness.sweep.reduction.order_range` (m/s²).
    ``rms`` is about the mean (the AC part), ``peak`` the largest |x| of the raw channel."""
    from b2b_planetary.geometry import kinematics

    z_r, n_p = reduction.teeth()
    a = analyse(point.scenario(), data, channel=point.channel, teeth_ring=z_r, n_planets=n_p)
    x = a.accel[a.segment]
    lo, hi = reduction.order_range()
    order_amp = [sig.line_at_order(a.spectrum, a.fc, k)[1] for k in range(lo, hi + 1)]
    w = point.speed_rpm * kinematics.RAD_S_PER_RPM
    row = {
        "fc_hz": a.fc,
        "fm_hz": a.fm,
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
    for k in reduction.HARMONICS:
        f, amp = sig.largest_near_harmonic(a.spectrum, a.fm, a.fc, k, reduction.ORDER_HALF_WIDTH)
        row[f"amp_{k}x"], row[f"order_{k}x"] = amp, f / a.fc
    return row


def wanted_outputs(point: SweepPoint, outputs: list[str]) -> list[str]:
    """The outputs a point reads per step: the contract's and its channel (all 40 cost ~2x the step)."""
    if point.channel not in outputs:
        raise RuntimeError(f"the FMU has no output {point.channel!r}")
    contract = CONTRACT_OUTPUTS if "test_ring_accel" in outputs else STAGE_OUTPUTS  # a single stage's FMU
    return list(dict.fromkeys((*contract, point.channel)))


def _base_row(point: SweepPoint) -> dict:
    return {"gearbox": point.gearbox, "speed_rpm": point.speed_rpm, "torque_nm": point.torque_nm,
            "config": point.config, "fmu_sha256": point.fmu_sha256, "worker": f"{socket.gethostname()}:{os.getpid()}",
            "finished_at": wallclock.time()}


def failed_row(point: SweepPoint, message: str, wall: float = 0.0) -> dict:
    """The row of a point whose run failed (the FMU, the solver, the analysis): status "failed" and the
    message. A rerun keeps it (``--retry-failed`` runs it again)."""
    return {**_base_row(point), "status": "failed", "message": message, "wall_s": wall}


def error_row(point: SweepPoint, message: str) -> dict:
    """The row of a point that never ran properly for a reason outside it (worker lost, FMU missing on the
    worker, task cancelled): status "error"; a rerun runs it again."""
    return {**_base_row(point), "status": "error", "message": message, "wall_s": 0.0}


def run_point(point: SweepPoint) -> tuple[dict, dict[str, np.ndarray] | None]:
    """Run one point on this process's cached slave; returns (row, time series or None).

    A failure (the FMU answering Discard for a diverging step, Error, non-finite outputs, too short to
    analyse) gives a row with status "failed" and the FMU's message; a point that cannot start (FMU not on
    the worker, not instantiable) a row with status "error". Never an exception: the sweep goes on.
    """
    start = wallclock.perf_counter()
    try:
        cached = _ready_slave(point.fmu_sha256)
    except Exception as exc:
        return error_row(point, f"cannot load the FMU: {exc}"), None
    cached.busy = True
    try:
        return _run_on(cached, point, start)
    finally:
        with _LOCK:
            cached.busy = False
            orphan = point.fmu_sha256 not in _FMU_FILES  # released while this point ran
        if orphan:
            _release((point.fmu_sha256, threading.get_ident()))


def _run_on(cached: _CachedSlave, point: SweepPoint, start: float) -> tuple[dict, dict[str, np.ndarray] | None]:
    cached.runs += 1
    cached.messages.clear()
    scenario = point.scenario()
    try:
        names = wanted_outputs(point, cached.names)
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
    return row, (data if point.time_series else None)

"""What a run leaves behind: ``<name>.csv`` (or ``<name>.csv.gz``, gzip-compressed: the paper job's) and
``<name>.json``, written atomically (temp file, rename), and read back (a whole run, analysed with its FMU's
gearbox: :func:`harness.fmu.runner.load_run`); :class:`RunResult` also carries the run's analysis in memory, so
the report need not redo it.

Layer: base (what the jobs share). Uses: base (analysis); numpy.
"""

from __future__ import annotations

import gzip
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .analysis import CaseAnalysis

__all__ = ["RunResult", "write_atomic", "write_csv", "write_run", "jsonable", "load_result"]


@dataclass(frozen=True)
class RunResult:
    """One finished run: its files, wall time (s), JSON summary, its analysis (None when too short to
    analyse) and, when asked for, its columns at full precision (the CSV holds 10 digits)."""

    name: str
    csv: Path
    json: Path
    wall_time: float
    summary: dict = field(default_factory=dict)
    analysis: CaseAnalysis | None = None
    columns: dict[str, np.ndarray] | None = None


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


def write_csv(path: Path, result: np.ndarray, names: list[str]) -> None:
    """``result`` (structured: ``time`` then ``names``) as CSV, 10 significant digits, atomically; gzip-compressed
    when ``path`` ends in ``.gz`` (reproducible bytes: no time stamp in the gzip header)."""
    columns = ["time", *names]
    data = np.column_stack([result[c] for c in columns])

    def writer(tmp: Path) -> None:
        if Path(path).suffix == ".gz":
            with open(tmp, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=6, mtime=0) as fh:
                np.savetxt(fh, data, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")
        else:
            np.savetxt(tmp, data, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")

    write_atomic(path, writer)


def jsonable(obj):
    """``obj`` with numpy scalars as Python ones and non-finite floats as None (JSON has no NaN)."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def load_result(csv: Path) -> dict[str, np.ndarray]:
    """A result CSV as columns by name."""
    csv = Path(csv)
    with (gzip.open(csv, "rt") if csv.suffix == ".gz" else csv.open()) as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, j] for j, name in enumerate(header)}


def write_run(csv_path: Path, json_path: Path, table: np.ndarray, names: list[str], summary: dict) -> None:
    """The run's CSV (``time`` then ``names``) and its JSON summary, each atomically; no CSV is left without
    its summary."""
    write_csv(csv_path, table, names)
    try:
        write_atomic(json_path, lambda tmp: tmp.write_text(json.dumps(jsonable(summary), indent=2) + "\n"))
    except BaseException:
        csv_path.unlink(missing_ok=True)
        raise

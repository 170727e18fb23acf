"""The sweep's results on disk: one Parquet dataset keyed by the grid point.

``OUT/<name>/points/<gearbox>__<speed>rpm__<torque>Nm.parquet`` holds one row per point, each file
written to a hidden temporary name and renamed, so a killed sweep loses only the points in flight and
never leaves a half-written row; ``OUT/<name>/summary.parquet`` is the whole table (rewritten the same
way after a run); ``OUT/<name>/series/<stem>.parquet`` the optional time series. pyarrow skips the hidden
temporaries when it reads the directory as a dataset.

Layer: jobs (the sweep job). Uses: base (results), sweep (spec); numpy, pyarrow.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..results import write_atomic
from .spec import SweepPoint

__all__ = ["SCHEMA", "SweepStore"]

_F = pa.float64()
#: Columns of the table; the key is (gearbox, speed_rpm, torque_nm). Units: rpm, N·m, Hz, s, the channel's (m/s²).
SCHEMA = pa.schema([
    ("gearbox", pa.string()), ("speed_rpm", _F), ("torque_nm", _F),
    ("status", pa.string()), ("message", pa.string()),
    ("fc_hz", _F), ("fm_hz", _F), ("fc_nominal_hz", _F), ("fm_nominal_hz", _F),
    ("segment_start_s", _F), ("segment_revolutions", _F),
    ("rms", _F), ("peak", _F), ("ratio_2x_1x", _F),
    ("amp_1x", _F), ("order_1x", _F), ("amp_2x", _F), ("order_2x", _F), ("amp_3x", _F), ("order_3x", _F),
    ("order_lo", pa.int64()), ("order_amp", pa.list_(_F)),
    # slave_run: 1 = the worker's first run of its FMU instance, n = its n-th (after n - 1 fmi2Reset)
    ("wall_s", _F), ("worker", pa.string()), ("slave_run", pa.int64()), ("finished_at", _F),
    ("config", pa.string()), ("fmu_sha256", pa.string()),
])


def _write(path: Path, table: pa.Table) -> None:
    write_atomic(path, lambda tmp: pq.write_table(table, tmp), durable=True)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


_TMP_RE = re.compile(r"^\..+\.(\d+)\.tmp$")


class SweepStore:
    """The result directory of one sweep."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self.points_dir = self.directory / "points"
        self.series_dir = self.directory / "series"
        self.summary = self.directory / "summary.parquet"

    def write_point(self, point: SweepPoint, row: dict, series: dict[str, np.ndarray] | None = None) -> Path:
        """Store one finished (or failed) point: its series first, then its row (the row marks it done)."""
        self.points_dir.mkdir(parents=True, exist_ok=True)
        if series is not None:
            self.series_dir.mkdir(parents=True, exist_ok=True)
            table = pa.table({k: np.asarray(v) for k, v in series.items()})
            _write(self.series_dir / f"{point.stem}.parquet", table)
        table = pa.Table.from_pylist([{name: row.get(name) for name in SCHEMA.names}], schema=SCHEMA)
        path = self.points_dir / f"{point.stem}.parquet"
        _write(path, table)
        return path

    def read(self) -> pa.Table:
        """Every stored row (an empty table of :data:`SCHEMA` when there is none). A part file that cannot
        be read (a disk fault, a foreign file) counts as not stored: one warning line, and the point runs
        again."""
        tables = []
        for part in sorted(self.points_dir.glob("*.parquet")) if self.points_dir.is_dir() else ():
            try:
                tables.append(pq.read_table(part, schema=SCHEMA))
            except (OSError, pa.ArrowException) as exc:
                print(f"warning: {part}: unreadable, the point runs again ({type(exc).__name__}: {exc})",
                      file=sys.stderr)
        return pa.concat_tables(tables) if tables else SCHEMA.empty_table()

    def lock(self) -> Path:
        """Take the directory for this process (``.lock`` created exclusively, holding the pid); one left by
        a process that is gone is taken over. Raises FileExistsError naming the live holder."""
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / ".lock"
        for _ in range(2):
            try:
                fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    holder = int(path.read_text().strip() or 0)
                except (OSError, ValueError):
                    holder = 0
                if holder and _pid_alive(holder):
                    raise FileExistsError(f"another sweep (pid {holder}) is running in {self.directory}") from None
                path.unlink(missing_ok=True)  # its process is gone
                continue
            with os.fdopen(fd, "w") as f:
                f.write(f"{os.getpid()}\n")
            return path
        raise FileExistsError(f"cannot take {path}")

    def unlock(self) -> None:
        """Release :meth:`lock` (only this process's)."""
        path = self.directory / ".lock"
        try:
            if int(path.read_text().strip()) == os.getpid():
                path.unlink()
        except (OSError, ValueError):
            pass

    def remove_stale_temporaries(self) -> list[Path]:
        """Delete the hidden temporaries a killed run left (``.<file>.<pid>.tmp`` of a process that is no
        longer running); returns them."""
        gone = []
        for folder in (self.directory, self.points_dir, self.series_dir):
            for tmp in folder.glob(".*.tmp") if folder.is_dir() else ():
                m = _TMP_RE.match(tmp.name)
                if m and not _pid_alive(int(m.group(1))):
                    tmp.unlink(missing_ok=True)
                    gone.append(tmp)
        return gone

    def rows_by_key(self) -> dict[tuple[str, float, float], dict]:
        """Stored rows by (gearbox, speed_rpm, torque_nm)."""
        return {(r["gearbox"], r["speed_rpm"], r["torque_nm"]): r for r in self.read().to_pylist()}

    def write_summary(self, points: list[SweepPoint]) -> tuple[Path, pa.Table]:
        """``summary.parquet``: the rows of ``points`` (the sweep file's grid, in its order) that are stored
        with the point's current config; stale or foreign part files stay out."""
        rows = self.rows_by_key()
        keep = [rows[p.key] for p in points if p.key in rows and rows[p.key]["config"] == p.config]
        table = pa.Table.from_pylist(keep, schema=SCHEMA)
        self.directory.mkdir(parents=True, exist_ok=True)
        _write(self.summary, table)
        return self.summary, table

"""One progress style for the long commands: a tqdm bar on a terminal, and periodic one-line updates when the
output goes to a file or a pipe (``paper: 3/7 scenarios, 45 s elapsed``, every :data:`INTERVAL` s, no
carriage returns); plus a one-line note, once, when a first run builds the LTCA mesh tables.

::

    with Progress(len(items), "paper", "scenarios") as bar:
        for item in items:
            work(item)
            bar.update()

``poll``: a function returning how many are done, for work that runs elsewhere (worker processes writing
their results): a background thread reads it, so the lines keep coming while nothing in this process moves.
``bar=False``: no bar of this one on a terminal (the work draws its own there), the lines when redirected.

Layer: base (what the jobs share). Uses: nothing of the harness; b2b_planetary (mesh, rig); tqdm.
"""

from __future__ import annotations

import os
import sys
import threading
import time as wallclock
from collections.abc import Callable
from pathlib import Path
from typing import TextIO

__all__ = ["INTERVAL", "Progress", "is_terminal", "note_once", "ltca_note", "LTCA_BUILD_S"]

#: Seconds between two update lines when redirected; ``B2B_PROGRESS_INTERVAL`` overrides it.
INTERVAL = 10.0
#: About how long (s) the LTCA tables of one gearbox take to build (both meshes; 22 s measured on a 2-core VM).
LTCA_BUILD_S = 25

_NOTED: set[str] = set()


def is_terminal(stream: TextIO | None = None) -> bool:
    """Whether ``stream`` (default stderr, where progress goes) is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or closed
        return False


def _interval() -> float:
    try:
        value = float(os.environ.get("B2B_PROGRESS_INTERVAL", INTERVAL))
    except ValueError:
        return INTERVAL
    return value if value > 0 else INTERVAL


class Progress:
    """Progress of ``total`` pieces of work (``unit``: their name, plural) under the label ``desc``.

    On a terminal (``stream``, default stderr): a tqdm bar (none with ``bar=False``). Elsewhere: a line
    ``desc: n/total unit, S s elapsed`` every ``interval`` s (default :data:`INTERVAL`) while it runs and one
    at the end. ``enabled=False``: nothing at all."""

    def __init__(self, total: int, desc: str, unit: str = "", *, stream: TextIO | None = None,
                 interval: float | None = None, poll: Callable[[], int] | None = None, bar: bool = True,
                 enabled: bool = True) -> None:
        self.total, self.desc, self.unit = int(total), desc, unit
        self.stream = sys.stderr if stream is None else stream
        self.interval = _interval() if interval is None else float(interval)
        self.poll = poll
        self.n = 0
        self.start = wallclock.perf_counter()
        self.terminal = is_terminal(self.stream)
        self._bar = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        if not enabled:
            return
        if self.terminal:
            if bar:
                from tqdm import tqdm

                self._bar = tqdm(total=self.total, desc=desc, unit=f" {unit}" if unit else "it", file=self.stream,
                                 leave=True, dynamic_ncols=True)
            if bar and poll is not None:
                self._thread = threading.Thread(target=self._run, name=f"progress-{desc}", daemon=True)
        else:
            self._thread = threading.Thread(target=self._run, name=f"progress-{desc}", daemon=True)
        if self._thread is not None:
            self._thread.start()

    # -- the work's side
    def update(self, n: int = 1) -> None:
        """``n`` more pieces done."""
        with self._lock:
            self._set(self.n + n)

    def close(self) -> None:
        """Stop; when redirected, write the last line (what was done, in how long)."""
        if self._stop.is_set():
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        with self._lock:
            self._read_poll()
            if self._bar is not None:
                self._bar.close()
            elif self._thread is not None and not self.terminal:
                self._line(final=True)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals
    def line(self) -> str:
        """The update line, as written when redirected."""
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.desc}: {self.n}/{self.total}{unit}, {wallclock.perf_counter() - self.start:.0f} s elapsed"

    def _set(self, n: int) -> None:
        n = max(0, min(int(n), self.total))
        if self._bar is not None and n != self.n:
            self._bar.update(n - self.n)
        self.n = n

    def _read_poll(self) -> None:
        if self.poll is not None:
            try:
                self._set(max(self.n, int(self.poll())))
            except Exception:  # a failing poll must not end the work
                pass

    def _line(self, final: bool = False) -> None:
        self.stream.write(self.line() + (" (done)" if final and self.n >= self.total else "") + "\n")
        self.stream.flush()

    def _run(self) -> None:
        # With a bar: read the poll once a second; without: a line every interval.
        wait = 1.0 if self._bar is not None else self.interval
        while not self._stop.wait(wait):
            with self._lock:
                self._read_poll()
                if self._bar is None and self.n < self.total:  # all done: the closing line says so
                    self._line()


def note_once(key: str, message: str, stream: TextIO | None = None) -> bool:
    """Write ``message`` (one line) to ``stream`` (default stderr) the first time ``key`` is noted in this
    process; returns whether it wrote."""
    if key in _NOTED:
        return False
    _NOTED.add(key)
    stream = sys.stderr if stream is None else stream
    stream.write(message + "\n")
    stream.flush()
    return True


def ltca_note(rig=None, gearbox: str = "hammami-2016", stream: TextIO | None = None) -> Path | None:
    """When the LTCA mesh tables of ``rig`` (default the paper's) are not in the cache yet, say once that this
    run builds them and where they go (``b2b_planetary.mesh.mesh_tables``); returns the table's cache file then,
    None when it is cached."""
    from b2b_planetary.mesh import mesh_tables as mt
    from b2b_planetary.rig.parameters import DEFAULT_RIG

    rig = DEFAULT_RIG if rig is None else rig
    # The file ltca_tables() reads or writes (its key: gear data, table sizes, the LTCA sources' digest).
    key = mt._cache_key(rig, mt.TABLE_N_PHASE, mt.TABLE_N_DELTA, mt.np.asarray(mt.TABLE_TORQUES, float))
    path = mt.cache_dir() / f"ltca_{key}.npz"
    if path.exists():
        return None
    note_once(f"ltca:{path}", f"building the LTCA mesh tables for {gearbox} (first run: ~{LTCA_BUILD_S} s; "
                              f"cached afterwards in {path.parent})", stream)
    return path

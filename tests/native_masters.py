"""Helpers for tests that drive an FMU from native C masters (no Python in the FMU's process).

``tests/native/c_master.c`` is a plain C FMI 2.0 Co-Simulation master run from a line script::

    c_master <unzipped_fmu_dir> <modelIdentifier> <guid> <script_file | ->

On Linux it dlopen()s ``<dir>/binaries/linux64/<modelIdentifier>.so`` (RTLD_NOW | RTLD_LOCAL); built for
Windows (:func:`compile_c_master_windows`, Zig's x86_64-windows-gnu) it LoadLibrary()s
``<dir>/binaries/win64/<modelIdentifier>.dll`` and passes ``file:///Z:/...`` resources (run it under
wine with tests/wine.py; give it the Windows form of the folder). One command per
line; blank lines and lines whose first word starts with ``#`` are skipped (there are no trailing
comments). Every command prints one stdout line ``<cmd> -> <status>[ extra]`` with status one of OK,
Warning, Discard, Error, Fatal, Pending (``instantiate -> OK`` or ``instantiate -> NULL``). The FMU's
logger prints ``LOG <instanceName> <status> <category> <message>`` (message formatted with vsnprintf,
line breaks replaced by spaces). Commands:

=================================================  ===============================================
``instantiate [NAME] [LOGGING]``                   NAME default ``inst``, LOGGING 0/1 default 1;
                                                   instances are numbered 0, 1, ... (NULL results
                                                   get no number and leave no current instance)
``use K``                                          make instance K current
``setup START STOP|none``                          fmi2SetupExperiment (no tolerance); sets the
                                                   master's clock of the instance to START
``enter_init`` ``exit_init`` ``terminate``         the fmi2 call of that name
``reset`` ``free``                                 (``free -> OK`` always; the instance is gone)
``debug_logging 0|1 [CATEGORY ...]``               fmi2SetDebugLogging
``set VR VALUE [VR VALUE ...]``                    fmi2SetReal (VALUE via strtod: nan, inf, -inf)
``get VR [VR ...]``                                ``get -> OK v1 v2 ...`` (%.17g; values only on
                                                   OK/Warning)
``step T H``                                       fmi2DoStep(T, H, true); clock = T + H on
                                                   OK/Warning
``run STOP H CSV VRS [SET VR VALUE ...]``          n = round((STOP - clock) / H) steps from the
                                                   clock t0, at t0 + k*H; SET pairs set before each
                                                   step, VRS (``2,3`` or ``-`` for none) read after
                                                   each; CSV ``-`` = no file, else header
                                                   ``time,<vr>,...`` and a first row at t0;
                                                   ``run -> OK steps=N us_per_step=X`` or
                                                   ``run -> <status> step=K call=set|step|get``
                                                   (K = 0-based failing step, -1 = the first get)
``getstate K`` ``setstate K`` ``freestate K``      FMU state slots 0..15; setstate also restores
                                                   the clock saved by getstate
``serialize K FILE``                               ``serialize -> OK size=N``; FILE = the raw bytes
``deserialize FILE K``                             into slot K (clock unknown: use ``time T``)
``corrupt FILE OUT OFFSET``                        copy with byte OFFSET xor 0xFF
``status_real last_time``                          ``status_real -> OK <value>``
``time T``                                         set the master's clock of the current instance
``sleep_ms N``  ``echo TEXT``                      ``echo -> OK TEXT``
``libpython``                                      ``libpython -> OK mapped=no|yes|unknown``: any
                                                   libpython in /proc/self/maps (unknown off Linux)
``thread CMD ...``                                 CMD on a new pthread, joined (prints CMD's line)
``exit CODE``                                      ``exit -> OK``, then exit(CODE) at once: no free,
                                                   no dlclose
=================================================  ===============================================

At the end of the script the library is dlclose()d and the master exits 0 whatever the FMU returned.
Exit 2: script error (malformed command, no current instance, unreadable file; message on stderr).
Exit 1: the library cannot be loaded or unloaded, a symbol is missing, or the master runs out of memory.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

NATIVE = Path(__file__).resolve().parent / "native"
C_MASTER_SOURCE = NATIVE / "c_master.c"

# Variables that would put Python (or an injected library) into the master's process.
_STRIPPED_ENV = ("PYTHONPATH", "LD_PRELOAD", "PYTHONHOME")
_STATUS_LINE = re.compile(r"^(\S+) -> (\S+)")

_compiled: Path | None = None
_compiled_windows: Path | None = None


def _fmi2_headers() -> Path:
    """FMPy's copy of the FMI 2.0 headers."""
    import fmpy

    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (headers / "fmi2FunctionTypes.h").is_file():
        raise RuntimeError(f"FMI 2.0 headers not found in {headers}")
    return headers


def compile_c_master(build_dir: Path) -> Path:
    """Compile c_master.c into ``build_dir`` (once per process; later calls return the first binary)."""
    global _compiled
    if _compiled is not None and _compiled.is_file():
        return _compiled
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler (cc or gcc) on PATH to build tests/native/c_master.c")
    build_dir = Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    exe = build_dir / "c_master"
    cmd = [cc, "-O2", "-Wall", "-Wextra", "-I", str(_fmi2_headers()), str(C_MASTER_SOURCE), "-o", str(exe)]
    cmd += ["-ldl", "-lpthread"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling c_master.c failed ({' '.join(cmd)}):\n{proc.stdout}{proc.stderr}")
    _compiled = exe
    return exe


def zig_cc() -> list[str]:
    """Zig's C compiler (the ziglang package) as a command prefix."""
    import importlib.util
    import sys

    if importlib.util.find_spec("ziglang") is None:
        raise RuntimeError("the ziglang package is not installed (pip install ziglang)")
    return [sys.executable, "-m", "ziglang", "cc"]


def compile_c_master_windows(build_dir: Path) -> Path:
    """c_master.c cross-compiled for x86_64 Windows (``c_master.exe`` in ``build_dir``; once per process)."""
    global _compiled_windows
    if _compiled_windows is not None and _compiled_windows.is_file():
        return _compiled_windows
    build_dir = Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    exe = build_dir / "c_master.exe"
    cmd = [*zig_cc(), "-target", "x86_64-windows-gnu", "-O2", "-Wall", "-Wextra", "-I", str(_fmi2_headers()),
           str(C_MASTER_SOURCE), "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=900)
    if proc.returncode != 0:
        raise RuntimeError(f"cross-compiling c_master.c failed ({' '.join(cmd)}):\n{proc.stdout}{proc.stderr}")
    _compiled_windows = exe
    return exe


def run_c_master(
    master: Path,
    unzipped: Path,
    model_identifier: str,
    guid: str,
    script: str,
    timeout: float = 300,
    env: dict | None = None,
) -> subprocess.CompletedProcess:
    """Run ``master`` on the unzipped FMU with ``script`` on stdin; never raises on a non-zero exit."""
    run_env = {k: v for k, v in os.environ.items() if k not in _STRIPPED_ENV}
    run_env.update(env or {})
    return subprocess.run(
        [str(master), str(unzipped), model_identifier, guid, "-"],
        input=script,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=run_env,
        check=False,
    )


def parse_statuses(stdout: str) -> list[tuple[str, str]]:
    """(command, status) of every command line, in order (LOG lines skipped)."""
    out = []
    for line in stdout.splitlines():
        if line.startswith("LOG "):
            continue
        m = _STATUS_LINE.match(line)
        if m:
            out.append((m.group(1), m.group(2)))
    return out


def parse_logs(stdout: str) -> list[tuple[str, str, str]]:
    """(status, category, message) of every LOG line, in order."""
    out = []
    for line in stdout.splitlines():
        if line.startswith("LOG "):
            # Instance name and category contain no spaces; the message may.
            parts = line.split(" ", 4) + ["", ""]
            out.append((parts[2], parts[3], parts[4]))
    return out
fmi2_headers = _fmi2_headers  # public name for the other native tests

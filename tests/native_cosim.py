"""Build and run ``tests/native/cosim_master``: a C program that drives one FMU through OSP libcosim's C API.

The program links the ``libcosimc.so`` that the libcosimpy wheel ships (rpath set, so it runs with no
``LD_LIBRARY_PATH``) and runs in a process with no Python in it. See ``tests/native/cosim_master.c``
for its command line and output.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import threading
from collections.abc import Mapping, Sequence
from importlib.util import find_spec
from pathlib import Path

import numpy as np

NATIVE_DIR = Path(__file__).resolve().parent / "native"
SOURCES = (NATIVE_DIR / "cosim_master.c", NATIVE_DIR / "cosim_api.h", NATIVE_DIR / "fmu_master.h")

_BUILT: dict[Path, Path] = {}
_LOCK = threading.Lock()


def libcosimc_path() -> Path | None:
    """``libcosimc.so`` from the installed libcosimpy package, or None (not installed / not shipped)."""
    spec = find_spec("libcosimpy")  # locate without importing it
    if spec is None or not spec.submodule_search_locations:
        return None
    for location in spec.submodule_search_locations:
        candidate = Path(location) / "libcosimc" / "libcosimc.so"
        if candidate.is_file():
            return candidate.resolve()
    return None


def compile_cosim_master(build_dir: Path) -> Path:
    """Compile ``cosim_master`` into ``build_dir`` (at most once per process and directory); its path.

    Raises RuntimeError, with the compiler's output, when libcosimc is missing or compilation fails.
    """
    build_dir = Path(build_dir).resolve()
    with _LOCK:
        if build_dir in _BUILT and _BUILT[build_dir].is_file():
            return _BUILT[build_dir]
        lib = libcosimc_path()
        if lib is None:
            raise RuntimeError("libcosimc.so not found: is libcosimpy installed?")
        cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            raise RuntimeError("no C compiler found (cc / gcc / $CC)")
        build_dir.mkdir(parents=True, exist_ok=True)
        exe = build_dir / "cosim_master"
        libdir = str(lib.parent)
        cmd = [cc, "-O2", "-Wall", str(SOURCES[0]), "-o", str(exe), f"-L{libdir}", "-lcosimc", f"-Wl,-rpath,{libdir}"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 or not exe.is_file():
            raise RuntimeError(
                f"compiling cosim_master failed (exit {proc.returncode}): {' '.join(cmd)}\n"
                f"--- stdout ---\n{proc.stdout}\n--- stderr ---\n{proc.stderr}"
            )
        _BUILT[build_dir] = exe
        return exe


def clean_env() -> dict[str, str]:
    """``os.environ`` without the variables that would inject Python or libraries into the child."""
    drop = {"PYTHONPATH", "LD_PRELOAD", "PYTHONHOME"}
    return {k: v for k, v in os.environ.items() if k not in drop}


def run_cosim_master(
    exe: Path,
    fmu: Path,
    stop: float,
    step: float,
    out_names: Sequence[str],
    sets: Mapping[str, float] | None = None,
    csv: Path | None = None,
    timeout: float = 300,
    extra_args: Sequence[str] = (),
) -> subprocess.CompletedProcess:
    """Run ``cosim_master`` on ``fmu`` for ``stop`` s at ``step`` s; text output captured, not checked.

    ``sets``: initial values of real variables (``--set NAME=VALUE``); ``csv``: where to write the
    outputs (None: no CSV); ``extra_args``: further options such as ``["--threads", "0"]``.
    """
    if not out_names:
        raise ValueError("out_names must name at least one variable")
    args = [str(exe), str(fmu), repr(float(stop)), repr(float(step)), str(csv) if csv is not None else "-"]
    args.append(",".join(out_names))
    for name, value in (sets or {}).items():
        args += ["--set", f"{name}={float(value)!r}"]
    args += list(extra_args)
    return subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=clean_env())


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """The CSV written by ``cosim_master``: column name -> float array (``time`` first)."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=float)
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {len(header)} header names but {data.shape[1]} columns")
    return {name: data[:, i].copy() for i, name in enumerate(header)}

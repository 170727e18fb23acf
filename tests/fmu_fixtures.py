"""Helpers shared by the FMU tests: build the FMU once per session, drive it with fmpy/libcosim."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # build_fmu.py and crosscheck.py live at the repo root
    sys.path.insert(0, str(ROOT))

_BUILT: dict[str, Path] = {}


def build_once(tmp_path_factory, tables: str = "analytic", runtime: str = "c", fmi_version: int = 2) -> Path:
    """The FMU built with ``tables``, ``runtime`` ("c": self-contained, host binary only; "python": pythonfmu's)
    and ``fmi_version`` into a session temp dir (built at most once per session)."""
    key = (tables if runtime == "c" else f"{tables}-{runtime}") + ("" if fmi_version == 2 else f"-fmi{fmi_version}")
    if key not in _BUILT:
        from build_fmu import build

        out = tmp_path_factory.mktemp(f"fmu_{key}") / "BackToBackPlanetary.fmu"
        _BUILT[key] = build(out, tables=tables, runtime=runtime, fmi_version=fmi_version,
                             platforms="host" if runtime == "c" else None)
    return _BUILT[key]


def unzip(fmu: Path, target: Path) -> Path:
    """``fmu`` extracted into ``target`` (for masters that take an unzipped FMU)."""
    import zipfile

    with zipfile.ZipFile(fmu) as z:
        z.extractall(target)
    return target


def describe(unzipped: Path) -> dict:
    """{"guid": ..., "vrs": {name: valueReference}} of an unzipped FMU."""
    import xml.etree.ElementTree as ET

    root = ET.parse(Path(unzipped) / "modelDescription.xml").getroot()
    vrs = {sv.get("name"): int(sv.get("valueReference")) for sv in root.iter("ScalarVariable")}
    return {"guid": root.get("guid"), "vrs": vrs}


def speed_ramp(t):
    """Motor speed input (rad/s): 1500 rpm rising at 3000 rpm/s."""
    return 1500.0 * np.pi / 30.0 + 3000.0 * np.pi / 30.0 * np.asarray(t, float)


def torque_ramp(t):
    """Arm torque input (N·m): 100 N·m rising at 4000 N·m/s."""
    return 100.0 + 4000.0 * np.asarray(t, float)


def input_table(t_end: float, h: float, speed: Callable = speed_ramp, torque: Callable = torque_ramp) -> np.ndarray:
    """fmpy input table sampled on the communication grid (fmpy interpolates linearly between rows)."""
    t = np.arange(int(round(t_end / h)) + 1) * h
    return np.array(
        list(zip(t, speed(t), torque(t), strict=True)),
        dtype=[("time", float), ("motor_speed", float), ("arm_torque", float)],
    )


def library_solver_with_fmu_table(fmu: Path):
    """A host-side ``Solver`` on the mesh table shipped in ``fmu`` (same law as the FMU)."""
    import zipfile

    from b2b_planetary.mesh.mesh_law import TabulatedMeshLaw
    from b2b_planetary.solvers.solver import Solver

    with zipfile.ZipFile(fmu) as z:
        tmp = Path(fmu).with_suffix(".mesh_table.npz")
        tmp.write_bytes(z.read("resources/mesh_table.npz"))
    return Solver(mesh_law=TabulatedMeshLaw.load(tmp))


class Recorder:
    """fmpy logger callback that keeps (status, message) pairs."""

    def __init__(self) -> None:
        self.messages: list[tuple[int, str]] = []

    def __call__(self, component, instance, status, category, message) -> None:
        self.messages.append((int(status), message.decode() if isinstance(message, bytes) else str(message)))

    def text(self) -> str:
        return "\n".join(m for _, m in self.messages)


def open_slave(fmu: Path, unzipdir: str | None = None, instance: str = "b2b", recorder: Recorder | None = None):
    """An fmpy FMU2Slave instantiated with debug logging on; returns (slave, vrs by name).

    ``recorder`` receives the log messages (pythonfmu forwards them only with loggingOn).
    """
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import (
        FMU2Slave,
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )

    md = read_model_description(str(fmu))
    unzipdir = unzipdir or extract(str(fmu))
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=instance,
    )
    callbacks = None
    if recorder is not None:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(recorder)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    return slave, vrs


def run_subprocess(code: str, timeout: float = 240.0, env: dict | None = None) -> tuple[int, dict | None, str]:
    """Run ``code`` in a fresh interpreter (environment ``env``, default this one's); it prints one JSON
    line prefixed 'RESULT '."""
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=str(ROOT),
        env=env,
    )
    result = None
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            result = json.loads(line[len("RESULT ") :])
    return proc.returncode, result, proc.stdout + proc.stderr

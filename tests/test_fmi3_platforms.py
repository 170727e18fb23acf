"""The FMI 3.0 FMU built with ``--platforms all`` in a plain C FMI 3.0 master (tests/native/c_master3.c), as
tests/test_fmu_platforms.py does for FMI 2.0:

* x86_64-linux: c_master3 compiled with gcc against fmpy's FMI 3.0 headers, run under ``env -i``: exit 0,
  and fmpy's FMI 3.0 API (FMU3Slave) on the same grid gives the same numbers bit for bit;
* x86_64-windows: c_master3 cross-compiled with Zig for x86_64-windows-gnu and run under wine (resourcePath
  ``Z:\\...\\resources\\``): the linux numbers bit for bit, except the two ring accelerations (they go through
  cos, whose Windows C library may differ from glibc's by an ulp): within 1e-12 of their range.
"""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
import wine
from fmu_fixtures import unzip
from native_masters import NATIVE, fmi2_headers, zig_cc

from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM

ID = "BackToBackPlanetary"
MASTER_SOURCE = NATIVE / "c_master3.c"
W, TQ = 1500.0 * RAD_S_PER_RPM, 100.0
N_STEPS, H = 2000, 1e-4
#: Windows vs Linux, relative to each signal's range (max |x| over the run), for the ring accelerations.
WIN_RTOL = 1e-12
TRANSCENDENTAL_OUTPUTS = ("test_ring_accel", "reaction_ring_accel")


def _headers() -> Path:
    """fmpy's copy of the FMI headers (2.0 and 3.0 side by side)."""
    headers = fmi2_headers()
    if not (headers / "fmi3FunctionTypes.h").is_file():
        raise RuntimeError(f"FMI 3.0 headers not found in {headers}")
    return headers


def _compile(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=900)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling c_master3.c for {what} failed ({' '.join(cmd)}):\n{proc.stdout}{proc.stderr}")


@pytest.fixture(scope="module")
def fmu_all(tmp_path_factory) -> Path:
    from build_fmu import build

    return build(tmp_path_factory.mktemp("fmi3_all") / f"{ID}.fmu", tables="analytic", fmi_version=3,
                 platforms="all")


@pytest.fixture(scope="module")
def unzipped(fmu_all, tmp_path_factory) -> Path:
    return unzip(fmu_all, tmp_path_factory.mktemp("fmi3_all_unzipped"))


@pytest.fixture(scope="module")
def md(fmu_all):
    from fmpy import read_model_description

    return read_model_description(str(fmu_all))


@pytest.fixture(scope="module")
def layout(md) -> tuple[str, str, list[str]]:
    """(INPUTS, OUTPUTS arguments of c_master3, the column names of its values: arrays element by element)."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inputs = f"{vr['motor_speed']}={W!r},{vr['arm_torque']}={TQ!r}"
    outs, names = [], []
    for v in md.modelVariables:
        if v.causality == "output":
            n = int(v.dimensions[0].start) if v.dimensions else 1
            outs.append(f"{v.valueReference}:{n}")
            names += [f"{v.name}[{i}]" for i in range(n)] if v.dimensions else [v.name]
    return inputs, ",".join(outs), names


@pytest.fixture(scope="module")
def linux_master(tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("c_master3") / "c_master3"
    _compile(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-O2", "-Wall", "-Wextra", "-Werror",
              "-I", str(_headers()), str(MASTER_SOURCE), "-o", str(exe), "-ldl"], "linux")
    return exe


@pytest.fixture(scope="module")
def windows_master(tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("c_master3_win") / "c_master3.exe"
    _compile([*zig_cc(), "-target", "x86_64-windows-gnu", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(_headers()),
              str(MASTER_SOURCE), "-o", str(exe)], "x86_64-windows")
    return exe


def _parse(proc: subprocess.CompletedProcess, where: str, n_columns: int) -> np.ndarray:
    assert proc.returncode == 0, f"{where}: exit {proc.returncode}\n{proc.stdout[-1000:]}{proc.stderr[-3000:]}"
    assert "STATS steps=2000 " in proc.stderr and "FAIL" not in proc.stderr, proc.stderr[-2000:]
    data = np.array([[float(x) for x in line.split()] for line in proc.stdout.splitlines() if line.strip()])
    assert data.shape == (N_STEPS + 1, 1 + n_columns), (where, data.shape)
    return data


@pytest.fixture(scope="module")
def linux_result(linux_master, unzipped, md, layout) -> np.ndarray:
    inputs, outputs, names = layout
    proc = subprocess.run(["env", "-i", str(linux_master), str(unzipped), ID, md.guid, str(N_STEPS), repr(H), inputs,
                           outputs], capture_output=True, text=True, timeout=300, check=False)
    return _parse(proc, "x86_64-linux", len(names))


def test_the_fmu_ships_the_fmi3_platform_binaries(fmu_all):
    with zipfile.ZipFile(fmu_all) as z:
        names = set(z.namelist())
    for tup, ext in (("x86_64-linux", "so"), ("x86_64-windows", "dll"), ("x86_64-darwin", "dylib"),
                     ("aarch64-darwin", "dylib")):
        assert f"binaries/{tup}/{ID}.{ext}" in names, sorted(n for n in names if n.startswith("binaries/"))


def test_linux_c_master_matches_fmpy_fmi3_bit_for_bit(linux_result, unzipped, md, layout):
    """The C master's numbers are those of fmpy's FMU3Slave stepping the same grid with the same inputs."""
    from fmpy.fmi3 import FMU3Slave

    _, _, names = layout
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v for v in md.modelVariables if v.causality == "output"]
    n_values = len(names)
    slave = FMU3Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier=ID, instanceName="ref")
    slave.instantiate(logMessage=lambda *args: None)
    try:
        slave.enterInitializationMode(startTime=0.0)
        slave.setFloat64([vr["motor_speed"], vr["arm_torque"]], [W, TQ])
        slave.exitInitializationMode()
        rows = [[0.0, *slave.getFloat64([v.valueReference for v in outs], n_values)]]
        for k in range(N_STEPS):
            slave.setFloat64([vr["motor_speed"], vr["arm_torque"]], [W, TQ])
            slave.doStep(k * H, H)
            rows.append([(k + 1) * H, *slave.getFloat64([v.valueReference for v in outs], n_values)])
        slave.terminate()
    finally:
        slave.freeInstance()
    ref = np.array(rows)
    assert np.array_equal(linux_result, ref)
    assert np.ptp(linux_result[:, 1 + names.index("test_ring_accel")]) > 0


def test_win64_under_wine_gives_the_linux_numbers(wine_prefix, windows_master, unzipped, md, layout, linux_result):
    inputs, outputs, names = layout
    proc = wine.run(windows_master, [wine.windows_path(unzipped), ID, md.guid, str(N_STEPS), repr(H), inputs, outputs],
                    prefix=wine_prefix)
    win = _parse(proc, "x86_64-windows under wine", len(names))
    assert np.array_equal(win[:, 0], linux_result[:, 0])
    report, n_equal = [], 0
    for j, name in enumerate(names, start=1):
        a, b = win[:, j], linux_result[:, j]
        assert np.all(np.isfinite(a)), name
        diff = float(np.max(np.abs(a - b)))
        rel = diff / max(float(np.max(np.abs(b))), 1e-300)
        n_equal += bool(np.array_equal(a, b))
        report.append(f"{name}: max |win - linux| = {diff:.3g} ({rel:.3g} of its range)")
        if name in TRANSCENDENTAL_OUTPUTS:
            assert rel <= WIN_RTOL, report[-1]
        else:
            assert np.array_equal(a, b), report[-1]
    print(f"FMI 3.0 win64 vs linux: {n_equal} of {len(names)} output values bit for bit\n" + "\n".join(report[:2]))

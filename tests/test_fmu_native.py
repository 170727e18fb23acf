"""The FMU in native masters (no Python in the process, no LD_PRELOAD/PYTHONPATH; the C master checks
/proc/self/maps for libpython): the project's own C
master and OSP libcosim's C API. Same numbers as ``b2b_planetary.simulate``, clean exits, any thread."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from native_cosim import compile_cosim_master, libcosimc_path, read_csv, run_cosim_master
from native_masters import parse_statuses, run_c_master

import b2b_planetary
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM

W, TQ = 1500.0 * RAD_S_PER_RPM, 100.0  # 1500 rpm, 100 N·m
T_END, H = 1.0, 1e-4
RUNS = 20


@pytest.fixture(scope="module")
def reference(solver) -> dict:
    return b2b_planetary.simulate(T_END, W, TQ, H, solver=solver)


def _library_on(solver, grid: np.ndarray) -> dict:
    """The library on a master's own time grid (each step the difference of two grid points)."""
    grid = np.ascontiguousarray(grid, dtype=float)
    return solver.run(grid, np.full(grid.shape, W), np.full(grid.shape, TQ))


def _script(description: dict, csv: Path | str, body: str = "") -> str:
    vrs = description["vrs"]
    outs = ",".join(str(vrs[n]) for n in b2b_planetary.OUTPUT_NAMES)
    return f"""
instantiate b2b 0
libpython
setup 0 none
enter_init
exit_init
{body}
run {T_END} {H} {csv} {outs} SET {vrs['motor_speed']} {W!r} {vrs['arm_torque']} {TQ!r}
libpython
terminate
free
"""


def _read(csv: Path, description: dict) -> dict[str, np.ndarray]:
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    by_vr = {vr: name for name, vr in description["vrs"].items()}
    header = csv.read_text().splitlines()[0].split(",")
    return {("time" if h == "time" else by_vr[int(h)]): data[:, i] for i, h in enumerate(header)}


def _assert_matches(result: dict, reference: dict, rtol: float = 1e-12) -> None:
    assert np.allclose(result["time"], reference["time"], rtol=1e-15, atol=0)
    assert result["time"].size == reference["time"].size
    for name in b2b_planetary.OUTPUT_NAMES:
        ref, got = reference[name], result[name]
        scale = max(float(np.max(np.abs(ref))), 1e-300)
        err = float(np.max(np.abs(got - ref))) / scale
        assert err <= rtol, f"{name}: relative difference {err:.3g} > {rtol:g}"


def test_the_binary_needs_no_libpython_and_exports_fmi2(unzipped):
    """No NEEDED libpython and no undefined Python symbol: it loads in any process."""
    so = unzipped / "binaries" / "linux64" / "BackToBackPlanetary.so"
    dyn = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    assert "libpython" not in dyn, dyn
    defined = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2SetReal", "fmi2GetReal", "fmi2DeSerializeFMUstate"} <= set(
        re.findall(r"\bfmi2\w+", defined)
    )
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True, text=True, check=True)
    assert not re.search(r"\bPy|_Py", undefined.stdout), undefined.stdout


def test_c_master_runs_clean_and_matches_the_library(master, unzipped, description, reference, tmp_path):
    """20 runs of 1 s at 1500 rpm / 100 N·m in a plain C process: exit 0 each, library numbers."""
    first = None
    for k in range(RUNS):
        csv = tmp_path / f"run{k}.csv"
        proc = run_c_master(master, unzipped, "BackToBackPlanetary", description["guid"], _script(description, csv))
        assert proc.returncode == 0, f"run {k}: exit {proc.returncode}\n{proc.stdout[-2000:]}{proc.stderr[-3000:]}"
        statuses = parse_statuses(proc.stdout)
        assert all(s == "OK" for _, s in statuses), statuses
        # no libpython in the process, after instantiate and after the run (/proc/self/maps)
        assert re.findall(r"^libpython -> OK mapped=(\w+)", proc.stdout, re.M) == ["no", "no"], proc.stdout
        result = _read(csv, description)
        if first is None:
            first = result
            _assert_matches(result, reference, rtol=0)  # bit for bit (the contract: 1e-12)
        else:
            for name in b2b_planetary.OUTPUT_NAMES:
                assert np.array_equal(result[name], first[name]), f"run {k}: {name} differs from run 0"


def test_c_master_steps_from_other_threads(master, unzipped, description, solver, tmp_path):
    """The first steps from fresh threads (no Python thread state), then the rest: same numbers."""
    vrs = description["vrs"]
    body = "\n".join(
        [f"thread set {vrs['motor_speed']} {W!r} {vrs['arm_torque']} {TQ!r}"]
        + [f"thread step {k * H!r} {(k + 1) * H - k * H!r}" for k in range(3)]
    )
    csv = tmp_path / "threads.csv"
    proc = run_c_master(master, unzipped, "BackToBackPlanetary", description["guid"], _script(description, csv, body))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert all(s == "OK" for _, s in parse_statuses(proc.stdout)), proc.stdout
    result = _read(csv, description)
    grid = np.concatenate([[0.0, H, 2 * H], result["time"]])  # the thread steps, then the run
    expected = _library_on(solver, grid)
    _assert_matches(result, {name: expected[name][3:] for name in ("time", *b2b_planetary.OUTPUT_NAMES)}, rtol=0)


def test_two_instances_and_unload_in_one_c_process(master, unzipped, description, tmp_path):
    vrs = description["vrs"]
    script = f"""
instantiate a 0
instantiate b 0
use 0
setup 0 none
enter_init
exit_init
use 1
setup 0 none
enter_init
set {vrs['arm_torque']} 300
exit_init
use 0
run 0.01 {H} {tmp_path / 'a.csv'} {vrs['carrier_speed']},{vrs['mesh_force_test_sun_planet1']}
use 1
run 0.01 {H} {tmp_path / 'b.csv'} {vrs['carrier_speed']},{vrs['mesh_force_test_sun_planet1']}
free
use 0
free
"""
    proc = run_c_master(master, unzipped, "BackToBackPlanetary", description["guid"], script)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    a = np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(tmp_path / "b.csv", delimiter=",", skiprows=1)
    assert b[-1, 2] > 2.0 * a[-1, 2] > 0.0  # 300 N·m against 100 N·m: the instances are independent


@pytest.fixture(scope="module")
def cosim_master(tmp_path_factory) -> Path:
    if libcosimc_path() is None:  # libcosimpy is a declared test dependency (pyproject [test]): not a skip
        pytest.fail("libcosimc.so not found: libcosimpy, a test dependency, is not installed or ships no "
                    "libcosimc/libcosimc.so (pip install -e '.[test]')", pytrace=False)
    return compile_cosim_master(tmp_path_factory.mktemp("cosim_master"))


@pytest.mark.slow
def test_libcosim_c_api_runs_the_fmu_and_matches_the_library(cosim_master, fmu, reference, solver, tmp_path):
    """OSP libcosim's C API (its own worker thread steps the FMU), no Python in the process."""
    csv = tmp_path / "cosim.csv"
    names = list(b2b_planetary.OUTPUT_NAMES)
    proc = run_cosim_master(cosim_master, fmu, T_END, H, names, {"motor_speed": W, "arm_torque": TQ}, csv)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert re.search(r"cosim_master -> OK steps=10000 ", proc.stdout), proc.stdout
    result = read_csv(csv)
    # libcosim keeps time in integer nanoseconds, so its grid is not k*H to the last bit; on that grid
    # the library gives the same numbers. (On k*H the Newmark accelerations differ by ~1e-11
    # relative: a = 4/h² (u - u_pred) turns a last-bit difference of u into that.)
    _assert_matches(result, reference, rtol=1e-10)
    _assert_matches(result, _library_on(solver, result["time"]), rtol=1e-12)

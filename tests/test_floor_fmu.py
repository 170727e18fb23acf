"""The Floor FMU (benchmarks/floor_fmu) through the native C master and through fmpy."""

from __future__ import annotations

import importlib.util
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from native_masters import parse_logs, parse_statuses, run_c_master

ROOT = Path(__file__).resolve().parents[1]
TAU = 0.01
H = 1e-3

RESPONSE_SCRIPT = """
instantiate
setup 0 1
enter_init
set 1 1.0
exit_init
run 1 1e-3 {csv} 2
get 2
terminate
free
"""


def _load_build_floor():
    """benchmarks/floor_fmu/build_floor.py as a module (benchmarks/ is not a package)."""
    path = ROOT / "benchmarks" / "floor_fmu" / "build_floor.py"
    spec = importlib.util.spec_from_file_location("build_floor", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def floor(tmp_path_factory) -> tuple[Path, Path, str]:
    """(FMU file, unzipped directory, guid) of a freshly built Floor FMU."""
    tmp = tmp_path_factory.mktemp("floor")
    fmu = _load_build_floor().build_floor_fmu(tmp / "Floor.fmu")
    unzipped = tmp / "unzipped"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzipped)
    return fmu, unzipped, read_model_description(str(fmu)).guid


def _run(master: Path, floor: tuple[Path, Path, str], script: str):
    _, unzipped, guid = floor
    return run_c_master(master, unzipped, "Floor", guid, script, timeout=60)


def _exact(t: np.ndarray) -> np.ndarray:
    """y(t) for x(0) = 0 and u = 1 from t = 0."""
    return -np.expm1(-t / TAU)


def _response(master: Path, floor, tmp_path: Path) -> tuple[np.ndarray, np.ndarray, str]:
    csv = tmp_path / "y.csv"
    proc = _run(master, floor, RESPONSE_SCRIPT.format(csv=csv))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert csv.read_text().splitlines()[0] == "time,2"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1], proc.stdout


def test_c_master_exponential_response(master, floor, tmp_path):
    t, y, stdout = _response(master, floor, tmp_path)
    statuses = parse_statuses(stdout)
    assert [c for c, _ in statuses] == [
        "instantiate",
        "setup",
        "enter_init",
        "set",
        "exit_init",
        "run",
        "get",
        "terminate",
        "free",
    ]
    assert all(s == "OK" for _, s in statuses)
    assert parse_logs(stdout) == []
    assert len(t) == 1001
    np.testing.assert_array_equal(t, np.arange(1001) * H)  # t0 + k*H, no accumulated drift
    np.testing.assert_allclose(y, _exact(t), rtol=1e-12, atol=0)
    get_line = next(line for line in stdout.splitlines() if line.startswith("get -> OK "))
    assert float(get_line.split()[-1]) == y[-1]
    assert math.isclose(y[-1], 1.0, rel_tol=1e-12)


def test_c_master_repeated_runs_exit_cleanly(master, floor, tmp_path):
    for i in range(5):
        proc = _run(master, floor, RESPONSE_SCRIPT.format(csv="-"))
        assert proc.returncode == 0, f"run {i}: exit {proc.returncode}\n{proc.stderr}"
        assert ("run", "OK") in parse_statuses(proc.stdout)


def test_fmpy_matches_c_master(master, floor, tmp_path):
    t, y, _ = _response(master, floor, tmp_path)
    res = simulate_fmu(
        str(floor[0]), start_time=0.0, stop_time=1.0, step_size=H, output_interval=H, start_values={"u": 1.0}
    )
    assert len(res) == len(t)
    np.testing.assert_allclose(res["time"], t, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(res["y"], y, rtol=1e-12, atol=0)


def test_bad_value_reference_is_error(master, floor):
    proc = _run(master, floor, "instantiate\nsetup 0 1\nenter_init\nset 99 1.0\nget 99\nset 1 0.5\nget 1\n")
    assert proc.returncode == 0, proc.stderr
    assert parse_statuses(proc.stdout)[3:] == [("set", "Error"), ("get", "Error"), ("set", "OK"), ("get", "OK")]
    assert "get -> OK 0.5" in proc.stdout
    logs = parse_logs(proc.stdout)
    assert [(s, c) for s, c, _ in logs] == [("Error", "logStatusError")] * 2
    assert all("unknown value reference 99" in m for _, _, m in logs)


def test_state_serialize_and_threads(master, floor, tmp_path):
    state, bad = tmp_path / "state.bin", tmp_path / "bad.bin"
    script = f"""
instantiate
setup 0 none
enter_init
set 1 1
exit_init
run 0.02 1e-3 - 2
getstate 0
serialize 0 {state}
get 2
thread run 0.05 1e-3 - 2
status_real last_time
setstate 0
get 2
corrupt {state} {bad} 9
deserialize {bad} 1
deserialize {state} 2
run 0.03 1e-3 - 2
setstate 2
get 2
freestate 0
freestate 2
echo done
"""
    proc = _run(master, floor, script)
    assert proc.returncode == 0, proc.stderr
    statuses = parse_statuses(proc.stdout)
    assert [s for c, s in statuses if c == "deserialize"] == ["Error", "OK"]  # corrupt, then intact
    assert all(s == "OK" for c, s in statuses if c != "deserialize")
    gets = [float(line.split()[-1]) for line in proc.stdout.splitlines() if line.startswith("get -> OK")]
    y02 = -math.expm1(-0.02 / TAU)
    assert gets == pytest.approx([y02] * 3, rel=1e-12)  # saved, restored, deserialized
    assert "status_real -> OK 0.05" in proc.stdout
    assert "serialize -> OK size=72" in proc.stdout
    assert any("checksum" in m for _, _, m in parse_logs(proc.stdout))
    assert proc.stdout.rstrip().endswith("echo -> OK done")


def test_malformed_command_exits_2(master, floor):
    proc = _run(master, floor, "instantiate\nset 1\n")
    assert proc.returncode == 2
    assert "line 2" in proc.stderr
    proc = _run(master, floor, "instantiate\nexit 3\necho unreachable\n")
    assert proc.returncode == 3
    assert parse_statuses(proc.stdout) == [("instantiate", "OK"), ("exit", "OK")]

"""cosim_master (tests/native, OSP libcosim's C API, no Python in the process) runs the native Floor FMU exactly."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest
from native_cosim import compile_cosim_master, libcosimc_path, read_csv, run_cosim_master

ROOT = Path(__file__).resolve().parents[1]
FLOOR_BUILDER = ROOT / "benchmarks" / "floor_fmu" / "build_floor.py"

STOP, STEP = 1.0, 1e-3
U, TAU = 1.0, 0.25  # tau set explicitly so the response spans the run (exp(-4) at the end)


def _load_floor_builder():
    spec = importlib.util.spec_from_file_location("build_floor", FLOOR_BUILDER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def cosim_master(tmp_path_factory) -> Path:
    if libcosimc_path() is None:  # libcosimpy is a declared test dependency (pyproject [test]): not a skip
        pytest.fail("libcosimc.so not found: libcosimpy, a test dependency, is not installed or ships no "
                    "libcosimc/libcosimc.so (pip install -e '.[test]')", pytrace=False)
    return compile_cosim_master(tmp_path_factory.mktemp("cosim_master"))


@pytest.fixture(scope="module")
def floor_fmu(tmp_path_factory) -> Path:
    if not FLOOR_BUILDER.is_file():
        pytest.skip(f"{FLOOR_BUILDER.relative_to(ROOT)} is missing")
    return _load_floor_builder().build_floor_fmu(tmp_path_factory.mktemp("floor") / "Floor.fmu")


def test_floor_step_response(cosim_master, floor_fmu, tmp_path):
    """1 s at 1 ms with u = 1: exit 0, one row per step plus t = 0, y = u + (y0 - u) exp(-t / tau)."""
    csv = tmp_path / "floor.csv"
    proc = run_cosim_master(cosim_master, floor_fmu, STOP, STEP, ["y", "u"], {"u": U, "tau": TAU}, csv)
    assert proc.returncode == 0, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    n = round(STOP / STEP)
    assert re.search(rf"^cosim_master -> OK steps={n} us_per_step=[0-9.]+$", proc.stdout, re.M), proc.stdout

    out = read_csv(csv)
    t, y, u = out["time"], out["y"], out["u"]
    assert len(t) == n + 1
    np.testing.assert_allclose(t, np.arange(n + 1) * STEP, rtol=0, atol=1e-12)
    assert t[0] == 0.0
    np.testing.assert_array_equal(u, U)  # the --set input stays constant
    y0 = y[0]  # the initialized state (the Floor FMU starts at x = 0)
    exact = U + (y0 - U) * np.exp(-t / TAU)
    np.testing.assert_allclose(y, exact, rtol=1e-12, atol=0)


def test_unknown_variable_is_an_error(cosim_master, floor_fmu):
    """A name that is not in the model description: exit 1 with the ERROR line."""
    proc = run_cosim_master(cosim_master, floor_fmu, 0.01, STEP, ["no_such_output"], None, None)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert proc.stdout.startswith("cosim_master -> ERROR "), proc.stdout

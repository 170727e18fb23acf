"""The SSP system in libcosim's C API with no Python in the process: the gearbox and both companions are
self-contained C FMUs, so a C program (tests/native/cosim_ssp_master.c) runs the whole system, and it gives
libcosimpy's numbers on the same archive bit for bit (the same libcosim, the same FMUs)."""

from __future__ import annotations

import subprocess

import numpy as np
from native_cosim import NATIVE_DIR as NATIVE
from native_cosim import clean_env, libcosimc_path, read_csv
from system_fixtures import system_once

from harness.system import job as sysjob
from harness.system.cosim_masters import run_libcosim

H = 1e-4
STEP = {"time": 0.02, "rise": 0.005, "before": 100.0, "after": 500.0}


def _compile(build_dir):
    lib = libcosimc_path()
    assert lib is not None, "libcosimc.so not found: libcosimpy (a test dependency) must be installed"
    exe = build_dir / "cosim_ssp_master"
    cmd = ["cc", "-O2", "-Wall", "-Wextra", "-I", str(NATIVE), str(NATIVE / "cosim_ssp_master.c"), "-o", str(exe),
           f"-L{lib.parent}", "-lcosimc", f"-Wl,-rpath,{lib.parent}"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return exe


def test_the_system_runs_in_libcosims_c_api_without_python(tmp_path_factory, tmp_path):
    ssp = system_once(tmp_path_factory)
    exe = _compile(tmp_path)
    over = sysjob.case_overrides(sysjob.TAUS["nominal"], load_step=STEP)
    names = [f"{c}.{v}" for c, vs in sysjob.RECORD.items() for v in vs]
    args = [str(exe), str(ssp), repr(H), "400", str(tmp_path / "c.csv"), ",".join(names)]
    for comp, values in over.items():
        for name, value in values.items():
            args += ["--set", f"{comp}.{name}={float(value)!r}"]
    env = {k: v for k, v in clean_env().items() if not k.startswith("PYTHON")}
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "cosim_ssp_master -> OK steps=400 libpython=no" in proc.stdout, proc.stdout
    c = read_csv(tmp_path / "c.csv")
    py = run_libcosim(ssp, 400 * H, H, sysjob.RECORD, over)
    for name in names:
        assert np.array_equal(c[name], py[name]), name
    assert np.ptp(c["load.arm_torque"]) > 100.0 and np.ptp(c["motor.shaft_speed"]) > 0.0  # coupled, loaded

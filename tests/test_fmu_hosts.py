"""Python hosts load the FMU with no warm-up or set-up in the script: 20 fresh processes each for fmpy and
libcosimpy (OSP libcosim, which steps the FMU on a worker thread), every one exiting with status 0."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor

import pytest
from fmu_fixtures import ROOT

RUNS = 20

# Each script is what a user writes: no numba import, no sys.path or environment set-up.
FMPY = """
from fmpy import simulate_fmu
r = simulate_fmu({fmu!r}, stop_time=0.02, step_size=1e-4, output=["carrier_speed"])
assert abs(r["carrier_speed"][-1] - 31.03) < 0.1, r["carrier_speed"][-1]
print("RESULT", r["carrier_speed"][-1])
"""
LIBCOSIMPY = """
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
ex = CosimExecution.from_step_size(100_000)  # 1e-4 s in ns
idx = ex.add_local_slave(CosimLocalSlave(fmu_path={fmu!r}, instance_name="b2b"))
vrs = {{v.name.decode(): v.reference for v in ex.slave_variables(idx)}}
observer = CosimObserver.create_last_value()
ex.add_observer(observer)
assert ex.step(200)
speed = observer.last_real_values(idx, [vrs["carrier_speed"]])[0]
assert abs(speed - 31.03) < 0.1, speed
print("RESULT", speed)
"""


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=300, cwd=str(ROOT.parent))


@pytest.mark.slow
@pytest.mark.parametrize("host", ["fmpy", "libcosimpy"])
def test_twenty_processes_exit_cleanly(fmu, host):
    code = (FMPY if host == "fmpy" else LIBCOSIMPY).format(fmu=str(fmu))
    with ThreadPoolExecutor(max_workers=2) as pool:
        procs = list(pool.map(lambda _: _run(code), range(RUNS)))
    codes = [p.returncode for p in procs]
    bad = [p for p in procs if p.returncode != 0 or "RESULT" not in p.stdout]
    assert not bad, f"exit statuses {codes}\n{bad[0].stdout[-2000:]}\n{bad[0].stderr[-3000:]}"

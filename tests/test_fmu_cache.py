"""The FMU runs its own copy of the model package, and a second process hits numba's cache."""

from __future__ import annotations

import os

import pytest
from fmu_fixtures import ROOT, build_once, run_subprocess

_CODE = """
import json, os, sys, time
sys.path.insert(0, {tests!r})
import b2b_planetary  # the host's own (editable) copy, imported before the FMU
from fmu_fixtures import open_slave

t0 = time.perf_counter()
slave, vrs = open_slave({fmu!r})
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
for k in range(5):
    slave.doStep(currentCommunicationPoint=k * 1e-4, communicationStepSize=1e-4)
first_use = time.perf_counter() - t0
private = [m for name, m in sys.modules.items() if name.startswith("_b2b_planetary_fmu_") and "." not in name]
kernels = {{}}
for mod in private:
    stats = mod.solver.outputs_kernel.stats  # initialisation calls it
    kernels["outputs_kernel"] = [sum(stats.cache_hits.values()), sum(stats.cache_misses.values())]
    hits = mod.native_step.native_step.cache_hits  # the cfunc every doStep calls (loaded or compiled)
    kernels["native_step"] = [hits, 0 if hits else 1]
print("RESULT " + json.dumps({{
    "private": [m.__file__ for m in private],
    "host": b2b_planetary.__file__,
    "same_solver_class": any(m.solver.Solver is b2b_planetary.Solver for m in private),
    "kernels": kernels, "first_use_s": first_use}}))
"""


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_once(tmp_path_factory, "analytic")


def test_private_package_copy_and_numba_cache_hit_in_a_second_process(fmu, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("B2B_PLANETARY_FMU_CACHE", str(cache))
    code = _CODE.format(tests=str(ROOT / "tests"), fmu=str(fmu))
    runs = []
    for _ in range(2):
        rc, result, output = run_subprocess(code)
        assert rc == 0 and result is not None, output[-3000:]
        runs.append(result)
    for r in runs:
        assert len(r["private"]) == 1, r
        assert r["private"][0].startswith(str(cache)), r  # imported from the content-keyed cache copy
        assert r["host"].startswith(str(ROOT / "fmu_src")), r
        assert not r["same_solver_class"]
    # The first process compiled (cache misses); the second one only loaded the cache.
    assert any(miss > 0 for _, miss in runs[0]["kernels"].values()), runs[0]
    for name, (hits, misses) in runs[1]["kernels"].items():
        assert hits > 0 and misses == 0, (name, runs[1])
    assert os.path.isdir(os.path.dirname(runs[0]["private"][0]) + "/__pycache__")
    print(f"first use: {runs[0]['first_use_s']:.2f} s (compiling), {runs[1]['first_use_s']:.2f} s (cache hit)")

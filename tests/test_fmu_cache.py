"""The FMU needs no cache and no package of the project; the builder's FMU cache rebuilds only when it must."""

from __future__ import annotations

import json
import os

import pytest
from fmu_fixtures import ROOT, run_subprocess

_CODE = """
import json, os, sys
sys.path.insert(0, {tests!r})
from fmu_fixtures import open_slave

slave, vrs = open_slave({fmu!r})
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
for k in range(5):
    slave.doStep(currentCommunicationPoint=k * 1e-4, communicationStepSize=1e-4)
speed = slave.getReal([vrs["carrier_speed"]])[0]
slave.terminate()
slave.freeInstance()
print("RESULT " + json.dumps({{"carrier_speed": speed, "python_modules": sorted(
    name for name in sys.modules if name.startswith(("b2b_planetary", "_b2b_planetary_fmu_")))}}))
"""


def test_the_fmu_runs_without_the_package_and_writes_no_cache(fmu, tmp_path):
    """The self-contained FMU imports no Python package of the project and writes nothing into the home
    folder or the cache folders: its first run in a fresh process has nothing to compile or cache."""
    home = tmp_path / "home"
    home.mkdir()
    env = {**os.environ, "HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache")}
    code = _CODE.format(tests=str(ROOT / "tests"), fmu=str(fmu))
    rc, result, output = run_subprocess(code, env=env)
    assert rc == 0 and result is not None, output[-3000:]
    assert result["carrier_speed"] > 0.0
    assert result["python_modules"] == [], result
    assert list(home.rglob("*")) == [], list(home.rglob("*"))


# --- The harness rebuilds an FMU by its content (build_info.json), not by file age -----------------------

def _source_tree(root):
    """A stand-in checkout for build_fmu's source digest: build_fmu.py and a small fmu_src tree."""
    (root / "fmu_src" / "b2b_planetary" / "__pycache__").mkdir(parents=True)
    (root / "build_fmu.py").write_text("# builder\n")
    (root / "fmu_src" / "backtoback_fmu.py").write_text("# slave\n")
    (root / "fmu_src" / "b2b_planetary" / "model.py").write_text("K = 1.0\n")
    (root / "fmu_src" / "b2b_planetary" / "__pycache__" / "model.cpython-311.pyc").write_bytes(b"cache")
    return root


@pytest.fixture
def fake_builder(tmp_path, monkeypatch):
    """build_fmu with its sources in a temp tree and a build() that only writes the build info (the
    decision is under test, not the build); returns the list of (output, tables) it was called with."""
    import zipfile

    import build_fmu

    root = _source_tree(tmp_path / "checkout")
    monkeypatch.setattr(build_fmu, "HERE", root)
    calls = []

    def build(output, tables="ltca", binary=None, gearbox=None, **_):
        calls.append((output, tables))
        gearbox = build_fmu.DEFAULT_GEARBOX if gearbox is None else gearbox
        info = {"tables": tables, "runtime": "c", "sources_sha256": build_fmu.sources_digest(),
                "gearbox": {"file": gearbox.name, "sha256": build_fmu.gearbox_digest(gearbox)}}
        with zipfile.ZipFile(output, "w") as z:
            z.writestr("resources/build_info.json", json.dumps(info))
        return output

    monkeypatch.setattr(build_fmu, "build", build)
    return root, calls


def test_ensure_fmu_rebuilds_for_other_tables_and_changed_content_only(fake_builder, tmp_path, capsys):
    from harness.fmu.runner import ensure_fmu

    root, calls = fake_builder
    fmu = tmp_path / "out" / "B2B.fmu"
    ensure_fmu(fmu, tables="analytic")
    assert calls == [(fmu, "analytic")] and "does not exist" in capsys.readouterr().out
    ensure_fmu(fmu, tables="analytic")
    assert len(calls) == 1  # current: no rebuild

    # An analytic FMU does not serve an LTCA run (a file-age test would have let it).
    ensure_fmu(fmu, tables="ltca")
    assert calls[-1] == (fmu, "ltca")
    assert "built with tables='analytic', tables='ltca' is asked for" in capsys.readouterr().out

    # A touched but unchanged source (newer than the FMU), or a new cache file, changes nothing.
    model = root / "fmu_src" / "b2b_planetary" / "model.py"
    later = fmu.stat().st_mtime + 100.0
    os.utime(model, (later, later))
    (root / "fmu_src" / "b2b_planetary" / "__pycache__" / "other.nbi").write_bytes(b"numba")
    ensure_fmu(fmu, tables="ltca")
    assert len(calls) == 2

    # A changed source does: its content, whatever its age.
    model.write_text("K = 2.0\n")
    os.utime(model, (0.0, 0.0))
    ensure_fmu(fmu, tables="ltca")
    assert len(calls) == 3 and "built from other sources" in capsys.readouterr().out
    ensure_fmu(fmu, tables="ltca")
    assert len(calls) == 3

    # Another gearbox file does, by its content: the same text under another name does not.
    import build_fmu

    same, other = tmp_path / "same.toml", tmp_path / "other.toml"
    same.write_bytes(build_fmu.DEFAULT_GEARBOX.read_bytes())
    other.write_bytes(build_fmu.DEFAULT_GEARBOX.read_bytes() + b"# another gearbox\n")
    ensure_fmu(fmu, tables="ltca", gearbox=same)
    assert len(calls) == 3
    ensure_fmu(fmu, tables="ltca", gearbox=other)
    assert len(calls) == 4 and "other.toml (as it is now) is asked for" in capsys.readouterr().out


def test_ensure_fmu_rebuilds_without_readable_build_info(fake_builder, tmp_path, capsys):
    import zipfile

    from harness.fmu.runner import ensure_fmu

    _, calls = fake_builder
    fmu = tmp_path / "B2B.fmu"
    for content in (b"not a zip", None, b"{not json"):
        if content is None or content.startswith(b"{"):
            with zipfile.ZipFile(fmu, "w") as z:
                if content is not None:
                    z.writestr("resources/build_info.json", content)
                z.writestr("modelDescription.xml", "<fmiModelDescription/>")
        else:
            fmu.write_bytes(content)
        ensure_fmu(fmu, tables="analytic")
        assert "has no readable resources/build_info.json" in capsys.readouterr().out
    assert len(calls) == 3


def test_a_real_build_records_the_digest_and_the_tables(fmu):
    """What build_fmu writes is what the harness's decision reads: the analytic build serves an
    analytic run from these sources, and not an LTCA one."""
    import build_fmu
    from harness.fmu.runner import fmu_build_info, stale_reason

    info = fmu_build_info(fmu)
    assert info["tables"] == "analytic"
    assert info["sources_sha256"] == build_fmu.sources_digest()
    assert stale_reason(fmu, "analytic") is None
    assert "tables='ltca' is asked for" in stale_reason(fmu, "ltca")

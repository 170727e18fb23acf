"""``python -m harness system`` end to end, as a user runs it: outputs, the masters' agreement, the step study."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from fmu_fixtures import ROOT
from system_fixtures import system_once


@pytest.mark.slow
def test_system_command_writes_every_output(tmp_path_factory, tmp_path):
    ssp = system_once(tmp_path_factory)
    out = tmp_path / "system"
    proc = subprocess.run([sys.executable, "-m", "harness", "system", "--ssp", str(ssp), "--no-build", "--out",
                           str(out), "--duration", "0.7", "--convergence-steps", "1e-4,4e-5"],
                          capture_output=True, text=True, timeout=900, cwd=str(ROOT))
    assert proc.returncode == 0, proc.stderr[-3000:]
    names = ["coupled", "coupled-fmpy", "ideal", "stiff", "weak-load-step", "weak-setpoint-step"]
    for name in names:
        header = (out / f"{name}.csv").read_text().splitlines()[0].split(",")
        assert header[0] == "time" and "motor.shaft_speed" in header and "gearbox.motor_torque" in header
    for name in ("convergence.csv", "system.json", "report.md", "figures/system.png"):
        assert (out / name).stat().st_size > 0, name
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    summary = json.loads((out / "system.json").read_text())
    assert summary["checks"]["libcosim_vs_fmpy"] <= 1e-9
    rows = {r["step_s"]: r for r in summary["convergence"]["rows"]}
    # The finer exchange follows the analytic closed loop better (aliasing of mesh harmonics at the coarse step).
    assert rows[4e-5]["setpoint_error"] < min(0.01, rows[1e-4]["setpoint_error"])
    # At the fine step the motor's rotor obeys its own equation at 3·fm: speed line = torque line / |Z(jw)|,
    # Z = J_rotor·jw + kp + ki/(jw) (the torque the gearbox takes from the motor drives the rotor).
    from harness.system.job import ROTOR_INERTIA, TAUS
    from harness.system.physics import controller_gains

    kp, ki = controller_gains(TAUS["nominal"], ROTOR_INERTIA + summary["reflected_inertia"])
    w = 2 * np.pi * 3 * summary["ripple"]["fm_hz"]
    z = abs(1j * w * ROTOR_INERTIA + kp + ki / (1j * w))
    fine = rows[4e-5]
    assert fine["speed_3xfm"] == pytest.approx(fine["torque_3xfm"] / z, rel=0.02)
    report = (out / "report.md").read_text()
    assert "libcosim vs fmpy" in report and "Co-simulation step" in report


def test_system_command_refuses_a_short_duration(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "harness", "system", "--ssp", str(tmp_path / "none.ssp"),
                           "--no-build", "--duration", "0.1", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=120, cwd=str(ROOT))
    assert proc.returncode == 2  # bad input
    assert proc.stderr.strip().splitlines() == [
        "error: --duration must be >= 0.7 s (load step, settling, one carrier revolution), got 0.1"]


def test_the_system_archive_is_rebuilt_by_content_not_by_age(tmp_path_factory, tmp_path, monkeypatch):
    import os
    import shutil
    import zipfile

    import build_system
    from harness.system.job import ensure_system, system_stale_reason

    ssp = system_once(tmp_path_factory)
    old = tmp_path / "old.ssp"
    shutil.copyfile(ssp, old)
    os.utime(old, (0, 0))  # older than every source: still serves, its content is current
    assert system_stale_reason(old, "analytic") is None
    monkeypatch.setattr(build_system, "build_system", lambda *a, **k: pytest.fail("a fresh archive was rebuilt"))
    assert ensure_system(old, tables="analytic") == old
    assert "tables='analytic', tables='ltca' is asked for" in system_stale_reason(old, "ltca")
    edited = tmp_path / "edited.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(edited, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                assert b'name="rig"' in data
                data = data.replace(b'name="rig"', b'name="rug"')  # one edit of the system description
            dst.writestr(item, data)
    assert "SystemStructure.ssd is not the one build_system.py makes now" in system_stale_reason(edited, "analytic")
    (tmp_path / "broken.ssp").write_bytes(b"not a zip")
    assert "not a readable system archive" in system_stale_reason(tmp_path / "broken.ssp")
    assert "does not exist" in system_stale_reason(tmp_path / "missing.ssp")

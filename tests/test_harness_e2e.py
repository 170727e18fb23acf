"""End to end: a short scenario through a freshly built FMU, by the harness and its command line."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM, carrier_frequency
from harness.fmu.runner import HarnessError, fmu_is_stale, load_result, read_limits, run_scenario
from harness.scenario import ScenarioError, load_scenario

SHORT = """\
name = "{name}"
duration = 0.05
output_step = 1e-4
[speed]
{speed}
[torque]
value = 100.0
{extra}
"""


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> Path:
    """The FMU, built once for this module with the analytic mesh law (fast)."""
    from harness.fmu.runner import ensure_fmu

    path = tmp_path_factory.mktemp("fmu") / "BackToBackPlanetary.fmu"
    built = ensure_fmu(path, tables="analytic")
    assert built.exists()
    return built


def _scenario(tmp_path: Path, name: str = "short", speed: str = "value = 1500.0", extra: str = "") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(textwrap.dedent(SHORT.format(name=name, speed=speed, extra=extra)))
    return path


def test_fmu_is_fresh_after_build(fmu):
    assert not fmu_is_stale(fmu, tables="analytic")
    limits = read_limits(fmu)
    assert limits.speed_max == pytest.approx(5000.0) and limits.source.startswith("min/max of")


def test_short_run_writes_csv_and_summary(fmu, tmp_path):
    out = tmp_path / "out"
    res = run_scenario(load_scenario(_scenario(tmp_path)), fmu, out, progress=False)
    header = res.csv.read_text().splitlines()[0].split(",")
    assert header[:4] == ["time", "test_ring_accel", "reaction_ring_accel", "carrier_speed"]
    assert "mesh_stiffness_test_sun_planet1" in header
    data = load_result(res.csv)
    assert data["time"].size == 501  # one row per output step, both ends
    assert data["time"][-1] == pytest.approx(0.05)
    assert np.allclose(np.diff(data["time"]), 1e-4)
    assert all(np.all(np.isfinite(v)) for v in data.values())
    fc = carrier_frequency(1500.0 * RAD_S_PER_RPM)  # f_s / (1 + Z_r/Z_s) of the rig
    assert np.mean(data["carrier_speed"]) / (2 * np.pi) == pytest.approx(fc, rel=1e-3)
    assert np.abs(data["test_ring_accel"]).max() > 0.1  # the sensor sees the mesh vibration
    summary = json.loads(res.json.read_text())
    assert summary["rows"] == 501 and summary["columns"] == header
    assert sorted(p.name for p in out.iterdir()) == ["short.csv", "short.json"]  # no temp files left


def test_speed_ramp_is_followed_without_a_step_lag(fmu, tmp_path):
    # 1500 -> 1800 rpm in 0.05 s: the carrier speed must track the scenario at the same instants
    # (the harness sets each input one step ahead, as the FMU reaches it at the end of the step).
    path = _scenario(tmp_path, "ramp", speed="table = [[0.0, 1500.0], [0.05, 1800.0]]")
    s = load_scenario(path)
    data = load_result(run_scenario(s, fmu, tmp_path / "out", progress=False).csv)
    t, ratio = data["time"], 1.0 + 65.0 / 16.0
    m = t > 0.01
    per_step = (1800.0 - 1500.0) / 500 * RAD_S_PER_RPM / ratio
    err = {
        lag: np.mean(data["carrier_speed"][m] - s.speed_rpm.at(t[m] - lag * 1e-4) * RAD_S_PER_RPM / ratio)
        for lag in (0, 1)
    }
    assert abs(err[0]) < 0.3 * per_step, err
    assert abs(err[0]) < abs(err[1])


def test_unknown_fmu_parameter_fails_without_result(fmu, tmp_path):
    path = _scenario(tmp_path, extra="[parameters]\nno_such_parameter = 1.0")
    out = tmp_path / "out"
    with pytest.raises(ScenarioError, match="unknown key 'parameters.no_such_parameter'.*rayleigh_stiffness"):
        run_scenario(load_scenario(path), fmu, out, progress=False)
    assert not out.exists() or not any(out.iterdir())


def test_out_of_range_parameter_is_refused_before_running(fmu, tmp_path):
    path = _scenario(tmp_path, extra="[parameters]\ninternal_step = 1e-12")
    with pytest.raises(ScenarioError, match=r"'parameters.internal_step' = 1e-12 s is out of range: allowed 1e-08"):
        run_scenario(load_scenario(path), fmu, tmp_path / "out", progress=False)


def test_failing_run_leaves_no_partial_csv(fmu, tmp_path):
    # Past the harness's own check, the FMU refuses the parameter and stops: the harness says why
    # (the FMU's log message) and writes nothing.
    path = _scenario(tmp_path, extra="[parameters]\ninternal_step = 1e-12")
    out = tmp_path / "out"
    with pytest.raises(HarnessError, match="scenario 'short'.*internal_step"):
        run_scenario(load_scenario(path), fmu, out, progress=False, check=False)
    assert not out.exists() or not any(out.iterdir())


def test_failed_write_leaves_no_partial_csv(fmu, tmp_path, monkeypatch):
    def broken_savetxt(fname, *args, **kwargs):
        Path(fname).write_text("time,test_ring_accel\n0.0,")  # half a file, then the disk fills up
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savetxt", broken_savetxt)
    out = tmp_path / "out"
    with pytest.raises(OSError):
        run_scenario(load_scenario(_scenario(tmp_path)), fmu, out, progress=False)
    assert list(out.iterdir()) == []


def test_cli_run_two_scenarios_in_parallel(fmu, tmp_path):
    a, b = _scenario(tmp_path, "a"), _scenario(tmp_path, "b", speed="value = 1200.0")
    out = tmp_path / "out"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "harness",
            "run",
            str(a),
            str(b),
            "--out",
            str(out),
            "--fmu",
            str(fmu),
            "--jobs",
            "2",
            "--tables",
            "analytic",  # the module's FMU: it serves as it is (no rebuild with the default LTCA tables)
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr and "building" not in res.stdout
    assert sorted(p.name for p in out.iterdir()) == ["a.csv", "a.json", "b.csv", "b.json"]
    speeds = {n: np.mean(load_result(out / f"{n}.csv")["carrier_speed"]) for n in ("a", "b")}
    assert speeds["b"] / speeds["a"] == pytest.approx(1200.0 / 1500.0, rel=1e-3)


def test_the_stiffness_study_shows_the_mesh_table_of_the_fmu_that_ran(fmu, tmp_path):
    # This FMU ships the analytic wave (tables="analytic"): its flat levels are k_min and k_max exactly (the
    # wave is linear in deflection), far from the library's contact analysis, which the study must not show.
    from b2b_planetary.mesh.mesh_law import AnalyticMeshLaw
    from harness.paper import job as paper_job
    from harness.paper import library

    wave = AnalyticMeshLaw()
    study = paper_job.stiffness_study(tmp_path, fmu)
    text = "\n".join(f"{r.quantity} | {r.ours}" for r in study.rows)
    for j, mesh in enumerate(("sun-planet", "ring-planet")):
        assert f"{mesh} stiffness range at 100 N·m (N/m) | {wave.k_min[j]:.2e} – {wave.k_max[j]:.2e}" in text, text
    for row in library.stiffness_summary(100.0):  # the host's LTCA
        assert f"{row['k_min']:.2e} – {row['k_max']:.2e}" not in text, row
    assert not study.notes and all(path.stat().st_size > 10_000 for _, path in study.figures)

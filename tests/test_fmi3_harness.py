"""The harness drives the FMI 3.0 FMU (``--fmi-version 3`` on ``run``, ``paper`` and ``sweep``) as it drives the
FMI 2.0 one, with the same numbers:

- ``harness run --fmi-version 3`` builds the FMI 3.0 FMU (ensure_fmu) and writes the same CSV, byte for byte,
  as ``--fmi-version 2``: the same column names (the array outputs spread into the FMI 2.0 scalars' names,
  mesh_force_reaction_sun_planet1, ...) and, at full precision, the same numbers bit for bit;
- the build records its FMI version and staleness tells the versions apart; ``--no-build`` refuses the other
  version's FMU; the paper job looks for the FMI 3.0 default FMU;
- a 2-point sweep (one Dask worker: the second point on the slave reset with fmi3Reset) gives the FMI 2.0
  sweep's summary columns exactly.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from harness.cli import main
from harness.fmu import archive as fmu_archive
from harness.fmu.checks import model_description, output_elements, output_names
from harness.fmu.runner import run_scenario, stale_reason
from harness.scenario import load_scenario

#: A ramp of speed and torque (the inputs change at every step), with a parameter set in initialization mode.
SHORT = """\
name = "short3"
duration = 0.05
output_step = 1e-4
[speed]
table = [[0.0, 1500.0], [0.05, 1800.0]]
[torque]
table = [[0.0, 100.0], [0.05, 300.0]]
[parameters]
rayleigh_mass = 0.0007
"""

#: Two points of tests/test_sweep.py's grid (0.3 s: whole carrier revolutions after the settling).
GRID_2 = """
name = "grid2"
duration = 0.3
settle = 0.1
output_step = 1e-4
[speed]
values = [3000.0, 4000.0]
[torque]
values = [300.0]
"""

#: tests/test_sweep.py's summary columns (every number a row holds).
SUMMARY_COLUMNS = ("fc_hz", "fm_hz", "fc_nominal_hz", "fm_nominal_hz", "segment_start_s", "segment_revolutions",
                   "rms", "peak", "ratio_2x_1x", "amp_1x", "order_1x", "amp_2x", "order_2x", "amp_3x", "order_3x",
                   "order_lo", "order_amp")


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmi3_harness")


@pytest.fixture(scope="module")
def scenario_file(work) -> Path:
    path = work / "short3.toml"
    path.write_text(SHORT)
    return path


@pytest.fixture(scope="module")
def cli_runs(work, scenario_file):
    """``harness run`` of the short scenario with --fmi-version 2 and 3, each building its FMU (ensure_fmu)."""
    fmus = {2: work / "b2b.fmu", 3: work / "b2b-fmi3.fmu"}
    outs = {}
    for v, fmu in fmus.items():
        outs[v] = work / f"out{v}"
        assert main(["run", str(scenario_file), "--fmu", str(fmu), "--build", "--tables", "analytic",
                     "--fmi-version", str(v), "--out", str(outs[v])]) == 0
    return fmus, outs


def test_run_builds_the_fmi3_fmu_and_writes_the_fmi2_csv_byte_for_byte(cli_runs):
    fmus, outs = cli_runs
    assert fmu_archive.fmu_build_info(fmus[3])["fmiVersion"] == "3.0"
    assert model_description(fmus[3]).fmiVersion == "3.0" and model_description(fmus[2]).fmiVersion == "2.0"
    csv2, csv3 = (outs[v] / "short3.csv" for v in (2, 3))
    header = csv3.read_text().splitlines()[0].split(",")
    assert header == csv2.read_text().splitlines()[0].split(",")
    assert header[:4] == ["time", "test_ring_accel", "reaction_ring_accel", "carrier_speed"]
    assert {"mesh_force_reaction_sun_planet1", "mesh_stiffness_test_ring_planet3",
            "transmission_error_test_sun_planet2"} <= set(header) and len(header) == 41
    assert csv3.read_bytes() == csv2.read_bytes()


def test_the_numbers_are_the_same_bit_for_bit_at_full_precision(cli_runs, scenario_file, tmp_path):
    fmus, _ = cli_runs
    scenario = load_scenario(scenario_file)
    cols = {v: run_scenario(scenario, fmus[v], tmp_path / str(v), progress=False, keep_columns=True).columns
            for v in (2, 3)}
    assert list(cols[2]) == list(cols[3])
    for name, values in cols[2].items():
        assert np.array_equal(values, cols[3][name]), name
    assert np.ptp(cols[3]["mesh_force_test_ring_planet2"]) > 0 and np.ptp(cols[3]["test_ring_accel"]) > 0


def test_array_elements_map_to_the_fmi2_value_references(cli_runs):
    """Element i of an FMI 3.0 array is the FMI 2.0 scalar of value reference (array's vr + i): the glue's order."""
    fmus, _ = cli_runs
    md2, md3 = (model_description(fmus[v]) for v in (2, 3))
    vr2 = {v.name: v.valueReference for v in md2.modelVariables}
    assert output_names(md2) == output_names(md3)
    for name, vr, i in output_elements(md3):
        assert vr2[name] == vr + i, name


def test_a_subset_of_the_outputs_as_a_sweep_point_reads_them(cli_runs, scenario_file):
    """drive() with a few columns (arrays' elements among them) reads the same numbers as FMI 2.0."""
    from harness.fmu.slave import close_slave, drive, message_collector, open_slave

    fmus, _ = cli_runs
    scenario = load_scenario(scenario_file)
    names = ["carrier_speed", "mesh_force_test_ring_planet2", "test_ring_accel",
             "transmission_error_reaction_sun_planet1"]
    rows = {}
    for v in (2, 3):
        md = model_description(fmus[v])
        _, logger = message_collector()
        slave, unzipdir = open_slave(fmus[v], md, f"subset{v}", logger)
        try:
            rows[v] = [drive(slave, scenario, md, names)]
            slave.reset()  # a reset instance runs again as a fresh one
            rows[v].append(drive(slave, scenario, md, names))
        finally:
            close_slave(slave, unzipdir)
    assert rows[2][0].shape == (scenario.n_steps + 1, len(names))
    for got in (*rows[2], *rows[3]):  # both versions, fresh and after the reset
        assert np.array_equal(got, rows[2][0])


def test_staleness_tells_the_fmi_versions_apart(cli_runs):
    fmus, _ = cli_runs
    assert stale_reason(fmus[2], "analytic") is None
    assert stale_reason(fmus[3], "analytic", None, 3) is None
    assert "is an FMI 2.0 FMU, FMI 3.0 is asked for" in stale_reason(fmus[2], "analytic", None, 3)
    assert "is an FMI 3.0 FMU, FMI 2.0 is asked for" in stale_reason(fmus[3], "analytic")
    assert fmu_archive.gearbox_fmu_path(Path("my-rig.toml"), fmus[3], 3).name == "my-rig-fmi3.fmu"
    assert fmu_archive.default_fmu(3).name == "BackToBackPlanetary-fmi3.fmu"


def test_no_build_refuses_the_other_versions_fmu(cli_runs, scenario_file, tmp_path, capsys):
    fmus, _ = cli_runs
    rc = main(["run", str(scenario_file), "--fmu", str(fmus[2]), "--no-build", "--fmi-version", "3",
               "--out", str(tmp_path)])
    assert rc == 2  # bad input
    assert "is an FMI 2.0 FMU, --fmi-version 3 given (and --no-build)" in capsys.readouterr().err


def test_paper_job_runs_the_fmi3_default_fmu(cli_runs, tmp_path, monkeypatch, capsys):
    """paper --fmi-version 3 without --fmu looks for dist/BackToBackPlanetary-fmi3.fmu (here moved to tmp)."""
    fmus, _ = cli_runs
    default3 = tmp_path / "dist" / "BackToBackPlanetary-fmi3.fmu"
    monkeypatch.setattr(fmu_archive, "DEFAULT_FMU3", default3)
    assert main(["paper", "--no-build", "--fmi-version", "3", "--out", str(tmp_path / "out")]) == 2
    assert f"{default3}: no such FMU (--no-build given" in capsys.readouterr().err
    default3.parent.mkdir()
    shutil.copyfile(fmus[2], default3)
    assert main(["paper", "--no-build", "--fmi-version", "3", "--out", str(tmp_path / "out")]) == 2
    assert "is an FMI 2.0 FMU, --fmi-version 3 given" in capsys.readouterr().err


def test_two_point_sweep_gives_the_fmi2_summaries_exactly(cli_runs, work):
    fmus, _ = cli_runs
    path = work / "grid2.toml"
    path.write_text(GRID_2)
    tables = {}
    for v in (2, 3):
        out = work / f"sweep{v}"
        assert main(["sweep", str(path), "--fmu", str(fmus[v]), "--no-build", "--fmi-version", str(v),
                     "--out", str(out), "--quiet", "--no-figures", "--workers", "1"]) == 0
        rows = pq.read_table(out / "grid2" / "summary.parquet").to_pylist()
        tables[v] = {(r["speed_rpm"], r["torque_nm"]): r for r in rows}
    assert sorted(tables[3]) == [(3000.0, 300.0), (4000.0, 300.0)]
    assert sorted(r["slave_run"] for r in tables[3].values()) == [1, 2]  # the second point ran after fmi3Reset
    for key, row2 in tables[2].items():
        row3 = tables[3][key]
        assert row2["status"] == row3["status"] == "ok", (row2["message"], row3["message"])
        for col in SUMMARY_COLUMNS:
            assert row3[col] == row2[col], (key, col)

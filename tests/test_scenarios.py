"""Scenario files: the bundled ones parse, every kind of bad input is refused in one line."""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from harness.fmu.runner import input_table
from harness.scenario import (
    DEFAULT_LIMITS,
    Limits,
    ScenarioError,
    bundled_scenarios,
    load_scenario,
)

GOOD = """\
name = "runup"
duration = 2.0
output_step = 1e-4
[speed]
table = [[0.0, 600.0], [2.0, 1500.0]]
[torque]
value = 200.0
"""


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _replace(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


def test_good_scenario(tmp_path):
    s = load_scenario(_write(tmp_path, GOOD))
    assert s.name == "runup" and s.duration == 2.0 and s.output_step == 1e-4
    assert s.n_steps == 20_000 and s.time_grid()[-1] == pytest.approx(2.0)
    assert s.speed_rpm.at(1.0) == pytest.approx(1050.0)
    assert s.torque.is_constant and s.torque.at(1.7) == 200.0
    assert not s.speed_rpm.is_constant
    assert s.settle == 0.3


def test_bundled_scenarios_parse():
    found = bundled_scenarios()
    expected = {f"stationary-{t}" for t in (100, 300, 500, 700, 900)} | {"variable-load", "run-up"}
    assert expected <= set(found)
    for name, path in found.items():
        s = load_scenario(path)
        assert s.name == name
        assert s.duration - s.settle >= 1.0  # >= 1 s of steady signal for 4.9 Hz-spaced lines
    var = load_scenario(found["variable-load"])
    assert var.duration == 5.0 and var.torque.at(0.0) == 100.0 and max(var.torque.values) <= 800.0
    for t in (100, 300, 500, 700, 900):
        s = load_scenario(found[f"stationary-{t}"])
        assert s.speed_rpm.values == (1500.0,) and s.torque.values == (float(t),)


def test_input_table_in_si_units_and_one_step_ahead(tmp_path):
    s = load_scenario(_write(tmp_path, GOOD))
    table = input_table(s)
    assert table.dtype.names == ("time", "motor_speed", "arm_torque")
    # Rows -h and 0 (before the event) give initialization the value at t = 0 ...
    assert table["time"][:3] == pytest.approx([-1e-4, 0.0, 0.0])
    assert table["motor_speed"][1] == pytest.approx(600.0 * RAD_S_PER_RPM)
    # ... and from then on the row at t holds the value at t + h (the FMU reaches it at t + h).
    i = 2 + 10_000  # t = 1.0 s
    assert table["time"][i] == pytest.approx(1.0)
    assert table["motor_speed"][i] == pytest.approx(s.speed_rpm.at(1.0 + 1e-4) * RAD_S_PER_RPM)
    assert np.all(table["arm_torque"] == 200.0)


@pytest.mark.parametrize(
    "text, expected",
    [
        (GOOD.replace("[torque]", "[torque"), ["malformed TOML", "line 6"]),
        (GOOD.replace("value = 200.0", "value = "), ["malformed TOML", "line 7"]),
        ("speed_rpm = 3\n" + GOOD, ["unknown key 'speed_rpm'", "valid keys:", "duration", "output_step"]),
        (
            _replace("value = 200.0", "value = 200.0\nunit = 'Nm'"),
            ["unknown key 'torque.unit'", "value, table"],
        ),
        (_replace("duration = 2.0", "duration = -1.0"), ["'duration'", "> 0"]),
        (_replace("duration = 2.0", "duration = 0"), ["'duration'", "> 0"]),
        (_replace("output_step = 1e-4", "output_step = 0.0"), ["'output_step'", "> 0"]),
        (_replace("output_step = 1e-4", "output_step = -1e-4"), ["'output_step'", "> 0"]),
        (_replace("duration = 2.0", "duration = nan"), ["'duration'", "finite"]),
        (_replace("value = 200.0", "value = nan"), ["'torque.value'", "0 to 2000 N·m"]),
        (_replace("value = 200.0", "value = 2500.0"), ["'torque' value 2500.0", "0 to 2000 N·m"]),
        (_replace("value = 200.0", "value = -5.0"), ["'torque' value -5.0", "0 to 2000 N·m"]),
        (_replace("[2.0, 1500.0]", "[2.0, 6000.0]"), ["'speed' value 6000.0", "0 to 5000 rpm"]),
        (_replace("[2.0, 1500.0]", "[2.0, nan]"), ["'speed.table' row 1", "0 to 5000 rpm"]),
        (_replace("[2.0, 1500.0]", "[2.0, inf]"), ["'speed.table' row 1", "finite"]),
        (
            _replace("[[0.0, 600.0], [2.0, 1500.0]]", "[[1.0, 600.0], [0.5, 1500.0]]"),
            ["'speed.table' is not sorted", "row 1"],
        ),
        (
            _replace("[[0.0, 600.0], [2.0, 1500.0]]", "[[0.0, 600.0], [0.0, 1500.0]]"),
            ["'speed.table' is not sorted", "strictly increasing"],
        ),
        (_replace("[[0.0, 600.0], [2.0, 1500.0]]", "[[-1.0, 600.0], [2.0, 1500.0]]"), ["negative"]),
        (
            _replace("[[0.0, 600.0], [2.0, 1500.0]]", "[[0.0, 600.0, 1.0]]"),
            ["'speed.table' row 0", "[t, rpm]"],
        ),
        (_replace("[[0.0, 600.0], [2.0, 1500.0]]", "[]"), ["'speed.table'", "non-empty"]),
        (_replace("value = 200.0", "value = 200.0\ntable = [[0.0, 100.0]]"), ["exactly one of"]),
        (_replace("value = 200.0", "value = '200'"), ["'torque.value'"]),
        (GOOD.replace('name = "runup"\n', ""), ["missing key 'name'"]),
        (_replace('"runup"', '"../evil"'), ["'name'"]),
        (_replace("output_step = 1e-4", "output_step = 3.0"), ["must not exceed"]),
        (_replace("output_step = 1e-4", "output_step = 0.3"), ["whole number"]),
        ("settle = 5.0\n" + GOOD, ["'settle'"]),
    ],
)
def test_bad_scenarios_are_refused_in_one_line(tmp_path, text, expected):
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(str(path))  # names the file
    for part in expected:
        assert part in msg, msg


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.toml")


def test_limits_can_come_from_the_fmu(tmp_path):
    limits = Limits(speed_max=3000.0, torque_max=1100.0, source="min/max of X.fmu")
    with pytest.raises(ScenarioError, match=r"0 to 3000 rpm \(min/max of X.fmu\)"):
        load_scenario(_write(tmp_path, _replace("[2.0, 1500.0]", "[2.0, 3500.0]")), limits)
    s = load_scenario(_write(tmp_path, GOOD))
    s.check_limits(DEFAULT_LIMITS)
    with pytest.raises(ScenarioError, match="'speed' value 1500.0"):
        s.check_limits(Limits(speed_max=1000.0))


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "harness", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


@pytest.mark.parametrize(
    "text",
    [
        GOOD.replace("[torque]", "[torque"),
        _replace("value = 200.0", "value = nan"),
        _replace("duration = 2.0", "duration = -2.0"),
        _replace("[[0.0, 600.0], [2.0, 1500.0]]", "[[1.0, 600.0], [0.5, 1500.0]]"),
        "bogus = 1\n" + GOOD,
    ],
)
def test_cli_bad_scenario_exits_nonzero_without_traceback_or_result(tmp_path, text):
    path = _write(tmp_path, text)
    out = tmp_path / "out"
    res = _cli(
        "run", str(path), "--out", str(out), "--no-build", "--fmu", str(tmp_path / "none.fmu"), cwd=tmp_path
    )
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(path) in lines[0]
    assert not out.exists() or not any(out.iterdir())


def test_cli_help_on_every_command(tmp_path):
    for cmd in ((), ("paper",), ("run",), ("report",), ("modes",), ("stiffness",)):
        res = _cli(*cmd, "--help", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        assert "usage: python -m harness" in res.stdout
    assert "--jobs" in _cli("paper", "--help", cwd=tmp_path).stdout


def test_cli_bad_torque_option(tmp_path):
    """modes and stiffness take the torque range the gearbox's FMU declares (its mesh tables'), not a constant."""
    from b2b_planetary.solvers.solver import Solver

    res = _cli("modes", "--torque", "-3", cwd=tmp_path)
    assert res.returncode == 2 and "must be a finite number >= 0 N·m" in res.stderr and "Traceback" not in res.stderr
    hi = Solver().arm_torque_range[1]
    for cmd in ("modes", "stiffness"):
        res = _cli(cmd, "--torque", f"{hi + 1:g}", cwd=tmp_path)
        assert res.returncode == 2 and f"outside 0 to {hi:g} N·m" in res.stderr, res.stderr


def test_scenario_problems_lists_every_problem_at_once(tmp_path):
    from harness.fmu.checks import FmuRanges, check_scenarios, scenario_problems

    text = _replace("[[0.0, 600.0], [2.0, 1500.0]]", "[[0.0, 6000.0], [2.0, 7000.0]]").replace(
        "value = 200.0", "value = 2500.0") + "[parameters]\ninternal_step = 1.0\nbogus = 3.0\n"
    path = _write(tmp_path, text)
    s = load_scenario(path, limits=None)  # parsed, the ranges left to the FMU's check
    ranges = FmuRanges(Limits(source="min/max of X.fmu"), {"internal_step": (1e-8, 1e-3, "s")}, "X.fmu")
    problems = scenario_problems(s, ranges)
    assert problems == [
        f"{path}: 'speed' value 6000.0 rpm is out of range: allowed 0 to 5000 rpm (min/max of X.fmu)",
        f"{path}: 'speed' value 7000.0 rpm is out of range: allowed 0 to 5000 rpm (min/max of X.fmu)",
        f"{path}: 'torque' value 2500.0 N·m is out of range: allowed 0 to 2000 N·m (min/max of X.fmu)",
        f"{path}: 'parameters.internal_step' = 1.0 s is out of range: allowed 1e-08 to 0.001 s (min/max of X.fmu)",
        f"{path}: unknown key 'parameters.bogus'; FMU parameters: internal_step",
    ]
    good = load_scenario(_write(tmp_path, GOOD, "good.toml"), limits=None)
    assert scenario_problems(good, ranges) == []
    with pytest.raises(ScenarioError) as err:
        check_scenarios([good, s], ranges)
    assert str(err.value) == "5 problems: " + "; ".join(problems) and "\n" not in str(err.value)
    with pytest.raises(ScenarioError, match="'speed' value 6000.0 rpm"):  # loading with limits checks them
        load_scenario(path)

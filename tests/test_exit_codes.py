"""Every bad input to every command exits 2 with one line naming the input, and no traceback (a table of
cases); unknown scenario names list the bundled ones; `harness run` writes a folder per scenario by default."""

from __future__ import annotations

import subprocess
import sys

import pytest
from fmu_fixtures import ROOT

HARNESS = [sys.executable, "-m", "harness"]
BUILD = [sys.executable, str(ROOT / "build_fmu.py")]

#: (command, what the last line of stderr must name)
CASES = {
    "run: unknown scenario": (HARNESS + ["run", "no-such-scenario"], "bundled: run-up, stationary-100"),
    "run: not TOML": (HARNESS + ["run", str(ROOT / "README.md")], "README.md: malformed TOML"),
    "run: --jobs 0": (HARNESS + ["run", "stationary-100", "--jobs", "0"], "--jobs must be >= 1, got 0"),
    "run: --fmi-version 4": (HARNESS + ["run", "stationary-100", "--fmi-version", "4"], "--fmi-version"),
    "paper: --jobs -1": (HARNESS + ["paper", "--jobs", "-1"], "--jobs must be >= 1, got -1"),
    "paper: --models": (HARNESS + ["paper", "--models", "torsional,bogus"], "unknown model(s) bogus"),
    "sweep: missing file": (HARNESS + ["sweep", "missing.toml"], "missing.toml: cannot read sweep file"),
    "modes: torque out of range": (HARNESS + ["modes", "--torque", "-5"], "torque must be in 0 to 2000"),
    "stiffness: torque NaN": (HARNESS + ["stiffness", "--torque", "nan"], "got nan"),
    "report: no results": (HARNESS + ["report", "--out", "/nonexistent-b2b"], "--out /nonexistent-b2b"),
    "build: --tables": (BUILD + ["--tables", "bogus"], "invalid choice: 'bogus'"),
    "build: --gearbox missing": (BUILD + ["--gearbox", "missing.toml"], "missing.toml: cannot read the gearbox file"),
    "build: --platforms": (BUILD + ["--platforms", "bogus"], "got 'bogus'"),
    "build: --fmi-version": (BUILD + ["--fmi-version", "4"], "invalid choice: '4'"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_exits_2_with_one_line_naming_it(case, tmp_path):
    cmd, names = CASES[case]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, (case, proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr
    assert err and names in err[-1], (case, err[-3:])
    assert list(tmp_path.iterdir()) == [], "a refused command wrote nothing"


def test_run_without_out_writes_a_folder_per_scenario(tmp_path_factory, tmp_path, monkeypatch):
    """Not the paper job's results/: without --out, `harness run` writes runs/<scenario name>/ for each scenario."""
    from fmu_fixtures import build_once

    from harness.cli import main

    fmu = build_once(tmp_path_factory, "analytic")
    for name in ("first", "second"):
        (tmp_path / f"{name}.toml").write_text(
            f'name = "{name}"\nduration = 0.01\noutput_step = 1e-4\n[speed]\nvalue = 1500.0\n[torque]\nvalue = 100.0\n')
    monkeypatch.chdir(tmp_path)
    assert main(["run", "first.toml", "second.toml", "--fmu", str(fmu), "--tables", "analytic", "--no-build"]) == 0
    for name in ("first", "second"):
        assert (tmp_path / "runs" / name / f"{name}.csv").is_file(), list(tmp_path.rglob("*"))
    assert not (tmp_path / "results").exists()


def test_system_without_libcosimpy_names_the_extra(tmp_path):
    code = ("import sys; sys.modules['libcosimpy'] = None\n"
            "from harness.cli import main\n"
            "sys.exit(main(['system', '--out', 'sys']))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and "pip install -e '.[test]'" in proc.stderr.strip().splitlines()[-1]
    assert list(tmp_path.iterdir()) == []

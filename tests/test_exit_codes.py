"""Every bad input to every command exits 2 with one line naming the input, and no traceback (a table of
cases); unknown scenario names list the bundled ones; `harness run` writes a folder per scenario by default."""

from __future__ import annotations

import subprocess
import sys

import pytest
from fmu_fixtures import ROOT

HARNESS = [sys.executable, "-m", "harness"]
BUILD = [sys.executable, str(ROOT / "build_fmu.py")]

#: (command, what the last line of stderr must name[, files the case starts with: name -> text])
CASES = {
    "run: unknown scenario": (HARNESS + ["run", "no-such-scenario"], "bundled: run-up, stationary-100"),
    "run: not TOML": (HARNESS + ["run", str(ROOT / "README.md")], "README.md: malformed TOML"),
    "run: --jobs 0": (HARNESS + ["run", "stationary-100", "--jobs", "0"], "--jobs must be >= 1, got 0"),
    "run: --fmi-version 4": (HARNESS + ["run", "stationary-100", "--fmi-version", "4"], "--fmi-version"),
    "paper: --jobs -1": (HARNESS + ["paper", "--jobs", "-1"], "--jobs must be >= 1, got -1"),
    "paper: --models": (HARNESS + ["paper", "--models", "torsional,bogus"], "unknown model(s) bogus"),
    "sweep: missing file": (HARNESS + ["sweep", "missing.toml"], "missing.toml: cannot read sweep file"),
    "modes: torque negative": (HARNESS + ["modes", "--torque", "-5"], "--torque: torque must be a finite number >= 0"),
    "stiffness: torque NaN": (HARNESS + ["stiffness", "--torque", "nan"], "got nan"),
    "report: no results": (HARNESS + ["report", "--out", "/nonexistent-b2b"], "--out /nonexistent-b2b"),
    # A mistyped --fmu is refused, never built (a build there would run the paper's gearbox under its name).
    "run: --fmu missing": (HARNESS + ["run", "stationary-300", "--fmu", "nope/X.fmu", "--out", "o"],
                           "--fmu nope/X.fmu: no such FMU"),
    "paper: --fmu missing": (HARNESS + ["paper", "--fmu", "nope/X.fmu", "--out", "o"], "--fmu nope/X.fmu: no such FMU"),
    "sweep: --fmu missing": (HARNESS + ["sweep", "operating-map", "--fmu", "nope/X.fmu", "--out", "o"],
                             "--fmu nope/X.fmu: no such FMU"),
    # --out naming a file: one line, for every command with --out.
    **{f"{cmd}: --out a file": (HARNESS + [cmd, *args, "--out", "f"], "--out f: is a file, not a directory", {"f": ""})
       for cmd, args in (("run", ["stationary-300"]), ("paper", []), ("report", []), ("stiffness", []),
                         ("identify", []), ("sweep", ["operating-map"]), ("system", []))},
    "run: --out under a file": (HARNESS + ["run", "stationary-300", "--out", "f/sub"],
                                "--out f/sub: lies under the file f", {"f": ""}),
    "run: --no-build, no FMU": (HARNESS + ["run", "stationary-300", "--no-build", "--fmu", "none.fmu", "--out", "o"],
                                "none.fmu: no such FMU (--no-build given"),
    "paper: --no-build, no FMU": (HARNESS + ["paper", "--no-build", "--fmu", "none.fmu", "--out", "o"],
                                  "none.fmu: no such FMU (--no-build given"),
    "run: --fmu not a zip": (HARNESS + ["run", "stationary-300", "--fmu", "bad.fmu", "--out", "o"],
                             "--fmu bad.fmu: not an FMU (not a zip archive)", {"bad.fmu": "not a zip"}),
    "run: --fmu not a zip, --build": (HARNESS + ["run", "stationary-300", "--fmu", "bad.fmu", "--build", "--out", "o"],
                                      "--fmu bad.fmu: not an FMU (not a zip archive)", {"bad.fmu": "not a zip"}),
    "sweep: --fmu not a zip": (HARNESS + ["sweep", "operating-map", "--fmu", "bad.fmu", "--out", "o"],
                               "--fmu bad.fmu: not an FMU (not a zip archive)", {"bad.fmu": "not a zip"}),
    "run: --tables": (HARNESS + ["run", "stationary-300", "--tables", "foo", "--out", "o"], "invalid choice: 'foo'"),
    "paper: --tables": (HARNESS + ["paper", "--tables", "foo", "--out", "o"], "invalid choice: 'foo'"),
    "system: --tables": (HARNESS + ["system", "--tables", "foo", "--out", "o"], "invalid choice: 'foo'"),
    "system: --no-build, no archive": (HARNESS + ["system", "--no-build", "--ssp", "none.ssp", "--out", "o"],
                                       "none.ssp: no such SSP archive (--no-build given"),
    "run: --build and --no-build": (HARNESS + ["run", "stationary-300", "--build", "--no-build"],
                                    "--no-build: not allowed with argument --build"),
    # One torque limit: the gearbox's own range (what its FMU declares), not a harness constant; checked before
    # a build (nothing built).
    "run: torque beyond the range of the FMU to build": (
        HARNESS + ["run", "big.toml", "--fmu", "new.fmu", "--build", "--out", "o"],
        "'torque' value 4000.0 N·m is out of range: allowed 0 to",
        {"big.toml": 'name = "big"\nduration = 0.01\noutput_step = 1e-4\n[speed]\nvalue = 1500.0\n'
                     '[torque]\nvalue = 4000.0\n'}),
    "modes: torque above the gearbox's range": (HARNESS + ["modes", "--torque", "4000"], "--torque 4000: outside 0 to"),
    "stiffness: torque above the stage's range": (
        HARNESS + ["stiffness", "--torque", "2000", "--gearbox", str(ROOT / "gearboxes" / "single-stage-example.toml")],
        "--torque 2000: outside 0 to"),
    "modes: --gearbox missing": (HARNESS + ["modes", "--gearbox", "missing.toml"],
                                 "missing.toml: cannot read the gearbox"),
    "stiffness: --gearbox missing": (HARNESS + ["stiffness", "--gearbox", "missing.toml"],
                                     "missing.toml: cannot read the gearbox"),
    "build: --tables": (BUILD + ["--tables", "bogus"], "invalid choice: 'bogus'"),
    "build: --gearbox missing": (BUILD + ["--gearbox", "missing.toml"], "missing.toml: cannot read the gearbox file"),
    "build: --platforms": (BUILD + ["--platforms", "bogus"], "got 'bogus'"),
    "build: --fmi-version": (BUILD + ["--fmi-version", "4"], "invalid choice: '4'"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_exits_2_with_one_line_naming_it(case, tmp_path):
    cmd, names, files = (*CASES[case], {})[:3]
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, (case, proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr
    assert err and names in err[-1], (case, err[-3:])
    if cmd[:3] == HARNESS:  # build_fmu.py keeps argparse's usage lines above its one
        assert len(err) == 1, (case, err)
    assert "building" not in proc.stdout, (case, proc.stdout)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(files), "a refused command wrote nothing"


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


def test_a_typed_fmu_runs_as_it_is(tmp_path_factory, tmp_path, monkeypatch, capsys):
    """`--fmu PATH` is never rebuilt unasked: an FMU built with other tables than the default runs as it is
    (before, it was rebuilt over the user's file with the paper's default)."""
    import shutil

    from fmu_fixtures import build_once

    from harness.cli import main

    mine = tmp_path / "mine.fmu"
    shutil.copyfile(build_once(tmp_path_factory, "analytic"), mine)
    before = mine.read_bytes()
    (tmp_path / "s.toml").write_text(
        'name = "s"\nduration = 0.01\noutput_step = 1e-4\n[speed]\nvalue = 1500.0\n[torque]\nvalue = 100.0\n')
    monkeypatch.chdir(tmp_path)
    assert main(["run", "s.toml", "--fmu", str(mine), "--out", "o"]) == 0
    assert "building" not in capsys.readouterr().out
    assert mine.read_bytes() == before and (tmp_path / "o" / "s.csv").is_file()


def test_system_without_libcosimpy_names_the_extra(tmp_path):
    code = ("import sys; sys.modules['libcosimpy'] = None\n"
            "from harness.cli import main\n"
            "sys.exit(main(['system', '--out', 'sys']))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and "pip install -e '.[test]'" in proc.stderr.strip().splitlines()[-1]
    assert list(tmp_path.iterdir()) == []


def test_modes_take_the_gearbox_file(tmp_path):
    """`modes --gearbox FILE` analyses that gearbox (a softer sun shaft changes its frequencies), and refuses one the
    modal analysis does not cover (exit 2, one line)."""
    import json

    def modes(*extra: str) -> subprocess.CompletedProcess:
        return subprocess.run(HARNESS + ["modes", "--json", *extra], capture_output=True, text=True, cwd=tmp_path,
                              timeout=300)

    paper = ROOT / "gearboxes" / "hammami-2016.toml"
    soft = tmp_path / "soft.toml"
    text = paper.read_text()
    assert text.count("sun_shaft_Nm_per_rad = 9.3e7") == 1
    soft.write_text(text.replace("sun_shaft_Nm_per_rad = 9.3e7", "sun_shaft_Nm_per_rad = 1e6"))
    freqs = {}
    for name, path in (("paper", paper), ("soft", soft)):
        proc = modes("--gearbox", str(path))
        assert proc.returncode == 0, proc.stderr[-2000:]
        freqs[name] = [m["frequency_hz"] for m in json.loads(proc.stdout)["modes"]]
    assert len(freqs["paper"]) == len(freqs["soft"]) == 12
    assert freqs["soft"] != freqs["paper"]
    proc = modes("--gearbox", str(ROOT / "gearboxes" / "single-stage-example.toml"))
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1 and "covers the torsional back-to-back rig only" in err[0], err


def test_the_tables_choices_are_the_builders():
    """--tables is a list of choices, the ones build_fmu builds (the command line keeps its own copy to start
    without importing the builder)."""
    import build_fmu
    from harness.cli import TABLE_CHOICES

    assert TABLE_CHOICES == tuple(build_fmu.TABLE_CHOICES)

"""What a wheel of the project holds: every source file of the C run time (``fmu_src/runtime``) is package data
of ``b2b_planetary._runtime_c`` (pyproject.toml), so that ``runtime_build`` finds the whole run time in an
installed (not editable) package too; a new folder of the run time must be added there."""

from __future__ import annotations

import subprocess
import tomllib

from fmu_fixtures import ROOT


def _runtime_files() -> set[str]:
    out = subprocess.run(["git", "ls-files", "fmu_src/runtime"], cwd=ROOT, capture_output=True, text=True,
                         check=False)
    if out.returncode == 0 and out.stdout.strip():
        return {line[len("fmu_src/runtime/"):] for line in out.stdout.split()}
    base = ROOT / "fmu_src" / "runtime"
    return {p.relative_to(base).as_posix() for p in base.rglob("*") if p.is_file()}


def packaged(globs: list[str]) -> set[str]:
    """The run time's files that the package-data ``globs`` take (relative to fmu_src/runtime)."""
    base = ROOT / "fmu_src" / "runtime"
    return {p.relative_to(base).as_posix() for g in globs for p in base.glob(g)}


def test_every_run_time_source_is_package_data():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert config["package-dir"]["b2b_planetary._runtime_c"] == "fmu_src/runtime"
    globs = config["package-data"]["b2b_planetary._runtime_c"]
    sources = {f for f in _runtime_files() if f.endswith((".c", ".h"))}
    assert sources and sources <= packaged(globs), sorted(sources - packaged(globs))


def test_the_check_sees_a_missing_folder():
    assert "cosim/cosim.c" not in packaged(["model/*.c", "fmi2/*.c"])
    assert "cosim/cosim.c" in packaged(["cosim/*.c"])

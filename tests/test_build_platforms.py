"""Which binaries each command ships: ``build_fmu.py`` (and ``build_fmu.build``) a portable FMU by default
(linux64, win64, darwin64), saying once how long a first cross build takes; the harness's own builds (run, paper,
sweep, the SSP system) the host's binary only, for speed. The builds themselves are stubbed: the choice is under
test (tests/test_fmu_platforms.py and test_fmi3_platforms.py run the real ``--platforms all`` FMUs)."""

from __future__ import annotations

import zipfile

import fmu_fixtures  # noqa: F401  (puts the repository root, where build_fmu.py is, on sys.path)
import pytest

import build_fmu
from b2b_planetary.runtime import runtime_build


class _Stop(Exception):
    """Raised by the stubbed compiler: the test has seen what it needs."""


def test_the_default_is_every_platform():
    assert build_fmu.DEFAULT_PLATFORMS == "all"
    assert build_fmu.parse_platforms(None) == build_fmu.ALL_PLATFORMS == ("linux64", "win64", "darwin64")
    assert build_fmu.parse_platforms("host") == (runtime_build.host_platform(),)


@pytest.mark.parametrize("fmi_version", ["2", "3"])
def test_build_fmu_py_compiles_every_platform_by_default(fmi_version, monkeypatch, tmp_path, capsys):
    """``python build_fmu.py`` with no --platforms compiles linux64, win64 and darwin64, and says first, in one
    line, how long the platforms Zig has not built for yet will take."""
    compiled: list[str] = []

    def compile_stub(target, *args, **kwargs):
        compiled.append(target)
        if len(compiled) == len(build_fmu.ALL_PLATFORMS):
            raise _Stop
        return tmp_path / f"{target}.so"

    monkeypatch.setattr(runtime_build, "first_build", lambda target: target == "win64")
    monkeypatch.setattr(runtime_build, "build", compile_stub)
    monkeypatch.setattr(runtime_build, "compile_library", compile_stub)
    with pytest.raises(_Stop):
        build_fmu.main(["--tables", "analytic", "--fmi-version", fmi_version, "-o", str(tmp_path / "x.fmu")])
    assert compiled == list(build_fmu.ALL_PLATFORMS)
    err = capsys.readouterr().err.strip().splitlines()
    minutes = max(1, round(build_fmu.FIRST_BUILD_S["win64"] / 60))
    assert err == [f"first build for win64 on this machine: about {minutes} min (Zig builds each platform's C "
                   "library once; later builds take seconds; --platforms host is faster)"], err


def test_no_note_when_every_platform_was_built_before(monkeypatch):
    monkeypatch.setattr(runtime_build, "first_build", lambda target: False)
    assert build_fmu.first_build_note(build_fmu.ALL_PLATFORMS) is None
    monkeypatch.setattr(runtime_build, "first_build", lambda target: target != "linux64")
    assert build_fmu.first_build_note(build_fmu.ALL_PLATFORMS).startswith("first build for win64, darwin64 on")


def test_the_harness_builds_the_host_binary_only(monkeypatch, tmp_path):
    """The FMU the harness builds for its runs (ensure_fmu: run, paper, sweep) is host-only: a run needs no other
    binary, and a first cross build would take minutes."""
    from harness.fmu import archive

    seen = {}

    def fake_build(output, **kwargs):
        seen.update(kwargs)
        with zipfile.ZipFile(output, "w") as z:
            z.writestr("modelDescription.xml", "")
        return output

    monkeypatch.setattr(build_fmu, "build", fake_build)
    archive.ensure_fmu(tmp_path / "x.fmu", tables="analytic")
    assert seen["platforms"] == "host", seen

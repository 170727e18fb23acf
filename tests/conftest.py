"""The FMU fixtures most test files share, written once (module scope: a file that needs another FMU defines
its own ``fmu`` and the others follow it): the analytic-table FMU of the C run time (host binary, built once per
session by :func:`fmu_fixtures.build_once`), unzipped, its value references, the plain C master
(tests/native/c_master.c), the library's Solver on the FMU's own mesh table, and a wine prefix."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmu_fixtures import build_once, describe, library_solver_with_fmu_table, unzip


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> Path:
    return build_once(tmp_path_factory, "analytic")


@pytest.fixture(scope="module")
def unzipped(fmu, tmp_path_factory) -> Path:
    return unzip(fmu, tmp_path_factory.mktemp("unzipped"))


@pytest.fixture(scope="module")
def description(unzipped) -> dict:
    return describe(unzipped)


@pytest.fixture(scope="module")
def master(tmp_path_factory) -> Path:
    from native_masters import compile_c_master

    return compile_c_master(tmp_path_factory.mktemp("c_master"))


@pytest.fixture(scope="module")
def solver(fmu):
    return library_solver_with_fmu_table(fmu)


@pytest.fixture(scope="module")
def wine_prefix():
    """The shared wine prefix (tests/wine.py), its wineserver stopped after the module; skips without wine."""
    import wine

    if wine.wine_binary() is None:
        pytest.skip("wine is not installed (apt-get install wine wine64)")
    prefix = wine.ensure_prefix()
    yield prefix
    wine.shutdown(prefix)

"""The FMI 3.0 layer's resourcePath (issue 27): a native path is taken as it is, also when it holds a "%"; a
file URI, which some masters pass, is percent-decoded like the FMI 2.0 layer's fmuResourceLocation
(``file:///dir%20with%20space/resources/``). Checked on an FMU unzipped into folders named "with space" and
"a%20b" (a literal percent sign)."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path
from urllib.parse import quote

import pytest


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory) -> Path:
    from fmu_fixtures import build_once

    return build_once(tmp_path_factory, "analytic", fmi_version=3)


def _instantiate(unzipped: Path, resource_path: str) -> tuple[bool, list[str]]:
    """fmi3InstantiateCoSimulation with ``resource_path``: (an instance came back, the log)."""
    from fmpy import read_model_description
    from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3InstanceEnvironment, fmi3LogMessageCallback, fmi3ValueReference

    md = read_model_description(str(unzipped))
    slave = FMU3Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="BackToBackPlanetary",
                      instanceName="res")
    log: list[str] = []
    callback = fmi3LogMessageCallback(lambda env, status, cat, msg: log.append(msg.decode()))
    none = (fmi3ValueReference * 0)()
    from fmpy.fmi3 import fmi3IntermediateUpdateCallback

    component = slave.fmi3InstantiateCoSimulation(b"res", md.guid.encode(), resource_path.encode(), fmi3Boolean(False),
                                                  fmi3Boolean(True), fmi3Boolean(False), fmi3Boolean(False), none, 0,
                                                  fmi3InstanceEnvironment(), callback, fmi3IntermediateUpdateCallback())
    if component:
        slave.component = component
        slave.freeInstance()
    return bool(component), log


@pytest.mark.parametrize("folder", ["with space", "a%20b"])
def test_resource_path_as_a_file_uri_is_percent_decoded(fmu3, tmp_path, folder):
    unzipped = tmp_path / folder / "fmu"
    with zipfile.ZipFile(fmu3) as z:
        z.extractall(unzipped)
    resources = (unzipped / "resources").resolve()
    uri = "file://" + quote(str(resources)) + "/"
    assert "%" in uri
    ok, log = _instantiate(unzipped, uri)
    assert ok, log
    ok, log = _instantiate(unzipped, "file://localhost" + quote(str(resources)) + "/")
    assert ok, log
    ok, log = _instantiate(unzipped, str(resources) + "/")  # a native path: as it is, "%20" included
    assert ok, log


def test_a_native_path_is_not_decoded(fmu3, tmp_path):
    """A folder "a%20b" given as a native path is that folder; decoded it would be "a b", which does not exist."""
    unzipped = tmp_path / "a%20b" / "fmu"
    with zipfile.ZipFile(fmu3) as z:
        z.extractall(unzipped)
    assert not (tmp_path / "a b").exists()
    ok, log = _instantiate(unzipped, str((unzipped / "resources").resolve()))
    assert ok, log
    shutil.rmtree(tmp_path / "a%20b")

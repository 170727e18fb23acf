"""The system archive (systems/rig.ssp): SSP 1.0 schema, structure, bindings, and every FMU in it compliant."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmu_fixtures import ROOT
from system_fixtures import system_once

SSD_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
FMUS = ("SpeedControlledMotor.fmu", "BackToBackPlanetary.fmu", "ArmLoadProfile.fmu")


@pytest.fixture(scope="session")
def ssp(tmp_path_factory):
    return system_once(tmp_path_factory)


@pytest.fixture(scope="session")
def unpacked(ssp, tmp_path_factory):
    target = tmp_path_factory.mktemp("ssp_unpacked")
    with zipfile.ZipFile(ssp) as z:
        z.extractall(target)
    return target


def _schema():
    import fmpy
    from lxml import etree

    # The normative SSP 1.0 schema files (Modelica Association, BSD licence) as FMPy ships them.
    xsd = Path(fmpy.__file__).parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
    return etree.XMLSchema(etree.parse(str(xsd)))


def test_ssd_validates_against_the_ssp_1_0_schema(unpacked):
    from lxml import etree

    schema = _schema()
    doc = etree.parse(str(unpacked / "SystemStructure.ssd"))
    assert schema.validate(doc), str(schema.error_log)
    assert doc.getroot().get("version") == "1.0"
    # The validator bites: a connection without its required endConnector is refused.
    conn = doc.getroot().find(".//ssd:Connection", SSD_NS)
    del conn.attrib["endConnector"]
    assert not schema.validate(doc)


def test_ssd_connects_the_rig_and_binds_existing_parameters(unpacked):
    import xml.etree.ElementTree as ET

    from fmpy import read_model_description

    root = ET.parse(unpacked / "SystemStructure.ssd").getroot()
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.iterfind(".//ssd:Connection", SSD_NS)}
    assert conns == {("motor", "shaft_speed", "gearbox", "motor_speed"),
                     ("gearbox", "motor_torque", "motor", "load_torque"),
                     ("load", "arm_torque", "gearbox", "arm_torque")}
    for comp in root.iterfind(".//ssd:Component", SSD_NS):
        md = read_model_description(str(unpacked / comp.get("source")))
        variables = {v.name: v for v in md.modelVariables}
        for con in comp.iterfind("ssd:Connectors/ssd:Connector", SSD_NS):
            var = variables[con.get("name")]
            assert var.causality == con.get("kind")
            assert con.find("ssc:Real", SSD_NS).get("unit") == var.unit
        for p in comp.iterfind(".//ssv:Parameter", SSD_NS):
            assert variables[p.get("name")].causality in ("parameter", "input"), p.get("name")
    bound = {p.get("name"): float(p.find("ssv:Real", SSD_NS).get("value"))
             for p in root.iterfind(".//ssv:Parameter", SSD_NS)}
    from harness.system.job import TAUS, case_overrides

    nominal = case_overrides(TAUS["nominal"])
    assert bound["speed_gain"] == nominal["motor"]["speed_gain"] and bound["torque_3"] == nominal["load"]["torque_3"]
    algo = root.find(".//{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm")
    assert float(algo.get("baseStepSize")) == 1e-4  # libcosim's step from the annotation


@pytest.mark.parametrize("name", FMUS)
def test_every_fmu_passes_fmpy_validate_and_fmutool_check(unpacked, name):
    fmu = unpacked / "resources" / name
    out = subprocess.run(["fmpy", "validate", str(fmu)], capture_output=True, text=True, timeout=120)
    assert "No problems found" in out.stdout, out.stdout + out.stderr
    out = subprocess.run(["fmutool", "-input", str(fmu), "-check"], capture_output=True, text=True, timeout=120)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "seems to be compliant with FMI-2.0" in text and "No semantic error" in text, text
    assert "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", ""), text


@pytest.mark.parametrize("name", FMUS[::2])
def test_companion_descriptions_carry_units_ranges_and_structure(unpacked, name):
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(unpacked / "resources" / name) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        names = z.namelist()
        assert "resources/companion.bin" in names  # the self-contained companion's data (no Python inside)
        assert not any(n.endswith(".py") and n.startswith("binaries/") for n in names)
        assert any(n.startswith("binaries/linux64/") for n in names)
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    svs = list(root.find("ModelVariables"))
    outputs = []
    for i, sv in enumerate(svs):
        real = sv.find("Real")
        assert real.get("unit") in units and len(sv.get("description", "")) > 10, sv.get("name")
        if sv.get("causality") == "output":
            outputs.append(str(i + 1))
        else:
            assert float(real.get("min")) <= float(real.get("start")) <= float(real.get("max")), sv.get("name")
    ms = root.find("ModelStructure")
    assert [u.get("index") for u in ms.find("Outputs")] == outputs
    assert all(u.get("dependencies") == "" for u in ms.find("Outputs"))
    assert [u.get("index") for u in ms.find("InitialUnknowns")] == outputs


def test_build_system_command_writes_the_archive(tmp_path):
    out = tmp_path / "rig.ssp"
    proc = subprocess.run([sys.executable, str(ROOT / "build_system.py"), "--tables", "analytic", "-o",
                           str(out)], capture_output=True, text=True, timeout=600, cwd=str(ROOT))
    assert proc.returncode == 0, proc.stderr
    with zipfile.ZipFile(out) as z:
        assert sorted(z.namelist()) == sorted(["SystemStructure.ssd", *(f"resources/{n}" for n in FMUS)])
    assert not list(tmp_path.glob(".*.tmp"))  # written to a temporary name, then renamed
    bad = subprocess.run([sys.executable, str(ROOT / "build_system.py"), "-o", str(tmp_path / "rig.zip")],
                         capture_output=True, text=True, timeout=120, cwd=str(ROOT))
    assert bad.returncode == 2 and "must be a .ssp file name" in bad.stderr.strip().splitlines()[-1]

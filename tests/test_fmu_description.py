"""The FMU's model description and packaging: validators, units, structure, resources."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmu_fixtures import ROOT, build_once


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    return build_once(tmp_path_factory, "analytic")


@pytest.fixture(scope="session")
def python_fmu(tmp_path_factory):
    """The pythonfmu FMU (``--runtime python``): its slave runs the same C run time through the library."""
    return build_once(tmp_path_factory, "analytic", runtime="python")


@pytest.fixture(scope="session")
def xml_root(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.fixture(scope="session", params=["c", "python"])
def either_fmu(request, fmu, python_fmu):
    """The self-contained FMU and the pythonfmu one (``--runtime python``): both pass the same FMU checks."""
    return fmu if request.param == "c" else python_fmu


def test_fmpy_validate_finds_no_problem(either_fmu):
    from fmpy.validation import validate_fmu

    fmu = either_fmu

    assert validate_fmu(str(fmu)) == []
    out = subprocess.run(["fmpy", "validate", str(fmu)], capture_output=True, text=True, timeout=120)
    assert "No problems found" in out.stdout, out.stdout + out.stderr


def test_fmutool_check_passes(either_fmu):
    fmu = either_fmu
    out = subprocess.run(["fmutool", "-input", str(fmu), "-check"], capture_output=True, text=True, timeout=120)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "seems to be compliant with FMI-2.0" in text, text
    assert "No semantic error" in text, text
    assert "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", ""), text


def test_interface_matches_the_contract(xml_root):
    from b2b_planetary.solvers.solver import OUTPUT_NAMES, OUTPUT_UNITS

    assert xml_root.get("modelName") == "BackToBackPlanetary"
    cs = xml_root.find("CoSimulation")
    assert cs.get("modelIdentifier") == "BackToBackPlanetary"
    for flag in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate", "canSerializeFMUstate"):
        assert cs.get(flag) == "true", flag
    assert cs.get("canBeInstantiatedOnlyOncePerProcess") == "false"
    svs = {sv.get("name"): sv for sv in xml_root.find("ModelVariables")}
    expect = {
        "motor_speed": ("input", "rad/s"),
        "arm_torque": ("input", "N.m"),
        "test_ring_accel": ("output", "m/s2"),
        "reaction_ring_accel": ("output", "m/s2"),
        "carrier_speed": ("output", "rad/s"),
    }
    for name, (causality, unit) in expect.items():
        assert svs[name].get("causality") == causality, name
        assert svs[name].find("Real").get("unit") == unit, name
    assert svs["motor_speed"].find("Real").get("displayUnit") == "rpm"
    assert svs["carrier_speed"].find("Real").get("displayUnit") == "rpm"
    assert float(svs["motor_speed"].find("Real").get("start")) == 1500.0 * 3.141592653589793 / 30.0
    assert float(svs["arm_torque"].find("Real").get("start")) == 100.0
    outputs = [n for n, sv in svs.items() if sv.get("causality") == "output"]
    assert outputs == list(OUTPUT_NAMES)  # every solver output, in the solver's order
    for name in outputs:
        assert svs[name].find("Real").get("unit") == OUTPUT_UNITS[name], name
    params = {n for n, sv in svs.items() if sv.get("causality") == "parameter"}
    assert params == {
        "internal_step",
        "rayleigh_stiffness",
        "rayleigh_mass",
        "sensor_angle",
        "sensor_window_width",
        "sensor_effective_mass",
        "arm_length",
        "hung_mass",
        "rho_inf",
        "output_filter",
    }
    for name in params | {"motor_speed", "arm_torque"}:
        real = svs[name].find("Real")
        assert real.get("unit") and real.get("min") is not None and real.get("max") is not None, name
        assert float(real.get("min")) <= float(real.get("start")) <= float(real.get("max")), name
    for name, sv in svs.items():
        assert len(sv.get("description", "")) > 10, name


def test_units_and_display_units(xml_root):
    units = {u.get("name"): u for u in xml_root.find("UnitDefinitions")}
    used = {sv.find("Real").get("unit") for sv in xml_root.find("ModelVariables")}
    assert used <= set(units)
    rpm = {d.get("name"): float(d.get("factor")) for d in units["rad/s"].findall("DisplayUnit")}
    assert rpm["rpm"] == pytest.approx(30.0 / 3.141592653589793, rel=1e-15)
    base = units["N.m"].find("BaseUnit").attrib
    assert base == {"kg": "1", "m": "2", "s": "-2"}


def test_model_structure_tells_the_truth(xml_root):
    svs = list(xml_root.find("ModelVariables"))
    out_idx = [str(i + 1) for i, sv in enumerate(svs) if sv.get("causality") == "output"]
    ms = xml_root.find("ModelStructure")
    outs = ms.find("Outputs").findall("Unknown")
    assert [u.get("index") for u in outs] == out_idx
    # No direct feedthrough: outputs change only in doStep.
    assert all(u.get("dependencies") == "" for u in outs)
    init = ms.find("InitialUnknowns").findall("Unknown")
    assert [u.get("index") for u in init] == out_idx
    de = xml_root.find("DefaultExperiment")
    assert float(de.get("startTime")) == 0.0 and float(de.get("stepSize")) == 1e-4 and float(de.get("stopTime")) > 0
    cats = {c.get("name") for c in xml_root.find("LogCategories")}
    assert {"logStatusWarning", "logStatusError"} <= cats


def test_fmu_is_self_contained(fmu):
    """Binaries, sources (every one declared in <SourceFiles>), the data image; no Python file at all."""
    from b2b_planetary.runtime.runtime_build import sources

    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert "resources/b2b_model.bin" in names
    assert "documentation/index.html" in names
    assert "binaries/linux64/BackToBackPlanetary.so" in names
    assert not any(n.endswith((".py", ".pyc", ".nbi", ".nbc")) or "__pycache__" in n for n in names), names
    shipped = sorted(n[len("sources/"):] for n in names if n.startswith("sources/"))
    assert shipped == sorted(p.name for p in sources())
    declared = sorted(f.get("name") for f in root.find("CoSimulation").find("SourceFiles"))
    assert declared == sorted(n for n in shipped if n.endswith(".c"))
    assert root.find("CoSimulation").get("needsExecutionTool") == "false"


def test_python_fmu_ships_the_model_package(python_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(python_fmu)) == []
    with zipfile.ZipFile(python_fmu) as z:
        names = z.namelist()
    assert "resources/b2b_planetary/__init__.py" in names
    assert "resources/b2b_planetary/solvers/solver.py" in names
    assert "resources/mesh_table.npz" in names
    assert "resources/backtoback_fmu.py" in names
    assert not any("__pycache__" in n or n.endswith((".pyc", ".nbi", ".nbc")) for n in names)
    shipped = sorted(n[len("resources/b2b_planetary/") :] for n in names if n.startswith("resources/b2b_planetary/"))
    local = sorted(
        p.relative_to(ROOT / "fmu_src" / "b2b_planetary").as_posix()
        for p in (ROOT / "fmu_src" / "b2b_planetary").rglob("*.py")
        if "__pycache__" not in p.parts
    )
    assert [s for s in shipped if s.endswith(".py")] == local


def test_build_script_help_and_bad_arguments():
    out = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--help"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0
    assert "--tables" in out.stdout and "--output" in out.stdout and "analytic" in out.stdout
    bad = subprocess.run(
        [sys.executable, str(ROOT / "build_fmu.py"), "--tables", "nonsense"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode != 0 and "invalid choice" in bad.stderr


def test_ltca_build_ships_the_ltca_table(tmp_path_factory):
    import json

    import numpy as np
    from fmpy.validation import validate_fmu

    from b2b_planetary import Solver, ltca_mesh_law

    fmu = build_once(tmp_path_factory, "ltca")
    assert validate_fmu(str(fmu)) == []
    law = ltca_mesh_law()
    with zipfile.ZipFile(fmu) as z:
        info = json.loads(z.read("resources/build_info.json"))
        with z.open("resources/mesh_table.npz") as f:
            shipped = np.load(f)["force"]
        image = z.read("resources/b2b_model.bin")
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert info["tables"] == "ltca"
    assert np.array_equal(shipped, law.table.force)
    assert np.ascontiguousarray(law.table.force, dtype="<f8").tobytes() in image  # the run time's copy
    arm = next(sv for sv in root.find("ModelVariables") if sv.get("name") == "arm_torque").find("Real")
    assert float(arm.get("max")) == Solver(mesh_law=law).arm_torque_range[1]


def test_native_build_records_its_binary_and_python(python_fmu):
    import json

    with zipfile.ZipFile(python_fmu) as z:
        info = json.loads(z.read("resources/build_info.json"))
        config = z.read("resources/fmi2native.txt").decode().splitlines()
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert info["binary"] == {"linux64": "native"}
    assert info["python"]["version"] == sys.version.split()[0]
    assert f"libpython={info['python']['libpython']}" in config
    assert "bridge=backtoback_fmu_native" in config and "slave_module=backtoback_fmu" in config
    assert not any(line.startswith("path=") and line[5:].startswith(str(ROOT)) for line in config)  # no checkout
    assert root.find("CoSimulation").get("needsExecutionTool") == "false"


def test_without_a_c_compiler_the_stock_binary_ships(tmp_path, monkeypatch, capsys):
    """No compiler: one line says so, and the FMU carries pythonfmu's export library, marked as such."""
    import json
    from pathlib import Path

    import pythonfmu

    import build_fmu
    from b2b_planetary.runtime.runtime_build import host_library

    host_library()  # the slave's C run time (compiled once per source version: its note is not under test)
    capsys.readouterr()
    monkeypatch.setattr(build_fmu, "c_compiler", lambda: None)
    fmu = build_fmu.build(tmp_path / "B2B.fmu", tables="analytic", runtime="python")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no C compiler" in err[0] and "stock binary" in err[0]
    stock = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    with zipfile.ZipFile(fmu) as z:
        assert z.read("binaries/linux64/BackToBackPlanetary.so") == stock.read_bytes()
        assert json.loads(z.read("resources/build_info.json"))["binary"] == {"linux64": "stock"}
        assert "resources/fmi2native.txt" not in z.namelist()
        assert ET.fromstring(z.read("modelDescription.xml")).find("CoSimulation").get("needsExecutionTool") == "true"


def test_slave_helpers_are_shipped_and_never_imported_by_name(python_fmu, tmp_path):
    """The slave's helper modules ship next to it, byte for byte, and running the FMU never puts them into
    sys.modules under a name: a gearbox or companion FMU of another build in the same process (SSP system in
    fmpy or libcosim) could otherwise run this build's copy instead of its own."""
    import json

    from fmu_fixtures import run_subprocess

    helpers = ("backtoback_fmu_package.py", "backtoback_fmu_state.py", "b2b_fmu_description.py")
    with zipfile.ZipFile(python_fmu) as z:
        for name in helpers:
            assert z.read(f"resources/{name}") == (ROOT / "fmu_src" / name).read_bytes(), name
    code = f"""
        import json, sys
        sys.path.insert(0, {str(ROOT / "tests")!r})
        from fmu_fixtures import open_slave
        slave, vrs = open_slave({str(python_fmu)!r})
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.0, 1e-4)
        state = slave.serializeFMUstate(slave.getFMUstate())  # the state hooks of backtoback_fmu_state.py
        names = [m for m in sys.modules if any(h in m for h in {[h[:-3] for h in helpers]!r})]
        print("RESULT " + json.dumps({{"names": names, "state_bytes": len(state),
                                       "speed": slave.getReal([vrs["carrier_speed"]])[0]}}))
        slave.terminate()
        slave.freeInstance()
    """
    rc, result, out = run_subprocess(code)
    assert rc == 0 and result is not None, out
    assert result["names"] == [], json.dumps(result)
    assert result["state_bytes"] > 0 and result["speed"] > 0.0

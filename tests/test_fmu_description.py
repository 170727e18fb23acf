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


def test_python_fmu_ships_the_run_time_and_no_package(python_fmu):
    """The pythonfmu FMU carries the slave, the host's C run time library (the very file the self-contained FMU
    ships as its binary), the data image and the variable table; no model package, no Python cache."""
    import json

    from fmpy.validation import validate_fmu

    from b2b_planetary.runtime.runtime_build import host_library, host_platform

    assert validate_fmu(str(python_fmu)) == []
    with zipfile.ZipFile(python_fmu) as z:
        names = z.namelist()
        lib = host_library()
        assert z.read(f"resources/runtime/{host_platform()}/{lib.name}") == lib.read_bytes()
        iface = json.loads(z.read("resources/b2b_interface.json"))
    for name in ("resources/backtoback_fmu.py", "resources/b2b_model.bin", "resources/mesh_table.npz",
                 "resources/gearbox.toml", "resources/b2b_fmu_description.py"):
        assert name in names, name
    assert not any(n.startswith("resources/b2b_planetary") for n in names), names
    assert not any("__pycache__" in n or n.endswith((".pyc", ".nbi", ".nbc")) for n in names)
    own = [n[len("resources/"):] for n in names if n.startswith("resources/") and n.endswith(".py")
           and not n.startswith("resources/pythonfmu/")]
    assert sorted(own) == ["b2b_fmu_description.py", "backtoback_fmu.py"]
    assert iface["libraries"] == {host_platform(): f"runtime/{host_platform()}/{lib.name}"}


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


def test_python_fmu_runs_on_pythonfmus_stock_binary(python_fmu):
    """pythonfmu's own export library is the binary, recorded as such; the host must provide Python."""
    import json
    from pathlib import Path

    import pythonfmu

    stock = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    with zipfile.ZipFile(python_fmu) as z:
        assert z.read("binaries/linux64/BackToBackPlanetary.so") == stock.read_bytes()
        info = json.loads(z.read("resources/build_info.json"))
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert info["runtime"] == "python" and info["binary"]["linux64"] == "stock"
    assert info["python"]["version"] == sys.version.split()[0]
    assert root.find("CoSimulation").get("needsExecutionTool") == "true"
    assert root.get("guid") == info["guid"]  # the data image's, which the C run time checks


def test_python_fmu_steps_the_c_run_time_bit_for_bit(fmu, python_fmu):
    """In a fresh process the pythonfmu FMU gives the self-contained FMU's outputs and FMU state bytes exactly
    (both are the same C run time on the same data image), a state of one restores the other, and no module of
    the project's model package is imported."""
    import json

    from fmu_fixtures import run_subprocess

    code = f"""
        import json, sys
        sys.path.insert(0, {str(ROOT / "tests")!r})
        from fmu_fixtures import open_slave

        def run(path, name, state=None):
            slave, vrs = open_slave(path, instance=name)
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            outs = sorted(v for v in vrs.values() if v > vrs["arm_torque"])  # parameters and outputs
            first = 0 if state is None else 20
            if state is not None:
                slave.setFMUstate(slave.deSerializeFMUstate(bytes(state)))
            rows, saved = [], None
            for k in range(first, 40):
                slave.setReal([vrs["motor_speed"], vrs["arm_torque"]], [157.0 + k, 100.0 + 20.0 * k])
                slave.doStep(k * 1e-4, 1e-4)
                rows.append(slave.getReal(outs))
                if k == 19:
                    saved = list(slave.serializeFMUstate(slave.getFMUstate()))
            slave.terminate()
            slave.freeInstance()
            return rows, saved

        c_rows, c_state = run({str(fmu)!r}, "c")
        py_rows, py_state = run({str(python_fmu)!r}, "py")
        restored, _ = run({str(python_fmu)!r}, "py2", state=c_state)
        same = lambda a, b: [repr(x) for r in a for x in r] == [repr(x) for r in b for x in r]  # noqa: E731
        print("RESULT " + json.dumps({{"same": same(c_rows, py_rows), "state": c_state == py_state,
                                       "n": len(c_rows[0]), "restored": same(restored, c_rows[20:]),
                                       "modules": [m for m in sys.modules if m.startswith("b2b_planetary")]}}))
    """
    rc, result, out = run_subprocess(code)
    assert rc == 0 and result is not None, out
    assert result["same"] and result["n"] > 10 and result["state"] and result["restored"], json.dumps(result)
    assert result["modules"] == [], json.dumps(result)


def test_python_fmu_leaves_the_error_state_by_a_state_saved_before(fmu, python_fmu):
    """As the C FMU does (docs/fmu.md, errors): after a refused input the instance is in the error state and a
    step is refused; fmi2SetFMUstate of a state saved before brings it back, and the next step is OK and gives
    the C FMU's outputs. A state taken in the error state cannot be set back."""
    import json

    from fmu_fixtures import run_subprocess

    code = f"""
        import json, sys
        sys.path.insert(0, {str(ROOT / "tests")!r})
        from fmpy.fmi1 import FMICallException
        from fmu_fixtures import open_slave

        def status(call, *args):
            try:
                call(*args)
                return "ok"
            except FMICallException as exc:
                return str(exc.status)

        def run(path, name):
            slave, vrs = open_slave(path, instance=name)
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            w, tq = vrs["motor_speed"], vrs["arm_torque"]
            slave.setReal([w, tq], [157.0, 100.0])
            slave.doStep(0.0, 1e-4)
            saved = slave.getFMUstate()
            out = {{"bad_set": status(slave.setReal, [w], [float("nan")]),
                    "refused_step": status(slave.doStep, 1e-4, 1e-4)}}
            try:  # the C FMU refuses fmi2GetFMUstate in the error state; pythonfmu answers OK with no state
                broken = slave.getFMUstate()
            except FMICallException:
                broken = None
            slave.setFMUstate(saved)
            slave.setReal([w, tq], [158.0, 120.0])
            out["step_after"] = status(slave.doStep, 1e-4, 1e-4)
            out["outputs"] = [repr(x) for x in slave.getReal([vrs["carrier_speed"], vrs["test_ring_accel"]])]
            if broken is not None:
                out["broken_set"] = status(slave.setFMUstate, broken)
                out["step_after_broken"] = status(slave.doStep, 2e-4, 1e-4)
            slave.freeFMUstate(saved)
            slave.terminate()
            slave.freeInstance()
            return out

        print("RESULT " + json.dumps({{"c": run({str(fmu)!r}, "c"), "py": run({str(python_fmu)!r}, "py")}}))
    """
    rc, result, out = run_subprocess(code)
    assert rc == 0 and result is not None, out
    c, py = result["c"], result["py"]
    assert c["refused_step"] != "ok" and c["step_after"] == "ok", json.dumps(result)
    assert py["refused_step"] != "ok", json.dumps(result)  # pythonfmu accepts the bad set; the step is refused
    assert py["step_after"] == "ok" and py["outputs"] == c["outputs"], json.dumps(result)
    assert py["step_after_broken"] != "ok", json.dumps(result)


def test_python_fmu_instances_are_freed_without_the_cycle_collector(python_fmu, tmp_path):
    """The slave's C instance goes with its last reference (no reference cycle through the log callback):
    pythonfmu's fmi2Reset replaces the Python instance, which must not keep the old C instance alive."""

    from fmu_fixtures import run_subprocess, unzip

    resources = unzip(python_fmu, tmp_path / "py") / "resources"
    code = f"""
        import gc, json, sys
        gc.disable()
        sys.path.insert(0, {str(resources)!r})
        import backtoback_fmu as m

        freed = []
        original = m.BackToBackPlanetary.__del__
        m.BackToBackPlanetary.__del__ = lambda self: (freed.append(1), original(self))
        slave = m.BackToBackPlanetary(instance_name="x", resources={str(resources)!r})
        slave.setup_experiment(0.0)
        slave.enter_initialization_mode()
        slave.exit_initialization_mode()
        state = slave._get_fmu_state()
        del state
        del slave
        print("RESULT " + json.dumps({{"freed": len(freed)}}))
    """
    rc, result, out = run_subprocess(code)
    assert rc == 0 and result is not None, out
    assert result["freed"] == 1, out

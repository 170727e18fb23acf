"""FMI cross-check artefacts: written per the rules, and the FMU reproduces ``_ref.csv`` from ``_in.csv``."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmu_fixtures import build_once


@pytest.fixture(scope="module")
def crosscheck_dir(tmp_path_factory):
    from crosscheck import write_crosscheck

    fmu = build_once(tmp_path_factory, "analytic")
    return write_crosscheck(fmu, tmp_path_factory.mktemp("xc"))


def test_artefacts_follow_the_rules(crosscheck_dir):
    from crosscheck import MODEL

    parts = crosscheck_dir.relative_to(crosscheck_dir.parents[6]).parts
    assert parts[:3] == ("fmus", "2.0", "cs") and parts[3] in ("linux64", "win64", "darwin64") and parts[-1] == MODEL
    assert parts[4] == "b2b-planetary"  # the self-contained C FMU is this project's export, not PythonFMU's
    assert "Self-contained" in (crosscheck_dir / "ReadMe.txt").read_text()
    for suffix in (".fmu", "_in.csv", "_ref.csv", "_ref.opt"):
        assert (crosscheck_dir / f"{MODEL}{suffix}").is_file(), suffix
    opt = dict(line.split(",", 1) for line in (crosscheck_dir / f"{MODEL}_ref.opt").read_text().splitlines())
    opt = {k.strip(): float(v) for k, v in opt.items()}
    assert set(opt) >= {"StartTime", "StopTime", "StepSize", "RelTol"}
    with zipfile.ZipFile(crosscheck_dir / f"{MODEL}.fmu") as z:
        md = ET.fromstring(z.read("modelDescription.xml"))
    causality = {sv.get("name"): sv.get("causality") for sv in md.find("ModelVariables")}
    for name, want in (("_in.csv", {"input"}), ("_ref.csv", {"output"})):
        path = crosscheck_dir / f"{MODEL}{name}"
        assert path.stat().st_size <= 1_000_000
        lines = path.read_text().splitlines()
        header = lines[0].split(",")
        assert all(h.startswith('"') and h.endswith('"') for h in header)
        names = [h.strip('"') for h in header]
        assert names[0] == "time"
        assert {causality.get(n) for n in names[1:]} == want, names
        if name == "_in.csv":
            assert set(names[1:]) == {n for n, c in causality.items() if c == "input"}
        else:
            assert len(names) - 1 <= 10
        data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
        assert np.all(np.diff(data[:, 0]) >= 0)
        assert data[0, 0] == opt["StartTime"] and data[-1, 0] == pytest.approx(opt["StopTime"], abs=1e-12)


def test_fmu_reproduces_the_reference_from_the_input_file(crosscheck_dir):
    from fmpy import simulate_fmu

    from crosscheck import MODEL, read_csv

    opt = {
        k.strip(): float(v)
        for k, v in (line.split(",", 1) for line in (crosscheck_dir / f"{MODEL}_ref.opt").read_text().splitlines())
    }
    inp = read_csv(crosscheck_dir / f"{MODEL}_in.csv")
    table = np.array(
        list(zip(inp["time"], inp["motor_speed"], inp["arm_torque"], strict=True)),
        dtype=[("time", float), ("motor_speed", float), ("arm_torque", float)],
    )
    ref = read_csv(crosscheck_dir / f"{MODEL}_ref.csv")
    names = [n for n in ref if n != "time"]
    res = simulate_fmu(
        str(crosscheck_dir / f"{MODEL}.fmu"),
        start_time=opt["StartTime"],
        stop_time=opt["StopTime"],
        step_size=opt["StepSize"],
        output_interval=opt["StepSize"],
        input=table,
        output=names,
    )
    assert np.allclose(res["time"], ref["time"], rtol=0, atol=1e-12)
    for name in names:
        scale = np.max(np.abs(ref[name]))
        err = np.max(np.abs(res[name] - ref[name])) / scale
        assert err <= opt["RelTol"], f"{name}: relative difference {err:.3g} > RelTol"
        assert err <= 1e-9, f"{name}: relative difference {err:.3g}"

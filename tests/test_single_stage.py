"""The single-stage layout in the time domain (issue 19 item 2): kinematics, power and load, the mesh
frequency, the second route (numpy reference) and the FMU's interface, for three arrangements of one set.

Independent routes: Willis' equation from the tooth counts (not the model's base radii), the power balance of
a lossless stage, the static mesh load T/(N·lever), the mesh frequency seen on the mesh stiffness output."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import b2b_planetary as b
from b2b_planetary.geometry.kinematics import stage_kinematics, stage_lever
from b2b_planetary.models.model import build_model

ROOT = Path(__file__).resolve().parents[1]
STAGE_FILE = ROOT / "gearboxes" / "single-stage-example.toml"
EXAMPLE = b.load_gearbox(STAGE_FILE)
LAW = b.default_mesh_law(EXAMPLE)  # the paper's gears: the cached LTCA tables
ZS, ZR = EXAMPLE.teeth_sun, EXAMPLE.teeth_ring
#: (fixed, input, output) -> output speed per input speed, from the tooth counts (Willis:
#: (w_s - w_c)·Z_s = -(w_r - w_c)·Z_r)
ARRANGEMENTS = {
    ("ring", "carrier", "sun"): 1 + ZR / ZS,       # the example: a speed increaser
    ("ring", "sun", "carrier"): ZS / (ZS + ZR),    # the usual reducer
    ("carrier", "sun", "ring"): -ZS / ZR,          # a star stage: the ring turns backwards
}
W_IN = 300.0 * math.pi / 30.0  # rad/s
T_OUT = 200.0  # N·m


def _stage(fixed: str, inp: str, out: str, model: str = "lateral-torsional") -> b.Rig:
    return dataclasses.replace(EXAMPLE, stage_fixed=fixed, stage_input=inp, stage_output=out, model=model)


@pytest.fixture(scope="module")
def runs() -> dict:
    """0.3 s of each arrangement and model at constant inputs (output step 1e-4 s)."""
    out = {}
    for key in ARRANGEMENTS:
        for model in ("lateral-torsional", "torsional"):
            rig = _stage(*key, model=model)
            solver = b.Solver(rig, LAW)
            out[key, model] = (solver, b.simulate(0.3, W_IN, T_OUT, 1e-4, solver=solver))
    return out


@pytest.mark.parametrize("key", list(ARRANGEMENTS))
def test_kinematics_follow_willis(key):
    """The model's nominal rotation (base radii) is Willis' ratio of the tooth counts."""
    theta = stage_kinematics(_stage(*key))
    assert theta[key[0]] == 0.0 and theta[key[1]] == 1.0
    assert theta[key[2]] == pytest.approx(ARRANGEMENTS[key], rel=1e-12)


@pytest.mark.parametrize("model", ["lateral-torsional", "torsional"])
@pytest.mark.parametrize("key", list(ARRANGEMENTS))
def test_speed_power_and_load(runs, key, model):
    """Steady state (last 0.15 s): the output turns at the ratio; the input power equals the output power
    within the damping's share (< 1 %); every mesh carries T_out/(N·lever_out) on average."""
    solver, r = runs[key, model]
    late = r["time"] >= 0.15
    ratio = ARRANGEMENTS[key]
    assert np.mean(r["output_speed"][late]) == pytest.approx(ratio * W_IN, rel=1e-4)
    p_in = np.mean(r["input_torque"][late]) * W_IN
    p_out = T_OUT * abs(ratio) * W_IN
    assert p_in == pytest.approx(p_out, rel=1e-2)
    static = T_OUT / (EXAMPLE.n_planets * stage_lever(solver.rig, key[2]))
    assert np.mean(r["mesh_force"][late], axis=0) == pytest.approx(static, rel=2e-2)


@pytest.mark.parametrize("key", list(ARRANGEMENTS))
def test_mesh_frequency_on_the_stiffness(runs, key):
    """The mesh stiffness varies at f_m = Z_r·|f_c - f_r| (a phase error would shift or smear it)."""
    _, r = runs[key, "lateral-torsional"]
    theta = {m: ARRANGEMENTS[key] if m == key[2] else (1.0 if m == key[1] else 0.0) for m in ("sun", "ring", "carrier")}
    f_m = ZR * abs(theta["carrier"] - theta["ring"]) * W_IN / (2 * math.pi)
    late = r["time"] >= 0.1
    k = r["mesh_stiffness"][late, 0]
    spec = np.abs(np.fft.rfft((k - k.mean()) * np.hanning(k.size)))
    freq = np.fft.rfftfreq(k.size, 1e-4)
    assert freq[np.argmax(spec)] == pytest.approx(f_m, abs=2 * (freq[1] - freq[0]))


@pytest.mark.parametrize("model", ["lateral-torsional", "torsional"])
def test_the_c_run_time_agrees_with_the_numpy_reference(model):
    """The stage's compiled step and the numpy reference integrator, 0.03 s of the example: to 1e-9 of each
    output's largest value."""
    rig = dataclasses.replace(EXAMPLE, model=model)
    c = b.simulate(0.03, W_IN, T_OUT, 1e-4, solver=b.Solver(rig, LAW))
    ref = b.simulate(0.03, W_IN, T_OUT, 1e-4, solver=b.Solver(rig, LAW, backend="numpy"))
    names = b.Solver(rig, LAW).output_names
    for name in names:
        scale = max(float(np.max(np.abs(ref[name]))), 1e-30)
        assert np.max(np.abs(c[name] - ref[name])) <= 1e-9 * scale, name


def test_stage_has_its_own_interface():
    """A stage's inputs are its input member's speed and its output member's torque, and a bad value names
    them with the range."""
    solver = b.Solver(EXAMPLE, LAW)
    assert solver.input_names == ("input_speed", "output_torque")
    assert solver.output_names[:4] == ("ring_accel", "output_speed", "input_torque", "carrier_speed")
    assert solver.output_names[-2:] == ("ring_accel_radial", "ring_accel_tangential")
    assert len(build_model(EXAMPLE, LAW).mesh_names) == 2 * EXAMPLE.n_planets
    with pytest.raises(ValueError, match=r"output_torque = -1.0 N.m .*\[0, "):
        solver.initial_state(W_IN, -1.0)


def test_stage_fmu_runs_in_fmpy(tmp_path):
    """The stage's FMU (C run time): its model description names the stage's variables, and fmpy's run gives
    the library's numbers."""
    import fmpy
    import fmu_fixtures  # noqa: F401  (puts the repository root, where build_fmu.py is, on sys.path)

    from build_fmu import build

    fmu = build(tmp_path / "stage.fmu", gearbox=ROOT / "gearboxes" / "single-stage-example.toml",
                platforms="host")
    md = fmpy.read_model_description(str(fmu))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == ["input_speed", "output_torque"]
    assert "Single planetary stage (ring fixed, carrier in, sun out)" in md.description
    r = fmpy.simulate_fmu(str(fmu), stop_time=0.02, output_interval=1e-4,
                          start_values={"input_speed": W_IN, "output_torque": T_OUT},
                          output=["output_speed", "input_torque", "ring_accel_tangential"])
    lib = b.simulate(0.02, W_IN, T_OUT, 1e-4, solver=b.Solver(EXAMPLE, LAW))
    for name in ("output_speed", "input_torque", "ring_accel_tangential"):
        assert np.allclose(r[name], lib[name][: r[name].size], rtol=0, atol=1e-9 * np.max(np.abs(lib[name])))


def test_flanks_and_contact_sense_are_the_rigs():
    """A stage driven at the sun with the ring fixed loads the flanks and runs the contact path as the rig's
    reaction set (its sun takes the positive torque); driven at the carrier, as the rig's test set (the mirror
    flanks). Same gear data, same planet angles (the reaction set's): the mesh rows and phases must match."""
    rig = b.DEFAULT_RIG
    back_to_back = build_model(rig, LAW)
    n2 = 2 * rig.n_planets
    for (fixed, inp, out), rows in ((("ring", "sun", "carrier"), slice(0, n2)),
                                    (("ring", "carrier", "sun"), slice(n2, 2 * n2))):
        stage = build_model(dataclasses.replace(rig, layout="single-stage", stage_fixed=fixed, stage_input=inp,
                                                stage_output=out), LAW)
        assert np.array_equal(stage.mesh_coefs, back_to_back.mesh_coefs[rows])
        assert np.array_equal(stage.phase_coefs, back_to_back.phase_coefs[rows])


def _harness_run(tmp_path, gearbox: Path, rpm: float):
    """0.3 s at ``rpm`` and T_OUT through the analytic-table FMU of ``gearbox``, by the harness (a RunResult)."""
    from harness.fmu.runner import ensure_fmu, run_scenario
    from harness.scenario import load_scenario

    fmu = ensure_fmu(tmp_path / "g.fmu", tables="analytic", gearbox=gearbox)
    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\nduration = 0.3\noutput_step = 1e-4\nsettle = 0.05\n'
                    f'[speed]\nvalue = {rpm}\n[torque]\nvalue = {T_OUT}\n')
    return run_scenario(load_scenario(path), fmu, tmp_path / "out", progress=False)


@pytest.mark.parametrize("gearbox", ["single-stage-example.toml", "hammami-2016-lateral-torsional.toml"])
def test_the_harness_runs_any_layout_and_model(tmp_path, gearbox):
    """A scenario naming a stage's or the lateral-torsional rig's gearbox runs through its own FMU: the
    scenario's [speed]/[torque] drive the FMU's two inputs, the CSV leads with the layout's contract outputs,
    and the analysis reads that layout's ring and carrier."""
    from harness.fmu.runner import load_result

    stage = gearbox.startswith("single")
    rpm = 300.0 if stage else 1500.0  # a carrier revolution within the run: 0.2 s in both
    res = _harness_run(tmp_path, ROOT / "gearboxes" / gearbox, rpm)
    data = load_result(res.csv)
    header = res.csv.read_text().splitlines()[0].split(",")
    if stage:
        assert header[:3] == ["time", "ring_accel", "carrier_speed"]
        ratio = ARRANGEMENTS["ring", "carrier", "sun"]
        assert np.mean(data["output_speed"][1000:]) == pytest.approx(ratio * W_IN, rel=1e-3)
        fc = W_IN / (2 * math.pi)  # the carrier is the input
    else:
        assert header[:4] == ["time", "test_ring_accel", "reaction_ring_accel", "carrier_speed"]
        assert np.array_equal(data["test_ring_accel"], data["test_ring_accel_tangential"])
        fc = 1500.0 / 60.0 * ZS / (ZS + ZR)
    assert res.analysis is not None and res.analysis.fc == pytest.approx(fc, rel=1e-3)


def test_a_named_fmu_is_rebuilt_for_its_own_gearbox(tmp_path):
    """``--fmu X`` of a stale FMU (here: its recorded source digest no longer matches) rebuilds X from the
    gearbox it ships, not the paper's: a stage's FMU stays a stage's."""
    import json
    import zipfile

    import fmpy

    from harness.fmu.archive import ensure_fmu, resolve_fmu, stale_reason

    fmu = ensure_fmu(tmp_path / "stage.fmu", tables="analytic", gearbox=STAGE_FILE)
    stale = tmp_path / "stale.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(stale, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "resources/build_info.json":
                info = json.loads(data)
                info["sources_sha256"] = "0" * 64
                data = json.dumps(info).encode()
            dst.writestr(item, data)
    assert "other sources" in stale_reason(stale, "analytic", STAGE_FILE)
    rebuilt = resolve_fmu(stale, tables="analytic")
    inputs = [v.name for v in fmpy.read_model_description(str(rebuilt)).modelVariables if v.causality == "input"]
    assert inputs == ["input_speed", "output_torque"]


@pytest.mark.parametrize("gearbox", ["single-stage-example.toml", "hammami-2016-lateral-torsional.toml"])
def test_fmi3_fmu_of_any_layout_gives_the_fmi2_numbers(tmp_path, gearbox):
    """The FMI 3.0 FMU of a stage and of the lateral-torsional rig: valid for fmpy, its mesh arrays 2·S·N long,
    and its outputs those of the FMI 2.0 FMU, bit for bit."""
    import fmpy
    import fmu_fixtures  # noqa: F401  (the repository root on sys.path)
    from fmpy.validation import validate_fmu

    from build_fmu import build

    path = ROOT / "gearboxes" / gearbox
    fmu2 = build(tmp_path / "g2.fmu", tables="analytic", gearbox=path, platforms="host")
    fmu3 = build(tmp_path / "g3.fmu", tables="analytic", gearbox=path, fmi_version=3, platforms="host")
    assert validate_fmu(str(fmu3)) == []
    md = fmpy.read_model_description(str(fmu3))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    start = {inputs[0]: W_IN * 5, inputs[1]: T_OUT}
    r2 = fmpy.simulate_fmu(str(fmu2), stop_time=0.01, output_interval=1e-4, start_values=start)
    r3 = fmpy.simulate_fmu(str(fmu3), stop_time=0.01, output_interval=1e-4, start_values=start)
    rig = b.load_gearbox(path)
    meshes = 2 * (1 if rig.layout == "single-stage" else 2) * rig.n_planets
    assert r3["mesh_force"].shape == (r2["time"].size, meshes)
    names2 = [n for n in r2.dtype.names if n != "time"]
    for name in names2:
        if name.startswith("mesh_force_"):
            continue
        if name in r3.dtype.names:
            assert np.array_equal(r3[name], r2[name]), name
    forces2 = np.column_stack([r2[n] for n in names2 if n.startswith("mesh_force_")])
    assert np.array_equal(r3["mesh_force"], forces2)


def test_a_sweep_of_a_stage_fmu_reads_its_ring_by_default():
    """A sweep file without ``channel`` takes the test ring of the rig's FMU and the ring of a stage's."""
    from harness.sweep.spec import parse_sweep

    data = {"name": "m", "duration": 1.3, "settle": 0.2, "output_step": 1e-4, "speed": {"values": [300.0]},
            "torque": {"values": [100.0]}}
    stage = b.Solver(EXAMPLE, LAW).output_names
    rig = b.Solver(b.DEFAULT_RIG, LAW).output_names
    assert parse_sweep(dict(data), output_names=stage).channel == "ring_accel"
    assert parse_sweep(dict(data), output_names=rig).channel == "test_ring_accel"


@pytest.mark.parametrize("model", ["lateral-torsional", "torsional"])
def test_a_stage_has_no_hung_weights(model):
    """The arm's hung mass is the rig's: a stage's ``hung_mass`` (a file's, or the FMU parameter) changes
    nothing, in the C run time as in the numpy reference (the C run time used to put T·L/(g·r²) on the stage's
    ring)."""
    base = dataclasses.replace(EXAMPLE, model=model, stage_fixed="sun", stage_input="carrier", stage_output="ring",
                               hung_mass=False)
    off = b.simulate(0.02, W_IN, T_OUT, 1e-4, solver=b.Solver(base, LAW))
    on = b.simulate(0.02, W_IN, T_OUT, 1e-4, solver=b.Solver(dataclasses.replace(base, hung_mass=True), LAW))
    assert np.array_equal(off["ring_accel"], on["ring_accel"])


def test_a_stage_refuses_the_test_sets_errors():
    from b2b_planetary.rig.parameters import SetErrors

    with pytest.raises(ValueError, match=r"errors_test: a single stage has one set"):
        dataclasses.replace(EXAMPLE, errors_test=SetErrors(planet_position=(1e-6, 0.0, 0.0)))


@pytest.mark.parametrize("corrupt", ["a leaf twice", "a ring's x on a rotation", "a window without translations"])
def test_the_run_time_refuses_an_inconsistent_structure(corrupt):
    """A data image whose structure does not hold together (written by hand, or by a faulty build) is refused
    with a message when it is parsed, never integrated."""
    from b2b_planetary.runtime.binding import RuntimeModel
    from b2b_planetary.runtime.runtime_data import image
    from b2b_planetary.solvers import interface

    solver = b.Solver(EXAMPLE, LAW)
    d, sensor = solver._data_views, solver._sensor
    st = d.structure
    if corrupt == "a leaf twice":
        core = d.core.copy()
        core[0] = d.leaves[0]
        d, why = d._replace(core=core), "every coordinate once"
    elif corrupt == "a ring's x on a rotation":
        d, why = d._replace(structure=np.array([*st[:4], 1, 1, 1, 1, *st[8:]])), "inconsistent structure"
    else:
        torsional = b.Solver(dataclasses.replace(EXAMPLE, model="torsional"), LAW)
        d, sensor = torsional._data_views, torsional._sensor
        st = d.structure
        d, why = d._replace(structure=np.array([*st[:3], 1, *st[4:]])), "inconsistent structure"
        solver = torsional
    blob = image(d, sensor, interface.variables(solver), solver.coordinate_names, interface.RANGE_REASONS)
    with pytest.raises(ValueError, match=why):
        RuntimeModel(blob)


def test_the_harness_does_not_analyse_a_stage_whose_ring_turns(tmp_path):
    """The spectral analysis reads carrier orders with fm = Z_r·fc, a fixed ring's: a stage holding its sun
    still (fm = Z_r·|fc − fr|) runs and writes its CSV, and says why it is not analysed."""
    sun_fixed = tmp_path / "sun-fixed.toml"
    sun_fixed.write_text(STAGE_FILE.read_text().replace('fixed = "ring"', 'fixed = "sun"')
                         .replace('output = "sun"', 'output = "ring"'))
    res = _harness_run(tmp_path, sun_fixed, 300.0)
    assert res.analysis is None and res.csv.exists()
    assert "assumes a fixed ring; this stage holds its sun still" in res.json.read_text()

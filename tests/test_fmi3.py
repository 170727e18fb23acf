"""The FMI 3.0 Co-Simulation FMU (``build_fmu.py --fmi-version 3``): the same C run time as the FMI 2.0 FMU
behind fmu_src/runtime/fmi3/fmi3_cs.c.

- fmpy's validation finds nothing; the description has the arrays, units, the independent variable, the
  capabilities, the FMI 3.0 platform folder and sources/buildDescription.xml;
- fmpy's FMI 3.0 ``simulate_fmu`` gives the FMI 2.0 FMU's numbers bit for bit (array outputs flattened);
- intermediate update: the callback comes at each internal step and its outputs equal a run whose
  communication step is the internal step (bit for bit on a grid of exactly representable times; to
  rounding otherwise), and giving the callback does not change the communication-point results there;
- every case of the FMI 2.0 error table (tests/test_fmu_errors.py) through fmpy's FMI 3.0 API: statuses and
  the messages' key phrases;
- FMU state get/set/serialize/deserialize round trip bit for bit; reset; the unsupported calls' errors.
"""

from __future__ import annotations

import math
import struct
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmu_fixtures import Recorder, build_once, input_table
from test_fmu_errors import CASES, DISCARD, ERROR, OK, Case, H, _check_messages

MODEL = "BackToBackPlanetary"
SCALAR_OUTPUTS = ("test_ring_accel", "reaction_ring_accel", "carrier_speed", "motor_torque")
ARRAYS = ("mesh_force", "mesh_stiffness", "transmission_error")
N_MESHES = 12  # the paper's rig: 3 planets per set, 4 meshes per planet
OUTPUTS = (*SCALAR_OUTPUTS, *ARRAYS)
N_OUT = len(SCALAR_OUTPUTS) + len(ARRAYS) * N_MESHES


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory) -> Path:
    return build_once(tmp_path_factory, "analytic", fmi_version=3)


@pytest.fixture(scope="module")
def fmu2(tmp_path_factory) -> Path:
    return build_once(tmp_path_factory, "analytic")


@pytest.fixture(scope="module")
def unzipped3(fmu3) -> str:
    from fmpy import extract

    return extract(str(fmu3))


@pytest.fixture(scope="module")
def md3(fmu3):
    from fmpy import read_model_description

    return read_model_description(str(fmu3))


@pytest.fixture(scope="module")
def vrs(md3) -> dict[str, int]:
    return {v.name: v.valueReference for v in md3.modelVariables}


def open3(md3, unzipped3, recorder: Recorder | None = None, intermediate=None, instance: str = "b2b3"):
    """An instantiated fmpy FMU3Slave (logging on; ``recorder`` gets the messages)."""
    from fmpy.fmi3 import FMU3Slave

    slave = FMU3Slave(guid=md3.guid, unzipDirectory=unzipped3, modelIdentifier=MODEL, instanceName=instance)

    def log(env, status, category, message):
        if recorder is not None:
            recorder(None, None, status, category, message)

    slave.instantiate(loggingOn=True, logMessage=log, intermediateUpdate=intermediate)
    return slave


# -- the FMU and its description -------------------------------------------------------------------
def test_fmpy_validation_reports_nothing(fmu3):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu3)) == []


def test_description_arrays_units_and_capabilities(fmu3, md3):
    assert md3.fmiVersion == "3.0"
    cs = md3.coSimulation
    assert cs.modelIdentifier == MODEL
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.providesIntermediateUpdate and not cs.hasEventMode and not cs.canReturnEarlyAfterIntermediateUpdate
    by_name = {v.name: v for v in md3.modelVariables}
    for name in ARRAYS:
        v = by_name[name]
        assert v.type == "Float64" and v.causality == "output" and [d.start for d in v.dimensions] == [N_MESHES]
    assert by_name["mesh_force"].unit == "N" and by_name["transmission_error"].unit == "m"
    assert by_name["motor_speed"].displayUnit == "rpm" and by_name["motor_speed"].causality == "input"
    assert by_name["time"].causality == "independent"
    assert [u.variable.name for u in md3.outputs] == list(OUTPUTS)
    with zipfile.ZipFile(fmu3) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read("modelDescription.xml"))
        table = z.read("resources/fmi3_variables.txt").decode()
    assert root.get("instantiationToken") == md3.guid
    assert f"binaries/x86_64-linux/{MODEL}.so" in names
    assert {"sources/buildDescription.xml", "sources/fmi3_cs.c", "sources/b2b_fmu.c", "resources/b2b_model.bin",
            "resources/gearbox.toml", "resources/mesh_table.npz"} <= names
    # mesh_force after 2 inputs, 10 parameters and 4 scalar outputs
    assert f"{by_name['mesh_force'].valueReference} 16 12 output mesh_force" in table


def test_build_description_lists_the_sources(fmu3):
    from fmpy.model_description import read_build_description

    (config,) = read_build_description(str(fmu3))
    files = {f for s in config.sourceFileSets for f in s.sourceFiles}
    assert {"fmi3_cs.c", "b2b_fmu.c", "b2b_newmark.c"} <= files
    with zipfile.ZipFile(fmu3) as z:
        assert all(f"sources/{f}" in z.namelist() for f in files)


def test_fmi2_default_is_unchanged_and_the_cli_refuses_fmi3_for_python(tmp_path):
    from build_fmu import build

    with pytest.raises(ValueError, match="FMI 3.0"):
        build(tmp_path / "x.fmu", tables="analytic", runtime="python", fmi_version=3)
    with pytest.raises(ValueError, match="fmi_version"):
        build(tmp_path / "x.fmu", tables="analytic", fmi_version=4)


# -- simulation --------------------------------------------------------------------------------------
def _flat(result) -> np.ndarray:
    return np.hstack([np.asarray(result[n], float).reshape(len(result), -1) for n in result.dtype.names])


def test_simulate_fmu_equals_the_fmi2_fmu_bit_for_bit(fmu2, fmu3):
    from fmpy import simulate_fmu

    t_end, h = 0.05, 1e-4
    table = input_table(t_end, h)
    r2 = simulate_fmu(str(fmu2), stop_time=t_end, output_interval=h, input=table)
    r3 = simulate_fmu(str(fmu3), stop_time=t_end, output_interval=h, input=table)
    assert r3["mesh_force"].shape == (len(r3), N_MESHES)
    a2, a3 = _flat(r2), _flat(r3)
    assert a2.shape == a3.shape == (int(round(t_end / h)) + 1, 1 + N_OUT)
    assert np.array_equal(a2, a3)
    assert np.all(np.isfinite(a3)) and np.ptp(r3["test_ring_accel"]) > 0


# -- intermediate update -------------------------------------------------------------------------------
def _run(md3, unzipped3, vrs, h, n_steps, dt, inputs, with_callback):
    """(communication-point outputs, intermediate (time, outputs)) of ``n_steps`` steps of ``h`` with internal
    step ``dt`` and ``inputs(k)`` (motor speed, arm torque) set before step k (k = -1: initialization)."""
    out_vrs = [vrs[n] for n in OUTPUTS]
    seen: list[tuple[float, list[float], float]] = []
    box = {}

    def update(env, t, set_requested, get_allowed, finished, can_return_early, early_requested, early_time):
        assert get_allowed and finished and not set_requested and not can_return_early
        s = box["slave"]
        seen.append((t, s.getFloat64(out_vrs, N_OUT), s.getFloat64([vrs["time"]])[0]))

    slave = open3(md3, unzipped3, intermediate=update if with_callback else None)
    box["slave"] = slave
    try:
        slave.setFloat64([vrs["internal_step"]], [dt])
        slave.enterInitializationMode(startTime=0.0)
        slave.setFloat64([vrs["motor_speed"], vrs["arm_torque"]], list(inputs(-1)))
        slave.exitInitializationMode()
        points = []
        for k in range(n_steps):
            slave.setFloat64([vrs["motor_speed"], vrs["arm_torque"]], list(inputs(k)))
            _, _, early, last = slave.doStep(k * h, h)
            assert not early and last == k * h + h
            points.append(slave.getFloat64(out_vrs, N_OUT))
        slave.terminate()
    finally:
        slave.freeInstance()
    return points, seen


def _ramped(inputs, n_steps, h, m):
    """The inputs the FMU reaches at each internal step (m per communication step): the model's linear ramp
    from the value at the step's start (b2b_advance's arithmetic), the set value at the step's end."""
    out, prev = [], inputs(-1)
    for k in range(n_steps):
        cur, span = inputs(k), (k * h + h) - k * h
        hs = span / m
        for i in range(1, m + 1):
            out.append(cur if i == m else tuple(p + (c - p) / span * i * hs for p, c in zip(prev, cur, strict=True)))
        prev = cur
    return out


INPUTS = {
    "constant": lambda k: (157.0, 300.0),
    "ramp": lambda k: (157.0 + 0.03 * (k + 1), 300.0 + 0.4 * (k + 1)),
}


@pytest.mark.parametrize("inputs", sorted(INPUTS))
def test_intermediate_updates_equal_a_run_at_the_internal_step(md3, unzipped3, vrs, inputs):
    """On a grid of exactly representable times (internal step 2**-15 s, communication step 2**-12 s: 8 internal
    steps) the outputs at the intermediate updates are bit for bit those of a run whose communication step is
    the internal step with the same (ramped) inputs; with constant inputs the communication points equal the
    run without the callback bit for bit (with ramped inputs to rounding: one call takes one input slope)."""
    dt, m, n = 2.0**-15, 8, 12
    h = m * dt
    f = INPUTS[inputs]
    points, seen = _run(md3, unzipped3, vrs, h, n, dt, f, True)
    plain, none = _run(md3, unzipped3, vrs, h, n, dt, f, False)
    assert not none and len(seen) == n * m
    assert [t for t, _, _ in seen] == [(k * m + i) * dt for k in range(n) for i in range(1, m + 1)]
    assert all(t == t_var for t, _, t_var in seen)  # the time variable is the update's time
    ramp = [f(-1), *_ramped(f, n, h, m)]
    fine, _ = _run(md3, unzipped3, vrs, dt, n * m, dt, lambda k: ramp[k + 1], False)
    assert np.array_equal(np.array([o for _, o, _ in seen]), np.array(fine))
    assert np.array_equal(np.array(points), np.array(fine)[m - 1::m])
    if inputs == "constant":  # the callback changes nothing at the communication points
        assert np.array_equal(np.array(points), np.array(plain))
    else:  # each sub-step takes its own input slope (b2b_advance: (target - start) / span), one call one slope
        scale = np.max(np.abs(plain), axis=0) + 1e-300
        assert np.max(np.abs(np.array(points) - plain) / scale) < 1e-12


def test_intermediate_updates_on_a_decimal_grid_agree_to_rounding(md3, unzipped3, vrs):
    """With decimal steps (2e-5 s internal, 1e-4 s communication) the sub-steps' times and step sizes differ from
    one call's in the last bits, so the numbers agree to rounding, not bit for bit."""
    dt, m, n = 2e-5, 5, 20
    h = 1e-4
    f = INPUTS["ramp"]
    points, seen = _run(md3, unzipped3, vrs, h, n, dt, f, True)
    plain, _ = _run(md3, unzipped3, vrs, h, n, dt, f, False)
    ramp = [f(-1), *_ramped(f, n, h, m)]
    fine, _ = _run(md3, unzipped3, vrs, dt, n * m, dt, lambda k: ramp[k + 1], False)
    assert len(seen) == n * m
    assert np.allclose([t for t, _, _ in seen], np.arange(1, n * m + 1) * dt, rtol=0, atol=1e-15)
    scale = np.max(np.abs(fine), axis=0) + 1e-300
    assert np.max(np.abs(np.array([o for _, o, _ in seen]) - fine) / scale) < 1e-9
    assert np.max(np.abs(np.array(points) - plain) / scale) < 1e-9


def test_only_getters_are_allowed_in_an_intermediate_update(md3, unzipped3, vrs):
    from fmpy.fmi1 import FMICallException

    rec, box, statuses = Recorder(), {}, []

    def update(env, t, *rest):
        s = box["slave"]
        for f in (lambda: s.setFloat64([vrs["arm_torque"]], [200.0]), lambda: s.doStep(t, 1e-4)):
            try:
                f()
                statuses.append(OK)
            except FMICallException as exc:
                statuses.append(exc.status)

    slave = open3(md3, unzipped3, rec, intermediate=update)
    box["slave"] = slave
    try:
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        slave.doStep(0.0, 2e-5)  # one internal step: one update
        assert statuses == [ERROR, ERROR]
        assert "not allowed in Intermediate Update Mode" in rec.text()
        slave.doStep(2e-5, 2e-5)  # the refusals latched nothing
    finally:
        slave.freeInstance()


# -- the FMI 2.0 error table through FMI 3.0 -------------------------------------------------------------
@pytest.fixture(scope="module")
def diverging_state3(md3, unzipped3, tmp_path_factory) -> Path:
    """A serialized FMI 3.0 state at t = H whose velocities are absurd (as test_fmu_errors' diverging_state: the
    model's part, then the solver state, is last before the FNV-1a checksum)."""
    from b2b_planetary.models import model
    from b2b_planetary.runtime import newmark

    slave = open3(md3, unzipped3)
    try:
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        slave.doStep(0.0, H)
        raw = bytearray(slave.serializeFMUState(slave.getFMUState()))
    finally:
        slave.freeInstance()
    n_state = newmark.STATE_SIZE
    body = raw[:-8]
    state = list(struct.unpack_from(f"<{n_state}d", body, len(body) - 8 * n_state))
    for i in range(newmark.I_V, newmark.I_V + 12):
        state[i] = 0.0 if i == newmark.I_V + model.MOTOR_DOF else 1e305
    struct.pack_into(f"<{n_state}d", body, len(body) - 8 * n_state, *state)
    h = 0xCBF29CE484222325
    for byte in body:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    path = tmp_path_factory.mktemp("diverging3") / "diverging.bin"
    path.write_bytes(bytes(body) + struct.pack("<Q", h))
    return path


def _fmi3_case(slave, vrs: dict, case: Case, diverging: Path) -> list[tuple[int, int]]:
    """test_fmu_errors._fmpy_case on the FMI 3.0 API (setReal -> setFloat64, setupExperiment + enter ->
    enterInitializationMode, fmi2LastSuccessfulTime -> the time variable)."""
    from fmpy.fmi1 import FMICallException

    checks: list[tuple[int, int]] = []

    def call(expected: int, f, *args, **kwargs):
        try:
            out = f(*args, **kwargs)
            checks.append((OK, expected))
            return out
        except FMICallException as exc:
            checks.append((exc.status, expected))

    slave.enterInitializationMode(startTime=0.0)
    for _, vname, value, status in case.before_init:
        call(status, slave.setFloat64, [vrs[vname]], [value])
    first_ok = not case.before_init
    call(OK if first_ok else ERROR, slave.exitInitializationMode)
    call(OK if first_ok else ERROR, slave.doStep, 0.0, H)
    for op in case.ops:
        if op[0] == "set":
            call(op[3], slave.setFloat64, [vrs[op[1]]], [op[2]])
        elif op[0] == "step":
            call(op[3], slave.doStep, op[1], op[2])
        elif op[0] == "corrupt":
            blob = bytearray(slave.serializeFMUState(slave.getFMUState()))
            blob[600] ^= 0xFF
            call(op[1], slave.deserializeFMUState, bytes(blob))
        elif op[0] == "diverge":
            state = call(OK, slave.deserializeFMUState, diverging.read_bytes())
            call(OK, slave.setFMUState, state)
            call(op[1], slave.doStep, H, H)
            assert slave.getFloat64([vrs["time"]]) == [H]  # the last successful time: the step's start
    call(ERROR if case.latched else DISCARD, slave.doStep, H, H)
    call(ERROR if case.latched else OK, slave.getFloat64, [vrs["carrier_speed"]])
    call(OK, slave.reset)
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    call(OK, slave.doStep, 0.0, H)
    call(OK, slave.reset)
    return checks


@pytest.fixture(scope="module", params=["plain", "intermediate"])
def fmi3_results(request, md3, unzipped3, vrs, diverging_state3) -> dict:
    """Every case in one FMI 3.0 instance, reset between cases (without and with an intermediateUpdate
    callback): {case: (checks, messages)}."""
    rec = Recorder()
    slave = open3(md3, unzipped3, rec, intermediate=(lambda *a: None) if request.param == "intermediate" else None)
    results = {}
    try:
        for name, case in CASES.items():
            first = len(rec.messages)
            checks = _fmi3_case(slave, vrs, case, diverging_state3)
            results[name] = (checks, rec.messages[first:])
        slave.terminate()
    finally:
        slave.freeInstance()
    return results


@pytest.mark.parametrize("case", sorted(CASES))
def test_fmi3_error_statuses_and_messages(fmi3_results, case):
    checks, messages = fmi3_results[case]
    for k, (got, expected) in enumerate(checks):
        assert got == expected, f"call {k}: status {got}, expected {expected}\n{messages}"
    _check_messages(CASES[case], messages)
    assert not any("fmi2" in m for _, m in messages), messages  # the glue's FMI 2.0 names are renamed


# -- states, reset, unsupported calls ----------------------------------------------------------------------
def test_state_get_set_serialize_round_trip_bit_for_bit(md3, unzipped3, vrs):
    out_vrs = [vrs[n] for n in OUTPUTS]
    slave = open3(md3, unzipped3)
    try:
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        t, h = 0.0, 1e-4
        for k in range(10):
            slave.setFloat64([vrs["arm_torque"]], [100.0 + 10.0 * k])
            slave.doStep(t, h)
            t += h
        state = slave.getFMUState()
        blob = slave.serializeFMUState(state)
        t0 = t

        def go(t):
            rows = []
            for k in range(10):
                slave.setFloat64([vrs["arm_torque"], vrs["motor_speed"]], [250.0 + 7.0 * k, 150.0 + k])
                slave.doStep(t, h)
                t += h
                rows.append(slave.getFloat64(out_vrs, N_OUT))
            return np.array(rows)

        first = go(t0)
        slave.setFMUState(state)
        again = go(t0)
        restored = slave.deserializeFMUState(blob)
        slave.setFMUState(restored)
        assert slave.serializeFMUState(slave.getFMUState()) == blob
        third = go(t0)
        assert np.array_equal(first, again) and np.array_equal(first, third)
        slave.freeFMUState(state)
        slave.freeFMUState(restored)
    finally:
        slave.freeInstance()


def test_reset_gives_a_fresh_instance_and_the_same_numbers(md3, unzipped3, vrs):
    slave = open3(md3, unzipped3)
    try:
        runs = []
        for _ in range(2):
            slave.enterInitializationMode(startTime=0.0)
            slave.exitInitializationMode()
            for k in range(5):
                slave.doStep(k * 1e-4, 1e-4)
            runs.append(slave.getFloat64([vrs["mesh_force"]], N_MESHES))
            slave.reset()
        assert runs[0] == runs[1] and len(runs[0]) == N_MESHES
    finally:
        slave.freeInstance()


def test_wrong_calls_answer_error_with_a_message(md3, unzipped3, vrs):
    from fmpy.fmi1 import FMICallException

    rec = Recorder()
    slave = open3(md3, unzipped3, rec)
    try:
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        for f, phrase in (
            (lambda: slave.getFloat64([vrs["mesh_force"]], 3), "nValues = 3, but the 1 valueReferences hold 12"),
            (lambda: slave.getFloat64([9999]), "valueReference 9999 does not exist"),
            (lambda: slave.getInt32([vrs["motor_speed"]]), "only Float64 variables"),
            (lambda: slave.getBoolean([vrs["motor_speed"]]), "only Float64 variables"),
            (lambda: slave.enterEventMode(), "no event mode"),
            (lambda: slave.getOutputDerivatives([vrs["carrier_speed"]], [1]), "maxOutputDerivativeOrder is 0"),
        ):
            with pytest.raises(FMICallException) as exc:
                f()
            assert exc.value.status == ERROR and phrase in rec.text(), rec.text()
        slave.doStep(0.0, 1e-4)  # none of the getters latched the error
        with pytest.raises(FMICallException):
            slave.setFloat64([vrs["mesh_force"]], [0.0] * N_MESHES)
        assert "mesh_force_reaction_sun_planet1 cannot be set" in rec.text()
        with pytest.raises(FMICallException):
            slave.doStep(1e-4, 1e-4)
        assert "fmi3DoStep refused: the instance is in the error state; call fmi3Reset" in rec.text()
        assert slave.getVersion() == "3.0"
    finally:
        slave.freeInstance()


def test_an_iso6336_torque_warns_once(md3, unzipped3, vrs):
    from b2b_planetary.rig.parameters import ISO6336_TORQUE_LIMIT

    rec = Recorder()
    slave = open3(md3, unzipped3, rec)
    try:
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        for k in range(3):
            slave.setFloat64([vrs["arm_torque"]], [ISO6336_TORQUE_LIMIT + 100.0])
            slave.doStep(k * 1e-4, 1e-4)
        warnings = [m for s, m in rec.messages if s == 1]
        assert len(warnings) == 1 and "ISO 6336" in warnings[0]
        assert math.isfinite(slave.getFloat64([vrs["carrier_speed"]])[0])
    finally:
        slave.freeInstance()


def test_all_platforms_fmi3_binaries_are_thin_and_self_contained(tmp_path):
    """--platforms all: x86_64-linux ELF, x86_64-windows PE32+, and the darwin universal build's two slices as thin
    Mach-O files in x86_64-darwin and aarch64-darwin; each needs only the system's C library."""
    from b2b_planetary.runtime.runtime_build import unexpected_libraries
    from build_fmu import build

    fmu = build(tmp_path / f"{MODEL}.fmu", tables="analytic", fmi_version=3, platforms="all")
    with zipfile.ZipFile(fmu) as z:
        bins = {n: z.read(n) for n in z.namelist() if n.startswith("binaries/")}
    assert sorted(bins) == [f"binaries/aarch64-darwin/{MODEL}.dylib", f"binaries/x86_64-darwin/{MODEL}.dylib",
                            f"binaries/x86_64-linux/{MODEL}.so", f"binaries/x86_64-windows/{MODEL}.dll"]
    elf, pe = bins[f"binaries/x86_64-linux/{MODEL}.so"], bins[f"binaries/x86_64-windows/{MODEL}.dll"]
    assert elf[:4] == b"\x7fELF" and struct.unpack_from("<H", elf, 18)[0] == 62
    off = struct.unpack_from("<I", pe, 0x3C)[0]
    assert pe[:2] == b"MZ" and struct.unpack_from("<H", pe, off + 4)[0] == 0x8664
    for tup, cpu in (("x86_64-darwin", 0x01000007), ("aarch64-darwin", 0x0100000C)):
        macho = bins[f"binaries/{tup}/{MODEL}.dylib"]
        assert struct.unpack_from("<Ii", macho, 0) == (0xFEEDFACF, cpu), tup
    for name, target in ((f"binaries/x86_64-linux/{MODEL}.so", "linux64"),
                         (f"binaries/x86_64-windows/{MODEL}.dll", "win64"),
                         (f"binaries/aarch64-darwin/{MODEL}.dylib", "darwin64")):
        path = tmp_path / Path(name).name
        path.write_bytes(bins[name])
        assert unexpected_libraries(target, path) == [], name
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu)) == []


def test_intermediate_updates_of_a_step_off_the_grid_come_at_the_grid_points(md3, unzipped3, vrs):
    """A communication step of 1.1e-4 s (5.5 internal steps of 2e-5 s): the callback comes at the run time's grid
    points inside each step and at its end (dense output, docs/runtime.md), the outputs there equal a run read
    at the internal step (grid points) and a run without the callback (communication points), within 1e-9 of
    each output's range, constant inputs."""
    dt, h, n = 2e-5, 1.1e-4, 4
    const = INPUTS["constant"]
    points, seen = _run(md3, unzipped3, vrs, h, n, dt, const, True)
    plain, _ = _run(md3, unzipped3, vrs, h, n, dt, const, False)
    fine, _ = _run(md3, unzipped3, vrs, dt, 22, dt, const, False)
    times = [t for t, _, _ in seen]
    grid = [(k + 1) * dt for k in range(22)]
    want = sorted(set(np.round(grid, 12)) | set(np.round([(k + 1) * h for k in range(n)], 12)))
    assert np.allclose(times, want, rtol=0, atol=1e-15), times
    span = np.ptp(np.array(fine), axis=0) + 1e-300
    assert np.max(np.abs(np.array(points) - np.array(plain)) / span) < 1e-9
    on_grid = [i for i, t in enumerate(times) if min(abs(t - g) for g in grid) < 1e-15]
    got = np.array([seen[i][1] for i in on_grid])
    ref = np.array([fine[int(round(times[i] / dt)) - 1] for i in on_grid])
    assert len(on_grid) == 22 and np.max(np.abs(got - ref) / span) < 1e-9

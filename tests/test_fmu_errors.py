"""Bad calls get real FMI statuses, in a plain C master and in fmpy: Error naming the culprit (latched:
every later call but reset/free/setFMUstate answers Error), Discard for a step the solver cannot make
(not latched: the state is the one before the step), and fmi2Reset gives a working instance.

One case table drives both masters. Each master runs every case in one instance, with fmi2Reset between
cases (the reset is itself checked: a step after it must succeed), so the cases also show that no error
survives a reset; each case keeps its own statuses and messages.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from fmu_fixtures import Recorder, open_slave
from native_masters import compile_c_master, parse_logs, run_c_master

from b2b_planetary import Solver
from build_fmu import shipped_mesh_law

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
NAMES = {"OK": OK, "Warning": WARNING, "Discard": DISCARD, "Error": ERROR, "Fatal": FATAL}
H = 1e-4
#: The arm-torque range the FMU quotes: what its (analytic, see build_once) mesh tables cover.
TQ_RANGE = "[{:g}, {:g}] N.m".format(*Solver(mesh_law=shipped_mesh_law("analytic")).arm_torque_range)


@dataclass
class Case:
    """``ops`` run after exit_init and one good step (``before_init`` between enter and exit init);
    each op: ("set", name, value) | ("step", t, h) | ("corrupt",) | ("diverge",), with its status."""

    ops: list[tuple]
    expected: list[str]  # texts the log must hold
    before_init: list[tuple] = field(default_factory=list)
    latched: bool = True  # an Error: later calls refused until reset


CASES = {
    "motor_speed_nan": Case([("set", "motor_speed", math.nan, ERROR)],
                            ["motor_speed = nan rad/s", "not a finite number", "[0, 523.598"]),
    "arm_torque_inf": Case([("set", "arm_torque", math.inf, ERROR)],
                           ["arm_torque = inf N.m", "not a finite number", TQ_RANGE]),
    "arm_torque_above_tables": Case([("set", "arm_torque", 20000.0, ERROR)],
                                    ["arm_torque = 20000.0 N.m", f"outside the allowed range {TQ_RANGE}",
                                     "mesh tables"]),
    "arm_torque_negative": Case([("set", "arm_torque", -5.0, ERROR)],
                                ["arm_torque = -5.0 N.m", f"outside the allowed range {TQ_RANGE}"]),
    "motor_speed_above_range": Case([("set", "motor_speed", 600.0, ERROR)],
                                    ["motor_speed = 600.0 rad/s", "outside the allowed range [0, 523.598"]),
    "step_size_zero": Case([("step", H, 0.0, ERROR)], ["h = 0.0 s", "must be finite and > 0"]),
    "step_size_negative": Case([("step", H, -H, ERROR)], ["h = -0.0001 s", "must be finite and > 0"]),
    "step_from_another_time": Case([("step", 0.5, H, ERROR)], ["currentCommunicationPoint = 0.5 s", "does not match"]),
    "fixed_parameter_after_init": Case([("set", "rayleigh_mass", 1.0, ERROR)],
                                       ["rayleigh_mass", "fixed and cannot change after initialization"]),
    "parameter_out_of_range": Case([], ["internal_step = 0.0 s", "outside the allowed range [1e-08, 0.001] s"],
                                   before_init=[("set", "internal_step", 0.0, ERROR)]),
    "corrupt_serialized_state": Case([("corrupt", ERROR)], ["serialized FMU state checksum mismatch", "corrupt"]),
    "diverging_state": Case([("diverge", DISCARD)], ["solver failed", "did not converge", "coordinate", "t = "],
                            latched=False),
}


@pytest.fixture(scope="module")
def diverging_state(fmu, tmp_path_factory) -> Path:
    """A serialized state at t = H whose velocities are absurd (the solver cannot step it).

    The run time's serialized state (fmu_src/runtime/fmi2/fmi2_cs.c) ends with the model's part, whose last
    doubles are the solver state (b2b_fmu.c), then the FNV-1a checksum of every byte before it."""
    from b2b_planetary.models import model
    from b2b_planetary.runtime import newmark

    slave, vrs = open_slave(fmu)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        raw = bytearray(slave.serializeFMUstate(slave.getFMUstate()))
    finally:
        slave.terminate()
        slave.freeInstance()
    n_state = newmark.STATE_SIZE
    body = raw[:-8]
    state = list(struct.unpack_from(f"<{n_state}d", body, len(body) - 8 * n_state))
    for i in range(newmark.I_V, newmark.I_V + 12):
        state[i] = 0.0 if i == newmark.I_V + model.MOTOR_DOF else 1e305  # the motor DOF stays prescribed
    struct.pack_into(f"<{n_state}d", body, len(body) - 8 * n_state, *state)
    h = 0xCBF29CE484222325
    for byte in body:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    path = tmp_path_factory.mktemp("diverging") / "diverging.bin"
    path.write_bytes(bytes(body) + struct.pack("<Q", h))
    return path


# -- the C master ---------------------------------------------------------------------------------
def _c_script(name: str, case: Case, vrs: dict, work: Path, diverging: Path) -> tuple[str, list[int | None]]:
    """The script of one case on the shared instance (left reset for the next case) and the status expected
    of each line (None: not checked)."""
    lines: list[tuple[str, int | None]] = [("setup 0 none", OK), ("enter_init", OK)]
    for _, vname, value, status in case.before_init:
        lines.append((f"set {vrs[vname]} {value!r}", status))
    first_ok = not case.before_init
    lines += [("exit_init", OK if first_ok else ERROR), (f"step 0 {H!r}", OK if first_ok else ERROR)]
    for op in case.ops:
        if op[0] == "set":
            lines.append((f"set {vrs[op[1]]} {op[2]!r}", op[3]))
        elif op[0] == "step":
            lines.append((f"step {op[1]!r} {op[2]!r}", op[3]))
        elif op[0] == "corrupt":
            blob, bad = work / f"{name}.bin", work / f"{name}.bad"
            lines += [("getstate 0", OK), (f"serialize 0 {blob}", OK), (f"corrupt {blob} {bad} 600", OK),
                      (f"deserialize {bad} 1", op[1])]
        elif op[0] == "diverge":
            lines += [(f"deserialize {diverging} 1", OK), ("setstate 1", OK), (f"step {H!r} {H!r}", op[1]),
                      ("status_real last_time", OK)]
    after = ERROR if case.latched else DISCARD
    lines += [(f"step {H!r} {H!r}", after), (f"get {vrs['carrier_speed']}", ERROR if case.latched else OK),
              ("reset", OK), ("setup 0 none", OK), ("enter_init", OK), ("exit_init", OK), (f"step 0 {H!r}", OK),
              ("reset", OK)]
    return "\n".join(line for line, _ in lines), [s for _, s in lines]


@pytest.fixture(scope="module")
def c_master_results(unzipped, description, diverging_state, tmp_path_factory) -> dict:
    """Every case in one C process and one instance, reset between cases: {case: (statuses, expected, logs,
    output)}; "end" holds the final terminate and free."""
    master = compile_c_master(tmp_path_factory.mktemp("c_master"))
    work = tmp_path_factory.mktemp("c_master_work")
    scripts, expected = ["instantiate errors 1"], {"end": [OK, None]}
    for name, case in CASES.items():
        script, want = _c_script(name, case, description["vrs"], work, diverging_state)
        scripts.append(f"echo CASE {name}\n{script}")
        expected[name] = want
    scripts.append("echo CASE end\nterminate\nfree")
    proc = run_c_master(master, unzipped, "BackToBackPlanetary", description["guid"], "\n".join(scripts))
    assert proc.returncode == 0, f"the C master exited {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    results, current, statuses, logs, text = {}, None, [], [], []

    def close() -> None:
        if current is not None:
            results[current] = (statuses, expected[current], logs, "\n".join(text))

    for line in proc.stdout.splitlines():
        if line.startswith("echo -> OK CASE "):
            close()
            current, statuses, logs, text = line.split()[-1], [], [], []
            continue
        text.append(line)
        if line.startswith("LOG "):
            logs.extend(parse_logs(line))
        elif " -> " in line:
            statuses.append(line.split(" -> ")[1].split()[0])
    close()
    assert set(results) == {*CASES, "end"}, proc.stdout[-3000:]
    return results


def test_c_master_ends_the_shared_instance(c_master_results):
    statuses, expected, _, output = c_master_results["end"]
    assert [NAMES.get(s, s) for s in statuses][:1] == expected[:1], output


@pytest.mark.parametrize("case", sorted(CASES))
def test_c_master_statuses(c_master_results, case):
    statuses, expected, logs, output = c_master_results[case]
    got = [NAMES.get(s, s) for s in statuses]
    assert len(got) == len(expected), output
    for k, (g, e) in enumerate(zip(got, expected, strict=True)):
        assert e is None or g == e, f"line {k}: status {g}, expected {e}\n{output}"
    _check_messages(CASES[case], [(NAMES[s], m) for s, _, m in logs])


# -- fmpy -----------------------------------------------------------------------------------------
def _fmpy_case(slave, vrs: dict, case: Case, diverging: Path) -> list[tuple[int, int]]:
    """Run one case with fmpy on the shared ``slave`` (left reset for the next case); (status, expected)
    per checked call."""
    from fmpy.fmi1 import FMICallException

    checks: list[tuple[int, int]] = []

    def call(expected: int, f, *args, **kwargs):
        try:
            out = f(*args, **kwargs)
            checks.append((OK, expected))
            return out
        except FMICallException as exc:
            checks.append((exc.status, expected))

    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    for _, vname, value, status in case.before_init:
        call(status, slave.setReal, [vrs[vname]], [value])
    first_ok = not case.before_init
    call(OK if first_ok else ERROR, slave.exitInitializationMode)
    call(OK if first_ok else ERROR, slave.doStep, currentCommunicationPoint=0.0, communicationStepSize=H)
    for op in case.ops:
        if op[0] == "set":
            call(op[3], slave.setReal, [vrs[op[1]]], [op[2]])
        elif op[0] == "step":
            call(op[3], slave.doStep, currentCommunicationPoint=op[1], communicationStepSize=op[2])
        elif op[0] == "corrupt":
            blob = bytearray(slave.serializeFMUstate(slave.getFMUstate()))
            blob[600] ^= 0xFF
            call(op[1], slave.deSerializeFMUstate, bytes(blob))
        elif op[0] == "diverge":
            state = call(OK, slave.deSerializeFMUstate, diverging.read_bytes())
            call(OK, slave.setFMUstate, state)
            call(op[1], slave.doStep, currentCommunicationPoint=H, communicationStepSize=H)
            assert slave.getRealStatus(2) == H  # fmi2LastSuccessfulTime: the step start
    call(ERROR if case.latched else DISCARD, slave.doStep, currentCommunicationPoint=H, communicationStepSize=H)
    call(ERROR if case.latched else OK, slave.getReal, [vrs["carrier_speed"]])
    call(OK, slave.reset)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    call(OK, slave.doStep, currentCommunicationPoint=0.0, communicationStepSize=H)
    call(OK, slave.reset)
    return checks


@pytest.fixture(scope="module")
def fmpy_results(fmu, diverging_state) -> dict:
    """Every case in one fmpy instance, reset between cases: {case: (checks, its log messages)}."""
    from fmpy import extract

    rec = Recorder()
    slave, vrs = open_slave(fmu, extract(str(fmu)), recorder=rec)
    results = {}
    try:
        for name, case in CASES.items():
            first = len(rec.messages)
            checks = _fmpy_case(slave, vrs, case, diverging_state)
            results[name] = (checks, rec.messages[first:])
        slave.terminate()
    finally:
        slave.freeInstance()
    return results


@pytest.mark.parametrize("case", sorted(CASES))
def test_fmpy_statuses(fmpy_results, case):
    checks, messages = fmpy_results[case]
    for k, (got, expected) in enumerate(checks):
        assert got == expected, f"call {k}: status {got}, expected {expected}\n{messages}"
    _check_messages(CASES[case], messages)


def _check_messages(case: Case, messages: list[tuple[int, str]]) -> None:
    bad = DISCARD if not case.latched else ERROR
    text = "\n".join(m for s, m in messages if s == bad)
    for expected in case.expected:
        assert expected in text, f"{expected!r} not in the status-{bad} messages:\n{text}"
    assert all(s != FATAL for s, _ in messages), "no message may be fatal"
    if case.latched:  # the latched error refuses later calls and says why
        assert "refused" in "\n".join(m for _, m in messages), messages


def test_iso6336_torque_warns_once_and_the_flag_is_part_of_the_state(fmu):
    from b2b_planetary.rig.parameters import ISO6336_TORQUE_LIMIT

    rec = Recorder()
    slave, vrs = open_slave(fmu, recorder=rec)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        t, h = 0.0, 1e-4
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        saved = slave.getFMUstate()  # before any warning
        for torque in (ISO6336_TORQUE_LIMIT + 100.0, ISO6336_TORQUE_LIMIT + 200.0, 500.0, ISO6336_TORQUE_LIMIT + 300.0):
            slave.setReal([vrs["arm_torque"]], [torque])
            slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)  # status OK (raises otherwise)
            t += h
        warnings = [m for s, m in rec.messages if s == WARNING]
        assert len(warnings) == 1, rec.messages
        assert "arm_torque = 1200.0 N.m" in warnings[0] and "ISO 6336" in warnings[0] and "1100" in warnings[0]
        assert not [m for s, m in rec.messages if s >= DISCARD]
        warned = slave.getFMUstate()
        # Restoring the state from before the warning re-arms it; restoring after keeps it quiet.
        slave.setFMUstate(saved)
        slave.setReal([vrs["arm_torque"]], [ISO6336_TORQUE_LIMIT + 50.0])
        slave.doStep(currentCommunicationPoint=h, communicationStepSize=h)
        assert len([m for s, m in rec.messages if s == WARNING]) == 2
        slave.setFMUstate(warned)
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        assert len([m for s, m in rec.messages if s == WARNING]) == 2
        out = slave.getReal([vrs["carrier_speed"]])
        assert math.isfinite(out[0]) and np.isfinite(out[0])
    finally:
        slave.terminate()
        slave.freeInstance()


def test_a_step_beyond_the_internal_step_bound_is_refused_not_run(fmu):
    """fmi2DoStep's work is bounded: h needing more than B2B_MAX_INTERNAL_STEPS internal steps is an Error that
    names h and the allowed range (a finite but huge h would otherwise run for days); the largest allowed h runs."""
    from fmpy.fmi1 import FMICallException

    from b2b_planetary.solvers.solver import DEFAULT_DT, MAX_INTERNAL_STEPS

    rec = Recorder()
    slave, vrs = open_slave(fmu, recorder=rec)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        with pytest.raises(FMICallException):
            slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e6)
        errors = [m for s, m in rec.messages if s == ERROR]
        assert errors and f"needs more than {MAX_INTERNAL_STEPS} internal steps" in errors[0], rec.messages
        assert f"allowed range (0, {DEFAULT_DT * MAX_INTERNAL_STEPS!r}] s" in errors[0], errors[0]
        slave.reset()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-4)  # OK after the reset
    finally:
        slave.terminate()
        slave.freeInstance()


def test_the_library_refuses_a_step_beyond_the_internal_step_bound():
    from b2b_planetary import AnalyticMeshLaw

    s = Solver(mesh_law=AnalyticMeshLaw())
    state = s.initial_state(150.0, 100.0)
    before = state.copy()
    with pytest.raises(ValueError, match="internal steps"):
        s.step(state, 150.0, 100.0, 1e6, np.zeros(len(s.output_names)))
    assert np.array_equal(state, before)

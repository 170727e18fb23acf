"""The companion FMUs alone in fmpy: the motor against its closed-form responses, the profile against the
harness's variable-load scenario, and bad values answered with fmi2Error (latched), never a crash."""

from __future__ import annotations

import ctypes
import math
import zipfile

import numpy as np
import pytest
from fmu_fixtures import Recorder, open_slave
from system_fixtures import system_once

H = 1e-4


@pytest.fixture(scope="session")
def companions(tmp_path_factory):
    ssp = system_once(tmp_path_factory)
    target = tmp_path_factory.mktemp("companions")
    with zipfile.ZipFile(ssp) as z:
        z.extract("resources/SpeedControlledMotor.fmu", target)
        z.extract("resources/ArmLoadProfile.fmu", target)
    return {"motor": target / "resources" / "SpeedControlledMotor.fmu",
            "load": target / "resources" / "ArmLoadProfile.fmu"}


def _start(slave, vrs, values: dict[str, float]) -> None:
    slave.setupExperiment(startTime=0.0)
    slave.setReal([vrs[k] for k in values], list(values.values()))
    slave.enterInitializationMode()
    slave.exitInitializationMode()


def test_motor_follows_its_closed_form_responses(companions):
    """Double-pole PI (kp = 2J/tau, ki = J/tau^2) on the rotor alone: a set-point step of dw gives
    dw·(1 − (1 − t/tau)·e^(−t/tau)); then a load step dT adds −dT/J·t·e^(−t/tau). The FMU's step is exact."""
    j, tau, w0, dw, d_t = 0.02, 0.01, 150.0, 5.0, 3.0
    slave, vrs = open_slave(companions["motor"], instance="motor")
    try:
        _start(slave, vrs, {"rotor_inertia": j, "speed_gain": 2 * j / tau, "integral_gain": j / tau**2,
                            "speed_setpoint": w0, "load_torque": 0.0})
        out = [vrs[n] for n in ("shaft_speed", "electromagnetic_torque", "armature_current", "electrical_power")]
        w, t_em, i, p = slave.getReal(out)
        assert (w, t_em) == (w0, 0.0)  # starts in equilibrium
        speeds, torques = [], []
        n = 600
        for k in range(n):
            slave.setReal([vrs["speed_setpoint"], vrs["load_torque"]], [w0 + dw, d_t if k >= 300 else 0.0])
            slave.doStep(k * H, H)
            w, t_em, i, p = slave.getReal(out)
            speeds.append(w)
            torques.append(t_em)
        t = np.arange(1, n + 1) * H
        expect = w0 + dw * (1 - (1 - t / tau) * np.exp(-t / tau))
        after = t > 300 * H
        ts = t[after] - 300 * H
        expect[after] -= d_t / j * ts * np.exp(-ts / tau)
        assert np.max(np.abs(np.array(speeds) - expect)) < 1e-9 * w0
        # electrical side: P = T·w + R·i², i = T/k_t (defaults k_t = 2.4, R = 0.5)
        assert i == pytest.approx(t_em / 2.4, rel=1e-12)
        assert p == pytest.approx(t_em * w + 0.5 * i * i, rel=1e-12)
        assert slave.getReal([vrs["shaft_power"]])[0] == pytest.approx(d_t * w, rel=1e-12)
    finally:
        slave.terminate()
        slave.freeInstance()


def test_motor_refuses_bad_values_and_discards_steps(companions):
    rec = Recorder()
    slave, vrs = open_slave(companions["motor"], instance="motor", recorder=rec)
    try:
        _start(slave, vrs, {})
        set_real = slave.dll.fmi2SetReal  # raw: the status, not fmpy's exception
        vr, val = (ctypes.c_uint * 1)(vrs["load_torque"]), (ctypes.c_double * 1)(math.nan)
        assert set_real(slave.component, vr, 1, val) == 3  # fmi2Error
        assert "load_torque = nan N.m is not a finite number" in rec.text()
        assert slave.dll.fmi2DoStep(slave.component, 0.0, H, 1) == 3  # latched
        assert "error state" in rec.text()
        val[0] = 1.0
        assert set_real(slave.component, vr, 1, val) == 3  # a good value is refused too, while latched
    finally:
        slave.freeInstance()
    slave, vrs = open_slave(companions["motor"], instance="motor2", recorder=rec)
    try:
        _start(slave, vrs, {})
        vr, val = (ctypes.c_uint * 1)(vrs["rotor_inertia"]), (ctypes.c_double * 1)(1.0)
        assert slave.dll.fmi2SetReal(slave.component, vr, 1, val) == 3  # a parameter after initialization
        assert "parameter rotor_inertia is fixed after initialization" in rec.text()
        slave2, vrs2 = open_slave(companions["motor"], instance="motor3", recorder=rec)
        slave2.setupExperiment(startTime=0.0)
        vr, val = (ctypes.c_uint * 1)(vrs2["speed_gain"]), (ctypes.c_double * 1)(-1.0)
        assert slave2.dll.fmi2SetReal(slave2.component, vr, 1, val) == 3
        assert "speed_gain = -1.0 N.m.s/rad is outside the allowed range [1e-06, 1000000] N.m.s/rad" in rec.text()
        slave2.freeInstance()
    finally:
        slave.freeInstance()


def test_profile_reproduces_the_variable_load_scenario(companions):
    """Breakpoints (0, 100), (2.5, 750), (5, 100) N·m give the rows of harness/scenarios/variable-load.toml
    (the raised cosine that scenario chose), within its 0.1 N·m rounding."""
    import tomllib

    from harness.scenario import bundled_scenarios

    rows = np.array(tomllib.loads(bundled_scenarios()["variable-load"].read_text())["torque"]["table"])
    slave, vrs = open_slave(companions["load"], instance="load")
    try:
        _start(slave, vrs, {"time_1": 0.0, "torque_1": 100.0, "time_2": 2.5, "torque_2": 750.0,
                            "time_3": 5.0, "torque_3": 100.0, "time_4": 5.0, "torque_4": 100.0})
        assert slave.getReal([vrs["arm_torque"]])[0] == 100.0
        h = 0.125
        got = [100.0]
        for k in range(int(round(5.0 / h))):
            slave.doStep(k * h, h)
            got.append(slave.getReal([vrs["arm_torque"]])[0])
        assert np.max(np.abs(np.array(got) - rows[:, 1])) <= 0.051
    finally:
        slave.terminate()
        slave.freeInstance()


def test_profile_refuses_decreasing_breakpoints(companions):
    rec = Recorder()
    slave, vrs = open_slave(companions["load"], instance="load", recorder=rec)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.setReal([vrs["time_2"], vrs["time_3"]], [0.5, 0.4])
        assert slave.dll.fmi2EnterInitializationMode(slave.component) == 3  # the outputs cannot be computed
        assert "breakpoint time_3 = 0.4 s is before time_2 = 0.5 s" in rec.text()
        assert slave.dll.fmi2DoStep(slave.component, 0.0, H, 1) == 3
    finally:
        slave.freeInstance()


def test_companions_ship_the_gearbox_description_decoration(companions):
    """One model-description decoration for every FMU of the project: each companion ships the gearbox's
    ``b2b_fmu_description.py`` byte for byte, and its description carries what that module writes."""
    from fmu_fixtures import ROOT

    shared = (ROOT / "fmu_src" / "b2b_fmu_description.py").read_bytes()
    for fmu in companions.values():
        with zipfile.ZipFile(fmu) as z:
            assert z.read("resources/b2b_fmu_description.py") == shared, fmu.name
            xml = z.read("modelDescription.xml").decode()
        assert "<UnitDefinitions>" in xml and "<InitialUnknowns>" in xml and 'dependencies=""' in xml, fmu.name

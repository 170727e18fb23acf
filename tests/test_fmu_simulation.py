"""The FMU runs: against the library, across masters (fmpy, libcosim), state, reset, instances."""

from __future__ import annotations

import numpy as np
import pytest
from fmu_fixtures import (
    build_once,
    input_table,
    library_solver_with_fmu_table,
    open_slave,
    speed_ramp,
    torque_ramp,
)

H = 1e-4
T_END = 0.03


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    return build_once(tmp_path_factory, "analytic")


@pytest.fixture(scope="session")
def solver(fmu):
    return library_solver_with_fmu_table(fmu)


@pytest.fixture(scope="session")
def output_names(solver):
    return list(solver.output_names)


@pytest.fixture(scope="session")
def fmpy_result(fmu, output_names):
    from fmpy import simulate_fmu

    return simulate_fmu(
        str(fmu), stop_time=T_END, step_size=H, output_interval=H, input=input_table(T_END, H), output=output_names
    )


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def test_fmpy_matches_library_simulate(fmpy_result, solver, output_names):
    from b2b_planetary.solvers.solver import simulate

    lib = simulate(T_END, speed_ramp, torque_ramp, H, solver=solver)
    assert np.allclose(fmpy_result["time"], lib["time"], rtol=0, atol=1e-12)
    for name in output_names:
        err = _rel_err(fmpy_result[name], lib[name])
        assert err <= 1e-9, f"{name}: relative difference {err:.3g}"
    # The ramps really act (not a constant-input comparison in disguise).
    assert lib["carrier_speed"][-1] > lib["carrier_speed"][0] * 1.01


def test_reruns_are_identical(fmu, fmpy_result, output_names):
    from fmpy import simulate_fmu

    again = simulate_fmu(
        str(fmu), stop_time=T_END, step_size=H, output_interval=H, input=input_table(T_END, H), output=output_names
    )
    for name in output_names:
        assert np.array_equal(again[name], fmpy_result[name]), name


def _init(slave, vrs, speed: float, torque: float) -> None:
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([vrs["motor_speed"], vrs["arm_torque"]], [speed, torque])
    slave.exitInitializationMode()


def _steps(slave, vrs, out_vrs, t0: float, steps, speed=speed_ramp, torque=torque_ramp):
    """Step through ``steps`` (sizes, s) setting the ramps at each step start; return (t_end, outputs)."""
    t = t0
    rows = []
    for h in steps:
        slave.setReal([vrs["motor_speed"], vrs["arm_torque"]], [float(speed(t)), float(torque(t))])
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t = t + h
        rows.append(slave.getReal(out_vrs))
    return t, np.array(rows)


def test_variable_communication_step(fmu, solver, output_names):
    """Irregular steps: the FMU reproduces the library's advance() over the same intervals exactly."""
    steps = [1e-4, 3.7e-5, 2.5e-4, 1e-5, 1.3e-4, 7e-6, 4.1e-4, 1e-4] * 3
    slave, vrs = open_slave(fmu)
    out_vrs = [vrs[n] for n in output_names]
    try:
        _init(slave, vrs, float(speed_ramp(0.0)), float(torque_ramp(0.0)))
        _, fmu_rows = _steps(slave, vrs, out_vrs, 0.0, steps)
    finally:
        slave.terminate()
        slave.freeInstance()
    state = solver.initial_state(float(speed_ramp(0.0)), float(torque_ramp(0.0)))
    t = 0.0
    out = np.zeros(len(output_names))
    for k, h in enumerate(steps):
        state = solver.advance(state, (float(speed_ramp(t)), float(torque_ramp(t))), t, t + h)
        t = t + h
        solver.output_array(state, out)
        assert np.array_equal(fmu_rows[k], out), f"step {k} (h = {h})"


def test_state_save_restore_and_serialize_bit_exact(fmu, output_names):
    from fmpy import extract

    unzip = extract(str(fmu))
    a, vrs = open_slave(fmu, unzip, "a")
    b, _ = open_slave(fmu, unzip, "b")
    out_vrs = [vrs[n] for n in output_names]
    try:
        _init(a, vrs, float(speed_ramp(0.0)), float(torque_ramp(0.0)))
        t, _ = _steps(a, vrs, out_vrs, 0.0, [H] * 50)
        saved = a.getFMUstate()
        blob = a.serializeFMUstate(saved)
        t_end, first = _steps(a, vrs, out_vrs, t, [H] * 50)
        # Restore in the same instance.
        a.setFMUstate(saved)
        _, again = _steps(a, vrs, out_vrs, t, [H] * 50)
        assert np.array_equal(first, again)
        # Deserialize into another instance that was initialised differently.
        _init(b, vrs, 300.0, 700.0)
        b.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)
        restored = b.deSerializeFMUstate(blob)
        b.setFMUstate(restored)
        _, other = _steps(b, vrs, out_vrs, t, [H] * 50)
        assert np.array_equal(first, other)
        # The restored state carries the previous inputs too: same outputs without re-setting them.
        b.setFMUstate(restored)
        b.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        a.setFMUstate(saved)
        a.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        assert b.getReal(out_vrs) == a.getReal(out_vrs)
        a.freeFMUstate(saved)
        b.freeFMUstate(restored)
    finally:
        for s in (a, b):
            s.terminate()
        a.freeInstance()
        b.freeInstance()


def test_reset_returns_to_the_initial_state(fmu, output_names):
    slave, vrs = open_slave(fmu)
    out_vrs = [vrs[n] for n in output_names]
    try:
        _init(slave, vrs, float(speed_ramp(0.0)), float(torque_ramp(0.0)))
        _, first = _steps(slave, vrs, out_vrs, 0.0, [H] * 40)
        from fmpy.fmi1 import FMICallException

        with pytest.raises(FMICallException) as err:  # a fixed parameter after init: an error, latched
            slave.setReal([vrs["rayleigh_mass"]], [1.0])
        assert err.value.status == 3
        slave.reset()
        # Start values are back (inputs, parameters) and the instance runs as new.
        assert slave.getReal([vrs["arm_torque"], vrs["rayleigh_mass"]]) == [100.0, 5e-4]
        _init(slave, vrs, float(speed_ramp(0.0)), float(torque_ramp(0.0)))
        _, second = _steps(slave, vrs, out_vrs, 0.0, [H] * 40)
        assert np.array_equal(first, second)
    finally:
        slave.terminate()
        slave.freeInstance()


def test_instances_are_independent(fmu, solver, output_names):
    from fmpy import extract

    unzip = extract(str(fmu))
    a, vrs = open_slave(fmu, unzip, "a")
    b, _ = open_slave(fmu, extract(str(fmu)), "b")  # another extraction: another copy of the binary
    c, _ = open_slave(fmu, unzip, "c")
    out_vrs = [vrs[n] for n in output_names]

    def speed_b(t):
        return 120.0 + 0.0 * np.asarray(t)

    def torque_b(t):
        return 600.0 - 2000.0 * np.asarray(t)

    try:
        _init(a, vrs, float(speed_ramp(0.0)), float(torque_ramp(0.0)))
        _init(b, vrs, 120.0, 600.0)
        _init(c, vrs, float(speed_ramp(0.0)), float(torque_ramp(0.0)))
        rows_a, rows_b, rows_c = [], [], []
        t = 0.0
        for _ in range(60):  # interleaved stepping
            t_next, ra = _steps(a, vrs, out_vrs, t, [H])
            _, rb = _steps(b, vrs, out_vrs, t, [H], speed_b, torque_b)
            _, rc = _steps(c, vrs, out_vrs, t, [H])
            rows_a.append(ra[0])
            rows_b.append(rb[0])
            rows_c.append(rc[0])
            t = t_next
    finally:
        for s in (a, b, c):
            s.terminate()
            s.freeInstance()
    for speed, torque, rows in ((speed_ramp, torque_ramp, rows_a), (speed_b, torque_b, rows_b)):
        state = solver.initial_state(float(speed(0.0)), float(torque(0.0)))
        out = np.zeros(len(output_names))
        tt = 0.0
        for k in range(60):
            state = solver.advance(state, (float(speed(tt)), float(torque(tt))), tt, tt + H)
            tt = tt + H
            solver.output_array(state, out)
            assert np.array_equal(rows[k], out), k
    assert np.array_equal(np.array(rows_a), np.array(rows_c))


def test_libcosim_matches_fmpy(fmu, fmpy_result, output_names):
    """OSP libcosim runs the FMU on the same grid with the same input samples: same outputs."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    n = int(round(T_END / H))
    ex = CosimExecution.from_step_size(int(round(H * 1e9)))  # ns
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="b2b"))
    vrs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    override = CosimManipulator.create_override()
    ex.add_manipulator(override)
    ex.real_initial_value(idx, vrs["motor_speed"], float(speed_ramp(0.0)))
    ex.real_initial_value(idx, vrs["arm_torque"], float(torque_ramp(0.0)))
    out_vrs = [vrs[name] for name in output_names]
    rows = []
    for k in range(n):
        t = k * H  # the value set before the step from t is reached at t + H
        assert override.slave_real_values(
            idx, [vrs["motor_speed"], vrs["arm_torque"]], [float(speed_ramp(t)), float(torque_ramp(t))]
        )
        assert ex.step(1)
        rows.append(observer.last_real_values(idx, out_vrs))
    rows = np.array(rows)
    worst = 0.0
    for j, name in enumerate(output_names):
        err = _rel_err(rows[:, j], fmpy_result[name][1:])
        worst = max(worst, err)
        assert err <= 1e-9, f"{name}: libcosim vs fmpy relative difference {err:.3g}"
    print(f"libcosim vs fmpy: worst relative difference {worst:.3g}")


def test_parameters_reach_the_solver(fmu, solver, output_names):
    """Every FMU parameter changes the run exactly as the same Rig/dt change does in the library."""
    from dataclasses import replace

    from fmpy import simulate_fmu

    from b2b_planetary import DEFAULT_RIG, SensorParams, Solver, simulate

    params = {
        "internal_step": 1e-5,
        "rayleigh_stiffness": 1e-4,
        "rayleigh_mass": 2e-3,
        "sensor_angle": 0.3,
        "sensor_window_width": 1.5,
        "sensor_effective_mass": 2.0,
    }
    t_end = 0.01
    res = simulate_fmu(
        str(fmu),
        stop_time=t_end,
        step_size=H,
        output_interval=H,
        input=input_table(t_end, H),
        output=output_names,
        start_values=params,
    )
    rig = replace(
        DEFAULT_RIG,
        rayleigh_stiffness=1e-4,
        rayleigh_mass=2e-3,
        sensor=SensorParams(angle=0.3, window_width=1.5, effective_mass=2.0),
    )
    lib = simulate(t_end, speed_ramp, torque_ramp, H, solver=Solver(rig=rig, mesh_law=solver.mesh_law, dt=1e-5))
    default = simulate(t_end, speed_ramp, torque_ramp, H, solver=solver)
    for name in output_names:
        assert _rel_err(res[name], lib[name]) <= 1e-9, name
    for name in ("test_ring_accel", "motor_torque"):
        assert _rel_err(default[name], lib[name]) > 1e-6, name  # the parameters do matter

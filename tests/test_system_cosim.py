"""The coupled system in two masters and its physics: libcosim == fmpy, the stiff controller against the ideal
speed source, the weak one against the analytic closed loop with the gearbox's reflected inertia, power
recirculation, and the co-simulation step study."""

from __future__ import annotations

import numpy as np
import pytest
from system_fixtures import system_once

from harness.system import job as sysjob
from harness.system import physics as phys
from harness.system.cosim_masters import run_fmpy, run_libcosim

H = 1e-4
STEP = {"time": 0.05, "rise": 0.01, "before": 100.0, "after": 500.0}  # the arm-load step, early (short runs)


@pytest.fixture(scope="session")
def ssp(tmp_path_factory):
    return system_once(tmp_path_factory)


@pytest.fixture(scope="session")
def j_refl():
    return phys.reflected_inertia()


def test_reflected_inertia_is_the_rigid_mode_energy(j_refl):
    """Independent route: the rigid-body rotation from the tooth counts (rings still), inertia by inertia; the
    planets' centres orbit with the carrier at the centre distance a (their orbital inertia N·m_p·a²)."""
    from b2b_planetary import DEFAULT_RIG as r
    from b2b_planetary.geometry.gear_geometry import set_geometry

    carrier_per_sun = r.teeth_sun / (r.teeth_sun + r.teeth_ring)
    # a planet rolls on the still ring: it turns -Z_r/Z_p relative to the carrier
    planet_per_sun = carrier_per_sun * (1 - r.teeth_ring / r.teeth_planet)
    planets = r.n_planets * r.inertia_planet * planet_per_sun**2
    orbital = r.n_planets * r.mass_planet * set_geometry(r).centre_distance ** 2
    per_set = r.inertia_sun + (r.inertia_carrier + orbital) * carrier_per_sun**2 + planets
    assert j_refl == pytest.approx(2 * per_set, rel=1e-9)  # two sets, the same rotation in both


def test_libcosim_and_fmpy_give_the_same_coupled_result(ssp):
    over = sysjob.case_overrides(sysjob.TAUS["nominal"], load_step=STEP)
    a = run_libcosim(ssp, 0.08, H, sysjob.RECORD, over)
    b = run_fmpy(ssp, 0.08, H, sysjob.RECORD, over)
    worst = max(sysjob._relative_difference(a, b).values())
    print(f"libcosim vs fmpy: largest relative difference {worst:.3g}")
    assert worst <= 1e-9
    w = b["motor.shaft_speed"]
    assert np.ptp(w) > 1e-3 and np.ptp(b["load.arm_torque"]) == pytest.approx(400.0)  # really coupled, really loaded


def _setpoint_ramp(t: float) -> float:
    """The set-point (rad/s): +50 rpm over 20 ms from 0.12 s, after the arm-load step (the test's speed change)."""
    return sysjob.SPEED + RAMP["size"] * min(max((t - RAMP["time"]) / RAMP["rise"], 0.0), 1.0)


RAMP = {"time": 0.12, "rise": 0.02, "size": 50.0 * np.pi / 30.0}  # s, s, rad/s


def test_stiff_controller_matches_the_ideal_speed_source(ssp):
    """Stated tolerance, one that separates the controllers: with the arm-load step (0.05 s) and a set-point
    ramp of +50 rpm in 20 ms (0.12 s), the test-ring acceleration of the stiff case (tau = 1 ms) stays within
    5 % of its peak of the gearbox driven at the ideal speed (the set-point itself), and the weak controller
    (50 ms) is more than 5 % off (measured: ~1.7 % and ~92 %; the nominal 10 ms ~37 %); a speed source only
    0.1 % off is 5 times further off than the stiff one (the measure sees the speed). The motor's shaft
    speed says the same: the stiff one within 5 % of the ramp's size of the set-point, the weak one not. The
    arm-load step alone would not separate them (both ~0.3 %): the arm torque circulates in the loop and
    never loads the motor, so only a change of the set-point asks anything of the controller."""
    dur, settle = 0.3, 0.1
    runs = {name: run_fmpy(ssp, dur, H, sysjob.RECORD, sysjob.case_overrides(sysjob.TAUS[name], load_step=STEP),
                           {"motor.speed_setpoint": _setpoint_ramp})
            for name in ("stiff", "weak")}
    overrides = sysjob.case_overrides(sysjob.TAUS["stiff"], load_step=STEP)
    ideal = run_fmpy(ssp, dur, H, sysjob.RECORD, overrides, {"gearbox.motor_speed": _setpoint_ramp})
    runs["0.1% off"] = run_fmpy(ssp, dur, H, sysjob.RECORD, overrides,
                                {"gearbox.motor_speed": lambda t: 1.001 * _setpoint_ramp(t)})
    sel = ideal["time"] > settle
    a_ideal = ideal["gearbox.test_ring_accel"][sel]
    w_set = np.array([_setpoint_ramp(t) for t in ideal["time"][sel]])
    dev = {n: float(np.max(np.abs(r["gearbox.test_ring_accel"][sel] - a_ideal)) / np.max(np.abs(a_ideal)))
           for n, r in runs.items()}
    speed = {n: float(np.max(np.abs(runs[n]["motor.shaft_speed"][sel] - w_set)) / RAMP["size"])
             for n in ("stiff", "weak")}
    print(f"test-ring acceleration against the ideal speed source: {dev}; shaft speed off the set-point, "
          f"in units of the ramp: {speed}")
    assert dev["stiff"] < 0.05 and speed["stiff"] < 0.05
    assert dev["weak"] > 0.05 and speed["weak"] > 0.05  # the bound tells the weak controller from the stiff
    assert dev["0.1% off"] > 5 * dev["stiff"]


@pytest.mark.slow
def test_weak_controller_time_constant_includes_the_reflected_inertia(ssp, j_refl):
    """Set-point step with the weak controller (tau = 50 ms) at h = 2e-5 s (the gearbox's internal step: no
    aliasing of mesh harmonics into the controller band): the speed follows the analytic closed loop with
    J_rotor + J_refl within 1 % of the step; with J_rotor alone it is more than 5 % off."""
    tau = sysjob.TAUS["weak"]
    d = run_fmpy(ssp, sysjob.SETPOINT_STEP["time"] + 6 * tau, 2e-5, sysjob.RECORD,
                 sysjob.case_overrides(tau, load_step=None, reflected=j_refl),
                 {"motor.speed_setpoint": sysjob._setpoint})
    j_total = sysjob.ROTOR_INERTIA + j_refl
    kp, ki = phys.controller_gains(tau, j_total)
    err = sysjob.setpoint_error(d, j_total, kp, ki)
    err_rotor = sysjob.setpoint_error(d, sysjob.ROTOR_INERTIA, kp, ki)
    print(f"set-point step: {err:.3%} of the step off the closed loop with J_refl, {err_rotor:.3%} without")
    assert err < 0.01
    assert err_rotor > 0.05
    # the overshoot of the double pole, 1 + e^-2 at t = 2 tau after the step
    t, w = d["time"], d["motor.shaft_speed"]
    peak = (np.max(w) - sysjob.SPEED) / sysjob.SETPOINT_STEP["size"]
    assert peak == pytest.approx(1 + np.exp(-2), abs=0.01)
    assert t[np.argmax(w)] - sysjob.SETPOINT_STEP["time"] == pytest.approx(2 * tau, rel=0.05)


def test_arm_load_step_recirculates_and_does_not_reach_the_motor(ssp, j_refl):
    """The arm torque is locked in the loop: the recirculated power is T_arm·Z_s/Z_r·w (quasi-static), the motor
    supplies almost nothing of it, and the speed dip after the step is far below what a motor-side load step of
    the added sun torque would cause with the same (weak) controller."""
    from b2b_planetary import DEFAULT_RIG as r

    tau = sysjob.TAUS["weak"]
    d = run_fmpy(ssp, 0.4, H, sysjob.RECORD, sysjob.case_overrides(tau, load_step=STEP, reflected=j_refl))
    power = sysjob.power_balance(d, settle=0.15)
    expect = STEP["after"] * r.teeth_sun / r.teeth_ring * sysjob.SPEED
    assert power["recirculated_w"] == pytest.approx(expect, rel=0.02)
    assert abs(power["into_gearbox_w"]) < 1e-3 * power["recirculated_w"]
    assert abs(power["motor_electrical_w"]) < 1e-3 * power["recirculated_w"]
    j_total = sysjob.ROTOR_INERTIA + j_refl
    dip = sysjob.load_step_dip(d, tau, j_total, *phys.controller_gains(tau, j_total), load_step=STEP)
    print(f"arm-load step: dip {dip}")
    assert dip["motor_side_step_dip_rad_s"] == pytest.approx(
        dip["sun_torque_step_nm"] * tau / (np.e * j_total), rel=1e-3)  # the double pole's dT·tau/(e·J)
    assert dip["ratio"] < 1e-3


def test_a_bad_value_fails_the_run_in_one_line(ssp):
    """Out-of-range or unknown values are refused before either master starts (libcosim would terminate the
    process on the FMU's fmi2Error); past that check, the FMU's own fmi2Error reaches fmpy's error line."""
    from harness.fmu.runner import HarnessError
    from harness.system.cosim_masters import check_overrides

    bad = {"motor": {"speed_gain": -1.0}}
    for master in (run_fmpy, run_libcosim):
        with pytest.raises(HarnessError, match=r"^motor.speed_gain = -1.0 N.m.s/rad is outside the allowed range"):
            master(ssp, 0.001, H, sysjob.RECORD, bad)
    with pytest.raises(HarnessError, match="gearbox.motor_speed_x: not a parameter or input"):
        check_overrides(ssp, None, {"gearbox.motor_speed_x": lambda t: 0.0})
    with pytest.raises(HarnessError, match="brake: no such component"):
        check_overrides(ssp, {"brake": {"x": 1.0}})
    # the FMU's own check (decreasing breakpoints are in range one by one): fmi2Error, named, in fmpy
    with pytest.raises(HarnessError, match=r"fmpy: .*status 3.*breakpoint time_3 = 0.1 s is before time_2"):
        run_fmpy(ssp, 0.001, H, sysjob.RECORD, {"load": {"time_2": 0.2, "time_3": 0.1}})


@pytest.mark.slow
def test_processes_running_both_masters_exit_cleanly(ssp):
    """Fresh processes each run the system in libcosim and in fmpy and exit 0. A smoke check: when the companions
    were pythonfmu FMUs on its stock binary, about one such process in six aborted at exit (heap corruption), which
    three processes catch with probability 0.42; every FMU of the system is now a C FMU."""
    from fmu_fixtures import run_subprocess

    code = f"""
        import json
        from harness.system import job as s
        from harness.system.cosim_masters import run_fmpy, run_libcosim
        over = s.case_overrides(s.TAUS["nominal"])
        a = run_libcosim({str(ssp)!r}, 0.02, 1e-4, s.RECORD, over)
        b = run_fmpy({str(ssp)!r}, 0.02, 1e-4, s.RECORD, over)
        print("RESULT " + json.dumps(max(s._relative_difference(a, b).values())))
    """
    for _ in range(3):
        rc, result, text = run_subprocess(code, timeout=240)
        assert rc == 0 and result == 0.0, text[-2000:]

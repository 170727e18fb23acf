"""Numerical dissipation (generalized-alpha, ``rho_inf``) and the "mean" output filter (issue 27), in the
library and in the FMU (FMI 2.0 and 3.0).

- rho_inf = 1 is Newmark bit for bit; rho_inf = 0.8 converges at order two and agrees with the numpy
  reference; it takes energy out of a free vibration where Newmark keeps it;
- the lateral-torsional housing outputs' 1x/2x/3x fm lines move by < 1 % at rho_inf 0.8 and 0.9, and their
  ~10 kHz lines (carrier orders 1965, 2094) are measured (they do not fall: see docs/runtime.md);
- "mean": every acceleration output is the box-car mean over the communication step of its internal-step
  samples (the trapezoids of the 2e-5 s sampled run); a synthetic component near 10 kHz read every 1e-4 s is
  attenuated at least by the box-car's |sinc(f·h)|; on the rig, the folding onto orders 60 and 69 falls, and
  the lines below 2.5 kHz are the finely read ones times the box-car's gain;
- the FMU parameters: declared with their ranges in both versions, the FMU equals the library bit for bit
  with them set, bad values are an Error naming the parameter and the range.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import b2b_planetary as b2b
from b2b_planetary import DEFAULT_RIG, AnalyticMeshLaw, Solver, constant_mesh_law
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.runtime import newmark as nm

W = 1500 * RAD_S_PER_RPM
LT_FILE = Path(__file__).resolve().parents[1] / "gearboxes" / "hammami-2016-lateral-torsional.toml"


# -- generalized-alpha ------------------------------------------------------------------------------------------

def test_rho_inf_one_is_newmark_bit_for_bit_and_below_one_is_not():
    t = np.arange(0, 101) * 1e-4
    law = AnalyticMeshLaw()
    plain = Solver(mesh_law=law).run(t, W, 300.0)
    one = Solver(mesh_law=law, rho_inf=1.0).run(t, W, 300.0)
    near = Solver(mesh_law=law, rho_inf=0.99).run(t, W, 300.0)
    for name in ("test_ring_accel", "motor_torque", "mesh_force"):
        assert np.array_equal(one[name], plain[name]), name
    assert not np.array_equal(near["test_ring_accel"], plain["test_ring_accel"])


def _te(dt: float, rho: float, t_end: float = 0.01) -> np.ndarray:
    s = Solver(mesh_law=AnalyticMeshLaw(), dt=dt, rho_inf=rho)
    return s.run(np.linspace(0.0, t_end, 11), W, 300.0)["transmission_error"]


def test_generalized_alpha_converges_at_order_two():
    ref = _te(6.25e-7, 0.8)
    errors = [np.max(np.abs(_te(dt, 0.8) - ref)) for dt in (2e-5, 1e-5, 5e-6)]
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    for r in ratios:
        assert 3.3 < r < 4.7, (errors, ratios)


def test_generalized_alpha_agrees_with_the_numpy_reference():
    t = np.arange(0, 201) * 1e-4
    speed, torque = W * (1.0 + 0.2 * t / t[-1]), 100.0 + 400.0 * t / t[-1]
    law = AnalyticMeshLaw()
    ref = Solver(mesh_law=law, backend="numpy", rho_inf=0.8).run(t, speed, torque)
    fast = Solver(mesh_law=law, rho_inf=0.8).run(t, speed, torque)
    newmark = Solver(mesh_law=law).run(t, speed, torque)
    for name in ("test_ring_accel", "carrier_speed", "motor_torque", "mesh_force", "transmission_error"):
        scale = np.max(np.abs(ref[name]))
        np.testing.assert_allclose(fast[name], ref[name], rtol=0, atol=1e-9 * scale, err_msg=name)
    assert np.max(np.abs(newmark["test_ring_accel"] - ref["test_ring_accel"])) > 1e-4 * np.max(
        np.abs(ref["test_ring_accel"]))  # the comparison can tell the schemes apart


def _free_energy(rho: float) -> tuple[float, float]:
    """Undamped rig, constant mesh stiffness, after a load step: vibration energy (J) at 0.1 ms and 100 ms."""
    law = constant_mesh_law()
    s = Solver(rig=dataclasses.replace(DEFAULT_RIG, rayleigh_stiffness=0.0, rayleigh_mass=0.0), mesh_law=law,
               dt=2e-5, rho_inf=rho)
    m, k = s.model, s.model.stiffness_matrix(s.model.mean_mesh_stiffness(law, 100.0))

    def energy(st):
        u, v = st[nm.I_U:nm.I_U + 12], st[nm.I_V:nm.I_V + 12]
        return 0.5 * v @ (m.mass_at(300.0) * v) + 0.5 * u @ k @ u - (m.force_per_torque * 300.0) @ u

    static = energy(s.initial_state(W, 300.0))
    st = s.advance(s.initial_state(W, 100.0), (W, 300.0), 0.0, 1e-4)
    e0 = energy(st) - static
    st = s.advance(st, (W, 300.0), 1e-4, 0.1)
    return e0, energy(st) - static


def test_generalized_alpha_takes_energy_out_of_a_free_vibration():
    e0, e1 = _free_energy(1.0)
    assert abs(e1 - e0) < 1e-9 * e0  # Newmark keeps it
    e0, e1 = _free_energy(0.8)
    assert 0.0 < e0 - e1 and e0 - e1 > 1e-7 * e0  # generalized-alpha takes some (the modes here are < 3 kHz)


@pytest.fixture(scope="module")
def lt():
    rig = b2b.load_gearbox(LT_FILE)
    return rig, b2b.default_mesh_law(rig), b2b.carrier_frequency(W, rig)


PERIODS = 5


def _orders(lt, per: int, names: tuple[str, ...], **options) -> dict[str, np.ndarray]:
    """Amplitude (m/s²) per integer carrier order at 1500 rpm, 100 N·m, over 5 carrier periods after one,
    read ``per`` times per carrier period (10125: every internal step of 2e-5 s; 2025: every 1e-4 s)."""
    rig, law, f_c = lt
    out = b2b.simulate((1 + PERIODS) / f_c, W, 100.0, 1.0 / (f_c * per), solver=Solver(rig, law, **options))
    res = {}
    for name in names:
        x = out[name][per:(1 + PERIODS) * per]
        res[name] = (2.0 * np.abs(np.fft.rfft(x - x.mean())) / x.size)[::PERIODS]
    return res


HOUSING = ("test_ring_accel_tangential", "test_ring_accel_radial", "reaction_ring_accel_tangential",
           "reaction_ring_accel_radial")
LINES = {"test_ring_accel_tangential": (66, 129, 195), "test_ring_accel_radial": (66, 129),
         "reaction_ring_accel_tangential": (66, 129, 195), "reaction_ring_accel_radial": (66, 129)}


@pytest.fixture(scope="module")
def fine(lt):
    return {rho: _orders(lt, 10125, HOUSING, rho_inf=rho) for rho in (1.0, 0.9, 0.8)}


@pytest.mark.parametrize("rho", [0.9, 0.8])
def test_generalized_alpha_keeps_the_mesh_lines_and_reports_the_10_khz_lines(fine, rho):
    """The 1x/2x/3x fm lines (orders 66, 129, 195 at Z_r = 65, N = 3; radial: no 3x line) move < 1 %. The ~10 kHz
    lines (orders 1965, 2094) are printed: measured 1.18-1.25 times Newmark's at 0.8 and 0.9, not lower: they are
    no undamped free mode of the integrator but a forced response (docs/runtime.md, "Numerical dissipation")."""
    for name, orders in LINES.items():
        for o in orders:
            a, b = fine[rho][name][o], fine[1.0][name][o]
            assert abs(a - b) < 0.01 * b, (name, o, a, b)
    s, s1 = fine[rho]["test_ring_accel_tangential"], fine[1.0]["test_ring_accel_tangential"]
    print(f"rho_inf {rho}: ~10 kHz lines / Newmark's: order 1965 {s[1965] / s1[1965]:.3g}, "
          f"order 2094 {s[2094] / s1[2094]:.3g}")


# -- the "mean" output filter ---------------------------------------------------------------------------------

ACCELERATIONS = ("test_ring_accel", "reaction_ring_accel", *HOUSING)


def _box_car(x: np.ndarray, m: int) -> np.ndarray:
    """Means over each run of m intervals of samples x (trapezoids): the box-car of the linear interpolant."""
    seg = x[:-1].reshape(-1, m)
    return (0.5 * seg[:, 0] + seg[:, 1:].sum(axis=1) + 0.5 * x[m::m]) / m


@pytest.mark.parametrize("rho", [1.0, 0.8])
def test_mean_is_the_box_car_of_the_internal_steps(lt, rho):
    rig, law, _ = lt
    fine_run = b2b.simulate(0.01, W, 300.0, 2e-5, solver=Solver(rig, law, rho_inf=rho))
    mean = b2b.simulate(0.01, W, 300.0, 1e-4, solver=Solver(rig, law, rho_inf=rho, output_filter="mean"))
    for name in ACCELERATIONS:
        span = np.ptp(fine_run[name])
        assert np.max(np.abs(mean[name][1:] - _box_car(fine_run[name], 5))) < 1e-9 * span, name
        assert np.max(np.abs(mean[name][1:] - fine_run[name][5::5])) > 1e-2 * span, name  # not a sample
    for name in ("carrier_speed", "motor_torque", "mesh_force"):  # the other outputs stay samples
        np.testing.assert_allclose(mean[name], fine_run[name][::5], rtol=0, atol=1e-9 * np.ptp(fine_run[name]))


@pytest.mark.parametrize("f", [9700.0, 10000.0, 10300.0, 12500.0])
def test_a_synthetic_10_khz_component_is_attenuated_by_the_box_car(f):
    """A unit sinusoid at f, sampled every internal step (2e-5 s) and read every 1e-4 s through the box-car
    that "mean" is (test above): its amplitude is at most |sinc(f·h)| (the linear interpolation between
    internal steps only lowers it further), against 1 for a sample."""
    dt, h, m = 2e-5, 1e-4, 5
    t = np.arange(0, 20001) * dt
    worst = 0.0
    for phase in np.linspace(0.0, np.pi, 7):
        worst = max(worst, np.max(np.abs(_box_car(np.sin(2 * np.pi * f * t + phase), m))))
    assert worst <= abs(np.sinc(f * h)) + 1e-10, (worst, np.sinc(f * h))  # rounding of sin at 2.5e4 rad


def test_mean_stops_the_folding_and_keeps_the_lines_below_2500_hz(lt, fine):
    """At 1e-4 s the test ring's ~10 kHz content folds onto orders 60 and 69 (Nyquist 5 kHz), at order 60 above
    its k = 1 line (order 66); read through "mean" the folded content falls by more than 10x (28x and 12x with the
    identified gears, 25x and 32x with the earlier stub-tooth ones: order 69 also takes folded content from
    the 5-8 kHz lines, which the box-car damps less), and every line below
    2.5 kHz above 1 % of the largest (the mesh lines: k·fm and their planet-pass sidebands), and the weak k = 1
    line itself, is the finely read one times the box-car's gain within 1 %. (Weaker orders still take folded
    content from the physical 5-8 kHz lines, which a box-car of 1e-4 s damps by 0.3-0.85 only.)"""
    _, _, f_c = lt
    names = ("test_ring_accel_tangential", "reaction_ring_accel_tangential")
    sample = _orders(lt, 2025, names)
    mean = _orders(lt, 2025, names, output_filter="mean")
    h = 1.0 / (f_c * 2025)
    orders = np.arange(1013)
    gain = np.abs(np.sinc(orders * f_c * h))
    for name in names:
        truth = fine[1.0][name][:orders.size]
        folded_sample = np.abs(sample[name] - truth)[[60, 69]]
        folded_mean = np.abs(mean[name] - gain * truth)[[60, 69]]
        print(f"{name}: folded at orders 60, 69: sample {folded_sample}, mean {folded_mean}, "
              f"factor {folded_sample / folded_mean}")
        if name.startswith("test"):
            assert folded_sample[0] > truth[66]  # the folding the issue saw: above the k = 1 line
            assert np.all(folded_mean < folded_sample / 10)
        band = orders * f_c < 2500.0
        lines = np.flatnonzero(band & (truth > 0.01 * truth[band].max()))  # the mesh lines, k·fm and sidebands
        assert lines.size >= 5
        np.testing.assert_allclose(mean[name][lines], gain[lines] * truth[lines], rtol=0.01, err_msg=name)
    k1 = mean["test_ring_accel_tangential"][66] / fine[1.0]["test_ring_accel_tangential"][66]
    assert abs(k1 - gain[66]) < 0.01  # the weak k = 1 line itself, read every 1e-4 s


def test_bad_library_values_name_the_parameter_and_the_range():
    with pytest.raises(ValueError, match=r"rho_inf = 1.5 .*allowed range \[0, 1\]"):
        Solver(mesh_law=AnalyticMeshLaw(), rho_inf=1.5)
    with pytest.raises(ValueError, match="output_filter must be 'sample' or 'mean'"):
        Solver(mesh_law=AnalyticMeshLaw(), output_filter="median")


# -- the FMU parameters ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[int, Path]:
    from fmu_fixtures import build_once

    return {2: build_once(tmp_path_factory, "analytic"), 3: build_once(tmp_path_factory, "analytic", fmi_version=3)}


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_declares_the_parameters_with_their_ranges(fmus, version):
    from fmpy import read_model_description

    md = read_model_description(str(fmus[version]))
    v = {x.name: x for x in md.modelVariables}
    for name, start in (("rho_inf", 1.0), ("output_filter", 0.0)):
        assert v[name].causality == "parameter" and v[name].variability == "fixed", name
        assert (float(v[name].min), float(v[name].max), float(v[name].start)) == (0.0, 1.0, start), name


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_equals_the_library_with_the_parameters_set(fmus, version):
    import zipfile

    from fmpy import simulate_fmu

    from b2b_planetary.mesh.mesh_law import TabulatedMeshLaw

    fmu = fmus[version]
    table = fmu.with_suffix(f".{version}.mesh_table.npz")
    with zipfile.ZipFile(fmu) as z:
        table.write_bytes(z.read("resources/mesh_table.npz"))
    law = TabulatedMeshLaw.load(table)
    start = {"rho_inf": 0.8, "output_filter": 1.0, "motor_speed": W, "arm_torque": 300.0}
    res = simulate_fmu(str(fmu), stop_time=0.01, step_size=1e-4, output_interval=1e-4, start_values=start,
                       output=["test_ring_accel", "reaction_ring_accel", "carrier_speed", "motor_torque"])
    lib = b2b.simulate(0.01, W, 300.0, 1e-4, solver=Solver(mesh_law=law, rho_inf=0.8, output_filter="mean"))
    newmark = b2b.simulate(0.01, W, 300.0, 1e-4, solver=Solver(mesh_law=law))
    for name in ("test_ring_accel", "reaction_ring_accel", "carrier_speed", "motor_torque"):
        np.testing.assert_array_equal(res[name], lib[name], err_msg=name)  # bit for bit
        if name.endswith("accel"):
            assert np.max(np.abs(newmark[name] - lib[name])) > 1e-3 * np.ptp(lib[name]), name


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize(("name", "value", "text"), [
    ("rho_inf", 1.5, "rho_inf = 1.5 1 is outside the allowed range [0, 1] 1"),
    ("rho_inf", -0.1, "rho_inf = -0.1 1 is outside the allowed range [0, 1] 1"),
    ("output_filter", 0.5, "output_filter = 0.5 is a switch: 0 (sample) or 1 (mean)"),
    ("output_filter", float("nan"), "output_filter = nan 1 is not a finite number (allowed range [0, 1] 1)"),
])
def test_fmu_refuses_bad_values_naming_the_parameter_and_range(fmus, version, name, value, text):
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmu_fixtures import Recorder, open_slave

    fmu = fmus[version]
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}[name]
    rec = Recorder()
    if version == 2:
        slave, _ = open_slave(fmu, recorder=rec)
        setter = slave.setReal
    else:
        from fmpy.fmi3 import FMU3Slave

        slave = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier="BackToBackPlanetary",
                          instanceName="bad")
        slave.instantiate(loggingOn=True, logMessage=lambda env, s, cat, msg: rec(None, None, s, cat, msg))
        setter = slave.setFloat64
    try:
        with pytest.raises(FMICallException, match="status 3"):
            setter([vr], [value])
    finally:
        slave.freeInstance()
    assert text in rec.text(), rec.text()

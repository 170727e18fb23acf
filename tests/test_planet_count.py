"""Any planet count N >= 2: assembly and clearance checks, names and sizes that follow N, the
modes (one rigid-body mode, planet modes of multiplicity N - 1 per set), the ring sidebands at
multiples of N·fc, and the paper's rig (N = 3) unchanged."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from test_spectrum_lines import STEP, _spectrum

from b2b_planetary import (
    DEFAULT_RIG,
    AnalyticMeshLaw,
    Rig,
    SensorParams,
    Solver,
    carrier_frequency,
    constant_mesh_law,
    coordinate_names,
    load_gearbox,
    mesh_names,
    mesh_phasing,
    modal_analysis,
    output_names,
    simulate,
)
from b2b_planetary.geometry.gear_geometry import set_geometry
from b2b_planetary.mesh.mesh_law import RING_PLANET, SUN_PLANET
from b2b_planetary.models.model import build_model
from b2b_planetary.solvers import interface

LAW = AnalyticMeshLaw()
TWO_PI = 2.0 * math.pi
PAPER = Path(__file__).resolve().parents[1] / "gearboxes" / "hammami-2016.toml"


def _rig(teeth: tuple[int, int, int], n: int, offset: float | None = None) -> Rig:
    """N equally spaced planets per set; the test set turned by ``offset`` (default pi/N)."""
    zs, zp, zr = teeth
    angles = tuple(TWO_PI * k / n for k in range(n))
    shift = math.pi / n if offset is None else offset
    return Rig(teeth_sun=zs, teeth_planet=zp, teeth_ring=zr, planet_angles_reaction=angles,
               planet_angles_test=tuple(a + shift for a in angles))


# Z_r = Z_s + 2 Z_p and N | Z_s + Z_r: they assemble equally spaced. 16/24/64 with 4 planets is in
# phase (4 | Z_s); 17/25/67 with 4 and 28/22/72 with 5 are sequentially phased.
IN_PHASE_4 = ((16, 24, 64), 4)
SEQUENTIAL_4 = ((17, 25, 67), 4)
SEQUENTIAL_5 = ((28, 22, 72), 5)


# -- assembly, clearance, phasing --------------------------------------------------------------

def test_the_papers_rig_assembles_and_is_sequentially_phased():
    z = DEFAULT_RIG.teeth_sun + DEFAULT_RIG.teeth_ring
    for name in ("planet_angles_reaction", "planet_angles_test"):
        psi = np.array(getattr(DEFAULT_RIG, name))
        teeth = z * (psi - psi[0]) / TWO_PI
        assert np.allclose(teeth, np.round(teeth), atol=1e-9)   # 0, 27, 54 in both sets
        assert mesh_phasing(DEFAULT_RIG, name.rsplit("_", 1)[1]) == "sequential"  # 3 does not divide Z_s = 16


def test_phasing_follows_from_the_angles():
    assert mesh_phasing(_rig(*IN_PHASE_4)) == "in-phase"
    assert mesh_phasing(_rig(*SEQUENTIAL_4)) == "sequential"
    assert mesh_phasing(_rig(*SEQUENTIAL_5), "test") == "sequential"
    z = DEFAULT_RIG.teeth_sun + DEFAULT_RIG.teeth_ring  # 81: unequal spacing on the assembly grid
    uneven = tuple(TWO_PI * k / z for k in (0, 26, 54))
    assert mesh_phasing(dataclasses.replace(DEFAULT_RIG, planet_angles_reaction=uneven)) == "none"
    with pytest.raises(ValueError, match="planet_set"):
        mesh_phasing(DEFAULT_RIG, "sun")


def test_layouts_that_cannot_be_assembled_are_refused():
    three = tuple(TWO_PI * k / 3 for k in range(3))
    # Z_s + Z_r = 80: three equally spaced planets do not fit
    with pytest.raises(ValueError, match=r"^Rig\.planet_angles_reaction: planet 2 at .* cannot be assembled.*"
                                         r"multiples of 2pi/80 = 0\.0785398 rad$"):
        Rig(teeth_sun=16, teeth_planet=24, teeth_ring=64, planet_angles_reaction=three, planet_angles_test=three)
    # an angle off the grid, relative to the set's own first planet (pi/3 itself is allowed)
    off = (math.pi / 3, math.pi + 0.01, 5 * math.pi / 3)
    with pytest.raises(ValueError, match=r"^Rig\.planet_angles_test: planet 2 at 3\.15159.*2pi/81") as exc:
        dataclasses.replace(DEFAULT_RIG, planet_angles_test=off)
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match=r"N >= 2"):
        Rig(planet_angles_reaction=(0.0,), planet_angles_test=(0.0,))


def test_colliding_planets_are_refused():
    rig = _rig(*IN_PHASE_4)
    geo = set_geometry(rig)
    # five planets of 24 teeth around a 16-tooth sun: the tip circles overlap (80 = 5·16 assembles)
    assert 2 * geo.centre_distance * math.sin(math.pi / 5) < 2 * geo.ra_planet
    with pytest.raises(ValueError, match=r"^Rig\.planet_angles_reaction: planets 1\.25664 rad apart collide"):
        _rig((16, 24, 64), 5)
    # two planets one assembly step apart collide too
    with pytest.raises(ValueError, match="collide"):
        dataclasses.replace(DEFAULT_RIG, planet_angles_test=(0.0, TWO_PI / 81, TWO_PI * 41 / 81))


def test_sensor_defaults_follow_the_planet_count():
    for teeth, n in (IN_PHASE_4, SEQUENTIAL_5):
        sp = _rig(teeth, n).sensor
        assert sp.window_width == TWO_PI / n and sp.effective_mass == DEFAULT_RIG.mass_ring / n
    assert DEFAULT_RIG.sensor == SensorParams(window_width=TWO_PI / 3, effective_mass=DEFAULT_RIG.mass_ring / 3)
    # a copy of a rig with another N or ring mass takes the defaults anew; values given stay
    five = _rig(*SEQUENTIAL_5)
    copied = dataclasses.replace(DEFAULT_RIG, teeth_sun=five.teeth_sun, teeth_planet=five.teeth_planet,
                                 teeth_ring=five.teeth_ring, planet_angles_reaction=five.planet_angles_reaction,
                                 planet_angles_test=five.planet_angles_test, mass_ring=30.0)
    assert copied.sensor.window_width == TWO_PI / 5 and copied.sensor.effective_mass == 30.0 / 5
    explicit = SensorParams(window_width=1.5, effective_mass=2.0)
    assert dataclasses.replace(five, sensor=explicit).sensor == explicit
    moved = dataclasses.replace(DEFAULT_RIG.sensor, window_width=1.5)  # a new SensorParams: its values as given
    assert dataclasses.replace(five, sensor=moved).sensor == moved


# -- names and sizes ---------------------------------------------------------------------------

@pytest.mark.parametrize("teeth, n", [IN_PHASE_4, SEQUENTIAL_5, ((20, 20, 60), 2)])
def test_names_and_sizes_follow_the_planet_count(teeth, n):
    rig = _rig(teeth, n)
    solver = Solver(rig=rig, mesh_law=LAW)
    model = solver.model
    assert len(model.radii) == len(coordinate_names(n)) == 2 * (3 + n)
    assert model.mesh_names == mesh_names(n) and len(mesh_names(n)) == 4 * n
    assert solver.output_names == output_names(n) and len(output_names(n)) == 4 + 3 * 4 * n
    assert solver.output_units["mesh_stiffness_test_ring_planet1"] == "N/m"
    r = simulate(2e-3, 150.0, 200.0, 1e-4, solver=solver)
    assert r["mesh_force"].shape == (21, 4 * n)
    # statics (t = 0): the ring's torque balance makes the ring meshes of a set carry T/(N·r_br) on
    # average, each planet's makes its sun mesh carry what its ring mesh carries
    static = r["mesh_force"][0].reshape(2, 2, n)  # set, (sun, ring), planet
    np.testing.assert_allclose(static[:, 1].mean(axis=1), model.mesh_load(200.0), rtol=1e-9)
    np.testing.assert_allclose(static[:, 0], static[:, 1], rtol=1e-9)
    # the FMU's interface table: the same inputs and parameters, outputs per mesh
    table = interface.variables(solver)
    outputs = [v.name for v in table if v.causality == "output"]
    assert outputs == list(output_names(n))
    default = interface.variables(Solver(mesh_law=LAW))
    assert [v.name for v in table if v.causality != "output"] == [v.name for v in default if v.causality != "output"]
    starts = {v.name: v.start for v in table}
    assert starts["sensor_window_width"] == TWO_PI / n


def test_c_run_time_agrees_with_numpy_reference_for_five_planets():
    rig = _rig(*SEQUENTIAL_5)
    t = np.arange(0, 101) * 1e-4
    torque = 100.0 + 300.0 * t / t[-1]
    ref = Solver(rig=rig, mesh_law=LAW, backend="numpy").run(t, 150.0, torque)
    fast = Solver(rig=rig, mesh_law=LAW).run(t, 150.0, torque)
    for name in ("test_ring_accel", "reaction_ring_accel", "carrier_speed", "motor_torque", "mesh_force",
                 "transmission_error", "mesh_stiffness"):
        scale = np.max(np.abs(ref[name]))
        np.testing.assert_allclose(fast[name], ref[name], rtol=0, atol=1e-9 * scale, err_msg=name)


def test_the_run_time_step_serves_any_planet_count():
    """The C run time reads its sizes from the data image: for 4 planets the co-simulation step (the
    FMU's b2b_step, called step by step) gives bit for bit what one whole-run call (b2b_run) gives."""
    rig = _rig(*SEQUENTIAL_4)
    a, b = Solver(rig=rig, mesh_law=LAW), Solver(rig=rig, mesh_law=LAW)
    assert a.runtime_model.state_size == 2 * (5 + 3 * 14 + 1) + 14 and a.runtime_model.n_outputs == 4 + 3 * 16
    t = np.arange(6) * 1e-4
    whole = b.run(t, 160.0, 250.0)
    sa = a.initial_state(160.0, 250.0)
    out_a = np.zeros(len(a.output_names))
    for k in range(1, 6):
        a.step(sa, 160.0, 250.0, t[k], out_a)
        np.testing.assert_array_equal(out_a, [whole[name][k] for name in a.output_names])


# -- the paper's rig is unchanged ----------------------------------------------------------------

def test_an_explicit_three_planet_rig_is_the_default_rig():
    """The per-N defaults resolve to the paper's numbers: an N = 3 rig spelled out (angles, sensor
    window 2pi/3, effective mass 28/3 kg) runs bit for bit like the default."""
    explicit = Rig(planet_angles_reaction=(0.0, TWO_PI / 3, 2 * TWO_PI / 3),
                   planet_angles_test=(math.pi / 3, math.pi, 5 * math.pi / 3),
                   sensor=SensorParams(window_width=TWO_PI / 3, effective_mass=DEFAULT_RIG.mass_ring / 3))
    assert explicit.sensor == DEFAULT_RIG.sensor
    a = simulate(0.01, 157.0, lambda t: 300.0 + 5e3 * t, 1e-4, rig=explicit, mesh_law=LAW)
    b = simulate(0.01, 157.0, lambda t: 300.0 + 5e3 * t, 1e-4, mesh_law=LAW)
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


# -- modes -------------------------------------------------------------------------------------

@pytest.mark.parametrize("teeth, n", [IN_PHASE_4, SEQUENTIAL_5])
def test_one_rigid_body_mode_and_planet_modes_of_multiplicity_n_minus_1(teeth, n):
    rig = _rig(teeth, n)
    law = constant_mesh_law()
    res = modal_analysis(100.0, rig=rig, mesh_law=law)
    f = res.frequencies
    assert f.size == 2 * (3 + n) and f[0] == 0.0 and f[1] > 50.0
    groups = []
    for i in range(1, f.size):
        if groups and abs(f[i] - f[groups[-1][-1]]) < 1e-6 * f[i]:
            groups[-1].append(i)
        else:
            groups.append([i])
    repeated = [g for g in groups if len(g) > 1]
    # the two identical sets: N - 1 planet modes each, at one frequency
    assert len(repeated) == 1 and len(repeated[0]) == 2 * (n - 1)
    # independent route, not through the model's arrays: with the central members still, a planet turns
    # between its two meshes, each acting at its base radius r_bp = m·Z_p·cos(alpha)/2 with the law's mean
    # stiffness at the mesh load T/(N·r_br): I_p·theta'' = -(k_sp + k_rp)·r_bp²·theta, I_p the gearbox
    # file's planet inertia (the rig here takes the file's inertias and gears)
    paper = load_gearbox(PAPER)
    assert rig.inertia_planet == paper.inertia_planet and rig.gears == paper.gears
    module, alpha = paper.gears.module, paper.gears.pressure_angle
    rb_planet = module * teeth[1] * math.cos(alpha) / 2
    load = 100.0 / (n * module * teeth[2] * math.cos(alpha) / 2)
    k_mesh = law.mean_stiffness(SUN_PLANET, load) + law.mean_stiffness(RING_PLANET, load)
    expected = math.sqrt(k_mesh * rb_planet**2 / paper.inertia_planet) / TWO_PI
    assert f[repeated[0][0]] == pytest.approx(expected, rel=1e-9)
    model = build_model(rig, law)
    central = [model.coordinate_names.index(f"{s}_{c}") for s in ("reaction", "test")
               for c in ("carrier", "ring", "sun")]
    for i in repeated[0]:
        shape = res.shapes[:, i]
        assert np.max(np.abs(shape[central])) < 1e-8 * np.max(np.abs(shape))
    # rigid-body mode: the kinematic ratios (ring held)
    theta = res.shapes[:, 0] / model.radii
    theta = theta / theta[model.coordinate_names.index("reaction_sun")]
    zs, zp, zr = teeth
    carrier = zs / (zs + zr)
    planet_speed = carrier * (1.0 - zr / zp)
    np.testing.assert_allclose(theta, np.array(([carrier, 0.0, 1.0] + [planet_speed] * n) * 2), atol=1e-9)


# -- the sideband rule -------------------------------------------------------------------------

@pytest.mark.parametrize("teeth, n, steps_per_pass", [(*SEQUENTIAL_4, 494), (*SEQUENTIAL_5, 405)])
def test_sidebands_at_multiples_of_n_times_carrier_frequency(teeth, n, steps_per_pass):
    """Lines only at multiples of N·fc around k·fm; the largest is a multiple of N nearest k·Z_r
    (McFadden & Smith). The speed puts N·fc on a whole number of output steps (no leakage; the
    aliases fall on multiples of N too) and samples ~2000 carrier orders, as the N = 3 test does at
    1500 rpm: at 1430 orders (5 planets, 1500 rpm) the alias of 17×fm's sideband, order 1430 - 1225,
    outgrows the line at 215 near 3×fm (measured; at 5 times the sampling rate 215 is the largest)."""
    rig = _rig(teeth, n)
    zs, _, zr = teeth
    fc = 1.0 / (n * steps_per_pass * STEP)
    w = TWO_PI * fc * (zs + zr) / zs
    assert carrier_frequency(w, rig) == pytest.approx(fc, rel=1e-12)
    periods = 8
    r = simulate(0.3 + periods / fc + 0.01, w, 100.0, STEP, rig=rig, mesh_law=LAW, dt=2e-5)
    for signal in ("test_ring_accel", "reaction_ring_accel"):
        f, amp = _spectrum(r[signal], fc, settle=0.3)
        order = f / fc
        for k in (1, 2, 3):
            centre = zr * k
            band = (order > centre - 12) & (order < centre + 12)
            orders, a = np.round(order[band]), amp[band]
            on_grid = np.abs(order[band] - orders) < 1e-6
            lines = on_grid & (orders % n == 0)
            assert np.all(a[~lines] < 1e-3 * a.max()), (signal, k, orders[~lines][np.argmax(a[~lines])])
            distance = np.abs(orders[lines] - centre)
            nearest = set(orders[lines][distance == distance.min()])  # two when k·Z_r is halfway
            assert orders[np.argmax(a)] in nearest, (signal, k, orders[np.argmax(a)], nearest)

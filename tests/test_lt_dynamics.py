"""The lateral–torsional model in the time domain (lateral_torsional.build_lt_model; docs/lateral-torsional.md).

Five routes of their own: the C run time against the numpy reference integrator; the energy of the undamped,
linear rig under Newmark's average acceleration; the torsional limit of the dynamic response under stiff
supports; Parker's (2000) mesh-phasing rules on the central members' net loads; the planet-pass sideband rule
in the housing spectra. Each check was seen to fail on the mutation its docstring names.

Spectra are taken over whole periods on grids commensurate with them, so that every line falls on a bin: the
mesh period T_m for the net loads, the carrier period T_c for the housing signals.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import b2b_planetary as b2b
from b2b_planetary.geometry.gear_geometry import set_geometry
from b2b_planetary.models import model as model_module
from b2b_planetary.models.model import MOTOR_DOF
from b2b_planetary.rig import parameters

ROOT = Path(__file__).resolve().parents[1]
LT_FILE = ROOT / "gearboxes" / "hammami-2016-lateral-torsional.toml"
SPEED = 157.08  # rad/s: 1500 rpm
TORQUE = 100.0  # N·m
SETS = ("reaction", "test")
BEARINGS = ("k_bearing_sun", "k_bearing_carrier", "k_bearing_planet", "k_bearing_ring", "k_bearing_ring_clamped")
UNDAMPED = {"rayleigh_mass": 0.0, "rayleigh_stiffness": 0.0, "mesh_damping_ratio": 0.0,
            **{f"zeta_bearing_{m}": 0.0 for m in ("sun", "carrier", "planet", "ring", "ring_clamped")}}
HOUSING = ("test_ring_accel_tangential", "test_ring_accel_radial", "reaction_ring_accel_tangential",
           "reaction_ring_accel_radial")


@pytest.fixture(scope="module")
def rig():
    return b2b.load_gearbox(LT_FILE)


@pytest.fixture(scope="module")
def law(rig):
    return b2b.default_mesh_law(rig)


# --- 1. second route: the C run time against the numpy reference --------------------------------------------


@pytest.fixture(scope="module", params=["file", "mesh damping 0.05, sensor window"])
def backend_runs(request, rig, law):
    """0.05 s at 1500 rpm and 100 N·m through both backends (the numpy one is ~50x slower)."""
    r = rig if request.param == "file" else dataclasses.replace(rig, mesh_damping_ratio=0.05, sensor_window=True)
    runs = {}
    for backend in ("c", "numpy"):
        solver = b2b.Solver(r, law, backend=backend)
        runs[backend] = b2b.simulate(0.05, SPEED, TORQUE, 1e-4, solver=solver)
    return r, solver.output_names, runs


def test_c_run_time_agrees_with_the_numpy_reference(backend_runs):
    """Every output (housing accelerations included) of the C kernel is the numpy integrator's to 1e-9 of the
    output's largest magnitude (seen ≤ 2.5e-10); fails on any term one of them has and the other not (seen: the
    housing's Coriolis term flipped in sensors.housing_accelerations, the numpy side: the housing outputs off by
    1.6e-3 to 2.2e-2)."""
    r, names, runs = backend_runs
    c, ref = runs["c"], runs["numpy"]
    assert {"test_ring_accel_radial", "test_ring_accel_tangential"} <= set(names)
    gaps = {}
    for name in names:
        scale = float(np.max(np.abs(ref[name])))
        assert scale > 0.0, f"{name} is identically zero: nothing compared"
        gaps[name] = float(np.max(np.abs(c[name] - ref[name]))) / scale
    bad = {k: v for k, v in gaps.items() if not v <= 1e-9}
    assert not bad, f"C vs numpy, relative to each output's max: {bad}"
    for ring in ("test", "reaction"):
        same = np.array_equal(c[f"{ring}_ring_accel"], c[f"{ring}_ring_accel_tangential"])
        assert same != r.sensor_window, f"{ring}_ring_accel must be the tangential housing reading iff window off"


# --- 2. energy: Newmark's average acceleration conserves a linear undamped system's energy ------------------


def test_undamped_linear_rig_conserves_energy(rig):
    """Free vibration about the static equilibrium at 100 N·m (constant inputs, motor at rest), no damping of any
    kind, constant mesh stiffness and every mesh in contact (so the system is linear): E = ½vᵀMv + ½ũᵀKũ, with the
    hung mass in M and the motor coordinate excluded (it stays 0), drifts by at most 1e-10 per period of the
    lowest mode (37 Hz: the reaction ring on its hung mass). Round-off sets the floor: the state holds u whole, and
    the reaction ring's static wind-up (2e-5 m here, 1e-4 m at 500 N·m) dwarfs its vibration, so the perturbation
    is taken as large as contact allows (every deflection stays above 30 % of its static value). Fails on any
    damping, mass or stiffness the kernel integrates but E does not hold (seen: 1.6e-11 per period; Rayleigh
    α = 1e-7 1/s: 2.6e-9; E with the mass at 0 N·m, i.e. without the hung mass: 6.6e-3)."""
    torque = 100.0
    law = b2b.constant_mesh_law()
    solver = b2b.Solver(dataclasses.replace(rig, **UNDAMPED), law)
    m, lay = solver.model, solver.layout
    assert not np.any(solver.damping_matrix(torque)), "the rig must be undamped"
    free = np.array(m.free_dofs)
    stiffness = m.stiffness_matrix(m.mean_mesh_stiffness(law, torque))
    kk = stiffness[np.ix_(free, free)]
    mass = m.mass_at(torque)
    lowest = scipy.linalg.eigh(kk, np.diag(mass[free]), eigvals_only=True, subset_by_index=[0, 0])[0]
    period = 2.0 * math.pi / math.sqrt(lowest)  # 26.7 ms
    # the communication step period/50 a whole number of internal steps (27 of ~2e-5 s): E is the integrator's
    # invariant on its own grid; between grid points the run time interpolates (dense output, docs/runtime.md)
    solver = b2b.Solver(dataclasses.replace(rig, **UNDAMPED), law,
                        dt=period / 50 / math.ceil(period / 50 / b2b.DEFAULT_DT - 1e-9))
    u_static = np.zeros(len(mass))
    u_static[free] = np.linalg.solve(kk, (m.force_per_torque * torque)[free])
    state = solver.initial_state(0.0, torque)
    assert np.max(np.abs(state[lay.u] - u_static)) <= 1e-12 * np.max(np.abs(u_static)), "C statics vs K·u = F"
    v = np.random.default_rng(1).standard_normal(len(mass)) / np.sqrt(mass) * 3e-3
    v[MOTOR_DOF] = 0.0
    state[lay.v] = v

    def energy(st: np.ndarray) -> float:
        du, vel = (st[lay.u] - u_static)[free], st[lay.v][free]
        return 0.5 * vel @ (mass[free] * vel) + 0.5 * du @ kk @ du

    g = m.projection
    deflection = g @ u_static
    assert np.all(deflection > 0.0)
    n_periods, per = 8, 50
    e0, t = energy(state), 0.0
    drift, times, low = [0.0], [0.0], 1.0
    for i in range(n_periods * per):
        t1 = (i + 1) * period / per
        state = solver.advance(state, (0.0, torque), t, t1)
        t = t1
        assert state[lay.u][MOTOR_DOF] == 0.0 and state[lay.v][MOTOR_DOF] == 0.0
        low = min(low, float(np.min(g @ state[lay.u] / deflection)))
        drift.append(energy(state) / e0 - 1.0)
        times.append(t / period)
    drift = np.array(drift)
    assert 0.3 < low < 0.9, f"a mesh went below {low:.3f} of its static deflection (linear: > 0.3; excited: < 0.9)"
    per_period = abs(drift[-1]) / n_periods
    slope = np.polyfit(times, drift, 1)[0]
    assert per_period <= 1e-10, f"energy drift {per_period:.2e} per period (E0 = {e0:.3e} J)"
    assert abs(slope) <= 1e-10, f"fitted energy drift {slope:.2e} per period"
    assert np.max(np.abs(drift)) <= 1e-9, f"energy strayed by {np.max(np.abs(drift)):.2e}"


# --- 3. torsional limit of the dynamic response --------------------------------------------------------------

SCALES = (1.0, 1e2, 1e4, 1e6)


@pytest.fixture(scope="module")
def limit_runs(rig, law):
    """0.05 s at 1500 rpm, 100 N·m: the LT rig with every bearing and pin stiffness scaled, the torsional rig (its
    carriers carry the planets' orbital inertia: model.carrier_inertia) and the torsional rig with Table 2's
    carrier alone. The Rig caps a support at parameters.BEARING_STIFFNESS_MAX (1e13 N/m; 2e10·1e6 is 2e16):
    lifted for these rigs."""

    def run(r):
        return b2b.simulate(0.05, SPEED, TORQUE, 1e-4, solver=b2b.Solver(r, law))

    runs = {"torsional": run(dataclasses.replace(rig, model="torsional"))}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(model_module, "carrier_inertia", lambda r, geometry, planets_orbit=True: r.inertia_carrier)
        runs["torsional, Table 2 carrier"] = run(dataclasses.replace(rig, model="torsional"))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(parameters, "BEARING_STIFFNESS_MAX", math.inf)
        for scale in SCALES:
            runs[scale] = run(dataclasses.replace(rig, **{f: getattr(rig, f) * scale for f in BEARINGS}))
    return runs


def test_stiff_supports_tend_to_the_torsional_response(limit_runs):
    """The 12 mesh forces over 0.02–0.05 s, relative to the torsional run's largest peak-to-peak: the gap falls
    monotonically with the support scale, ≥ 30x per ×100 from ×1e2 on (a stiff constraint's first-order rate),
    below 2e-5 at ×1e6, and the limit is the torsional model with the planets' orbital inertia, not Table 2's
    carrier alone. Fails if the planets' centres do not orbit with the carrier (seen: the reference without the
    orbital inertia: 0.020 at ×1e6) or a support does not scale (seen: k_bearing_planet left at 1e8: 0.35)."""
    ref = limit_runs["torsional"]
    keep = ref["time"] >= 0.02
    span = float(np.max(np.ptp(ref["mesh_force"][keep], axis=0)))

    def gap(run) -> float:
        return float(np.max(np.abs(run["mesh_force"][keep] - ref["mesh_force"][keep]))) / span

    gaps = [gap(limit_runs[s]) for s in SCALES]  # seen: 0.430, 0.0946, 1.20e-3, 1.20e-5
    assert all(b < a for a, b in zip(gaps, gaps[1:], strict=False)), f"not monotone: {gaps}"
    assert gaps[1] / gaps[2] >= 30 and gaps[2] / gaps[3] >= 30, f"slower than first order: {gaps}"
    # 1.2e-5 at x1e6 (9.6e-6 with the earlier stub-tooth gears); x1e7 no longer reaches statics (conditioning)
    assert gaps[-1] < 2e-5, f"gap at x1e6: {gaps[-1]:.2e}"
    without = gap(limit_runs["torsional, Table 2 carrier"])  # seen: 0.0199
    assert without > 1e-2 and gaps[-1] < 1e-2 * without, f"limit vs Table 2's carrier: {gaps[-1]:.2e}, {without:.2e}"


# --- 4. Parker's mesh-phasing rules on the central members' net loads ---------------------------------------


def test_mesh_rows_hold_the_line_of_action_normals(rig, law):
    """A mesh row's entries on its central member's x, y are the unit normal of docs/lateral-torsional.md
    (n_s = sin α_sp·e_r + σ·cos α_sp·e_t, n_r = −sin α_rp·e_r + σ·cos α_rp·e_t; σ = +1 reaction, −1 test): the
    vectors the net force below sums. Fails on a sign or angle error in build_lt_model's rows (seen: α_sp and
    α_rp swapped in lt_system's geometry; σ = +1 in both sets is refused by build_lt_model itself)."""
    solver = b2b.Solver(rig, law)
    g, names, n = solver.model.projection, solver.coordinate_names, rig.n_planets
    geo = set_geometry(rig)
    for s, (set_name, sigma) in enumerate(zip(SETS, (1.0, -1.0), strict=True)):
        angles = (rig.planet_angles_reaction, rig.planet_angles_test)[s]
        for member, offset, radial, alpha in (("sun", 0, 1.0, geo.alpha_sp), ("ring", n, -1.0, geo.alpha_rp)):
            cols = [names.index(f"{set_name}_{member}_{c}") for c in ("x", "y")]
            for p, psi in enumerate(angles):
                e_r, e_t = np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
                expected = radial * math.sin(alpha) * e_r + sigma * math.cos(alpha) * e_t
                np.testing.assert_allclose(g[2 * n * s + offset + p, cols], expected, rtol=0, atol=1e-15)


def _in_phase_rig(rig):
    """Z_s = 18, Z_p = 24, Z_r = 66 (Z_s + 2·Z_p = Z_r, the default GearData fit): N = 3 divides Z_s, so every
    planet's meshes are in phase; the paper's angles stay valid (N divides Z_s + Z_r = 84)."""
    return dataclasses.replace(rig, teeth_sun=18, teeth_planet=24, teeth_ring=66)


@pytest.fixture(scope="module")
def phasing_runs(rig, law):
    """1500 rpm and 100 N·m, mesh forces every T_m/96 (two internal steps of T_m/192: the N-fold symmetry's
    time shift, 2·T_m/3, is then a whole number of steps, and an alias 96·j ± k stays in k's residue class),
    0.2 s settled, then 100 mesh periods. The sequential rig with the LTCA tables; the in-phase rig with the
    analytic stiffness wave (no LTCA build) at its own contact ratios."""
    geo = set_geometry(_in_phase_rig(rig))
    cases = {"sequential": (rig, law),
             "in-phase": (_in_phase_rig(rig), b2b.AnalyticMeshLaw(contact_ratio=(geo.contact_ratio_sp,
                                                                                 geo.contact_ratio_rp)))}
    runs = {}
    for name, (r, mesh_law) in cases.items():
        solver = b2b.Solver(r, mesh_law)
        t_mesh = 1.0 / b2b.mesh_frequency(SPEED, r)
        n_drop, n_periods, per = math.ceil(0.2 / t_mesh), 100, 96
        out = b2b.simulate((n_drop + n_periods) * t_mesh, SPEED, TORQUE, t_mesh / per, solver=solver)
        force = out["mesh_force"][n_drop * per:(n_drop + n_periods) * per]
        assert force.shape[0] == n_periods * per
        runs[name] = (r, _net_load_harmonics(solver, force, n_periods))
    return runs


def _net_load_harmonics(solver, force, n_periods, k_max=7):
    """Per set and central member (sun, ring), per harmonic k = 1..k_max of f_m, relative to N times one mesh's
    amplitude a_k (the mean over the planets): the net force's forward and backward whirl in the carrier frame,
    |z_±k|/(N·a_k/2), and the net torque's (Σ_n F_n) amplitude over N·a_k. F = Σ_n F_n·n_n, n_n from the rows."""
    g, names = solver.model.projection, solver.coordinate_names
    n, size = solver.rig.n_planets, force.shape[0]
    out = {}
    for s, set_name in enumerate(SETS):
        for member, offset in (("sun", 0), ("ring", n)):
            rows = [2 * n * s + offset + p for p in range(n)]
            x, y = (names.index(f"{set_name}_{member}_{c}") for c in ("x", "y"))
            normal = g[rows, x] + 1j * g[rows, y]
            z = np.fft.fft(force[:, rows] @ normal) / size
            torque = np.fft.fft(force[:, rows].sum(axis=1)) / size
            single = 2.0 * np.mean(np.abs(np.fft.fft(force[:, rows], axis=0) / size), axis=1)
            k = np.arange(1, k_max + 1)
            a = single[k * n_periods]
            out[set_name, member] = {"k": k, "single": a, "forward": np.abs(z[k * n_periods]) / (n * a / 2),
                                     "backward": np.abs(z[-k * n_periods]) / (n * a / 2),
                                     "torque": 2.0 * np.abs(torque[k * n_periods]) / (n * a)}
    return out


def test_sequential_phasing_splits_harmonics_into_net_torque_or_net_force(phasing_runs):
    """The paper's rig (Z_s = 16, Z_r = 65, N = 3): k·Z_s ≡ 0 (k = 3, 6) puts N·a_k of torque and no net force on
    sun and ring; k·Z_s ≡ +1 (k = 1, 4, 7) a forward whirl of N·a_k/2 and no torque; ≡ −1 (k = 2, 5) a backward
    one. "No" is < 5e-3 of N·a_k (seen: force ≤ 5e-5, torque ≤ 7e-4; the residue is the settling transient of
    the lightly damped rotational modes, 5e-5 after 0.3 s; at 1e-4 s sampling aliasing lifts it to 8e-3). Fails
    if the phases do not step by Z_s/N (seen: every planet given planet 1's phase offsets: k = 1 net torque 1.0)."""
    r, loads = phasing_runs["sequential"]
    assert b2b.mesh_phasing(r) == "sequential" and b2b.mesh_phasing(r, "test") == "sequential"
    n = r.n_planets
    for (set_name, member), h in loads.items():
        assert np.all(h["single"] > 1.0), f"{set_name} {member}: a harmonic too weak to test: {h['single']}"
        for i, k in enumerate(h["k"]):
            rho = k * r.teeth_sun % n
            got = {key: float(h[key][i]) for key in ("forward", "backward", "torque")}
            present = {0: "torque", 1: "forward", n - 1: "backward"}[rho]
            where = f"{set_name} {member} k={k} (k·Z_s mod N = {rho}): {got}"
            assert abs(got[present] - 1.0) < 5e-3, where
            assert all(v < 5e-3 for key, v in got.items() if key != present), where


def test_in_phase_planets_put_no_net_force_on_the_central_members(phasing_runs):
    """Z_s = 18, N = 3 (mesh_phasing: "in-phase" in both sets): every harmonic puts N·a_k of torque and no net
    force (< 1e-9 of N·a_k; seen ≤ 3e-13: with equal phases the symmetry needs no time shift, it is exact at every
    step). Fails if the planets' phases differ (seen: planet 2's phase offsets shifted by 0.1 cycle: net force
    0.19 at k = 1, up to 0.66)."""
    r, loads = phasing_runs["in-phase"]
    assert b2b.mesh_phasing(r) == "in-phase" and b2b.mesh_phasing(r, "test") == "in-phase"
    for (set_name, member), h in loads.items():
        assert np.all(h["single"] > 1.0), f"{set_name} {member}: a harmonic too weak to test: {h['single']}"
        where = f"{set_name} {member}: " + ", ".join(f"{key} {np.array2string(h[key], precision=3)}"
                                                      for key in ("torque", "forward", "backward"))
        assert np.all(np.abs(h["torque"] - 1.0) < 1e-9), where
        assert np.all(h["forward"] < 1e-9) and np.all(h["backward"] < 1e-9), where


# --- 5. the planet-pass sideband rule in the housing spectra -------------------------------------------------

#: Output samples per carrier period: T_c/10125 = 2.0e-5 s, one internal step per sample. At 1e-4 s (Nyquist
#: 5 kHz) weak lines of the fixed-step integration near 10 kHz (orders 1965, 2094: 3.4e-3, 8e-4 m/s²; they move
#: with the step) fold onto orders 60 and 69 and outgrow the clamped test ring's k = 1 line (4.5e-4 m/s² at 66).
SAMPLES_PER_CARRIER_PERIOD = 10125
CARRIER_PERIODS = 5  # 1.01 s analysed, after one carrier period (0.20 s) of settling


@pytest.fixture(scope="module")
def housing_runs(rig, law):
    """Constant 1500 rpm at 100 and 500 N·m (window off, the file's), and 100 N·m with the sensor window:
    amplitude (m/s²) per integer carrier order of every ring acceleration output over 5 carrier periods."""
    f_c = b2b.carrier_frequency(SPEED, rig)
    per = SAMPLES_PER_CARRIER_PERIOD
    runs = {}
    for torque, window in ((100.0, False), (500.0, False), (100.0, True)):
        # one internal step per sample (T_c/10125 is 1.999995e-5 s at SPEED): off the run time's grid the outputs
        # would be interpolated (dense output), which lifts the weak k = 3 radial orders ~15x
        solver = b2b.Solver(dataclasses.replace(rig, sensor_window=window), law, dt=1.0 / (f_c * per))
        out = b2b.simulate((1 + CARRIER_PERIODS) / f_c, SPEED, torque, 1.0 / (f_c * per), solver=solver)
        runs[torque, window] = {}
        for name in HOUSING + ("test_ring_accel", "reaction_ring_accel"):
            x = out[name][per:(1 + CARRIER_PERIODS) * per]
            assert x.size == CARRIER_PERIODS * per
            spectrum = 2.0 * np.abs(np.fft.rfft(x - x.mean())) / x.size
            runs[torque, window][name] = spectrum[::CARRIER_PERIODS]  # index = carrier order
    return f_c, runs


def _window_lines(rig, spectrum, k):
    """(orders, amplitudes) within ±(N + 1) orders of k·Z_r, and the multiple of N nearest k·Z_r."""
    n, kz = rig.n_planets, k * rig.teeth_ring
    orders = np.arange(kz - n - 1, kz + n + 2)
    return orders, spectrum[orders], n * round(kz / n)


def _listing(orders, amps) -> str:
    return " ".join(f"{o}:{a:.2e}" for o, a in zip(orders, amps, strict=True))


@pytest.mark.parametrize("torque", [100.0, 500.0])
def test_housing_lines_sit_at_the_nearest_multiple_of_the_planet_pass_frequency(rig, housing_runs, torque):
    """Window off: near k·f_m (k = 1, 2; ±(N + 1)·f_c) the largest line of both rings' radial and tangential
    housing acceleration is at the multiple of N·f_c nearest k·Z_r·f_c, orders 66 and 129 (325.9 and 637.0 Hz),
    the next one < 0.1 of it (seen ≤ 1e-3); k = 3 (a pure torque harmonic) at order 195 (963.0 Hz) in the
    tangential reading only. Fails when the phasing no longer turns the carrier frame's whirls into these orders
    (seen: every planet given planet 1's phase offsets: largest line at order 65, the rings' rotation)."""
    f_c, runs = housing_runs
    assert [_window_lines(rig, np.zeros(400), k)[2] for k in (1, 2, 3)] == [66, 129, 195]
    for name in HOUSING:
        spectrum = runs[torque, False][name]
        ks = (1, 2, 3) if name.endswith("tangential") else (1, 2)
        for k in ks:
            orders, amps, expected = _window_lines(rig, spectrum, k)
            top = np.sort(amps)[::-1]
            where = f"{name} at {torque} N.m, k={k}: " + _listing(orders, amps)
            assert orders[np.argmax(amps)] == expected, where
            assert top[1] < 0.1 * top[0], where
            assert abs(expected * f_c - {1: 325.9, 2: 637.0, 3: 963.0}[k]) < 0.05


@pytest.mark.parametrize("torque", [100.0, 500.0])
def test_radial_housing_reading_has_no_line_near_three_mesh_frequencies(rig, housing_runs, torque):
    """k = 3 (3·Z_r ≡ 0 mod N) loads the rings by a torque only, no net force: the radial reading (the ring's
    translation and R·θ̇_r²) shows no line within ±(N + 1)·f_c of 3·f_m, every order < 1e-3 of the k = 1 line (seen
    ≤ 2e-4). The sideband rule has nothing to place here. Fails if a net force appears at 3·f_m (seen: planet 2's
    phase offsets shifted by 0.1 cycle in both sets: 6.6 times the k = 1 line)."""
    _, runs = housing_runs
    for name in ("test_ring_accel_radial", "reaction_ring_accel_radial"):
        spectrum = runs[torque, False][name]
        first = float(np.max(_window_lines(rig, spectrum, 1)[1]))
        _, amps, _ = _window_lines(rig, spectrum, 3)
        assert np.max(amps) < 1e-3 * first, f"{name} at {torque} N.m: {amps} vs k=1 line {first:.2e}"


def test_windowed_sensor_shows_the_same_lines(rig, housing_runs):
    """With sensor_window = true the rings' *_accel outputs are the planet-pass window on the ring–planet forces:
    near k·f_m (k = 1, 2, 3) their largest line is again at orders 66, 129, 195 (the window's structure gives the
    next one 0.80, 0.80, 0.50 of it), while the housing outputs are bit for bit the window-off run's: the window
    changes the readings, not the dynamics. Fails when the N-fold symmetry of planets and window is broken (seen:
    every planet given planet 1's phase offsets: order 65 largest, 62 and 68 next)."""
    _, runs = housing_runs
    on, off = runs[100.0, True], runs[100.0, False]
    for name in HOUSING:
        assert np.array_equal(on[name], off[name]), name
    for name in ("test_ring_accel", "reaction_ring_accel"):
        assert not np.array_equal(on[name], off[name]), name
        for k in (1, 2, 3):
            orders, amps, expected = _window_lines(rig, on[name], k)
            top = np.sort(amps)[::-1]
            where = f"{name} (window), k={k}: " + _listing(orders, amps)
            assert orders[np.argmax(amps)] == expected, where
            assert top[1] < 0.9 * top[0], where

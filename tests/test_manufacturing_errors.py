"""Manufacturing errors (``mesh_errors.py``): the projections on the lines of action against vector
geometry, the pitch pulse, the statics against a linear solve, and the spectral signatures (a pin
error fills the order Z_r that sequential phasing cancels; sun run-out sidebands at f_m ± k(f_s − f_c);
a pitch error's impulse train at multiples of f_s − f_c)."""

import dataclasses
import math

import numpy as np
import pytest

from b2b_planetary import DEFAULT_RIG, MESH_NAMES, AnalyticMeshLaw, Solver, build_model, carrier_frequency, simulate
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.mesh.mesh_errors import error_displacement, mesh_errors
from b2b_planetary.mesh.mesh_law import RING_PLANET, constant_mesh_law
from b2b_planetary.models.model import FREE_DOFS
from b2b_planetary.rig.parameters import SetErrors
from b2b_planetary.runtime import newmark as nm

STEP = 1e-4
TORQUE = 100.0
N_PLANETS = DEFAULT_RIG.n_planets
ZS, ZP, ZR = DEFAULT_RIG.teeth_sun, DEFAULT_RIG.teeth_planet, DEFAULT_RIG.teeth_ring
TEST_SET = 1  # set index of the test set (carrier coordinate 6 after the reaction set's 3 + N)
WAVE = AnalyticMeshLaw()


def _rig(**errors):
    return dataclasses.replace(DEFAULT_RIG, errors_test=SetErrors(**errors))


def _pin(error: float) -> tuple[float, ...]:
    """A pin position error on planet 1 only."""
    return (error,) + (0.0,) * (N_PLANETS - 1)


def _test_meshes(model):
    """Indices of the test set's meshes (their carrier is the test carrier)."""
    carriers = sorted(set(model.mesh_dofs[:, 2]))
    return [j for j in range(model.mesh_dofs.shape[0]) if model.mesh_dofs[j, 2] == carriers[TEST_SET]]


def _line(x: np.ndarray, freq: float, n: int) -> float:
    """Peak amplitude of the line at ``freq`` (Hz) over the last ``n`` samples (a whole number of its periods)."""
    x = x[-n:] - x[-n:].mean()
    return float(2.0 * abs(np.sum(x * np.exp(-2j * math.pi * freq * np.arange(n) * STEP))) / n)


#: One sun revolution relative to the carrier in output steps: Z_s·32 makes the sampling rate 32·f_m, so
#: the aliases of the mesh harmonics above 5 kHz fall on mesh harmonics, not between them (f_m = 312.5 Hz).
SUN_PERIOD_SAMPLES = 32 * ZS


def _speed_with_sun_period(samples: int) -> float:
    """Motor speed (rad/s) at which one sun revolution relative to the carrier lasts ``samples`` output
    steps: a window of whole relative revolutions then holds whole mesh periods (f_m = Z_s·(f_s − f_c))."""
    f_rel = 1.0 / (samples * STEP)
    fc = f_rel * ZS / ZR
    return 2.0 * math.pi * fc * (1.0 + ZR / ZS)


# -- the excitation itself ------------------------------------------------------------------------


def test_runout_and_pin_errors_are_the_projections_on_the_lines_of_action():
    """Each mesh's error equals the member's displacement vector dotted into the mesh's compression
    normal (tilted by the pressure angle from the tangent, toward separation), the tangential part
    signed like the model's rotation coefficient; the carrier's run-out and a pin error move the planet."""
    e_s, e_r, e_c, e_pin = 3e-6, 2e-6, 1.5e-6, 1e-6
    phi_s, phi_r, phi_c = 0.4, -1.1, 2.3
    model = build_model(_rig(sun_runout=e_s, sun_runout_phase=phi_s, ring_runout=e_r, ring_runout_phase=phi_r,
                             carrier_runout=e_c, carrier_runout_phase=phi_c, planet_position=_pin(e_pin)), WAVE)
    coefs, dofs = model.error_tables()
    geo = model.geometry
    rng = np.random.default_rng(1)
    for _ in range(5):
        theta = rng.uniform(-20, 20, model.radii.size)
        e = mesh_errors(theta, coefs, dofs)
        for j in _test_meshes(model):
            centre, planet, carrier = model.mesh_dofs[j]
            n = planet - carrier - 3
            sigma = model.mesh_coefs[j, 0]
            ring = model.mesh_type[j] == RING_PLANET
            big_psi = theta[carrier] + model.planet_angles[TEST_SET, n]
            radial, tangent = np.array([math.cos(big_psi), math.sin(big_psi)]), np.array(
                [-math.sin(big_psi), math.cos(big_psi)])
            alpha = geo.alpha_rp if ring else geo.alpha_sp
            # the central member pushing along this normal compresses the mesh: the separating
            # force points the planet away from the sun and toward the centre from the ring
            normal = (-1.0 if ring else 1.0) * math.sin(alpha) * radial + sigma * math.cos(alpha) * tangent
            e_m, phi = (e_r, phi_r) if ring else (e_s, phi_s)
            member = e_m * np.array([math.cos(theta[centre] + phi), math.sin(theta[centre] + phi)])
            planet_move = e_c * np.array([math.cos(theta[carrier] + phi_c), math.sin(theta[carrier] + phi_c)])
            planet_move += (e_pin if n == 0 else 0.0) * tangent
            expected = (member - planet_move) @ normal
            assert e[j] == pytest.approx(expected, rel=1e-12, abs=1e-18), (j, e[j], expected)
    # the reaction set has no errors
    assert not np.any(coefs[[j for j in range(coefs.shape[0]) if j not in _test_meshes(model)]])


def test_a_tangential_pin_error_is_a_carrier_rotation_seen_by_one_planet():
    """The pin error on each of planet 1's meshes equals the model's carrier coefficient times the error."""
    model = build_model(_rig(planet_position=_pin(2e-6)), WAVE)
    coefs, dofs = model.error_tables()
    e = mesh_errors(np.zeros(model.radii.size), coefs, dofs)
    g = model.projection
    for j in _test_meshes(model):
        carrier, n = model.mesh_dofs[j, 2], model.mesh_dofs[j, 1] - model.mesh_dofs[j, 2] - 3
        assert e[j] == pytest.approx(g[j, carrier] * 2e-6 if n == 0 else 0.0, rel=1e-12, abs=0.0)


@pytest.mark.parametrize("member, tooth", [("sun", 5), ("ring", 40), ("planet2", 7)])
def test_pitch_error_pulse_once_per_relative_revolution(member, tooth):
    """Over one revolution of the member relative to the carrier, each of its meshes sees one pulse of
    height p (−p on a planet's ring mesh: the other flank), area one tooth pitch (trapezoid: base ε,
    top 2 − ε), within half a pitch of where the tooth crosses the planet's line of centres, and centred
    where the model's mesh phase has a pair at the pitch point (under the rigid rotation of the gears)."""
    p = 1e-6
    model = build_model(_rig(pitch_error=p, pitch_error_member=member, pitch_error_tooth=tooth), WAVE)
    coefs, dofs = model.error_tables()
    z = {"sun": ZS, "ring": ZR}.get(member, ZP)
    angles = np.linspace(0.0, 2.0 * math.pi, 40001)[:-1]  # member angle relative to a still carrier
    hit = 0
    for j in _test_meshes(model):
        c, d = coefs[j], dofs[j]
        if c[3] == 0.0:
            continue
        hit += 1
        e = np.array([error_displacement(a, a, 0.0, c) if d[0] == d[1] else error_displacement(0.0, a, 0.0, c)
                      for a in angles])
        sign = np.sign(c[3])
        assert np.max(sign * e) == pytest.approx(p)
        area = np.sum(e) * (angles[1] - angles[0])
        assert area == pytest.approx(sign * p * 2.0 * math.pi / z, rel=1e-3)
        top = angles[sign * e >= p * (1.0 - 1e-9)]  # the pulse's flat top; its middle is the centre
        centre = math.atan2(np.mean(np.sin(top)), np.mean(np.cos(top))) % (2.0 * math.pi)
        n = model.mesh_dofs[j, 1] - model.mesh_dofs[j, 2] - 3
        side = math.pi if (member.startswith("planet") and model.mesh_type[j] != RING_PLANET) else 0.0
        expect = (model.planet_angles[TEST_SET, n] + side - 2.0 * math.pi * tooth / z) % (2.0 * math.pi)
        gap = (centre - expect + math.pi) % (2.0 * math.pi) - math.pi
        assert abs(gap) <= 0.5 * 2.0 * math.pi / z, (j, centre, expect)
        turn = model.rigid / model.radii  # rad of each gear per rad of motor rotation
        s_centre = centre / (turn[d[1]] - turn[d[2]])  # motor angle at which the member is at ``centre``
        phase = np.dot(model.phase_coefs[j], turn[model.phase_dofs[j]]) * s_centre + model.phase_offsets[j]
        residual = (phase - model.pitch_phase[int(model.mesh_type[j])] + 0.5) % 1.0 - 0.5
        assert abs(residual) < 0.01, (j, residual)
    assert hit == (N_PLANETS if member in ("sun", "ring") else 2)


def test_bad_errors_are_refused_with_one_line_messages():
    with pytest.raises(ValueError, match="planet_position must hold 3"):
        Solver(rig=_rig(planet_position=(1e-6, 0.0)), mesh_law=WAVE)
    with pytest.raises(ValueError, match=f"pitch_error_tooth must be in \\[0, {ZS - 1}\\]"):
        Solver(rig=_rig(pitch_error=1e-6, pitch_error_member="sun", pitch_error_tooth=ZS), mesh_law=WAVE)
    with pytest.raises(ValueError, match="pitch_error_member"):
        Solver(rig=_rig(pitch_error=1e-6, pitch_error_member=f"planet{N_PLANETS + 1}"), mesh_law=WAVE)
    # ... and when the rig is made, so that a gearbox file is refused in one line before any build:
    # a tooth index beyond the member's teeth (also with no pitch error), a planet not written as planetK
    with pytest.raises(ValueError, match=f"Rig.errors_test.pitch_error_tooth must be in \\[0, {ZR - 1}\\]"):
        _rig(pitch_error_member="ring", pitch_error_tooth=ZR)
    for name in ("planet01", "planet0", "planet"):
        with pytest.raises(ValueError, match="pitch_error_member must be 'sun', 'ring' or 'planetK'"):
            SetErrors(pitch_error=1e-6, pitch_error_member=name)
    # high-contact-ratio teeth (long addenda, 17.2 deg): the pulse of area one pitch does not exist for ε >= 2
    tall = dataclasses.replace(DEFAULT_RIG.gears, addendum_sun=1.3, addendum_planet=1.3, addendum_ring=1.3,
                               pressure_angle=0.30, module=3.833e-3 / math.cos(0.30))
    with pytest.raises(ValueError, match="single-pitch error is modelled for contact ratios below 2"):
        dataclasses.replace(DEFAULT_RIG, gears=tall, errors_test=SetErrors(pitch_error=1e-6))
    dataclasses.replace(DEFAULT_RIG, gears=tall, errors_test=SetErrors(sun_runout=1e-6))  # other errors: fine


# -- statics and the integrator ---------------------------------------------------------------------


def test_pin_error_statics_match_a_linear_solve_and_the_dynamics_keep_them():
    """Constant mesh stiffness: the statics with a pin error equal the linear solve of
    K·u = F − G^T·k·e (the error as an equivalent offset, e = G's carrier column on planet 1's
    meshes); the errored planet carries more; a dynamic run (constant k and e: no excitation) stays there."""
    k = (4e8, 6e8)
    law = AnalyticMeshLaw(k_min=k, k_max=k)
    e_pin = 0.3e-6
    solver = Solver(rig=_rig(planet_position=_pin(e_pin)), mesh_law=law)
    m = solver.model
    state = solver.initial_state(0.0, TORQUE)
    f_static = np.array([solver.outputs(state)[f"mesh_force_{name}"] for name in MESH_NAMES])

    g = m.projection
    kv = np.array([k[int(t)] for t in m.mesh_type])
    e = np.zeros(g.shape[0])
    for j in _test_meshes(m):
        if m.mesh_dofs[j, 1] - m.mesh_dofs[j, 2] - 3 == 0:
            e[j] = g[j, m.mesh_dofs[j, 2]] * e_pin
    free = np.array(FREE_DOFS)
    kk = m.stiffness_matrix(kv)
    rhs = m.force_per_torque * TORQUE - g.T @ (kv * e)
    u = np.zeros(g.shape[1])
    u[free] = np.linalg.solve(kk[np.ix_(free, free)], rhs[free])
    f_linear = kv * (g @ u + e)
    np.testing.assert_allclose(f_static, f_linear, rtol=1e-9)

    # Closed form: a free planet balances its two meshes (f_sp = f_rp), so each planet path is the two
    # meshes in series, compressed by delta_sp + delta_rp = (common to all planets) + pin error·(cos a_sp
    # + cos a_rp); the ring torque fixes the sum of the paths' forces, so planet 1 takes (N-1)/N of
    # k_series·e_path more and the others 1/N of it less each.
    ring = [j for j in _test_meshes(m) if m.mesh_type[j] == RING_PLANET]
    load = m.mesh_load(TORQUE)
    k_series = 1.0 / (1.0 / k[0] + 1.0 / k[1])
    e_path = e_pin * (m.geometry.cos_alpha_sp + m.geometry.cos_alpha_rp)
    expected = load + k_series * e_path * (np.array([N_PLANETS - 1.0] + [-1.0] * (N_PLANETS - 1)) / N_PLANETS)
    np.testing.assert_allclose(f_static[ring], expected, rtol=1e-9)
    sun = [j for j in _test_meshes(m) if m.mesh_type[j] != RING_PLANET]
    np.testing.assert_allclose(f_static[sun], expected, rtol=1e-9)
    extra = f_static[ring[0]] - load
    print(f"pin {e_pin * 1e6:g} um: planet 1 +{extra:.2f} N = {extra / (k_series * e_pin):.4f} k_series*e")

    w = 1500.0 * RAD_S_PER_RPM
    r = simulate(0.02, w, TORQUE, STEP, rig=solver.rig, mesh_law=law)
    static_w = Solver(rig=solver.rig, mesh_law=law).initial_state(w, TORQUE)
    f0 = np.array([Solver(rig=solver.rig, mesh_law=law).outputs(static_w)[f"mesh_force_{n}"] for n in MESH_NAMES])
    np.testing.assert_allclose(r["mesh_force"][-1], f0, rtol=1e-7)
    np.testing.assert_allclose(r["mesh_force"][-1], f_linear, rtol=1e-7)


def _assert_kernel_matches_numpy(rig) -> dict:
    """A 4 ms run of ``rig`` (1500 rpm, the analytic wave): the compiled kernel agrees with the numpy
    reference to 1e-8 of each output's scale; returns the compiled run."""
    w = 1500.0 * RAD_S_PER_RPM
    a = simulate(0.004, w, TORQUE, STEP, rig=rig, mesh_law=WAVE)
    b = simulate(0.004, w, TORQUE, STEP, rig=rig, mesh_law=WAVE, backend="numpy")
    for key in ("mesh_force", "test_ring_accel", "motor_torque"):
        scale = np.max(np.abs(a[key]))
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-8 * scale)
    return a


def test_compiled_kernel_and_numpy_reference_agree_with_every_error():
    rig = _rig(planet_position=_pin(0.2e-6), sun_runout=0.3e-6, sun_runout_phase=0.5, ring_runout=0.2e-6,
               carrier_runout=0.1e-6, pitch_error=0.3e-6, pitch_error_member="sun", pitch_error_tooth=2)
    _assert_kernel_matches_numpy(rig)


def test_zero_errors_give_the_error_free_run_bit_for_bit():
    rig = _rig(planet_position=(0.0,) * N_PLANETS, sun_runout_phase=1.0)
    w = 1500.0 * RAD_S_PER_RPM
    a = simulate(0.01, w, TORQUE, STEP, mesh_law=WAVE)
    b = simulate(0.01, w, TORQUE, STEP, rig=rig, mesh_law=WAVE)
    for key in ("mesh_force", "test_ring_accel", "transmission_error"):
        assert np.array_equal(a[key], b[key])


# -- spectral signatures (analytic stiffness wave) ---------------------------------------------------


@pytest.mark.parametrize("error", [0.5e-6, 20e-6])
def test_pin_error_fills_the_order_that_sequential_phasing_cancels(error):
    """Ideal planets: no line at order Z_r (N does not divide Z_r); planet 1's pin off by ``error``
    puts one there, of the size of the neighbouring allowed lines."""
    w = 1500.0 * RAD_S_PER_RPM  # 1/fc = 2025 output steps: one carrier revolution on whole samples
    fc = carrier_frequency(w)
    n = int(round(1.0 / (fc * STEP)))
    amps = {}
    for e in (0.0, error):
        r = simulate(0.1 + n * STEP + 2 * STEP, w, TORQUE, STEP, rig=_rig(planet_position=_pin(e)), mesh_law=WAVE)
        x = r["test_ring_accel"]
        amps[e] = {o: _line(x, o * fc, n) for o in range(ZR - 6, ZR + 7)}
    top = max(amps[0.0].values())
    allowed = 3 * round(ZR / 3)
    print(f"pin {error * 1e6:g} um, order {ZR}: {amps[0.0][ZR]:.2e} -> {amps[error][ZR]:.3f} m/s2; "
          f"order {allowed}: {amps[0.0][allowed]:.3f} -> {amps[error][allowed]:.3f}")
    assert amps[0.0][ZR] < 1e-3 * top
    assert amps[error][ZR] > 0.05 * top
    assert amps[error][ZR] > 100.0 * amps[0.0][ZR]


def test_sun_runout_gives_sidebands_at_the_sun_rotation_relative_to_the_carrier():
    """Sun run-out modulates each sun mesh once per sun revolution relative to the carrier:
    a line at f_s − f_c and sidebands f_m ± (f_s − f_c) that the ideal mesh force lacks."""
    samples = SUN_PERIOD_SAMPLES
    w = _speed_with_sun_period(samples)
    f_rel = 1.0 / (samples * STEP)
    fm = ZS * f_rel
    n = 4 * samples
    amps = {}
    for e in (0.0, 1e-6):
        r = simulate(0.1 + n * STEP + 2 * STEP, w, TORQUE, STEP, rig=_rig(sun_runout=e), mesh_law=WAVE)
        x = r["mesh_force"][:, _test_meshes(build_model(DEFAULT_RIG, WAVE))[0]]
        amps[e] = {k: _line(x, fm + k * f_rel, n) for k in (-2, -1, 0, 1, 2)} | {"rel": _line(x, f_rel, n)}
    print("sun run-out 1 um, sun mesh force (N):", {k: (round(amps[0.0][k], 4), round(amps[1e-6][k], 3))
                                                     for k in amps[0.0]})
    for k in (-2, -1, 1, 2, "rel"):
        assert amps[0.0][k] < 1e-4 * amps[0.0][0]
    # a sinusoidal error times the stiffness wave: first-order sidebands; the second order only
    # through the contact's non-linearity (measured ~1e4 times smaller)
    for k in (-1, 1, "rel"):
        assert amps[1e-6][k] > 0.1 * amps[0.0][0]
    assert amps[1e-6][2] > 3.0 * amps[0.0][2]


def test_single_pitch_error_gives_an_impulse_train_once_per_relative_revolution():
    """A sun tooth with a pitch error meets a planet once per relative sun revolution: the sun mesh
    force gets lines at every multiple of f_s − f_c (a short pulse: a broad, slowly falling comb)."""
    samples = SUN_PERIOD_SAMPLES
    w = _speed_with_sun_period(samples)
    f_rel = 1.0 / (samples * STEP)
    n = 4 * samples
    amps = {}
    for p in (0.0, 0.5e-6):
        r = simulate(0.1 + n * STEP + 2 * STEP, w, TORQUE, STEP, mesh_law=WAVE,
                     rig=_rig(pitch_error=p, pitch_error_member="sun", pitch_error_tooth=3))
        x = r["mesh_force"][:, _test_meshes(build_model(DEFAULT_RIG, WAVE))[0]]
        amps[p] = np.array([_line(x, k * f_rel, n) for k in range(1, 2 * ZS + 1)])
    comb = [k - 1 for k in range(1, 2 * ZS + 1) if k % ZS]  # the multiples of f_rel that are not mesh lines
    print("pitch 0.5 um, sun mesh force at k*(fs-fc), k=1..8 (N):", np.round(amps[0.5e-6][:8], 2))
    fm_line = amps[0.0][ZS - 1]
    assert np.all(amps[0.0][comb] < 1e-3 * fm_line)
    first = comb[:ZS // 2]
    assert np.all(amps[0.5e-6][first] > 5.0 * amps[0.0][first])
    assert np.all(amps[0.5e-6][first] > 2e-2 * fm_line)
    assert np.sum(amps[0.5e-6][comb]) > 20.0 * np.sum(amps[0.0][comb])


def test_slow_run_with_sun_runout_follows_the_statics_at_each_angle():
    """Quasi-static: turning slowly, the mesh forces under a sun run-out (the error turning with the
    sun) are the static equilibria at each motor angle, solved by the numpy statics."""
    law = constant_mesh_law()
    rig = _rig(sun_runout=0.5e-6, sun_runout_phase=0.7)
    w, t_end = 2.0, 0.5  # rad/s: the run-out turns 1 rad (relative to the carrier ~0.8 rad)
    solver = Solver(rig=rig, mesh_law=law)
    r = simulate(t_end, w, TORQUE, 0.05, solver=solver)
    spread = np.ptp(r["mesh_force"], axis=0)
    assert np.max(spread) > 10.0  # the run-out moves the sun meshes' forces by tens of N over the run
    for i in (4, 10):
        state = solver.initial_state(w, TORQUE)
        state[nm.I_S] = w * r["time"][i]
        state[nm.I_U:nm.I_U + len(MESH_NAMES)] = solver.static_equilibrium(TORQUE, motor_angle=state[nm.I_S])
        f_static = np.array([solver.outputs(state)[f"mesh_force_{n}"] for n in MESH_NAMES])
        np.testing.assert_allclose(r["mesh_force"][i], f_static, rtol=0, atol=1e-4 * np.max(np.abs(f_static)))


def test_errors_on_a_four_planet_rig():
    """The error rows follow the planet count: on a 4-planet rig (16/24/64) a pin error on planet 1
    shares out as (N-1)/N and 1/N of k_series·e_path, and the compiled kernel agrees with the numpy
    reference with every error switched on."""
    angles = tuple(2.0 * math.pi * k / 4 for k in range(4))
    four = dataclasses.replace(DEFAULT_RIG, teeth_ring=64, planet_angles_reaction=angles,
                               planet_angles_test=tuple(a + math.pi / 4 for a in angles))
    k = (4e8, 6e8)
    e_pin = 0.3e-6
    solver = Solver(rig=dataclasses.replace(four, errors_test=SetErrors(planet_position=(e_pin, 0.0, 0.0, 0.0))),
                    mesh_law=AnalyticMeshLaw(k_min=k, k_max=k))
    m = solver.model
    forces = solver.outputs(solver.initial_state(0.0, TORQUE))
    ring = [forces[f"mesh_force_test_ring_planet{n}"] for n in range(1, 5)]
    k_series = 1.0 / (1.0 / k[0] + 1.0 / k[1])
    e_path = e_pin * (m.geometry.cos_alpha_sp + m.geometry.cos_alpha_rp)
    expected = m.mesh_load(TORQUE) + k_series * e_path * np.array([3.0, -1.0, -1.0, -1.0]) / 4.0
    np.testing.assert_allclose(ring, expected, rtol=1e-9)

    rig = dataclasses.replace(four, errors_test=SetErrors(
        planet_position=(0.2e-6, 0.0, -0.1e-6, 0.0), sun_runout=0.3e-6, sun_runout_phase=0.5, ring_runout=0.2e-6,
        carrier_runout=0.1e-6, pitch_error=0.3e-6, pitch_error_member="planet4", pitch_error_tooth=2))
    assert _assert_kernel_matches_numpy(rig)["mesh_force"].shape[1] == 16


def test_statics_at_zero_arm_torque_include_the_errors():
    """0 N·m is a valid input: with pin errors the equilibrium is not u = 0 (that left 8.6 kN unbalanced with
    ±10 µm); the free reaction ring turns until no mesh is loaded, and the residual vanishes."""
    from b2b_planetary.solvers.newmark_reference import mesh_state_numpy

    rig = dataclasses.replace(DEFAULT_RIG, errors_reaction=SetErrors(planet_position=(10e-6, 0.0, -10e-6)))
    solver = Solver(rig=rig, mesh_law=constant_mesh_law())
    m = solver.model
    u = solver.static_equilibrium(0.0)
    f, _, _, _ = mesh_state_numpy(u, 0.0, solver._data())
    residual = (m.k_struct @ u + m.projection.T @ f)[list(m.free_dofs)]
    assert np.max(np.abs(u)) > 1e-6 and np.max(np.abs(residual)) < 1e-6, (np.max(np.abs(u)), residual)

"""Modal analysis: one rigid-body mode with the kinematic ratios, repeated planet modes."""

import numpy as np
import pytest

from b2b_planetary import COORDINATE_NAMES, DEFAULT_RIG, AnalyticMeshLaw, constant_mesh_law, modal_analysis
from b2b_planetary.models.model import build_model

LAW = AnalyticMeshLaw()


def test_exactly_one_rigid_body_mode_with_kinematic_ratios():
    res = modal_analysis(100.0, mesh_law=LAW)
    f = res.frequencies
    assert f[0] == 0.0
    assert f[1] > 50.0  # the next mode is a real vibration mode
    model = build_model(DEFAULT_RIG, LAW)
    theta = res.shapes[:, 0] / model.radii
    theta = theta / theta[COORDINATE_NAMES.index("reaction_sun")]
    zs, zp, zr = DEFAULT_RIG.teeth_sun, DEFAULT_RIG.teeth_planet, DEFAULT_RIG.teeth_ring
    carrier = zs / (zs + zr)                     # ring held: w_c = w_s / (1 + Z_r/Z_s)
    planet = carrier * (1.0 - zr / zp)           # absolute planet speed, rolling inside the ring
    expected = np.array([carrier, 0.0, 1.0, planet, planet, planet] * 2)
    np.testing.assert_allclose(theta, expected, atol=1e-9)


def test_planet_modes_repeated_with_central_members_at_rest():
    res = modal_analysis(100.0, mesh_law=constant_mesh_law())
    f = res.frequencies
    # identical sets, N = 3: planet modes of multiplicity N - 1 in each set -> 4 equal frequencies
    groups = []
    for i in range(1, 12):
        if groups and abs(f[i] - f[groups[-1][-1]]) < 1e-6 * f[i]:
            groups[-1].append(i)
        else:
            groups.append([i])
    repeated = [g for g in groups if len(g) > 1]
    assert len(repeated) == 1 and len(repeated[0]) == 2 * (DEFAULT_RIG.n_planets - 1)
    central = [COORDINATE_NAMES.index(f"{s}_{c}") for s in ("reaction", "test") for c in ("carrier", "ring", "sun")]
    for i in repeated[0]:
        shape = res.shapes[:, i]
        assert np.max(np.abs(shape[central])) < 1e-8 * np.max(np.abs(shape))
        # in each set, the planet motions of a planet mode sum to zero (no net force on the centre)
        for o in (3, 9):
            assert abs(shape[o:o + 3].sum()) < 1e-8 * np.max(np.abs(shape))


@pytest.mark.parametrize("torque", [100.0, 900.0])  # 900 N·m: the hung weights' inertia on the reaction ring
def test_modal_energies_from_each_springs_own_formula(torque):
    """Per mode, recomputed outside modal.py: the strain energy ½·φᵀKφ equals ω²·½·φᵀMφ (Rayleigh
    quotient, K and M from the model at the law's mean stiffness under the mesh load T/(N·r_br)); the
    springs' strain energies, each from its own formula (a shaft or support ½·k·Δθ² with θ = x/r, r the
    gear's base radius or the centre distance; a mesh ½·k·δ² with δ = G·x), sum to it; and modal.py's
    strain and kinetic shares are these numbers over their totals. The rigid-body mode stores none."""
    from b2b_planetary.geometry.gear_geometry import set_geometry
    from b2b_planetary.mesh.mesh_law import RING_PLANET, SUN_PLANET

    rig = DEFAULT_RIG
    res = modal_analysis(torque, mesh_law=LAW)
    model = build_model(rig, LAW)
    geo = set_geometry(rig)
    load = torque / (rig.n_planets * geo.rb_ring)
    k_sp, k_rp = LAW.mean_stiffness(SUN_PLANET, load), LAW.mean_stiffness(RING_PLANET, load)
    n = rig.n_planets
    k_mesh = np.array(([k_sp] * n + [k_rp] * n) * 2)
    np.testing.assert_allclose(res.mesh_stiffness, k_mesh, rtol=1e-12)
    kk = model.stiffness_matrix(k_mesh)
    mass = model.mass_at(torque)
    g = model.projection
    radius = {"sun": geo.rb_sun, "carrier": geo.centre_distance, "ring": geo.rb_ring}
    names = COORDINATE_NAMES

    def theta(x, member):
        return x[names.index(member)] / radius[member.split("_")[1]]

    assert res.spring_names[:4] == ("sun_shaft", "carrier_shaft", "test_ring_support", "reaction_ring_support")
    omega = 2 * np.pi * res.frequencies
    for i in range(len(omega)):
        x = res.shapes[:, i]
        strain = 0.5 * x @ kk @ x
        kinetic = 0.5 * omega[i] ** 2 * mass * x**2  # per coordinate, at the mode's frequency
        springs = np.concatenate([
            [0.5 * rig.k_sun_shaft * (theta(x, "reaction_sun") - theta(x, "test_sun")) ** 2,
             0.5 * rig.k_carrier_shaft * (theta(x, "reaction_carrier") - theta(x, "test_carrier")) ** 2,
             0.5 * rig.k_test_ring_support * theta(x, "test_ring") ** 2,
             0.5 * rig.k_reaction_ring_support * theta(x, "reaction_ring") ** 2],
            0.5 * k_mesh * (g @ x) ** 2])
        scale = 0.5 * np.max(np.diag(kk)) * (x @ x)  # the size of a strain energy of this shape
        if i == 0:  # rigid-body mode: no strain, no frequency
            assert res.frequencies[0] == 0.0 and strain < 1e-12 * scale and np.all(springs < 1e-12 * scale)
            assert np.all(res.strain_share[0] == 0.0)
            continue
        assert strain == pytest.approx(kinetic.sum(), rel=1e-9), i  # Rayleigh: φᵀKφ = ω²·φᵀMφ
        assert springs.sum() == pytest.approx(strain, rel=1e-9), i
        np.testing.assert_allclose(res.strain_share[i], springs / strain, rtol=0, atol=1e-9, err_msg=str(i))
        np.testing.assert_allclose(res.kinetic_share[i], kinetic / kinetic.sum(), rtol=0, atol=1e-9,
                                   err_msg=str(i))


def test_frequencies_rise_with_mesh_stiffness():
    soft = modal_analysis(100.0, mesh_law=constant_mesh_law(2e8, 3e8)).frequencies
    stiff = modal_analysis(100.0, mesh_law=constant_mesh_law(4e8, 6e8)).frequencies
    assert np.all(stiff[1:] >= soft[1:] * (1 - 1e-12))


def test_bad_torque():
    with pytest.raises(ValueError, match="arm_torque"):
        modal_analysis(float("nan"), mesh_law=LAW)


@pytest.mark.parametrize("teeth, expected", [((16, 24, 64), 0.5), ((17, 23, 63), 0.0)])
def test_sun_ring_phase_of_unshifted_planets(teeth, expected):
    """Across the planet a tooth faces a tooth (even Z_p) or a gap (odd Z_p): the sun and ring
    meshes of one planet are half a cycle apart, or in phase (Parker & Lin 2004)."""
    import dataclasses

    from b2b_planetary import GearData
    from b2b_planetary.geometry.gear_geometry import set_geometry
    from b2b_planetary.models.model import sun_ring_phase

    zs, zp, zr = teeth
    four = tuple(k * np.pi / 2 for k in range(4))  # Z_s + Z_r = 80 assembles 4 planets, not 3
    rig = dataclasses.replace(DEFAULT_RIG, teeth_sun=zs, teeth_planet=zp, teeth_ring=zr,
                              gears=GearData(x_sun=0.0, x_planet=0.0), planet_angles_reaction=four,
                              planet_angles_test=four)
    gamma = sun_ring_phase(set_geometry(rig), zp)
    assert min(abs(gamma - expected), 1 - abs(gamma - expected)) < 1e-9

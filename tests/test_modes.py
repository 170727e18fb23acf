"""Modal analysis: one rigid-body mode with the kinematic ratios, repeated planet modes."""

import numpy as np
import pytest

from b2b_planetary import COORDINATE_NAMES, DEFAULT_RIG, AnalyticMeshLaw, constant_mesh_law, modal_analysis
from b2b_planetary.model import build_model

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


def test_energy_shares_are_distributions():
    res = modal_analysis(100.0, mesh_law=LAW)
    np.testing.assert_allclose(res.kinetic_share.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(res.strain_share[1:].sum(axis=1), 1.0, atol=1e-12)
    assert np.all(res.strain_share[0] == 0.0)  # rigid-body mode stores no strain energy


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
    from b2b_planetary.gear_geometry import set_geometry
    from b2b_planetary.model import sun_ring_phase

    zs, zp, zr = teeth
    four = tuple(k * np.pi / 2 for k in range(4))  # Z_s + Z_r = 80 assembles 4 planets, not 3
    rig = dataclasses.replace(DEFAULT_RIG, teeth_sun=zs, teeth_planet=zp, teeth_ring=zr,
                              gears=GearData(x_sun=0.0, x_planet=0.0), planet_angles_reaction=four,
                              planet_angles_test=four)
    gamma = sun_ring_phase(set_geometry(rig), zp)
    assert min(abs(gamma - expected), 1 - abs(gamma - expected)) < 1e-9

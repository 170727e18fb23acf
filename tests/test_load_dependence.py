"""Load dependence of the ring spectrum with the LTCA mesh law (paper, Figs. 9–11).

The paper: more torque -> wider double contact -> the spectral weight moves from 1×fm to 2×fm.
The quasi-static half of that chain holds for the planet's series path (checked below). The dynamic
half, measured on the simulated test-ring acceleration at 1500 rpm, comes out of this model in part:
the 2×/1× ratio rises at every load step, but 2× never dominates (see the xfail's reason).
"""


import numpy as np
import pytest

from b2b_planetary import DEFAULT_RIG, build_model, carrier_frequency, simulate
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.mesh import mesh_tables as mt
from b2b_planetary.modes.mesh_lines import planet_path, predicted_lines

STEP = 1e-4
SPEED = 1500.0 * RAD_S_PER_RPM
TORQUES = (100.0, 300.0, 500.0, 700.0, 900.0)   # the paper's (Fig. 11)


def _harmonics(x: np.ndarray, n: int = 2) -> np.ndarray:
    a = np.abs(np.fft.rfft(x - x.mean())) * 2.0 / x.size
    return a[1:n + 1]


def test_second_harmonic_of_the_series_path_grows_with_load():
    """The paper's quasi-static half: more load, more double contact, the 2nd/1st harmonic ratio of the planet's
    series path (sun–planet with ring–planet, what the ring force follows) rises at every load step (0.386, 0.394,
    0.398, 0.400, 0.402 with the identified gears), though of the two meshes alone only the ring–planet one has
    its first harmonic falling and its second rising (tests/test_identification.py)."""
    path = [planet_path(t).series_stiffness_ratio for t in TORQUES]
    assert np.all(np.diff(path) > 0), path


@pytest.fixture(scope="module")
def spectra():
    fc = carrier_frequency(SPEED)
    fm = 65 * fc
    law = mt.ltca_mesh_law()
    out = {}
    for t in TORQUES:
        r = simulate(0.3 + 6.0 / fc + 0.01, SPEED, t, STEP, mesh_law=law, dt=2e-5)
        x = r["test_ring_accel"][int(round(0.3 / STEP)):]
        n = int(round(int(x.size * STEP * fc) / fc / STEP))    # whole carrier periods: lines on bins
        x = x[:n] - x[:n].mean()
        amp = np.abs(np.fft.rfft(x)) * 2.0 / n
        f = np.fft.rfftfreq(n, STEP)
        lines = []
        for k in (1, 2):
            band = (f > (k - 0.15) * fm) & (f < (k + 0.15) * fm)
            i = np.argmax(amp[band])
            lines.append((f[band][i], amp[band][i]))
        out[t] = lines
    return fc, out


def test_largest_lines_sit_on_the_planet_pass_sidebands(spectra):
    fc, out = spectra
    for lines in out.values():
        for k, (f, _) in zip((1, 2), lines, strict=True):
            assert f / fc == pytest.approx(3 * round(65 * k / 3), abs=1e-6)


def test_line_amplitudes_grow_with_load(spectra):
    _, out = spectra
    for k in (0, 1):
        amps = [out[t][k][1] for t in TORQUES]
        assert np.all(np.diff(amps) > 0)


def test_first_two_mesh_harmonics_leave_the_central_members_alone():
    """The premise of the planet-path prediction: the planets' k×fm forces cancel on sun, ring
    and carrier for k = 1, 2 (mesh phase offsets n·Z/3 of a cycle), not for k = 3."""
    m = build_model(DEFAULT_RIG, mt.ltca_mesh_law())
    for meshes in (slice(6, 9), slice(9, 12)):      # test set: sun–planet, ring–planet
        offsets = m.phase_offsets[meshes]
        net = [abs(np.sum(np.exp(2j * np.pi * k * offsets))) for k in (1, 2, 3)]
        assert net[0] < 1e-9 and net[1] < 1e-9 and net[2] == pytest.approx(3.0)


def test_undamped_path_force_follows_the_series_stiffness():
    """First order: F = k_ser·Δ, so the force's 2nd/1st harmonic ratio is the series stiffness's."""
    for t in TORQUES:
        p = planet_path(t)
        a1, a2 = p.harmonics(p.ring_force)
        assert np.mean(p.ring_force) == pytest.approx(p.mean_load, rel=1e-9)
        assert a2 / a1 == pytest.approx(p.series_stiffness_ratio, rel=0.05)


def test_planet_path_predicts_the_ring_lines(spectra):
    """A second route to the two lines: one planet's damped load path (central members still, its
    mesh dampers and inertia) through the sensor's window, against the full 12-DOF run. 1×fm
    agrees to < 1 %; 2×fm to 0–6 %, the share the 3×fm motion of the central members (where the
    planets act in phase) feeds back through the time-varying stiffness."""
    _, out = spectra
    for t in TORQUES:
        a1, a2 = predicted_lines(t, SPEED)
        assert out[t][0][1] == pytest.approx(a1, rel=0.03)
        assert out[t][1][1] == pytest.approx(a2, rel=0.15)


def _ratios(spectra) -> list[float]:
    _, out = spectra
    return [out[t][1][1] / out[t][0][1] for t in TORQUES]


def test_2x_over_1x_is_higher_under_load_than_at_100_nm(spectra):
    """The weaker form of Fig. 11's move: 2×fm/1×fm at 500 and 900 N·m above its 100 N·m value."""
    ratio = _ratios(spectra)
    assert ratio[2] > ratio[0] and ratio[-1] > ratio[0], ratio


def test_spectral_weight_moves_from_1x_to_2x_mesh_frequency(spectra):
    """Fig. 11: as the load grows, the spectral weight moves from 1×fm to 2×fm: the ratio rises at every step."""
    ratio = _ratios(spectra)
    assert np.all(np.diff(ratio) > 0), ratio


@pytest.mark.xfail(strict=True, reason=(
    "not reproduced by this model: 2×fm/1×fm of the test-ring acceleration rises 0.390, 0.420, 0.437, 0.449, "
    "0.458 at 100...900 N·m (1500 rpm, LTCA law, identified gears), below 1; of the 40 best-ranked designs of "
    "the identification one has 1×fm dominant at 100 N·m and 2×fm at 900 N·m (0.46 -> 1.05), outside the best "
    "tier (it misses Figs. 5 and 10 and the ring/sun ratio)"))
def test_2x_dominates_at_900_nm(spectra):
    """Fig. 11 at 900 N·m: the line near 2×fm is larger than the one near 1×fm."""
    assert _ratios(spectra)[-1] > 1.0, _ratios(spectra)

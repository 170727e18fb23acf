"""Signal processing on synthetic signals of known content."""

import math

import numpy as np
import pytest

from harness import signal as sig

FS = 10_000.0
#: The synthetic gearbox the signals stand for: Z_r, N, and its carrier frequency at 25 Hz sun speed.
Z_R, N_P = 65, 3
FC = 25.0 / (1.0 + 65.0 / 16.0)  # Hz
GEARBOX = {"teeth_ring": Z_R, "n_planets": N_P}


def _carrier_periods(n: int) -> np.ndarray:
    """Sample times covering exactly n carrier periods (so carrier orders fall on bins)."""
    n_samples = int(round(n / FC * FS))
    return np.arange(n_samples) / FS


@pytest.mark.parametrize("amplitude, freq", [(1.0, 100.0), (17.5, 320.0), (0.3, 2000.0)])
def test_pure_sine_on_bin_reads_its_amplitude(amplitude, freq):
    t = np.arange(10_000) / FS  # 1 s: 1 Hz bins, freq on a bin
    spec = sig.amplitude_spectrum(amplitude * np.sin(2 * math.pi * freq * t + 0.7), FS)
    j = int(np.argmax(spec.amp))
    assert spec.freq[j] == pytest.approx(freq)
    assert spec.amp[j] == pytest.approx(amplitude, rel=1e-3)


def test_off_bin_sine_within_hann_scalloping_loss():
    t = np.arange(10_000) / FS
    spec = sig.amplitude_spectrum(2.0 * np.sin(2 * math.pi * 100.5 * t), FS)
    peak = spec.amp.max()
    assert 2.0 * 10 ** (-1.43 / 20) <= peak <= 2.0  # worst case half a bin off: -1.42 dB


def test_spectrum_removes_mean_and_keeps_units():
    t = np.arange(4096) / FS
    spec = sig.amplitude_spectrum(5.0 + 0 * t, FS)
    assert spec.amp.max() < 1e-9
    assert spec.resolution == pytest.approx(FS / 4096)


def _sideband_signal(t: np.ndarray) -> np.ndarray:
    """Ring-mesh vibration seen through a Hann planet-pass window (McFadden & Smith).

    Three planets, sequentially phased: planet n meshes at phase Z_r·psi_n, passes the sensor at
    carrier angle psi_n. Lines appear only at multiples of 3·fc, the largest at 66·fc near 65·fc.
    """
    theta_c = 2 * math.pi * FC * t
    x = np.zeros_like(t)
    for n in range(3):
        psi = 2 * math.pi * n / 3
        rel = np.mod(theta_c + psi + math.pi, 2 * math.pi) - math.pi  # planet angle from the sensor
        # Hann window of full width 2·pi/3: one planet seen at a time.
        window = np.where(np.abs(rel) < math.pi / 3, 0.5 * (1 + np.cos(3 * rel)), 0.0)
        x += window * np.sin(65 * theta_c + 65 * psi)
    return x


def test_sideband_finder_on_synthetic_planet_pass():
    t = _carrier_periods(8)
    spec = sig.amplitude_spectrum(_sideband_signal(t), FS)
    families = sig.find_sidebands(spec, FC, harmonics=(1,), **GEARBOX)
    (fam,) = families
    assert fam.largest.order == 66
    assert fam.largest_is_expected
    assert fam.largest.freq == pytest.approx(66 * FC, abs=spec.resolution)
    # Only multiples of N·fc survive the planet sum: every listed line is a multiple of 3.
    assert len(fam.lines) >= 3
    assert all(line.multiple_of_n for line in fam.lines)
    assert {63, 66, 69} <= {line.order for line in fam.lines}
    assert fam.largest.offset == 1


def test_sideband_finder_flags_non_multiples():
    # One planet only: every carrier order appears, most are not multiples of 3.
    t = _carrier_periods(8)
    theta_c = 2 * math.pi * FC * t
    x = (1 + 0.5 * np.cos(theta_c)) * np.sin(65 * theta_c)
    (fam,) = sig.find_sidebands(sig.amplitude_spectrum(x, FS), FC, harmonics=(1,), **GEARBOX)
    orders = {line.order: line for line in fam.lines}
    assert fam.largest.order == 65 and not fam.largest.multiple_of_n
    assert {64, 65, 66} <= set(orders)
    assert orders[66].multiple_of_n and not orders[64].multiple_of_n


@pytest.mark.parametrize("k, expected", [(1, 66), (2, 129), (3, 195), (4, 261)])
def test_expected_largest_order(k, expected):
    assert sig.expected_largest_order(k, Z_R, N_P) == expected


def test_harmonic_ratio():
    t = _carrier_periods(8)
    fm = 65 * FC
    x = 2.0 * np.sin(2 * math.pi * 66 * FC * t) + 3.0 * np.sin(2 * math.pi * 129 * FC * t)
    spec = sig.amplitude_spectrum(x, FS)
    assert sig.harmonic_ratio(spec, fm, FC) == pytest.approx(1.5, rel=1e-3)


def test_whole_carrier_periods_puts_carrier_lines_on_bins():
    t = np.arange(20_001) / FS
    speed = np.full_like(t, 2 * math.pi * FC)
    sl = sig.whole_carrier_periods(t, speed, settle=0.3)
    n = sl.stop - sl.start
    assert t[sl.start] == pytest.approx(0.3)
    assert n / FS * FC == pytest.approx(round(n / FS * FC), abs=2e-3)
    assert round(n / FS * FC) == 8


def test_order_spectrum_through_a_speed_ramp():
    # A 66th-order line during a 2:1 speed ramp: sharp in orders.
    t = np.arange(30_000) / FS
    fc_t = FC * (0.5 + 0.5 * t / t[-1])
    theta = 2 * math.pi * np.cumsum(fc_t) / FS
    x = 1.5 * np.sin(66 * theta)
    spec = sig.order_spectrum(t, x, 2 * math.pi * fc_t)
    j = int(np.argmax(spec.amp))
    assert spec.freq[j] == pytest.approx(66, abs=spec.resolution)
    assert spec.amp[j] == pytest.approx(1.5, rel=0.1)


def test_waterfall_grid():
    t = np.arange(10_000) / FS
    spectra = {float(a): sig.amplitude_spectrum(a * np.sin(2 * math.pi * 300 * t), FS) for a in (3, 1, 2)}
    keys, freq, amp = sig.waterfall(spectra, f_max=2500.0, n_points=2501)
    assert list(keys) == [1, 2, 3]
    assert amp.shape == (3, 2501)
    assert amp[:, 300] == pytest.approx([1, 2, 3], rel=1e-3)


# ------------------------------------------------------------------ report from synthetic runs
def _write_synthetic_run(out, name: str, duration: float, weight_2x: float) -> None:
    """A result CSV as the runner writes it, with a known sideband family and 2×fm weight."""
    t = np.arange(int(round(duration * FS)) + 1) / FS
    theta_c = 2 * math.pi * FC * t
    accel = _sideband_signal(t) + weight_2x * np.sin(129 * theta_c)
    cols = {"time": t, "test_ring_accel": accel, "reaction_ring_accel": 0.5 * accel,
            "carrier_speed": np.full_like(t, 2 * math.pi * FC)}
    for mesh in ("sun_planet", "ring_planet"):
        for n in (1, 2, 3):
            cols[f"mesh_stiffness_test_{mesh}{n}"] = 4e8 + 1e8 * np.sign(np.sin(65 * theta_c + n))
    header = ",".join(cols)
    np.savetxt(out / f"{name}.csv", np.column_stack(list(cols.values())), delimiter=",", header=header,
               comments="")
    (out / f"{name}.json").write_text(
        f'{{"name": "{name}", "duration_s": {duration}, "rows": {t.size}, "wall_time_s": 1.0, "realtime_factor": 1.0}}'
    )


def test_report_from_synthetic_runs(tmp_path):
    from harness.paper import job as paper_job
    from harness.paper import library

    assert library.planet_phase_offsets("ring-planet")[0] == 0.0
    scenarios = paper_job.paper_scenarios()
    for load in (100, 300, 500, 700, 900):
        _write_synthetic_run(tmp_path, f"stationary-{load}", 2.0, weight_2x=load / 1000)
    report = paper_job.make_report(tmp_path, {k: v for k, v in scenarios.items() if k.startswith("stationary")})
    text = report.read_text()
    assert "| largest line near 1×fm (Hz), 100 N·m | 325.6 | 325.9 (order 66) |" in text
    assert "increases monotonically" in text and "| agrees | Fig. 11 |" in text
    assert "## Modal analysis" in text and "`b2b_planetary.modal_analysis`" in text
    for row in library.stiffness_summary(100.0):  # the stiffness rows come from the library's LTCA
        assert f"{row['k_min']:.2e} – {row['k_max']:.2e}" in text, row["mesh"]
    for fig in ("fig5_6_stiffness_planets", "fig7_ring_accel", "fig8_spectrum", "fig9_10_stiffness_loads",
                "fig11_waterfall"):
        assert (tmp_path / "figures" / f"{fig}.png").stat().st_size > 10_000
        assert f"figures/{fig}.png" in text


def test_band_ratio_counts_whole_families():
    t = _carrier_periods(8)
    theta = 2 * math.pi * FC * t
    # 1×fm: one line of 2; 2×fm: two lines of 1.5 -> band RMS ratio sqrt(4.5)/2, line ratio 0.75
    x = 2.0 * np.sin(66 * theta) + 1.5 * np.sin(129 * theta) + 1.5 * np.sin(132 * theta)
    spec = sig.amplitude_spectrum(x, FS)
    assert sig.harmonic_ratio(spec, 65 * FC, FC) == pytest.approx(0.75, rel=1e-3)
    # Hann spreads each line over 3 bins; the band sums them all, alike for both bands.
    assert sig.band_ratio(spec, 65 * FC, FC) == pytest.approx(math.sqrt(4.5) / 2.0, rel=1e-3)

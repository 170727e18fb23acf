"""Signal processing for ring accelerations: spectra, carrier orders, sidebands, order tracking.

Conventions (stated once, used everywhere):

- amplitude spectrum = one-sided, **peak** amplitude, Hann window, amplitude-corrected:
  ``A_k = 2·|X_k| / sum(w)`` (DC and Nyquist not doubled), so a sine ``A·sin(2π f t)`` with f on a
  bin reads A at that bin (off-bin: at most 1.42 dB low, the Hann scalloping loss); units are those
  of the signal (m/s² for the accelerometers);
- carrier frequency ``fc`` from the measured carrier speed (rad/s) by its mean over the analysed
  segment; mesh frequency on a fixed ring ``fm = Z_r·fc``; carrier order = f / fc;
- "near k·fm" = within ``NEAR_HALF_WIDTH_ORDERS`` carrier orders of k·Z_r (±59 Hz at 1500 rpm),
  wide enough for the paper's ±10-order families, narrow enough not to overlap the next harmonic.

Layer: base (what the jobs share). Uses: nothing of the project; numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "NEAR_HALF_WIDTH_ORDERS",
    "largest_near_harmonic",
    "Spectrum",
    "Line",
    "SidebandFamily",
    "amplitude_spectrum",
    "carrier_frequency",
    "whole_carrier_periods",
    "carrier_orders",
    "find_sidebands",
    "expected_largest_order",
    "largest_line",
    "line_at_order",
    "harmonic_ratio",
    "band_ratio",
    "order_spectrum",
    "waterfall",
]

NEAR_HALF_WIDTH_ORDERS = 12


@dataclass(frozen=True)
class Spectrum:
    """One-sided peak-amplitude spectrum: ``freq`` (Hz, or carrier orders), ``amp`` (signal units)."""

    freq: np.ndarray
    amp: np.ndarray

    @property
    def resolution(self) -> float:
        return float(self.freq[1] - self.freq[0])


def amplitude_spectrum(x: np.ndarray, fs: float, *, remove_mean: bool = True) -> Spectrum:
    """Hann-windowed, amplitude-corrected one-sided spectrum of ``x`` sampled at ``fs`` (Hz)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 4:
        raise ValueError("amplitude_spectrum needs a 1-D signal of at least 4 samples")
    if remove_mean:
        x = x - x.mean()
    w = np.hanning(x.size + 2)[1:-1]  # symmetric Hann without its two zero end points
    spec = np.fft.rfft(x * w)
    amp = np.abs(spec) / w.sum()
    # One-sided: double all bins but DC (and Nyquist for even lengths), which have no mirror.
    amp[1 : (x.size + 1) // 2] *= 2.0
    freq = np.fft.rfftfreq(x.size, d=1.0 / fs)
    return Spectrum(freq=freq, amp=amp)


def carrier_frequency(carrier_speed: np.ndarray) -> float:
    """Mean carrier rotation frequency (Hz) from the tachometer signal (rad/s)."""
    return float(np.mean(carrier_speed) / (2.0 * math.pi))


def whole_carrier_periods(time: np.ndarray, carrier_speed: np.ndarray, settle: float) -> slice:
    """Index slice starting at ``settle`` (s) that spans the largest whole number of carrier
    revolutions: carrier lines then fall on bins, so no leakage between the 4.9 Hz-spaced lines."""
    time = np.asarray(time, dtype=float)
    i0 = int(np.searchsorted(time, settle))
    dt = np.diff(time[i0:])
    w = np.asarray(carrier_speed, dtype=float)[i0:]
    angle = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)))
    revs = math.floor(angle[-1] / (2.0 * math.pi) + 1e-9)
    if revs < 1:
        raise ValueError(f"less than one carrier revolution after {settle:g} s: nothing to analyse")
    i1 = int(np.searchsorted(angle, revs * 2.0 * math.pi - 1e-12))
    # The slice holds n samples covering n·dt = revs·Tc: stop before the sample at exactly revs·Tc.
    return slice(i0, i0 + max(i1, 4))


def carrier_orders(freq: np.ndarray, fc: float) -> np.ndarray:
    """Frequencies (Hz) as carrier orders (multiples of fc)."""
    return np.asarray(freq, dtype=float) / fc


@dataclass(frozen=True)
class Line:
    """A spectral line at carrier order ``order`` (integer) near harmonic k·fm."""

    harmonic: int
    order: int
    freq: float
    amp: float
    multiple_of_n: bool
    teeth_ring: int

    @property
    def offset(self) -> int:
        """Order relative to k·Z_r (negative = left sideband)."""
        return self.order - self.harmonic * self.teeth_ring


@dataclass(frozen=True)
class SidebandFamily:
    """The lines around one mesh harmonic k·fm, sorted by order, and the largest of them."""

    harmonic: int
    lines: tuple[Line, ...]
    largest: Line
    expected_order: int

    @property
    def largest_is_expected(self) -> bool:
        return self.largest.order == self.expected_order


def expected_largest_order(harmonic: int, teeth_ring: int, n_planets: int) -> int:
    """The multiple of N (carrier orders) nearest k·Z_r: where McFadden & Smith put the largest
    line of a sequentially phased planetary on a fixed ring (66, 129, 195 for Z_r=65, N=3)."""
    return n_planets * round(harmonic * teeth_ring / n_planets)


def line_at_order(spec: Spectrum, fc: float, order: int) -> tuple[float, float]:
    """(freq, amp) of the highest bin within ±fc/4 of order·fc (tolerates a slightly off fc)."""
    lo, hi = (order - 0.25) * fc, (order + 0.25) * fc
    i0, i1 = np.searchsorted(spec.freq, [lo, hi])
    i1 = max(i1, i0 + 1)
    j = i0 + int(np.argmax(spec.amp[i0:i1]))
    return float(spec.freq[j]), float(spec.amp[j])


def find_sidebands(
    spec: Spectrum,
    fc: float,
    *,
    teeth_ring: int,
    n_planets: int,
    harmonics: tuple[int, ...] = (1, 2, 3),
    half_width_orders: int = NEAR_HALF_WIDTH_ORDERS,
    rel_threshold: float = 0.05,
) -> list[SidebandFamily]:
    """Lines at integer carrier orders around each k·fm (fm = Z_r·fc).

    A line is listed when it is at least ``rel_threshold`` × the largest line of its family and
    stands above both neighbouring half-orders (so a window skirt is not taken for a line).
    Each line says its order and whether that order is a multiple of N (a multiple of N·fc).
    ``teeth_ring`` Z_r and ``n_planets`` N: the gearbox's (b2b_planetary's Rig).
    """
    families = []
    for k in harmonics:
        centre = k * teeth_ring
        candidates = []
        for order in range(centre - half_width_orders, centre + half_width_orders + 1):
            if order <= 0 or (order + 0.5) * fc > spec.freq[-1]:
                continue
            f, a = line_at_order(spec, fc, order)
            # Local-peak test against the spectrum half an order away on each side.
            a_left = float(np.interp((order - 0.5) * fc, spec.freq, spec.amp))
            a_right = float(np.interp((order + 0.5) * fc, spec.freq, spec.amp))
            if a > a_left and a > a_right:
                candidates.append(Line(k, order, f, a, order % n_planets == 0, teeth_ring))
        if not candidates:
            continue
        top = max(candidates, key=lambda ln: ln.amp)
        lines = tuple(ln for ln in candidates if ln.amp >= rel_threshold * top.amp)
        families.append(SidebandFamily(k, lines, top, expected_largest_order(k, teeth_ring, n_planets)))
    return families


def largest_line(spec: Spectrum, f_lo: float, f_hi: float) -> tuple[float, float]:
    """(freq, amp) of the highest bin in [f_lo, f_hi] Hz."""
    i0, i1 = np.searchsorted(spec.freq, [f_lo, f_hi], side="left")
    i1 = max(i1, i0 + 1)
    j = i0 + int(np.argmax(spec.amp[i0:i1]))
    return float(spec.freq[j]), float(spec.amp[j])


def largest_near_harmonic(
    spec: Spectrum, fm: float, fc: float, k: int, half_width_orders: int = NEAR_HALF_WIDTH_ORDERS
) -> tuple[float, float]:
    """(freq, amp) of the largest line within ±half_width_orders·fc of k·fm ("near k·fm")."""
    hw = half_width_orders * fc
    return largest_line(spec, k * fm - hw, k * fm + hw)


def harmonic_ratio(
    spec: Spectrum, fm: float, fc: float, half_width_orders: int = NEAR_HALF_WIDTH_ORDERS
) -> float:
    """Largest line near 2·fm over the largest near 1·fm (both within ±half_width_orders·fc)."""
    _, a2 = largest_near_harmonic(spec, fm, fc, 2, half_width_orders)
    _, a1 = largest_near_harmonic(spec, fm, fc, 1, half_width_orders)
    return a2 / a1 if a1 > 0 else math.inf


def band_ratio(spec: Spectrum, fm: float, fc: float, half_width_orders: int = NEAR_HALF_WIDTH_ORDERS) -> float:
    """RMS of the band within ±half_width_orders·fc of 2·fm over that of the band around fm: the
    "spectral weight" of a whole sideband family, not only its largest line."""

    def band_rms(f0: float) -> float:
        m = np.abs(spec.freq - f0) <= half_width_orders * fc
        return float(np.sqrt(np.sum(spec.amp[m] ** 2)))

    b1 = band_rms(fm)
    return band_rms(2 * fm) / b1 if b1 > 0 else math.inf


def order_spectrum(
    time: np.ndarray, x: np.ndarray, carrier_speed: np.ndarray, *, samples_per_rev: int = 1024
) -> Spectrum:
    """Order-tracked spectrum: resample ``x`` uniformly in carrier angle (integrated from the
    carrier speed in rad/s) and transform; ``freq`` of the result is in carrier orders. Lines stay
    sharp through a speed ramp, where a Hz spectrum smears them."""
    time = np.asarray(time, dtype=float)
    w = np.asarray(carrier_speed, dtype=float)
    if np.any(w <= 0):
        raise ValueError("order tracking needs a carrier speed > 0 throughout")
    revs = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(time)))) / (2.0 * math.pi)
    n_revs = math.floor(revs[-1] + 1e-9)
    if n_revs < 1:
        raise ValueError("order tracking needs at least one carrier revolution")
    grid = np.arange(n_revs * samples_per_rev) / samples_per_rev
    resampled = np.interp(grid, revs, np.asarray(x, dtype=float))
    return amplitude_spectrum(resampled, fs=float(samples_per_rev))


def waterfall(
    spectra: dict[float, Spectrum], f_max: float, n_points: int = 5001
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spectra of several cases on one grid: (keys sorted, freq (Hz), amp matrix keys × freq)."""
    keys = np.array(sorted(spectra))
    freq = np.linspace(0.0, f_max, n_points)
    amp = np.vstack([np.interp(freq, spectra[k].freq, spectra[k].amp) for k in keys])
    return keys, freq, amp

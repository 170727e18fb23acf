"""What one run shows: carrier and mesh frequency, the ring acceleration's spectrum, its
sidebands, the 2×/1× fm ratio and the peak acceleration — from the CSV columns of a run.

Layer: base (what the jobs share). Uses: base (scenario, signal); b2b_planetary (public API); numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import signal as sig
from .scenario import Scenario

__all__ = ["CaseAnalysis", "analyse", "try_analyse", "summary_of"]


@dataclass
class CaseAnalysis:
    """A run's steady segment and what the spectrum says about it.

    For a constant-speed run ``spectrum`` is in Hz; for a speed ramp it is order-tracked
    (``in_orders``): its ``freq`` is carrier orders and ``fc`` is 1 (lines by order).
    """

    name: str
    time: np.ndarray
    accel: np.ndarray
    segment: slice
    fc: float  # Hz, mean over the segment
    fm: float  # Hz, Z_r·fc
    spectrum: sig.Spectrum
    in_orders: bool
    families: list[sig.SidebandFamily]
    ratio_2x_1x: float  # largest line near 2·fm / largest near fm
    band_ratio_2x_1x: float  # band RMS near 2·fm / band RMS near fm
    peak_period: tuple[float, float]  # max, min over the first carrier period of the segment (m/s²)
    peak_segment: tuple[float, float]  # max, min over the whole segment (m/s²)
    dominant: tuple[float, float]  # (freq Hz or order, amp) of the largest line below 2500 Hz / 500 orders

    @property
    def dominant_order(self) -> float:
        return self.dominant[0] if self.in_orders else self.dominant[0] / self.fc


def analyse(
    scenario: Scenario | None,
    data: dict[str, np.ndarray],
    *,
    channel: str | None = None,
    settle: float | None = None,
    name: str | None = None,
    teeth_ring: int | None = None,
    n_planets: int | None = None,
) -> CaseAnalysis:
    """Analyse the steady part of a run (after ``settle`` s, a whole number of carrier periods) of ``channel``
    (default the test ring's accelerometer; a single stage's FMU: its ring's).
    ``teeth_ring``, ``n_planets``: the gearbox's (default: b2b_planetary's DEFAULT_RIG)."""
    from b2b_planetary import DEFAULT_RIG

    z_r = teeth_ring if teeth_ring is not None else DEFAULT_RIG.teeth_ring
    n_p = n_planets if n_planets is not None else DEFAULT_RIG.n_planets
    if channel is None:  # the rig's test ring, or a single stage's ring
        channel = "test_ring_accel" if "test_ring_accel" in data or "ring_accel" not in data else "ring_accel"
    time, accel, speed = data["time"], data[channel], data["carrier_speed"]
    settle = settle if settle is not None else (scenario.settle if scenario else 0.3)
    varying = scenario is not None and not scenario.speed_rpm.is_constant
    seg = sig.whole_carrier_periods(time, speed, settle)
    fc = sig.carrier_frequency(speed[seg])
    fs = 1.0 / float(time[1] - time[0])
    if varying:
        spectrum = sig.order_spectrum(time[seg], accel[seg], speed[seg])
        line_fc, f_max = 1.0, 500.0
    else:
        spectrum = sig.amplitude_spectrum(accel[seg], fs)
        line_fc, f_max = fc, 2500.0
    families = sig.find_sidebands(spectrum, line_fc, teeth_ring=z_r, n_planets=n_p)
    ratio = sig.harmonic_ratio(spectrum, z_r * line_fc, line_fc)
    dominant = sig.largest_line(spectrum, 0.5 * line_fc, f_max)
    n_period = int(round(fs / fc)) if fc > 0 else 1
    first = accel[seg][:n_period]
    return CaseAnalysis(
        name=name or (scenario.name if scenario else channel),
        time=time,
        accel=accel,
        segment=seg,
        fc=fc,
        fm=z_r * fc,
        spectrum=spectrum,
        in_orders=varying,
        families=families,
        ratio_2x_1x=ratio,
        band_ratio_2x_1x=sig.band_ratio(spectrum, z_r * line_fc, line_fc),
        peak_period=(float(first.max()), float(first.min())),
        peak_segment=(float(accel[seg].max()), float(accel[seg].min())),
        dominant=dominant,
    )


def try_analyse(scenario: Scenario, data: dict[str, np.ndarray], gearbox: tuple[int, int] | None = None,
                fixed: str = "ring") -> tuple[CaseAnalysis | None, str]:
    """(:func:`analyse` of the run, "") or (None, why not) when the run is too short to analyse, or when the
    gearbox's ``fixed`` member (:func:`harness.fmu.archive.fmu_fixed_member`) is not its ring: the analysis
    reads carrier orders with f_m = Z_r·f_c, which holds for a fixed ring only (a stage with its sun or carrier
    fixed meshes at Z_r·|f_c − f_r|). ``gearbox``: (Z_r, N) of the FMU that ran
    (:func:`harness.fmu.archive.fmu_gearbox`; None: the paper's)."""
    if fixed != "ring":
        return None, (f"not analysed: the spectral analysis (carrier orders, fm = Z_r·fc) assumes a fixed ring; "
                      f"this stage holds its {fixed} still")
    teeth_ring, n_planets = gearbox if gearbox is not None else (None, None)
    try:
        return analyse(scenario, data, teeth_ring=teeth_ring, n_planets=n_planets), ""
    except (ValueError, IndexError) as exc:
        return None, f"not analysed: {exc}"


def summary_of(a: CaseAnalysis) -> dict:
    """JSON-ready key numbers of an analysed run."""
    unit = "order" if a.in_orders else "Hz"
    return {
        "segment_s": [float(a.time[a.segment.start]), float(a.time[a.segment.stop - 1])],
        "carrier_frequency_hz": a.fc,
        "mesh_frequency_hz": a.fm,
        "spectrum": "order-tracked (carrier orders)" if a.in_orders else "Hann, peak amplitude (m/s2)",
        "peak_accel_first_period_m_s2": list(a.peak_period),
        "peak_accel_segment_m_s2": list(a.peak_segment),
        "ratio_2x_1x": a.ratio_2x_1x if math.isfinite(a.ratio_2x_1x) else None,
        "band_ratio_2x_1x": a.band_ratio_2x_1x if math.isfinite(a.band_ratio_2x_1x) else None,
        f"dominant_line_{unit}": a.dominant[0],
        "dominant_line_order": a.dominant_order,
        "dominant_line_amp_m_s2": a.dominant[1],
        "largest_near_harmonic": [
            {
                "harmonic": f.harmonic,
                "order": f.largest.order,
                "expected_order": f.expected_order,
                unit: f.largest.freq,
                "amp_m_s2": f.largest.amp,
                "lines_not_multiple_of_N": [ln.order for ln in f.lines if not ln.multiple_of_n],
            }
            for f in a.families
        ],
    }

"""The paper's figures, redrawn from our results (matplotlib, Agg backend, PNG: ``harness.plotting``).

Each function takes plain arrays (or a Spectrum / SidebandFamily list), writes one PNG and
returns its path. Paper values are drawn in grey for comparison where the paper gives them.

Layer: jobs (the paper job). Uses: base (plotting, signal), paper (values); matplotlib, numpy, scipy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plotting import plot_long, plt
from ..plotting import save as _save
from ..signal import SidebandFamily, Spectrum
from . import values as pv

__all__ = [
    "stiffness_curves",
    "ring_accel_period",
    "spectrum_zooms",
    "load_waterfall",
    "torque_profile",
    "stiffness_variable_load",
    "variable_load_spectrum",
    "run_up_orders",
]

PAPER_COLOR = "0.55"


def stiffness_curves(
    panels: list[tuple[str, dict[str, tuple[np.ndarray, np.ndarray]]]],
    path: Path,
    *,
    suptitle: str,
    paper_ranges: list[tuple[float, float] | None] | None = None,
) -> Path:
    """Mesh stiffness (N/m) against time (s), one panel per mesh, one curve per label
    (Figs. 5-6: three planets at 100 N·m; Figs. 9-10: planet 1 at five loads)."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6.0 * len(panels), 4.0), squeeze=False)
    for j, (title, curves) in enumerate(panels):
        ax = axes[0, j]
        for label, (t, k) in curves.items():
            ax.plot(t, k, lw=1.2, label=label)
        rng = paper_ranges[j] if paper_ranges else None
        if rng is not None:  # named in the legend: a note in the panel sat on the lower line
            for i, y in enumerate(rng):
                ax.axhline(y, color=PAPER_COLOR, ls="--", lw=0.8, label="paper's range at 100 N·m" if i == 0 else None)
        ax.set_title(title)
        ax.set_xlabel("Time (s)")
        ax.set_ylabel("Meshing stiffness (N/m)")
        ax.grid(alpha=0.3)
        # Headroom above the curves for the legend (two rows with the paper's range), so it hides none of them.
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + (0.36 if rng is not None else 0.22) * (hi - lo))
        ax.legend(fontsize=8, loc="upper center", ncol=2 if rng is not None else len(curves), frameon=False)
    fig.suptitle(suptitle)
    fig.tight_layout()
    return _save(fig, path)


def ring_accel_period(t: np.ndarray, a: np.ndarray, fc: float, path: Path, *, title: str) -> Path:
    """Ring acceleration (m/s²) over one carrier period, with the Tc/3 planet-pass marks (Fig. 7)."""
    tc = 1.0 / fc
    t = t - t[0]
    fig, ax = plt.subplots(figsize=(9.0, 4.0))
    ax.plot(t, a, lw=0.6, color="C0")
    for j in (1, 2):
        ax.axvline(j * tc / 3, color="C3", ls="--", lw=1.0)
    ax.annotate(
        "",
        xy=(tc / 3, 0.93),
        xytext=(0, 0.93),
        xycoords=("data", "axes fraction"),
        arrowprops={"arrowstyle": "<->", "color": "C3"},
    )
    ax.text(tc / 6, 0.95, "Tc/3", transform=ax.get_xaxis_transform(), ha="center", va="bottom", color="C3")
    for y in pv.PEAK_ACCEL_SIM:
        ax.axhline(y, color=PAPER_COLOR, ls=":", lw=1.0)
    for y in pv.PEAK_ACCEL_EXP:
        ax.axhline(y, color=PAPER_COLOR, ls="-.", lw=0.8)
    hi, lo = float(a.max()), float(a.min())
    ax.set_title(
        f"{title}\nours: max {hi:+.1f}, min {lo:+.1f} m/s²; grey: paper sim ±20 (dotted), "
        f"experiment +16.6/−12.1 (dash-dot)",
        fontsize=9,
    )
    ax.set_xlim(0, tc)
    ax.set_xlabel(f"Time in carrier period (s), Tc = {tc:.4f} s")
    ax.set_ylabel("Acceleration (m/s²)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def _label_lines(
    ax,
    families: list[SidebandFamily],
    f_lo: float,
    f_hi: float,
    fontsize: float = 7,
    orders_only: bool = False,
) -> None:
    shown = sorted(((ln, fam) for fam in families for ln in fam.lines if f_lo <= ln.freq <= f_hi),
                   key=lambda item: item[0].freq)
    top = max((ln.amp for ln, _ in shown), default=1.0)

    def near(a, b) -> bool:  # labels that would overlap: close in frequency and in height
        return abs(a.freq - b.freq) < 0.04 * (f_hi - f_lo) and abs(a.amp - b.amp) < 0.15 * top

    for i, (ln, fam) in enumerate(shown):
        color = "C3" if ln is fam.largest else ("C2" if ln.multiple_of_n else "C1")
        ax.plot(ln.freq, ln.amp, "v", color=color, ms=4)
        text = f"{ln.order}" if orders_only else f"{ln.freq:.1f}\n({ln.order})"
        # Neighbours' labels lean apart (e.g. orders 192 and 198 of the run-up); one between two rises.
        left = any(near(other, ln) for other, _ in shown[:i])
        right = any(near(ln, other) for other, _ in shown[i + 1:])
        ha, dx, dy = {(False, True): ("right", 1, 4), (True, False): ("left", -1, 4),
                      (True, True): ("center", 0, 4 + 2.2 * fontsize)}.get((left, right), ("center", 0, 4))
        ax.annotate(
            text,
            (ln.freq, ln.amp),
            textcoords="offset points",
            xytext=(dx, dy),
            ha=ha,
            va="bottom",
            fontsize=fontsize,
            color=color,
        )


def spectrum_zooms(
    spec: Spectrum,
    families: list[SidebandFamily],
    path: Path,
    *,
    title: str,
    zooms: tuple[tuple[float, float], ...] = ((250, 400), (625, 700), (900, 1000), (0, 2500)),
) -> Path:
    """Amplitude spectrum (m/s², Hann, peak) with the paper's zooms and labelled sidebands (Fig. 8).

    Labels: frequency (Hz) and carrier order; red = largest line near k·fm, green = a multiple of
    N·fc, orange = not a multiple. Grey ticks: the paper's Fig. 8 lines."""
    fig, axes = plt.subplots(2, 2, figsize=(13.0, 8.0))
    paper_lines = [f for k in pv.OTHER_LINES_HZ for f in pv.OTHER_LINES_HZ[k]]
    paper_lines += list(pv.LARGEST_NEAR_HARMONIC_HZ.values())
    for ax, (f_lo, f_hi) in zip(axes.flat, zooms, strict=True):
        m = (spec.freq >= f_lo) & (spec.freq <= f_hi)
        ax.plot(spec.freq[m], spec.amp[m], lw=0.7, color="C0")
        top = float(spec.amp[m].max()) if m.any() else 1.0
        if f_hi - f_lo < 1000:
            _label_lines(ax, families, f_lo, f_hi)
            for f in paper_lines:
                if f_lo <= f <= f_hi:
                    ax.axvline(f, color=PAPER_COLOR, lw=0.6, ls=":", zorder=0)
        else:
            for fam in families:
                ax.annotate(
                    f"{fam.largest.freq:.1f}",
                    (fam.largest.freq, fam.largest.amp),
                    fontsize=7,
                    textcoords="offset points",
                    xytext=(0, 3),
                    ha="center",
                    color="C3",
                )
        ax.set_ylim(0, 1.3 * top)
        ax.set_xlim(f_lo, f_hi)
        ax.set_title(f"{f_lo:g}–{f_hi:g} Hz", fontsize=10)
        ax.set_xlabel("Frequency (Hz)")
        ax.set_ylabel("Amplitude (m/s²)")
        ax.grid(alpha=0.3)
    fig.suptitle(
        f"{title}\nlabels: Hz (carrier order); red = largest near k·fm, green = multiple of N·fc, "
        "orange = not; grey dotted: paper's Fig. 8 lines",
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, path)


def load_waterfall(loads: np.ndarray, freq: np.ndarray, amp: np.ndarray, fm: float, path: Path) -> Path:
    """Spectra for the five loads, one behind the other (Fig. 11)."""
    fig = plt.figure(figsize=(11.0, 6.5))
    ax = fig.add_subplot(projection="3d")
    for j, load in enumerate(loads):
        ax.plot(freq, np.full_like(freq, load), amp[j], lw=0.6, color=f"C{j}")
    for k in (1, 2):
        ax.plot([k * fm] * 2, [loads[0], loads[-1]], [0, 0], color="k", lw=0.8, ls="--")
        ax.text(k * fm, loads[-1], 0, f" {k}×fm", fontsize=8)
    ax.set_xlabel("Frequency (Hz)")
    ax.set_ylabel("Load (N·m)")
    ax.set_zlabel("Amplitude (m/s²)")
    ax.set_yticks(loads)
    ax.set_xlim(freq[0], freq[-1])
    ax.view_init(elev=28, azim=-62)
    ax.set_title("Test-ring acceleration spectra for the five loads (Fig. 11), 1500 rpm")
    fig.tight_layout()
    return _save(fig, path)


def torque_profile(t: np.ndarray, torque: np.ndarray, path: Path, *, note: str) -> Path:
    """The arm torque (N·m) of the variable-load run (Fig. 12)."""
    fig, ax = plt.subplots(figsize=(8.0, 3.8))
    ax.plot(t, torque, lw=1.5)
    ax.set_xlim(0, 5)
    ax.set_ylim(0, 800)  # the paper's axes (the only part of Fig. 12 that survives)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("Torque (N·m)")
    ax.set_title(f"External variable torque (Fig. 12)\n{note}", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def stiffness_variable_load(
    t: np.ndarray,
    k: np.ndarray,
    path: Path,
    zooms: tuple[tuple[float, float], ...] = ((0.48, 0.52), (1.48, 1.52), (3.48, 3.52), (4.48, 4.52)),
) -> Path:
    """Sun–planet 1 mesh stiffness (N/m) of the test set through the variable-load run, with the
    paper's four 40 ms zooms (Fig. 13); from the FMU output ``mesh_stiffness_test_sun_planet1``."""
    from matplotlib.patches import Patch

    fig = plt.figure(figsize=(13.0, 7.5))
    gs = fig.add_gridspec(2, len(zooms))
    ax = fig.add_subplot(gs[0, :])
    # 5 s of a ~3 ms mesh cycle is a solid block as a line: draw its envelope (min–max per bin: the single-
    # and double-contact stiffness) and the mean stiffness over 20 bins (~30 mesh cycles at 1500 rpm).
    mean_bins = 20
    env = plot_long(ax, t, k, color="C0", lw=1.2, mean_bins=mean_bins)
    handles = [Patch(color="C3", alpha=0.25, label="zooms below")]
    if env is not None:
        width_ms = 1e3 * (t[-1] - t[0]) / len(env.t)
        handles = [Patch(color="C0", alpha=0.3, label=f"min–max per {width_ms:.2g} ms"),
                   plt.Line2D([], [], color="C0", lw=1.2, label=f"mean over {mean_bins * width_ms:.3g} ms"),
                   *handles]
    for lo, hi in zooms:
        ax.axvspan(lo, hi, color="C3", alpha=0.25)
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("Meshing stiffness (N/m)")
    ax.set_title("Sun–planet 1 mesh stiffness, test set, variable load (Fig. 13)")
    lo_y, hi_y = ax.get_ylim()
    ax.set_ylim(lo_y, hi_y + 0.18 * (hi_y - lo_y))  # headroom for the legend
    ax.legend(handles=handles, loc="upper center", ncol=len(handles), fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    first = None
    for j, (lo, hi) in enumerate(zooms):
        # One stiffness scale for all zooms, so the load's effect reads across them.
        axz = fig.add_subplot(gs[1, j], sharey=first)
        first = first or axz
        m = (t >= lo) & (t <= hi)
        axz.plot(t[m], k[m], lw=0.9, marker=".", ms=2)
        axz.set_xlim(lo, hi)
        axz.set_title(f"zoom {lo:g}–{hi:g} s", fontsize=9)
        axz.set_xlabel("Time (s)")
        if j == 0:
            axz.set_ylabel("Meshing stiffness (N/m)")
        axz.grid(alpha=0.3)
        axz.tick_params(labelsize=7)
    fig.tight_layout()
    return _save(fig, path)


def variable_load_spectrum(spec: Spectrum, fm: float, path: Path, *, f_max: float = 1250.0) -> Path:
    """Test-ring acceleration spectrum of the variable-load run (Fig. 14)."""
    fig, ax = plt.subplots(figsize=(10.0, 4.2))
    m = spec.freq <= f_max
    ax.plot(spec.freq[m], spec.amp[m], lw=0.6, zorder=3)
    j = int(np.argmax(np.where(m, spec.amp, 0.0)))
    ax.annotate(
        f"dominant {spec.freq[j]:.1f} Hz",
        (spec.freq[j], spec.amp[j]),
        textcoords="offset points",
        xytext=(8, -4),
        fontsize=8,
        color="C3",
    )
    # The references as short ticks at the edges, not lines through the plot: 1×fm (321 Hz) and the paper's
    # 325.6 Hz lie on each side of the 325.9 Hz peak, and full-height lines hid it.
    for k in (1, 2, 3):
        ax.axvline(k * fm, ymin=0.93, color="k", lw=1.0, zorder=1)
        ax.text(k * fm, 1.02, f"{k}×fm", transform=ax.get_xaxis_transform(), ha="center", fontsize=8)
    for f in pv.LARGEST_NEAR_HARMONIC_HZ.values():
        ax.plot(f, 0.0, "^", color=PAPER_COLOR, ms=6, transform=ax.get_xaxis_transform(), clip_on=False, zorder=1)
    ax.set_xlim(0, f_max)
    ax.set_xlabel("Frequency (Hz)")
    ax.set_ylabel("Amplitude (m/s²)")
    ax.set_title(
        "Test-ring spectrum, variable load (Fig. 14); black ticks: k·fm; grey ▲: paper's 325.6 / 636.4 / 962 Hz",
        fontsize=9,
        pad=14,
    )
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def run_up_orders(
    t: np.ndarray,
    a: np.ndarray,
    speed_rpm: np.ndarray,
    spec: Spectrum,
    families: list[SidebandFamily],
    path: Path,
) -> Path:
    """Run-up (beyond the paper): spectrogram in Hz and the order-tracked spectrum in carrier orders."""
    from matplotlib.lines import Line2D
    from scipy.signal import spectrogram

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14.0, 4.8), width_ratios=(1.15, 1.0),
                                   layout="constrained")
    fs = 1.0 / float(t[1] - t[0])
    f, tt, sxx = spectrogram(a, fs=fs, window="hann", nperseg=2048, noverlap=1536, scaling="spectrum")
    m = f <= 1200
    # One-sided "spectrum" scaling holds A²/2 for a line of peak amplitude A: show the peak amplitude, in dB
    # re 1 m/s², the unit of the other spectra; 60 dB of range below the largest line.
    level = 10 * np.log10(2 * sxx[m] + 1e-12)
    top = float(level.max())
    mesh = ax0.pcolormesh(tt + t[0], f[m], level, shading="auto", cmap="viridis", vmin=top - 60, vmax=top)
    ax0r = ax0.twinx()
    # Dashed red, not white: a white line read as one more order ridge of the spectrogram.
    ax0r.plot(t, speed_rpm, color="C3", ls="--", lw=1.4, label="motor speed (right axis)")
    ax0r.legend(loc="upper left", fontsize=8)
    ax0r.set_ylabel("Motor speed (rpm), red dashed")
    ax0.set_xlim(tt[0] + t[0] - 0.5 * (tt[1] - tt[0]), tt[-1] + t[0] + 0.5 * (tt[1] - tt[0]))
    ax0.set_xlabel("Time (s)")
    ax0.set_ylabel("Frequency (Hz)")
    ax0.set_title(f"Spectrogram (Hann, {2048 / fs * 1e3:.0f} ms windows); red dashed: motor speed", fontsize=9)
    cbar = fig.colorbar(mesh, ax=ax0, pad=0.02)
    cbar.set_label("Amplitude (dB re 1 m/s², peak)")
    m = (spec.freq >= 40) & (spec.freq <= 220)
    ax1.plot(spec.freq[m], spec.amp[m], lw=0.7)
    _label_lines(ax1, families, 40, 220, orders_only=True)
    ax1.set_xlabel("Carrier order")
    ax1.set_ylabel("Amplitude (m/s²)")
    ax1.set_title("Order-tracked spectrum on the measured carrier speed", fontsize=9)
    ax1.legend(handles=[Line2D([], [], color=c, marker="v", ls="", label=lab) for c, lab in
                        (("C3", "largest near k·fm"), ("C2", "multiple of N·fc"), ("C1", "not a multiple"))],
               fontsize=8, loc="upper right", title="labelled lines (carrier order)", title_fontsize=8)
    ax1.grid(alpha=0.3)
    fig.suptitle("Run-up 600 → 1500 rpm at 100 N·m (beyond the paper)")
    return _save(fig, path)

"""What every figure of the harness shares (matplotlib, Agg backend, PNG): saving, and long signals drawn so
that they read at a glance (:func:`plot_long`: a line, or the envelope of a signal too long for one).

The paper's figures (``harness.paper.figures``), the sweep's (``harness.sweep.figures``) and the system's
figure (``harness.system.job``) draw with these.

Layer: base (what the jobs share). Uses: nothing of the project; matplotlib, numpy.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")  # files only, no display (CI, servers, worker processes)

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["DPI", "ENVELOPE_BINS", "READABLE_PER_BIN", "Envelope", "envelope", "plot_long", "save", "plt"]

DPI = 110
#: Bins of a long signal's envelope: about one per pixel column of a full-width panel.
ENVELOPE_BINS = 1000
#: Up to this many samples per bin a line still reads; above it :func:`plot_long` draws the envelope.
READABLE_PER_BIN = 2


class Envelope(NamedTuple):
    """A long signal in ``len(t)`` bins: bin centre time, smallest, largest and mean sample of each bin."""

    t: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    mean: np.ndarray


def envelope(t: np.ndarray, y: np.ndarray, bins: int = ENVELOPE_BINS) -> Envelope:
    """The envelope of ``y(t)`` in ``bins`` consecutive bins of (nearly) equal sample count: every sample
    lies within its bin's ``[lo, hi]``. A signal of at most ``bins`` samples comes back as it is."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"t and y must be 1-D arrays of one length, got {t.shape} and {y.shape}")
    if bins < 1:
        raise ValueError(f"bins must be at least 1, got {bins}")
    if len(y) <= bins:
        return Envelope(t, y, y, y)
    edges = np.linspace(0, len(y), bins + 1).astype(int)
    start, stop = edges[:-1], edges[1:]
    counts = stop - start
    return Envelope(
        t=0.5 * (t[start] + t[stop - 1]),
        lo=np.minimum.reduceat(y, start),
        hi=np.maximum.reduceat(y, start),
        mean=np.add.reduceat(y, start) / counts,
    )


def plot_long(ax, t: np.ndarray, y: np.ndarray, *, color: str = "C0", label: str | None = None,
              bins: int = ENVELOPE_BINS, lw: float = 0.8, alpha: float = 0.3, edges: bool = False,
              mean_bins: int = 1) -> Envelope | None:
    """Draw ``y(t)`` so that it reads at a glance: as a line while it has at most ``READABLE_PER_BIN`` samples
    per bin, else as its envelope (min…max per bin, a filled band) with the bin means as a line (``label``
    names the line; say what the band is in the legend's title or the axes' title). Returns the envelope
    drawn (None: the line). ``edges``: also outline the band (where bands of several signals overlap).
    ``mean_bins``: the line is the running mean over that many bins (a bin holding a fraction of a periodic
    signal's cycle aliases the cycle into the bin means; a mean over many cycles does not)."""
    if len(y) <= READABLE_PER_BIN * bins:
        ax.plot(t, y, color=color, lw=lw, label=label)
        return None
    env = envelope(t, y, bins)
    ax.fill_between(env.t, env.lo, env.hi, color=color, alpha=alpha, lw=0)
    if edges:
        for bound in (env.lo, env.hi):
            ax.plot(env.t, bound, color=color, lw=0.5, alpha=0.8)
    if mean_bins > 1 and len(env.t) > mean_bins:
        kernel = np.full(mean_bins, 1.0 / mean_bins)
        ax.plot(np.convolve(env.t, kernel, "valid"), np.convolve(env.mean, kernel, "valid"), color=color, lw=lw,
                label=label)
    else:
        ax.plot(env.t, env.mean, color=color, lw=lw, label=label)
    return env


def save(fig, path: Path) -> Path:
    """Write ``fig`` to ``path`` (PNG, :data:`DPI`; the folder made if needed), close it, return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path

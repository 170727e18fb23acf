"""Figures of an operating-map sweep (matplotlib, Agg, PNG: ``harness.plotting``): order maps at
each load, the 2×/1× ratio over speed × load, and a Campbell diagram with the model's natural frequencies.

Each function takes the sweep's summary table (pyarrow, :data:`harness.sweep.store.SCHEMA`), writes one
PNG and returns its path. Failed points are drawn as grey crosses, never as numbers.

Layer: jobs (the sweep job). Uses: base (plotting), fmu (archive, modes), sweep (reduction, spec); b2b_planetary
(geometry); matplotlib, numpy, pyarrow.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from ..fmu import modes as fmu_modes
from ..fmu.archive import fmu_mesh_law
from ..plotting import plt, save
from .reduction import HARMONICS
from .spec import Sweep

__all__ = ["order_maps", "ratio_map", "campbell", "draw_sweep", "fmu_natural_frequencies", "fmu_mesh_law",
           "gearbox_rig", "measured_lines"]

#: What the sweep needs the FMU's mesh table for (in the error line when it has none).
CAMPBELL = "the Campbell diagram (or use --no-figures)"


def _rows(table: pa.Table, gearbox: str) -> list[dict]:
    return [r for r in table.to_pylist() if r["gearbox"] == gearbox]


def _ok(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r["status"] == "ok"]


def order_maps(table: pa.Table, gearbox: str, path: Path) -> Path:
    """Order (carrier orders) × speed (rpm), colour = line amplitude (log scale), one panel per load."""
    from matplotlib.colors import LogNorm

    rows = _rows(table, gearbox)
    torques = sorted({r["torque_nm"] for r in rows})
    speeds = sorted({r["speed_rpm"] for r in rows})
    ok = _ok(rows)
    n_orders = len(ok[0]["order_amp"]) if ok else 1
    orders = (ok[0]["order_lo"] if ok else 0) + np.arange(n_orders)
    amps = [a for r in ok for a in r["order_amp"] if a > 0]
    norm = LogNorm(vmin=max(min(amps), max(amps) * 1e-4), vmax=max(amps)) if amps else None
    fig, axes = plt.subplots(1, len(torques), figsize=(4.2 * len(torques) + 1.0, 4.2), squeeze=False, sharey=True)
    mesh = None
    for j, tq in enumerate(torques):
        ax = axes[0, j]
        grid = np.full((n_orders, len(speeds)), np.nan)
        for r in ok:
            if r["torque_nm"] == tq:
                grid[:, speeds.index(r["speed_rpm"])] = np.maximum(r["order_amp"], norm.vmin if norm else 0)
        mesh = ax.pcolormesh(speeds, orders, np.ma.masked_invalid(grid), shading="nearest", norm=norm, cmap="viridis")
        for r in rows:
            if r["torque_nm"] == tq and r["status"] != "ok":
                ax.plot(r["speed_rpm"], orders.mean(), "x", color="0.5", ms=10, mew=2)
        ax.set_title(f"{tq:g} N·m")
        ax.set_xlabel("Motor speed (rpm)")
        ax.set_facecolor("0.85")
    axes[0, 0].set_ylabel("Carrier order")
    if mesh is not None and norm is not None:
        fig.colorbar(mesh, ax=axes[0, :].tolist(), label="Line amplitude (m/s²)")
    fig.suptitle(f"Order map of the ring acceleration, gearbox '{gearbox}' (grey x: failed point)")
    return save(fig, path)


#: The ratio map's colour scale spans at least this factor either side of 1 (log scale): close ratios keep close
#: colours, and 1 (where 2×fm overtakes 1×fm) stays the scale's middle.
RATIO_SPAN = 2.0


def luminance(rgba) -> float:
    """Relative luminance (0 black to 1 white, WCAG 2) of a matplotlib colour."""
    def linear(c: float) -> float:
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (linear(float(c)) for c in rgba[:3])
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def text_colour(rgba) -> str:
    """Black or white, whichever contrasts more with the cell colour ``rgba`` (WCAG contrast ratio)."""
    lum = luminance(rgba)
    return "k" if (lum + 0.05) / 0.05 >= 1.05 / (lum + 0.05) else "w"


def ratio_norm(values: np.ndarray):
    """Log colour scale of the 2×/1× ratio, symmetric about 1 and reaching the data's farthest ratio (at least
    :data:`RATIO_SPAN`): the scale starts and ends where the data do, or at ±RATIO_SPAN."""
    from matplotlib.colors import LogNorm

    finite = values[np.isfinite(values) & (values > 0)]
    reach = max([RATIO_SPAN, *(np.maximum(finite, 1.0 / finite) if finite.size else [])])
    return LogNorm(vmin=1.0 / reach, vmax=reach)


def ratio_map(table: pa.Table, gearbox: str, path: Path) -> Path:
    """2×fm / 1×fm line ratio over speed (rpm) × load (N·m), one cell per point of the grid (the axes show the
    grid's own speeds and loads); colour on a log scale about 1, the contour 1 marks where 2×fm overtakes 1×fm."""
    rows = _rows(table, gearbox)
    speeds = sorted({r["speed_rpm"] for r in rows})
    torques = sorted({r["torque_nm"] for r in rows})
    grid = np.full((len(torques), len(speeds)), np.nan)
    failed = np.ones_like(grid, dtype=bool)
    for r in _ok(rows):
        i, j = torques.index(r["torque_nm"]), speeds.index(r["speed_rpm"])
        grid[i, j], failed[i, j] = r["ratio_2x_1x"], False
    # Cells on the grid's index, labelled with its values: no axis reaches a speed or load the sweep did not
    # run (pcolormesh on the values puts half a cell below the first, e.g. -100 N·m).
    xs, ys = np.arange(len(speeds)), np.arange(len(torques))
    norm, cmap = ratio_norm(grid), plt.get_cmap("RdBu_r")
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    m = ax.pcolormesh(xs, ys, np.ma.masked_invalid(grid), shading="nearest", cmap=cmap, norm=norm)
    bar = fig.colorbar(m, ax=ax, label="2×fm / 1×fm (largest lines; log scale)")
    ticks = sorted({norm.vmin, norm.vmax, *(t for t in (0.25, 0.5, 1.0, 2.0, 4.0) if norm.vmin < t < norm.vmax)})
    bar.set_ticks(ticks, labels=[f"{t:.2g}" for t in ticks])
    bar.minorticks_off()
    finite = grid[np.isfinite(grid)]
    if finite.size and finite.min() < 1.0 < finite.max() and len(speeds) > 1 and len(torques) > 1:
        ax.contour(xs, ys, grid, levels=[1.0], colors="k", linewidths=1.5)
    if grid.size <= 144:  # small grids: the numbers themselves
        for i in ys:
            for j in xs:
                good = bool(np.isfinite(grid[i, j]))
                text = f"{grid[i, j]:.2f}" if good else ("failed" if failed[i, j] else f"{grid[i, j]:g}")
                ax.text(j, i, text, ha="center", va="center", fontsize=8,
                        color=text_colour(cmap(norm(grid[i, j]))) if good else "k")
    ax.set_xticks(xs, [f"{v:g}" for v in speeds])
    ax.set_yticks(ys, [f"{v:g}" for v in torques])
    ax.set_facecolor("0.85")
    ax.set_xlabel("Motor speed (rpm)")
    ax.set_ylabel("Arm torque (N·m)")
    ax.set_title(f"2×/1× mesh-harmonic ratio, gearbox '{gearbox}' (black line: ratio = 1)")
    fig.tight_layout()
    return save(fig, path)


def gearbox_rig(fmu: Path, parameters: dict[str, float], mesh_law=None):
    """:func:`harness.fmu.modes.gearbox_rig`, naming the Campbell diagram when the FMU has no mesh table."""
    return fmu_modes.gearbox_rig(fmu, parameters, mesh_law, CAMPBELL)


def fmu_natural_frequencies(fmu: Path, torques: list[float],
                            parameters: dict[str, float] | None = None) -> dict[float, np.ndarray]:
    """:func:`harness.fmu.modes.fmu_natural_frequencies`, naming the Campbell diagram when the FMU has no mesh
    table: natural frequencies (Hz, rigid-body mode dropped) at each torque (N·m) of the FMU's rig under
    ``parameters``."""
    return fmu_modes.fmu_natural_frequencies(fmu, torques, parameters, CAMPBELL)


def measured_lines(ok: list[dict], k: int) -> tuple[list[float], list[float], list[float]]:
    """(speed rpm, frequency Hz, amplitude) of the largest line near k·fm at each ok point: where that
    line is (its order × fc), not k·fm, so a dominating sideband shows off the k·fm line."""
    return ([r["speed_rpm"] for r in ok], [r[f"order_{k}x"] * r["fc_hz"] for r in ok], [r[f"amp_{k}x"] for r in ok])


#: Marker shapes of the loads in the Campbell diagram (cycled past five loads).
LOAD_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
#: Their colours: strong on white, none the natural frequencies' blue.
LOAD_COLOURS = ("tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:olive")
#: Largest marker area (pt²) of the Campbell diagram, and the smallest (a weak line stays visible).
MARKER_AREA = (12.0, 220.0)


def campbell(table: pa.Table, gearbox: str, fmu: Path, path: Path,
             parameters: dict[str, float] | None = None) -> Path:
    """Campbell diagram: frequency (Hz) over speed (rpm); lines k·fm (b2b_planetary.geometry.kinematics), the
    natural frequencies at the lowest and highest load (dashed, dotted), and the measured largest line
    near each k·fm at every point, at the speed it was measured at: one open marker shape and colour per load (a
    legend entry each; open shapes of different sizes stay apart where loads coincide), marker area ∝ amplitude.
    ``parameters``: the FMU parameters the gearbox ran with (they enter the natural frequencies)."""
    from matplotlib.lines import Line2D

    from b2b_planetary.geometry import kinematics

    rows = _rows(table, gearbox)
    ok = _ok(rows)
    speeds = np.array(sorted({r["speed_rpm"] for r in rows}))
    torques = sorted({r["torque_nm"] for r in rows})
    sp = np.linspace(0.0, speeds.max() * 1.05, 200)
    fm = np.array([kinematics.mesh_frequency(s * kinematics.RAD_S_PER_RPM) for s in sp])
    f_top = HARMONICS[-1] * fm[-1] * 1.1
    fig, ax = plt.subplots(figsize=(10.0, 6.2))
    for k in HARMONICS:
        ax.plot(sp, k * fm, color="k", lw=1.0, zorder=1)
        ax.annotate(f"{k}×fm", (sp[-1], k * fm[-1]), xytext=(3, 0), textcoords="offset points", va="center")
    freqs = fmu_natural_frequencies(fmu, sorted({torques[0], torques[-1]}), parameters)
    nat_handles = []
    for (tq, f), style in zip(freqs.items(), ("--", ":"), strict=False):
        for fn in f[f < f_top]:
            ax.axhline(fn, color="tab:blue", ls=style, lw=0.9, zorder=1)
        nat_handles.append(Line2D([], [], color="tab:blue", ls=style, lw=0.9,
                                  label=f"natural frequencies at {tq:g} N·m"))
    load_handles, size_handles = [], []
    if ok:
        amps = np.array([r[f"amp_{k}x"] for r in ok for k in HARMONICS])
        a_max = float(amps.max()) if amps.size and amps.max() > 0 else 1.0

        def area(a):
            return np.clip(MARKER_AREA[1] * np.asarray(a, float) / a_max, *MARKER_AREA)

        colors = [LOAD_COLOURS[j % len(LOAD_COLOURS)] for j in range(len(torques))]
        for j, tq in enumerate(torques):
            at = [r for r in ok if r["torque_nm"] == tq]
            if not at:
                continue
            marker = LOAD_MARKERS[j % len(LOAD_MARKERS)]
            for k in HARMONICS:
                x, y, amp = measured_lines(at, k)
                # The heavier loads' larger markers behind, the lighter loads' on top.
                ax.scatter(x, y, s=area(amp), marker=marker, facecolors="none",
                           edgecolors=[colors[j]], linewidths=1.2, zorder=3 + len(torques) - j)
            load_handles.append(Line2D([], [], ls="", marker=marker, mfc="none", mec=colors[j], mew=1.2, ms=7,
                                       label=f"{tq:g} N·m"))
        for a in (0.25 * a_max, a_max):
            size_handles.append(Line2D([], [], ls="", marker="o", mfc="none", mec="0.3",
                                       ms=float(np.sqrt(area(a))), label=f"{a:.3g} m/s²"))
    # The speeds the sweep ran, a margin either side (the k·fm labels on the right).
    margin = 0.06 * (float(speeds.max() - speeds.min()) or float(speeds.max()) or 1.0)
    ax.set_xlim(float(speeds.min()) - margin, sp[-1] + 2 * margin)
    ax.set_ylim(0.0, f_top)
    ax.set_xlabel("Motor speed (rpm)")
    ax.set_ylabel("Frequency (Hz)")
    ax.set_title(f"Campbell diagram, gearbox '{gearbox}'\nmarkers: largest line near k·fm at its measured speed "
                 "and frequency, area ∝ amplitude, shape and colour by load", fontsize=10)
    first = ax.legend(handles=nat_handles, loc="upper left", fontsize=8)
    if load_handles:
        ax.add_artist(first)
        ax.legend(handles=load_handles + size_handles, loc="upper left", bbox_to_anchor=(1.06, 1.0),
                  fontsize=8, title="arm torque; amplitude", title_fontsize=8, labelspacing=1.0, borderaxespad=0)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, path)


def draw_sweep(table: pa.Table, sweep: Sweep, fmus: dict[str, Path], out: Path) -> list[Path]:
    """Every figure of every gearbox into ``out``; ``fmus``: gearbox name -> its FMU file."""
    out = Path(out)
    paths = []
    for g in sweep.gearboxes:
        if not _rows(table, g.name):
            continue
        paths.append(order_maps(table, g.name, out / f"order_map_{g.name}.png"))
        paths.append(ratio_map(table, g.name, out / f"ratio_2x_1x_{g.name}.png"))
        paths.append(campbell(table, g.name, fmus[g.name], out / f"campbell_{g.name}.png",
                              {**sweep.parameters, **g.parameters}))
    return paths

"""Amplitude against load: the static transmission error that excites the lines, per load, per mesh and along a
planet's series path (sun mesh + ring mesh), what tip rounding does to it, and what would keep the lines flat.

The model's lines grow about in proportion to the load while the paper's stay within 0–4 m/s². The excitation
of a mesh is its loaded static transmission error (the approach along the line of action, quasi-static LTCA):
its harmonics at k·fm drive the k·fm lines. Its elastic part grows with the force, so lines in proportion to the
load are what a stiffness-variation excitation gives; only a load-independent geometric part (profile and pitch
deviations) can hold them flat.

Layer: jobs (the paper job). Uses: paper (values); b2b_planetary (public API, geometry, mesh, models); numpy.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from b2b_planetary import DEFAULT_RIG
from b2b_planetary.geometry.gear_geometry import mesh_geometry, set_geometry
from b2b_planetary.mesh.mesh_tables import load_sharing
from b2b_planetary.models.model import sun_ring_phase

from . import values as pv

__all__ = ["te_harmonics", "series_te", "te_table", "tip_rounding_table", "geometric_te_needed", "amplitude_markdown"]

N_PHASE = 256
MESHES = (("sun-planet", "sun–planet"), ("ring-planet", "ring–planet"))


def te_harmonics(te: np.ndarray) -> tuple[float, float, float, float]:
    """(peak-to-peak, 1st, 2nd, 3rd mesh harmonic amplitudes) of a transmission error over one mesh cycle (m)."""
    c = np.abs(np.fft.rfft(te)) * 2.0 / te.size
    return float(np.ptp(te)), float(c[1]), float(c[2]), float(c[3])


def _te(mesh: str, load: float, rig) -> np.ndarray:
    """Planet 1's loaded static transmission error (m) over one mesh cycle, starting at the pitch point."""
    te = load_sharing(mesh, load, N_PHASE, rig).transmission_error
    shift = int(round(mesh_geometry(rig, mesh).pitch_phase * N_PHASE))
    return np.roll(te, -shift)


def _paths(load: float, rig) -> dict[str, np.ndarray]:
    """Each mesh's transmission error (m) and the two in series: both on the ring mesh's phase, the sun mesh
    lagging by the sun–ring phase (``model.sun_ring_phase``), pitch point to pitch point."""
    te = {m: _te(m, load, rig) for m, _ in MESHES}
    gamma = sun_ring_phase(set_geometry(rig), rig.teeth_planet)
    te["series"] = te["ring-planet"] + np.roll(te["sun-planet"], int(round(gamma * N_PHASE)))
    return te


def series_te(load: float, rig=DEFAULT_RIG) -> np.ndarray:
    """A planet's sun mesh and ring mesh in series (m) under ``load`` (N·m), over one mesh cycle."""
    return _paths(load, rig)["series"]


def te_table(rig=DEFAULT_RIG, loads: tuple[float, ...] = pv.LOADS_NM) -> list[dict]:
    """Per load (N·m) and path ("sun-planet", "ring-planet", "series"): peak-to-peak and harmonics (m)."""
    keys = ("load", "path", "pp", "h1", "h2", "h3")
    return [dict(zip(keys, (load, path, *te_harmonics(te)), strict=True))
            for load in loads for path, te in _paths(load, rig).items()]


def _gears(rig, **changes):
    return dataclasses.replace(rig, gears=dataclasses.replace(rig.gears, **changes))


def tip_rounding_table(rig=DEFAULT_RIG, coeffs: tuple[float, ...] = (0.05, 0.1, 0.2, 0.3, 0.4),
                       loads: tuple[float, ...] = (100.0, 900.0)) -> list[dict]:
    """The series path's transmission error at ``loads`` for each tip rounding radius (× module)."""
    rows = []
    for rho in coeffs:
        r = _gears(rig, tip_radius_coeff=rho)
        for load in loads:
            rows.append(dict(zip(("tip_radius", "load", "pp", "h1", "h2", "h3"),
                                 (rho, load, *te_harmonics(series_te(load, r))), strict=True)))
    return rows


def geometric_te_needed(rig=DEFAULT_RIG, growth: float = 4.0 / 3.5, loads: tuple[float, float] = (100.0, 900.0)
                        ) -> tuple[float, float]:
    """The load-independent 1×fm transmission error (m) that, added to the series path's elastic one, keeps the
    total's growth from ``loads[0]`` to ``loads[1]`` within ``growth`` (default: Fig. 8's 1× line at 3.5–4 m/s²
    against Fig. 11's 0–4 axis): (in quadrature with the elastic part, in phase with it)."""
    e0, e1 = (te_harmonics(series_te(x, rig))[1] for x in loads)
    quadrature = math.sqrt(max(e1**2 - growth**2 * e0**2, 0.0) / (growth**2 - 1.0))
    in_phase = max(e1 - growth * e0, 0.0) / (growth - 1.0)
    return quadrature, in_phase


def _um(x: float) -> str:
    return f"{x * 1e6:.2f}"


def amplitude_markdown(rig=DEFAULT_RIG, lines_1x: dict[float, float] | None = None) -> str:
    """The report's section: the tables above and what they mean. ``lines_1x``: the run's largest line near 1×fm
    per load (m/s²), for the growth side by side."""
    out = ["## Amplitude against load: the static transmission error", "",
           "Loaded static transmission error (quasi-static LTCA, planet 1, µm): peak-to-peak and the amplitudes of "
           "its first three mesh harmonics; `series` is a planet's sun and ring meshes in series.", "",
           "| load (N·m) | path | peak-to-peak | 1× | 2× | 3× |", "|---|---|---|---|---|---|"]
    table = te_table(rig)
    out += [f"| {r['load']:g} | {r['path']} | {_um(r['pp'])} | {_um(r['h1'])} | {_um(r['h2'])} | {_um(r['h3'])} |"
            for r in table]
    s = {r["load"]: r for r in table if r["path"] == "series"}
    lo, hi = min(s), max(s)
    growth = s[hi]["h1"] / s[lo]["h1"]
    out += ["", f"From {lo:g} to {hi:g} N·m the series path's 1× harmonic grows ×{growth:.1f} and its 2× "
            f"×{s[hi]['h2'] / s[lo]['h2']:.1f} (load ×{hi / lo:.0f})."]
    if lines_1x and lo in lines_1x and hi in lines_1x:
        out[-1] += f" The test ring's 1×fm line grows ×{lines_1x[hi] / lines_1x[lo]:.1f}."
    out += ["", "Tip rounding (× module), series path:", "",
            "| tip rounding | load (N·m) | peak-to-peak | 1× | 2× | 3× |", "|---|---|---|---|---|---|"]
    out += [f"| {r['tip_radius']:g}·m | {r['load']:g} | {_um(r['pp'])} | {_um(r['h1'])} | {_um(r['h2'])} | "
            f"{_um(r['h3'])} |" for r in tip_rounding_table(rig)]
    quad, phase = geometric_te_needed(rig)
    s100 = s[lo]["h1"]
    out += ["", "What would hold the lines within the paper's 0–4 m/s²: the model is linear in its excitation, so "
            "every line follows the transmission error, which grows with the load. A sensor path or an elastic ring is "
            "linear too and keeps the proportion; the hung weights are in the model already (they load the free "
            "reaction ring, not the clamped test ring). Only an excitation that does not grow with the load can: "
            "a geometric transmission error (profile and pitch deviations of the real gears). To keep the 1×fm "
            f"excitation's growth from {lo:g} to {hi:g} N·m within 4/3.5 (Fig. 8's 1× line against Fig. 11's axis) "
            f"it needs a 1×fm amplitude of {quad * 1e6:.1f} µm in quadrature with the elastic part, or "
            f"{phase * 1e6:.1f} µm in phase with it, {quad / s100:.0f}–{phase / s100:.0f} times the elastic "
            f"{s100 * 1e6:.2f} µm at {lo:g} N·m (the lines at {lo:g} N·m would grow as much, against the sensor's "
            "uncalibrated effective mass): the order of the profile and pitch tolerances of ordinary industrial gears."]
    return "\n".join(out) + "\n"

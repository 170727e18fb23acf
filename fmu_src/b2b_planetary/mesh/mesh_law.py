"""Mesh laws: the force of one gear mesh as a function of its mesh phase and deflection.

Every law is carried to the solver as one table, so that one compiled kernel serves all laws:

* ``force[mesh_type, i_phase, i_delta]`` in N, ``mesh_type`` 0 = sun–planet, 1 = ring–planet;
* phase grid: ``phase_i = i / n_phase`` over one mesh cycle, periodic (linear interpolation);
* deflection grid: ``delta_j = delta_max[mesh_type] * (j / (n_delta - 1))**2`` (m): quadratic, so
  that the Hertzian curvature at light load is resolved; linear interpolation between nodes and
  linear extrapolation beyond ``delta_max`` with the last slope;
* ``delta < 0`` (contact loss): zero force and zero stiffness.

The mesh phase is in mesh cycles, 0 at the start of active contact of a tooth pair (test-set
sense of travel, see ``model.py``); ``pitch_phase[mesh_type]`` says where a pair is at the
operating pitch point.

Layer: mesh (mesh laws and tables). Uses: rig, geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MeshTable", "MeshLaw", "AnalyticMeshLaw", "TabulatedMeshLaw", "evaluate_table", "SUN_PLANET", "RING_PLANET"]

SUN_PLANET = 0
RING_PLANET = 1


@dataclass(frozen=True)
class MeshTable:
    """The tabulated force law F(phase, delta) of the two mesh types (see module docstring)."""

    force: np.ndarray        # (2, n_phase, n_delta), N
    delta_max: np.ndarray    # (2,), m
    pitch_phase: tuple[float, float]

    def __post_init__(self) -> None:
        f = np.asarray(self.force, dtype=float)
        if f.ndim != 3 or f.shape[0] != 2 or f.shape[1] < 4 or f.shape[2] < 2:
            raise ValueError(f"MeshTable.force must have shape (2, n_phase>=4, n_delta>=2), got {f.shape}")
        if not np.all(np.isfinite(f)):
            raise ValueError("MeshTable.force holds non-finite values")
        d = np.asarray(self.delta_max, dtype=float)
        if d.shape != (2,) or not np.all(d > 0):
            raise ValueError(f"MeshTable.delta_max must be two positive deflections (m), got {self.delta_max!r}")
        object.__setattr__(self, "force", np.ascontiguousarray(f))
        object.__setattr__(self, "delta_max", np.ascontiguousarray(d))

    @property
    def delta_grid(self) -> np.ndarray:
        """(2, n_delta) deflection nodes (m)."""
        n = self.force.shape[2]
        return self.delta_max[:, None] * (np.arange(n) / (n - 1.0))[None, :] ** 2


def evaluate_table(table: MeshTable, mesh_type: np.ndarray | int, phase: np.ndarray | float,
                   delta: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Force (N) and tangent stiffness dF/ddelta (N/m) from a table; numpy, vectorised.

    ``mesh_type``, ``phase`` (mesh cycles, any real) and ``delta`` (m) broadcast together.
    """
    mt, ph, de = np.broadcast_arrays(np.asarray(mesh_type), np.asarray(phase, float), np.asarray(delta, float))
    _, n_phi, n_d = table.force.shape
    p = (ph - np.floor(ph)) * n_phi
    i0 = np.minimum(np.floor(p).astype(np.int64), n_phi - 1)
    w = p - i0
    i1 = (i0 + 1) % n_phi
    dmax = table.delta_max[mt]
    dpos = np.maximum(de, 0.0)
    s = np.sqrt(dpos / dmax) * (n_d - 1)
    j0 = np.minimum(np.floor(s).astype(np.int64), n_d - 2)
    d0 = dmax * (j0 / (n_d - 1.0)) ** 2
    d1 = dmax * ((j0 + 1) / (n_d - 1.0)) ** 2
    f = table.force
    f00, f01 = f[mt, i0, j0], f[mt, i0, j0 + 1]
    f10, f11 = f[mt, i1, j0], f[mt, i1, j0 + 1]
    k0 = (f01 - f00) / (d1 - d0)
    k1 = (f11 - f10) / (d1 - d0)
    force = (1.0 - w) * (f00 + k0 * (dpos - d0)) + w * (f10 + k1 * (dpos - d0))
    stiff = (1.0 - w) * k0 + w * k1
    contact = de > 0.0
    return np.where(contact, force, 0.0), np.where(contact, stiff, 0.0)


class MeshLaw:
    """Base of the mesh laws: ``force(mesh_type, phase, delta) -> (F, dF/ddelta)``.

    Subclasses provide ``table`` (a :class:`MeshTable`); the solver only ever sees the table.
    """

    name = "mesh law"
    table: MeshTable

    def force(self, mesh_type, phase, delta) -> tuple[np.ndarray, np.ndarray]:
        """Mesh force (N) and tangent stiffness (N/m) at mesh phase (cycles) and deflection (m)."""
        return evaluate_table(self.table, mesh_type, phase, delta)

    def deflection_at_load(self, mesh_type: int, phase: np.ndarray, load: float) -> np.ndarray:
        """Quasi-static deflection (m) that carries ``load`` (N) at each phase (inverse of F)."""
        phase = np.atleast_1d(np.asarray(phase, float))
        if load <= 0.0:
            return np.zeros_like(phase)
        lo = np.zeros_like(phase)
        hi = np.full_like(phase, self.table.delta_max[mesh_type])
        # Grow the bracket until F(hi) >= load (linear extrapolation makes F unbounded).
        for _ in range(60):
            f_hi, _ = self.force(mesh_type, phase, hi)
            short = f_hi < load
            if not np.any(short):
                break
            hi = np.where(short, hi * 2.0, hi)
        for _ in range(200):  # bisection then polish: F is monotone in delta
            mid = 0.5 * (lo + hi)
            f_mid, _ = self.force(mesh_type, phase, mid)
            lo = np.where(f_mid < load, mid, lo)
            hi = np.where(f_mid < load, hi, mid)
            if np.max(hi - lo) < 1e-16:
                break
        return 0.5 * (lo + hi)

    def stiffness_at_load(self, mesh_type: int, phase: np.ndarray, load: float) -> tuple[np.ndarray, np.ndarray]:
        """(deflection m, tangent stiffness N/m) of the mesh carrying ``load`` (N) at each phase."""
        delta = self.deflection_at_load(mesh_type, phase, load)
        _, k = self.force(mesh_type, phase, np.maximum(delta, 1e-15))
        return delta, k

    def mean_stiffness(self, mesh_type: int, load: float, n_phase: int = 400) -> float:
        """Phase-averaged tangent stiffness (N/m) at a quasi-static ``load`` (N)."""
        phase = (np.arange(n_phase) + 0.5) / n_phase
        return float(np.mean(self.stiffness_at_load(mesh_type, phase, load)[1]))


def _smoothed_box(phase: np.ndarray, width: float, edge: float) -> np.ndarray:
    """Periodic smoothed indicator of [0, width) mod 1; tanh edges of ~``edge`` cycles."""
    out = np.zeros_like(phase)
    s = edge / 4.0  # tanh reaches 0.98 at ±edge/2
    for shift in (-1.0, 0.0, 1.0):
        q = phase + shift
        out += 0.5 * (np.tanh(q / s) - np.tanh((q - width) / s))
    return out


class AnalyticMeshLaw(MeshLaw):
    """A prescribed stiffness wave: F = k(phase)·delta for delta > 0, F = 0 otherwise.

    k(phase) is a smoothed rectangular wave between ``k_min`` (one pair) and ``k_max`` (two pairs);
    the double-contact fraction of a cycle is ``contact_ratio - 1``. Defaults: the paper's
    Figs. 5–6 levels at 100 N·m and this rig's textbook contact ratios.
    """

    name = "analytic rectangular wave"

    def __init__(self, k_min: tuple[float, float] = (2.7e8, 3.8e8), k_max: tuple[float, float] = (5.2e8, 7.5e8),
                 contact_ratio: tuple[float, float] | None = None, edge: float = 0.04,
                 n_phase: int = 1024) -> None:
        if contact_ratio is None:  # the textbook ratios of the paper's rig
            from ..geometry.gear_geometry import set_geometry
            from ..rig.parameters import DEFAULT_RIG

            geo = set_geometry(DEFAULT_RIG)
            contact_ratio = (geo.contact_ratio_sp, geo.contact_ratio_rp)
        for name, pair in (("k_min", k_min), ("k_max", k_max)):
            if len(pair) != 2 or not all(math.isfinite(v) and v > 0 for v in pair):
                raise ValueError(f"AnalyticMeshLaw.{name} must be two stiffnesses > 0 (N/m), got {pair!r}")
        if not all(1.0 <= c < 2.0 for c in contact_ratio):
            raise ValueError(f"AnalyticMeshLaw.contact_ratio must be in [1, 2), got {contact_ratio!r}")
        if not 0.0 < edge < 0.5:
            raise ValueError(f"AnalyticMeshLaw.edge must be in (0, 0.5) cycles, got {edge!r}")
        self.k_min, self.k_max, self.contact_ratio, self.edge = tuple(k_min), tuple(k_max), tuple(contact_ratio), edge
        phase = np.arange(n_phase) / n_phase
        k = np.stack([self.stiffness(t, phase) for t in (SUN_PLANET, RING_PLANET)])
        delta_max = np.array([1e-4, 1e-4])
        force = np.stack([np.zeros_like(k), k * delta_max[:, None]], axis=-1)  # exact: F linear in delta
        self.table = MeshTable(force=force, delta_max=delta_max,
                               pitch_phase=(contact_ratio[0] / 2.0, contact_ratio[1] / 2.0))

    def stiffness(self, mesh_type: int, phase: np.ndarray) -> np.ndarray:
        """The exact wave k(phase) in N/m (the table samples it)."""
        phase = np.asarray(phase, float) % 1.0
        box = _smoothed_box(phase, self.contact_ratio[mesh_type] - 1.0, self.edge)
        return self.k_min[mesh_type] + (self.k_max[mesh_type] - self.k_min[mesh_type]) * box


def constant_mesh_law(k_sun_planet: float = 4e8, k_ring_planet: float = 6e8) -> AnalyticMeshLaw:
    """Constant mesh stiffness (N/m), for linear checks (energy, convergence, modal limits)."""
    return AnalyticMeshLaw(k_min=(k_sun_planet, k_ring_planet), k_max=(k_sun_planet, k_ring_planet))


class TabulatedMeshLaw(MeshLaw):
    """A mesh law given by its table (from the tooth contact analysis, or loaded from a file)."""

    def __init__(self, table: MeshTable, name: str = "tabulated") -> None:
        if not isinstance(table, MeshTable):
            raise ValueError(f"TabulatedMeshLaw.table must be a MeshTable, got {type(table).__name__}")
        self.table = table
        self.name = name

    def save(self, path) -> None:
        """Write the table to an ``.npz`` file (atomic: written aside, then renamed)."""
        import os
        import tempfile

        path = os.fspath(path)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)) or ".", suffix=".npz")
        os.close(fd)
        try:
            np.savez(tmp, force=self.table.force, delta_max=self.table.delta_max,
                     pitch_phase=np.asarray(self.table.pitch_phase), name=np.asarray(self.name))
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path) -> TabulatedMeshLaw:
        """Read a table written by :meth:`save`; a corrupt file raises ``ValueError``."""
        try:
            with np.load(path, allow_pickle=False) as data:
                table = MeshTable(force=data["force"], delta_max=data["delta_max"],
                                  pitch_phase=tuple(float(v) for v in data["pitch_phase"]))
                name = str(data["name"]) if "name" in data else "tabulated"
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"cannot read mesh table {path!s}: {exc}") from exc
        return cls(table, name=name)


# ----------------------------------------------------------------------------------------------
# The same table evaluation for the compiled integrator (scalar, no allocation).


def _phase_cell(phase, n_phi):
    """The two phase rows around ``phase`` (cycles, periodic) and the weight of the second."""
    p = (phase - math.floor(phase)) * n_phi
    i0 = int(p)
    if i0 > n_phi - 1:
        i0 = n_phi - 1
    i1 = i0 + 1
    if i1 == n_phi:
        i1 = 0
    return i0, i1, p - i0


def table_force(force, delta_max, mt, phase, delta):
    if delta <= 0.0:
        return 0.0, 0.0
    n_d = force.shape[2]
    i0, i1, w = _phase_cell(phase, force.shape[1])
    dmax = delta_max[mt]
    sx = math.sqrt(delta / dmax) * (n_d - 1)
    j0 = int(sx)
    if j0 > n_d - 2:
        j0 = n_d - 2
    d0 = dmax * (j0 / (n_d - 1.0)) ** 2
    d1 = dmax * ((j0 + 1) / (n_d - 1.0)) ** 2
    f00 = force[mt, i0, j0]
    f10 = force[mt, i1, j0]
    k0 = (force[mt, i0, j0 + 1] - f00) / (d1 - d0)
    k1 = (force[mt, i1, j0 + 1] - f10) / (d1 - d0)
    f = (1.0 - w) * (f00 + k0 * (delta - d0)) + w * (f10 + k1 * (delta - d0))
    return f, (1.0 - w) * k0 + w * k1


def table_cell_affine(force, slope, dnode, mt, phase, cell):
    """Affine law ``f = c + k·delta`` of the table on deflection cell ``cell`` at ``phase``."""
    i0, i1, w = _phase_cell(phase, force.shape[1])
    k = (1.0 - w) * slope[mt, i0, cell] + w * slope[mt, i1, cell]
    c = (1.0 - w) * force[mt, i0, cell] + w * force[mt, i1, cell] - k * dnode[mt, cell]
    return c, k


def table_cell(delta, dmax, n_d):
    """Index of the deflection cell of the table that holds ``delta`` (-1: contact lost)."""
    if delta <= 0.0:
        return -1
    j0 = int(math.sqrt(delta / dmax) * (n_d - 1.0))
    return n_d - 2 if j0 > n_d - 2 else j0


def table_locate_cell(delta, guess, dnode, mt, n_d):
    """Deflection cell of ``delta``: ``guess`` when it holds it (no square root), else searched."""
    if delta <= 0.0:
        return -1
    if guess >= 0 and dnode[mt, guess] <= delta and (guess == n_d - 2 or delta < dnode[mt, guess + 1]):
        return guess
    return table_cell(delta, dnode[mt, n_d - 1], n_d)

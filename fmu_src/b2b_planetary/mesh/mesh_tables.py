"""LTCA mesh tables: build, disk cache, the tabulated mesh law and the public stiffness API.

The quasi-static load of an arm torque: every mesh of both sets carries the normal force
``F = T_arm / (N · r_b,ring)`` (one planet's share of the ring torque on its base circle).

The table holds, for both meshes, the force–deflection law F(phase, delta) in the
:class:`~b2b_planetary.mesh.mesh_law.MeshTable` format (what the dynamics use) and, for reports, the
quasi-static tangent stiffness k(phase, T), loaded transmission error and effective contact ratio
over a torque grid. It is built once and cached in ``$B2B_PLANETARY_CACHE`` (default
``$XDG_CACHE_HOME/b2b_planetary``, ``~/.cache/b2b_planetary``) under a hash of the gear data and the table sizes.

Zero torque: the Weber contact law has an infinite compliance at vanishing force (its
``F·ln(1/F)`` approach), so "stiffness at zero load" is evaluated at a 1 N transmitted force;
pair forces and transmission error at zero torque are zero and the contact count is that of
the pairs whose unloaded separation is zero. With tip relief (``GearData.relief_*``) the unloaded
transmission error is the smallest separation instead, and its contact count that of the pairs
at it.

Layer: mesh (mesh laws and tables). Uses: rig, geometry, mesh.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from ..geometry.gear_geometry import MESHES, mesh_geometry, set_geometry
from ..geometry.kinematics import mesh_load as _mesh_load
from ..geometry.tooth_contact import PAIRS, LoadSharing, pair_force, pair_states, solve_load_sharing
from ..rig.parameters import DEFAULT_RIG, Rig, TipRelief
from .mesh_law import MeshLaw, MeshTable, TabulatedMeshLaw

__all__ = ["mesh_load", "mesh_stiffness", "transmission_error", "effective_contact_ratio", "load_sharing",
           "design_tip_relief", "ltca_mesh_law", "default_mesh_law",
           "ltca_tables", "build_tables", "cache_dir", "TABLE_N_PHASE", "TABLE_N_DELTA", "TABLE_TORQUES"]

#: Table sizes: 256 phases per mesh cycle, 192 quadratic deflection nodes, torques 0…2000 N·m.
TABLE_N_PHASE = 256
TABLE_N_DELTA = 192
TABLE_TORQUES = np.linspace(0.0, 2000.0, 41)
#: delta_max = this factor × the largest loaded transmission error at the top torque.
DELTA_MARGIN = 1.5
#: Force (N) at which "zero-load" stiffness is evaluated (see the module docstring).
ZERO_LOAD_FORCE = 1.0
#: Part of the cache key, with a digest of the LTCA sources (see ``_source_digest``).
TABLE_VERSION = 2


def _check_mesh(mesh) -> str:
    if mesh not in MESHES:
        raise ValueError(f"mesh must be one of {MESHES}, got {mesh!r}")
    return mesh


def _check_torque(arm_torque) -> float:
    ok = isinstance(arm_torque, (int, float, np.floating, np.integer)) and not isinstance(arm_torque, bool)
    if not ok or not math.isfinite(float(arm_torque)) or float(arm_torque) < 0.0:
        raise ValueError(f"arm_torque must be a finite number >= 0 (N·m), got {arm_torque!r}")
    return float(arm_torque)


def _check_n_phase(n_phase) -> int:
    if not isinstance(n_phase, (int, np.integer)) or isinstance(n_phase, bool) or n_phase < 4:
        raise ValueError(f"n_phase must be an integer >= 4, got {n_phase!r}")
    return int(n_phase)


def mesh_load(arm_torque: float, rig: Rig | None = None) -> float:
    """Normal force (N) on each mesh under the quasi-static load of ``arm_torque`` (N·m): ``kinematics.mesh_load``."""
    rig = rig or DEFAULT_RIG
    return _mesh_load(_check_torque(arm_torque), rig.n_planets, set_geometry(rig).rb_ring)


def load_sharing(mesh: str, arm_torque: float, n_phase: int = 400, rig: Rig | None = None) -> LoadSharing:
    """Quasi-static load sharing of planet 1's ``mesh`` at ``n_phase`` phases i/n_phase.

    Pair forces (N, columns = ``tooth_contact.PAIRS``), loaded transmission error (m), secant and
    tangent mesh stiffness (N/m), number of loaded pairs.
    """
    rig = rig or DEFAULT_RIG
    _check_mesh(mesh)
    torque = _check_torque(arm_torque)
    n_phase = _check_n_phase(n_phase)
    st = pair_states(rig, mesh, np.arange(n_phase) / n_phase)
    force = mesh_load(torque, rig)
    if force > 0.0:
        return solve_load_sharing(st, force)
    ref = solve_load_sharing(st, ZERO_LOAD_FORCE)
    te0, n0 = _unloaded(st)
    return LoadSharing(phase=st.phase, load=0.0, pair_force=np.zeros_like(ref.pair_force),
                       transmission_error=te0, stiffness_secant=ref.stiffness_secant,
                       stiffness_tangent=ref.stiffness_tangent, n_contact=n0, kind=st.kind)


def _unloaded(st) -> tuple[np.ndarray, np.ndarray]:
    """Unloaded transmission error (m: the smallest separation; 0 for unmodified teeth) and the
    number of pairs touching at it, per phase."""
    te0 = np.min(st.gap, axis=1)
    return te0, np.sum(st.gap <= te0[:, None], axis=1)


def mesh_stiffness(mesh: str, arm_torque: float, n_phase: int = 400,
                   rig: Rig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(phase in [0, 1), tangent mesh stiffness N/m) of planet 1's ``mesh`` of the test set
    under the quasi-static load of ``arm_torque`` (N·m); ``mesh``: "sun-planet" or "ring-planet"."""
    ls = load_sharing(mesh, arm_torque, n_phase, rig)
    return ls.phase, ls.stiffness_tangent


def transmission_error(mesh: str, arm_torque: float, n_phase: int = 400,
                       rig: Rig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(phase in [0, 1), loaded static transmission error in m) of planet 1's ``mesh`` under the
    quasi-static load of ``arm_torque`` (N·m): the mesh approach along the line of action (tooth
    deflections, contact and any tip relief); at 0 N·m the unloaded separation."""
    ls = load_sharing(mesh, arm_torque, n_phase, rig)
    return ls.phase, ls.transmission_error


def design_tip_relief(arm_torque: float, rig: Rig | None = None, shape: str = "linear",
                      n_phase: int = 200) -> Rig:
    """``rig`` with the tip relief of all three gears sized for the design load ``arm_torque`` (N·m).

    The classic "long relief" (Walker; Harris, Proc. IMechE 172, 1958): with a linear relief and
    a constant pair stiffness, an amount equal to the single-pair deflection at the design load
    and a length from the tip form point to the highest (lowest) point of single-tooth contact,
    ``(epsilon_form - 1)·base pitch``, make the two pairs' relief gaps sum to that deflection
    over the whole double-contact zone: the static transmission error is then flat. Here the
    amount is the mean unmodified loaded transmission error over the single-contact phases of the
    gear's mesh; the planet, in both meshes, takes the mean of the two amounts and the shorter
    length (so its relief never reaches the single-contact zone of either mesh).
    """
    rig = rig or DEFAULT_RIG
    torque = _check_torque(arm_torque)
    if torque <= 0.0:
        raise ValueError(f"arm_torque must be > 0 N·m for a design load, got {arm_torque!r}")
    unmodified = replace(rig, gears=replace(rig.gears, relief_sun=TipRelief(), relief_planet=TipRelief(),
                                            relief_ring=TipRelief()))
    amount, length = {}, {}
    for mesh in MESHES:
        ls = load_sharing(mesh, torque, n_phase, unmodified)
        amount[mesh] = float(np.mean(ls.transmission_error[ls.n_contact == 1]))
        mg = mesh_geometry(unmodified, mesh)
        length[mesh] = (mg.contact_ratio_form - 1.0) * mg.base_pitch
    sp, rp = MESHES
    relief = {"sun": TipRelief(amount[sp], length[sp], shape), "ring": TipRelief(amount[rp], length[rp], shape),
              "planet": TipRelief(0.5 * (amount[sp] + amount[rp]), min(length[sp], length[rp]), shape)}
    return replace(rig, gears=replace(rig.gears, relief_sun=relief["sun"], relief_planet=relief["planet"],
                                      relief_ring=relief["ring"]))


def effective_contact_ratio(mesh: str, arm_torque: float, rig: Rig | None = None, n_phase: int = 2000) -> float:
    """Mean number of loaded tooth pairs over a mesh cycle at ``arm_torque`` (N·m)."""
    return load_sharing(mesh, arm_torque, n_phase, rig).effective_contact_ratio


# ----------------------------------------------------------------------------------- tables
def _force_table(rig: Rig, mesh: str, n_phase: int, n_delta: int, torque_max: float):
    st = pair_states(rig, mesh, np.arange(n_phase) / n_phase)
    top = solve_load_sharing(st, mesh_load(torque_max, rig))
    delta_max = DELTA_MARGIN * float(np.max(top.transmission_error))
    delta = delta_max * (np.arange(n_delta) / (n_delta - 1.0)) ** 2
    finite = np.isfinite(st.gap)
    approach = np.where(finite[:, :, None], delta[None, None, :] - np.where(finite, st.gap, 0.0)[:, :, None], -1.0)
    f, _ = pair_force(st, approach, expand=True)   # pair laws broadcast over the deflection axis
    return st, f.sum(axis=1), delta_max


def build_tables(rig: Rig | None = None, n_phase: int = TABLE_N_PHASE, n_delta: int = TABLE_N_DELTA,
                 torques: np.ndarray = TABLE_TORQUES) -> dict[str, np.ndarray]:
    """Build the LTCA tables of both meshes (no cache). Returns the arrays written to disk."""
    rig = rig or DEFAULT_RIG
    torques = np.asarray(torques, float)
    force, delta_max, k, te, ecr = [], [], [], [], []
    for mesh in MESHES:
        st, f, dmax = _force_table(rig, mesh, n_phase, n_delta, float(torques.max()))
        force.append(f)
        delta_max.append(dmax)
        k_m, te_m, ecr_m = [], [], []
        for t in torques:
            load = mesh_load(float(t), rig)
            ls = solve_load_sharing(st, max(load, ZERO_LOAD_FORCE))
            k_m.append(ls.stiffness_tangent)
            te0, n0 = _unloaded(st)
            te_m.append(ls.transmission_error if load > 0 else te0)
            ecr_m.append(ls.effective_contact_ratio if load > 0 else float(np.mean(n0)))
        k.append(k_m)
        te.append(te_m)
        ecr.append(ecr_m)
    pitch = tuple(mesh_geometry(rig, m).pitch_phase for m in MESHES)
    return {"force": np.asarray(force), "delta_max": np.asarray(delta_max), "pitch_phase": np.asarray(pitch),
            "name": np.asarray("LTCA (PE + Sainsot + Weber)"), "torque": torques,
            "stiffness": np.asarray(k), "transmission_error": np.asarray(te), "contact_ratio": np.asarray(ecr)}


def cache_dir() -> Path:
    """Cache directory: ``$B2B_PLANETARY_CACHE``, else ``$XDG_CACHE_HOME/b2b_planetary``, else
    ``~/.cache/b2b_planetary`` (the same folder as the C run time's builds, ``runtime_build.cache_dir``)."""
    if os.environ.get("B2B_PLANETARY_CACHE"):
        return Path(os.environ["B2B_PLANETARY_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "b2b_planetary"


def _source_digest() -> str:
    """Digest of the LTCA sources: a change of the physics never reuses an old table."""
    here = Path(__file__).resolve().parent.parent  # the package
    h = hashlib.sha256()
    for name in ("rig/involute.py", "geometry/gear_geometry.py", "geometry/tooth_compliance.py",
                 "geometry/tooth_contact.py", "geometry/tooth_load_sharing.py", "mesh/mesh_tables.py"):
        h.update((here / name).read_bytes())
    return h.hexdigest()


def _cache_key(rig: Rig, n_phase: int, n_delta: int, torques: np.ndarray) -> str:
    g = asdict(rig.gears)  # nested: the tip reliefs are dataclasses too
    payload = {"version": TABLE_VERSION, "source": _source_digest(), "pairs": PAIRS,
               "teeth": (rig.teeth_sun, rig.teeth_planet, rig.teeth_ring),
               "n_planets": rig.n_planets, "gears": g, "n_phase": n_phase, "n_delta": n_delta,
               "torques": [float(t) for t in torques]}
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


_MEMO: dict[str, dict[str, np.ndarray]] = {}


def ltca_tables(rig: Rig | None = None, n_phase: int = TABLE_N_PHASE, n_delta: int = TABLE_N_DELTA,
                torques: np.ndarray = TABLE_TORQUES, rebuild: bool = False) -> tuple[dict[str, np.ndarray], Path]:
    """The cached tables (built and written on first use) and the cache file path."""
    rig = rig or DEFAULT_RIG
    key = _cache_key(rig, n_phase, n_delta, np.asarray(torques, float))
    path = cache_dir() / f"ltca_{key}.npz"
    if not rebuild and key in _MEMO and path.exists():
        return _MEMO[key], path
    data = None
    if not rebuild and path.exists():
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError):
            data = None   # corrupt or partial file: rebuild it
    if data is None:
        data = build_tables(rig, n_phase, n_delta, torques)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, **data)
        os.replace(tmp, path)   # atomic: concurrent builders never see a half-written table
    _MEMO[key] = data
    return data, path


def ltca_mesh_law(rig: Rig | None = None) -> TabulatedMeshLaw:
    """The LTCA force law F(phase, delta) of both meshes, from the cached table."""
    data, path = ltca_tables(rig)
    table = MeshTable(force=data["force"], delta_max=data["delta_max"],
                      pitch_phase=tuple(float(v) for v in data["pitch_phase"]))
    return TabulatedMeshLaw(table, name=str(data["name"]))


def default_mesh_law(rig: Rig = DEFAULT_RIG) -> MeshLaw:
    """The mesh law used when none is given (by ``solver.Solver``, ``modal``, ``mesh_lines``): the loaded tooth
    contact analysis tables of ``rig`` (built once, cached on disk)."""
    return ltca_mesh_law(rig)

"""The planar lateral–torsional lumped-parameter model (Lin & Parker 1999; Parker 2000): matrices and modes.

Every member of a planetary set (carrier, ring, sun, planets 1..N) has three coordinates in the carrier
frame, which turns at the carrier speed Ω (docs/lateral-torsional.md):

* central members (carrier, ring, sun): translations ``x``, ``y`` of the centre (m, carrier frame) and the
  rotation ``u = r·θ`` (m; base radius for sun and ring, the operating centre distance ``a`` for the
  carrier, as in the torsional model, ``model.py``);
* planet n at angle ψ_n: translations of its centre, ``radial`` (along e_r = (cos ψ_n, sin ψ_n)) and
  ``tangential`` (along e_t = (−sin ψ_n, cos ψ_n)), and ``u = r_bp·θ_n``.

Coordinates come in 3×3 blocks, member by member: per set ``carrier, ring, sun, planet1..planetN``, each
``(x, y, u)`` (planets ``(radial, tangential, u)``); the back-to-back rig has the reaction set then the test
set, 6·(3 + N) coordinates; a single stage one set, 3·(3 + N).

Mesh deflections along the line of action (σ the loaded-flank sign of the set, α the mesh's operating
pressure angle, X_j the translation of member j)::

    sun–planet n:  δ = σ·(u_s + u_n) + (X_s − X_n)·n_s,   n_s =  sin α_sp·e_r + σ·cos α_sp·e_t
    ring–planet n: δ = σ·(u_r − u_n) + (X_r − X_n)·n_r,   n_r = −sin α_rp·e_r + σ·cos α_rp·e_t

n is the direction in which the loaded flank pushes the planet (its radial part is the separating force:
away from the sun, toward the centre from the ring). With σ = +1 these are Lin & Parker's (1999) δ_sn,
δ_rn (their ψ_sn = ψ_n − α_s, ψ_rn = ψ_n + α_r); σ = −1 loads the mirror flanks. With the translations
held (X = 0 for central members, the planet centres on their pins: X_n = u_c·e_t), δ is the torsional
model's ``σ·(x_s + x_n − x_c·cos α_sp)``, ``σ·(x_r − x_n − x_c·cos α_rp)``.

Supports: an isotropic radial spring per central member to the ground (bearing), per planet to its pin
on the carrier (the pin's point moves by ``X_c + u_c·e_t``), the torsional springs of the torsional model
on the ``u``'s (back-to-back: shafts and ring supports; single stage: the fixed member's ground), and
between the two sets the sun shaft's and carrier shaft's lateral springs (``Rig.k_lateral_*``).

Equation of motion in the carrier frame (Ω constant)::

    M·q̈ + 2Ω·G·q̇ + (K_support + K_mesh − Ω²·M_t)·q = f

``M = diag(m, m, I/r²)`` per member (Table 2's masses; the reaction ring's rotation carries the hung mass
as in the torsional model), ``G`` per member ``m·[[0, −1, 0], [1, 0, 0], [0, 0, 0]]`` (skew), ``M_t`` the
translational part of M. ``K_mesh = Σ k̄_j·g_j·g_jᵀ`` with ``δ_j = g_j·q`` and k̄_j the mesh law's mean
stiffness at the quasi-static load. The gyroscopic and centripetal terms enter the modes only when asked
(``Rig.include_gyroscopic``; their size: :func:`gyroscopic_magnitudes`).

Layer: models (the dynamic models). Uses: rig, geometry, mesh.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..geometry.gear_geometry import set_geometry
from ..geometry.kinematics import stage_kinematics, stage_lever, stage_sigma
from ..mesh.mesh_law import RING_PLANET, SUN_PLANET, MeshLaw
from ..rig.parameters import GRAVITY, Rig

__all__ = ["LTSystem", "LTModes", "build_lt_model", "lt_coordinate_order",
           "lt_system", "lt_matrices", "lt_damping", "modes", "mode_types",
           "carrier_speed", "gyroscopic_magnitudes", "coordinate_names", "MODE_TYPES"]

CENTRAL = ("carrier", "ring", "sun")
#: The mode types of Lin & Parker (1999) for equally spaced planets, and "mixed" for any other shape.
MODE_TYPES = ("rotational", "translational", "planet", "mixed")
#: Loaded-flank sign per set of the back-to-back rig (reaction, test), as in model.py.
_SIGMA_RIG = (+1.0, -1.0)
#: Torque (N·m) below which the mean mesh stiffness is taken at this floor (model.DAMPING_REFERENCE_TORQUE).
_TORQUE_FLOOR = 10.0


def _set_names(layout: str) -> tuple[str, ...]:
    return ("stage",) if layout == "single-stage" else ("reaction", "test")


def coordinate_names(n_planets: int, layout: str = "back-to-back") -> tuple[str, ...]:
    """Names of the coordinates, in model order: ``{set}_{member}_{x|y|u}``, planets ``_radial|_tangential|_u``."""
    out = []
    for s in _set_names(layout):
        for member in CENTRAL:
            out += [f"{s}_{member}_{c}" for c in ("x", "y", "u")]
        for n in range(1, n_planets + 1):
            out += [f"{s}_planet{n}_{c}" for c in ("radial", "tangential", "u")]
    return tuple(out)


@dataclass(frozen=True)
class LTSystem:
    """The lateral–torsional matrices of a rig or stage (SI; coordinates in m, see module docstring)."""

    names: tuple[str, ...]
    mass: np.ndarray            # (n, n) M, diagonal
    k_support: np.ndarray       # (n, n) bearings, pins, torsional supports and shafts, lateral shaft springs
    mesh_gradient: np.ndarray   # (meshes, n) g_j: delta_j = g_j·q
    mesh_stiffness: np.ndarray  # (meshes,) N/m, mean stiffness at the load
    mesh_names: tuple[str, ...]
    gyroscopic: np.ndarray      # (n, n) G, skew: the Coriolis force is 2·Omega·G·q'
    translational_mass: np.ndarray  # (n, n) M_t: the centripetal stiffness is -Omega²·M_t
    support_stiffness: np.ndarray   # (n,) N/m, each central member's radial support to the ground (0 elsewhere)
    pin_gradient: np.ndarray    # (2·N·sets, n): each planet's pin deflection, radial then tangential, planet by planet
    pin_stiffness: float        # N/m, of every pin (both directions)
    n_planets: int
    layout: str
    sigma: tuple[float, ...]    # loaded-flank sign per set

    @property
    def stiffness(self) -> np.ndarray:
        """K = K_support + Σ k̄_j·g_j·g_jᵀ (N/m)."""
        g = self.mesh_gradient
        return self.k_support + g.T @ (self.mesh_stiffness[:, None] * g)

    @property
    def n_sets(self) -> int:
        return len(self.sigma)

    def block(self, s: int, member: int) -> slice:
        """The three coordinates of ``member`` (0 carrier, 1 ring, 2 sun, 3 + p planet p+1) of set ``s``."""
        o = 3 * ((3 + self.n_planets) * s + member)
        return slice(o, o + 3)


def _mesh_load(rig: Rig, geo, torque: float) -> float:
    """Quasi-static force (N) of every mesh: back-to-back T_arm/(N·r_br); a single stage's input torque
    over N times the input member's lever (r_bs, r_br, or r_bs + r_br for the carrier)."""
    n = rig.n_planets
    if rig.layout == "back-to-back":
        return torque / (n * geo.rb_ring)
    return torque / (n * stage_lever(rig, rig.stage_input))


class _Assembly:
    """The lateral–torsional matrices while they are assembled: the diagonal mass, the support stiffness and the
    coordinate index (set ``s``, member ``member`` in carrier, ring, sun, planets 1..N, component ``c``)."""

    def __init__(self, rig: Rig, support_scale: float) -> None:
        self.rig, self.scale = rig, support_scale
        self.geo = set_geometry(rig)
        self.single = rig.layout == "single-stage"
        self.n_sets = 1 if self.single else 2
        self.per_set = 3 * (3 + rig.n_planets)
        self.n = self.n_sets * self.per_set
        geo = self.geo
        self.radius = {"carrier": geo.centre_distance, "ring": geo.rb_ring, "sun": geo.rb_sun}
        self.m = np.zeros(self.n)
        self.k = np.zeros((self.n, self.n))

    def idx(self, s: int, member: int, c: int) -> int:
        return s * self.per_set + 3 * member + c

    def spring(self, i: int, j: int | None, stiffness: float) -> None:
        """A spring between coordinates i and j (None: the ground)."""
        k = self.k
        k[i, i] += stiffness
        if j is not None:
            k[j, j] += stiffness
            k[i, j] -= stiffness
            k[j, i] -= stiffness

    def add(self, g: np.ndarray, stiffness: float) -> None:
        """A spring on the deflection g·q."""
        self.k[:, :] += stiffness * np.outer(g, g)


def _masses(a: _Assembly) -> None:
    rig, idx = a.rig, a.idx
    mass_of = {"carrier": rig.mass_carrier, "ring": rig.mass_ring, "sun": rig.mass_sun}
    inertia_of = {"carrier": rig.inertia_carrier, "ring": rig.inertia_ring, "sun": rig.inertia_sun}
    for s in range(a.n_sets):
        for j, member in enumerate(CENTRAL):
            a.m[idx(s, j, 0)] = a.m[idx(s, j, 1)] = mass_of[member]
            a.m[idx(s, j, 2)] = inertia_of[member] / a.radius[member] ** 2
        for p in range(rig.n_planets):
            a.m[idx(s, 3 + p, 0)] = a.m[idx(s, 3 + p, 1)] = rig.mass_planet
            a.m[idx(s, 3 + p, 2)] = rig.inertia_planet / a.geo.rb_planet**2


def _torsional_supports(a: _Assembly, arm_torque: float) -> None:
    """Supports and shafts as in the torsional model (springs between absolute rotations)."""
    rig, idx, spring = a.rig, a.idx, a.spring
    rbs, rbr, ca = a.geo.rb_sun, a.geo.rb_ring, a.geo.centre_distance
    if a.single:
        j = CENTRAL.index(rig.stage_fixed)
        spring(idx(0, j, 2), None, rig.k_stage_fixed_support / a.radius[rig.stage_fixed] ** 2)
        return
    spring(idx(0, 2, 2), idx(1, 2, 2), rig.k_sun_shaft / rbs**2)
    spring(idx(0, 0, 2), idx(1, 0, 2), rig.k_carrier_shaft / ca**2)
    spring(idx(1, 1, 2), None, rig.k_test_ring_support / rbr**2)
    spring(idx(0, 1, 2), None, rig.k_reaction_ring_support / rbr**2)
    if rig.hung_mass:  # the hung weights' inertia on the reaction ring's rotation (model.py)
        a.m[idx(0, 1, 2)] += rig.arm_length / (GRAVITY * rbr**2) * arm_torque


def _radial_supports(a: _Assembly) -> np.ndarray:
    """The central members' bearings and, on the rig, the lateral springs of the shafts between the sets' suns
    and carriers; returns the bearing stiffness per coordinate (N/m)."""
    rig, idx = a.rig, a.idx
    support = np.zeros(a.n)
    for s in range(a.n_sets):
        clamped = (rig.stage_fixed == "ring") if a.single else (s == 1)
        k_ring = rig.k_bearing_ring_clamped if clamped else rig.k_bearing_ring
        for j, kb in enumerate((rig.k_bearing_carrier, k_ring, rig.k_bearing_sun)):
            for c in (0, 1):
                support[idx(s, j, c)] = kb * a.scale
                a.spring(idx(s, j, c), None, kb * a.scale)
    if not a.single:
        for j, kl in ((2, rig.k_lateral_sun_shaft), (0, rig.k_lateral_carrier_shaft)):
            for c in (0, 1):
                a.spring(idx(0, j, c), idx(1, j, c), kl * a.scale)
    return support


def _pins(a: _Assembly, s: int, psis) -> list[np.ndarray]:
    """Set ``s``'s planet pins: planet centre minus the carrier's pin point X_c + u_c·e_t, radial and
    tangential; each is added to the stiffness, and their deflection gradients are returned."""
    idx, pins = a.idx, []
    for p, psi in enumerate(psis):
        er = np.array([math.cos(psi), math.sin(psi)])
        et = np.array([-math.sin(psi), math.cos(psi)])
        pr, pt = idx(s, 3 + p, 0), idx(s, 3 + p, 1)
        for e, own in ((er, pr), (et, pt)):
            g = np.zeros(a.n)
            g[own] = 1.0
            g[idx(s, 0, 0)] -= e[0]
            g[idx(s, 0, 1)] -= e[1]
            if own == pt:
                g[idx(s, 0, 2)] -= 1.0
            a.add(g, a.rig.k_bearing_planet * a.scale)
            pins.append(g)
    return pins


def _meshes(a: _Assembly, s: int, psis, sig: float) -> tuple[list[np.ndarray], list[str], list[str]]:
    """Set ``s``'s mesh deflection gradients along the lines of action, their names and their types."""
    idx, geo = a.idx, a.geo
    set_name = _set_names(a.rig.layout)[s]
    grads, names, types = [], [], []
    for kind, member, alpha, u_sign in (("sun_planet", 2, geo.alpha_sp, +1.0), ("ring_planet", 1, geo.alpha_rp, -1.0)):
        sin_a, cos_a = math.sin(alpha), math.cos(alpha)
        radial = +1.0 if kind == "sun_planet" else -1.0  # separating: away from the sun, inward from the ring
        for p, psi in enumerate(psis):
            er = np.array([math.cos(psi), math.sin(psi)])
            et = np.array([-math.sin(psi), math.cos(psi)])
            normal = radial * sin_a * er + sig * cos_a * et
            g = np.zeros(a.n)
            g[idx(s, member, 2)] += sig
            g[idx(s, 3 + p, 2)] += sig * u_sign
            g[idx(s, member, 0)] += normal[0]
            g[idx(s, member, 1)] += normal[1]
            g[idx(s, 3 + p, 0)] -= radial * sin_a       # −X_n·n, radial part
            g[idx(s, 3 + p, 1)] -= sig * cos_a          # −X_n·n, tangential part
            grads.append(g)
            names.append(f"{set_name}_{kind}{p + 1}")
            types.append(SUN_PLANET if kind == "sun_planet" else RING_PLANET)
    return grads, names, types


def lt_system(rig: Rig, mesh_law: MeshLaw, arm_torque: float, *, support_scale: float = 1.0) -> LTSystem:
    """The lateral–torsional matrices of ``rig`` (its ``layout``) at ``arm_torque`` (N·m; for a single stage
    the input member's torque). ``support_scale`` multiplies every radial bearing, pin and lateral shaft
    stiffness (not the torsional ones): the torsional-limit checks."""
    if not (np.isfinite(arm_torque) and arm_torque >= 0):
        raise ValueError(f"arm_torque must be a finite torque >= 0 N.m, got {arm_torque!r}")
    if not (np.isfinite(support_scale) and support_scale > 0):
        raise ValueError(f"support_scale must be a finite factor > 0, got {support_scale!r}")
    a = _Assembly(rig, support_scale)
    _masses(a)
    _torsional_supports(a, arm_torque)
    support = _radial_supports(a)
    psi_sets = [rig.planet_angles_reaction] if a.single else [rig.planet_angles_reaction, rig.planet_angles_test]
    sigma = (stage_sigma(rig),) if a.single else _SIGMA_RIG
    grads, mesh_names, mesh_types, pins = [], [], [], []
    for s in range(a.n_sets):
        pins += _pins(a, s, psi_sets[s])
        g, names, types = _meshes(a, s, psi_sets[s], sigma[s])
        grads += g
        mesh_names += names
        mesh_types += types

    load = _mesh_load(rig, a.geo, max(arm_torque, _TORQUE_FLOOR))
    k_mean = {t: mesh_law.mean_stiffness(t, load) for t in (SUN_PLANET, RING_PLANET)}
    mesh_k = np.array([k_mean[t] for t in mesh_types])
    m = a.m
    gyro = np.zeros((a.n, a.n))
    mt = np.zeros(a.n)
    for b in range(0, a.n, 3):
        gyro[b, b + 1], gyro[b + 1, b] = -m[b], m[b]
        mt[b], mt[b + 1] = m[b], m[b + 1]
    return LTSystem(names=coordinate_names(rig.n_planets, rig.layout), mass=np.diag(m), k_support=a.k,
                    mesh_gradient=np.array(grads), mesh_stiffness=mesh_k, mesh_names=tuple(mesh_names),
                    gyroscopic=gyro, translational_mass=np.diag(mt), support_stiffness=support,
                    pin_gradient=np.array(pins), pin_stiffness=rig.k_bearing_planet * support_scale,
                    n_planets=rig.n_planets, layout=rig.layout, sigma=tuple(sigma))


def lt_matrices(rig: Rig, mesh_law: MeshLaw, arm_torque: float, *,
                support_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """(M, K, coordinate names) of the lateral–torsional model of ``rig`` (its layout) at ``arm_torque``
    (N·m; a single stage: the input member's torque), K at the mean mesh stiffness; see :func:`lt_system`."""
    system = lt_system(rig, mesh_law, arm_torque, support_scale=support_scale)
    return system.mass, system.stiffness, system.names


def lt_damping(rig: Rig, mesh_law: MeshLaw, arm_torque: float, *, rayleigh: bool = True) -> np.ndarray:
    """Damping matrix (N·s/m): a dashpot c = 2·ζ·sqrt(k·m) beside each radial support (the Rig's bearing
    damping ratios, m the member's mass), plus the paper's Rayleigh α·M + β·K when ``rayleigh``."""
    system = lt_system(rig, mesh_law, arm_torque)
    single = rig.layout == "single-stage"
    zeta = np.zeros(len(system.names))
    for s in range(system.n_sets):
        clamped = (rig.stage_fixed == "ring") if single else (s == 1)
        z_ring = rig.zeta_bearing_ring_clamped if clamped else rig.zeta_bearing_ring
        for j, z in enumerate((rig.zeta_bearing_carrier, z_ring, rig.zeta_bearing_sun)):
            b = system.block(s, j)
            zeta[b.start:b.start + 2] = z
    m = np.diag(system.mass)
    c = np.diag(2.0 * zeta * np.sqrt(system.support_stiffness * m))  # central members' bearings
    # each pin's dashpot acts on the pin deflection (planet centre relative to the carrier's pin point)
    c_pin = 2.0 * rig.zeta_bearing_planet * math.sqrt(system.pin_stiffness * rig.mass_planet)
    c += c_pin * system.pin_gradient.T @ system.pin_gradient
    if rayleigh:
        c += rig.rayleigh_mass * system.mass + rig.rayleigh_stiffness * system.stiffness
    return c


def carrier_speed(rig: Rig, input_speed: float) -> float:
    """The carrier's speed (rad/s) when the input member turns at ``input_speed`` (rad/s): the back-to-back
    rig's motor drives the suns (ring still), a single stage its input member (fixed member still); Willis:
    (ω_s − ω_c)·Z_s = −(ω_r − ω_c)·Z_r."""
    if rig.layout == "back-to-back":  # ring still, suns driven: ω_c = ω_s·Z_s/(Z_s + Z_r)
        return input_speed * rig.teeth_sun / (rig.teeth_sun + rig.teeth_ring)
    return input_speed * stage_kinematics(rig)["carrier"]


@dataclass(frozen=True)
class LTModes:
    """Modes of the lateral–torsional model: natural frequencies (Hz, ascending), mass-normalised shapes
    (coordinates × modes; complex with the gyroscopic terms), each mode's type (:data:`MODE_TYPES`)."""

    frequencies: np.ndarray
    shapes: np.ndarray
    types: tuple[str, ...]
    names: tuple[str, ...]
    carrier_speed: float  # rad/s, 0 unless the gyroscopic terms were included


def modes(rig: Rig, mesh_law: MeshLaw, arm_torque: float = 100.0, *, include_gyroscopic: bool | None = None,
          input_speed: float = 1500.0 * math.pi / 30.0, support_scale: float = 1.0) -> LTModes:
    """Natural frequencies, shapes and types of the lateral–torsional model at ``arm_torque`` (N·m).

    ``include_gyroscopic`` (default: ``rig.include_gyroscopic``) adds 2Ω·G and −Ω²·M_t at the carrier
    speed Ω that ``input_speed`` (rad/s of the motor or the stage's input, default 1500 rpm) gives; the
    problem is then quadratic (solved in state space) and the shapes complex."""
    system = lt_system(rig, mesh_law, arm_torque, support_scale=support_scale)
    gyro = rig.include_gyroscopic if include_gyroscopic is None else include_gyroscopic
    mm, kk = system.mass, system.stiffness
    if not gyro:
        lam, shapes = scipy.linalg.eigh(kk, mm)
        lam = np.where(np.abs(lam) < 1e-12 * lam.max(), 0.0, lam)
        freqs = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
        omega = 0.0
    else:
        omega = carrier_speed(rig, input_speed)
        n = len(system.names)
        minv = np.diag(1.0 / np.diag(mm))
        a = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-minv @ (kk - omega**2 * system.translational_mass), -minv @ (2 * omega * system.gyroscopic)]])
        lam, vec = scipy.linalg.eig(a)
        keep = np.argsort(lam.imag)[n:]  # one of each conjugate pair (imaginary part >= 0)
        order = keep[np.argsort(lam.imag[keep])]
        freqs = np.abs(lam.imag[order]) / (2 * np.pi)
        freqs = np.where(freqs < 1e-7 * freqs.max(), 0.0, freqs)  # the rigid rotation: ω² at round-off, as above
        shapes = vec[:n, order]
        scale = np.sqrt(np.einsum("ij,ij->j", shapes.conj(), mm @ shapes).real)
        shapes = shapes / np.where(scale > 0, scale, 1.0)
    types = mode_types(system, shapes)
    return LTModes(frequencies=freqs, shapes=shapes, types=types, names=system.names, carrier_speed=omega)


def mode_types(system: LTSystem, shapes: np.ndarray, tol: float = 1e-6) -> tuple[str, ...]:
    """Lin & Parker's type of each mode (columns of ``shapes``), from its kinetic energy: *rotational* —
    the central members do not translate and every planet of a set moves alike (in its own frame);
    *translational* — the central members translate and do not rotate; *planet* — the central members
    are still; else *mixed*. ``tol``: energy fraction taken as zero."""
    m = np.diag(system.mass)
    n_p = system.n_planets
    out = []
    for k in range(shapes.shape[1]):
        q = shapes[:, k]
        energy = m * np.abs(q) ** 2
        total = energy.sum()
        if total == 0:
            out.append("mixed")
            continue
        trans = rot = unlike = 0.0
        for s in range(system.n_sets):
            for j in range(3):
                b = system.block(s, j)
                trans += energy[b.start] + energy[b.start + 1]
                rot += energy[b.start + 2]
            first = q[system.block(s, 3)]
            for p in range(1, n_p):
                b = system.block(s, 3 + p)
                unlike += float(np.sum(m[b] * np.abs(q[b] - first) ** 2))
        trans, rot, unlike = trans / total, rot / total, unlike / total
        if trans < tol and unlike < tol:
            out.append("rotational")
        elif trans < tol and rot < tol:
            out.append("planet")
        elif rot < tol:
            out.append("translational")
        else:
            out.append("mixed")
    return tuple(out)


def gyroscopic_magnitudes(rig: Rig, input_rpm: float) -> dict[str, dict[str, float]]:
    """Size of the carrier frame's terms at ``input_rpm`` (the motor's, or the stage input's, speed): per
    member with a radial support, ``centripetal`` = Ω²·m/k_bearing (the −Ω²·M_t term against the bearing)
    and ``coriolis`` = 2Ω/sqrt(k/m) (the 2Ω·G term against the bearing's own oscillator); ``omega`` (rad/s)."""
    omega = carrier_speed(rig, input_rpm * math.pi / 30.0)
    single = rig.layout == "single-stage"
    members = {"sun": (rig.mass_sun, rig.k_bearing_sun), "carrier": (rig.mass_carrier, rig.k_bearing_carrier),
               "planet (pin)": (rig.mass_planet, rig.k_bearing_planet)}
    if not single or rig.stage_fixed != "ring":
        members["ring (bearing)"] = (rig.mass_ring, rig.k_bearing_ring)
    if not single or rig.stage_fixed == "ring":
        members["ring (clamped)"] = (rig.mass_ring, rig.k_bearing_ring_clamped)
    out: dict[str, dict[str, float]] = {}
    for name, (mass, kb) in members.items():
        if kb > 0:
            out[name] = {"omega": omega, "centripetal": omega**2 * mass / kb,
                         "coriolis": 2 * omega / math.sqrt(kb / mass)}
    return out


def lt_coordinate_order(n_planets: int, n_sets: int = 2) -> np.ndarray:
    """Index into :func:`coordinate_names` (3×3 blocks, back-to-back) of each coordinate of the time-domain
    model: first the torsional model's 2·(3 + N) rotations ``u`` in its order (``model.coordinate_names``),
    then the translations set by set, member by member (carrier, ring, sun, planets), x then y (planets:
    radial then tangential). The rotations keep the torsional model's places, so the mesh phases, the errors,
    the motor's coordinate, the hung mass and the sensors read the same indices in both models."""
    per_set = 3 * (3 + n_planets)
    rotations = [s * per_set + 3 * j + 2 for s in range(n_sets) for j in range(3 + n_planets)]
    translations = [s * per_set + 3 * j + c for s in range(n_sets) for j in range(3 + n_planets) for c in (0, 1)]
    return np.array(rotations + translations, dtype=np.int64)


def build_lt_model(rig: Rig, mesh_law: MeshLaw, torsional):
    """The time-domain lateral–torsional model of ``rig`` (back-to-back or single stage) as a ``model.Model``
    (the arrays the C run time and the numpy reference integrate), coordinates in :func:`lt_coordinate_order`;
    ``model.build_model`` calls it for ``rig.model == "lateral-torsional"``.

    ``torsional``: the torsional model (a ``model.Model``) of the same rig and layout, whose rotations carry Table 2's
    carrier alone (``planets_orbit=False``: the planets' translations hold their orbital inertia here). What it takes
    from it: the mesh phases, the
    manufacturing errors along the lines of action, the loads, the hung mass and the nominal rotation of the
    rotations. What it adds: the translations with Table 2's masses, the bearings and pins
    (:func:`lt_system`), six coordinates per mesh deflection, the planets' tangential coordinates in the
    nominal rotation (their centres orbit with the carrier: ``a`` m per rad of carrier rotation, so the
    planets' orbital inertia enters), and the bearings' and pins' dashpots (:func:`lt_damping`, without
    Rayleigh). The carrier frame's Coriolis and centripetal terms are left out of the time domain
    (:func:`gyroscopic_magnitudes` gives their size)."""
    tor = torsional
    n_p, n_sets = rig.n_planets, len(tor.sets)
    system = lt_system(rig, mesh_law, 0.0)  # the hung mass is the Model's mass_per_torque, not in here
    if system.sigma != tuple(float(tor.mesh_coefs[2 * n_p * s, 0]) for s in range(n_sets)):
        raise AssertionError("the lateral-torsional and torsional models must load the same flanks")
    order = lt_coordinate_order(n_p, n_sets)
    n_tor, n = len(tor.radii), len(order)
    where = np.empty(n, dtype=np.int64)
    where[order] = np.arange(n)  # LT-block index -> time-domain index
    mass = np.diag(system.mass)[order]
    if not np.allclose(mass[:n_tor], tor.mass, rtol=1e-14, atol=0.0):
        raise AssertionError("lateral-torsional rotations must carry the torsional model's masses")
    k_struct = system.k_support[np.ix_(order, order)]
    grads = system.mesh_gradient[:, order]
    nb = 3 + n_p
    mesh_dofs = np.zeros((grads.shape[0], 6), dtype=np.int64)
    for j in range(grads.shape[0]):
        s, member, planet = j // (2 * n_p), 2 if (j % (2 * n_p)) < n_p else 1, 3 + j % n_p
        u_c, u_p = nb * s + member, nb * s + planet
        t_c = n_tor + 2 * (nb * s + member)
        t_p = n_tor + 2 * (nb * s + planet)
        mesh_dofs[j] = (u_c, u_p, t_c, t_c + 1, t_p, t_p + 1)
        if np.any(np.delete(grads[j], mesh_dofs[j]) != 0.0):
            raise AssertionError(f"mesh {j}: its deflection involves other coordinates than {mesh_dofs[j]}")
    mesh_coefs = np.take_along_axis(grads, mesh_dofs, axis=1)
    rigid = np.zeros(n)
    rigid[:n_tor] = tor.rigid
    for s in range(n_sets):  # a planet's centre turns with the carrier: its tangential coordinate a·theta_c
        for p in range(n_p):
            rigid[n_tor + 2 * (nb * s + 3 + p) + 1] = tor.rigid[nb * s]
    radii = np.ones(n)
    radii[:n_tor] = tor.radii
    pad = np.zeros(n - n_tor)
    c_support = lt_damping(rig, mesh_law, 0.0, rayleigh=False)[np.ix_(order, order)]
    leaves = np.array([(nb * s + 3 + p, n_tor + 2 * (nb * s + 3 + p), n_tor + 2 * (nb * s + 3 + p) + 1)
                       for s in range(n_sets) for p in range(n_p)], dtype=np.int64)
    rings = np.array([(n_tor + 2 * (nb * s + 1), n_tor + 2 * (nb * s + 1) + 1) for s in range(n_sets)], dtype=np.int64)
    # a Model like the torsional one: the fields not given (geometry, mesh types and phases, planet angles, sets,
    # the motor's and the load's coordinates and radius) are its own
    return dataclasses.replace(
        tor, rig=rig, radii=radii, mass=mass,
        mass_per_torque=np.concatenate([tor.mass_per_torque, pad]),
        k_struct=np.ascontiguousarray(k_struct), mesh_dofs=mesh_dofs, mesh_coefs=np.ascontiguousarray(mesh_coefs),
        rigid=rigid, force_per_torque=np.concatenate([tor.force_per_torque, pad]),
        kind="lateral-torsional", names=tuple(str(system.names[i]) for i in order),
        support_damping=np.ascontiguousarray(c_support), errors=tor.error_tables(), leaf_blocks=leaves,
        ring_translation=rings)

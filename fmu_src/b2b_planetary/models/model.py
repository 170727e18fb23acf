"""Assembly of the torsional model (after Lin & Parker 1999), 2·(3 + N) DOF for N planets per set
(12 on the paper's rig): matrices, mesh projections, mesh phasing, the rigid-body mode, the external load.

Coordinates ``x_j = r_j·theta_j`` (m): base radius for sun, ring and planets, the operating centre
distance ``a`` for the carriers; absolute (inertial-frame) rotations, ordered
``{rc, rr, rs, r1..rN, tc, tr, ts, t1..tN}`` (r = reaction set, t = test set). Meshes per set: the N
sun–planet meshes, then the N ring–planet meshes (:func:`mesh_names`).

Mesh deflections along the line of action for planet n of a set (docs/model.md §2)::

    sun–planet:  delta = sigma·(x_s + x_n − x_c·cos a_sp)      a·cos a_sp = r_bs + r_bp
    ring–planet: delta = sigma·(x_r − x_n − x_c·cos a_rp)      a·cos a_rp = r_br − r_bp

``sigma`` is the loaded-flank sign of the set: power recirculates, so the two sets transmit
torque on opposite flanks. With a positive arm torque the reaction set loads the flanks of
positive deflection (sigma = +1) and the test set the others (sigma = −1); every mesh of both
sets then carries ``T_arm/(N·r_br)`` in compression.

The motor is an ideal speed source on the reaction sun (the motor end of the sun shaft, paper
Fig. 1): that coordinate is prescribed, and the motion is solved relative to the nominal rigid
rotation ``x = rigid·s(t) + u`` (``s`` = motor angle), so mass-proportional damping acts on ``u``
only and does not brake the rotation.

The arm torque is made by weights hung on the arm (``Rig.hung_mass``): their mass T/(g·L) at the
arm length L adds the inertia T·L/g to the reaction ring, so M depends on the arm torque:
``M(T) = diag(mass + mass_per_torque·T)``. The reaction ring takes no part in the nominal rotation
(``rigid`` is 0 there), so a varying inertia meets only vibration velocities (docs/model.md §2).

Layer: models (the dynamic models). Uses: rig, geometry, mesh, models.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..geometry.gear_geometry import SetGeometry, set_geometry
from ..geometry.kinematics import mesh_load, stage_kinematics, stage_lever, stage_sigma
from ..mesh.mesh_errors import COEF_PITCH, COEF_PITCH_ANGLE, DOF_CARRIER, DOF_PITCH, error_tables
from ..mesh.mesh_law import RING_PLANET, SUN_PLANET, MeshLaw
from ..rig.parameters import ASSEMBLY_TOLERANCE, GRAVITY, Rig
from .lateral_torsional import build_lt_model

__all__ = ["Model", "build_model", "carrier_inertia", "COORDINATE_NAMES", "MESH_NAMES", "SPRING_NAMES", "MOTOR_DOF",
           "FREE_DOFS",
           "coordinate_names", "mesh_names", "spring_names", "free_dofs", "mesh_phasing",
           "projection_matrix"]

SETS = ("reaction", "test")
#: Members of a set before its planets; a set's block of coordinates is these then planet1..planetN.
CENTRAL_MEMBERS = ("carrier", "ring", "sun")


#: The single stage's one set (layout "single-stage").
STAGE_SETS = ("stage",)


def coordinate_names(n_planets: int, sets: tuple[str, ...] = SETS) -> tuple[str, ...]:
    """Names of the 2·(3 + N) coordinates of a rig with ``n_planets`` planets per set, in model order
    (``sets``: :data:`STAGE_SETS` for a single stage's 3 + N)."""
    return tuple(f"{s}_{c}" for s in sets for c in CENTRAL_MEMBERS + tuple(f"planet{n}" for n in
                                                                           range(1, n_planets + 1)))


def mesh_names(n_planets: int, sets: tuple[str, ...] = SETS) -> tuple[str, ...]:
    """Names of the 4·N meshes (per set: sun–planet 1..N, ring–planet 1..N), in model order (a single
    stage, ``sets`` = :data:`STAGE_SETS`: 2·N)."""
    return tuple(f"{s}_{m}{n}" for s in sets for m in ("sun_planet", "ring_planet") for n in range(1, n_planets + 1))


def spring_names(n_planets: int) -> tuple[str, ...]:
    """The structural springs, then the meshes: the strain-energy columns of ``modal``."""
    return ("sun_shaft", "carrier_shaft", "test_ring_support", "reaction_ring_support") + mesh_names(n_planets)


def free_dofs(n_planets: int) -> tuple[int, ...]:
    """The coordinates the solvers solve for: all but the prescribed motor coordinate."""
    return tuple(i for i in range(2 * (len(CENTRAL_MEMBERS) + n_planets)) if i != MOTOR_DOF)


def _n_coordinates(n_meshes: int) -> int:
    """Coordinates of the model with ``n_meshes`` = 4·N meshes: 2·(3 + N)."""
    return 2 * len(CENTRAL_MEMBERS) + n_meshes // 2


# Coordinate offsets inside a set's block of 3 + N.
_C, _R, _S, _P = 0, 1, 2, 3
MOTOR_DOF = 2          # the reaction sun (prescribed)
#: The paper's rig (N = 3): its names, for callers that know only that rig.
COORDINATE_NAMES = coordinate_names(3)
MESH_NAMES = mesh_names(3)
SPRING_NAMES = spring_names(3)
FREE_DOFS = free_dofs(3)
#: Floor of the arm torque (N·m) at which the damping matrix's mean stiffness is taken: at zero
#: load a Hertzian contact has zero stiffness.
DAMPING_REFERENCE_TORQUE = 10.0
_SIGMA = (+1.0, -1.0)  # loaded-flank sign per set (reaction, test)
# Sense of travel of the contact along the line of action relative to the tables' (test-set) sense:
# in the reaction set the planet drives the sun (and the ring drives the planet), so the path is run backwards.
_DIRECTION = (-1.0, +1.0)


def projection_matrix(mesh_dofs: np.ndarray, mesh_coefs: np.ndarray, n: int | None = None) -> np.ndarray:
    """(meshes, coordinates) matrix G of the mesh deflections: delta = G·x; ``n`` coordinates (default the
    torsional model's 2·(3 + N); the lateral-torsional model's mesh rows have 6 entries, not 3)."""
    g = np.zeros((mesh_dofs.shape[0], _n_coordinates(mesh_dofs.shape[0]) if n is None else n))
    for j in range(g.shape[0]):
        for d, c in zip(mesh_dofs[j], mesh_coefs[j], strict=True):
            g[j, d] += c
    return g


@dataclass(frozen=True)
class Model:
    """Everything the solver needs, as plain arrays (SI units; x-coordinates in m). Shapes for N
    planets per set: n = 2·(3 + N) coordinates, 4·N meshes (12 and 12 on the paper's rig), each mesh row
    3 wide. The lateral-torsional model (``lateral_torsional.build_lt_model``) has the same first 2·(3 + N)
    coordinates, then the translations (n = 6·(3 + N)), mesh rows 6 wide and the fields after ``kind``."""

    rig: Rig
    geometry: SetGeometry
    radii: np.ndarray          # (n,) m
    mass: np.ndarray           # (n,) kg, the diagonal of M in x-coordinates (I/r²), without the hung mass
    mass_per_torque: np.ndarray  # (n,) kg per N·m of arm torque: the hung mass's L/(g·r²) on the reaction ring
    k_struct: np.ndarray       # (n, n) N/m, shafts and ring supports
    mesh_dofs: np.ndarray      # (4N, 3) int, coordinates each mesh deflection involves
    mesh_coefs: np.ndarray     # (4N, 3), delta_j = sum coefs·x[dofs]
    mesh_type: np.ndarray      # (4N,) int, SUN_PLANET or RING_PLANET
    phase_dofs: np.ndarray     # (4N, 2) int
    phase_coefs: np.ndarray    # (4N, 2) mesh cycles per rad: phase_j = sum coefs·theta[dofs] + offset
    phase_offsets: np.ndarray  # (4N,) mesh cycles
    rigid: np.ndarray          # (n,) m per rad of motor (reaction sun) rotation
    force_per_torque: np.ndarray  # (n,) N per N·m of arm torque
    planet_angles: np.ndarray  # (2, N) rad, per set
    sun_ring_phase: float      # gamma_rs (mesh cycles), Parker & Lin 2004
    pitch_phase: tuple[float, float] = (0.0, 0.0)  # mesh cycles at which a pair is at the pitch point (sp, rp)
    #: "torsional" or "lateral-torsional"; the fields below are the lateral-torsional model's (None: torsional).
    kind: str = "torsional"
    names: tuple[str, ...] | None = None         # coordinate names (n)
    support_damping: np.ndarray | None = None    # (n, n) N·s/m, the bearings' and pins' dashpots
    errors: tuple[np.ndarray, np.ndarray] | None = None  # error_tables(), taken from the torsional model
    leaf_blocks: np.ndarray | None = None        # (2N, 3) int, each planet's (u, radial, tangential)
    ring_translation: np.ndarray | None = None   # (2, 2) int, (x, y) of the ring of each set (reaction, test)
    #: The layout's: its sets (SETS or STAGE_SETS), the prescribed (motor or input member's) coordinate, the
    #: loaded one (reaction ring, or the stage's output member) and the radius (m) of the mesh load:
    #: every mesh carries T/(N·load_radius) under the load torque T (rig: r_br; stage: the output's lever).
    sets: tuple[str, ...] = SETS
    motor_dof: int = MOTOR_DOF
    load_dof: int = _R
    load_radius: float | None = None

    @property
    def n_planets(self) -> int:
        return self.planet_angles.shape[1]

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return coordinate_names(self.n_planets, self.sets) if self.names is None else self.names

    @property
    def mesh_names(self) -> tuple[str, ...]:
        return mesh_names(self.n_planets, self.sets)

    @property
    def free_dofs(self) -> tuple[int, ...]:
        return tuple(i for i in range(len(self.radii)) if i != self.motor_dof)

    @property
    def mesh_radius(self) -> float:
        """The radius (m) of the mesh load: T/(N·mesh_radius) per mesh (rig: r_br)."""
        return self.geometry.rb_ring if self.load_radius is None else self.load_radius

    @property
    def projection(self) -> np.ndarray:
        """(meshes, coordinates) matrix G: delta = G·x."""
        return projection_matrix(self.mesh_dofs, self.mesh_coefs, len(self.radii))

    def mass_at(self, arm_torque: float) -> np.ndarray:
        """Diagonal of M (kg, x-coordinates) with the weights that make ``arm_torque`` (N·m) hung."""
        return self.mass + self.mass_per_torque * arm_torque

    def mesh_load(self, arm_torque: float) -> float:
        """Quasi-static force (N) of every mesh under ``arm_torque`` (N·m): T/(N·r_br)."""
        return mesh_load(arm_torque, self.n_planets, self.mesh_radius)

    def stiffness_matrix(self, mesh_stiffness: np.ndarray) -> np.ndarray:
        """K = K_struct + G^T diag(k) G for the mesh stiffnesses ``mesh_stiffness`` (N/m)."""
        g = self.projection
        return self.k_struct + g.T @ (np.asarray(mesh_stiffness)[:, None] * g)

    def mean_mesh_stiffness(self, mesh_law: MeshLaw, arm_torque: float) -> np.ndarray:
        """Phase-averaged tangent stiffness (N/m) of each mesh at the quasi-static load."""
        load = self.mesh_load(arm_torque)
        k = {t: mesh_law.mean_stiffness(t, load) for t in (SUN_PLANET, RING_PLANET)}
        return np.array([k[int(t)] for t in self.mesh_type])

    def error_tables(self) -> tuple[np.ndarray, np.ndarray]:
        """The rig's manufacturing errors per mesh (``mesh_errors.error_tables``): (coefs, dofs)."""
        if self.errors is not None:
            return self.errors[0].copy(), self.errors[1].copy()
        geo, rig = self.geometry, self.rig
        errors = (rig.errors_reaction,) if self.sets == STAGE_SETS else (rig.errors_reaction, rig.errors_test)
        coefs, dofs = error_tables(errors, self.mesh_dofs, self.mesh_coefs,
                                   self.mesh_type == RING_PLANET, self.planet_angles, (geo.alpha_sp, geo.alpha_rp),
                                   (geo.contact_ratio_sp, geo.contact_ratio_rp),
                                   (rig.teeth_sun, rig.teeth_planet, rig.teeth_ring))
        self._centre_pitch_pulses(coefs, dofs)
        return coefs, dofs

    def _centre_pitch_pulses(self, coefs: np.ndarray, dofs: np.ndarray) -> None:
        """Move each pitch-error pulse (in place) from the tooth's nominal place on the line of centres to
        the nearest instant its mesh is at the pitch point, so that the errored tooth is the one the mesh
        phases have in single contact there (docs/model.md §2). Under the rigid rotation (motor angle s)
        the pulse variable turns at ``a`` rad and the mesh phase at ``b`` cycles per rad of s; the pulse
        centre moves by the phase residual r: ``angle += a·r/b`` (less than half a pitch)."""
        turn = self.rigid / self.radii  # rad of each gear per rad of motor rotation
        for j in np.nonzero(coefs[:, COEF_PITCH])[0]:
            a = turn[dofs[j, DOF_PITCH]] - turn[dofs[j, DOF_CARRIER]]
            b = float(np.dot(self.phase_coefs[j], turn[self.phase_dofs[j]]))
            s_centre = -coefs[j, COEF_PITCH_ANGLE] / a
            residual = (b * s_centre + self.phase_offsets[j] - self.pitch_phase[int(self.mesh_type[j])]) % 1.0
            residual -= round(residual)  # to [-0.5, 0.5]
            coefs[j, COEF_PITCH_ANGLE] += a * residual / b

    def mesh_damping_matrix(self, mesh_stiffness: np.ndarray, arm_torque: float, zeta: float) -> np.ndarray:
        """Viscous mesh damping (N·s/m): ``sum_j c_j g_j g_j^T`` with ``c_j = 2·zeta·sqrt(k_j·m_eq,j)``,
        ``k_j`` = ``mesh_stiffness`` (N/m) and ``m_eq,j = 1/sum_q g_jq²/m_q`` the effective mass of mesh j's
        deflection under ``arm_torque`` (hung mass included; the prescribed motor coordinate excluded)."""
        g = self.projection
        inv_mass = 1.0 / self.mass_at(arm_torque)
        inv_mass[self.motor_dof] = 0.0
        m_eq = 1.0 / ((g * g) @ inv_mass)
        c = 2.0 * zeta * np.sqrt(np.asarray(mesh_stiffness) * m_eq)
        return g.T @ (c[:, None] * g)

    def damping_mesh_stiffness(self, mesh_law: MeshLaw, arm_torque: float) -> np.ndarray:
        """Mean mesh stiffness (N/m) of the Rayleigh damping matrix (and the modes) under
        ``arm_torque`` (N·m), taken at no less than ``DAMPING_REFERENCE_TORQUE``."""
        return self.mean_mesh_stiffness(mesh_law, max(arm_torque, DAMPING_REFERENCE_TORQUE))


def sun_ring_phase(geometry: SetGeometry, teeth_planet: int) -> float:
    """Phase (cycles) by which a planet's sun mesh lags its ring mesh, pitch point to pitch point.

    Both meshes of a planet advance one cycle per planet tooth pitch of rotation. The sun and
    ring load opposite flanks of the planet teeth, on opposite sides of the planet; between a
    pair at the ring-mesh pitch point and a pair at the sun-mesh pitch point the planet turns by
    its half tooth thickness at each operating pitch circle, and by the half turn between the two
    pitch points (Parker & Lin 2004, with the thickness of the shifted planet):
    gamma = Z_p·(tau_rp + tau_sp)/2pi - Z_p/2. Unshifted teeth give 1/2 for an even planet tooth
    count (a tooth faces a tooth across the planet) and 0 for an odd one (a tooth faces a gap).
    """
    turns = teeth_planet * (geometry.planet_half_tooth_rp + geometry.planet_half_tooth_sp) / (2 * math.pi)
    return (turns - teeth_planet / 2.0) % 1.0


def mesh_phasing(rig: Rig, planet_set: str = "reaction") -> str:
    """How the sun (and ring) meshes of a set's planets are phased (Parker & Lin 2004):

    "in-phase": every planet's sun mesh is a whole number of cycles from planet 1's, Z_s·psi_n/2pi
    an integer (the ring meshes then too: (Z_s + Z_r)·psi_n/2pi is one by assembly); "sequential":
    equally spaced planets whose phases step by Z_s/N cycles (Z_s/N not an integer); "none": neither
    (unequally spaced planets off the in-phase grid). ``planet_set``: "reaction" or "test".
    """
    if planet_set not in SETS:
        raise ValueError(f"planet_set must be one of {SETS}, got {planet_set!r}")
    psi = np.asarray(getattr(rig, f"planet_angles_{planet_set}"), dtype=float)
    cycles = rig.teeth_sun * (psi - psi[0]) / (2 * math.pi)
    if np.all(np.abs(cycles - np.round(cycles)) <= ASSEMBLY_TOLERANCE):
        return "in-phase"
    angles = np.sort(np.mod(psi, 2 * math.pi))
    gaps = np.diff(np.append(angles, angles[0] + 2 * math.pi))
    if np.allclose(gaps, 2 * math.pi / psi.size, rtol=0.0, atol=1e-9):
        return "sequential"
    return "none"


def _set_meshes(rig: Rig, geo: SetGeometry, mesh_law: MeshLaw, o: int, sig: float, dirn: float, psi: np.ndarray,
                gamma: float) -> tuple[np.ndarray, ...]:
    """One set's meshes (sun–planet 1..N, ring–planet 1..N) whose coordinates start at ``o`` (carrier, ring,
    sun, planets): (mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets). ``sig``: the
    loaded-flank sign; ``dirn``: the sense of travel of the contact relative to the tables' (−sig times the
    sign of the sun's rotation relative to the carrier: it is kinematic, the flank and the rolling); ``psi``:
    the planet angles (rad); ``gamma``: the sun-ring phase of the flanks of sig = +1."""
    n_p = rig.n_planets
    zs, zr = rig.teeth_sun, rig.teeth_ring
    pitch_sp, pitch_rp = mesh_law.table.pitch_phase
    mesh_dofs = np.zeros((2 * n_p, 3), dtype=np.int64)
    mesh_coefs = np.zeros((2 * n_p, 3))
    mesh_type = np.zeros(2 * n_p, dtype=np.int64)
    phase_dofs = np.zeros((2 * n_p, 2), dtype=np.int64)
    phase_coefs = np.zeros((2 * n_p, 2))
    phase_offsets = np.zeros(2 * n_p)
    # gamma is defined for the flanks of sig = +1 (the reaction set's); sig = -1 loads the mirror flanks.
    gamma_s = gamma if sig > 0 else -gamma
    for p in range(n_p):  # sun–planet p
        mesh_dofs[p] = (o + _S, o + _P + p, o + _C)
        mesh_coefs[p] = (sig, sig, -sig * geo.cos_alpha_sp)
        mesh_type[p] = SUN_PLANET
        phase_dofs[p] = (o + _S, o + _C)
        phase_coefs[p] = (dirn * zs / (2 * math.pi), -dirn * zs / (2 * math.pi))
        phase_offsets[p] = pitch_sp + dirn * (-zs * psi[p] / (2 * math.pi) - gamma_s)
    for p in range(n_p):  # ring–planet p
        j = n_p + p
        mesh_dofs[j] = (o + _R, o + _P + p, o + _C)
        mesh_coefs[j] = (sig, -sig, -sig * geo.cos_alpha_rp)
        mesh_type[j] = RING_PLANET
        phase_dofs[j] = (o + _C, o + _R)
        phase_coefs[j] = (dirn * zr / (2 * math.pi), -dirn * zr / (2 * math.pi))
        phase_offsets[j] = pitch_rp + dirn * zr * psi[p] / (2 * math.pi)
    return mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets


def carrier_inertia(rig: Rig, geometry: SetGeometry, planets_orbit: bool = True) -> float:
    """Rotational inertia (kg·m²) of one carrier in the torsional model: Table 2's, plus the planets' orbital
    inertia N·m_p·a² when ``planets_orbit`` (their centres turn with the carrier at the centre distance a, so
    they load its rotation: the exact torsional limit of the lateral–torsional model, whose planets' tangential
    translations carry it instead). On the paper's rig the orbital term, 0.0260 kg·m² (a = 84.98 mm), exceeds Table 2's
    0.0215 kg·m², which therefore cannot already hold it."""
    orbital = rig.n_planets * rig.mass_planet * geometry.centre_distance**2 if planets_orbit else 0.0
    return rig.inertia_carrier + orbital


def build_model(rig: Rig, mesh_law: MeshLaw, *, planets_orbit: bool = True) -> Model:
    """Assemble the model of ``rig``; ``mesh_law`` supplies the tables' pitch-point phases.

    The rig's ``model``: "torsional" here, "lateral-torsional" in ``lateral_torsional.build_lt_model``
    (which starts from this one, with ``planets_orbit=False``: :func:`carrier_inertia`); its ``layout``: the
    back-to-back rig here, a single stage in :func:`build_stage_model`."""
    if rig.model == "lateral-torsional":
        # its rotations carry Table 2's carrier alone: the planets' translations hold their orbital inertia there
        torsional = build_model(dataclasses.replace(rig, model="torsional"), mesh_law, planets_orbit=False)
        return build_lt_model(rig, mesh_law, torsional)
    if rig.layout == "single-stage":
        return build_stage_model(rig, mesh_law, planets_orbit=planets_orbit)
    geo = set_geometry(rig)
    a, rbs, rbp, rbr = geo.centre_distance, geo.rb_sun, geo.rb_planet, geo.rb_ring
    cos_sp, cos_rp = geo.cos_alpha_sp, geo.cos_alpha_rp
    n_p = rig.n_planets
    nb = len(CENTRAL_MEMBERS) + n_p  # coordinates per set
    n = 2 * nb
    radii_set = np.array([a, rbr, rbs] + [rbp] * n_p)
    radii = np.concatenate([radii_set, radii_set])
    inertia_set = np.array([carrier_inertia(rig, geo, planets_orbit), rig.inertia_ring, rig.inertia_sun]
                           + [rig.inertia_planet] * n_p)
    mass = np.concatenate([inertia_set, inertia_set]) / radii**2

    # Torsional springs between absolute rotations, turned into x-coordinates: K_x = R^-1 K_theta R^-1.
    k_theta = np.zeros((n, n))

    def spring(i: int, j: int | None, k: float) -> None:
        k_theta[i, i] += k
        if j is not None:
            k_theta[j, j] += k
            k_theta[i, j] -= k
            k_theta[j, i] -= k

    spring(_S, nb + _S, rig.k_sun_shaft)
    spring(_C, nb + _C, rig.k_carrier_shaft)
    spring(nb + _R, None, rig.k_test_ring_support)
    spring(_R, None, rig.k_reaction_ring_support)
    k_struct = k_theta / np.outer(radii, radii)

    psi = np.array([rig.planet_angles_reaction, rig.planet_angles_test], dtype=float)
    gamma = sun_ring_phase(geo, rig.teeth_planet)
    meshes = [_set_meshes(rig, geo, mesh_law, nb * s, _SIGMA[s], _DIRECTION[s], psi[s], gamma) for s in range(2)]
    mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets = (
        np.concatenate([m[i] for m in meshes]) for i in range(6))

    # Rigid-body mode per rad of sun rotation: rings still, every mesh deflection zero.
    x_c = rbs / (cos_sp + cos_rp)
    rigid_set = np.array([x_c, 0.0, rbs] + [-x_c * cos_rp] * n_p)
    rigid = np.concatenate([rigid_set, rigid_set])

    force_per_torque = np.zeros(n)
    force_per_torque[_R] = 1.0 / rbr  # the arm acts on the reaction ring
    mass_per_torque = np.zeros(n)
    if rig.hung_mass:  # m = T/(g·L) at radius L: inertia T·L/g, in x = r_br·theta a mass T·L/(g·r_br²)
        mass_per_torque[_R] = rig.arm_length / (GRAVITY * rbr**2)

    return Model(
        rig=rig, geometry=geo, radii=radii, mass=mass, mass_per_torque=mass_per_torque, k_struct=k_struct,
        mesh_dofs=mesh_dofs, mesh_coefs=mesh_coefs, mesh_type=mesh_type, phase_dofs=phase_dofs, phase_coefs=phase_coefs,
        phase_offsets=phase_offsets, rigid=rigid, force_per_torque=force_per_torque, planet_angles=psi,
        sun_ring_phase=gamma, pitch_phase=tuple(float(x) for x in mesh_law.table.pitch_phase),
    )


#: A stage's members by name: their offset in the set's block.
_MEMBER = {"carrier": _C, "ring": _R, "sun": _S}


def build_stage_model(rig: Rig, mesh_law: MeshLaw, *, planets_orbit: bool = True) -> Model:
    """The torsional model of a single planetary stage (``rig.layout == "single-stage"``): one set of 3 + N
    rotations (carrier, ring, sun, planets; the reaction set's planet angles and Table 2's data), the fixed
    member's rotation grounded by ``k_stage_fixed_support``, the input member's prescribed (the motor
    coordinate of the rig), the load torque on the output member, resisting the motion its input turns it
    in. Flanks: those a positive (driving) input torque loads (:func:`stage_sigma`); the contact's sense of
    travel follows from the flank and the rolling (the rig's two sets are its two cases). The carrier carries
    the planets' orbital inertia as in :func:`build_model`."""
    geo = set_geometry(rig)
    a, rbs, rbp, rbr = geo.centre_distance, geo.rb_sun, geo.rb_planet, geo.rb_ring
    n_p = rig.n_planets
    n = len(CENTRAL_MEMBERS) + n_p
    radii = np.array([a, rbr, rbs] + [rbp] * n_p)
    inertia = np.array([carrier_inertia(rig, geo, planets_orbit), rig.inertia_ring, rig.inertia_sun]
                       + [rig.inertia_planet] * n_p)
    mass = inertia / radii**2
    fixed, driven, loaded = (_MEMBER[m] for m in (rig.stage_fixed, rig.stage_input, rig.stage_output))
    k_struct = np.zeros((n, n))
    k_struct[fixed, fixed] = rig.k_stage_fixed_support / radii[fixed] ** 2
    theta = stage_kinematics(rig)
    sig = stage_sigma(rig)
    rolling = math.copysign(1.0, theta["sun"] - theta["carrier"])  # the sun's rotation relative to the carrier
    psi = np.array([rig.planet_angles_reaction], dtype=float)
    gamma = sun_ring_phase(geo, rig.teeth_planet)
    mesh_dofs, mesh_coefs, mesh_type, phase_dofs, phase_coefs, phase_offsets = _set_meshes(
        rig, geo, mesh_law, 0, sig, -sig * rolling, psi[0], gamma)
    rigid = np.zeros(n)
    for member, i in _MEMBER.items():
        rigid[i] = radii[i] * theta[member]
    rigid[_P:] = rigid[_R] - geo.cos_alpha_rp * rigid[_C]  # every ring mesh undeflected (the sun's follows)
    ratio = theta[rig.stage_output]
    force_per_torque = np.zeros(n)
    force_per_torque[loaded] = -math.copysign(1.0, ratio) / radii[loaded]  # against the output's motion
    return Model(
        rig=rig, geometry=geo, radii=radii, mass=mass, mass_per_torque=np.zeros(n), k_struct=k_struct,
        mesh_dofs=mesh_dofs, mesh_coefs=mesh_coefs, mesh_type=mesh_type, phase_dofs=phase_dofs, phase_coefs=phase_coefs,
        phase_offsets=phase_offsets, rigid=rigid, force_per_torque=force_per_torque, planet_angles=psi,
        sun_ring_phase=gamma, pitch_phase=tuple(float(x) for x in mesh_law.table.pitch_phase),
        sets=STAGE_SETS, motor_dof=driven, load_dof=loaded, load_radius=stage_lever(rig, rig.stage_output))

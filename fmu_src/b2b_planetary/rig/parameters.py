"""Every number of the rig, in SI units, with its source.

Paper = Hammami et al., "Effects of variable loading conditions on the dynamic behaviour of
planetary gear with power recirculation", Table 2 unless said otherwise. Values the paper does
not give are chosen here, once, with the reasoning beside them.

A rig is a frozen dataclass: copy it with changes via ``dataclasses.replace(Rig(), ...)``.
Invalid values raise ``ValueError`` naming the field.

Layer: rig (the rig's numbers). Uses: rig.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .involute import set_geometry

__all__ = ["GearData", "TipRelief", "SetErrors", "SensorParams", "Rig", "DEFAULT_RIG", "ISO6336_TORQUE_LIMIT",
           "GRAVITY", "ARM_LENGTH_RANGE", "RELIEF_SHAPES", "ASSEMBLY_TOLERANCE", "MODELS", "LAYOUTS", "STAGE_MEMBERS",
           "BEARING_STIFFNESS_MAX"]

#: Arm torque (N·m) above which ISO 6336 predicts pitting of the sun–planet mesh (paper, Table 1).
ISO6336_TORQUE_LIMIT = 1100.0
#: Standard gravity (m/s², ISO 80000-3): turns the arm torque into the hung mass T/(g·L). The local
#: value at the rig is not given; it differs from this by well under 0.5 % anywhere on Earth.
GRAVITY = 9.80665
#: Arm lengths (m) a rig accepts: from inside the ring's rim (0.175 m outer radius) to far beyond any bench.
ARM_LENGTH_RANGE = (0.1, 10.0)
#: How far (in teeth of Z_s + Z_r) a planet angle may be off the assembly grid (round-off of pi/3 etc.).
ASSEMBLY_TOLERANCE = 1e-6


def _require_positive(obj: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{type(obj).__name__}.{name} must be a finite number > 0, got {value!r}")


def _require_non_negative(obj: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ValueError(f"{type(obj).__name__}.{name} must be a finite number >= 0, got {value!r}")


#: The models a rig can be described for: the torsional model (model.py, the FMU's) and the planar
#: lateral–torsional one (lateral_torsional.py; matrices and modes, no time-domain kernel yet).
MODELS = ("torsional", "lateral-torsional")
#: The layouts: the paper's back-to-back rig (two sets) or one planetary stage with a fixed member.
LAYOUTS = ("back-to-back", "single-stage")
#: The central members of a planetary set, any of which a single stage may fix, drive or take power from.
STAGE_MEMBERS = ("ring", "carrier", "sun")
#: Largest bearing, pin or lateral shaft stiffness (N/m) a rig accepts: far beyond any steel support
#: (the torsional-limit checks go beyond it with lateral_torsional's support_scale, not through the Rig).
BEARING_STIFFNESS_MAX = 1e13


#: Shapes of tip relief: the relief grows as ((rho - rho_start)/length)**exponent along the roll length rho.
RELIEF_SHAPES = {"linear": 1, "parabolic": 2}


@dataclass(frozen=True)
class TipRelief:
    """Tip relief of one gear's flanks (ISO 21771 'tip relief' C_a over the length L_Ca).

    Material removed normal to the involute, along the line of action: 0 at the start of
    relief, ``amount`` at the tip form point, growing linearly or parabolically with the roll
    length between them. ``amount = 0`` is the unmodified tooth."""

    #: Relief at the tip (m, normal to the flank): 0 to 200 µm.
    amount: float = 0.0
    #: Length of the relief along the line of action (roll length), measured from the tip (m).
    length: float = 0.0
    #: "linear" or "parabolic".
    shape: str = "linear"

    def __post_init__(self) -> None:
        _require_non_negative(self, ("amount", "length"))
        if self.amount > 200e-6:
            raise ValueError(f"TipRelief.amount must be in [0, 200e-6] m, got {self.amount!r}")
        if self.shape not in RELIEF_SHAPES:
            raise ValueError(f"TipRelief.shape must be one of {sorted(RELIEF_SHAPES)}, got {self.shape!r}")
        if self.amount > 0 and self.length <= 0:
            raise ValueError(f"TipRelief.length must be > 0 m when amount > 0, got {self.length!r}")

    @property
    def active(self) -> bool:
        return self.amount > 0.0


@dataclass(frozen=True)
class GearData:
    """Involute spur gear data shared by both planetary sets (not in the paper: identified here).

    The paper gives the base diameters 61.3 / 92.0 / 249.3 mm for 16 / 24 / 65 teeth
    (``m·cos(alpha0) = 3.833 mm``), the LTCA stiffness figures and its text about them, nothing else.
    Module, pressure angle, shifts, addenda, tip rounding and face width are the sound design that
    ``python -m harness identify`` chose (``b2b_planetary.design.gear_design``, docs/model.md §1): of the 578 sound
    designs searched it is one of the 8 that meet every stiffness constraint some sound design meets (the
    double contact widening, the ring–planet Fourier statement of §4.1.2, the tip-rounding transition, the
    readings of Figs. 5, 9, 10 and the ring/sun ratio), and of those the one whose 100 N·m spectrum has Fig. 8's
    line ratios most nearly (calibration). No sound design meets the sun–planet Fourier statement (a 16-tooth
    sun reaches a loaded contact ratio of 1.52 at most) nor Fig. 6's ring–planet extremes.
    """

    #: Module (m): 3.833 mm / cos(22 deg) = 4.134 mm, on Table 2's base circles.
    module: float = 3.833e-3 / math.cos(math.radians(22.0))
    #: Reference (rack) pressure angle (rad): 22 deg (searched 17.5–25 deg).
    pressure_angle: float = math.radians(22.0)
    #: Profile shift coefficient of the sun: -0.1 (the 16 teeth undercut at 22 deg below -0.110).
    x_sun: float = -0.1
    #: Profile shift coefficient of the planets. With x_sun it sets the common operating centre
    #: distance a = 84.98 mm (alpha_sp = 25.56 deg, alpha_rp = 22.38 deg); the ring shift that fits,
    #: +0.757, follows from a (``gear_geometry``).
    x_planet: float = 0.7
    #: Addendum coefficients (tip = reference radius + (h_a + x)·m for external teeth, reference
    #: radius − (h_a − x)·m for the internal ring): 1.0 / 1.0 / 1.0 (searched 0.9–1.25 on the sun and
    #: planets, 0.8–1.1 on the ring). Contact ratios from the tip form radii 1.36 (sun–planet) and 1.44
    #: (ring–planet); 1.39 and 1.48 from the nominal tips; loaded at 100 N·m 1.39 and 1.51.
    addendum_sun: float = 1.0
    addendum_planet: float = 1.0
    addendum_ring: float = 1.0
    #: Dedendum coefficient (ISO 53 profile A: 1.25) and rack root radius coefficient (0.38).
    dedendum: float = 1.25
    root_radius_coeff: float = 0.38
    #: Tip rounding radius coefficient (× module): 0.05·m = 0.21 mm (searched 0.05–0.4).
    tip_radius_coeff: float = 0.05
    #: Face width (m): 32 mm, fitted with the design (least squares on the log of the stiffness
    #: extremes, rounded to 1 mm).
    face_width: float = 32e-3
    #: Radii bounding the gear bodies under the teeth, for Sainsot's fillet-foundation term
    #: (h_fi = r_f / r_int). Not in the paper: a sun on a 30 mm shaft (bore radius 15 mm) and a
    #: planet on a bearing of 50 mm bore (25 mm). Ring: outer radius of the rim, 175 mm, from
    #: Table 2's ring mass and inertia as an annulus (r_o² + r_f² = 2 I / m).
    bore_radius_sun: float = 15e-3
    bore_radius_planet: float = 25e-3
    rim_radius_ring: float = 175e-3
    #: Steel (E, nu).
    young_modulus: float = 206e9
    poisson_ratio: float = 0.3
    #: Tip relief of each gear's teeth (both flanks; both planetary sets): none on the paper's rig.
    relief_sun: TipRelief = field(default_factory=TipRelief)
    relief_planet: TipRelief = field(default_factory=TipRelief)
    relief_ring: TipRelief = field(default_factory=TipRelief)

    def __post_init__(self) -> None:
        _require_positive(
            self,
            ("module", "pressure_angle", "addendum_sun", "addendum_planet", "addendum_ring",
             "dedendum", "face_width", "young_modulus", "bore_radius_sun", "bore_radius_planet",
             "rim_radius_ring"),
        )
        _require_non_negative(self, ("tip_radius_coeff", "root_radius_coeff"))
        if not 0.0 < self.poisson_ratio < 0.5:
            raise ValueError(f"GearData.poisson_ratio must be in (0, 0.5), got {self.poisson_ratio!r}")
        if not self.pressure_angle < math.radians(35.0):
            raise ValueError(f"GearData.pressure_angle must be < 35 deg, got {self.pressure_angle!r} rad")
        for name in ("x_sun", "x_planet"):
            if not (math.isfinite(getattr(self, name)) and abs(getattr(self, name)) <= 1.0):
                raise ValueError(f"GearData.{name} must be in [-1, 1], got {getattr(self, name)!r}")
        for name in ("relief_sun", "relief_planet", "relief_ring"):
            if not isinstance(getattr(self, name), TipRelief):
                raise ValueError(f"GearData.{name} must be a TipRelief, got {type(getattr(self, name)).__name__}")


@dataclass(frozen=True)
class SetErrors:
    """Manufacturing errors of one planetary set, as displacements along the lines of action.

    The paper's rig has none (all zero): they break the planets' symmetry and put lines at
    non-multiples of N·f_c into the spectrum."""

    #: Tangential position error of each planet pin (m, positive in the carrier's sense of
    #: rotation), one per planet; empty = none.
    planet_position: tuple[float, ...] = ()
    #: Eccentricity (run-out, m) of the sun, ring and carrier and its phase (rad) in the member's frame.
    sun_runout: float = 0.0
    sun_runout_phase: float = 0.0
    ring_runout: float = 0.0
    ring_runout_phase: float = 0.0
    carrier_runout: float = 0.0
    carrier_runout_phase: float = 0.0
    #: Single-pitch error (m, along the line of action) of one tooth: the member ("sun", "ring" or
    #: "planetK", K = 1..N) and the tooth's index (0-based, counted from the member's reference tooth).
    pitch_error: float = 0.0
    pitch_error_member: str = "sun"
    pitch_error_tooth: int = 0

    def __post_init__(self) -> None:
        _require_non_negative(self, ("sun_runout", "ring_runout", "carrier_runout"))
        for name in ("sun_runout", "ring_runout", "carrier_runout"):
            if getattr(self, name) > 1e-3:
                raise ValueError(f"SetErrors.{name} must be in [0, 1e-3] m, got {getattr(self, name)!r}")
        for name in ("sun_runout_phase", "ring_runout_phase", "carrier_runout_phase", "pitch_error"):
            if not (isinstance(getattr(self, name), (int, float)) and math.isfinite(getattr(self, name))):
                raise ValueError(f"SetErrors.{name} must be a finite number, got {getattr(self, name)!r}")
        if abs(self.pitch_error) > 1e-3:
            raise ValueError(f"SetErrors.pitch_error must be in [-1e-3, 1e-3] m, got {self.pitch_error!r}")
        if not all(isinstance(e, (int, float)) and math.isfinite(e) and abs(e) <= 1e-3 for e in self.planet_position):
            raise ValueError(
                f"SetErrors.planet_position must hold errors in [-1e-3, 1e-3] m, got {self.planet_position!r}")
        member = self.pitch_error_member
        # "planet1", not "planet01": the mesh errors find the planet by this name
        planet = member.startswith("planet") and member[6:].isdigit() and member[6:] == str(int(member[6:])) != "0"
        if not (member in ("sun", "ring") or planet):
            raise ValueError(
                f"SetErrors.pitch_error_member must be 'sun', 'ring' or 'planetK' (K >= 1), got {member!r}")
        if not isinstance(self.pitch_error_tooth, int) or self.pitch_error_tooth < 0:
            raise ValueError(f"SetErrors.pitch_error_tooth must be an integer >= 0, got {self.pitch_error_tooth!r}")

    @property
    def any(self) -> bool:
        return any(self.planet_position) or any(
            (self.sun_runout, self.ring_runout, self.carrier_runout, self.pitch_error))


@dataclass(frozen=True)
class SensorParams:
    """The ring accelerometers: a windowed planet-pass transfer path (McFadden & Smith 1985;
    Inalpolat & Kahraman 2009). ``a = sum_n w(theta_c + psi_n - angle) * F_dyn,n / mass``.

    A ``None`` window width or effective mass follows the rig's planet count N and ring mass: the
    :class:`Rig` fills in 2pi/N and m_ring/N (so a rig's ``sensor`` always holds numbers), and fills
    them in anew when a copy of the rig (``dataclasses.replace``) changes N or the ring mass: the
    filled-in parameters remember what they were filled in for (not a field: neither compared nor
    copied by ``replace`` of the SensorParams itself)."""

    #: Angular position of both accelerometers in the frame (rad). The paper puts both sensors at
    #: the same place; the pi/3 offset of the two planet sets then puts them in counter-phase.
    angle: float = 0.0
    #: Full width of the Hann window (rad): a planet is "seen" while within ±width/2 of the sensor.
    #: None = 2·pi/N: one planet at a time, each fading out as the next one arrives.
    window_width: float | None = None
    #: Effective mass (kg) that turns the dynamic ring–planet mesh force into an acceleration at
    #: the sensor. Not calibrated: None = the ring's mass per planet sector, 28 kg / 3 (Table 2) on
    #: the paper's rig, the share of the ring that one planet's mesh force drives. README "Sensor
    #: scaling" compares the resulting amplitude with the paper's Fig. 7.
    effective_mass: float | None = None

    def __post_init__(self) -> None:
        _require_positive(self, tuple(n for n in ("window_width", "effective_mass") if getattr(self, n) is not None))
        if not math.isfinite(self.angle):
            raise ValueError(f"SensorParams.angle must be finite, got {self.angle!r}")
        if self.window_width is not None and self.window_width > 2.0 * math.pi:
            raise ValueError(f"SensorParams.window_width must be in (0, 2*pi], got {self.window_width!r}")

    @staticmethod
    def _defaults(n_planets: int, mass_ring: float) -> tuple[float, float]:
        return 2.0 * math.pi / n_planets, mass_ring / n_planets

    def resolved(self, n_planets: int, mass_ring: float) -> SensorParams:
        """These parameters for ``n_planets`` planets on a ring of ``mass_ring`` (kg): a value that is
        None, or that was filled in for another rig and not changed since, becomes 2pi/N (rad) and
        m_ring/N (kg)."""
        derived_from = getattr(self, "_derived_from", None)  # (N, ring mass) of an earlier fill-in
        old = (None, None) if derived_from is None else self._defaults(*derived_from)
        new = self._defaults(n_planets, mass_ring)
        width, mass = (n if v is None or v == o else v
                       for v, o, n in zip((self.window_width, self.effective_mass), old, new, strict=True))
        out = SensorParams(angle=self.angle, window_width=width, effective_mass=mass)
        object.__setattr__(out, "_derived_from", (n_planets, mass_ring))
        return out


@dataclass(frozen=True)
class Rig:
    """The back-to-back rig: two identical planetary sets, suns on one shaft, carriers on one
    hollow shaft, the test ring clamped, the reaction ring free and loaded by the arm."""

    teeth_sun: int = 16
    teeth_planet: int = 24
    teeth_ring: int = 65
    # Masses (kg) and moments of inertia (kg·m²), Table 2 (masses unused by a torsional model).
    mass_sun: float = 0.48
    mass_planet: float = 1.2
    mass_ring: float = 28.0
    mass_carrier: float = 3.6
    inertia_sun: float = 350e-6
    inertia_planet: float = 2050e-6
    inertia_ring: float = 697770e-6
    inertia_carrier: float = 21500e-6
    #: Torsional stiffness (N·m/rad), Table 2: the clamped test ring's support, the free reaction
    #: ring's (zero), the sun shaft and the hollow carrier shaft.
    k_test_ring_support: float = 3e8
    k_reaction_ring_support: float = 0.0
    k_sun_shaft: float = 9.3e7
    k_carrier_shaft: float = 3.7e8
    #: Length of the loading arm on the reaction ring (m): the radius at which the weights hang
    #: (docs/model.md §1). Not in the paper, which states only the torques (100–900 N·m in 200 N·m
    #: steps) and that "the inertia of the reaction ring gear increases when mass is added". 1.0 m:
    #: a round lever on which 100 N·m is 10.2 kg and 900 N·m 91.8 kg, weights a person hangs in
    #: ~20 kg steps (200 N·m), on an arm that fits a laboratory bench; 0.5 m would need 184 kg at
    #: 900 N·m, 2 m an arm reaching far beyond a bench-sized rig. (1.02 m would make 100 N·m exactly 10 kg; the hung
    #: inertia T·L/g would change by 2 %.) The arm's own inertia is neglected: the paper gives
    #: nothing to size it; a 5 kg steel bar of 1 m would add 1.7 kg·m², a sixth of the hung mass's
    #: 10.2 kg·m² at 100 N·m, and its weight would be part of the torque.
    arm_length: float = 1.0
    #: Whether the weights that make the arm torque are modelled: True adds the hung mass T/(g·L),
    #: rigidly at radius L, i.e. the inertia T·L/g, to the reaction ring (its hanger rope is taut, so
    #: the mass follows the arm tip's vertical motion, the torsional one at a horizontal arm; the
    #: pendulum swing is decoupled and gravity adds no stiffness there). It follows the arm torque,
    #: also when the torque varies (docs/model.md §2). False: the torque comes without mass.
    hung_mass: bool = True
    #: Planet angles in the carrier frame (rad), paper §4.1: reaction set 0, 2pi/3, 4pi/3;
    #: test set pi/3, pi, 5pi/3. Any N >= 2 planets, the same N in both sets, each angle from the
    #: set's planet 1 a multiple of 2pi/(Z_s + Z_r) (assembly; docs/model.md §2).
    planet_angles_reaction: tuple[float, ...] = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
    planet_angles_test: tuple[float, ...] = (math.pi / 3.0, math.pi, 5.0 * math.pi / 3.0)
    #: Rayleigh damping C = rayleigh_mass·M + rayleigh_stiffness·K_mean. The paper's constants
    #: are garbled in the text; by their units 5e-5 s multiplies the mean stiffness matrix and
    #: 5e-4 1/s multiplies M (docs/model.md §2).
    rayleigh_stiffness: float = 5e-5
    rayleigh_mass: float = 5e-4
    #: Viscous damping ratio of every mesh, the field's usual choice beside (or instead of) Rayleigh's: a
    #: dashpot c_j = 2·ζ·sqrt(k̄_j·m_eq,j) along mesh j's line of action, k̄_j its mean stiffness and
    #: m_eq,j = 1/Σ_q g_jq²/m_q the effective mass of its deflection (the prescribed motor coordinate
    #: excluded), at the damping's torque (docs/model.md §2). Not in the paper: 0 on its rig.
    mesh_damping_ratio: float = 0.0
    gears: GearData = field(default_factory=GearData)
    sensor: SensorParams = field(default_factory=SensorParams)
    #: Manufacturing errors of each set (docs/model.md): none on the paper's rig.
    errors_reaction: SetErrors = field(default_factory=SetErrors)
    errors_test: SetErrors = field(default_factory=SetErrors)
    #: The model (MODELS): "torsional", the paper's and the FMU's (2·(3 + N) rotations), or
    #: "lateral-torsional" (Lin & Parker 1999: every member also translates on its bearing,
    #: 3 coordinates per member; ``lateral_torsional.py``, docs/lateral-torsional.md). The fields
    #: below up to the end are used by the lateral-torsional model only, except ``layout``.
    model: str = "torsional"
    #: The layout (LAYOUTS): "back-to-back" (the paper's rig, two sets) or "single-stage": one
    #: planetary set (the reaction set's planet angles and Table 2's data; the test set's angles are
    #: not used) with one member fixed, one driven (input) and one delivering the power (output).
    layout: str = "back-to-back"
    #: Single stage (STAGE_MEMBERS, three different members): the member whose rotation is grounded by
    #: ``k_stage_fixed_support``, the driven one and the loaded one. Chosen default: fixed ring, sun
    #: in, carrier out, the usual reduction stage (ratio 1 + Z_r/Z_s). Not used by the back-to-back rig.
    stage_fixed: str = "ring"
    stage_input: str = "sun"
    stage_output: str = "carrier"
    #: Torsional stiffness grounding the single stage's fixed member (N·m/rad). Chosen: 3e8, the
    #: paper's clamp of the test ring (Table 2), i.e. 1.9e10 N/m at the ring's base circle.
    k_stage_fixed_support: float = 3e8
    #: Whether the carrier frame's gyroscopic (Coriolis 2Ω·G) and centripetal (−Ω²·M) terms enter the
    #: lateral-torsional modes (Ω the carrier speed). False: with the sun at 1500 (3000) rpm Ω²·m/k_bearing
    #: is at most 2.7e-4 (1.1e-3, the reaction ring on its bearing) and the Coriolis coupling 2Ω/ω at most
    #: 0.033 (0.066); they shift a mode by at most Ω/2π = 4.9 (9.9) Hz, docs/lateral-torsional.md.
    include_gyroscopic: bool = False
    #: What the lateral-torsional model's ``test_ring_accel`` and ``reaction_ring_accel`` read: False (default)
    #: the tangential acceleration of the ring's rim point at the sensor angle in the fixed frame (the housing's
    #: motion, no modelling window); True the torsional model's windowed transfer path (``sensor``) on its mesh
    #: forces. The torsional model always reads the window (it has no housing motion).
    sensor_window: bool = False
    #: Radial stiffness (N/m, isotropic in the plane) of each member's support, lateral-torsional model
    #: only: sun, carrier, each planet on its carrier pin, a ring on its bearing (the reaction ring; a
    #: turning ring of a single stage) and a clamped ring (the test ring; a fixed ring of a single
    #: stage). Not in the paper. Chosen: 1e8 N/m for every bearing and pin, Lin & Parker's (1999)
    #: example system's value, the field's reference (lumped planetary models use 1e8–1e9 for rolling
    #: bearings); one choice, not a measurement, and not fitted to any spectrum. The paper gives no
    #: bearing data. The clamped ring: 2e10 N/m, the tangential stiffness
    #: the paper's 3e8 N·m/rad clamp has at the ring's base circle (3e8 / 0.1246² = 1.9e10), the same
    #: clamp taken as isotropic. (The hung weights are not added to the ring's translations: they hang
    #: from the arm, they would make the support anisotropic, and the carrier frame then time-varying.)
    k_bearing_sun: float = 1e8
    k_bearing_carrier: float = 1e8
    k_bearing_planet: float = 1e8
    k_bearing_ring: float = 1e8
    k_bearing_ring_clamped: float = 2e10
    #: Lateral stiffness (N/m) of the sun shaft and of the hollow carrier shaft between the two sets
    #: of the back-to-back rig: an isotropic spring between the two suns' (carriers') translations.
    #: Chosen: 0, not coupled: each sun and carrier already sits on its own bearing, and the paper
    #: gives neither length nor section of the shafts; its torsional values are no shaft's geometry
    #: (9.3e7 N·m/rad would take a 30 mm steel shaft 70 µm long), so no bending stiffness follows from
    #: them. Any value may be set; the modal structure holds with it (tests/test_lateral_torsional.py).
    k_lateral_sun_shaft: float = 0.0
    k_lateral_carrier_shaft: float = 0.0
    #: Viscous damping ratio of each support (the same members as the stiffnesses above): a dashpot
    #: c = 2·ζ·sqrt(k·m) beside each bearing, m the member's mass (``lateral_torsional.lt_damping``).
    #: Not in the paper. Chosen: 0.02, a few per cent as usual for rolling bearings in lumped
    #: gear models; not used by the undamped modes nor by the torsional model.
    zeta_bearing_sun: float = 0.02
    zeta_bearing_carrier: float = 0.02
    zeta_bearing_planet: float = 0.02
    zeta_bearing_ring: float = 0.02
    zeta_bearing_ring_clamped: float = 0.02

    @property
    def n_planets(self) -> int:
        return len(self.planet_angles_reaction)

    def __post_init__(self) -> None:
        for name in ("teeth_sun", "teeth_planet", "teeth_ring"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 8:
                raise ValueError(f"Rig.{name} must be an integer >= 8, got {value!r}")
        if self.teeth_ring <= self.teeth_planet + self.teeth_sun // 2:
            raise ValueError(
                f"Rig.teeth_ring must exceed teeth_sun + 2*teeth_planet - a few, got {self.teeth_ring!r}"
            )
        _require_positive(
            self,
            ("mass_sun", "mass_planet", "mass_ring", "mass_carrier", "inertia_sun", "inertia_planet",
             "inertia_ring", "inertia_carrier", "k_test_ring_support", "k_sun_shaft", "k_carrier_shaft"),
        )
        _require_non_negative(self, ("k_reaction_ring_support", "rayleigh_stiffness", "rayleigh_mass",
                                     "mesh_damping_ratio"))
        if self.mesh_damping_ratio > 1.0:
            raise ValueError(f"Rig.mesh_damping_ratio must be a damping ratio in [0, 1], "
                             f"got {self.mesh_damping_ratio!r}")
        lo, hi = ARM_LENGTH_RANGE
        length = self.arm_length
        if isinstance(length, bool) or not isinstance(length, (int, float)) or not lo <= length <= hi:  # NaN fails too
            raise ValueError(f"Rig.arm_length must be a length in [{lo:g}, {hi:g}] m, got {self.arm_length!r}")
        if not isinstance(self.hung_mass, bool):
            raise ValueError(f"Rig.hung_mass must be True or False, got {self.hung_mass!r}")
        n = len(self.planet_angles_reaction)
        if n < 2:
            raise ValueError(f"Rig.planet_angles_reaction must hold at least 2 angles (N >= 2 planets), got {n}")
        if len(self.planet_angles_test) != n:
            raise ValueError(
                f"Rig.planet_angles_test must hold as many angles as planet_angles_reaction ({n}), "
                f"got {len(self.planet_angles_test)}"
            )
        for name in ("planet_angles_reaction", "planet_angles_test"):
            if not all(math.isfinite(a) for a in getattr(self, name)):
                raise ValueError(f"Rig.{name} must hold finite angles, got {getattr(self, name)!r}")
            self._check_assembly(name)
        if not isinstance(self.gears, GearData):
            raise ValueError(f"Rig.gears must be a GearData, got {type(self.gears).__name__}")
        if not isinstance(self.sensor, SensorParams):
            raise ValueError(f"Rig.sensor must be a SensorParams, got {type(self.sensor).__name__}")
        object.__setattr__(self, "sensor", self.sensor.resolved(n, self.mass_ring))  # the per-N defaults
        self._check_model_fields()
        for name in ("errors_reaction", "errors_test"):
            errors = getattr(self, name)
            if not isinstance(errors, SetErrors):
                raise ValueError(f"Rig.{name} must be a SetErrors, got {type(errors).__name__}")
            if errors.planet_position and len(errors.planet_position) != n:
                raise ValueError(f"Rig.{name}.planet_position must hold {n} errors (one per planet), "
                                 f"got {len(errors.planet_position)}")
            member = errors.pitch_error_member
            if member.startswith("planet") and int(member[6:]) > n:
                raise ValueError(
                    f"Rig.{name}.pitch_error_member must be sun, ring or planet1..planet{n}, got {member!r}")
            teeth = {"sun": self.teeth_sun, "ring": self.teeth_ring}.get(member, self.teeth_planet)
            if errors.pitch_error_tooth >= teeth:
                raise ValueError(f"Rig.{name}.pitch_error_tooth must be in [0, {teeth - 1}] ({member} has {teeth} "
                                 f"teeth), got {errors.pitch_error_tooth}")
        for name in ("planet_angles_reaction", "planet_angles_test"):
            self._check_clearance(name)
        if self.errors_reaction.pitch_error or self.errors_test.pitch_error:
            self._check_pitch_pulse()

    def _check_model_fields(self) -> None:
        """The model and layout choices and the lateral-torsional supports."""
        for name, choices in (("model", MODELS), ("layout", LAYOUTS), ("stage_fixed", STAGE_MEMBERS),
                              ("stage_input", STAGE_MEMBERS), ("stage_output", STAGE_MEMBERS)):
            if getattr(self, name) not in choices:
                raise ValueError(f"Rig.{name} must be one of {choices}, got {getattr(self, name)!r}")
        members = (self.stage_fixed, self.stage_input, self.stage_output)
        if len(set(members)) != 3:
            raise ValueError(f"Rig.stage_input: the fixed, input and output members of a stage must be three different "
                             f"members, got fixed {members[0]!r}, input {members[1]!r}, output {members[2]!r}")
        if self.layout == "single-stage" and self.errors_test.any:
            raise ValueError("Rig.errors_test: a single stage has one set, whose errors are errors_reaction "
                             "([errors.reaction] in a gearbox file); the test set's must be none")
        for flag in ("include_gyroscopic", "sensor_window"):
            if not isinstance(getattr(self, flag), bool):
                raise ValueError(f"Rig.{flag} must be True or False, got {getattr(self, flag)!r}")
        _require_positive(self, ("k_stage_fixed_support",))
        stiff = ("k_bearing_sun", "k_bearing_carrier", "k_bearing_planet", "k_bearing_ring", "k_bearing_ring_clamped",
                 "k_lateral_sun_shaft", "k_lateral_carrier_shaft")
        _require_non_negative(self, stiff)
        for name in stiff:
            if getattr(self, name) > BEARING_STIFFNESS_MAX:
                raise ValueError(
                    f"Rig.{name} must be in [0, {BEARING_STIFFNESS_MAX:g}] N/m, got {getattr(self, name)!r}")
        zetas = ("zeta_bearing_sun", "zeta_bearing_carrier", "zeta_bearing_planet", "zeta_bearing_ring",
                 "zeta_bearing_ring_clamped")
        _require_non_negative(self, zetas)
        for name in zetas:
            if getattr(self, name) > 1.0:
                raise ValueError(f"Rig.{name} must be a damping ratio in [0, 1], got {getattr(self, name)!r}")

    def _check_pitch_pulse(self) -> None:
        """The single-pitch error's pulse (height p, area one pitch, base the contact ratio) exists only for
        contact ratios below 2: with more, the errored tooth shares its load with two others, not modelled."""
        try:
            geo = set_geometry(self)
        except ValueError:
            return  # the gear data do not mesh at all; build_model says why
        worst = max(geo.contact_ratio_sp, geo.contact_ratio_rp)
        if worst >= 2.0:
            raise ValueError(f"Rig: a single-pitch error is modelled for contact ratios below 2; these gears have "
                             f"{geo.contact_ratio_sp:.3f} (sun-planet) and {geo.contact_ratio_rp:.3f} (ring-planet)")

    def _check_assembly(self, name: str) -> None:
        """Planets with identical teeth fit at psi_n (from the set's planet 1) only where
        (Z_s + Z_r)·psi_n/2pi is an integer: sun and ring teeth must both align with a planet."""
        angles = getattr(self, name)
        z = self.teeth_sun + self.teeth_ring
        for k, psi in enumerate(angles[1:], start=2):
            teeth = z * (psi - angles[0]) / (2.0 * math.pi)
            if abs(teeth - round(teeth)) > ASSEMBLY_TOLERANCE:
                raise ValueError(
                    f"Rig.{name}: planet {k} at {psi!r} rad ({psi - angles[0]:.6g} rad from planet 1) cannot be "
                    f"assembled: (teeth_sun + teeth_ring)·angle/2pi = {teeth:.6g} is not an integer; allowed angles "
                    f"from planet 1 are multiples of 2pi/{z} = {2.0 * math.pi / z:.6g} rad")

    def _check_clearance(self, name: str) -> None:
        """Neighbouring planets' tip circles must not overlap at the operating centre distance."""
        try:
            geo = set_geometry(self)
        except ValueError:
            return  # the gear data do not mesh at all; build_model says why
        angles = sorted(a % (2.0 * math.pi) for a in getattr(self, name))
        gaps = [b - a for a, b in zip(angles, angles[1:] + [angles[0] + 2.0 * math.pi], strict=True)]
        need = 2.0 * math.asin(min(1.0, geo.ra_planet / geo.centre_distance))
        if min(gaps) <= need:
            raise ValueError(
                f"Rig.{name}: planets {min(gaps):.6g} rad apart collide (tip radius {geo.ra_planet * 1e3:.4g} mm at "
                f"centre distance {geo.centre_distance * 1e3:.4g} mm); neighbouring planets must be more than "
                f"{need:.6g} rad apart")


DEFAULT_RIG = Rig()

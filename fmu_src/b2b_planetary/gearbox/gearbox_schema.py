"""The schema of the gearbox description file (``gearbox_file.py``): :data:`FIELDS`, every key of the
file with its unit, its allowed range and the :class:`Rig` attribute it fills, and the Markdown table
of it that the README shows (:func:`schema_table`).

Layer: gearbox (gearbox files). Uses: rig, solvers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..rig.parameters import ARM_LENGTH_RANGE, BEARING_STIFFNESS_MAX, LAYOUTS, MODELS, RELIEF_SHAPES, STAGE_MEMBERS
from ..solvers.interface import PARAMETERS

__all__ = ["FIELDS", "Field", "MAX_PLANETS", "OPTIONAL_SECTIONS", "schema_table"]

#: Sections whose keys may be left out: a missing key means the library's default (none for the tooth
#: modifications and errors; the torsional back-to-back model and the chosen supports for the others).
OPTIONAL_SECTIONS = ("modifications.", "errors.", "model.", "stage.", "bearings.", "damping.mesh")

#: Most planets a set may have (planets must fit around the sun; the model's limit is the Rig's).
MAX_PLANETS = 12


def _identity(v: float) -> float:
    return v


#: unit -> (file value -> SI, SI -> file value). Division by a power of ten keeps 15 mm -> 0.015 m exact.
_UNITS: dict[str, tuple[Callable[[float], float], Callable[[float], float]]] = {
    "mm": (lambda v: v / 1e3, lambda v: v * 1e3),
    "um": (lambda v: v / 1e6, lambda v: v * 1e6),
    "deg": (math.radians, math.degrees),
    "GPa": (lambda v: v * 1e9, lambda v: v / 1e9),
}


@dataclass(frozen=True)
class Field:
    """One key of the file: ``key`` (dotted TOML path), what it fills (``attr``: dotted attribute path
    of :class:`Rig`, None for the planet count), its ``kind`` ("float", "int", "bool", "str", "list"),
    ``unit`` (as written in the file, "1" = none), allowed range [lo, hi] in file units (for a list: of
    each element), or the allowed ``choices`` of a string, and a short description."""

    key: str
    attr: str | None
    kind: str
    unit: str
    lo: float | None
    hi: float | None
    what: str
    choices: tuple[str, ...] = ()

    @property
    def optional(self) -> bool:
        return self.key.startswith(OPTIONAL_SECTIONS)

    @property
    def section(self) -> str:
        return self.key.rpartition(".")[0]

    def allowed(self) -> str:
        """The allowed values in words: ``in [1, 500] mm``, ``one of 'linear', 'parabolic'``, ..."""
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return "one of " + ", ".join(repr(c) for c in self.choices) if self.choices else "a string"
        unit = "" if self.unit == "1" else f" {self.unit}"
        rng = f"[{self.lo:g}, {self.hi:g}]{unit}"
        if self.kind == "list":
            return f"a list of numbers in {rng}"
        return f"an integer in {rng}" if self.kind == "int" else f"in {rng}"

    def to_si(self, value: float) -> float:
        return _UNITS.get(self.unit, (_identity, _identity))[0](value)

    def from_si(self, value: float) -> float:
        return _UNITS.get(self.unit, (_identity, _identity))[1](value)


def _f(key: str, attr: str | None, unit: str, lo: float, hi: float, what: str, kind: str = "float") -> Field:
    return Field(key, attr, kind, unit, lo, hi, what)


def _from_interface(key: str, attr: str, name: str, unit: str, what: str) -> Field:
    """A field that is also an FMU parameter: its range is the FMU's (interface.PARAMETERS), in file units."""
    _, lo, hi, _ = PARAMETERS[name]
    if unit == "deg":
        lo, hi = math.degrees(lo), math.degrees(hi)
    return _f(key, attr, unit, lo, hi, what)


def _relief_fields(gear: str) -> list[Field]:
    sec = f"modifications.{gear}"
    return [
        _f(f"{sec}.tip_relief_um", f"gears.relief_{gear}.amount", "um", 0.0, 200.0,
           f"Tip relief C_a of the {gear}'s teeth at the tip, normal to the flank"),
        _f(f"{sec}.tip_relief_length_mm", f"gears.relief_{gear}.length", "mm", 0.0, 50.0,
           "Length of the relief along the line of action, from the tip (> 0 when relieved)"),
        Field(f"{sec}.tip_relief_shape", f"gears.relief_{gear}.shape", "str", "1", None, None,
              "How the relief grows from its start to the tip", tuple(RELIEF_SHAPES)),
    ]


def _error_fields(which: str) -> list[Field]:
    sec, obj = f"errors.{which}", f"errors_{which}"
    out = [_f(f"{sec}.planet_position_um", f"{obj}.planet_position", "um", -1000.0, 1000.0,
              "Tangential position error of each planet pin (one per planet; [] = none)", kind="list")]
    for member in ("sun", "ring", "carrier"):
        out += [_f(f"{sec}.{member}_runout_um", f"{obj}.{member}_runout", "um", 0.0, 1000.0,
                   f"Eccentricity (run-out) of the {member}"),
                _f(f"{sec}.{member}_runout_phase_deg", f"{obj}.{member}_runout_phase", "deg", -360.0, 360.0,
                   f"Phase of the {member}'s run-out in its own frame")]
    out += [_f(f"{sec}.pitch_error_um", f"{obj}.pitch_error", "um", -1000.0, 1000.0,
               "Single-pitch error of one tooth, along the line of action"),
            Field(f"{sec}.pitch_error_member", f"{obj}.pitch_error_member", "str", "1", None, None,
                  "Member with the pitch error: 'sun', 'ring' or 'planetK' (K = 1..N)"),
            _f(f"{sec}.pitch_error_tooth", f"{obj}.pitch_error_tooth", "1", 0, 1000,
               "Index of that tooth (0-based from the member's reference tooth)", kind="int")]
    return out


_ARM_LO, _ARM_HI = ARM_LENGTH_RANGE


def _model_fields() -> list[Field]:
    """The model and layout choices, the single stage's members and the lateral-torsional supports."""
    out = [
        Field("model.kind", "model", "str", "1", None, None,
              "The model: torsional (the paper's) or lateral-torsional (every member also translates)", MODELS),
        Field("model.layout", "layout", "str", "1", None, None,
              "The paper's back-to-back rig or one planetary stage ([stage])", LAYOUTS),
        Field("model.include_gyroscopic", "include_gyroscopic", "bool", "1", None, None,
              "Whether the carrier frame's Coriolis and centripetal terms enter the lateral-torsional modes"),
        Field("model.sensor_window", "sensor_window", "bool", "1", None, None,
              "Lateral-torsional: the accelerometers read the torsional model's planet-pass window instead of "
              "the housing's motion"),
    ]
    for role, what in (("fixed", "Member of a single stage whose rotation is grounded"),
                       ("input", "Driven member of a single stage"),
                       ("output", "Member of a single stage that delivers the power")):
        out.append(Field(f"stage.{role}", f"stage_{role}", "str", "1", None, None, what, STAGE_MEMBERS))
    out.append(_f("stage.fixed_support_Nm_per_rad", "k_stage_fixed_support", "N.m/rad", 1e3, 1e13,
                  "Torsional stiffness grounding the single stage's fixed member"))
    supports = (("sun", "sun", "the sun's bearing"), ("carrier", "carrier", "the carrier's bearing"),
                ("planet_pin", "planet", "each planet's bearing on its carrier pin"),
                ("ring", "ring", "a turning ring's bearing (the reaction ring)"),
                ("ring_clamped", "ring_clamped", "a clamped ring's support (the test ring, a fixed stage ring)"))
    for key, attr, what in supports:
        out.append(_f(f"bearings.{key}_N_per_m", f"k_bearing_{attr}", "N/m", 0.0, BEARING_STIFFNESS_MAX,
                      f"Radial stiffness of {what} (lateral-torsional)"))
    for shaft in ("sun", "carrier"):
        out.append(_f(f"bearings.{shaft}_shaft_lateral_N_per_m", f"k_lateral_{shaft}_shaft", "N/m", 0.0,
                      BEARING_STIFFNESS_MAX, f"Lateral stiffness of the {shaft} shaft between the two sets (0 = none)"))
    for key, attr, what in supports:
        out.append(_f(f"bearings.{key}_damping_ratio", f"zeta_bearing_{attr}", "1", 0.0, 1.0,
                      f"Viscous damping ratio of {what}"))
    return out


#: The schema: every key of a gearbox file, in file order.
FIELDS: tuple[Field, ...] = (
    _f("teeth.sun", "teeth_sun", "1", 8, 500, "Teeth of the sun", kind="int"),
    _f("teeth.planet", "teeth_planet", "1", 8, 500, "Teeth of each planet", kind="int"),
    _f("teeth.ring", "teeth_ring", "1", 8, 1000, "Teeth of the ring (internal)", kind="int"),
    _f("gears.module_mm", "gears.module", "mm", 0.1, 50.0, "Module"),
    _f("gears.pressure_angle_deg", "gears.pressure_angle", "deg", 10.0, 34.9, "Reference (rack) pressure angle"),
    _f("gears.x_sun", "gears.x_sun", "1", -1.0, 1.0, "Profile shift coefficient of the sun"),
    _f("gears.x_planet", "gears.x_planet", "1", -1.0, 1.0,
       "Profile shift coefficient of the planets (the ring's follows from the centre distance)"),
    _f("gears.addendum_sun", "gears.addendum_sun", "1", 0.3, 1.5, "Addendum coefficient of the sun (x module)"),
    _f("gears.addendum_planet", "gears.addendum_planet", "1", 0.3, 1.5, "Addendum coefficient of the planets"),
    _f("gears.addendum_ring", "gears.addendum_ring", "1", 0.3, 1.5, "Addendum coefficient of the ring"),
    _f("gears.dedendum", "gears.dedendum", "1", 0.8, 2.0, "Dedendum coefficient of the rack (x module)"),
    _f("gears.root_radius_coeff", "gears.root_radius_coeff", "1", 0.0, 0.6, "Rack root radius coefficient"),
    _f("gears.tip_radius_coeff", "gears.tip_radius_coeff", "1", 0.0, 0.5, "Tip rounding radius coefficient"),
    _f("gears.face_width_mm", "gears.face_width", "mm", 1.0, 500.0, "Face width"),
    _f("gears.bore_radius_sun_mm", "gears.bore_radius_sun", "mm", 1.0, 1000.0, "Bore radius of the sun"),
    _f("gears.bore_radius_planet_mm", "gears.bore_radius_planet", "mm", 1.0, 1000.0, "Bore radius of the planets"),
    _f("gears.rim_radius_ring_mm", "gears.rim_radius_ring", "mm", 1.0, 5000.0, "Outer radius of the ring's rim"),
    _f("gears.young_modulus_GPa", "gears.young_modulus", "GPa", 1.0, 1000.0, "Young's modulus of the gears"),
    _f("gears.poisson_ratio", "gears.poisson_ratio", "1", 0.01, 0.49, "Poisson's ratio of the gears"),
    _f("planets.count", None, "1", 2, MAX_PLANETS, "Planets per set (N)", kind="int"),
    _f("planets.angles_reaction_deg", "planet_angles_reaction", "deg", -360.0, 360.0,
       "Planet angles of the reaction (free-ring) set in the carrier frame, N values", kind="list"),
    _f("planets.angles_test_deg", "planet_angles_test", "deg", -360.0, 360.0,
       "Planet angles of the test (clamped-ring) set, N values", kind="list"),
    _f("masses.sun_kg", "mass_sun", "kg", 1e-3, 1e4, "Mass of the sun"),
    _f("masses.planet_kg", "mass_planet", "kg", 1e-3, 1e4, "Mass of each planet"),
    _f("masses.ring_kg", "mass_ring", "kg", 1e-3, 1e4, "Mass of each ring"),
    _f("masses.carrier_kg", "mass_carrier", "kg", 1e-3, 1e4, "Mass of each carrier"),
    _f("inertias.sun_kgm2", "inertia_sun", "kg.m2", 1e-8, 1e4, "Moment of inertia of the sun"),
    _f("inertias.planet_kgm2", "inertia_planet", "kg.m2", 1e-8, 1e4, "Moment of inertia of each planet"),
    _f("inertias.ring_kgm2", "inertia_ring", "kg.m2", 1e-8, 1e4, "Moment of inertia of each ring"),
    _f("inertias.carrier_kgm2", "inertia_carrier", "kg.m2", 1e-8, 1e4, "Moment of inertia of each carrier"),
    _f("stiffness.test_ring_support_Nm_per_rad", "k_test_ring_support", "N.m/rad", 1e3, 1e13,
       "Torsional stiffness of the clamped test ring's support"),
    _f("stiffness.reaction_ring_support_Nm_per_rad", "k_reaction_ring_support", "N.m/rad", 0.0, 1e13,
       "Torsional stiffness of the free reaction ring's support (0 = free)"),
    _f("stiffness.sun_shaft_Nm_per_rad", "k_sun_shaft", "N.m/rad", 1e3, 1e13, "Torsional stiffness of the sun shaft"),
    _f("stiffness.carrier_shaft_Nm_per_rad", "k_carrier_shaft", "N.m/rad", 1e3, 1e13,
       "Torsional stiffness of the hollow carrier shaft"),
    _from_interface("damping.rayleigh_stiffness_s", "rayleigh_stiffness", "rayleigh_stiffness", "s",
                    "Rayleigh constant on the mean stiffness matrix"),
    _from_interface("damping.rayleigh_mass_per_s", "rayleigh_mass", "rayleigh_mass", "1/s",
                    "Rayleigh constant on the mass matrix"),
    _f("damping.mesh_damping_ratio", "mesh_damping_ratio", "1", 0.0, 1.0,
       "Viscous damping ratio of every mesh along its line of action, c = 2*zeta*sqrt(k_mean*m_eq), beside Rayleigh's"),
    _f("load.arm_length_m", "arm_length", "m", _ARM_LO, _ARM_HI, "Length of the loading arm on the reaction ring"),
    Field("load.hung_mass", "hung_mass", "bool", "1", None, None,
          "Whether the weights making the arm torque add their inertia T*L/g to the reaction ring"),
    _from_interface("sensor.angle_deg", "sensor.angle", "sensor_angle", "deg",
                    "Angular position of both ring accelerometers in the frame"),
    _from_interface("sensor.window_width_deg", "sensor.window_width", "sensor_window_width", "deg",
                    "Full width of the Hann window through which a sensor sees a planet"),
    _from_interface("sensor.effective_mass_kg", "sensor.effective_mass", "sensor_effective_mass", "kg",
                    "Effective ring mass turning the dynamic ring-planet force into acceleration"),
    *_model_fields(),
    *_relief_fields("sun"), *_relief_fields("planet"), *_relief_fields("ring"),
    *_error_fields("reaction"), *_error_fields("test"),
)


def schema_table() -> str:
    """The schema as a Markdown table (key, unit, allowed, meaning): what the README shows."""
    rows = ["| key | unit | allowed | meaning |", "|---|---|---|---|"]
    for f in FIELDS:
        allowed = f.allowed().removeprefix("in ").removesuffix(f" {f.unit}")
        unit = "" if f.unit == "1" else f.unit
        opt = " (optional)" if f.optional else ""
        rows.append(f"| `{f.key}` | {unit} | {allowed} | {f.what}{opt} |")
    return "\n".join(rows)

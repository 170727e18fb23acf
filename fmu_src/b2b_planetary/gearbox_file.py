"""The gearbox description file: a TOML data sheet of a rig, read into a :class:`Rig` and written from one.

Units are in the key names (``face_width_mm``, ``pressure_angle_deg``, ``sun_kgm2``), as on a gear data
sheet: mm, degrees, µm for tooth modifications and errors, SI otherwise; the loader converts to SI.
:data:`FIELDS` is the schema, the one place that names every key, its unit, its allowed range and the
:class:`Rig` attribute it fills; the README's table and every error message come from it.

Every field is required, except in the optional sections ``[modifications.*]`` (tip relief) and
``[errors.*]`` (manufacturing errors): a missing section, or a key missing inside one, means none
(the library's default of :class:`TipRelief` / :class:`SetErrors`, all zero). A wrong file raises
:class:`GearboxFileError`, whose message is one line naming the file, the key (dotted TOML path), the
value and the allowed range; nothing is built from it.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .interface import PARAMETERS
from .parameters import ARM_LENGTH_RANGE, RELIEF_SHAPES, GearData, Rig, SensorParams, SetErrors, TipRelief

__all__ = ["FIELDS", "Field", "GearboxFileError", "load_gearbox", "gearbox_toml", "parse_gearbox", "schema_table",
           "data_sheet", "DEFAULT_GEARBOX_NAME"]

#: The paper's rig, shipped at the repository root as ``gearboxes/hammami-2016.toml`` (== DEFAULT_RIG).
DEFAULT_GEARBOX_NAME = "hammami-2016.toml"
#: Most planets a set may have (planets must fit around the sun; the model's limit is the Rig's).
MAX_PLANETS = 12


class GearboxFileError(ValueError):
    """A gearbox file that cannot be used; ``str(err)`` is one line: ``file: key = value: why``."""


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
        return self.key.startswith(("modifications.", "errors."))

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
    _f("load.arm_length_m", "arm_length", "m", _ARM_LO, _ARM_HI, "Length of the loading arm on the reaction ring"),
    Field("load.hung_mass", "hung_mass", "bool", "1", None, None,
          "Whether the weights making the arm torque add their inertia T*L/g to the reaction ring"),
    _from_interface("sensor.angle_deg", "sensor.angle", "sensor_angle", "deg",
                    "Angular position of both ring accelerometers in the frame"),
    _from_interface("sensor.window_width_deg", "sensor.window_width", "sensor_window_width", "deg",
                    "Full width of the Hann window through which a sensor sees a planet"),
    _from_interface("sensor.effective_mass_kg", "sensor.effective_mass", "sensor_effective_mass", "kg",
                    "Effective ring mass turning the dynamic ring-planet force into acceleration"),
    *_relief_fields("sun"), *_relief_fields("planet"), *_relief_fields("ring"),
    *_error_fields("reaction"), *_error_fields("test"),
)
_BY_KEY = {f.key: f for f in FIELDS}
_BY_ATTR = {f.attr: f for f in FIELDS if f.attr is not None}
_SECTIONS = tuple(dict.fromkeys(f.section for f in FIELDS))
#: Sections that hold sections, not keys (a bare ``[modifications]`` table is allowed).
_PARENTS = tuple(dict.fromkeys(s.partition(".")[0] for s in _SECTIONS if "." in s))
#: Class of each nested object of a Rig, by attribute path.
_OBJECTS: dict[str, type] = {"gears.relief_sun": TipRelief, "gears.relief_planet": TipRelief,
                             "gears.relief_ring": TipRelief, "gears": GearData, "sensor": SensorParams,
                             "errors_reaction": SetErrors, "errors_test": SetErrors, "": Rig}


def _show(value: Any) -> str:
    """A value as it would be written in TOML (for the error line)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{...}"
    return repr(value)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check(f: Field, value: Any) -> Any:
    """``value`` of field ``f`` in SI (or as is for int/bool/str); ValueError(why) if not allowed."""
    bad = ValueError(f"must be {f.allowed()}")
    if f.kind == "bool":
        if not isinstance(value, bool):
            raise bad
        return value
    if f.kind == "str":
        if not isinstance(value, str) or (f.choices and value not in f.choices):
            raise bad
        return value
    if f.kind == "int":
        if not (isinstance(value, int) and not isinstance(value, bool) and f.lo <= value <= f.hi):
            raise bad
        return value
    values = value if f.kind == "list" else [value]
    if f.kind == "list" and not isinstance(value, list):
        raise bad
    if not all(_is_number(v) for v in values):
        raise ValueError(f"not a number: must be {f.allowed()}")
    if not all(_is_number(v) and math.isfinite(v) and f.lo <= v <= f.hi for v in values):  # NaN fails
        raise bad
    si = [f.to_si(float(v)) for v in values]
    return tuple(si) if f.kind == "list" else si[0]


def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    """{"gears.face_width_mm": 34, ...} of a parsed TOML document (sub-tables flattened)."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            if path not in _SECTIONS and path not in _PARENTS:
                out[path] = value  # reported as an unknown key below
            else:
                out.update(_flatten(value, path + "."))
        else:
            out[path] = value
    return out


def _unknown(source: str, key: str, value: Any) -> GearboxFileError:
    section = key.rpartition(".")[0]
    near = difflib.get_close_matches(key, list(_BY_KEY) + list(_SECTIONS), n=1)
    hint = f" (did you mean {near[0]}?)" if near else ""
    if section in _SECTIONS:
        known = ", ".join(f.key.rpartition(".")[2] for f in FIELDS if f.section == section)
        hint += f"; [{section}] takes {known}"
    else:
        hint += "; sections: " + ", ".join(_SECTIONS)
    return GearboxFileError(f"{source}: {key} = {_show(value)}: unknown key{hint}")


def _set_path(tree: dict, path: str, value: Any) -> None:
    *parents, name = path.split(".")
    for p in parents:
        tree = tree.setdefault(p, {})
    tree[name] = value


def _build(tree: dict, path: str, source: str) -> Any:
    """The object at attribute path ``path`` ('' = the Rig) from the SI values in ``tree``; a
    ValueError of its own validation becomes one line naming the file key it concerns."""
    cls = _OBJECTS[path]
    kwargs = {}
    for name, value in tree.items():
        sub = f"{path}.{name}" if path else name
        kwargs[name] = _build(value, sub, source) if sub in _OBJECTS else value
    try:
        return cls(**kwargs)
    except ValueError as exc:
        raise GearboxFileError(f"{source}: {_key_of(str(exc), path)}: {exc}") from None


def _key_of(message: str, path: str) -> str:
    """The file key (or section) a library ValueError ``Class.attr[.sub] must ...`` is about."""
    m = re.match(r"\w+\.([\w.]+)", message)
    attr = m.group(1) if m else ""
    parts = ([path] if path else []) + attr.split(".")
    for n in range(len(parts), 0, -1):
        f = _BY_ATTR.get(".".join(parts[:n]))
        if f is not None:
            return f.key
    sections = {"": "the rig", "gears": "gears", "sensor": "sensor", "errors_reaction": "errors.reaction",
                "errors_test": "errors.test"}
    return sections.get(path, f"modifications.{path.rpartition('_')[2]}")


def parse_gearbox(text: str, source: str = "<gearbox>") -> Rig:
    """The :class:`Rig` a gearbox file's ``text`` describes (``source`` names it in errors)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise GearboxFileError(f"{source}: not valid TOML: {exc}") from None
    given = _flatten(doc)
    for key, value in given.items():
        if key not in _BY_KEY:
            raise _unknown(source, key, value)
    tree: dict = {}
    for f in FIELDS:
        if f.key not in given:
            if f.optional:
                continue  # the library's default: no modification, no error
            raise GearboxFileError(f"{source}: {f.key} is missing ({f.what.lower()}, {f.allowed()})")
        value = given[f.key]
        try:
            si = _check(f, value)
        except ValueError as exc:
            raise GearboxFileError(f"{source}: {f.key} = {_show(value)}: {exc}") from None
        if f.attr is not None:
            _set_path(tree, f.attr, si)
    n = given["planets.count"]
    for key in ("planets.angles_reaction_deg", "planets.angles_test_deg"):
        if len(given[key]) != n:
            raise GearboxFileError(f"{source}: {key} = {_show(given[key])}: must hold planets.count = {n} angles")
    rig = _build(tree, "", source)
    from .gear_geometry import set_geometry  # the gears must mesh: checked here, before anything is built

    try:
        geo = set_geometry(rig)
    except ValueError as exc:
        raise GearboxFileError(f"{source}: [teeth]/[gears]: the gears do not mesh: {exc}") from None
    for mesh, eps in (("sun-planet", geo.contact_ratio_sp), ("ring-planet", geo.contact_ratio_rp)):
        if not eps >= 1.0:  # below 1 the mesh loses contact between pairs: no gear pair runs so
            raise GearboxFileError(
                f"{source}: [teeth]/[gears]: the {mesh} contact ratio is {eps:.3g}, must be >= 1 (teeth "
                f"{rig.teeth_sun}/{rig.teeth_planet}/{rig.teeth_ring}, shifts, addenda; ring shift {geo.x_ring:.3g})")
    return rig


def load_gearbox(path: str | Path) -> Rig:
    """The :class:`Rig` the gearbox file at ``path`` describes; :class:`GearboxFileError` (one line) if
    the file cannot be read or is wrong."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise GearboxFileError(f"{path}: cannot read the gearbox file: {exc}") from None
    return parse_gearbox(text, str(path))


def _get(obj: Any, attr: str) -> Any:
    for name in attr.split("."):
        obj = getattr(obj, name)
    return obj


def _number(f: Field, si: float) -> str:
    """The shortest decimal that reads back to exactly ``si`` (so that load(write(rig)) == rig)."""
    x = f.from_si(si)
    digits = next((d for d in range(1, 18) if f.to_si(float(f"{x:.{d}g}")) == si), 17)
    value = float(f"{x:.{digits}g}")
    if value == int(value) and abs(value) < 1e6:
        return str(int(value))  # a TOML integer: a float field accepts it
    if 1e-4 <= abs(value) < 1e6:
        return repr(value)
    mantissa, exponent = f"{value:.{digits - 1}e}".split("e")  # 3e8, 5e-5: as a data sheet writes them
    if "." in mantissa:
        mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exponent)}"


def _value(f: Field, si: Any) -> str:
    if f.kind == "bool":
        return "true" if si else "false"
    if f.kind == "str":
        return _show(si)
    if f.kind == "int":
        return str(int(si))
    if f.kind == "list":
        return "[" + ", ".join(_number(f, v) for v in si) + "]"
    return _number(f, si)


def gearbox_toml(rig: Rig) -> str:
    """The gearbox file of ``rig`` (every key, optional sections included): ``parse_gearbox`` of it is ``rig``."""
    lines = ["# Gearbox description (b2b_planetary.gearbox_toml). Units are in the key names."]
    section = None
    for f in FIELDS:
        if f.section != section:
            section = f.section
            lines += ["", f"[{section}]"]
        si = rig.n_planets if f.attr is None else _get(rig, f.attr)
        lines.append(f"{f.key.rpartition('.')[2]} = {_value(f, si)}")
    return "\n".join(lines) + "\n"


def data_sheet(rig: Rig) -> list[tuple[str, str, str, str]]:
    """(key, value, unit, meaning) of every field of ``rig`` in file units; the optional fields only where
    they differ from none, then one row per optional group that has none (for documentation)."""
    rows: list[tuple[str, str, str, str]] = []
    for f in FIELDS:
        si = rig.n_planets if f.attr is None else _get(rig, f.attr)
        if not (f.optional and si == _get(_DEFAULTS, f.attr)):
            rows.append((f.key, _value(f, si), "" if f.unit == "1" else f.unit, f.what))
    for group, what in (("modifications", "tooth modifications"), ("errors", "manufacturing errors")):
        if not any(key.startswith(group + ".") for key, *_ in rows):
            rows.append((group, "none", "", what))
    return rows


#: What an omitted optional field means: the library's default (no modification, no error).
_DEFAULTS = Rig()


def schema_table() -> str:
    """The schema as a Markdown table (key, unit, allowed, meaning): what the README shows."""
    rows = ["| key | unit | allowed | meaning |", "|---|---|---|---|"]
    for f in FIELDS:
        allowed = f.allowed().removeprefix("in ").removesuffix(f" {f.unit}")
        unit = "" if f.unit == "1" else f.unit
        opt = " (optional)" if f.optional else ""
        rows.append(f"| `{f.key}` | {unit} | {allowed} | {f.what}{opt} |")
    return "\n".join(rows)


"""The gearbox description file: a TOML data sheet of a rig, read into a :class:`Rig` and written from one.

Units are in the key names (``face_width_mm``, ``pressure_angle_deg``, ``sun_kgm2``), as on a gear data
sheet: mm, degrees, µm for tooth modifications and errors, SI otherwise; the loader converts to SI.
:data:`FIELDS` (``gearbox_schema.py``) is the schema, the one place that names every key, its unit, its allowed
range and the :class:`Rig` attribute it fills; the README's table and every error message come from it.

Every field is required, except in the optional sections ``[modifications.*]`` (tip relief) and
``[errors.*]`` (manufacturing errors): a missing section, or a key missing inside one, means none
(the library's default of :class:`TipRelief` / :class:`SetErrors`, all zero); and in ``[model]``,
``[stage]`` and ``[bearings]``, where a missing key is the library's default (the torsional back-to-back
model; the chosen supports of :class:`Rig`). A wrong file raises
:class:`GearboxFileError`, whose message is one line naming the file, the key (dotted TOML path), the
value and the allowed range; nothing is built from it.

Layer: gearbox (gearbox files). Uses: rig, geometry, gearbox.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from ..rig.parameters import GearData, Rig, SensorParams, SetErrors, TipRelief
from .gearbox_schema import FIELDS, MAX_PLANETS, Field, schema_table

__all__ = ["FIELDS", "Field", "GearboxFileError", "load_gearbox", "gearbox_toml", "parse_gearbox", "schema_table",
           "data_sheet", "DEFAULT_GEARBOX_NAME", "MAX_PLANETS"]

#: The paper's rig, shipped at the repository root as ``gearboxes/hammami-2016.toml`` (== DEFAULT_RIG).
DEFAULT_GEARBOX_NAME = "hammami-2016.toml"


class GearboxFileError(ValueError):
    """A gearbox file that cannot be used; ``str(err)`` is one line: ``file: key = value: why``."""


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
    from ..geometry.gear_geometry import set_geometry  # the gears must mesh: checked here, before anything is built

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
        hidden = f.key.startswith(("modifications.", "errors.")) and si == _get(_DEFAULTS, f.attr)
        if not hidden:
            rows.append((f.key, _value(f, si), "" if f.unit == "1" else f.unit, f.what))
    for group, what in (("modifications", "tooth modifications"), ("errors", "manufacturing errors")):
        if not any(key.startswith(group + ".") for key, *_ in rows):
            rows.append((group, "none", "", what))
    return rows


#: What an omitted optional field means: the library's default (no modification, no error).
_DEFAULTS = Rig()

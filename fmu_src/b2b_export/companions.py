"""Build the companion FMUs of the SSP system (the speed-controlled motor, the arm-load profile) as
self-contained C FMUs: FMI 2.0 Co-Simulation, no Python on the host.

Each companion's interface is one variable table here (:data:`KINDS`: names, value references = order,
causalities, units, start values, ranges, descriptions); the model is C, on the run time's FMI 2.0 layer
(``fmu_src/runtime/fmi2/fmi2_cs.c``) and its Co-Simulation core (``fmu_src/runtime/cosim/``), as the gearbox
FMU. The C glue is in ``fmu_src/runtime/companions/``:

* ``companion_base.c``: the ``fmu_model.h`` hooks over a variable table (``companion.h``);
* ``motor_fmu.c`` / ``load_profile_fmu.c``: the physics (the PI speed-controlled DC motor, exact step for
  inputs held over the step; the arm-load profile through four breakpoints joined by raised cosines).

Per-build data: the variable table and the GUID go into ``resources/companion.bin`` (format in
``companion.h``), which the glue reads at fmi2Instantiate; ``**options`` of :func:`build_companion_fmu`
change start values (e.g. ``speed_gain=2.0``, ``time_2=0.5``), in the model description and in that file
alike. The FMU also ships ``resources/b2b_fmu_description.py`` (the project's one model-description
decoration, which this module applies).

Binaries: compiled with Zig's clang (``python -m ziglang cc``) for linux64 (glibc 2.17), win64 and darwin64
(universal x86_64 + arm64), with the run time's flags (:mod:`b2b_planetary.runtime.runtime_build`), cached under
``<cache>/companions/<sha256>/``. Usage::

    python -m b2b_export.companions motor /tmp/SpeedControlledMotor.fmu --platforms linux64 win64

Layer: the exporter (``b2b_export``); uses the model library's run time builds
(``b2b_planetary.runtime.runtime_build``) and the exporter's file names (``layout``); never the harness.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import struct
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from runpy import run_path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from b2b_planetary.runtime import runtime_build as rb

from .layout import DESCRIPTION_MODULE

TABLE_RESOURCE = "companion.bin"


RPM = math.pi / 30.0  # rad/s per rpm
#: unit name -> (SI base-unit exponents, display units {name: (factor, offset)}); display = factor * value + offset.
UNITS: dict[str, tuple[dict[str, int], dict[str, tuple[float, float]]]] = {
    "rad/s": ({"rad": 1, "s": -1}, {"rpm": (30.0 / math.pi, 0.0)}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "W": ({"kg": 1, "m": 2, "s": -3}, {}),
    "A": ({"A": 1}, {}),
    "s": ({"s": 1}, {}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, {}),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, {}),
    "N.m/A": ({"kg": 1, "m": 2, "s": -2, "A": -1}, {}),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, {}),
}
DISPLAY_UNIT = {"rad/s": "rpm"}
#: The model description's header and default experiment (both companions).
MODEL_INFO = {"author": "b2b-planetary project", "license": "MIT", "version": "0.1.0"}
DEFAULT_EXPERIMENT = (0.0, 1.0, 1e-4)  # start, stop, step (s)


@dataclass(frozen=True)
class Var:
    """One companion variable; ``lo``/``hi`` are None for outputs (they are computed, never set)."""

    name: str
    causality: str  # "input", "parameter" or "output"
    unit: str
    start: float
    lo: float | None
    hi: float | None
    description: str


def problem(var: Var, value: float) -> str | None:
    """Why ``value`` is not acceptable for ``var`` (None if it is), naming the value and the allowed range."""
    if var.lo is None or var.hi is None:
        return f"{var.name} is an output and cannot be set"
    allowed = f"[{var.lo:.10g}, {var.hi:.10g}] {var.unit}"
    if not math.isfinite(value):
        return f"{var.name} = {value!r} {var.unit} is not a finite number (allowed range {allowed})"
    if not var.lo <= value <= var.hi:
        return f"{var.name} = {value!r} {var.unit} is outside the allowed range {allowed}"
    return None


@dataclass(frozen=True)
class Kind:
    """A companion: its model identifier, description, variable table and C glue file."""

    ident: str
    description: str
    variables: tuple[Var, ...]
    glue: str


MOTOR_VARIABLES = (
    Var("speed_setpoint", "input", "rad/s", 1500.0 * RPM, 0.0, 5000.0 * RPM,
        "Speed set-point of the PI speed controller, held over the communication step"),
    Var("load_torque", "input", "N.m", 0.0, -1e5, 1e5,
        "Torque the driven shaft takes from the motor (positive brakes the rotor), held over the step"),
    Var("rotor_inertia", "parameter", "kg.m2", 0.01, 1e-6, 1e3, "Moment of inertia of the rotor"),
    Var("speed_gain", "parameter", "N.m.s/rad", 1.0, 1e-6, 1e6,
        "Proportional gain kp of the speed controller: torque per speed error"),
    Var("integral_gain", "parameter", "N.m/rad", 10.0, 0.0, 1e9,
        "Integral gain ki of the speed controller: torque per integrated speed error (0: P control)"),
    Var("torque_constant", "parameter", "N.m/A", 2.4, 1e-3, 1e3,
        "Torque constant k_t of the DC machine (equal to its back-EMF constant in V.s/rad)"),
    Var("armature_resistance", "parameter", "Ohm", 0.5, 0.0, 1e3, "Armature resistance of the DC machine"),
    Var("shaft_speed", "output", "rad/s", 1500.0 * RPM, None, None, "Speed of the motor shaft"),
    Var("electromagnetic_torque", "output", "N.m", 0.0, None, None,
        "Electromagnetic torque the controller commands and the machine produces"),
    Var("armature_current", "output", "A", 0.0, None, None, "Armature current"),
    Var("electrical_power", "output", "W", 0.0, None, None,
        "Electrical power drawn: electromagnetic power plus armature copper losses"),
    Var("shaft_power", "output", "W", 0.0, None, None,
        "Mechanical power delivered to the driven shaft: load torque times shaft speed"),
)
#: The profile's default breakpoints (time s, torque N.m): a load step from 100 to 500 N.m at 0.2 s.
_LOAD_DEFAULT = ((0.0, 100.0), (0.2, 100.0), (0.21, 500.0), (1.0, 500.0))
LOAD_VARIABLES = (
    *(Var(f"time_{i + 1}", "parameter", "s", t, 0.0, 1e6, f"Time of breakpoint {i + 1} (times must not decrease)")
      for i, (t, _) in enumerate(_LOAD_DEFAULT)),
    *(Var(f"torque_{i + 1}", "parameter", "N.m", q, 0.0, 1e5, f"Arm torque at breakpoint {i + 1}")
      for i, (_, q) in enumerate(_LOAD_DEFAULT)),
    Var("arm_torque", "output", "N.m", _LOAD_DEFAULT[0][1], None, None,
        "Arm torque of the profile at the current time"),
)
KINDS: dict[str, Kind] = {
    "motor": Kind("SpeedControlledMotor", "Speed-controlled DC motor: PI speed controller on the electromagnetic "
                  "torque, rotor inertia, load torque input; exact step for inputs held over the communication step",
                  MOTOR_VARIABLES, "motor_fmu.c"),
    "load": Kind("ArmLoadProfile", "Arm-load torque profile: four breakpoints (time, torque) joined by "
                 "raised-cosine segments, held before the first and after the last", LOAD_VARIABLES,
                 "load_profile_fmu.c"),
}
#: The glue common to every companion (compiled with the companion's own file).
COMMON_C = ("companion_base.c",)
#: The Co-Simulation core (fmu_src/runtime/cosim), under the FMI 2.0 layer.
CORE_C = ("cosim.c", "cosim_state.c", "fmu_common.c")
CAUSALITY = {"input": 0, "parameter": 1, "output": 2}


def companion_dir() -> Path:
    """The companions' C sources (``fmu_src/runtime/companions``)."""
    return rb.runtime_dir() / "companions"


def companion(kind: str) -> Kind:
    """The companion ``kind`` ("motor" or "load")."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {tuple(KINDS)}, got {kind!r}")
    return KINDS[kind]


def variables(kind: str, **options: float) -> tuple:
    """The companion's variable table with the start values ``options`` (checked against the ranges)."""
    from dataclasses import replace

    table = list(companion(kind).variables)
    names = [v.name for v in table]
    for name, value in options.items():
        if name not in names:
            raise ValueError(f"{kind}: no variable {name!r} (variables: {', '.join(names)})")
        var = table[names.index(name)]
        why = problem(var, float(value))
        if why is not None:
            raise ValueError(f"{kind}: {why}")
        table[names.index(name)] = replace(var, start=float(value))
    return tuple(table)


# -- sources and binaries -----------------------------------------------------------------------
def c_sources(kind: str) -> list[Path]:
    """The translation units of ``kind``'s library: the FMI 2.0 layer and the core, the companion glue, the
    physics."""
    fmi2, core = rb.runtime_dir() / "fmi2", rb.runtime_dir() / "cosim"
    return [fmi2 / "fmi2_cs.c", *(core / n for n in CORE_C),
            *(companion_dir() / n for n in (*COMMON_C, KINDS[kind].glue))]


def source_files(kind: str) -> list[Path]:
    """What goes into the FMU's flat ``sources/``: the translation units and what they include."""
    core = rb.runtime_dir() / "cosim"
    return [*c_sources(kind), companion_dir() / "companion.h", core / "cosim.h", core / "fmu_model.h"]


def _cache_key(kind: str, target: rb.Target) -> str:
    digest = hashlib.sha256()
    for p in [*source_files(kind), *sorted(rb.fmi_headers().glob("fmi2*.h"))]:
        data = p.read_bytes()
        digest.update(f"{p.name}\0{len(data)}\0".encode())
        digest.update(data)
    digest.update(repr((kind, target, rb.COMMON_FLAGS, rb._zig_version())).encode())
    digest.update(Path(__file__).read_bytes())
    return digest.hexdigest()


def build_library(kind: str, platform: str) -> Path:
    """``kind``'s shared library for the FMI platform ``platform`` (from the cache when it is there)."""
    if platform == "host":
        platform = rb.host_platform()
    if platform not in rb.TARGETS:
        raise ValueError(f"platform must be 'host' or one of {tuple(rb.TARGETS)}, got {platform!r}")
    target = rb.TARGETS[platform]
    ident = companion(kind).ident
    zig = rb._zig()
    if zig is None:
        raise rb.RuntimeBuildError("the ziglang package is not installed (pip install ziglang): it compiles the "
                                   "companion FMUs")
    folder = rb.cache_dir() / "companions" / _cache_key(kind, target)
    final = folder / f"{ident}.{target.ext}"
    if final.is_file():
        return final
    folder.mkdir(parents=True, exist_ok=True)
    includes = [f"-I{companion_dir()}", f"-I{rb.runtime_dir() / 'cosim'}", f"-I{rb.fmi_headers()}"]
    with tempfile.TemporaryDirectory(prefix=".build-", dir=folder) as tmp:
        work = Path(tmp)
        slices = []
        for triple in target.triples:
            out = work / f"{triple}.{target.ext}"
            cmd = [*zig, *target.flags(triple), *rb.COMMON_FLAGS, *includes, *map(str, c_sources(kind)),
                   "-o", str(out), *target.link_flags(triple)]
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=work, check=False)
            if proc.returncode != 0 or not out.is_file():
                raise rb.RuntimeBuildError(f"compiling {ident} for {platform} failed ({' '.join(cmd)}):\n"
                                           f"{proc.stderr.strip()}")
            slices.append(out)
        lib = work / final.name
        if len(slices) == 1:
            os.replace(slices[0], lib)
        else:
            rb.write_universal(slices, lib)
        os.replace(lib, final)
    return final


# -- model description and resources ------------------------------------------------------------
def _guid(kind: str, table: tuple) -> str:
    text = repr((kind, [(v.name, v.causality, v.unit, repr(v.start), repr(v.lo), repr(v.hi)) for v in table]))
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "b2b-planetary/companion/" + text)) + "}"


def table_bytes(table: tuple, guid: str) -> bytes:
    """``resources/companion.bin`` (format in ``fmu_src/runtime/companions/companion.h``)."""
    def s(text: str) -> bytes:
        b = text.encode()
        return struct.pack("<I", len(b)) + b

    out = b"B2BCOMP1" + struct.pack("<II", 1, len(table)) + s(guid)
    for v in table:
        lo = math.nan if v.lo is None else float(v.lo)
        hi = math.nan if v.hi is None else float(v.hi)
        out += struct.pack("<I", CAUSALITY[v.causality]) + s(v.name) + s(v.unit)
        out += struct.pack("<ddd", float(v.start), lo, hi)
    return out


def model_description(kind: str, table: tuple, guid: str, sources: list[str]) -> bytes:
    """The model description (pythonfmu's layout, as the former Python slaves had it), decorated by
    ``b2b_fmu_description``, with the C run time's capabilities (FMU states, serialization) and its
    ``SourceFiles``."""
    comp = companion(kind)
    ident = comp.ident
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": ident, "guid": guid,
        "generationTool": "b2b-planetary b2b_export.companions (C run time)",
        "variableNamingConvention": "structured", "description": comp.description, **MODEL_INFO})
    cs = SubElement(root, "CoSimulation", {
        "modelIdentifier": ident, "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true"})
    files = SubElement(cs, "SourceFiles")
    for name in sources:
        SubElement(files, "File", name=name)
    cats = SubElement(root, "LogCategories")
    for name, text in (("logStatusWarning", "Log messages with fmi2Warning status."),
                       ("logStatusDiscard", "Log messages with fmi2Discard status."),
                       ("logStatusError", "Log messages with fmi2Error status."),
                       ("logStatusFatal", "Log messages with fmi2Fatal status."),
                       ("logAll", "Log all messages.")):
        SubElement(cats, "Category", name=name, description=text)
    start, stop, step = DEFAULT_EXPERIMENT
    SubElement(root, "DefaultExperiment", startTime=repr(start), stopTime=repr(stop), stepSize=repr(step))
    mv = SubElement(root, "ModelVariables")
    for vr, v in enumerate(table):
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description, "causality": v.causality,
                 "variability": "fixed" if v.causality == "parameter" else "continuous"}
        if v.causality == "parameter":
            attrs["initial"] = "exact"
        sv = SubElement(mv, "ScalarVariable", attrs)
        SubElement(sv, "Real", {} if v.causality == "output" else {"start": repr(float(v.start))})
    SubElement(root, "ModelStructure")
    decorate = run_path(str(DESCRIPTION_MODULE))["decorate"]
    root = decorate(root, table, UNITS, DISPLAY_UNIT)
    indent(root, "\t")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def build_companion_fmu(kind: str, out_path: Path | str, platforms: tuple[str, ...] | list[str] = ("host",),
                        **options: float) -> Path:
    """Write the C companion FMU ``kind`` ("motor" or "load") to ``out_path`` with binaries for ``platforms``
    ("host" or FMI platform names) and start values ``options``; return its path."""
    table = variables(kind, **options)
    ident = companion(kind).ident
    guid = _guid(kind, table)
    plats = list(dict.fromkeys(rb.host_platform() if p == "host" else p for p in platforms))
    libs = {p: build_library(kind, p) for p in plats}
    srcs = source_files(kind)
    md = model_description(kind, table, guid, [p.name for p in c_sources(kind)])
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md)
            for p, lib in libs.items():
                z.write(lib, f"binaries/{p}/{ident}.{rb.TARGETS[p].ext}")
            for src in srcs:
                z.write(src, f"sources/{src.name}")
            z.writestr(f"resources/{TABLE_RESOURCE}", table_bytes(table, guid))
            z.write(DESCRIPTION_MODULE, f"resources/{DESCRIPTION_MODULE.name}")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def _main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("kind", choices=sorted(KINDS))
    ap.add_argument("output", type=Path)
    ap.add_argument("--platforms", nargs="+", default=["host"])
    ap.add_argument("--start", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"),
                    help="a start value (repeatable)")
    args = ap.parse_args(argv)
    print(build_companion_fmu(args.kind, args.output, tuple(args.platforms),
                              **{n: float(v) for n, v in args.start}))
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())

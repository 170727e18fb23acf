"""Build the companion FMUs of the SSP system (the speed-controlled motor, the arm-load profile) as
self-contained C FMUs: FMI 2.0 Co-Simulation, no Python on the host.

Each companion is its Python slave's twin (``fmu_src/companions/``): the same variable table (imported from
the slave class: names, value references, causalities, variabilities, units, start values, ranges,
descriptions), the same equations in the same operation order, on the run time's FMI 2.0 layer
(``fmu_src/runtime/fmi2/fmi2_cs.c``) and its Co-Simulation core (``fmu_src/runtime/cosim/``), as the gearbox
FMU. The C glue is in ``fmu_src/runtime/companions/``:

* ``companion_base.c``: the ``fmu_model.h`` hooks over a variable table (``companion.h``), as
  ``b2b_companion_base.CompanionSlave`` does it;
* ``motor_fmu.c`` / ``load_profile_fmu.c``: the physics.

Per-build data: the variable table and the GUID go into ``resources/companion.bin`` (format in
``companion.h``), which the glue reads at fmi2Instantiate; ``**options`` of :func:`build_companion_fmu`
change start values (e.g. ``speed_gain=2.0``, ``time_2=0.5``), in the model description and in that file
alike. The FMU also ships ``resources/b2b_fmu_description.py`` (the project's one model-description
decoration, which this module applies).

Binaries: compiled with Zig's clang (``python -m ziglang cc``) for linux64 (glibc 2.17), win64 and darwin64
(universal x86_64 + arm64), with the run time's flags (:mod:`b2b_planetary.runtime.runtime_build`), cached under
``<cache>/companions/<sha256>/``. Usage::

    python -m b2b_planetary.runtime.companion_build motor /tmp/SpeedControlledMotor.fmu --platforms linux64 win64

Layer: runtime (the C run time from Python). Uses: runtime.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import struct
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from runpy import run_path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from b2b_planetary.runtime import runtime_build as rb

HERE = Path(__file__).resolve().parent.parent  # the package (this module is in its runtime layer)
ROOT = HERE.parent.parent
COMPANIONS_PY = HERE.parent / "companions"
DESCRIPTION_MODULE = HERE.parent / "b2b_fmu_description.py"
TABLE_RESOURCE = "companion.bin"


@dataclass(frozen=True)
class Kind:
    """A companion: its Python slave (module, class) and its C glue file."""

    module: str
    cls: str
    glue: str


KINDS: dict[str, Kind] = {
    "motor": Kind("speed_controlled_motor_fmu", "SpeedControlledMotor", "motor_fmu.c"),
    "load": Kind("arm_load_profile_fmu", "ArmLoadProfile", "load_profile_fmu.c"),
}
#: The glue common to every companion (compiled with the companion's own file).
COMMON_C = ("companion_base.c",)
#: The Co-Simulation core (fmu_src/runtime/cosim), under the FMI 2.0 layer.
CORE_C = ("cosim.c", "cosim_state.c", "fmu_common.c")
CAUSALITY = {"input": 0, "parameter": 1, "output": 2}


def companion_dir() -> Path:
    """The companions' C sources (``fmu_src/runtime/companions``)."""
    return rb.runtime_dir() / "companions"


def slave_class(kind: str):
    """The Python slave class of ``kind`` (its VARIABLES, description, default experiment)."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {tuple(KINDS)}, got {kind!r}")
    if str(COMPANIONS_PY) not in sys.path:
        sys.path.insert(0, str(COMPANIONS_PY))
    import importlib

    return getattr(importlib.import_module(KINDS[kind].module), KINDS[kind].cls)


def variables(kind: str, **options: float) -> tuple:
    """The slave's variable table with the start values ``options`` (checked against the ranges)."""
    from dataclasses import replace

    table = list(slave_class(kind).VARIABLES)
    from b2b_companion_base import problem  # importable once slave_class put its folder on sys.path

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
    ident = slave_class(kind).__name__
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
    """The model description: what pythonfmu writes for the slave, decorated by ``b2b_fmu_description``, with
    the C run time's capabilities (FMU states, serialization) and its ``SourceFiles``."""
    from b2b_companion_base import DISPLAY_UNIT, UNITS

    cls = slave_class(kind)
    ident = cls.__name__
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": ident, "guid": guid,
        "generationTool": "b2b-planetary companion_build.py (C run time)",
        "variableNamingConvention": "structured", "description": cls.description, "author": cls.author,
        "license": cls.license, "version": cls.version})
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
    de = cls.default_experiment
    SubElement(root, "DefaultExperiment", startTime=repr(float(de.start_time)), stopTime=repr(float(de.stop_time)),
               stepSize=repr(float(de.step_size)))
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
    ident = slave_class(kind).__name__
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

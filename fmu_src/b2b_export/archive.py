"""What an FMU is made of and the archive of the C run time's FMUs: the GUID and the digests it is named by
(sources, gearbox file), the shipped mesh law and data image, ``resources/build_info.json``, the resources every
FMU carries (gearbox file, mesh table), ``sources/`` and ``buildDescription.xml``, and the FMI 2.0 and 3.0
archives themselves (written to a temporary name, then renamed: the FMU appears only when complete).

Layer: the exporter (``b2b_export``); uses the model library ``b2b_planetary`` (gearbox file, mesh laws, solver,
interface table, run time builds) and the exporter's own modules; never the harness.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from .layout import (
    DEFAULT_GEARBOX,
    FMI3_TABLE_RESOURCE,
    GEARBOX_RESOURCE,
    MESH_TABLE_RESOURCE,
    MODEL_IDENTIFIER,
    MODEL_IMAGE_RESOURCE,
    ROOT,
    TABLE_CHOICES,
)


# -- what the FMU is made of -------------------------------------------------------------------------
def fmu_sources(root: Path | None = None) -> list[Path]:
    """Files the FMU is built from, sorted: build_fmu.py and the fmu_src tree of ``root`` (default: this
    checkout), caches excluded."""
    root = ROOT if root is None else Path(root)
    files = [root / "build_fmu.py"] if (root / "build_fmu.py").exists() else []
    for p in (root / "fmu_src").rglob("*"):
        if p.is_file() and "__pycache__" not in p.parts and not any(s.endswith(".egg-info") for s in p.parts):
            files.append(p)
    return sorted(files)


def sources_digest(root: Path | None = None) -> str:
    """sha256 (hex) over the relative path and the content of every file of :func:`fmu_sources`: what
    build_info.json records, so a host can tell an FMU built from other sources (file ages do not)."""
    root = ROOT if root is None else Path(root)
    digest = hashlib.sha256()
    for path in fmu_sources(root):
        content = path.read_bytes()
        # name and length delimit each file, so moving bytes between files changes the digest
        digest.update(f"{path.relative_to(root).as_posix()}\0{len(content)}\0".encode())
        digest.update(content)
    return digest.hexdigest()


def gearbox_digest(gearbox: Path | None = None) -> str:
    """sha256 (hex) of the gearbox description file (default :data:`DEFAULT_GEARBOX`): what build_info.json
    records under ``gearbox.sha256``, so a host can tell an FMU built for another gearbox."""
    return hashlib.sha256(Path(DEFAULT_GEARBOX if gearbox is None else gearbox).read_bytes()).hexdigest()


def fmu_guid(tables: str, gearbox: Path) -> str:
    """The FMU's GUID: a name-based UUID of what the model is made of (the sources, the table choice, the gearbox
    file), so one input gives one GUID and any change another."""
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"b2b-planetary:{sources_digest()}:{tables}:"
                                f"{gearbox_digest(gearbox)}")) + "}"


def shipped_mesh_law(tables: str, rig=None):
    """The mesh law to ship for ``rig`` (default the paper's): the LTCA tables (cached by gear data) or the
    analytic rectangular wave (for fast tests)."""
    from b2b_planetary.mesh.mesh_law import AnalyticMeshLaw, TabulatedMeshLaw
    from b2b_planetary.rig.parameters import DEFAULT_RIG

    rig = DEFAULT_RIG if rig is None else rig
    if tables == "ltca":
        from b2b_planetary.mesh.mesh_tables import ltca_mesh_law

        law = ltca_mesh_law(rig)
    elif tables == "analytic":
        from b2b_planetary.geometry.gear_geometry import set_geometry

        geo = set_geometry(rig)
        law = AnalyticMeshLaw(contact_ratio=(geo.contact_ratio_sp, geo.contact_ratio_rp))
    else:
        raise ValueError(f"tables must be one of {TABLE_CHOICES}, got {tables!r}")
    return TabulatedMeshLaw(law.table, name=f"{tables}: {law.name}")


def model_image(solver, guid: str) -> bytes:
    """The data image ``resources/b2b_model.bin`` of ``solver``'s model with ``guid``."""
    from b2b_planetary.runtime import runtime_data

    make_image = getattr(runtime_data, "model_image", None)
    return (make_image(solver, guid=guid, model_identifier=MODEL_IDENTIFIER) if make_image is not None
            else solver.runtime_image(guid=guid, model_identifier=MODEL_IDENTIFIER))


def check_output(output: Path) -> Path:
    output = Path(output).resolve()
    if output.suffix != ".fmu":
        raise ValueError(f"output must be a .fmu file name, got {output}")
    return output


def load_rig(tables: str, gearbox: Path | None) -> tuple[Path, Any]:
    """The gearbox file (None: :data:`DEFAULT_GEARBOX`) and its rig, ``tables`` checked first (ValueError; a bad
    file raises ``b2b_planetary.GearboxFileError``)."""
    from b2b_planetary.gearbox.gearbox_file import load_gearbox

    if tables not in TABLE_CHOICES:
        raise ValueError(f"tables must be one of {TABLE_CHOICES}, got {tables!r}")
    gearbox = DEFAULT_GEARBOX if gearbox is None else Path(gearbox)
    return gearbox, load_gearbox(gearbox)


@dataclass(frozen=True)
class Model:
    """What every FMU of one gearbox file and table choice carries: the rig, the shipped mesh law, the solver
    on it, the GUID and the data image."""

    tables: str
    gearbox: Path
    rig: Any
    law: Any
    solver: Any
    guid: str
    image: bytes

    @classmethod
    def of(cls, tables: str, gearbox: Path, rig) -> Model:
        from b2b_planetary.solvers.solver import Solver

        law = shipped_mesh_law(tables, rig)
        solver = Solver(rig=rig, mesh_law=law)
        guid = fmu_guid(tables, gearbox)
        return cls(tables, gearbox, rig, law, solver, guid, model_image(solver, guid))

    def variables(self) -> list:
        """The one variable table (``b2b_planetary.solvers.interface.variables``) of the solver."""
        from b2b_planetary.solvers.interface import variables as interface_variables

        return interface_variables(self.solver)


def _git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
        return out.stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def build_info(model: Model, gearbox_copy: Path, binary: dict[str, str], runtime: str, **extra) -> str:
    """resources/build_info.json: how the FMU was built (tables, sources, gearbox, run time, binaries; the
    Python of the python run time, the compiler of the C one; then ``extra``)."""
    from dataclasses import asdict

    info = {
        "model": "BackToBackPlanetary",
        "tables": model.tables,
        "mesh_law": model.law.name,
        "sources_sha256": sources_digest(),
        "gearbox": {"file": model.gearbox.name, "sha256": gearbox_digest(gearbox_copy),  # the bytes shipped
                    "rig": asdict(model.rig)},
        "git_commit": _git_commit(),
        "runtime": runtime,
        "binary": binary,
        "guid": model.guid,
    }
    if runtime == "c":
        from importlib.metadata import PackageNotFoundError, version

        try:
            zig = version("ziglang")
        except PackageNotFoundError:
            zig = None
        info["compiler"] = {"ziglang": zig}
    else:
        info["python"] = {"version": sys.version.split()[0]}
    return json.dumps({**info, **extra}, indent=2)


def stage_resources(model: Model, stage: Path) -> tuple[Path, Path]:
    """The mesh table and a copy of the gearbox file, written into ``stage``: (table, gearbox copy)."""
    table = stage / MESH_TABLE_RESOURCE
    model.law.save(table)
    gearbox_copy = stage / GEARBOX_RESOURCE
    shutil.copyfile(model.gearbox, gearbox_copy)
    return table, gearbox_copy


# -- the archive ---------------------------------------------------------------------------------------
def write_fmu(output: Path, members: list[tuple[str, bytes | str | Path]]) -> Path:
    """Write the FMU ``output`` from ``members`` (name in the archive, bytes/text or a file), in their order:
    to a temporary name beside it, then renamed."""
    output.parent.mkdir(parents=True, exist_ok=True)
    partial = output.with_name(f".{output.name}.{os.getpid()}.tmp")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members:
            if isinstance(data, Path):
                z.write(data, name)
            else:
                z.writestr(name, data)
    os.replace(partial, output)
    return output


def resources(model: Model, table: Path, gearbox_copy: Path, info: str, fmi3_table: str | None = None) -> list:
    """The members under resources/ of the C run time's FMU: the data image, (FMI 3.0) the variable table, the
    gearbox file, the mesh table, build_info.json."""
    members: list = [(f"resources/{MODEL_IMAGE_RESOURCE}", model.image)]
    if fmi3_table is not None:
        members.append((f"resources/{FMI3_TABLE_RESOURCE}", fmi3_table))
    return [*members, (f"resources/{GEARBOX_RESOURCE}", gearbox_copy), (f"resources/{MESH_TABLE_RESOURCE}", table),
            ("resources/build_info.json", info)]


def build_description_fmi3(c_files: list[str]) -> bytes:
    """sources/buildDescription.xml (FMI 3.0): the C files (flat in sources/, C99) of one configuration."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    config = SubElement(root, "BuildConfiguration", modelIdentifier=MODEL_IDENTIFIER,
                        description="The model run time, the gearbox glue and the FMI 3.0 layer (link libm)")
    files = SubElement(config, "SourceFileSet", language="C99")
    for name in c_files:
        SubElement(files, "SourceFile", name=name)
    SubElement(files, "IncludeDirectory", name=".")
    indent(root, "\t")
    body = tostring(root, encoding="unicode").replace(" />", "/>")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")


def sources_fmi3() -> list[tuple[str, Path | bytes]]:
    """sources/ of the FMI 3.0 FMU: the run time's C files and headers (flat), the FMI 2.0 headers of the glue's
    hook types and buildDescription.xml."""
    from b2b_planetary.runtime import runtime_build

    from .platforms import fmi3_sources

    sources = fmi3_sources()
    headers = [runtime_build.fmi_headers() / n for n in ("fmi2Functions.h", "fmi2FunctionTypes.h",
                                                          "fmi2TypesPlatform.h")]  # the glue's hook types
    members: list = [(f"sources/{src.name}", src) for src in [*sources, *headers]]
    build_description = build_description_fmi3([p.name for p in sources if p.suffix == ".c"])
    return [*members, ("sources/buildDescription.xml", build_description)]

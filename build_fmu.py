"""Build ``dist/BackToBackPlanetary.fmu``, the FMI 2.0 Co-Simulation FMU of the rig.

Two run times (``--runtime``):

* ``c`` (default): self-contained. The binaries are the C run time (``fmu_src/runtime``: the model and the
  FMI 2.0 layer) compiled by ``b2b_planetary.runtime_build`` (Zig's clang) for linux64, win64 and darwin64
  (``--platforms all``, the default: the FMU runs on any of them; darwin64 is a universal x86_64 + arm64 binary)
  or for the host alone (``--platforms host``: fast, what the harness builds for its own runs); the model is
  the data image ``resources/b2b_model.bin`` (``b2b_planetary.runtime_data``). The FMU needs nothing but
  itself: no Python, no package. Its ``sources/`` holds the run time's C files (flat) for masters that compile
  FMUs from source.
* ``python``: the pythonfmu slave (``fmu_src/backtoback_fmu.py``) on pythonfmu's own binaries: a thin forwarder
  whose every call goes, through ctypes, to the same C run time (its library for the build host, in
  ``resources/runtime/``) on the same data image ``resources/b2b_model.bin``; the variable table is in
  ``resources/b2b_interface.json``. No model package is shipped. The host must be a CPython process.

Usage::

    python build_fmu.py                          # dist/BackToBackPlanetary.fmu, LTCA tables, linux64 + win64 + darwin64
    python build_fmu.py --platforms host         # this machine's binary only (fast)
    python build_fmu.py --tables analytic -o /tmp/B2B.fmu
    python build_fmu.py --gearbox my.toml -o dist/My.fmu   # your own gearbox (README, "Your own gearbox")
    python build_fmu.py --runtime python         # the pythonfmu FMU

Every FMU carries its gearbox description file as ``resources/gearbox.toml`` (the paper's rig,
``gearboxes/hammami-2016.toml``, unless ``--gearbox`` names another) and its mesh table as
``resources/mesh_table.npz``.
"""

from __future__ import annotations

import argparse
import hashlib
import html
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

HERE = Path(__file__).resolve().parent
FMU_SRC = HERE / "fmu_src"
SLAVE_SCRIPT = FMU_SRC / "backtoback_fmu.py"
#: Modules the slave loads by path from resources/ (under names unique to their content); the description
#: module is shared with the companion FMUs (build_system.py).
DESCRIPTION_MODULE = FMU_SRC / "b2b_fmu_description.py"


def _unit_definitions(used: list[str]) -> Element:
    """<UnitDefinitions> of the units ``used``: the project's one writer (b2b_fmu_description.py, run by path as
    the pythonfmu FMU runs it), the same for FMI 2.0 and 3.0."""
    from runpy import run_path

    from b2b_planetary.interface import UNITS

    return run_path(str(DESCRIPTION_MODULE))["_unit_definitions"](UNITS, used)
MODEL_IDENTIFIER = "BackToBackPlanetary"
#: The pythonfmu slave's interface file in resources/ (fmu_src/backtoback_fmu.py reads it).
INTERFACE_RESOURCE = "b2b_interface.json"
#: Where the pythonfmu FMU's resources/ hold the C run time, per platform.
RUNTIME_RESOURCE = "runtime"
DEFAULT_OUTPUT = HERE / "dist" / "BackToBackPlanetary.fmu"
TABLE_CHOICES = ("ltca", "analytic")
DEFAULT_TABLES = "ltca"
#: The paper's rig as a gearbox description file (b2b_planetary.gearbox_file); == DEFAULT_RIG.
DEFAULT_GEARBOX = HERE / "gearboxes" / "hammami-2016.toml"
#: Its name inside the FMU's resources/ (the slave reads it there).
GEARBOX_RESOURCE = "gearbox.toml"
#: The run times an FMU can carry (module docstring); the C one unless asked.
RUNTIME_CHOICES = ("c", "python")
DEFAULT_RUNTIME = "c"
#: --platforms: "host" (the machine's own binary), "all" or a comma list of these (FMI 2.0 platform folders).
ALL_PLATFORMS = ("linux64", "win64", "darwin64")
#: What --platforms defaults to: a portable FMU (the harness passes "host" for its own, faster, builds).
DEFAULT_PLATFORMS = "all"
#: About how long (s) Zig's first build for a platform takes (its C library for that target, then cached): 8, 90
#: and 12 s measured with empty caches on a 2-core machine at load 2, rounded up for a busier one. A later build
#: of the run time takes under a second per platform.
FIRST_BUILD_S = {"linux64": 10, "win64": 120, "darwin64": 15}
#: The C run time's data image inside resources/ (fmu_src/runtime/fmi2/b2b_fmu.c reads it).
MODEL_IMAGE_RESOURCE = "b2b_model.bin"
#: The model description's text; ``dof`` = 2·(3 + N) for N planets per set (as fmu_src/backtoback_fmu.py).
DESCRIPTION = (
    "Back-to-back planetary gearbox with power recirculation (Hammami et al.): {dof}-DOF "
    "torsional lumped-parameter model, load-dependent mesh stiffness tables, implicit Newmark"
)


def describe(rig) -> str:
    """The model description's text for ``rig``'s model and layout (the paper's rig: :data:`DESCRIPTION`)."""
    sets = 1 if rig.layout == "single-stage" else 2
    lateral = rig.model == "lateral-torsional"
    dof = (3 if lateral else 1) * sets * (3 + rig.n_planets)
    if not lateral and sets == 2:
        return DESCRIPTION.format(dof=dof)
    what = ("Back-to-back planetary gearbox with power recirculation (Hammami et al.)" if sets == 2 else
            f"Single planetary stage ({rig.stage_fixed} fixed, {rig.stage_input} in, {rig.stage_output} out)")
    model = "lateral-torsional (Lin & Parker)" if lateral else "torsional"
    return (f"{what}: {dof}-DOF {model} lumped-parameter model, load-dependent mesh stiffness tables, "
            f"implicit Newmark")


def _interface_html(solver) -> str:
    """The documentation's interface items: the inputs and the outputs the FMU declares (not the paper's only)."""
    from b2b_planetary.interface import variables as interface_variables

    variables = interface_variables(solver)
    inputs = [v for v in variables if v.causality == "input"]
    scalars = [v for v in variables if v.causality == "output" and not v.name.startswith(
        ("mesh_force_", "mesh_stiffness_", "transmission_error_"))]
    n_meshes = len(solver.model.mesh_names)
    items = "".join(f"<code>{html.escape(v.name)}</code> ({html.escape(v.unit)}): {html.escape(v.description)}; "
                    for v in inputs)
    outs = "".join(f"<code>{html.escape(v.name)}</code> ({html.escape(v.unit)}): {html.escape(v.description)}; "
                   for v in scalars)
    return (f"<li>Inputs: {items.rstrip('; ')} (first-order hold with one-step lag).</li>\n"
            f"<li>Outputs (no direct feedthrough; they change only in doStep): {outs}and the mesh forces, mesh "
            f"stiffnesses and transmission errors of the {n_meshes} meshes.</li>")
#: The model description's header, log categories and default experiment (as the pythonfmu slave declares them).
MODEL_INFO = {"author": "b2b-planetary project", "license": "MIT", "version": "0.1.0"}
DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "1.0", "stepSize": "0.0001"}
LOG_CATEGORIES = {
    "logStatusWarning": "Messages logged with status fmi2Warning (arm torque above the ISO 6336 limit).",
    "logStatusDiscard": "Messages logged with status fmi2Discard.",
    "logStatusError": "Messages logged with status fmi2Error: bad inputs/parameters/state, failed steps.",
    "logStatusFatal": "Messages logged with status fmi2Fatal.",
    "logAll": "All other messages (information).",
}
#: <CoSimulation> of the C run time's FMU (fmu_src/runtime/fmi2/fmi2_cs.c: memory through the master's callbacks).
C_CAPABILITIES = {
    "needsExecutionTool": False,
    "canHandleVariableCommunicationStepSize": True,
    "canInterpolateInputs": False,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canNotUseMemoryManagementFunctions": False,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}

# Capabilities the slave implements (pythonfmu writes them into <CoSimulation>).
FMU_OPTIONS = {
    "needsExecutionTool": True,  # pythonfmu's binary: the host process must provide a Python interpreter
    "canHandleVariableCommunicationStepSize": True,
    "canInterpolateInputs": False,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}


def fmu_sources(root: Path | None = None) -> list[Path]:
    """Files the FMU is built from, sorted: build_fmu.py and the fmu_src tree of ``root`` (default: this
    checkout), caches excluded."""
    root = HERE if root is None else Path(root)
    files = [root / "build_fmu.py"] if (root / "build_fmu.py").exists() else []
    for p in (root / "fmu_src").rglob("*"):
        if p.is_file() and "__pycache__" not in p.parts and not any(s.endswith(".egg-info") for s in p.parts):
            files.append(p)
    return sorted(files)


def sources_digest(root: Path | None = None) -> str:
    """sha256 (hex) over the relative path and the content of every file of :func:`fmu_sources`: what
    build_info.json records, so a host can tell an FMU built from other sources (file ages do not)."""
    root = HERE if root is None else Path(root)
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


def shipped_mesh_law(tables: str, rig=None):
    """The mesh law to ship for ``rig`` (default the paper's): the LTCA tables (cached by gear data) or the
    analytic rectangular wave (for fast tests)."""
    from b2b_planetary.mesh_law import AnalyticMeshLaw, TabulatedMeshLaw
    from b2b_planetary.parameters import DEFAULT_RIG

    rig = DEFAULT_RIG if rig is None else rig
    if tables == "ltca":
        from b2b_planetary.mesh_tables import ltca_mesh_law

        law = ltca_mesh_law(rig)
    elif tables == "analytic":
        from b2b_planetary.gear_geometry import set_geometry

        geo = set_geometry(rig)
        law = AnalyticMeshLaw(contact_ratio=(geo.contact_ratio_sp, geo.contact_ratio_rp))
    else:
        raise ValueError(f"tables must be one of {TABLE_CHOICES}, got {tables!r}")
    return TabulatedMeshLaw(law.table, name=f"{tables}: {law.name}")


def _git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(HERE), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
        return out.stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def _gearbox_html(name: str, rig) -> str:
    """The gearbox section of the documentation: the data sheet of ``rig`` (file units) as a table."""
    from b2b_planetary.gearbox_file import data_sheet

    rows = "\n".join(f"<tr><td><code>{html.escape(k)}</code></td><td>{html.escape(v)}</td><td>{html.escape(u)}</td>"
                     f"<td>{html.escape(w)}</td></tr>" for k, v, u, w in data_sheet(rig))
    return (f"<h2>Gearbox</h2>\n<p>Built from the gearbox description <code>{html.escape(name)}</code>, shipped as "
            f"<code>resources/{GEARBOX_RESOURCE}</code> (the rig the model runs).</p>\n"
            f"<table>\n<tr><th>key</th><th>value</th><th>unit</th><th>meaning</th></tr>\n{rows}\n</table>\n")


def _documentation(doc: Path, tables: str, table_name: str, binary: str = "python", gearbox: str = "",
                   platforms: tuple[str, ...] = (), solver=None) -> None:
    """documentation/index.html: what the host needs and how to use the FMU (``gearbox``: its HTML section;
    ``solver``: the model's, for the interface section; ``binary``: "c" for the self-contained FMU, "python" for
    pythonfmu's)."""
    summary, interface = describe(solver.rig), _interface_html(solver)
    if binary == "c":
        return _documentation_c(doc, tables, table_name, gearbox, summary, interface, platforms)
    text = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>BackToBackPlanetary FMU</title></head><body>
<h1>BackToBackPlanetary &mdash; FMI 2.0 Co-Simulation</h1>
<p>{html.escape(summary)} ({html.escape(table_name)}); Rayleigh damping, a fixed internal step.</p>
<h2>Host requirements</h2>
<ul>
<li>Binary: {html.escape(_PYTHON_BINARY)}</li>
<li>The model is the C run time, <code>resources/{RUNTIME_RESOURCE}/&lt;platform&gt;/</code> (built for
{html.escape(", ".join(platforms))}), on the data image <code>resources/{MODEL_IMAGE_RESOURCE}</code>; the slave
(<code>resources/backtoback_fmu.py</code>) forwards every call to it through ctypes and needs nothing but the
standard library and pythonfmu (shipped).</li>
</ul>
<h2>Interface</h2>
<ul>
{interface}
<li>Any communication step h &gt; 0; FMU state get/set and serialisation (the C run time's, bit-exact);
<code>fmi2Reset</code>; several instances per process.</li>
</ul>
<h2>Errors</h2>
<p>{html.escape(_PYTHON_ERRORS)}</p>
{gearbox}<p>Build: tables <code>{html.escape(tables)}</code>, run time <code>python</code>.</p>
</body></html>
"""
    doc.mkdir(parents=True, exist_ok=True)
    (doc / "index.html").write_text(text, encoding="utf-8")


_PYTHON_BINARY = (
    "PythonFMU 0.7.0's export library: it runs the slave in the host's Python interpreter, so the importing tool "
    "must be a CPython process (FMPy, libcosimpy); it is not linked against libpython."
)
_PYTHON_ERRORS = (
    "The C run time checks every call and logs its messages; PythonFMU cannot return fmi2Error: a refused call "
    "succeeds, the error latches and fmi2DoStep then returns fmi2Discard until fmi2Reset. Messages reach the "
    "master only with loggingOn."
)


_C_ERRORS = (
    "Bad inputs or parameters (NaN/inf, outside min/max: the arm-torque range is what the shipped mesh tables "
    "cover), h <= 0, a step from another time, a corrupt serialized state or one of another FMU (GUID): fmi2Error "
    "naming the variable, its value and the allowed range; the error latches (every later call answers fmi2Error "
    "until fmi2Reset or fmi2SetFMUstate). A call in the wrong phase: fmi2Error, not latched. A diverging "
    "solution: fmi2Discard naming time and coordinate, not latched (the state is the one at the step's start). "
    "Arm torques above the ISO 6336 limit of the gears (1100 N.m) give one warning. Errors and warnings always "
    "reach the logger."
)


def _documentation_c(doc: Path, tables: str, table_name: str, gearbox: str, summary: str, interface: str,
                     platforms: tuple[str, ...]) -> None:
    """documentation/index.html of the self-contained FMU (C run time)."""
    from b2b_planetary.runtime_build import TARGETS

    shipped = "".join(f"<li><code>binaries/{p}/{MODEL_IDENTIFIER}.{TARGETS[p].ext}</code>"
                      f"{' (universal: x86_64 and arm64)' if len(TARGETS[p].triples) > 1 else ''}</li>"
                      for p in platforms)
    text = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>BackToBackPlanetary FMU</title></head><body>
<h1>BackToBackPlanetary &mdash; FMI 2.0 Co-Simulation</h1>
<p>{html.escape(summary)} ({html.escape(table_name)}); Rayleigh damping, a fixed internal step.</p>
<h2>Host requirements</h2>
<p>Nothing but the FMU: the binaries are plain C (the C library and libm only; no Python, no other
library, no files outside the FMU, no network). Any FMI 2.0 Co-Simulation master loads them, from any thread.</p>
<ul>
{shipped}
</ul>
<p>The model data is <code>resources/{MODEL_IMAGE_RESOURCE}</code> (its GUID must match the model description's).
The C sources are in <code>sources/</code> (flat; listed under <code>SourceFiles</code>): compile every
<code>.c</code> file there with the FMI 2.0 headers on the include path (C99, libm) for another platform.
Results do not depend on the CPU (no FMA contraction, no fast math, baseline x86-64).</p>
<h2>Interface</h2>
<ul>
{interface}
<li>Parameters: internal step, the two Rayleigh constants, sensor angle, window width and
effective mass, arm length, hung mass (the last two: the back-to-back rig's arm; a single stage has none).</li>
<li>Any communication step h &gt; 0; FMU state get/set and serialisation (whole solver state,
bit-exact); <code>fmi2Reset</code>; several instances per process.</li>
</ul>
<h2>Errors</h2>
<p>{html.escape(_C_ERRORS)}</p>
{gearbox}<p>Build: tables <code>{html.escape(tables)}</code>, run time <code>c</code>.</p>
</body></html>
"""
    doc.mkdir(parents=True, exist_ok=True)
    (doc / "index.html").write_text(text, encoding="utf-8")


def _build_info(tables: str, law, gearbox: Path, gearbox_copy: Path, rig, binary: str | dict[str, str],
                runtime: str = "python", guid: str | None = None) -> str:
    """resources/build_info.json: how the FMU was built (tables, sources, gearbox, run time, binaries; the
    Python of the python run time, the compiler of the C one)."""
    from dataclasses import asdict

    info = {
        "model": "BackToBackPlanetary",
        "tables": tables,
        "mesh_law": law.name,
        "sources_sha256": sources_digest(),
        "gearbox": {"file": gearbox.name, "sha256": gearbox_digest(gearbox_copy),  # the bytes shipped
                    "rig": asdict(rig)},
        "git_commit": _git_commit(),
        "runtime": runtime,
        "binary": binary if isinstance(binary, dict) else {"linux64": binary},
    }
    if runtime == "c":
        from importlib.metadata import PackageNotFoundError, version

        try:
            zig = version("ziglang")
        except PackageNotFoundError:
            zig = None
        info["guid"] = guid
        info["compiler"] = {"ziglang": zig}
    else:
        info["guid"] = guid
        info["python"] = {"version": sys.version.split()[0]}
    return json.dumps(info, indent=2)


def parse_platforms(platforms: str | None) -> tuple[str, ...]:
    """The FMI platforms of ``--platforms``: "host" (the machine's own), "all" (:data:`ALL_PLATFORMS`; None too,
    :data:`DEFAULT_PLATFORMS`) or a comma list of them; ValueError (one line) for anything else."""
    from b2b_planetary.runtime_build import RuntimeBuildError, host_platform

    text = DEFAULT_PLATFORMS if platforms is None else str(platforms).strip()
    if text == "all":
        return ALL_PLATFORMS
    out: list[str] = []
    for item in (x.strip() for x in text.split(",")):
        if item == "host":
            try:
                item = host_platform()
            except RuntimeBuildError as exc:
                raise ValueError(str(exc)) from None
        if item not in ALL_PLATFORMS:
            raise ValueError(f"platforms must be 'host', 'all' or a comma list of {', '.join(ALL_PLATFORMS)}; "
                             f"got {platforms!r}")
        if item not in out:
            out.append(item)
    return tuple(out)


def first_build_note(platforms: tuple[str, ...]) -> str | None:
    """One line saying how long the first build for ``platforms`` will take, when Zig has not built for some of
    them on this machine yet (its cache); None when every one is warm (or there is no Zig: a host build)."""
    from b2b_planetary import runtime_build

    cold = [p for p in platforms if runtime_build.first_build(p)]
    if not cold:
        return None
    seconds = sum(FIRST_BUILD_S.get(p, 60) for p in cold)
    return (f"first build for {', '.join(cold)} on this machine: about {max(1, round(seconds / 60))} min "
            "(Zig builds each platform's C library once; later builds take seconds; --platforms host is faster)")


def _say_first_build(platforms: tuple[str, ...]) -> None:
    note = first_build_note(platforms)
    if note is not None:
        print(note, file=sys.stderr, flush=True)


def build(output: Path = DEFAULT_OUTPUT, tables: str = DEFAULT_TABLES, gearbox: Path | None = None,
          runtime: str = DEFAULT_RUNTIME, platforms: str | None = None, fmi_version: int | str = 2) -> Path:
    """Build the FMU at ``output`` with the ``tables`` mesh law ("ltca" or "analytic") for the rig of the
    ``gearbox`` description file (default :data:`DEFAULT_GEARBOX`) and the ``runtime`` ("c": self-contained,
    binaries for ``platforms``, see :func:`parse_platforms`, default all three; "python": pythonfmu's slave on the
    host's C run time library); return its path. Wrong arguments raise ValueError
    and a wrong gearbox file ``b2b_planetary.GearboxFileError`` (one line) before anything is written; the FMU
    appears at ``output`` only when complete. ``fmi_version`` 3 builds the FMI 3.0 Co-Simulation FMU of the C run
    time (:func:`_build_c_fmi3`)."""
    if runtime not in RUNTIME_CHOICES:
        raise ValueError(f"runtime must be one of {RUNTIME_CHOICES}, got {runtime!r}")
    if str(fmi_version) not in FMI_VERSIONS:
        raise ValueError(f"fmi_version must be one of {', '.join(FMI_VERSIONS)}, got {fmi_version!r}")
    if str(fmi_version) == "3":
        if runtime != "c":
            raise ValueError("FMI 3.0 is built from the C run time only (--runtime c)")
        return _build_c_fmi3(output, tables, gearbox, parse_platforms(platforms))
    if runtime == "python":
        if platforms not in (None, "host"):
            raise ValueError("--platforms is for --runtime c (the python run time's FMU ships linux64 and win64 "
                             "as pythonfmu builds it)")
        return _build_python(output, tables, gearbox)
    return _build_c(output, tables, gearbox, parse_platforms(platforms))


def model_image(solver, guid: str) -> bytes:
    """The data image ``resources/b2b_model.bin`` of ``solver``'s model with ``guid``."""
    from b2b_planetary import runtime_data

    make_image = getattr(runtime_data, "model_image", None)
    return (make_image(solver, guid=guid, model_identifier=MODEL_IDENTIFIER) if make_image is not None
            else solver.runtime_image(guid=guid, model_identifier=MODEL_IDENTIFIER))


def _check_output(output: Path) -> Path:
    output = Path(output).resolve()
    if output.suffix != ".fmu":
        raise ValueError(f"output must be a .fmu file name, got {output}")
    return output


def fmu_guid(tables: str, gearbox: Path) -> str:
    """The FMU's GUID: a name-based UUID of what the model is made of (the sources, the table choice, the gearbox
    file), so one input gives one GUID and any change another."""
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"b2b-planetary:{sources_digest()}:{tables}:"
                                f"{gearbox_digest(gearbox)}")) + "}"


def model_description(variables, guid: str, description: str, source_files: list[str]) -> bytes:
    """modelDescription.xml of the C run time's FMU: what the pythonfmu slave's description says (same variables,
    units, display units, bounds, start values, log categories, default experiment and model structure), with the
    capabilities of :data:`C_CAPABILITIES` and the ``source_files`` (names in sources/)."""
    from b2b_planetary.interface import DISPLAY_UNIT

    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": MODEL_IDENTIFIER, "guid": guid, "description": description,
        **MODEL_INFO, "generationTool": "b2b-planetary build_fmu.py (C run time)",
        "generationDateAndTime": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "variableNamingConvention": "structured"})
    cs = SubElement(root, "CoSimulation", {"modelIdentifier": MODEL_IDENTIFIER,
                                           **{k: str(v).lower() for k, v in C_CAPABILITIES.items()}})
    files = SubElement(cs, "SourceFiles")
    for name in source_files:
        SubElement(files, "File", name=name)
    root.append(_unit_definitions(sorted({v.unit for v in variables})))
    cats = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        SubElement(cats, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)
    model_vars = SubElement(root, "ModelVariables")
    for vr, var in enumerate(variables):
        parameter = var.causality == "parameter"
        attrs = {"name": var.name, "valueReference": str(vr), "description": var.description,
                 "causality": var.causality, "variability": "fixed" if parameter else "continuous"}
        if parameter:
            attrs["initial"] = "exact"
        sv = SubElement(model_vars, "ScalarVariable", attrs)
        real = {}
        if var.causality != "output":
            real["start"] = repr(float(var.start))
        real["unit"] = var.unit
        if var.unit in DISPLAY_UNIT:
            real["displayUnit"] = DISPLAY_UNIT[var.unit]
        if var.lo is not None:
            real["min"], real["max"] = repr(float(var.lo)), repr(float(var.hi))
        SubElement(sv, "Real", real)
    structure = SubElement(root, "ModelStructure")
    outputs = SubElement(structure, "Outputs")
    initial = SubElement(structure, "InitialUnknowns")
    for i, var in enumerate(variables):
        if var.causality == "output":
            SubElement(outputs, "Unknown", index=str(i + 1), dependencies="")  # no direct feedthrough
            SubElement(initial, "Unknown", index=str(i + 1))  # on all knowns (the initial equilibrium)
    indent(root, "\t")
    body = tostring(root, encoding="unicode").replace(" />", "/>")  # ("/>" inside a value is written "/&gt;")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")


def _build_c(output: Path, tables: str, gearbox: Path | None, platforms: tuple[str, ...]) -> Path:
    """The self-contained FMU (C run time) for ``platforms``; see :func:`build`."""
    from b2b_planetary import runtime_build
    from b2b_planetary.gearbox_file import load_gearbox
    from b2b_planetary.interface import variables as interface_variables
    from b2b_planetary.solver import Solver

    output = _check_output(output)
    if tables not in TABLE_CHOICES:
        raise ValueError(f"tables must be one of {TABLE_CHOICES}, got {tables!r}")
    gearbox = DEFAULT_GEARBOX if gearbox is None else Path(gearbox)
    rig = load_gearbox(gearbox)
    _say_first_build(platforms)
    libraries = {p: runtime_build.build(p) for p in platforms}  # compiled first: the longest step, cached
    law = shipped_mesh_law(tables, rig)
    solver = Solver(rig=rig, mesh_law=law)
    guid = fmu_guid(tables, gearbox)
    image = model_image(solver, guid)  # the data image, resources/b2b_model.bin
    sources = runtime_build.sources()
    source_files = [p.name for p in sources if p.suffix == ".c"]
    md = model_description(interface_variables(solver), guid, describe(rig),
                           source_files)
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="b2b_fmu_build_") as tmp:
        stage = Path(tmp)
        table = stage / "mesh_table.npz"
        law.save(table)
        gearbox_copy = stage / GEARBOX_RESOURCE
        shutil.copyfile(gearbox, gearbox_copy)
        binaries = {p: f"C run time ({runtime_build.library_name(p)}: "
                       f"{', '.join(runtime_build.TARGETS[p].triples)})" for p in platforms}
        info = _build_info(tables, law, gearbox, gearbox_copy, rig, binaries, runtime="c", guid=guid)
        _documentation(stage / "documentation", tables, law.name, "c", _gearbox_html(gearbox.name, rig),
                       platforms=platforms, solver=solver)
        partial = output.with_name(f".{output.name}.{os.getpid()}.tmp")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md)
            for p, lib in libraries.items():
                z.write(lib, f"binaries/{p}/{runtime_build.library_name(p)}")
            for src in sources:
                z.write(src, f"sources/{src.name}")
            z.writestr(f"resources/{MODEL_IMAGE_RESOURCE}", image)
            z.write(gearbox_copy, f"resources/{GEARBOX_RESOURCE}")
            z.write(table, "resources/mesh_table.npz")
            z.writestr("resources/build_info.json", info)
            z.write(stage / "documentation" / "index.html", "documentation/index.html")
        os.replace(partial, output)
    return output


# -- FMI 3.0 ------------------------------------------------------------------------------------------
#: --fmi-version choices (FMI 2.0 unless asked).
FMI_VERSIONS = ("2", "3")
#: The FMI 3.0 FMU's default file (beside the FMI 2.0 one).
DEFAULT_OUTPUT_FMI3 = HERE / "dist" / "BackToBackPlanetary-fmi3.fmu"
#: The FMI 3.0 layer's sources (fmu_src/runtime/fmi3) and the glue it shares with FMI 2.0.
FMI3_LAYER = ("fmi3", "fmi3_cs.c")
FMI3_GLUE = ("fmi2", ("b2b_fmu.c", "fmu_common.c", "fmu_model.h", "b2b_export.h"))
#: The FMI 3.0 layer's variable table inside resources/ (fmu_src/runtime/fmi3/fmi3_cs.c reads it).
FMI3_TABLE_RESOURCE = "fmi3_variables.txt"
#: FMI 2.0 platform (what runtime_build compiles) -> the FMI 3.0 platform tuples it gives. darwin64 is a
#: universal binary: its x86_64 and arm64 slices go to the two FMI 3.0 folders (no fat file needed there).
FMI3_PLATFORMS = {"linux64": ("x86_64-linux",), "win64": ("x86_64-windows",),
                  "darwin64": ("x86_64-darwin", "aarch64-darwin")}
#: Mach-O CPU types of the darwin slices.
_MACHO_CPU = {"x86_64-darwin": 0x01000007, "aarch64-darwin": 0x0100000C}
#: The per-mesh outputs that FMI 3.0 declares as arrays (one element per mesh, the glue's order).
FMI3_ARRAYS = {
    "mesh_force": "Mesh force along the line of action of each mesh",
    "mesh_stiffness": "Tangent mesh stiffness of each mesh",
    "transmission_error": "Transmission error (mesh deflection along the line of action) of each mesh",
}
#: <CoSimulation> of the FMI 3.0 FMU (fmu_src/runtime/fmi3/fmi3_cs.c).
C_CAPABILITIES_FMI3 = {
    "needsExecutionTool": False,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canGetAndSetFMUState": True,
    "canSerializeFMUState": True,
    "canHandleVariableCommunicationStepSize": True,
    "providesIntermediateUpdate": True,
    "canReturnEarlyAfterIntermediateUpdate": False,
    "hasEventMode": False,
}
#: The independent variable FMI 3.0 requires (read only: the FMU's time).
TIME_VARIABLE = ("time", "Simulation time (the independent variable)")


def fmi3_variables(variables) -> list[dict]:
    """The FMI 3.0 variables of the glue's ``variables`` (value-reference order): the scalars keep their value
    reference; each run of per-mesh outputs named ``<array>_<mesh>`` (:data:`FMI3_ARRAYS`) becomes one array
    whose value reference is its first element's; then ``time`` (the independent variable, the next free
    value reference). Each: name, vr, first (the glue's first value reference), count, causality, the
    glue variable ``var`` of the first element and ``elements`` (the elements' glue names)."""
    out: list[dict] = []
    for vr, var in enumerate(variables):
        array = next((a for a in FMI3_ARRAYS if var.causality == "output" and var.name.startswith(a + "_")), None)
        if array is not None and out and out[-1]["name"] == array and out[-1]["first"] + out[-1]["count"] == vr:
            out[-1]["count"] += 1
            out[-1]["elements"].append(var.name[len(array) + 1:])
            continue
        if array is not None and any(o["name"] == array for o in out):
            raise ValueError(f"the elements of {array} are not consecutive value references")
        out.append({"name": array or var.name, "vr": vr, "first": vr, "count": 1, "causality": var.causality,
                    "var": var, "array": array is not None,
                    "elements": [var.name[len(array) + 1:]] if array else []})
    out.append({"name": TIME_VARIABLE[0], "vr": len(variables), "first": len(variables), "count": 1,
                "causality": "independent", "var": None, "array": False, "elements": []})
    return out


def fmi3_variable_table(fmi3_vars: list[dict]) -> str:
    """resources/fmi3_variables.txt: one FMI 3.0 variable a line, "vr first count causality name"."""
    lines = ["# FMI 3.0 variable -> the glue's value references (fmu_src/runtime/fmi3/fmi3_cs.c)",
             "# vr first count causality name"]
    lines += [f"{v['vr']} {v['first']} {v['count']} {v['causality']} {v['name']}" for v in fmi3_vars]
    return "\n".join(lines) + "\n"


def model_description_fmi3(variables, guid: str, description: str) -> bytes:
    """modelDescription.xml (FMI 3.0) of the C run time's FMU: the FMI 2.0 description's variables, units, display
    units, bounds, start values, log categories and default experiment as ``<Float64>`` variables, the per-mesh
    outputs as arrays (``<Dimension start="4N"/>``, fixed per build), ``time`` as the independent variable,
    ``<ModelStructure>`` with ``<Output>`` and ``<InitialUnknown>``."""
    from b2b_planetary.interface import DISPLAY_UNIT

    fvars = fmi3_variables(variables)
    root = Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": MODEL_IDENTIFIER, "instantiationToken": guid, "description": description,
        **MODEL_INFO, "generationTool": "b2b-planetary build_fmu.py (C run time, FMI 3.0)",
        "generationDateAndTime": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "variableNamingConvention": "structured"})
    SubElement(root, "CoSimulation", {"modelIdentifier": MODEL_IDENTIFIER,
                                      **{k: str(v).lower() for k, v in C_CAPABILITIES_FMI3.items()}})
    root.append(_unit_definitions(sorted({v.unit for v in variables})))
    cats = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        SubElement(cats, "Category", name=name, description=text.replace("fmi2", "fmi3"))
    SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)
    model_vars = SubElement(root, "ModelVariables")
    for fv in fvars:
        var = fv["var"]
        if var is None:  # time
            SubElement(model_vars, "Float64", {"name": fv["name"], "valueReference": str(fv["vr"]),
                                               "description": TIME_VARIABLE[1], "causality": "independent",
                                               "variability": "continuous", "unit": "s"})
            continue
        parameter = var.causality == "parameter"
        desc = var.description
        if fv["array"]:
            desc = f"{FMI3_ARRAYS[fv['name']]}; elements: {', '.join(fv['elements'])}"
        attrs = {"name": fv["name"], "valueReference": str(fv["vr"]), "description": desc,
                 "causality": var.causality, "variability": "fixed" if parameter else "continuous"}
        if parameter:
            attrs["initial"] = "exact"
        if var.causality != "output":
            attrs["start"] = repr(float(var.start))
        attrs["unit"] = var.unit
        if var.unit in DISPLAY_UNIT:
            attrs["displayUnit"] = DISPLAY_UNIT[var.unit]
        if var.lo is not None:
            attrs["min"], attrs["max"] = repr(float(var.lo)), repr(float(var.hi))
        el = SubElement(model_vars, "Float64", attrs)
        if fv["array"]:
            SubElement(el, "Dimension", start=str(fv["count"]))
    structure = SubElement(root, "ModelStructure")
    outputs = [fv for fv in fvars if fv["causality"] == "output"]
    for fv in outputs:
        SubElement(structure, "Output", valueReference=str(fv["vr"]), dependencies="")  # no direct feedthrough
    for fv in outputs:
        SubElement(structure, "InitialUnknown", valueReference=str(fv["vr"]))  # on all knowns (the equilibrium)
    indent(root, "\t")
    body = tostring(root, encoding="unicode").replace(" />", "/>")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")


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


def fmi3_sources() -> list[Path]:
    """The FMI 3.0 FMU's C sources and headers: the model, the glue (fmu_src/runtime/fmi2/b2b_fmu.c and its
    headers) and the FMI 3.0 layer; sorted by name (sources/ is flat)."""
    from b2b_planetary import runtime_build

    root = runtime_build.runtime_dir()
    model = sorted((*(root / "model").glob("*.c"), *(root / "model").glob("*.h")))
    glue = [root / FMI3_GLUE[0] / n for n in FMI3_GLUE[1]]
    layer = [root / FMI3_LAYER[0] / FMI3_LAYER[1]]
    return sorted([*model, *glue, *layer], key=lambda p: p.name)


def fmi3_library(platform: str) -> Path:
    """The FMI 3.0 run time's library for the FMI 2.0 platform name ``platform`` (runtime_build's target;
    darwin64: the universal file), compiled or from the cache."""
    from b2b_planetary import runtime_build

    root = runtime_build.runtime_dir()
    c_files = [p for p in fmi3_sources() if p.suffix == ".c"]
    return runtime_build.compile_library(platform, c_files, [root / "model", root / "fmi2", root / "fmi3"],
                                         what="the FMI 3.0 run time")


def macho_slice(universal: Path, cputype: int) -> bytes:
    """The thin Mach-O slice of ``cputype`` in the universal file ``universal`` (runtime_build.write_universal)."""
    import struct

    data = Path(universal).read_bytes()
    magic, n = struct.unpack_from(">II", data)
    if magic != 0xCAFEBABE:
        raise ValueError(f"{universal} is not a universal Mach-O file")
    for i in range(n):
        cpu, _, off, size, _ = struct.unpack_from(">iIIII", data, 8 + 20 * i)
        if cpu == cputype:
            return data[off:off + size]
    raise ValueError(f"{universal} has no slice of CPU type {cputype:#x}")


def _build_c_fmi3(output: Path, tables: str, gearbox: Path | None, platforms: tuple[str, ...]) -> Path:
    """The self-contained FMI 3.0 Co-Simulation FMU (C run time) for ``platforms`` (FMI 2.0 names, see
    :data:`FMI3_PLATFORMS`); the same model, data image, GUID (the instantiation token) and resources as
    :func:`_build_c`, plus resources/fmi3_variables.txt and sources/buildDescription.xml."""
    from b2b_planetary import runtime_build
    from b2b_planetary.gearbox_file import load_gearbox
    from b2b_planetary.interface import variables as interface_variables
    from b2b_planetary.solver import Solver

    output = _check_output(output)
    if tables not in TABLE_CHOICES:
        raise ValueError(f"tables must be one of {TABLE_CHOICES}, got {tables!r}")
    gearbox = DEFAULT_GEARBOX if gearbox is None else Path(gearbox)
    rig = load_gearbox(gearbox)
    _say_first_build(platforms)
    libraries = {p: fmi3_library(p) for p in platforms}
    binaries: dict[str, bytes] = {}
    for p, lib in libraries.items():
        ext = runtime_build.TARGETS[p].ext
        for tup in FMI3_PLATFORMS[p]:
            data = macho_slice(lib, _MACHO_CPU[tup]) if tup in _MACHO_CPU else lib.read_bytes()
            binaries[f"binaries/{tup}/{MODEL_IDENTIFIER}.{ext}"] = data
    law = shipped_mesh_law(tables, rig)
    solver = Solver(rig=rig, mesh_law=law)
    guid = fmu_guid(tables, gearbox)
    image = model_image(solver, guid)
    variables = interface_variables(solver)
    md = model_description_fmi3(variables, guid, describe(rig))
    sources = fmi3_sources()
    headers = [runtime_build.fmi_headers() / n for n in ("fmi2Functions.h", "fmi2FunctionTypes.h",
                                                          "fmi2TypesPlatform.h")]  # the glue's hook types
    build_description = build_description_fmi3([p.name for p in sources if p.suffix == ".c"])
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="b2b_fmu_build_") as tmp:
        stage = Path(tmp)
        table = stage / "mesh_table.npz"
        law.save(table)
        gearbox_copy = stage / GEARBOX_RESOURCE
        shutil.copyfile(gearbox, gearbox_copy)
        shipped = {name.split("/")[1]: f"C run time, FMI 3.0 ({name.split('/')[-1]})" for name in binaries}
        info = json.loads(_build_info(tables, law, gearbox, gearbox_copy, rig, shipped, runtime="c", guid=guid))
        info["fmiVersion"] = "3.0"
        _documentation(stage / "documentation", tables, law.name, "c", _gearbox_html(gearbox.name, rig),
                       platforms=platforms, solver=solver)
        doc = (stage / "documentation" / "index.html").read_text(encoding="utf-8")
        doc = doc.replace("FMI 2.0", "FMI 3.0").replace("fmi2SetReal", "fmi3SetFloat64").replace("fmi2", "fmi3")
        for p in platforms:
            for tup in FMI3_PLATFORMS[p]:
                doc = doc.replace(f"binaries/{p}/", f"binaries/{tup}/", 1) if p != "darwin64" else doc
        partial = output.with_name(f".{output.name}.{os.getpid()}.tmp")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md)
            for name, data in binaries.items():
                z.writestr(name, data)
            for src in [*sources, *headers]:
                z.write(src, f"sources/{src.name}")
            z.writestr("sources/buildDescription.xml", build_description)
            z.writestr(f"resources/{MODEL_IMAGE_RESOURCE}", image)
            z.writestr(f"resources/{FMI3_TABLE_RESOURCE}", fmi3_variable_table(fmi3_variables(variables)))
            z.write(gearbox_copy, f"resources/{GEARBOX_RESOURCE}")
            z.write(table, "resources/mesh_table.npz")
            z.writestr("resources/build_info.json", json.dumps(info, indent=2))
            z.writestr("documentation/index.html", doc)
        os.replace(partial, output)
    return output


def interface_table(solver, guid: str, description: str, libraries: dict[str, str]) -> str:
    """resources/b2b_interface.json of the pythonfmu FMU: the variables of ``b2b_planetary.interface.variables``
    (value reference = index: name, causality, unit, start, min, max, description), the units they use, the
    display units, the GUID of the data image and the C run time library per platform (path in resources/)."""
    from b2b_planetary.interface import DISPLAY_UNIT, UNITS
    from b2b_planetary.interface import variables as interface_variables

    variables = interface_variables(solver)
    return json.dumps({
        "guid": guid, "description": description, "libraries": libraries,
        "variables": [[v.name, v.causality, v.unit, v.start, v.lo, v.hi, v.description] for v in variables],
        "units": {u: UNITS[u] for u in sorted({v.unit for v in variables})}, "display_unit": DISPLAY_UNIT,
    }, indent=1)


def _build_python(output: Path, tables: str, gearbox: Path | None) -> Path:
    """The pythonfmu FMU (``--runtime python``): the thin slave on pythonfmu's binaries, the host's C run time
    library and the data image in resources/; see :func:`build`."""
    from pythonfmu.builder import FmuBuilder

    from b2b_planetary import runtime_build
    from b2b_planetary.gearbox_file import load_gearbox
    from b2b_planetary.solver import Solver

    output = _check_output(output)
    gearbox = DEFAULT_GEARBOX if gearbox is None else Path(gearbox)
    rig = load_gearbox(gearbox)
    law = shipped_mesh_law(tables, rig)
    platform = runtime_build.host_platform()
    library = runtime_build.host_library()
    solver = Solver(rig=rig, mesh_law=law)
    guid = fmu_guid(tables, gearbox)
    image = model_image(solver, guid)
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="b2b_fmu_build_") as tmp:
        stage = Path(tmp)
        lib_dir = stage / RUNTIME_RESOURCE / platform
        lib_dir.mkdir(parents=True)
        shutil.copyfile(library, lib_dir / library.name)
        (stage / MODEL_IMAGE_RESOURCE).write_bytes(image)
        interface = stage / INTERFACE_RESOURCE
        interface.write_text(interface_table(solver, guid, describe(rig),
                                             {platform: f"{RUNTIME_RESOURCE}/{platform}/{library.name}"}))
        table = stage / "mesh_table.npz"
        law.save(table)
        gearbox_copy = stage / GEARBOX_RESOURCE
        shutil.copyfile(gearbox, gearbox_copy)
        info = stage / "build_info.json"
        info.write_text(_build_info(tables, law, gearbox, gearbox_copy, rig, {"linux64": "stock", "win64": "stock"},
                                    guid=guid))
        _documentation(stage / "documentation", tables, law.name, "python", _gearbox_html(gearbox.name, rig),
                       platforms=(platform,), solver=solver)
        fmu = Path(FmuBuilder.build_FMU(
            SLAVE_SCRIPT, dest=stage / "fmu" / output.name,  # moved to output once complete
            project_files=[stage / RUNTIME_RESOURCE, stage / MODEL_IMAGE_RESOURCE, interface, table, gearbox_copy,
                           info, DESCRIPTION_MODULE],
            documentation_folder=stage / "documentation", **FMU_OPTIONS))
        partial = output.with_name(f".{output.name}.{os.getpid()}.tmp")
        shutil.copyfile(fmu, partial)
        os.replace(partial, output)
    return output


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Build the BackToBackPlanetary FMI 2.0 Co-Simulation FMU.")
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help=f"FMU file to write (default: {DEFAULT_OUTPUT.relative_to(HERE)}; the SSP system: build_system.py)",
    )
    parser.add_argument(
        "--tables",
        choices=TABLE_CHOICES,
        default=DEFAULT_TABLES,
        help="mesh law shipped in the FMU: 'ltca' = loaded tooth contact analysis tables "
        "(default), 'analytic' = rectangular "
        "stiffness wave (fast to build, for tests)",
    )
    parser.add_argument(
        "--runtime",
        choices=RUNTIME_CHOICES,
        default=DEFAULT_RUNTIME,
        help="'c' = self-contained FMU, the C run time compiled for --platforms (default); 'python' = the "
        "pythonfmu slave on the same C run time (the host must be a CPython process)",
    )
    parser.add_argument(
        "--platforms",
        default=None,
        help="with --runtime c: 'all' (default: a portable FMU, binaries for "
        f"{', '.join(ALL_PLATFORMS)}; darwin64 universal x86_64 + arm64), 'host' (this machine's binary only, "
        "fast) or a comma list of them",
    )
    parser.add_argument(
        "--fmi-version",
        choices=FMI_VERSIONS,
        default="2",
        help="FMI version of the FMU: '2' = FMI 2.0 Co-Simulation (default), '3' = FMI 3.0 Co-Simulation (the "
        "same C run time; the mesh outputs as arrays, intermediate update; --runtime c only)",
    )
    parser.add_argument(
        "--gearbox",
        type=Path,
        default=None,
        help="gearbox description file (TOML) of the rig to build (default: "
        f"{DEFAULT_GEARBOX.relative_to(HERE)}, the paper's; README, 'Your own gearbox')",
    )
    args = parser.parse_args(argv)
    tables = args.tables
    if args.runtime == "python" and args.platforms not in (None, "host"):
        parser.error("--platforms is for --runtime c")
    if args.runtime == "c":
        try:
            parse_platforms(args.platforms)
        except ValueError as exc:
            parser.error(str(exc))
    if args.fmi_version == "3" and args.runtime != "c":
        parser.error("--fmi-version 3 is for the C run time's gearbox FMU (not --runtime python)")
    from b2b_planetary.gearbox_file import GearboxFileError
    from b2b_planetary.runtime_build import RuntimeBuildError

    try:
        output = args.output or (DEFAULT_OUTPUT_FMI3 if args.fmi_version == "3" else DEFAULT_OUTPUT)
        path = build(output, tables, gearbox=args.gearbox, runtime=args.runtime,
                     platforms=args.platforms, fmi_version=args.fmi_version)
    except GearboxFileError as exc:  # one line, no traceback, nothing written
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeBuildError as exc:  # the compiler's output follows the first line
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

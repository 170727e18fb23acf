"""Build ``dist/BackToBackPlanetary.fmu``, the FMI 2.0 Co-Simulation FMU of the rig (pythonfmu).

The FMU's ``resources/`` holds the slave (``fmu_src/backtoback_fmu.py``), a clean copy of the
model package ``fmu_src/b2b_planetary`` and the mesh table as ``mesh_table.npz``; the FMU never
builds tables at run time and never imports the developer's checkout. Usage::

    python build_fmu.py                          # dist/BackToBackPlanetary.fmu, LTCA tables
    python build_fmu.py --tables analytic -o /tmp/B2B.fmu
    python build_fmu.py --gearbox my.toml -o dist/My.fmu   # your own gearbox (README, "Your own gearbox")

Every FMU carries its gearbox description file as ``resources/gearbox.toml`` (the paper's rig,
``gearboxes/hammami-2016.toml``, unless ``--gearbox`` names another); the slave builds its rig from it.
"""

from __future__ import annotations

import argparse
import hashlib
import html
import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
FMU_SRC = HERE / "fmu_src"
SLAVE_SCRIPT = FMU_SRC / "backtoback_fmu.py"
#: Modules the slave loads by path from resources/ (under names unique to their content); the description
#: module is shared with the companion FMUs (build_system.py).
DESCRIPTION_MODULE = FMU_SRC / "b2b_fmu_description.py"
SLAVE_MODULES = (FMU_SRC / "backtoback_fmu_package.py", FMU_SRC / "backtoback_fmu_state.py", DESCRIPTION_MODULE)
PACKAGE = FMU_SRC / "b2b_planetary"
NATIVE_SRC = FMU_SRC / "native" / "fmi2_native.c"
NATIVE_BRIDGE = FMU_SRC / "native" / "fmi2_bridge.py"
MODEL_IDENTIFIER = "BackToBackPlanetary"
#: The bridge's module name inside the FMU: unique per model (modules of FMUs share one interpreter).
BRIDGE_MODULE = "backtoback_fmu_native"
BINARY_CHOICES = ("native", "stock")
DEFAULT_OUTPUT = HERE / "dist" / "BackToBackPlanetary.fmu"
TABLE_CHOICES = ("ltca", "analytic")
DEFAULT_TABLES = "ltca"
#: The paper's rig as a gearbox description file (b2b_planetary.gearbox_file); == DEFAULT_RIG.
DEFAULT_GEARBOX = HERE / "gearboxes" / "hammami-2016.toml"
#: Its name inside the FMU's resources/ (the slave reads it there).
GEARBOX_RESOURCE = "gearbox.toml"

# Capabilities the slave implements (pythonfmu writes them into <CoSimulation>).
FMU_OPTIONS = {
    "needsExecutionTool": True,  # stock binary: the host process must provide a Python interpreter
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


def _documentation(doc: Path, tables: str, table_name: str, binary: str = "native", gearbox: str = "",
                   dof: int = 12) -> None:
    """documentation/index.html: what the host needs and how to use the FMU (``gearbox``: its HTML section)."""
    if binary == "native":
        binary_text = (
            "the project's own native FMI layer. Inside a Python process (FMPy, libcosimpy) it uses that "
            "interpreter; in any other process (a C or C++ master) it loads the shared libpython named in "
            "resources/fmi2native.txt and starts it (never finalized). Calls from any thread work."
        )
        errors_text = (
            "Bad inputs or parameters (NaN/inf, outside min/max: the arm-torque range is what the shipped mesh "
            "tables cover), h <= 0, a step from another time, a corrupt serialized state: fmi2Error naming the "
            "variable, its value and the allowed range; the error latches (every later call answers fmi2Error "
            "until fmi2Reset or fmi2SetFMUstate). A diverging solution: fmi2Discard naming time and coordinate, "
            "not latched (the state is the one at the step's start). Arm torques above the ISO 6336 limit of the "
            "gears (1100 N.m) give one warning. Errors and warnings always reach the logger."
        )
    else:
        binary_text = (
            "PythonFMU 0.7.0's export library: it runs the model in the host's Python interpreter, so the "
            "importing tool must be a CPython process (FMPy, libcosimpy); it is not linked against libpython."
        )
        errors_text = (
            "PythonFMU cannot return fmi2Error: bad inputs are logged with status fmi2Error and latched, and "
            "fmi2DoStep then returns fmi2Discard until fmi2Reset. Messages reach the master only with "
            "loggingOn."
        )
    text = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>BackToBackPlanetary FMU</title></head><body>
<h1>BackToBackPlanetary &mdash; FMI 2.0 Co-Simulation</h1>
<p>Back-to-back planetary gearbox with power recirculation (Hammami et al.): {dof}-DOF torsional
lumped-parameter model, load-dependent mesh stiffness ({html.escape(table_name)}), Rayleigh
damping, implicit Newmark integration with a fixed internal step.</p>
<h2>Host requirements</h2>
<ul>
<li>Binary: {html.escape(binary_text)}</li>
<li>A CPython {html.escape(sys.version.split()[0])} installation with numpy &ge; 2.4, scipy &ge; 1.17, numba &ge; 0.68
(the tested versions). The model package itself is shipped in <code>resources/b2b_planetary</code>; an installed
<code>b2b_planetary</code> is never used.</li>
<li>On first use the shipped package is copied once to a per-user cache directory keyed by its
content hash (<code>$XDG_CACHE_HOME/b2b_planetary_fmu</code>, default
<code>~/.cache/b2b_planetary_fmu</code>; override with the environment variable
<code>B2B_PLANETARY_FMU_CACHE</code>) so that numba's compiled-code cache is reused by every later
process. The first process compiles for some seconds; later ones load the cache.</li>
</ul>
<h2>Interface</h2>
<ul>
<li>Inputs: <code>motor_speed</code> (rad/s, shown in rpm; start 1500 rpm) and <code>arm_torque</code>
(N.m, start 100). A value set before <code>fmi2DoStep(t, h)</code> is reached at <code>t + h</code> by
a linear ramp from the previous value (first-order hold with one-step lag).</li>
<li>Outputs (no direct feedthrough; they change only in doStep): <code>test_ring_accel</code>,
<code>reaction_ring_accel</code> (m/s2), <code>carrier_speed</code> (rad/s), <code>motor_torque</code>,
mesh forces, mesh stiffnesses and transmission errors of the 12 meshes.</li>
<li>Parameters: internal step, the two Rayleigh constants, sensor angle, window width and
effective mass.</li>
<li>Any communication step h &gt; 0; FMU state get/set and serialisation (whole solver state,
bit-exact); <code>fmi2Reset</code>; several instances per process.</li>
</ul>
<h2>Errors</h2>
<p>{html.escape(errors_text)}</p>
{gearbox}<p>Build: tables <code>{html.escape(tables)}</code>.</p>
</body></html>
"""
    doc.mkdir(parents=True, exist_ok=True)
    (doc / "index.html").write_text(text, encoding="utf-8")


def c_compiler() -> str | None:
    """The machine's C compiler ($CC, cc, gcc, clang), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def compile_native(out: Path, cc: str) -> Path:
    """Compile the native FMI layer into ``out`` (a shared library exporting the fmi2 functions)."""
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"  # the FMI 2.0 standard headers, as FMPy ships them
    cmd = [cc, "-O2", "-std=gnu11", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra",
           "-Wno-unused-parameter", f"-I{headers}", str(NATIVE_SRC), "-o", str(out), "-ldl", "-lpthread", "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the native FMI layer failed ({' '.join(cmd)}):\n{proc.stderr}")
    return out


def _libpython() -> str | None:
    """The shared libpython of this interpreter (what a host without Python loads), if it has one."""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL"), sys.base_prefix + "/lib"):
        if name and folder and (Path(folder) / name).is_file() and ".so" in name:
            return str(Path(folder) / name)
    return None


def _native_config(bridge: str = BRIDGE_MODULE, slave_module: str = SLAVE_SCRIPT.stem) -> str:
    """resources/fmi2native.txt: what the native layer needs to find and start Python (the bridge's and the
    slave's module names: the gearbox's unless given, e.g. for the companion FMUs of build_system.py)."""
    lines = [f"bridge={bridge}", "slave_module=" + slave_module, f"home={sys.base_prefix}"]
    lib = _libpython()
    if lib:
        lines.append(f"libpython={lib}")
    # The build interpreter's package folders (numpy, numba, scipy, pythonfmu), never the checkout.
    folders = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    seen: list[str] = []
    for folder in folders:
        path = Path(folder) if folder else None
        if path and path.is_dir() and not path.resolve().is_relative_to(HERE) and str(path) not in seen:
            seen.append(str(path))
    lines += [f"path={p}" for p in seen]
    return "\n".join(lines) + "\n"


def _replace_binary(fmu: Path, library: Path, model_identifier: str = MODEL_IDENTIFIER) -> None:
    """Put ``library`` in the FMU as its linux64 binary (in place of pythonfmu's export library)."""
    arcname = f"binaries/linux64/{model_identifier}.so"
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if item.filename != arcname:
                dst.writestr(item, src.read(item.filename))
        dst.write(library, arcname)
    os.replace(tmp, fmu)


def _set_needs_execution_tool(fmu: Path, value: bool) -> None:
    """Rewrite needsExecutionTool in the modelDescription (pythonfmu writes the option as given)."""
    tmp = fmu.with_suffix(".fmu.tmp")
    old, new = f'needsExecutionTool="{str(not value).lower()}"', f'needsExecutionTool="{str(value).lower()}"'
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.decode().replace(old, new).encode()
            dst.writestr(item, data)
    os.replace(tmp, fmu)


def _build_info(tables: str, law, gearbox: Path, gearbox_copy: Path, rig, binary: str) -> str:
    """resources/build_info.json: how the FMU was built (tables, sources, gearbox, binary, Python)."""
    from dataclasses import asdict

    return json.dumps(
        {
            "model": "BackToBackPlanetary",
            "tables": tables,
            "mesh_law": law.name,
            "sources_sha256": sources_digest(),
            "gearbox": {"file": gearbox.name, "sha256": gearbox_digest(gearbox_copy),  # the bytes shipped
                        "rig": asdict(rig)},
            "git_commit": _git_commit(),
            "binary": {"linux64": binary},
            "python": {"version": sys.version.split()[0], "libpython": _libpython(), "home": sys.base_prefix},
        },
        indent=2,
    )


def _stage_resources(stage: Path, tables: str, law, gearbox: Path, rig, binary: str) -> list[Path]:
    """Write into ``stage`` what the FMU's resources/ holds besides the slave script (a clean copy of the model
    package, the mesh table, the gearbox file, build_info.json) and its documentation; return the resources."""
    # A clean copy: no __pycache__ or numba cache files from the developer's runs.
    pkg = stage / "b2b_planetary"
    shutil.copytree(PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    table = stage / "mesh_table.npz"
    law.save(table)
    gearbox_copy = stage / GEARBOX_RESOURCE
    shutil.copyfile(gearbox, gearbox_copy)
    info = stage / "build_info.json"
    info.write_text(_build_info(tables, law, gearbox, gearbox_copy, rig, binary))
    _documentation(stage / "documentation", tables, law.name, binary, _gearbox_html(gearbox.name, rig),
                   dof=2 * (3 + rig.n_planets))
    return [pkg, table, gearbox_copy, info, *SLAVE_MODULES]


def build(output: Path = DEFAULT_OUTPUT, tables: str = DEFAULT_TABLES, binary: str = "native",
          gearbox: Path | None = None) -> Path:
    """Build the FMU at ``output`` with the ``tables`` mesh law ("ltca" or "analytic") and the
    ``binary`` FMI layer ("native": the project's own, compiled here; "stock": pythonfmu's export
    library, also taken when no C compiler exists) for the rig of the ``gearbox`` description file
    (default :data:`DEFAULT_GEARBOX`); return its path. A wrong gearbox file raises
    ``b2b_planetary.GearboxFileError`` (one line) before anything is written; the FMU appears at
    ``output`` only when complete."""
    from pythonfmu.builder import FmuBuilder

    from b2b_planetary.gearbox_file import load_gearbox

    output = Path(output).resolve()
    if output.suffix != ".fmu":
        raise ValueError(f"output must be a .fmu file name, got {output}")
    if binary not in BINARY_CHOICES:
        raise ValueError(f"binary must be one of {BINARY_CHOICES}, got {binary!r}")
    gearbox = DEFAULT_GEARBOX if gearbox is None else Path(gearbox)
    rig = load_gearbox(gearbox)
    law = shipped_mesh_law(tables, rig)
    output.parent.mkdir(parents=True, exist_ok=True)
    cc = c_compiler() if binary == "native" else None
    if binary == "native" and cc is None:
        print("note: no C compiler found (CC, cc, gcc, clang): building with pythonfmu's stock binary "
              "(Python hosts only)", file=sys.stderr)
        binary = "stock"
    with tempfile.TemporaryDirectory(prefix="b2b_fmu_build_") as tmp:
        stage = Path(tmp)
        extra: list[Path] = []
        library = None
        if binary == "native":
            library = compile_native(stage / f"{MODEL_IDENTIFIER}.so", cc)
            bridge = stage / f"{BRIDGE_MODULE}.py"
            shutil.copyfile(NATIVE_BRIDGE, bridge)
            config = stage / "fmi2native.txt"
            config.write_text(_native_config())
            extra = [bridge, config]
        resources = _stage_resources(stage, tables, law, gearbox, rig, binary)
        fmu = Path(
            FmuBuilder.build_FMU(
                SLAVE_SCRIPT,
                dest=stage / "fmu" / output.name,  # moved to output once complete
                project_files=[*resources, *extra],
                documentation_folder=stage / "documentation",
                **FMU_OPTIONS,
            )
        )
        if library is not None:
            _replace_binary(fmu, library)
            _set_needs_execution_tool(fmu, False)  # it loads Python itself when the host has none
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
        help=f"FMU file to write (default: {DEFAULT_OUTPUT.relative_to(HERE)}; with --system the .ssp archive, "
        "default systems/rig.ssp)",
    )
    parser.add_argument(
        "--system",
        action="store_true",
        help="build the system of FMUs instead: the gearbox, the companion motor and arm-load FMUs and their "
        "SSP archive (build_system.py)",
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
        "--binary",
        choices=BINARY_CHOICES,
        default="native",
        help="FMI layer for linux64: 'native' = the project's own C layer, compiled here (loads in any "
        "master; default), 'stock' = pythonfmu's export library (Python masters only)",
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
    if args.system:
        from build_system import DEFAULT_SSP, build_system

        try:
            print(build_system(args.output or DEFAULT_SSP, tables=tables))
        except ValueError as exc:
            parser.error(str(exc))
        return 0
    from b2b_planetary.gearbox_file import GearboxFileError

    try:
        path = build(args.output or DEFAULT_OUTPUT, tables, args.binary, gearbox=args.gearbox)
    except GearboxFileError as exc:  # one line, no traceback, nothing written
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

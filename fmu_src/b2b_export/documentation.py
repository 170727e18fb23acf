"""The FMU's documentation (``documentation/index.html``): what the host needs, the interface, the errors, the
gearbox's data sheet, for the self-contained FMU (FMI 2.0 and 3.0) and the pythonfmu one.

Layer: the exporter (``b2b_export``); uses the model library ``b2b_planetary`` (the interface table, the gearbox
data sheet, the run time's targets); never the harness.
"""

from __future__ import annotations

import html
from pathlib import Path

from .description import describe
from .layout import GEARBOX_RESOURCE, MODEL_IDENTIFIER, MODEL_IMAGE_RESOURCE, RUNTIME_RESOURCE


def _interface_html(solver) -> str:
    """The documentation's interface items: the inputs and the outputs the FMU declares (not the paper's only)."""
    from b2b_planetary.solvers.interface import variables as interface_variables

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


def gearbox_html(name: str, rig) -> str:
    """The gearbox section of the documentation: the data sheet of ``rig`` (file units) as a table."""
    from b2b_planetary.gearbox.gearbox_file import data_sheet

    rows = "\n".join(f"<tr><td><code>{html.escape(k)}</code></td><td>{html.escape(v)}</td><td>{html.escape(u)}</td>"
                     f"<td>{html.escape(w)}</td></tr>" for k, v, u, w in data_sheet(rig))
    return (f"<h2>Gearbox</h2>\n<p>Built from the gearbox description <code>{html.escape(name)}</code>, shipped as "
            f"<code>resources/{GEARBOX_RESOURCE}</code> (the rig the model runs).</p>\n"
            f"<table>\n<tr><th>key</th><th>value</th><th>unit</th><th>meaning</th></tr>\n{rows}\n</table>\n")


def documentation(doc: Path, tables: str, table_name: str, binary: str = "python", gearbox: str = "",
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
    from b2b_planetary.runtime.runtime_build import TARGETS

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


def fmi3_documentation(doc: str, platforms: tuple[str, ...]) -> str:
    """The FMI 2.0 documentation ``doc`` of the self-contained FMU made the FMI 3.0 FMU's (its names, its calls,
    its binaries' folders)."""
    from .platforms import FMI3_PLATFORMS

    doc = doc.replace("FMI 2.0", "FMI 3.0").replace("fmi2SetReal", "fmi3SetFloat64").replace("fmi2", "fmi3")
    for p in platforms:
        for tup in FMI3_PLATFORMS[p]:
            doc = doc.replace(f"binaries/{p}/", f"binaries/{tup}/", 1) if p != "darwin64" else doc
    return doc


def write_documentation(stage: Path, model, runtime: str, platforms: tuple[str, ...]) -> Path:
    """documentation/index.html of ``model`` (:class:`b2b_export.archive.Model`) for ``runtime`` ("c" or
    "python") into ``stage``; its path."""
    documentation(stage / "documentation", model.tables, model.law.name, runtime,
                  gearbox_html(model.gearbox.name, model.rig), platforms=platforms, solver=model.solver)
    return stage / "documentation" / "index.html"

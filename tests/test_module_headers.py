"""Every module of the project's code opens by saying what layer it is in and what it uses (issue 28): the library
(``b2b_planetary``), the exporter (``b2b_export``), the harness, the command lines (``build_fmu.py``,
``build_system.py``), the FMUs' model-description helper, the benchmarks and the C run time's ``.c`` and ``.h``
files.

A Python module's "Layer" paragraph is in its docstring, a C file's in its opening comment (a paragraph: from the
line that starts with "Layer" to the next blank line). It names the same layer as the layer tables of
``tests/test_imports.py``: a library module its subpackage (:data:`LAYERS`; a subpackage's ``__init__`` says
"Layer N of the 9"), a harness module its layer in :data:`HARNESS_LAYERS` (a job's module, its job too). The
"Uses" of a library or harness module names every library layer, harness layer or job it imports from (call-time
imports too), so the line stays true as imports change."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from fmu_fixtures import ROOT
from test_imports import LAYERS, _modules, harness_layer_of, harness_part, import_graph


def layer_paragraph(text: str) -> str | None:
    """The paragraph of ``text`` that starts with "Layer", its lines joined by spaces (None: there is none)."""
    for para in re.split(r"\n\s*\n", text):
        if para.lstrip().startswith("Layer"):
            return " ".join(line.strip() for line in para.strip().splitlines())
    return None


def python_header(path: Path) -> str | None:
    """The "Layer" paragraph of a Python module's docstring."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")), clean=False)
    return layer_paragraph(doc) if doc else None


def c_header(path: Path) -> str | None:
    """The "Layer" paragraph of a C file's opening comment (the ``/* ... */`` it starts with)."""
    text = path.read_text(encoding="utf-8")
    if not text.startswith("/*"):
        return None
    lines = text[2:text.index("*/")].splitlines()
    return layer_paragraph("\n".join(re.sub(r"^\s*\*( |$)", "", line) for line in lines))


def _uses(header: str) -> str:
    return header.split("Uses:", 1)[1] if "Uses:" in header else ""


def _named(uses: str) -> dict[str, set[str]]:
    """``part (a, b), other (c)`` of a "Uses" text -> {part: {a, b}, other: {c}}."""
    return {m[1]: {x.strip() for x in m[2].split(",")} for m in re.finditer(r"([\w.]+) \(([^)]*)\)", uses)}


def library_problems(module: str, header: str, deps: set[str]) -> list[str]:
    """What is wrong with a library module's "Layer" paragraph (empty: nothing)."""
    parts = module.split(".")
    if len(parts) == 1:
        return [] if header.startswith("Layer: the public API") else ["not 'Layer: the public API'"]
    layer = parts[1]
    if len(parts) == 2:  # a layer's __init__
        m = re.match(r"Layer (\d+) of the (\d+) of b2b_planetary", header)
        ok = m and int(m[2]) == len(LAYERS) and LAYERS[int(m[1]) - 1] == layer
        return [] if ok else [f"not 'Layer {LAYERS.index(layer) + 1} of the {len(LAYERS)} of b2b_planetary'"]
    if not header.startswith(f"Layer: {layer} ("):
        return [f"not 'Layer: {layer} (...)'"]
    used = {d.split(".")[1] for d in deps if d.startswith("b2b_planetary.")}
    return [f"Uses does not name {u}" for u in sorted(used) if not re.search(rf"\b{u}\b", _uses(header))]


def harness_problems(module: str, header: str, deps: set[str]) -> list[str]:
    """What is wrong with a harness module's "Layer" paragraph (empty: nothing)."""
    layer, part = harness_layer_of(module), harness_part(module)
    problems = []
    if not header.startswith(f"Layer: {layer} ("):
        problems.append(f"not 'Layer: {layer} (...)'")
    if layer == "jobs" and f"the {part} job" not in header.split("Uses:")[0]:
        problems.append(f"does not say 'the {part} job'")
    uses = _uses(header)
    named = _named(uses.split(";")[0])
    for d in sorted(x for x in deps if x.startswith("harness")):
        short = "__init__" if harness_layer_of(d) == "jobs" and d.count(".") == 1 else d.rpartition(".")[2]
        if d == "harness":
            short = "the package"
        if short not in named.get(harness_part(d), set()):
            problems.append(f"Uses does not name {harness_part(d)} ({short})")
    lib = {"public API" if d == "b2b_planetary" else d.split(".")[1] for d in deps if d.startswith("b2b_planetary")}
    lib_named = _named(uses).get("b2b_planetary", set())
    problems += [f"Uses does not name b2b_planetary ({x})" for x in sorted(lib - lib_named)]
    problems += [f"Uses does not name {b}" for b in sorted(deps & {"build_fmu", "build_system"})
                 if not re.search(rf"\b{b}\b", uses)]
    return problems


def header_problems() -> list[str]:
    """Every module of the project's code without a true "Layer" paragraph, with what is wrong."""
    graph = import_graph(deferred=True)
    out = []
    for module, path in sorted(_modules().items()):
        header = python_header(path)
        if header is None:
            out.append(f"{module}: no 'Layer' paragraph in its docstring")
        elif module.startswith("b2b_planetary"):
            out += [f"{module}: {p}" for p in library_problems(module, header, graph[module])]
        elif module.startswith("harness"):
            out += [f"{module}: {p}" for p in harness_problems(module, header, graph[module])]
        elif module.startswith("b2b_export"):
            if "exporter" not in header:
                out.append(f"{module}: its 'Layer' paragraph does not say 'exporter'")
        elif not header.startswith("Layer: command line ("):  # build_fmu, build_system
            out.append(f"{module}: not 'Layer: command line (...)'")
    for path in [ROOT / "fmu_src" / "b2b_fmu_description.py", *sorted((ROOT / "benchmarks").rglob("*.py"))]:
        header = python_header(path)
        want = "Layer: benchmark (" if "benchmarks" in path.parts else "Layer: "
        if header is None or not header.startswith(want):
            out.append(f"{path.relative_to(ROOT)}: no '{want}...' paragraph in its docstring")
    for path in sorted(p for p in (ROOT / "fmu_src" / "runtime").rglob("*") if p.suffix in (".c", ".h")):
        header = c_header(path)
        if header is None or "May use:" not in header:
            out.append(f"{path.relative_to(ROOT)}: no 'Layer: ... May use: ...' paragraph in its opening comment")
    return out


def test_every_module_says_its_layer_and_what_it_uses():
    assert header_problems() == []


def test_the_modules_are_all_seen():
    mods = _modules()
    assert len([m for m in mods if m.startswith("b2b_planetary.")]) > 30 and "b2b_export.fmu" in mods
    assert len([m for m in mods if m.startswith("harness")]) > 30 and {"build_fmu", "build_system"} <= set(mods)
    c_files = {p.name for p in (ROOT / "fmu_src" / "runtime").rglob("*") if p.suffix in (".c", ".h")}
    assert len(c_files) > 15 and {"cosim.c", "fmi2_cs.c", "fmi3_cs.c", "b2b_fmu.c", "b2b_newmark.c"} <= c_files


HARNESS_HEADER = ("Layer: jobs (the sweep job). Uses: base (signal), fmu (checks, slave), sweep (spec); "
                  "b2b_planetary (public API, geometry); numpy.")


@pytest.mark.parametrize("deps, problems", [
    ({"harness.signal", "harness.fmu.checks", "harness.sweep.spec", "b2b_planetary", "b2b_planetary.geometry.x"},
     []),
    ({"harness.analysis", "harness.sweep.store"}, ["Uses does not name base (analysis)",
                                                   "Uses does not name sweep (store)"]),
    ({"b2b_planetary.mesh.mesh_law", "build_fmu"}, ["Uses does not name b2b_planetary (mesh)",
                                                    "Uses does not name build_fmu"]),
])
def test_the_harness_check_reads_the_uses(deps, problems):
    assert harness_problems("harness.sweep.point", HARNESS_HEADER, deps) == problems


def test_the_checks_see_a_wrong_layer():
    assert harness_problems("harness.paper.job", HARNESS_HEADER, set()) == ["does not say 'the paper job'"]
    assert harness_problems("harness.fmu.slave", HARNESS_HEADER, set()) == ["not 'Layer: fmu (...)'"]
    assert library_problems("b2b_planetary.mesh.mesh_law", "Layer: models (the models). Uses: rig.", set()) == [
        "not 'Layer: mesh (...)'"]
    assert library_problems("b2b_planetary.mesh.mesh_law", "Layer: mesh (laws). Uses: rig.",
                            {"b2b_planetary.geometry.gear_geometry"}) == ["Uses does not name geometry"]
    assert library_problems("b2b_planetary.mesh", "Layer 2 of the 9 of b2b_planetary", set()) == [
        "not 'Layer 3 of the 9 of b2b_planetary'"]
    assert c_header(ROOT / "fmu_src" / "runtime" / "cosim" / "cosim.c").startswith("Layer: the version-independent")

"""The import graph, read with the standard library's ast: the builders (build_fmu.py, build_system.py) import
nothing from the harness (the harness is their client, like any user's script), build_fmu does not import
build_system (build_system builds around it), no modules import each other in a circle, and the library's
layers and the harness's import one way.

Every import counts, at module level or inside a function (a call-time import is still a dependency: it
only hides a circle from the interpreter); there are no circles, not even through a call-time import. The
library (``b2b_planetary``) is in layers, one subpackage each (:data:`LAYERS`, bottom first, the package's
``__init__`` with the public API above them): a module imports from its own layer and the layers below only.
The harness is in layers too (:data:`HARNESS_LAYERS`, bottom first: base, fmu, jobs, cli), with the same rule,
and a job (``harness.paper``, ``harness.sweep``, ``harness.system``) imports no other job."""

from __future__ import annotations

import ast
from pathlib import Path

from fmu_fixtures import ROOT


def _modules() -> dict[str, Path]:
    mods = {p.stem: p for p in (ROOT / "build_fmu.py", ROOT / "build_system.py")}
    for pkg, base in (("harness", ROOT / "harness"), ("b2b_planetary", ROOT / "fmu_src" / "b2b_planetary"),
                      ("b2b_export", ROOT / "fmu_src" / "b2b_export")):
        for p in base.rglob("*.py"):
            parts = [pkg, *p.relative_to(base).with_suffix("").parts]
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return mods


def import_graph(deferred: bool) -> dict[str, set[str]]:
    """Module -> the project's modules it imports: at module level only, or anywhere (``deferred``)."""
    mods = _modules()

    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text())
        pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
        nodes = ast.walk(tree) if deferred else iter(tree.body)
        deps: set[str] = set()
        for node in nodes:
            if isinstance(node, ast.Import):
                deps |= {r for a in node.names if (r := resolve(a.name))}
            elif isinstance(node, ast.ImportFrom):
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1] if node.level else []
                target = ".".join(base + ([node.module] if node.module else [])) if node.level else node.module
                submodules = {f"{target}.{a.name}" for a in node.names} & mods.keys()
                deps |= submodules  # `from . import x`: the submodule x, not the package's __init__
                if len(submodules) < len(node.names) and (r := resolve(target)) is not None:
                    deps.add(r)  # a name from the module itself
        deps.discard(name)
        graph[name] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_builders_import_nothing_from_the_harness():
    graph = import_graph(deferred=True)
    for builder in ("build_fmu", "build_system"):
        assert not [m for m in graph[builder] if m.startswith("harness")], (builder, sorted(graph[builder]))
    assert "build_system" not in graph["build_fmu"]


#: The library's layers, bottom first: ``b2b_planetary/<layer>/`` (docs/library.md, "Layers").
LAYERS = ("rig", "geometry", "mesh", "models", "modes", "runtime", "solvers", "gearbox", "design")

def layer_of(module: str) -> int:
    """Index of a library module's layer in :data:`LAYERS`; the package itself (its __init__) is above them."""
    parts = module.split(".")
    if parts[0] != "b2b_planetary":
        raise ValueError(f"{module} is not a module of the library")
    return len(LAYERS) if len(parts) == 1 else LAYERS.index(parts[1])


def upward_imports(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """(module, imported module) of every import of the library that goes to a higher layer."""
    return sorted((m, d) for m, deps in graph.items() if m.startswith("b2b_planetary")
                  for d in deps if d.startswith("b2b_planetary") and layer_of(d) > layer_of(m))


#: The harness's layers, bottom first, each with its modules and subpackages (docs/harness.md, "The code, by
#: layer"): ``base``, what the jobs share; ``fmu``, the FMU plumbing (``harness/fmu/``); ``jobs``, one subpackage
#: each, none of which imports another; ``cli``, the command line over them, with the package itself (its
#: docstring is the harness's map; an entry of one name matches that module only, never what is under it).
HARNESS_LAYERS = {
    "base": ("harness.errors", "harness.signal", "harness.plotting", "harness.progress", "harness.scenario",
             "harness.analysis", "harness.results"),
    "fmu": ("harness.fmu",),
    "jobs": ("harness.paper", "harness.sweep", "harness.system"),
    "cli": ("harness.cli", "harness.__main__", "harness"),
}


def harness_layer_of(module: str) -> str:
    """The layer of a harness module in :data:`HARNESS_LAYERS` (ValueError: in none)."""
    for layer, entries in HARNESS_LAYERS.items():
        for entry in entries:
            if module == entry or ("." in entry and module.startswith(entry + ".")):
                return layer
    raise ValueError(f"{module} is in no layer of HARNESS_LAYERS")


def harness_part(module: str) -> str:
    """What a harness module belongs to: its job (``paper``, ``sweep``, ``system``) in the jobs layer, else its
    layer."""
    layer = harness_layer_of(module)
    return module.split(".")[1] if layer == "jobs" else layer


def upward_harness_imports(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """(module, imported module) of every import of the harness that goes to a higher layer, or from one job
    to another."""
    order = list(HARNESS_LAYERS)
    bad = []
    for m, deps in graph.items():
        if not m.startswith("harness"):
            continue
        for d in deps:
            if not d.startswith("harness"):
                continue
            up = order.index(harness_layer_of(d)) > order.index(harness_layer_of(m))
            across = harness_layer_of(m) == harness_layer_of(d) == "jobs" and harness_part(m) != harness_part(d)
            if up or across:
                bad.append((m, d))
    return sorted(bad)


def test_every_harness_module_is_in_a_layer():
    mods = [m for m in _modules() if m.startswith("harness")]
    outside = []
    for m in mods:
        try:
            harness_layer_of(m)
        except ValueError:
            outside.append(m)
    assert outside == [], f"harness modules in no layer: {outside} (HARNESS_LAYERS, or move them into one)"
    entries = [e for es in HARNESS_LAYERS.values() for e in es]
    assert sorted(set(entries)) == sorted(entries) and set(entries) <= set(mods)  # each entry once, and real


def test_harness_imports_go_down_the_layers():
    """Every import of a harness module, call-time ones too, goes to its own layer or a lower one, and a job
    imports no other job; nothing below the harness (the library, the exporter, the builders) imports it."""
    graph = import_graph(deferred=True)
    files = list((ROOT / "harness").rglob("*.py"))
    assert len([m for m in graph if m.startswith("harness")]) == len(files) > 30  # every module is seen
    assert upward_harness_imports(graph) == []
    below = [m for m in graph if not m.startswith("harness")]
    assert not [(m, d) for m in below for d in graph[m] if d.startswith("harness")]


def test_the_harness_layer_check_sees_an_upward_import():
    graph = {"harness.signal": {"harness.fmu.archive", "harness.errors"},
             "harness.fmu.slave": {"harness.sweep.point", "harness.scenario"},
             "harness.sweep.job": {"harness.paper.values", "harness.sweep.spec", "harness.fmu.runner"},
             "harness.paper.job": {"harness.cli"}, "harness.cli": {"harness.paper.job"},
             "harness.errors": {"harness"}}
    assert upward_harness_imports(graph) == [
        ("harness.errors", "harness"), ("harness.fmu.slave", "harness.sweep.point"),
        ("harness.paper.job", "harness.cli"), ("harness.signal", "harness.fmu.archive"),
        ("harness.sweep.job", "harness.paper.values")]
    assert harness_layer_of("harness.fmu") == "fmu" and harness_part("harness.system.job") == "system"
    for stray in ("harness.new_module", "harness.fmux.archive"):
        try:
            harness_layer_of(stray)
        except ValueError:
            continue
        raise AssertionError(f"{stray} has a layer")


def test_the_exporter_sits_between_the_model_library_and_the_builders():
    """b2b_export uses the model library, never the harness or the command lines over it; the model library never
    uses the exporter; the pythonfmu slave shipped in the FMU uses nothing of the project."""
    graph = import_graph(deferred=True)
    exporter = [m for m in graph if m.startswith("b2b_export")]
    assert "b2b_export.fmu" in exporter and "b2b_export.backtoback_fmu" in exporter
    for name in exporter:
        bad = [m for m in graph[name] if m.startswith("harness") or m in ("build_fmu", "build_system")]
        assert not bad, (name, bad)
    for name in (m for m in graph if m.startswith("b2b_planetary")):
        assert not [m for m in graph[name] if m.startswith("b2b_export")], (name, sorted(graph[name]))
    assert graph["b2b_export.backtoback_fmu"] == set()
    assert "b2b_export.fmu" in graph["build_fmu"] and "b2b_export.system" in graph["build_system"]


def test_no_import_circle_at_module_level():
    assert _cycles(import_graph(deferred=False)) == []


def test_no_import_circle_with_call_time_imports():
    assert _cycles(import_graph(deferred=True)) == []


def test_every_library_module_is_in_a_layer():
    mods = [m for m in _modules() if m.startswith("b2b_planetary")]
    outside = [m for m in mods if m != "b2b_planetary" and m.split(".")[1] not in LAYERS]
    assert outside == [], f"modules in no layer: {outside} (LAYERS, or move them into one)"
    assert {m.split(".")[1] for m in mods if "." in m} == set(LAYERS)  # each layer is a subpackage


def test_library_imports_go_down_the_layers():
    graph = import_graph(deferred=True)
    files = [p for p in (ROOT / "fmu_src" / "b2b_planetary").rglob("*.py") if p.name != "__init__.py"]
    assert len([m for m in graph if m.startswith("b2b_planetary.")]) >= len(files) > 20  # every module is seen
    assert upward_imports(graph) == []


def test_the_layer_check_sees_an_upward_import():
    graph = {"b2b_planetary.mesh.mesh_law": {"b2b_planetary.models.model", "b2b_planetary.rig.parameters"},
             "b2b_planetary.rig.parameters": {"b2b_planetary"}, "b2b_planetary": {"b2b_planetary.design.gear_design"}}
    assert upward_imports(graph) == [("b2b_planetary.mesh.mesh_law", "b2b_planetary.models.model"),
                                     ("b2b_planetary.rig.parameters", "b2b_planetary")]


def test_the_graph_sees_a_circle_when_there_is_one():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c"]]

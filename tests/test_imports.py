"""The import graph, read with the standard library's ast: the builders (build_fmu.py, build_system.py) import
nothing from the harness (the harness is their client, like any user's script), build_fmu does not import
build_system (build_system builds around it), and the modules' top-level imports have no circle.

Imports inside functions that make a module-level circle impossible (``from .gear_geometry import ...`` at call
time) are allowed within one package; they are listed by :func:`import_graph` with ``deferred=True``."""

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


def test_the_graph_sees_a_circle_when_there_is_one():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c"]]

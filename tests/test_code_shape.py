"""The project's code in functions a reader can hold: none over :data:`MAX_LINES` lines, in Python (read with
ast: from the ``def`` line to the last line of the body, docstring included) or in C (from the signature's first
line to the closing brace in column 0). Code that is not the project's (FMI headers, fetched tools) is not in the
repository, so every tracked ``.py`` and ``.c`` file counts."""

from __future__ import annotations

import ast
import re
import subprocess
from pathlib import Path

from fmu_fixtures import ROOT

MAX_LINES = 80

#: A C function definition's first line: a declaration at column 0 (no '=' before its parameter list, so not
#: an initialised variable), e.g. ``static const char *text_at(const B2BData *d, int64_t i) {``.
_C_SIGNATURE = re.compile(r"^(?!typedef\b|#)[A-Za-z_][\w\s\*]*\b\w+\s*\(")


def _tracked(suffix: str) -> list[Path]:
    out = subprocess.run(["git", "ls-files", f"*{suffix}"], cwd=ROOT, capture_output=True, text=True, check=False)
    if out.returncode != 0:  # not a git checkout (an sdist): every file under the root
        return sorted(p for p in ROOT.rglob(f"*{suffix}") if ".git" not in p.parts)
    return [ROOT / line for line in out.stdout.split()]


def python_lengths(path: Path) -> list[tuple[str, int, int]]:
    """(qualified name, first line, length in lines) of every function in the Python file ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                found.append((name, child.lineno, child.end_lineno - child.lineno + 1))
                visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def c_lengths(text: str) -> list[tuple[str, int, int]]:
    """(name, first line, length in lines) of every function defined in the C source ``text``: a signature at
    column 0 whose body opens with ``{`` (on its line or a later one) and closes with ``}`` in column 0."""
    lines = text.splitlines()
    found, i = [], 0
    while i < len(lines):
        line = lines[i]
        if _C_SIGNATURE.match(line) and ";" not in line.split("(")[0]:
            j = i
            while j < len(lines) and "{" not in lines[j] and ";" not in lines[j]:
                j += 1
            if j < len(lines) and "{" in lines[j]:
                k = j if lines[j].rstrip().endswith("}") and lines[j].count("{") == lines[j].count("}") else j + 1
                while k < len(lines) and not lines[k].startswith("}") and k > j:
                    k += 1
                name = re.findall(r"(\w+)\s*\(", line)[0] if re.findall(r"(\w+)\s*\(", line) else line
                found.append((name, i + 1, k - i + 1))
                i = k + 1
                continue
        i += 1
    return found


def test_the_c_scanner_finds_functions_and_their_lengths():
    src = ("static int a(int x) {\n    return x;\n}\n\nvoid b(void)\n{\n" + "    x();\n" * 5 + "}\nint c(void);\n"
           "static const double k[2] = {1.0, 2.0};\nstatic const char *d(const char *s,\n"
           "                     int n) {\n    return s + n;\n}\n")
    assert c_lengths(src) == [("a", 1, 3), ("b", 5, 8), ("d", 15, 4)]


def test_no_python_function_is_over_80_lines():
    long = [f"{p.relative_to(ROOT)}:{line} {name} ({n} lines)" for p in _tracked(".py")
            for name, line, n in python_lengths(p) if n > MAX_LINES]
    assert not long, "functions over 80 lines:\n" + "\n".join(long)


def test_no_c_function_is_over_80_lines():
    long = [f"{p.relative_to(ROOT)}:{line} {name} ({n} lines)" for p in _tracked(".c")
            for name, line, n in c_lengths(p.read_text()) if n > MAX_LINES]
    assert not long, "functions over 80 lines:\n" + "\n".join(long)


def test_the_checks_see_a_long_function(tmp_path):
    body = "\n".join(f"    x = {i}" for i in range(MAX_LINES))
    py = tmp_path / "long.py"
    py.write_text(f"def f():\n{body}\n    return x\n")
    assert python_lengths(py) == [("f", 1, MAX_LINES + 2)]
    c_body = "\n".join(f"    x += {i};" for i in range(MAX_LINES))
    assert c_lengths(f"int f(int x) {{\n{c_body}\n    return x;\n}}\n") == [("f", 1, MAX_LINES + 3)]

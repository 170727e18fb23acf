"""Loading the model package shipped in a gearbox FMU's ``resources/`` (``b2b_planetary``) under a private
module name, through a per-user cache that lets numba reuse its compiled code, and the shipped mesh table.

Part of the gearbox slave (``backtoback_fmu.py``), which runs this file by path (``runpy.run_path``), never
importing it by name: FMUs of other builds in the same process never share it.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import shutil
import sys
import tempfile
import threading
import uuid
from pathlib import Path
from types import ModuleType
from typing import Any

PACKAGE_DIR = "b2b_planetary"
#: Environment variable that overrides the directory of the installed model package + numba cache.
CACHE_ENV = "B2B_PLANETARY_FMU_CACHE"

_LOAD_LOCK = threading.Lock()
_MESH_LAWS: dict[tuple[str, str], Any] = {}


def _tree_digest(root: Path) -> str:
    """sha256 over the relative paths and contents of the package's source files."""
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _cache_roots() -> list[Path]:
    """Candidate cache directories, best first (user cache, then the temp dir)."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return [Path(env)]
    if os.name == "nt":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    user = os.environ.get("USER") or os.environ.get("USERNAME") or "user"
    return [base / "b2b_planetary_fmu", Path(tempfile.gettempdir()) / f"b2b_planetary_fmu-{user}"]


def _install(src: Path, digest: str, root: Path) -> Path:
    """Copy the package once to ``root/<digest>/b2b_planetary`` (atomic rename); return it.

    A stable path with stable file stamps is what numba's ``cache=True`` needs to hit its cache
    in a later process: the FMU itself is extracted to a fresh temp dir on every load.
    """
    target = root / digest[:24]
    pkg = target / PACKAGE_DIR

    def valid() -> bool:
        marker = target / ".complete"
        try:
            return marker.read_text() == digest and _tree_digest(pkg) == digest
        except OSError:
            return False

    if valid():
        return pkg
    root.mkdir(parents=True, exist_ok=True)
    tmp = root / f".{digest[:24]}.{os.getpid()}.{uuid.uuid4().hex[:8]}"
    shutil.copytree(src, tmp / PACKAGE_DIR, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    (tmp / ".complete").write_text(digest)
    if target.exists() and not valid():  # a damaged copy (never a live one: those are complete)
        shutil.rmtree(target, ignore_errors=True)
    try:
        os.replace(tmp, target)  # atomic; fails if another process installed it meanwhile
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
    if not valid():
        raise OSError(f"could not install the model package into {target}")
    return pkg


def load_model_package(resources: Path) -> tuple[ModuleType, str, str]:
    """Import the ``b2b_planetary`` copy shipped in ``resources`` under a private name.

    Returns (package module, content digest, where it was imported from). The host's own
    ``b2b_planetary`` (e.g. an editable install) is never used: the private name keeps the two
    apart, and the package's relative imports resolve inside the private copy.
    """
    src = resources / PACKAGE_DIR
    if not (src / "__init__.py").is_file():
        raise FileNotFoundError(f"model package missing from the FMU resources: {src}")
    digest = _tree_digest(src)
    name = f"_b2b_planetary_fmu_{digest[:16]}"
    with _LOAD_LOCK:
        if name in sys.modules:
            mod = sys.modules[name]
            return mod, digest, str(Path(mod.__file__).parent)
        pkg = None
        for root in _cache_roots():
            try:
                pkg = _install(src, digest, root)
                break
            except OSError:
                continue
        if pkg is None:  # no writable cache: run from the extracted FMU (numba recompiles)
            pkg = src
        spec = importlib.util.spec_from_file_location(name, pkg / "__init__.py", submodule_search_locations=[str(pkg)])
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        try:
            spec.loader.exec_module(mod)
            for sub in ("rig.parameters", "mesh.mesh_law", "solvers.solver", "solvers.interface", "runtime.fmu_state"):
                importlib.import_module(f"{name}.{sub}")
        except BaseException:
            for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
                del sys.modules[key]
            raise
        return mod, digest, str(pkg)


def mesh_law(lib: ModuleType, digest: str, path: Path) -> Any:
    """The shipped mesh table, loaded once per process and package (it is never mutated)."""
    key = (digest, str(path))
    with _LOAD_LOCK:
        if key not in _MESH_LAWS:
            _MESH_LAWS[key] = lib.mesh.mesh_law.TabulatedMeshLaw.load(path)
        return _MESH_LAWS[key]

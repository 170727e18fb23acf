"""The FMU file itself: where it is, what its build recorded, whether it serves a run (by content), building
it, and the mesh table it ships."""

from __future__ import annotations

import json
import tempfile
import time as wallclock
import zipfile
from pathlib import Path

import build_fmu

from .errors import HarnessError

__all__ = ["REPO_ROOT", "DEFAULT_FMU", "fmu_build_info", "stale_reason", "fmu_is_stale", "ensure_fmu",
           "resolve_fmu", "fmu_mesh_law"]

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_FMU = REPO_ROOT / "dist" / "BackToBackPlanetary.fmu"


def fmu_build_info(fmu: Path) -> dict | None:
    """``resources/build_info.json`` of ``fmu`` (what build_fmu.py recorded), or None when the FMU is
    missing, not a zip archive, or has no readable build info."""
    try:
        with zipfile.ZipFile(fmu) as z:
            info = json.loads(z.read("resources/build_info.json"))
    except (KeyError, OSError, ValueError, zipfile.BadZipFile):
        return None
    return info if isinstance(info, dict) else None


def stale_reason(fmu: Path, tables: str | None = None) -> str | None:
    """Why ``fmu`` does not serve a run with ``tables`` (None: build_fmu's default choice), in one line,
    or None when it does: it must exist and its build_info.json must record that table choice and the
    digest of the sources build_fmu builds from (contents, not file ages)."""
    fmu = Path(fmu)
    if not fmu.exists():
        return f"{fmu} does not exist"
    info = fmu_build_info(fmu)
    if info is None:
        return f"{fmu} has no readable resources/build_info.json"
    wanted = build_fmu.DEFAULT_TABLES if tables is None else tables
    if info.get("tables") != wanted:
        return f"{fmu} was built with tables={info.get('tables')!r}, tables={wanted!r} is asked for"
    if info.get("sources_sha256") != build_fmu.sources_digest():
        return f"{fmu} was built from other sources (build_fmu.py or fmu_src/ changed since)"
    return None


def fmu_is_stale(fmu: Path, tables: str | None = None) -> bool:
    """True when ``fmu`` must be (re)built for a run with ``tables`` (see :func:`stale_reason`)."""
    return stale_reason(fmu, tables) is not None


def ensure_fmu(fmu: Path = DEFAULT_FMU, *, tables: str | None = None, force: bool = False) -> Path:
    """Build ``fmu`` with build_fmu.build unless it serves ``tables`` from the current sources
    (:func:`stale_reason`); say in one line why it is (re)built."""
    fmu = Path(fmu)
    reason = "a rebuild was forced" if force else stale_reason(fmu, tables)
    if reason is None:
        return fmu
    fmu.parent.mkdir(parents=True, exist_ok=True)
    tables = build_fmu.DEFAULT_TABLES if tables is None else tables
    print(f"building {fmu} (tables={tables}): {reason} ...", flush=True)
    start = wallclock.perf_counter()
    try:
        result = build_fmu.build(fmu, tables=tables)
    except SystemExit as exc:  # build_fmu reports some problems by SystemExit(message)
        raise HarnessError(f"building the FMU failed: {exc}") from None
    except Exception as exc:
        raise HarnessError(f"building the FMU failed: {type(exc).__name__}: {exc}") from None
    built = Path(result) if result is not None else fmu
    if not built.exists():
        raise HarnessError(f"build_fmu.build did not produce {built}")
    print(f"built {built} in {wallclock.perf_counter() - start:.0f} s", flush=True)
    return built


def resolve_fmu(fmu: Path | None, *, build: bool = True, tables: str | None = None) -> Path:
    """The FMU a command runs: ``fmu`` (None: :data:`DEFAULT_FMU`), built or rebuilt when it does not serve
    ``tables`` (:func:`ensure_fmu`); with ``build`` False it must exist as it is."""
    path = Path(fmu) if fmu is not None else DEFAULT_FMU
    if build:
        return ensure_fmu(path, tables=tables)
    if not path.exists():
        raise HarnessError(f"no FMU at {path} (and --no-build given)")
    return path


def fmu_mesh_law(fmu: Path, what: str = "the mesh table"):
    """The mesh law ``fmu`` ships (``resources/mesh_table.npz``, a b2b_planetary TabulatedMeshLaw); HarnessError
    (one line, naming ``what`` needs it) when it has none."""
    from b2b_planetary.mesh_law import TabulatedMeshLaw

    try:
        with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(fmu) as z:
            npz = Path(tmp) / "mesh_table.npz"
            npz.write_bytes(z.read("resources/mesh_table.npz"))
            return TabulatedMeshLaw.load(npz)
    except (KeyError, OSError, ValueError, zipfile.BadZipFile) as exc:
        raise HarnessError(f"{fmu}: no readable resources/mesh_table.npz for {what} "
                           f"({type(exc).__name__}: {exc}); use an FMU built by build_fmu.py") from None

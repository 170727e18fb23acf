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
           "resolve_fmu", "fmu_gearbox", "gearbox_fmu_path", "fmu_mesh_law"]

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


def stale_reason(fmu: Path, tables: str | None = None, gearbox: Path | None = None) -> str | None:
    """Why ``fmu`` does not serve a run with ``tables`` (None: build_fmu's default choice) of ``gearbox``
    (None: the paper's file), in one line, or None when it does: it must exist and its build_info.json must
    record that table choice, the digest of the sources build_fmu builds from and the gearbox file's sha256
    (contents, not file ages)."""
    fmu = Path(fmu)
    if not fmu.exists():
        return f"{fmu} does not exist"
    info = fmu_build_info(fmu)
    if info is None:
        return f"{fmu} has no readable resources/build_info.json"
    if info.get("runtime", "python") != build_fmu.DEFAULT_RUNTIME:
        return (f"{fmu} is a {info.get('runtime', 'python')!r} run time FMU, "
                f"the {build_fmu.DEFAULT_RUNTIME!r} one is asked for")
    wanted = build_fmu.DEFAULT_TABLES if tables is None else tables
    if info.get("tables") != wanted:
        return f"{fmu} was built with tables={info.get('tables')!r}, tables={wanted!r} is asked for"
    if info.get("sources_sha256") != build_fmu.sources_digest():
        return f"{fmu} was built from other sources (build_fmu.py or fmu_src/ changed since)"
    wanted_gearbox = Path(build_fmu.DEFAULT_GEARBOX if gearbox is None else gearbox)
    built_for = info.get("gearbox") if isinstance(info.get("gearbox"), dict) else {}
    if built_for.get("sha256") != build_fmu.gearbox_digest(wanted_gearbox):
        return (f"{fmu} was built for gearbox {built_for.get('file', '(none recorded)')!s}, "
                f"{wanted_gearbox.name} (as it is now) is asked for")
    return None


def fmu_is_stale(fmu: Path, tables: str | None = None, gearbox: Path | None = None) -> bool:
    """True when ``fmu`` must be (re)built for a run with ``tables`` and ``gearbox`` (see :func:`stale_reason`)."""
    return stale_reason(fmu, tables, gearbox) is not None


def ensure_fmu(fmu: Path = DEFAULT_FMU, *, tables: str | None = None, force: bool = False,
               gearbox: Path | None = None) -> Path:
    """Build ``fmu`` with build_fmu.build unless it serves ``tables`` and ``gearbox`` (None: the paper's
    file) from the current sources (:func:`stale_reason`); say in one line why it is (re)built."""
    fmu = Path(fmu)
    reason = "a rebuild was forced" if force else stale_reason(fmu, tables, gearbox)
    if reason is None:
        return fmu
    fmu.parent.mkdir(parents=True, exist_ok=True)
    tables = build_fmu.DEFAULT_TABLES if tables is None else tables
    print(f"building {fmu} (tables={tables}): {reason} ...", flush=True)
    start = wallclock.perf_counter()
    try:
        result = build_fmu.build(fmu, tables=tables, gearbox=gearbox)
    except SystemExit as exc:  # build_fmu reports some problems by SystemExit(message)
        raise HarnessError(f"building the FMU failed: {exc}") from None
    except Exception as exc:
        raise HarnessError(f"building the FMU failed: {type(exc).__name__}: {exc}") from None
    built = Path(result) if result is not None else fmu
    if not built.exists():
        raise HarnessError(f"build_fmu.build did not produce {built}")
    print(f"built {built} in {wallclock.perf_counter() - start:.0f} s", flush=True)
    return built


def resolve_fmu(fmu: Path | None, *, build: bool = True, tables: str | None = None,
                gearbox: Path | None = None) -> Path:
    """The FMU a command runs: ``fmu`` (None: :data:`DEFAULT_FMU`), built or rebuilt when it does not serve
    ``tables`` and ``gearbox`` (:func:`ensure_fmu`); with ``build`` False it must exist as it is."""
    path = Path(fmu) if fmu is not None else DEFAULT_FMU
    if build:
        return ensure_fmu(path, tables=tables, gearbox=gearbox)
    if not path.exists():
        raise HarnessError(f"no FMU at {path} (and --no-build given)")
    return path


def fmu_gearbox(fmu: Path) -> tuple[int, int] | None:
    """(ring teeth Z_r, planets per set N) of the gearbox ``fmu`` was built for (its build_info.json), which
    the spectra's carrier orders and sideband rule need; None when it records none (then the paper's)."""
    rig = ((fmu_build_info(fmu) or {}).get("gearbox") or {}).get("rig")
    try:
        return int(rig["teeth_ring"]), len(rig["planet_angles_reaction"])
    except (KeyError, TypeError, ValueError):
        return None


def gearbox_fmu_path(gearbox: Path, default_fmu: Path | None = None) -> Path:
    """Where the harness keeps the FMU of a scenario's ``gearbox`` file: next to the default FMU (or
    ``default_fmu``), named after the file (``my-rig.toml`` -> ``my-rig.fmu``)."""
    return (Path(default_fmu) if default_fmu is not None else DEFAULT_FMU).parent / f"{Path(gearbox).stem}.fmu"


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

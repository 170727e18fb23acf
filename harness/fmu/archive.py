"""The FMU file itself: where it is, what its build recorded, whether it serves a run (by content), building
it, and the mesh table it ships.

Layer: fmu (the FMU plumbing). Uses: base (errors); b2b_planetary (mesh), build_fmu.
"""

from __future__ import annotations

import json
import tempfile
import time as wallclock
import zipfile
from pathlib import Path

import build_fmu

from ..errors import HarnessError

__all__ = ["REPO_ROOT", "DEFAULT_FMU", "DEFAULT_FMU3", "FMI_VERSIONS", "default_fmu", "fmu_build_info",
           "fmu_fmi_version", "stale_reason", "fmu_is_stale", "ensure_fmu", "resolve_fmu", "fmu_gearbox",
           "gearbox_fmu_path", "fmu_mesh_law", "own_gearbox",
           "fmu_fixed_member"]

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_FMU = REPO_ROOT / "dist" / "BackToBackPlanetary.fmu"
#: The FMI 3.0 FMU of the same model (``build_fmu.py --fmi-version 3``), next to the FMI 2.0 one.
DEFAULT_FMU3 = REPO_ROOT / "dist" / "BackToBackPlanetary-fmi3.fmu"
#: The FMI versions the harness drives (``--fmi-version``).
FMI_VERSIONS = (2, 3)


def default_fmu(fmi_version: int = 2) -> Path:
    """The FMU a command runs when none is named: :data:`DEFAULT_FMU` (FMI 2.0) or :data:`DEFAULT_FMU3`."""
    return DEFAULT_FMU3 if int(fmi_version) == 3 else DEFAULT_FMU


def fmu_build_info(fmu: Path) -> dict | None:
    """``resources/build_info.json`` of ``fmu`` (what build_fmu.py recorded), or None when the FMU is
    missing, not a zip archive, or has no readable build info."""
    try:
        with zipfile.ZipFile(fmu) as z:
            info = json.loads(z.read("resources/build_info.json"))
    except (KeyError, OSError, ValueError, zipfile.BadZipFile):
        return None
    return info if isinstance(info, dict) else None


def fmu_fmi_version(info: dict) -> int:
    """The FMI version a build_info.json records: 3 for ``"fmiVersion": "3.0"`` (the FMI 3.0 build), else 2
    (the FMI 2.0 builds record none)."""
    return 3 if str(info.get("fmiVersion", "2.0")).startswith("3") else 2


def stale_reason(fmu: Path, tables: str | None = None, gearbox: Path | None = None,
                 fmi_version: int = 2) -> str | None:
    """Why ``fmu`` does not serve a run with ``tables`` (None: build_fmu's default choice) of ``gearbox``
    (None: the paper's file) through FMI ``fmi_version`` (2 or 3), in one line, or None when it does: it must
    exist and its build_info.json must record that FMI version, that table choice, the digest of the sources
    build_fmu builds from and the gearbox file's sha256 (contents, not file ages)."""
    fmu = Path(fmu)
    if not fmu.exists():
        return f"{fmu} does not exist"
    info = fmu_build_info(fmu)
    if info is None:
        return f"{fmu} has no readable resources/build_info.json"
    if fmu_fmi_version(info) != int(fmi_version):
        return f"{fmu} is an FMI {fmu_fmi_version(info)}.0 FMU, FMI {int(fmi_version)}.0 is asked for"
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


def fmu_is_stale(fmu: Path, tables: str | None = None, gearbox: Path | None = None, fmi_version: int = 2) -> bool:
    """True when ``fmu`` must be (re)built for a run with ``tables`` and ``gearbox`` through FMI ``fmi_version``
    (see :func:`stale_reason`)."""
    return stale_reason(fmu, tables, gearbox, fmi_version) is not None


def ensure_fmu(fmu: Path | None = None, *, tables: str | None = None, force: bool = False,
               gearbox: Path | None = None, fmi_version: int = 2) -> Path:
    """Build ``fmu`` (None: :func:`default_fmu` of ``fmi_version``) with build_fmu.build, as an FMI
    ``fmi_version`` (2 or 3) FMU with the host's binary (``--platforms host``), unless it serves ``tables`` and
    ``gearbox`` (None: the paper's file) from the current sources (:func:`stale_reason`); say in one line why it
    is (re)built."""
    if int(fmi_version) not in FMI_VERSIONS:
        raise HarnessError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    fmu = Path(fmu) if fmu is not None else default_fmu(fmi_version)
    reason = "a rebuild was forced" if force else stale_reason(fmu, tables, gearbox, fmi_version)
    if reason is None:
        return fmu
    fmu.parent.mkdir(parents=True, exist_ok=True)
    tables = build_fmu.DEFAULT_TABLES if tables is None else tables
    print(f"building {fmu} (FMI {int(fmi_version)}.0, tables={tables}): {reason} ...", flush=True)
    start = wallclock.perf_counter()
    try:
        # The host's binary only: a run here needs no other, and a cross build's first time takes minutes.
        result = build_fmu.build(fmu, tables=tables, gearbox=gearbox, fmi_version=int(fmi_version), platforms="host")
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
                gearbox: Path | None = None, fmi_version: int = 2) -> Path:
    """The FMU a command runs: ``fmu`` (None: :func:`default_fmu` of ``fmi_version``), built or rebuilt when it
    does not serve ``tables`` and ``gearbox`` through FMI ``fmi_version`` (:func:`ensure_fmu`); with ``build``
    False it must exist as it is, of that FMI version."""
    path = Path(fmu) if fmu is not None else default_fmu(fmi_version)
    if build:
        if fmu is not None and gearbox is None:  # a named FMU is rebuilt for its own gearbox, never the paper's
            own = own_gearbox(path)
            if own is not None:
                try:
                    return ensure_fmu(path, tables=tables, gearbox=own, fmi_version=fmi_version)
                finally:
                    own.unlink(missing_ok=True)
                    own.parent.rmdir()
        return ensure_fmu(path, tables=tables, gearbox=gearbox, fmi_version=fmi_version)
    if not path.exists():
        raise HarnessError(f"no FMU at {path} (and --no-build given)")
    info = fmu_build_info(path)
    if info is not None and fmu_fmi_version(info) != int(fmi_version):
        raise HarnessError(f"{path} is an FMI {fmu_fmi_version(info)}.0 FMU, --fmi-version {int(fmi_version)} "
                           "given (and --no-build)")
    return path


def own_gearbox(fmu: Path) -> Path | None:
    """The gearbox file ``fmu`` ships (resources/gearbox.toml), copied under its recorded name into a new
    temporary folder (the caller removes both), when it was built for another gearbox than the paper's; None
    when it was built for the paper's, records none or is missing. A rebuild from it keeps the FMU's gearbox."""
    info = fmu_build_info(fmu) or {}
    built_for = info.get("gearbox") if isinstance(info.get("gearbox"), dict) else {}
    if not built_for.get("sha256") or built_for["sha256"] == build_fmu.gearbox_digest():
        return None
    try:
        with zipfile.ZipFile(fmu) as z:
            data = z.read(f"resources/{build_fmu.GEARBOX_RESOURCE}")
    except (KeyError, OSError, zipfile.BadZipFile):
        return None
    folder = Path(tempfile.mkdtemp(prefix="b2b_gearbox_"))
    target = folder / Path(str(built_for.get("file") or build_fmu.GEARBOX_RESOURCE)).name
    target.write_bytes(data)
    return target


def fmu_fixed_member(fmu: Path) -> str:
    """The member the gearbox ``fmu`` was built for holds still: "ring" for the back-to-back rig (its test ring)
    and a stage with a fixed ring, else the stage's fixed member (its build_info.json; "ring" when it records
    none)."""
    rig = ((fmu_build_info(fmu) or {}).get("gearbox") or {}).get("rig") or {}
    return str(rig.get("stage_fixed", "ring")) if rig.get("layout") == "single-stage" else "ring"


def fmu_gearbox(fmu: Path) -> tuple[int, int] | None:
    """(ring teeth Z_r, planets per set N) of the gearbox ``fmu`` was built for (its build_info.json), which
    the spectra's carrier orders and sideband rule need; None when it records none (then the paper's)."""
    rig = ((fmu_build_info(fmu) or {}).get("gearbox") or {}).get("rig")
    try:
        return int(rig["teeth_ring"]), len(rig["planet_angles_reaction"])
    except (KeyError, TypeError, ValueError):
        return None


def gearbox_fmu_path(gearbox: Path, default_fmu: Path | None = None, fmi_version: int = 2) -> Path:
    """Where the harness keeps the FMU of a scenario's ``gearbox`` file: next to the default FMU (or
    ``default_fmu``), named after the file (``my-rig.toml`` -> ``my-rig.fmu``; FMI 3.0: ``my-rig-fmi3.fmu``)."""
    suffix = "-fmi3" if int(fmi_version) == 3 else ""
    return (Path(default_fmu) if default_fmu is not None else DEFAULT_FMU).parent / f"{Path(gearbox).stem}{suffix}.fmu"


def fmu_mesh_law(fmu: Path, what: str = "the mesh table"):
    """The mesh law ``fmu`` ships (``resources/mesh_table.npz``, a b2b_planetary TabulatedMeshLaw); HarnessError
    (one line, naming ``what`` needs it) when it has none."""
    from b2b_planetary.mesh.mesh_law import TabulatedMeshLaw

    try:
        with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(fmu) as z:
            npz = Path(tmp) / "mesh_table.npz"
            npz.write_bytes(z.read("resources/mesh_table.npz"))
            return TabulatedMeshLaw.load(npz)
    except (KeyError, OSError, ValueError, zipfile.BadZipFile) as exc:
        raise HarnessError(f"{fmu}: no readable resources/mesh_table.npz for {what} "
                           f"({type(exc).__name__}: {exc}); use an FMU built by build_fmu.py") from None

"""The system archive (``systems/rig.ssp``): whether it serves a run, by content, and building it with
build_system.py when it does not.

Layer: jobs (the system job). Uses: base (errors), fmu (archive); build_fmu, build_system.
"""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

from ..errors import HarnessError
from ..fmu.archive import REPO_ROOT, stale_reason

__all__ = ["DEFAULT_SSP", "system_stale_reason", "ensure_system"]

DEFAULT_SSP = REPO_ROOT / "systems" / "rig.ssp"


def system_stale_reason(ssp: Path, tables: str | None = None) -> str | None:
    """Why ``ssp`` does not serve a run with gearbox ``tables`` (None: build_fmu's default), in one line, or
    None when it does, by content: the gearbox FMU inside must serve ``tables`` from the current sources
    (its build_info.json, :func:`harness.fmu.archive.stale_reason`; the digest covers build_fmu.py and all of
    fmu_src/, the exporter and the companions' C glue included), and the archived SystemStructure.ssd must be the one
    build_system makes now from the archived FMUs (connections, parameters, steps)."""
    import build_system as builder

    ssp = Path(ssp)
    if not ssp.exists():
        return f"{ssp} does not exist"
    names = {comp: f"resources/{name}" for comp, (_, name) in builder.COMPONENTS.items()}
    try:
        with zipfile.ZipFile(ssp) as z, tempfile.TemporaryDirectory(prefix="b2b_ssp_") as tmp:
            ssd = z.read("SystemStructure.ssd")
            fmus = {comp: Path(tmp) / Path(name).name for comp, name in names.items()}
            for comp, name in names.items():
                fmus[comp].write_bytes(z.read(name))
            reason = stale_reason(fmus["gearbox"], tables)
            if reason is not None:
                return f"{ssp}: " + reason.replace(str(fmus["gearbox"]), "its gearbox FMU")
            if ssd != builder.system_description(fmus, builder.default_parameters()):
                return f"{ssp}: its SystemStructure.ssd is not the one build_system.py makes now"
    except (KeyError, OSError, zipfile.BadZipFile) as exc:
        return f"{ssp} is not a readable system archive ({type(exc).__name__}: {exc})"
    return None


def ensure_system(ssp: Path = DEFAULT_SSP, *, tables: str | None = None, build: bool = True) -> Path:
    """``ssp``, built by ``build_system.build_system`` unless it serves ``tables`` from the current sources
    (:func:`system_stale_reason`, by content); the line printed says why it is (re)built."""
    ssp = Path(ssp)
    if not build:
        if ssp.exists():
            return ssp
        raise HarnessError(f"no system archive at {ssp} (and --no-build given)")
    reason = system_stale_reason(ssp, tables)
    if reason is None:
        return ssp
    import build_fmu
    import build_system as builder

    tables = build_fmu.DEFAULT_TABLES if tables is None else tables
    print(f"building {ssp} (gearbox tables={tables}): {reason} ...", flush=True)
    try:
        return builder.build_system(ssp, tables=tables)
    except Exception as exc:
        raise HarnessError(f"building the system failed: {type(exc).__name__}: {exc}") from None

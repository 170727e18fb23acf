"""Shared by the system tests: the SSP archive of the rig built once per session (analytic gearbox tables,
the gearbox FMU of the session's ``build_once``)."""

from __future__ import annotations

from pathlib import Path

from fmu_fixtures import build_once

_BUILT: dict[str, Path] = {}


def system_once(tmp_path_factory) -> Path:
    """``rig.ssp`` built with build_system.build_system around the session's analytic gearbox FMU."""
    if "ssp" not in _BUILT:
        from build_system import build_system

        gearbox = build_once(tmp_path_factory, "analytic")
        _BUILT["ssp"] = build_system(tmp_path_factory.mktemp("system") / "rig.ssp", gearbox_fmu=gearbox)
    return _BUILT["ssp"]

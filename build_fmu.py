"""Build ``dist/BackToBackPlanetary.fmu``, the FMI 2.0 Co-Simulation FMU of the rig.

Two run times (``--runtime``):

* ``c`` (default): self-contained. The binaries are the C run time (``fmu_src/runtime``: the model and the
  FMI 2.0 layer) compiled by ``b2b_planetary.runtime.runtime_build`` (Zig's clang) for linux64, win64 and darwin64
  (``--platforms all``, the default: the FMU runs on any of them; darwin64 is a universal x86_64 + arm64 binary)
  or for the host alone (``--platforms host``: fast, what the harness builds for its own runs); the model is
  the data image ``resources/b2b_model.bin`` (``b2b_planetary.runtime.runtime_data``). The FMU needs nothing but
  itself: no Python, no package. Its ``sources/`` holds the run time's C files (flat) for masters that compile
  FMUs from source.
* ``python``: the pythonfmu slave (``fmu_src/b2b_export/backtoback_fmu.py``) on pythonfmu's own binaries: a thin
  forwarder whose every call goes, through ctypes, to the same C run time (its library for the build host, in
  ``resources/runtime/``) on the same data image ``resources/b2b_model.bin``; the variable table is in
  ``resources/b2b_interface.json``. No model package is shipped. The host must be a CPython process.

Usage::

    python build_fmu.py                          # dist/BackToBackPlanetary.fmu, LTCA tables, linux64 + win64 + darwin64
    python build_fmu.py --platforms host         # this machine's binary only (fast)
    python build_fmu.py --tables analytic -o /tmp/B2B.fmu
    python build_fmu.py --gearbox my.toml -o dist/My.fmu   # your own gearbox (README, "Your own gearbox")
    python build_fmu.py --runtime python         # the pythonfmu FMU

Every FMU carries its gearbox description file as ``resources/gearbox.toml`` (the paper's rig,
``gearboxes/hammami-2016.toml``, unless ``--gearbox`` names another) and its mesh table as
``resources/mesh_table.npz``.

This file is the command line; the exporter is the package ``b2b_export`` (``fmu_src/b2b_export/``: model
description, archive, platforms, documentation, the pythonfmu path). Its public names are re-exported here
(``build``, ``parse_platforms``, ``fmu_guid``, ``model_description``, ...).

Layer: command line (the exporter's, over ``b2b_export``; the harness and any user's script are its clients). Uses:
b2b_export (archive, description, fmu, layout, platforms: its public names, re-exported here), b2b_planetary
(gearbox, runtime: the two errors it reports in one line); nothing of the harness, not build_system.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
FMU_SRC = HERE / "fmu_src"
if str(FMU_SRC) not in sys.path:  # the exporter and the model library beside this script
    sys.path.insert(0, str(FMU_SRC))

from b2b_export import archive as _archive  # noqa: E402
from b2b_export.archive import fmu_guid, gearbox_digest, model_image, shipped_mesh_law  # noqa: E402
from b2b_export.description import (  # noqa: E402
    describe,
    fmi3_variables,
    model_description,
    model_description_fmi3,
)
from b2b_export.fmu import build  # noqa: E402
from b2b_export.layout import (  # noqa: E402
    DEFAULT_GEARBOX,
    DEFAULT_OUTPUT,
    DEFAULT_OUTPUT_FMI3,
    DEFAULT_RUNTIME,
    DEFAULT_TABLES,
    FMI_VERSIONS,
    GEARBOX_RESOURCE,
    MODEL_IDENTIFIER,
    MODEL_IMAGE_RESOURCE,
    RUNTIME_CHOICES,
    TABLE_CHOICES,
)
from b2b_export.platforms import (  # noqa: E402
    ALL_PLATFORMS,
    DEFAULT_PLATFORMS,
    FIRST_BUILD_S,
    first_build_note,
    parse_platforms,
)

#: The design card's names, kept here for the scripts, the harness and the tests that use them (the exporter
#: holds them: b2b_export.archive, .description, .fmu, .layout, .platforms).
__all__ = [
    "ALL_PLATFORMS", "DEFAULT_GEARBOX", "DEFAULT_OUTPUT", "DEFAULT_OUTPUT_FMI3", "DEFAULT_PLATFORMS", "DEFAULT_RUNTIME",
    "DEFAULT_TABLES", "FIRST_BUILD_S", "FMI_VERSIONS", "GEARBOX_RESOURCE", "MODEL_IDENTIFIER", "MODEL_IMAGE_RESOURCE",
    "RUNTIME_CHOICES", "TABLE_CHOICES", "build", "describe", "first_build_note", "fmi3_variables", "fmu_guid",
    "fmu_sources", "gearbox_digest", "main", "model_description", "model_description_fmi3", "model_image",
    "parse_platforms", "shipped_mesh_law", "sources_digest",
]


def fmu_sources(root: Path | None = None) -> list[Path]:
    """Files the FMU is built from (:func:`b2b_export.archive.fmu_sources`) of ``root``, default this checkout."""
    return _archive.fmu_sources(HERE if root is None else root)


def sources_digest(root: Path | None = None) -> str:
    """The sources' sha256 (:func:`b2b_export.archive.sources_digest`) of ``root``, default this checkout."""
    return _archive.sources_digest(HERE if root is None else root)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description="Build the BackToBackPlanetary FMI 2.0 Co-Simulation FMU.")
    parser.add_argument("-o", "--output", type=Path, default=None, help="FMU file to write (default: "
                        f"{DEFAULT_OUTPUT.relative_to(HERE)}; the SSP system: build_system.py)")
    parser.add_argument("--tables", choices=TABLE_CHOICES, default=DEFAULT_TABLES,
                        help="mesh law shipped in the FMU: 'ltca' = loaded tooth contact analysis tables (default), "
                        "'analytic' = rectangular stiffness wave (fast to build, for tests)")
    parser.add_argument("--runtime", choices=RUNTIME_CHOICES, default=DEFAULT_RUNTIME,
                        help="'c' = self-contained FMU, the C run time compiled for --platforms (default); 'python' "
                        "= the pythonfmu slave on the same C run time (the host must be a CPython process)")
    parser.add_argument("--platforms", default=None, help="with --runtime c: 'all' (default: a portable FMU, "
                        f"binaries for {', '.join(ALL_PLATFORMS)}; darwin64 universal x86_64 + arm64), 'host' (this "
                        "machine's binary only, fast) or a comma list of them")
    parser.add_argument("--fmi-version", choices=FMI_VERSIONS, default="2",
                        help="FMI version of the FMU: '2' = FMI 2.0 Co-Simulation (default), '3' = FMI 3.0 "
                        "Co-Simulation (the same C run time; the mesh outputs as arrays, intermediate update; "
                        "--runtime c only)")
    parser.add_argument("--gearbox", type=Path, default=None, help="gearbox description file (TOML) of the rig to "
                        f"build (default: {DEFAULT_GEARBOX.relative_to(HERE)}, the paper's; README, 'Your own "
                        "gearbox')")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.runtime == "python" and args.platforms not in (None, "host"):
        parser.error("--platforms is for --runtime c")
    if args.runtime == "c":
        try:
            parse_platforms(args.platforms)
        except ValueError as exc:
            parser.error(str(exc))
    if args.fmi_version == "3" and args.runtime != "c":
        parser.error("--fmi-version 3 is for the C run time's gearbox FMU (not --runtime python)")
    from b2b_planetary.gearbox.gearbox_file import GearboxFileError
    from b2b_planetary.runtime.runtime_build import RuntimeBuildError

    try:
        output = args.output or (DEFAULT_OUTPUT_FMI3 if args.fmi_version == "3" else DEFAULT_OUTPUT)
        path = build(output, args.tables, gearbox=args.gearbox, runtime=args.runtime, platforms=args.platforms,
                     fmi_version=args.fmi_version)
    except GearboxFileError as exc:  # one line, no traceback, nothing written
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeBuildError as exc:  # the compiler's output follows the first line
        print(f"build_fmu.py: error: {exc}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

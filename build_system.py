"""Build the system of FMUs around the gearbox as an SSP 1.0 archive (``systems/rig.ssp``).

The command line over :mod:`b2b_export.system` (the gearbox FMU, the two C companion FMUs,
``SystemStructure.ssd``; connections and parameter bindings are described there). Any gearbox file
(``--gearbox``: either model, either layout); the motor's gains follow that gearbox's reflected inertia. Usage::

    python build_system.py                        # systems/rig.ssp (gearbox with LTCA tables)
    python build_system.py --tables analytic -o /tmp/rig.ssp
    python build_system.py --gearbox gearboxes/single-stage-example.toml -o systems/stage.ssp

The names below are :mod:`b2b_export.system`'s (``build_system``, ``build_c_companion``, ``system_description``,
``default_parameters``, ``connections_for``, ``COMPONENTS``, ...), re-exported for scripts and the harness.

Layer: command line (the exporter's, over ``b2b_export``; the harness and any user's script are its clients). Uses:
b2b_export (system: its public names, re-exported here); nothing of the harness, not build_fmu.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE / "fmu_src") not in sys.path:  # the exporter and the model library beside this script
    sys.path.insert(0, str(HERE / "fmu_src"))

from b2b_export.system import (  # noqa: E402
    COMPANION_KINDS,
    COMPONENTS,
    CONNECTIONS,
    DEFAULT_SSP,
    DEFAULT_STEP,
    DEFAULT_STOP,
    NS,
    STAGE_CONNECTIONS,
    build_c_companion,
    build_system,
    connections_for,
    default_parameters,
    system_description,
)

__all__ = ["COMPANION_KINDS", "COMPONENTS", "CONNECTIONS", "DEFAULT_SSP", "DEFAULT_STEP", "DEFAULT_STOP", "NS",
           "STAGE_CONNECTIONS", "build_c_companion", "build_system", "connections_for", "default_parameters",
           "system_description", "main"]


def main(argv: list[str] | None = None) -> int:
    """The command line: bad input exits 2 with one line."""
    import argparse

    parser = argparse.ArgumentParser(prog="build_system.py", description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=DEFAULT_SSP, help=f"SSP archive (default: {DEFAULT_SSP})")
    parser.add_argument("--tables", choices=("ltca", "analytic"), default="ltca", help="the gearbox FMU's tables")
    parser.add_argument("--gearbox", type=Path, default=None,
                        help="gearbox description file (TOML; default the paper's rig): either model, either layout")
    args = parser.parse_args(argv)
    try:
        print(build_system(args.output, tables=args.tables, gearbox=args.gearbox))
    except ValueError as exc:
        parser.error(str(exc))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""FMI cross-check artefacts for the FMU (rules: modelica/fmi-cross-check, FMI-CROSS-CHECK-RULES.md).

Writes ``fmus/2.0/cs/<platform>/<tool>/<version>/BackToBackPlanetary/`` (the tool: ``b2b-planetary`` for the
self-contained C FMU, ``PythonFMU`` for ``--runtime python``'s) with the FMU,
``BackToBackPlanetary_in.csv`` (input signals, linear interpolation between rows),
``BackToBackPlanetary_ref.csv`` (reference outputs, computed by the model library with the same
input semantics as a co-simulation master), ``BackToBackPlanetary_ref.opt`` and ``ReadMe.txt``::

    python crosscheck.py --fmu dist/BackToBackPlanetary.fmu --out results/crosscheck
"""

from __future__ import annotations

import argparse
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np

MODEL = "BackToBackPlanetary"
#: At most 10 important variables (rule 9.1.4).
REF_OUTPUTS = (
    "test_ring_accel",
    "reaction_ring_accel",
    "carrier_speed",
    "motor_torque",
    "mesh_force_test_ring_planet1",
    "transmission_error_test_ring_planet1",
)
START_TIME, STOP_TIME, STEP_SIZE = 0.0, 0.2, 1e-4
REL_TOL = 1e-6
#: Input breakpoints (s, rad/s, N.m): constant 1500 rpm / 100 N.m, then a ramp to 1800 rpm / 400 N.m.
INPUT_POINTS = (
    (0.0, 50.0 * np.pi, 100.0),
    (0.05, 50.0 * np.pi, 100.0),
    (0.15, 60.0 * np.pi, 400.0),
    (0.2, 60.0 * np.pi, 400.0),
)
MAX_CSV_BYTES = 1_000_000  # rule: a CSV file must not be larger than 1 MB


def _platform() -> str:
    from pythonfmu.osutil import get_platform

    return get_platform()


def write_csv(path: Path, names: list[str], columns: list[np.ndarray]) -> None:
    """CSV per the cross-check rules: quoted header, comma separator, C float literals."""
    lines = [",".join(f'"{n}"' for n in names)]
    for row in zip(*columns, strict=True):
        lines.append(",".join(repr(float(v)) for v in row))
    path.write_text("\n".join(lines) + "\n")


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a cross-check CSV by name."""
    lines = path.read_text().splitlines()
    names = [n.strip().strip('"') for n in lines[0].split(",")]
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:] if line.strip()])
    return {n: data[:, i] for i, n in enumerate(names)}


def reference(fmu: Path, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Library simulation on the FMU's own mesh table, inputs interpolated linearly from ``inputs``."""
    import tempfile

    from b2b_planetary import TabulatedMeshLaw, simulate

    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(fmu) as z:
        table = Path(tmp) / "mesh_table.npz"
        table.write_bytes(z.read("resources/mesh_table.npz"))
        law = TabulatedMeshLaw.load(table)
    t_in = inputs["time"]
    return simulate(
        STOP_TIME,
        lambda t: np.interp(t, t_in, inputs["motor_speed"]),
        lambda t: np.interp(t, t_in, inputs["arm_torque"]),
        STEP_SIZE,
        mesh_law=law,
    )


def exporting_tool(fmu: Path) -> tuple[str, str, str]:
    """(tool folder, its version, what the host needs) of ``fmu``, from its build_info.json: the self-contained
    C FMU is this project's export ("b2b-planetary"), the ``--runtime python`` one PythonFMU's."""
    import json

    import pythonfmu

    from b2b_planetary import __version__

    with zipfile.ZipFile(fmu) as z:
        info = json.loads(z.read("resources/build_info.json"))
    if info.get("runtime") == "python":
        return "PythonFMU", pythonfmu.__version__, ("The host must run CPython of the build machine's platform "
                                                    "(PythonFMU's binary; the model is the FMU's C run time).")
    return "b2b-planetary", __version__, "Self-contained: the host needs nothing but the FMU (no Python)."


def write_crosscheck(fmu: Path, out: Path) -> Path:
    """Write the cross-check directory for ``fmu`` under ``out``; return the model directory."""
    fmu = Path(fmu)
    tool, version, host = exporting_tool(fmu)
    model_dir = Path(out) / "fmus" / "2.0" / "cs" / _platform() / tool / version / MODEL
    model_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy2(fmu, model_dir / f"{MODEL}.fmu")
    pts = np.array(INPUT_POINTS)
    inputs = {"time": pts[:, 0], "motor_speed": pts[:, 1], "arm_torque": pts[:, 2]}
    write_csv(model_dir / f"{MODEL}_in.csv", list(inputs), list(inputs.values()))
    ref = reference(fmu, inputs)
    write_csv(model_dir / f"{MODEL}_ref.csv", ["time", *REF_OUTPUTS], [ref["time"]] + [ref[n] for n in REF_OUTPUTS])
    for name in (f"{MODEL}_in.csv", f"{MODEL}_ref.csv"):
        size = (model_dir / name).stat().st_size
        if size > MAX_CSV_BYTES:
            raise RuntimeError(f"{name} is {size} bytes, above the cross-check limit of 1 MB")
    (model_dir / f"{MODEL}_ref.opt").write_text(
        f"StartTime, {START_TIME!r}\nStopTime, {STOP_TIME!r}\nStepSize, {STEP_SIZE!r}\nRelTol, {REL_TOL!r}\n"
    )
    (model_dir / "ReadMe.txt").write_text(
        f"{MODEL}: back-to-back planetary gearbox (FMI 2.0 Co-Simulation, built with {tool} {version}).\n"
        f"{host} See the FMU's documentation/index.html.\nInputs (_in.csv) are interpolated linearly and sampled at "
        "each communication point; a value set before doStep(t, h) is reached at t + h.\n_ref.csv was computed by "
        "the model library "
        "b2b_planetary with the same input semantics, fixed communication step StepSize.\n"
    )
    return model_dir


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write FMI cross-check artefacts for the BackToBackPlanetary FMU.")
    parser.add_argument("--fmu", type=Path, default=Path("dist") / f"{MODEL}.fmu", help="the FMU to package")
    parser.add_argument("--out", type=Path, default=Path("results") / "crosscheck", help="output root directory")
    args = parser.parse_args(argv)
    print(write_crosscheck(args.fmu, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

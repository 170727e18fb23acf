"""Build the "Floor" FMU: a minimal native FMI 2.0 Co-Simulation FMU, the cost floor for FMU benchmarks.

The model (floor.c) is a first-order lag y = x, dx/dt = (u - x) / tau, integrated exactly per step,
so any time a master spends beyond this FMU's is the master's own overhead. Usage::

    python benchmarks/floor_fmu/build_floor.py OUT.fmu [--cc gcc]

Layer: benchmark (a tool of bench_fmu.py: it compiles floor.c into an FMU; nothing of the project imports it but
bench_fmu). Uses: nothing of the project; fmpy.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "floor.c"
MODEL_IDENTIFIER = "Floor"
# Must match FLOOR_GUID in floor.c (fmi2Instantiate rejects any other).
GUID = "{5f1c0b7e-6a2d-4c1e-9b8f-0f1007000001}"

MODEL_DESCRIPTION = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Floor"
  guid="{GUID}"
  description="First-order lag y = x, dx/dt = (u - x)/tau, integrated exactly: the benchmark floor"
  generationTool="b2b-planetary benchmarks/floor_fmu/build_floor.py"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="{MODEL_IDENTIFIER}"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Why a call returned fmi2Error or fmi2Discard"/>
    <Category name="logCalls" description="Every fmi2 call (off unless enabled with fmi2SetDebugLogging)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="tau" valueReference="0" description="Time constant"
      causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.01"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="u" valueReference="1" description="Input the state relaxes to"
      causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="y" valueReference="2" description="Output, the state x (x = 0 at the start)"
      causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <!-- no direct feedthrough: y is the state -->
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def fmi2_headers() -> Path:
    """FMPy's copy of the FMI 2.0 headers (fmi2Functions.h and friends)."""
    import fmpy

    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (headers / "fmi2Functions.h").is_file():
        raise RuntimeError(f"FMI 2.0 headers not found in {headers} (is fmpy installed completely?)")
    return headers


def find_cc(cc: str | None = None) -> str:
    """The C compiler to use: ``cc`` if given, else ``cc`` or ``gcc`` on PATH."""
    found = shutil.which(cc) if cc else shutil.which("cc") or shutil.which("gcc")
    if not found:
        raise RuntimeError(f"C compiler {cc or 'cc/gcc'} not found on PATH")
    return found


def build_floor_fmu(output: Path, cc: str | None = None) -> Path:
    """Compile floor.c and package it with its model description as the FMU ``output``; returns ``output``."""
    if sys.platform != "linux":
        raise RuntimeError("build_floor_fmu builds binaries/linux64 only")
    output = Path(output).resolve()
    with tempfile.TemporaryDirectory(prefix="floor_fmu_") as tmp:
        root = Path(tmp)
        binary = root / "binaries" / "linux64" / f"{MODEL_IDENTIFIER}.so"
        binary.parent.mkdir(parents=True)
        cmd = [
            find_cc(cc),
            "-O2",
            "-fPIC",
            "-shared",
            # Only the FMI2_Export functions (visibility "default" in fmi2Functions.h) leave the library.
            "-fvisibility=hidden",
            "-Wall",
            "-Wextra",
            "-I",
            str(fmi2_headers()),
            str(SOURCE),
            "-o",
            str(binary),
            "-lm",
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"compiling {SOURCE.name} failed ({' '.join(cmd)}):\n{proc.stdout}{proc.stderr}")
        (root / "modelDescription.xml").write_text(MODEL_DESCRIPTION, encoding="utf-8")
        output.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(output, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(root / "modelDescription.xml", "modelDescription.xml")
            zf.write(binary, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
    return output


def main(argv: list[str] | None = None) -> int:
    """CLI entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path, help="FMU file to write")
    parser.add_argument("--cc", default=None, help="C compiler (default: cc, else gcc)")
    args = parser.parse_args(argv)
    print(build_floor_fmu(args.output, cc=args.cc))
    return 0


if __name__ == "__main__":
    sys.exit(main())

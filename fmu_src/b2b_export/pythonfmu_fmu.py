"""The pythonfmu path (``build_fmu.py --runtime python``): the FMU of pythonfmu's design, on pythonfmu's own
(stock) binaries, whose slave (:mod:`b2b_export.backtoback_fmu`) forwards every FMI call to the C run time.

Its resources/: the slave, the host's C run time library (``runtime/<platform>/``, the very file the
self-contained FMU ships as its binary), the data image, ``b2b_interface.json`` (the one variable table,
``b2b_planetary.solvers.interface.variables``, with units, GUID and libraries), the gearbox file, the mesh table,
build_info.json and the model-description decoration (``fmu_src/b2b_fmu_description.py``, for pythonfmu's
builder). No model package.

Layer: the exporter (``b2b_export``); uses the model library ``b2b_planetary`` (interface table, units, the run
time's host build), pythonfmu's builder and the exporter's own modules; never the harness.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from .archive import Model, build_info, check_output, load_rig, stage_resources
from .description import describe
from .documentation import write_documentation
from .layout import DESCRIPTION_MODULE, INTERFACE_RESOURCE, MODEL_IMAGE_RESOURCE, RUNTIME_RESOURCE

#: The slave pythonfmu ships and runs (its module name in the FMU: backtoback_fmu).
SLAVE_SCRIPT = Path(__file__).resolve().with_name("backtoback_fmu.py")
# Capabilities the slave implements (pythonfmu writes them into <CoSimulation>).
FMU_OPTIONS = {
    "needsExecutionTool": True,  # pythonfmu's binary: the host process must provide a Python interpreter
    "canHandleVariableCommunicationStepSize": True,
    "canInterpolateInputs": False,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}


def interface_table(solver, guid: str, description: str, libraries: dict[str, str]) -> str:
    """resources/b2b_interface.json of the pythonfmu FMU: the variables of ``b2b_planetary.solvers.interface.variables``
    (value reference = index: name, causality, unit, start, min, max, description), the units they use, the
    display units, the GUID of the data image and the C run time library per platform (path in resources/)."""
    from b2b_planetary.solvers.interface import DISPLAY_UNIT, UNITS
    from b2b_planetary.solvers.interface import variables as interface_variables

    variables = interface_variables(solver)
    return json.dumps({
        "guid": guid, "description": description, "libraries": libraries,
        "variables": [[v.name, v.causality, v.unit, v.start, v.lo, v.hi, v.description] for v in variables],
        "units": {u: UNITS[u] for u in sorted({v.unit for v in variables})}, "display_unit": DISPLAY_UNIT,
    }, indent=1)


def build_python(output: Path, tables: str, gearbox: Path | None) -> Path:
    """The pythonfmu FMU at ``output`` (see the module docstring); its path."""
    from pythonfmu.builder import FmuBuilder

    from b2b_planetary.runtime import runtime_build

    output = check_output(output)
    gearbox, rig = load_rig(tables, gearbox)
    model = Model.of(tables, gearbox, rig)
    platform = runtime_build.host_platform()
    library = runtime_build.host_library()
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="b2b_fmu_build_") as tmp:
        stage = Path(tmp)
        lib_dir = stage / RUNTIME_RESOURCE / platform
        lib_dir.mkdir(parents=True)
        shutil.copyfile(library, lib_dir / library.name)
        (stage / MODEL_IMAGE_RESOURCE).write_bytes(model.image)
        interface = stage / INTERFACE_RESOURCE
        interface.write_text(interface_table(model.solver, model.guid, describe(rig),
                                             {platform: f"{RUNTIME_RESOURCE}/{platform}/{library.name}"}))
        table, gearbox_copy = stage_resources(model, stage)
        info = stage / "build_info.json"
        info.write_text(build_info(model, gearbox_copy, {"linux64": "stock", "win64": "stock"}, "python"))
        write_documentation(stage, model, "python", (platform,))
        fmu = Path(FmuBuilder.build_FMU(
            SLAVE_SCRIPT, dest=stage / "fmu" / output.name,  # moved to output once complete
            project_files=[stage / RUNTIME_RESOURCE, stage / MODEL_IMAGE_RESOURCE, interface, table, gearbox_copy,
                           info, DESCRIPTION_MODULE],
            documentation_folder=stage / "documentation", **FMU_OPTIONS))
        partial = output.with_name(f".{output.name}.{os.getpid()}.tmp")
        shutil.copyfile(fmu, partial)
        os.replace(partial, output)
    return output

"""The model description (modelDescription.xml) of the C run time's FMU, FMI 2.0 and FMI 3.0, from the one
variable table (``b2b_planetary.solvers.interface.variables``): variables, units, display units, bounds, start values,
log categories, default experiment, model structure, capabilities.

Layer: the exporter (``b2b_export``); uses the model library ``b2b_planetary`` (its interface table and units)
and the project's one unit writer ``fmu_src/b2b_fmu_description.py`` (run by path); never the harness.
"""

from __future__ import annotations

import time
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from .layout import DESCRIPTION_MODULE, MODEL_IDENTIFIER

#: The model description's text of the torsional back-to-back rig; ``dof`` = 2·(3 + N) for N planets per set.
DESCRIPTION = (
    "Back-to-back planetary gearbox with power recirculation (Hammami et al.): {dof}-DOF "
    "torsional lumped-parameter model, load-dependent mesh stiffness tables, implicit Newmark"
)


def describe(rig) -> str:
    """The model description's text for ``rig``'s model and layout (the paper's rig: :data:`DESCRIPTION`)."""
    sets = 1 if rig.layout == "single-stage" else 2
    lateral = rig.model == "lateral-torsional"
    dof = (3 if lateral else 1) * sets * (3 + rig.n_planets)
    if not lateral and sets == 2:
        return DESCRIPTION.format(dof=dof)
    what = ("Back-to-back planetary gearbox with power recirculation (Hammami et al.)" if sets == 2 else
            f"Single planetary stage ({rig.stage_fixed} fixed, {rig.stage_input} in, {rig.stage_output} out)")
    model = "lateral-torsional (Lin & Parker)" if lateral else "torsional"
    return (f"{what}: {dof}-DOF {model} lumped-parameter model, load-dependent mesh stiffness tables, "
            f"implicit Newmark")


#: The model description's header, log categories and default experiment (as the pythonfmu slave declares them).
MODEL_INFO = {"author": "b2b-planetary project", "license": "MIT", "version": "0.1.0"}
DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "1.0", "stepSize": "0.0001"}
LOG_CATEGORIES = {
    "logStatusWarning": "Messages logged with status fmi2Warning (arm torque above the ISO 6336 limit).",
    "logStatusDiscard": "Messages logged with status fmi2Discard.",
    "logStatusError": "Messages logged with status fmi2Error: bad inputs/parameters/state, failed steps.",
    "logStatusFatal": "Messages logged with status fmi2Fatal.",
    "logAll": "All other messages (information).",
}

#: <CoSimulation> of the C run time's FMU (fmu_src/runtime/fmi2/fmi2_cs.c: memory through the master's callbacks).
C_CAPABILITIES = {
    "needsExecutionTool": False,
    "canHandleVariableCommunicationStepSize": True,
    "canInterpolateInputs": False,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canNotUseMemoryManagementFunctions": False,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}

#: <CoSimulation> of the FMI 3.0 FMU (fmu_src/runtime/fmi3/fmi3_cs.c).
C_CAPABILITIES_FMI3 = {
    "needsExecutionTool": False,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canGetAndSetFMUState": True,
    "canSerializeFMUState": True,
    "canHandleVariableCommunicationStepSize": True,
    "providesIntermediateUpdate": True,
    "canReturnEarlyAfterIntermediateUpdate": False,
    "hasEventMode": False,
}

#: The per-mesh outputs that FMI 3.0 declares as arrays (one element per mesh, the glue's order).
FMI3_ARRAYS = {
    "mesh_force": "Mesh force along the line of action of each mesh",
    "mesh_stiffness": "Tangent mesh stiffness of each mesh",
    "transmission_error": "Transmission error (mesh deflection along the line of action) of each mesh",
}

#: The independent variable FMI 3.0 requires (read only: the FMU's time).
TIME_VARIABLE = ("time", "Simulation time (the independent variable)")


def unit_definitions(used: list[str]) -> Element:
    """<UnitDefinitions> of the units ``used``: the project's one writer (b2b_fmu_description.py, run by path as
    the pythonfmu FMU runs it), the same for FMI 2.0 and 3.0."""
    from runpy import run_path

    from b2b_planetary.solvers.interface import UNITS

    return run_path(str(DESCRIPTION_MODULE))["_unit_definitions"](UNITS, used)


def model_description(variables, guid: str, description: str, source_files: list[str]) -> bytes:
    """modelDescription.xml of the C run time's FMU: what the pythonfmu slave's description says (same variables,
    units, display units, bounds, start values, log categories, default experiment and model structure), with the
    capabilities of :data:`C_CAPABILITIES` and the ``source_files`` (names in sources/)."""
    from b2b_planetary.solvers.interface import DISPLAY_UNIT

    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": MODEL_IDENTIFIER, "guid": guid, "description": description,
        **MODEL_INFO, "generationTool": "b2b-planetary build_fmu.py (C run time)",
        "generationDateAndTime": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "variableNamingConvention": "structured"})
    cs = SubElement(root, "CoSimulation", {"modelIdentifier": MODEL_IDENTIFIER,
                                           **{k: str(v).lower() for k, v in C_CAPABILITIES.items()}})
    files = SubElement(cs, "SourceFiles")
    for name in source_files:
        SubElement(files, "File", name=name)
    root.append(unit_definitions(sorted({v.unit for v in variables})))
    cats = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        SubElement(cats, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)
    model_vars = SubElement(root, "ModelVariables")
    for vr, var in enumerate(variables):
        parameter = var.causality == "parameter"
        attrs = {"name": var.name, "valueReference": str(vr), "description": var.description,
                 "causality": var.causality, "variability": "fixed" if parameter else "continuous"}
        if parameter:
            attrs["initial"] = "exact"
        sv = SubElement(model_vars, "ScalarVariable", attrs)
        real = {}
        if var.causality != "output":
            real["start"] = repr(float(var.start))
        real["unit"] = var.unit
        if var.unit in DISPLAY_UNIT:
            real["displayUnit"] = DISPLAY_UNIT[var.unit]
        if var.lo is not None:
            real["min"], real["max"] = repr(float(var.lo)), repr(float(var.hi))
        SubElement(sv, "Real", real)
    structure = SubElement(root, "ModelStructure")
    outputs = SubElement(structure, "Outputs")
    initial = SubElement(structure, "InitialUnknowns")
    for i, var in enumerate(variables):
        if var.causality == "output":
            SubElement(outputs, "Unknown", index=str(i + 1), dependencies="")  # no direct feedthrough
            SubElement(initial, "Unknown", index=str(i + 1))  # on all knowns (the initial equilibrium)
    indent(root, "\t")
    body = tostring(root, encoding="unicode").replace(" />", "/>")  # ("/>" inside a value is written "/&gt;")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")


def fmi3_variables(variables) -> list[dict]:
    """The FMI 3.0 variables of the glue's ``variables`` (value-reference order): the scalars keep their value
    reference; each run of per-mesh outputs named ``<array>_<mesh>`` (:data:`FMI3_ARRAYS`) becomes one array
    whose value reference is its first element's; then ``time`` (the independent variable, the next free
    value reference). Each: name, vr, first (the glue's first value reference), count, causality, the
    glue variable ``var`` of the first element and ``elements`` (the elements' glue names)."""
    out: list[dict] = []
    for vr, var in enumerate(variables):
        array = next((a for a in FMI3_ARRAYS if var.causality == "output" and var.name.startswith(a + "_")), None)
        if array is not None and out and out[-1]["name"] == array and out[-1]["first"] + out[-1]["count"] == vr:
            out[-1]["count"] += 1
            out[-1]["elements"].append(var.name[len(array) + 1:])
            continue
        if array is not None and any(o["name"] == array for o in out):
            raise ValueError(f"the elements of {array} are not consecutive value references")
        out.append({"name": array or var.name, "vr": vr, "first": vr, "count": 1, "causality": var.causality,
                    "var": var, "array": array is not None,
                    "elements": [var.name[len(array) + 1:]] if array else []})
    out.append({"name": TIME_VARIABLE[0], "vr": len(variables), "first": len(variables), "count": 1,
                "causality": "independent", "var": None, "array": False, "elements": []})
    return out


def fmi3_variable_table(fmi3_vars: list[dict]) -> str:
    """resources/fmi3_variables.txt: one FMI 3.0 variable a line, "vr first count causality name"."""
    lines = ["# FMI 3.0 variable -> the glue's value references (fmu_src/runtime/fmi3/fmi3_cs.c)",
             "# vr first count causality name"]
    lines += [f"{v['vr']} {v['first']} {v['count']} {v['causality']} {v['name']}" for v in fmi3_vars]
    return "\n".join(lines) + "\n"


def model_description_fmi3(variables, guid: str, description: str) -> bytes:
    """modelDescription.xml (FMI 3.0) of the C run time's FMU: the FMI 2.0 description's variables, units, display
    units, bounds, start values, log categories and default experiment as ``<Float64>`` variables, the per-mesh
    outputs as arrays (``<Dimension start="4N"/>``, fixed per build), ``time`` as the independent variable,
    ``<ModelStructure>`` with ``<Output>`` and ``<InitialUnknown>``."""
    from b2b_planetary.solvers.interface import DISPLAY_UNIT

    fvars = fmi3_variables(variables)
    root = Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": MODEL_IDENTIFIER, "instantiationToken": guid, "description": description,
        **MODEL_INFO, "generationTool": "b2b-planetary build_fmu.py (C run time, FMI 3.0)",
        "generationDateAndTime": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "variableNamingConvention": "structured"})
    SubElement(root, "CoSimulation", {"modelIdentifier": MODEL_IDENTIFIER,
                                      **{k: str(v).lower() for k, v in C_CAPABILITIES_FMI3.items()}})
    root.append(unit_definitions(sorted({v.unit for v in variables})))
    cats = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        SubElement(cats, "Category", name=name, description=text.replace("fmi2", "fmi3"))
    SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)
    model_vars = SubElement(root, "ModelVariables")
    for fv in fvars:
        var = fv["var"]
        if var is None:  # time
            SubElement(model_vars, "Float64", {"name": fv["name"], "valueReference": str(fv["vr"]),
                                               "description": TIME_VARIABLE[1], "causality": "independent",
                                               "variability": "continuous", "unit": "s"})
            continue
        parameter = var.causality == "parameter"
        desc = var.description
        if fv["array"]:
            desc = f"{FMI3_ARRAYS[fv['name']]}; elements: {', '.join(fv['elements'])}"
        attrs = {"name": fv["name"], "valueReference": str(fv["vr"]), "description": desc,
                 "causality": var.causality, "variability": "fixed" if parameter else "continuous"}
        if parameter:
            attrs["initial"] = "exact"
        if var.causality != "output":
            attrs["start"] = repr(float(var.start))
        attrs["unit"] = var.unit
        if var.unit in DISPLAY_UNIT:
            attrs["displayUnit"] = DISPLAY_UNIT[var.unit]
        if var.lo is not None:
            attrs["min"], attrs["max"] = repr(float(var.lo)), repr(float(var.hi))
        el = SubElement(model_vars, "Float64", attrs)
        if fv["array"]:
            SubElement(el, "Dimension", start=str(fv["count"]))
    structure = SubElement(root, "ModelStructure")
    outputs = [fv for fv in fvars if fv["causality"] == "output"]
    for fv in outputs:
        SubElement(structure, "Output", valueReference=str(fv["vr"]), dependencies="")  # no direct feedthrough
    for fv in outputs:
        SubElement(structure, "InitialUnknown", valueReference=str(fv["vr"]))  # on all knowns (the equilibrium)
    indent(root, "\t")
    body = tostring(root, encoding="unicode").replace(" />", "/>")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")

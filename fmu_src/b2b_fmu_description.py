"""What pythonfmu leaves out of a model description: units, display units, bounds, exact start values and
the model structure (``Outputs`` without direct feedthrough, ``InitialUnknowns``), for every FMU of the
project: the pythonfmu gearbox FMU (``b2b_export.pythonfmu_fmu``), the C companions
(``b2b_export.companions``) and the unit definitions of the C gearbox FMU (``b2b_export.description``).

Each FMU ships this file in its ``resources/`` and runs it by path (``runpy.run_path``), never importing it by
name: it never gets a name in ``sys.modules``, so FMUs of other builds in one process never share a copy.

Layer: the FMUs' model-description helper, below its users, which run it by path: the exporter
(b2b_export.description at build time; b2b_export.pythonfmu_fmu ships it in the pythonfmu FMU's resources/, where
backtoback_fmu runs it) and the library's companion builder (b2b_export.companions, which ships it
in the companion FMUs). Uses: the standard library only (collections.abc, typing, xml.etree); nothing of the
project.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any
from xml.etree.ElementTree import Element, SubElement

#: unit name -> (SI base-unit exponents, display units {name: (factor, offset)}); display = factor * value + offset.
Units = Mapping[str, tuple[Mapping[str, int], Mapping[str, tuple[float, float]]]]


def _unit_definitions(units: Units, used: list[str]) -> Element:
    unit_defs = Element("UnitDefinitions")
    for name in used:
        base, displays = units[name]
        unit = SubElement(unit_defs, "Unit", name=name)
        SubElement(unit, "BaseUnit", {k: str(v) for k, v in base.items()})
        for dname, (factor, offset) in displays.items():
            attrs = {"name": dname, "factor": repr(factor)}
            if offset:
                attrs["offset"] = repr(offset)
            SubElement(unit, "DisplayUnit", attrs)
    return unit_defs


def decorate(root: Element, variables: Sequence[Any], units: Units, display_unit: Mapping[str, str]) -> Element:
    """Add to pythonfmu's ``root`` (its ``fmiModelDescription``) what it leaves out; return ``root``.

    ``variables``: the slave's table (value reference = index), each with ``name``, ``causality`` ("input",
    "parameter" or "output"), ``unit``, ``start`` and ``lo``/``hi`` (None: no bounds). Added: the
    ``UnitDefinitions`` of their units (from ``units``); each Real's unit, display unit (``display_unit``: unit ->
    display name), exact start (``repr``: pythonfmu writes 16 digits) and min/max; a ``ModelStructure`` in which
    the outputs change only in doStep (no direct feedthrough) and depend on all knowns at initialization."""
    children = list(root)
    idx = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
    root.insert(idx, _unit_definitions(units, sorted({v.unit for v in variables})))
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        var = variables[int(sv.get("valueReference"))]
        real = sv.find("Real")
        real.set("unit", var.unit)
        if real.get("start") is not None:
            real.set("start", repr(float(var.start)))
        if var.unit in display_unit:
            real.set("displayUnit", display_unit[var.unit])
        if var.lo is not None:
            real.set("min", repr(var.lo))
            real.set("max", repr(var.hi))
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = SubElement(structure, "Outputs")
    initial = SubElement(structure, "InitialUnknowns")
    for i, var in enumerate(variables):
        if var.causality == "output":
            SubElement(outputs, "Unknown", index=str(i + 1), dependencies="")
            # no 'dependencies' attribute: on all knowns (inputs and parameters set the initial equilibrium)
            SubElement(initial, "Unknown", index=str(i + 1))
    return root

"""The system of FMUs around the gearbox as an SSP 1.0 archive (``systems/rig.ssp``): ``SystemStructure.ssd`` and,
under ``resources/``, three FMUs: the gearbox (:func:`b2b_export.fmu.build`), the speed-controlled motor and the
arm-load profile (self-contained C FMUs, ``b2b_export.companions``). Connections::

    motor.shaft_speed    -> gearbox.motor_speed     (the gearbox's ideal speed source follows the motor)
    gearbox.motor_torque -> motor.load_torque       (the torque the sun shaft takes from the motor)
    load.arm_torque      -> gearbox.arm_torque      (the arm-load profile)

A single stage connects its ``input_speed``, ``input_torque`` and ``output_torque`` the same way
(:data:`STAGE_CONNECTIONS`); the motor's gains follow the gearbox's reflected inertia. Parameter values are bound
inline (``ssd:ParameterValues``); the step size is in the DefaultExperiment's OSP annotation
(``osp:FixedStepAlgorithm baseStepSize``), which libcosim reads.

Layer: the exporter (``b2b_export``); uses the model library ``b2b_planetary`` (the companions' builder, the
system design's gains, the gearbox file), fmpy's model-description reader and the exporter's gearbox FMU; never the
harness.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, register_namespace, tostring

from .layout import ROOT

DEFAULT_SSP = ROOT / "systems" / "rig.ssp"
#: Component name -> (its kind for b2b_export.companions, None for the gearbox; FMU file name inside the
#: archive).
COMPONENTS = {
    "motor": ("motor", "SpeedControlledMotor.fmu"),
    "gearbox": (None, "BackToBackPlanetary.fmu"),
    "load": ("load", "ArmLoadProfile.fmu"),
}
#: (start element, start connector, end element, end connector).
CONNECTIONS = (
    ("motor", "shaft_speed", "gearbox", "motor_speed"),
    ("gearbox", "motor_torque", "motor", "load_torque"),
    ("load", "arm_torque", "gearbox", "arm_torque"),
)
#: The same for a single stage's gearbox FMU (its input member's speed and torque, its output member's load).
STAGE_CONNECTIONS = (
    ("motor", "shaft_speed", "gearbox", "input_speed"),
    ("gearbox", "input_torque", "motor", "load_torque"),
    ("load", "arm_torque", "gearbox", "output_torque"),
)
#: Component name -> its kind for b2b_export.companions (the C companions).
COMPANION_KINDS = {comp: kind for comp, (kind, _) in COMPONENTS.items() if kind is not None}
DEFAULT_STEP = 1e-4  # s, the gearbox's own default communication step
DEFAULT_STOP = 1.0  # s

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
for _prefix, _uri in NS.items():
    register_namespace(_prefix, _uri)  # libcosim's parser matches the literal prefixes ssd:, ssc:, ssv:, osp:


def _q(tag: str) -> str:
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def build_c_companion(comp: str, output: Path, platforms: tuple[str, ...] = ("host",)) -> Path:
    """The self-contained C companion FMU of component ``comp`` ("motor" or "load") at ``output``."""
    from b2b_export.companions import build_companion_fmu

    return build_companion_fmu(COMPANION_KINDS[comp], output, platforms)


def connections_for(gearbox_fmu: Path) -> tuple[tuple[str, str, str, str], ...]:
    """The connections of the system around ``gearbox_fmu``: :data:`CONNECTIONS` (the rig), or
    :data:`STAGE_CONNECTIONS` when the FMU is a single stage's (it has an ``input_speed`` input)."""
    from fmpy import read_model_description

    inputs = {v.name for v in read_model_description(str(gearbox_fmu)).modelVariables if v.causality == "input"}
    return STAGE_CONNECTIONS if "input_speed" in inputs else CONNECTIONS


def system_description(fmus: dict[str, Path], parameters: dict[str, dict[str, float]],
                       step_size: float = DEFAULT_STEP, stop_time: float = DEFAULT_STOP) -> bytes:
    """The ``SystemStructure.ssd`` text of the rig for the component FMUs ``fmus`` (name -> file) with the
    inline parameter values ``parameters`` (component -> {variable: value})."""
    from fmpy import read_model_description

    connections = connections_for(fmus["gearbox"])
    stage = connections is STAGE_CONNECTIONS
    root = Element(_q("ssd:SystemStructureDescription"), version="1.0", name="PlanetaryStage" if stage else
                   "BackToBackRig")
    system = SubElement(root, _q("ssd:System"), name="stage" if stage else "rig",
                        description="Speed-controlled motor driving a planetary stage, load-torque profile" if stage
                        else "Speed-controlled motor driving the back-to-back planetary gearbox, arm-load profile")
    elements = SubElement(system, _q("ssd:Elements"))
    units: dict[str, dict[str, int]] = {}
    for comp, (_, fmu_name) in COMPONENTS.items():
        md = read_model_description(str(fmus[comp]))
        by_name = {v.name: v for v in md.modelVariables}
        wanted = {c for c0, c, c1, _ in connections if c0 == comp} | {c for _, _, c1, c in connections if c1 == comp}
        wanted |= set(parameters.get(comp, {}))
        el = SubElement(elements, _q("ssd:Component"), name=comp, source=f"resources/{fmu_name}",
                        type="application/x-fmu-sharedlibrary")
        connectors = SubElement(el, _q("ssd:Connectors"))
        for v in md.modelVariables:
            if v.name in wanted:
                con = SubElement(connectors, _q("ssd:Connector"), name=v.name, kind=v.causality)
                SubElement(con, _q("ssc:Real"), unit=v.unit) if v.unit else SubElement(con, _q("ssc:Real"))
                if v.unit and md.unitDefinitions:
                    base = next(u.baseUnit for u in md.unitDefinitions if u.name == v.unit)
                    units[v.unit] = {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                                     if getattr(base, k, 0)}
        values = parameters.get(comp, {})
        if values:
            for name in values:
                if name not in by_name:
                    raise ValueError(f"parameter {comp}.{name}: the FMU {fmu_name} has no variable of that name")
            binding = SubElement(SubElement(el, _q("ssd:ParameterBindings")), _q("ssd:ParameterBinding"))
            pset = SubElement(SubElement(binding, _q("ssd:ParameterValues")), _q("ssv:ParameterSet"),
                              version="1.0", name=f"{comp}-parameters")
            plist = SubElement(pset, _q("ssv:Parameters"))
            for name, value in values.items():
                p = SubElement(plist, _q("ssv:Parameter"), name=name)
                attrs = {"value": repr(float(value))}
                if by_name[name].unit:
                    attrs["unit"] = by_name[name].unit
                SubElement(p, _q("ssv:Real"), attrs)
    conns = SubElement(system, _q("ssd:Connections"))
    for a, ac, b, bc in connections:
        SubElement(conns, _q("ssd:Connection"), startElement=a, startConnector=ac, endElement=b, endConnector=bc)
    unit_el = SubElement(root, _q("ssd:Units"))
    for name in sorted(units):
        u = SubElement(unit_el, _q("ssc:Unit"), name=name)
        SubElement(u, _q("ssc:BaseUnit"), {k: str(v) for k, v in units[name].items()})
    exp = SubElement(root, _q("ssd:DefaultExperiment"), startTime="0.0", stopTime=repr(float(stop_time)))
    ann = SubElement(SubElement(exp, _q("ssd:Annotations")), _q("ssc:Annotation"), type="com.opensimulationplatform")
    SubElement(SubElement(ann, _q("osp:Algorithm")), _q("osp:FixedStepAlgorithm"), baseStepSize=repr(float(step_size)))
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def default_parameters(rig=None) -> dict[str, dict[str, float]]:
    """The parameter values the archive binds: the harness's nominal case (1500 rpm set-point, PI with a
    10 ms double pole for the rotor plus the gearbox's reflected inertia, arm-load step 100 -> 500 N.m at
    0.2 s), so that the archive alone runs the system the README describes. ``rig``: the gearbox's (None: the
    paper's), whose reflected inertia the gains take."""
    from b2b_planetary.design.system_design import ROTOR_INERTIA, TAUS, case_overrides, reflected_inertia

    if rig is None:
        return case_overrides(TAUS["nominal"])
    # The motor's speed feeds the gearbox's prescribed speed and the gearbox's torque, its inertial part J_r·w'
    # included, feeds the motor one step later: the loop multiplies an acceleration error by -J_r/J_rotor per
    # step, so it is stable only with the rotor heavier than the reflected inertia. The paper's rig reflects
    # 0.0058 kg·m² on a 0.02 kg·m² rotor; a carrier-driven stage reflects 0.074 kg·m², so the rotor is taken at
    # twice the reflected inertia at least (a factor 0.5 per step; the paper's rig keeps its 0.02 kg·m²).
    reflected = reflected_inertia(rig)
    return case_overrides(TAUS["nominal"], reflected=reflected, rotor_inertia=max(ROTOR_INERTIA, 2.0 * reflected))


def build_system(output: Path = DEFAULT_SSP, tables: str = "ltca", gearbox_fmu: Path | None = None,
                 parameters: dict[str, dict[str, float]] | None = None, step_size: float = DEFAULT_STEP,
                 stop_time: float = DEFAULT_STOP, gearbox: Path | None = None) -> Path:
    """Build the companions (C FMUs, the host's binary) and the gearbox of the ``gearbox`` file (None: the
    paper's) with ``tables``, unless ``gearbox_fmu`` is given, and write the SSP archive ``output`` (written to a
    temporary name, then renamed); return its path."""
    output = Path(output).resolve()
    if output.suffix != ".ssp":
        raise ValueError(f"output must be a .ssp file name, got {output}")
    if not (step_size > 0.0 and stop_time > 0.0):
        raise ValueError(f"step_size and stop_time must be > 0 s, got {step_size!r} and {stop_time!r}")
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="b2b_system_") as tmp:
        stage = Path(tmp)
        fmus: dict[str, Path] = {}
        for comp, (kind, fmu_name) in COMPONENTS.items():
            target = stage / fmu_name
            if kind is not None:
                fmus[comp] = build_c_companion(comp, target)
            elif gearbox_fmu is not None:
                fmus[comp] = Path(shutil.copyfile(gearbox_fmu, target))
            else:
                from .fmu import build

                fmus[comp] = build(target, tables=tables, gearbox=gearbox, platforms="host")  # as the companions
        rig = None
        if parameters is None and (gearbox is not None or gearbox_fmu is not None):
            from b2b_planetary import load_gearbox
            from b2b_planetary.gearbox.gearbox_file import parse_gearbox

            if gearbox is not None:
                rig = load_gearbox(gearbox)
            else:  # the gearbox the given FMU ships: its reflected inertia sets the motor's gains and rotor
                with zipfile.ZipFile(fmus["gearbox"]) as z:
                    rig = parse_gearbox(z.read("resources/gearbox.toml").decode(), f"{gearbox_fmu}:gearbox.toml")
        ssd = system_description(fmus, default_parameters(rig) if parameters is None else parameters,
                                 step_size, stop_time)
        tmp_out = output.with_name(f".{output.name}.{os.getpid()}.tmp")
        try:
            with zipfile.ZipFile(tmp_out, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("SystemStructure.ssd", ssd)
                for comp, (_, fmu_name) in COMPONENTS.items():
                    z.write(fmus[comp], f"resources/{fmu_name}")
            os.replace(tmp_out, output)
        finally:
            tmp_out.unlink(missing_ok=True)
    return output

"""What a run is checked against, read from the FMU's model description once: the contract's outputs, the
input ranges and the parameters with their min/max. :func:`scenario_problems` reports every problem of a
scenario at once (the way FMPy's ``validation`` lists an FMU's), :func:`check_scenarios` raises them.

Layer: fmu (the FMU plumbing). Uses: base (errors, scenario); b2b_planetary (geometry); fmpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import HarnessError
from ..scenario import DEFAULT_LIMITS, Limits, Scenario, raise_problems

__all__ = ["CONTRACT_OUTPUTS", "FmuRanges", "model_description", "fmi_version_of", "output_elements", "output_names",
           "limits_of", "read_limits",
           "parameter_ranges", "fmu_ranges", "parameter_problems", "check_parameters", "scenario_problems",
           "check_scenarios"]

#: Outputs every FMU of the contract has (docs/model.md §3); they lead the CSV columns in this order. A single
#: stage's FMU (docs/lateral-torsional.md, "Single stage") has its own: STAGE_OUTPUTS.
CONTRACT_OUTPUTS = ("test_ring_accel", "reaction_ring_accel", "carrier_speed")
STAGE_OUTPUTS = ("ring_accel", "carrier_speed")
#: The inputs, by layout: the speed (rad/s) then the load torque (N·m); a scenario's [speed] and [torque].
RIG_INPUTS = ("motor_speed", "arm_torque")
STAGE_INPUTS = ("input_speed", "output_torque")


def input_names(md) -> tuple[str, str]:
    """The FMU's (speed, load torque) inputs: the rig's, or a single stage's when it declares those."""
    names = {v.name for v in md.modelVariables if v.causality == "input"}
    return STAGE_INPUTS if set(STAGE_INPUTS) <= names else RIG_INPUTS


@dataclass(frozen=True)
class FmuRanges:
    """What a scenario is checked against: input ranges (rpm, N·m), the FMU's parameters by name as
    (min, max, unit), and the FMU's file name for the error line."""

    limits: Limits = DEFAULT_LIMITS
    parameters: dict[str, tuple[float, float, str]] = field(default_factory=dict)
    fmu_name: str = "the FMU"


def model_description(fmu: Path):
    """fmpy's model description of ``fmu``; a broken archive raises HarnessError (one line)."""
    from fmpy import read_model_description

    try:
        return read_model_description(str(fmu))
    except Exception as exc:  # fmpy raises bare Exceptions for broken archives
        raise HarnessError(f"cannot read the model description of {fmu}: {exc}") from None


def fmi_version_of(md) -> int:
    """2 or 3: the FMI version of the model description ``md`` (fmpy's, of either version)."""
    return 3 if str(md.fmiVersion).startswith("3") else 2


def _array_elements(v) -> list[str]:
    """The element names of the FMI 3.0 array output ``v``, from its description's "elements: a, b, ..."
    (build_fmu.py writes them in the FMI 2.0 scalars' order); HarnessError when they are missing or do not
    match its one fixed dimension."""
    dims = list(getattr(v, "dimensions", None) or [])
    text = (v.description or "").rpartition("elements:")[2]
    names = [n.strip() for n in text.split(",") if n.strip()] if "elements:" in (v.description or "") else []
    size = int(dims[0].start) if len(dims) == 1 and dims[0].start not in (None, "") else None
    if size is None or len(names) != size:
        raise HarnessError(f"the FMU's array output {v.name} does not name its {size or '?'} elements "
                           "('elements: ...' in its description): use an FMU built by build_fmu.py")
    return names


def output_elements(md) -> list[tuple[str, int, int]]:
    """Every output value of the FMU as (column name, value reference, element index), in the description's
    order: an FMI 2.0 scalar (or FMI 3.0 scalar) as (name, vr, 0); an element of an FMI 3.0 array output as
    ("<array>_<element>", vr of the array, i), the FMI 2.0 FMU's scalar name (mesh_force_test_sun_planet1)."""
    out: list[tuple[str, int, int]] = []
    for v in md.modelVariables:
        if v.causality != "output":
            continue
        if fmi_version_of(md) == 3 and getattr(v, "dimensions", None):
            out += [(f"{v.name}_{e}", v.valueReference, i) for i, e in enumerate(_array_elements(v))]
        else:
            out.append((v.name, v.valueReference, 0))
    return out


def output_names(md) -> list[str]:
    """The FMU's outputs (FMI 3.0 arrays as their elements' FMI 2.0 names, :func:`output_elements`), the
    contract's first; HarnessError when a contract output is missing."""
    outputs = [name for name, _, _ in output_elements(md)]
    contract = STAGE_OUTPUTS if input_names(md) == STAGE_INPUTS else CONTRACT_OUTPUTS
    missing = [n for n in contract if n not in outputs]
    if missing:
        raise HarnessError(f"the FMU lacks the output(s) {', '.join(missing)} of the contract")
    return list(contract) + [n for n in outputs if n not in contract]


def limits_of(md, fmu_name: str) -> Limits:
    """Input ranges from the min/max of ``motor_speed`` (converted to rpm) and ``arm_torque`` (N·m) (a single
    stage's: ``input_speed``, ``output_torque``); harness
    defaults for what the FMU does not declare."""
    from b2b_planetary.geometry.kinematics import RPM_PER_RAD_S  # here: the command line starts without the library

    by_name = {v.name: v for v in md.modelVariables}
    limits = {}
    speed_name, torque_name = input_names(md)
    for name, prefix, scale in ((speed_name, "speed", RPM_PER_RAD_S), (torque_name, "torque", 1.0)):
        var = by_name.get(name)
        for end in ("min", "max"):
            raw = getattr(var, end, None) if var is not None else None
            if raw not in (None, ""):
                limits[f"{prefix}_{end}"] = float(raw) * scale
    if not limits:
        return DEFAULT_LIMITS
    merged = {**DEFAULT_LIMITS.__dict__, **limits, "source": f"min/max of {fmu_name}"}
    # rad/s -> rpm conversion leaves 4999.999...; round to what a user would type.
    for key in ("speed_min", "speed_max"):
        merged[key] = round(merged[key], 6)
    return Limits(**merged)


def read_limits(fmu: Path | None) -> Limits:
    """:func:`limits_of` the FMU's model description; harness defaults when there is no FMU yet."""
    if fmu is None or not Path(fmu).exists():
        return DEFAULT_LIMITS
    return limits_of(model_description(Path(fmu)), Path(fmu).name)


def parameter_ranges(md) -> dict[str, tuple[float, float, str]]:
    """The FMU's parameters: name -> (min, max, unit), ±inf where no bound is declared."""
    def bound(raw, default: float) -> float:
        return float(raw) if raw not in (None, "") else default

    return {v.name: (bound(v.min, -math.inf), bound(v.max, math.inf), v.unit or "")
            for v in md.modelVariables if v.causality == "parameter"}


def fmu_ranges(fmu: Path, md=None) -> FmuRanges:
    """The ranges of ``fmu`` from its model description ``md`` (read when not given)."""
    name = Path(fmu).name
    md = md if md is not None else model_description(Path(fmu))
    return FmuRanges(limits_of(md, name), parameter_ranges(md), name)


def parameter_problems(parameters: dict[str, float], ranges: dict[str, tuple[float, float, str]], *,
                       source: str, fmu_name: str = "the FMU", prefix: str = "parameters") -> list[str]:
    """Every key of ``parameters`` that is no FMU parameter or is out of its min/max; each line names
    ``source`` and the field ``<prefix>.<name>``."""
    problems = []
    for key, value in parameters.items():
        if key not in ranges:
            problems.append(f"{source}: unknown key '{prefix}.{key}'; "
                            f"FMU parameters: {', '.join(sorted(ranges)) or 'none'}")
            continue
        lo, hi, unit = ranges[key]
        if not lo <= value <= hi:
            unit = f" {unit}" if unit else ""
            problems.append(f"{source}: '{prefix}.{key}' = {value!r}{unit} is out of range: "
                            f"allowed {lo:g} to {hi:g}{unit} (min/max of {fmu_name})")
    return problems


def check_parameters(parameters: dict[str, float], md, *, source: str, fmu_name: str = "the FMU",
                     prefix: str = "parameters") -> None:
    """``parameters`` must be FMU parameters within their declared min/max (:func:`parameter_problems`)."""
    raise_problems(parameter_problems(parameters, parameter_ranges(md), source=source, fmu_name=fmu_name,
                                      prefix=prefix))


def scenario_problems(scenario: Scenario, ranges: FmuRanges) -> list[str]:
    """Every problem of ``scenario`` against ``ranges``: inputs out of the allowed range, parameters the
    FMU lacks or holds to other bounds. Empty: the scenario can run."""
    return scenario.range_problems(ranges.limits) + parameter_problems(
        scenario.parameters, ranges.parameters, source=scenario.source, fmu_name=ranges.fmu_name)


def check_scenarios(scenarios: list[Scenario], ranges: FmuRanges) -> None:
    """ScenarioError (one line) with the problems of all ``scenarios`` together, before any runs."""
    raise_problems([p for s in scenarios for p in scenario_problems(s, ranges)])

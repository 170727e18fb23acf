"""The FMU's interface, owned by the library: every variable's name, causality, unit, start, range and
description in one table (:func:`variables`), the units and the parameters' starts and checks (the solver the
parameter values stand for: ``solver.solver_for``; the Solver puts this table into the run time's data image).

The FMUs declare exactly these variables (the builder writes them into the model description and the data
image, whose C glue checks values with the messages of :func:`problem`); nothing about them is written
anywhere else.

Layer: solvers (solvers and references). Uses: rig, geometry, solvers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..geometry.kinematics import RAD_S_PER_RPM, RPM_PER_RAD_S
from ..rig.parameters import ARM_LENGTH_RANGE, DEFAULT_RIG, Rig
from .solver_inputs import DEFAULT_DT

TWO_PI = 2.0 * math.pi

#: unit name -> (SI base-unit exponents, display units {name: (factor, offset)}); display value
#: = factor * value + offset (FMI 2.0 §2.2.2).
UNITS: dict[str, tuple[dict[str, int], dict[str, tuple[float, float]]]] = {
    "rad/s": ({"rad": 1, "s": -1}, {"rpm": (RPM_PER_RAD_S, 0.0)}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "m/s2": ({"m": 1, "s": -2}, {}),
    "N": ({"kg": 1, "m": 1, "s": -2}, {}),
    "N/m": ({"kg": 1, "s": -2}, {}),
    "m": ({"m": 1}, {"um": (1e6, 0.0)}),
    "s": ({"s": 1}, {}),
    "1/s": ({"s": -1}, {}),
    "rad": ({"rad": 1}, {"deg": (180.0 / math.pi, 0.0)}),
    "kg": ({"kg": 1}, {}),
    "1": ({}, {}),  # dimensionless (a switch)
}
DISPLAY_UNIT = {"rad/s": "rpm", "rad": "deg"}

#: FMU parameter -> (unit, min, max, description); the start values are the library's defaults
#: (:data:`DEFAULT_DT`, :data:`DEFAULT_RIG`), the bounds what the library accepts.
PARAMETERS: dict[str, tuple[str, float, float, str]] = {
    "internal_step": (
        "s",
        1e-8,
        1e-3,
        "Internal integration step: a communication step that is a whole number of them is cut into equal steps; "
        "any other is served on the run time's own grid of this step, interpolated at the communication point",
    ),
    "rayleigh_stiffness": (
        "s",
        0.0,
        1e-2,
        "Rayleigh damping constant that multiplies the mean stiffness matrix "
        "(C = rayleigh_mass*M + rayleigh_stiffness*K_mean)",
    ),
    "rayleigh_mass": (
        "1/s",
        0.0,
        1e3,
        "Rayleigh damping constant that multiplies the mass matrix (C = rayleigh_mass*M + rayleigh_stiffness*K_mean)",
    ),
    "sensor_angle": ("rad", -TWO_PI, TWO_PI, "Angular position of both ring accelerometers in the frame"),
    "sensor_window_width": (
        "rad",
        1e-3,
        TWO_PI,
        "Full width of the Hann window through which a planet's ring mesh is seen by the accelerometer",
    ),
    "sensor_effective_mass": (
        "kg",
        1e-6,
        1e6,
        "Effective ring mass that turns the dynamic ring-planet mesh force into the accelerometer signal",
    ),
    "arm_length": (
        "m",
        *ARM_LENGTH_RANGE,
        "Length of the loading arm on the reaction ring: the weights making arm_torque hang at this radius "
        "(mass arm_torque/(g*arm_length), inertia arm_torque*arm_length/g added to the reaction ring)",
    ),
    "hung_mass": (
        "1",
        0.0,
        1.0,
        "1: the arm torque is made by hung weights whose inertia follows the arm_torque input; "
        "0: the torque comes without mass (a switch: 0 or 1 only)",
    ),
    "rho_inf": (
        "1",
        0.0,
        1.0,
        "Spectral radius of the integrator at infinite frequency: 1 is Newmark's average acceleration (no "
        "numerical dissipation, the paper's), below 1 generalized-alpha (Chung & Hulbert 1993), which damps the "
        "modes the internal step barely resolves (0.8: the ~10 kHz housing content falls, the mesh lines stay)",
    ),
    "output_filter": (
        "1",
        0.0,
        1.0,
        "0 (sample): every output is its value at the communication point; 1 (mean): every acceleration output "
        "is its mean over the last communication step (a box-car with nulls at multiples of 1/h, against "
        "folding), the other outputs sampled (a switch: 0 or 1 only)",
    ),
}
#: Parameters that are switches: only their min and max are values, named so in messages.
SWITCHES = {"hung_mass": ("off", "on"), "output_filter": ("sample", "mean")}
#: The output filters by name (Solver's ``output_filter``) and their parameter values.
OUTPUT_FILTERS = {"sample": 0.0, "mean": 1.0}

#: Why an input's range is what it is (said when a value falls outside it).
RANGE_REASONS = {"arm_torque": "the range the shipped mesh tables cover", "motor_speed": "the speeds the model accepts"}


@dataclass(frozen=True)
class Variable:
    """One FMU variable: causality "input", "parameter" or "output"; (lo, hi) None for outputs."""

    name: str
    causality: str
    start: float
    unit: str
    lo: float | None
    hi: float | None
    description: str


def parameter_starts(rig: Rig = DEFAULT_RIG, dt: float = DEFAULT_DT, rho_inf: float = 1.0,
                     output_filter: str = "sample") -> dict[str, float]:
    """Start values of the parameters: the rig's and the solver's (dt in s, rho_inf, output_filter)."""
    return {
        "internal_step": float(dt),
        "rayleigh_stiffness": float(rig.rayleigh_stiffness),
        "rayleigh_mass": float(rig.rayleigh_mass),
        "sensor_angle": float(rig.sensor.angle),
        "sensor_window_width": float(rig.sensor.window_width),
        "sensor_effective_mass": float(rig.sensor.effective_mass),
        "arm_length": float(rig.arm_length),
        "hung_mass": 1.0 if rig.hung_mass else 0.0,
        "rho_inf": float(rho_inf),
        "output_filter": OUTPUT_FILTERS[output_filter],
    }


def variables(solver) -> list[Variable]:
    """The FMU's variables in value-reference order: inputs (ranges from ``solver``, a ``solver.Solver``: its
    table decides the arm torques), parameters (starting at ``solver``'s rig and step), outputs."""
    (w_lo, w_hi), (t_lo, t_hi) = solver.motor_speed_range, solver.arm_torque_range
    ramp = "the value set before doStep(t, h) is reached at t + h by a linear ramp from the value at t"
    rig = solver.rig
    if rig.layout == "single-stage":
        out = [
            Variable("input_speed", "input", 1500.0 * RAD_S_PER_RPM, "rad/s", float(w_lo), float(w_hi),
                     f"Imposed speed of the stage's input member, the {rig.stage_input} (the {rig.stage_fixed} is "
                     f"fixed); {ramp}"),
            Variable("output_torque", "input", 100.0, "N.m", float(t_lo), float(t_hi),
                     f"Load torque on the stage's output member, the {rig.stage_output}, against its motion; {ramp}"),
        ]
    else:
        out = [
            Variable("motor_speed", "input", 1500.0 * RAD_S_PER_RPM, "rad/s", float(w_lo), float(w_hi),
                     f"Imposed speed of the sun shaft (speed-controlled motor); {ramp}"),
            Variable("arm_torque", "input", 100.0, "N.m", float(t_lo), float(t_hi),
                     f"Load torque of the arm on the free reaction ring; {ramp}"),
        ]
    starts = parameter_starts(solver.rig, solver.dt, solver.rho_inf, solver.output_filter)  # the rig's own values
    out += [Variable(name, "parameter", starts[name], unit, lo, hi, desc)
            for name, (unit, lo, hi, desc) in PARAMETERS.items()]
    kind = "window" if solver.model.kind == "torsional" or solver.rig.sensor_window else "housing"
    out += [Variable(name, "output", 0.0, solver.output_units[name], None, None, output_description(name, kind))
            for name in solver.output_names]  # per mesh: their number follows the planet count
    return out


def problem(var: Variable, value: float) -> str | None:
    """Why ``value`` is not acceptable for ``var`` (None if it is), naming the value and the range."""
    value = float(value)
    lo, hi, unit = var.lo, var.hi, var.unit
    if lo is None or hi is None:
        return f"{var.name} is an output and cannot be set"
    if not math.isfinite(value):
        return f"{var.name} = {value!r} {unit} is not a finite number (allowed range [{lo:.10g}, {hi:.10g}] {unit})"
    if not lo <= value <= hi:
        why = f" ({RANGE_REASONS[var.name]})" if var.name in RANGE_REASONS else ""
        return f"{var.name} = {value!r} {unit} is outside the allowed range [{lo:.10g}, {hi:.10g}] {unit}{why}"
    if var.name in SWITCHES and value not in (lo, hi):
        off, on = SWITCHES[var.name]
        return f"{var.name} = {value!r} is a switch: {lo:g} ({off}) or {hi:g} ({on})"
    return None


_SETS = {"reaction": "reaction (free-ring) set", "test": "test (clamped-ring) set", "stage": "stage"}


def output_description(name: str, sensor: str = "window") -> str:
    """Human description of an output of ``Solver.output_names`` (a mesh name is parsed); ``sensor``: what the
    two accelerometer outputs read, "window" (torsional model, or model.sensor_window) or "housing"."""
    path = ("windowed planet-pass path" if sensor == "window"
            else "tangential acceleration of the housing at the sensor angle, fixed frame")
    fixed = {
        "test_ring_accel": f"Accelerometer signal on the clamped test ring ({path})",
        "reaction_ring_accel": f"Accelerometer signal on the free reaction ring ({path})",
        "carrier_speed": "Carrier speed, as a tachometer sees it (the rig: its hollow carrier shaft)",
        "ring_accel": f"Accelerometer signal on the stage's ring ({path})",
        "output_speed": "Speed of the stage's output member",
        "input_torque": "Torque the speed-controlled input member takes (its drive's torque)",
        "motor_torque": "Torque the speed-controlled motor applies to the sun shaft",
    }
    for ring, what in (("test_ring", "clamped test ring"), ("reaction_ring", "free reaction ring"), ("ring", "ring")):
        for axis in ("radial", "tangential"):
            fixed[f"{ring}_accel_{axis}"] = (f"{axis.capitalize()} acceleration of the {what}'s rim point at the "
                                             f"sensor angle, fixed frame (lateral-torsional model)")
    if name in fixed:
        return fixed[name]
    for prefix, what in (
        ("mesh_force_", "Mesh force along the line of action"),
        ("mesh_stiffness_", "Tangent mesh stiffness"),
        ("transmission_error_", "Transmission error (mesh deflection along the line of action)"),
    ):
        if name.startswith(prefix):
            mesh = name[len(prefix) :]
            for key, set_name in _SETS.items():
                if mesh.startswith(key + "_"):
                    rest = (
                        mesh[len(key) + 1 :].replace("sun_planet", "sun-planet ").replace("ring_planet", "ring-planet ")
                    )
                    return f"{what} of the {rest.strip()} mesh, {set_name}"
            return f"{what} of mesh {mesh}"
    return f"Model output {name}"

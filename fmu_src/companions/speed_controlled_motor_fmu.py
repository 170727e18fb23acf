"""FMI 2.0 Co-Simulation slave ``SpeedControlledMotor``: the PI speed-controlled DC motor of
``b2b_companion_motor``, a thin adapter (``b2b_companion_base``).

Inputs held over each communication step (zero-order hold): ``speed_setpoint`` and ``load_torque`` (the
torque the driven shaft asks of the motor, e.g. the gearbox's ``motor_torque``). Outputs after doStep(t, h)
are the values at t + h. At initialization the motor starts in equilibrium with the inputs it holds then.
"""

from __future__ import annotations

import numpy as np
from b2b_companion_base import RPM, CompanionSlave, Var
from b2b_companion_motor import PIMotor
from pythonfmu.default_experiment import DefaultExperiment


class SpeedControlledMotor(CompanionSlave):
    """PI speed-controlled DC motor: rotor inertia, ideal current loop, armature resistance."""

    author = "b2b-planetary project"
    description = ("Speed-controlled DC motor: PI speed controller on the electromagnetic torque, rotor inertia, "
                   "load torque input; exact step for inputs held over the communication step")
    version = "0.1.0"
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-4)
    VARIABLES = (
        Var("speed_setpoint", "input", "rad/s", 1500.0 * RPM, 0.0, 5000.0 * RPM,
            "Speed set-point of the PI speed controller, held over the communication step"),
        Var("load_torque", "input", "N.m", 0.0, -1e5, 1e5,
            "Torque the driven shaft takes from the motor (positive brakes the rotor), held over the step"),
        Var("rotor_inertia", "parameter", "kg.m2", 0.01, 1e-6, 1e3, "Moment of inertia of the rotor"),
        Var("speed_gain", "parameter", "N.m.s/rad", 1.0, 1e-6, 1e6,
            "Proportional gain kp of the speed controller: torque per speed error"),
        Var("integral_gain", "parameter", "N.m/rad", 10.0, 0.0, 1e9,
            "Integral gain ki of the speed controller: torque per integrated speed error (0: P control)"),
        Var("torque_constant", "parameter", "N.m/A", 2.4, 1e-3, 1e3,
            "Torque constant k_t of the DC machine (equal to its back-EMF constant in V.s/rad)"),
        Var("armature_resistance", "parameter", "Ohm", 0.5, 0.0, 1e3, "Armature resistance of the DC machine"),
        Var("shaft_speed", "output", "rad/s", 1500.0 * RPM, None, None, "Speed of the motor shaft"),
        Var("electromagnetic_torque", "output", "N.m", 0.0, None, None,
            "Electromagnetic torque the controller commands and the machine produces"),
        Var("armature_current", "output", "A", 0.0, None, None, "Armature current"),
        Var("electrical_power", "output", "W", 0.0, None, None,
            "Electrical power drawn: electromagnetic power plus armature copper losses"),
        Var("shaft_power", "output", "W", 0.0, None, None,
            "Mechanical power delivered to the driven shaft: load torque times shaft speed"),
    )

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._motor: PIMotor | None = None
        self._x = np.zeros(2)

    def _publish(self) -> None:
        v, motor = self.value, self._motor
        w = float(self._x[0])
        torque = motor.torque(self._x, v["speed_setpoint"])
        current, power = motor.electrical_power(torque, w)
        v.update(shaft_speed=w, electromagnetic_torque=torque, armature_current=current, electrical_power=power,
                 shaft_power=v["load_torque"] * w)

    def initialize(self, start_time: float) -> str | None:
        v = self.value
        self._motor = PIMotor(v["rotor_inertia"], v["speed_gain"], v["integral_gain"], v["torque_constant"],
                              v["armature_resistance"])
        self._x = self._motor.equilibrium(v["speed_setpoint"], v["load_torque"])
        self._publish()
        return None

    def advance(self, t: float, h: float) -> None:
        v = self.value
        self._x = self._motor.step(self._x, v["speed_setpoint"], v["load_torque"], h)
        self._publish()

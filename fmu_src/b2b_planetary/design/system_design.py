"""The SSP system's design, shared by its builder (build_system.py binds it into the archive) and the harness
(harness/system/job.py runs its cases): the inertia the gearbox puts on the motor shaft, the motor's PI gains for a
double pole, and the cases' start values. Plain physics of the model package: nothing here imports the harness.

Layer: design (designs). Uses: rig, geometry, mesh, models.
"""

from __future__ import annotations

import numpy as np

from ..geometry.kinematics import RAD_S_PER_RPM

__all__ = ["SPEED", "ROTOR_INERTIA", "TAUS", "LOAD_STEP", "reflected_inertia", "controller_gains", "case_overrides"]

SPEED = 1500.0 * RAD_S_PER_RPM  # rad/s
#: kg·m², the rig's motor rotor in the system (the motor FMU's own default is 0.01): at least twice the paper
#: rig's reflected inertia, 5.81e-3 kg·m² with the planets' orbital inertia, for the explicit coupling's
#: stability (build_system.default_parameters); an 11 kW class machine's rotor is 0.04-0.07.
ROTOR_INERTIA = 0.02
TAUS = {"stiff": 1e-3, "nominal": 1e-2, "weak": 5e-2}  # s, closed-loop time constants of the designs
LOAD_STEP = {"time": 0.2, "rise": 0.01, "before": 100.0, "after": 500.0}  # s, s, N·m, N·m


def reflected_inertia(rig=None) -> float:
    """Inertia (kg·m²) the gearbox puts on the motor shaft: the kinetic energy of the model's rigid-body mode
    per unit motor speed, ``sum(m_x·rigid²)`` (rings still, every mesh and shaft undeformed)."""
    from ..mesh.mesh_law import constant_mesh_law
    from ..models.model import build_model
    from ..rig.parameters import DEFAULT_RIG

    rig = DEFAULT_RIG if rig is None else rig
    model = build_model(rig, constant_mesh_law())  # the mode does not depend on the mesh law (its phases only)
    return float(np.sum(model.mass * model.rigid**2))


def controller_gains(tau: float, inertia: float) -> tuple[float, float]:
    """(kp in N·m·s/rad, ki in N·m/rad) of the double-pole design with time constant ``tau`` (s) for the
    total inertia ``inertia`` (kg·m²)."""
    if not (tau > 0.0 and inertia > 0.0):
        raise ValueError(f"tau and inertia must be > 0, got {tau!r} s and {inertia!r} kg.m2")
    return 2.0 * inertia / tau, inertia / tau**2


def case_overrides(tau: float, *, load_step: dict | None = LOAD_STEP, rotor_inertia: float = ROTOR_INERTIA,
                   reflected: float | None = None) -> dict[str, dict[str, float]]:
    """Start values of a case: the motor's inertia and the double-pole gains for ``tau``; the arm-load step
    (``None``: constant at the step's initial torque)."""
    j_total = rotor_inertia + (reflected_inertia() if reflected is None else reflected)
    kp, ki = controller_gains(tau, j_total)
    step = load_step or {**LOAD_STEP, "after": LOAD_STEP["before"]}
    t0, t1 = step["time"], step["time"] + step["rise"]
    load = {"time_1": 0.0, "time_2": t0, "time_3": t1, "time_4": t1 + 1.0,
            "torque_1": step["before"], "torque_2": step["before"], "torque_3": step["after"],
            "torque_4": step["after"]}
    return {"motor": {"rotor_inertia": rotor_inertia, "speed_gain": kp, "integral_gain": ki,
                      "speed_setpoint": SPEED}, "load": load}

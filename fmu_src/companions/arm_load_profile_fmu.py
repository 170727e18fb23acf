"""FMI 2.0 Co-Simulation slave ``ArmLoadProfile``: the arm torque through four breakpoints joined by
raised-cosine segments (``b2b_companion_profile``), a thin adapter (``b2b_companion_base``).

The output after doStep(t, h) is the profile at t + h; at initialization, the profile at the start time.
Default: a load step from 100 to 500 N.m between 0.2 s and 0.21 s.
"""

from __future__ import annotations

from b2b_companion_base import CompanionSlave, Var
from b2b_companion_profile import arm_torque, check_breakpoints
from pythonfmu.default_experiment import DefaultExperiment

_DEFAULT = ((0.0, 100.0), (0.2, 100.0), (0.21, 500.0), (1.0, 500.0))


class ArmLoadProfile(CompanionSlave):
    """Arm-load profile source: a smooth piecewise torque through four breakpoints."""

    author = "b2b-planetary project"
    description = ("Arm-load torque profile: four breakpoints (time, torque) joined by raised-cosine segments, held "
                   "before the first and after the last")
    version = "0.1.0"
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-4)
    VARIABLES = (
        *(Var(f"time_{i + 1}", "parameter", "s", t, 0.0, 1e6, f"Time of breakpoint {i + 1} (times must not decrease)")
          for i, (t, _) in enumerate(_DEFAULT)),
        *(Var(f"torque_{i + 1}", "parameter", "N.m", q, 0.0, 1e5, f"Arm torque at breakpoint {i + 1}")
          for i, (_, q) in enumerate(_DEFAULT)),
        Var("arm_torque", "output", "N.m", _DEFAULT[0][1], None, None, "Arm torque of the profile at the current time"),
    )

    def _breakpoints(self) -> tuple[list[float], list[float]]:
        n = len(_DEFAULT)
        return ([self.value[f"time_{i + 1}"] for i in range(n)], [self.value[f"torque_{i + 1}"] for i in range(n)])

    def initialize(self, start_time: float) -> str | None:
        times, torques = self._breakpoints()
        why = check_breakpoints(times)
        if why is None:
            self.value["arm_torque"] = arm_torque(start_time, times, torques)
        return why

    def advance(self, t: float, h: float) -> None:
        self.value["arm_torque"] = arm_torque(t + h, *self._breakpoints())

"""The arm-load profile: a torque through breakpoints, joined by raised-cosine (smooth) segments.

Between breakpoints (t_i, T_i) and (t_{i+1}, T_{i+1}) the torque is
``T_i + (T_{i+1} − T_i)·(1 − cos(pi·s))/2`` with ``s = (t − t_i)/(t_{i+1} − t_i)``; before the first and
after the last breakpoint it holds. The paper's variable load (100 → 750 → 100 N·m over 5 s, as the
harness's ``variable-load`` scenario chooses it) is the breakpoints (0, 100), (2.5, 750), (5, 100); a load
step is two close breakpoints. Pure: no FMI here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def check_breakpoints(times: Sequence[float]) -> str | None:
    """Why ``times`` are not usable breakpoints (None if they are): they must not decrease."""
    for i in range(1, len(times)):
        if times[i] < times[i - 1]:
            return (f"breakpoint time_{i + 1} = {times[i]!r} s is before time_{i} = {times[i - 1]!r} s "
                    "(the times must not decrease)")
    return None


def arm_torque(t: float, times: Sequence[float], torques: Sequence[float]) -> float:
    """The profile's torque (N·m) at ``t`` (s) through the breakpoints ``(times, torques)``."""
    if t <= times[0]:
        return float(torques[0])
    for i in range(1, len(times)):
        if t < times[i]:
            s = (t - times[i - 1]) / (times[i] - times[i - 1])
            return float(torques[i - 1] + (torques[i] - torques[i - 1]) * 0.5 * (1.0 - math.cos(math.pi * s)))
    return float(torques[-1])

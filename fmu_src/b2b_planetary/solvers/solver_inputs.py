"""The solver's input checks: numbers against their allowed ranges, input samples on a time grid, a
state array against the rig's layout. Each failure is a ValueError naming the input and its range.

Layer: solvers (solvers and references). Uses: geometry, models, runtime.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..geometry.kinematics import RAD_S_PER_RPM
from ..models.model import MOTOR_DOF
from ..runtime.newmark import I_T, I_TQ, I_U, I_W, StateLayout

#: Default internal step (s). Convergence study (README "Internal step", tests/test_convergence.py):
#: at 1500 rpm and 100 N·m the spectral lines below 2.5 kHz are within 0.12 % of the largest line
#: of a dt = 2.5e-6 s reference (4e-5: 0.28 %, 1e-5: 0.03 %).
DEFAULT_DT = 2e-5

#: The two inputs of each layout: the prescribed speed (rad/s), then the load torque (N·m).
INPUT_NAMES = {"back-to-back": ("motor_speed", "arm_torque"), "single-stage": ("input_speed", "output_torque")}

#: Motor speeds the model accepts (rad/s): 0 to 5000 rpm, one sense of rotation (the mesh
#: phase direction and the loaded flanks assume it).
MOTOR_SPEED_RANGE = (0.0, 5000.0 * RAD_S_PER_RPM)


def check_number(name: str, value: float, lo: float, hi: float, unit: str) -> float:
    """``value`` as a float in [lo, hi] (``unit``), or ValueError naming ``name`` and the range."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in [{lo:g}, {hi:g}] {unit}, got {value!r}") from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name} = {v!r} {unit} is outside the allowed range [{lo:g}, {hi:g}] {unit}")
    return v


def check_samples(t_grid: np.ndarray, samples: dict[str, tuple[np.ndarray, tuple[float, float], str]]) -> None:
    """Every sample of each named input (array, (lo, hi), unit) within its range, and ``t_grid`` (s)
    starting at 0 and strictly increasing; ValueError naming the first bad sample and its time."""
    for name, (arr, (lo, hi), unit) in samples.items():
        bad = ~(np.isfinite(arr) & (arr >= lo) & (arr <= hi))
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"{name} = {float(arr[i])!r} at t = {float(t_grid[i]):g} s is outside the allowed range "
                             f"[{lo:g}, {hi:g}] {unit}")
    if t_grid.ndim != 1 or t_grid.size < 2 or t_grid[0] != 0.0 or np.any(np.diff(t_grid) <= 0):
        raise ValueError("t_grid must start at 0 and increase strictly")


def check_state(state: np.ndarray, layout: StateLayout, motor_speed_range: tuple[float, float],
                arm_torque_range: tuple[float, float], motor_dof: int = MOTOR_DOF,
                names: tuple[str, str] = INPUT_NAMES["back-to-back"]) -> np.ndarray:
    """``state`` as a contiguous float state array of ``layout``, or ValueError (size, finiteness, ranges
    of its motor speed rad/s and arm torques N·m, the prescribed motor coordinate)."""
    st = np.asarray(state, dtype=float)
    if st.shape != (layout.size,):
        raise ValueError(f"state must be a float array of length {layout.size}, got shape {st.shape}")
    if not np.all(np.isfinite(st)):
        raise ValueError("state holds non-finite values")
    if st[I_T] < 0.0:
        raise ValueError(f"state time must be >= 0, got {st[I_T]!r}")
    check_number(names[0], st[I_W], *motor_speed_range, "rad/s")
    check_number(names[1], st[I_TQ], *arm_torque_range, "N.m")
    check_number("state damping torque", st[layout.damp], *arm_torque_range, "N.m")
    if st[I_U + motor_dof] != 0.0:
        raise ValueError("state: the motor coordinate must be 0 (it is prescribed)")
    return np.ascontiguousarray(st)


def sample_input(name: str, value: float | Callable[[float], float], t: np.ndarray) -> np.ndarray:
    """``value`` (a number, or a callable of time, vectorised or not) sampled at the times ``t`` (s)."""
    if callable(value):
        try:
            vals = np.asarray(value(t), dtype=float)
            if vals.shape != t.shape:
                raise ValueError
        except Exception:  # not vectorised: call point by point
            vals = np.array([float(value(float(ti))) for ti in t])
        return vals
    try:
        return np.full(t.shape, float(value))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a callable of time, got {value!r}") from None

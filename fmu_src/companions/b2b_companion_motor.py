"""A speed-controlled DC motor: PI speed controller on the electromagnetic torque, rotor inertia, load torque.

Equations (SI units)::

    J·dw/dt = T_em − T_load                 rotor (w: shaft speed, rad/s; J: rotor inertia, kg·m²)
    dz/dt   = w_set − w                     integral of the speed error (rad)
    T_em    = kp·(w_set − w) + ki·z         PI speed controller (ideal current loop: torque as commanded)
    i       = T_em / k_t,  u = R·i + k_t·w  armature current and voltage (DC machine, k_e = k_t, no inductance)
    P_el    = u·i = T_em·w + R·i²           electrical power drawn

The model is linear in the state (w, z) and the inputs (w_set, T_load), and over a communication step the
inputs are held (zero-order hold): the step is the exact solution (matrix exponential of the augmented
system), for any step size. No torque limit: the controller is linear (a limit would make the dip after a
large load step depend on it; the checks stay in the linear range).

Pure: numpy/scipy only. Used by the motor FMU (``speed_controlled_motor_fmu.py``) and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class PIMotor:
    """Parameters: ``inertia`` J (kg·m²), ``kp`` (N·m·s/rad), ``ki`` (N·m/rad), ``torque_constant`` k_t
    (N·m/A), ``resistance`` R (Ω)."""

    inertia: float
    kp: float
    ki: float
    torque_constant: float
    resistance: float
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of dx/dt = A·x + B·u, x = (w, z), u = (w_set, T_load)."""
        j, kp, ki = self.inertia, self.kp, self.ki
        a = np.array([[-kp / j, ki / j], [-1.0, 0.0]])
        b = np.array([[kp / j, -1.0 / j], [1.0, 0.0]])
        return a, b

    def transition(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma) with x(t + h) = Phi·x(t) + Gamma·u for inputs held over the step of ``h`` s."""
        hit = self._cache.get(h)
        if hit is None:
            a, b = self.matrices()
            aug = np.zeros((4, 4))
            aug[:2, :2], aug[:2, 2:] = a, b
            e = expm(aug * h)
            hit = self._cache[h] = (e[:2, :2].copy(), e[:2, 2:].copy())
        return hit

    def equilibrium(self, w_set: float, t_load: float) -> np.ndarray:
        """The steady state under constant ``w_set`` and ``t_load``: T_em = T_load."""
        if self.ki > 0.0:
            return np.array([w_set, t_load / self.ki])
        return np.array([w_set - t_load / self.kp, 0.0])  # P control: the speed droops

    def step(self, x: np.ndarray, w_set: float, t_load: float, h: float) -> np.ndarray:
        """The state ``h`` s after ``x`` with ``w_set`` and ``t_load`` held."""
        phi, gamma = self.transition(h)
        return phi @ x + gamma @ np.array([w_set, t_load])

    def torque(self, x: np.ndarray, w_set: float) -> float:
        """Electromagnetic torque T_em (N·m)."""
        return float(self.kp * (w_set - x[0]) + self.ki * x[1])

    def electrical_power(self, torque: float, speed: float) -> tuple[float, float]:
        """(armature current in A, electrical power in W) for ``torque`` (N·m) at ``speed`` (rad/s)."""
        i = torque / self.torque_constant
        return i, torque * speed + self.resistance * i * i

"""What the coupled system should do, derived independently of the FMUs: the gearbox's reflected inertia
from the model library's rigid-body mode, the PI design rule, the closed-loop responses of the motor with that
inertia, the recirculated power; and the signal measures the system job reports.

Motor + gearbox at low frequency (below the gearbox's first elastic mode, 432 Hz at 100 N·m): the gearbox is
its rigid-body mode, an inertia J_refl on the motor shaft, so with J = J_rotor + J_refl::

    J·dw/dt = kp·(w_set − w) + ki·∫(w_set − w) dt − T_ext,   closed loop  J·s² + kp·s + ki.

The design rule puts a double pole at s = −1/tau: kp = 2·J/tau, ki = J/tau². Then a set-point step of size
dw gives ``w − w0 = dw·(1 − (1 − t/tau)·exp(−t/tau))`` (peak 1 + e⁻² at t = 2·tau) and a load-torque step
dT on the motor shaft a dip ``dT/J · t·exp(−t/tau)`` (deepest, dT·tau/(e·J), at t = tau).

Layer: jobs (the system job). Uses: base (signal); b2b_planetary (public API, design, geometry); numpy, scipy.
"""

from __future__ import annotations

import math

import numpy as np

from b2b_planetary.design.system_design import controller_gains, reflected_inertia

from .. import signal as sig

__all__ = ["reflected_inertia", "controller_gains", "setpoint_step_response", "load_step_response",
           "recirculated_power", "moving_average", "mesh_lines", "band_rms"]


def _closed_loop(num: list[float], inertia: float, kp: float, ki: float, t: np.ndarray) -> np.ndarray:
    from scipy.signal import lti, step

    t = np.asarray(t, dtype=float)
    fine = np.linspace(0.0, max(float(t.max()), 1e-12), 20001)  # step() needs an even grid; then interpolate
    _, y = step(lti(num, [inertia, kp, ki]), T=fine)
    return np.interp(t, fine, y)


def setpoint_step_response(t: np.ndarray, inertia: float, kp: float, ki: float) -> np.ndarray:
    """Speed change per unit set-point step at times ``t`` (s) after it, for any gains (not only the design)."""
    return _closed_loop([kp, ki], inertia, kp, ki, t)


def load_step_response(t: np.ndarray, inertia: float, kp: float, ki: float) -> np.ndarray:
    """Speed change (rad/s) per N·m of a load-torque step on the motor shaft, ``t`` s after it (negative: a dip)."""
    return -_closed_loop([1.0, 0.0], inertia, kp, ki, t)


def recirculated_power(test_sun_mesh_forces: np.ndarray, motor_speed: np.ndarray, rig=None) -> np.ndarray:
    """Power (W) the sun shaft carries around the loop: the test set's sun–planet mesh forces (N, one column
    per planet) times the sun base radius, times the shaft speed (rad/s)."""
    from b2b_planetary import DEFAULT_RIG
    from b2b_planetary.geometry.gear_geometry import set_geometry

    rb_sun = set_geometry(DEFAULT_RIG if rig is None else rig).rb_sun
    return np.abs(np.sum(test_sun_mesh_forces, axis=1)) * rb_sun * motor_speed


def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (ends use what is there): removes ripple faster than n·dt."""
    n = max(int(n), 1)
    kernel = np.ones(n)
    num = np.convolve(x, kernel, mode="same")
    den = np.convolve(np.ones_like(x), kernel, mode="same")
    return num / den


def mesh_lines(x: np.ndarray, fs: float, fc: float, teeth_ring: int, harmonics: tuple[int, ...] = (1, 2, 3), *,
               exact: bool = True, half_width_orders: int = sig.NEAR_HALF_WIDTH_ORDERS
               ) -> dict[int, tuple[float, float]]:
    """{k: (freq Hz, peak amplitude)} of the line at k·fm (fm = Z_r·fc, carrier order k·Z_r) in the spectrum of
    ``x`` (harness.signal conventions: Hann, one-sided peak amplitude); ``exact=False``: the largest line within
    ``half_width_orders`` of it (the ring accelerometers see k·fm as sidebands at multiples of N·fc).

    Torsional quantities (motor speed and torque) take ``exact``: a line a few orders off k·fm there is not the
    mesh (at a coarse communication step it is an alias of a high mesh harmonic)."""
    spec = sig.amplitude_spectrum(x, fs)
    fm, hw = teeth_ring * fc, half_width_orders * fc
    out = {}
    for k in harmonics:
        if (k * fm + hw) >= fs / 2:
            out[k] = (math.nan, math.nan)
        elif exact:
            out[k] = sig.line_at_order(spec, fc, k * teeth_ring)
        else:
            out[k] = sig.largest_line(spec, k * fm - hw, k * fm + hw)
    return out


def band_rms(x: np.ndarray, fs: float, f_max: float) -> float:
    """RMS (signal units) of ``x`` between 0 (mean removed) and ``f_max`` Hz: a band every communication step
    resolves, so runs at different steps compare like with like (what lies above fs/2 folds into it as aliases)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    spec = np.fft.rfft(x)
    freq = np.fft.rfftfreq(x.size, d=1.0 / fs)
    power = np.abs(spec) ** 2 / x.size**2
    power[1 : (x.size + 1) // 2] *= 2.0  # one-sided
    return float(np.sqrt(np.sum(power[(freq > 0) & (freq <= f_max)])))

"""Rigid-body kinematics of the rig (ring still, as in the back-to-back loop)."""

from __future__ import annotations

import math

from .parameters import DEFAULT_RIG, Rig

__all__ = ["carrier_frequency", "mesh_frequency", "planet_pass_frequency", "RAD_S_PER_RPM", "RPM_PER_RAD_S"]

#: Speed units: rad/s per rpm, and its inverse (the FMU's rpm display unit).
RAD_S_PER_RPM = math.pi / 30.0
RPM_PER_RAD_S = 30.0 / math.pi


def carrier_frequency(motor_speed: float, rig: Rig = DEFAULT_RIG) -> float:
    """Carrier rotation frequency (Hz) for a sun speed ``motor_speed`` (rad/s): f_s/(1 + Z_r/Z_s)."""
    return motor_speed / (2.0 * math.pi) / (1.0 + rig.teeth_ring / rig.teeth_sun)


def mesh_frequency(motor_speed: float, rig: Rig = DEFAULT_RIG) -> float:
    """Gear mesh frequency (Hz): Z_r·f_c."""
    return rig.teeth_ring * carrier_frequency(motor_speed, rig)


def planet_pass_frequency(motor_speed: float, rig: Rig = DEFAULT_RIG) -> float:
    """Planet-pass frequency (Hz) seen by a sensor fixed on the ring: N·f_c."""
    return rig.n_planets * carrier_frequency(motor_speed, rig)

"""Rigid-body kinematics of the rig (ring still, as in the back-to-back loop) and of a single stage (Willis), and
the quasi-static mesh load of a torque.

Layer: geometry (gear geometry and tooth contact). Uses: rig, geometry."""

from __future__ import annotations

import math

from ..rig.parameters import DEFAULT_RIG, Rig
from .gear_geometry import set_geometry

__all__ = ["carrier_frequency", "mesh_frequency", "planet_pass_frequency", "RAD_S_PER_RPM", "RPM_PER_RAD_S",
           "mesh_load", "arm_torque_at_mesh_load", "stage_kinematics", "stage_sigma", "stage_lever"]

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


def mesh_load(arm_torque: float, n_planets: float, rb_ring: float) -> float:
    """Quasi-static normal force (N) of every mesh under ``arm_torque`` (N·m): T/(N·r_br), one
    planet's share of the ring torque on the ring's base circle (``rb_ring``, m). The one
    definition: the compiled sensor model calls it too."""
    return arm_torque / (n_planets * rb_ring)


def arm_torque_at_mesh_load(force: float, n_planets: float, rb_ring: float) -> float:
    """The arm torque (N·m) at which every mesh carries ``force`` (N): the inverse of :func:`mesh_load`."""
    return force * n_planets * rb_ring


def stage_kinematics(rig: Rig) -> dict[str, float]:
    """Rotation (rad) of each member of a single stage per rad of its input member, the fixed one still
    (Willis: r_bs·theta_s + r_br·theta_r = (r_bs + r_br)·theta_c, the base radii standing for the teeth)."""
    geo = set_geometry(rig)
    rbs, rbr = geo.rb_sun, geo.rb_ring
    fixed, driven = rig.stage_fixed, rig.stage_input
    theta = {fixed: 0.0, driven: 1.0}
    free = ({"carrier", "ring", "sun"} - {fixed, driven}).pop()
    if free == "carrier":
        theta["carrier"] = (rbs * theta["sun"] + rbr * theta["ring"]) / (rbs + rbr)
    elif free == "sun":
        theta["sun"] = ((rbs + rbr) * theta["carrier"] - rbr * theta["ring"]) / rbs
    else:
        theta["ring"] = ((rbs + rbr) * theta["carrier"] - rbs * theta["sun"]) / rbr
    return theta


def stage_sigma(rig: Rig) -> float:
    """Loaded-flank sign of a single stage: that of a positive (driving) torque on the input member. Statics of
    the deflections (``lateral_torsional``): the meshes (force F > 0 each) need σ·N·F·r_bs on the sun, σ·N·F·r_br
    on the ring and −σ·N·F·(r_bs + r_br) on the carrier, so sun or ring input: σ = +1, carrier input: σ = −1."""
    return -1.0 if rig.stage_input == "carrier" else 1.0


def stage_lever(rig: Rig, member: str) -> float:
    """Radius (m) at which the N meshes' force carries a stage member's torque: T = N·F·lever (r_bs for the
    sun, r_br for the ring, r_bs + r_br for the carrier, which reacts both meshes)."""
    geo = set_geometry(rig)
    return {"sun": geo.rb_sun, "ring": geo.rb_ring, "carrier": geo.rb_sun + geo.rb_ring}[member]

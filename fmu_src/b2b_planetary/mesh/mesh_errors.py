"""Manufacturing errors as displacement excitations along the lines of action (docs/model.md §2,
"Manufacturing errors"): planet pin position errors (Gu & Velex 2012), run-out of the sun, ring and
carrier (Chaari et al.), a single-pitch error of one tooth (Inalpolat & Kahraman 2010).

Each mesh ``j`` gets an error displacement ``e_j`` (m) along its line of action, positive for extra
interference: the mesh spring sees ``delta_eff = delta + e_j`` (``delta = G·x``). With ``sigma`` the
set's loaded-flank sign, ``alpha`` the mesh's operating pressure angle, ``psi_n`` planet n's angle in
the carrier frame and ``theta`` absolute rotations (rad)::

    pin error e_n (tangential, + in the sense of rotation):  -sigma·cos(alpha)·e_n      (both meshes)
    sun run-out E, phase phi:       sigma·E·sin(theta_s - theta_c + phi - psi_n + sigma·alpha_sp)
    ring run-out E, phase phi:      sigma·E·sin(theta_r - theta_c + phi - psi_n - sigma·alpha_rp)
    carrier run-out E, phase phi:  -sigma·E·sin(phi - psi_n ± sigma·alpha)  (+ sun mesh, - ring mesh)
    pitch error p of tooth k:        p·pulse(tooth k's angle from planet n's line of centres)

The pulse is a trapezoid in tooth pitches of the member: base = the contact ratio ``eps``, top =
``2 - eps`` (the tooth enters and leaves through ``eps - 1`` pitches of double contact, where it
shares the load with its neighbour). A planet tooth moved along the pitch circle loads one flank and
unloads the other, and the sun and ring meshes load opposite flanks of a planet: +p at the sun
mesh, -p at the ring mesh.

Per mesh the errors are a row of :data:`N_COEFS` numbers (``COEF_*`` columns) and three coordinates
(:data:`DOF_RUNOUT`, :data:`DOF_PITCH`, :data:`DOF_CARRIER`), so that the kernels evaluate them
from the gear angles for any number of meshes.

Layer: mesh (mesh laws and tables). Uses: rig.
"""

from __future__ import annotations

import math

import numpy as np

from ..rig.parameters import SetErrors

__all__ = ["error_tables", "error_displacement", "mesh_errors", "N_COEFS"]

#: Columns of a mesh's error row.
COEF_OFFSET = 0        # m, constant: pin position and carrier run-out
COEF_RUNOUT = 1        # m, signed amplitude of the central member's run-out
COEF_RUNOUT_PHASE = 2  # rad
COEF_PITCH = 3         # m, signed single-pitch error
COEF_PITCH_ANGLE = 4   # rad, the tooth's angle at the line of centres: 2πk/Z - psi_n (- π: planet, sun side)
COEF_TEETH = 5         # teeth of the member with the pitch error
COEF_HALF_BASE = 6     # pitches, half the pulse's base
COEF_HALF_TOP = 7      # pitches, half the pulse's top
N_COEFS = 8
#: Columns of a mesh's error coordinates.
DOF_RUNOUT, DOF_PITCH, DOF_CARRIER = 0, 1, 2


def error_displacement(theta_runout: float, theta_pitch: float, theta_carrier: float, c) -> float:
    """Error displacement (m) of one mesh with error row ``c`` at the absolute angles (rad) of its
    central member, of the member with the pitch error and of its carrier."""
    e = c[COEF_OFFSET]
    if c[COEF_RUNOUT] != 0.0:
        e += c[COEF_RUNOUT] * math.sin(theta_runout - theta_carrier + c[COEF_RUNOUT_PHASE])
    if c[COEF_PITCH] != 0.0:
        x = theta_pitch - theta_carrier + c[COEF_PITCH_ANGLE]
        x -= 2.0 * math.pi * math.floor(x / (2.0 * math.pi) + 0.5)  # wrap to [-pi, pi)
        y = abs(x) * c[COEF_TEETH] / (2.0 * math.pi)  # pitches from the line of centres
        hb, ht = c[COEF_HALF_BASE], c[COEF_HALF_TOP]
        if y <= ht:
            e += c[COEF_PITCH]
        elif y < hb:
            e += c[COEF_PITCH] * (hb - y) / (hb - ht)
    return e


def mesh_errors(theta: np.ndarray, coefs: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """(meshes,) error displacements (m) at the absolute angles ``theta`` (rad, per coordinate)."""
    return np.array([error_displacement(theta[d[DOF_RUNOUT]], theta[d[DOF_PITCH]], theta[d[DOF_CARRIER]], c)
                     for c, d in zip(coefs, dofs, strict=True)])


def _pulse_widths(contact_ratio: float) -> tuple[float, float]:
    """(half base, half top) of the pitch-error pulse (pitches) for a mesh of ``contact_ratio``."""
    half_base = 0.5 * contact_ratio
    return half_base, min(max(1.0 - half_base, 0.0), half_base)


def error_tables(errors: tuple[SetErrors, ...], mesh_dofs: np.ndarray, mesh_coefs: np.ndarray,
                 is_ring_mesh: np.ndarray, planet_angles: np.ndarray, pressure_angles: tuple[float, float],
                 contact_ratios: tuple[float, float], teeth: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(coefs (meshes, N_COEFS), dofs (meshes, 3) int) of the sets' ``errors`` (one per set, in set order).

    ``mesh_dofs``/``mesh_coefs``: the model's mesh projections (central member, planet, carrier; the
    central member's coefficient is the set's loaded-flank sign); ``is_ring_mesh``: (meshes,) bool;
    ``planet_angles``: (sets, N) rad; ``pressure_angles``, ``contact_ratios``: (sun–planet,
    ring–planet); ``teeth``: (Z_s, Z_p, Z_r). A planet's coordinate sits ``3 + n`` after its carrier's.
    """
    n_mesh = mesh_dofs.shape[0]
    coefs = np.zeros((n_mesh, N_COEFS))
    dofs = np.array(mesh_dofs[:, [0, 0, 2]], dtype=np.int64)  # the pitch member defaults to the central one
    carriers = sorted(set(int(c) for c in mesh_dofs[:, 2]))
    if len(errors) != len(carriers):
        raise ValueError(f"errors must hold one SetErrors per set ({len(carriers)}), got {len(errors)}")
    zs, zp, zr = teeth  # the Rig has checked the errors against its planet and tooth counts
    for j in range(n_mesh):
        centre, planet, carrier = (int(d) for d in mesh_dofs[j])
        s, n = carriers.index(carrier), planet - carrier - 3
        err, sig, ring = errors[s], float(mesh_coefs[j, 0]), bool(is_ring_mesh[j])
        psi = float(planet_angles[s, n])
        alpha = pressure_angles[int(ring)]
        lean = -sig * alpha if ring else sig * alpha  # the line of action's tilt from the tangent
        offset = -sig * math.cos(alpha) * err.planet_position[n] if err.planet_position else 0.0
        if err.carrier_runout:
            offset -= sig * err.carrier_runout * math.sin(err.carrier_runout_phase - psi + lean)
        coefs[j, COEF_OFFSET] = offset
        runout, phase = (err.ring_runout, err.ring_runout_phase) if ring else (err.sun_runout, err.sun_runout_phase)
        if runout:
            coefs[j, COEF_RUNOUT] = sig * runout
            coefs[j, COEF_RUNOUT_PHASE] = phase - psi + lean
        member = err.pitch_error_member
        if err.pitch_error:
            if member == "sun" and not ring:
                z, angle, sign = zs, 0.0, 1.0
            elif member == "ring" and ring:
                z, angle, sign = zr, 0.0, 1.0
            elif member == f"planet{n + 1}":
                z, angle, sign = zp, (0.0 if ring else -math.pi), (-1.0 if ring else 1.0)
                dofs[j, DOF_PITCH] = planet
            else:
                continue
            coefs[j, COEF_PITCH] = sign * err.pitch_error
            coefs[j, COEF_PITCH_ANGLE] = 2.0 * math.pi * err.pitch_error_tooth / z + angle - psi
            coefs[j, COEF_TEETH] = z
            coefs[j, COEF_HALF_BASE], coefs[j, COEF_HALF_TOP] = _pulse_widths(contact_ratios[int(ring)])
    return coefs, dofs

"""ISO 6336-1:2006 method B tooth stiffness (clause 9): single stiffness c' and mesh stiffness c_gamma_alpha.

Units as in the standard: N/(mm·µm) per unit face width, loads in N/mm. Spur gears (beta = 0).

Layer: geometry (gear geometry and tooth contact). Uses: rig, geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..rig.parameters import DEFAULT_RIG, Rig
from .gear_geometry import mesh_geometry, set_geometry
from .kinematics import mesh_load

__all__ = ["IsoStiffness", "single_stiffness_theoretical", "iso_stiffness"]

# Eq. (91) coefficients of the minimum flexibility q' (mm·µm/N).
_C = (0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182)


def single_stiffness_theoretical(z1: int, z2: int | None, x1: float, x2: float) -> float:
    """c'_th = 1/q' (N/(mm·µm)); ``z2=None`` for an internal wheel (ISO: z_n2 -> infinity)."""
    c1, c2, c3, c4, c5, c6, c7, c8, c9 = _C
    inv_z2 = 0.0 if z2 is None else 1.0 / z2
    q = (c1 + c2 / z1 + c3 * inv_z2 + c4 * x1 + c5 * x1 / z1 + c6 * x2 + c7 * x2 * inv_z2
         + c8 * x1**2 + c9 * x2**2)
    return 1.0 / q


@dataclass(frozen=True)
class IsoStiffness:
    """ISO 6336-1 method B stiffnesses of one mesh."""

    c_th: float        # theoretical single stiffness (N/(mm·µm))
    c_single: float    # c' = c_th·C_M·C_R·C_B (·load factor when F_t/b < 100 N/mm)
    c_mesh: float      # c_gamma_alpha = c'(0.75 eps_alpha + 0.25)
    contact_ratio: float
    load_per_width: float  # F_t/b (N/mm) used for the light-load factor

    def per_metre(self, face_width: float) -> tuple[float, float]:
        """(single, mesh) stiffness in N/m for ``face_width`` (m): 1 N/(mm·µm) = 1e9 N/m per m of width."""
        return self.c_single * face_width * 1e9, self.c_mesh * face_width * 1e9


def iso_stiffness(mesh: str, arm_torque: float | None = None, rig: Rig | None = None) -> IsoStiffness:
    """ISO 6336-1 method B c' and c_gamma_alpha of ``mesh`` ("sun-planet" or "ring-planet").

    C_M = 0.8 (measured vs theoretical), C_R = 1 (solid blanks), C_B from the basic rack
    (h_fP/m, alpha_P). ``arm_torque`` (N·m): applies the light-load factor (F_t·K_A/b / 100)^0.25
    when F_t/b < 100 N/mm (K_A = 1); None: no load factor (the standard's nominal c').
    """
    rig = rig or DEFAULT_RIG
    g = rig.gears
    geo = set_geometry(rig)
    mg = mesh_geometry(rig, mesh)
    if mesh == "sun-planet":
        c_th = single_stiffness_theoretical(rig.teeth_sun, rig.teeth_planet, g.x_sun, g.x_planet)
    else:
        c_th = single_stiffness_theoretical(rig.teeth_planet, None, g.x_planet, geo.x_ring)
    c_b = (1.0 + 0.5 * (1.2 - g.dedendum)) * (1.0 - 0.02 * (20.0 - math.degrees(g.pressure_angle)))
    c1 = c_th * 0.8 * 1.0 * c_b
    load = math.inf
    if arm_torque is not None:
        # Tangential force at the reference circle: F_t = F_n cos(alpha) (N), per mm of face width.
        f_n = mesh_load(arm_torque, rig.n_planets, geo.rb_ring)
        load = f_n * math.cos(g.pressure_angle) / (g.face_width * 1e3)
        if load < 100.0:
            c1 *= (load / 100.0) ** 0.25
    eps = mg.contact_ratio
    return IsoStiffness(c_th=c_th, c_single=c1, c_mesh=c1 * (0.75 * eps + 0.25), contact_ratio=eps,
                        load_per_width=load)

"""Modal analysis at the mean mesh stiffness (paper's ref. [18]: modal kinetic and strain energy
distributions).

Layer: modes (modes and load paths). Uses: rig, mesh, models."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..mesh.mesh_law import MeshLaw
from ..mesh.mesh_tables import default_mesh_law
from ..models.model import COORDINATE_NAMES, SPRING_NAMES, build_model, spring_names
from ..rig.parameters import DEFAULT_RIG, Rig

__all__ = ["ModalResult", "modal_analysis", "natural_frequencies", "torsional_limit"]


@dataclass(frozen=True)
class ModalResult:
    """Modes of the free system, n = 2·(3 + N) DOF (motor coordinate free: the rigid-body mode is
    kept); the names default to the paper's rig's (N = 3), :func:`modal_analysis` gives the rig's."""

    frequencies: np.ndarray      # (n,) Hz, ascending; the rigid-body mode is ~0
    shapes: np.ndarray           # (n coords, n modes), mass-normalised, x-coordinates
    kinetic_share: np.ndarray    # (n modes, n coordinates), rows sum to 1
    strain_share: np.ndarray     # (n modes, len(spring_names) springs), rows sum to 1 (0 for rigid)
    mesh_stiffness: np.ndarray   # (4N,) N/m, the mean mesh stiffness used
    coordinate_names: tuple[str, ...] = COORDINATE_NAMES
    spring_names: tuple[str, ...] = SPRING_NAMES


def modal_analysis(arm_torque: float = 100.0, rig: Rig | None = None, mesh_law: MeshLaw | None = None) -> ModalResult:
    """Natural frequencies and modal energy shares at the mean stiffness under ``arm_torque`` (N·m),
    with the weights that make that torque hung on the arm when ``rig.hung_mass``."""
    rig = DEFAULT_RIG if rig is None else rig
    law = default_mesh_law(rig) if mesh_law is None else mesh_law
    if not (np.isfinite(arm_torque) and arm_torque >= 0):
        raise ValueError(f"arm_torque must be a finite torque >= 0 N.m, got {arm_torque!r}")
    model = build_model(rig, law)
    k_mesh = model.damping_mesh_stiffness(law, arm_torque)
    kk = model.stiffness_matrix(k_mesh)
    mass = model.mass_at(arm_torque)
    mm = np.diag(mass)
    lam, shapes = scipy.linalg.eigh(kk, mm)
    # round-off of the rigid-body eigenvalue is ~1e-16·max; the hung-mass ring mode (38 Hz at 900 N·m) at ~1e-7·max
    lam = np.where(np.abs(lam) < 1e-12 * lam.max(), 0.0, lam)
    freqs = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
    kinetic = mass[:, None] * shapes**2
    kinetic_share = (kinetic / kinetic.sum(axis=0)).T
    # strain energy per spring element: shafts/supports between coordinates, then the 12 meshes
    r = model.radii
    theta = shapes / r[:, None]
    names = model.coordinate_names
    at = {name: theta[names.index(name)] for name in ("reaction_sun", "test_sun", "reaction_carrier", "test_carrier",
                                                      "reaction_ring", "test_ring")}
    springs = [
        rig.k_sun_shaft * (at["reaction_sun"] - at["test_sun"]) ** 2,
        rig.k_carrier_shaft * (at["reaction_carrier"] - at["test_carrier"]) ** 2,
        rig.k_test_ring_support * at["test_ring"] ** 2,
        rig.k_reaction_ring_support * at["reaction_ring"] ** 2,
    ]
    mesh_def = model.projection @ shapes
    springs.extend(k_mesh[j] * mesh_def[j] ** 2 for j in range(len(k_mesh)))
    strain = np.array(springs).T  # (modes, springs)
    total = strain.sum(axis=1, keepdims=True)
    strain_share = np.divide(strain, total, out=np.zeros_like(strain), where=total > 1e-12 * total.max())
    return ModalResult(frequencies=freqs, shapes=shapes, kinetic_share=kinetic_share,
                       strain_share=strain_share, mesh_stiffness=k_mesh, coordinate_names=names,
                       spring_names=spring_names(model.n_planets))


def natural_frequencies(arm_torque: float = 100.0, rig: Rig | None = None,
                        mesh_law: MeshLaw | None = None) -> np.ndarray:
    """Natural frequencies (Hz, ascending, the rigid-body mode included) under ``arm_torque`` (N·m)."""
    return modal_analysis(arm_torque, rig, mesh_law).frequencies


def torsional_limit(rig: Rig, mesh_law: MeshLaw, arm_torque: float = 100.0) -> np.ndarray:
    """The natural frequencies (Hz, ascending) the lateral–torsional model tends to when every bearing and
    pin stiffness grows without bound: the torsional model's (``model.py`` + this module) of the same
    back-to-back rig, whose carriers carry the planets' orbital inertia N·m_p·a² (``model.carrier_inertia``:
    held on their pins, the planets' centres turn with the carrier)."""
    if rig.layout != "back-to-back":
        raise ValueError("torsional_limit: the torsional model (model.py) is the back-to-back rig's only")
    return natural_frequencies(arm_torque, dataclasses.replace(rig, model="torsional"), mesh_law)

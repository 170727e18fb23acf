"""The natural frequencies of the gearbox an FMU stands for: its rig under FMU parameters (the model
description's start values, then the caller's) and the mesh table it ships, through b2b_planetary's modal
analysis. The sweep's Campbell diagram (:mod:`harness.sweep.figures`) and the system report
(:mod:`harness.system.job`) both draw them.

Layer: fmu (the FMU plumbing). Uses: fmu (archive, checks); b2b_planetary (public API, solvers); numpy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .archive import fmu_mesh_law
from .checks import model_description

__all__ = ["gearbox_rig", "fmu_natural_frequencies"]


def gearbox_rig(fmu: Path, parameters: dict[str, float], mesh_law=None, what: str = "the mesh table"):
    """The rig (b2b_planetary.Rig) an FMU stands for under the FMU ``parameters`` (on top of its start
    values): hung_mass, arm_length, ... change the reaction ring's inertia, so the natural frequencies.
    ``mesh_law``: the FMU's (default: loaded from it; ``what`` names what needs it when it has none)."""
    from b2b_planetary.solvers.solver import solver_for

    starts = {v.name: float(v.start) for v in model_description(Path(fmu)).modelVariables
              if v.causality == "parameter" and v.start not in (None, "")}
    law = mesh_law if mesh_law is not None else fmu_mesh_law(fmu, what)
    return solver_for({**starts, **parameters}, mesh_law=law).rig


def fmu_natural_frequencies(fmu: Path, torques: list[float], parameters: dict[str, float] | None = None,
                            what: str = "the mesh table") -> dict[float, np.ndarray]:
    """Natural frequencies (Hz, rigid-body mode dropped) at each torque (N·m), from the mesh table the FMU
    ships (so they belong to the FMU's mesh law) and its rig under ``parameters`` (the gearbox's). ``what``
    names what needs the mesh table, in the error when the FMU has none."""
    from b2b_planetary import natural_frequencies

    law = fmu_mesh_law(fmu, what)
    rig = gearbox_rig(fmu, parameters or {}, law)
    return {tq: np.asarray(natural_frequencies(tq, rig=rig, mesh_law=law))[1:] for tq in torques}

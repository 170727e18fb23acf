"""Back-to-back planetary gearbox dynamics (Hammami et al.): a torsional model of 2·(3 + N) DOF for
N planets per set (12 on the paper's rig).

Public API: :func:`simulate`, :class:`Solver`, :func:`natural_frequencies`,
:func:`modal_analysis`, the rig parameters (:class:`Rig`, read from a gearbox file by
:func:`load_gearbox`) and the mesh laws.

Layer: the public API, above the layers. Uses: rig, geometry, mesh, models, modes, solvers, gearbox.
"""

from .gearbox.gearbox_file import GearboxFileError, gearbox_toml, load_gearbox
from .geometry.iso6336 import iso_stiffness
from .geometry.kinematics import carrier_frequency, mesh_frequency, planet_pass_frequency
from .mesh.mesh_law import AnalyticMeshLaw, MeshLaw, MeshTable, TabulatedMeshLaw, constant_mesh_law
from .mesh.mesh_tables import effective_contact_ratio, load_sharing, ltca_mesh_law, mesh_load, mesh_stiffness
from .models.model import (
    COORDINATE_NAMES,
    MESH_NAMES,
    SPRING_NAMES,
    build_model,
    coordinate_names,
    mesh_names,
    mesh_phasing,
)
from .modes.modal import ModalResult, modal_analysis, natural_frequencies
from .rig.parameters import DEFAULT_RIG, ISO6336_TORQUE_LIMIT, GearData, Rig, SensorParams
from .solvers.sensors import output_names
from .solvers.solver import DEFAULT_DT, OUTPUT_NAMES, OUTPUT_UNITS, Solver, SolverError, default_mesh_law, simulate

__version__ = "0.1.0"

__all__ = [
    "AnalyticMeshLaw", "COORDINATE_NAMES", "DEFAULT_DT", "DEFAULT_RIG", "GearData", "ISO6336_TORQUE_LIMIT",
    "MESH_NAMES", "MeshLaw", "MeshTable", "ModalResult", "OUTPUT_NAMES", "OUTPUT_UNITS", "Rig", "SPRING_NAMES",
    "SensorParams", "Solver", "SolverError", "TabulatedMeshLaw", "build_model", "carrier_frequency",
    "constant_mesh_law", "default_mesh_law", "mesh_frequency", "modal_analysis", "natural_frequencies",
    "planet_pass_frequency", "simulate", "mesh_stiffness", "effective_contact_ratio", "load_sharing",
    "ltca_mesh_law", "mesh_load", "iso_stiffness", "GearboxFileError", "gearbox_toml", "load_gearbox",
]
__all__ += ["coordinate_names", "mesh_names", "mesh_phasing", "output_names"]  # any planet count N

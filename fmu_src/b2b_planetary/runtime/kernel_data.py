"""The model's arrays by name (:class:`KernelData`, :class:`SensorData`), as the numpy reference reads
them and as ``runtime_data`` writes them into the C run time's data image, and how they travel as two
flat blobs (the Solver keeps them so; the numpy backend and the statics read views into them).

Blob layout: ``int_blob`` = [n_phase, n_delta, n_nonzero, the 19 float-field offsets, the 10
int-field offsets, then the int fields]; ``float_blob`` = the float fields in :data:`FLOAT_FIELDS`
order, then the sensor floats [angle, window width, effective mass, n_planets, rb_ring, psi (2×N), radius].
The sizes (n = 2·(3 + N) coordinates, 4·N meshes for N planets per set) are read off the blobs and
the scratch: the same compiled kernels run any planet count.

Layer: runtime (the C run time from Python). Uses: mesh, models.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..mesh.mesh_errors import N_COEFS
from ..models.model import COORDINATE_NAMES, MESH_NAMES

#: Sizes of the paper's rig (N = 3 planets per set); the kernels take theirs from the data.
N = len(COORDINATE_NAMES)
N_MESHES = len(MESH_NAMES)
#: Coordinates left after the planets are eliminated and the motor's is removed.
CORE_SIZE = 5


class KernelData(NamedTuple):
    """The model as the kernels see it (SI units, x-coordinates in m; layout of ``model.Model``).
    Shapes for the paper's rig: n = 12 coordinates, 12 meshes (2·(3 + N) and 4·N in general)."""

    mass: np.ndarray              # (12,) kg, diagonal of M without the hung mass
    damping: np.ndarray           # (12, 12) N·s/m, Rayleigh C (rewritten by the Solver per run)
    stiffness: np.ndarray         # (12, 12) N/m, shafts and ring supports
    mesh_dofs: np.ndarray         # (12, 3) int, coordinates of each mesh deflection
    mesh_coefs: np.ndarray        # (12, 3), delta_j = sum coefs·x[dofs]
    mesh_type: np.ndarray         # (12,) int, SUN_PLANET or RING_PLANET
    phase_dofs: np.ndarray        # (12, 2) int
    phase_coefs: np.ndarray       # (12, 2) mesh cycles per rad
    phase_offsets: np.ndarray     # (12,) mesh cycles
    radii: np.ndarray             # (12,) m
    rigid: np.ndarray             # (12,) m per rad of motor rotation
    force_per_torque: np.ndarray  # (12,) N per N·m of arm torque
    mass_per_torque: np.ndarray   # (12,) kg per N·m of arm torque (hung mass)
    force_table: np.ndarray       # (2, n_phase, n_delta) N, the mesh law F(phase, delta)
    delta_max: np.ndarray         # (2,) m, the tables' deflection range
    slope_table: np.ndarray       # (2, n_phase, n_delta - 1) N/m, dF/d delta per cell
    delta_nodes: np.ndarray       # (2, n_delta) m, the tables' deflection nodes
    leaves: np.ndarray            # (2N,) int, the planets: mutually uncoupled, eliminated first
    core: np.ndarray              # (CORE_SIZE,) int, the rest without the motor
    inv_radii: np.ndarray         # (12,) 1/m
    nz_rows: np.ndarray           # int, rows of the structural non-zeros of M, C, K and the meshes
    nz_cols: np.ndarray           # int, their columns
    error_coefs: np.ndarray       # (12, mesh_errors.N_COEFS), the manufacturing errors of each mesh
    error_dofs: np.ndarray        # (12, 3) int, the coordinates whose angles they depend on
    support_damping: np.ndarray   # (12, 12) N·s/m, bearings' and pins' dashpots (lateral-torsional; else 0)
    structure: np.ndarray         # (11,) int, see STRUCTURE


#: The ``structure`` ints: the width of a mesh row (3 torsional, 6 lateral-torsional), of a planet's block of
#: leaves (1, 3), whether the model is lateral-torsional, whether its accelerometers read the window, and
#: the (x, y) coordinates of the test ring and of the reaction ring (0 in the torsional model; a single stage:
#: its ring's twice), the sets (2 rig, 1 stage), the prescribed coordinate and the loaded one.
STRUCTURE = ("mesh_width", "leaf_block", "lateral_torsional", "sensor_window", "test_ring_x", "test_ring_y",
             "reaction_ring_x", "reaction_ring_y", "n_sets", "motor_dof", "load_dof")
#: Positions in ``structure`` that the numpy reference reads.
ST_LATERAL, ST_WINDOW, ST_N_SETS, ST_MOTOR, ST_LOAD = (STRUCTURE.index(k) for k in (
    "lateral_torsional", "sensor_window", "n_sets", "motor_dof", "load_dof"))


class SensorData(NamedTuple):
    """The sensor model's data (``sensors.py``, ``parameters.SensorParams``)."""

    angle: float           # rad, accelerometer position on the ring
    window_width: float    # rad, full width of the Hann window
    effective_mass: float  # kg
    n_planets: float
    rb_ring: float         # m, the radius of the mesh load (ring base radius; a stage: its output's lever)
    planet_angles: np.ndarray  # (sets, N) rad, per set
    radius: float = 0.0        # m, radius of the housing accelerometers' point (lateral-torsional)


#: KernelData fields in the order they are stored in the blobs (the C layer never looks inside).
FLOAT_FIELDS = ("mass", "damping", "stiffness", "mesh_coefs", "phase_coefs", "phase_offsets", "radii", "rigid",
                "force_per_torque", "mass_per_torque", "force_table", "delta_max", "slope_table", "delta_nodes",
                "inv_radii", "error_coefs", "support_damping")
INT_FIELDS = ("mesh_dofs", "mesh_type", "phase_dofs", "leaves", "core", "nz_rows", "nz_cols", "error_dofs",
              "structure")
_N_FLOAT, _N_INT, _HEADER = len(FLOAT_FIELDS) + 1, len(INT_FIELDS), 3  # + 1: the sensor floats


def pack_data(data: KernelData, sensor: SensorData) -> tuple[np.ndarray, np.ndarray]:
    """(float_blob, int_blob) holding ``data`` and ``sensor`` (inverse of :func:`unpack_data`)."""
    sensor_floats = np.concatenate([[sensor.angle, sensor.window_width, sensor.effective_mass, sensor.n_planets,
                                     sensor.rb_ring], np.ravel(sensor.planet_angles), [sensor.radius]])
    floats = [getattr(data, name) for name in FLOAT_FIELDS] + [sensor_floats]
    ints = [getattr(data, name) for name in INT_FIELDS]
    float_offsets = np.concatenate([[0], np.cumsum([np.size(a) for a in floats])])
    head = _HEADER + _N_FLOAT + 1 + _N_INT + 1
    int_offsets = head + np.concatenate([[0], np.cumsum([np.size(a) for a in ints])])
    n_phase, n_delta = data.force_table.shape[1:]
    int_blob = np.concatenate([[n_phase, n_delta, data.nz_rows.size], float_offsets, int_offsets,
                               *[np.ravel(a) for a in ints]]).astype(np.int64)
    float_blob = np.concatenate([np.ravel(a) for a in floats]).astype(np.float64)
    return float_blob, int_blob


def data_sizes(int_blob):
    """(coordinates, meshes) of the data in ``int_blob`` (of :func:`pack_data`)."""
    fo = int_blob[_HEADER:_HEADER + _N_FLOAT + 1]
    io = int_blob[_HEADER + _N_FLOAT + 1:_HEADER + _N_FLOAT + 1 + _N_INT + 1]
    return fo[1] - fo[0], io[2] - io[1]  # the sizes of mass and mesh_type


def unpack_data(float_blob, int_blob):
    """(KernelData, SensorData) as views into the blobs of :func:`pack_data`."""
    n_phase, n_delta = int_blob[0], int_blob[1]
    fo = int_blob[_HEADER:_HEADER + _N_FLOAT + 1]
    io = int_blob[_HEADER + _N_FLOAT + 1:_HEADER + _N_FLOAT + 1 + _N_INT + 1]
    n, n_meshes = data_sizes(int_blob)
    n_sets = int(int_blob[io[8] + ST_N_SETS])
    n_planets = n_meshes // (2 * n_sets)
    width = (fo[4] - fo[3]) // n_meshes  # of a mesh row: 3 or 6
    fb, ib = float_blob, int_blob
    data = KernelData(
        mass=fb[fo[0]:fo[1]], damping=fb[fo[1]:fo[2]].reshape((n, n)), stiffness=fb[fo[2]:fo[3]].reshape((n, n)),
        mesh_dofs=ib[io[0]:io[1]].reshape((n_meshes, width)), mesh_coefs=fb[fo[3]:fo[4]].reshape((n_meshes, width)),
        mesh_type=ib[io[1]:io[2]], phase_dofs=ib[io[2]:io[3]].reshape((n_meshes, 2)),
        phase_coefs=fb[fo[4]:fo[5]].reshape((n_meshes, 2)), phase_offsets=fb[fo[5]:fo[6]],
        radii=fb[fo[6]:fo[7]], rigid=fb[fo[7]:fo[8]], force_per_torque=fb[fo[8]:fo[9]],
        mass_per_torque=fb[fo[9]:fo[10]], force_table=fb[fo[10]:fo[11]].reshape((2, n_phase, n_delta)),
        delta_max=fb[fo[11]:fo[12]], slope_table=fb[fo[12]:fo[13]].reshape((2, n_phase, n_delta - 1)),
        delta_nodes=fb[fo[13]:fo[14]].reshape((2, n_delta)), leaves=ib[io[3]:io[4]], core=ib[io[4]:io[5]],
        inv_radii=fb[fo[14]:fo[15]], nz_rows=ib[io[5]:io[6]], nz_cols=ib[io[6]:io[7]],
        error_coefs=fb[fo[15]:fo[16]].reshape((n_meshes, N_COEFS)), error_dofs=ib[io[7]:io[8]].reshape((n_meshes, 3)),
        support_damping=fb[fo[16]:fo[17]].reshape((n, n)), structure=ib[io[8]:io[9]])
    sf = fb[fo[17]:fo[18]]
    sensor = SensorData(angle=sf[0], window_width=sf[1], effective_mass=sf[2], n_planets=sf[3], rb_ring=sf[4],
                        planet_angles=sf[5:5 + n_sets * n_planets].reshape((n_sets, n_planets)),
                        radius=sf[5 + n_sets * n_planets])
    return data, sensor

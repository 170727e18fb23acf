"""The C run time's data image: a gearbox's model arrays, LTCA tables and interface table as one byte string.

The FMU ships it as ``resources/b2b_model.bin``; :class:`b2b_planetary.Solver` hands the same bytes to the
same compiled code (``runtime/binding.py``). Layout: docs/runtime.md ("The data image"); reader:
``fmu_src/runtime/model/b2b_data.c``.

Layer: runtime (the C run time from Python). Uses: rig, models, runtime.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from ..models.model import DAMPING_REFERENCE_TORQUE
from ..rig.parameters import GRAVITY, ISO6336_TORQUE_LIMIT
from .kernel_data import ST_MOTOR, ST_N_SETS, KernelData, SensorData

__all__ = ["image", "PARAMETER_ORDER", "MEAN_STIFFNESS_PHASES", "HUNG_MASS_DOF"]

MAGIC = b"B2BMODEL"
VERSION = 2
_F64, _I64, _BYTES = 1, 2, 3
#: The parameters in the order of the C run time's B2B_P_* (b2b_model.h).
PARAMETER_ORDER = ("internal_step", "rayleigh_stiffness", "rayleigh_mass", "sensor_angle", "sensor_window_width",
                   "sensor_effective_mass", "arm_length", "hung_mass", "rho_inf", "output_filter")
#: Phases of the mean mesh stiffness (``MeshLaw.mean_stiffness``'s default).
MEAN_STIFFNESS_PHASES = 400
#: The coordinate the hung weights load: the reaction ring (``model.build_model``).
HUNG_MASS_DOF = 1
_CAUSALITY = {"input": 0, "parameter": 1, "output": 2}


def image(data: KernelData, sensor: SensorData, variables: list, coordinate_names: tuple[str, ...],
          range_reasons: dict[str, str], guid: str = "library", model_identifier: str = "BackToBackPlanetary",
          mesh_damping_ratio: float = 0.0, iso_limit: float = ISO6336_TORQUE_LIMIT) -> bytes:
    """The data image of the model ``data`` (``KernelData``), ``sensor`` and the FMU ``variables``
    (``interface.Variable`` list in value-reference order); ``mesh_damping_ratio``: the rig's (``Rig``);
    ``iso_limit``: the load torque (N·m) above which the FMU warns (ISO 6336)."""
    n, n_meshes = data.mass.size, data.mesh_type.size
    n_planets = n_meshes // (2 * int(data.structure[ST_N_SETS]))
    _, n_phase, n_delta = data.force_table.shape
    names = [v.name for v in variables]
    first_param = names.index(PARAMETER_ORDER[0])
    if tuple(names[first_param:first_param + len(PARAMETER_ORDER)]) != PARAMETER_ORDER:
        raise ValueError(f"the parameters must follow each other in the order {PARAMETER_ORDER}")
    first_output = next(i for i, v in enumerate(variables) if v.causality == "output")
    if [v.causality for v in variables[:2]] != ["input", "input"]:
        raise ValueError("the two inputs (speed, then load torque) must come first")
    nan = float("nan")
    sections: list[tuple[str, int, bytes | np.ndarray]] = [
        ("sizes", _I64, [n, n_meshes, n_planets, n_phase, n_delta, data.nz_rows.size, data.leaves.size,
                         data.core.size, int(data.structure[ST_MOTOR]), HUNG_MASS_DOF]),
        ("structure", _I64, data.structure), ("support_damping", _F64, data.support_damping),
        ("mass", _F64, data.mass), ("stiffness", _F64, data.stiffness), ("mesh_dofs", _I64, data.mesh_dofs),
        ("mesh_coefs", _F64, data.mesh_coefs), ("mesh_type", _I64, data.mesh_type),
        ("phase_dofs", _I64, data.phase_dofs), ("phase_coefs", _F64, data.phase_coefs),
        ("phase_offsets", _F64, data.phase_offsets), ("radii", _F64, data.radii),
        ("inv_radii", _F64, data.inv_radii), ("rigid", _F64, data.rigid),
        ("force_per_torque", _F64, data.force_per_torque), ("force_table", _F64, data.force_table),
        ("delta_max", _F64, data.delta_max), ("slope_table", _F64, data.slope_table),
        ("delta_nodes", _F64, data.delta_nodes), ("leaves", _I64, data.leaves), ("core", _I64, data.core),
        ("nz_rows", _I64, data.nz_rows), ("nz_cols", _I64, data.nz_cols), ("error_coefs", _F64, data.error_coefs),
        ("error_dofs", _I64, data.error_dofs), ("planet_angles", _F64, sensor.planet_angles),
        ("constants", _F64, [GRAVITY, sensor.rb_ring, iso_limit, DAMPING_REFERENCE_TORQUE,
                             mesh_damping_ratio, sensor.radius]),
        ("mean_stiffness_phases", _I64, [MEAN_STIFFNESS_PHASES]),
        ("var_causality", _I64, [_CAUSALITY[v.causality] for v in variables]),
        ("var_start", _F64, [v.start for v in variables]),
        ("var_lo", _F64, [nan if v.lo is None else v.lo for v in variables]),
        ("var_hi", _F64, [nan if v.hi is None else v.hi for v in variables]),
        ("var_index", _I64, [0, 1, first_param, first_output]),  # the two inputs come first
        ("text", _BYTES, b"".join(s.encode() + b"\0" for s in [
            *names, *[v.unit for v in variables], *[range_reasons.get(v.name, "") for v in variables],
            *coordinate_names, guid, model_identifier])),
    ]
    blobs = []
    for name, kind, values in sections:
        if kind == _BYTES:
            raw, count = bytes(values), len(values)
        else:
            arr = np.ascontiguousarray(values, dtype="<f8" if kind == _F64 else "<i8").ravel()
            raw, count = arr.tobytes(), arr.size
        blobs.append((name, kind, count, raw))
    head = 16 + 56 * len(blobs)
    table, body, offset = [], [], head
    for name, kind, count, raw in blobs:
        table.append(struct.pack("<32sIIQQ", name.encode(), kind, 0, count, offset))
        pad = (-len(raw)) % 8
        body.append(raw + b"\0" * pad)
        offset += len(raw) + pad
    out = MAGIC + struct.pack("<II", VERSION, len(blobs)) + b"".join(table) + b"".join(body)
    return out + struct.pack("<Q", checksum(out))


def checksum(data: bytes) -> int:
    """CRC-32 (zlib's, IEEE 802.3) of ``data``: the image's trailer (the C run time checks it)."""
    return zlib.crc32(data)

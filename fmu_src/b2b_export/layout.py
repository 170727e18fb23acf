"""The exporter's names: the files inside an FMU, the defaults and the choices of ``build_fmu.py``.

Layer: the exporter (``b2b_export``); plain constants, it imports nothing of the project.
"""

from __future__ import annotations

from pathlib import Path

#: The checkout (the folder of build_fmu.py) and its fmu_src/.
ROOT = Path(__file__).resolve().parents[2]
FMU_SRC = ROOT / "fmu_src"
#: The model-description decoration (units, bounds, structure) every FMU of the project uses; the pythonfmu FMU and
#: the companions ship it in resources/ (b2b_export.companions), run by path.
DESCRIPTION_MODULE = FMU_SRC / "b2b_fmu_description.py"
MODEL_IDENTIFIER = "BackToBackPlanetary"
#: The C run time's data image inside resources/ (fmu_src/runtime/glue/b2b_fmu.c reads it).
MODEL_IMAGE_RESOURCE = "b2b_model.bin"
#: The gearbox description file's name inside the FMU's resources/.
GEARBOX_RESOURCE = "gearbox.toml"
#: The shipped mesh table inside resources/.
MESH_TABLE_RESOURCE = "mesh_table.npz"
#: The FMI 3.0 layer's variable table inside resources/ (fmu_src/runtime/fmi3/fmi3_cs.c reads it).
FMI3_TABLE_RESOURCE = "fmi3_variables.txt"
#: The pythonfmu slave's interface file in resources/ (b2b_export/backtoback_fmu.py reads it).
INTERFACE_RESOURCE = "b2b_interface.json"
#: Where the pythonfmu FMU's resources/ hold the C run time, per platform.
RUNTIME_RESOURCE = "runtime"
DEFAULT_OUTPUT = ROOT / "dist" / "BackToBackPlanetary.fmu"
#: The FMI 3.0 FMU's default file (beside the FMI 2.0 one).
DEFAULT_OUTPUT_FMI3 = ROOT / "dist" / "BackToBackPlanetary-fmi3.fmu"
TABLE_CHOICES = ("ltca", "analytic")
DEFAULT_TABLES = "ltca"
#: The paper's rig as a gearbox description file (b2b_planetary.gearbox.gearbox_file); == DEFAULT_RIG.
DEFAULT_GEARBOX = ROOT / "gearboxes" / "hammami-2016.toml"
#: The run times an FMU can carry (build_fmu.py's docstring); the C one unless asked.
RUNTIME_CHOICES = ("c", "python")
DEFAULT_RUNTIME = "c"
#: --fmi-version choices (FMI 2.0 unless asked).
FMI_VERSIONS = ("2", "3")

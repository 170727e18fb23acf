"""Operating-map sweeps on Dask (``python -m harness sweep``): every point of a sweep file's grid through the
FMU, resumable.

Modules: ``job`` (the sweep run; its public names are re-exported here), ``spec`` (sweep files,
``harness/sweeps/``), ``point`` (one grid point on a worker), ``reduction`` (what a point's row keeps, and
its identity in the point's config hash), ``store`` (the Parquet table), ``figures``
(order maps, the 2×/1× map, the Campbell diagram).

Layer: jobs (the sweep job). Uses: sweep (job).
"""

from .job import FmuUpload, SweepOutcome, build_info, fmu_sha256, pending_points, run_sweep

__all__ = ["SweepOutcome", "FmuUpload", "fmu_sha256", "build_info", "pending_points", "run_sweep"]

"""Compile options shared by every numba kernel of the package, and the cache's validity.

numba's on-disk cache (``cache=True``) checks only the stamp of the file that defines a kernel, not
of the files whose functions it calls: after an edit of ``newmark.py`` the cached ``sensors.py`` and
``solver.py`` kernels would keep the old code. So the cache is dropped whenever any kernel source
changed (a digest of them is kept beside the cache).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba import njit

_HERE = Path(__file__).resolve().parent
KERNEL_SOURCES = ("_jit.py", "mesh_law.py", "kernel_data.py", "model.py", "newmark.py", "newmark_linalg.py",
                  "sensors.py", "solver.py", "native_step.py", "mesh_lines.py", "mesh_errors.py")


def _drop_stale_cache() -> None:
    digest = hashlib.sha256(b"".join((_HERE / name).read_bytes() for name in KERNEL_SOURCES)).hexdigest()
    cache = _HERE / "__pycache__"
    stamp = cache / "numba-kernels.sha256"
    try:
        if stamp.read_text() == digest:
            return
        for path in cache.glob("*.nb[ic]"):
            path.unlink(missing_ok=True)
    except OSError:
        pass  # no cache yet, or a read-only install (numba then caches elsewhere, per user)
    try:
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:
        pass


_drop_stale_cache()

#: The decorator of the compiled kernels: cached on disk next to the sources; numpy's float error
#: model (a division by zero gives inf, caught by the finiteness checks, not ZeroDivisionError).
#: No fastmath: re-association and FMA contraction depend on how a function is inlined, and the
#: fused FMU step must give bit for bit what advance() + outputs give (measured: no speed lost).
kernel = njit(cache=True, error_model="numpy")

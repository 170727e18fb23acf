"""Time the LTCA table build (both meshes: force law F(phase, delta) and k(phase, T)) and its
reload from the disk cache, in a private temporary cache. Targets: build under 60 s, reload under
2 s (printed against the measured times; they were wall-clock asserts in the test suite).

Usage: python benchmarks/bench_tables.py

Layer: benchmark (a client of the library's LTCA tables; nothing imports it). Uses: b2b_planetary (mesh); numpy.
"""

import os
import tempfile
import time

import numpy as np

from b2b_planetary.mesh import mesh_tables as mt


def main() -> None:
    with tempfile.TemporaryDirectory() as cache:
        os.environ["B2B_PLANETARY_CACHE"] = cache
        t0 = time.perf_counter()
        data, _ = mt.ltca_tables()        # built and written: the cache is empty
        elapsed = time.perf_counter() - t0
        mt._MEMO.clear()
        t0 = time.perf_counter()
        mt.ltca_tables()                  # read back from the disk cache
        reload = time.perf_counter() - t0
    print(f"LTCA table build: {elapsed:.2f} s (target < 60 s)  (force {data['force'].shape}, "
          f"stiffness {data['stiffness'].shape}); reload from the disk cache: {reload:.3f} s (target < 2 s)")
    for i, mesh in enumerate(mt.MESHES):
        for t in (0.0, 100.0, 500.0, 900.0, 2000.0):
            j = int(np.argmin(np.abs(data["torque"] - t)))
            k = data["stiffness"][i, j]
            print(f"  {mesh:12s} {t:6.0f} N·m: k = {k.min():.3e} … {k.max():.3e} N/m (mean {k.mean():.3e}), "
                  f"effective contact ratio {data['contact_ratio'][i, j]:.3f}")


if __name__ == "__main__":
    main()

"""The C run time from Python: the model's arrays for the kernels, the integrator's state layout, the data image,
compiling the run time, the ctypes binding.

Layer 6 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: rig, geometry, mesh, models.
"""

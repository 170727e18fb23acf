"""Modes and load paths at the mean mesh stiffness: modal analysis, natural frequencies, the torsional limit, one
planet's load path.

Layer 5 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: rig, geometry, mesh, models.
"""

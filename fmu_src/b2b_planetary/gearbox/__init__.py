"""Gearbox description files: their schema and their reading and writing.

Layer 8 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: rig, geometry, solvers (the FMU parameters' ranges).
"""

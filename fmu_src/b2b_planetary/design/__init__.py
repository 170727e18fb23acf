"""Designs: which gear designs fit the paper's rig (the identification's checks and score) and the SSP system's design.

Layer 9 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: rig, geometry, mesh, models.
"""

"""Mesh laws and tables: the force law of a mesh (analytic or tabulated), the LTCA tables and their cache, the
manufacturing errors along the lines of action.

Layer 3 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: rig, geometry.
"""

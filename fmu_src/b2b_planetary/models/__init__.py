"""The models: the torsional model (Model, build_model, the back-to-back rig and a single stage) and the lateral-
torsional one.

Layer 4 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: rig, geometry, mesh.
"""

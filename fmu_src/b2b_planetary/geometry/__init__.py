"""Gear geometry and tooth contact: the set's and the teeth's geometry, the kinematics and the mesh load of a torque,
the tooth compliance, the loaded tooth contact analysis (LTCA) of one mesh, ISO 6336 stiffness.

Layer 2 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: rig.
"""

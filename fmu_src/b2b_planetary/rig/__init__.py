"""The rig's numbers and their checks: parameters (every number of the rig) and involute (the set's geometry from its
numbers, which the checks need).

Layer 1 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: nothing of the library.
"""

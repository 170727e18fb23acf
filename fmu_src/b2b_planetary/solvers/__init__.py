"""The solver and its references: input checks, the FMU's variable table, the sensor model and the integrator in numpy,
the Solver and simulate, the ODE reference.

Layer 7 of the 9 of b2b_planetary, bottom first: rig, geometry, mesh, models, modes, runtime, solvers, gearbox,
design (the package's __init__, the public API, above them). A module of a layer imports from its own layer and
those below only (tests/test_imports.py). Uses: rig, geometry, mesh, models, runtime.
"""

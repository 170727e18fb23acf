"""The loading masses (``Rig.hung_mass``): modes and test-ring spectra with and without them.

Prints (1) the hung mass and inertia at 100/500/900 N·m, (2) the natural frequencies with and
without the hung mass, (3) the 1×fm and 2×fm lines of the test-ring acceleration at 1500 rpm and
their ratio (the harness's definitions: ``harness.analysis.analyse``), (4) on the variable-load
scenario, the size of the dM/dt·du/dt term the solver leaves out against the forces it keeps.
Library runs, LTCA law (the default); about a minute.

    python benchmarks/loading_masses.py [--torques 100 500 900]

Layer: benchmark (a client of the library and the harness; nothing imports it). Uses: b2b_planetary (public API,
geometry, rig, runtime), harness (analysis, scenario, signal); numpy.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

import b2b_planetary as b
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.rig.parameters import GRAVITY
from b2b_planetary.runtime import newmark as nm
from harness import signal as sig
from harness.analysis import analyse
from harness.scenario import bundled_scenarios, load_scenario

SPEED = 1500.0 * RAD_S_PER_RPM
STEP = 1e-4
RIGS = {"with": dataclasses.replace(b.DEFAULT_RIG, hung_mass=True),
        "without": dataclasses.replace(b.DEFAULT_RIG, hung_mass=False)}


def modes(torques: list[float], law: b.MeshLaw) -> None:
    print("natural frequencies (Hz), ascending; 'ring' = the mode with the largest reaction-ring kinetic share")
    ring = b.COORDINATE_NAMES.index("reaction_ring")
    for t in torques:
        for key, rig in RIGS.items():
            res = b.modal_analysis(t, rig=rig, mesh_law=law)
            i = int(np.argmax(res.kinetic_share[:, ring]))
            print(f"  {t:5.0f} N·m {key:8s} " + " ".join(f"{f:8.1f}" for f in res.frequencies)
                  + f"   ring: mode {i} at {res.frequencies[i]:.1f} Hz (share {res.kinetic_share[i, ring]:.3f})")


def spectra(torques: list[float], law: b.MeshLaw) -> None:
    fc = b.carrier_frequency(SPEED)
    print("ring accelerations at 1500 rpm: largest line within ±12 orders of k·fm (m/s², peak, Hann, 8 carrier "
          "periods after 0.3 s)")
    print(f"  {'channel':20s} {'T (N·m)':>8s} {'masses':8s} {'1×fm':>16s} {'2×fm':>16s} {'2×/1×':>7s}")
    for t in torques:
        for key, rig in RIGS.items():
            solver = b.Solver(rig=rig, mesh_law=law)
            r = b.simulate(0.3 + 8.0 / fc + 0.01, SPEED, t, STEP, solver=solver)
            for channel in ("test_ring_accel", "reaction_ring_accel"):
                a = analyse(None, r, channel=channel, settle=0.3)
                hw = sig.NEAR_HALF_WIDTH_ORDERS * a.fc
                (f1, a1), (f2, a2) = (sig.largest_line(a.spectrum, k * a.fm - hw, k * a.fm + hw) for k in (1, 2))
                print(f"  {channel:20s} {t:8.0f} {key:8s} {a1:7.2f} @{f1:7.1f} {a2:7.2f} @{f2:7.1f} "
                      f"{a.ratio_2x_1x:7.3f}")


def neglected_term(law: b.MeshLaw) -> None:
    """Along the variable-load scenario: max |dm/dt·v| on the reaction ring (the term left out) against
    the ring's mesh force, its dynamic part and its inertial force m(T)·a."""
    sc = load_scenario(bundled_scenarios()["variable-load"])
    t_grid = sc.time_grid()
    torque = sc.torque.at(t_grid)
    solver = b.Solver(rig=RIGS["with"], mesh_law=law)
    m, ring = solver.model, b.COORDINATE_NAMES.index("reaction_ring")
    state = solver.initial_state(SPEED, torque[0])
    out = np.zeros(len(b.OUTPUT_NAMES))
    term, inertial, dynamic = 0.0, 0.0, 0.0
    rp = [b.OUTPUT_NAMES.index(f"mesh_force_reaction_ring_planet{n}") for n in (1, 2, 3)]
    for k in range(t_grid.size - 1):
        # the solver's semantics: the value set at t_k is reached at t_k+1 (ramp within the step)
        rate = (torque[k] - state[nm.I_TQ]) / (t_grid[k + 1] - t_grid[k])
        solver.step(state, SPEED, torque[k], t_grid[k + 1], out)
        v, a = state[nm.I_V + ring], state[nm.I_A + ring]
        term = max(term, abs(m.mass_per_torque[ring] * rate * v))
        inertial = max(inertial, abs(m.mass_at(state[nm.I_TQ])[ring] * a))
        dynamic = max(dynamic, float(np.max(np.abs(out[rp] - m.mesh_load(state[nm.I_TQ])))))
    rates = np.diff(torque) / np.diff(t_grid)
    print(f"variable-load ({sc.torque.at(0.0):.0f}->{torque.max():.0f} N·m, |dT/dt| <= {np.abs(rates).max():.0f} "
          f"N·m/s, dI/dt <= {np.abs(rates).max() * b.DEFAULT_RIG.arm_length / GRAVITY:.1f} kg·m²/s):")
    print(f"  max |dm/dt·v| on the reaction ring   {term:.3e} N  (left out)")
    print(f"  max |m(T)·a| of the reaction ring    {inertial:.3e} N")
    print(f"  max dynamic ring-planet mesh force   {dynamic:.3e} N")
    print(f"  mean ring-planet mesh force at 100 N·m {m.mesh_load(100.0):.3e} N")
    for key, rig in RIGS.items():
        r = b.simulate(sc.duration, SPEED, sc.torque.at, STEP, rig=rig, mesh_law=law)
        a = analyse(sc, r)
        print(f"  {key:8s} hung mass: dominant test-ring line {a.dominant[0]:.1f} Hz (order "
              f"{a.dominant[0] / a.fc:.1f}), {a.dominant[1]:.2f} m/s², 2×/1× {a.ratio_2x_1x:.3f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--torques", type=float, nargs="+", default=[100.0, 500.0, 900.0])
    args = ap.parse_args()
    law = b.default_mesh_law()
    rig = b.DEFAULT_RIG
    print(f"arm length {rig.arm_length:g} m; hung mass T/(g·L), inertia T·L/g on the reaction ring "
          f"({rig.inertia_ring:.4g} kg·m² alone):")
    for t in args.torques:
        print(f"  {t:5.0f} N·m: {t / (GRAVITY * rig.arm_length):6.2f} kg, {t * rig.arm_length / GRAVITY:7.3f} kg·m²")
    modes(args.torques, law)
    spectra(args.torques, law)
    neglected_term(law)


if __name__ == "__main__":
    main()

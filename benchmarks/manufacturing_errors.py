"""Manufacturing errors (``Rig.errors_test``): their spectral signatures with the LTCA law.

Prints (1) the test-ring acceleration at carrier orders Z_r − 2 .. Z_r + 1 and the test set's mean
ring-mesh forces for a pin position error on planet 1 (1500 rpm), (2) the sun-mesh force at f_m, at
f_m ± k(f_s − f_c) and at f_s − f_c for a sun run-out, (3) the sun-mesh force's comb k(f_s − f_c) for a
single-pitch error of sun tooth 3. Library runs, one carrier (or four relative sun) revolutions after
0.1 s of settling, windows of whole periods; about 20 s.

    python benchmarks/manufacturing_errors.py [--torques 100 500]

Layer: benchmark (a client of the library; nothing imports it). Uses: b2b_planetary (public API, geometry, rig);
numpy.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

import b2b_planetary as b
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.rig.parameters import SetErrors

STEP = 1e-4
SETTLE = 0.1
RIG = b.DEFAULT_RIG
ZS, ZR, N = RIG.teeth_sun, RIG.teeth_ring, RIG.n_planets
#: One relative sun revolution in output steps: the sampling rate is then 32·f_m and the aliases of the
#: mesh harmonics above 5 kHz fall on mesh harmonics.
SUN_PERIOD_SAMPLES = 32 * ZS


def _rig(**errors) -> b.Rig:
    return dataclasses.replace(RIG, errors_test=SetErrors(**errors))


def _line(x: np.ndarray, freq: float, n: int) -> float:
    x = x[-n:] - x[-n:].mean()
    return float(2.0 * abs(np.sum(x * np.exp(-2j * math.pi * freq * np.arange(n) * STEP))) / n)


def _run(rig: b.Rig, speed: float, torque: float, n: int, law: b.MeshLaw) -> dict:
    return b.simulate(SETTLE + (n + 2) * STEP, speed, torque, STEP, rig=rig, mesh_law=law)


def pin_errors(torques: list[float], law: b.MeshLaw) -> None:
    speed = 1500.0 * RAD_S_PER_RPM
    fc = b.carrier_frequency(speed)
    n = int(round(1.0 / (fc * STEP)))
    orders = range(ZR - 2, ZR + 2)
    print(f"pin error on planet 1, 1500 rpm: test-ring acceleration (m/s2) at carrier orders {list(orders)}")
    ring = [j for j, name in enumerate(b.MESH_NAMES) if name.startswith("test_ring_planet")]
    for torque in torques:
        for e in (0.0, 0.5e-6, 5e-6, 20e-6):
            r = _run(_rig(planet_position=(e,) + (0.0,) * (N - 1)), speed, torque, n, law)
            amps = " ".join(f"{_line(r['test_ring_accel'], o * fc, n):7.4f}" for o in orders)
            forces = " ".join(f"{f:7.1f}" for f in r["mesh_force"][-n:, ring].mean(axis=0))
            print(f"  {torque:5.0f} N·m  {e * 1e6:5.1f} um: {amps}   mean ring-mesh forces (N) {forces}")


def _sun_period_speed() -> tuple[float, float]:
    f_rel = 1.0 / (SUN_PERIOD_SAMPLES * STEP)
    fc = f_rel * ZS / ZR
    return 2.0 * math.pi * fc * (1.0 + ZR / ZS), f_rel


def sun_runout(law: b.MeshLaw) -> None:
    speed, f_rel = _sun_period_speed()
    n, fm = 4 * SUN_PERIOD_SAMPLES, ZS * f_rel
    sun = b.MESH_NAMES.index("test_sun_planet1")
    print(f"sun run-out, {speed * 30 / math.pi:.1f} rpm, 100 N·m: test sun–planet 1 force (N) at f_m + k(f_s − f_c), "
          f"k = -2..2, and at f_s − f_c = {f_rel:.2f} Hz")
    for e in (0.0, 1e-6, 20e-6):
        x = _run(_rig(sun_runout=e), speed, 100.0, n, law)["mesh_force"][:, sun]
        amps = " ".join(f"{_line(x, fm + k * f_rel, n):8.3f}" for k in range(-2, 3))
        print(f"  {e * 1e6:5.1f} um: {amps}   | {_line(x, f_rel, n):8.3f}")


def pitch_error(law: b.MeshLaw) -> None:
    speed, f_rel = _sun_period_speed()
    n = 4 * SUN_PERIOD_SAMPLES
    sun = b.MESH_NAMES.index("test_sun_planet1")
    print(f"single-pitch error of sun tooth 3, 100 N·m: test sun–planet 1 force (N) at k(f_s − f_c), k = 1..8 and {ZS}")
    for p in (0.0, 0.5e-6, 5e-6):
        x = _run(_rig(pitch_error=p, pitch_error_member="sun", pitch_error_tooth=3), speed, 100.0, n, law)
        amps = " ".join(f"{_line(x['mesh_force'][:, sun], k * f_rel, n):7.2f}" for k in [*range(1, 9), ZS])
        print(f"  {p * 1e6:5.1f} um: {amps}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--torques", type=float, nargs="+", default=[100.0, 500.0])
    args = parser.parse_args()
    law = b.default_mesh_law()
    pin_errors(args.torques, law)
    sun_runout(law)
    pitch_error(law)


if __name__ == "__main__":
    main()

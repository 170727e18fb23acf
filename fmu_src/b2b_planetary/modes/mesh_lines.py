"""Why the ring sees 1×fm and 2×fm as it does: one planet's load path (docs/model.md §5).

At the first two mesh harmonics the central members of a set barely move: for ``Z_s = 16``,
``Z_r = 65`` and three equally spaced planets the net mesh torque on sun, ring and carrier
vanishes at 1×fm and 2×fm (``Σ_n exp(2πi·k·Z·n/3) = 0`` unless ``3 | k·Z``), so these harmonics
excite only the planet modes, which lie far above 2×fm. With the central members still, the
two meshes of planet n are two springs in series between fixed ends: the sum of their
deflections is one constant ``Δ`` for every planet (``δ_sn + δ_rn`` does not contain ``x_n``),
and the planet's torque balance (its inertia neglected) makes both carry one force::

    δ_sp(φ, F) + δ_rp(φ + γ, F) = Δ,      mean over a cycle of F = T_arm / (N·r_br)

``γ`` is the ring mesh's phase lead over the sun mesh of the same planet (taken from the
model's phase maps). To first order in the fluctuation ``F(φ) = k_ser(φ)·Δ`` with the series
secant stiffness ``k_ser = (1/k_sp + 1/k_rp)⁻¹``: the force's harmonics are those of ``k_ser``.

The model's Rayleigh damping ``β·K_mean`` puts a dashpot ``c = β·k̄`` beside each mesh. It
does not scale with the instantaneous stiffness, so in a path whose stiffnesses jump the two
meshes' elastic forces part: ``f_sp + c_sp·δ̇_sp = f_rp + c_rp·δ̇_rp`` with ``δ_sp + δ_rp = Δ``,
a first-order equation in the sun-mesh deflection, ``(c_sp + c_rp)·δ̇_sp = f_rp − f_sp``,
solved here over the mesh cycle when a speed is given. ``ωβ`` is 0.1 at 1×fm and 0.2 at 2×fm
at 1500 rpm, so the damped path weighs the second harmonic more.

The sensor multiplies each planet's elastic ring force by its planet-pass window and sums the
planets. For three equally spaced planets the largest line near k·fm is the window's first
sideband for both k = 1 (order 65 + 1) and k = 2 (order 130 − 1); one window coefficient
multiplies both, so

    (largest line near 2·fm) / (largest line near fm) = |f̂_rp,2| / |f̂_rp,1|.

Layer: modes (modes and load paths). Uses: rig, geometry, mesh, models.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.kinematics import mesh_frequency
from ..mesh.mesh_law import RING_PLANET, SUN_PLANET, MeshLaw, table_force
from ..mesh.mesh_tables import default_mesh_law
from ..models.model import build_model
from ..rig.parameters import DEFAULT_RIG, Rig

__all__ = ["PlanetPath", "planet_path", "predicted_lines", "nearest_sideband"]

PATH_MASS = 1.0


@dataclass(frozen=True)
class PlanetPath:
    """One test-set planet's load path over one mesh cycle, central members still."""

    phase: np.ndarray          # sun-mesh phase, cycles in [0, 1)
    ring_force: np.ndarray     # N, elastic force of the ring mesh (what the accelerometer sees)
    sun_force: np.ndarray      # N, elastic force of the sun mesh
    k_sun_planet: np.ndarray   # N/m, secant stiffness F/δ of the sun mesh at the mean load
    k_ring_planet: np.ndarray  # N/m, the same for the ring mesh, at the ring mesh's own phase
    sun_ring_phase: float      # cycles, ring-mesh phase minus sun-mesh phase of this planet
    mean_load: float           # N, T_arm/(N·r_br)
    mesh_frequency: float      # Hz; 0 for the undamped quasi-static path

    @property
    def k_series(self) -> np.ndarray:
        """(1/k_sp + 1/k_rp)⁻¹ (N/m) at each phase."""
        return 1.0 / (1.0 / self.k_sun_planet + 1.0 / self.k_ring_planet)

    @staticmethod
    def harmonics(signal: np.ndarray, orders: int = 2) -> np.ndarray:
        """Amplitudes of mesh orders 1..``orders`` of ``signal`` (one cycle, uniform phases)."""
        return np.abs(np.fft.rfft(signal))[1:orders + 1] * 2.0 / signal.size

    @property
    def line_ratio(self) -> float:
        """|f̂_rp,2| / |f̂_rp,1|: the predicted 2×fm/1×fm line ratio of the ring accelerometer."""
        a1, a2 = self.harmonics(self.ring_force)
        return float(a2 / a1)

    @property
    def series_stiffness_ratio(self) -> float:
        """|k̂_ser,2| / |k̂_ser,1|: the undamped prediction from the linearised path."""
        a1, a2 = self.harmonics(self.k_series)
        return float(a2 / a1)


def _ring_phase_lead(model) -> float:
    """Ring-mesh phase minus sun-mesh phase (cycles) of test-set planet 1 along the rigid motion.

    Both phases advance at fm; evaluated from the model's own phase maps so that the sign and
    flank conventions are the solver's.
    """
    j_sp, j_rp = (model.mesh_names.index(f"test_{m}_planet1") for m in ("sun", "ring"))

    def phase(j: int, s: float) -> float:
        d = model.phase_dofs[j]
        return float(np.dot(model.phase_coefs[j], model.rigid[d] * s / model.radii[d]) + model.phase_offsets[j])

    lead = [phase(j_rp, s) - phase(j_sp, s) for s in (0.0, 1.0)]
    if not math.isclose(lead[0], lead[1], abs_tol=1e-9):
        raise AssertionError(f"sun and ring mesh phases drift apart: {lead}")
    return lead[0] % 1.0


def _shared_force(law: MeshLaw, phi_s: np.ndarray, phi_r: np.ndarray, total: float) -> np.ndarray:
    """Force (N) that two meshes in series carry when their deflections add up to ``total`` (m)."""
    lo = np.zeros_like(phi_s)          # sun-mesh deflection bracket
    hi = np.full_like(phi_s, total)
    for _ in range(80):                # f_sp(d) rises, f_rp(total - d) falls: one root
        d = 0.5 * (lo + hi)
        f_s, _ = law.force(SUN_PLANET, phi_s, d)
        f_r, _ = law.force(RING_PLANET, phi_r, total - d)
        below = f_s < f_r
        lo, hi = np.where(below, d, lo), np.where(below, hi, d)
    f_s, _ = law.force(SUN_PLANET, phi_s, 0.5 * (lo + hi))
    return f_s


def _path_accel(tbl, dmax, phi, gamma, total, y, v, c_sum, mass):
    """dv/dt of the planet-path equation m·δ̈ + (c_sp + c_rp)·δ̇ = f_rp(Δ − δ) − f_sp(δ)."""
    f_s, _ = table_force(tbl, dmax, 0, phi, y)
    f_r, _ = table_force(tbl, dmax, 1, phi + gamma, total - y)
    return (f_r - f_s - c_sum * v) / mass


def _damped_path(tbl, dmax, gamma, total, y, c_sum, mass, fm, n_phase, n_cycles, f_sun, f_ring):
    """RK4 in time over ``n_cycles`` mesh cycles of the planet-path equation (δ = sun-mesh
    deflection); the last cycle's elastic forces into ``f_sun``, ``f_ring``. Returns δ at the end."""
    h = 1.0 / (n_phase * fm)
    dphi = 1.0 / n_phase
    v = 0.0
    for c in range(n_cycles):
        for i in range(n_phase):
            phi = i * dphi
            if c == n_cycles - 1:
                f_sun[i], _ = table_force(tbl, dmax, 0, phi, y)
                f_ring[i], _ = table_force(tbl, dmax, 1, phi + gamma, total - y)
            a1 = _path_accel(tbl, dmax, phi, gamma, total, y, v, c_sum, mass)
            y2, v2 = y + 0.5 * h * v, v + 0.5 * h * a1
            a2 = _path_accel(tbl, dmax, phi + 0.5 * dphi, gamma, total, y2, v2, c_sum, mass)
            y3, v3 = y + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = _path_accel(tbl, dmax, phi + 0.5 * dphi, gamma, total, y3, v3, c_sum, mass)
            y4, v4 = y + h * v3, v + h * a3
            a4 = _path_accel(tbl, dmax, phi + dphi, gamma, total, y4, v4, c_sum, mass)
            y += h * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0
            v += h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0
    return y


def _check_quiet_centre(rig: Rig) -> None:
    """The path's premise: at 1×fm and 2×fm the planets' mesh forces cancel on the central members,
    which needs equally spaced planets with N not dividing k·Z_s (k = 1, 2)."""
    n = rig.n_planets
    angles = np.sort(np.mod(rig.planet_angles_test, 2 * math.pi))
    equal = np.allclose(np.diff(np.append(angles, angles[0] + 2 * math.pi)), 2 * math.pi / n, rtol=0.0, atol=1e-9)
    if not equal or any(k * rig.teeth_sun % n == 0 for k in (1, 2)):
        raise ValueError(f"planet_path needs equally spaced planets with N = {n} not dividing teeth_sun = "
                         f"{rig.teeth_sun} nor twice it (the central members then stay still at 1x and 2x fm)")


def planet_path(arm_torque: float, motor_speed: float | None = None, mesh_law: MeshLaw | None = None,
                rig: Rig | None = None, n_phase: int = 2048) -> PlanetPath:
    """Load path of test-set planet 1 under ``arm_torque`` (N·m) over ``n_phase`` phases.

    Without ``motor_speed``: the undamped quasi-static path (both meshes carry one force). With
    ``motor_speed`` (rad/s, the sun's): the path with the model's mesh dampers at that mesh
    frequency.
    """
    rig = rig or DEFAULT_RIG
    law = mesh_law or default_mesh_law(rig)
    if not (isinstance(arm_torque, (int, float)) and math.isfinite(arm_torque) and arm_torque > 0.0):
        raise ValueError(f"arm_torque must be a finite number > 0 N.m, got {arm_torque!r}")
    if motor_speed is not None and not (math.isfinite(motor_speed) and motor_speed > 0.0):
        raise ValueError(f"motor_speed must be a finite number > 0 rad/s, got {motor_speed!r}")
    _check_quiet_centre(rig)
    model = build_model(rig, law)
    j_sp, j_rp = (model.mesh_names.index(f"test_{m}_planet1") for m in ("sun", "ring"))
    planet = model.coordinate_names.index("test_planet1")
    load = model.mesh_load(arm_torque)
    gamma = _ring_phase_lead(model)
    phi_s = np.arange(n_phase) / n_phase
    phi_r = (phi_s + gamma) % 1.0
    d_s = law.deflection_at_load(SUN_PLANET, phi_s, load)
    d_r = law.deflection_at_load(RING_PLANET, phi_r, load)
    total = float(np.mean(d_s + d_r))
    k_ser_mean = float(np.mean(1.0 / (d_s / load + d_r / load)))
    fm = 0.0
    if motor_speed is None:
        for _ in range(50):   # Δ such that the cycle-mean force is the static load
            f_s = _shared_force(law, phi_s, phi_r, total)
            err = float(np.mean(f_s)) - load
            if abs(err) < 1e-10 * load:
                break
            total -= err / k_ser_mean
        f_r = f_s
    else:
        fm = mesh_frequency(motor_speed, rig)
        k_mean = model.damping_mesh_stiffness(law, arm_torque)
        c_sum = rig.rayleigh_stiffness * (k_mean[j_sp] + k_mean[j_rp])
        if c_sum <= 0.0:
            raise ValueError("the damped path needs Rig.rayleigh_stiffness > 0 (no mesh dampers otherwise)")
        tbl, dmax = law.table.force, law.table.delta_max
        f_s, f_r = np.empty(n_phase), np.empty(n_phase)
        y = float(np.mean(d_s))
        mass = PATH_MASS * model.mass[planet]
        for _ in range(50):
            y = _damped_path(tbl, dmax, gamma, total, y, c_sum, mass, fm, n_phase, 4, f_s, f_r)
            err = float(np.mean(f_s)) - load
            if abs(err) < 1e-10 * load:
                break
            total -= err / k_ser_mean
    return PlanetPath(phase=phi_s, ring_force=f_r, sun_force=f_s, k_sun_planet=load / d_s,
                      k_ring_planet=load / d_r, sun_ring_phase=gamma, mean_load=load, mesh_frequency=fm)


def _window_coefficient(rig: Rig, order: int) -> float:
    """|W_order|: Fourier coefficient of the sensor's planet-pass window over a carrier turn."""
    width = rig.sensor.window_width
    x = (np.arange(4096) + 0.5) / 4096 * width - 0.5 * width
    w = np.cos(np.pi * x / width) ** 2
    return float(abs(np.sum(w * np.exp(-1j * order * x))) * width / 4096 / (2.0 * math.pi))


def nearest_sideband(rig: Rig, harmonic: int) -> int:
    """Carrier order j of the largest line near ``harmonic``·fm: the smallest |j| with
    ``N | harmonic·Z_r + j`` (equally spaced planets: the other planet-pass orders cancel)."""
    n = rig.n_planets
    spacing = np.diff(np.concatenate([rig.planet_angles_test, [rig.planet_angles_test[0] + 2 * math.pi]]))
    if not np.allclose(spacing, 2 * math.pi / n):
        raise ValueError("nearest_sideband needs equally spaced planets")
    j = -(harmonic * rig.teeth_ring) % n
    return j if j <= n - j else j - n


def predicted_lines(arm_torque: float, motor_speed: float, mesh_law: MeshLaw | None = None,
                    rig: Rig | None = None) -> tuple[float, float]:
    """Largest test-ring acceleration lines (m/s²) near 1×fm and 2×fm from the damped planet
    path: ``N·|W_j|·|f̂_rp,k| / m_eff`` with ``j = nearest_sideband(k)``."""
    rig = rig or DEFAULT_RIG
    path = planet_path(arm_torque, motor_speed, mesh_law, rig)
    f1, f2 = path.harmonics(path.ring_force)
    scale = rig.n_planets / rig.sensor.effective_mass
    return (scale * _window_coefficient(rig, nearest_sideband(rig, 1)) * f1,
            scale * _window_coefficient(rig, nearest_sideband(rig, 2)) * f2)

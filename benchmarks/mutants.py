"""A mutation table: one-line mutations of the physics and the FMU layer, each with the tests that claim to
catch it (issue 22, "A mutation table").

Each mutation is applied to its own temporary copy of the repository (the working tree as it was when the
script started: ``.git``, ``dist``, ``build``, ``results`` and caches left out), and only the tests that claim
it run there, with ``PYTHONPATH=<copy>/fmu_src:<copy>`` so that the copy's ``b2b_planetary`` and ``harness``
are imported, not the editable install's (checked once at the start: the path is printed). A mutated C
source changes the hash the C run time's cache is keyed by (``runtime_build.py``), so it compiles into its
own cache entry; the LTCA tables' cache is shared, which keeps each run short.

Results: ``caught`` (a claimed test failed, or the mutant broke the collection), ``survived`` (every claimed
test passed: a missing test, or an equivalent mutation), ``error`` (the original text does not occur exactly
once in its file, the run timed out, or no test ran). Before the mutants, the claimed tests run once on the
unmutated copy (the baseline); a mutation whose tests fail there is marked ``baseline-fails``.

Run by hand from the repository root::

    python benchmarks/mutants.py                  # every mutation (~30-60 min on 2 cores)
    python benchmarks/mutants.py --list           # the table, and whether each text occurs once
    python benchmarks/mutants.py --only sensor_window --only fmu_discard_ok
    python benchmarks/mutants.py --jobs 2 --timeout 600

It is not in CI: each mutant copies the tree, recompiles the C run time and runs its tests, far too slow for
a 2-core runner; and its result is a report for a person to judge (every survivor needs a test, or a reason
why it is equivalent), not a pass/fail gate. The exit code is 0 whatever the result.

Layer: benchmark (a client of the test suite: it mutates a copy of the project's sources and runs the tests that
claim each mutation in that copy, in subprocesses; nothing imports it). Uses: nothing of the project by import (the
standard library only).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Left out of every copy: history, build output, run results, caches.
IGNORED = (".git", "dist", "build", "results", "__pycache__", "*.egg-info", ".ruff_cache", ".pytest_cache",
           ".mypy_cache", "*.pyc", ".pytest_tmp")

MESH = "fmu_src/runtime/model/b2b_mesh.c"
NEWMARK = "fmu_src/runtime/model/b2b_newmark.c"
SENSORS = "fmu_src/runtime/model/b2b_sensors.c"
STATICS = "fmu_src/runtime/model/b2b_statics.c"
FMU = "fmu_src/runtime/glue/b2b_fmu.c"
CORE = "fmu_src/runtime/cosim/cosim.c"
STATES = "fmu_src/runtime/cosim/cosim_state.c"
COMMON = "fmu_src/runtime/cosim/fmu_common.c"
PKG = "fmu_src/b2b_planetary"

T_INTEGRATOR = "tests/test_integrator.py"
C_VS_NUMPY = (f"{T_INTEGRATOR}::test_c_run_time_agrees_with_numpy_reference",)
C_VS_NUMPY_LTCA = (f"{T_INTEGRATOR}::test_c_run_time_agrees_with_numpy_reference[ltca]",)
T_ERRORS = "tests/test_manufacturing_errors.py"
ERRORS_C_VS_NUMPY = (f"{T_ERRORS}::test_compiled_kernel_and_numpy_reference_agree_with_every_error",)
PULSE = f"{T_ERRORS}::test_pitch_error_pulse_once_per_relative_revolution"
SURVIVORS = "tests/test_mutation_survivors.py"  # the checks added for this table's survivors
PROJECTIONS = f"{T_ERRORS}::test_runout_and_pin_errors_are_the_projections_on_the_lines_of_action"
FMU_ERRORS = "tests/test_fmu_errors.py"


@dataclass(frozen=True)
class Mutation:
    """One mutation: in ``file`` (from the repository root) the text ``original`` (must occur exactly once)
    becomes ``replacement``; ``tests``: the pytest node ids (or ``-k`` arguments) that claim to catch it."""

    name: str
    file: str
    original: str
    replacement: str
    description: str
    tests: tuple[str, ...]


MUTATIONS: tuple[Mutation, ...] = (
    # -- the mesh law: C (b2b_mesh.c) ------------------------------------------------------------------
    Mutation("mesh_phase_wrap", MESH, "if (b == n_phi) b = 0;", "if (b == n_phi) b = n_phi - 1;",
             "last phase cell not periodic: interpolates to itself, not to row 0 (table cell off-by-one)",
             C_VS_NUMPY),
    Mutation("mesh_delta_cell_up", MESH, "int64_t j0 = (int64_t)sx;", "int64_t j0 = (int64_t)sx + 1;",
             "force evaluation on the deflection cell above the one holding delta (off-by-one)", C_VS_NUMPY_LTCA),
    Mutation("mesh_locate_cell_up", MESH, "return j0 > nd - 2 ? nd - 2 : j0;",
             "return j0 >= nd - 2 ? nd - 2 : j0 + 1;",
             "the integrator's cell search returns the cell above (Newton linearises on the wrong cell)",
             C_VS_NUMPY_LTCA),
    Mutation("mesh_phase_drops_vibration", MESH, "* (d->rigid[i] * s + u[i]) * d->inv_radii[i];",
             "* (d->rigid[i] * s) * d->inv_radii[i];",
             "mesh phases from the rigid rotation only (the vibration's angle dropped)", C_VS_NUMPY),
    Mutation("mesh_error_sign", MESH, "ph_out[j], x + e_out[j], &k_out[j]);", "ph_out[j], x - e_out[j], &k_out[j]);",
             "manufacturing error subtracted from the deflection (sign) in the outputs and statics",
             (*ERRORS_C_VS_NUMPY,
              f"{T_ERRORS}::test_pin_error_statics_match_a_linear_solve_and_the_dynamics_keep_them")),
    Mutation("mesh_runout_carrier_sign", MESH, "sin(theta_runout - theta_carrier + c[B2B_COEF_RUNOUT_PHASE])",
             "sin(theta_runout + theta_carrier + c[B2B_COEF_RUNOUT_PHASE])",
             "C run-out turns with the absolute angle plus the carrier's (sign)", ERRORS_C_VS_NUMPY),
    Mutation("mesh_pitch_pulse_unit", MESH, "double y = fabs(x) * c[B2B_COEF_TEETH] / B2B_TWO_PI;",
             "double y = fabs(x) * c[B2B_COEF_TEETH] / B2B_PI;",
             "C pitch-error pulse: angle to pitches with pi, not 2 pi (factor 2: pulse half as wide)",
             ERRORS_C_VS_NUMPY),
    Mutation("mesh_mean_stiffness_count", MESH, "return pairwise_sum(k, np_) / (double)np_;",
             "return pairwise_sum(k, np_) / (double)(np_ - 1);",
             "phase-averaged stiffness divides by P - 1 (off-by-one): damping and first guess too stiff",
             C_VS_NUMPY),
    # -- the integrator (b2b_newmark.c) ----------------------------------------------------------------
    Mutation("newmark_gamma", NEWMARK, "double c1 = 2.0 / h;", "double c1 = 1.0 / h;",
             "Newmark coefficient c1 = gamma/(beta h) with gamma = 1/4, not 1/2", C_VS_NUMPY),
    Mutation("newmark_predictor", NEWMARK, "u[i] = un[i] + h * vn[i] + 0.5 * h * h * an[i];",
             "u[i] = un[i] + h * vn[i];",
             "predictor drops the acceleration term (the mesh phases are taken at the predicted position)",
             C_VS_NUMPY),
    Mutation("newmark_wdot_sign", NEWMARK, "tq_new - m_i * d->rigid[i] * wdot +", "tq_new + m_i * d->rigid[i] * wdot +",
             "inertial load of the speed ramp with the wrong sign", C_VS_NUMPY),
    Mutation("newmark_no_damping_jacobian", NEWMARK,
             "m->linear[i * n + j] = c1 * m->damping[i * n + j] + d->stiffness[i * n + j];",
             "m->linear[i * n + j] = d->stiffness[i * n + j];",
             "damping term dropped from the step's matrix", C_VS_NUMPY),
    Mutation("newmark_accel_sign", NEWMARK, "double a_i = c0 * (u[i] - un[i] - h * vn[i]) - an[i];",
             "double a_i = c0 * (u[i] - un[i] - h * vn[i]) + an[i];",
             "Newmark acceleration update with the previous acceleration's sign flipped", C_VS_NUMPY),
    Mutation("newmark_hung_mass_c0", NEWMARK, "jac[i * n + i] += c0 * m->mass_per_torque[i] * tq_new;",
             "jac[i * n + i] += m->mass_per_torque[i] * tq_new;",
             "hung mass enters the Jacobian without c0 = 4/h^2 (a mass where a stiffness belongs: wrong unit)",
             ("tests/test_loading_masses.py::test_kernel_and_numpy_reference_agree_on_a_load_ramp_with_hung_mass",)),
    Mutation("newmark_motor_angle_rule", NEWMARK, "double s_new = state[B2B_I_S] + 0.5 * h * (state[B2B_I_W] + w_new);",
             "double s_new = state[B2B_I_S] + h * w_new;",
             "motor angle by the rectangle rule, not the trapezoid of the speed ramp", C_VS_NUMPY),
    # -- the sensors (b2b_sensors.c) -------------------------------------------------------------------
    Mutation("sensor_window", SENSORS, "if (fabs(x) >= 0.5 * width) return 0.0;", "if (fabs(x) >= width) return 0.0;",
             "Hann window of twice the full width (side lobes of cos^2 beyond the half width)", C_VS_NUMPY),
    Mutation("sensor_effective_mass", SENSORS, "out[cols[q]] = acc / m_eff;", "out[cols[q]] = acc / (2.0 * m_eff);",
             "accelerometer divides by twice the effective mass", C_VS_NUMPY),
    Mutation("sensor_static_force", SENSORS, "* (fm[2 * np_ * st + np_ + p] - f_static);",
             "* fm[2 * np_ * st + np_ + p];",
             "the static mesh force T/(N r_br) not subtracted (dropped term)", C_VS_NUMPY),
    Mutation("sensor_sets_swapped", SENSORS, "static const int sets[2] = {1, 0}", "static const int sets[2] = {0, 1}",
             "test and reaction ring accelerometers swapped (swapped index)", C_VS_NUMPY),
    Mutation("sensor_carrier_speed", SENSORS, "(d->rigid[0] * w + v[0]) / d->radii[0]",
             "(d->rigid[0] * w) / d->radii[0]",
             "tachometer: the reaction carrier's vibration velocity dropped", C_VS_NUMPY),
    # -- the statics and the damping (b2b_statics.c) ---------------------------------------------------
    Mutation("statics_load_factor_2", STATICS, "m->rhs[i] = r - d->force_per_torque[i] * tq;",
             "m->rhs[i] = r - 2.0 * d->force_per_torque[i] * tq;",
             "statics residual with twice the arm load (load vector factor 2)",
             ("tests/test_statics.py::test_constant_stiffness_meshes_share_load_equally",)),
    Mutation("statics_jacobian_floor", STATICS, "k[j] = k[j] > 1e3 ? k[j] : 1e3;", "k[j] = k[j] > 0.0 ? k[j] : 0.0;",
             "no Jacobian floor: a lost contact leaves the Newton matrix singular",
             (f"{T_ERRORS}::test_statics_at_zero_arm_torque_include_the_errors",)),
    Mutation("damping_reference_torque", STATICS, "mean_stiffness_at(m, tq > ref ? tq : ref, m->st_kmean);",
             "mean_stiffness_at(m, ref, m->st_kmean);",
             "damping matrix always at the 10 N.m reference, not at the arm torque", C_VS_NUMPY),
    Mutation("damping_hung_mass", STATICS, "double mij = i == j ? d->mass[i] + m->mass_per_torque[i] * tq : 0.0;",
             "double mij = i == j ? d->mass[i] : 0.0;",
             "mass-proportional damping without the hung mass",
             ("tests/test_loading_masses.py::test_kernel_and_numpy_reference_agree_on_a_load_ramp_with_hung_mass",)),
    # -- the FMU statuses and state (b2b_fmu.c, cosim.c) ------------------------------------------------
    Mutation("fmu_discard_ok", FMU, "        return fmi2Discard;", "        return fmi2OK;",
             "a failed step answers OK instead of Discard", (FMU_ERRORS,)),
    Mutation("fmu_range_bound", FMU, "if (!(lo <= value && value <= hi)) {",
             "if (!(lo <= value && value <= 2.0 * hi)) {",
             "range check accepts values up to twice the upper bound", (FMU_ERRORS,)),
    Mutation("fmu_iso_warn_every_step", FMU, "if (tq > g->d.iso_limit && !g->warned) {", "if (tq > g->d.iso_limit) {",
             "the ISO 6336 warning on every step, not once",
             (f"{FMU_ERRORS}::test_iso6336_torque_warns_once_and_the_flag_is_part_of_the_state",)),
    Mutation("fmu_no_latch", CORE, "        c->error = 1;", "        c->error = 0;",
             "fmu_fail does not latch the error state", (FMU_ERRORS,)),
    Mutation("fmu_time_on_discard", CORE, "if (s <= fmi2Warning) c->time = t + h;", "c->time = t + h;",
             "the FMU's time advances over a discarded step", (FMU_ERRORS,)),
    Mutation("fmu_checksum_skipped", STATES, "if (sum != fmu_fnv1a(data, size - 8)) {",
             "if (0 && sum != fmu_fnv1a(data, size - 8)) {",
             "the FMU state checksum is not verified", (FMU_ERRORS,)),
    Mutation("fmu_checksum_prime", COMMON, "h *= 0x100000001b3ull;", "h *= 0x100000001b5ull;",
             "FNV-1a with a wrong prime (not the documented hash)",
             (f"{FMU_ERRORS}::test_fmpy_statuses", f"{FMU_ERRORS}::test_c_master_statuses")),
    # -- the mesh law: numpy reference (mesh_law.py) ---------------------------------------------------
    Mutation("py_table_phase_wrap", f"{PKG}/mesh_law.py", "i1 = (i0 + 1) % n_phi", "i1 = np.minimum(i0 + 1, n_phi - 1)",
             "numpy table: last phase cell not periodic (off-by-one in a table cell)", C_VS_NUMPY),
    Mutation("py_table_stiffness_weights", f"{PKG}/mesh_law.py", "stiff = (1.0 - w) * k0 + w * k1",
             "stiff = w * k0 + (1.0 - w) * k1", "numpy table: tangent stiffness with the phase weights swapped",
             (*C_VS_NUMPY, "tests/test_statics.py::test_varying_stiffness_shares_load_by_series_stiffness")),
    Mutation("py_mean_stiffness_phases", f"{PKG}/mesh_law.py", "phase = (np.arange(n_phase) + 0.5) / n_phase",
             "phase = np.arange(n_phase) / n_phase",
             "mean stiffness sampled at k/P, not (k + 1/2)/P (the C run time's): damping differs",
             C_VS_NUMPY),
    Mutation("py_pitch_phase_swapped", f"{PKG}/mesh_law.py",
             "pitch_phase=(contact_ratio[0] / 2.0, contact_ratio[1] / 2.0)",
             "pitch_phase=(contact_ratio[1] / 2.0, contact_ratio[0] / 2.0)",
             "analytic law: sun-planet and ring-planet pitch phases swapped (swapped index)",
             (PULSE, "tests/test_spectrum_lines.py",
              f"{SURVIVORS}::test_the_analytic_laws_pitch_point_is_the_centre_of_its_single_contact_span")),
    # -- the model matrices (model.py build_model) -----------------------------------------------------
    Mutation("model_planet_inertia_x2", f"{PKG}/model.py", "+ [rig.inertia_planet] * n_p)",
             "+ [2.0 * rig.inertia_planet] * n_p)", "planet inertia doubled in build_model",
             ("tests/test_planet_count.py::test_one_rigid_body_mode_and_planet_modes_of_multiplicity_n_minus_1",
              "tests/test_modes.py")),
    Mutation("model_ring_mesh_planet_sign", f"{PKG}/model.py", "mesh_coefs[j] = (sig, -sig, -sig * cos_rp)",
             "mesh_coefs[j] = (sig, sig, -sig * cos_rp)", "ring-planet deflection with the planet's sign flipped",
             ("tests/test_modes.py::test_exactly_one_rigid_body_mode_with_kinematic_ratios", "tests/test_statics.py")),
    Mutation("model_k_struct_unit", f"{PKG}/model.py", "k_struct = k_theta / np.outer(radii, radii)",
             "k_struct = k_theta / radii[:, None]", "structural springs divided by r, not r^2 (wrong unit)",
             ("tests/test_statics.py::test_test_ring_support_reacts_minus_arm_torque_and_motor_carries_none",)),
    Mutation("model_hung_mass_unit", f"{PKG}/model.py", "rig.arm_length / (GRAVITY * rbr**2)",
             "rig.arm_length / (GRAVITY * rbr)", "hung mass per torque divided by r_br, not r_br^2 (wrong unit)",
             ("tests/test_loading_masses.py::test_hung_mass_is_the_torque_over_g_l_on_the_reaction_ring",)),
    Mutation("model_test_set_gamma", f"{PKG}/model.py", "gamma_s = gamma if s == 0 else -gamma", "gamma_s = gamma",
             "the test set's sun-ring phase not mirrored (sign)",
             ("tests/test_load_dependence.py::test_planet_path_predicts_the_ring_lines",)),
    # -- the manufacturing errors (mesh_errors.py) -----------------------------------------------------
    Mutation("py_error_lean_sign", f"{PKG}/mesh_errors.py", "lean = -sig * alpha if ring else sig * alpha",
             "lean = sig * alpha if ring else sig * alpha", "ring mesh's line of action tilted the wrong way",
             (PROJECTIONS,)),
    Mutation("py_error_pin_cos", f"{PKG}/mesh_errors.py", "-sig * math.cos(alpha) * err.planet_position[n]",
             "-sig * math.sin(alpha) * err.planet_position[n]", "pin error projected with sin, not cos",
             (PROJECTIONS, f"{T_ERRORS}::test_a_tangential_pin_error_is_a_carrier_rotation_seen_by_one_planet")),
    Mutation("py_error_pulse_base", f"{PKG}/mesh_errors.py", "half_base = 0.5 * contact_ratio",
             "half_base = contact_ratio", "pitch pulse base twice the contact ratio (factor 2)", (PULSE,)),
    Mutation("py_error_wrap", f"{PKG}/mesh_errors.py", "x -= 2.0 * math.pi * math.floor(x / (2.0 * math.pi) + 0.5)",
             "x -= 2.0 * math.pi * math.floor(x / (2.0 * math.pi))",
             "pitch angle wrapped to [0, 2 pi), not [-pi, pi): half the pulse lost", (PULSE,)),
    Mutation("py_error_ring_planet_sign", f"{PKG}/mesh_errors.py", "(-1.0 if ring else 1.0)", "(1.0 if ring else 1.0)",
             "a planet's pitch error loads the ring mesh's flank with +p, not -p",
             (PULSE, f"{SURVIVORS}::test_a_planet_pitch_error_loads_its_two_meshes_as_the_planets_own_rotation_does")),
    # -- the modal analysis (modal.py) -----------------------------------------------------------------
    Mutation("modal_kinetic_without_mass", f"{PKG}/modal.py", "kinetic = mass[:, None] * shapes**2",
             "kinetic = shapes**2", "kinetic energy shares without the masses (dropped factor)",
             ("tests/test_modes.py",)),
    Mutation("modal_sun_shaft_strain_x5", f"{PKG}/modal.py", "rig.k_sun_shaft * (at[\"reaction_sun\"]",
             "5.0 * rig.k_sun_shaft * (at[\"reaction_sun\"]", "sun-shaft strain energy x5 (the issue's example)",
             ("tests/test_modes.py",)),
    Mutation("modal_mesh_strain_linear", f"{PKG}/modal.py", "k_mesh[j] * mesh_def[j] ** 2",
             "0.5 * k_mesh[j] * abs(mesh_def[j])", "mesh strain energy 0.5 k |delta|, not k delta^2 (the issue's)",
             ("tests/test_modes.py",)),
    Mutation("modal_frequency_unit", f"{PKG}/modal.py", "freqs = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)",
             "freqs = np.sqrt(np.maximum(lam, 0.0)) / np.pi", "natural frequencies over pi, not 2 pi (factor 2)",
             ("tests/test_modes.py",
              "tests/test_planet_count.py::test_one_rigid_body_mode_and_planet_modes_of_multiplicity_n_minus_1")),
    Mutation("modal_without_hung_mass", f"{PKG}/modal.py", "mm = np.diag(mass)", "mm = np.diag(model.mass)",
             "modes without the hung mass in M",
             ("tests/test_loading_masses.py::test_modes_with_hung_mass_equal_those_of_a_heavier_ring",)),
    # -- the sweep analysis (harness/analysis.py) -------------------------------------------------------
    Mutation("analysis_sample_rate", "harness/analysis.py", "fs = 1.0 / float(time[1] - time[0])",
             "fs = 0.5 / float(time[1] - time[0])", "spectrum on half the sample rate (frequencies halved)",
             ("tests/test_signal.py::test_report_from_synthetic_runs",)),
    Mutation("analysis_peak_includes_settling", "harness/analysis.py",
             "peak_segment=(float(accel[seg].max()), float(accel[seg].min()))",
             "peak_segment=(float(accel.max()), float(accel.min()))",
             "the segment's peak taken over the whole run, settling transient included",
             ("tests/test_sweep.py::test_a_sweep_row_agrees_with_harness_run",
              "tests/test_harness_e2e.py::test_short_run_writes_csv_and_summary")),
    Mutation("analysis_first_period", "harness/analysis.py", "first = accel[seg][:n_period]",
             "first = accel[:n_period]", "the first-period peak taken before the settle time",
             ("tests/test_sweep.py::test_a_sweep_row_agrees_with_harness_run",
              "tests/test_signal.py::test_report_from_synthetic_runs",
              f"{SURVIVORS}::test_the_first_period_peak_is_taken_after_the_settling_time")),
    Mutation("analysis_fm_order", "harness/analysis.py", "ratio = sig.harmonic_ratio(spectrum, z_r * line_fc, line_fc)",
             "ratio = sig.harmonic_ratio(spectrum, (z_r + 3) * line_fc, line_fc)",
             "2x/1x ratio around the wrong mesh order (Z_r + N)",
             ("tests/test_sweep.py::test_a_sweep_row_agrees_with_harness_run",
              "tests/test_signal.py::test_report_from_synthetic_runs")),
    Mutation("analysis_fm_order_far", "harness/analysis.py",
             "ratio = sig.harmonic_ratio(spectrum, z_r * line_fc, line_fc)",
             "ratio = sig.harmonic_ratio(spectrum, (z_r + 15) * line_fc, line_fc)",
             "2x/1x ratio around a mesh order beyond the +-12-order band (Z_r + 15)",
             ("tests/test_sweep.py::test_a_sweep_row_agrees_with_harness_run",
              "tests/test_signal.py::test_report_from_synthetic_runs")),
)


# ------------------------------------------------------------------------------------------------------
# Running.


@dataclass
class Outcome:
    mutation: Mutation
    result: str  # caught | survived | error | baseline-fails
    seconds: float
    detail: str = ""


def _ignore(directory: str, names: list[str]) -> set[str]:
    return set(shutil.ignore_patterns(*IGNORED)(directory, names))


def snapshot(target: Path) -> Path:
    """The working tree, as it is now, copied to ``target`` (the base of every mutant)."""
    shutil.copytree(ROOT, target, ignore=_ignore, symlinks=True)
    return target


def occurrences(base: Path, m: Mutation) -> int:
    path = base / m.file
    return path.read_text().count(m.original) if path.is_file() else -1


def environment(copy: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(copy / "fmu_src"), str(copy)])
    env.pop("PYTEST_ADDOPTS", None)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def check_imports(copy: Path) -> None:
    """Print where the copy's packages come from; stop if they are not the copy's."""
    code = "import b2b_planetary, harness; print(b2b_planetary.__file__); print(harness.__file__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=copy, env=environment(copy), capture_output=True,
                         text=True, check=False)
    paths = out.stdout.split()
    print(f"imports in the copy: {' '.join(paths) or out.stderr.strip()}")
    if len(paths) != 2 or not all(Path(p).resolve().is_relative_to(copy.resolve()) for p in paths):
        raise SystemExit("the copy's packages are not the ones imported (PYTHONPATH is shadowed): stopping")


def pytest(copy: Path, tests: tuple[str, ...], timeout: float, stop_first: bool = True
           ) -> tuple[int | None, str, float]:
    """(return code, or None on timeout; the output's tail; seconds) of the tests in ``copy``."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rfE",
           f"--basetemp={copy / '.pytest_tmp'}", *(["-x"] if stop_first else []), *tests]
    start = time.monotonic()
    try:
        proc = subprocess.run(cmd, cwd=copy, env=environment(copy), capture_output=True, text=True,
                              timeout=timeout, check=False)
    except subprocess.TimeoutExpired as exc:
        tail = (exc.stdout or b"")[-2000:]
        return None, tail.decode(errors="replace") if isinstance(tail, bytes) else tail, time.monotonic() - start
    return proc.returncode, (proc.stdout + proc.stderr)[-4000:], time.monotonic() - start


def _summary_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    failed = [ln for ln in lines if ln.startswith(("FAILED", "ERROR"))]
    return (failed[0] if failed else (lines[-1] if lines else ""))[:160]


def run_mutation(base: Path, work: Path, m: Mutation, timeout: float) -> Outcome:
    count = occurrences(base, m)
    if count != 1:
        return Outcome(m, "error", 0.0, f"original text found {count} times in {m.file}" if count >= 0
                       else f"{m.file} does not exist")
    copy = work / f"mutant_{m.name}"
    try:
        shutil.copytree(base, copy, symlinks=True)
        path = copy / m.file
        path.write_text(path.read_text().replace(m.original, m.replacement, 1))
        rc, out, seconds = pytest(copy, m.tests, timeout)
    finally:
        shutil.rmtree(copy, ignore_errors=True)
    if rc is None:
        return Outcome(m, "error", seconds, f"timeout after {timeout:g} s")
    if rc == 0:
        return Outcome(m, "survived", seconds, _summary_line(out))
    if rc in (1, 2):  # a test failed, or the mutant broke the collection (the baseline collected)
        return Outcome(m, "caught", seconds, _summary_line(out))
    return Outcome(m, "error", seconds, f"pytest exit {rc}: {_summary_line(out)}")


def baseline(base: Path, mutations: list[Mutation], timeout: float) -> set[str]:
    """Run every claimed test once on the unmutated copy; the node ids that fail there."""
    tests = tuple(dict.fromkeys(t for m in mutations for t in m.tests))
    print(f"baseline: {len(tests)} test selections on the unmutated copy ...", flush=True)
    rc, out, seconds = pytest(base, tests, timeout * 4, stop_first=False)
    failing = set(re.findall(r"^(?:FAILED|ERROR) (\S+)", out, flags=re.MULTILINE))
    print(f"baseline: exit {rc} in {seconds:.0f} s; failing: {sorted(failing) or 'none'}", flush=True)
    if rc not in (0, 1):
        print(out[-2000:])
    shutil.rmtree(base / ".pytest_tmp", ignore_errors=True)
    return failing


def _fails_at_baseline(m: Mutation, failing: set[str]) -> bool:
    return any(f == t or f.startswith(t + "::") or f.startswith(t + "[") for f in failing for t in m.tests)


def print_table(outcomes: list[Outcome]) -> None:
    width = max(len(o.mutation.name) for o in outcomes)
    print(f"\n{'mutation':<{width}}  {'result':<14} {'time':>6}  tests")
    for o in outcomes:
        tests = ", ".join(t.removeprefix("tests/") for t in o.mutation.tests)
        print(f"{o.mutation.name:<{width}}  {o.result:<14} {o.seconds:5.0f}s  {tests}")
        if o.detail:
            print(f"{'':<{width}}    {o.detail}")
    counts = {r: sum(o.result == r for o in outcomes) for r in ("caught", "survived", "error", "baseline-fails")}
    print(f"\n{len(outcomes)} mutations: " + ", ".join(f"{n} {r}" for r, n in counts.items()))
    survivors = [o for o in outcomes if o.result == "survived"]
    if survivors:
        print("\nsurvivors (each needs a test, or a reason why it is equivalent):")
        for o in survivors:
            m = o.mutation
            print(f"  {m.name}: {m.file}: {m.description}\n      {m.original!r} -> {m.replacement!r}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", action="append", metavar="NAME", help="run only this mutation (repeatable)")
    p.add_argument("--list", action="store_true", help="print the table and whether each text occurs once")
    p.add_argument("--jobs", type=int, default=1, help="mutants run in parallel (default 1)")
    p.add_argument("--timeout", type=float, default=420.0, help="seconds per mutant (default 420)")
    p.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of the claimed tests")
    args = p.parse_args(argv)
    chosen = list(MUTATIONS)
    if args.only:
        unknown = sorted(set(args.only) - {m.name for m in MUTATIONS})
        if unknown:
            print(f"unknown mutation(s): {', '.join(unknown)}")
            return 0
        chosen = [m for m in MUTATIONS if m.name in args.only]
    if args.list:
        for m in chosen:
            n = occurrences(ROOT, m)
            flag = "" if n == 1 else f"   <-- occurs {n} times"
            print(f"{m.name}: {m.file}: {m.description}{flag}\n    tests: {' '.join(m.tests)}")
        print(f"{len(chosen)} mutations")
        return 0
    with tempfile.TemporaryDirectory(prefix="b2b_mutants_") as tmp:
        work = Path(tmp)
        base = snapshot(work / "base")
        check_imports(base)
        failing = set() if args.no_baseline else baseline(base, chosen, args.timeout)
        outcomes: list[Outcome] = []

        def one(m: Mutation) -> Outcome:
            if _fails_at_baseline(m, failing):
                o = Outcome(m, "baseline-fails", 0.0, "a claimed test fails without the mutation")
            else:
                o = run_mutation(base, work, m, args.timeout)
            print(f"  {m.name}: {o.result} ({o.seconds:.0f} s) {o.detail}", flush=True)
            return o

        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            outcomes = list(pool.map(one, chosen))
    print_table(outcomes)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``python -m harness system``: the gearbox in a system of FMUs (``systems/rig.ssp``), run by libcosim and by
fmpy, and what the coupling does to the physics.

Cases (1500 rpm; the arm-load profile steps 100 -> 500 N·m; PI designs with a double pole at -1/tau for the
motor's rotor inertia plus the gearbox's reflected inertia, :mod:`harness.system.physics`):

- ``coupled``: the nominal controller in both masters, on the same grid (they must agree);
- ``ideal``: the gearbox alone at the set-point speed (the connection motor -> gearbox replaced by it);
- ``stiff``: a stiff controller, against ``ideal``;
- ``weak-load-step``: a weak controller and the arm-load step (the dip the motor sees);
- ``weak-setpoint-step``: the weak controller and a set-point step (its own time constant with the reflected
  inertia), against the analytic closed loop;
- the co-simulation step study: the nominal case and the set-point step at several communication steps.

Writes ``OUT/<case>.csv`` (time, then ``component.variable`` columns), ``OUT/convergence.csv``,
``OUT/system.json``, ``OUT/figures/system.png`` and ``OUT/report.md``; every file to a temporary name first.

Layer: jobs (the system job). Uses: base (errors, plotting, progress, results, signal), fmu (modes), system
(archive, cosim_masters, physics); b2b_planetary (public API, design, geometry), build_fmu, build_system; numpy.
"""

from __future__ import annotations

import json
import math
import time as wallclock
from pathlib import Path

import numpy as np

from b2b_planetary.design.system_design import LOAD_STEP, ROTOR_INERTIA, SPEED, TAUS, case_overrides
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM

from ..errors import HarnessError
from ..progress import Progress, ltca_note
from ..results import jsonable, write_atomic
from . import physics as phys
from .archive import DEFAULT_SSP, ensure_system, system_stale_reason
from .cosim_masters import run_fmpy, run_libcosim

__all__ = ["DEFAULT_SSP", "TAUS", "ROTOR_INERTIA", "RECORD", "system_stale_reason", "ensure_system", "system_job",
           "case_overrides"]

SETPOINT_STEP = {"time": 0.1, "size": 50.0 * RAD_S_PER_RPM}  # s, rad/s
MIN_DURATION = 0.7  # s: the load step, 0.25 s of settling, one carrier revolution (0.2 s) for spectra
CONVERGENCE_STEPS = (4e-4, 2e-4, 1e-4, 4e-5, 2e-5)  # s, multiples of the gearbox's 2e-5 s internal step
CONVERGED = 0.02  # relative change against the finest step that counts as converged
SETPOINT_TOLERANCE = 0.01  # of the step: the weak set-point response against the analytic closed loop
BAND = 1200.0  # Hz, band of the RMS ripple in the step study (every step's Nyquist frequency is above it)
RECORD = {
    "motor": ["shaft_speed", "electromagnetic_torque", "electrical_power", "shaft_power"],
    "gearbox": ["motor_torque", "carrier_speed", "test_ring_accel", "reaction_ring_accel",
                *(f"mesh_force_test_sun_planet{n}" for n in (1, 2, 3))],
    "load": ["arm_torque"],
}


def _setpoint(t: float) -> float:
    return SPEED + (SETPOINT_STEP["size"] if t >= SETPOINT_STEP["time"] - 1e-12 else 0.0)


def _write_case(out: Path, name: str, data: dict[str, np.ndarray]) -> Path:
    cols = list(data)
    table = np.column_stack([data[c] for c in cols])
    path = out / f"{name}.csv"
    write_atomic(path, lambda tmp: np.savetxt(tmp, table, delimiter=",", header=",".join(cols), comments="",
                                               fmt="%.12g"))
    return path


def _relative_difference(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    """Largest |a − b| over the largest |b| per column."""
    return {k: float(np.max(np.abs(a[k] - b[k])) / max(float(np.max(np.abs(b[k]))), 1e-300)) for k in a if k != "time"}


def steady_window(data: dict[str, np.ndarray], settle: float) -> slice:
    """Whole carrier revolutions after ``settle`` s (carrier lines on bins)."""
    from ..signal import whole_carrier_periods

    return whole_carrier_periods(data["time"], data["gearbox.carrier_speed"], settle)


def ripple(data: dict[str, np.ndarray], settle: float) -> dict[str, dict]:
    """Lines at 1, 2, 3 × fm of motor speed and gearbox motor torque, the largest near them of the test-ring
    acceleration, in the steady window; and the RMS ripple (every frequency, aliases included)."""
    from b2b_planetary import DEFAULT_RIG

    seg = steady_window(data, settle)
    fs = 1.0 / float(data["time"][1] - data["time"][0])
    fc = float(np.mean(data["gearbox.carrier_speed"][seg]) / (2 * math.pi))
    out: dict[str, dict] = {"fc_hz": fc, "fm_hz": DEFAULT_RIG.teeth_ring * fc}
    for key in ("motor.shaft_speed", "gearbox.motor_torque", "gearbox.test_ring_accel"):
        lines = phys.mesh_lines(data[key][seg], fs, fc, DEFAULT_RIG.teeth_ring, exact=key != "gearbox.test_ring_accel")
        out[key] = {f"{k}xfm": {"freq_hz": f, "amp": a} for k, (f, a) in lines.items()}
        out[key]["rms"] = float(np.std(data[key][seg]))
        out[key]["band_rms"] = phys.band_rms(data[key][seg], fs, BAND)
    return out


def power_balance(data: dict[str, np.ndarray], settle: float) -> dict[str, float]:
    """Means over the steady window (W): motor electrical power, power into the gearbox, recirculated power."""
    seg = steady_window(data, settle)
    forces = np.column_stack([data[f"gearbox.mesh_force_test_sun_planet{n}"][seg] for n in (1, 2, 3)])
    recirc = phys.recirculated_power(forces, data["motor.shaft_speed"][seg])
    into = data["gearbox.motor_torque"][seg] * data["motor.shaft_speed"][seg]
    return {"motor_electrical_w": float(np.mean(data["motor.electrical_power"][seg])),
            "into_gearbox_w": float(np.mean(into)), "recirculated_w": float(np.mean(recirc)),
            "arm_torque_nm": float(np.mean(data["load.arm_torque"][seg]))}


def load_step_dip(data: dict[str, np.ndarray], tau: float, j_total: float, kp: float, ki: float,
                  load_step: dict = LOAD_STEP) -> dict[str, float]:
    """The speed dip after the arm-load step (ripple averaged out over 10 ms) against the dip a motor-side load
    step of the sun torque the arm step adds (dT·Z_s/Z_r) would cause."""
    from b2b_planetary import DEFAULT_RIG

    t, w = data["time"], data["motor.shaft_speed"]
    h = float(t[1] - t[0])
    smooth = phys.moving_average(w, round(0.01 / h))
    t0 = load_step["time"]
    before = (t > t0 - 0.05) & (t < t0 - 0.005)
    after = (t >= t0) & (t <= t0 + 5 * tau)
    dip = float(np.mean(smooth[before]) - np.min(smooth[after]))
    d_sun = (load_step["after"] - load_step["before"]) * DEFAULT_RIG.teeth_sun / DEFAULT_RIG.teeth_ring
    tt = np.linspace(0.0, 5 * tau, 2001)
    hypothetical = float(-np.min(phys.load_step_response(tt, j_total, kp, ki)) * d_sun)
    return {"dip_rad_s": dip, "motor_side_step_dip_rad_s": hypothetical, "ratio": dip / hypothetical,
            "sun_torque_step_nm": d_sun}


def setpoint_error(data: dict[str, np.ndarray], j_total: float, kp: float, ki: float) -> float:
    """Largest |measured − analytic| speed response after the set-point step, per unit step."""
    t, w = data["time"], data["motor.shaft_speed"]
    sel = t > SETPOINT_STEP["time"]
    model = phys.setpoint_step_response(t[sel] - SETPOINT_STEP["time"], j_total, kp, ki)
    return float(np.max(np.abs((w[sel] - SPEED) / SETPOINT_STEP["size"] - model)))


#: Envelope bins of the top row's 1 s signals (a 5 ms bin holds ~5 cycles of the 3·fm ripple at 1500 rpm).
FIGURE_BINS = 200


def gearbox_modes(ssp: Path, torque: float) -> np.ndarray:
    """Natural frequencies (Hz, rigid-body mode dropped) of the SSP archive's gearbox FMU at ``torque`` (N·m):
    its own mesh table and parameters (:func:`harness.fmu.modes.fmu_natural_frequencies`)."""
    import tempfile
    import zipfile

    import build_system as builder

    from ..fmu.modes import fmu_natural_frequencies

    name = builder.COMPONENTS["gearbox"][1]
    with zipfile.ZipFile(ssp) as z, tempfile.TemporaryDirectory(prefix="b2b_ssp_") as tmp:
        fmu = Path(tmp) / name
        fmu.write_bytes(z.read(f"resources/{name}"))
        return fmu_natural_frequencies(fmu, [torque], what="the system figure's natural frequencies")[torque]


def _figure(out: Path, cases: dict[str, dict], settle: float, j_total: float,
            modes: np.ndarray | None = None) -> Path:
    """figures/system.png; ``modes``: the gearbox's natural frequencies (Hz) at the load after the step, the
    lowest of which the spectrum's low peak is labelled with."""
    from ..plotting import plot_long, plt
    from ..signal import amplitude_spectrum

    fig, ax = plt.subplots(2, 2, figsize=(12, 7))
    width = None
    # The top row's signals carry the mesh ripple (~1 kHz) over 1 s: as lines they are solid bands, so draw
    # each as its envelope (min–max per bin, a band) with the bin means (a line): the slow response reads.
    for j, name in enumerate(("coupled", "stiff", "weak-load-step")):
        d = cases[name]
        for col, (a, y) in enumerate(((ax[0, 0], d["motor.shaft_speed"] / RAD_S_PER_RPM),
                                      (ax[0, 1], d["gearbox.motor_torque"]))):
            env = plot_long(a, d["time"], y, color=f"C{j}", label=name, bins=FIGURE_BINS, lw=1.2, alpha=0.1,
                            edges=True)
            if env is not None and col == 0:
                width = 1e3 * (d["time"][-1] - d["time"][0]) / len(env.t)
    d = cases["weak-setpoint-step"]
    ax[1, 0].plot(d["time"], d["motor.shaft_speed"] / RAD_S_PER_RPM, lw=0.8, label="weak, set-point step")
    t = d["time"][d["time"] > SETPOINT_STEP["time"]]
    kp, ki = phys.controller_gains(TAUS["weak"], j_total)
    for j, style, what in ((j_total, "--", "J_rotor + J_refl"), (ROTOR_INERTIA, ":", "J_rotor alone")):
        model = SPEED + SETPOINT_STEP["size"] * phys.setpoint_step_response(t - SETPOINT_STEP["time"], j, kp, ki)
        ax[1, 0].plot(t, model / RAD_S_PER_RPM, style, color="k", lw=0.9, label=f"closed loop, {what}")
    # coupled and ideal lie on each other (the stiffness of the coupling barely moves the lines): ideal dashed
    # on top, so both show.
    for name, style, lw in (("coupled", "-", 1.2), ("ideal", "--", 0.8)):
        d = cases[name]
        seg = steady_window(d, settle)
        spec = amplitude_spectrum(d["gearbox.test_ring_accel"][seg], 1.0 / float(d["time"][1] - d["time"][0]))
        ax[1, 1].plot(spec.freq, spec.amp, style, lw=lw, label=name)
        if name == "coupled":
            window = (float(d["time"][seg][0]), float(d["time"][seg][-1]))
            low = spec.freq < 0.5 * float(spec.freq[np.argmax(spec.amp)])  # below the mesh lines
            if modes is not None and len(modes) and low.any():
                # The low peak is the rig's first elastic mode (the reaction ring swinging on the arm's hung
                # weights), rung by the load step and lightly damped: name it, or it reads as a mesh line.
                j = int(np.argmax(np.where(low, spec.amp, 0.0)))
                ax[1, 1].annotate(f"{spec.freq[j]:.0f} Hz: the first mode ({modes[0]:.1f} Hz at "
                                  f"{LOAD_STEP['after']:g} N·m),\nrung by the load step",
                                  (spec.freq[j], spec.amp[j]), xytext=(0.3, 0.72), textcoords="axes fraction",
                                  fontsize=8, color="C3", va="top",
                                  arrowprops={"arrowstyle": "->", "color": "C3", "lw": 0.8})
    band = f"bands: min–max per {width:.2g} ms, lines: mean" if width else None
    ax[0, 0].set(xlabel="Time (s)", ylabel="Motor speed (rpm)", title="Motor speed (arm-load step at 0.2 s)")
    ax[0, 1].set(xlabel="Time (s)", ylabel="Torque (N·m)", title="Torque the gearbox takes from the motor")
    ax[1, 0].set(xlabel="Time (s)", ylabel="Motor speed (rpm)", title="Weak controller: set-point step")
    ax[1, 1].set(xlabel="Frequency (Hz)", ylabel="Amplitude (m/s², peak)", xlim=(0, 2500),
                 title=f"Test-ring spectrum, {window[0]:.2f}–{window[1]:.2f} s at {LOAD_STEP['after']:g} N·m "
                 "(after the load step)")
    for a in ax[0]:
        lo, hi = a.get_ylim()
        a.set_ylim(lo, hi + 0.3 * (hi - lo))  # headroom: the legend hides no band
        a.legend(fontsize=8, title=band, title_fontsize=8, loc="upper center", ncol=3, frameon=False)
    for a in ax[1]:
        a.legend(fontsize=8)
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "figures" / "system.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return path


def _report(summary: dict) -> str:
    c, cv = summary["checks"], summary["convergence"]
    r, p, d = summary["ripple"], summary["power"], summary["weak_load_step"]
    sp = r["motor.shaft_speed"]
    tq = r["gearbox.motor_torque"]
    setpoint_by_step = ", ".join(f"{row['setpoint_error']:.2%} at {row['step_s']:g} s" for row in cv["rows"]) or "-"
    head = ("| h (s) | speed 3×fm (rad/s) | torque 3×fm (N·m) | torque 1×fm (N·m) | accel 1×fm (m/s²) "
            f"| speed RMS < {BAND:g} Hz (rad/s) | set-point error | wall (s) |")
    rows = "\n".join(
        f"| {row['step_s']:.0e} | {row['speed_3xfm']:.4g} | {row['torque_3xfm']:.4g} | {row['torque_1xfm']:.3g} | "
        f"{row['accel_1xfm']:.4g} | {row['speed_rms']:.3g} | {row['setpoint_error']:.3%} | {row['wall_s']:.1f} |"
        for row in cv["rows"])
    return f"""# The gearbox in a system of FMUs (`{summary['ssp']}`)

Motor (PI speed control, J_rotor = {summary['rotor_inertia']} kg·m²) -> gearbox `motor_speed`, gearbox
`motor_torque` -> motor `load_torque`, arm-load profile -> `arm_torque`; {summary['duration_s']} s at
h = {summary['step_s']:g} s. Reflected inertia of the gearbox (rigid-body mode):
{summary['reflected_inertia']:.4g} kg·m².

## Checks
- libcosim vs fmpy, same grid: largest relative difference {c['libcosim_vs_fmpy']:.3g} (every recorded variable).
- stiff controller (tau = {TAUS['stiff']} s) vs the ideal speed source: test-ring acceleration
  {c['stiff_vs_ideal_accel']:.3%} of its peak, fm line {c['stiff_vs_ideal_fm_line']:.3%}.
- weak controller (tau = {TAUS['weak']} s), set-point step: largest deviation from the analytic closed loop with
  J_rotor + J_refl {c['weak_setpoint_error']:.3%} of the step at h = {summary['step_s']:g} s (with J_rotor alone
  {c['weak_setpoint_error_rotor_only']:.3%}); at the step study's steps: {setpoint_by_step}.
- weak controller, arm-load step {LOAD_STEP['before']:g} -> {LOAD_STEP['after']:g} N·m: speed dip
  {d['dip_rad_s']:.3g} rad/s, against {d['motor_side_step_dip_rad_s']:.3g} rad/s if the motor carried the
  {d['sun_torque_step_nm']:.3g} N·m of sun torque the step adds (ratio {d['ratio']:.2g}): power recirculates.

## Power (steady window, {p['arm_torque_nm']:.0f} N·m)
Motor electrical {p['motor_electrical_w']:.3g} W, into the gearbox {p['into_gearbox_w']:.3g} W, recirculated
{p['recirculated_w']:.4g} W.

## Ripple (nominal controller, steady window; fm = {r['fm_hz']:.2f} Hz)
| quantity | 1×fm | 2×fm | 3×fm | RMS |
|---|---|---|---|---|
| motor speed (rad/s) | {sp['1xfm']['amp']:.3g} | {sp['2xfm']['amp']:.3g} | {sp['3xfm']['amp']:.3g} | {sp['rms']:.3g} |
| motor torque (N·m) | {tq['1xfm']['amp']:.3g} | {tq['2xfm']['amp']:.3g} | {tq['3xfm']['amp']:.3g} | {tq['rms']:.3g} |

Lines at exactly k·fm (carrier order 65·k). 1× and 2×fm cancel in any torsional quantity: the three planets'
meshes are phased by 65/3 of a cycle, so only multiples of 3·fm reach the sun shaft. The RMS holds every
frequency the step resolves (and what folds into it: see the step study).

## Co-simulation step
{head}
|---|---|---|---|---|---|---|---|
{rows}

Converged (the three lines within {CONVERGED:.0%} of the finest step, {cv['finest_s']:g} s, and the set-point
response within {SETPOINT_TOLERANCE:.0%} of the analytic closed loop, at that step and every finer one):
from h = {cv['converged_step_s']} s. The band RMS is not part of it: what it holds beyond the 3·fm line is
mesh harmonics above fs/2 folded into the band (aliases the motor answers), and it keeps falling down to the
finest step. Each run: {MIN_DURATION} s (nominal case) and
{SETPOINT_STEP['time'] + 6 * TAUS['weak']:.1f} s (set-point step), fmpy.
"""


def _convergence(ssp: Path, duration: float, steps: tuple[float, ...], j_total: float, settle: float,
                 progress: bool, tick=None) -> dict:
    kp_w, ki_w = phys.controller_gains(TAUS["weak"], j_total)
    rows = []
    for h in steps:
        start = wallclock.perf_counter()
        d = run_fmpy(ssp, duration, h, RECORD, case_overrides(TAUS["nominal"]), progress=progress,
                     label=f"h = {h:g} s")
        if tick is not None:
            tick()
        sp = run_fmpy(ssp, SETPOINT_STEP["time"] + 6 * TAUS["weak"], h, RECORD,
                      case_overrides(TAUS["weak"], load_step=None), {"motor.speed_setpoint": _setpoint},
                      progress=progress, label=f"h = {h:g} s, set-point")
        if tick is not None:
            tick()
        rp = ripple(d, settle)
        rows.append({"step_s": h, "speed_3xfm": rp["motor.shaft_speed"]["3xfm"]["amp"],
                     "torque_3xfm": rp["gearbox.motor_torque"]["3xfm"]["amp"],
                     "torque_1xfm": rp["gearbox.motor_torque"]["1xfm"]["amp"],
                     "accel_1xfm": rp["gearbox.test_ring_accel"]["1xfm"]["amp"],
                     "speed_rms": rp["motor.shaft_speed"]["band_rms"],
                     "setpoint_error": setpoint_error(sp, j_total, kp_w, ki_w),
                     "wall_s": wallclock.perf_counter() - start})
    finest = min(rows, key=lambda r: r["step_s"])
    # The physical lines decide; the band RMS (aliases folded into the band) is reported beside them.
    measures = ("speed_3xfm", "torque_3xfm", "accel_1xfm")
    for row in rows:
        row["worst_change"] = max(abs(row[m] - finest[m]) / abs(finest[m]) for m in measures)
        row["converged"] = row["worst_change"] <= CONVERGED and row["setpoint_error"] <= SETPOINT_TOLERANCE
    ok = [r["step_s"] for r in sorted(rows, key=lambda r: -r["step_s"])
          if all(q["converged"] for q in rows if q["step_s"] <= r["step_s"])]
    return {"rows": rows, "finest_s": finest["step_s"], "measures": list(measures),
            "converged_step_s": ok[0] if ok else None}


def _plan(ssp: Path, duration: float, step: float, j_refl: float, bars: bool) -> dict:
    """The cases, each a run to make: name -> a callable returning the run's recorded signals."""
    nominal = case_overrides(TAUS["nominal"], reflected=j_refl)
    return {
        "coupled": lambda: run_libcosim(ssp, duration, step, RECORD, nominal, progress=bars, label="coupled"),
        "coupled-fmpy": lambda: run_fmpy(ssp, duration, step, RECORD, nominal, progress=bars, label="coupled"),
        "ideal": lambda: run_fmpy(ssp, duration, step, RECORD, nominal, {"gearbox.motor_speed": lambda t: SPEED},
                                  progress=bars, label="ideal"),
        "stiff": lambda: run_fmpy(ssp, duration, step, RECORD, case_overrides(TAUS["stiff"], reflected=j_refl),
                                  progress=bars, label="stiff"),
        "weak-load-step": lambda: run_fmpy(ssp, max(duration, LOAD_STEP["time"] + 6 * TAUS["weak"]), step, RECORD,
                                           case_overrides(TAUS["weak"], reflected=j_refl), progress=bars,
                                           label="weak-load-step"),
        "weak-setpoint-step": lambda: run_fmpy(ssp, SETPOINT_STEP["time"] + 6 * TAUS["weak"], step, RECORD,
                                               case_overrides(TAUS["weak"], load_step=None, reflected=j_refl),
                                               {"motor.speed_setpoint": _setpoint}, progress=bars,
                                               label="weak-setpoint-step"),
    }


def _checks(cases: dict, settle: float, j_total: float, kp_w: float, ki_w: float) -> tuple[dict, dict]:
    """The cross-checks of the cases (relative differences, setpoint errors) and the ideal case's ripple."""
    ideal, stiff = cases["ideal"], cases["stiff"]
    seg = steady_window(ideal, settle)
    accel = "gearbox.test_ring_accel"
    r_stiff, r_ideal = ripple(stiff, settle), ripple(ideal, settle)
    checks = {
        "libcosim_vs_fmpy": max(_relative_difference(cases["coupled"], cases["coupled-fmpy"]).values()),
        "stiff_vs_ideal_accel": float(np.max(np.abs(stiff[accel][seg] - ideal[accel][seg]))
                                      / np.max(np.abs(ideal[accel][seg]))),
        "stiff_vs_ideal_fm_line": abs(r_stiff[accel]["1xfm"]["amp"] - r_ideal[accel]["1xfm"]["amp"])
        / r_ideal[accel]["1xfm"]["amp"],
        "weak_setpoint_error": setpoint_error(cases["weak-setpoint-step"], j_total, kp_w, ki_w),
        "weak_setpoint_error_rotor_only": setpoint_error(cases["weak-setpoint-step"], ROTOR_INERTIA, kp_w, ki_w),
    }
    return checks, r_ideal


def _write_outputs(out: Path, ssp: Path, summary: dict, cases: dict, settle: float, j_total: float) -> Path:
    """The cases' CSVs, the step study's table, the figure, system.json and the report; returns the report."""
    for name, data in cases.items():
        _write_case(out, name, data)
    rows = summary["convergence"]["rows"]
    if rows:
        keys = list(rows[0])
        table = np.array([[row[k] for k in keys] for row in rows])
        write_atomic(out / "convergence.csv", lambda tmp: np.savetxt(tmp, table, delimiter=",", header=",".join(keys),
                                                                      comments="", fmt="%.8g"))
    try:
        modes = gearbox_modes(ssp, LOAD_STEP["after"])
    except (HarnessError, KeyError, OSError, ValueError):  # a gearbox without a mesh table: the peak unlabelled
        modes = None
    _figure(out, cases, settle, j_total, modes)
    write_atomic(out / "system.json", lambda tmp: tmp.write_text(json.dumps(jsonable(summary), indent=2) + "\n"))
    report = out / "report.md"
    write_atomic(report, lambda tmp: tmp.write_text(_report(summary) if rows else _report_no_study(summary)))
    return report


def system_job(out: Path, *, ssp: Path = DEFAULT_SSP, duration: float = 1.0, step: float = 1e-4,
               convergence_steps: tuple[float, ...] = CONVERGENCE_STEPS, build: bool = True,
               tables: str | None = None, progress: bool = True) -> Path:
    """Run every case and the step study; write the outputs under ``out``; return the report's path."""
    if not (math.isfinite(duration) and duration >= MIN_DURATION):
        raise HarnessError(f"--duration must be >= {MIN_DURATION} s (load step, settling, one carrier "
                           f"revolution), got {duration!r}")
    if build and system_stale_reason(ssp, tables) is not None:
        import build_fmu

        if (build_fmu.DEFAULT_TABLES if tables is None else tables) == "ltca":
            ltca_note()  # the gearbox FMU the archive is built with ships the paper rig's tables
    ssp = ensure_system(ssp, tables=tables, build=build)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    settle = LOAD_STEP["time"] + 0.25
    j_refl = phys.reflected_inertia()
    j_total = ROTOR_INERTIA + j_refl
    start = wallclock.perf_counter()
    # One progress style (harness.progress): a bar of the runs on a terminal, a line every 10 s when redirected
    # ("system: 3/16 runs, 45 s elapsed"). No bar per run: most runs end before a transient bar first redraws,
    # so a terminal showed nothing until the job ended.
    bars = False
    plan = _plan(ssp, duration, step, j_refl, bars)
    tally = Progress(len(plan) + 2 * len(convergence_steps or ()), "system", "runs", enabled=progress)
    with tally:
        cases = {}
        for name, run in plan.items():
            cases[name] = run()
            tally.update()
        convergence = (_convergence(ssp, MIN_DURATION, tuple(convergence_steps), j_total, settle, bars,
                                    tick=tally.update)
                       if convergence_steps else {"rows": [], "finest_s": None, "converged_step_s": None})
    kp_w, ki_w = phys.controller_gains(TAUS["weak"], j_total)
    checks, r_ideal = _checks(cases, settle, j_total, kp_w, ki_w)
    summary = {
        "ssp": str(ssp), "duration_s": duration, "step_s": step, "rotor_inertia": ROTOR_INERTIA,
        "reflected_inertia": j_refl, "taus_s": TAUS, "load_step": LOAD_STEP, "setpoint_step": SETPOINT_STEP,
        "checks": checks, "ripple": ripple(cases["coupled"], settle), "ripple_ideal": r_ideal,
        "power": power_balance(cases["coupled"], settle),
        "weak_load_step": load_step_dip(cases["weak-load-step"], TAUS["weak"], j_total, kp_w, ki_w),
        "convergence": convergence,
    }
    summary["wall_time_s"] = wallclock.perf_counter() - start
    return _write_outputs(out, ssp, summary, cases, settle, j_total)


def _report_no_study(summary: dict) -> str:
    summary = {**summary, "convergence": {"rows": [], "finest_s": float("nan"), "converged_step_s": "(not run)"}}
    return _report(summary)

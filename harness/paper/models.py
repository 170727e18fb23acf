"""The torsional and the lateral–torsional model side by side: what the paper job's section "Torsional and
lateral–torsional models" and ``benchmarks/model_comparison.py`` show, computed the same way for both.

The quantities, from the analyses of the paper's scenarios (:class:`harness.analysis.CaseAnalysis`) and the
modes of each model: the test-ring peak over the first carrier period at 100 N·m; the largest line within
:data:`HALF_WIDTH` carrier orders of 1×fm and 2×fm (orders 65 ± 3, 130 ± 3 on the paper's rig) and their ratio
at each load; the 1×fm line's growth 100 → 900 N·m; the variable-load run's dominant line; the natural
frequencies below :data:`F_MAX_HZ` at 100 N·m with their types (Lin & Parker's: rotational, translational,
planet, mixed). Nothing here runs a simulation: the callers hand the analyses in.

The paper's load effect (§4.1.2, Fig. 11): its 1×fm line stays within 0–4 m/s² at every load while its 2×fm
line grows with load. :func:`load_effect` says per criterion whether a model's numbers show it.

Layer: jobs (the paper job). Uses: base (analysis), paper (values); b2b_planetary (public API, models); numpy.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..analysis import CaseAnalysis
from . import values as pv

__all__ = ["MODELS", "MODEL_TITLES", "LT_GEARBOX", "HALF_WIDTH", "F_MAX_HZ", "PAPER_1X_RANGE_M_S2",
           "PAPER_LINE_SCALE_M_S2", "line_near", "amp_text", "signed",
           "model_numbers", "mode_rows", "torsional_mode_types", "group_modes", "load_effect", "comparison_markdown",
           "damping_cases", "model_rig"]

REPO_ROOT = Path(__file__).resolve().parents[2]
#: The lateral–torsional model of the paper's rig: the paper's gearbox file plus chosen bearings.
LT_GEARBOX = REPO_ROOT / "gearboxes" / "hammami-2016-lateral-torsional.toml"
#: The models the paper job can run (``--models``), in the order the tables show them.
MODELS = ("torsional", "lateral-torsional")
MODEL_TITLES = {"torsional": "torsional", "lateral-torsional": "lateral–torsional"}
#: Carrier orders either side of k·Z_r searched for the 1×/2× fm lines (65 ± 3, 130 ± 3 on the paper's rig).
HALF_WIDTH = 3
#: Natural frequencies listed: below this (Hz).
F_MAX_HZ = 3000.0
#: The paper's Fig. 11: the 1×fm line stays in this range (m/s²) at every load.
PAPER_1X_RANGE_M_S2 = (0.0, 4.0)
#: The least 1×fm line at 100 N·m (m/s²) taken as on the paper's scale: a tenth of the 0–4 m/s² axis of its
#: Fig. 8a zoom on 1×fm (automatic limits: its largest line there is of order 1 m/s²). A model whose lines are
#: orders of magnitude below the paper's does not show its load effect, whatever their trend.
PAPER_LINE_SCALE_M_S2 = 0.4


def model_rig(model: str):
    """The :class:`b2b_planetary.Rig` of ``model`` ("torsional": the paper's gearbox file, b2b_planetary's
    DEFAULT_RIG; "lateral-torsional": :data:`LT_GEARBOX`)."""
    from b2b_planetary import DEFAULT_RIG, load_gearbox

    if model == "torsional":
        return DEFAULT_RIG
    if model == "lateral-torsional":
        return load_gearbox(LT_GEARBOX)
    raise ValueError(f"unknown model {model!r}: one of {', '.join(MODELS)}")


def damping_cases(rig) -> dict[str, object]:
    """The four damping cases of the comparison, by name: the paper's Rayleigh (the rig as it is), and mesh
    damping ratios 0.02, 0.05, 0.1 with Rayleigh off. The lateral–torsional rig keeps its bearing dashpots
    (``zeta_bearing_*``) in all four."""
    cases = {"rayleigh (paper)": rig}
    for zeta in (0.02, 0.05, 0.1):
        cases[f"mesh zeta={zeta:g}"] = replace(rig, rayleigh_stiffness=0.0, rayleigh_mass=0.0,
                                               mesh_damping_ratio=zeta)
    return cases


def line_near(a: CaseAnalysis, order: float, half_width: float = HALF_WIDTH) -> dict:
    """The largest spectral line within ``half_width`` carrier orders of ``order``: amplitude (m/s²), carrier
    order and frequency (Hz; the order for an order-tracked spectrum)."""
    orders = a.spectrum.freq if a.in_orders else a.spectrum.freq / a.fc
    amp = np.where(np.abs(orders - order) <= half_width + 1e-9, a.spectrum.amp, -1.0)
    i = int(np.argmax(amp))
    if amp[i] < 0:
        raise ValueError(f"{a.name}: no spectral line within {half_width} orders of order {order}")
    return {"amp_m_s2": float(a.spectrum.amp[i]), "order": float(orders[i]), "freq_hz": float(a.spectrum.freq[i])}


def model_numbers(stationary: dict[float, CaseAnalysis], variable: CaseAnalysis | None, modes: list[dict] | None,
                  teeth_ring: int = 65) -> dict:
    """One model's numbers (JSON-ready) from its analyses: ``stationary`` keyed by arm torque (N·m), the
    variable-load run (or None), its modes (:func:`mode_rows`, or None)."""
    out: dict = {"loads": []}
    any_run = next(iter(stationary.values()), variable)
    if any_run is not None:
        out["output_step_s"] = float(any_run.time[1] - any_run.time[0])
    for load, a in sorted(stationary.items()):
        l1, l2 = line_near(a, teeth_ring), line_near(a, 2 * teeth_ring)
        out["loads"].append({"arm_torque_Nm": float(load), "line_1x": l1, "line_2x": l2,
                             "ratio_2x_1x": l2["amp_m_s2"] / l1["amp_m_s2"] if l1["amp_m_s2"] > 0 else float("inf"),
                             "harness_ratio_2x_1x": float(a.ratio_2x_1x),
                             "dominant": {"freq_hz": float(a.dominant[0]), "order": float(a.dominant_order),
                                          "amp_m_s2": float(a.dominant[1])}})
    base = stationary.get(100.0)
    out["peak_100_Nm_m_s2"] = [float(x) for x in base.peak_period] if base is not None else None
    by_load = {row["arm_torque_Nm"]: row for row in out["loads"]}
    if 100.0 in by_load and 900.0 in by_load:
        out["growth_1x_100_to_900"] = by_load[900.0]["line_1x"]["amp_m_s2"] / by_load[100.0]["line_1x"]["amp_m_s2"]
        out["growth_2x_100_to_900"] = by_load[900.0]["line_2x"]["amp_m_s2"] / by_load[100.0]["line_2x"]["amp_m_s2"]
    if variable is not None:
        f, amp = variable.dominant
        out["variable_load"] = {"dominant_hz": float(f), "dominant_order": float(variable.dominant_order),
                                "dominant_amp_m_s2": float(amp)}
    if modes is not None:
        out["modes"] = modes
    out["load_effect"] = load_effect(out)
    return out


def load_effect(numbers: dict) -> dict:
    """Whether a model's numbers (:func:`model_numbers`) show the paper's load effect, per criterion: the 1×fm
    line at the lightest load on the paper's scale (at least :data:`PAPER_LINE_SCALE_M_S2`), the 1×fm line within
    :data:`PAPER_1X_RANGE_M_S2` at every load, the 2×fm line and the 2×/1× ratio rising at every step of load;
    ``reproduced`` when all four hold (needs at least two loads)."""
    rows = numbers["loads"]
    l1 = [r["line_1x"]["amp_m_s2"] for r in rows]
    l2 = [r["line_2x"]["amp_m_s2"] for r in rows]
    ratio = [r["ratio_2x_1x"] for r in rows]
    lo, hi = PAPER_1X_RANGE_M_S2
    rising = lambda v: len(v) >= 2 and all(b > a for a, b in zip(v, v[1:], strict=False))  # noqa: E731
    res = {"on_paper_scale": bool(rows) and l1[0] >= PAPER_LINE_SCALE_M_S2,
           "1x_within_paper_range": bool(rows) and all(lo <= x <= hi for x in l1),
           "2x_rises": rising(l2), "ratio_rises": rising(ratio)}
    res["reproduced"] = all(res.values())
    return res


def torsional_mode_types(rig, mesh_law, arm_torque: float = 100.0, tol: float = 1e-6) -> list[tuple[float, str]]:
    """(frequency Hz, type) of every mode of the torsional model (``b2b_planetary.modal_analysis``), typed as
    Lin & Parker type them (what ``lateral_torsional.mode_types`` does with translations): *rotational* — every
    planet of a set moves alike; *planet* — the central members (sun, ring, carrier of both sets) are still;
    else *mixed*. The kinetic energy of each mode decides, with ``tol`` the energy share taken as zero."""
    from b2b_planetary import build_model, modal_analysis

    res = modal_analysis(arm_torque, rig, mesh_law)
    mass = build_model(rig, mesh_law).mass_at(arm_torque)
    names = res.coordinate_names
    planets = {s: [i for i, n in enumerate(names) if n.startswith(f"{s}_planet")] for s in ("reaction", "test")}
    central = [i for i, n in enumerate(names) if "planet" not in n]
    out = []
    for k, f in enumerate(res.frequencies):
        q = res.shapes[:, k]
        energy = mass * q**2
        total = float(energy.sum())
        unlike = sum(float(mass[j] * (q[j] - q[idx[0]]) ** 2) for idx in planets.values() for j in idx[1:]) / total
        still = float(energy[central].sum()) / total
        kind = "rotational" if unlike < tol else ("planet" if still < tol else "mixed")
        out.append((float(f), kind))
    return out


def mode_rows(model: str, rig, mesh_law, arm_torque: float = 100.0, f_max: float = F_MAX_HZ) -> list[dict]:
    """The natural frequencies of ``model`` below ``f_max`` (Hz) at ``arm_torque`` (N·m), grouped by repeated
    frequency: ``frequency_hz``, ``multiplicity``, ``type``. Torsional: :func:`torsional_mode_types`;
    lateral–torsional: ``b2b_planetary.models.lateral_torsional.modes``."""
    if model == "torsional":
        typed = torsional_mode_types(rig, mesh_law, arm_torque)
    elif model == "lateral-torsional":
        from b2b_planetary.models import lateral_torsional as lt

        m = lt.modes(rig, mesh_law, arm_torque)
        typed = [(float(f), t) for f, t in zip(m.frequencies, m.types, strict=True)]
    else:
        raise ValueError(f"unknown model {model!r}: one of {', '.join(MODELS)}")
    return group_modes([(f, t) for f, t in typed if f < f_max])


def group_modes(typed: list[tuple[float, str]], rel_tol: float = 1e-4) -> list[dict]:
    """(frequency, type) pairs, ascending, merged where the frequencies agree to ``rel_tol`` (repeated modes)."""
    out: list[dict] = []
    for f, kind in sorted(typed):
        last = out[-1] if out else None
        if last is not None and abs(f - last["frequency_hz"]) <= rel_tol * max(f, 1.0):
            last["multiplicity"] += 1
            if kind not in last["type"].split("/"):
                last["type"] += f"/{kind}"
        else:
            out.append({"frequency_hz": f, "multiplicity": 1, "type": kind})
    return out


def _modes_cell(modes: list[dict] | None) -> str:
    if not modes:
        return "—"
    return "; ".join(f"{m['frequency_hz']:.1f}" + (f" ×{m['multiplicity']}" if m["multiplicity"] > 1 else "")
                     + f" {m['type']}" for m in modes)


def amp_text(x: float) -> str:
    """An amplitude (m/s²) in words that keep small lines readable: 2 decimals from 0.1 up, else 2 significant
    digits (0.0014)."""
    return f"{x:.2f}" if abs(x) >= 0.1 else f"{x:.2g}"


def signed(x: float, digits: int = 1) -> str:
    """``x`` with its sign and a true minus sign: +7.1, −4.4."""
    return f"{x:+.{digits}f}".replace("-", "−")


def _line_cell(line: dict) -> str:
    return f"{amp_text(line['amp_m_s2'])} (order {line['order']:.0f})"


def _verdict(effect: dict) -> str:
    parts = [(f"1×fm ≥ {PAPER_LINE_SCALE_M_S2:g} m/s² at the lightest load", effect["on_paper_scale"]),
             ("1×fm in 0–4 m/s²", effect["1x_within_paper_range"]), ("2×fm rises", effect["2x_rises"]),
             ("2×/1× rises", effect["ratio_rises"])]
    text = ", ".join(f"{name}: {'yes' if ok else 'no'}" for name, ok in parts)
    return f"**{'reproduced' if effect['reproduced'] else 'not reproduced'}** ({text})"


def comparison_markdown(numbers: dict[str, dict], *, detailed: bool = True) -> str:
    """The side-by-side table of :func:`model_numbers` of each model (by name, :data:`MODELS` order) against the
    paper. ``detailed`` False: the short table of the results page (the peak, the lines at the lightest and the
    heaviest load, the ratio per load, the variable-load line, the verdict on the load effect)."""
    models = [m for m in MODELS if m in numbers] + [m for m in numbers if m not in MODELS]
    head = "| quantity | paper | " + " | ".join(MODEL_TITLES.get(m, m) for m in models) + " |"
    out = [head, "|---|---|" + "---|" * len(models)]

    def row(quantity: str, paper: str, cells: list[str]) -> None:
        out.append(f"| {quantity} | {paper} | " + " | ".join(cells) + " |")

    def peak(n: dict) -> str:
        p = n.get("peak_100_Nm_m_s2")
        return "—" if p is None else f"{signed(p[0])} / {signed(p[1])}"

    sim, exp = pv.PEAK_ACCEL_SIM, pv.PEAK_ACCEL_EXP
    row("test-ring peak over the first carrier period, 100 N·m (m/s²)",
        f"sim ±{sim[0]:g}; exp +{exp[0]:g}/{exp[1]:g}".replace("-", "−"), [peak(numbers[m]) for m in models])
    if detailed:
        def dom100(n: dict) -> str:
            r = next((r for r in n["loads"] if r["arm_torque_Nm"] == 100.0 and "dominant" in r), None)
            return "—" if r is None else (f"{r['dominant']['freq_hz']:.1f} Hz (order {r['dominant']['order']:.0f}), "
                                          f"{amp_text(r['dominant']['amp_m_s2'])} m/s²")

        row("largest line below 2.5 kHz, 100 N·m", f"{pv.LARGEST_NEAR_HARMONIC_HZ[1]:g} Hz (order 66; Fig. 8)",
            [dom100(numbers[m]) for m in models])
    loads = sorted({r["arm_torque_Nm"] for m in models for r in numbers[m]["loads"]})
    by = {m: {r["arm_torque_Nm"]: r for r in numbers[m]["loads"]} for m in models}
    z = f"{65 - HALF_WIDTH}–{65 + HALF_WIDTH}"
    z2 = f"{130 - HALF_WIDTH}–{130 + HALF_WIDTH}"
    for load in loads:
        if detailed or load in (loads[0], loads[-1]):
            row(f"{load:g} N·m: 1×fm line, orders {z} (m/s²)", "0–4 at every load (Fig. 11)",
                [_line_cell(by[m][load]["line_1x"]) if load in by[m] else "—" for m in models])
            row(f"{load:g} N·m: 2×fm line, orders {z2} (m/s²)", "grows with load (Fig. 11)",
                [_line_cell(by[m][load]["line_2x"]) if load in by[m] else "—" for m in models])
        row(f"{load:g} N·m: 2×/1× ratio" + ("" if detailed else f" (orders {z}, {z2})"), "grows with load",
            [f"{by[m][load]['ratio_2x_1x']:.3f}" if load in by[m] else "—" for m in models])
    if detailed:
        row("1×fm line growth 100 → 900 N·m", "stays within 0–4 m/s²",
            [f"×{numbers[m]['growth_1x_100_to_900']:.2f}" if "growth_1x_100_to_900" in numbers[m] else "—"
             for m in models])
        row("2×fm line growth 100 → 900 N·m", "grows",
            [f"×{numbers[m]['growth_2x_100_to_900']:.2f}" if "growth_2x_100_to_900" in numbers[m] else "—"
             for m in models])

    def dominant(n: dict) -> str:
        v = n.get("variable_load")
        return "—" if v is None else (f"{v['dominant_hz']:.1f} Hz (order {v['dominant_order']:.1f}), "
                                      f"{amp_text(v['dominant_amp_m_s2'])} m/s²")

    row("variable load: dominant line", f"{pv.VARIABLE_LOAD_DOMINANT_HZ:g} Hz (order 129, nearest 2·fm; Fig. 14)",
        [dominant(numbers[m]) for m in models])
    row(f"the paper's load effect (1×fm on its scale, ≥ {PAPER_LINE_SCALE_M_S2:g} m/s², and within 0–4 m/s²; "
        "2×fm and 2×/1× rising)", "yes",
        [_verdict(numbers[m]["load_effect"]) for m in models])
    if detailed:
        row(f"natural frequencies below {F_MAX_HZ:g} Hz, 100 N·m (Hz, type)", "—",
            [_modes_cell(numbers[m].get("modes")) for m in models])
    return "\n".join(out)

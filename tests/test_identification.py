"""The gear identification (issue: the load effect from the paper's whole stiffness account): its targets, kept
apart from the predictions; its constraints; the Fourier statement on the default design; the quick run that
reproduces the default (harness.paper.identify, b2b_planetary.design.gear_design)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from b2b_planetary import DEFAULT_RIG
from b2b_planetary.design import gear_design as gd
from harness.paper import identify as idf
from harness.paper.library import stiffness_harmonics

PREDICTED = ("Fig. 7", "Fig. 11", "Fig. 12", "Fig. 13", "Fig. 14", "run-up", "run up", "variable")


def test_the_targets_live_in_one_table_and_none_is_a_prediction():
    """Every number the identification is held to is a row of IDENTIFICATION_TARGETS; none comes from a figure
    kept as a prediction (Fig. 11's loads, Figs. 12–14's variable load, the run-up, Fig. 7's peak), and the
    calibration rows all come from Fig. 8."""
    for t in gd.IDENTIFICATION_TARGETS:
        assert not any(p.lower() in (t.source + " " + t.text).lower() for p in PREDICTED), t
        assert t.kind in ("stiffness", "calibration"), t
    cal = [t for t in gd.IDENTIFICATION_TARGETS if t.kind == "calibration"]
    assert cal and all(t.source.startswith("Fig. 8") for t in cal)
    assert all("100 N·m" in t.text for t in cal)
    for source, text in gd.CONSTRAINT_TEXT.values():
        assert not any(p.lower() in (source + " " + text).lower() for p in PREDICTED), (source, text)
    # the scored extremes and the ratio are the table's rows, not numbers of their own
    names = {t.name: t for t in gd.IDENTIFICATION_TARGETS}
    assert all((lo, hi) == (names[n].lo, names[n].hi) for n, *_, lo, hi in gd.TARGETS)
    assert gd.RATIO_TARGET == (names["ratio"].lo, names["ratio"].hi)


def test_the_calibration_runs_the_100_nm_scenario_only(monkeypatch):
    """calibrate() reads the 100 N·m spectrum and nothing else; predict() runs the other loads."""
    seen = []

    def fake(design, load):
        seen.append(load)
        return {"line_1x": 3.7, "line_2x": 2.7, "line_3x": 0.9, "ratio_2x_1x": 2.7 / 3.7, "peak": 10.0}

    monkeypatch.setattr(idf, "_lines", fake)
    row = {k: getattr(idf.Design.of_rig(), k) for k in idf.Design.__dataclass_fields__}
    cal = idf.calibrate(row)
    assert seen == [100.0]
    assert cal["cal_ok"] and cal["cal_score"] < 1.0   # Fig. 8's own line heights score well
    seen.clear()
    idf.predict(row, (300.0, 900.0))
    assert seen == [300.0, 900.0]


def test_calibration_intervals_follow_fig8s_axes():
    """2×/1× from the 630–700 Hz axis (top tick interval 2.5–3.0) over the 250–400 Hz axis (3.5–4.0)."""
    iv = idf.calibration_intervals()
    assert iv["2x/1x"] == pytest.approx((2.5 / 4.0, 3.0 / 3.5))


@pytest.mark.parametrize(("d_lo", "d_hi", "c1_falls", "c2_rises"), [
    (0.25, 0.35, False, False),   # short contact: c1 rises and c2 falls as the double contact widens
    (0.10, 0.20, False, True),
    (0.55, 0.65, True, True),     # the paper's statement needs d > 0.5 (contact ratio > 1.5)
    (0.80, 0.90, True, False),
])
def test_a_rectangular_stiffness_wave_bears_out_the_contact_ratio_argument(d_lo, d_hi, c1_falls, c2_rises):
    """The reason the report gives when a Fourier statement is unmet: a stiffness alternating between one and
    two pairs with double-contact share d has c1 ∝ sin(πd), c2 ∝ |sin(2πd)|. Checked on sampled waves with the
    identification's own harmonic reader."""
    n = 4096

    def wave(d: float) -> np.ndarray:
        return 3e8 + 2e8 * (np.arange(n) / n < d)

    (a1, a2), (b1, b2) = gd.stiffness_harmonics(wave(d_lo)), gd.stiffness_harmonics(wave(d_hi))
    assert (b1 < a1) == c1_falls and (b2 > a2) == c2_rises
    assert a1 == pytest.approx(2 * 2e8 * math.sin(math.pi * d_lo) / math.pi, rel=1e-3)


def test_the_fourier_constraint_reads_both_harmonics():
    base = gd.StiffnessSummary(extremes={}, contact_ratio={}, harmonics={
        "sp_100": (1.0, 1.0), "sp_900": (0.9, 1.1), "rp_100": (1.0, 1.0), "rp_900": (1.1, 1.1)})
    assert gd._fourier(base, "sp") and not gd._fourier(base, "rp")
    flat = replace(base, harmonics=dict(base.harmonics, sp_900=(0.9, 1.0)))
    assert not gd._fourier(flat, "sp")


def _met_on_default() -> dict[str, bool]:
    return gd.constraints(gd.stiffness_summary(DEFAULT_RIG))


DEFAULT_MET = _met_on_default()


def test_the_default_design_meets_the_fourier_statement_on_the_ring_planet_mesh():
    """§4.1.2: "the first coefficient of the Fourier series of this input (at the mesh frequency) decreases
    whilst the second coefficient increases" as the torque grows — on the mesh table the FMU ships (a second
    route to the identification's LTCA: the tabulated law at the quasi-static load), over all five loads."""
    from b2b_planetary import default_mesh_law

    law = default_mesh_law()
    c = np.array([stiffness_harmonics("ring-planet", load, law) for load in (100.0, 300.0, 500.0, 700.0, 900.0)])
    assert c[-1, 0] < c[0, 0] and c[-1, 1] > c[0, 1], c / 1e6


@pytest.mark.xfail(strict=True, reason=(
    "met by no sound design of the search: it needs the first harmonic to fall, which for a one-to-two-pair "
    "stiffness wave takes a loaded contact ratio above 1.5 and more to outweigh the Hertzian stiffening; a 16-tooth "
    "sun reaches 1.52 at 100 N·m (1.56 at 900) at most. The default's sun–planet k1 rises 127 -> 138 MN/m, its k2 "
    "falls 52 -> 36 MN/m"))
def test_the_default_design_meets_the_fourier_statement_on_the_sun_planet_mesh():
    """§4.1.2's statement on the sun–planet mesh, the same route as the ring–planet's."""
    from b2b_planetary import default_mesh_law

    law = default_mesh_law()
    c = np.array([stiffness_harmonics("sun-planet", load, law) for load in (100.0, 900.0)])
    assert c[-1, 0] < c[0, 0] and c[-1, 1] > c[0, 1], c / 1e6


def test_the_default_design_meets_every_attainable_constraint():
    """The default meets every stiffness constraint that some sound design of the search meets: all but the
    sun–planet Fourier statement and Fig. 6's ring–planet extremes, which none meets (docs/model.md §1)."""
    unattainable = {"fourier_sp", "fig6"}
    assert all(DEFAULT_MET[c] for c in gd.CONSTRAINTS if c not in unattainable), DEFAULT_MET


def test_quick_identification_reproduces_the_default(tmp_path):
    """`python -m harness identify --quick`: the same stages on the default and its neighbours choose the
    default, face width included, and write the report with its constraint table and spread figure."""
    best = idf.identify(tmp_path, jobs=2, quick=True)
    assert idf._design_of(best) == idf.Design.of_rig(DEFAULT_RIG)
    text = (tmp_path / "identify.md").read_text()
    assert "Stiffness constraints" in text and "Calibration: Fig. 8" in text and "Predictions" in text
    assert (tmp_path / "spread.png").stat().st_size > 10_000


def test_the_paper_report_shows_the_spread_of_an_identify_run(tmp_path):
    """The paper job's "Calibration and predictions" section carries the spread (its table and spread.png) when
    OUT/identify holds an identify run, and says how to make one when it does not."""
    import csv

    from harness.paper.job import identification_study

    without = identification_study({}, tmp_path)
    assert "python -m harness identify" in without.markdown and not without.figures
    folder = tmp_path / "identify"
    folder.mkdir()
    rows = [{"admissible": "True", "cal_ok": "False", **{f"ratio_2x_1x_{x}": r for x, r in zip(
        (100, 300, 500, 700, 900), ratios, strict=True)}} for ratios in ((0.4, 0.5, 0.6, 0.7, 1.2),
                                                                          (1.5, 1.4, 1.3, 1.2, 1.1))]
    with (folder / "spread.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (folder / "spread.png").write_bytes(b"png")
    study = identification_study({}, tmp_path)
    assert "| admissible (stiffness data) | 2 | 1 | 1 | 1 | 2 |" in study.markdown
    assert study.figures and study.figures[0][1] == folder / "spread.png"

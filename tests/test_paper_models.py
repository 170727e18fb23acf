"""The paper job's comparison of the torsional and the lateral–torsional model (``python -m harness paper --models
torsional,lateral-torsional``; harness/paper/models.py, the section "Torsional and lateral–torsional models" of
report.md and the short table of results.md):

- through both FMUs (analytic tables, every scenario cut to 0.8 s so the job takes seconds): the lateral–torsional
  runs land in OUT/lateral-torsional/ from the lateral–torsional FMU, the torsional runs in OUT/ stay the torsional
  FMU's, and every number of the section (peak, 1×/2× fm lines and ratio per load, variable-load line, modes) is
  the one recomputed here from the CSVs on disk and the FMUs' mesh tables;
- ``harness report`` redraws the section from the CSVs: scaling the lateral–torsional acceleration on disk scales
  its lines and nothing of the torsional model's;
- the quantities themselves on synthetic spectra (the ±3-order window, the load-effect verdict), the torsional
  modes' types, ``--models torsional`` (no section) and the bad ``--models`` values.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from harness.paper import job as paper_job
from harness.paper import models as pm

DURATION = 0.8  # s: the 0.3 s settling, then two whole carrier periods at 1500 rpm
BOTH = "torsional,lateral-torsional"


_PAPER_SCENARIOS = paper_job.paper_scenarios


def _short_scenarios():
    """The bundled scenarios, each cut to :data:`DURATION`."""
    return {n: dataclasses.replace(s, duration=DURATION) for n, s in _PAPER_SCENARIOS().items()}


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    """The paper job with both models through the command line (in process), on short scenarios; the FMUs
    built with the analytic law into a temp dir (``--fmu``: the lateral–torsional one is built next to it)."""
    from harness.cli import main

    root = tmp_path_factory.mktemp("paper_models")
    fmu, out = root / "dist" / "BackToBackPlanetary.fmu", root / "out"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(paper_job, "paper_scenarios", _short_scenarios)
        assert main(["paper", "--out", str(out), "--fmu", str(fmu), "--build", "--tables", "analytic",
                     "--models", BOTH]) == 0
    return {"out": out, "fmu": fmu, "lt_fmu": fmu.parent / "hammami-2016-lateral-torsional.fmu",
            "report": (out / "report.md").read_text(encoding="utf-8")}


def _section(report: str) -> str:
    start = report.index("## Torsional and lateral–torsional models")
    return report[start:report.index("\n## ", start + 3)]


def _row(section: str, quantity: str, *, prefix: bool = False) -> list[str]:
    """The cells after the quantity of the table row of ``quantity`` (``prefix``: whose quantity starts so)."""
    start = f"| {quantity}" if prefix else f"| {quantity} |"
    line = next(ln for ln in section.splitlines() if ln.startswith(start))
    return [c.strip() for c in line.strip("|").split("|")][1:]


def _recomputed(out: Path, fmu: Path, model: str) -> dict:
    """One model's numbers from its CSVs on disk (analysed anew) and its FMU's mesh table."""
    from harness.fmu.archive import fmu_mesh_law
    from harness.fmu.runner import load_run

    scenarios = _short_scenarios()
    where = out if model == "torsional" else out / "lateral-torsional"
    runs = {n: load_run(where, scenarios[n]) for n in paper_job.COMPARED_SCENARIOS}
    assert all(r is not None and r.analysis is not None for r in runs.values()), where
    stationary = {load: runs[n].analysis for load, n in paper_job.STATIONARY.items()}
    modes = pm.mode_rows(model, pm.model_rig(model), fmu_mesh_law(fmu), 100.0)
    return pm.model_numbers(stationary, runs["variable-load"].analysis, modes)


def test_the_lateral_torsional_runs_go_to_their_own_folder_from_their_own_fmu(job):
    out = job["out"]
    lt_dir = out / "lateral-torsional"
    assert sorted(p.name for p in lt_dir.iterdir()) == sorted(
        f"{n}.{ext}" for n in paper_job.COMPARED_SCENARIOS for ext in ("csv.gz", "json"))
    for name in paper_job.COMPARED_SCENARIOS:
        lt = json.loads((lt_dir / f"{name}.json").read_text())
        tors = json.loads((out / f"{name}.json").read_text())
        assert Path(lt["fmu"]) == job["lt_fmu"] and Path(tors["fmu"]) == job["fmu"]
        # the LT FMU's housing outputs are in its CSVs only: nothing of the torsional results was overwritten
        assert "test_ring_accel_radial" in lt["columns"] and "test_ring_accel_radial" not in tors["columns"]
    assert (out / "run-up.csv.gz").is_file() and not (lt_dir / "run-up.csv.gz").exists()  # the run-up is not compared


def test_every_number_of_the_section_is_the_runs(job):
    section = _section(job["report"])
    ours = {m: _recomputed(job["out"], job["fmu" if m == "torsional" else "lt_fmu"], m) for m in pm.MODELS}
    cells = lambda quantity: _row(section, quantity)[1:]  # noqa: E731  (the models' cells, after the paper's)

    def peak(m):
        hi, lo = ours[m]["peak_100_Nm_m_s2"]
        return f"{pm.signed(hi)} / {pm.signed(lo)}"

    assert cells("test-ring peak over the first carrier period, 100 N·m (m/s²)") == [peak(m) for m in pm.MODELS]
    loads = (100.0, 300.0, 500.0, 700.0, 900.0)
    assert len(ours["torsional"]["loads"]) == len(ours["lateral-torsional"]["loads"]) == len(loads)
    for i, load in enumerate(loads):
        rows = {m: ours[m]["loads"][i] for m in pm.MODELS}
        assert all(r["arm_torque_Nm"] == load for r in rows.values())
        for key, what in (("line_1x", "1×fm line, orders 62–68"), ("line_2x", "2×fm line, orders 127–133")):
            assert cells(f"{load:g} N·m: {what} (m/s²)") == [
                f"{pm.amp_text(rows[m][key]['amp_m_s2'])} (order {rows[m][key]['order']:.0f})" for m in pm.MODELS]
        assert cells(f"{load:g} N·m: 2×/1× ratio") == [f"{rows[m]['ratio_2x_1x']:.3f}" for m in pm.MODELS]
    assert cells("variable load: dominant line") == [
        f"{ours[m]['variable_load']['dominant_hz']:.1f} Hz (order {ours[m]['variable_load']['dominant_order']:.1f}), "
        f"{pm.amp_text(ours[m]['variable_load']['dominant_amp_m_s2'])} m/s²" for m in pm.MODELS]
    modes = cells(f"natural frequencies below {pm.F_MAX_HZ:g} Hz, 100 N·m (Hz, type)")
    for m, cell in zip(pm.MODELS, modes, strict=True):
        listed = [part.split()[0] for part in cell.split("; ")]
        assert listed == [f"{r['frequency_hz']:.1f}" for r in ours[m]["modes"]], (m, cell)
    assert "translational" in modes[1] and "translational" not in modes[0]  # the LT model's own modes
    verdicts = _row(section, "the paper's load effect", prefix=True)[1:]
    for m, cell in zip(pm.MODELS, verdicts, strict=True):
        effect = ours[m]["load_effect"]
        assert cell.startswith("**reproduced**" if effect["reproduced"] else "**not reproduced**"), cell
        assert cell.endswith(f"2×/1× rises: {'yes' if effect['ratio_rises'] else 'no'})"), cell
    # the results page: the same numbers (JSON) and its short table
    data = json.loads((job["out"] / "results.json").read_text())
    for m in pm.MODELS:  # rel: the CSVs hold fewer digits than the job analysed
        for got, want in zip(data["models"][m]["loads"], ours[m]["loads"], strict=True):
            assert got["ratio_2x_1x"] == pytest.approx(want["ratio_2x_1x"], rel=1e-6)
            assert got["line_1x"]["amp_m_s2"] == pytest.approx(want["line_1x"]["amp_m_s2"], rel=1e-6)
    page = (job["out"] / "results.md").read_text(encoding="utf-8")
    short = page[page.index("## Torsional and lateral–torsional models"):]
    r100 = [f"{ours[m]['loads'][0]['ratio_2x_1x']:.3f}" for m in pm.MODELS]
    assert f"| 100 N·m: 2×/1× ratio (orders 62–68, 127–133) | grows with load | {r100[0]} | {r100[1]} |" in short


def test_the_report_command_redraws_the_section_from_the_csvs(job, tmp_path, monkeypatch):
    """Twice the LT test-ring acceleration on disk: twice its lines in the section, the torsional ones as they were."""
    out = tmp_path / "out"
    shutil.copytree(job["out"], out)
    for name in paper_job.COMPARED_SCENARIOS:
        csv = out / "lateral-torsional" / f"{name}.csv.gz"  # the paper job's CSVs are gzip-compressed
        with gzip.open(csv, "rt") as fh:
            header = fh.readline().strip()
        table = np.loadtxt(csv, delimiter=",", skiprows=1)
        table[:, header.split(",").index("test_ring_accel")] *= 2.0
        np.savetxt(csv, table, delimiter=",", header=header, comments="", fmt="%.17g")
    from harness.cli import main

    monkeypatch.setattr(paper_job, "paper_scenarios", _short_scenarios)
    assert main(["report", "--out", str(out)]) == 0
    before, after = _section(job["report"]), _section((out / "report.md").read_text(encoding="utf-8"))
    old, new = (json.loads((d / "results.json").read_text())["models"] for d in (job["out"], out))
    for i, load in enumerate((100, 300, 500, 700, 900)):
        for key in ("line_1x", "line_2x"):  # rel: the job analysed full precision, the report the CSVs
            was, now = old["torsional"]["loads"][i][key], new["torsional"]["loads"][i][key]
            assert now["amp_m_s2"] == pytest.approx(was["amp_m_s2"], rel=1e-6)
            was, now = old["lateral-torsional"]["loads"][i][key], new["lateral-torsional"]["loads"][i][key]
            assert now["amp_m_s2"] == pytest.approx(2 * was["amp_m_s2"], rel=1e-6)
            assert now["order"] == pytest.approx(was["order"], rel=1e-9)
        what = f"{load} N·m: 1×fm line, orders 62–68 (m/s²)"
        assert _row(after, what)[1] == _row(before, what)[1]  # the torsional cell
        assert _row(after, what)[2] != _row(before, what)[2]  # the lateral–torsional cell
        assert _row(after, f"{load} N·m: 2×/1× ratio") == _row(before, f"{load} N·m: 2×/1× ratio")


def test_the_torsional_job_alone_has_no_comparison(job, tmp_path):
    from harness.cli import build_parser

    assert build_parser().parse_args(["paper"]).models is None and paper_job.DEFAULT_MODELS == tuple(pm.MODELS)
    assert build_parser().parse_args(["paper", "--models", "torsional"]).models == ("torsional",)
    out = tmp_path / "out"
    shutil.copytree(job["out"], out, ignore=shutil.ignore_patterns("lateral-torsional"))
    text = paper_job.make_report(out, _short_scenarios()).read_text(encoding="utf-8")
    assert "## Torsional and lateral–torsional models" not in text and "(lateral–torsional)" not in text
    assert "Torsional and lateral–torsional" not in (out / "results.md").read_text(encoding="utf-8")


@pytest.mark.parametrize(("value", "says"), [("lateral-torsional", "--models must include torsional"),
                                             ("torsional,bogus", "unknown model(s) bogus")])
def test_bad_models_exit_2_naming_the_value(value, says, capsys):
    from harness.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["paper", "--models", value])
    assert exc.value.code == 2 and says in capsys.readouterr().err


# ------------------------------------------------------------------ the quantities on synthetic spectra
FC = 1500.0 / 60.0 * 16.0 / 81.0  # carrier frequency at 1500 rpm (Z_s = 16, Z_r = 65), Hz
FS = 1e4


def _analysis(lines: dict[int, float]):
    """The harness's analysis of a steady run whose ring acceleration has ``lines`` (carrier order: amplitude)."""
    from harness.analysis import analyse

    t = np.arange(int(round((0.3 + 8 / FC) * FS)) + 2) / FS
    x = sum(a * np.sin(2 * math.pi * k * FC * t) for k, a in lines.items())
    return analyse(None, {"time": t, "test_ring_accel": x, "carrier_speed": np.full_like(t, 2 * math.pi * FC)})


def test_lines_are_the_largest_within_three_orders():
    a = _analysis({66: 2.0, 69: 5.0, 129: 1.0, 134: 4.0})  # 69 and 134 lie 4 orders off 1×/2× fm
    assert pm.line_near(a, 65)["order"] == pytest.approx(66) and pm.line_near(a, 65)["amp_m_s2"] == pytest.approx(
        2.0, rel=1e-3)
    assert pm.line_near(a, 130)["order"] == pytest.approx(129) and pm.line_near(a, 130)["amp_m_s2"] == pytest.approx(
        1.0, rel=1e-3)
    numbers = pm.model_numbers({100.0: a}, None, None)
    assert numbers["loads"][0]["ratio_2x_1x"] == pytest.approx(0.5, rel=1e-3)


def _loads(l1, l2):
    return {"loads": [{"arm_torque_Nm": 100.0 * (2 * i + 1), "line_1x": {"amp_m_s2": a}, "line_2x": {"amp_m_s2": b},
                       "ratio_2x_1x": b / a} for i, (a, b) in enumerate(zip(l1, l2, strict=True))]}


@pytest.mark.parametrize(("l1", "l2", "reproduced", "failing"), [
    ((2.0, 2.2, 2.4, 2.5, 2.6), (0.5, 1.0, 1.8, 2.5, 3.3), True, None),          # the paper's picture
    ((1.7, 5.6, 9.8, 14.2, 18.8), (0.55, 1.7, 3.0, 4.5, 6.2), False, "1x_within_paper_range"),  # the torsional model's
    ((1e-3, 2e-3, 3e-3, 4e-3, 5e-3), (1e-3, 3e-3, 5e-3, 7e-3, 9e-3), False, "on_paper_scale"),  # lines far too small
    ((2.0, 2.0, 2.0, 2.0, 2.0), (1.0, 1.2, 1.1, 1.5, 1.8), False, "2x_rises"),
])
def test_the_load_effect_verdict(l1, l2, reproduced, failing):
    effect = pm.load_effect(_loads(l1, l2))
    assert effect["reproduced"] is reproduced
    if failing is not None:
        assert effect[failing] is False


def test_torsional_modes_are_rotational_or_planet_modes():
    """The repeated (planet) modes have the central members still; every other mode moves each set's planets
    alike (Lin & Parker's rotational modes) — here with the analytic mesh law."""
    from b2b_planetary import DEFAULT_RIG
    from b2b_planetary.mesh.mesh_law import AnalyticMeshLaw

    typed = pm.torsional_mode_types(DEFAULT_RIG, AnalyticMeshLaw(), 100.0)
    grouped = pm.group_modes(typed)
    assert {g["type"] for g in grouped} == {"rotational", "planet"}
    for g in grouped:
        assert (g["type"] == "planet") == (g["multiplicity"] > 1), g
    assert sum(g["multiplicity"] for g in grouped if g["type"] == "planet") == 2 * (DEFAULT_RIG.n_planets - 1)


def test_the_lateral_torsional_runs_are_read_through_the_mean_filter():
    """A 1e-4 s sample folds the housing outputs' ~10 kHz content onto the test ring's weak 1xfm lines
    (tests/test_lt_dynamics.py); the box-car mean does not (tests/test_dissipation.py): the paper job reads the
    lateral-torsional runs every 1e-4 s with output_filter = 1 (mean), the torsional ones as their scenarios say."""
    from harness.paper.job import model_scenario, paper_scenarios

    s = paper_scenarios()["stationary-100"]
    assert model_scenario(s, "torsional") is s
    lt = model_scenario(s, "lateral-torsional")
    assert lt.output_step == 1e-4 and lt.duration == s.duration and lt.name == s.name
    assert lt.parameters == {**s.parameters, "output_filter": 1.0}

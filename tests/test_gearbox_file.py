"""The gearbox description file (b2b_planetary.gearbox.gearbox_file) and ``build_fmu.py --gearbox``."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from b2b_planetary import DEFAULT_RIG, GearboxFileError, Rig, gearbox_toml, load_gearbox
from b2b_planetary.gearbox.gearbox_file import FIELDS, parse_gearbox, schema_table
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM
from b2b_planetary.rig.parameters import GearData, SensorParams, SetErrors, TipRelief

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "gearboxes" / "hammami-2016.toml"
PAPER_TEXT = PAPER.read_text()


def _edit(text: str, old: str, new: str, first: bool = False) -> str:
    """``text`` with the line ``old`` (comment aside) replaced by ``new``: the only such line, or the first."""
    lines = text.splitlines(keepends=True)
    hits = [i for i, line in enumerate(lines) if line.split("#")[0].strip() == old.split("#")[0].strip()]
    assert len(hits) == 1 or (first and hits), f"{old!r} occurs {len(hits)} times"
    lines[hits[0]] = new + "\n" if new else ""
    return "".join(lines)


def _error(text: str) -> str:
    with pytest.raises(GearboxFileError) as info:
        parse_gearbox(text, "my.toml")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("my.toml: "), msg
    return msg


# --- the paper's file, round trips ---------------------------------------------------------------------

def test_paper_file_is_the_default_rig():
    assert load_gearbox(PAPER) == DEFAULT_RIG


def test_schema_covers_every_parameter():
    """Every field of every parameter object is filled by exactly one key of the file."""
    attrs = {f.attr for f in FIELDS if f.attr is not None}
    expected = set()
    for prefix, cls in (("", Rig), ("gears.", GearData), ("sensor.", SensorParams)):
        nested = {"gears", "sensor", "errors_reaction", "errors_test", "relief_sun", "relief_planet", "relief_ring"}
        expected |= {prefix + f.name for f in dataclasses.fields(cls) if f.name not in nested}
    for gear in ("sun", "planet", "ring"):
        expected |= {f"gears.relief_{gear}.{f.name}" for f in dataclasses.fields(TipRelief)}
    for which in ("reaction", "test"):
        expected |= {f"errors_{which}.{f.name}" for f in dataclasses.fields(SetErrors)}
    assert attrs == expected
    assert len({f.key for f in FIELDS}) == len(FIELDS)


def test_round_trip_of_the_default_rig():
    assert parse_gearbox(gearbox_toml(DEFAULT_RIG)) == DEFAULT_RIG


def test_round_trip_of_a_modified_rig():
    gears = dataclasses.replace(DEFAULT_RIG.gears, face_width=31e-3, x_sun=-0.05, x_planet=0.67,
                                relief_planet=TipRelief(amount=17e-6, length=2.3e-3, shape="parabolic"))
    errors = SetErrors(planet_position=(12e-6, -3.5e-6, 0.0), ring_runout=40e-6, ring_runout_phase=0.7,
                       pitch_error=-8e-6, pitch_error_member="planet2", pitch_error_tooth=5)
    rig = dataclasses.replace(DEFAULT_RIG, gears=gears, errors_test=errors, inertia_ring=0.81234567,
                              k_sun_shaft=1.234e8, hung_mass=False, sensor=SensorParams(angle=0.3, effective_mass=7.0))
    text = gearbox_toml(rig)
    assert parse_gearbox(text) == rig
    assert "face_width_mm = 31\n" in text and "pitch_error_member = \"planet2\"" in text


def test_modified_file_loads_to_the_expected_rig():
    text = _edit(PAPER_TEXT, "face_width_mm = 32", "face_width_mm = 30")
    text = _edit(text, "x_sun = -0.1 ", "x_sun = -0.05 ")
    text = _edit(text, "x_planet = 0.7", "x_planet = 0.65")
    text = _edit(text, "ring_kgm2 = 697770e-6", "ring_kgm2 = 0.75")
    rig = parse_gearbox(text)
    gears = dataclasses.replace(DEFAULT_RIG.gears, face_width=30e-3, x_sun=-0.05, x_planet=0.65)
    assert rig == dataclasses.replace(DEFAULT_RIG, gears=gears, inertia_ring=0.75)


def test_optional_sections_may_be_left_out():
    """No [modifications.*] / [errors.*] at all means none; a partial one fills the rest with none."""
    cut = PAPER_TEXT.index("# Tooth modifications")
    assert parse_gearbox(PAPER_TEXT[:cut]) == DEFAULT_RIG
    rig = parse_gearbox(PAPER_TEXT[:cut] + "[errors.test]\nsun_runout_um = 25\n")
    assert rig == dataclasses.replace(DEFAULT_RIG, errors_test=SetErrors(sun_runout=25e-6))


def test_units_are_converted_to_si():
    text = _edit(PAPER_TEXT, "pressure_angle_deg = 22", "pressure_angle_deg = 22.5")
    text = _edit(text, "tip_relief_um = 0", "tip_relief_um = 15", first=True)  # the sun's (first) section
    text = _edit(text, "tip_relief_length_mm = 0", "tip_relief_length_mm = 1.5", first=True)
    rig = parse_gearbox(text)
    assert rig.gears.pressure_angle == math.radians(22.5)
    assert rig.gears.relief_sun == TipRelief(amount=15e-6, length=1.5e-3)
    assert rig.gears.relief_planet == TipRelief()


def test_the_gearbox_page_schema_table_is_generated_from_fields():
    """The schema table lives on the documentation's gearbox page, generated from FIELDS at build time
    (docs/hooks.py): the page holds only the marker, never a copy that could go stale."""
    page = (ROOT / "docs" / "gearbox.md").read_text()
    assert "<!-- schema-table -->" in page
    assert schema_table() not in page and "| `teeth.sun` |" not in page


# --- wrong files: one line naming file, key, value, range ---------------------------------------------

@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("face_width_mm = 32", "", "my.toml: gears.face_width_mm is missing (face width, in [1, 500] mm)"),
        ("face_width_mm = 32", "face_width_mm = -3", "my.toml: gears.face_width_mm = -3: must be in [1, 500] mm"),
        ("face_width_mm = 32", 'face_width_mm = "34 mm"',
         'my.toml: gears.face_width_mm = "34 mm": not a number: must be in [1, 500] mm'),
        ("count = 3", "count = 1", "my.toml: planets.count = 1: must be an integer in [2, 12]"),
        ("sun = 16", "sun = 16.0", "my.toml: teeth.sun = 16.0: must be an integer in [8, 500]"),
        ("hung_mass = true", "hung_mass = 1", "my.toml: load.hung_mass = 1: must be true or false"),
        ("angles_test_deg = [60, 180, 300]", "angles_test_deg = [60, 180]",
         "my.toml: planets.angles_test_deg = [60, 180]: must hold planets.count = 3 angles"),
        ("face_width_mm = 32", "face_widht_mm = 32",
         "my.toml: gears.face_widht_mm = 32: unknown key (did you mean gears.face_width_mm?)"),
        ("[masses]                    # Table 2 (a torsional model does not use them)", "[mass]",
         "my.toml: mass = {...}: unknown key (did you mean masses?)"),
        ('tip_relief_shape = "linear"', 'tip_relief_shape = "cubic"',
         "my.toml: modifications.sun.tip_relief_shape = \"cubic\": must be one of 'linear', 'parabolic'"),
        ("arm_length_m = 1", "arm_length_m = 20", "my.toml: load.arm_length_m = 20: must be in [0.1, 10] m"),
    ],
)
def test_bad_field_gives_one_line(old, new, expected):
    assert _error(_edit(PAPER_TEXT, old, new, first=True)).startswith(expected)


def test_toml_syntax_error_names_the_line():
    msg = _error(_edit(PAPER_TEXT, "[teeth]                     # Table 2", "[teeth"))
    line = PAPER_TEXT.splitlines().index("[teeth]                     # Table 2") + 1
    assert msg.startswith("my.toml: not valid TOML:") and f"line {line}" in msg


def test_library_validation_is_reported_with_the_key():
    """Errors found by the parameter objects themselves name the file key too."""
    msg = _error(_edit(PAPER_TEXT, "tip_relief_um = 0", "tip_relief_um = 20", first=True))  # relief, no length
    assert msg.startswith("my.toml: modifications.sun.tip_relief_length_mm: TipRelief.length must be > 0")
    msg = _error(_edit(PAPER_TEXT, "planet_position_um = []", "planet_position_um = [1, 2]", first=True))
    assert msg.startswith("my.toml: errors.reaction.planet_position_um: ") and "3 errors" in msg


def test_gears_that_do_not_mesh_are_refused():
    """A ring that does not fit sun + 2 planets: the contact ratio falls below 1 (geometry, not Rig)."""
    msg = _error(_edit(PAPER_TEXT, "ring = 65", "ring = 59"))  # 16 + 59 = 75: three planets still assemble
    assert msg.startswith("my.toml: [teeth]/[gears]: the ring-planet contact ratio is") and "must be >= 1" in msg


def test_other_planet_counts_reach_the_rig():
    """N = 4 (angles given per planet, on a sun + ring of 80 teeth that assemble four) loads a 4-planet rig."""
    text = _edit(PAPER_TEXT, "count = 3", "count = 4")
    text = _edit(text, "ring = 65", "ring = 64")  # 16 + 64 = 80: four equally spaced planets assemble, 81 do not
    text = _edit(text, "angles_reaction_deg = [0, 120, 240]", "angles_reaction_deg = [0, 90, 180, 270]")
    text = _edit(text, "angles_test_deg = [60, 180, 300]", "angles_test_deg = [45, 135, 225, 315]")
    rig = parse_gearbox(text, "my.toml")
    assert rig.n_planets == 4 and rig.planet_angles_test == tuple(math.radians(a) for a in (45, 135, 225, 315))
    # ... and 81 teeth do not take four equally spaced planets: the Rig's assembly check, as the one line
    msg = _error(_edit(text, "ring = 64", "ring = 65"))
    assert msg.startswith("my.toml: planets.angles_") and "\n" not in msg, msg


def test_missing_file(tmp_path):
    with pytest.raises(GearboxFileError, match=r"nope\.toml: cannot read the gearbox file"):
        load_gearbox(tmp_path / "nope.toml")


def test_cli_bad_file_exits_2_with_one_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(_edit(PAPER_TEXT, "face_width_mm = 32", "face_width_mm = -3"))
    out = tmp_path / "x.fmu"
    proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--gearbox", str(bad), "--tables", "analytic",
                           "-o", str(out)], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines == [f"build_fmu.py: error: {bad}: gears.face_width_mm = -3: must be in [1, 500] mm"], proc.stderr
    assert proc.stdout == ""
    assert list(tmp_path.iterdir()) == [bad]  # no x.fmu, no partial file


# --- an FMU built from a modified file -------------------------------------------------------------------

H, T_END = 1e-4, 5e-3


@pytest.fixture(scope="module")
def modified(tmp_path_factory):
    """(gearbox file, FMU built from it with analytic tables)."""
    import build_fmu

    tmp = tmp_path_factory.mktemp("gearbox_fmu")
    text = _edit(PAPER_TEXT, "sun_shaft_Nm_per_rad = 9.3e7", "sun_shaft_Nm_per_rad = 4e7")
    text = _edit(text, "sun_kgm2 = 350e-6", "sun_kgm2 = 500e-6")
    text = _edit(text, "rayleigh_mass_per_s = 5e-4", "rayleigh_mass_per_s = 1e-3")
    path = tmp / "my.toml"
    path.write_text(text)
    return path, build_fmu.build(tmp / "My.fmu", tables="analytic", gearbox=path, platforms="host")


@pytest.mark.slow
def test_fmu_from_a_gearbox_file_runs_its_rig(modified):
    from fmpy import read_model_description, simulate_fmu
    from fmu_fixtures import input_table, speed_ramp, torque_ramp

    from b2b_planetary.mesh.mesh_law import TabulatedMeshLaw
    from b2b_planetary.solvers.solver import Solver, simulate

    path, fmu = modified
    rig = load_gearbox(path)
    assert rig.k_sun_shaft == 4e7 and rig.inertia_sun == 500e-6 and rig.rayleigh_mass == 1e-3
    with zipfile.ZipFile(fmu) as z:
        assert z.read("resources/gearbox.toml") == path.read_bytes()
        info = json.loads(z.read("resources/build_info.json"))
        table = fmu.with_suffix(".npz")
        table.write_bytes(z.read("resources/mesh_table.npz"))
        doc = z.read("documentation/index.html").decode()
    assert info["gearbox"]["file"] == "my.toml"
    assert info["gearbox"]["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert info["gearbox"]["rig"] == json.loads(json.dumps(dataclasses.asdict(rig)))
    assert "sun_shaft_Nm_per_rad" in doc and "4e7" in doc
    # the FMU parameters start at the file's values
    starts = {v.name: v.start for v in read_model_description(str(fmu)).modelVariables}
    assert float(starts["rayleigh_mass"]) == 1e-3

    names = ["test_ring_accel", "motor_torque", "carrier_speed", "mesh_force_test_sun_planet1"]
    res = simulate_fmu(str(fmu), stop_time=T_END, step_size=H, output_interval=H, input=input_table(T_END, H),
                       output=names)
    law = TabulatedMeshLaw.load(table)

    def rel(lib: dict, name: str) -> float:
        return float(np.max(np.abs(res[name] - lib[name])) / np.max(np.abs(lib[name])))

    own = simulate(T_END, speed_ramp, torque_ramp, H, solver=Solver(rig=rig, mesh_law=law))
    paper = simulate(T_END, speed_ramp, torque_ramp, H, solver=Solver(rig=DEFAULT_RIG, mesh_law=law))
    for name in names:
        assert rel(own, name) <= 1e-9, (name, rel(own, name))
    # ... and not the paper's rig (the default FMU's): the sun shaft and inertia change the motor torque
    assert rel(paper, "motor_torque") > 1e-3, rel(paper, "motor_torque")


# --- a harness scenario that names a gearbox file ----------------------------------------------------------

SCENARIO = """name = "{name}"
duration = 0.004
output_step = 1e-4
settle = 0.0
gearbox = "{gearbox}"
[speed]
value = 1500.0
[torque]
value = 300.0
"""


def test_scenario_names_a_gearbox_file_relative_to_itself(tmp_path):
    from harness.scenario import ScenarioError, load_scenario

    (tmp_path / "rigs").mkdir()
    (tmp_path / "rigs" / "mine.toml").write_text(PAPER_TEXT)
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(name="s", gearbox="rigs/mine.toml"))
    assert load_scenario(path).gearbox == (tmp_path / "rigs" / "mine.toml").resolve()
    # a wrong gearbox file fails when the scenario is read, with the description file's own line
    (tmp_path / "rigs" / "bad.toml").write_text(_edit(PAPER_TEXT, "face_width_mm = 32", "face_width_mm = -3"))
    path.write_text(SCENARIO.format(name="s", gearbox="rigs/bad.toml"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{path}: 'gearbox': ") and "gears.face_width_mm = -3" in msg, msg
    path.write_text(SCENARIO.format(name="s", gearbox="rigs/mine.txt"))
    with pytest.raises(ScenarioError, match="'gearbox' must be the path of a gearbox description file"):
        load_scenario(path)


def test_an_fmu_of_another_gearbox_is_stale(tmp_path, tmp_path_factory):
    from fmu_fixtures import build_once

    from harness.fmu.archive import stale_reason

    fmu = build_once(tmp_path_factory)
    assert stale_reason(fmu, "analytic") is None
    mine = tmp_path / "mine.toml"
    mine.write_text(_edit(PAPER_TEXT, "face_width_mm = 32", "face_width_mm = 30"))
    reason = stale_reason(fmu, "analytic", mine)
    assert reason is not None and "built for gearbox hammami-2016.toml" in reason and "mine.toml" in reason
    # the same content under another name serves: the gearbox is compared by content
    same = tmp_path / "same.toml"
    same.write_text(PAPER_TEXT)
    assert stale_reason(fmu, "analytic", same) is None


@pytest.mark.slow
def test_harness_run_uses_the_fmu_of_the_scenarios_gearbox(modified, tmp_path):
    import shutil

    path, fmu = modified
    here = tmp_path / "dist"
    here.mkdir()
    shutil.copyfile(fmu, here / f"{path.stem}.fmu")  # current for that file: must be used, not rebuilt
    scenario = tmp_path / "mine.toml"
    scenario.write_text(SCENARIO.format(name="mine", gearbox=str(path)))
    out = tmp_path / "results"
    run = subprocess.run([sys.executable, "-m", "harness", "run", str(scenario), "--fmu", str(here / "Default.fmu"),
                          "--tables", "analytic", "--out", str(out)], capture_output=True, text=True, cwd=ROOT,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    assert "building" not in run.stdout, run.stdout
    summary = json.loads((out / "mine.json").read_text())
    assert Path(summary["fmu"]) == here / f"{path.stem}.fmu"
    assert not (here / "Default.fmu").exists()  # no scenario needed the default gearbox's FMU


@pytest.mark.slow
def test_a_four_planet_gearbox_gets_its_fmu_with_one_command(tmp_path):
    """Another planetary pair (16/24/64 teeth, four planets per set) from its file to a running FMU with
    ``build_fmu.py --gearbox`` (LTCA tables of its own): 14 DOF, 4 + 12·4 outputs, and the planets share the
    arm torque equally, T/(N·r_br) per ring–planet mesh."""
    from fmpy import read_model_description, simulate_fmu

    from b2b_planetary.geometry.gear_geometry import set_geometry

    text = _edit(PAPER_TEXT, "count = 3", "count = 4")
    text = _edit(text, "ring = 65", "ring = 64")
    text = _edit(text, "angles_reaction_deg = [0, 120, 240]", "angles_reaction_deg = [0, 90, 180, 270]")
    text = _edit(text, "angles_test_deg = [60, 180, 300]", "angles_test_deg = [45, 135, 225, 315]")
    text = _edit(text, "window_width_deg = 120", "window_width_deg = 90")
    text = _edit(text, "effective_mass_kg = 9.333333333333334", "effective_mass_kg = 7.0")
    path, fmu = tmp_path / "four-planets.toml", tmp_path / "four-planets.fmu"
    path.write_text(text)
    run = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--gearbox", str(path), "-o", str(fmu),
                          "--platforms", "host"],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    md = read_model_description(str(fmu))
    assert "14-DOF" in md.description
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert len(outputs) == 4 + 12 * 4 and "transmission_error_test_ring_planet4" in outputs
    names = [f"mesh_force_test_ring_planet{n}" for n in range(1, 5)]
    torque = 500.0
    res = simulate_fmu(str(fmu), stop_time=0.1, step_size=1e-4, output=names,
                       start_values={"motor_speed": 1500 * RAD_S_PER_RPM, "arm_torque": torque})
    late = res["time"] > 0.05
    mean = np.array([res[n][late].mean() for n in names])
    quasi_static = torque / (4 * set_geometry(load_gearbox(path)).rb_ring)
    assert np.allclose(mean, mean[0], rtol=1e-6), mean  # equally spaced, no errors: equal shares
    assert abs(mean[0] / quasi_static - 1) < 0.01, (mean, quasi_static)

    # A harness scenario naming the file runs on this FMU (current: not rebuilt), and its spectra are read
    # with this gearbox's Z_r = 64 and N = 4 (fm = 64·fc; largest lines expected at multiples of 4).
    scenario = tmp_path / "four.toml"
    scenario.write_text(SCENARIO.format(name="four", gearbox=str(path)).replace("duration = 0.004", "duration = 0.6")
                        .replace("settle = 0.0", "settle = 0.2"))
    out = tmp_path / "results"
    run = subprocess.run([sys.executable, "-m", "harness", "run", str(scenario), "--fmu", str(tmp_path / "Default.fmu"),
                          "--out", str(out)], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "building" not in run.stdout, run.stdout
    a = json.loads((out / "four.json").read_text())["analysis"]
    assert a["mesh_frequency_hz"] == pytest.approx(64 * a["carrier_frequency_hz"], rel=1e-9)
    assert [f["expected_order"] for f in a["largest_near_harmonic"]][:3] == [64, 128, 192]


def test_the_shipped_example_of_another_gearbox_loads():
    """gearboxes/example-four-planets.toml (the README's example of another gearbox): four planets on 64 ring
    teeth, tip relief on every gear and test-set errors, each as the file says; it writes back unchanged."""
    rig = load_gearbox(ROOT / "gearboxes" / "example-four-planets.toml")
    assert (rig.n_planets, rig.teeth_ring) == (4, 64)
    assert rig.sensor.window_width == pytest.approx(math.pi / 2) and rig.sensor.effective_mass == 7.0
    assert rig.gears.relief_ring == TipRelief(amount=3e-6, length=2.6e-3, shape="parabolic")
    assert rig.gears.relief_sun.active and rig.gears.relief_planet.active
    assert rig.errors_test == SetErrors(planet_position=(1e-6, 0.0, 0.0, 0.0), sun_runout=5e-6)
    assert not rig.errors_reaction.any
    assert parse_gearbox(gearbox_toml(rig), "written.toml") == rig

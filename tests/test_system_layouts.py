"""The SSP system around any gearbox (build_system.py --gearbox): the lateral-torsional rig and a single stage
in libcosim and fmpy, the stage's own connections, and why the motor's rotor must outweigh the reflected inertia.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmu_fixtures import ROOT

from b2b_planetary import load_gearbox
from b2b_planetary.design.system_design import reflected_inertia
from harness.errors import HarnessError
from harness.system.cosim_masters import run_fmpy, run_libcosim

STAGE = ROOT / "gearboxes" / "single-stage-example.toml"
LT_RIG = ROOT / "gearboxes" / "hammami-2016-lateral-torsional.toml"
H, T_END = 1e-4, 0.4  # s; the archive's load steps 100 -> 500 N·m at 0.2 s
RATIO = 1 + 65 / 16  # the example: ring fixed, carrier in, sun out


@pytest.fixture(scope="module")
def archives(tmp_path_factory) -> dict[str, Path]:
    from build_system import build_system

    tmp = tmp_path_factory.mktemp("layouts")
    return {name: build_system(tmp / f"{name}.ssp", tables="analytic", gearbox=path)
            for name, path in (("stage", STAGE), ("lt_rig", LT_RIG))}


def _ssd(ssp: Path) -> str:
    with zipfile.ZipFile(ssp) as z:
        return z.read("SystemStructure.ssd").decode()


def test_the_stage_is_connected_by_its_own_variables(archives):
    ssd = _ssd(archives["stage"])
    for a, ac, b, bc in (("motor", "shaft_speed", "gearbox", "input_speed"),
                         ("gearbox", "input_torque", "motor", "load_torque"),
                         ("load", "arm_torque", "gearbox", "output_torque")):
        assert (f'startElement="{a}" startConnector="{ac}" endElement="{b}" endConnector="{bc}"') in ssd
    assert 'endConnector="motor_speed"' in _ssd(archives["lt_rig"])  # the rig keeps the paper's names


@pytest.mark.parametrize("name", ["stage", "lt_rig"])
def test_both_masters_run_either_system(archives, name):
    """libcosim and fmpy give the same coupled result; the PI holds the 1500 rpm set-point through the load
    step; the stage delivers the load torque times its ratio at the input (power balance of the whole chain)."""
    torque = "input_torque" if name == "stage" else "motor_torque"
    rec = {"motor": ["shaft_speed"], "gearbox": [torque, "carrier_speed"], "load": ["arm_torque"]}
    a = run_libcosim(archives[name], T_END, H, rec)
    b = run_fmpy(archives[name], T_END, H, rec)
    for key in a:
        assert np.allclose(a[key], b[key], rtol=1e-12, atol=1e-12 * np.max(np.abs(a[key]))), key
    late = a["time"] > 0.3
    assert np.mean(a["motor.shaft_speed"][late]) == pytest.approx(1500 * np.pi / 30, rel=1e-4)
    if name == "stage":
        assert np.mean(a["gearbox.input_torque"][late]) == pytest.approx(500.0 * RATIO, rel=1e-3)
    else:  # the back-to-back rig recirculates its power: the motor supplies the damping only
        assert abs(np.mean(a["gearbox.motor_torque"][late])) < 1e-2 * 500.0


def test_a_rotor_lighter_than_the_reflected_inertia_makes_the_coupling_unstable(archives, tmp_path):
    """The explicit coupling of a speed source and its load multiplies an acceleration error by -J_r/J_rotor per
    step: the carrier-driven stage reflects more than a 0.01 kg·m² rotor, so with that rotor the run diverges
    (the gearbox refuses a speed, or the motor a load torque, outside its range); the archive's rotor (2·J_r)
    runs; the paper's rig keeps its
    0.02 kg·m² rotor (ROTOR_INERTIA)."""
    from build_system import build_system, default_parameters

    j_r = reflected_inertia(load_gearbox(STAGE))
    assert j_r > 0.02
    parameters = default_parameters(load_gearbox(STAGE))
    assert parameters["motor"]["rotor_inertia"] == pytest.approx(2 * j_r)
    assert default_parameters(load_gearbox(ROOT / "gearboxes" / "hammami-2016.toml")) == default_parameters()
    parameters["motor"]["rotor_inertia"] = 0.01
    light = build_system(tmp_path / "light.ssp", tables="analytic", gearbox=STAGE, parameters=parameters)
    with pytest.raises(HarnessError, match="input_speed|load_torque"):  # whichever FMU refuses the runaway first
        run_fmpy(light, 0.05, H, {"motor": ["shaft_speed"]})


def test_a_given_stage_fmu_sets_the_motor_from_its_own_gearbox(tmp_path):
    """``build_system(gearbox_fmu=...)`` of a stage's FMU takes the motor's rotor and gains from the gearbox
    that FMU ships (it used to take the paper rig's, and the coupling diverged)."""
    from build_fmu import build
    from build_system import build_system, default_parameters

    fmu = build(tmp_path / "stage.fmu", tables="analytic", gearbox=STAGE, platforms="host")
    ssp = build_system(tmp_path / "s.ssp", gearbox_fmu=fmu)
    rotor = default_parameters(load_gearbox(STAGE))["motor"]["rotor_inertia"]
    assert f'<ssv:Real value="{rotor!r}" unit="kg.m2" />' in _ssd(ssp)
    out = run_fmpy(ssp, 0.05, H, {"motor": ["shaft_speed"]})
    assert np.all(np.isfinite(out["motor.shaft_speed"]))

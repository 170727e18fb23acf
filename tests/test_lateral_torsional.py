"""The planar lateral–torsional model (b2b_planetary.models.lateral_torsional; docs/lateral-torsional.md).

Checked by routes of their own: the modal structure Lin & Parker (1999) proved for equally spaced planets,
classified here from the mode shapes of a plain eigen-solve of (K, M); the torsional limit against the
torsional model (model.py + modal.py); the matrices' symmetry and definiteness; the gearbox file's new keys.
Lin & Parker's published frequency table is not checked: this project holds no copy of it that could be
trusted to the digit (their example's masses and stiffnesses are known, their table is not here).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from b2b_planetary import DEFAULT_RIG, GearboxFileError, gearbox_toml, load_gearbox
from b2b_planetary.gearbox.gearbox_file import parse_gearbox
from b2b_planetary.mesh.mesh_law import constant_mesh_law
from b2b_planetary.models import lateral_torsional as lt
from b2b_planetary.models import model as model_module
from b2b_planetary.models.model import build_model
from b2b_planetary.modes.modal import modal_analysis, torsional_limit

ROOT = Path(__file__).resolve().parents[1]
LAW = constant_mesh_law()  # 4e8 / 6e8 N/m at any load: the structure does not depend on the law
TORQUE = 100.0


def _rig(n: int, layout: str = "back-to-back", **changes) -> object:
    """Equally spaced planets: N = 3 the paper's rig; N = 4 on a 64-tooth ring (80 teeth, 20 per planet);
    N = 5 on 29/16/61 teeth (90 = 5·18; the paper's 24-tooth planets would collide at 72 degrees)."""
    if n == 3:
        rig = DEFAULT_RIG
    elif n == 4:
        rig = dataclasses.replace(DEFAULT_RIG, teeth_ring=64,
                                  planet_angles_reaction=tuple(math.radians(a) for a in (0, 90, 180, 270)),
                                  planet_angles_test=tuple(math.radians(a) for a in (45, 135, 225, 315)))
    else:
        rig = dataclasses.replace(DEFAULT_RIG, teeth_sun=29, teeth_planet=16, teeth_ring=61,
                                  planet_angles_reaction=tuple(2 * math.pi * k / n for k in range(n)),
                                  planet_angles_test=tuple(2 * math.pi * k / n + math.pi / n for k in range(n)))
    return dataclasses.replace(rig, model="lateral-torsional", layout=layout, **changes)


def _classify(names: tuple[str, ...], mass: np.ndarray, shape: np.ndarray, tol: float = 1e-8) -> str:
    """Lin & Parker's type of one mode from its kinetic energy per coordinate, read by the coordinates' names:
    rotational = no central member translates and the planets of each set move alike (in their own frames);
    translational = central members translate, none rotates; planet = every central member still."""
    energy = mass * shape**2
    energy = energy / energy.sum()
    central_trans = sum(e for name, e in zip(names, energy, strict=True)
                        if "planet" not in name and name.endswith(("_x", "_y")))
    central_rot = sum(e for name, e in zip(names, energy, strict=True) if "planet" not in name and name.endswith("_u"))
    planets: dict[tuple[str, str], list[float]] = {}  # (set, coordinate) -> the planets' values
    for name, value in zip(names, shape, strict=True):
        if "_planet" in name:
            set_name, rest = name.split("_planet")
            planets.setdefault((set_name, rest.split("_", 1)[1]), []).append(value)
    scale = math.sqrt(shape @ (mass * shape))
    unlike = max(np.ptp(v) for v in planets.values()) / scale
    if central_trans < tol and unlike < 1e-6:
        return "rotational"
    if central_trans < tol and central_rot < tol:
        return "planet"
    if central_rot < tol:
        return "translational"
    return "mixed"


def _modes(rig) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], np.ndarray]:
    mm, kk, names = lt.lt_matrices(rig, LAW, TORQUE)
    lam, shapes = scipy.linalg.eigh(kk, mm)
    freqs = np.sqrt(np.maximum(lam, 0.0)) / (2 * math.pi)
    return freqs, shapes, names, np.diag(mm)


def _groups(freqs: np.ndarray, rel: float = 1e-7) -> list[list[int]]:
    """Indices of (numerically) equal frequencies, ascending."""
    out: list[list[int]] = []
    for i, f in enumerate(freqs):
        if out and abs(f - freqs[out[-1][-1]]) <= rel * max(f, 1.0):
            out[-1].append(i)
        else:
            out.append([i])
    return out


# --- (a) modal structure ----------------------------------------------------------------------------------

STRUCTURE_CASES = [(n, layout, {}) for n in (3, 4, 5) for layout in ("back-to-back", "single-stage")] + [
    (4, "single-stage", {"stage_fixed": "carrier", "stage_input": "ring", "stage_output": "sun"}),
    (5, "single-stage", {"stage_fixed": "sun", "stage_input": "carrier", "stage_output": "ring"}),
    (4, "back-to-back", {"k_lateral_sun_shaft": 3e7, "k_lateral_carrier_shaft": 2e8}),  # shafts coupled laterally
]


@pytest.mark.parametrize(("n", "layout", "changes"), STRUCTURE_CASES)
def test_every_mode_is_rotational_translational_or_a_planet_mode(n, layout, changes):
    """Lin & Parker (1999), per planetary set of N equally spaced planets (3·(N + 3) coordinates): 6 rotational
    modes (simple), 6 translational pairs (double) and 3 planet-mode frequencies of multiplicity N − 3. The
    rig's two sets, coupled through central members only, have twice as many of each; its planet modes, in
    which every central member is still, do not feel the coupling, and as the two sets' planets, pins and
    meshes are alike (the flanks are mirrored), each planet-mode frequency occurs in both: 2·(N − 3)."""
    rig = _rig(n, layout, **changes)
    freqs, shapes, names, mass = _modes(rig)
    sets = 1 if layout == "single-stage" else 2
    assert len(freqs) == sets * 3 * (n + 3)
    types = [_classify(names, mass, shapes[:, i]) for i in range(len(freqs))]
    multiplicity = {"rotational": 1, "translational": 2, "planet": (n - 3) * sets}
    count = dict.fromkeys(multiplicity, 0)
    for group in _groups(freqs):
        kinds = {types[i] for i in group}
        assert len(kinds) == 1, (freqs[group], kinds)
        kind = kinds.pop()
        assert kind in multiplicity, (freqs[group], kind)
        assert len(group) == multiplicity[kind], (kind, freqs[group])
        count[kind] += len(group)
    assert count == {"rotational": 6 * sets, "translational": 12 * sets, "planet": 3 * (n - 3) * sets}
    # the library's own classifier (used for reports) agrees
    assert lt.mode_types(lt.lt_system(rig, LAW, TORQUE), shapes) == tuple(types)


def test_the_paper_rig_modes_below_3_khz_have_a_type():
    """The paper's rig (N = 3) with the chosen supports at 100 N·m: no planet modes (N − 3 = 0), every mode
    below 3 kHz rotational or a translational pair."""
    result = lt.modes(_rig(3), LAW, TORQUE)
    low = result.frequencies < 3000.0
    assert set(np.array(result.types)[low]) <= {"rotational", "translational"}
    assert "mixed" not in result.types and "planet" not in result.types


# --- (b) torsional limit ----------------------------------------------------------------------------------

def _torsional_rotational(rig) -> np.ndarray:
    """The torsional model's frequencies whose planets move alike in each set (its rotational modes)."""
    res = modal_analysis(TORQUE, lt_rig_to_torsional(rig), LAW)
    names = res.coordinate_names
    keep = []
    for i, f in enumerate(res.frequencies):
        q = res.shapes[:, i] / np.max(np.abs(res.shapes[:, i]))
        alike = all(np.ptp([q[names.index(f"{s}_planet{p}")] for p in range(1, rig.n_planets + 1)]) < 1e-6
                    for s in ("reaction", "test"))
        if alike:
            keep.append(f)
    return np.array(keep)


def lt_rig_to_torsional(rig):
    """The torsional model the lateral-torsional one tends to: the torsional model of the same rig, whose
    carriers carry the planets' orbital inertia N·m_p·a² (``model.carrier_inertia``: the planets' centres
    ride with the carrier)."""
    return dataclasses.replace(rig, model="torsional")


def test_rotational_frequencies_tend_to_the_torsional_models():
    """Bearing and pin stiffnesses × 10^k, k = 2, 4, 6: the rotational natural frequencies approach the
    torsional model's, and the gap shrinks by about the factor of the stiffness increase (100), the first-order
    rate of a stiff constraint (δω²/ω² ∝ k_mesh/k_support)."""
    rig = _rig(3)
    target = _torsional_rotational(rig)
    assert len(target) == 8  # carrier, ring, sun and the common planet rotation, in each set
    gaps = []
    for k in (2, 4, 6):
        res = lt.modes(rig, LAW, TORQUE, support_scale=10.0**k)
        rot = res.frequencies[np.array(res.types) == "rotational"]
        assert abs(rot[0]) < 1e-3 and abs(target[0]) < 1e-3  # the rigid rotation, 0 Hz in both
        # the torsional modes below 12 kHz (111 Hz ... 9.8 kHz), each against its nearest rotational mode here
        # (above, the pins' own rotational modes, which leave for infinity, still interleave at 10^2)
        near = np.array([rot[np.argmin(np.abs(rot - f))] for f in target[1:6]])
        gaps.append(np.max(np.abs(near - target[1:6]) / target[1:6]))
    ratios = [gaps[0] / gaps[1], gaps[1] / gaps[2]]
    assert gaps[2] < 1e-5, gaps
    assert all(50.0 < r < 200.0 for r in ratios), (gaps, ratios)
    # the whole finite spectrum too: at 10^6 the 12 lowest frequencies are the torsional model's 12 (its
    # planet modes, N − 1 = 2 per set, are the limits of translational pairs here)
    res = lt.modes(rig, LAW, TORQUE, support_scale=1e6)
    full = modal_analysis(TORQUE, lt_rig_to_torsional(rig), LAW).frequencies
    assert np.allclose(res.frequencies[1:12], full[1:], rtol=1e-4)  # the 20 kHz one converges slowest
    assert np.allclose(torsional_limit(rig, LAW, TORQUE), full, rtol=1e-12, atol=1e-9)
    # without the planets' orbital inertia the torsional model is not this limit (the carrier is too light)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(model_module, "carrier_inertia", lambda r, geometry, planets_orbit=True: r.inertia_carrier)
        plain = modal_analysis(TORQUE, dataclasses.replace(rig, model="torsional"), LAW).frequencies
    assert np.max(np.abs(plain[1:] - full[1:]) / full[1:]) > 0.05


# --- (c) the matrices -------------------------------------------------------------------------------------

@pytest.mark.parametrize(("n", "layout"), [(3, "back-to-back"), (4, "single-stage"), (5, "back-to-back")])
def test_mass_and_stiffness_are_symmetric_and_definite(n, layout):
    """M symmetric positive definite; K symmetric, positive semi-definite with one zero eigenvalue, the rigid
    rotation of the train (no translation; for the rig, the torsional model's rigid-body mode), and positive
    definite once the driven coordinate is held (the motor's sun; a stage's input member)."""
    rig = _rig(n, layout)
    system = lt.lt_system(rig, LAW, TORQUE)
    mm, kk = system.mass, system.stiffness
    assert np.array_equal(mm, mm.T) and np.all(np.diag(mm) > 0) and np.count_nonzero(mm - np.diag(np.diag(mm))) == 0
    assert np.max(np.abs(kk - kk.T)) <= 1e-14 * np.max(np.abs(kk))
    lam, vec = scipy.linalg.eigh(kk, mm)
    assert abs(lam[0]) < 1e-12 * lam[-1] and lam[1] > 1e6 * abs(lam[0]), lam[:3]  # one zero, then a clear gap
    rigid = vec[:, 0] / np.max(np.abs(vec[:, 0]))
    names = system.names
    still = [i for i, name in enumerate(names) if name.endswith(("_x", "_y", "_radial"))]
    assert np.max(np.abs(rigid[still])) < 1e-8
    for s in {name.split("_")[0] for name in names}:  # the planets' centres ride with the carrier
        u_c = rigid[names.index(f"{s}_carrier_u")]
        assert all(abs(rigid[names.index(f"{s}_planet{p}_tangential")] - u_c) < 1e-8 for p in range(1, n + 1))
    if layout == "back-to-back":
        model = build_model(dataclasses.replace(rig, model="torsional"), LAW)
        u = rigid[[i for i, name in enumerate(names) if name.endswith("_u")]]
        assert np.allclose(u / u[2], model.rigid / model.rigid[2], rtol=0, atol=1e-9)
        driven = names.index("reaction_sun_u")
    else:
        driven = names.index(f"stage_{rig.stage_input}_u")
    free = [i for i in range(len(names)) if i != driven]
    assert np.linalg.eigvalsh(kk[np.ix_(free, free)])[0] > 0
    # the gyroscopic matrix is skew, the centripetal one symmetric and on the translations only
    assert np.array_equal(system.gyroscopic, -system.gyroscopic.T)
    assert np.all(np.diag(system.translational_mass)[[i for i, nm in enumerate(names) if nm.endswith("_u")]] == 0)


def test_mesh_deflections_reduce_to_the_torsional_models():
    """Translations held (central members still, planets on rigid pins: X_n = u_c·e_t), every mesh gradient is
    the torsional model's row of G (model.projection), for both loaded flanks."""
    rig = _rig(3)
    system = lt.lt_system(rig, LAW, TORQUE)
    model = build_model(dataclasses.replace(rig, model="torsional"), LAW)
    n_lt, n_t = len(system.names), len(model.coordinate_names)
    embed = np.zeros((n_lt, n_t))  # q = embed·x: rotations, planets riding on their pins
    for i, name in enumerate(model.coordinate_names):
        embed[system.names.index(f"{name}_u"), i] = 1.0
        if name.endswith("carrier"):
            set_name = name.split("_")[0]
            for p in range(1, rig.n_planets + 1):
                embed[system.names.index(f"{set_name}_planet{p}_tangential"), i] = 1.0
    assert list(system.mesh_names) == list(model.mesh_names)
    assert np.allclose(system.mesh_gradient @ embed, model.projection, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("n", "layout"), [(3, "back-to-back"), (5, "single-stage")])
def test_a_rigid_translation_strains_no_mesh_and_no_pin(n, layout):
    """Move every member of every set by the same vector (fixed in the plane): the centres keep their distances
    and the teeth their contact, so no mesh and no pin deflects; only the central members' bearings (and no
    torsional spring) resist. Checks the central members' side of every mesh and pin sub-matrix, which the
    torsional limit (translations held) cannot see."""
    rig = _rig(n, layout)
    system = lt.lt_system(rig, LAW, TORQUE)
    names = system.names
    psi = {"reaction": rig.planet_angles_reaction, "test": rig.planet_angles_test, "stage": rig.planet_angles_reaction}
    for vector in ((1.0, 0.0), (0.0, 1.0), (0.6, -0.8)):
        q = np.zeros(len(names))
        for i, name in enumerate(names):
            set_name, member, coordinate = name.split("_")
            if coordinate in ("x", "y"):
                q[i] = vector[0] if coordinate == "x" else vector[1]
            elif coordinate in ("radial", "tangential"):
                angle = psi[set_name][int(member.removeprefix("planet")) - 1]
                c, s = math.cos(angle), math.sin(angle)
                q[i] = vector[0] * c + vector[1] * s if coordinate == "radial" else -vector[0] * s + vector[1] * c
        assert np.max(np.abs(system.mesh_gradient @ q)) < 1e-12
        assert np.max(np.abs(system.pin_gradient @ q)) < 1e-12
        # K·q is the bearings' restoring force alone: k_b·X on each central member's translation
        force = system.stiffness @ q
        assert np.allclose(force, system.support_stiffness * q, rtol=0, atol=1e-6 * np.max(system.support_stiffness))


def test_damping_is_symmetric_and_bearings_damp_at_their_ratio():
    rig = _rig(3)
    c = lt.lt_damping(rig, LAW, TORQUE, rayleigh=False)
    assert np.allclose(c, c.T, rtol=0, atol=1e-12 * np.max(c))
    names = lt.coordinate_names(3)
    i = names.index("reaction_sun_x")
    assert c[i, i] == pytest.approx(2 * rig.zeta_bearing_sun * math.sqrt(rig.k_bearing_sun * rig.mass_sun))
    j = names.index("test_ring_y")
    assert c[j, j] == pytest.approx(2 * rig.zeta_bearing_ring_clamped * math.sqrt(rig.k_bearing_ring_clamped
                                                                                  * rig.mass_ring))


# --- gyroscopic and centripetal terms ---------------------------------------------------------------------

@pytest.mark.parametrize("rpm", [1500.0, 3000.0])
def test_gyroscopic_terms_are_small_and_shift_no_mode_by_more_than_the_carrier_speed(rpm):
    rig = _rig(3)
    sizes = lt.gyroscopic_magnitudes(rig, rpm)
    omega = 2 * math.pi * rpm / 60 * 16 / 81  # the carrier at rpm on the sun
    assert all(v["omega"] == pytest.approx(omega) for v in sizes.values())
    assert max(v["centripetal"] for v in sizes.values()) < 1.2e-3 * (rpm / 3000) ** 2  # the ring on its bearing
    plain = lt.modes(rig, LAW, TORQUE)
    spun = lt.modes(rig, LAW, TORQUE, include_gyroscopic=True, input_speed=rpm * math.pi / 30)
    assert spun.carrier_speed == pytest.approx(omega)
    # first order: a mode's shift is Ω·(its gyroscopic share) and that share is at most 1 (|qᴴGq| ≤ qᴴM_t q)
    shift = np.abs(spun.frequencies - plain.frequencies)
    assert np.max(shift) <= 1.05 * omega / (2 * math.pi), shift.max()
    # a second route of the state-space solver: at a vanishing speed it gives the symmetric problem's modes
    still = lt.modes(rig, LAW, TORQUE, include_gyroscopic=True, input_speed=1e-9)
    assert np.allclose(still.frequencies, plain.frequencies, rtol=1e-7, atol=1e-6)


# --- the gearbox file -------------------------------------------------------------------------------------

def test_the_single_stage_example_loads_and_writes_back():
    rig = load_gearbox(ROOT / "gearboxes" / "single-stage-example.toml")
    assert (rig.model, rig.layout) == ("lateral-torsional", "single-stage")
    assert (rig.stage_fixed, rig.stage_input, rig.stage_output) == ("ring", "carrier", "sun")
    assert parse_gearbox(gearbox_toml(rig), "written.toml") == rig
    system = lt.lt_system(rig, LAW, TORQUE)
    assert len(system.names) == 3 * (3 + 3) and system.sigma == (-1.0,)  # carrier input: the mirror flanks
    model = build_model(rig, LAW)  # the time-domain model: the stage's 18 coordinates, the carrier prescribed
    assert len(model.radii) == 18 and model.motor_dof == 0 and model.sets == ("stage",)
    assert set(model.mesh_coefs[:, 0]) == {-1.0}  # the torsional model's flanks are the lateral-torsional ones


def test_paper_file_states_the_torsional_back_to_back_model():
    rig = load_gearbox(ROOT / "gearboxes" / "hammami-2016.toml")
    assert rig == DEFAULT_RIG and (rig.model, rig.layout) == ("torsional", "back-to-back")
    assert not rig.include_gyroscopic


@pytest.mark.parametrize(("old", "new", "expected"), [
    ('kind = "torsional"', 'kind = "planar"', "model.kind = \"planar\": must be one of 'torsional', 'lateral-"),
    ('input = "sun"', 'input = "ring"', "stage.input: Rig.stage_input: the fixed, input and output members"),
    ("planet_pin_N_per_m = 1e8", "planet_pin_N_per_m = -1", "bearings.planet_pin_N_per_m = -1: must be in [0, 1e+1"),
    ("sun_damping_ratio = 0.02", "sun_damping_ratio = 2", "bearings.sun_damping_ratio = 2: must be in [0, 1]"),
])
def test_bad_model_keys_give_one_line(old, new, expected):
    text = (ROOT / "gearboxes" / "hammami-2016.toml").read_text()
    lines = [new if line.split("#")[0].strip() == old else line for line in text.splitlines()]
    assert lines != text.splitlines()
    with pytest.raises(GearboxFileError) as info:
        parse_gearbox("\n".join(lines) + "\n", "my.toml")
    assert str(info.value).startswith(f"my.toml: {expected}"), str(info.value)

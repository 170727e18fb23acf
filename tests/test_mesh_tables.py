"""LTCA tables and public API: cache, table law, paper ranges, load trends, convergence, errors."""

import dataclasses
import os

import numpy as np
import pytest

from b2b_planetary.geometry.gear_geometry import MESHES, set_geometry
from b2b_planetary.mesh import mesh_tables as mt
from b2b_planetary.mesh.mesh_law import RING_PLANET, SUN_PLANET, TabulatedMeshLaw
from b2b_planetary.rig.parameters import DEFAULT_RIG

#: Paper, Figs. 5–6 (100 N·m), read off the plots: (min, max) N/m.
PAPER_100 = {"sun-planet": (2.7e8, 5.2e8), "ring-planet": (3.8e8, 7.5e8)}


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    """Build the table once into a private cache directory (benchmarks/bench_tables.py times it)."""
    old = os.environ.get("B2B_PLANETARY_CACHE")
    os.environ["B2B_PLANETARY_CACHE"] = str(tmp_path_factory.mktemp("ltca_cache"))
    data, path = mt.ltca_tables()
    yield data, path
    if old is None:
        os.environ.pop("B2B_PLANETARY_CACHE", None)
    else:
        os.environ["B2B_PLANETARY_CACHE"] = old


def test_table_is_cached_on_disk(table, monkeypatch):
    data, path = table
    assert path.exists() and path.parent == mt.cache_dir()
    mt._MEMO.clear()

    def no_build(*args, **kwargs):
        raise AssertionError("the cached table was rebuilt")

    monkeypatch.setattr(mt, "build_tables", no_build)
    again, path2 = mt.ltca_tables()                  # from disk this time
    assert path2 == path
    np.testing.assert_array_equal(again["force"], data["force"])
    # The cache key follows the gear data.
    other = dataclasses.replace(DEFAULT_RIG, gears=dataclasses.replace(DEFAULT_RIG.gears, face_width=25e-3))
    assert mt._cache_key(other, 256, 192, mt.TABLE_TORQUES) != mt._cache_key(DEFAULT_RIG, 256, 192, mt.TABLE_TORQUES)


def test_table_format_and_coverage(table):
    data, _ = table
    law = mt.ltca_mesh_law()
    assert isinstance(law, TabulatedMeshLaw)
    f = law.table.force
    assert f.shape[1] >= 256 and 128 <= f.shape[2] <= 256
    assert np.all(f[:, :, 0] == 0.0) and np.all(np.diff(f, axis=2) >= 0.0)   # F(0) = 0, monotone in delta
    geo = set_geometry(DEFAULT_RIG)
    assert law.table.pitch_phase == pytest.approx((geo.pitch_phase_sp, geo.pitch_phase_rp), rel=1e-12)
    top = mt.mesh_load(2000.0)
    for mt_idx, mesh in ((SUN_PLANET, "sun-planet"), (RING_PLANET, "ring-planet")):
        te = mt.load_sharing(mesh, 2000.0, 256).transmission_error
        assert law.table.delta_max[mt_idx] > 1.2 * te.max()                   # 2000 N·m with margin
        assert np.all(f[mt_idx, :, -1] > 1.2 * top)


@pytest.mark.parametrize("torque", [100.0, 500.0, 900.0])
def test_table_law_reproduces_the_direct_ltca(table, torque):
    law = mt.ltca_mesh_law()
    phase = np.arange(256) / 256
    for idx, mesh in enumerate(MESHES):
        delta, k_tab = law.stiffness_at_load(idx, phase, mt.mesh_load(torque))
        ls = mt.load_sharing(mesh, torque, 256)
        np.testing.assert_allclose(delta, ls.transmission_error, rtol=5e-3)
        assert np.median(np.abs(k_tab / ls.stiffness_tangent - 1)) < 0.01
        assert law.mean_stiffness(idx, mt.mesh_load(torque)) == pytest.approx(ls.stiffness_tangent.mean(), rel=0.01)


def test_stiffness_table_matches_the_api(table):
    data, _ = table
    i = int(np.argmin(np.abs(data["torque"] - 500.0)))
    for idx, mesh in enumerate(MESHES):
        _, k = mt.mesh_stiffness(mesh, float(data["torque"][i]), n_phase=data["stiffness"].shape[2])
        np.testing.assert_allclose(data["stiffness"][idx, i], k, rtol=1e-9)


@pytest.mark.parametrize("mesh", MESHES)
def test_stiffness_at_100_nm_spans_the_paper_range(mesh):
    """Face width calibrated on these four numbers (one width for both meshes): each extreme
    within 20 % of the figure."""
    phase, k = mt.mesh_stiffness(mesh, 100.0)
    assert phase[0] == 0.0 and np.all((phase >= 0) & (phase < 1)) and len(phase) == 400
    lo, hi = PAPER_100[mesh]
    assert k.min() == pytest.approx(lo, rel=0.2)
    assert k.max() == pytest.approx(hi, rel=0.2)


@pytest.mark.parametrize("mesh", MESHES)
def test_more_torque_more_double_contact_and_stiffness(mesh):
    ecr = [mt.effective_contact_ratio(mesh, t) for t in (0.0, 100.0, 500.0, 900.0)]
    assert np.all(np.diff(ecr) > 0)
    means = [mt.mesh_stiffness(mesh, t)[1].mean() for t in (100.0, 500.0, 900.0)]
    assert np.all(np.diff(means) > 0)
    share = [np.mean(mt.load_sharing(mesh, t).n_contact >= 2) for t in (100.0, 900.0)]
    assert share[1] > share[0]


@pytest.mark.parametrize("mesh", MESHES)
def test_converged_in_phase_resolution(mesh):
    coarse = mt.load_sharing(mesh, 500.0, 200)
    fine = mt.load_sharing(mesh, 500.0, 1600)
    assert coarse.stiffness_tangent.mean() == pytest.approx(fine.stiffness_tangent.mean(), rel=5e-3)
    assert coarse.stiffness_tangent.max() == pytest.approx(fine.stiffness_tangent.max(), rel=5e-3)
    assert coarse.effective_contact_ratio == pytest.approx(fine.effective_contact_ratio, abs=1.5 / 200)


def test_load_sharing_api():
    ls = mt.load_sharing("ring-planet", 900.0, 300)
    np.testing.assert_allclose(ls.pair_force.sum(axis=1), mt.mesh_load(900.0), rtol=1e-8)
    zero = mt.load_sharing("sun-planet", 0.0, 300)
    assert np.all(zero.pair_force == 0) and np.all(zero.transmission_error == 0)
    assert np.all(zero.stiffness_tangent > 0) and zero.load == 0.0
    assert mt.mesh_load(100.0) == pytest.approx(100.0 / (3 * set_geometry(DEFAULT_RIG).rb_ring))


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "100", None, True])
def test_bad_torque_raises(bad):
    for fn in (mt.mesh_stiffness, mt.load_sharing, mt.effective_contact_ratio):
        with pytest.raises(ValueError, match="arm_torque must be a finite number >= 0"):
            fn("sun-planet", bad)


@pytest.mark.parametrize("bad", ["sun", "planet-ring", "", None, 0])
def test_bad_mesh_raises(bad):
    for fn in (mt.mesh_stiffness, mt.load_sharing, mt.effective_contact_ratio):
        with pytest.raises(ValueError, match=r"mesh must be one of \('sun-planet', 'ring-planet'\)"):
            fn(bad, 100.0)


def test_bad_n_phase_raises():
    with pytest.raises(ValueError, match="n_phase must be an integer >= 4"):
        mt.mesh_stiffness("sun-planet", 100.0, n_phase=2)

"""Rig parameters: Table 2 values, derived geometry, validation of bad values."""

import dataclasses
import math

import pytest

from b2b_planetary import DEFAULT_RIG, GearData, Rig, SensorParams
from b2b_planetary.geometry.gear_geometry import set_geometry


def test_base_diameters_match_table_2():
    geo = set_geometry(DEFAULT_RIG)
    for rb, d_table in ((geo.rb_sun, 61.3e-3), (geo.rb_planet, 92.0e-3), (geo.rb_ring, 249.3e-3)):
        assert 2 * rb == pytest.approx(d_table, rel=1e-3)


def test_common_centre_distance_fits_both_meshes():
    geo = set_geometry(DEFAULT_RIG)
    a = geo.centre_distance
    assert a * math.cos(geo.alpha_sp) == pytest.approx(geo.rb_sun + geo.rb_planet, rel=1e-12)
    assert a * math.cos(geo.alpha_rp) == pytest.approx(geo.rb_ring - geo.rb_planet, rel=1e-12)
    assert geo.alpha_sp != pytest.approx(geo.alpha_rp, abs=1e-3)  # 16 + 2*24 != 65


@pytest.mark.parametrize(
    "field, value",
    [("inertia_sun", 0.0), ("inertia_ring", -1.0), ("k_sun_shaft", float("nan")), ("k_carrier_shaft", 0.0),
     ("rayleigh_stiffness", -1e-5), ("teeth_sun", 3)],
)
def test_bad_rig_values_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(DEFAULT_RIG, **{field: value})


def test_planet_count_must_match_angles():
    with pytest.raises(ValueError, match="planet_angles_test"):
        Rig(planet_angles_test=(0.0, 1.0))


@pytest.mark.parametrize("field, value", [("module", 0.0), ("face_width", -1.0), ("poisson_ratio", 0.7)])
def test_bad_gear_values_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        GearData(**{field: value})


def test_bad_sensor_values_name_the_field():
    with pytest.raises(ValueError, match="effective_mass"):
        SensorParams(effective_mass=0.0)
    with pytest.raises(ValueError, match="window_width"):
        SensorParams(window_width=7.0)


def test_rig_is_frozen_and_copyable():
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULT_RIG.inertia_sun = 1.0  # type: ignore[misc]
    heavier = dataclasses.replace(DEFAULT_RIG, inertia_ring=1.0)
    assert heavier.inertia_ring == 1.0 and DEFAULT_RIG.inertia_ring == pytest.approx(0.69777)

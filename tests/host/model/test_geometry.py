"""host geometry, sky and delays: closed forms, limits, the fixture's provenance, bad input."""

import math

import numpy as np
import pytest

from host.model import delays, sky
from host.model import geometry as geo


def test_fixture_matches_the_shared_itrf_table(tmp_path):
    if not geo.SHARED_ITRF_CSV.exists():
        pytest.skip("../shared/data not present")
    out = tmp_path / "enu.csv"
    geo.write_ata42_fixture(dst=out)
    assert out.read_text() == geo.ATA42_CSV.read_text() == geo.ATA42_SOURCE_CSV.read_text()


def test_enu_conversion_round_trip_and_reference_point():
    lat, lon, alt = 40.8174, -121.4707, 1019.2
    ref = geo.geodetic_to_ecef_m(lat, lon, alt)
    assert np.allclose(geo.ecef_to_enu_m(ref, lat, lon, alt), 0, atol=1e-6)
    up = geo.geodetic_to_ecef_m(lat, lon, alt + 100.0)
    assert np.allclose(geo.ecef_to_enu_m(up, lat, lon, alt), [0, 0, 100.0], atol=1e-6)


def test_ata42_is_a_few_hundred_metres_and_flat():
    a = geo.ata42()
    assert len(a) == 42 and a.names[0] == "1a"
    assert 150 < a.radius_m < 250 and np.all(np.abs(a.enu_m[:, 2]) < 5)
    assert a.min_spacing_m > a.dish_diameter_m


def test_ata350_layout_contains_ata42_and_is_deterministic():
    a, b, core = geo.ata350(), geo.ata350(), geo.ata42()
    assert len(a) == 350 and np.array_equal(a.enu_m, b.enu_m)
    assert np.array_equal(a.enu_m[:42], core.enu_m)
    assert a.radius_m <= 500.0 and a.min_spacing_m >= min(core.min_spacing_m, 2 * geo.DISH_DIAMETER_M)
    assert not np.array_equal(geo.ata350(seed=1).enu_m, a.enu_m)


def test_fibre_and_set_delays_within_the_paper_budget():
    a = geo.ata350()
    tau = delays.set_delay_s(a, sky.azel_to_enu(np.arange(0, 360, 30), 1.0))  # near the horizon: largest spread
    assert np.all(tau > 0) and tau.max() * 155e6 < 1100  # Eq. 3: ~1000 samples, positive


def test_plane_wave_is_the_far_field_limit_of_the_spherical_wave():
    a = geo.ata42()
    s = sky.azel_to_enu(30.0, 50.0)
    far = delays.plane_wave_delay_s(a.enu_m, s)
    near = delays.spherical_wave_delay_s(a.enu_m, 1e12 * s)
    assert np.allclose(near, far, atol=1e-15)
    # A 350 km LEO is well inside the Fraunhofer distance of a 1 km array at 1.4 GHz: curvature matters.
    assert delays.fraunhofer_distance_m(1000.0, 3e8 / 1.42e9) > 350e3 * 20
    leo = delays.spherical_wave_delay_s(a.enu_m, 350e3 / math.sin(math.radians(50)) * s)
    assert np.max(np.abs(leo - far)) * 1.42e9 > 0.01  # more than 0.01 cycle of wavefront curvature


def test_eq1_maximal_angular_rate_overhead():
    leo = sky.PolarLeo()
    assert leo.angular_rate_deg_s(0.0)[0] == pytest.approx(math.degrees(leo.speed_m_s / leo.altitude_m), rel=1e-12)
    assert leo.angular_rate_deg_s(0.0)[0] == pytest.approx(1.3, rel=0.05)  # the paper's Eq. 1 value
    assert leo.speed_m_s == pytest.approx(7.7e3, rel=0.01)
    # Rate is largest overhead and the flat-Earth sin^2 law holds near zenith.
    t = np.linspace(-200, 200, 401)
    assert np.argmax(leo.angular_rate_deg_s(t)) == 200
    t80 = leo.time_at_elevation_s(80.0)
    assert leo.angular_rate_deg_s(t80)[0] == pytest.approx(sky.eq1_angular_rate_deg_s(350e3, 80.0), rel=0.01)


def test_orbit_elevation_and_time_are_inverse():
    leo = sky.PolarLeo(altitude_m=550e3)
    for el in (10.0, 50.0, 89.0):
        assert leo.elevation_deg(leo.time_at_elevation_s(el))[0] == pytest.approx(el, abs=1e-9)
    assert np.allclose(
        np.linalg.norm(leo.position_enu_m([0, 100]) + [0, 0, leo.earth_radius_m], axis=1), leo.orbit_radius_m
    )


def test_sidereal_source_sets_in_the_west():
    az, el = sky.enu_to_azel_deg(sky.CelestialSource().direction_enu([3600.0]))
    assert 260 < az[0] < 280 and el[0] < 90


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: sky.PolarLeo(altitude_m=0.0), "altitude_m"),
        (lambda: sky.PolarLeo(altitude_m=-5.0), "altitude_m"),
        (lambda: sky.CelestialSource(el_deg=95.0), "el_deg"),
        (lambda: sky.CelestialSource(el_deg=float("nan")), "el_deg"),
        (lambda: sky.PolarLeo().time_at_elevation_s(-1.0), "el_deg"),
        (lambda: geo.ata42().index("9z"), "antenna: '9z'"),
        (lambda: geo.ata42().subset(["1a", "nope"]), "antenna: 'nope'"),
        (lambda: geo.Array(("a",), np.array([[0.0, np.inf, 0.0]]), np.array([1e-6])), "enu_m"),
        (lambda: geo.ata42().scaled(0.0), "factor"),
    ],
)
def test_bad_input_names_the_parameter(make, match):
    with pytest.raises(ValueError, match=match):
        make()

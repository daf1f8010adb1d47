"""WGS-84 conversions against published points, round trips and an independent iteration."""

from __future__ import annotations

import numpy as np
import pytest

from fprlog import geodesy as g

A, B = g.WGS84_A, g.WGS84_B
HEIGHTS = (-100.0, 0.0, 1000.0, 20000.0)

# Exact by construction: on the equator x = a + h, at the poles z = +-(b + h).
# columns: lat deg, lon deg, h m, x m, y m, z m
AXIS_POINTS = [
    (0.0, 0.0, h, A + h, 0.0, 0.0) for h in HEIGHTS
] + [
    (0.0, 90.0, h, 0.0, A + h, 0.0) for h in HEIGHTS
] + [
    (0.0, 180.0, h, -(A + h), 0.0, 0.0) for h in HEIGHTS
] + [
    (90.0, 0.0, h, 0.0, 0.0, B + h) for h in HEIGHTS
] + [
    (-90.0, 0.0, h, 0.0, 0.0, -(B + h)) for h in HEIGHTS
]

# IOGP/EPSG Guidance Note 7-2, method 9602 (geographic/geocentric) worked example, WGS 84:
# 53 deg 48' 33.820" N, 2 deg 07' 46.380" E, h = 73.00 m -> X, Y, Z published to 1 mm.
EPSG_9602 = (53 + 48 / 60 + 33.820 / 3600, 2 + 7 / 60 + 46.380 / 3600, 73.0,
             3771793.968, 140253.342, 5124304.349)
# Same guidance note, method 9836 (geocentric/topocentric) example B: origin 55 N, 5 E,
# h0 = 200 m; the EPSG 9602 point above has E = -189013.869, N = -128642.040, U = -4220.171 m.
EPSG_9836_ORIGIN = (55.0, 5.0, 200.0)
EPSG_9836_NED = (-128642.040, -189013.869, 4220.171)
# GeographicLib CartConvert(1) man page example (published to 1 cm):
# "33.3 44.4 6000" -> 3816209.60 3737108.55 3485109.57. (Its local-frame example,
# "-l 33 44 20" -> 37288.97 33374.29 5783.64, prints "up" 6.6 mm below what both pymap3d and
# the EPSG 9836 construction give, 5783.6466 m, so it is not used as a 1 mm reference.)
CARTCONVERT = (33.3, 44.4, 6000.0, 3816209.60, 3737108.55, 3485109.57)


@pytest.mark.parametrize("lat, lon, h, x, y, z", AXIS_POINTS)
def test_axis_points(lat, lon, h, x, y, z):
    got = g.geodetic2ecef(lat, lon, h)
    np.testing.assert_allclose(got, (x, y, z), rtol=0, atol=1e-3)  # m
    la, lo, hh = g.ecef2geodetic(x, y, z)
    assert abs(la - lat) < 1e-9  # deg
    assert abs(hh - h) < 1e-3  # m
    if abs(lat) < 90:
        assert abs((lo - lon + 180) % 360 - 180) < 1e-9  # deg


def test_epsg_9602_forward_and_inverse():
    lat, lon, h, *xyz = EPSG_9602
    np.testing.assert_allclose(g.geodetic2ecef(lat, lon, h), xyz, rtol=0, atol=1e-3)  # m
    la, lo, hh = g.ecef2geodetic(*xyz)
    # the published X, Y, Z are rounded to 1 mm, i.e. ~1e-8 deg; the angles to 0.001"
    assert abs(la - lat) < 3e-7 and abs(lo - lon) < 3e-7  # deg
    assert abs(hh - h) < 2e-3  # m


def test_epsg_9836_topocentric_as_ned():
    _, _, _, *xyz = EPSG_9602
    ned = g.ecef2ned(*xyz, *EPSG_9836_ORIGIN)
    np.testing.assert_allclose(ned, EPSG_9836_NED, rtol=0, atol=1e-3)  # m
    back = g.ned2ecef(*EPSG_9836_NED, *EPSG_9836_ORIGIN)
    np.testing.assert_allclose(back, xyz, rtol=0, atol=1e-3)  # m


def test_geographiclib_cartconvert_example():
    lat, lon, h, *xyz = CARTCONVERT
    # m: published to 1 cm, so the rounding allows 5 mm
    np.testing.assert_allclose(g.geodetic2ecef(lat, lon, h), xyz, rtol=0, atol=5e-3)


def _grid(seed: int = 7, n: int = 4000):
    rng = np.random.default_rng(seed)
    lat = np.concatenate([rng.uniform(-90, 90, n), [-90, -89.9999, 0, 89.9999, 90]])
    lon = np.concatenate([rng.uniform(-180, 180, n), [0, 10, -180, 179.9, 0]])
    h = np.concatenate([rng.uniform(-100, 20000, n), [-100, 20000, -100, 20000, 0]])
    return lat, lon, h


def test_round_trip_geodetic_ecef_geodetic():
    lat, lon, h = _grid()
    la, lo, hh = g.ecef2geodetic(*g.geodetic2ecef(lat, lon, h))
    assert np.max(np.abs(la - lat)) < 1e-9  # deg
    inner = np.abs(lat) < 89.99  # longitude is undefined at the poles
    dlon = (lo - lon + 180) % 360 - 180
    assert np.max(np.abs(dlon[inner])) < 1e-9  # deg
    assert np.max(np.abs(hh - h)) < 1e-3  # m


def _bowring_iteration(x, y, z, iterations: int = 8):
    """An independent inverse: Bowring's (1976) parametric-latitude iteration, converged."""
    e2 = g.WGS84_E2
    ep2 = e2 / (1 - e2)
    p = np.hypot(x, y)
    beta = np.arctan2(z, (1 - g.WGS84_F) * p)
    for _ in range(iterations):
        lat = np.arctan2(z + ep2 * B * np.sin(beta) ** 3, p - e2 * A * np.cos(beta) ** 3)
        beta = np.arctan2((1 - g.WGS84_F) * np.sin(lat), np.cos(lat))
    n = A / np.sqrt(1 - e2 * np.sin(lat) ** 2)
    h = p * np.cos(lat) + z * np.sin(lat) - A**2 / n
    return np.degrees(lat), np.degrees(np.arctan2(y, x)), h


def test_inverse_agrees_with_independent_iteration():
    lat, lon, h = _grid(seed=11, n=2000)
    x, y, z = g.geodetic2ecef(lat, lon, h)
    la, lo, hh = g.ecef2geodetic(x, y, z)
    lb, _, hb = _bowring_iteration(x, y, z)
    assert np.max(np.abs(la - lb)) < 1e-9  # deg
    assert np.max(np.abs(hh - hb)) < 1e-3  # m


def test_round_trip_ecef_ned_ecef():
    lat, lon, h = _grid(seed=3, n=1000)
    x, y, z = g.geodetic2ecef(lat, lon, h)
    ref = (47.397742, 8.545594, 488.0)  # PX4 SITL home, Zurich
    n, e, d = g.ecef2ned(x, y, z, *ref)
    back = np.array(g.ned2ecef(n, e, d, *ref))
    assert np.max(np.abs(back - np.array([x, y, z]))) < 1e-3  # m


@pytest.mark.parametrize("lat0, lon0, h0", [(0.0, 0.0, -100.0), (-33.9, 151.2, 20000.0),
                                            (47.397742, 8.545594, 488.0), (89.5, -45.0, 0.0)])
def test_round_trip_geodetic_ned_geodetic(lat0, lon0, h0):
    rng = np.random.default_rng(5)
    n, e = rng.uniform(-20000, 20000, (2, 500))
    d = rng.uniform(-20000, 100, 500)
    la, lo, hh = g.ned2geodetic(n, e, d, lat0, lon0, h0)
    nn, ee, dd = g.geodetic2ned(la, lo, hh, lat0, lon0, h0)
    np.testing.assert_allclose(np.array([nn, ee, dd]), np.array([n, e, d]), rtol=0,
                               atol=1e-3)  # m


def test_ned_axes_point_north_east_down():
    lat0, lon0, h0 = 45.0, 10.0, 100.0
    n, e, d = g.geodetic2ned(lat0, lon0, h0 + 50.0, lat0, lon0, h0)
    np.testing.assert_allclose([n, e, d], [0, 0, -50.0], atol=1e-6)  # m: straight up
    n, e, d = g.geodetic2ned(lat0 + 1e-3, lon0, h0, lat0, lon0, h0)
    assert n > 100 and abs(e) < 1e-6  # north of the reference: +n only
    n, e, d = g.geodetic2ned(lat0, lon0 + 1e-3, h0, lat0, lon0, h0)
    assert e > 70 and abs(n) < 1e-3  # east of the reference: +e (and a tiny curvature drop)


def test_vectorised_shapes_and_broadcasting():
    lat = np.zeros((3, 4)) + 10.0
    x, y, z = g.geodetic2ecef(lat, 20.0, 0.0)
    assert x.shape == (3, 4) and x.dtype == np.float64
    n, e, d = g.ecef2ned(x, y, z, 10.0, 20.0, 0.0)
    assert n.shape == (3, 4) and np.max(np.abs(np.array([n, e, d]))) < 1e-6
    assert np.ndim(g.normal_gravity(0.0)) == 0


# NIMA TR8350.2 table 3.3: normal gravity at the equator and at the poles (m/s^2).
@pytest.mark.parametrize("lat, gamma", [(0.0, 9.7803253359), (90.0, 9.8321849378),
                                        (-90.0, 9.8321849378)])
def test_normal_gravity_published_values(lat, gamma):
    assert abs(g.normal_gravity(lat, 0.0) - gamma) < 1e-9  # m/s^2


def test_normal_gravity_free_air_gradient_and_monotonicity():
    # Free-air gradient at the equator: -2 gamma_e / a (1 + f + m) = -3.0877e-6 s^-2
    # (TR8350.2 eq. 4-3 to first order; the textbook 0.3086 mGal/m).
    grad = (g.normal_gravity(0.0, 1.0) - g.normal_gravity(0.0, -1.0)) / 2.0
    assert abs(grad + 3.0877e-6) < 2e-9  # m/s^2 per m
    lat = np.linspace(0, 90, 91)
    assert np.all(np.diff(g.normal_gravity(lat, 0.0)) > 0)
    assert 9.74 < g.normal_gravity(45.0, 20000.0) < 9.75  # m/s^2, ~0.062 below sea level

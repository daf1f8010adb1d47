"""WGS-84 geodesy: geodetic <-> ECEF <-> local NED, and normal gravity.

Units, once for the whole module: latitudes and longitudes in **degrees**,
heights above the WGS-84 ellipsoid and every Cartesian coordinate in
**metres**, gravity in m/s^2. Every function is vectorised: it takes scalars
or numpy arrays (broadcast against each other) and returns float64 arrays of
the broadcast shape (0-d arrays for scalar input).

Frames: ECEF is the WGS-84 Earth-centred Earth-fixed frame (x through
latitude 0 / longitude 0, z through the north pole); NED is the local
North-East-Down frame tangent to the ellipsoid at a reference point
(lat0, lon0, h0), as the source study's ``pgps2ecef`` / ``pecef2ned`` /
``pgps2ned`` routines used (dissertation ch. 5.5).

The conversions wrap pymap3d (``pymap3d.geodetic2ecef`` etc.), evaluated for
this project before use: its ``ecef2geodetic`` (the closed form of You, 2000,
*J. Surveying Eng.* 126(4)) is vectorised with numpy and meets the project's
tests (published points to 1 mm, round trips to 1e-9 deg and 1 mm from -100 m
to 20 km, agreement with an independent Bowring iteration: tests/test_geodesy.py);
``benchmarks/bench_geodesy.py`` measures its accuracy and speed.

WGS-84 constants follow NIMA TR8350.2 (3rd ed., 2000), tables 3.1 and 3.3.
"""

from __future__ import annotations

import numpy as np
import pymap3d

__all__ = [
    "WGS84_A",
    "WGS84_F",
    "WGS84_B",
    "WGS84_E2",
    "geodetic2ecef",
    "ecef2geodetic",
    "ecef2ned",
    "ned2ecef",
    "geodetic2ned",
    "ned2geodetic",
    "normal_gravity",
    "WGS84_OMEGA_E",
    "earth_rate_ned",
    "ecef2ned_dcm",
    "tangent2local_dcm",
]

#: semi-major axis a (m), TR8350.2 table 3.1
WGS84_A = 6378137.0
#: flattening f (1), TR8350.2 table 3.1
WGS84_F = 1.0 / 298.257223563
#: semi-minor axis b = a (1 - f) (m)
WGS84_B = WGS84_A * (1.0 - WGS84_F)
#: first eccentricity squared e^2 = f (2 - f) (1)
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)

#: Earth's angular velocity omega (rad/s), TR8350.2 table 3.1
WGS84_OMEGA_E = 7.292115e-5

# TR8350.2 table 3.3: normal gravity at the equator and the poles (m/s^2),
# Somigliana's constant k = (b gamma_p) / (a gamma_e) - 1, and m = w^2 a^2 b / GM.
_GAMMA_E = 9.7803253359
_GAMMA_P = 9.8321849378
_SOMIGLIANA_K = 0.00193185265241
_M = 0.00344978650684

_ELL = pymap3d.Ellipsoid(WGS84_A, WGS84_B, "WGS-84")

Array = np.ndarray


def _f64(*values: object) -> list[Array]:
    return [np.asarray(v, dtype=np.float64) for v in values]


def _out(*values: object) -> tuple[Array, ...]:
    return tuple(np.asarray(v, dtype=np.float64) for v in values)


def geodetic2ecef(lat: object, lon: object, h: object) -> tuple[Array, Array, Array]:
    """Geodetic (deg, deg, m above the ellipsoid) -> ECEF x, y, z (m).

    Implements the standard closed form x = (N + h) cos(lat) cos(lon),
    y = (N + h) cos(lat) sin(lon), z = (N (1 - e^2) + h) sin(lat), with the prime
    vertical radius N = a / sqrt(1 - e^2 sin^2(lat)) (TR8350.2 eq. 4-14).
    """
    lat, lon, h = _f64(lat, lon, h)
    return _out(*pymap3d.geodetic2ecef(lat, lon, h, ell=_ELL, deg=True))


def ecef2geodetic(x: object, y: object, z: object) -> tuple[Array, Array, Array]:
    """ECEF x, y, z (m) -> geodetic latitude, longitude (deg) and ellipsoidal height (m).

    Closed form of You (2000), through pymap3d; exact to < 1e-13 deg, < 1e-8 m
    at aircraft heights.
    """
    x, y, z = _f64(x, y, z)
    return _out(*pymap3d.ecef2geodetic(x, y, z, ell=_ELL, deg=True))


def ecef2ned(x: object, y: object, z: object, lat0: object, lon0: object,
             h0: object) -> tuple[Array, Array, Array]:
    """ECEF point (m) -> north, east, down (m) about the reference (lat0 deg, lon0 deg, h0 m).

    The ECEF offset from the reference is rotated by
    R = [[-sin(lat0)cos(lon0), -sin(lat0)sin(lon0), cos(lat0)],
         [-sin(lon0), cos(lon0), 0],
         [-cos(lat0)cos(lon0), -cos(lat0)sin(lon0), -sin(lat0)]]
    (the study's ``pecef2ned``).
    """
    x, y, z, lat0, lon0, h0 = _f64(x, y, z, lat0, lon0, h0)
    return _out(*pymap3d.ecef2ned(x, y, z, lat0, lon0, h0, ell=_ELL, deg=True))


def ned2ecef(n: object, e: object, d: object, lat0: object, lon0: object,
             h0: object) -> tuple[Array, Array, Array]:
    """North, east, down (m) about (lat0 deg, lon0 deg, h0 m) -> ECEF x, y, z (m)."""
    n, e, d, lat0, lon0, h0 = _f64(n, e, d, lat0, lon0, h0)
    return _out(*pymap3d.ned2ecef(n, e, d, lat0, lon0, h0, ell=_ELL, deg=True))


def geodetic2ned(lat: object, lon: object, h: object, lat0: object, lon0: object,
                 h0: object) -> tuple[Array, Array, Array]:
    """Geodetic (deg, deg, m) -> north, east, down (m) about (lat0 deg, lon0 deg, h0 m).

    Via ECEF, as the study's ``pgps2ned``: no flat-earth approximation.
    """
    x, y, z = geodetic2ecef(lat, lon, h)
    return ecef2ned(x, y, z, lat0, lon0, h0)


def ned2geodetic(n: object, e: object, d: object, lat0: object, lon0: object,
                 h0: object) -> tuple[Array, Array, Array]:
    """North, east, down (m) about (lat0 deg, lon0 deg, h0 m) -> geodetic (deg, deg, m)."""
    x, y, z = ned2ecef(n, e, d, lat0, lon0, h0)
    return ecef2geodetic(x, y, z)


def normal_gravity(lat: object, h: object = 0.0) -> Array:
    """Magnitude of WGS-84 normal gravity (m/s^2) at latitude ``lat`` (deg), height ``h`` (m).

    Somigliana's closed formula on the ellipsoid (NIMA TR8350.2, eq. 4-1),

        gamma = gamma_e (1 + k sin^2 lat) / sqrt(1 - e^2 sin^2 lat),

    reduced to height h above the ellipsoid by the second-order series of
    TR8350.2 eq. 4-3,

        gamma_h = gamma [1 - 2/a (1 + f + m - 2 f sin^2 lat) h + 3 h^2 / a^2],

    with f, m and the constants gamma_e, k, e^2 of TR8350.2 tables 3.1 and 3.3.
    """
    lat, h = _f64(lat, h)
    s2 = np.sin(np.radians(lat)) ** 2
    gamma = _GAMMA_E * (1.0 + _SOMIGLIANA_K * s2) / np.sqrt(1.0 - WGS84_E2 * s2)
    scale = (1.0 - 2.0 / WGS84_A * (1.0 + WGS84_F + _M - 2.0 * WGS84_F * s2) * h
             + 3.0 * h**2 / WGS84_A**2)
    return np.asarray(gamma * scale, dtype=np.float64)


def earth_rate_ned(lat: float) -> Array:
    """The Earth's rotation in the local NED frame at geodetic latitude ``lat`` (deg).

    ``omega_ie^n = omega_e [cos(lat), 0, -sin(lat)]`` (rad/s), what a strapdown gyro at
    rest senses (Titterton & Weston 2004, eq. 3.36); 7.29e-5 rad/s in magnitude.
    """
    la = np.radians(float(lat))
    return np.array([WGS84_OMEGA_E * np.cos(la), 0.0, -WGS84_OMEGA_E * np.sin(la)])


def ecef2ned_dcm(lat: object, lon: object) -> Array:
    """The rotation from ECEF to the local NED frame at geodetic ``lat``, ``lon`` (deg):
    (..., 3, 3), ``v_ned = C v_ecef`` (Titterton & Weston 2004, eq. 3.25)."""
    la, lo = np.radians(np.asarray(lat, dtype=np.float64)), np.radians(np.asarray(lon, dtype=np.float64))
    sa, ca, so, co = np.sin(la), np.cos(la), np.sin(lo), np.cos(lo)
    z = np.zeros_like(sa)
    return np.stack([np.stack([-sa * co, -sa * so, ca], -1),
                     np.stack([-so, co, z], -1),
                     np.stack([-ca * co, -ca * so, -sa], -1)], -2)


def tangent2local_dcm(lat: object, lon: object, lat0: float, lon0: float) -> Array:
    """The rotation (..., 3, 3) from the NED frame tangent at (``lat0``, ``lon0``) (deg), in
    which fprlog's model navigates, to the local NED frame at (``lat``, ``lon``): ``v_local
    = C v_tangent``. 15 km away it tilts by 0.13 deg, and turns about down by the meridians'
    convergence, the longitude difference times sin(lat)."""
    return ecef2ned_dcm(lat, lon) @ np.swapaxes(ecef2ned_dcm(lat0, lon0), -1, -2)

"""WGS-84 ellipsoid and Cartesian -> geodetic conversion.

Constants: NIMA TR8350.2, "Department of Defense World Geodetic System 1984", 3rd ed.
(2000, amendment 2004), Table 3.1 (defining parameters) and Table 3.3 (derived).

The conversion is Bowring's (1976) parametric-latitude iteration followed by the height
formula h = p cos(lat) + z sin(lat) - a*sqrt(1 - e^2 sin^2(lat)), which is well conditioned at
every latitude including the poles (an error dlat in latitude moves h by only ~h e^2 dlat^2).

* ``geodetic_lat_height`` / ``geodetic_lat_lon_height`` run the iteration to convergence
  (2-3 passes reach machine precision from the surface to beyond 2000 km).
* ``geodetic_height_m`` (the right-hand sides' height for the atmosphere) takes ONE Bowring
  step from the reduced latitude of the geocentric direction, written without trigonometric
  calls (sin/cos from the tangents).  Bound, from 0 to 2000 km at every latitude: within
  4e-9 m of the converged height and of ERFA's gc2gd (a few ulp of |r|: the truncation error of
  one step is far below rounding there); tests/test_geodesy.py holds it.

The numba kernels (`geodetic_height_m`, `geodetic_lat_height`) take and return plain floats /
a float64 (3,) array so that they can be called from other @njit code.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from workbench.numerics.kernel_types import F8, RO1, kernel

# --- WGS-84 (NIMA TR8350.2, Table 3.1) ---
WGS84_A_M = 6378137.0  # semi-major axis a, m
WGS84_INV_F = 298.257223563  # reciprocal flattening 1/f
WGS84_GM_M3_S2 = 3.986004418e14  # geocentric gravitational constant GM (incl. atmosphere), m^3/s^2
WGS84_OMEGA_RAD_S = 7.292115e-5  # nominal mean angular velocity of the Earth, rad/s

# --- derived (TR8350.2, Table 3.3 relations) ---
WGS84_F = 1.0 / WGS84_INV_F  # flattening
WGS84_B_M = WGS84_A_M * (1.0 - WGS84_F)  # semi-minor axis b, m (6356752.3142 m)
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared e^2
WGS84_EP2 = WGS84_E2 / (1.0 - WGS84_E2)  # second eccentricity squared e'^2

# Iteration control: |d(beta)| below this is far under 1e-12 rad in latitude.
_MAX_ITER = 10
_TOL_RAD = 1e-15


@njit(cache=True)
def _lat_height(x, y, z):
    """Geodetic latitude (rad) and height (m) from Earth-fixed x, y, z (m)."""
    a = WGS84_A_M
    b = WGS84_B_M
    e2 = WGS84_E2
    ep2 = WGS84_EP2
    p = np.sqrt(x * x + y * y)
    # Bowring: start from the parametric (reduced) latitude of the geocentric direction.
    beta = np.arctan2(a * z, b * p)
    lat = 0.0
    for _ in range(_MAX_ITER):
        sb = np.sin(beta)
        cb = np.cos(beta)
        lat = np.arctan2(z + ep2 * b * sb * sb * sb, p - e2 * a * cb * cb * cb)
        beta_new = np.arctan2((1.0 - WGS84_F) * np.sin(lat), np.cos(lat))
        if abs(beta_new - beta) < _TOL_RAD:
            beta = beta_new
            break
        beta = beta_new
    # Recompute once with the converged beta so lat is consistent with it.
    sb = np.sin(beta)
    cb = np.cos(beta)
    lat = np.arctan2(z + ep2 * b * sb * sb * sb, p - e2 * a * cb * cb * cb)
    sl = np.sin(lat)
    cl = np.cos(lat)
    h = p * cl + z * sl - a * np.sqrt(1.0 - e2 * sl * sl)
    return lat, h


@njit(cache=True)
def geodetic_lat_height(r_G):
    """(geodetic latitude rad, height above WGS-84 m) of Earth-fixed position r_G (3,) in m."""
    return _lat_height(r_G[0], r_G[1], r_G[2])


@njit(cache=True)
def height_one_step_m(x, y, z):
    """Height above WGS-84, m, by one Bowring step (bound in the module docstring)."""
    a = WGS84_A_M
    b = WGS84_B_M
    p = np.sqrt(x * x + y * y)
    # reduced latitude beta0 of the geocentric direction: tan beta0 = a z / (b p)
    t = a * z
    u = b * p
    s = np.sqrt(t * t + u * u)
    sb = t / s
    cb = u / s
    # geodetic latitude after one step: tan lat = (z + e'^2 b sin^3 beta) / (p - e^2 a cos^3 beta)
    num = z + WGS84_EP2 * b * sb * sb * sb
    den = p - WGS84_E2 * a * cb * cb * cb
    k = np.sqrt(num * num + den * den)
    sl = num / k
    cl = den / k
    return p * cl + z * sl - a * np.sqrt(1.0 - WGS84_E2 * sl * sl)


@kernel(F8(RO1))
def geodetic_height_m(r_G):
    """Height above the WGS-84 ellipsoid, m, of Earth-fixed position r_G (3,) in m (one Bowring
    step: within 4e-9 m of the converged height from 0 to 2000 km)."""
    return height_one_step_m(r_G[0], r_G[1], r_G[2])


@njit(cache=True)
def _lat_height_many(xyz, lat_out, h_out):
    for i in range(xyz.shape[0]):
        lat, h = _lat_height(xyz[i, 0], xyz[i, 1], xyz[i, 2])
        lat_out[i] = lat
        h_out[i] = h


def geodetic_lat_lon_height(r_G_m):
    """Vectorised conversion of Earth-fixed positions, m, shape (3,) or (N, 3).

    Returns (lat_rad, lon_rad, h_m) as arrays of shape () or (N,); lon is east, in (-pi, pi].
    """
    xyz = np.ascontiguousarray(r_G_m, dtype=np.float64)
    if xyz.shape[-1] != 3 or xyz.ndim not in (1, 2):
        raise ValueError(f"r_G_m must have shape (3,) or (N, 3), got {xyz.shape}")
    flat = xyz.reshape(-1, 3)
    lat = np.empty(flat.shape[0])
    h = np.empty(flat.shape[0])
    _lat_height_many(flat, lat, h)
    lon = np.arctan2(flat[:, 1], flat[:, 0])
    if xyz.ndim == 1:
        return lat[0], lon[0], h[0]
    return lat, lon, h

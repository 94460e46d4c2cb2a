"""workbench.environment.geodesy against ERFA gc2gd (Fukushima's method) on WGS-84."""

import erfa
import numpy as np
import pytest

from workbench.environment import geodesy as gd


def _random_points(n, h_lo_m, h_hi_m, seed):
    rng = np.random.default_rng(seed)
    lat = np.arcsin(rng.uniform(-1.0, 1.0, n))
    lon = rng.uniform(-np.pi, np.pi, n)
    h = rng.uniform(h_lo_m, h_hi_m, n)
    # add the poles and the equator explicitly
    lat = np.concatenate([lat, [np.pi / 2, -np.pi / 2, 0.0, 1e-9, np.pi / 2 - 1e-9]])
    lon = np.concatenate([lon, [0.0, 1.0, 2.0, -3.0, 0.5]])
    h = np.concatenate([h, [400e3, 1500e3, 100e3, 2000e3, 360e3]])
    return erfa.gd2gc(1, lon, lat, h)


def test_constants_tr8350():
    assert gd.WGS84_A_M == 6378137.0
    assert gd.WGS84_INV_F == 298.257223563
    assert abs(gd.WGS84_B_M - 6356752.3142) < 1e-4  # TR8350.2 Table 3.3


# erfa.gc2gd's own latitude error grows with height (measured against the closed-form
# forward map erfa.gd2gc: 5e-13 rad at 1000 km, 1.4e-12 at 1500 km, 2.6e-12 at 2000 km), so the
# 1e-12 rad comparison with gc2gd is made up to 1000 km and the looser one above; the exact
# round trip through gd2gc checks the full 100..2000 km band at 1e-14 rad.
@pytest.mark.parametrize(
    "h_lo_m,h_hi_m,lat_tol_rad",
    [(100e3, 1000e3, 1e-12), (1000e3, 2000e3, 3e-12), (0.0, 100e3, 1e-12), (-5e3, 10e3, 1e-12)],
)
def test_against_erfa_gc2gd(h_lo_m, h_hi_m, lat_tol_rad):
    xyz = _random_points(2000, h_lo_m, h_hi_m, seed=int(h_hi_m))
    elong, phi, height = erfa.gc2gd(1, xyz)
    lat, lon, h = gd.geodetic_lat_lon_height(xyz)
    assert np.max(np.abs(h - height)) < 1e-4
    assert np.max(np.abs(lat - phi)) < lat_tol_rad
    assert np.max(np.abs(np.angle(np.exp(1j * (lon - elong))))) < 1e-12


def test_round_trip_gd2gc_100_to_2000_km():
    rng = np.random.default_rng(11)
    n = 5000
    lat0 = np.arcsin(rng.uniform(-1.0, 1.0, n))
    lon0 = rng.uniform(-np.pi, np.pi, n)
    h0 = rng.uniform(100e3, 2000e3, n)
    lat, lon, h = gd.geodetic_lat_lon_height(erfa.gd2gc(1, lon0, lat0, h0))
    assert np.max(np.abs(lat - lat0)) < 1e-14
    assert np.max(np.abs(h - h0)) < 1e-6  # 1 micrometre: float64 rounding of the xyz


def test_scalar_kernels_match_vector():
    xyz = _random_points(50, 100e3, 1000e3, seed=7)
    _, phi, height = erfa.gc2gd(1, xyz)
    for i in range(xyz.shape[0]):
        lat_i, h_i = gd.geodetic_lat_height(xyz[i])
        assert abs(h_i - height[i]) < 1e-4
        assert abs(lat_i - phi[i]) < 1e-12
        # the kernel's one Bowring step: within its bound of the converged height
        assert abs(gd.geodetic_height_m(xyz[i]) - h_i) <= 4e-9


def test_single_point_shape():
    lat, lon, h = gd.geodetic_lat_lon_height(np.array([gd.WGS84_A_M + 360e3, 0.0, 0.0]))
    assert np.ndim(h) == 0 and abs(h - 360e3) < 1e-6 and lat == 0.0 and lon == 0.0
    with pytest.raises(ValueError):
        gd.geodetic_lat_lon_height(np.zeros((4, 2)))


@pytest.mark.parametrize("h_lo_m,h_hi_m", [(0.0, 120e3), (120e3, 600e3), (600e3, 2000e3)])
def test_one_bowring_step_within_its_bound(h_lo_m, h_hi_m):
    """geodetic_height_m (one Bowring step) against the converged iteration and against the
    exact heights of ERFA's closed-form forward map gd2gc, at every latitude incl. the poles:
    within 4e-9 m, the module's stated bound (a few ulp of |r| ~ 7e6 m)."""
    rng = np.random.default_rng(int(h_hi_m) + 3)
    n = 4000
    lat0 = np.concatenate([np.arcsin(rng.uniform(-1.0, 1.0, n)), np.linspace(-np.pi / 2, np.pi / 2, 721)])
    lon0 = rng.uniform(-np.pi, np.pi, lat0.size)
    h0 = rng.uniform(h_lo_m, h_hi_m, lat0.size)
    xyz = erfa.gd2gc(1, lon0, lat0, h0)
    h1 = np.array([gd.geodetic_height_m(r) for r in xyz])
    _, _, hc = gd.geodetic_lat_lon_height(xyz)
    assert np.max(np.abs(h1 - hc)) <= 4e-9
    assert np.max(np.abs(h1 - h0)) <= 5e-9
    # a trigonometric-free step is still a geodetic height: 20 km off the ellipsoid's
    # geocentric radius at 45°, so a geocentric shortcut would fail this by kilometres
    r45 = erfa.gd2gc(1, 0.3, np.pi / 4, 400e3)
    assert abs(gd.geodetic_height_m(r45) - 400e3) <= 5e-9

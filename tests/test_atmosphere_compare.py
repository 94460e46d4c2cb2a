"""Three density variants along orbit I's first revolution (docs/model.md §12)."""
import numpy as np
import pytest

from workbench import atmosphere_compare as ac
from workbench.environment import atmosphere_gost as gost
from workbench.environment import atmosphere_msis as am
from workbench import spaceweather as sw
from workbench.environment.geodesy import geodetic_lat_lon_height
from workbench.environment.sun import sun_ra_dec
from workbench.environment.timescales import gast_rad, julian_date_split
from workbench.dynamics.trajectory import propagate


@pytest.fixture(scope="module")
def orbit_I():
    s = propagate("I", 5600.0, 60.0)
    return s, s.utc, ac.density_variants(s.r_G_m, s.utc)


def test_paper_variant_is_the_orbit_kernels_density(orbit_I):
    s, _, v = orbit_I
    np.testing.assert_allclose(v["gost_paper"], s.density_kg_m3(), rtol=1e-13)


def _expected_gost(s, F107, F81, Ap):
    """GOST density assembled from atmosphere_gost.factors, with the bulge angle computed here."""
    lat, lon, h_m = geodetic_lat_lon_height(s.r_G_m)
    j = gost.select_column(F81)
    phi1 = gost.column_table(j)[gost.OFF_PHI1]
    jd0, sec0 = julian_date_split(s.epoch_utc)
    rho = np.empty(len(s.t_s))
    for i, t in enumerate(s.t_s):
        ra, dec = sun_ra_dec(s.epoch_utc, t)
        beta = ra - gast_rad(jd0, sec0 + t) + phi1  # Greenwich longitude of the bulge apex
        apex = np.array([np.cos(dec) * np.cos(beta), np.cos(dec) * np.sin(beta), np.sin(dec)])
        cphi = s.r_G_m[i] @ apex / np.linalg.norm(s.r_G_m[i])
        f = gost.factors(h_m[i] * 1e-3, cphi, 46, F107, F81, Ap)  # 15 Feb 2004: d = 46
        rho[i] = f.rho_night_kg_m3 * f.K0 * (1 + f.K1 + f.K2 + f.K3 + f.K4)
    return rho


def test_observed_indices_lower_gost_by_the_formulas_factor(orbit_I):
    s, utc, v = orbit_I
    assert str(utc[-1].astype("datetime64[D]")) == "2004-02-15"  # one UTC day: one index set
    F81 = sw.gost_f81(sw.load_space_weather(), np.datetime64("2004-02-15"))
    assert gost.select_column(F81) == 2  # F0 = 125 sfu instead of the paper's 150
    # GOST's own inputs over 01:49–03:22 UT of 15 Feb: F10.7 at t − 1.7 d is 13 Feb's 107.8, the
    # daily mean Kp at t − 0.6 d is 14 Feb's KP_SUM 277 / 80 (SW-All.csv, read off the file);
    # factors() takes Ap, so the Ap whose table Kp that is (the inverse of the same table).
    expect = (_expected_gost(s, 107.8, F81, gost.ap_from_kp(277 / 80))
              / _expected_gost(s, 150.0, 150.0, 12.0))
    assert gost.kp_from_ap(gost.ap_from_kp(277 / 80)) == pytest.approx(277 / 80, rel=1e-14)
    ratio = v["gost_observed"] / v["gost_paper"]
    np.testing.assert_allclose(ratio, expect, rtol=1e-10)
    # A quieter Sun: about 0.6 of the paper's density all along the revolution.
    assert 0.5 < ratio.min() and ratio.max() < 0.75


def test_msis_variant_is_the_wrapper_along_the_orbit(orbit_I):
    s, utc, v = orbit_I
    np.testing.assert_array_equal(v["msis_observed"], am.density_at_positions(s.r_G_m, utc))
    # Two models, same observed Sun: same order of magnitude (NRLMSIS ~15 % lower here).
    r = v["msis_observed"].mean() / v["gost_observed"].mean()
    assert 0.6 < r < 1.1


def test_bad_input():
    r = np.array([[6.8e6, 0.0, 0.0]])
    t = np.array(["2004-02-15T12:00"], dtype="datetime64[ns]")
    with pytest.raises(ValueError, match="alt_km=.*outside the GOST"):
        ac.gost_density_along(r * 0.5, t, 150.0, 150.0, 12.0)
    with pytest.raises(ValueError, match="Ap=500.0 is outside"):
        ac.gost_density_along(r, t, 150.0, 150.0, 500.0)
    with pytest.raises(ValueError, match="F81=-3.0 must be"):
        ac.gost_density_along(r, t, 150.0, -3.0, 12.0)
    with pytest.raises(ValueError, match="utc must have shape"):
        ac.gost_density_along(r, t[:0], 150.0, 150.0, 12.0)

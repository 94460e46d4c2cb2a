"""NRLMSIS 2.1 through pymsis: its own reference values, the wrapper against direct calls, offline use."""
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from workbench.environment import atmosphere_msis as am
from workbench import spaceweather as sw
from workbench.environment.geodesy import WGS84_A_M, WGS84_E2

REF = Path(__file__).resolve().parent / "data" / "nrlmsis-2.1-reference.txt"


@pytest.fixture(autouse=True)
def no_network(monkeypatch):
    """Any download attempt by pymsis (or anything through urllib) fails the test."""
    import pymsis.utils

    def forbidden(*a, **k):
        raise AssertionError("network access attempted")

    monkeypatch.setattr(pymsis.utils, "download_f107_ap", forbidden)
    monkeypatch.setattr(urllib.request, "urlopen", forbidden)


def _reference_records():
    if not REF.is_file():
        pytest.fail(f"reference file missing: {REF}")
    rows = [ln.split() for ln in REF.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    head, data = rows[0], rows[1:]
    assert head[:9] == ["iyd", "sec", "alt", "glat", "glong", "stl", "f107a", "f107", "Ap"]
    return head, data


def _date(iyd: str, sec: str) -> np.datetime64:
    yy, doy = divmod(int(iyd), 1000)
    year = 2000 + yy if yy < 60 else 1900 + yy
    return (np.datetime64(f"{year}-01-01T00:00", "ns") + np.timedelta64(doy - 1, "D")
            + np.timedelta64(int(float(sec)), "s"))


def test_reference_records_of_nrlmsis_21():
    head, data = _reference_records()
    assert len(data) == 12
    i_rho = head.index("rho")
    t = np.array([_date(r[0], r[1]) for r in data])
    alt, lat, lon, f107a, f107, ap = (np.array([float(r[k]) for r in data]) for k in (2, 3, 4, 6, 7, 8))
    expect = np.array([float(r[i_rho]) for r in data]) * 1e3  # g/cm^3 -> kg/m^3
    rho = am.density(t, lat, lon, alt, F107=f107, F107A=f107a, Ap=ap)
    # The file prints 4 significant digits (pymsis' own regression tolerance is 2e-3).
    np.testing.assert_allclose(rho, expect, rtol=2e-3)


def test_pymsis_documented_single_point():
    # pymsis tests/test_msis.py fixture expected_output: 2010-01-01 12:00, 0 N 0 E, 200 km, 150/150/ap 3.
    rho = am.density("2010-01-01T12:00", 0.0, 0.0, 200.0, F107=150.0, F107A=150.0, Ap=3.0)
    assert rho == pytest.approx(2.466441e-10, rel=1e-5)


@pytest.fixture(scope="module")
def points():
    rng = np.random.default_rng(2004)
    n = 250
    # 2004-01-01 .. 2004-10-07: every day observed (CelesTrak fills 2004-10-13 by interpolation).
    t = (np.datetime64("2004-01-01T00:00", "ns")
         + (rng.uniform(0, 280, n) * 86400e9).astype("timedelta64[ns]"))
    return t, rng.uniform(-90, 90, n), rng.uniform(-180, 360, n), rng.uniform(100, 1000, n), rng


def test_wrapper_equals_direct_pymsis_explicit_indices(points):
    import pymsis
    t, lat, lon, alt, rng = points
    f107, f107a, ap = rng.uniform(65, 250, t.size), rng.uniform(65, 250, t.size), rng.uniform(0, 100, t.size)
    direct = pymsis.calculate(t, lon, lat, alt, f107, f107a, np.repeat(ap[:, None], 7, axis=1),
                              version=2.1)[:, pymsis.Variable.MASS_DENSITY]
    np.testing.assert_allclose(am.density(t, lat, lon, alt, f107, f107a, ap), direct, rtol=1e-12)


@pytest.mark.parametrize("storm_time", [False, True])
def test_wrapper_equals_direct_pymsis_observed_indices(points, storm_time):
    """pymsis' own look-up in the shipped file (no indices given) = the wrapper's observed indices."""
    import pymsis
    import pymsis.utils
    t, lat, lon, alt, _ = points
    am._pymsis()  # pymsis now reads the shipped SW-All.csv
    assert pymsis.utils._SPACE_WEATHER.path == sw.shipped_file()
    direct = pymsis.calculate(t, lon, lat, alt, version=2.1,
                              geomagnetic_activity=-1 if storm_time else 1)[:, 0]
    mine = am.density(t, lat, lon, alt, storm_time=storm_time)
    np.testing.assert_allclose(mine, direct, rtol=1e-12)


def test_storm_time_mode_uses_the_3hour_history():
    t = np.datetime64("2004-02-29T12:00")  # 3-hour ap 56 at 09-12 UT vs daily Ap 24
    daily, storm = (am.density(t, 0.0, 0.0, 400.0, storm_time=s) for s in (False, True))
    assert abs(storm / daily - 1) > 0.01


def test_orders_of_magnitude_in_february_2004():
    # Reference note (issue 12): 0 N 0 E, 12:00 UT: 400 km 3.0e-12 (15 Feb), 3.4e-12 (29 Feb); 350 km 7.5e-12.
    rho = am.density(["2004-02-15T12:00", "2004-02-29T12:00", "2004-02-15T12:00"], 0.0, 0.0,
                     [400.0, 400.0, 350.0])
    np.testing.assert_allclose(rho, [3.0e-12, 3.4e-12, 7.5e-12], rtol=0.03)
    # The paper's indices (150/150/12) give a denser atmosphere than February 2004's.
    paper = am.density("2004-02-15T12:00", 0.0, 0.0, 400.0, F107=150.0, F107A=150.0, Ap=12.0)
    assert paper > 1.5 * rho[0]


def _ecef(lat_deg, lon_deg, h_m):
    """Geodetic -> Earth-fixed on WGS-84 (closed form, independent of workbench.environment.geodesy)."""
    la, lo = np.radians(lat_deg), np.radians(lon_deg)
    n = WGS84_A_M / np.sqrt(1 - WGS84_E2 * np.sin(la) ** 2)
    return np.stack([(n + h_m) * np.cos(la) * np.cos(lo), (n + h_m) * np.cos(la) * np.sin(lo),
                     (n * (1 - WGS84_E2) + h_m) * np.sin(la)], axis=-1)


def test_density_at_positions_uses_geodetic_coordinates(points):
    t, lat, lon, alt, _ = points
    r = _ecef(lat, lon, alt * 1e3)
    np.testing.assert_allclose(am.density_at_positions(r, t, 150.0, 150.0, 12.0),
                               am.density(t, lat, lon, alt, 150.0, 150.0, 12.0), rtol=2e-5)  # float32 inputs
    with pytest.raises(ValueError, match=r"r_G_m must have shape \(N, 3\)"):
        am.density_at_positions(r[:, :2], t)
    with pytest.raises(ValueError, match="utc must have shape"):
        am.density_at_positions(r, t[:3])


@pytest.mark.parametrize("kw, text", [
    (dict(alt_km=1200.0), "alt_km=1200.0 is outside the NRLMSIS 2.1 range 0..1000"),
    (dict(alt_km=-5.0), "alt_km=-5.0"),
    (dict(lat_deg=95.0), "lat_deg=95.0"),
    (dict(lon_deg=np.nan), "lon_deg=nan must be finite"),
    (dict(F107=-1.0, F107A=150.0, Ap=12.0), "F107=-1.0 is outside"),
    (dict(F107=150.0, F107A=500.0, Ap=12.0), "F107A=500.0 is outside"),
    (dict(F107=150.0, F107A=150.0, Ap=401.0), "Ap=401.0 is outside"),
    (dict(F107=150.0), "give all of F107, F107A, Ap"),
    (dict(utc="2050-01-01T00:00"), "outside the space-weather file"),
    (dict(utc=12.0), "not a UTC instant"),
    # Radio burst: F10.7 observed 560.9 on 2003-11-04 is served as observed; NRLMSIS refuses it.
    (dict(utc="2003-11-05T12:00"), "F107=560.9 is outside the NRLMSIS 2.1 range"),
])
def test_bad_input(kw, text):
    args = dict(utc="2004-02-15T12:00", lat_deg=0.0, lon_deg=0.0, alt_km=400.0)
    args.update(kw)
    with pytest.raises(ValueError, match=text):
        am.density(**args)

"""Density along a trajectory under three atmosphere variants (docs/model.md §12):

(a) ``gost_paper``    -- GOST R 25645.166-2004 with the paper's constant indices F10.7 = F81 = 150, Ap = 12;
(b) ``gost_observed`` -- GOST with the observed indices of each UTC day (``spaceweather.gost_indices``);
(c) ``msis_observed`` -- NRLMSIS 2.1 with the observed indices (``spaceweather.msis_indices``).

Inputs are Earth-fixed (Greenwich) positions r_G (N, 3) in m and their UTC instants (N,); all
outputs in kg/m^3.  The GOST evaluation here uses, at each instant, the day of year of that instant
(GOST's d), the Sun of ``workbench.environment.sun`` and GAST as the sidereal time, exactly as the orbit
kernels do (docs/model.md §9), but indices and day of year may change from one point to the next.
"""
from __future__ import annotations

import numpy as np

from workbench.environment import atmosphere_gost as gost
from workbench.environment import atmosphere_msis as msis
from workbench.environment import spaceweather as sw
from workbench.environment.geodesy import geodetic_lat_lon_height
from workbench.environment.sun import sun_ra_dec_nb
from workbench.environment.timescales import JD_UNIX_EPOCH, gast_rad

PAPER_F107 = 150.0  # paper §1: F10.7 = F81 = 150, Ap = 12
PAPER_F81 = 150.0
PAPER_AP = 12.0
VARIANTS = ("gost_paper", "gost_observed", "msis_observed")


def _split(t: np.ndarray):
    """(JD of 0 h UTC of the day, seconds of the day, day of year) for datetime64[ns] instants."""
    day = t.astype("datetime64[D]")
    jd0 = JD_UNIX_EPOCH + day.astype(np.int64).astype(np.float64)
    sec = (t - day).astype("timedelta64[ns]").astype(np.int64) * 1e-9
    doy = (day - day.astype("datetime64[Y]")).astype(np.int64) + 1
    return jd0, sec, doy


def gost_density_along(r_G_m, utc, F107, F81, Ap=None, *, Kp=None) -> np.ndarray:
    """GOST density, kg/m^3, at positions r_G_m (N, 3) m and UTC instants (N,); indices scalars or
    (N,): the daily Kp itself (``Kp``, the observed path's KP_SUM/80) or Ap converted through the
    Kp-ap table (the paper's constant Ap = 12)."""
    if (Ap is None) == (Kp is None):
        raise ValueError("give exactly one of Ap and Kp")
    r = np.ascontiguousarray(r_G_m, dtype=np.float64)
    if r.ndim != 2 or r.shape[1] != 3:
        raise ValueError(f"r_G_m must have shape (N, 3), got {r.shape}")
    t = sw.as_utc(utc)
    n = r.shape[0]
    if t.shape != (n,):
        raise ValueError(f"utc must have shape ({n},) like r_G_m, got {t.shape}")
    f107, f81 = (np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)) for v in (F107, F81))
    _, _, h_m = geodetic_lat_lon_height(r)
    gost._check_alt(np.asarray(h_m) * 1e-3)
    for name, v in (("F107", f107), ("F81", f81)):
        if not np.all(np.isfinite(v) & (v > 0.0)):
            raise ValueError(f"{name}={v[~(np.isfinite(v) & (v > 0))][0]} must be a positive finite flux in sfu")
    if Kp is None:
        kp = np.broadcast_to(np.asarray(gost.kp_from_ap(Ap), dtype=np.float64), (n,))  # raises outside 0..400
    else:
        kp = np.broadcast_to(np.asarray(Kp, dtype=np.float64), (n,))
        if not np.all((kp >= 0) & (kp <= 9)):
            raise ValueError(f"Kp={kp[~((kp >= 0) & (kp <= 9))][0]} is outside the Kp scale 0..9")
    jd0, sec, doy = _split(t)
    out = np.empty(n)
    tables = {}
    for i in range(n):
        j = gost.select_column(f81[i])
        if j not in tables:
            tables[j] = gost.column_table(j)
        ra, dec = sun_ra_dec_nb(jd0[i], sec[i])
        out[i] = gost.density_at_position_nb(r[i], ra, dec, gast_rad(jd0[i], sec[i]), float(doy[i]),
                                             f107[i], f81[i], kp[i], gost.F0_LEVELS[j], tables[j])
    return out


def density_variants(r_G_m, utc, record: sw.SpaceWeatherRecord | None = None) -> dict:
    """{'gost_paper', 'gost_observed', 'msis_observed'}: density, kg/m^3, (N,) each, along r_G_m at utc."""
    t = sw.as_utc(utc)
    g = sw.gost_indices(t, record)
    return {
        "gost_paper": gost_density_along(r_G_m, t, PAPER_F107, PAPER_F81, PAPER_AP),
        "gost_observed": gost_density_along(r_G_m, t, g.F107, g.F81, Kp=g.Kp),
        "msis_observed": msis.density_at_positions(r_G_m, t, record=record),
    }


def density_at(r_G_m, utc, atmosphere="gost", space_weather="paper", indices=None) -> np.ndarray:
    """Density, kg/m^3, of ``atmosphere`` ("gost" | "nrlmsis2.1") at positions r_G_m (N, 3) m and
    UTC instants (N,), with the paper's constant ``indices`` (an object with F107, F81, Ap;
    NRLMSIS takes F81 as its 81-day mean) or the "observed" ones of each instant's day."""
    if space_weather not in ("paper", "observed"):
        raise ValueError(f"space_weather={space_weather!r} is not one of ('paper', 'observed')")
    t = sw.as_utc(utc)
    F107, F81, Ap = ((indices.F107, indices.F81, indices.Ap) if indices is not None
                     else (PAPER_F107, PAPER_F81, PAPER_AP))
    if atmosphere == "gost":
        if space_weather == "observed":
            g = sw.gost_indices(t)
            return gost_density_along(r_G_m, t, g.F107, g.F81, Kp=g.Kp)
        return gost_density_along(r_G_m, t, F107, F81, Ap)
    if atmosphere == "nrlmsis2.1":
        if space_weather == "observed":
            return msis.density_at_positions(r_G_m, t)
        return msis.density_at_positions(r_G_m, t, F107=F107, F107A=F81, Ap=Ap)
    raise ValueError(f"atmosphere={atmosphere!r} is not one of ('gost', 'nrlmsis2.1')")

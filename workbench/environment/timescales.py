"""Time scales: UTC epochs, the paper's Moscow decree time, Julian dates, GMST (IAU 1982).

The paper counts t from an ascending-node instant given in Moscow decree time (DMV);
in February DMV = UTC + 3 h.  The Greenwich frame is modelled as turning uniformly
with omega_E from that instant (docs/model.md §3), so the only sidereal time the model needs is
GMST at the epoch; numba kernels below let the right-hand sides evaluate it at any t.

UT1 is taken equal to UTC unless a UT1-UTC offset is given (the paper does not model it;
0.43 s turns the Greenwich frame by 6.5 arcsec, docs/model.md §8).
"""
from __future__ import annotations

import datetime as _dt
import math

import numba as nb
import numpy as np

SECONDS_PER_DAY = 86400.0
JD_J2000 = 2451545.0  # JD of 2000-01-01 12:00 (TT in the IAU definitions; UT1 here)
JD_UNIX_EPOCH = 2440587.5  # JD of 1970-01-01 00:00 UTC
DMV_OFFSET = _dt.timedelta(hours=3)  # Moscow decree time = UTC + 3 h (paper, §1)


# The epochs the models are meant for (every run's start and end must lie inside):
# Meeus' low-precision Sun (sun.py) counts time from 1900 January 0.5 and quotes its 0.01°
# for "the present" centuries; GMST IAU 1982 and the equation of the equinoxes here drop terms
# that grow as T² away from J2000; UT1 = UTC (no ΔT, no leap-second table) is good to about a
# second only in the era of UTC.  1900–2100 keeps all three within their stated accuracy, and
# far inside datetime64[ns] (1678–2262), which the utc columns and Rerun timelines use.
EPOCH_MIN_UTC = "1900-01-01T00:00:00Z"
EPOCH_MAX_UTC = "2100-01-01T00:00:00Z"
_EPOCH_MIN = _dt.datetime(1900, 1, 1)
_EPOCH_MAX = _dt.datetime(2100, 1, 1)


def parse_utc(epoch) -> _dt.datetime:
    """UTC epoch from an ISO string ('2004-02-15T01:49:26Z'), a datetime or numpy datetime64.

    Naive datetimes and strings without an offset are read as UTC.  Allowed range:
    EPOCH_MIN_UTC <= epoch <= EPOCH_MAX_UTC (1900–2100, the models' range of validity, see
    above); outside it a ValueError naming ``epoch``.
    """
    original = epoch
    if isinstance(epoch, np.datetime64):
        if np.isnat(epoch):
            raise ValueError(f"epoch={original!r} is not a date-time")
        epoch = str(epoch.astype("datetime64[us]"))
    if isinstance(epoch, str):
        text = epoch.strip().replace("Z", "+00:00").replace(" ", "T")
        try:
            epoch = _dt.datetime.fromisoformat(text)
        except ValueError:
            raise ValueError(f"epoch={original!r} is not an ISO 8601 date-time "
                             "(e.g. '2004-02-15T01:49:26Z')") from None
    if not isinstance(epoch, _dt.datetime):
        raise ValueError(f"epoch={original!r} must be an ISO string, datetime or datetime64")
    if epoch.tzinfo is not None:
        epoch = epoch.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    if not _EPOCH_MIN <= epoch <= _EPOCH_MAX:
        raise ValueError(f"epoch={original!r} is outside the models' range of validity "
                         f"{EPOCH_MIN_UTC} … {EPOCH_MAX_UTC} (Meeus' Sun, GMST IAU 1982, UT1 = UTC)")
    return epoch


def utc_from_moscow_decree(local) -> _dt.datetime:
    """UTC of an instant given in Moscow decree time (DMV = UTC + 3 h), as the paper gives its epochs."""
    return parse_utc(local) - DMV_OFFSET


def julian_date(epoch) -> float:
    """Julian date of a UTC epoch (UTC-based JD; one float, ~20 µs resolution in 2004)."""
    e = parse_utc(epoch)
    days = (e - _dt.datetime(1970, 1, 1)) / _dt.timedelta(days=1)
    return JD_UNIX_EPOCH + days


def julian_date_split(epoch) -> tuple[float, float]:
    """(JD of 0 h UTC of the date, seconds of the day): exact split for the kernels."""
    e = parse_utc(epoch)
    midnight = _dt.datetime(e.year, e.month, e.day)
    jd0 = JD_UNIX_EPOCH + (midnight - _dt.datetime(1970, 1, 1)).days
    return jd0, (e - midnight).total_seconds()


def day_of_year(epoch) -> int:
    """Ordinal day of the year, 1 January = 1 (the GOST convention used here)."""
    return parse_utc(epoch).timetuple().tm_yday


@nb.njit(cache=True)
def day_of_year_nb(year0, doy0, sec):
    """Day of the year (Jan 1 = 1, as a float) of the instant ``sec`` seconds after 0 h UTC of
    day ``doy0`` of the Gregorian year ``year0`` (sec >= 0); crosses year ends (leap years by
    the Gregorian rule).  The GOST semi-annual factor's d advances with it."""
    d = doy0 + math.floor(sec / SECONDS_PER_DAY)
    y = year0
    while True:
        iy = int(y)
        n = 366.0 if (iy % 4 == 0 and (iy % 100 != 0 or iy % 400 == 0)) else 365.0
        if d <= n:
            return d
        d -= n
        y += 1.0


def datetime64_ns(epoch) -> np.datetime64:
    """The epoch as numpy datetime64[ns] (for UTC columns and Rerun timestamps)."""
    return np.datetime64(parse_utc(epoch).isoformat(), "ns")


@nb.njit(cache=True)
def gmst82_rad(jd0_ut1, sec_ut1):
    """Greenwich mean sidereal time, IAU 1982 (Aoki et al. 1982), rad in [0, 2π).

    jd0_ut1: Julian date (UT1) of any reference instant, sec_ut1: seconds since it; the
    split keeps full precision.  GMST(s) = 24110.54841 + 8640184.812866 T + 0.093104 T²
    − 6.2e-6 T³ at 0 h UT1, plus the sidereal rate times UT1 of day; written here in the
    equivalent ERFA form (eraGmst82), valid at any instant.
    """
    d1 = jd0_ut1 - JD_J2000
    d2 = sec_ut1 / SECONDS_PER_DAY
    t = (d1 + d2) / 36525.0
    # fraction of a day, split as ERFA does to keep precision
    f = SECONDS_PER_DAY * (np.fmod(d1, 1.0) + np.fmod(d2, 1.0))
    a = 24110.54841 - SECONDS_PER_DAY / 2.0
    b = 8640184.812866
    c = 0.093104
    d = -6.2e-6
    gmst_s = a + (b + (c + d * t) * t) * t + f
    theta = (gmst_s * (2.0 * math.pi / SECONDS_PER_DAY)) % (2.0 * math.pi)
    return theta


@nb.njit(cache=True)
def equation_of_equinoxes_rad(jd0, sec):
    """Δψ cos ε, rad: GAST − GMST from the low-accuracy nutation of Meeus, "Astronomical
    Algorithms" (1991) ch. 21 (Δψ to 0.5 arcsec; terms in Ω, 2L, 2L′, 2Ω)."""
    t = ((jd0 - JD_J2000) + sec / SECONDS_PER_DAY) / 36525.0
    deg = math.pi / 180.0
    om = (125.04452 - 1934.136261 * t) * deg   # Moon's ascending node
    l_sun = (280.4665 + 36000.7698 * t) * deg
    l_moon = (218.3165 + 481267.8813 * t) * deg
    dpsi_arcsec = (-17.20 * math.sin(om) - 1.32 * math.sin(2.0 * l_sun)
                   - 0.23 * math.sin(2.0 * l_moon) + 0.21 * math.sin(2.0 * om))
    eps = (23.4392911 - 0.0130042 * t) * deg   # mean obliquity (IAU 1980), enough here
    return dpsi_arcsec * math.cos(eps) * (deg / 3600.0)


@nb.njit(cache=True)
def gast_rad(jd0_ut1, sec_ut1):
    """Greenwich apparent sidereal time, rad: GMST (IAU 1982) + equation of the equinoxes."""
    ee = equation_of_equinoxes_rad(jd0_ut1, sec_ut1)
    return (gmst82_rad(jd0_ut1, sec_ut1) + ee) % (2.0 * math.pi)


@nb.njit(cache=True)
def gast_many_rad(jd0_ut1, sec0_ut1, t_s):
    """``gast_rad(jd0_ut1, sec0_ut1 + t)`` for every t of the array t_s (the same numbers, without
    a Python call per instant: a 10-day run's H in true-of-date axes needs 91 000)."""
    out = np.empty(t_s.size)
    for i in range(t_s.size):
        out[i] = gast_rad(jd0_ut1, sec0_ut1 + t_s[i])
    return out


def gmst(epoch, t_s=0.0, ut1_minus_utc_s=0.0):
    """GMST (rad) at t_s seconds after a UTC epoch; t_s may be an array."""
    jd0, sec = julian_date_split(epoch)
    t = np.asarray(t_s, dtype=np.float64)
    out = np.vectorize(lambda x: gmst82_rad(jd0, sec + ut1_minus_utc_s + x))(t)
    return float(out) if out.ndim == 0 else out

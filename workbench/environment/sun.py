"""The Sun's direction: low-precision apparent solar coordinates after Meeus.

J. Meeus, "Astronomical Formulae for Calculators", ch. 18 "Solar coordinates" (the paper's
reference [8]): mean longitude, mean anomaly and equation of centre referred to 1900
January 0.5, apparent longitude corrected for nutation and aberration, apparent obliquity.
Quoted accuracy 0.01°.  The Julian date fed in is UTC-based: Meeus asks for ephemeris time,
64 s later in 2004, which moves the Sun by 2.6 arcsec (well inside the method's accuracy).

The Greenwich components follow by the rotation through the sidereal time (the frame turns
uniformly, no polar motion).  paperfix (the paper rotates with GMST; docs/model.md §3, §10): Meeus' α is referred to the true
equinox of date, and the orbits' Greenwich state vectors were built with apparent sidereal
time (docs/model.md §8), so the rotation uses GAST = GMST + Δψ cos ε; with GMST the Sun
would sit 10 arcsec off in the state vectors' frame (φ at orbit II: −4.7300° instead of −4.7278°).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from workbench.environment.timescales import SECONDS_PER_DAY, equation_of_equinoxes_rad, gast_rad, julian_date_split

JD_1900 = 2415020.0  # 1900 January 0.5, Meeus' origin for T
DEG = math.pi / 180.0


@nb.njit(cache=True)
def sun_ra_dec_nb(jd0, sec):
    """Apparent right ascension and declination of the Sun, rad, true equator and equinox of date,
    at jd0 (a Julian date ending in .5 or .0) + sec seconds.

    The split matters: a single float JD near 2.45e6 resolves only 40 µs, which makes the Sun
    jump by 1e-11 rad between nearby instants, noise that the attitude integrator would chase.
    """
    # The fast angles are reduced at jd0 and then advanced by the (small) part from sec: near
    # 37000° a float resolves only 1e-13 rad, enough to make the attitude integrator chase noise.
    t0 = (jd0 - JD_1900) / 36525.0
    dt = sec / SECONDS_PER_DAY / 36525.0
    t = t0 + dt
    l0 = ((279.69668 + 36000.76892 * t0 + 0.0003025 * t0 * t0) % 360.0
          + 36000.76892 * dt + 0.0003025 * dt * (2.0 * t0 + dt))            # mean longitude, deg
    m = ((358.47583 + 35999.04975 * t0 - 0.000150 * t0 * t0 - 0.0000033 * t0 * t0 * t0) % 360.0
         + 35999.04975 * dt - 0.000150 * dt * (2.0 * t0 + dt)
         - 0.0000033 * (t * t * t - t0 * t0 * t0)) * DEG                  # mean anomaly
    c = ((1.919460 - 0.004789 * t - 0.000014 * t * t) * math.sin(m)
         + (0.020094 - 0.000100 * t) * math.sin(2.0 * m)
         + 0.000293 * math.sin(3.0 * m))                              # equation of centre, deg
    omega = (259.18 - 1934.142 * t) * DEG                             # Moon's node, for nutation
    lam = (l0 + c - 0.00569 - 0.00479 * math.sin(omega)) * DEG        # apparent longitude
    eps = (23.452294 - 0.0130125 * t - 0.00000164 * t * t + 0.000000503 * t * t * t
           + 0.00256 * math.cos(omega)) * DEG                         # apparent obliquity
    ra = math.atan2(math.cos(eps) * math.sin(lam), math.cos(lam)) % (2.0 * math.pi)
    dec = math.asin(math.sin(eps) * math.sin(lam))
    return ra, dec


@nb.njit(cache=True)
def sun_unit_G_nb(jd0, sec, out):
    """Earth→Sun unit vector s in the Greenwich frame at jd0 (0 h UTC) + sec seconds."""
    ra, dec = sun_ra_dec_nb(jd0, sec)
    lon = ra - gast_rad(jd0, sec)  # Greenwich longitude of the Sun
    cd = math.cos(dec)
    out[0] = cd * math.cos(lon)
    out[1] = cd * math.sin(lon)
    out[2] = math.sin(dec)


@nb.njit(cache=True)
def sun_knots_nb(jd0, sec0, t0, dt, out):
    """Knots of the Sun table read by the attitude right-hand side: row k = [u (3), Δψ cos ε]
    at t = t0 + k dt after jd0 + sec0, u = the apparent Sun's unit vector in the true equator
    and equinox of date, Δψ cos ε = GAST − GMST (timescales.equation_of_equinoxes_rad)."""
    for k in range(out.shape[0]):
        sec = sec0 + t0 + k * dt
        ra, dec = sun_ra_dec_nb(jd0, sec)
        cd = math.cos(dec)
        out[k, 0] = cd * math.cos(ra)
        out[k, 1] = cd * math.sin(ra)
        out[k, 2] = math.sin(dec)
        out[k, 3] = equation_of_equinoxes_rad(jd0, sec)


def sun_unit_G(epoch, t_s=0.0):
    """s in Greenwich components, shape (3,) or (N, 3), at t_s seconds after a UTC epoch."""
    jd0, sec = julian_date_split(epoch)
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    s = np.empty((t.size, 3))
    for i, ti in enumerate(t):
        sun_unit_G_nb(jd0, sec + ti, s[i])
    return s[0] if np.ndim(t_s) == 0 else s


def sun_ra_dec(epoch, t_s=0.0):
    """(right ascension, declination) of the apparent Sun of date, rad."""
    jd0, sec = julian_date_split(epoch)
    return sun_ra_dec_nb(jd0, sec + float(t_s))

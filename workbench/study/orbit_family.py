"""The orbit family of a campaign (docs/model.md §13): orbit I's mean orbit at any epoch.

Orbits I and II are one ISS orbit two weeks apart (docs/model.md §8): their planes agree with the
J2 nodal regression.  For any epoch the family takes the same near-circular node state as
orbit I — the same radius r0 and inertial speed v0 at the node, the same inclination i — with
the right ascension of the ascending node regressed from orbit I's epoch at the secular J2 rate

    dΩ/dt = −(3/2) n J2 (R/a)² cos i / (1 − e²)²,   n = √(μ/a³),  e = 0

(e.g. Vallado, "Fundamentals of Astrodynamics and Applications", secular J2 nodal rate), and
the satellite placed at a chosen argument of latitude u at the epoch (default 0: the ascending
node, as for orbits I and II).  The Sun–orbit geometry (the angle φ, NASA's solar β angle) then
goes through its real cycle over the year: Ω − α turns by about −6.07°/day.

The mean semi-major axis a of the rate is the one of the paper's two node instants: 1 211 926 s
apart, 220 revolutions (docs/model.md §8), a mean nodal period of 5508.7545 s, and a from the J2
draconic-period relation u̇ = n [1 + (3/2) J2 (R/a)² (3 − 4 sin² i)] = 2π/P: a = 6745.10 km.
The osculating a of orbit I's node state (6751.7 km: the J2 short-period term at the equator)
would give a rate 0.34 % too slow, 0.24° in 14 days.

J2 = −√5 C̄20, μ and R from EGM96 (``geopotential.load_egm96``).

The states are built as the reconstruction of orbits I and II (docs/model.md §8, step 5):

    r_TOD = r0 (cos u ê_Ω + sin u ê_⊥),   v_TOD = v0 (−sin u ê_Ω + cos u ê_⊥),
    ê_Ω = (cos Ω, sin Ω, 0),   ê_⊥ = (−sin Ω cos i, cos Ω cos i, sin i),
    r_G = R3(θ) r_TOD,   v_G = R3(θ) (v_TOD − ω_E ẑ × r_TOD),   θ = GAST of the epoch,

with the workbench's GAST (``timescales.gast_rad``, UT1 = UTC).  Ω of orbit I is read back from
ORBIT_I's Greenwich state with the same GAST, so the family reproduces ORBIT_I exactly at its
epoch and any constant UT1 − UTC offset cancels.

What the family leaves out: the decay of the orbit between epochs (every member has orbit I's
radius; orbit II's node radius is 1.14 km lower), the J2 short-period terms of the state away
from the node (u ≠ 0 keeps r0, v0: a free eccentricity of up to ~1e-3), and the secular drift
of the argument of latitude (the epoch fixes where the satellite is).  Against the independent
reconstruction of orbit II, 14.03 days on, the analytic J2 regression is +0.031° in Ω (the
numerical J2–J6 propagation: −0.013°; docs/model.md §13), i.e. 3.7 km along the equator at the
node, and −0.024° in φ.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from workbench.dynamics import frames
from workbench.environment.geopotential import load_egm96
from workbench.dynamics.orbit import ORBIT_I, ORBIT_II, InitialState
from workbench.environment.sun import sun_unit_G
from workbench.environment.timescales import gast_rad, julian_date_split, parse_utc

DEG = math.pi / 180.0
DAY_S = 86400.0
N_REVS_I_II = 220  # ascending nodes from orbit I to orbit II (docs/model.md §8)


def _r3(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def gast(epoch) -> float:
    """GAST (rad) at a UTC epoch, UT1 = UTC (the workbench's convention, docs/model.md §3)."""
    jd0, sec = julian_date_split(epoch)
    return float(gast_rad(jd0, sec))


def elapsed_s(epoch, since) -> float:
    return (parse_utc(epoch) - parse_utc(since)).total_seconds()


def j2() -> float:
    """J2 = −√5 C̄20 of EGM96 (fully normalised C̄20 → unnormalised)."""
    return -math.sqrt(5.0) * float(load_egm96(2).C[2, 0])


def node_elements(state: InitialState):
    """(r0 m, v0 inertial m/s, i rad, Ω rad true of date) of a node state in Greenwich components."""
    r = np.array(state.r_G_m, float)
    v_abs = frames.absolute_velocity_G(r, np.array(state.v_G_m_s, float))
    h = np.cross(r, v_abs)
    inc = math.acos(h[2] / np.linalg.norm(h))
    node_G = np.cross([0.0, 0.0, 1.0], h)       # towards the ascending node
    lam = math.atan2(node_G[1], node_G[0])       # its Greenwich longitude
    raan = (lam + gast(state.epoch_utc)) % (2 * math.pi)
    return float(np.linalg.norm(r)), float(np.linalg.norm(v_abs)), inc, raan


def draconic_mean_a(period_s, inc_rad, mu, radius_m, J2):
    """Mean a (m) whose J2 draconic period is period_s: n [1 + 1.5 J2 (R/a)² (3 − 4 sin² i)] = 2π/P."""
    k = 1.5 * J2 * (3.0 - 4.0 * math.sin(inc_rad) ** 2)
    a = (mu / (2 * math.pi / period_s) ** 2) ** (1 / 3)
    for _ in range(50):
        a_new = (mu * (1 + k * (radius_m / a) ** 2) ** 2 / (2 * math.pi / period_s) ** 2) ** (1 / 3)
        if abs(a_new - a) < 1e-6:
            return a_new
        a = a_new
    return a


def j2_node_rate_rad_s(a_m, inc_rad, mu, radius_m, J2, e=0.0):
    """Secular nodal regression −1.5 n J2 (R/a)² cos i / (1 − e²)², rad/s."""
    n = math.sqrt(mu / a_m**3)
    return -1.5 * n * J2 * (radius_m / a_m) ** 2 * math.cos(inc_rad) / (1 - e * e) ** 2


@lru_cache(maxsize=1)
def mean_orbit():
    """Orbit I's mean orbit: dict of r0_m, v0_m_s, inc_rad, raan_I_rad, epoch_I, a_mean_m,
    node_period_s, raan_rate_rad_s (the numbers every family member shares)."""
    g = load_egm96(2)
    J2 = j2()
    r0, v0, inc, raan = node_elements(ORBIT_I)
    period = elapsed_s(ORBIT_II.epoch_utc, ORBIT_I.epoch_utc) / N_REVS_I_II
    a = draconic_mean_a(period, inc, g.mu_m3_s2, g.radius_m, J2)
    return {"r0_m": r0, "v0_m_s": v0, "inc_rad": inc, "raan_I_rad": raan,
            "epoch_I": ORBIT_I.epoch_utc, "a_mean_m": a, "node_period_s": period,
            "raan_rate_rad_s": j2_node_rate_rad_s(a, inc, g.mu_m3_s2, g.radius_m, J2), "J2": J2}


def raan_rad(epoch) -> float:
    """Ω (true of date) of the family's plane at a UTC epoch."""
    m = mean_orbit()
    return (m["raan_I_rad"] + m["raan_rate_rad_s"] * elapsed_s(epoch, m["epoch_I"])) % (2 * math.pi)


def _iso(epoch) -> str:
    e = parse_utc(epoch)
    if not (1950 <= e.year <= 2100):
        raise ValueError(f"epoch={epoch!r} must be within the years 1950..2100 "
                         "(the sidereal time and the Sun are fitted to that range)")
    return e.strftime("%Y-%m-%dT%H:%M:%S") + (f".{e.microsecond:06d}" if e.microsecond else "") + "Z"


def state_vectors(epoch, u_deg: float = 0.0):
    """(r_G m, v_G m/s Earth-relative) of the family member at a UTC epoch and argument of latitude."""
    if not (np.isfinite(u_deg) and -360.0 <= u_deg <= 360.0):
        raise ValueError(f"u_deg={u_deg} must be within -360..360 deg")
    iso = _iso(epoch)
    m = mean_orbit()
    Om, inc, u = raan_rad(iso), m["inc_rad"], u_deg * DEG
    e_om = np.array([math.cos(Om), math.sin(Om), 0.0])
    e_perp = np.array([-math.sin(Om) * math.cos(inc), math.cos(Om) * math.cos(inc), math.sin(inc)])
    r_tod = m["r0_m"] * (math.cos(u) * e_om + math.sin(u) * e_perp)
    v_tod = m["v0_m_s"] * (-math.sin(u) * e_om + math.cos(u) * e_perp)
    R = _r3(gast(iso))
    r_G = R @ r_tod
    v_G = R @ (v_tod - frames.OMEGA_E_RAD_S * np.cross([0.0, 0.0, 1.0], r_tod))
    return r_G, v_G


def phi_deg(epoch) -> float:
    """φ (the Sun–orbit-plane angle, NASA's β; inertial plane, Meeus Sun) of the family, deg."""
    r_G, v_G = state_vectors(epoch)
    return float(frames.sun_orbit_angle(sun_unit_G(_iso(epoch)), r_G, v_G)) / DEG


def family_state(epoch, u_deg: float = 0.0, name: str | None = None) -> InitialState:
    """The family member at a UTC epoch (ISO string or datetime), at argument of latitude u_deg."""
    iso = _iso(epoch)
    r_G, v_G = state_vectors(iso, u_deg)
    phi = phi_deg(iso)
    return InitialState(name or f"family {iso[:19]}Z u={u_deg:g}", iso,
                        tuple(float(x) for x in r_G), tuple(float(x) for x in v_G), round(phi, 4))


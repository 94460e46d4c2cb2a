"""The orbit family of a campaign (docs/model.md §13): the ISS orbit at any epoch of 2004.

Two families (``FAMILIES``):

* ``"station"`` (the default): the real station's mean height and node through 2004.  The anchors
  are orbits I and II (the paper's two node states, docs/model.md §8) and the five public NORAD
  element sets of the ISS in 2004 (``ISS_2004_ELEMENT_SETS``); between two anchors the mean height
  is interpolated linearly in time and the node regressed at the secular J2 rate of that height,
  with the small residual against the next anchor's node (≤ 0.9°, the rate's ≤ 0.2 % error over
  up to 90 days) spread linearly over the interval, so the family passes through every anchor's
  node.  Before the first and after the last anchor the height is held and the node regressed.
* ``"fixed"``: orbit I's mean orbit (367 km) all year, its node regressed at the J2 rate — the
  family before issue 18, described below.

Either family can be given another mean height (``height_km``, the campaign's ``--height-km``
axis): the node state of orbit I scaled to that height, on the family's plane.

Orbits I and II are one ISS orbit two weeks apart (docs/model.md §8): their planes agree with the
J2 nodal regression.  For any epoch the family takes the same near-circular node state as
orbit I — the same radius r0 and inertial speed v0 at the node, the same inclination i — with
the right ascension of the ascending node regressed from orbit I's epoch at the secular J2 rate

    dΩ/dt = −(3/2) n J2 (R/a)² cos i / (1 − e²)²,   n = √(μ/a³),  e = 0

(e.g. Vallado, "Fundamentals of Astrodynamics and Applications", secular J2 nodal rate), the
satellite at its ascending node at the epoch, or a phase u along the track after it
(``state_vectors``).  The Sun–orbit geometry (the angle φ, NASA's solar β angle) then
goes through its real cycle over the year: Ω − α turns by about −6.07°/day.

The mean semi-major axis a of the rate is the one of the paper's two node instants: 1 211 926 s
apart, 220 revolutions (docs/model.md §8), a mean nodal period of 5508.7545 s, and a from the J2
draconic-period relation u̇ = n [1 + (3/2) J2 (R/a)² (3 − 4 sin² i)] = 2π/P: a = 6745.10 km.
The osculating a of orbit I's node state (6751.7 km: the J2 short-period term at the equator)
would give a rate 0.34 % too slow, 0.24° in 14 days.

J2 = −√5 C̄20, μ and R from EGM96 (``geopotential.load_egm96``).

The node states are built as the reconstruction of orbits I and II (docs/model.md §8, step 5):

    r_TOD = r0 ê_Ω,   v_TOD = v0 ê_⊥,
    ê_Ω = (cos Ω, sin Ω, 0),   ê_⊥ = (−sin Ω cos i, cos Ω cos i, sin i),
    r_G = R3(θ) r_TOD,   v_G = R3(θ) (v_TOD − ω_E ẑ × r_TOD),   θ = GAST of the epoch,

with the workbench's GAST (``timescales.gast_rad``, UT1 = UTC).  Ω of orbit I is read back from
ORBIT_I's Greenwich state with the same GAST, so the family reproduces ORBIT_I exactly at its
epoch and any constant UT1 − UTC offset cancels.

What the fixed family leaves out: the decay of the orbit between epochs (every member has orbit
I's radius; orbit II's node radius is 1.14 km lower) and the secular drift of the argument of
latitude (the epoch fixes where the satellite is).  Against the independent
reconstruction of orbit II, 14.03 days on, the analytic J2 regression is +0.031° in Ω (the
numerical J2–J6 propagation: −0.013°; docs/model.md §13), i.e. 3.7 km along the equator at the
node, and −0.024° in φ.
"""
from __future__ import annotations

import datetime
import math
from functools import lru_cache

import numpy as np

from workbench.dynamics import frames, trajectory
from workbench.environment.geopotential import load_egm96
from workbench.dynamics.orbit import ORBIT_I, ORBIT_II, InitialState
from workbench.environment.sun import sun_unit_G
from workbench.environment.timescales import gast_rad, julian_date_split, parse_utc

DEG = math.pi / 180.0
DAY_S = 86400.0
N_REVS_I_II = 220  # ascending nodes from orbit I to orbit II (docs/model.md §8)
FAMILIES = ("station", "fixed")
EARTH_EQ_RADIUS_KM = 6378.137  # WGS-84: "mean height" = mean a − this (as in the element sets' table)
HEIGHT_RANGE_KM = (200.0, 1000.0)  # the --height-km axis: inside GOST's 120…1500 km with margin

# The five public NORAD two-line element sets of the ISS (catalogue 25544) in 2004, mean elements
# of SGP4 theory: epoch (YYDDD.dddddddd, UTC), inclination i (deg), node Ω (deg, TEME: true
# equator, mean equinox — 0.005° from the true equinox of date at most), eccentricity e, mean
# motion n (rev/day).  Public lines (e.g. as published in public code); the 5 Jan set is known by
# these elements only; the 23 Aug set's Ω = 341.7760 is the one consistent with a steady nodal
# regression between its neighbours (it also circulates as 344.7760).  tests/data/README.md.
ISS_2004_ELEMENT_SETS = (
    ("04005.51955591", 51.6297, 78.4979, 0.0006431, 15.66405360),
    ("04070.88065972", 51.6279, 106.4208, 0.0010791, 15.66622191),
    ("04160.42390752", 51.6329, 10.4117, 0.0005395, 15.68815833),
    ("04236.56031392", 51.6335, 341.7760, 0.0007976, 15.70406856),
    ("04366.01945963", 51.6400, 40.8325, 0.0003751, 15.72088056),
)
# SGP4's own constants (WGS-72, as SGP4 recovers its mean a from n; Hoots & Roehrich 1980,
# Vallado et al. 2006 "Revisiting Spacetrack Report #3")
_SGP4_MU_KM3_S2, _SGP4_RE_KM, _SGP4_J2 = 398600.8, 6378.135, 0.001082616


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


def tle_epoch_iso(yyddd: str) -> str:
    """A two-line element set's epoch field YYDDD.dddddddd (UTC; YY < 57 → 20YY) as ISO UTC."""
    yy, day = int(yyddd[:2]), float(yyddd[2:])
    year = 2000 + yy if yy < 57 else 1900 + yy
    t = datetime.datetime(year, 1, 1, tzinfo=datetime.timezone.utc) + datetime.timedelta(days=day - 1)
    return t.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def sgp4_mean_a_km(n_rev_day, inc_deg, e):
    """SGP4's recovery of its mean semi-major axis from the element set's mean motion (the
    un-Kozai step a0 = a1 (1 − δ1/3 − δ1² − 134/81 δ1³), a1 = (ke/n)^(2/3), δ1 = (3/4) J2
    (3 cos² i − 1)/(a1² (1 − e²)^(3/2)); Hoots & Roehrich 1980), km.  a0 − 6378.137 km is the
    element sets' "mean height" (the reference table: 368.9 … 352.7 km); it is also where SGP4's
    radius averages over a revolution (10 Mar 2004: 368.35 km against a0's 368.30)."""
    ke = 60.0 / math.sqrt(_SGP4_RE_KM**3 / _SGP4_MU_KM3_S2)   # (Earth radii)^1.5 / min
    n = n_rev_day * 2 * math.pi / 1440.0                        # rad / min
    a1 = (ke / n) ** (2 / 3)
    d1 = 0.75 * _SGP4_J2 * (3 * math.cos(inc_deg * DEG) ** 2 - 1) / ((1 - e * e) ** 1.5 * a1 * a1)
    return a1 * (1 - d1 / 3 - d1 * d1 - 134 / 81 * d1**3) * _SGP4_RE_KM


@lru_cache(maxsize=1)
def station_anchors():
    """The station family's anchors in time order: tuples (epoch ISO, mean a m, Ω rad, name) —
    orbits I and II (their node states: a from the 220-revolution period, orbit II's lower by its
    1.14 km lower node radius) and the five 2004 element sets (a from SGP4's mean motion)."""
    m = mean_orbit()
    r0_II, _, _, raan_II = node_elements(ORBIT_II)
    out = [(ORBIT_I.epoch_utc, m["a_mean_m"], m["raan_I_rad"], "orbit I"),
           (ORBIT_II.epoch_utc, m["a_mean_m"] - (m["r0_m"] - r0_II), raan_II, "orbit II")]
    for ep, inc, raan, e, n in ISS_2004_ELEMENT_SETS:
        out.append((tle_epoch_iso(ep), 1e3 * sgp4_mean_a_km(n, inc, e), raan * DEG, f"element set {ep}"))
    return tuple(sorted(out, key=lambda a: parse_utc(a[0])))


def _check_family(family, height_km):
    if family not in FAMILIES:
        raise ValueError(f"family={family!r} is not one of {FAMILIES}")
    if height_km is not None:
        lo, hi = HEIGHT_RANGE_KM
        if not (isinstance(height_km, (int, float)) and np.isfinite(height_km) and lo <= height_km <= hi):
            raise ValueError(f"height_km={height_km!r} must be within {lo:g}..{hi:g} km (mean height)")


def _rate(a_m):
    m = mean_orbit()
    g = load_egm96(2)
    return j2_node_rate_rad_s(a_m, m["inc_rad"], g.mu_m3_s2, g.radius_m, m["J2"])


def _regressed(raan0, a0_m, a1_m, dt_s):
    """Ω after dt_s at the J2 rate of a mean a going linearly from a0_m to a1_m (5-point Gauss)."""
    x = np.array([-0.9061798459, -0.5384693101, 0.0, 0.5384693101, 0.9061798459])
    w = np.array([0.2369268851, 0.4786286705, 0.5688888889, 0.4786286705, 0.2369268851])
    a = a0_m + (a1_m - a0_m) * 0.5 * (1 + x)
    return raan0 + dt_s * 0.5 * float(np.sum(w * np.array([_rate(v) for v in a])))


def mean_elements(epoch, family: str = "station", height_km=None):
    """(mean a m, Ω rad true of date) of the family's plane and height at a UTC epoch."""
    _check_family(family, height_km)
    m = mean_orbit()
    if family == "fixed":
        a = m["a_mean_m"] if height_km is None else 1e3 * (EARTH_EQ_RADIUS_KM + height_km)
        raan = m["raan_I_rad"] + _rate(a) * elapsed_s(epoch, m["epoch_I"])
        return a, raan % (2 * math.pi)
    anchors = station_anchors()
    t = parse_utc(epoch)
    times = [parse_utc(x[0]) for x in anchors]
    if t <= times[0] or t >= times[-1]:
        ep, a, raan, _ = anchors[0] if t <= times[0] else anchors[-1]
        raan = raan + _rate(a) * elapsed_s(epoch, ep)
    else:
        k = max(i for i, tk in enumerate(times) if tk <= t)
        (e0, a0, r0, _), (e1, a1, r1, _) = anchors[k], anchors[k + 1]
        span = elapsed_s(e1, e0)
        frac = elapsed_s(epoch, e0) / span
        a = a0 + frac * (a1 - a0)
        resid = (r1 - _regressed(r0, a0, a1, span) + math.pi) % (2 * math.pi) - math.pi
        raan = _regressed(r0, a0, a, frac * span) + frac * resid
    if height_km is not None:
        a = 1e3 * (EARTH_EQ_RADIUS_KM + height_km)
    return a, raan % (2 * math.pi)


def raan_rad(epoch, family: str = "station", height_km=None) -> float:
    """Ω (true of date) of the family's plane at a UTC epoch."""
    return mean_elements(epoch, family, height_km)[1]


def mean_height_km(epoch, family: str = "station", height_km=None) -> float:
    """The family's mean height (mean a − 6378.137 km) at a UTC epoch."""
    return mean_elements(epoch, family, height_km)[0] / 1e3 - EARTH_EQ_RADIUS_KM


def _iso(epoch) -> str:
    e = parse_utc(epoch)
    if not (1950 <= e.year <= 2100):
        raise ValueError(f"epoch={epoch!r} must be within the years 1950..2100 "
                         "(the sidereal time and the Sun are fitted to that range)")
    return e.strftime("%Y-%m-%dT%H:%M:%S") + (f".{e.microsecond:06d}" if e.microsecond else "") + "Z"


def node_state(epoch, family: str = "station", height_km=None):
    """(r_G m, v_G m/s Earth-relative) of the family member at its ascending node at a UTC epoch.

    Orbit I's node state (§8) scaled to the member's mean a — r by k = a/a_I, the inertial speed
    by 1/√k (so the orbit keeps its shape) — on the member's plane: the family *is* orbit I at
    its epoch, and orbit II within its 1 mm/s of speed at orbit II's."""
    iso = _iso(epoch)
    m = mean_orbit()
    a, Om = mean_elements(iso, family, height_km)
    k = a / m["a_mean_m"]
    inc = m["inc_rad"]
    e_perp = np.array([-math.sin(Om) * math.cos(inc), math.cos(Om) * math.cos(inc), math.sin(inc)])
    r_tod = m["r0_m"] * k * np.array([math.cos(Om), math.sin(Om), 0.0])
    v_tod = m["v0_m_s"] / math.sqrt(k) * e_perp
    R = _r3(gast(iso))
    r_G = R @ r_tod
    v_G = R @ (v_tod - frames.OMEGA_E_RAD_S * np.cross([0.0, 0.0, 1.0], r_tod))
    return r_G, v_G


def node_period_s(epoch, family: str = "station", height_km=None) -> float:
    """The J2 draconic period of the member's mean a (the inverse of ``draconic_mean_a``), s."""
    m = mean_orbit()
    g = load_egm96(2)
    a = mean_elements(epoch, family, height_km)[0]
    k = 1.5 * m["J2"] * (3.0 - 4.0 * math.sin(m["inc_rad"]) ** 2)
    return 2 * math.pi / (math.sqrt(g.mu_m3_s2 / a**3) * (1 + k * (g.radius_m / a) ** 2))


def state_vectors(epoch, u_deg: float = 0.0, family: str = "station", height_km=None):
    """(r_G m, v_G m/s Earth-relative) of the family member at a UTC epoch, ``u_deg`` along the
    track after its ascending node.

    u is an along-track phase (issue 18.4): the member passes its node Δt = (u mod 360)/360 × its
    draconic period *before* the epoch and is propagated (``trajectory.propagate``, the runs'
    force model: EGM96 16×16, GOST drag at the paper's indices) to the epoch.  So every u flies
    the same orbit — the same mean radius, the same plane and φ — only its phase at the epoch
    differs.  (Placing orbit I's node radius and speed at argument of latitude u instead, as
    before, made another orbit: +12 km in mean radius at u = 90°.)"""
    if not (isinstance(u_deg, (int, float)) and np.isfinite(u_deg) and -360.0 <= u_deg <= 360.0):
        raise ValueError(f"u_deg={u_deg} must be within -360..360 deg")
    iso = _iso(epoch)
    frac = (float(u_deg) % 360.0) / 360.0
    if frac == 0.0:
        return node_state(iso, family, height_km)
    dt_s = frac * node_period_s(iso, family, height_km)
    t_node = parse_utc(iso) - datetime.timedelta(seconds=dt_s)
    node_iso = t_node.strftime("%Y-%m-%dT%H:%M:%S.%fZ")
    r, v = node_state(node_iso, family, height_km)
    start = InitialState("node", node_iso, tuple(float(x) for x in r), tuple(float(x) for x in v), 0.0)
    sol = trajectory.propagate(start, dt_s, t_out=np.array([0.0, dt_s]))
    return sol.r_G_m[-1].copy(), sol.v_G_m_s[-1].copy()


def phi_deg(epoch, family: str = "station", height_km=None) -> float:
    """φ (the Sun–orbit-plane angle, NASA's β; inertial plane, Meeus Sun) of the family, deg."""
    r_G, v_G = node_state(epoch, family, height_km)
    return float(frames.sun_orbit_angle(sun_unit_G(_iso(epoch)), r_G, v_G)) / DEG


def family_state(epoch, u_deg: float = 0.0, name: str | None = None, family: str = "station",
                 height_km=None) -> InitialState:
    """The family member at a UTC epoch (ISO string or datetime), u_deg along the track after its
    node (``state_vectors``); ``family`` and ``height_km`` as in ``mean_elements``."""
    iso = _iso(epoch)
    _check_family(family, height_km)
    r_G, v_G = state_vectors(iso, u_deg, family, height_km)
    phi = phi_deg(iso, family, height_km)
    h = mean_height_km(iso, family, height_km)
    return InitialState(name or f"{family} {iso[:19]}Z h={h:.2f} km u={u_deg:g}", iso,
                        tuple(float(x) for x in r_G), tuple(float(x) for x in v_G), round(phi, 4))

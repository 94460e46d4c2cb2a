"""Propagation of the centre of mass: the orbit equations of ``orbit.py`` through DOP853.

``propagate(...)`` returns an ``OrbitSolution``: the states at the requested output times
and the continuous (dense) solution for any other instant, plus derived quantities
(altitude, φ, ascending nodes, density along the orbit).
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np

from workbench.environment import atmosphere_gost as gost
from workbench.environment import density_table
from workbench.dynamics import integrator
from workbench.dynamics.frames import OMEGA_E_RAD_S, sun_orbit_angle
from workbench.environment.geodesy import geodetic_height_m
from workbench.environment.geopotential import GravityModel, gravity_tables, load_egm96
from workbench.dynamics.orbit import ORBITS, InitialState
from workbench.dynamics import orbit as _orb
from workbench.numerics.kernel_types import make, replaced
from workbench.environment.sun import sun_ra_dec_nb, sun_unit_G
from workbench.environment.timescales import (SECONDS_PER_DAY, datetime64_ns, day_of_year, day_of_year_nb, gast_rad,
                         julian_date_split, parse_utc)

# Satellite of the paper (§1): 2RL/m, the orbital-mode S_v/m (flow along x3), m²/kg.
# The attitude layer passes its own mode-averaged value; this is only the orbit-only default.
C0_DEFAULT_M2_KG = 2 * 1.05 * 7.3 / 7800.0

ORBIT_RTOL = 1e-12
ORBIT_ATOL = (1e-6, 1e-6, 1e-6, 1e-9, 1e-9, 1e-9)  # m, m/s: far below the 1 mm target


GOST_MIN_KM, GOST_MAX_KM = 120.0, 1500.0  # GOST R 25645.166-2004: the density model's height range


def height_range_message(initial, lo_km, hi_km, remedy):
    """Why an initial state's orbit leaves the atmosphere model's range (for ValueError)."""
    what = (f"its perigee is at most {lo_km:.0f} km high, below" if lo_km < GOST_MIN_KM
            else f"its apogee is at least {hi_km:.0f} km high, above")
    return (f"orbit {initial.name}: initial state r_G_m={initial.r_G_m}, v_G_m_s={initial.v_G_m_s}: "
            f"{what} the GOST atmosphere model's range {GOST_MIN_KM:.0f}…{GOST_MAX_KM:.0f} km "
            f"(two-body perigee and apogee); allowed: an orbit within that range ({remedy})")


class ReentryError(RuntimeError):
    """The orbit left the atmosphere model's domain (below 120 km); ``partial`` holds what was computed."""

    def __init__(self, message, partial):
        super().__init__(message)
        self.partial = partial


@dataclass(frozen=True)
class AtmosphereIndices:
    """Constant solar and geomagnetic indices of the GOST model (paper §1: 150, 150, 12)."""

    F107: float = 150.0
    F81: float = 150.0
    Ap: float = 12.0

    def __post_init__(self):
        for name in ("F107", "F81", "Ap"):
            v = getattr(self, name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
                raise TypeError(f"indices.{name}={v!r} must be a real number, not {type(v).__name__}")
        for name in ("F107", "F81"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0 < v <= 400):
                raise ValueError(f"{name}={v} is outside the allowed range 0 < {name} <= 400 sfu")
        if not (0 <= self.Ap <= 400):
            raise ValueError(f"Ap={self.Ap} is outside the allowed range 0..400")


@dataclass(frozen=True, eq=False)
class OrbitSolution:
    epoch_utc: str
    t_s: np.ndarray          # output times since the epoch
    r_G_m: np.ndarray        # (N, 3)
    v_G_m_s: np.ndarray      # (N, 3), Earth-relative
    dense: integrator.DenseSolution
    gravity: GravityModel
    params: np.record = field(repr=False)  # the kernel's parameters (orbit.ORBIT_PARAMS)
    gost_table: np.ndarray = field(repr=False)
    nfev: int = 0
    rho_table: np.ndarray | None = field(default=None, repr=False)  # density_table rows, if tabulated

    def state(self, t_s):
        """(r_G, v_G) at any t in the run's span, from the dense output."""
        y = self.dense(t_s)
        return y[..., :3], y[..., 3:]

    @property
    def utc(self) -> np.ndarray:
        return datetime64_ns(self.epoch_utc) + np.round(self.t_s * 1e9).astype("timedelta64[ns]")

    def altitude_km(self) -> np.ndarray:
        return np.array([geodetic_height_m(r) for r in self.r_G_m]) * 1e-3

    def sun_G(self) -> np.ndarray:
        return sun_unit_G(self.epoch_utc, self.t_s)

    def phi_rad(self) -> np.ndarray:
        """Sun–orbit-plane angle φ at the output times (inertial orbit plane)."""
        return sun_orbit_angle(self.sun_G(), self.r_G_m, self.v_G_m_s, self.params.omega_E_rad_s)

    def density_kg_m3(self) -> np.ndarray:
        """The density the drag used at the output times, kg/m³."""
        if self.rho_table is not None:
            return density_table.evaluate(self.rho_table, self.t_s)
        p = self.params
        jd0, sec0 = p.jd0, p.sec0_s
        out = np.empty(len(self.t_s))
        for i, (t, r) in enumerate(zip(self.t_s, self.r_G_m)):
            ra, dec = sun_ra_dec_nb(jd0, sec0 + t)
            doy = day_of_year_nb(p.year, p.doy, sec0 + t)
            out[i] = gost.density_at_position_nb(r, ra, dec, gast_rad(jd0, sec0 + t), doy,
                                                 p.F107, p.F81, p.Kp, p.F0, self.gost_table)
        return out

    def ascending_nodes_s(self) -> np.ndarray:
        """Times of the ascending nodes (z_G = 0, dz/dt > 0), refined on the dense output."""
        from scipy.optimize import brentq   # here: a run needs no root finder, and it loads slowly
        steps = self.dense.step_times
        z = self.dense(steps)[:, 2]
        idx = np.nonzero((z[:-1] < 0) & (z[1:] >= 0))[0]
        f = lambda t: float(self.dense(t)[2])
        return np.array([brentq(f, steps[i], steps[i + 1], xtol=1e-9) for i in idx])


def _kernel_params(epoch_utc, gravity, c0, indices, drag, omega_E):
    jd0, sec0 = julian_date_split(epoch_utc)
    col = gost.select_column(indices.F81)
    table = gost.column_table(col)
    p = make(_orb.ORBIT_PARAMS, mu_m3_s2=gravity.mu_m3_s2, radius_m=gravity.radius_m,
             n_max=gravity.n_max, omega_E_rad_s=omega_E, c0_m2_kg=c0, jd0=jd0, sec0_s=sec0,
             doy=day_of_year(epoch_utc), F107=indices.F107, F81=indices.F81,
             Kp=gost.kp_from_ap(indices.Ap), F0=table[gost.OFF_F0], drag_on=bool(drag),
             year=parse_utc(epoch_utc).year, rho_table_on=0.0)
    return p, table


def day_segments(p, duration_s):
    """[(t_b, p_b), ...] for ``integrator.solve``: at each 0 h UTC inside the run (t_b s after
    the epoch) GOST's day of the year d (p.doy; p: the orbit's or the attitude's parameters)
    steps to the new day's number (Jan 1 = 1, year ends handled).  d is an integer in GOST R
    25645.166-2004, so the density jumps there; restarting the integration at the jump keeps
    every step smooth."""
    sec0 = p.sec0_s
    out = []
    k = 1
    while k * SECONDS_PER_DAY - sec0 < duration_s:
        t_b = k * SECONDS_PER_DAY - sec0
        if t_b > 0.0:
            out.append((t_b, replaced(p, doy=day_of_year_nb(p.year, p.doy, k * SECONDS_PER_DAY))))
        k += 1
    return out


def propagate(initial="I", duration_s=2 * 86400.0, step_s=10.0, *, t_out=None, n_max=16,
              c0_m2_kg=C0_DEFAULT_M2_KG, indices=AtmosphereIndices(), drag=True,
              rtol=None, atol=ORBIT_ATOL, omega_E=OMEGA_E_RAD_S, progress=None,
              rho_table=None) -> OrbitSolution:
    """Propagate orbit 'I', 'II' or an ``InitialState`` over ``duration_s`` seconds.

    Output every ``step_s`` seconds from t = 0 (or at the given ``t_out``); the dense output
    covers the whole span.  Raises ``ReentryError`` (with the partial solution) if the orbit
    falls below the GOST model's 120 km.  ``progress(t_done_s, duration_s)``: see
    ``integrator.solve``.  ``rho_table``: the drag's density as a function of time
    (``density_table`` rows, e.g. from ``density_table_along``) instead of GOST with ``indices``.
    """
    rtol = ORBIT_RTOL if rtol is None else rtol
    if isinstance(initial, str):
        if initial not in ORBITS:
            raise ValueError(f"orbit={initial!r} is not one of {sorted(ORBITS)}")
        initial = ORBITS[initial]
    if not isinstance(initial, InitialState):
        raise ValueError(f"initial={initial!r} must be 'I', 'II' or an InitialState")
    if drag:
        lo_km, hi_km = initial.height_range_km()
        if lo_km < GOST_MIN_KM or hi_km > GOST_MAX_KM:
            raise ValueError(height_range_message(initial, lo_km, hi_km, "or propagate with drag=False"))
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s={duration_s} must be > 0")
    if t_out is None:
        if not (0 < step_s <= duration_s):
            raise ValueError(f"step_s={step_s} must satisfy 0 < step_s <= duration_s={duration_s}")
        n = int(np.floor(duration_s / step_s + 1e-9))
        t_out = np.arange(n + 1) * float(step_s)
        if t_out[-1] < duration_s:
            t_out = np.append(t_out, duration_s)
    t_out = np.asarray(t_out, dtype=np.float64)
    if not (c0_m2_kg >= 0 and np.isfinite(c0_m2_kg)):
        raise ValueError(f"c0_m2_kg={c0_m2_kg} must be >= 0")
    parse_utc(initial.epoch_utc)
    gravity = load_egm96(n_max)
    p, table = _kernel_params(initial.epoch_utc, gravity, c0_m2_kg, indices, drag, omega_E)
    y0 = np.concatenate([initial.r_G_m, initial.v_G_m_s])
    a3 = table[None, :]
    if rho_table is not None:
        p = replaced(p, rho_table_on=1.0)
        a3 = np.ascontiguousarray(rho_table, dtype=np.float64)
    segments = day_segments(p, duration_s) if drag else ()
    status, t_reached, y, n_out, dense, nfev = integrator.solve(
        y0, t_out, p, (gravity_tables(gravity), gravity.S, a3),
        t_end=duration_s, rtol=rtol, atol=np.asarray(atol), segments=segments, progress=progress)
    sol = OrbitSolution(initial.epoch_utc, t_out[:n_out], y[:n_out, :3], y[:n_out, 3:], dense,
                        gravity, p, table, nfev, rho_table)
    if status != integrator.STATUS_OK:
        if status == integrator.STATUS_NONFINITE and drag:
            h_km = geodetic_height_m(dense(t_reached)[:3]) * 1e-3 if dense else float("nan")
            when = datetime64_ns(initial.epoch_utc) + np.timedelta64(int(t_reached * 1e9), "ns")
            if dense is not None:   # what was computed, at every accepted step (not only t_out)
                t_done = dense.step_times
                y_done = dense(t_done)
                sol = OrbitSolution(initial.epoch_utc, t_done, y_done[:, :3], y_done[:, 3:], dense,
                                    gravity, p, table, nfev, rho_table)
            if h_km > 0.5 * (GOST_MIN_KM + GOST_MAX_KM):
                raise ReentryError(
                    f"orbit {initial.name} rose above the GOST model's {GOST_MAX_KM:g} km after "
                    f"t = {t_reached:.1f} s ({when} UTC; last accepted altitude {h_km:.1f} km); "
                    f"the partial solution is in .partial", sol)
            raise ReentryError(
                f"re-entry: orbit {initial.name} fell below the GOST model's 120 km after "
                f"t = {t_reached:.1f} s ({when} UTC; last accepted altitude {h_km:.1f} km); "
                f"the partial solution is in .partial", sol)
        raise RuntimeError(f"orbit integration stopped at t = {t_reached} s: "
                           f"{integrator.STATUS_TEXT[status]}")
    return sol


ATMOSPHERES = ("gost", "nrlmsis2.1")
SPACE_WEATHER = ("paper", "observed")
BREAK_LEFT_S = 1e-6  # a piece's last knot at a break is evaluated this much earlier (its own day)


def density_table_along(orbit: OrbitSolution, duration_s, atmosphere="gost", space_weather="paper",
                        indices=AtmosphereIndices()) -> np.ndarray:
    """The density of ``atmosphere`` with ``space_weather`` indices along ``orbit`` over
    [0, duration_s], as ``density_table`` rows (docs/model.md §12.4).

    Pieces end at each 0 h UTC, where the daily indices and GOST's d change, and for GOST with
    observed indices also at 16:48 and 14:24 UT, where its lagged F10.7 (t − 1.7 d) and Kp
    (t − 0.6 d) step (``spaceweather.gost_breaks_s``); the last knot of a piece is evaluated
    BREAK_LEFT_S before the break (position and time), so the piece keeps its own value there
    (relative error ≤ |dρ/dt| / ρ · 1 µs ≈ 3e-10).
    """
    from workbench.environment import atmosphere_compare
    from workbench.environment import spaceweather as sw
    sec0 = orbit.params.sec0_s
    breaks = np.arange(1, int(np.ceil((sec0 + duration_s) / SECONDS_PER_DAY)) + 1) * SECONDS_PER_DAY - sec0
    if atmosphere == "gost" and space_weather == "observed":
        breaks = sw.gost_breaks_s(orbit.epoch_utc, duration_s)
    knots = [density_table.piece_knots(a, b) for a, b in density_table.pieces(duration_s, breaks)]
    t_eval = np.concatenate([np.r_[k[:-1], k[-1] - (BREAK_LEFT_S if k[-1] < duration_s else 0.0)]
                             for k in knots])
    r = orbit.state(t_eval)[0]
    rho = atmosphere_compare.density_at(r, sw.utc_from_epoch(orbit.epoch_utc, t_eval), atmosphere,
                                        space_weather, indices)
    return density_table.build(knots, np.split(rho, np.cumsum([len(k) for k in knots])[:-1]))

"""Motion of the centre of mass in the Greenwich frame (docs/model.md §3; paper §1).

    dr/dt = v,   dv/dt = g(r) − 2 ω_E × v − ω_E × (ω_E × r) − c₀ ρ(r, t) |v| v

r, v: position and velocity relative to the rotating Earth, Greenwich components (m, m/s);
g: EGM96 geopotential gradient to degree and order n_max (paper: 16); ρ: GOST R
25645.166-2004 density with the atmosphere co-rotating with the Earth, constant indices;
c₀: constant ballistic coefficient S/m, m²/kg (drag force ρ v² S: absolutely inelastic
impact, the paper's (2)–(3) with C_D = 2).

The right-hand side is a numba kernel driven by ``integrator.dop853_nb``; ``propagate``
lives in ``trajectory.py``.  Initial states of orbits I and II: the reconstruction of
``docs/model.md`` §8 (Greenwich table).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numba as nb
from numba import types as nt
import numpy as np

from workbench.environment import atmosphere_gost as gost
from workbench.environment.atmosphere_gost import density_nb, cos_phi_apex_nb
from workbench.environment.density_table import table_eval_nb
from workbench.numerics.kernel_types import F8, RO1, RO2, RW1, param_dtype, record_type, kernel
from workbench.dynamics.frames import OMEGA_E_RAD_S
from workbench.environment.geodesy import WGS84_A_M, WGS84_B_M, geodetic_height_m
from workbench.environment.geopotential import accel_tables_nb, potential_nb
from workbench.environment.sun import sun_ra_dec_nb
from workbench.environment.timescales import gast_rad, parse_utc

MU_NOMINAL_M3_S2 = 3.986004415e14  # EGM96 earth_gravity_constant (Lemoine et al. 1998; geopotential.py reads it)

# The orbit kernel's parameters, one record of floats (flags 0/1; kernel_types.make; built by
# trajectory._kernel_params).
ORBIT_PARAMS = param_dtype(
    "mu_m3_s2",             # gravitational parameter of the geopotential model
    "radius_m",             # its reference radius
    "n_max",                # degree and order of the expansion
    "omega_E_rad_s",        # Earth's rotation rate
    "c0_m2_kg",             # ballistic coefficient S/m
    "jd0",                  # epoch: Julian date of its 0 h UTC (timescales.julian_date_split)
    "sec0_s",               # epoch: seconds after that 0 h UTC
    "doy",                  # GOST's day of the year d, constant within one UTC day (the driver
                            # restarts the integration at each 0 h UTC: trajectory.day_segments)
    "F107",                 # GOST indices: F10.7, F81 (sfu), Kp
    "F81",
    "Kp",
    "F0",                   # the GOST column's F0
    "drag_on",              # 1: drag on
    "year",                 # the epoch's year
    "rho_table_on",         # 1: the density is a function of time tabulated along the previous
                            # iterate of this orbit (a3 holds density_table rows; docs/model.md
                            # §12.4) instead of GOST at the position
)
ORBIT_PARAMS_T = record_type(ORBIT_PARAMS)


@dataclass(frozen=True)
class InitialState:
    """A centre-of-mass state at its epoch: UTC instant, r_G (m), v_G (m/s, Earth-relative)."""

    name: str
    epoch_utc: str
    r_G_m: tuple[float, float, float]
    v_G_m_s: tuple[float, float, float]
    phi_deg: float  # the paper's Sun–orbit-plane angle at the epoch, for reference

    def __post_init__(self):
        """Check every field (TypeError / ValueError naming it) and that the state is a bound
        orbit above the Earth's surface; ``trajectory.propagate`` checks the altitudes against
        the atmosphere model's range."""
        if not isinstance(self.name, str):
            raise TypeError(f"InitialState.name={self.name!r} must be a str")
        try:
            parse_utc(self.epoch_utc)
        except ValueError as exc:
            raise ValueError(f"InitialState.epoch_utc: {exc}") from None
        for name in ("r_G_m", "v_G_m_s"):
            v = getattr(self, name)
            if isinstance(v, (str, bytes)) or not hasattr(v, "__len__"):
                raise TypeError(f"InitialState.{name}={v!r} must be a sequence of 3 numbers")
            if len(v) != 3:
                raise ValueError(f"InitialState.{name}={v!r} has {len(v)} components; it needs exactly 3 "
                                 "(Greenwich x, y, z)")
            for x in v:
                if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
                    raise TypeError(f"InitialState.{name}={v!r} must hold real numbers, not {type(x).__name__}")
            if not all(math.isfinite(x) for x in v):
                raise ValueError(f"InitialState.{name}={v!r} must be finite")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if isinstance(self.phi_deg, (bool, np.bool_)) or not isinstance(self.phi_deg, numbers.Real):
            raise TypeError(f"InitialState.phi_deg={self.phi_deg!r} must be a real number")
        r = math.sqrt(sum(x * x for x in self.r_G_m))
        if not r > WGS84_B_M:
            raise ValueError(f"InitialState.r_G_m={self.r_G_m} is {r / 1e3:.1f} km from the Earth's centre, "
                             f"inside the Earth (polar radius {WGS84_B_M / 1e3:.1f} km)")
        a, e = two_body_elements(self.r_G_m, self.v_G_m_s)
        if not (a > 0 and e < 1):
            raise ValueError(f"InitialState.v_G_m_s={self.v_G_m_s}: the orbit is not bound (eccentricity "
                             f"{e:.3g}, inertial speed above the escape speed {math.sqrt(2 * MU_NOMINAL_M3_S2 / r):.1f} "
                             "m/s); allowed: an elliptic orbit, e < 1")

    def height_range_km(self) -> tuple[float, float]:
        """(perigee radius − polar radius, apogee radius − equatorial radius) of the osculating
        two-body orbit, km: its lowest height is at most the first and its highest at least the
        second, so a value beyond a limit means the orbit certainly crosses it."""
        a, e = two_body_elements(self.r_G_m, self.v_G_m_s)
        return (a * (1 - e) - WGS84_B_M) / 1e3, (a * (1 + e) - WGS84_A_M) / 1e3


def two_body_elements(r_G_m, v_G_m_s, mu=None, omega_E=OMEGA_E_RAD_S):
    """(semi-major axis a, m; eccentricity e) of the osculating Kepler orbit of a Greenwich
    state (v Earth-relative): inertial velocity v + ω_E × r, vis-viva and the Laplace vector."""
    mu = MU_NOMINAL_M3_S2 if mu is None else mu
    r = np.asarray(r_G_m, float)
    v = np.asarray(v_G_m_s, float) + np.cross([0.0, 0.0, omega_E], r)
    rn = float(np.linalg.norm(r))
    energy = 0.5 * float(v @ v) - mu / rn
    a = -mu / (2 * energy) if energy != 0 else math.inf
    e_vec = np.cross(v, np.cross(r, v)) / mu - r / rn
    return a, float(np.linalg.norm(e_vec))


# The paper's node instants (§1: 04:49:26 and 05:28:12 DMV = UTC+3) and the near-circular
# state vectors of docs/model.md §8 (Greenwich (PEF) table, "Recommended initial state
# vectors"): inclination 51.648°, RAAN from the paper's φ with dφ/dt > 0.
ORBIT_I = InitialState("I", "2004-02-15T01:49:26Z",
                       (3297149.6, 5885266.6, 0.0), (-3733.7185, 2091.7707, 6030.7072), -64.14)
ORBIT_II = InitialState("II", "2004-02-29T02:28:12Z",
                        (5584460.6, -3782321.7, 0.0), (2400.2522, 3543.8852, 6031.2184), -4.72)
ORBITS = {"I": ORBIT_I, "II": ORBIT_II}


@kernel(nt.void(F8, RO1, ORBIT_PARAMS_T, RO2, RO2, RO2, RW1))
def orbit_rhs_nb(t, y, p, a1, a2, a3, out):
    """d(r, v)/dt.  a1 = ``geopotential.gravity_tables`` of the model (the recursion's factors,
    precomputed), a2 unused (S_nm, the args' layout), a3[0] = packed GOST column.  Only the
    tables' path is compiled: the square C_nm path of the recursion (``accel_xyz_nb``, equal to
    2e-14, tests/test_fast_paths.py) cost ~1.5 s of the first run's compilation for no run."""
    r = y[0:3]
    vx, vy, vz = y[3], y[4], y[5]
    if a1.shape[0] == a1.shape[1]:
        raise ValueError("orbit_rhs_nb takes geopotential.gravity_tables(model) as a1, not C_nm")
    gx, gy, gz = accel_tables_nb(y[0], y[1], y[2], p.mu_m3_s2, p.radius_m, a1, int(p.n_max))
    w = p.omega_E_rad_s
    # Coriolis −2 ω×v and centrifugal −ω×(ω×r) with ω = w ŷ3
    ax = gx + 2.0 * w * vy + w * w * y[0]
    ay = gy - 2.0 * w * vx + w * w * y[1]
    az = gz
    if p.drag_on != 0.0:
        if p.rho_table_on != 0.0:
            rho = table_eval_nb(a3, t)
        else:
            sec = p.sec0_s + t
            ra, dec = sun_ra_dec_nb(p.jd0, sec)
            gst = gast_rad(p.jd0, sec)
            table = a3[0]
            cphi = cos_phi_apex_nb(r, ra, dec, gst, table[gost.OFF_PHI1])
            # p.doy: GOST's d of the instant; constant within a day, the driver restarts the
            # integration at each 0 h UTC with the next day's d (trajectory.day_segments)
            rho = density_nb(geodetic_height_m(r) * 1e-3, cphi, p.doy, p.F107, p.F81,
                             p.Kp, p.F0, table)  # NaN outside 120..1500 km stops the run
        k = p.c0_m2_kg * rho * np.sqrt(vx * vx + vy * vy + vz * vz)
        ax -= k * vx
        ay -= k * vy
        az -= k * vz
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = ax
    out[4] = ay
    out[5] = az


def jacobi_integral(r_G, v_G, model, omega_E=OMEGA_E_RAD_S):
    """v²/2 − U − |ω_E × r|²/2, J/kg: conserved in the rotating frame without drag."""
    r_G = np.atleast_2d(r_G)
    v_G = np.atleast_2d(v_G)
    U = np.array([potential_nb(r, model.mu_m3_s2, model.radius_m, model.C, model.S, model.n_max)
                  for r in r_G])
    rho2 = r_G[:, 0] ** 2 + r_G[:, 1] ** 2
    J = 0.5 * np.einsum("ij,ij->i", v_G, v_G) - U - 0.5 * omega_E**2 * rho2
    return J if J.size > 1 else float(J[0])

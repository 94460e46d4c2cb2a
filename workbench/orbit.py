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

from dataclasses import dataclass

import numba as nb
from numba import types as nt
import numpy as np

from . import atmosphere_gost as gost
from .atmosphere_gost import density_nb, cos_phi_apex_nb
from .kernel_types import F8, RO1, RO2, RW1
from .frames import OMEGA_E_RAD_S
from .geodesy import geodetic_height_m
from .geopotential import accel_tables_nb, accel_xyz_nb, potential_nb
from .sun import sun_ra_dec_nb
from .timescales import gast_rad

# Parameter-vector layout of the kernel (p).  P_DOY: GOST's day of the year d, constant within
# one UTC day (the driver updates it at each 0 h UTC); P_YEAR: the epoch's year.
(P_MU, P_RADIUS, P_NMAX, P_OMEGA_E, P_C0, P_JD0, P_SEC0, P_DOY, P_F107, P_F81, P_KP, P_F0, P_DRAG,
 P_YEAR) = range(14)
P_LEN = 14


@dataclass(frozen=True)
class InitialState:
    """A centre-of-mass state at its epoch: UTC instant, r_G (m), v_G (m/s, Earth-relative)."""

    name: str
    epoch_utc: str
    r_G_m: tuple[float, float, float]
    v_G_m_s: tuple[float, float, float]
    phi_deg: float  # the paper's Sun–orbit-plane angle at the epoch, for reference


# The paper's node instants (§1: 04:49:26 and 05:28:12 DMV = UTC+3) and the near-circular
# state vectors of docs/model.md §8 (Greenwich (PEF) table, "Recommended initial state
# vectors"): inclination 51.648°, RAAN from the paper's φ with dφ/dt > 0.
ORBIT_I = InitialState("I", "2004-02-15T01:49:26Z",
                       (3297149.6, 5885266.6, 0.0), (-3733.7185, 2091.7707, 6030.7072), -64.14)
ORBIT_II = InitialState("II", "2004-02-29T02:28:12Z",
                        (5584460.6, -3782321.7, 0.0), (2400.2522, 3543.8852, 6031.2184), -4.72)
ORBITS = {"I": ORBIT_I, "II": ORBIT_II}


@nb.njit(nt.void(F8, RO1, RO1, RO2, RO2, RO2, RW1), cache=True)
def orbit_rhs_nb(t, y, p, a1, a2, a3, out):
    """d(r, v)/dt.  a1 = C_nm, a2 = S_nm (fully normalised), a3[0] = packed GOST column; or
    a1 = ``geopotential.gravity_tables`` of the model (not square; a2 unused): the
    precomputed factors, the path ``trajectory.propagate`` takes."""
    r = y[0:3]
    vx, vy, vz = y[3], y[4], y[5]
    if a1.shape[0] != a1.shape[1]:
        gx, gy, gz = accel_tables_nb(y[0], y[1], y[2], p[P_MU], p[P_RADIUS], a1, int(p[P_NMAX]))
    else:
        gx, gy, gz = accel_xyz_nb(y[0], y[1], y[2], p[P_MU], p[P_RADIUS], a1, a2, int(p[P_NMAX]))
    w = p[P_OMEGA_E]
    # Coriolis −2 ω×v and centrifugal −ω×(ω×r) with ω = w ŷ3
    ax = gx + 2.0 * w * vy + w * w * y[0]
    ay = gy - 2.0 * w * vx + w * w * y[1]
    az = gz
    if p[P_DRAG] != 0.0:
        sec = p[P_SEC0] + t
        ra, dec = sun_ra_dec_nb(p[P_JD0], sec)
        gst = gast_rad(p[P_JD0], sec)
        table = a3[0]
        cphi = cos_phi_apex_nb(r, ra, dec, gst, table[gost.OFF_PHI1])
        # p[P_DOY]: GOST's d of the instant; constant within a day, the driver restarts the
        # integration at each 0 h UTC with the next day's d (trajectory.day_segments)
        rho = density_nb(geodetic_height_m(r) * 1e-3, cphi, p[P_DOY], p[P_F107], p[P_F81],
                         p[P_KP], p[P_F0], table)  # NaN outside 120..1500 km stops the run
        k = p[P_C0] * rho * np.sqrt(vx * vx + vy * vy + vz * vz)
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

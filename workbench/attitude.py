"""Motion about the centre of mass: a gyrostat held by the gyro system (spec §4; paper (4)–(7)).

SI vector form, body axes:

    I dω/dt + ω × I ω = M_g + M_a + M_c                 (7)
    dH/dt + ω × H = −M_c                                (6)
    db1/dt = b1 × ω + ω_E b2,  db2/dt = b2 × ω − ω_E b1  (Poisson equations (4))

b1, b2: the first two rows of B = dcm_GB (Greenwich axes y1, y2 in body components); the third
row is b1 × b2, as in the paper.  M_g = (3 μ_E / r⁵) x × I x (gravity gradient), M_a =
ρ (v × |v|P) with |v|P = (z_c (π R² |v1| + 2 R L √(v2² + v3²)) + z_b S_b |v2|, 0, 0) (cylinder
+ two plates, inelastic impact, no shading; (2)), M_c = I1 m with m from ``control.py``.
x = Bᵀ r, v = Bᵀ v_G (velocity relative to the co-rotating atmosphere).

The orbit is not affected by the attitude (constant c₀ in the orbit equations), so it is
integrated first and the attitude right-hand side reads it from the orbit's dense output.
State y = [b1 (3), b2 (3), ω (3) rad/s, h = H/I1 (3) 1/s]: the paper's h, which puts the
errors of the fast controlled modes on one scale in every component (δω ≈ δh ≈ ξ δθ).
"""
import math

import numba as nb
import numpy as np

from . import atmosphere_gost as gost
from .atmosphere_gost import cos_phi_apex_nb, density_nb
from .control import orbital_control_nb, solar_control_nb
from .dense import dense_eval_nb
from .geodesy import geodetic_height_m
from .sun import sun_ra_dec_nb
from .timescales import SECONDS_PER_DAY, gast_rad

(P_I1, P_I2, P_I3, P_R, P_L, P_SB, P_ZC, P_ZB, P_MASS, P_MU, P_OMEGA_E, P_XI, P_MODE,
 P_OMEGA0, P_SIGN1, P_SIGN2, P_JD0, P_SEC0, P_DOY, P_F107, P_F81, P_KP, P_F0,
 P_GRAVITY, P_AERO, P_CONTROL) = range(26)
P_LEN = 26
MODE_SOLAR = 0
MODE_ORBITAL = 1
N_STATE = 12

# Work-vector layout of ``attitude_terms_nb`` (all body axes unless named)
(W_DOMEGA, W_DH, W_MC, W_MG, W_MA, W_X, W_VB, W_S, W_N) = (0, 3, 6, 9, 12, 15, 18, 21, 24)
W_RHO = 27       # density, kg/m³
W_SV = 28        # S_v/m |v| ... see below: c ρ |v| = ρ (π R²|v1| + S_b|v2| + 2RL√(v2²+v3²))/m
W_A = 29         # dcm_OB of the target frame (row-major, 9)
W_RG = 38        # r_G (3), v_G (3), s_G (3)
W_LEN = 47


@nb.njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@nb.njit(cache=True)
def attitude_terms_nb(t, y, p, orbit_rows, gost_table, w):
    """Fill the work vector w (W_LEN) with torques, rates and frame quantities at (t, y)."""
    I1, I2, I3 = p[P_I1], p[P_I2], p[P_I3]
    lam = I1 / I3
    mu_ = (I2 - I3) / I1
    # body axes x_j in Greenwich components: column j of B = (b1_j, b2_j, b3_j)
    Bm = np.empty((3, 3))
    for j in range(3):
        Bm[0, j] = y[j]
        Bm[1, j] = y[3 + j]
    Bm[2, 0] = y[1] * y[5] - y[2] * y[4]
    Bm[2, 1] = y[2] * y[3] - y[0] * y[5]
    Bm[2, 2] = y[0] * y[4] - y[1] * y[3]
    om = y[6:9]
    H = y[9:12] * I1
    orb = np.empty(6)
    dense_eval_nb(orbit_rows, 6, t, orb)
    rG = orb[0:3]
    vG = orb[3:6]
    for k in range(6):
        w[W_RG + k] = orb[k]
    sec = p[P_SEC0] + t
    ra, dec = sun_ra_dec_nb(p[P_JD0], sec)
    gst = gast_rad(p[P_JD0], sec)
    cd = math.cos(dec)
    sG = np.array([cd * math.cos(ra - gst), cd * math.sin(ra - gst), math.sin(dec)])
    for k in range(3):
        w[W_RG + 6 + k] = sG[k]
    # orbital frame: X3 = r̂, X2 = (r × v_abs)/|…|, X1 = X2 × X3
    wE = p[P_OMEGA_E]
    va = np.array([vG[0] - wE * rG[1], vG[1] + wE * rG[0], vG[2]])
    r = math.sqrt(rG[0] ** 2 + rG[1] ** 2 + rG[2] ** 2)
    X3 = rG / r
    X2 = np.empty(3)
    _cross(rG, va, X2)
    X2 /= math.sqrt(X2[0] ** 2 + X2[1] ** 2 + X2[2] ** 2)
    X1 = np.empty(3)
    _cross(X2, X3, X1)
    # body components: x = Bᵀ r, v = Bᵀ v_G, s, n = Bᵀ X2
    x = Bm.T @ rG
    vb = Bm.T @ vG
    s = Bm.T @ sG
    n = Bm.T @ X2
    for k in range(3):
        w[W_X + k] = x[k]
        w[W_VB + k] = vb[k]
        w[W_S + k] = s[k]
        w[W_N + k] = n[k]
    # target orbital frame of the sign variant: X3' = ±X3, X2' = ±X2, X1' = X2' × X3'
    s1, s2 = p[P_SIGN1], p[P_SIGN2]
    A = np.empty((3, 3))
    for j in range(3):
        A[0, j] = s1 * s2 * (X1[0] * Bm[0, j] + X1[1] * Bm[1, j] + X1[2] * Bm[2, j])
        A[1, j] = s2 * (X2[0] * Bm[0, j] + X2[1] * Bm[1, j] + X2[2] * Bm[2, j])
        A[2, j] = s1 * (X3[0] * Bm[0, j] + X3[1] * Bm[1, j] + X3[2] * Bm[2, j])
    for i in range(3):
        for j in range(3):
            w[W_A + 3 * i + j] = A[i, j]
    # gravity-gradient torque (3 μ/r⁵) x × I x
    Mg = np.zeros(3)
    if p[P_GRAVITY] != 0.0:
        k = 3.0 * p[P_MU] / r**5
        Ix = np.array([I1 * x[0], I2 * x[1], I3 * x[2]])
        _cross(x, Ix, Mg)
        Mg *= k
    # aerodynamic torque ρ v × |v|P and the drag term of (1)
    Ma = np.zeros(3)
    v1a = abs(vb[0])
    v2a = abs(vb[1])
    v23 = math.sqrt(vb[1] ** 2 + vb[2] ** 2)
    R, L, Sb = p[P_R], p[P_L], p[P_SB]
    rho = 0.0
    if p[P_AERO] != 0.0:
        table = gost_table[0]
        cphi = cos_phi_apex_nb(rG, ra, dec, gst, table[gost.OFF_PHI1])
        rho = density_nb(geodetic_height_m(rG) * 1e-3, cphi, p[P_DOY], p[P_F107], p[P_F81],
                         p[P_KP], p[P_F0], table)
        P1 = p[P_ZC] * (math.pi * R * R * v1a + 2.0 * R * L * v23) + p[P_ZB] * Sb * v2a
        Ma[1] = rho * vb[2] * P1
        Ma[2] = -rho * vb[1] * P1
    w[W_RHO] = rho
    w[W_SV] = rho * (math.pi * R * R * v1a + Sb * v2a + 2.0 * R * L * v23) / p[P_MASS]
    # control torque M_c = I1 m
    m = np.zeros(3)
    if p[P_CONTROL] != 0.0:
        if p[P_MODE] == MODE_SOLAR:
            solar_control_nb(om, s, n, p[P_XI], lam, mu_, m)
        else:
            orbital_control_nb(om, A, s2 * p[P_OMEGA0], p[P_XI], lam, mu_, m)
    Mc = I1 * m
    # (7): I dω/dt = −ω × Iω + M_g + M_a + M_c;  (6): dH/dt = −ω × H − M_c
    Iw = np.array([I1 * om[0], I2 * om[1], I3 * om[2]])
    wxIw = np.empty(3)
    _cross(om, Iw, wxIw)
    wxH = np.empty(3)
    _cross(om, H, wxH)
    Iv = (I1, I2, I3)
    for k in range(3):
        w[W_DOMEGA + k] = (-wxIw[k] + Mg[k] + Ma[k] + Mc[k]) / Iv[k]
        w[W_DH + k] = -wxH[k] - Mc[k]          # dH/dt, N·m
        w[W_MC + k] = Mc[k]
        w[W_MG + k] = Mg[k]
        w[W_MA + k] = Ma[k]


@nb.njit(cache=True)
def attitude_rhs_nb(t, y, p, a1, a2, a3, out):
    """dy/dt for y = [b1, b2, ω, h = H/I1].  a1: orbit dense rows; a2[0]: packed GOST column."""
    w = np.empty(W_LEN)
    attitude_terms_nb(t, y, p, a1, a2, w)
    wE = p[P_OMEGA_E]
    om = y[6:9]
    # Poisson (4): db1/dt = b1 × ω + ω_E b2, db2/dt = b2 × ω − ω_E b1
    out[0] = y[1] * om[2] - y[2] * om[1] + wE * y[3]
    out[1] = y[2] * om[0] - y[0] * om[2] + wE * y[4]
    out[2] = y[0] * om[1] - y[1] * om[0] + wE * y[5]
    out[3] = y[4] * om[2] - y[5] * om[1] - wE * y[0]
    out[4] = y[5] * om[0] - y[3] * om[2] - wE * y[1]
    out[5] = y[3] * om[1] - y[4] * om[0] - wE * y[2]
    for k in range(3):
        out[6 + k] = w[W_DOMEGA + k]
        out[9 + k] = w[W_DH + k] / p[P_I1]


@nb.njit(cache=True)
def attitude_terms_many_nb(t, y, p, orbit_rows, gost_table):
    """attitude_terms_nb at every output row: (N, W_LEN)."""
    out = np.empty((t.size, W_LEN))
    for i in range(t.size):
        attitude_terms_nb(t[i], y[i], p, orbit_rows, gost_table, out[i])
    return out

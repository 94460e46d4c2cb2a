"""Motion about the centre of mass: a gyrostat held by the gyro system (docs/model.md §4; paper (4)–(7)).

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
from .timescales import gast_rad

(P_I1, P_I2, P_I3, P_R, P_L, P_SB, P_ZC, P_ZB, P_MASS, P_MU, P_OMEGA_E, P_XI, P_MODE,
 P_OMEGA0, P_SIGN1, P_SIGN2, P_JD0, P_SEC0, P_DOY, P_F107, P_F81, P_KP, P_F0,
 P_GRAVITY, P_AERO, P_CONTROL, P_LAW8_N1N2) = range(27)
P_LEN = 27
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
def attitude_terms_nb(t, y, p, orbit_rows, gost_table, w):
    """Fill the work vector w (W_LEN) with torques, rates and frame quantities at (t, y).

    Written with scalars only: this is the hot path (≈ 3e5 calls per paper run) and small
    temporary arrays would cost more than the arithmetic.
    """
    I1, I2, I3 = p[P_I1], p[P_I2], p[P_I3]
    lam = I1 / I3
    mu_ = (I2 - I3) / I1
    # rows of B: b1, b2 from the state, b3 = b1 × b2
    b11, b12, b13, b21, b22, b23 = y[0], y[1], y[2], y[3], y[4], y[5]
    b31 = b12 * b23 - b13 * b22
    b32 = b13 * b21 - b11 * b23
    b33 = b11 * b22 - b12 * b21
    om1, om2, om3 = y[6], y[7], y[8]
    H1, H2, H3 = y[9] * I1, y[10] * I1, y[11] * I1
    # orbit at t from its dense output: r_G, v_G
    dense_eval_nb(orbit_rows, 6, t, w[W_RG:W_RG + 6])
    rx, ry, rz = w[W_RG], w[W_RG + 1], w[W_RG + 2]
    vx, vy, vz = w[W_RG + 3], w[W_RG + 4], w[W_RG + 5]
    sec = p[P_SEC0] + t
    ra, dec = sun_ra_dec_nb(p[P_JD0], sec)
    gst = gast_rad(p[P_JD0], sec)
    cd = math.cos(dec)
    sx, sy, sz = cd * math.cos(ra - gst), cd * math.sin(ra - gst), math.sin(dec)
    w[W_RG + 6], w[W_RG + 7], w[W_RG + 8] = sx, sy, sz
    # orbital frame: X3 = r̂, X2 = (r × v_abs)/|…|, X1 = X2 × X3; v_abs = v + ω_E ŷ3 × r
    wE = p[P_OMEGA_E]
    vax, vay, vaz = vx - wE * ry, vy + wE * rx, vz
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    X3x, X3y, X3z = rx / r, ry / r, rz / r
    X2x, X2y, X2z = ry * vaz - rz * vay, rz * vax - rx * vaz, rx * vay - ry * vax
    q = math.sqrt(X2x * X2x + X2y * X2y + X2z * X2z)
    X2x, X2y, X2z = X2x / q, X2y / q, X2z / q
    X1x, X1y, X1z = X2y * X3z - X2z * X3y, X2z * X3x - X2x * X3z, X2x * X3y - X2y * X3x
    # body components (Bᵀ ·): x = Bᵀ r, v = Bᵀ v_G, s = Bᵀ s_G, n = Bᵀ X2
    x1 = b11 * rx + b21 * ry + b31 * rz
    x2 = b12 * rx + b22 * ry + b32 * rz
    x3 = b13 * rx + b23 * ry + b33 * rz
    v1 = b11 * vx + b21 * vy + b31 * vz
    v2 = b12 * vx + b22 * vy + b32 * vz
    v3 = b13 * vx + b23 * vy + b33 * vz
    s1 = b11 * sx + b21 * sy + b31 * sz
    s2 = b12 * sx + b22 * sy + b32 * sz
    s3 = b13 * sx + b23 * sy + b33 * sz
    # A = dcm_OB of the target frame X3' = ±X3, X2' = ±X2, X1' = X2' × X3' (a_ij = X'_i · x_j)
    g1, g2 = p[P_SIGN1], p[P_SIGN2]
    a11 = g1 * g2 * (X1x * b11 + X1y * b21 + X1z * b31)
    a12 = g1 * g2 * (X1x * b12 + X1y * b22 + X1z * b32)
    a13 = g1 * g2 * (X1x * b13 + X1y * b23 + X1z * b33)
    n1 = X2x * b11 + X2y * b21 + X2z * b31
    n2 = X2x * b12 + X2y * b22 + X2z * b32
    n3 = X2x * b13 + X2y * b23 + X2z * b33
    a21, a22, a23 = g2 * n1, g2 * n2, g2 * n3
    a31 = g1 * (X3x * b11 + X3y * b21 + X3z * b31)
    a32 = g1 * (X3x * b12 + X3y * b22 + X3z * b32)
    a33 = g1 * (X3x * b13 + X3y * b23 + X3z * b33)
    # gravity-gradient torque (3 μ/r⁵) x × I x
    Mg1 = Mg2 = Mg3 = 0.0
    if p[P_GRAVITY] != 0.0:
        k = 3.0 * p[P_MU] / r**5
        Mg1 = k * (I3 - I2) * x2 * x3
        Mg2 = k * (I1 - I3) * x3 * x1
        Mg3 = k * (I2 - I1) * x1 * x2
    # aerodynamic torque ρ v × |v|P and the drag factor of (1), (3)
    v1a = abs(v1)
    v2a = abs(v2)
    v23 = math.sqrt(v2 * v2 + v3 * v3)
    R, L, Sb = p[P_R], p[P_L], p[P_SB]
    rho = 0.0
    Ma2 = Ma3 = 0.0
    if p[P_AERO] != 0.0:
        table = gost_table[0]
        cphi = cos_phi_apex_nb(w[W_RG:W_RG + 3], ra, dec, gst, table[gost.OFF_PHI1])
        rho = density_nb(geodetic_height_m(w[W_RG:W_RG + 3]) * 1e-3, cphi, p[P_DOY], p[P_F107],
                         p[P_F81], p[P_KP], p[P_F0], table)
        P1 = p[P_ZC] * (math.pi * R * R * v1a + 2.0 * R * L * v23) + p[P_ZB] * Sb * v2a
        Ma2 = rho * v3 * P1
        Ma3 = -rho * v2 * P1
    w[W_RHO] = rho
    w[W_SV] = rho * (math.pi * R * R * v1a + Sb * v2a + 2.0 * R * L * v23) / p[P_MASS]
    # control torque M_c = I1 m, laws (8) and (14) (see control.py)
    m1 = m2 = m3 = 0.0
    if p[P_CONTROL] != 0.0:
        xi = p[P_XI]
        if p[P_MODE] == MODE_SOLAR:
            m1, m2, m3 = solar_control_nb(om1, om2, om3, s1, s3, n1, n2, n3, xi, lam, mu_,
                                          p[P_LAW8_N1N2])
        else:
            m1, m2, m3 = orbital_control_nb(om1, om2, om3, a21, a23, a32, a33,
                                            g2 * p[P_OMEGA0], xi, lam, mu_)
    Mc1, Mc2, Mc3 = I1 * m1, I1 * m2, I1 * m3
    # (7): I dω/dt = −ω × Iω + M_g + M_a + M_c;  (6): dH/dt = −ω × H − M_c
    w[W_DOMEGA] = (-(I3 - I2) * om2 * om3 + Mg1 + Mc1) / I1
    w[W_DOMEGA + 1] = (-(I1 - I3) * om3 * om1 + Mg2 + Ma2 + Mc2) / I2
    w[W_DOMEGA + 2] = (-(I2 - I1) * om1 * om2 + Mg3 + Ma3 + Mc3) / I3
    w[W_DH] = -(om2 * H3 - om3 * H2) - Mc1
    w[W_DH + 1] = -(om3 * H1 - om1 * H3) - Mc2
    w[W_DH + 2] = -(om1 * H2 - om2 * H1) - Mc3
    w[W_MC], w[W_MC + 1], w[W_MC + 2] = Mc1, Mc2, Mc3
    w[W_MG], w[W_MG + 1], w[W_MG + 2] = Mg1, Mg2, Mg3
    w[W_MA], w[W_MA + 1], w[W_MA + 2] = 0.0, Ma2, Ma3
    w[W_X], w[W_X + 1], w[W_X + 2] = x1, x2, x3
    w[W_VB], w[W_VB + 1], w[W_VB + 2] = v1, v2, v3
    w[W_S], w[W_S + 1], w[W_S + 2] = s1, s2, s3
    w[W_N], w[W_N + 1], w[W_N + 2] = n1, n2, n3
    w[W_A], w[W_A + 1], w[W_A + 2] = a11, a12, a13
    w[W_A + 3], w[W_A + 4], w[W_A + 5] = a21, a22, a23
    w[W_A + 6], w[W_A + 7], w[W_A + 8] = a31, a32, a33


@nb.njit(cache=True)
def attitude_rhs_nb(t, y, p, a1, a2, a3, out):
    """dy/dt for y = [b1, b2, ω, h = H/I1].  a1: orbit dense rows; a2[0]: packed GOST column;
    a3[0]: a work vector of W_LEN floats."""
    if a3.shape[1] < W_LEN:  # a caller with the wrong work layout: stop the run, don't write past it
        for k in range(N_STATE):
            out[k] = np.nan
        return
    w = a3[0]  # work vector supplied by the caller (no allocation per call)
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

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

from workbench.environment.atmosphere_gost import density_nb
from workbench.environment.density_table import table_eval_nb
from workbench.dynamics.control import orbital_control_nb, solar_control_nb, solar_control_turned_nb
from numba import types as nt

from workbench.numerics.dense import N_POLY, dense_eval_nb
from workbench.numerics.kernel_types import F8, RO1, RO2, RW1, RW2
from workbench.environment.geodesy import height_one_step_m
from workbench.environment.sun import sun_ra_dec_nb
from workbench.environment.timescales import day_of_year_nb, gast_rad, gmst82_rad

(P_I1, P_I2, P_I3, P_R, P_L, P_SB, P_ZC, P_ZB, P_MASS, P_MU, P_OMEGA_E, P_XI, P_MODE,
 P_OMEGA0, P_SIGN1, P_SIGN2, P_JD0, P_SEC0, P_DOY, P_F107, P_F81, P_KP, P_F0,
 P_GRAVITY, P_AERO, P_CONTROL, P_LAW8_N1N2, P_YEAR, P_COS_PHI1, P_SIN_PHI1,
 P_SUN_T0, P_SUN_DT, P_RHO_TABLE, P_MOMENTUM, P_CMD, P_CMD_RATE, P_CMD_T0) = range(37)
P_LEN = 37
# P_MOMENTUM = 1: momentum management (docs/model.md §14.3–14.4): the target of law (8) or (14) is
# turned by the commanded angle P_CMD + P_CMD_RATE (t − P_CMD_T0), rad (solar: ψ about the array
# normal Ox2; orbital: the pitch bias about Ox2); 0: the paper's laws, untouched.
# P_RHO_TABLE = 1: the density along the orbit comes from a table of time (the gost_table argument
# then holds density_table rows: NRLMSIS 2.1 or observed indices, docs/model.md §12.4).
# P_YEAR: the epoch's year; P_DOY: GOST's d, the day of the instant (the driver restarts the
# integration at each 0 h UTC with the next day's d: trajectory.day_segments);
# P_COS_PHI1, P_SIN_PHI1: the GOST bulge lag φ1 of the column; P_SUN_T0, P_SUN_DT: the Sun
# table's first knot and spacing (see ``attitude_rhs_nb``; P_SUN_DT = 0: no table).
MODE_SOLAR = 0
MODE_ORBITAL = 1
N_STATE = 12

# Work-vector layout of ``attitude_terms_nb`` (all body axes unless named)
(W_DOMEGA, W_DH, W_MC, W_MG, W_MA, W_X, W_VB, W_S, W_N) = (0, 3, 6, 9, 12, 15, 18, 21, 24)
W_RHO = 27       # density, kg/m³
W_SV = 28        # S_v/m |v| ... see below: c ρ |v| = ρ (π R²|v1| + S_b|v2| + 2RL√(v2²+v3²))/m
W_A = 29         # dcm_OB of the target frame (row-major, 9)
W_RG = 38        # r_G (3), v_G (3), s_G (3)
W_FR = 47        # |r| and the orbital frame X1, X2, X3 in Greenwich axes (10)
# The part of the work vector that depends on t only (the orbit, the Sun, the frame, ρ:
# ``time_terms_nb``) is reused by ``attitude_rhs_nb`` at an unchanged t while w[W_TON] = 1
# (set by attitude_stiff's integrator, whose last stages and next f share t + h).
W_TKEY = 57      # the t of the time-only part in w
W_TON = 58       # 1: reuse it when t == w[W_TKEY]; 0 (callers' zeroed work vectors): never
W_LEN = 59


@nb.njit(inline="always")
def orbital_frame_nb(rx, ry, rz, vx, vy, vz, wE):
    """(|r|, X1, X2, X3) of the orbital frame (frames.dcm_GO) in Greenwich components, from r_G (m)
    and the Earth-relative v_G (m/s): X3 = r̂, X2 = (r × v_abs)/|…| with v_abs = v + ω_E ŷ3 × r,
    X1 = X2 × X3.  Scalars in and out (inlined into the kernels)."""
    vax, vay, vaz = vx - wE * ry, vy + wE * rx, vz
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    X3x, X3y, X3z = rx / r, ry / r, rz / r
    X2x, X2y, X2z = ry * vaz - rz * vay, rz * vax - rx * vaz, rx * vay - ry * vax
    q = math.sqrt(X2x * X2x + X2y * X2y + X2z * X2z)
    X2x, X2y, X2z = X2x / q, X2y / q, X2z / q
    X1x, X1y, X1z = X2y * X3z - X2z * X3y, X2z * X3x - X2x * X3z, X2x * X3y - X2y * X3x
    return r, X1x, X1y, X1z, X2x, X2y, X2z, X3x, X3y, X3z


@nb.njit(nt.UniTuple(F8, 5)(RO1, F8), cache=True)
def sun_exact_nb(p, t):
    """(u_x, u_y, u_z, cos GAST, sin GAST) at t: the Sun's unit vector in the true equator and
    equinox of date (Meeus, sun.py) and the Greenwich sidereal angle (timescales.py)."""
    sec = p[P_SEC0] + t
    ra, dec = sun_ra_dec_nb(p[P_JD0], sec)
    gst = gast_rad(p[P_JD0], sec)
    cd = math.cos(dec)
    return cd * math.cos(ra), cd * math.sin(ra), math.sin(dec), math.cos(gst), math.sin(gst)


@nb.njit(nt.UniTuple(F8, 5)(RO1, RO2, F8), cache=True)
def sun_table_nb(p, sun, t):
    """``sun_exact_nb`` from the knot table ``sun`` (rows [u_x, u_y, u_z, Δψ cos ε] every
    P_SUN_DT s from P_SUN_T0, built by ``sun.sun_knots_nb``): cubic Lagrange interpolation of u
    and of the equation of the equinoxes on the four knots around t, GMST exact.

    Bound (docs/model.md §3 numbers): u and Δψ cos ε change with periods ≥ 13.7 days, so with
    knots every Δ = 3600 s the interpolation error, ≤ (9/16)/24 Δ⁴ max|f⁽⁴⁾|, is ≤ 4e-15 rad for u
    (f⁽⁴⁾ ~ n_sun⁴) and ≤ 4e-15 rad for the equation of the equinoxes (0.23″ at 2 L_moon);
    tests/test_timescales_sun.py holds 2e-14 rad against the exact path.
    """
    dt = p[P_SUN_DT]
    x = (t - p[P_SUN_T0]) / dt
    i = int(math.floor(x))
    if i < 1:
        i = 1
    elif i > sun.shape[0] - 3:
        i = sun.shape[0] - 3
    s = x - i
    # Lagrange weights on the nodes -1, 0, 1, 2
    sm1 = s - 1.0
    sm2 = s - 2.0
    sp1 = s + 1.0
    wa = -s * sm1 * sm2 / 6.0
    wb = sp1 * sm1 * sm2 / 2.0
    wc = -sp1 * s * sm2 / 2.0
    wd = sp1 * s * sm1 / 6.0
    ra_, rb, rc, rd = sun[i - 1], sun[i], sun[i + 1], sun[i + 2]
    ux = wa * ra_[0] + wb * rb[0] + wc * rc[0] + wd * rd[0]
    uy = wa * ra_[1] + wb * rb[1] + wc * rc[1] + wd * rd[1]
    uz = wa * ra_[2] + wb * rb[2] + wc * rc[2] + wd * rd[2]
    ee = wa * ra_[3] + wb * rb[3] + wc * rc[3] + wd * rd[3]
    gst = gmst82_rad(p[P_JD0], p[P_SEC0] + t) + ee
    return ux, uy, uz, math.cos(gst), math.sin(gst)


@nb.njit(cache=True)
def time_terms_nb(t, p, orbit_rows, gost_table, w, ux, uy, uz, cg, sg):
    """The part of ``terms_nb`` that depends on t alone: r_G, v_G, s_G, |r|, the orbital
    frame and ρ into w (the costly part: dense output, geodetic height, GOST)."""
    # orbit at t from its dense output: r_G, v_G
    # n = 6 from the row width (a literal 6 would compile dense_eval_nb a second time)
    dense_eval_nb(orbit_rows, (orbit_rows.shape[1] - 2) // (N_POLY + 1), t, w[W_RG:W_RG + 6])
    rx, ry, rz = w[W_RG], w[W_RG + 1], w[W_RG + 2]
    vx, vy, vz = w[W_RG + 3], w[W_RG + 4], w[W_RG + 5]
    # Sun in Greenwich axes: u turned by the sidereal angle about ŷ3 (RA − GAST = longitude)
    sx, sy, sz = ux * cg + uy * sg, uy * cg - ux * sg, uz
    w[W_RG + 6], w[W_RG + 7], w[W_RG + 8] = sx, sy, sz
    # orbital frame: X3 = r̂, X2 = (r × v_abs)/|…|, X1 = X2 × X3; v_abs = v + ω_E ŷ3 × r
    wE = p[P_OMEGA_E]
    r, X1x, X1y, X1z, X2x, X2y, X2z, X3x, X3y, X3z = orbital_frame_nb(rx, ry, rz, vx, vy, vz, wE)
    w[W_FR], w[W_FR + 1], w[W_FR + 2], w[W_FR + 3] = r, X1x, X1y, X1z
    w[W_FR + 4], w[W_FR + 5], w[W_FR + 6] = X2x, X2y, X2z
    w[W_FR + 7], w[W_FR + 8], w[W_FR + 9] = X3x, X3y, X3z
    # density (a function of the position, i.e. of t)
    rho = 0.0
    if p[P_AERO] != 0.0 and p[P_RHO_TABLE] != 0.0:
        rho = table_eval_nb(gost_table, t)
    elif p[P_AERO] != 0.0:
        table = gost_table[0]
        # cos φ of the bulge apex (atmosphere_gost.cos_phi_apex_nb): the Sun's Greenwich
        # direction turned east by φ1, dotted with r̂
        c1, s1_ = p[P_COS_PHI1], p[P_SIN_PHI1]
        cphi = (rx * (sx * c1 - sy * s1_) + ry * (sy * c1 + sx * s1_) + rz * sz) / r
        # p[P_DOY]: the day of the instant, updated by the driver at each 0 h UTC
        rho = density_nb(height_one_step_m(rx, ry, rz) * 1e-3, cphi, p[P_DOY], p[P_F107],
                         p[P_F81], p[P_KP], p[P_F0], table)
    w[W_RHO] = rho
    w[W_TKEY] = t   # whoever fills this part records its t (attitude_rhs_nb reuses it by that key)


@nb.njit(cache=True)
def state_terms_nb(y, p, w):
    """The rest of ``terms_nb``: torques and rates at y, given w from ``time_terms_nb``.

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
    rx, ry, rz = w[W_RG], w[W_RG + 1], w[W_RG + 2]
    vx, vy, vz = w[W_RG + 3], w[W_RG + 4], w[W_RG + 5]
    sx, sy, sz = w[W_RG + 6], w[W_RG + 7], w[W_RG + 8]
    r, X1x, X1y, X1z = w[W_FR], w[W_FR + 1], w[W_FR + 2], w[W_FR + 3]
    X2x, X2y, X2z = w[W_FR + 4], w[W_FR + 5], w[W_FR + 6]
    X3x, X3y, X3z = w[W_FR + 7], w[W_FR + 8], w[W_FR + 9]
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
    rho = w[W_RHO]
    Ma2 = Ma3 = 0.0
    if p[P_AERO] != 0.0:
        P1 = p[P_ZC] * (math.pi * R * R * v1a + 2.0 * R * L * v23) + p[P_ZB] * Sb * v2a
        Ma2 = rho * v3 * P1
        Ma3 = -rho * v2 * P1
    w[W_SV] = rho * (math.pi * R * R * v1a + Sb * v2a + 2.0 * R * L * v23) / p[P_MASS]
    # control torque M_c = I1 m, laws (8) and (14) (see control.py)
    m1 = m2 = m3 = 0.0
    if p[P_CONTROL] != 0.0:
        xi = p[P_XI]
        if p[P_MOMENTUM] == 0.0:
            if p[P_MODE] == MODE_SOLAR:
                m1, m2, m3 = solar_control_nb(om1, om2, om3, s1, s3, n1, n2, n3, xi, lam, mu_,
                                              p[P_LAW8_N1N2])
            else:
                m1, m2, m3 = orbital_control_nb(om1, om2, om3, a21, a23, a32, a33,
                                                g2 * p[P_OMEGA0], xi, lam, mu_)
        else:   # the target turned by the commanded angle (w[W_TKEY] is this t)
            ang = p[P_CMD] + p[P_CMD_RATE] * (w[W_TKEY] - p[P_CMD_T0])
            ca, sa = math.cos(ang), math.sin(ang)
            if p[P_MODE] == MODE_SOLAR:
                m1, m2, m3 = solar_control_turned_nb(om1, om2, om3, s1, s3, n1, n2, n3, xi, lam, mu_,
                                                     ca, sa)
            else:   # X3'' = cos θ X3' + sin θ X1': a''_3j = cos θ a_3j + sin θ a_1j (X2'' = X2')
                m1, m2, m3 = orbital_control_nb(om1, om2, om3, a21, a23, ca * a32 + sa * a12,
                                                ca * a33 + sa * a13, g2 * p[P_OMEGA0], xi, lam, mu_)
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
def terms_nb(t, y, p, orbit_rows, gost_table, w, ux, uy, uz, cg, sg):
    """``attitude_terms_nb`` given the Sun u (true of date) and cos/sin of the sidereal angle."""
    time_terms_nb(t, p, orbit_rows, gost_table, w, ux, uy, uz, cg, sg)
    state_terms_nb(y, p, w)


@nb.njit(nt.void(F8, RO1, RO1, RO2, RO2, RW1), cache=True)
def attitude_terms_nb(t, y, p, orbit_rows, gost_table, w):
    """Fill the work vector w (W_LEN) with torques, rates and frame quantities at (t, y),
    the Sun and sidereal time evaluated exactly at t."""
    ux, uy, uz, cg, sg = sun_exact_nb(p, t)
    terms_nb(t, y, p, orbit_rows, gost_table, w, ux, uy, uz, cg, sg)


@nb.njit(nt.void(F8, RO1, RO1, RO2, RO2, RW2, RW1), cache=True)
def attitude_rhs_nb(t, y, p, a1, a2, a3, out):
    """dy/dt for y = [b1, b2, ω, h = H/I1].  a1: orbit dense rows; a2[0]: packed GOST column;
    a3[0]: a work vector of W_LEN floats; a3[1:], if p[P_SUN_DT] > 0: the Sun's knot table
    (``sun_table_nb``; else the Sun is computed exactly at every call)."""
    if a3.shape[1] < W_LEN:  # a caller with the wrong work layout: stop the run, don't write past it
        for k in range(N_STATE):
            out[k] = np.nan
        return
    w = a3[0]  # work vector supplied by the caller (no allocation per call)
    if not (w[W_TON] == 1.0 and w[W_TKEY] == t):
        if p[P_SUN_DT] > 0.0 and a3.shape[0] >= 5:
            ux, uy, uz, cg, sg = sun_table_nb(p, a3[1:], t)
        else:
            ux, uy, uz, cg, sg = sun_exact_nb(p, t)
        time_terms_nb(t, p, a1, a2, w, ux, uy, uz, cg, sg)
    state_terms_nb(y, p, w)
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


# Columns of ``assemble_nb``'s output, in the order of the run's table (simulate.Run.df)
OUT_COLUMNS = ("gamma_deg", "delta_deg", "delta_prime_deg", "beta_deg", "theta_deg", "phi_deg",
               "u_deg", "omega1_deg_s", "omega2_deg_s", "omega3_deg_s", "H1_Nms", "H2_Nms",
               "H3_Nms", "H_norm_Nms", "Hdot1_Nm", "Hdot2_Nm", "Hdot3_Nm", "Hdot_norm_Nm",
               "b1_m_s2", "b2_m_s2", "b3_m_s2", "b_norm_m_s2", "rho_kg_m3")


@nb.njit(cache=True, nogil=True)
def assemble_nb(t, y, p, orbit_rows, gost_table, point, cols, G, b_drag, dcm_GB, dcm_OB, s_B):
    """Every output quantity at the output times, in one pass (no temporaries per column).

    cols (len(OUT_COLUMNS), N): the table's columns; G (N,3,3), b_drag (N,3): b(d) = G d + b_drag
    (microaccel.affine_terms); dcm_GB (N,3,3) rows b1, b2, b3 (the paper's B); dcm_OB (N,3,3) the
    paper's A = ‖X_i · x_j‖ (orbital frame of frames.dcm_GO); s_B (N,3).  Angles as in
    frames.angles_from_dcm / argument_of_latitude / sun_orbit_angle; the Sun exact at each t,
    GOST's d the day of each instant.
    """
    deg = 180.0 / math.pi
    two_pi = 2.0 * math.pi
    pl = p.copy()
    w = np.empty(W_LEN)
    I1 = p[P_I1]
    wE = p[P_OMEGA_E]
    mu = p[P_MU]
    d1, d2, d3 = point[0], point[1], point[2]
    for i in range(t.size):
        yi = y[i]
        pl[P_DOY] = day_of_year_nb(p[P_YEAR], p[P_DOY], p[P_SEC0] + t[i])
        attitude_terms_nb(t[i], yi, pl, orbit_rows, gost_table, w)
        b11, b12, b13, b21, b22, b23 = yi[0], yi[1], yi[2], yi[3], yi[4], yi[5]
        b31 = b12 * b23 - b13 * b22
        b32 = b13 * b21 - b11 * b23
        b33 = b11 * b22 - b12 * b21
        B = dcm_GB[i]
        B[0, 0], B[0, 1], B[0, 2] = b11, b12, b13
        B[1, 0], B[1, 1], B[1, 2] = b21, b22, b23
        B[2, 0], B[2, 1], B[2, 2] = b31, b32, b33
        rx, ry, rz = w[W_RG], w[W_RG + 1], w[W_RG + 2]
        vx, vy, vz = w[W_RG + 3], w[W_RG + 4], w[W_RG + 5]
        sx, sy, sz = w[W_RG + 6], w[W_RG + 7], w[W_RG + 8]
        # orbital frame (frames.dcm_GO): X3 = r̂, X2 = (r × v_abs)^, X1 = X2 × X3
        r, X1x, X1y, X1z, X2x, X2y, X2z, X3x, X3y, X3z = orbital_frame_nb(rx, ry, rz, vx, vy, vz, wE)
        A = dcm_OB[i]
        for j in range(3):
            cx, cy, cz = B[0, j], B[1, j], B[2, j]  # body axis x_j in Greenwich components
            A[0, j] = X1x * cx + X1y * cy + X1z * cz
            A[1, j] = X2x * cx + X2y * cy + X2z * cz
            A[2, j] = X3x * cx + X3y * cy + X3z * cz
        beta = math.asin(min(1.0, max(-1.0, A[1, 0])))
        gamma = math.atan2(-A[1, 2], A[1, 1])
        delta = math.atan2(-A[0, 0], -A[2, 0])
        # argument of latitude (frames.argument_of_latitude): Z3 = (ŷ3 × Z2)^, Z1 = Z2 × Z3
        z3x, z3y = -X2y, X2x
        qz = math.sqrt(z3x * z3x + z3y * z3y)
        z3x, z3y = z3x / qz, z3y / qz
        z1x, z1y, z1z = X2y * 0.0 - X2z * z3y, X2z * z3x - X2x * 0.0, X2x * z3y - X2y * z3x
        u = math.atan2(X3x * z1x + X3y * z1y + X3z * z1z, X3x * z3x + X3y * z3y) % two_pi
        delta_p = (delta + u + math.pi) % two_pi - math.pi
        s1, s2, s3 = w[W_S], w[W_S + 1], w[W_S + 2]
        s_B[i, 0], s_B[i, 1], s_B[i, 2] = s1, s2, s3
        theta = math.acos(min(1.0, max(-1.0, s2)))
        phi = math.asin(min(1.0, max(-1.0, sx * X2x + sy * X2y + sz * X2z)))
        om1, om2, om3 = yi[6], yi[7], yi[8]
        H1, H2, H3 = yi[9] * I1, yi[10] * I1, yi[11] * I1
        Hd1, Hd2, Hd3 = w[W_DH], w[W_DH + 1], w[W_DH + 2]
        # b(d) = G d + b_drag (microaccel.affine_terms)
        wx, wy, wz = w[W_DOMEGA], w[W_DOMEGA + 1], w[W_DOMEGA + 2]
        x1, x2, x3 = w[W_X], w[W_X + 1], w[W_X + 2]
        rb = math.sqrt(x1 * x1 + x2 * x2 + x3 * x3)
        xh1, xh2, xh3 = x1 / rb, x2 / rb, x3 / rb
        k = mu / rb ** 3
        diag = om1 * om1 + om2 * om2 + om3 * om3 - k
        g = G[i]
        g[0, 0] = diag - om1 * om1 + 3.0 * k * xh1 * xh1
        g[0, 1] = wz - om1 * om2 + 3.0 * k * xh1 * xh2
        g[0, 2] = -wy - om1 * om3 + 3.0 * k * xh1 * xh3
        g[1, 0] = -wz - om2 * om1 + 3.0 * k * xh2 * xh1
        g[1, 1] = diag - om2 * om2 + 3.0 * k * xh2 * xh2
        g[1, 2] = wx - om2 * om3 + 3.0 * k * xh2 * xh3
        g[2, 0] = wy - om3 * om1 + 3.0 * k * xh3 * xh1
        g[2, 1] = -wx - om3 * om2 + 3.0 * k * xh3 * xh2
        g[2, 2] = diag - om3 * om3 + 3.0 * k * xh3 * xh3
        sv = w[W_SV]
        bd1, bd2, bd3 = sv * w[W_VB], sv * w[W_VB + 1], sv * w[W_VB + 2]
        b_drag[i, 0], b_drag[i, 1], b_drag[i, 2] = bd1, bd2, bd3
        bb1 = g[0, 0] * d1 + g[0, 1] * d2 + g[0, 2] * d3 + bd1
        bb2 = g[1, 0] * d1 + g[1, 1] * d2 + g[1, 2] * d3 + bd2
        bb3 = g[2, 0] * d1 + g[2, 1] * d2 + g[2, 2] * d3 + bd3
        c = cols[:, i]
        c[0], c[1], c[2], c[3] = gamma * deg, delta * deg, delta_p * deg, beta * deg
        c[4], c[5], c[6] = theta * deg, phi * deg, u * deg
        c[7], c[8], c[9] = om1 * deg, om2 * deg, om3 * deg
        c[10], c[11], c[12] = H1, H2, H3
        c[13] = math.sqrt(H1 * H1 + H2 * H2 + H3 * H3)
        c[14], c[15], c[16] = Hd1, Hd2, Hd3
        c[17] = math.sqrt(Hd1 * Hd1 + Hd2 * Hd2 + Hd3 * Hd3)
        c[18], c[19], c[20] = bb1, bb2, bb3
        c[21] = math.sqrt(bb1 * bb1 + bb2 * bb2 + bb3 * bb3)
        c[22] = w[W_RHO]


@nb.njit(RW2(RO1, RO2, RO1, RO2, RO2), cache=True)
def attitude_terms_many_nb(t, y, p, orbit_rows, gost_table):
    """attitude_terms_nb at every output row: (N, W_LEN); p is the epoch's (GOST's d is set
    to the day of each instant, as in the run)."""
    out = np.empty((t.size, W_LEN))
    pl = p.copy()
    for i in range(t.size):
        pl[P_DOY] = day_of_year_nb(p[P_YEAR], p[P_DOY], p[P_SEC0] + t[i])
        attitude_terms_nb(t[i], y[i], pl, orbit_rows, gost_table, out[i])
    return out


def attitude_atol(rtol, I1_kg_m2):
    """Absolute tolerances of [b1, b2, ω, h] that go with rtol.

    B and ω at 0.01·rtol (rad, rad/s).  H = I1·h only integrates the control torque (it does
    not feed back), and the controlled modes (time constant 1/ξ) put rounding-level jitter into
    M_c that a tight H tolerance would make the integrator chase with sub-second steps; H is
    therefore held to 1e5·rtol N·m·s (1e-4 N·m·s at the default rtol, against |H| ~ 10–300).
    """
    return np.r_[np.full(6, 1e-2 * rtol), np.full(3, 1e-2 * rtol), np.full(3, 1e5 * rtol / I1_kg_m2)]

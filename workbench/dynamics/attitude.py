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
from workbench.numerics.kernel_types import F8, RO1, RO2, RW1, RW2, RW3, make, param_dtype, record_array, record_type, kernel
from workbench.environment.geodesy import height_one_step_m
from workbench.environment.sun import sun_ra_dec_nb
from workbench.environment.timescales import day_of_year_nb, gast_rad, gmst82_rad

# The attitude kernels' parameters, one record of floats (flags 0/1; kernel_types.make;
# built by simulate._kernel_params).
ATTITUDE_PARAMS = param_dtype(
    "I1_kg_m2",             # principal moments of inertia
    "I2_kg_m2",
    "I3_kg_m2",
    "R_m",                  # cylinder radius and length, plates' area (paper §1)
    "L_m",
    "S_b_m2",
    "z_c_m",                # centre of pressure offsets along x1 (cylinder, plates)
    "z_b_m",
    "mass_kg",
    "mu_m3_s2",             # the orbit's gravitational parameter
    "omega_E_rad_s",        # Earth's rotation rate
    "xi_1_s",               # the control's ξ
    "mode",                 # MODE_SOLAR or MODE_ORBITAL
    "omega0_rad_s",         # the orbit's mean motion (orbital mode's law (14))
    "sign1",                # ±1: the orbital target frame X3' = sign1 X3, X2' = sign2 X2
    "sign2",
    "jd0",                  # epoch: Julian date of its 0 h UTC, seconds after it
    "sec0_s",
    "doy",                  # GOST's d, the day of the instant (the driver restarts the
                            # integration at each 0 h UTC with the next day's d: trajectory.day_segments)
    "F107",                 # GOST's indices and its column's F0
    "F81",
    "Kp",
    "F0",
    "gravity_on",           # 1: the torque / term is on
    "aero_on",
    "control_on",
    "law8_n1n2",            # the factor of n1 n2 in law (8): 1 (paperfix), 2 as printed
    "year",                 # the epoch's year
    "cos_phi1",             # the GOST bulge lag φ1 of the column
    "sin_phi1",
    "sun_t0_s",             # the Sun table's first knot and spacing (``sun_table_nb``; 0: no table)
    "sun_dt_s",
    "rho_table_on",         # 1: the density along the orbit comes from a table of time (the
                            # gost_table argument then holds density_table rows: NRLMSIS 2.1 or
                            # observed indices, docs/model.md §12.4)
    "momentum_on",          # 1: momentum management (docs/model.md §14.3–14.4): the target of law
                            # (8) or (14) turned by the commanded angle cmd_rad + cmd_rate_rad_s (t −
                            # cmd_t0_s) (solar: ψ about the array normal Ox2; orbital: the pitch bias
                            # about Ox2); 0: the paper's laws, untouched
    "cmd_rad",
    "cmd_rate_rad_s",
    "cmd_t0_s",
)
ATTITUDE_PARAMS_T = record_type(ATTITUDE_PARAMS)
MODE_SOLAR = 0
MODE_ORBITAL = 1
N_STATE = 12

# The work area of the right-hand side and ``attitude_terms_nb``: one record (all body axes
# unless named).  The part that depends on t only (the orbit, the Sun, the frame, ρ:
# ``time_terms_nb``) is reused by ``attitude_rhs_nb`` at an unchanged t while t_on = 1 (set by
# attitude_stiff's integrator, whose last stages and next f share t + h).
WORK = np.dtype([
    ("domega_rad_s2", np.float64, (3,)),   # dω/dt
    ("dH_Nm", np.float64, (3,)),           # dH/dt
    ("M_c_Nm", np.float64, (3,)),          # control, gravity-gradient, aerodynamic torques
    ("M_g_Nm", np.float64, (3,)),
    ("M_a_Nm", np.float64, (3,)),
    ("x_m", np.float64, (3,)),             # x = Bᵀ r
    ("v_m_s", np.float64, (3,)),           # v = Bᵀ v_G (relative to the atmosphere)
    ("s", np.float64, (3,)),               # the Sun's unit vector
    ("n", np.float64, (3,)),               # the orbit normal X2
    ("rho_kg_m3", np.float64),             # density
    ("sv_1_s", np.float64),                # c ρ |v| = ρ (π R²|v1| + S_b|v2| + 2RL√(v2²+v3²))/m
    ("A", np.float64, (3, 3)),             # dcm_OB of the target frame
    ("rv_G", np.float64, (6,)),            # r_G (m), v_G (m/s), Greenwich axes
    ("s_G", np.float64, (3,)),             # the Sun, Greenwich axes
    ("r_m", np.float64),                   # |r|
    ("X_G", np.float64, (3, 3)),           # rows: the orbital frame X1, X2, X3, Greenwich axes
    ("t_key_s", np.float64),               # the t of the time-only part
    ("t_on", np.float64),                  # 1: reuse it when t == t_key_s; 0 (new_work): never
], align=True)
WORK_T = record_array(WORK)


def new_work(n=1):
    """A zeroed work area: n records (the right-hand side uses the first)."""
    return np.zeros(n, WORK)


def example_inputs():
    """Stand-ins of the attitude right-hand side's inputs with the types of a run's (a record of
    ATTITUDE_PARAMS; orbit rows, density, Sun table, work area as simulate.attitude_arrays makes
    them): what warmup.py compiles the step loops for ahead of the first run."""
    p = make(ATTITUDE_PARAMS, **{name: 0.0 for name in ATTITUDE_PARAMS.names})
    return p, (np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((4, 4)), new_work())


NO_SUN_TABLE = np.zeros((0, 4))   # the ``sun`` argument when the Sun is computed exactly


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


@kernel(nt.UniTuple(F8, 5)(ATTITUDE_PARAMS_T, F8))
def sun_exact_nb(p, t):
    """(u_x, u_y, u_z, cos GAST, sin GAST) at t: the Sun's unit vector in the true equator and
    equinox of date (Meeus, sun.py) and the Greenwich sidereal angle (timescales.py)."""
    sec = p.sec0_s + t
    ra, dec = sun_ra_dec_nb(p.jd0, sec)
    gst = gast_rad(p.jd0, sec)
    cd = math.cos(dec)
    return cd * math.cos(ra), cd * math.sin(ra), math.sin(dec), math.cos(gst), math.sin(gst)


@kernel(nt.UniTuple(F8, 5)(ATTITUDE_PARAMS_T, RO2, F8))
def sun_table_nb(p, sun, t):
    """``sun_exact_nb`` from the knot table ``sun`` (rows [u_x, u_y, u_z, Δψ cos ε] every
    p.sun_dt_s s from p.sun_t0_s, built by ``sun.sun_knots_nb``): cubic Lagrange interpolation of u
    and of the equation of the equinoxes on the four knots around t, GMST exact.

    Bound (docs/model.md §3 numbers): u and Δψ cos ε change with periods ≥ 13.7 days, so with
    knots every Δ = 3600 s the interpolation error, ≤ (9/16)/24 Δ⁴ max|f⁽⁴⁾|, is ≤ 4e-15 rad for u
    (f⁽⁴⁾ ~ n_sun⁴) and ≤ 4e-15 rad for the equation of the equinoxes (0.23″ at 2 L_moon);
    tests/test_timescales_sun.py holds 2e-14 rad against the exact path.
    """
    dt = p.sun_dt_s
    x = (t - p.sun_t0_s) / dt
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
    gst = gmst82_rad(p.jd0, p.sec0_s + t) + ee
    return ux, uy, uz, math.cos(gst), math.sin(gst)


@nb.njit(cache=True)
def time_terms_nb(t, p, doy, orbit_rows, gost_table, w, ux, uy, uz, cg, sg):
    """The part of ``terms_nb`` that depends on t alone: r_G, v_G, s_G, |r|, the orbital
    frame and ρ into the work record w (the costly part: dense output, geodetic height, GOST);
    doy: GOST's d at t."""
    # orbit at t from its dense output: r_G, v_G
    # n = 6 from the row width (a literal 6 would compile dense_eval_nb a second time)
    rv = w.rv_G
    dense_eval_nb(orbit_rows, (orbit_rows.shape[1] - 2) // (N_POLY + 1), t, rv[:])
    rx, ry, rz, vx, vy, vz = rv[0], rv[1], rv[2], rv[3], rv[4], rv[5]
    # Sun in Greenwich axes: u turned by the sidereal angle about ŷ3 (RA − GAST = longitude)
    sx, sy, sz = ux * cg + uy * sg, uy * cg - ux * sg, uz
    w.s_G[0], w.s_G[1], w.s_G[2] = sx, sy, sz
    # orbital frame: X3 = r̂, X2 = (r × v_abs)/|…|, X1 = X2 × X3; v_abs = v + ω_E ŷ3 × r
    wE = p.omega_E_rad_s
    r, X1x, X1y, X1z, X2x, X2y, X2z, X3x, X3y, X3z = orbital_frame_nb(rx, ry, rz, vx, vy, vz, wE)
    X = w.X_G
    w.r_m = r
    X[0, 0], X[0, 1], X[0, 2] = X1x, X1y, X1z
    X[1, 0], X[1, 1], X[1, 2] = X2x, X2y, X2z
    X[2, 0], X[2, 1], X[2, 2] = X3x, X3y, X3z
    # density (a function of the position, i.e. of t)
    rho = 0.0
    if p.aero_on != 0.0 and p.rho_table_on != 0.0:
        rho = table_eval_nb(gost_table, t)
    elif p.aero_on != 0.0:
        table = gost_table[0]
        # cos φ of the bulge apex (atmosphere_gost.cos_phi_apex_nb): the Sun's Greenwich
        # direction turned east by φ1, dotted with r̂
        c1, s1_ = p.cos_phi1, p.sin_phi1
        cphi = (rx * (sx * c1 - sy * s1_) + ry * (sy * c1 + sx * s1_) + rz * sz) / r
        rho = density_nb(height_one_step_m(rx, ry, rz) * 1e-3, cphi, doy, p.F107,
                         p.F81, p.Kp, p.F0, table)
    w.rho_kg_m3 = rho
    w.t_key_s = t   # whoever fills this part records its t (attitude_rhs_nb reuses it by that key)


@nb.njit(cache=True)
def state_terms_nb(y, p, w):
    """The rest of ``terms_nb``: torques and rates at y, given w from ``time_terms_nb``.

    Written with scalars only: this is the hot path (≈ 3e5 calls per paper run) and small
    temporary arrays would cost more than the arithmetic.
    """
    I1, I2, I3 = p.I1_kg_m2, p.I2_kg_m2, p.I3_kg_m2
    lam = I1 / I3
    mu_ = (I2 - I3) / I1
    # rows of B: b1, b2 from the state, b3 = b1 × b2
    b11, b12, b13, b21, b22, b23 = y[0], y[1], y[2], y[3], y[4], y[5]
    b31 = b12 * b23 - b13 * b22
    b32 = b13 * b21 - b11 * b23
    b33 = b11 * b22 - b12 * b21
    om1, om2, om3 = y[6], y[7], y[8]
    H1, H2, H3 = y[9] * I1, y[10] * I1, y[11] * I1
    rv, sG, X = w.rv_G, w.s_G, w.X_G
    rx, ry, rz, vx, vy, vz = rv[0], rv[1], rv[2], rv[3], rv[4], rv[5]
    sx, sy, sz = sG[0], sG[1], sG[2]
    r = w.r_m
    X1x, X1y, X1z = X[0, 0], X[0, 1], X[0, 2]
    X2x, X2y, X2z = X[1, 0], X[1, 1], X[1, 2]
    X3x, X3y, X3z = X[2, 0], X[2, 1], X[2, 2]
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
    g1, g2 = p.sign1, p.sign2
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
    if p.gravity_on != 0.0:
        k = 3.0 * p.mu_m3_s2 / r**5
        Mg1 = k * (I3 - I2) * x2 * x3
        Mg2 = k * (I1 - I3) * x3 * x1
        Mg3 = k * (I2 - I1) * x1 * x2
    # aerodynamic torque ρ v × |v|P and the drag factor of (1), (3)
    v1a = abs(v1)
    v2a = abs(v2)
    v23 = math.sqrt(v2 * v2 + v3 * v3)
    R, L, Sb = p.R_m, p.L_m, p.S_b_m2
    rho = w.rho_kg_m3
    Ma2 = Ma3 = 0.0
    if p.aero_on != 0.0:
        P1 = p.z_c_m * (math.pi * R * R * v1a + 2.0 * R * L * v23) + p.z_b_m * Sb * v2a
        Ma2 = rho * v3 * P1
        Ma3 = -rho * v2 * P1
    w.sv_1_s = rho * (math.pi * R * R * v1a + Sb * v2a + 2.0 * R * L * v23) / p.mass_kg
    # control torque M_c = I1 m, laws (8) and (14) (see control.py)
    m1 = m2 = m3 = 0.0
    if p.control_on != 0.0:
        xi = p.xi_1_s
        if p.momentum_on == 0.0:
            if p.mode == MODE_SOLAR:
                m1, m2, m3 = solar_control_nb(om1, om2, om3, s1, s3, n1, n2, n3, xi, lam, mu_,
                                              p.law8_n1n2)
            else:
                m1, m2, m3 = orbital_control_nb(om1, om2, om3, a21, a23, a32, a33,
                                                g2 * p.omega0_rad_s, xi, lam, mu_)
        else:   # the target turned by the commanded angle (w.t_key_s is this t)
            ang = p.cmd_rad + p.cmd_rate_rad_s * (w.t_key_s - p.cmd_t0_s)
            ca, sa = math.cos(ang), math.sin(ang)
            if p.mode == MODE_SOLAR:
                m1, m2, m3 = solar_control_turned_nb(om1, om2, om3, s1, s3, n1, n2, n3, xi, lam, mu_,
                                                     ca, sa)
            else:   # X3'' = cos θ X3' + sin θ X1': a''_3j = cos θ a_3j + sin θ a_1j (X2'' = X2')
                m1, m2, m3 = orbital_control_nb(om1, om2, om3, a21, a23, ca * a32 + sa * a12,
                                                ca * a33 + sa * a13, g2 * p.omega0_rad_s, xi, lam, mu_)
    Mc1, Mc2, Mc3 = I1 * m1, I1 * m2, I1 * m3
    # (7): I dω/dt = −ω × Iω + M_g + M_a + M_c;  (6): dH/dt = −ω × H − M_c
    dw, dH, A = w.domega_rad_s2, w.dH_Nm, w.A
    dw[0] = (-(I3 - I2) * om2 * om3 + Mg1 + Mc1) / I1
    dw[1] = (-(I1 - I3) * om3 * om1 + Mg2 + Ma2 + Mc2) / I2
    dw[2] = (-(I2 - I1) * om1 * om2 + Mg3 + Ma3 + Mc3) / I3
    dH[0] = -(om2 * H3 - om3 * H2) - Mc1
    dH[1] = -(om3 * H1 - om1 * H3) - Mc2
    dH[2] = -(om1 * H2 - om2 * H1) - Mc3
    _put3(w.M_c_Nm, Mc1, Mc2, Mc3)
    _put3(w.M_g_Nm, Mg1, Mg2, Mg3)
    _put3(w.M_a_Nm, 0.0, Ma2, Ma3)
    _put3(w.x_m, x1, x2, x3)
    _put3(w.v_m_s, v1, v2, v3)
    _put3(w.s, s1, s2, s3)
    _put3(w.n, n1, n2, n3)
    A[0, 0], A[0, 1], A[0, 2] = a11, a12, a13
    A[1, 0], A[1, 1], A[1, 2] = a21, a22, a23
    A[2, 0], A[2, 1], A[2, 2] = a31, a32, a33


@nb.njit(inline="always")
def _put3(a, x, y, z):
    a[0], a[1], a[2] = x, y, z


@nb.njit(cache=True)
def terms_at_nb(t, y, p, doy, orbit_rows, gost_table, w):
    """Fill the work record w with torques, rates and frame quantities at (t, y), the Sun and
    sidereal time evaluated exactly at t; doy: GOST's d at t."""
    ux, uy, uz, cg, sg = sun_exact_nb(p, t)
    time_terms_nb(t, p, doy, orbit_rows, gost_table, w, ux, uy, uz, cg, sg)
    state_terms_nb(y, p, w)


@kernel(nt.void(F8, RO1, ATTITUDE_PARAMS_T, RO2, RO2, WORK_T))
def attitude_terms_nb(t, y, p, orbit_rows, gost_table, work):
    """Fill work[0] (a ``WORK`` record) with torques, rates and frame quantities at (t, y),
    the Sun and sidereal time evaluated exactly at t."""
    terms_at_nb(t, y, p, p.doy, orbit_rows, gost_table, work[0])


@kernel(nt.void(F8, RO1, ATTITUDE_PARAMS_T, RO2, RO2, RO2, WORK_T, RW1))
def attitude_rhs_nb(t, y, p, orbit_rows, density, sun, work, out):
    """dy/dt for y = [b1, b2, ω, h = H/I1].  orbit_rows: the orbit's dense rows; density[0]:
    the packed GOST column (or density_table rows if p.rho_table_on); sun: the Sun's knot table
    (``sun_table_nb``, if p.sun_dt_s > 0 and it has 4 rows at least; else the Sun is computed
    exactly at every call); work[0]: the work record (no allocation per call)."""
    w = work[0]
    if not (w.t_on == 1.0 and w.t_key_s == t):
        if p.sun_dt_s > 0.0 and sun.shape[0] >= 4:
            ux, uy, uz, cg, sg = sun_table_nb(p, sun, t)
        else:
            ux, uy, uz, cg, sg = sun_exact_nb(p, t)
        time_terms_nb(t, p, p.doy, orbit_rows, density, w, ux, uy, uz, cg, sg)
    state_terms_nb(y, p, w)
    wE = p.omega_E_rad_s
    om = y[6:9]
    # Poisson (4): db1/dt = b1 × ω + ω_E b2, db2/dt = b2 × ω − ω_E b1
    out[0] = y[1] * om[2] - y[2] * om[1] + wE * y[3]
    out[1] = y[2] * om[0] - y[0] * om[2] + wE * y[4]
    out[2] = y[0] * om[1] - y[1] * om[0] + wE * y[5]
    out[3] = y[4] * om[2] - y[5] * om[1] - wE * y[0]
    out[4] = y[5] * om[0] - y[3] * om[2] - wE * y[1]
    out[5] = y[3] * om[1] - y[4] * om[0] - wE * y[2]
    dw, dH = w.domega_rad_s2, w.dH_Nm
    for k in range(3):
        out[6 + k] = dw[k]
        out[9 + k] = dH[k] / p.I1_kg_m2


# Columns of ``assemble_nb``'s output, in the order of the run's table (simulate.Run.df)
OUT_COLUMNS = ("gamma_deg", "delta_deg", "delta_prime_deg", "beta_deg", "theta_deg", "phi_deg",
               "u_deg", "omega1_deg_s", "omega2_deg_s", "omega3_deg_s", "H1_Nms", "H2_Nms",
               "H3_Nms", "H_norm_Nms", "Hdot1_Nm", "Hdot2_Nm", "Hdot3_Nm", "Hdot_norm_Nm",
               "b1_m_s2", "b2_m_s2", "b3_m_s2", "b_norm_m_s2", "rho_kg_m3")


# inputs read-only (as from attitude_rhs_nb): its callees time_terms_nb, state_terms_nb then
# compile once for both (a writable y or orbit_rows would be another specialisation of each)
@kernel(nt.void(RO1, RO2, ATTITUDE_PARAMS_T, RO2, RO2, RO1, RW2, RW3, RW2, RW3, RW3, RW2), nogil=True)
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
    work = new_work_nb()
    w = work[0]
    I1 = p.I1_kg_m2
    wE = p.omega_E_rad_s
    mu = p.mu_m3_s2
    d1, d2, d3 = point[0], point[1], point[2]
    for i in range(t.size):
        yi = y[i]
        doy = day_of_year_nb(p.year, p.doy, p.sec0_s + t[i])
        terms_at_nb(t[i], yi, p, doy, orbit_rows, gost_table, w)
        b11, b12, b13, b21, b22, b23 = yi[0], yi[1], yi[2], yi[3], yi[4], yi[5]
        b31 = b12 * b23 - b13 * b22
        b32 = b13 * b21 - b11 * b23
        b33 = b11 * b22 - b12 * b21
        B = dcm_GB[i]
        B[0, 0], B[0, 1], B[0, 2] = b11, b12, b13
        B[1, 0], B[1, 1], B[1, 2] = b21, b22, b23
        B[2, 0], B[2, 1], B[2, 2] = b31, b32, b33
        rv, sG = w.rv_G, w.s_G
        rx, ry, rz, vx, vy, vz = rv[0], rv[1], rv[2], rv[3], rv[4], rv[5]
        sx, sy, sz = sG[0], sG[1], sG[2]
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
        s1, s2, s3 = w.s[0], w.s[1], w.s[2]
        s_B[i, 0], s_B[i, 1], s_B[i, 2] = s1, s2, s3
        theta = math.acos(min(1.0, max(-1.0, s2)))
        phi = math.asin(min(1.0, max(-1.0, sx * X2x + sy * X2y + sz * X2z)))
        om1, om2, om3 = yi[6], yi[7], yi[8]
        H1, H2, H3 = yi[9] * I1, yi[10] * I1, yi[11] * I1
        Hd1, Hd2, Hd3 = w.dH_Nm[0], w.dH_Nm[1], w.dH_Nm[2]
        # b(d) = G d + b_drag (microaccel.affine_terms)
        wx, wy, wz = w.domega_rad_s2[0], w.domega_rad_s2[1], w.domega_rad_s2[2]
        x1, x2, x3 = w.x_m[0], w.x_m[1], w.x_m[2]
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
        sv, vb = w.sv_1_s, w.v_m_s
        bd1, bd2, bd3 = sv * vb[0], sv * vb[1], sv * vb[2]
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
        c[22] = w.rho_kg_m3


@nb.njit(cache=True)
def new_work_nb(n=1):
    """``new_work`` inside kernels."""
    return np.zeros(n, WORK)


@kernel(WORK_T(RO1, RO2, ATTITUDE_PARAMS_T, RO2, RO2))
def attitude_terms_many_nb(t, y, p, orbit_rows, gost_table):
    """attitude_terms_nb at every output row: N ``WORK`` records (out["x_m"]: (N, 3), ...); p
    is the epoch's (GOST's d is set to the day of each instant, as in the run)."""
    out = new_work_nb(t.size)
    for i in range(t.size):
        doy = day_of_year_nb(p.year, p.doy, p.sec0_s + t[i])
        terms_at_nb(t[i], y[i], p, doy, orbit_rows, gost_table, out[i])
    return out


def attitude_atol(rtol, I1_kg_m2):
    """Absolute tolerances of [b1, b2, ω, h] that go with rtol.

    B and ω at 0.01·rtol (rad, rad/s).  H = I1·h only integrates the control torque (it does
    not feed back), and the controlled modes (time constant 1/ξ) put rounding-level jitter into
    M_c that a tight H tolerance would make the integrator chase with sub-second steps; H is
    therefore held to 1e5·rtol N·m·s (1e-4 N·m·s at the default rtol, against |H| ~ 10–300).
    """
    return np.r_[np.full(6, 1e-2 * rtol), np.full(3, 1e-2 * rtol), np.full(3, 1e5 * rtol / I1_kg_m2)]

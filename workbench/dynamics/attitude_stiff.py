"""Rodas5P (Steinebach 2023), an L-stable Rosenbrock method, for the attitude equations.

Why: in the controlled modes the closed loop has eigenvalues ≈ −ξ(1 ± i) (ξ = 0.2 1/s solar),
while the forced solution after the transient moves on the time scale of the orbit (ω0 ≈ 1.1e-3
rad/s).  DOP853 must resolve the fast mode for accuracy (8,500 steps/day, h ξ ≈ 1.85); a
linearly implicit method with the 12×12 Jacobian of the right-hand side damps the fast mode
whatever h ξ and takes its steps from the slow forcing.

Method: s = 8 stages in the transformed ("Rodas") form of Hairer & Wanner, *Solving ODEs II*,
§IV.7 (Rosenbrock methods, implementation with transformed variables), W = I/(γh) − J:

    W k_i = f(t + c_i h, y + Σ_j a_ij k_j) + h d_i ∂f/∂t + Σ_j (c_ij / h) k_j,   i = 1..s,
    y_new = y + Σ_j a_sj k_j + k_s            (stiffly accurate),   error estimate = k_s,

order 5, embedded order 4, and a continuous extension of order 4,

    y(t + θh) = (1 − θ) y + θ (y_new + (1 − θ)(q1 + θ (q2 + θ q3))),   q_m = Σ_i H_mi k_i.

Coefficients (``numerics.tableaux``): G. Steinebach, "Construction of Rosenbrock–Wanner method
Rodas5P and numerical benchmarks within the Julia Differential Equations package", BIT Numer.
Math. 63, 27 (2023), as tabulated in OrdinaryDiffEq.jl (``Rodas5PTableau``).  (Rodas4 of rodas.f, order 4(3), was
tried and needs 16,000 steps/day in solar mode at rtol 1e-9: its error constant is far larger.)

The Jacobian J = ∂f/∂y is analytic (``attitude_jacobian_nb``: the right-hand side of
attitude.py differentiated term by term) or by forward differences; ∂f/∂t by a central
difference (the explicit time dependence runs through the orbit's dense output, the Sun and the
sidereal time).  Each accepted step stores one dense row [t, h, y (n), y_new (n), q1, q2, q3]
(62 floats = 496 B per step for the attitude, against DOP853's 98 = 784 B).  After each step,
and at every interpolated instant, the rows b1, b2 of B are put back on BBᵀ = I
(``_orthonormalise``).

``simulate.simulate`` integrates the solar mode with the control on by this method (``suited``)
at ``attitude_tolerances(strict=True)``; ``study.simulate.simulate_rodas5p`` runs it on any mode at chosen
tolerances and ``simulate_dop853`` the same set-up by DOP853, the two compared in the tests.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
from numba.extending import intrinsic
import numpy as np

from workbench.dynamics import attitude as att
from workbench.dynamics import integrator
from workbench.dynamics.attitude import (ATTITUDE_PARAMS, ATTITUDE_PARAMS_T, MODE_SOLAR, attitude_atol,
                                         attitude_rhs_nb, attitude_terms_nb)
from workbench.numerics.dense import RodasDense, rodas_eval_row_nb
from workbench.numerics.kernel_types import call_parts, call_unpacked, make, param_dtype, record_type
from workbench.numerics.steps import (STATUS_MAX_STEPS, STATUS_NONFINITE, STATUS_OK, STATUS_SINGULAR,  # noqa: F401
                                      STATUS_STEP_TOO_SMALL, STATUS_TEXT, err_norm_nb, finite_nb,
                                      lu_block_nb, lu_block_solve_nb, min_step_nb, step_end_nb)
from workbench.numerics.tableaux import (MIN_FACTOR, R5P_A, R5P_C, R5P_CT, R5P_D, R5P_GAMMA, R5P_H,
                                         R5P_MAX_FACTOR, R5P_ORDER, SAFETY)

JAC_ANALYTIC = 0
JAC_FD = 1

RTOL_FACTOR = 10.0        # rtol of this method = RTOL_FACTOR × Params.rtol (see attitude_tolerances)

DT_FD = 0.01             # s, central difference for ∂f/∂t (error (DT ω0)²/6 ≈ 2e-11 relative)


# ---------------------------------------------------------------------------------------
# Right-hand sides and Jacobians, chosen by the type of the parameters p (numba caches no
# function arguments): ATTITUDE_PARAMS with args = (orbit rows, density, Sun table, work);
# LINEAR_PARAMS with args = (A, G)
# ---------------------------------------------------------------------------------------

# y' = A y + g_c cos(ω t) + g_s sin(ω t): a test problem with an exact solution (args = (A, G),
# G's columns g_c, g_s)
LINEAR_PARAMS = param_dtype("omega_rad_s")
LINEAR_PARAMS_T = record_type(LINEAR_PARAMS)


def linear_params(omega_rad_s):
    """The parameters of the linear test problem."""
    return make(LINEAR_PARAMS, omega_rad_s=omega_rad_s)


@nb.njit(cache=True)
def _linear_rhs(t, y, p, A, G, out):
    w = p.omega_rad_s
    c, s = math.cos(w * t), math.sin(w * t)
    n = y.size
    for i in range(n):
        acc = G[i, 0] * c + G[i, 1] * s
        for j in range(n):
            acc += A[i, j] * y[j]
        out[i] = acc


@intrinsic
def _rhs(typingctx, t, y, p, args, out):
    """The model's right-hand side, chosen by the type of p (kernel_types.call_unpacked)."""
    if p == ATTITUDE_PARAMS_T:
        return call_unpacked(typingctx, attitude_rhs_nb, t, y, p, args, out)
    if p == LINEAR_PARAMS_T:
        return call_unpacked(typingctx, _linear_rhs, t, y, p, args, out)
    return None


@nb.njit(inline="always")   # inlined where it is called: not compiled and linked on its own
def _jac_fd(t, y, f0, p, args, J, ytmp, ftmp):
    """Forward differences, step √ε·max(|y_j|, 1e-3)."""
    n = y.size
    for j in range(n):
        ytmp[j] = y[j]
    for j in range(n):
        d = 1.4901161193847656e-08 * max(abs(y[j]), 1e-3)
        ytmp[j] = y[j] + d
        d = ytmp[j] - y[j]
        _rhs(t, ytmp, p, args, ftmp)
        for i in range(n):
            J[i, j] = (ftmp[i] - f0[i]) / d
        ytmp[j] = y[j]


@nb.njit(inline="always")
def _dfdt(t, y, p, args, ft, f1, f2, t_lo, t_hi):
    """Central difference (one-sided at the ends of the orbit's span)."""
    lo = max(t - DT_FD, t_lo)
    hi = min(t + DT_FD, t_hi)
    _rhs(lo, y, p, args, f1)
    _rhs(hi, y, p, args, f2)
    for i in range(y.size):
        ft[i] = (f2[i] - f1[i]) / (hi - lo)


@nb.njit(cache=True)
def _linear_jacobian(A, J):
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            J[i, j] = A[i, j]


@intrinsic
def _exact_jacobian(typingctx, y, p, args, J, S):
    """J = ∂f/∂y of the model, chosen by the type of p (kernel_types.call_parts): the linear
    test problem's matrix args[0]; the attitude's analytic Jacobian from args[3][0], the work
    record of ``attitude_terms_nb(t, y)`` (the caller's last right-hand side was f(t, y))."""
    if p == LINEAR_PARAMS_T:
        return call_parts(typingctx, _linear_jacobian, (y, p, args, J, S), ((2, 0), 3))
    if p == ATTITUDE_PARAMS_T:
        return call_parts(typingctx, attitude_jacobian_from_terms_nb, (y, p, args, J, S), (0, 1, (2, 3, 0), 3, 4))
    return None


# ---------------------------------------------------------------------------------------
# Analytic Jacobian of attitude.attitude_rhs_nb
# ---------------------------------------------------------------------------------------

@nb.njit(cache=True)
def _dbody(U1, U2, U3, y, D):
    """D (3×6) = ∂u/∂(b1, b2) of u = Bᵀ U (U a Greenwich vector), with b3 = b1 × b2:
    ∂u/∂b1 = U1 I − U3 [b2]×,  ∂u/∂b2 = U2 I + U3 [b1]×."""
    a1, a2, a3 = y[0], y[1], y[2]
    c1, c2, c3 = y[3], y[4], y[5]
    # [b2]× and [b1]× row by row
    D[0, 0], D[0, 1], D[0, 2] = U1, U3 * c3, -U3 * c2
    D[1, 0], D[1, 1], D[1, 2] = -U3 * c3, U1, U3 * c1
    D[2, 0], D[2, 1], D[2, 2] = U3 * c2, -U3 * c1, U1
    D[0, 3], D[0, 4], D[0, 5] = U2, -U3 * a3, U3 * a2
    D[1, 3], D[1, 4], D[1, 5] = U3 * a3, U2, -U3 * a1
    D[2, 3], D[2, 4], D[2, 5] = -U3 * a2, U3 * a1, U2


@nb.njit(cache=True)
def attitude_jacobian_from_terms_nb(y, p, w, J, S):
    """J = ∂f/∂y (12×12) of ``attitude.attitude_rhs_nb`` at (t, y), given w = the work record
    that ``attitude_terms_nb(t, y, ...)`` filled (r_G, v_G, s_G, ρ).  Term by term: Poisson (4),
    Euler (7) with M_g, M_a and M_c (laws (8), (14)), the gyro equation (6).  The density, the
    orbit and the Sun do not depend on y; sign(v1), sign(v2) of M_a are taken at y (the kinks
    of |v1|, |v2| have no derivative).  S: scratch (8, 3, 9), so that a step allocates nothing."""
    I1, I2, I3 = p.I1_kg_m2, p.I2_kg_m2, p.I3_kg_m2
    lam = I1 / I3
    mu_ = (I2 - I3) / I1
    wE = p.omega_E_rad_s
    om1, om2, om3 = y[6], y[7], y[8]
    h1, h2, h3 = y[9], y[10], y[11]
    for i in range(12):
        for j in range(12):
            J[i, j] = 0.0
    # Poisson (4)
    J[0, 1], J[0, 2], J[0, 3], J[0, 7], J[0, 8] = om3, -om2, wE, -y[2], y[1]
    J[1, 2], J[1, 0], J[1, 4], J[1, 6], J[1, 8] = om1, -om3, wE, y[2], -y[0]
    J[2, 0], J[2, 1], J[2, 5], J[2, 7], J[2, 6] = om2, -om1, wE, y[0], -y[1]
    J[3, 4], J[3, 5], J[3, 0], J[3, 8], J[3, 7] = om3, -om2, -wE, y[4], -y[5]
    J[4, 5], J[4, 3], J[4, 1], J[4, 6], J[4, 8] = om1, -om3, -wE, y[5], -y[3]
    J[5, 3], J[5, 4], J[5, 2], J[5, 7], J[5, 6] = om2, -om1, -wE, y[3], -y[4]
    # Greenwich vectors: r, v, s and the orbital frame X1, X2, X3 (as in attitude_terms_nb)
    rv, sG = w.rv_G, w.s_G
    rx, ry, rz, vx, vy, vz = rv[0], rv[1], rv[2], rv[3], rv[4], rv[5]
    sx, sy, sz = sG[0], sG[1], sG[2]
    r, X1x, X1y, X1z, X2x, X2y, X2z, X3x, X3y, X3z = att.orbital_frame_nb(rx, ry, rz, vx, vy, vz, wE)
    b = y
    b31 = b[1] * b[5] - b[2] * b[4]
    b32 = b[2] * b[3] - b[0] * b[5]
    b33 = b[0] * b[4] - b[1] * b[3]
    x1 = b[0] * rx + b[3] * ry + b31 * rz
    x2 = b[1] * rx + b[4] * ry + b32 * rz
    x3 = b[2] * rx + b[5] * ry + b33 * rz
    v1 = b[0] * vx + b[3] * vy + b31 * vz
    v2 = b[1] * vx + b[4] * vy + b32 * vz
    v3 = b[2] * vx + b[5] * vy + b33 * vz
    n1 = b[0] * X2x + b[3] * X2y + b31 * X2z
    n2 = b[1] * X2x + b[4] * X2y + b32 * X2z
    n3 = b[2] * X2x + b[5] * X2y + b33 * X2z
    Dx, Dv, Ds, Dn, D3 = S[0, :, :6], S[1, :, :6], S[2, :, :6], S[3, :, :6], S[4, :, :6]
    _dbody(rx, ry, rz, y, Dx)
    _dbody(vx, vy, vz, y, Dv)
    _dbody(sx, sy, sz, y, Ds)
    _dbody(X2x, X2y, X2z, y, Dn)
    _dbody(X3x, X3y, X3z, y, D3)
    # external torques M_g + M_a (N m) by b1, b2
    dMe = S[5, :, :6]
    dMe[:, :] = 0.0
    if p.gravity_on != 0.0:
        k = 3.0 * p.mu_m3_s2 / r**5
        for c in range(6):
            dMe[0, c] = k * (I3 - I2) * (x3 * Dx[1, c] + x2 * Dx[2, c])
            dMe[1, c] = k * (I1 - I3) * (x1 * Dx[2, c] + x3 * Dx[0, c])
            dMe[2, c] = k * (I2 - I1) * (x2 * Dx[0, c] + x1 * Dx[1, c])
    if p.aero_on != 0.0:
        rho = w.rho_kg_m3
        R, L, Sb = p.R_m, p.L_m, p.S_b_m2
        v23 = math.sqrt(v2 * v2 + v3 * v3)
        P1 = p.z_c_m * (math.pi * R * R * abs(v1) + 2.0 * R * L * v23) + p.z_b_m * Sb * abs(v2)
        sg1 = 1.0 if v1 > 0 else (-1.0 if v1 < 0 else 0.0)
        sg2 = 1.0 if v2 > 0 else (-1.0 if v2 < 0 else 0.0)
        for c in range(6):
            dv23 = (v2 * Dv[1, c] + v3 * Dv[2, c]) / v23 if v23 > 0.0 else 0.0
            dP1 = (p.z_c_m * (math.pi * R * R * sg1 * Dv[0, c] + 2.0 * R * L * dv23)
                   + p.z_b_m * Sb * sg2 * Dv[1, c])
            dMe[1, c] += rho * (P1 * Dv[2, c] + v3 * dP1)
            dMe[2, c] -= rho * (P1 * Dv[1, c] + v2 * dP1)
    # control m = M_c / I1 (1/s²) by (b1, b2, ω)
    dm = S[6]
    dm[:, :] = 0.0
    if p.control_on != 0.0:
        xi = p.xi_1_s
        xi2 = xi * xi
        c2 = (1.0 + lam * mu_) / lam
        c3 = 1.0 / lam
        if p.momentum_on != 0.0:   # the turned targets of attitude.state_terms_nb
            ang = p.cmd_rad + p.cmd_rate_rad_s * (w.t_key_s - p.cmd_t0_s)
            ca, sa = math.cos(ang), math.sin(ang)
            if p.mode == MODE_SOLAR:
                q = ca * n1 + sa * n3
                for c in range(6):
                    dq = ca * Dn[0, c] + sa * Dn[2, c]
                    dm[0, c] = xi2 * (Ds[2, c] + sa * (q * Dn[1, c] + n2 * dq))
                    dm[1, c] = -c2 * xi2 * (dq * (sa * n1 - ca * n3) + q * (sa * Dn[0, c] - ca * Dn[2, c]))
                    dm[2, c] = -c3 * xi2 * (Ds[0, c] + ca * (dq * n2 + q * Dn[1, c]))
                dm[0, 6] = -2.0 * xi
                dm[1, 7] = -c2 * 2.0 * xi
                dm[2, 8] = -c3 * 2.0 * xi
            else:
                g1, g2 = p.sign1, p.sign2
                D1 = S[7, :, :6]
                _dbody(X1x, X1y, X1z, y, D1)
                for c in range(6):
                    dm[0, c] = xi2 * g2 * Dn[2, c]
                    dm[1, c] = -c2 * xi2 * g1 * (ca * D3[2, c] + sa * g2 * D1[2, c])
                    dm[2, c] = -c3 * xi2 * (g2 * Dn[0, c] - g1 * (ca * D3[1, c] + sa * g2 * D1[1, c]))
                dm[0, 6] = -2.0 * xi
                dm[1, 7] = -c2 * 2.0 * xi
                dm[2, 8] = -c3 * 2.0 * math.sqrt(2.0) * xi
        elif p.mode == MODE_SOLAR:
            kn = p.law8_n1n2
            for c in range(6):
                dm[0, c] = xi2 * Ds[2, c]
                dm[1, c] = c2 * xi2 * (n3 * Dn[0, c] + n1 * Dn[2, c])
                dm[2, c] = -c3 * xi2 * (Ds[0, c] + kn * (n2 * Dn[0, c] + n1 * Dn[1, c]))
            dm[0, 6] = -2.0 * xi
            dm[1, 7] = -c2 * 2.0 * xi
            dm[2, 8] = -c3 * 2.0 * xi
        else:
            g1, g2 = p.sign1, p.sign2
            for c in range(6):
                dm[0, c] = xi2 * g2 * Dn[2, c]                       # a23 = g2 n3
                dm[1, c] = -c2 * xi2 * g1 * D3[2, c]                 # a33 = g1 X3·x3
                dm[2, c] = -c3 * xi2 * (g2 * Dn[0, c] - g1 * D3[1, c])  # a21 − a32
            dm[0, 6] = -2.0 * xi
            dm[1, 7] = -c2 * 2.0 * xi
            dm[2, 8] = -c3 * 2.0 * math.sqrt(2.0) * xi
    # Euler (7): dω_i/dt = (gyroscopic + M_g + M_a + I1 m_i) / I_i
    Iv = (I1, I2, I3)
    for i in range(3):
        for c in range(6):
            J[6 + i, c] = (dMe[i, c] + I1 * dm[i, c]) / Iv[i]
        for c in range(6, 9):
            J[6 + i, c] = I1 * dm[i, c] / Iv[i]
    J[6, 7] += -(I3 - I2) * om3 / I1
    J[6, 8] += -(I3 - I2) * om2 / I1
    J[7, 6] += -(I1 - I3) * om3 / I2
    J[7, 8] += -(I1 - I3) * om1 / I2
    J[8, 6] += -(I2 - I1) * om2 / I3
    J[8, 7] += -(I2 - I1) * om1 / I3
    # gyro system (6) in h = H/I1: dh/dt = −ω × h − m
    for i in range(3):
        for c in range(9):
            J[9 + i, c] = -dm[i, c]
    J[9, 7] -= h3
    J[9, 8] += h2
    J[9, 10], J[9, 11] = om3, -om2
    J[10, 8] -= h1
    J[10, 6] += h3
    J[10, 9], J[10, 11] = -om3, om1
    J[11, 6] -= h2
    J[11, 7] += h1
    J[11, 9], J[11, 10] = om2, -om1


@nb.njit(cache=True)
def attitude_jacobian_nb(t, y, p, orbit_rows, gost_table, work, J):
    """J = ∂f/∂y (12×12) of ``attitude.attitude_rhs_nb`` at (t, y); work: a work area (attitude.new_work)."""
    attitude_terms_nb(t, y, p, orbit_rows, gost_table, work)
    attitude_jacobian_from_terms_nb(y, p, work[0], J, np.empty((8, 3, 9)))


# ---------------------------------------------------------------------------------------
# The integrator
# ---------------------------------------------------------------------------------------

@nb.njit(cache=True)
def _orthonormalise(y):
    """Put the rows b1, b2 of B = dcm_GB back on BBᵀ = I: one Newton–Schulz step of the polar
    decomposition, X ← (3 I − X Xᵀ) X / 2 for X = [b1; b2] (the nearest orthonormal pair; the
    residual δ of BBᵀ = I + δ becomes O(δ²)).  The Poisson equations (4) keep BBᵀ exactly; a
    Rosenbrock step does not (its drift is a local-error-sized shear/stretch of B that no term
    of the model damps and that, left alone, accumulates step after step)."""
    n11 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2]
    n22 = y[3] * y[3] + y[4] * y[4] + y[5] * y[5]
    n12 = y[0] * y[3] + y[1] * y[4] + y[2] * y[5]
    g11, g22, g12 = 0.5 * (3.0 - n11), 0.5 * (3.0 - n22), -0.5 * n12
    for k in range(3):
        a, b = y[k], y[3 + k]
        y[k] = g11 * a + g12 * b
        y[3 + k] = g12 * a + g22 * b


@nb.njit(cache=True)
def _orthonormalise_rows(y):
    for k in range(y.shape[0]):
        _orthonormalise(y[k])


@nb.njit(cache=True, nogil=True)
def rosenbrock_nb(jac_kind, gamma, A, C, CT, D, H, order, t0, y0, t_bound, rtol, atol,
                  max_step, first_step, fixed_step, t_out, p, args, max_steps, t_lo, t_hi, attitude):
    """Integrate from t0 to t_bound; returns (status, t_reached, y_out, n_out, rows, n_rows,
    nfev, njev).  ``fixed_step`` > 0: constant steps, no error control (order tests).
    t_lo, t_hi: the span where the right-hand side may be evaluated (∂f/∂t difference).
    attitude: 1 for the attitude state (block-triangular iteration matrix, B kept orthonormal)."""
    n = y0.size
    s_n = A.shape[0]
    width = 2 + 5 * n
    cap = 1024
    rows = np.empty((cap, width))
    y_out = np.full((t_out.size, n), np.nan)
    K = np.empty((s_n, n))
    Ch = np.empty(s_n)
    S = np.empty((8, 3, 9))
    y = y0.copy()
    f = np.empty(n)
    ft = np.empty(n)
    ftmp = np.empty(n)
    ftmp2 = np.empty(n)
    u = np.empty(n)
    rhs = np.empty(n)
    y_new = np.empty(n)
    J = np.empty((n, n))
    M = np.empty((n, n))
    piv = np.empty(n, np.int64)
    # the attitude's iteration matrix is block lower triangular (h = H/I1 does not feed back
    # into b1, b2, ω: the first 9 columns of J's last 3 rows are the only coupling); others: full
    n1 = 9 if (attitude and n == 12) else n
    _rhs(t0, y, p, args, f)
    nfev = 1
    njev = 0
    t = t0
    k_out = 0
    while k_out < t_out.size and t_out[k_out] <= t0:
        for j in range(n):   # elementwise (see the rows below)
            y_out[k_out, j] = y0[j]
        k_out += 1
    if not finite_nb(f):
        return STATUS_NONFINITE, t, y_out, k_out, rows[:0], 0, nfev, njev
    err_exp = -1.0 / order
    if fixed_step > 0.0:
        h_abs = fixed_step
    elif first_step > 0.0:
        h_abs = first_step
    else:
        # Hairer–Wanner's starting-step heuristic (as in SciPy's select_initial_step)
        d0 = 0.0
        d1 = 0.0
        for j in range(n):
            sc = atol[j] + abs(y[j]) * rtol
            d0 += (y[j] / sc) ** 2
            d1 += (f[j] / sc) ** 2
        d0 = math.sqrt(d0 / n)
        d1 = math.sqrt(d1 / n)
        h_abs = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h_abs = min(h_abs, t_bound - t0, max_step)
    n_rows = 0
    status = STATUS_OK
    while t < t_bound:
        if n_rows >= max_steps:
            status = STATUS_MAX_STEPS
            break
        # Jacobian and ∂f/∂t at the start of the step (kept through rejections)
        if attitude and jac_kind == JAC_FD:   # (the linear test problem's is always exact)
            _jac_fd(t, y, f, p, args, J, ftmp, ftmp2)
            nfev += n
        else:
            _exact_jacobian(y, p, args, J, S)
        _dfdt(t, y, p, args, ft, ftmp, ftmp2, t_lo, t_hi)
        nfev += 2
        njev += 1
        min_step = min_step_nb(t)
        h_abs = min(h_abs, max_step)
        rejected = False
        while True:
            if h_abs < min_step:
                status = STATUS_STEP_TOO_SMALL
                break
            t_new, h = step_end_nb(t, h_abs, t_bound)
            # M = I/(γh) − J, factorised
            gh = 1.0 / (gamma * h)
            for i in range(n):
                for j in range(n):
                    M[i, j] = -J[i, j]
                M[i, i] += gh
            if not lu_block_nb(M, piv, n1):
                status = STATUS_SINGULAR
                break
            for st in range(s_n):
                if st == 0:
                    for j in range(n):
                        rhs[j] = f[j]
                else:
                    for j in range(n):
                        acc = y[j]
                        for q in range(st):
                            acc += A[st, q] * K[q, j]
                        u[j] = acc
                    _rhs(t + CT[st] * h, u, p, args, rhs)
                    nfev += 1
                hd = h * D[st]
                for q in range(st):
                    Ch[q] = C[st, q] / h
                for j in range(n):
                    acc = rhs[j] + hd * ft[j]
                    for q in range(st):
                        acc += Ch[q] * K[q, j]
                    K[st, j] = acc
                lu_block_solve_nb(M, piv, n1, K[st])
            for j in range(n):
                y_new[j] = u[j] + K[s_n - 1, j]
            err = err_norm_nb(K[s_n - 1], y, y_new, rtol, atol)
            if attitude:
                _orthonormalise(y_new)
            if not math.isfinite(err):
                status = STATUS_NONFINITE
                break
            if fixed_step > 0.0:
                break
            if err < 1.0:
                factor = R5P_MAX_FACTOR if err == 0.0 else min(R5P_MAX_FACTOR, SAFETY * err ** err_exp)
                if rejected:
                    factor = min(1.0, factor)
                h_abs = h * factor
                break
            h_abs = h * max(MIN_FACTOR, SAFETY * err ** err_exp)
            rejected = True
        if status != STATUS_OK:
            break
        if n_rows == cap:
            cap *= 2
            grown = np.empty((cap, width))
            for i in range(n_rows):   # elementwise: a slice assignment compiles numba's shape-error message
                for j in range(width):
                    grown[i, j] = rows[i, j]
            rows = grown
        row = rows[n_rows]
        row[0] = t
        row[1] = h
        for j in range(n):
            row[2 + j] = y[j]
            row[2 + n + j] = y_new[j]
            for m in range(3):
                acc = 0.0
                for q in range(s_n):
                    acc += H[m, q] * K[q, j]
                row[2 + (2 + m) * n + j] = acc
        n_rows += 1
        while k_out < t_out.size and t_out[k_out] <= t_new:
            rodas_eval_row_nb(row, n, t_out[k_out], y_out[k_out])
            if attitude:
                _orthonormalise(y_out[k_out])
            k_out += 1
        t = t_new
        for j in range(n):
            y[j] = y_new[j]
        _rhs(t, y, p, args, f)
        nfev += 1
        if not finite_nb(f):
            status = STATUS_NONFINITE
            break
    return status, t, y_out, k_out, rows[:n_rows].copy(), n_rows, nfev, njev


@dataclass(frozen=True)
class RosenbrockDense(RodasDense):
    """A Rodas5P run's continuous extension (numerics.dense.RodasDense) with its B kept
    orthonormal and the run's Jacobian count."""

    orthonormalise: bool = False   # attitude state: put b1, b2 back on BBᵀ = I (see _orthonormalise)
    njev: int = 0                  # Jacobian evaluations of the run (one per step attempt series)

    def _evaluate(self, t_arr, out):
        super()._evaluate(t_arr, out)
        if self.orthonormalise:
            _orthonormalise_rows(out)


def solve(y0, t_out, p, arrays, *, t0=0.0, t_end=None, rtol=1e-9, atol=1e-11,
          max_step=np.inf, first_step=0.0, max_steps=10_000_000, jacobian="analytic",
          fixed_step=0.0):
    """Run Rodas5P; returns (status, t_reached, y_out, n_out, RosenbrockDense, nfev) like
    ``integrator.solve`` (p: attitude.ATTITUDE_PARAMS with its arrays (orbit rows, density,
    Sun table, work), or LINEAR_PARAMS with (A, G); status codes 0–3 as there, 4: singular matrix).  nfev
    counts right-hand sides (stages, ∂f/∂t differences, and the forward-difference Jacobian's
    columns when ``jacobian="fd"``)."""
    if jacobian not in ("analytic", "fd"):
        raise ValueError(f"jacobian={jacobian!r} must be 'analytic' or 'fd'")
    kind = getattr(p, "dtype", None)
    if not (isinstance(p, np.void) and kind in (ATTITUDE_PARAMS, LINEAR_PARAMS)):
        raise ValueError(f"p={p!r} must be a record of attitude.ATTITUDE_PARAMS or attitude_stiff.LINEAR_PARAMS")
    if not (np.isfinite(rtol) and 0 < rtol < 1):
        raise ValueError(f"rtol={rtol} must be within (0, 1)")
    y0 = integrator._writable(y0)         # writable C float64 whatever was passed: one signature
    t_out = integrator._writable(t_out)
    if t_end is None:
        t_end = float(t_out[-1])
    atol_v = np.broadcast_to(np.asarray(atol, dtype=np.float64), y0.shape).copy()
    if not np.all(atol_v > 0):
        raise ValueError(f"atol={atol!r} must be > 0")
    args = integrator.kernel_args(arrays)
    attitude = kind == ATTITUDE_PARAMS
    if attitude:
        # ∂f/∂t differences stay inside the orbit's dense output
        rows_o = args[0]
        t_lo, t_hi = float(rows_o[0, 0]), float(rows_o[-1, 0] + rows_o[-1, 1])
        # four stages and the next step's f share t + h: the right-hand side keeps its
        # time-only part (orbit, Sun, frame, ρ) there; the key is cleared because p (GOST's d)
        # changes between calls at the same t
        work = args[3]
        work["t_on"][0], work["t_key_s"][0] = 1.0, np.nan
    else:
        t_lo, t_hi = -np.inf, np.inf
    jk = JAC_ANALYTIC if jacobian == "analytic" else JAC_FD
    try:
        status, t_reached, y_out, n_out, rows, n_rows, nfev, njev = rosenbrock_nb(*_kernel_call(
            jk, t0, y0, t_end, rtol, atol_v, max_step, first_step, fixed_step, t_out, p, args,
            max_steps, t_lo, t_hi, attitude))
    finally:
        if attitude:
            work["t_on"][0] = 0.0
    dense = RosenbrockDense(rows, y0.size, attitude, int(njev)) if n_rows else None
    return int(status), float(t_reached), y_out, int(n_out), dense, int(nfev)


def _kernel_call(jk, t0, y0, t_end, rtol, atol_v, max_step, first_step, fixed_step, t_out, p, args,
                 max_steps, t_lo, t_hi, attitude):
    """rosenbrock_nb's arguments, with the types of every call (warmup.py compiles the kernel
    from these types in a helper process before the first run needs it)."""
    return (int(jk), R5P_GAMMA, R5P_A, R5P_C, R5P_CT, R5P_D, R5P_H, R5P_ORDER, float(t0), y0,
            float(t_end), float(rtol), atol_v, float(max_step), float(first_step), float(fixed_step),
            t_out, p, args, int(max_steps), float(t_lo), float(t_hi), bool(attitude))


def example_signature():
    """numba types of ``rosenbrock_nb``'s arguments in the attitude runs (``solve`` with a record
    of attitude.ATTITUDE_PARAMS and the arrays of simulate.attitude_arrays), from stand-ins of the
    same types: what warmup.py compiles ahead."""
    import numba
    p, arrays = att.example_inputs()
    arrays = integrator.kernel_args(arrays)
    y0, t_out, atol_v = np.zeros(12), np.zeros(1), np.ones(12)
    return tuple(numba.typeof(a) for a in _kernel_call(JAC_ANALYTIC, 0.0, y0, 1.0, 1e-9, atol_v, np.inf, 0.0,
                                                      0.0, t_out, p, arrays, 1, 0.0, 1.0, True))


def compile_dense_kernels():
    """Compile the continuous extension's kernels for the types a run's ``RosenbrockDense``
    calls them with (C-contiguous float64 rows, times and output; the rows a copy of the step
    rows, writable): what warmup.py compiles while the helper still works on the loop."""
    from workbench.numerics import dense
    rows, t, out = np.zeros((1, 2 + 5 * 12)), np.zeros(1), np.zeros((1, 12))
    dense.rodas_many_nb.compile(tuple(nb.typeof(a) for a in (rows, 12, t, out)))
    _orthonormalise_rows.compile((nb.typeof(out),))


def example_jacobian_signature():
    """numba types of ``attitude_jacobian_from_terms_nb``'s arguments as ``rosenbrock_nb`` calls
    it (y, p, the work area's record, J, S): warmup.py's helper compiles it before the loop."""
    import numba
    p, arrays = att.example_inputs()
    work = integrator.kernel_args(arrays)[3]
    return tuple(numba.typeof(a) for a in (np.zeros(12), p, work[0], np.zeros((12, 12)),
                                           np.zeros((8, 3, 9))))


def attitude_tolerances(rtol, I1_kg_m2, strict=False):
    """(rtol, atol vector) of this method for the simulation's ``rtol`` (Params.rtol).

    Default: RTOL_FACTOR × rtol with attitude.attitude_atol's scaling of it.  Why 10×: the
    closed loop contracts every attitude error within ~1/ξ, so the global error is the local
    one, and the step sizes are set by ω's atol (1e-2 × this rtol), as for DOP853.  Measured on
    the paper runs (one revolution + 2 days, against DOP853 at rtol 1e-11, after the first
    revolution), Params.rtol = 1e-9:

        run         method             steps/day   max|Δb| m/s²   max angle error °
        II solar    DOP853 1e-9           8,930      5.2e-10         4.7e-6 (θ = arccos s2)
        II solar    Rodas5P 1e-9          2,913      2.4e-10         3.9e-7
        II solar    Rodas5P 1e-8          1,599      5.6e-10         3.5e-7
        II solar    Rodas5P 3e-8          1,156      8.2e-10         4.3e-7
        I solar     DOP853 1e-9           8,868      6.5e-10         4.1e-7
        I solar     Rodas5P 1e-8          1,712      4.3e-10         3.0e-7

    so 1e-8 matches DOP853's max|Δb| at 1e-9 with a factor ≈ 2 to the 1e-9 m/s² bound (3e-8
    would leave 1.2); the angles stay 25× inside 1e-5°.

    What it does not match: away from the torque kinks DOP853 is far better than its bound
    (Δb ~ 1e-12 m/s²), while Rodas5P's error is systematic and the size of its tolerance
    through every step: Δb ≈ 6e-11 m/s² at the step ends, 2e-12 at θ = 0.4 of the step, 5e-11
    at 0.8 (I solar, smooth part).  max|b| over the steady part (7.6e-6 m/s² on I solar) then
    moves by 0.1–2e-6 of itself with the step phase at its maximum (one ulp of atol flips it),
    against the 1e-6 of tests/test_attitude_dynamics.py::test_max_b_converged_in_rtol_full.
    ``strict=True`` holds that test with margin: rtol 100 × rtol but ω's atol 3e-3 × rtol
    (3e-12 rad/s at 1e-9): |Δ max|b||/max|b| = 2.0e-7 (I), 1.4e-7 (II) between Params.rtol 1e-9
    and 1e-10, at 3,190 (I) and 3,760 (II) steps/day.
    """
    if strict:
        r = 100.0 * rtol
        a = attitude_atol(r, I1_kg_m2)
        a[6:9] = 3e-3 * rtol
        return r, a
    r = RTOL_FACTOR * rtol
    return r, attitude_atol(r, I1_kg_m2)


def suited(params) -> bool:
    """True where this method beats DOP853 (benchmarks/bench_attitude_stiff.py): the solar mode
    with the control on (stiff closed loop; 1,100–2,500 steps/day for ξ = 0.02–1 1/s against
    DOP853's 2,200–28,000).  Orbital mode (ξ = 0.005: h ξ ≈ 0.3, not stiff; B turns at ω0, which
    DOP853's 8th order follows with 57 s steps) and the free body stay with DOP853."""
    return params.mode == "solar" and bool(params.control)

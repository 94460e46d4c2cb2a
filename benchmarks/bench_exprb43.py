"""Would an exponential integrator take longer steps than Rodas5P on the solar attitude?

Run: python benchmarks/bench_exprb43.py [h_s ...]   (default 30 60 120; about 10 s)

exprb43 (Hochbruck, Ostermann & Schweitzer, SIAM J. Numer. Anal. 47 (2009) 786, the exponential
Rosenbrock method of order 4 with ∂f/∂t for a non-autonomous right-hand side) integrates the
linearisation y' = J y exactly, so if Rodas5P's steps were set by the stiff closed loop (order
reduction on the slaved fast mode) it would take far longer steps at the same accuracy.  With
J = ∂f/∂y, v = ∂f/∂t at (t_n, y_n), g(t, u) = f(t, u) − J (u − y_n) − v (t − t_n):

    U2 = y + h/2 φ1(hJ/2) f + h²/4 φ2(hJ/2) v,            D2 = g(t + h/2, U2) − f
    U3 = y + h φ1(hJ) f + h² φ2(hJ) v + h φ1(hJ) D2,      D3 = g(t + h, U3) − f
    y' = y + h φ1 f + h² φ2 v + h [φ3 (16 D2 − 2 D3) + φ4 (−48 D2 + 12 D3)]

φk of a 12×12 matrix from the exponential of the augmented matrix [[Z, I, 0..], [0, 0, I ..]]
(scipy.linalg.expm); this is a yardstick in Python, not a fast implementation.

Printed: the order measured on a stiff scalar test problem (should be ≈ 4), then on orbit I's
solar paper run, half a day after the first revolution, fixed steps h started from the reference
state: the max errors in B (b1, b2) and ω against DOP853 at rtol 1e-11, beside Rodas5P at the
simulation's tolerances (adaptive).  Measured (December 2026): order 3.8, 4.0, 4.1; B error 2.9e-9
(30 s), 1.4e-8 (60 s), 9.9e-8 (120 s) against Rodas5P's 8.5e-11 at 3,270 steps/day.
"""
from __future__ import annotations

import sys

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from workbench import attitude as att
from workbench import attitude_stiff as ast
from workbench import integrator
from workbench.simulate import attitude_atol, preset


def phis(Z, kmax=4):
    n = Z.shape[0]
    m = n * (kmax + 1)
    M = np.zeros((m, m))
    M[:n, :n] = Z
    for k in range(kmax):
        M[k * n:(k + 1) * n, (k + 1) * n:(k + 2) * n] = np.eye(n)
    E = expm(M)
    return [E[:n, k * n:(k + 1) * n] for k in range(kmax + 1)]


def exprb43_step(f, jac, dfdt, t, y, h):
    F, J, v = f(t, y), jac(t, y), dfdt(t, y)
    P, Ph = phis(h * J), phis(0.5 * h * J)

    def g(tt, u):
        return f(tt, u) - J @ (u - y) - v * (tt - t)

    U2 = y + 0.5 * h * Ph[1] @ F + 0.25 * h * h * Ph[2] @ v
    D2 = g(t + 0.5 * h, U2) - F
    U3 = y + h * P[1] @ F + h * h * P[2] @ v + h * P[1] @ D2
    D3 = g(t + h, U3) - F
    return (y + h * P[1] @ F + h * h * P[2] @ v
            + h * (P[3] @ (16 * D2 - 2 * D3) + P[4] @ (-48 * D2 + 12 * D3)))


def order_on_a_stiff_problem():
    lam = -50.0

    def f(t, y):
        return np.array([lam * (y[0] - np.sin(t)) + np.cos(t) + 0.3 * y[1] ** 2,
                         -y[1] + 0.5 * np.sin(y[0]) + np.cos(2 * t)])

    def jac(t, y):
        return np.array([[lam, 0.6 * y[1]], [0.5 * np.cos(y[0]), -1.0]])

    def dfdt(t, y, d=1e-5):
        return (f(t + d, y) - f(t - d, y)) / (2 * d)

    y0, T = np.array([0.2, 0.1]), 4.0
    ref = solve_ivp(f, (0, T), y0, method="Radau", rtol=1e-13, atol=1e-14).y[:, -1]
    errs = []
    for n in (40, 80, 160, 320):
        y, h = y0.copy(), T / n
        for i in range(n):
            y = exprb43_step(f, jac, dfdt, i * h, y, h)
        errs.append(np.abs(y - ref).max())
    return np.log2(np.array(errs[:-1]) / np.array(errs[1:]))


def main():
    steps = [float(a) for a in sys.argv[1:]] or [30.0, 60.0, 120.0]
    print("exprb43 order on a stiff test problem (h halved):",
          " ".join(f"{p:.2f}" for p in order_on_a_stiff_problem()))
    params = preset("I", "solar")
    prob = ast.attitude_problem(params)
    p = prob["p"]
    a1, a2, a3 = prob["orbit"].dense.rows, prob["gost_table"], np.zeros((1, att.W_LEN))
    rev, T = prob["rev_s"], prob["rev_s"] + 0.5 * 86400.0

    def f(t, y):
        out = np.empty(12)
        att.attitude_rhs_nb(t, y, p, a1, a2, a3, out)
        return out

    def jac(t, y):
        J = np.empty((12, 12))
        ast.attitude_jacobian_nb(t, y, p, a1, a2, np.zeros(att.W_LEN), J)
        return J

    def dfdt(t, y, d=0.01):
        return (f(t + d, y) - f(t - d, y)) / (2 * d)

    t_cmp = np.arange(rev, T, 600.0)
    r = 1e-11
    _, _, y_ref, _, ref, _ = integrator.solve(integrator.MODEL_ATTITUDE, prob["y0"], t_cmp, p,
                                              (a1, a2, a3), t_end=T, rtol=r,
                                              atol=attitude_atol(r, params.satellite.I1_kg_m2))
    rr, aa = ast.attitude_tolerances(params.rtol, params.satellite.I1_kg_m2, strict=True)
    _, _, y_r, _, dr, _ = ast.solve(ast.MODEL_ATTITUDE, prob["y0"], t_cmp, p, (a1, a2, a3),
                                    t_end=T, rtol=rr, atol=aa)
    e = y_r - y_ref
    print(f"Rodas5P (simulate's tolerances): {dr.rows.shape[0] / (T / 86400.0):6.0f} steps/day, "
          f"max error B {np.abs(e[:, :6]).max():.2e}, ω {np.abs(e[:, 6:9]).max():.2e} rad/s")
    for h in steps:
        t, y = rev, ref(np.array([rev]))[0].copy()
        ts, ys = [t], [y.copy()]
        while t < T - 1e-9:
            hh = min(h, T - t)
            y = exprb43_step(f, jac, dfdt, t, y, hh)
            ast._orthonormalise(y)
            t += hh
            ts.append(t)
            ys.append(y.copy())
        e = np.array(ys) - ref(np.array(ts))
        print(f"exprb43, h = {h:5.0f} s:          {86400.0 / h:6.0f} steps/day, "
              f"max error B {np.abs(e[:, :6]).max():.2e}, ω {np.abs(e[:, 6:9]).max():.2e} rad/s")


if __name__ == "__main__":
    main()

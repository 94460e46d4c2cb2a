"""What the step loops of both integrators share and that knows no physics: their status codes,
the trial step's end and smallest size, the scaled RMS error norm, a finiteness test, and the LU factorisation with partial pivoting of a
block lower triangular matrix (Rodas5P's iteration matrix; no allocation).
"""
import math

import numba as nb
import numpy as np

STATUS_OK = 0
STATUS_STEP_TOO_SMALL = 1
STATUS_NONFINITE = 2  # the right-hand side returned NaN/inf (e.g. below the atmosphere model)
STATUS_MAX_STEPS = 3
STATUS_SINGULAR = 4   # Rodas5P: the iteration matrix I/(γh) − J is singular
STATUS_PAUSED = 5     # internal to DOP853's driver: returned after max_new_steps (resumable)
STATUS_FULL = 6       # internal to DOP853's driver: the dense-row buffer is full (resumable)
STATUS_TEXT = {
    STATUS_OK: "ok",
    STATUS_STEP_TOO_SMALL: "step size became too small",
    STATUS_NONFINITE: "right-hand side not finite (state left the models' domain)",
    STATUS_MAX_STEPS: "maximum number of steps reached",
    STATUS_SINGULAR: "iteration matrix I/(γh) − J singular",
}


@nb.njit(inline="always")
def min_step_nb(t):
    """The smallest step from t: 10 ulp of t (SciPy's rule)."""
    return 10.0 * abs(np.nextafter(t, np.inf) - t)


@nb.njit(inline="always")
def step_end_nb(t, h_abs, t_bound):
    """(t_new, h) of a trial step of h_abs from t that stops at t_bound."""
    t_new = t + h_abs
    if t_new > t_bound:
        t_new = t_bound
    return t_new, t_new - t


@nb.njit(cache=True)
def finite_nb(v):
    for x in v:
        if not math.isfinite(x):
            return False
    return True


@nb.njit(cache=True)
def err_norm_nb(k_err, y, y_new, rtol, atol):
    """RMS of k_err scaled by atol + max(|y|, |y_new|) rtol (Hairer & Wanner's norm)."""
    s = 0.0
    n = y.size
    for j in range(n):
        sc = atol[j] + max(abs(y[j]), abs(y_new[j])) * rtol
        s += (k_err[j] / sc) ** 2
    return math.sqrt(s / n)


@nb.njit(cache=True)
def lu_block_nb(M, piv, n1):
    """LU with partial pivoting of M, block lower triangular with blocks [0, n1), [n1, n):
    M[:n1, n1:] = 0 (the attitude's iteration matrix: dynamics/attitude_stiff.py).  Each
    diagonal block is factorised in place, the pivots searched within it; M[n1:, :n1] is kept
    for the solve.  n1 = n: plain LU."""
    n = M.shape[0]
    for b in range(2):
        lo, hi = (0, n1) if b == 0 else (n1, n)
        for k in range(lo, hi):
            q = k
            amax = abs(M[k, k])
            for i in range(k + 1, hi):
                if abs(M[i, k]) > amax:
                    amax = abs(M[i, k])
                    q = i
            piv[k] = q
            if amax == 0.0 or not math.isfinite(amax):
                return False
            if q != k:
                for j in range(lo, hi):
                    tmp = M[k, j]
                    M[k, j] = M[q, j]
                    M[q, j] = tmp
            inv = 1.0 / M[k, k]
            for i in range(k + 1, hi):
                M[i, k] *= inv
                fac = M[i, k]
                if fac != 0.0:
                    for j in range(k + 1, hi):
                        M[i, j] -= fac * M[k, j]
    return True


@nb.njit(cache=True)
def lu_block_solve_nb(M, piv, n1, b):
    """Solve M x = b in place with lu_block_nb's factors: the first block, then the second against
    b[n1:] − M[n1:, :n1] x[:n1]."""
    n = M.shape[0]
    for blk in range(2):
        lo, hi = (0, n1) if blk == 0 else (n1, n)
        if blk == 1:
            for i in range(n1, n):
                acc = b[i]
                for j in range(n1):
                    acc -= M[i, j] * b[j]
                b[i] = acc
        for k in range(lo, hi):
            q = piv[k]
            if q != k:
                tmp = b[k]
                b[k] = b[q]
                b[q] = tmp
        for i in range(lo, hi):
            acc = b[i]
            for j in range(lo, i):
                acc -= M[i, j] * b[j]
            b[i] = acc
        for i in range(hi - 1, lo - 1, -1):
            acc = b[i]
            for j in range(i + 1, hi):
                acc -= M[i, j] * b[j]
            b[i] = acc / M[i, i]

"""Dense-output rows of DOP853 and their evaluation (shared by the integrator and by the
attitude right-hand side, which reads the orbit's continuous solution).

A row is [t_old, h, y_old (n), F (7 × n)]: SciPy's ``Dop853DenseOutput`` coefficients.
"""
import numba as nb
from numba import types as nt

from workbench.numerics.kernel_types import F8, I8, RO1, RO2, RW1, RW2  # explicit signatures: see kernel_types

N_POLY = 7  # degree of DOP853's continuous extension (SciPy dop853_coefficients.INTERPOLATOR_POWER)


@nb.njit(nt.void(RO1, I8, F8, RW1), cache=True)
def dense_eval_row_nb(row, n, t, out):
    """State at t from one row (SciPy's nested evaluation in x and 1 − x)."""
    h = row[1]
    x = (t - row[0]) / h
    for j in range(n):
        out[j] = 0.0
    for i in range(N_POLY):
        base = 2 + n + (N_POLY - 1 - i) * n
        for j in range(n):
            out[j] += row[base + j]
        if i % 2 == 0:
            for j in range(n):
                out[j] *= x
        else:
            for j in range(n):
                out[j] *= 1.0 - x
    for j in range(n):
        out[j] += row[2 + j]


@nb.njit(I8(RO2, F8), cache=True)
def find_row_nb(rows, t):
    """Index of the row whose step contains t (binary search; clamped to the ends)."""
    lo = 0
    hi = rows.shape[0] - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if rows[mid, 0] <= t:
            lo = mid
        else:
            hi = mid - 1
    return lo


@nb.njit(nt.void(RO2, I8, F8, RW1), cache=True)
def dense_eval_nb(rows, n, t, out):
    """State at time t from a run's dense rows."""
    dense_eval_row_nb(rows[find_row_nb(rows, t)], n, t, out)


@nb.njit(nt.void(RO2, I8, RO1, RW2), cache=True)
def dense_many_nb(rows, n, t, out):
    for k in range(t.size):
        dense_eval_nb(rows, n, t[k], out[k])

"""Dense output: the continuous solution of a finished run (``DenseSolution``), its rows and
their evaluation.

DOP853 (shared by the integrator and by the attitude right-hand side, which reads the orbit's
continuous solution): a row is [t_old, h, y_old (n), F (7 × n)], SciPy's ``Dop853DenseOutput``
coefficients.  Rodas5P (``RodasDense``): a row is [t, h, y (n), y_new (n), q1, q2, q3], the
order-4 extension y(t + θh) = (1 − θ) y + θ (y_new + (1 − θ)(q1 + θ (q2 + θ q3))).
"""
from dataclasses import dataclass

import numba as nb
import numpy as np
from numba import types as nt

from workbench.numerics.kernel_types import F8, I8, RO1, RO2, RW1, RW2, kernel  # explicit signatures: see kernel_types

N_POLY = 7  # degree of DOP853's continuous extension (SciPy dop853_coefficients.INTERPOLATOR_POWER)


@kernel(nt.void(RO1, I8, F8, RW1))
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


@kernel(I8(RO2, F8))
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


@kernel(nt.void(RO2, I8, F8, RW1))
def dense_eval_nb(rows, n, t, out):
    """State at time t from a run's dense rows."""
    dense_eval_row_nb(rows[find_row_nb(rows, t)], n, t, out)


@kernel(nt.void(RO2, I8, RO1, RW2))
def dense_many_nb(rows, n, t, out):
    for k in range(t.size):
        dense_eval_nb(rows, n, t[k], out[k])


@nb.njit(cache=True)
def rodas_eval_row_nb(row, n, t, out):
    """State at t from one Rodas5P row [t0, h, y0, y1, q1, q2, q3]."""
    th = (t - row[0]) / row[1]
    th1 = 1.0 - th
    for j in range(n):
        q1 = row[2 + 2 * n + j]
        q2 = row[2 + 3 * n + j]
        q3 = row[2 + 4 * n + j]
        out[j] = th1 * row[2 + j] + th * (row[2 + n + j] + th1 * (q1 + th * (q2 + th * q3)))


@nb.njit(cache=True)
def rodas_many_nb(rows, n, t, out):
    for k in range(t.size):
        rodas_eval_row_nb(rows[find_row_nb(rows, t[k])], n, t[k], out[k])


@dataclass(frozen=True)
class DenseSolution:
    """Continuous extension of a finished run: ``sol(t)`` gives the state at any t in its span."""

    rows: np.ndarray  # (n_steps, 2 + n + 7n)
    n: int

    @property
    def t_min(self) -> float:
        return float(self.rows[0, 0])

    @property
    def t_max(self) -> float:
        return float(self.rows[-1, 0] + self.rows[-1, 1])

    @property
    def step_times(self) -> np.ndarray:
        return np.append(self.rows[:, 0], self.t_max)

    def __call__(self, t):
        t_arr = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=np.float64)))
        lo, hi = self.t_min, self.t_max
        if t_arr.size and (t_arr.min() < lo or t_arr.max() > hi):
            bad = t_arr[(t_arr < lo) | (t_arr > hi)][0]
            raise ValueError(f"t={bad!r} s is outside the solution's span {lo}..{hi} s")
        out = np.empty((t_arr.size, self.n))
        self._evaluate(t_arr, out)
        return out[0] if np.ndim(t) == 0 else out

    def _evaluate(self, t_arr, out):
        """The method's continuous extension at t_arr (inside the span) into out (DOP853's here)."""
        dense_many_nb(self.rows, self.n, t_arr, out)


@dataclass(frozen=True)
class RodasDense(DenseSolution):
    """``DenseSolution`` of Rodas5P's rows (n_steps, 2 + 5n)."""

    def _evaluate(self, t_arr, out):
        rodas_many_nb(self.rows, self.n, t_arr, out)

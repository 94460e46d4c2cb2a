"""A function of time along a finished orbit as a table of cubic pieces (for the numba kernels).

NRLMSIS 2.1 is Fortran behind ``pymsis`` and cannot be called from a numba right-hand side. The
attitude needs the density only along the already integrated orbit, where it is a function of t
alone, so it is tabulated there once: knots every ``TABLE_STEP_S`` seconds, split at the instants
where the model's inputs jump (0 h UTC, when the daily indices change), and on each piece between
two such instants a not-a-knot cubic spline (SciPy ``CubicSpline``) through the values at its
knots. Each row of the table is one cell: ``[t_start_s, width_s, c0, c1, c2, c3]`` with
f(t) = c0 + c1 s + c2 s² + c3 s³, s = t − t_start. Jumps stay jumps (no cell straddles one).

Error: the spline's error is ~ (5/384) h⁴ max|f''''|. Density along a LEO orbit varies on the
scale of the orbital period T ≈ 5500 s (bulge, height, latitude), f'''' ~ (2π/T)⁴ f, so at
h = 10 s the relative error is ~ 2e-10; ``tests/test_density_table.py`` measures it against the
model at the cell midpoints.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from workbench.numerics.dense import find_row_nb

TABLE_STEP_S = 10.0
ROW_LEN = 6


def piece_knots(t0_s: float, t1_s: float, step_s: float = TABLE_STEP_S) -> np.ndarray:
    """Knots of one piece [t0, t1]: equally spaced, at most ``step_s`` apart, both ends included
    (at least 4, for the not-a-knot spline)."""
    if not (np.isfinite(t0_s) and np.isfinite(t1_s) and t1_s > t0_s):
        raise ValueError(f"piece [{t0_s}, {t1_s}] s must have t1 > t0")
    n = max(4, int(np.ceil((t1_s - t0_s) / step_s - 1e-9)) + 1)
    return np.linspace(t0_s, t1_s, n)


def pieces(duration_s: float, breaks_s) -> list[tuple[float, float]]:
    """[0, duration] cut at the given instants (those strictly inside), as (start, end) pairs."""
    cuts = sorted(float(b) for b in breaks_s if 0.0 < b < duration_s)
    edges = [0.0, *cuts, float(duration_s)]
    return list(zip(edges[:-1], edges[1:]))


def build(knots_per_piece, values_per_piece) -> np.ndarray:
    """The table (n_cells, ROW_LEN) from each piece's knots and the function's values there."""
    from scipy.interpolate import CubicSpline   # here: scipy.interpolate costs ~0.3 s to import,
    #                                             and the paper's runs (GOST, constant indices) need no table
    rows = []
    for t, v in zip(knots_per_piece, values_per_piece):
        t = np.asarray(t, float)
        v = np.asarray(v, float)
        if t.shape != v.shape or t.ndim != 1 or len(t) < 4 or not np.all(np.isfinite(v)):
            raise ValueError("each piece needs >= 4 knots and as many finite values")
        c = CubicSpline(t, v, bc_type="not-a-knot").c      # (4, n-1), highest power first
        r = np.empty((len(t) - 1, ROW_LEN))
        r[:, 0], r[:, 1] = t[:-1], np.diff(t)
        r[:, 2], r[:, 3], r[:, 4], r[:, 5] = c[3], c[2], c[1], c[0]
        rows.append(r)
    return np.ascontiguousarray(np.concatenate(rows))


@nb.njit(cache=True, nogil=True)
def table_eval_nb(rows, t):
    """f(t) from a table of cubic cells (the cell containing t; clamped to the ends)."""
    row = rows[find_row_nb(rows, t)]
    s = t - row[0]
    return row[2] + s * (row[3] + s * (row[4] + s * row[5]))


@nb.njit(cache=True, nogil=True)
def table_eval_many_nb(rows, t, out):
    for k in range(t.size):
        out[k] = table_eval_nb(rows, t[k])


def evaluate(rows, t_s) -> np.ndarray:
    """f at the instants t_s (array), from the table."""
    t = np.ascontiguousarray(np.atleast_1d(t_s), dtype=np.float64)
    out = np.empty(t.size)
    table_eval_many_nb(np.ascontiguousarray(rows, dtype=np.float64), t, out)
    return out

"""Figures of merit of microgravity practice (docs/model.md §13): pure functions on float64 arrays.

The quasi-steady regime (below ~0.01 Hz) is judged in practice (NASA PIMS quasi-steady products;
the ISS requirement of SSP 41000 as cited in the ISS microgravity literature) by
* |b| against time: maximum, median, 95th percentile, percent of time below 1 µg, the longest
  quiet interval;
* the part of b perpendicular to the orbital-average vector (ISS: ≤ 0.2 µg);
* the volume of the compartment that complies (ISS: ≥ 50 % of the rack locations);
and, for a satellite whose attitude is held by wheels, how fast the wheels fill up and how much
Sun the arrays see.  1 µg = 9.80665e-6 m/s² (standard gravity, CGPM 1901); the paper's own
threshold is 1e-5 m/s² (≈ 1.02 µg).

Convention for time (the runs' output step is 1 s through the first revolution and 10 s after):
**a series is linear in time between its samples, and every statistic is a measure of time**.
The fraction of time at or below a threshold counts the exact crossing instants of the
piecewise-linear signal, the longest quiet interval is measured between crossings, the median and
the 95th percentile are quantiles of that time-weighted distribution, and averages are trapezoid
integrals divided by the span.  A 10-s sample therefore weighs ten times a 1-s one; on a uniform
grid the statistics are the usual ones.  "At or below" (≤) because a requirement is *met* at
equality.

Everything after the first revolution (the transient of the initial attitude error) is the
"steady part" (the paper's figures "в, г"); ``run_merit`` applies that window.

No pandas here below ``run_merit``, which reads a ``simulate.Run`` duck-typed (it imports nothing
from simulate).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from workbench.dynamics import microaccel

MICRO_G_M_S2 = 9.80665e-6      # 1 µg: standard gravity g_n = 9.80665 m/s² (3rd CGPM, 1901)
PAPER_THRESHOLD_M_S2 = 1e-5    # the paper's level of "small" micro-acceleration (§1)
ISS_PERP_LIMIT_M_S2 = 0.2 * MICRO_G_M_S2  # ISS quasi-steady requirement: ⊥ part ≤ 0.2 µg
THRESHOLDS_M_S2 = {"1ug": MICRO_G_M_S2, "1e-5": PAPER_THRESHOLD_M_S2}
EARTH_RADIUS_M = 6378137.0     # WGS-84 equatorial radius: the shadow's sphere (docs/model.md §13)
DAY_S = 86400.0
DEFAULT_H_CAPACITY_NMS = 1000.0  # an assumed wheel capacity, a parameter (the paper gives none)


# ---------------------------------------------------------------------------
# time series on a non-uniform grid (piecewise linear)
# ---------------------------------------------------------------------------

def _check_series(t_s, y):
    t = np.asarray(t_s, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if t.ndim != 1 or len(t) < 2:
        raise ValueError(f"t_s must be a 1-D array of at least 2 times, got shape {t.shape}")
    if y.shape[0] != len(t):
        raise ValueError(f"series of length {y.shape[0]} does not match t_s of length {len(t)}")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t_s must be strictly increasing")
    return t, y


def _below_lengths(t, y, thr):
    """Per interval [t_k, t_k+1]: the time during which the linear interpolant is <= thr."""
    a, c = y[:-1], y[1:]
    dt = np.diff(t)
    lo, hi = np.minimum(a, c), np.maximum(a, c)
    with np.errstate(invalid="ignore", divide="ignore"):
        part = np.where(hi > lo, (thr - lo) / (hi - lo), 1.0)
    return dt * np.clip(np.where(hi <= thr, 1.0, np.where(lo > thr, 0.0, part)), 0.0, 1.0)


@nb.njit(cache=True, inline="always")
def _fraction_below(a, c, thr):
    # of an interval on which y runs linearly from a to c: the fraction with y <= thr
    lo, hi = min(a, c), max(a, c)
    if hi <= thr:
        return 1.0
    if lo > thr:
        return 0.0
    return min(max((thr - lo) / (hi - lo), 0.0), 1.0)


@nb.njit(cache=True)
def _below_total(t, y, thr):
    # Σ _below_lengths(t, y, thr) in one pass (time_quantile's bisection calls it ~90 times)
    total = 0.0
    for k in range(t.size - 1):
        total += (t[k + 1] - t[k]) * _fraction_below(y[k], y[k + 1], thr)
    return total


@nb.njit(cache=True)
def _below_stats(t, y, thr):
    # the time at or below thr (a compensated sum: as exact as numpy's pairwise one) and the
    # longest chain of it (``longest_interval_below``: a sample above breaks a chain), one pass
    total = 0.0
    comp = 0.0
    chain = 0.0
    longest = 0.0
    last = t.size - 2
    for k in range(t.size - 1):
        piece = (t[k + 1] - t[k]) * _fraction_below(y[k], y[k + 1], thr)
        s = total + piece                     # Neumaier
        comp += (total - s) + piece if abs(total) >= abs(piece) else (piece - s) + total
        total = s
        chain += piece
        if k < last and y[k + 1] > thr:
            longest = max(longest, chain)
            chain = 0.0
    return total + comp, max(longest, chain)


def time_fraction_below(t_s, y, threshold):
    """Fraction of the span [t_0, t_N-1] during which y (linear between samples) is <= threshold."""
    t, y = _check_series(t_s, y)
    return float(_below_lengths(t, y, float(threshold)).sum() / (t[-1] - t[0]))


def longest_interval_below(t_s, y, threshold):
    """Longest uninterrupted time (s) during which y (linear between samples) stays <= threshold.

    Intervals are joined through samples that are below; a sample above the threshold breaks the
    chain (its neighbouring intervals contribute only their parts up to the crossings).
    """
    t, y = _check_series(t_s, y)
    thr = float(threshold)
    lengths = _below_lengths(t, y, thr)
    breaks = np.cumsum(y[1:-1] > thr)          # samples 1..N-2 above: chain breaks
    chain = np.concatenate([[0], breaks])     # chain id of interval k
    return float(np.bincount(chain, weights=lengths).max()) if len(lengths) else 0.0


def time_quantile(t_s, y, q):
    """The q-quantile (0 <= q <= 1) of y weighted by time: the least x with
    time_fraction_below(t, y, x) >= q (y linear between samples).  Solved by bisection."""
    t, y = _check_series(t_s, y)
    q = float(q)
    if not (0.0 <= q <= 1.0):
        raise ValueError(f"q={q} must be within 0..1")
    return _quantile(np.ascontiguousarray(t), np.ascontiguousarray(y), q, float(y.min()), float(y.max()),
                     float(t[-1] - t[0]))


QUANTILE_REL_TOL = 1e-13


@nb.njit(cache=True)
def _quantile(t, y, q, lo, hi, span):
    # the least x in [lo, hi] with F(x) = _below_total(t, y, x)/span >= q, to QUANTILE_REL_TOL:
    # F is continuous, monotone and linear between the sample values, so a secant (Illinois,
    # every third step a bisection) lands on the root once the bracket is inside one linear
    # piece, and a probe just below (or above) it closes the bracket there (~10 passes over the
    # series where halving the bracket takes ~45).  Each pass sums only the pieces whose values
    # straddle the bracket: at every x in it the others add their whole length (all at or below
    # its lower end) or nothing (all above its upper end), a constant kept aside, so the passes
    # after the first few run over a small part of the series.
    flo = _below_total(t, y, lo) / span - q
    if flo >= 0.0:
        return lo
    fhi = _below_total(t, y, hi) / span - q
    n = t.size - 1
    A, C, D = y[:-1].copy(), y[1:].copy(), np.empty(n)
    for k in range(n):
        D[k] = t[k + 1] - t[k]
    m = n
    base = 0.0
    side = 0
    for it in range(300):
        scale = max(abs(hi), abs(lo), 1e-300)
        if hi - lo <= QUANTILE_REL_TOL * scale:
            break
        kept = 0                                  # the pieces that straddle [lo, hi]
        for k in range(m):
            a, c = A[k], C[k]
            if max(a, c) <= lo:
                base += D[k]
            elif min(a, c) <= hi:
                A[kept], C[kept], D[kept] = a, c, D[k]
                kept += 1
        m = kept
        x = 0.5 * (lo + hi)
        if it % 3 != 2 and fhi > flo:
            xs = hi - fhi * (hi - lo) / (fhi - flo)
            if lo < xs < hi:
                x = xs
        fx = (base + _below_pieces(A, C, D, m, x)) / span - q
        if fx >= 0.0:
            hi, fhi = x, fx
            if side == 1:
                flo *= 0.5
            side = 1
            probe = hi - 0.5 * QUANTILE_REL_TOL * scale
            if lo < probe:
                fp = (base + _below_pieces(A, C, D, m, probe)) / span - q
                if fp < 0.0:
                    lo, flo = probe, fp
                else:
                    hi, fhi = probe, fp
        else:
            lo, flo = x, fx
            if side == -1:
                fhi *= 0.5
            side = -1
            probe = lo + 0.5 * QUANTILE_REL_TOL * scale
            if probe < hi:
                fp = (base + _below_pieces(A, C, D, m, probe)) / span - q
                if fp >= 0.0:
                    hi, fhi = probe, fp
                else:
                    lo, flo = probe, fp
    return hi


@nb.njit(cache=True, inline="always")
def _below_pieces(A, C, D, m, x):
    # Σ over the first m pieces (values A -> C, length D) of the time at or below x
    total = 0.0
    for k in range(m):
        total += D[k] * _fraction_below(A[k], C[k], x)
    return total


def time_mean(t_s, x):
    """Time average (trapezoid) of x (N,) or (N, k) over [t_0, t_N-1]."""
    t, x = _check_series(t_s, x)
    X = np.ascontiguousarray(x.reshape(len(t), -1), dtype=np.float64)
    mean = _trapezoid_cols(np.ascontiguousarray(t), X) / (t[-1] - t[0])
    return mean[0] if x.ndim == 1 else mean.reshape(x.shape[1:])


@nb.njit(cache=True)
def _trapezoid_cols(t, X):
    # np.trapezoid(X, t, axis=0) in one pass, each column a compensated (Neumaier) sum: as
    # exact as numpy's pairwise one (numpy's reduction over a short axis cost 2 ms a long run)
    m = X.shape[1]
    tot = np.zeros(m)
    comp = np.zeros(m)
    for n in range(t.size - 1):
        h = 0.5 * (t[n + 1] - t[n])
        for j in range(m):
            piece = h * (X[n + 1, j] + X[n, j])
            s = tot[j] + piece
            if abs(tot[j]) >= abs(piece):
                comp[j] += (tot[j] - s) + piece
            else:
                comp[j] += (piece - s) + tot[j]
            tot[j] = s
    return tot + comp


def window(t_s, x, t0, t1, checked=False):
    """The samples of x (N,) or (N, k) within [t0, t1], with values interpolated linearly at
    t0 and t1 added, so that time statistics over the window are exact for the interpolant.
    ``checked``: t_s and x have passed ``_check_series`` already (a loop over the revolutions of
    a long series: the check is O(N), the window itself O(its samples))."""
    t, x = (t_s, x) if checked else _check_series(t_s, x)
    tol = 1e-9 * max(1.0, abs(t[-1]))  # window edges computed as t_start + k·rev round off
    t0 = t[0] if t[0] - tol <= t0 < t[0] else t0
    t1 = t[-1] if t[-1] < t1 <= t[-1] + tol else t1
    if not (t[0] <= t0 < t1 <= t[-1]):
        raise ValueError(f"window [{t0}, {t1}] is not inside the series' span [{t[0]}, {t[-1]}]")
    i0, i1 = np.searchsorted(t, (t0, t1), side="right")   # t[i0-1] <= t0 < t[i0], likewise t1
    X = x.reshape(len(t), -1)
    # np.interp at each edge from the two samples about it, every column at once: its own number
    # (converting a whole column per edge and column was most of a long run's figures of merit)
    ends = np.array([_interp_row(te, t, X, i) for te, i in ((t0, i0), (t1, i1))])
    hi = np.searchsorted(t, t1, side="left")      # the samples inside: t0 < t[i0:hi] < t1
    tw = np.concatenate([[t0], t[i0:hi], [t1]])
    xw = np.concatenate([ends[:1], X[i0:hi], ends[1:]])
    return tw, xw.reshape((len(tw),) + x.shape[1:])


def _interp_row(te, t, X, i):
    """``np.interp(te, t, X[:, j])`` for every column j, with t[i-1] <= te < t[i] (or i = len(t),
    te = t[-1]): numpy's own rule (the value at a sample is that sample's; between samples
    slope·(te − t_j) + X_j), falling back to np.interp itself where that is not finite."""
    if i >= len(t):
        return X[-1].copy()
    if te == t[i - 1]:
        return X[i - 1].copy()
    row = (X[i] - X[i - 1]) / (t[i] - t[i - 1]) * (te - t[i - 1]) + X[i - 1]
    if not np.all(np.isfinite(row)):
        row = np.array([np.interp(te, t[i - 1:i + 1], X[i - 1:i + 1, j]) for j in range(X.shape[1])])
    return row


def _interp_rows(te, t, X, i):
    """``_interp_row`` at many edges te (with their i) at once: the same numbers."""
    last = i >= len(t)
    j = np.where(last, len(t) - 1, i)                  # a valid upper index everywhere
    x0, x1, t0, t1 = X[j - 1], X[j], t[j - 1], t[j]
    with np.errstate(all="ignore"):
        rows = (x1 - x0) / (t1 - t0)[:, None] * (te - t0)[:, None] + x0
    rows[te == t0] = x0[te == t0]
    rows[last] = X[-1]
    bad = ~np.all(np.isfinite(rows), axis=1)
    for k in np.nonzero(bad)[0]:                       # np.interp's own answer there
        rows[k] = _interp_row(te[k], t, X, i[k])
    return rows


def magnitude_stats(t_s, b_norm, thresholds=THRESHOLDS_M_S2):
    """|b| statistics: max, median and 95th percentile (time-weighted), and for each named
    threshold the fraction of time at or below it and the longest interval at or below it (s)."""
    t, y = _check_series(t_s, b_norm)
    t, y = np.ascontiguousarray(t), np.ascontiguousarray(y)
    lo, hi, span = float(y.min()), float(y.max()), float(t[-1] - t[0])
    out = {"b_max_m_s2": hi,
           "b_median_m_s2": _quantile(t, y, 0.5, lo, hi, span),
           "b_p95_m_s2": _quantile(t, y, 0.95, lo, hi, span)}
    for name, thr in thresholds.items():
        below, longest = _below_stats(t, y, float(thr))
        out[f"frac_le_{name}"] = float(below / span)
        out[f"longest_le_{name}_s"] = float(longest)
    return out


# ---------------------------------------------------------------------------
# orbit average and the perpendicular part
# ---------------------------------------------------------------------------

def revolution_edges(t_start, t_end, rev_s):
    """Edges of the whole revolutions [t_start + k·rev, t_start + (k+1)·rev] inside [t_start, t_end]."""
    if not rev_s > 0:
        raise ValueError(f"rev_s={rev_s} must be > 0")
    k = int(math.floor((t_end - t_start) / rev_s * (1 + 1e-12)))
    return t_start + rev_s * np.arange(k + 1)


def orbit_average(t_s, b, t_start, rev_s):
    """Per whole revolution after t_start: the time-average vector of b (K, 3) and the edges (K+1,).

    K = 0 (an empty (0, 3) array) when the series does not hold a whole revolution after t_start.
    """
    t, b = _check_series(t_s, b)
    edges = revolution_edges(t_start, t[-1], rev_s)
    means = [time_mean(*window(t, b, e0, e1, checked=True)) for e0, e1 in zip(edges[:-1], edges[1:])]
    return np.array(means).reshape(-1, 3), edges


def revolution_windows(t, X, edges):
    """Every whole revolution's window of a series at once, as ``window`` makes each: the rows
    of revolution k are its edge e_k (interpolated as ``window`` does), the samples strictly
    inside (e_k, e_k+1), and its edge e_k+1, the revolutions one after another.  t (N,), X (N, m)
    checked; edges (K+1,) inside the span.  Returns (tw (M,), Xw (M, m), off (K+1,): revolution
    k is rows off[k]..off[k+1]-1, means (K, m): each window's trapezoid time average)."""
    tol = 1e-9 * max(1.0, abs(t[-1]))
    e = np.asarray(edges, dtype=np.float64).copy()
    e[(e < t[0]) & (e >= t[0] - tol)] = t[0]
    e[(e > t[-1]) & (e <= t[-1] + tol)] = t[-1]
    if not (t[0] <= e[0] and e[-1] <= t[-1] and np.all(np.diff(e) > 0)):
        raise ValueError(f"revolutions [{e[0]}, {e[-1]}] are not inside the series' span [{t[0]}, {t[-1]}]")
    i = np.searchsorted(t, e, side="right")
    ends = _interp_rows(e, t, X, i)                                       # K+1 rows: numpy's own rule
    inner_lo, inner_hi = i[:-1], np.searchsorted(t, e[1:], side="left")   # e_k < t[lo:hi] < e_k+1
    off = np.concatenate([[0], np.cumsum(inner_hi - inner_lo + 2)]).astype(np.int64)
    tw = np.empty(off[-1])
    Xw = np.empty((off[-1], X.shape[1]))
    means = np.empty((len(e) - 1, X.shape[1]))
    _fill_windows(t, np.ascontiguousarray(X, dtype=np.float64), e, ends, inner_lo.astype(np.int64), off, tw, Xw, means)
    return tw, Xw, off, means


@nb.njit(cache=True)
def _fill_windows(t, X, e, ends, inner_lo, off, tw, Xw, means):
    # window k: edge row e_k, the samples inner_lo[k].., edge row e_k+1; its trapezoid mean
    m = X.shape[1]
    for k in range(off.size - 1):
        o, last = off[k], off[k + 1] - 1
        tw[o] = e[k]
        tw[last] = e[k + 1]
        for j in range(m):
            Xw[o, j] = ends[k, j]
            Xw[last, j] = ends[k + 1, j]
        for r in range(o + 1, last):
            src = inner_lo[k] + r - o - 1
            tw[r] = t[src]
            for j in range(m):
                Xw[r, j] = X[src, j]
        for j in range(m):
            acc = 0.0
            for r in range(o, last):
                acc += 0.5 * (tw[r + 1] - tw[r]) * (Xw[r + 1, j] + Xw[r, j])
            means[k, j] = acc / (e[k + 1] - e[k])


@nb.njit(cache=True)
def _perp_revolutions(tw, bw, off, means, limit):
    # over the windows of revolution_windows: max |b × ê_k|, max |b − b̄_k|, the time with
    # |b × ê_k| <= limit (b linear between rows, as _below_lengths)
    perp_max = 0.0
    dev_max = 0.0
    below = 0.0
    for k in range(off.size - 1):
        m0, m1, m2 = means[k, 0], means[k, 1], means[k, 2]
        mn = np.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        e0, e1, e2 = m0 / mn, m1 / mn, m2 / mn
        prev = 0.0
        for r in range(off[k], off[k + 1]):
            b0, b1, b2 = bw[r, 0], bw[r, 1], bw[r, 2]
            c0 = b1 * e2 - b2 * e1
            c1 = b2 * e0 - b0 * e2
            c2 = b0 * e1 - b1 * e0
            pp = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            d0, d1, d2 = b0 - m0, b1 - m1, b2 - m2
            perp_max = max(perp_max, pp)
            dev_max = max(dev_max, np.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
            if r > off[k]:
                below += (tw[r] - tw[r - 1]) * _fraction_below(prev, pp, limit)
            prev = pp
    return perp_max, dev_max, below


def perpendicular_stats(t_s, b, t_start, rev_s, limit_m_s2=ISS_PERP_LIMIT_M_S2):
    """The ISS requirement's "component perpendicular to the orbital-average vector".

    Per whole revolution k with average b̄_k and ê_k = b̄_k/|b̄_k|:
    * b⊥ = |b − (b·ê_k) ê_k| = |b × ê_k|: the component of b perpendicular to b̄_k.  It equals the
      perpendicular component of b − b̄_k (b̄_k has none), which is the requirement's quantity;
    * |b − b̄_k|: the whole deviation from the average, perpendicular and along it.
    Returns max b⊥, max |b − b̄|, the time fraction with b⊥ <= limit (over the whole revolutions),
    the mean of b̄_k (3,) and |mean b̄| — NaN when there is no whole revolution after t_start.
    """
    t, b = _check_series(t_s, b)
    edges = revolution_edges(t_start, t[-1], rev_s)
    nan = float("nan")
    if len(edges) < 2:
        return {"perp_max_m_s2": nan, "dev_max_m_s2": nan, "frac_perp_le_limit": nan,
                "bbar_m_s2": np.full(3, nan), "bbar_norm_m_s2": nan, "n_revolutions": 0}
    # every revolution at once (a loop of ``window`` per revolution was most of a long run's cost)
    tw, bw, off, means = revolution_windows(t, b, edges)
    perp_max, dev_max, below = _perp_revolutions(tw, bw, off, means, float(limit_m_s2))
    bbar = means.mean(axis=0)
    return {"perp_max_m_s2": perp_max, "dev_max_m_s2": dev_max,
            "frac_perp_le_limit": float(below / (edges[-1] - edges[0])),
            "bbar_m_s2": bbar, "bbar_norm_m_s2": float(np.linalg.norm(bbar)),
            "n_revolutions": len(means)}


def iss_verdict(b_max_m_s2, perp_max_m_s2, perp_limit_m_s2=ISS_PERP_LIMIT_M_S2):
    """The ISS quasi-steady requirement at one location (SSP 41000): 1.0 when max|b| <= 1 µg
    **and** the largest part perpendicular to the orbital average <= 0.2 µg, else 0.0; NaN when
    the perpendicular part is unknown (no whole revolution)."""
    if not np.isfinite(perp_max_m_s2):
        return float("nan")
    return float(b_max_m_s2 <= MICRO_G_M_S2 and perp_max_m_s2 <= perp_limit_m_s2)


def axis_stats(t_s, b):
    """PIMS-style per-axis statistics of b (N, 3) over the series: ``b{1,2,3}_min_m_s2``,
    ``_max_m_s2`` and the time mean ``_mean_m_s2`` (body axes)."""
    t, b = _check_series(t_s, b)
    mean = time_mean(t, b)
    out = {}
    for i in range(3):
        out[f"b{i + 1}_min_m_s2"] = float(b[:, i].min())
        out[f"b{i + 1}_max_m_s2"] = float(b[:, i].max())
        out[f"b{i + 1}_mean_m_s2"] = float(mean[i])
    return out


# ---------------------------------------------------------------------------
# the working compartment
# ---------------------------------------------------------------------------

def compartment_grid(R_m, L_m, z_c_m, spacing_m=0.25):
    """Cell centres of a cubic grid (spacing_m) that lie inside the cylinder of radius R_m and
    length L_m along x1 centred at x1 = z_c_m (the hull of simulate.Satellite): (P, 3), m.

    The grid is centred on the cylinder's centre; every point stands for the same cell volume,
    so a count of points is a volume fraction.
    """
    for name, v in (("R_m", R_m), ("L_m", L_m), ("spacing_m", spacing_m)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name}={v} must be > 0")
    if spacing_m > min(R_m, L_m / 2):
        raise ValueError(f"spacing_m={spacing_m} must be <= min(R_m, L_m/2) = {min(R_m, L_m / 2)}")
    n1 = int(math.floor(L_m / spacing_m))
    nr = int(math.floor(2 * R_m / spacing_m))
    x1 = z_c_m + (np.arange(n1) - (n1 - 1) / 2) * spacing_m
    x2 = (np.arange(nr) - (nr - 1) / 2) * spacing_m
    X1, X2, X3 = np.meshgrid(x1, x2, x2, indexing="ij")
    pts = np.column_stack([X1.ravel(), X2.ravel(), X3.ravel()])
    return pts[pts[:, 1] ** 2 + pts[:, 2] ** 2 <= R_m**2]


def _levels(levels):
    """The verdict levels of the grid kernels (sorted float64; empty: the exact maximum)."""
    if levels is None:
        return np.zeros(0)
    lv = np.sort(np.asarray(levels, dtype=np.float64).ravel())
    if not np.all(np.isfinite(lv) & (lv >= 0)):
        raise ValueError(f"levels={levels} must be finite and >= 0 (m/s²)")
    return lv


def compartment_perp_max(points_B_m, t_s, G, b_drag, t_start, rev_s, coarse=None, levels=None):
    """Per grid point (P, 3): the largest part of b(d) = G d + b_drag perpendicular to its own
    revolution's average, over the whole revolutions after t_start (as ``perpendicular_stats``
    does at one point): (P,) m/s², NaN when there is no whole revolution.

    b is affine in d, so its average over a revolution is Ḡ_k d + b̄_k with Ḡ_k, b̄_k the time
    averages of G and b_drag (exact for the piecewise-linear interpolant).  |b × ê| is convex
    along each linear piece, so its maximum is at a sample or a window edge: exact too.  Every
    revolution in one kernel against one running maximum per point (``_grid_max2``; ``coarse``
    its coarse block in rows, which does not change the result).

    ``levels`` (m/s²): only the verdicts "the maximum <= L" are wanted, for each level L.  Then
    a point's value is the largest one evaluated, at most its maximum, and <= L exactly when
    the maximum is: a point is left as soon as its verdicts are known (above every level, or
    no block's bound reaches the level above its value), most of them after the coarse pass."""
    lv = _levels(levels)
    t, b_drag = _check_series(t_s, b_drag)
    G = np.asarray(G, dtype=np.float64)
    pts = np.ascontiguousarray(np.atleast_2d(microaccel.body_points(points_B_m)))
    edges = revolution_edges(t_start, t[-1], rev_s)
    if len(edges) < 2:
        return np.full(len(pts), np.nan)
    X = np.concatenate([G.reshape(len(t), 9), b_drag], axis=1)
    _, xw, off, means = revolution_windows(t, X, edges)
    E, valid = _directions(pts, means[:, :9].reshape(-1, 3, 3), means[:, 9:])
    out = np.empty(len(pts))
    _grid_max2(np.ascontiguousarray(xw[:, :9].reshape(-1, 3, 3)), np.ascontiguousarray(xw[:, 9:]),
               off.astype(np.int64), E, valid, True, *(np.ascontiguousarray(pts[:, j]) for j in range(3)),
               coarse or COARSE_ROWS_DEFAULT, FINE_ROWS, lv, out)
    return np.sqrt(out)


# The grid kernels' blocks (rows): coarse ones first, fine ones only inside a coarse block that
# could hold a maximum.  Any sizes give the same numbers; these are the fastest measured on 10-day
# runs, (max|b|, perpendicular part): in solar mode G turns with the body against the orbit and a
# 32-row chord departs less (for the perpendicular part a 64-row block passes the bound at 46 % of
# the points, a 32-row one at 12 %); in orbital mode G is nearly fixed in body axes and the
# perpendicular part's 64-row blocks pass at 1 %.
COARSE_ROWS = {"solar": (32, 32), "orbital": (32, 64)}
# For verdicts only (``levels``) most points are decided by the coarse pass, and coarser blocks
# pay in orbital mode (10-day runs: max|b| 64 rows 7.6 ms against 14 at 32; the perpendicular
# part, far below its 0.2 µg there, 128 rows 6.3 ms against 9.3 at 64); in solar mode 32 rows
# stay the fastest for max|b| (18 ms; 64: 29) and the perpendicular part, above 0.2 µg almost
# everywhere, is decided within the first revolution at any size.
VERDICT_COARSE_ROWS = {"solar": (32, 32), "orbital": (64, 128)}
COARSE_ROWS_DEFAULT = 64
FINE_ROWS = 8


@nb.njit(cache=True, inline="always")
def _level(best2, thr, thr2):
    # the squared level below which a block's rows cannot change a point's answer: best2 itself
    # for the exact maximum (thr empty); for verdicts only, fl(T²) for the least level T >=
    # sqrt(best2) (at least best2: sqrt rounds) -- the maximum is <= T exactly when best is --,
    # inf once best is above every level (the point is decided)
    if thr.size == 0:
        return best2
    rb = np.sqrt(max(best2, 0.0))
    for j in range(thr.size):
        if thr[j] >= rb:
            return max(best2, thr2[j])
    return np.inf


@nb.njit(cache=True)
def _grid_max2(G, b, off, E, valid, across, x, y, z, coarse, fine, thr, out):
    # out[p] = max over the windows k (rows off[k]..off[k+1]-1) and their rows n of |b_n(d_p)|²,
    # or of |b_n(d_p) × ê_k(d_p)|² when ``across`` (ê_k = E[k, :, p]; a window where valid[k, p]
    # is False does not count; NaN where none counts).  Exact: every row that could hold a
    # point's maximum is evaluated, by the bound of microaccel._max_rows (the larger value at a
    # block's ends + the block's chord departures ε_G |d| + ε_b; a norm and |v × ê| are convex),
    # applied on two levels against one running maximum over all the windows: first the ends of
    # the coarse blocks of every window (a lower bound for each point), then a coarse block whose
    # bound reaches it is cut into fine blocks, and a fine block whose bound reaches it is
    # evaluated row by row.  In a long run only the blocks near a point's largest value remain,
    # and most of the work is one evaluation per coarse block and point.
    #   thr (sorted levels, m/s²; empty: the exact maximum): only the verdicts max <= T are
    # wanted.  A block is then skipped when its bound stays below the least level at or above
    # the running maximum (``_level``), and a point whose running maximum passes the highest
    # level is dropped after the window in which it does: out[p] is then the largest value
    # evaluated, <= the maximum, with sqrt(out[p]) <= T exactly when the maximum's root is (for
    # every level T) -- the same verdicts, most points decided by the first pass's block ends.
    K = off.size - 1
    P = x.size
    r = np.sqrt(x * x + y * y + z * z)
    thr2 = thr * thr
    top = thr[thr.size - 1] if thr.size else np.inf
    for p in range(P):
        out[p] = -1.0
    n_ends = 0
    for k in range(K):
        n_ends += (off[k + 1] - 1 - off[k] + coarse - 1) // coarse + 1
    # the block ends' values kept for pass 2's bounds, as float32 rounded up (an upper bound of
    # the root: the relative error of the rounding is < 6e-8 < the 2e-7 added), half the memory
    S = np.empty((n_ends, P), dtype=np.float32)
    act = np.arange(P)                               # the points not yet decided
    na = P
    xa, ya, za = x.copy(), y.copy(), z.copy()
    ea0, ea1, ea2 = np.empty(P), np.empty(P), np.empty(P)
    v0 = np.empty(P)
    row = 0
    for k in range(K):                               # pass 1: every window's coarse block ends
        for j in range(na):
            ea0[j], ea1[j], ea2[j] = E[k, 0, act[j]], E[k, 1, act[j]], E[k, 2, act[j]]
        ends = np.append(np.arange(off[k], off[k + 1] - 1, coarse), off[k + 1] - 1)
        for n in ends:
            microaccel._row_values(G, b, n, xa, ya, za, ea0, ea1, ea2, across, na, v0)
            Sr = S[row]
            if na == P:                              # none dropped yet: no indirection
                for p in range(P):
                    if valid[k, p] and v0[p] > out[p]:
                        out[p] = v0[p]
                    Sr[p] = np.float32(np.sqrt(v0[p]) * (1.0 + 2e-7))
            else:
                for j in range(na):
                    p = act[j]
                    if valid[k, p] and v0[j] > out[p]:
                        out[p] = v0[j]
                    Sr[p] = np.float32(np.sqrt(v0[j]) * (1.0 + 2e-7))
            row += 1
        if thr.size:                                 # drop the points above every level
            m = 0
            for j in range(na):
                p = act[j]
                if not np.sqrt(max(out[p], 0.0)) > top:
                    act[m], xa[m], ya[m], za[m] = p, xa[j], ya[j], za[j]
                    m += 1
            na = m
    lev = np.empty(P)
    for p in range(P):
        lev[p] = _level(out[p], thr, thr2)
    n_fine = (coarse + fine - 1) // fine
    fdg = np.empty(n_fine)
    fdc = np.empty(n_fine)
    fend = np.empty(n_fine + 1, dtype=np.int64)
    fval = np.empty(n_fine + 1)
    cand = np.empty(P, dtype=np.int64)
    grow = 1.0 + microaccel.BOUND_MARGIN
    row = 0
    for k in range(K if na else 0):                  # pass 2: the blocks that could exceed it
        e0, e1, e2 = E[k, 0], E[k, 1], E[k, 2]
        ends = np.append(np.arange(off[k], off[k + 1] - 1, coarse), off[k + 1] - 1)
        for i in range(ends.size - 1):
            n0, n1 = ends[i], ends[i + 1]
            s0, s1 = S[row + i], S[row + i + 1]
            if n1 - n0 >= 2:
                dg, dc = microaccel._chord_departures(G, b, n0, n1)
                nf = 0                               # the fine blocks of this coarse one
                m = n0
                while m < n1:
                    fend[nf] = m
                    nf += 1
                    m += fine
                fend[nf] = n1
                # the points whose bound reaches their level (two loops: an indirection in
                # this one, the most frequent, costs a quarter of the kernel)
                nc = 0
                if na == P:
                    for p in range(P):
                        ub = (max(s0[p], s1[p]) + dg * r[p] + dc) * grow
                        if valid[k, p] and ub * ub >= lev[p]:
                            cand[nc] = p
                            nc += 1
                else:
                    for jp in range(na):
                        p = act[jp]
                        ub = (max(s0[p], s1[p]) + dg * r[p] + dc) * grow
                        if valid[k, p] and ub * ub >= lev[p]:
                            cand[nc] = p
                            nc += 1
                if nc == 0:
                    continue
                for j in range(nf):
                    if fend[j + 1] - fend[j] >= 2:
                        fdg[j], fdc[j] = microaccel._chord_departures(G, b, fend[j], fend[j + 1])
                    else:
                        fdg[j], fdc[j] = 0.0, 0.0
                for c in range(nc):
                    p = cand[c]
                    best = out[p]
                    fval[0], fval[nf] = float(s0[p]) ** 2, float(s1[p]) ** 2
                    for j in range(1, nf):
                        fval[j] = microaccel._value(G, b, fend[j], x[p], y[p], z[p], e0[p], e1[p], e2[p], across)
                        best = fval[j] if fval[j] > best else best
                    lv = _level(best, thr, thr2)
                    for j in range(nf):
                        if fend[j + 1] - fend[j] < 2:
                            continue
                        ubf = (np.sqrt(max(fval[j], fval[j + 1])) + fdg[j] * r[p] + fdc[j]) * grow
                        if ubf * ubf >= lv:
                            for n in range(fend[j] + 1, fend[j + 1]):
                                v = microaccel._value(G, b, n, x[p], y[p], z[p], e0[p], e1[p], e2[p], across)
                                best = v if v > best else best
                            lv = _level(best, thr, thr2)
                    out[p] = best
                    lev[p] = lv
        row += ends.size
    for p in range(P):
        if out[p] < 0.0:
            out[p] = np.nan


def _directions(pts, Gbar, bbar):
    """ê_k(d) = (Ḡ_k d + b̄_k)/|…| for every window k and point: (K, 3, P) and where it exists (K, P)."""
    E = np.empty((len(Gbar), 3, len(pts)))
    valid = np.empty((len(Gbar), len(pts)), dtype=np.bool_)
    _directions_nb(np.ascontiguousarray(pts, dtype=np.float64), np.ascontiguousarray(Gbar, dtype=np.float64),
                   np.ascontiguousarray(bbar, dtype=np.float64), E, valid)
    return E, valid


@nb.njit(cache=True)
def _directions_nb(pts, Gbar, bbar, E, valid):
    # numpy's matmul, norm and division here made three (K, 3, P) temporaries
    for k in range(Gbar.shape[0]):
        g, c = Gbar[k], bbar[k]
        for p in range(pts.shape[0]):
            x, y, z = pts[p, 0], pts[p, 1], pts[p, 2]
            m0 = g[0, 0] * x + g[0, 1] * y + g[0, 2] * z + c[0]
            m1 = g[1, 0] * x + g[1, 1] * y + g[1, 2] * z + c[1]
            m2 = g[2, 0] * x + g[2, 1] * y + g[2, 2] * z + c[2]
            n = np.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
            valid[k, p] = n != 0.0
            n = n if n != 0.0 else 1.0
            E[k, 0, p], E[k, 1, p], E[k, 2, p] = m0 / n, m1 / n, m2 / n


def grid_max(points_B_m, G, b_drag, first=0, coarse=None, levels=None):
    """max|b| over rows >= first at every point (P, 3) of b(d) = G d + b_drag: (P,) m/s², the
    same number as ``microaccel.field_max`` (every row that could hold it is evaluated), with the
    rows skipped on two levels (``_grid_max2``).  ``levels``: only the verdicts max <= L are
    exact, as in ``compartment_perp_max``."""
    lv = _levels(levels)
    pts = np.ascontiguousarray(np.atleast_2d(microaccel.body_points(points_B_m)))
    G, b_drag = np.asarray(G, dtype=np.float64), np.asarray(b_drag, dtype=np.float64)
    microaccel._check_terms(G, b_drag)
    first = int(first)
    if not 0 <= first < G.shape[0]:
        raise ValueError(f"first={first} leaves no rows: allowed 0 <= first < {G.shape[0]}")
    out = np.empty(len(pts))
    _grid_max2(np.ascontiguousarray(G), np.ascontiguousarray(b_drag), np.array([first, G.shape[0]], np.int64),
               np.zeros((1, 3, len(pts))), np.ones((1, len(pts)), dtype=np.bool_), False,
               *(np.ascontiguousarray(pts[:, j]) for j in range(3)), coarse or COARSE_ROWS_DEFAULT, FINE_ROWS, lv, out)
    return np.sqrt(out)


def compartment_stats(points_B_m, G, b_drag, first=0, thresholds=THRESHOLDS_M_S2, perp_max=None,
                      perp_limit_m_s2=ISS_PERP_LIMIT_M_S2, coarse=None, verdicts_only=False):
    """Over grid points (P, 3) of equal cell volume, from b(d) = G d + b_drag (rows >= first):
    per threshold the fraction of the volume where max|b| <= threshold all the time, and the
    quietest point (least max|b|) with its max|b|.

    With ``perp_max`` (P,) (``compartment_perp_max``) also the ISS quasi-steady verdict, both
    criteria of SSP 41000 at once: ``vol_frac_iss``, the share of the volume where max|b| <= 1 µg
    **and** the part perpendicular to the orbital average stays <= 0.2 µg all the time, and
    ``vol_frac_perp_le_limit`` (the second criterion alone).

    ``verdicts_only``: the same numbers, faster: max|b| is found only as far as the thresholds'
    verdicts need (``grid_max(levels=...)``) and exactly at the cells that could be the quietest
    (those whose lower bound is at most the exact maximum of the least bound); the field
    returned is then that lower bound (exact at the quietest cell, the verdicts exact)."""
    pts = np.asarray(points_B_m, dtype=np.float64)
    if verdicts_only:
        lv = list(thresholds.values()) + ([MICRO_G_M_S2] if perp_max is not None else [])
        mx = grid_max(pts, G, b_drag, first, coarse, levels=lv)
        # the quietest cell: every cell's exact maximum is >= its value here, so only the cells
        # whose value is at most one exact maximum can hold the least one (ties included)
        c0 = int(np.argmin(mx))
        m0 = grid_max(pts[c0:c0 + 1], G, b_drag, first, coarse)[0]
        cand = np.nonzero(mx <= m0)[0]
        mx = mx.copy()
        mx[cand] = grid_max(pts[cand], G, b_drag, first, coarse)
    else:
        mx = grid_max(pts, G, b_drag, first, coarse)
    out = {}
    if perp_max is not None:
        pm = np.asarray(perp_max, dtype=np.float64)
        if pm.shape != mx.shape:
            raise ValueError(f"perp_max has shape {pm.shape}; it must be ({len(mx)},), one per point")
        ok_perp = pm <= perp_limit_m_s2          # NaN (no whole revolution) never complies
        out["vol_frac_iss"] = float(np.mean((mx <= MICRO_G_M_S2) & ok_perp))
        out["vol_frac_perp_le_limit"] = float(np.mean(ok_perp))
    out.update({f"vol_frac_le_{name}": float(np.mean(mx <= thr)) for name, thr in thresholds.items()})
    k = int(np.argmin(mx))
    out.update({"quietest_x1_m": float(pts[k, 0]), "quietest_x2_m": float(pts[k, 1]),
                "quietest_x3_m": float(pts[k, 2]), "quietest_b_max_m_s2": float(mx[k])})
    return out, mx


# ---------------------------------------------------------------------------
# wheels and arrays
# ---------------------------------------------------------------------------

def H_rate_Nms_per_day(t_s, H_Nms):
    """The accumulation rate of the wheels, N·m·s/day: the one meaning used everywhere (merit,
    claims, the atmosphere table).  A least-squares straight line fitted to each component of H
    (N, 3) against t; rate = |slope vector|.  Components, not |H|: the periodic part averages out
    of a component's fit but biases a fit of the magnitude (and |H(end)|/days counts the
    transient's momentum as accumulation).  Returns (rate, intercept a, slope s per day)."""
    t, H = _check_series(t_s, H_Nms)
    # the normal equations about the mean time (centred: as well conditioned as a QR of the
    # design matrix; np.linalg.lstsq's SVD of the (N, 2) matrix took 3 ms on a 10-day run).
    # numpy, not compiled: ``reproduce`` calls it (claims), and a cold cache would compile it
    td = t / DAY_S
    tm = td.mean()
    dt = td - tm
    s = (H.T @ dt) / (dt @ dt)                # Σ (t − t̄) H = Σ (t − t̄)(H − H̄)
    a = H.sum(axis=0) / len(td) - s * tm
    return float(np.linalg.norm(s)), a, s


@nb.njit(cache=True)
def _row_norms(X):
    # np.linalg.norm(X, axis=1) for (N, 3) (numpy's was 2 ms a long run)
    out = np.empty(X.shape[0])
    for n in range(X.shape[0]):
        out[n] = np.sqrt(X[n, 0] * X[n, 0] + X[n, 1] * X[n, 1] + X[n, 2] * X[n, 2])
    return out


def wheel_stats(t_s, H_Nms, capacity_Nms=DEFAULT_H_CAPACITY_NMS, t_fit_from_s=None):
    """The gyro system's angular momentum H (N, 3), N·m·s.

    * max|H| over the series;
    * the accumulation rate: a least-squares straight line fitted to each component of H over
      t >= t_fit_from_s (default: all), rate = |slope vector| in N·m·s/day.  Components, not |H|:
      the periodic part averages out of a component's fit but biases a fit of the magnitude;
    * the days (from t = 0) until |H| reaches capacity_Nms: the first sample at or above it if
      the series already gets there, otherwise where the fitted line |a + s t| reaches it
      (inf if it never does).
    """
    t, H = _check_series(t_s, H_Nms)
    if not (np.isfinite(capacity_Nms) and capacity_Nms > 0):
        raise ValueError(f"capacity_Nms={capacity_Nms} must be > 0")
    Hn = _row_norms(np.ascontiguousarray(H, dtype=np.float64))
    sel = t >= (t[0] if t_fit_from_s is None else t_fit_from_s)
    if sel.sum() < 2:
        raise ValueError(f"t_fit_from_s={t_fit_from_s} leaves fewer than 2 samples to fit")
    rate, a, s = H_rate_Nms_per_day(t[sel], H[sel])
    hit = np.nonzero(Hn >= capacity_Nms)[0]
    if len(hit):
        days = float(t[hit[0]] / DAY_S)
    else:
        # |a + s τ|² = C²: s·s τ² + 2 a·s τ + a·a − C² = 0, the root beyond the series' end
        qa, qb, qc = s @ s, 2 * a @ s, a @ a - capacity_Nms**2
        disc = qb * qb - 4 * qa * qc
        days = float((-qb + math.sqrt(disc)) / (2 * qa)) if qa > 0 and disc >= 0 else math.inf
        days = max(days, float(t[-1] / DAY_S)) if math.isfinite(days) else days
    return {"H_max_Nms": float(Hn.max()), "H_rate_Nms_per_day": rate,
            "H_days_to_capacity": days, "H_capacity_Nms": float(capacity_Nms)}


def unloadings(t_s, H_Nms, capacity_Nms):
    """Unloadings a run needs: each time the wheels' momentum since the last unloading reaches the
    capacity, it is dumped to zero (an instant unloading; H does not feed back into the attitude,
    §6, so the rest of the run is the same).  H_Nms (N, 3) in inertial components (``H_tod``: in
    orbital mode the body turns once a revolution, and body components of a fixed H swing by
    2|H|).  Returns the times (s) of the unloadings."""
    H = np.ascontiguousarray(H_Nms, dtype=np.float64)
    t = np.asarray(t_s, dtype=np.float64)
    return t[_unloading_rows(H, float(capacity_Nms))]


@nb.njit(cache=True)
def _unloading_rows(H, cap):
    # the rows at which |H − H_ref| first reaches cap, H_ref the momentum at the last of them
    # (0 before the first), in one pass
    rows = []
    r0, r1, r2 = 0.0, 0.0, 0.0
    for n in range(H.shape[0]):
        d0, d1, d2 = H[n, 0] - r0, H[n, 1] - r1, H[n, 2] - r2
        if np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) >= cap:
            rows.append(n)
            r0, r1, r2 = H[n, 0], H[n, 1], H[n, 2]
    out = np.empty(len(rows), dtype=np.int64)
    for i in range(len(rows)):
        out[i] = rows[i]
    return out


def _H_inertial(run):
    """The run's H (N, 3) in true-of-date components (``momentum.H_tod``: body → Greenwich by the
    run's B, then Greenwich → TOD by GAST about z), the rotation written out rather than as N
    matrices (a 10-day run has 91 000 rows)."""
    from workbench.study.momentum_law import gast_at
    H_B = np.column_stack([run.df[f"H{i}_Nms"].to_numpy() for i in (1, 2, 3)])
    H_G = _rotate_rows(np.ascontiguousarray(run.dcm_GB), H_B)
    # GAST at hourly nodes, linear between (unwrapped): it is GMST's uniform rate plus the
    # equation of the equinoxes, whose fastest term (0.23", 13.7 days) departs from an hour's
    # chord by < 1e-9 rad; evaluating it at every row was a tenth of a long run's merit
    t = np.asarray(run.t_s, dtype=np.float64)
    nodes = np.linspace(t[0], t[-1], max(2, int(math.ceil((t[-1] - t[0]) / 3600.0)) + 1))
    th = np.interp(t, nodes, np.unwrap(gast_at(run.params.initial_state.epoch_utc, nodes)))
    c, s = np.cos(th), np.sin(th)
    return np.column_stack([c * H_G[:, 0] - s * H_G[:, 1], s * H_G[:, 0] + c * H_G[:, 1], H_G[:, 2]])


@nb.njit(cache=True)
def _rotate_rows(R, v):
    # R[n] @ v[n] for every row (np.einsum("nij,nj->ni") took 3 ms on a 10-day run's rows)
    out = np.empty((v.shape[0], 3))
    for n in range(v.shape[0]):
        for i in range(3):
            out[n, i] = R[n, i, 0] * v[n, 0] + R[n, i, 1] * v[n, 1] + R[n, i, 2] * v[n, 2]
    return out


UNLOADING_WINDOW_DAYS = 30.0   # unloadings are counted per 30 days (issue 19), in runs that long


def unloading_stats(run, capacity_Nms):
    """The unloadings a run needs (``unloadings``: an instant dump to zero each time
    the momentum since the last reaches the capacity), from t = 0: ``H_unloadings`` in the whole
    run and ``H_unloadings_per_30d``, the count in its first 30 days when it lasts that long (NaN
    otherwise: a shorter run does not tell).  A run whose |H| stays below the capacity needs none
    (its H is not turned to inertial axes then)."""
    t = np.asarray(run.t_s, dtype=np.float64)
    span_ok = t[-1] >= UNLOADING_WINDOW_DAYS * DAY_S * (1 - 1e-9)
    if float(run.df["H_norm_Nms"].max()) < capacity_Nms:
        times = np.zeros(0)
    else:
        times = unloadings(t, _H_inertial(run), capacity_Nms)
    n30 = int(np.sum(times <= UNLOADING_WINDOW_DAYS * DAY_S)) if span_ok else math.nan
    return {"H_unloadings": float(len(times)), "H_unloadings_per_30d": float(n30)}


def in_shadow_cylindrical(r_m, s_unit, radius_m=EARTH_RADIUS_M):
    """True where the point r (N, 3) is in the Earth's cylindrical shadow: behind the Earth
    (r·s < 0) and within radius_m of the Earth–Sun line.  s: Earth→Sun unit vectors (N, 3).

    Cylindrical shadow of a sphere: the umbra cone (half-angle 0.264°) and the penumbra
    (±0.267° about the cylinder's edge) are ignored; at 370 km the penumbra is ~20 km wide across
    the track, a few seconds per shadow crossing, and the cylinder's edge lies inside it.
    """
    r = np.asarray(r_m, dtype=np.float64)
    s = np.asarray(s_unit, dtype=np.float64)
    along = np.einsum("...i,...i", r, s)
    perp2 = np.einsum("...i,...i", r, r) - along**2
    return (along < 0) & (perp2 < radius_m**2)


def solar_array_stats(t_s, s_B, shadow):
    """The arrays lie in the plane Ox1x3 (normal Ox2, paper §1); s_B: Sun unit vector in body
    axes (N, 3); shadow: (N,) bool.  Returns the time means of cos⁺ = max(s_B2, 0) (the geometric
    power fraction, ignoring the shadow), of cos⁺ in sunlight only (the power fraction over the
    whole time, shadow counted as zero), and the fraction of time in shadow."""
    t, s = _check_series(t_s, s_B)
    cos_p = np.clip(s[:, 1], 0.0, None)
    lit = ~np.asarray(shadow, dtype=bool)
    return {"array_cos_mean": float(time_mean(t, cos_p)),
            "array_power_frac": float(time_mean(t, cos_p * lit)),
            "shadow_frac": float(time_mean(t, (~lit).astype(float)))}


# ---------------------------------------------------------------------------
# the top layer: everything from one simulate.Run
# ---------------------------------------------------------------------------

def run_perp_field(run, points_B_m, levels=None, coarse=None):
    """``compartment_perp_max`` of a ``simulate.Run`` at body points (P, 3) over the whole
    revolutions of its steady part [rev_s, end] (the window of ``run_merit``): (P,) m/s²
    (``levels``: only the verdicts <= each level exact, as there; ``coarse``: its block, default
    ``COARSE_ROWS`` of the run's mode)."""
    t = np.asarray(run.t_s, dtype=np.float64)
    lo = max(int(np.searchsorted(t, run.rev_s)) - 1, 0)
    t0 = max(float(run.rev_s), float(t[0]))
    return compartment_perp_max(points_B_m, t[lo:], run.G[lo:], run.b_drag[lo:], t0, run.rev_s,
                                coarse or COARSE_ROWS.get(run.params.mode, (None, None))[1], levels)


def run_merit(run, points=None, thresholds=THRESHOLDS_M_S2, perp_limit_m_s2=ISS_PERP_LIMIT_M_S2,
              capacity_Nms=None, grid_spacing_m=0.25, grid=True, days_model=True):
    """All figures of merit of a ``simulate.Run``, as a flat dict of floats (SI, units in names).

    points: body points (P, 3) in m (default: the run's ``params.points_B_m``; the first is P);
    their columns are prefixed ``pt0_``, ``pt1_``, …  The window is the steady part
    [rev_s, end]; the perpendicular part uses the whole revolutions in it.  The compartment grid
    (``grid=False`` skips it) covers the hull of ``params.satellite``.

    The wheels: ``capacity_Nms`` (default the run's ``params.capacity_Nms``); ``H_days_to_capacity``
    from the run if it gets there, otherwise from the secular model of H along φ(t)
    (``momentum.days_to_capacity``, docs/model.md §14.2) for an unmanaged run (``days_model``;
    False: the fitted line, ``H_days_to_capacity_line``, always given beside it); a managed run
    (``momentum = "limit"``) that does not get there: the line of the second half of its steady
    part.  ``H_unloadings``, ``H_unloadings_per_30d``: ``unloading_stats``.
    """
    t = np.asarray(run.t_s, dtype=np.float64)
    first = int(np.searchsorted(t, run.rev_s))
    if first >= len(t) - 1:
        raise ValueError(f"the run ({t[-1]:.0f} s) ends before its first revolution "
                         f"({run.rev_s:.0f} s) is over: no steady part to measure")
    pts = np.atleast_2d(np.asarray(run.params.points_B_m if points is None else points, float))
    # the steady part is exactly [rev_s, end]: from the sample before rev_s, cut by ``window``
    lo = max(first - 1, 0)
    t0 = max(float(run.rev_s), float(t[0]))
    ts = t[lo:]
    out = {}
    for k, d in enumerate(pts):
        tw, b = window(ts, microaccel.microaccel(d, run.G[lo:], run.b_drag[lo:]), t0, t[-1])
        pre = f"pt{k}_"
        for key, v in magnitude_stats(tw, _row_norms(b), thresholds).items():
            out[pre + key] = v
        perp = perpendicular_stats(tw, b, t0, run.rev_s, perp_limit_m_s2)
        bbar = perp.pop("bbar_m_s2")
        out.update({pre + key: v for key, v in perp.items()})
        out.update({f"{pre}bbar{i + 1}_m_s2": float(bbar[i]) for i in range(3)})
        out[pre + "iss_compliant"] = iss_verdict(out[pre + "b_max_m_s2"], perp["perp_max_m_s2"],
                                                 perp_limit_m_s2)
        out.update({pre + k: v for k, v in axis_stats(tw, b).items()})
    if grid:
        sat = run.params.satellite
        cells = compartment_grid(sat.R_m, sat.L_m, sat.z_c_m, grid_spacing_m)
        # only the verdicts and the quietest cell are reported: the same numbers as the exact
        # fields give (compartment_stats' verdicts_only), most cells decided by the coarse pass
        coarse = VERDICT_COARSE_ROWS.get(run.params.mode, (None, None))
        pmax = run_perp_field(run, cells, levels=(perp_limit_m_s2,), coarse=coarse[1])
        out.update(compartment_stats(cells, run.G, run.b_drag, first, thresholds, pmax, perp_limit_m_s2,
                                     coarse[0], verdicts_only=True)[0])
    df = run.df
    H = np.column_stack([df[f"H{i}_Nms"].to_numpy() for i in (1, 2, 3)])
    cap = float(run.params.capacity_Nms if capacity_Nms is None else capacity_Nms)
    wheels = wheel_stats(t[first:], H[first:], cap)
    wheels["H_days_to_capacity_line"] = wheels["H_days_to_capacity"]
    managed = getattr(run.params, "momentum", "none") != "none"
    if days_model and not managed:
        from workbench.study import momentum   # the model propagates sample revolutions
        wheels["H_days_to_capacity"] = momentum.days_to_capacity(run, cap)
    elif managed and wheels["H_max_Nms"] < cap:
        # the secular model is the paper's attitude: a managed run that does not get there is
        # judged by the line of the second half of its steady part, its feedback settled (the
        # line of the whole steady part counts the feedback's first days of growth)
        half = first + (len(t) - first) // 2
        wheels["H_days_to_capacity"] = wheel_stats(t, H, cap, t_fit_from_s=t[half])["H_days_to_capacity"]
    wheels.update(unloading_stats(run, cap))
    out.update(wheels)
    s_B = run.s_B[lo:]
    s_G = _rotate_rows(np.ascontiguousarray(run.dcm_GB[lo:]), np.ascontiguousarray(s_B))
    r_G, _ = run.orbit.state(ts)
    shadow = in_shadow_cylindrical(r_G, s_G).astype(float)
    tw, sw = window(ts, np.column_stack([s_B, shadow]), t0, t[-1])
    cos_p = np.clip(sw[:, 1], 0.0, None)
    out.update({"array_cos_mean": float(time_mean(tw, cos_p)),
                "array_power_frac": float(time_mean(tw, cos_p * (1.0 - sw[:, 3]))),
                "shadow_frac": float(time_mean(tw, sw[:, 3]))})
    return {k: float(v) for k, v in out.items()}  # one dtype for every column of a campaign table

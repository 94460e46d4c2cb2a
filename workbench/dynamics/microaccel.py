"""Quasi-static micro-acceleration at body points (paper (1), (3); docs/model.md §5).

    b = d × dω/dt + (ω × d) × ω + (μ_E/r³) [3 (d·x) x / r² − d] + c ρ |v| v

b is the gravity field strength at P minus P's absolute acceleration (a test mass fixed at P
feels −m_P b).  Body axes, SI.  With c ρ |v| = ρ (π R²|v1| + S_b|v2| + 2RL√(v2² + v3²))/m the
last term is (3), with the attitude-dependent ballistic coefficient c = S_v/m.

b is affine in d: b(d) = G d + b_drag with G = −[ω̇]× + |ω|² I − ω ωᵀ + (μ/r³)(3 x̂x̂ᵀ − I),
so a grid of points costs one 3×3 product per instant.
"""
import numba as nb
import numpy as np


def affine_terms(domega_B, omega_B, x_B, mu_m3_s2, c_rho_v_1_s, v_B):
    """(G (N,3,3) 1/s², b_drag (N,3) m/s²) such that b(d) = G d + b_drag."""
    domega_B = np.atleast_2d(domega_B)
    omega_B = np.atleast_2d(omega_B)
    x_B = np.atleast_2d(x_B)
    n = len(x_B)
    G = np.zeros((n, 3, 3))
    wx, wy, wz = domega_B.T
    G[:, 0, 1], G[:, 0, 2] = wz, -wy       # −[ω̇]× : d × ω̇ = −ω̇ × d
    G[:, 1, 0], G[:, 1, 2] = -wz, wx
    G[:, 2, 0], G[:, 2, 1] = wy, -wx
    w2 = np.einsum("ij,ij->i", omega_B, omega_B)
    G -= np.einsum("ni,nj->nij", omega_B, omega_B)  # (ω × d) × ω = |ω|² d − ω (ω·d)
    r = np.linalg.norm(x_B, axis=1)
    xh = x_B / r[:, None]
    k = mu_m3_s2 / r**3
    G += 3.0 * k[:, None, None] * np.einsum("ni,nj->nij", xh, xh)
    diag = w2 - k
    G[:, 0, 0] += diag
    G[:, 1, 1] += diag
    G[:, 2, 2] += diag
    b_drag = np.asarray(c_rho_v_1_s)[:, None] * np.atleast_2d(v_B)
    return G, b_drag


@nb.njit(cache=True)
def _affine_many(G, b_drag, d, out):
    for n in range(G.shape[0]):
        g = G[n]
        c0, c1, c2 = b_drag[n, 0], b_drag[n, 1], b_drag[n, 2]
        for k in range(d.shape[0]):
            x, y, z = d[k, 0], d[k, 1], d[k, 2]
            out[n, k, 0] = g[0, 0] * x + g[0, 1] * y + g[0, 2] * z + c0
            out[n, k, 1] = g[1, 0] * x + g[1, 1] * y + g[1, 2] * z + c1
            out[n, k, 2] = g[2, 0] * x + g[2, 1] * y + g[2, 2] * z + c2


@nb.njit(cache=True)
def _norm_stats(G, b_drag, d, first, out_max, out_lo, out_hi):
    # max|b| and the bounding box of b over rows >= first, per point, without storing b
    for k in range(d.shape[0]):
        x, y, z = d[k, 0], d[k, 1], d[k, 2]
        mx = 0.0
        for j in range(3):
            out_lo[k, j] = np.inf
            out_hi[k, j] = -np.inf
        for n in range(first, G.shape[0]):
            g = G[n]
            b0 = g[0, 0] * x + g[0, 1] * y + g[0, 2] * z + b_drag[n, 0]
            b1 = g[1, 0] * x + g[1, 1] * y + g[1, 2] * z + b_drag[n, 1]
            b2 = g[2, 0] * x + g[2, 1] * y + g[2, 2] * z + b_drag[n, 2]
            mx = max(mx, np.sqrt(b0 * b0 + b1 * b1 + b2 * b2))
            out_lo[k, 0] = min(out_lo[k, 0], b0)
            out_lo[k, 1] = min(out_lo[k, 1], b1)
            out_lo[k, 2] = min(out_lo[k, 2], b2)
            out_hi[k, 0] = max(out_hi[k, 0], b0)
            out_hi[k, 1] = max(out_hi[k, 1], b1)
            out_hi[k, 2] = max(out_hi[k, 2], b2)
        out_max[k] = mx


# The grid kernels below take the points as three contiguous coordinate arrays and loop over
# the points inside (plain SIMD arithmetic) and the rows outside, so that G is read a few times,
# not once per point (~7 MB per point for a 10-day run: memory-bound).  They skip, exactly, the
# rows that cannot hold a point's maximum: over a block of BLOCK_ROWS rows between rows n0 and
# n1, b_n(d) = b_lin(d) + (G_n − G_lin) d + (b_drag,n − b_drag,lin) with the "lin" terms the
# same convex combination of the ends (λ = (n − n0)/(n1 − n0)), and |b_lin(d)| <= the larger of
# |b_n0(d)|, |b_n1(d)| (a norm is convex), so
#     |b_n(d)| <= max(|b_n0(d)|, |b_n1(d)|) + ε_G |d| + ε_b,
# ε the block's largest departures of G (Frobenius) and b_drag from their chords; the same for
# the part of b across a fixed direction (|v × ê| is convex too and <= |v|).  A block whose
# bound stays below the largest value already found at a point (first pass: every block end)
# cannot change that point's maximum; the others are evaluated row by row.  G turns with the
# orbit (2 % per 10-s row in the solar mode), but smoothly: the chords' departures are ~1e-3,
# so only the blocks near a point's maximum remain.  Each row evaluated is the same arithmetic
# as before, the maximum the same number; the squared magnitude is maximised and one root taken
# at the end (the root is monotonic and correctly rounded).
BLOCK_ROWS = 16
BOUND_MARGIN = 1e-9   # relative: the bound's own rounding, many orders above it


@nb.njit(cache=True)
def _chord_departures(G, b_drag, n0, n1):
    # max over rows n0 < n < n1 of ‖G_n − G_lin‖_F and |b_drag,n − b_drag,lin| (chord n0–n1)
    dg = 0.0
    dc = 0.0
    for n in range(n0 + 1, n1):
        lam = (n - n0) / (n1 - n0)
        s = 0.0
        for i in range(3):
            for j in range(3):
                e = G[n, i, j] - ((1.0 - lam) * G[n0, i, j] + lam * G[n1, i, j])
                s += e * e
        dg = max(dg, np.sqrt(s))
        s = 0.0
        for i in range(3):
            e = b_drag[n, i] - ((1.0 - lam) * b_drag[n0, i] + lam * b_drag[n1, i])
            s += e * e
        dc = max(dc, np.sqrt(s))
    return dg, dc


@nb.njit(cache=True)
def _row_values(G, b_drag, n, x, y, z, e0, e1, e2, across, count, out):
    # out[k] = |b_n(d_k)|², or |b_n(d_k) × ê_k|² when ``across``, for the first ``count`` points
    # (all of them here; merit's grid kernel: the points not yet decided)
    g00, g01, g02 = G[n, 0, 0], G[n, 0, 1], G[n, 0, 2]
    g10, g11, g12 = G[n, 1, 0], G[n, 1, 1], G[n, 1, 2]
    g20, g21, g22 = G[n, 2, 0], G[n, 2, 1], G[n, 2, 2]
    d0, d1, d2 = b_drag[n, 0], b_drag[n, 1], b_drag[n, 2]
    if across:
        for k in range(count):
            b0 = g00 * x[k] + g01 * y[k] + g02 * z[k] + d0
            b1 = g10 * x[k] + g11 * y[k] + g12 * z[k] + d1
            b2 = g20 * x[k] + g21 * y[k] + g22 * z[k] + d2
            c0 = b1 * e2[k] - b2 * e1[k]
            c1 = b2 * e0[k] - b0 * e2[k]
            c2 = b0 * e1[k] - b1 * e0[k]
            out[k] = c0 * c0 + c1 * c1 + c2 * c2
    else:
        for k in range(count):
            b0 = g00 * x[k] + g01 * y[k] + g02 * z[k] + d0
            b1 = g10 * x[k] + g11 * y[k] + g12 * z[k] + d1
            b2 = g20 * x[k] + g21 * y[k] + g22 * z[k] + d2
            out[k] = b0 * b0 + b1 * b1 + b2 * b2


@nb.njit(cache=True)
def _value(G, b_drag, n, x, y, z, e0, e1, e2, across):
    b0 = G[n, 0, 0] * x + G[n, 0, 1] * y + G[n, 0, 2] * z + b_drag[n, 0]
    b1 = G[n, 1, 0] * x + G[n, 1, 1] * y + G[n, 1, 2] * z + b_drag[n, 1]
    b2 = G[n, 2, 0] * x + G[n, 2, 1] * y + G[n, 2, 2] * z + b_drag[n, 2]
    if across:
        c0 = b1 * e2 - b2 * e1
        c1 = b2 * e0 - b0 * e2
        c2 = b0 * e1 - b1 * e0
        return c0 * c0 + c1 * c1 + c2 * c2
    return b0 * b0 + b1 * b1 + b2 * b2


@nb.njit(cache=True)
def _max_rows(G, b_drag, x, y, z, e0, e1, e2, across, first, block, out):
    # out[k] = max over rows n >= first of _value(...) at point k, rows skipped as said above;
    # a point with out[k] NaN on entry (no direction) stays NaN
    P = x.size
    N = G.shape[0]
    r = np.sqrt(x * x + y * y + z * z)
    ends = np.append(np.arange(first, N - 1, block), N - 1)   # every block-th row, and the last
    v0 = np.empty(P)
    v1 = np.empty(P)
    for n in ends:                               # pass 1: the block ends
        _row_values(G, b_drag, n, x, y, z, e0, e1, e2, across, P, v0)
        for k in range(P):
            out[k] = v0[k] if v0[k] > out[k] else out[k]
    _row_values(G, b_drag, ends[0], x, y, z, e0, e1, e2, across, P, v0)
    for i in range(ends.size - 1):               # pass 2: the rows that could exceed it
        n0, n1 = ends[i], ends[i + 1]
        _row_values(G, b_drag, n1, x, y, z, e0, e1, e2, across, P, v1)
        if n1 - n0 >= 2:
            dg, dc = _chord_departures(G, b_drag, n0, n1)
            for k in range(P):
                ub = (np.sqrt(max(v0[k], v1[k])) + dg * r[k] + dc) * (1.0 + BOUND_MARGIN)
                if ub * ub >= out[k]:
                    m = out[k]
                    for n in range(n0 + 1, n1):
                        s = _value(G, b_drag, n, x[k], y[k], z[k], e0[k], e1[k], e2[k], across)
                        m = s if s > m else m
                    out[k] = m
        v0, v1 = v1, v0


@nb.njit(cache=True)
def _norm2_max_rows(G, b_drag, x, y, z, first, block, out):
    # out[k] = max over rows n >= first of |G_n d_k + b_drag_n|², d_k = (x[k], y[k], z[k])
    for k in range(x.size):
        out[k] = 0.0
    _max_rows(G, b_drag, x, y, z, x, x, x, False, first, block, out)


@nb.njit(cache=True)
def _perp2_max_rows(G, b_drag, x, y, z, Gbar, bbar, block, out):
    # out[k] = max over rows of |b × ê|², ê = (Ḡ d + b̄)/|Ḡ d + b̄| (b's own average direction);
    # NaN where that average is zero
    e0 = np.empty(x.size)
    e1 = np.empty(x.size)
    e2 = np.empty(x.size)
    for k in range(x.size):
        m0 = Gbar[0, 0] * x[k] + Gbar[0, 1] * y[k] + Gbar[0, 2] * z[k] + bbar[0]
        m1 = Gbar[1, 0] * x[k] + Gbar[1, 1] * y[k] + Gbar[1, 2] * z[k] + bbar[1]
        m2 = Gbar[2, 0] * x[k] + Gbar[2, 1] * y[k] + Gbar[2, 2] * z[k] + bbar[2]
        mn = np.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        out[k] = 0.0 if mn != 0.0 else np.nan
        mn = mn if mn != 0.0 else 1.0
        e0[k], e1[k], e2[k] = m0 / mn, m1 / mn, m2 / mn
    _max_rows(G, b_drag, x, y, z, e0, e1, e2, True, 0, block, out)


def _coordinates(d):
    return tuple(np.ascontiguousarray(d[:, j]) for j in range(3))


def body_points(d_B, name="points_B_m", single_ok=True):
    """d_B as float64 (3,) (if ``single_ok``) or (P, 3), m, finite; else a TypeError or
    ValueError naming ``name``.  The kernels below read d[k, 0..2] unchecked, so a point with
    2 or 4 coordinates must never reach them."""
    try:
        raw = np.asarray(d_B)
    except ValueError:  # ragged nesting
        raw = None
    if raw is None or raw.dtype == object:
        raise ValueError(f"{name}={d_B!r} must be (x1, x2, x3) or P points of 3 coordinates each, m "
                         "(the points have different numbers of coordinates)")
    if raw.dtype.kind not in "biuf":
        raise TypeError(f"{name}={d_B!r} must hold numbers (m), not {raw.dtype}")
    d = raw.astype(np.float64)
    ok = (d.ndim == 1 and single_ok and d.shape == (3,)) or (d.ndim == 2 and d.shape[1] == 3 and d.shape[0] > 0)
    if not ok:
        need = "(3,) or (P, 3)" if single_ok else "(P, 3)"
        raise ValueError(f"{name} has shape {d.shape}; it must be {need}: points of 3 coordinates (x1, x2, x3), m")
    if not np.all(np.isfinite(d)):
        raise ValueError(f"{name}={d_B!r} must be finite")
    return d


def _check_terms(G, b_drag):
    if G.ndim != 3 or G.shape[1:] != (3, 3) or b_drag.shape != (G.shape[0], 3):
        raise ValueError(f"G {G.shape} and b_drag {b_drag.shape} must be (N, 3, 3) and (N, 3)")


def microaccel(d_B, G, b_drag, out=None):
    """b at body point(s) d_B ((3,) or (P,3), m): shape (N,3) or (N,P,3), m/s².

    For a large grid most of the cost is the first touch of a fresh (N,P,3) array; pass a
    reused ``out`` (float64, C-contiguous, (N,P,3)) to avoid it, or use ``field_stats`` when
    only max|b| and extents are needed.
    """
    d = body_points(d_B)
    G, b_drag = np.asarray(G), np.asarray(b_drag)
    _check_terms(G, b_drag)
    if d.ndim == 1:
        return np.einsum("nij,j->ni", G, d) + b_drag
    shape = (G.shape[0], d.shape[0], 3)
    if out is None:
        out = np.empty(shape)
    elif (not isinstance(out, np.ndarray) or out.shape != shape or out.dtype != np.float64
          or not out.flags.c_contiguous or not out.flags.writeable):
        raise ValueError(f"out must be a writeable C-contiguous float64 array of shape {shape}, "
                         f"got {getattr(out, 'shape', type(out).__name__)}")
    _affine_many(np.ascontiguousarray(G), np.ascontiguousarray(b_drag), np.ascontiguousarray(d), out)
    return out


def _rows_from(d_B, G, b_drag, first):
    """The checked inputs of the per-point statistics over rows >= first: points (P,3), G, b_drag, first."""
    d = np.ascontiguousarray(np.atleast_2d(body_points(d_B)))
    G, b_drag = np.asarray(G), np.asarray(b_drag)
    _check_terms(G, b_drag)
    first = int(first)
    if not 0 <= first < G.shape[0]:
        raise ValueError(f"first={first} leaves no rows: allowed 0 <= first < {G.shape[0]}")
    return d, G, b_drag, first


def field_stats(d_B, G, b_drag, first=0):
    """Per point (P,3): max|b| (P,) and the extent of b's box (P,3) over rows >= first, m/s²."""
    d, G, b_drag, first = _rows_from(d_B, G, b_drag, first)
    mx = np.empty(len(d))
    lo = np.empty((len(d), 3))
    hi = np.empty((len(d), 3))
    _norm_stats(np.ascontiguousarray(G), np.ascontiguousarray(b_drag), d, first, mx, lo, hi)
    return mx, hi - lo


def field_max(d_B, G, b_drag, first=0):
    """Per point (P,3): max|b| (P,) over rows >= first, m/s² (``field_stats`` without the
    extents, rows outside and points inside: for a grid of points)."""
    d, G, b_drag, first = _rows_from(d_B, G, b_drag, first)
    out = np.empty(len(d))
    _norm2_max_rows(np.ascontiguousarray(G, np.float64), np.ascontiguousarray(b_drag, np.float64),
                    *_coordinates(d), first, BLOCK_ROWS, out)
    return np.sqrt(out)


def microaccel_direct(d_B, domega_B, omega_B, x_B, mu_m3_s2, c_rho_v_1_s, v_B):
    """Formula (1) term by term at one point (for checks): (N,3) m/s²."""
    d = np.broadcast_to(np.asarray(d_B, float), np.shape(omega_B))
    r = np.linalg.norm(x_B, axis=-1, keepdims=True)
    return (np.cross(d, domega_B) + np.cross(np.cross(omega_B, d), omega_B)
            + mu_m3_s2 / r**3 * (3.0 * np.sum(d * x_B, -1, keepdims=True) * x_B / r**2 - d)
            + np.asarray(c_rho_v_1_s)[..., None] * v_B)


def field_perp_max(d_B, G, b_drag, G_mean, b_drag_mean):
    """Per point (P,3): the largest part of b(d) = G d + b_drag (rows of G, b_drag) perpendicular
    to the average direction ê(d) = (Ḡ d + b̄)/|Ḡ d + b̄| (G_mean (3,3), b_drag_mean (3,): the
    averages of G and b_drag over the same rows, so that Ḡ d + b̄ is the average of b(d), b being
    affine in d): max |b × ê| (P,), m/s²; NaN where the average is zero."""
    d = np.ascontiguousarray(np.atleast_2d(body_points(d_B)))
    G, b_drag = np.asarray(G, np.float64), np.asarray(b_drag, np.float64)
    _check_terms(G, b_drag)
    Gm, bm = np.asarray(G_mean, np.float64), np.asarray(b_drag_mean, np.float64)
    if Gm.shape != (3, 3) or bm.shape != (3,):
        raise ValueError(f"G_mean {Gm.shape} and b_drag_mean {bm.shape} must be (3, 3) and (3,)")
    out = np.empty(len(d))
    _perp2_max_rows(np.ascontiguousarray(G), np.ascontiguousarray(b_drag), *_coordinates(d),
                    np.ascontiguousarray(Gm), np.ascontiguousarray(bm), BLOCK_ROWS, out)
    return np.sqrt(out)

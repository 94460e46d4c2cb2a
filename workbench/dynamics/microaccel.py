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


@nb.njit(cache=True)
def _perp_max(G, b_drag, d, Gbar, bbar, out_max):
    # per point: max over rows of |b × ê|, ê = (Ḡ d + b̄)/|Ḡ d + b̄| (b's own average direction)
    for k in range(d.shape[0]):
        x, y, z = d[k, 0], d[k, 1], d[k, 2]
        m0 = Gbar[0, 0] * x + Gbar[0, 1] * y + Gbar[0, 2] * z + bbar[0]
        m1 = Gbar[1, 0] * x + Gbar[1, 1] * y + Gbar[1, 2] * z + bbar[1]
        m2 = Gbar[2, 0] * x + Gbar[2, 1] * y + Gbar[2, 2] * z + bbar[2]
        mn = np.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        if mn == 0.0:
            out_max[k] = np.nan
            continue
        e0, e1, e2 = m0 / mn, m1 / mn, m2 / mn
        mx = 0.0
        for n in range(G.shape[0]):
            g = G[n]
            b0 = g[0, 0] * x + g[0, 1] * y + g[0, 2] * z + b_drag[n, 0]
            b1 = g[1, 0] * x + g[1, 1] * y + g[1, 2] * z + b_drag[n, 1]
            b2 = g[2, 0] * x + g[2, 1] * y + g[2, 2] * z + b_drag[n, 2]
            c0 = b1 * e2 - b2 * e1
            c1 = b2 * e0 - b0 * e2
            c2 = b0 * e1 - b1 * e0
            mx = max(mx, np.sqrt(c0 * c0 + c1 * c1 + c2 * c2))
        out_max[k] = mx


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


def field_stats(d_B, G, b_drag, first=0):
    """Per point (P,3): max|b| (P,) and the extent of b's box (P,3) over rows >= first, m/s²."""
    d = np.ascontiguousarray(np.atleast_2d(body_points(d_B)))
    G, b_drag = np.asarray(G), np.asarray(b_drag)
    _check_terms(G, b_drag)
    first = int(first)
    if not 0 <= first < G.shape[0]:
        raise ValueError(f"first={first} leaves no rows: allowed 0 <= first < {G.shape[0]}")
    mx = np.empty(len(d))
    lo = np.empty((len(d), 3))
    hi = np.empty((len(d), 3))
    _norm_stats(np.ascontiguousarray(G), np.ascontiguousarray(b_drag), d, first, mx, lo, hi)
    return mx, hi - lo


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
    _perp_max(np.ascontiguousarray(G), np.ascontiguousarray(b_drag), d, np.ascontiguousarray(Gm),
              np.ascontiguousarray(bm), out)
    return out

"""Quasi-static micro-acceleration at body points (paper (1), (3); spec §5).

    b = d × dω/dt + (ω × d) × ω + (μ_E/r³) [3 (d·x) x / r² − d] + c ρ |v| v

b is the gravity field strength at P minus P's absolute acceleration (a test mass fixed at P
feels −m_P b).  Body axes, SI.  With c ρ |v| = ρ (π R²|v1| + S_b|v2| + 2RL√(v2² + v3²))/m the
last term is (3), with the attitude-dependent ballistic coefficient c = S_v/m.

b is affine in d: b(d) = G d + b_drag with G = −[ω̇]× + |ω|² I − ω ωᵀ + (μ/r³)(3 x̂x̂ᵀ − I),
so a grid of points costs one 3×3 product per instant.
"""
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


def microaccel(d_B, G, b_drag):
    """b at body point(s) d_B ((3,) or (P,3), m): shape (N,3) or (N,P,3), m/s²."""
    d = np.asarray(d_B, dtype=np.float64)
    if d.ndim == 1:
        return np.einsum("nij,j->ni", G, d) + b_drag
    return np.einsum("nij,pj->npi", G, d) + b_drag[:, None, :]


def microaccel_direct(d_B, domega_B, omega_B, x_B, mu_m3_s2, c_rho_v_1_s, v_B):
    """Formula (1) term by term at one point (for checks): (N,3) m/s²."""
    d = np.broadcast_to(np.asarray(d_B, float), np.shape(omega_B))
    r = np.linalg.norm(x_B, axis=-1, keepdims=True)
    return (np.cross(d, domega_B) + np.cross(np.cross(omega_B, d), omega_B)
            + mu_m3_s2 / r**3 * (3.0 * np.sum(d * x_B, -1, keepdims=True) * x_B / r**2 - d)
            + np.asarray(c_rho_v_1_s)[..., None] * v_B)

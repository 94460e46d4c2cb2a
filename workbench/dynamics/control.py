"""Control laws of the gyro system (paper (8), (14); appendix (A.7)–(A.8)).

m = M_c / I1 (1/s²) in body axes; λ = I1/I3, μ = (I2 − I3)/I1, so (1 + λμ)/λ = I2/I1 and
1/λ = I3/I1.  ξ > 0 (1/s) is the gain.  Plain scalars in and out: these run inside the
attitude right-hand side.
"""
import math

import numba as nb


@nb.njit(cache=True)
def solar_control_nb(om1, om2, om3, s1, s3, n1, n2, n3, xi, lam, mu, k_n1n2=1.0):
    """Solar orientation (8): Ox2 at the Sun, Ox1 in the orbit plane; returns (m1, m2, m3).

    s: Earth→Sun unit vector, n: orbit normal OX2 (n_i = a_2i), both in body axes.
    paperfix (8): m3 uses n1*n2, not the printed 2*n1*n2; see (9), (12), (A.7)–(A.8).
    ``k_n1n2 = 2`` gives the law as printed, for comparison only.
    """
    xi2 = xi * xi
    m1 = -2.0 * xi * om1 + xi2 * s3
    m2 = -(1.0 + lam * mu) / lam * (2.0 * xi * om2 - xi2 * n1 * n3)
    m3 = -(1.0 / lam) * (2.0 * xi * om3 + xi2 * (s1 + k_n1n2 * n1 * n2))
    return m1, m2, m3


@nb.njit(cache=True)
def orbital_control_nb(om1, om2, om3, a21, a23, a32, a33, omega0, xi, lam, mu):
    """Orbital orientation (14): rest in the orbital frame; returns (m1, m2, m3).

    Target γ = β = 0, δ = π, ω = (0, ω0, 0); a_ij = cos(X_i, x_j) of the target orbital frame,
    ω0 its rate about OX2.
    """
    xi2 = xi * xi
    m1 = -2.0 * xi * om1 + xi2 * a23
    m2 = -(1.0 + lam * mu) / lam * (2.0 * xi * (om2 - omega0) + xi2 * a33)
    m3 = -(1.0 / lam) * (2.0 * math.sqrt(2.0) * xi * om3 + xi2 * (a21 - a32))
    return m1, m2, m3


@nb.njit(cache=True)
def solar_control_turned_nb(om1, om2, om3, s1, s3, n1, n2, n3, xi, lam, mu, c, s):
    """Law (8) with the rest position turned by ψ about the array normal Ox2 (c = cos ψ,
    s = sin ψ; docs/model.md §14.3): the appendix's (A.8) with the body axis e1 of its second term
    replaced by ê = c e1 + s e3, M_c = ξ² Î (e2 × s) − ξ² (n·ê) Î (ê × n) − 2ξ Î ω, so the loop
    brings ê into the orbit plane (n·ê = 0): body e1 = cos ψ e1⁰ − sin ψ e3⁰.  With
    ê × n = (−s n2, s n1 − c n3, c n2) and q = n·ê = c n1 + s n3; at ψ = 0 it is (8) (paperfix)."""
    xi2 = xi * xi
    q = c * n1 + s * n3
    m1 = -2.0 * xi * om1 + xi2 * (s3 + q * s * n2)
    m2 = -(1.0 + lam * mu) / lam * (2.0 * xi * om2 + xi2 * q * (s * n1 - c * n3))
    m3 = -(1.0 / lam) * (2.0 * xi * om3 + xi2 * (s1 + q * c * n2))
    return m1, m2, m3

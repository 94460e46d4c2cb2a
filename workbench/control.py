"""Control laws of the gyro system (paper (8), (14); appendix (A.7)–(A.8)).

m = M_c / I1 (1/s²) in body axes; λ = I1/I3, μ = (I2 − I3)/I1, so (1 + λμ)/λ = I2/I1 and
1/λ = I3/I1.  ξ > 0 (1/s) is the gain.
"""
import math

import numba as nb


@nb.njit(cache=True)
def solar_control_nb(omega, s, n, xi, lam, mu, out):
    """Solar orientation (8): Ox2 at the Sun, Ox1 in the orbit plane.

    s: Earth→Sun unit vector, n: orbit normal OX2 (n_i = a_2i), both in body axes.
    paperfix (8): m3 uses n1*n2, not the printed 2*n1*n2; see (9), (12), (A.7)–(A.8).
    """
    xi2 = xi * xi
    out[0] = -2.0 * xi * omega[0] + xi2 * s[2]
    out[1] = -(1.0 + lam * mu) / lam * (2.0 * xi * omega[1] - xi2 * n[0] * n[2])
    out[2] = -(1.0 / lam) * (2.0 * xi * omega[2] + xi2 * (s[0] + n[0] * n[1]))


@nb.njit(cache=True)
def orbital_control_nb(omega, A, omega0, xi, lam, mu, out):
    """Orbital orientation (14): rest in the orbital frame, target γ = β = 0, δ = π, ω = (0, ω0, 0).

    A = dcm_OB (a_ij = cos(X_i, x_j)) of the target orbital frame, ω0 its rate about OX2.
    """
    xi2 = xi * xi
    out[0] = -2.0 * xi * omega[0] + xi2 * A[1, 2]
    out[1] = -(1.0 + lam * mu) / lam * (2.0 * xi * (omega[1] - omega0) + xi2 * A[2, 2])
    out[2] = -(1.0 / lam) * (2.0 * math.sqrt(2.0) * xi * omega[2] + xi2 * (A[1, 0] - A[2, 1]))

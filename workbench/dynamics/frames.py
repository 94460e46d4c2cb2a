"""Frames and the one notation used throughout (docs/model.md §2).

Suffixes name the frame a vector's components are in:

* ``_B`` body Ox1x2x3: principal central axes of inertia;
* ``_G`` Greenwich Sy1y2y3: Earth-fixed, y3 to the North pole, y1 through Greenwich.  It is
  modelled as turning uniformly at omega_E about y3: no precession, nutation or polar motion
  (the paper's choice);
* ``_O`` orbital OX1X2X3: X3 along r, X2 along the absolute orbital angular momentum
  r × v_abs, X1 = X2 × X3 (≈ along the motion);
* ``_Z`` quasi-inertial CZ1Z2Z3: Z2 ∥ X2, Z3 in the equator towards the ascending node of the
  osculating orbit, Z1 = Z2 × Z3.

Direction-cosine matrices map body components to the other frame: ``dcm_GB`` is the paper's
B = ‖b_ij‖ (column j = body axis x_j in Greenwich components), ``dcm_OB`` is A = ‖a_ij‖,
``dcm_ZB`` is A′ = ‖a′_ij‖.  Frame axes "in G" are stored as matrices whose columns are the
axes, so dcm_OB = dcm_GO.T @ dcm_GB.

v_G is always the velocity relative to the rotating Earth (dr_G/dt); the absolute velocity
in Greenwich axes is v_G + omega_E × r_G.
"""
from __future__ import annotations

import numpy as np

OMEGA_E_RAD_S = 7.292115e-5  # Earth rotation rate, rad/s (docs/model.md §3; GOST and WGS-84 value)
Y3 = np.array([0.0, 0.0, 1.0])


def unit(v):
    """v / |v| along the last axis."""
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def absolute_velocity_G(r_G, v_G, omega_E=OMEGA_E_RAD_S):
    """Inertial velocity in Greenwich axes, m/s: v_G + omega_E ŷ3 × r_G."""
    r_G = np.asarray(r_G, float)
    return np.asarray(v_G, float) + omega_E * np.cross(Y3, r_G)


def orbit_normal_G(r_G, v_G, omega_E=OMEGA_E_RAD_S):
    """Unit vector of OX2 (absolute orbital angular momentum) in Greenwich axes."""
    return unit(np.cross(r_G, absolute_velocity_G(r_G, v_G, omega_E)))


def dcm_GO(r_G, v_G, omega_E=OMEGA_E_RAD_S):
    """Orbital axes X1, X2, X3 as columns, Greenwich components; shape (..., 3, 3)."""
    x3 = unit(np.asarray(r_G, float))
    x2 = orbit_normal_G(r_G, v_G, omega_E)
    x1 = np.cross(x2, x3)
    return np.stack([x1, x2, x3], axis=-1)


def dcm_GZ(r_G, v_G, omega_E=OMEGA_E_RAD_S):
    """Quasi-inertial axes Z1, Z2, Z3 as columns, Greenwich components; shape (..., 3, 3)."""
    z2 = orbit_normal_G(r_G, v_G, omega_E)
    z3 = unit(np.cross(np.broadcast_to(Y3, z2.shape), z2))  # ascending node: ŷ3 × normal
    z1 = np.cross(z2, z3)
    return np.stack([z1, z2, z3], axis=-1)


def argument_of_latitude(r_G, v_G, omega_E=OMEGA_E_RAD_S):
    """u, rad in [0, 2π): angle from Z3 to X3 about Z2 (X3 = Z3 cos u + Z1 sin u)."""
    Z = dcm_GZ(r_G, v_G, omega_E)
    x3 = unit(np.asarray(r_G, float))
    return np.arctan2(np.einsum("...i,...i", x3, Z[..., :, 0]),
                      np.einsum("...i,...i", x3, Z[..., :, 2])) % (2 * np.pi)


def sun_orbit_angle(s_G, r_G, v_G, omega_E=OMEGA_E_RAD_S):
    """φ, rad: s·Z2 = sin φ (φ < 0: the Sun on the side X2 < 0; paper §1)."""
    n = orbit_normal_G(r_G, v_G, omega_E)
    return np.arcsin(np.clip(np.einsum("...i,...i", s_G, n), -1.0, 1.0))


def dcm_from_angles(gamma, delta, beta):
    """A = ‖a_ij‖ from the paper's angles (§1): δ + π/2 about OX2, β about new OX3, γ about Ox1."""
    sg, cg = np.sin(gamma), np.cos(gamma)
    sd, cd = np.sin(delta), np.cos(delta)
    sb, cb = np.sin(beta), np.cos(beta)
    return np.stack([
        np.stack([-sd * cb, cd * sg + sd * sb * cg, cd * cg - sd * sb * sg], -1),
        np.stack([sb, cb * cg, -cb * sg], -1),
        np.stack([-cd * cb, -sd * sg + cd * sb * cg, -sd * cg - cd * sb * sg], -1),
    ], -2)


def angles_from_dcm(A):
    """(γ, δ, β), rad, from A (or A′, giving δ′): β = asin a21, γ = atan2(−a23, a22), δ = atan2(−a11, −a31)."""
    A = np.asarray(A, float)
    beta = np.arcsin(np.clip(A[..., 1, 0], -1.0, 1.0))
    gamma = np.arctan2(-A[..., 1, 2], A[..., 1, 1])
    delta = np.arctan2(-A[..., 0, 0], -A[..., 2, 0])
    return gamma, delta, beta


def nominal_dcm_GB(mode, r_G, v_G, s_G, signs=(1, 1), omega_E=OMEGA_E_RAD_S):
    """Body axes (columns) of the ideal attitude: solar rest (11) with n3 = +n3°, or orbital (13)."""
    N = orbit_normal_G(r_G, v_G, omega_E)
    if mode == "solar":
        c = np.einsum("...i,...i", s_G, N)[..., None]
        q = np.sqrt(1.0 - c**2)
        x1, x2, x3 = np.cross(s_G, N) / q, np.broadcast_to(s_G, N.shape), (N - c * s_G) / q
    else:
        x1 = signs[0] * unit(np.asarray(r_G, float))
        x2 = signs[1] * N
        x3 = np.cross(x1, x2)
    return np.stack([x1, x2, x3], axis=-1)

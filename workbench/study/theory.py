"""The model against its theory: the paper's linearisations and the integrals of motion.

Reference solutions that a simulation is checked against (tests, ``notebooks/model_checks``):

* the small rotation θ of the body from the ideal solar rest (11), and the linear system (12)
  that the control law (8) gives for it (with the printed law's ``2 n1 n2`` as an option, to
  show what the typo would do);
* the linearisation of the orbital mode (15)–(16) about (13), (17): the paper's simplified,
  decoupled equations and the full one that keeps the O(ω0) couplings;
* the ±ε odd-part transients: two runs with opposite small initial rates, torques off; the part
  of the response odd in ε is the transient of the linearised system (error O(ε³)), free of
  the forced response to the moving reference and of all even nonlinear terms;
* the integrals of motion with the external torques off: the total angular momentum
  K = I ω + H in inertial components (any control: M_c is internal), and, with the control
  off too, the kinetic energy ½ ωᵀ I ω;
* a grid of body points in the working compartment, for the micro-acceleration field.

Pure functions on float64 arrays (SI; angles in rad unless a name says ``_deg``), plus a few
marked helpers that take or make a ``simulate.Run``.  Equation numbers are the paper's
(Ignatov & Sazonov, KIAM preprint 91, 2008; spec ``model.md``).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from workbench.dynamics import frames
from workbench.study.simulate import Satellite, nominal_dcm_GB, preset, simulate
from workbench.environment.sun import sun_unit_G

DEG = math.pi / 180.0


# ---------------------------------------------------------------------------------------
# Integrals of motion (external torques off)
# ---------------------------------------------------------------------------------------

def dcm_IG(t_s, omega_E_rad_s=frames.OMEGA_E_RAD_S):
    """(..., 3, 3) Greenwich → inertial: the Greenwich frame has turned by ω_E t about y3 since
    t = 0 (docs/model.md §3: uniform rotation, no precession, nutation or polar motion).  The inertial
    frame is the Greenwich frame frozen at t = 0."""
    t = np.asarray(t_s, float)
    c, s = np.cos(omega_E_rad_s * t), np.sin(omega_E_rad_s * t)
    z, o = np.zeros_like(t), np.ones_like(t)
    return np.moveaxis(np.array([[c, -s, z], [s, c, z], [z, z, o]]), [0, 1], [-2, -1])


def total_angular_momentum_I(t_s, dcm_GB, omega_B_rad_s, H_B_Nms, inertia_kg_m2,
                             omega_E_rad_s=frames.OMEGA_E_RAD_S):
    """(N, 3) N·m·s: K = I ω + H (body, docs/model.md §4) turned into Greenwich (dcm_GB) and inertial
    (``dcm_IG``) components.  With M_g = M_a = 0 the angular-momentum theorem of (4), (6) makes
    it constant whatever the control M_c (an internal torque between body and gyro system)."""
    K_B = np.asarray(inertia_kg_m2, float) * np.asarray(omega_B_rad_s, float) + np.asarray(H_B_Nms, float)
    K_G = np.einsum("nij,nj->ni", dcm_GB, K_B)
    return np.einsum("nij,nj->ni", dcm_IG(t_s, omega_E_rad_s), K_G)


def kinetic_energy_J(omega_B_rad_s, inertia_kg_m2):
    """(N,) J: ½ ωᵀ I ω of the body.  Constant for the free rigid body (no torque, no control,
    H = 0): Euler's equations (7) with M = 0."""
    om = np.asarray(omega_B_rad_s, float)
    return 0.5 * np.einsum("ni,i,ni->n", om, np.asarray(inertia_kg_m2, float), om)


def max_relative_drift(v):
    """max_t |v(t) − v(0)| / |v(0)| of a series of vectors (N, k) or scalars (N,)."""
    v = np.asarray(v, float)
    v = v[:, None] if v.ndim == 1 else v
    return float(np.max(np.linalg.norm(v - v[0], axis=-1)) / np.linalg.norm(v[0]))


def omega_H(run):
    """(ω rad/s, H N·m·s), both (N, 3) body axes, of a ``Run``."""
    om = run.df[["omega1_deg_s", "omega2_deg_s", "omega3_deg_s"]].to_numpy() * DEG
    H = run.df[["H1_Nms", "H2_Nms", "H3_Nms"]].to_numpy()
    return om, H


def K_inertial(run):
    """``total_angular_momentum_I`` along a ``Run``: (N, 3) N·m·s."""
    om, H = omega_H(run)
    return total_angular_momentum_I(run.t_s, run.dcm_GB, om, H, run.params.satellite.inertia)


def kinetic_energy(run):
    """``kinetic_energy_J`` along a ``Run``: (N,) J."""
    return kinetic_energy_J(omega_H(run)[0], run.params.satellite.inertia)


# ---------------------------------------------------------------------------------------
# Solar orientation: rest (11) and its linearisation (12)
# ---------------------------------------------------------------------------------------

def small_rotation_B(dcm_GB_ref, dcm_GB):
    """(N, 3) rad: θ with dcm_GB_refᵀ dcm_GB ≈ I + [θ]× (the antisymmetric part of the
    relative rotation), body axes.  First order in θ, the order of the linear theory (12)."""
    C = np.einsum("nki,nkj->nij", dcm_GB_ref, dcm_GB)
    return 0.5 * np.stack([C[:, 2, 1] - C[:, 1, 2], C[:, 0, 2] - C[:, 2, 0],
                           C[:, 1, 0] - C[:, 0, 1]], axis=1)


def solar_rest_rotation(run):
    """(θ (N, 3) rad, n2° = s·n at t = 0) of a solar-mode ``Run``: the small rotation from the
    ideal rest (11) with n3 = +n3° (moving with the Sun direction s and the orbit normal n) to
    the body.  Uses the run's orbit and the Meeus Sun (``sun.py``), as the simulation does."""
    t = run.t_s
    rv = run.orbit.dense(t)
    S = sun_unit_G(run.params.initial_state.epoch_utc, t)
    B_rest = nominal_dcm_GB("solar", rv[:, :3], rv[:, 3:], S)
    N = frames.orbit_normal_G(rv[0, :3], rv[0, 3:])
    return small_rotation_B(B_rest, run.dcm_GB), float(S[0] @ N)


def solar_linear_12_stiffness(n2, n3, k_n1n2=1.0):
    """3×3 K of (12): θ̈ + 2ξ θ̇ + ξ² K θ = 0 (see ``solar_linear_12_matrix``),

        K = [[1, 0, 0], [0, n3°², −n2°n3°], [0, −k n2°n3°, 1 + k n2°²]].

    det K = n3°² for either k, and its eigenvalues κ are real and positive (trace 2 + (k−1)n2°²,
    discriminant (k−1)²n2°⁴ + 4k n2°² ≥ 0 with k = 1, 2), so the modes ξ(−1 ± √(1 − κ)) are
    stable for both laws.  K⁻¹ gives the quasi-static response θ ≈ K⁻¹ f / ξ² to a slow
    forcing f (rad/s²: the disturbance torque over each axis' moment of inertia).  Its θ3 row
    is (0, k n2°/n3°, 1): the printed law doubles the response of θ3 (and so of ϑ, since
    s_B ≈ (θ3, 1, −θ1)) to a forcing about x2, while e = n3°θ2 − n2°θ3 = f2/(n3° ξ²), hence
    β = asin n1 = −e, does not depend on k.
    """
    return np.array([[1.0, 0.0, 0.0],
                     [0.0, n3 * n3, -n2 * n3],
                     [0.0, -k_n1n2 * n2 * n3, 1.0 + k_n1n2 * n2 * n2]])


def solar_linear_12_matrix(xi_1_s, n2, n3, k_n1n2=1.0):
    """6×6 matrix A of (12), ż = A z for z = (θ1, θ2, θ3, θ̇1, θ̇2, θ̇3), torques off.

    Linearising (8) about the rest (11) (s = e2, n = (0, n2°, n3°)) with s_B ≈ e2 − θ × e2,
    n_B ≈ n − θ × n: s1 = θ3, s3 = −θ1, n1 = −e, e = n3°θ2 − n2°θ3, and θ̇ = ω:

        θ̈1 = −2ξ θ̇1 − ξ² θ1
        θ̈2 = −2ξ θ̇2 − ξ² n3° e
        θ̈3 = −2ξ θ̇3 − ξ² (θ3 − k n2° e)

    k = ``k_n1n2`` is the factor of n1 n2 in m3: 1 in the corrected law (paperfix (8); the
    paper's (9), (12), (A.7)–(A.8)), 2 in the law as printed, where the θ3 equation becomes
    ξ²[θ3 − 2 n2°(n3°θ2 − n2°θ3)].  The stiffness is K ξ² with
    K = ``solar_linear_12_stiffness(n2, n3, k)``; the damping 2ξ I is the same for both laws.
    """
    K = solar_linear_12_stiffness(n2, n3, k_n1n2)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = -xi_1_s**2 * K
    A[3:, 3:] = -2.0 * xi_1_s * np.eye(3)
    return A


def _free_response(A, z0, t_s):
    """z(t) = exp(A t) z0 of the linear system ż = A z, exactly (matrix exponential), (N, n)."""
    t_s = np.asarray(t_s, float)
    # one exponential per time: expm of the whole stack scales every matrix by the largest
    # (more squarings for all), 10× slower than this loop for 600 times of a transient
    return np.array([expm(t * A) @ z0 for t in t_s]).reshape(len(t_s), len(z0))


def solar_linear_12(t_s, xi_1_s, n2, n3, theta0_rad, theta_dot0_rad_s, k_n1n2=1.0):
    """(N, 3) rad: θ(t) of (12) (``solar_linear_12_matrix``) from θ(0), θ̇(0), at the times t_s
    (t_s[0] ≥ 0, increasing; integrated from 0)."""
    A = solar_linear_12_matrix(xi_1_s, n2, n3, k_n1n2)
    z0 = np.r_[np.asarray(theta0_rad, float), np.asarray(theta_dot0_rad_s, float)]
    return _free_response(A, z0, t_s)[:, :3]


def solar_transient_odd(orbit, eps_deg_s=0.01, duration_s=600.0, step_s=1.0, **changes):
    """Run helper: the ±ε odd-part transient of the solar mode, torques off, control on.

    Two runs from the ideal rest with ω(0) = ±(ε, ε, ε); returns (t_s, θ_odd (N, 3) rad,
    n2° = s·n at t = 0, ξ 1/s).  θ_odd = (θ(+ε) − θ(−ε))/2 is the transient of (12) from
    θ(0) = 0, θ̇(0) = (ε, ε, ε) up to O(ε³).  ``changes`` go to the ``Params`` of both runs
    (e.g. ``printed_law_8=True``, to compare with (12) at k_n1n2 = 2).
    """
    runs = [simulate(preset(orbit, "solar", duration_s=duration_s, gravity_gradient=False,
                            aero=False, omega0_deg_s=(sg * eps_deg_s,) * 3, step_first_rev_s=step_s,
                            **changes))
            for sg in (1, -1)]
    (th_p, n2), (th_m, _) = solar_rest_rotation(runs[0]), solar_rest_rotation(runs[1])
    return runs[0].t_s, 0.5 * (th_p - th_m), n2, runs[0].params.xi


# ---------------------------------------------------------------------------------------
# Orbital orientation: linearisation of (15)–(16) about (13), (17)
# ---------------------------------------------------------------------------------------

def orbital_angle_errors(gamma_deg, delta_deg, beta_deg):
    """(N, 3) rad: (γ, δ − π wrapped to [−π, π), β), the deviations from the target (13)."""
    d_delta = ((np.asarray(delta_deg, float) - 180.0 + 180.0) % 360.0 - 180.0) * DEG
    return np.stack([np.asarray(gamma_deg, float) * DEG, d_delta, np.asarray(beta_deg, float) * DEG], 1)


def orbital_angles(run):
    """``orbital_angle_errors`` of an orbital-mode ``Run``."""
    df = run.df
    return orbital_angle_errors(df.gamma_deg.to_numpy(), df.delta_deg.to_numpy(), df.beta_deg.to_numpy())


def orbital_linear_matrix(xi_1_s, omega0_rad_s, full, inertia_kg_m2=None):
    """6×6 matrix of the linearised orbital mode, z = (γ, Δδ, β, ω1, ω2 − ω0, ω3), torques off.

    full=False: the paper's simplified equations (§3), decoupled: γ and Δδ critically damped
    (2ξ, ξ²), β with 2√2ξ, 2ξ².  full=True keeps the O(ω0) terms the paper drops:
    γ̇ = ω1 − ω0 β, β̇ = ω3 + ω0 γ from (16), and μ ω0 ω3 in ω̇1, −(1 − λ + λμ) ω0 ω1 in ω̇3
    from (15) (λ = I1/I3, μ = (I2 − I3)/I1, so 1 − λ + λμ = (I2 − I1)/I3).
    """
    I1, I2, I3 = Satellite().inertia if inertia_kg_m2 is None else np.asarray(inertia_kg_m2, float)
    mu, k3 = (I2 - I3) / I1, (I2 - I1) / I3
    c = 1.0 if full else 0.0
    xi, w0, r2 = xi_1_s, omega0_rad_s, math.sqrt(2.0)
    return np.array([
        [0.0, 0.0, -c * w0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        [c * w0, 0.0, 0.0, 0.0, 0.0, 1.0],
        [-xi**2, 0.0, 0.0, -2 * xi, 0.0, c * mu * w0],
        [0.0, -xi**2, 0.0, 0.0, -2 * xi, 0.0],
        [0.0, 0.0, -2 * xi**2, -c * k3 * w0, 0.0, -2 * r2 * xi],
    ])


def orbital_linear(t_s, xi_1_s, omega0_rad_s, full, rate0_rad_s, angles0_rad=(0.0, 0.0, 0.0),
                   inertia_kg_m2=None):
    """(N, 3) rad: (γ, Δδ, β)(t) of ``orbital_linear_matrix`` from the angles and the rate
    error (ω1, ω2 − ω0, ω3) at t = 0, at the times t_s (integrated from 0)."""
    A = orbital_linear_matrix(xi_1_s, omega0_rad_s, full, inertia_kg_m2)
    z0 = np.r_[np.asarray(angles0_rad, float), np.asarray(rate0_rad_s, float)]
    return _free_response(A, z0, t_s)[:, :3]


def orbital_transient_odd(xi_1_s, duration_s, step_s, eps_deg_s=0.01, orbit="II"):
    """Run helper: the ±ε odd-part transient of the orbital mode, torques off, control on.

    Two runs from the target attitude with ω(0) = (±ε, ω0 ± ε, ±ε); returns (t_s,
    (γ, Δδ, β)_odd (N, 3) rad, ω0 rad/s).  Compare with ``orbital_linear`` from zero angles and
    rate error (ε, ε, ε), ε = eps_deg_s in rad/s.
    """
    om0 = simulate(preset(orbit, "orbital", duration_s=100.0, step_first_rev_s=10.0)).omega0_rad_s
    eps = eps_deg_s * DEG

    def make(sg):
        w = np.array([sg * eps, om0 + sg * eps, sg * eps]) / DEG
        return simulate(preset(orbit, "orbital", xi_1_s=xi_1_s, duration_s=duration_s,
                               gravity_gradient=False, aero=False, omega0_deg_s=tuple(w),
                               step_first_rev_s=step_s))
    runs = [make(+1), make(-1)]
    return runs[0].t_s, 0.5 * (orbital_angles(runs[0]) - orbital_angles(runs[1])), om0


# ---------------------------------------------------------------------------------------
# Steady-state numbers and the micro-acceleration field
# ---------------------------------------------------------------------------------------

def steady_errors(run):
    """Run helper: orientation errors and accumulated momentum after the first revolution:
    max ϑ (deg), max|β| (deg), max|H| and |H| at the end (N·m·s), max|b| at P (m/s²)."""
    st = run.steady()
    return {"theta_max_deg": float(st.theta_deg.max()),
            "beta_max_abs_deg": float(st.beta_deg.abs().max()),
            "max_H_Nms": float(st.H_norm_Nms.max()),
            "H_end_Nms": float(st.H_norm_Nms.iloc[-1]),
            "max_b_m_s2": float(st.b_norm_m_s2.max())}


def compartment_grid(n1, n2, n3, satellite=None, half_width_m=0.9):
    """Body points of the working compartment: (points (n1·n2·n3, 3) m, (x1, x2, x3) axes).

    The cylinder's length along x1, x1 ∈ z_c ± L/2, and |x2|, |x3| ≤ half_width_m (each
    coordinate inside the radius R: 0.9 m against R = 1.05 m for the paper's satellite, §1; the
    box's edges |x2| = |x3| = 0.9 m lie 1.27 m off the axis, outside the hull, which does not
    matter for b: formula (1) holds at any body point).  Points are ordered with x3 fastest
    (``points.reshape(n1, n2, n3, 3)`` recovers the grid).
    """
    sat = Satellite() if satellite is None else satellite
    if not (0 < half_width_m <= sat.R_m):
        raise ValueError(f"half_width_m={half_width_m} must be within 0 < h <= R = {sat.R_m} m")
    x1 = np.linspace(sat.z_c_m - sat.L_m / 2, sat.z_c_m + sat.L_m / 2, n1)
    x2 = np.linspace(-half_width_m, half_width_m, n2)
    x3 = np.linspace(-half_width_m, half_width_m, n3)
    g = np.stack(np.meshgrid(x1, x2, x3, indexing="ij"), axis=-1).reshape(-1, 3)
    return g, (x1, x2, x3)

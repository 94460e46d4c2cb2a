"""Momentum management's physics that the run itself needs (docs/model.md §14): the orbit-mean
external torques on the mode's nominal attitude turned by its free angle, their closed forms, the
laws of ``Params.momentum = "limit"`` with their derived ranges.  No dependence on ``simulate``
(which uses this module); the secular model of H over days is ``momentum.py``.

Closed form of the gravity-gradient part (circular orbit, radius r; r̂ sweeps the orbit plane, so
⟨r̂ r̂ᵀ⟩ = (1 − n nᵀ)/2, n the orbit normal in body axes):

    ⟨M_g⟩ = (3μ/r³) ⟨r̂ × I r̂⟩ = −(3/2)(μ/r³) n × I n                                   (G)

Solar mode with the turn ψ about the array normal Ox2 = s (reference axes e1⁰ = s × N/|s × N|,
e2 = s, e3⁰ = (N − sinφ s)/cosφ; body e1 = cosψ e1⁰ − sinψ e3⁰, e3 = sinψ e1⁰ + cosψ e3⁰;
n = (−cosφ sinψ, sinφ, cosφ cosψ)): in the reference axes, with A = (3/4) μ/r³,

    ⟨M_g⟩·e1⁰ = A sin2φ [(I2 − I3) + (I3 − I1) sin²ψ]
    ⟨M_g⟩·e2  = −A (I3 − I1) cos²φ sin2ψ                                                 (Gψ)
    ⟨M_g⟩·e3⁰ = A sin2φ (I3 − I1) sin ψ cos ψ

ψ = 0 is the paper's attitude: ⟨M_g⟩ = A (I2 − I3) sin2φ e1⁰, the ∝ sin 2φ accumulation.
"""
from __future__ import annotations

import math

import numpy as np

from workbench.dynamics import attitude as att
from workbench.dynamics import frames
from workbench.environment.sun import sun_unit_G
from workbench.environment.timescales import gast_many_rad, julian_date_split

DAY_S = 86400.0
N_QUAD = 64                  # quadrature points per sample revolution (uniform in time)


# ---------------------------------------------------------------------------
# frames
# ---------------------------------------------------------------------------

def _r3(theta):
    """Rotation matrices (…, 3, 3) of angle θ about z: Greenwich = R3(θ) · TOD for θ = GAST."""
    c, s = np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, s, z], -1), np.stack([-s, c, z], -1), np.stack([z, z, o], -1)], -2)


def gast_at(epoch_utc, t_s):
    """GAST (rad) at t_s seconds after a UTC epoch (UT1 = UTC, docs/model.md §3)."""
    jd0, sec0 = julian_date_split(epoch_utc)
    return gast_many_rad(float(jd0), float(sec0), np.ascontiguousarray(np.atleast_1d(t_s), dtype=np.float64))


def greenwich_to_tod(v_G, epoch_utc, t_s):
    """Vectors (N, 3) in Greenwich components at times t_s → true-of-date components."""
    R = _r3(gast_at(epoch_utc, t_s))          # G = R · TOD, so TOD = Rᵀ G
    return np.einsum("nji,nj->ni", R, np.atleast_2d(v_G))


def turned(dcm_GB, angle_rad, mode):
    """The nominal attitude turned by the mode's free angle (docs/model.md §14).

    Solar: ψ about Ox2 (the array normal stays at the Sun): x1 = cosψ x1⁰ − sinψ x3⁰,
    x3 = sinψ x1⁰ + cosψ x3⁰.  Orbital: the pitch bias θ about Ox2 (the orbit normal), same
    formulas.  dcm_GB (…, 3, 3): body axes as columns; angle: scalar or (…)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    x1, x2, x3 = dcm_GB[..., 0], dcm_GB[..., 1], dcm_GB[..., 2]
    c, s = np.asarray(c)[..., None], np.asarray(s)[..., None]
    return np.stack([c * x1 - s * x3, x2, s * x1 + c * x3], axis=-1)


def revolution_mean(params, orbit, p, t0=0.0, angle_rad=0.0, n_quad=N_QUAD):
    """Mean external torques over one revolution from t0 (the orbit's own time) along ``orbit``
    (a trajectory.OrbitSolution; ``p``: the attitude kernel's parameters for it) on the nominal
    attitude of params.mode turned by ``angle_rad`` (``turned``).  Dict of M_g, M_a (TOD
    components, N·m), M_B (their sum in body axes), the mean orbit normal N and Sun s (TOD),
    φ (rad), the mean radius (m), the law's ω0, the frame's mean rate u̇ and its revolution, and
    the reference axes (TOD, columns) at the start."""
    return _first(revolution_means(params, orbit, p, np.array([float(t0)]), angle_rad, n_quad))


def _first(rv):
    """The first revolution of a ``revolution_means`` dict (scalars as floats)."""
    return {k: (float(v) if np.ndim(v) == 0 else v[0] if np.ndim(v) > 1 else float(v[0]))
            for k, v in rv.items()}


def revolution_means(params, orbit, p, t0s, angle_rad=0.0, n_quad=N_QUAD):
    """``revolution_mean`` of the K revolutions starting at t0s (K,) at once (angle: scalar or
    (K,)): the same dict with a leading axis K (ω0 a float), one pass over K·n_quad instants."""
    epoch = orbit.epoch_utc
    omega0 = float(p.omega0_rad_s)
    rev_s = 2 * math.pi / omega0
    t0s = np.asarray(t0s, dtype=np.float64)
    K, j = t0s.size, np.arange(n_quad)
    # the revolution of the orbital frame, not the Kepler 2π/ω0 (J2 makes them differ by 11 s):
    # its mean rate u̇ = ⟨|r × v_abs|/r²⟩
    t = (t0s[:, None] + j * (rev_s / n_quad)).ravel()
    r, v = orbit.state(t)
    h_rate = np.linalg.norm(np.cross(r, frames.absolute_velocity_G(r, v)), axis=1) / np.einsum("ni,ni->n", r, r)
    u_rate = h_rate.reshape(K, n_quad).mean(axis=1)
    t = (t0s[:, None] + j * (2 * math.pi / u_rate / n_quad)[:, None]).ravel()
    r, v = orbit.state(t)
    s = sun_unit_G(epoch, t)
    ang = np.repeat(np.broadcast_to(np.asarray(angle_rad, dtype=np.float64), (K,)), n_quad)
    B = turned(frames.nominal_dcm_GB(params.mode, r, v, s, params.orbital_signs), ang, params.mode)
    y = np.zeros((K * n_quad, att.N_STATE))
    y[:, 0:3], y[:, 3:6] = B[:, 0, :], B[:, 1, :]           # rows b1, b2 of B
    w = att.attitude_terms_many_nb(t, y, p, orbit.dense.rows, orbit.gost_table[None, :])
    R = _r3(gast_at(epoch, t))                               # G = R · TOD, so TOD = Rᵀ G

    def mean_tod(v_G):
        return np.einsum("nji,nj->ni", R, v_G).reshape(K, n_quad, 3).mean(axis=1)
    Mg_B, Ma_B = w["M_g_Nm"], w["M_a_Nm"]
    Mg = mean_tod(np.einsum("nij,nj->ni", B, Mg_B))
    Ma = mean_tod(np.einsum("nij,nj->ni", B, Ma_B))
    N = mean_tod(frames.orbit_normal_G(r, v))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    sT = mean_tod(s)
    sT /= np.linalg.norm(sT, axis=1, keepdims=True)
    k0 = n_quad * np.arange(K)                               # each revolution's first instant
    ref = np.einsum("kji,kjl->kil", R[k0],
                    frames.nominal_dcm_GB(params.mode, r[k0], v[k0], s[k0], params.orbital_signs))
    return {"M_g": Mg, "M_a": Ma, "M_B": (Mg_B + Ma_B).reshape(K, n_quad, 3).mean(axis=1), "N": N,
            "s": sT, "phi_rad": np.arcsin(np.clip(np.einsum("ki,ki->k", sT, N), -1, 1)),
            "r_m": np.linalg.norm(r, axis=1).reshape(K, n_quad).mean(axis=1), "omega0_rad_s": omega0,
            "frame_rate_rad_s": u_rate, "rev_s": 2 * math.pi / u_rate, "ref_TOD": ref}


def pitch_stiffness_gg_Nm_rad(r_m, inertia, mu):
    """κ = 3 (μ/r³)(I3 − I1): the gravity-gradient torque about Ox2 of a pitch θ of the orbital
    attitude is −(κ/2) sin 2θ ≈ −κ θ (x = r (cos θ, 0, sin θ) in body axes), N·m/rad."""
    return 3.0 * mu / r_m**3 * (inertia[2] - inertia[0])


def orbital_held_mean(params, orbit, p, t0=0.0, bias_rad=0.0, mu=None, n_quad=N_QUAD):
    """``revolution_torques`` of the orbital mode at the attitude the closed loop (14) actually
    holds.  Law (14) about Ox2, m2 = −(I2/I1)(2ξ(ω2 − ω0) + ξ² a33) with a33 = sin(θ − bias) for a
    pitch θ from the orbital frame, in the mean over a revolution where ω2 = u̇ (the frame's own
    rate, which J2 makes differ from the Kepler ω0 of the law by ~2e-6 rad/s):

        ⟨M_2⟩(θ_s) = I2 [2ξ (u̇ − ω0) + ξ² sin(θ_s − bias)]

    so θ_s ≈ bias + (M_2(bias) − 2ξ I2 (u̇ − ω0)) / (κ + I2 ξ²); the wheels then take up ⟨M⟩(θ_s)
    (≈ 14 % less than at the nominal attitude for the paper's ξ = 0.005 1/s: the pitch stiffness
    of the law, I2 ξ² = 0.8 N·m/rad, against the gravity gradient's κ = 0.099 N·m/rad).  One
    step of that linearisation from the commanded bias, evaluated again there."""
    return _first(orbital_held_means(params, orbit, p, np.array([float(t0)]), bias_rad, n_quad=n_quad))


def orbital_held_means(params, orbit, p, t0s, bias_rad=0.0, n_quad=N_QUAD):
    """``orbital_held_mean`` of the K revolutions starting at t0s (K,) at once
    (``revolution_means``)."""
    rv = revolution_means(params, orbit, p, t0s, bias_rad, n_quad)
    sat = params.satellite
    kappa = pitch_stiffness_gg_Nm_rad(rv["r_m"], sat.inertia, float(p.mu_m3_s2))
    k_c = sat.I2_kg_m2 * params.xi ** 2 if params.control else 0.0
    if k_c == 0.0:
        return rv
    theta = bias_rad + (rv["M_B"][:, 1] - rate_bias_torque_Nm(params, rv)) / (kappa + k_c)
    out = revolution_means(params, orbit, p, t0s, theta, n_quad)
    out["held_pitch_rad"] = theta
    return out


def rate_bias_torque_Nm(params, rv):
    """2ξ I2 (ω2 − ω0 X2'·OX2) of law (14) when the body turns with the orbital frame at its own
    mean rate u̇ (body ω2 = ±u̇ with the sign of X2'), N·m."""
    g2 = params.orbital_signs[1]
    return 2.0 * params.xi * params.satellite.I2_kg_m2 * g2 * (rv["frame_rate_rad_s"] - rv["omega0_rad_s"])


def gravity_gradient_mean_closed_form(n_B, r_m, inertia, mu):
    """(G): ⟨M_g⟩ = −(3/2)(μ/r³) n × I n in body axes, n (…, 3) the orbit normal, N·m."""
    n = np.asarray(n_B, float)
    return -1.5 * mu / r_m**3 * np.cross(n, n * np.asarray(inertia))


def solar_mean_gg_reference(phi_rad, psi_rad, r_m, inertia, mu):
    """(Gψ): ⟨M_g⟩ of the solar mode turned by ψ, in the reference axes (e1⁰, s, e3⁰), N·m."""
    I1, I2, I3 = inertia
    A = 0.75 * mu / r_m**3
    s2f = np.sin(2 * phi_rad)
    return np.stack([A * s2f * ((I2 - I3) + (I3 - I1) * np.sin(psi_rad) ** 2),
                     -A * (I3 - I1) * np.cos(phi_rad) ** 2 * np.sin(2 * psi_rad),
                     A * s2f * (I3 - I1) * np.sin(psi_rad) * np.cos(psi_rad)], axis=-1)


# ---------------------------------------------------------------------------
# momentum management (Params.momentum = "limit"; docs/model.md §14.3–14.4)
# ---------------------------------------------------------------------------

MOMENTUM_MODES = ("none", "limit")
TAU_DEFAULT_S = 1.0 * DAY_S             # time constant of the momentum feedback
TAU_MIN_REVS = 4.0                      # τ ≥ 4 revolutions: the orbit average is what it acts on,
#                                         and the once-per-revolution update (T/τ ≤ 0.25) stays
#                                         within 13 % of the continuous loop (1 − e^(−T/τ) vs T/τ)
TAU_MAX_S = 30.0 * DAY_S                # τ ≤ 30 days: slower cannot follow φ's 59-day cycle
ANGLE_MAX_DEFAULT_DEG = {"solar": 30.0, "orbital": 5.0}
ANGLE_MAX_ALLOWED_DEG = {"solar": 45.0, "orbital": 10.0}
# solar: the turn's authority about s, ∝ sin 2ψ, is largest at 45°; orbital: a "small bias" (the
# aerodynamic model of (2) and the ISS practice of TEA biases of a few degrees)
B_ROT_BUDGET_M_S2 = 0.01 * 9.80665e-6   # the turn may add at most 1 % of 1 µg to b at P


def rate_bounds(params, d_m):
    """(|rate| max, |Δrate| max per update), rad/s, from the budget B_ROT_BUDGET_M_S2 for the
    rotational terms of b at the point d (docs/model.md §14.5):
    * a steady turn at rate w adds the centripetal (ω × d) × ω, ≤ w² |d|: w ≤ √(ε/|d|);
    * a step Δ of the commanded rate is followed by the closed loop (critically damped at ξ) with
      ω̇(t) = Δ ξ² t e^(−ξt), largest Δ ξ/e at t = 1/ξ: d × ω̇ ≤ |d| Δ ξ/e ≤ ε gives Δ ≤ e ε/(ξ |d|).
    """
    d = max(float(np.linalg.norm(d_m)), 1e-3)
    eps = B_ROT_BUDGET_M_S2
    return math.sqrt(eps / d), math.e * eps / (params.xi * d)


def check_momentum(params):
    """ValueError naming the field for a momentum option outside the derived ranges."""
    if params.momentum_tau_s is not None:
        tau = params.momentum_tau_s
        lo = TAU_MIN_REVS * params.rev_estimate_s
        if not (math.isfinite(tau) and lo <= tau <= TAU_MAX_S):
            raise ValueError(f"momentum_tau_s={tau:g} must be within {lo:.0f} s ({TAU_MIN_REVS:g} revolutions, "
                             f"the orbit average) … {TAU_MAX_S:.0f} s (30 days)")
    if params.momentum_angle_max_deg is not None:
        a = params.momentum_angle_max_deg
        hi = ANGLE_MAX_ALLOWED_DEG[params.mode]
        if not (math.isfinite(a) and 0 < a <= hi):
            raise ValueError(f"momentum_angle_max_deg={a:g} must satisfy 0 < angle <= {hi:g} deg in "
                             f"{params.mode} mode")


def tau_s(params):
    return TAU_DEFAULT_S if params.momentum_tau_s is None else float(params.momentum_tau_s)


def angle_max_rad(params):
    a = ANGLE_MAX_DEFAULT_DEG[params.mode] if params.momentum_angle_max_deg is None else params.momentum_angle_max_deg
    return math.radians(a)


def solar_turn_law(H_B, psi_rad, phi_rad, r_m, inertia, mu, tau, psi_max):
    """The turn ψ about the array normal that drives the controllable part of H to zero with time
    constant τ (docs/model.md §14.3).  In the reference axes (e1⁰, s, e3⁰), to first order in ψ,
    (Gψ) reads ⟨M_g⟩ ≈ A (I2 − I3) sin2φ e1⁰ − A (I3 − I1) ψ u,  u = 2cos²φ e2 − sin2φ e3⁰:
    the e1⁰ part keeps the sign of sin 2φ whatever ψ (its least size is the paper's, at ψ = 0),
    the part along u is the turn's to choose.  With ψ = (H·u)/(A (I3 − I1)|u|² τ),
    d(H·u)/dt = −(H·u)/τ.  H_B: the mean H of the last revolution in body axes (the attitude
    turned by psi_rad); returns the commanded ψ, clipped to ±psi_max."""
    I1, I2, I3 = inertia
    c, s = math.cos(psi_rad), math.sin(psi_rad)
    h = np.array([c * H_B[0] + s * H_B[2], H_B[1], -s * H_B[0] + c * H_B[2]])   # reference axes
    S, C2 = math.sin(2 * phi_rad), math.cos(phi_rad) ** 2
    u = np.array([0.0, 2 * C2, -S])
    A = 0.75 * mu / r_m**3
    psi = float(h @ u) / (A * (I3 - I1) * float(u @ u) * tau)
    return float(np.clip(psi, -psi_max, psi_max))


def orbital_gains(params, r_m, mu):
    """(k_p rad/(N·m·s), k_i rad/(N·m·s²)) of the pitch bias's momentum feedback, critically
    damped at τ (docs/model.md §14.4): dH2/dt = −κ' (θ_c − θ_TEA_c) with κ' = κ k_c/(κ + k_c)
    (the gravity-gradient stiffness κ seen through the law's own, k_c = I2 ξ²), and
    θ_c = θ_TEA_c + k_p H2 + k_i ∫H2 gives s² + κ' k_p s + κ' k_i = (s + 1/τ)²."""
    sat = params.satellite
    kappa = pitch_stiffness_gg_Nm_rad(r_m, sat.inertia, mu)
    k_c = sat.I2_kg_m2 * params.xi ** 2
    k_eff = kappa * k_c / (kappa + k_c)
    tau = tau_s(params)
    return 2.0 / (k_eff * tau), 1.0 / (k_eff * tau * tau)


def next_rate(angle, rate, desired, T, rate_max, d_rate_max):
    """The commanded angle's rate for the next update interval T: towards ``desired`` at its end,
    within ±rate_max and within ±d_rate_max of the previous rate (a smooth turn, b quasi-static)."""
    err = desired - angle
    brake = math.sqrt(2.0 * abs(err) * d_rate_max / T)    # the rate that can still stop at it
    want = math.copysign(min(abs(err) / T, brake), err)
    want = min(max(want, rate - d_rate_max), rate + d_rate_max)
    return float(min(max(want, -rate_max), rate_max))

def tea_bias(params, orbit, p, t0=0.0, n_iter=3):
    """The torque-equilibrium attitude of the orbital mode: the held pitch θ_s at which the
    revolution-mean torque about Ox2 vanishes (secant on ``revolution_torques``), and the bias
    θ_c to command in law (14) for the loop to hold it there: I2 [2ξ(u̇ − ω0) + ξ² sin(θ_s − θ_c)]
    = ⟨M_2⟩(θ_s) = 0.  Returns (θ_c, θ_s, the revolution's dict at θ_s), rad."""
    sat = params.satellite
    mu = float(p.mu_m3_s2)
    rv = revolution_mean(params, orbit, p, t0, 0.0)
    kappa = pitch_stiffness_gg_Nm_rad(rv["r_m"], sat.inertia, mu)
    th0, f0 = 0.0, rv["M_B"][1]
    th1 = f0 / kappa                     # M_2(θ) ≈ M_2(0) − κ θ
    for _ in range(n_iter):
        rv = revolution_mean(params, orbit, p, t0, th1)
        f1 = rv["M_B"][1]
        if f1 == f0:
            break
        th0, th1, f0 = th1, th1 - f1 * (th1 - th0) / (f1 - f0), f1
    rv = revolution_mean(params, orbit, p, t0, th1)
    g = 2.0 * params.xi * sat.I2_kg_m2 * params.orbital_signs[1] * (rv["frame_rate_rad_s"] - rv["omega0_rad_s"])
    theta_c = th1 + math.asin(max(-1.0, min(1.0, g / (sat.I2_kg_m2 * params.xi ** 2))))
    return theta_c, th1, rv



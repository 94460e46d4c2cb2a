"""The gyro system's angular momentum H over days: the secular (orbit-averaged) model, days to
capacity from it, and the attitude freedoms that momentum management uses (docs/model.md §14).

The wheels take up the external torques: with the attitude held (ω small, or ω = ω0 OX2 in orbital
mode) the angular-momentum theorem of the gyrostat, d(Iω + H)/dt = M_g + M_a in inertial axes,
gives H once the torques are averaged over a revolution:

    H_I(t) = H_I(t0) + ∫_{t0}^{t} ⟨M_g + M_a⟩_rev(τ) dτ − I ω(t) + I ω(t0)        (secular model)

⟨·⟩_rev: the mean over one revolution of the torques on the *nominal* attitude of the mode (solar:
Ox2 at the Sun, Ox1 in the orbit plane; orbital: the orbital frame), in inertial (true-of-date)
components.  The revolution's geometry (the orbit plane, the Sun, hence φ) drifts slowly: the
node regresses at the J2 rate (−5.08°/day for the ISS orbit), the Sun moves ~1°/day, so φ runs
through its ~59-day cycle; the mean is taken on sample revolutions every ``SAMPLE_S`` and H is the
trapezoid integral between them.  Iω is zero in solar mode (absolute rate ≈ 0) and I2 ω0 OX2 in
orbital mode (it turns with the orbit normal).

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

The aerodynamic torque is odd in the flow direction, and the flow reverses every half revolution,
so its mean over a revolution comes only from the density's variation around the orbit (the
diurnal bulge, the Earth's shadow side) in solar mode; in orbital mode the flow is fixed in body
axes and ρ v² z_c 2RL about Ox2 does not average out (docs/model.md §7.3).  The model takes the
aerodynamic mean by quadrature of the kernel's own torque (``attitude.attitude_terms_many_nb``)
on the sample revolution.

Pure functions of a ``simulate.Params`` (and a ``Run`` for the starting H); the sample
revolutions are propagated with the run's own orbit model (``trajectory.propagate``).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from workbench.dynamics import attitude as att
from workbench.dynamics import frames
from workbench.dynamics import trajectory as tr
from workbench.environment.sun import sun_unit_G
from workbench.environment.timescales import gast_rad, julian_date_split, parse_utc

DAY_S = 86400.0
SAMPLE_S = 0.25 * DAY_S      # spacing of the sample revolutions: φ moves ≤ 1.6° between them
N_QUAD = 128                 # quadrature points per sample revolution (uniform in time)
HORIZON_MAX_S = 120 * DAY_S  # the model looks this far for the capacity (two cycles of φ)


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
    return np.array([gast_rad(jd0, sec0 + float(t)) for t in np.atleast_1d(t_s)])


def greenwich_to_tod(v_G, epoch_utc, t_s):
    """Vectors (N, 3) in Greenwich components at times t_s → true-of-date components."""
    R = _r3(gast_at(epoch_utc, t_s))          # G = R · TOD, so TOD = Rᵀ G
    return np.einsum("nji,nj->ni", R, np.atleast_2d(v_G))


def H_tod(run):
    """The run's H (N, 3) in true-of-date components, N·m·s (body → Greenwich by B, then TOD)."""
    H_B = run.df[["H1_Nms", "H2_Nms", "H3_Nms"]].to_numpy()
    H_G = np.einsum("nij,nj->ni", run.dcm_GB, H_B)
    return greenwich_to_tod(H_G, run.params.initial_state.epoch_utc, run.t_s)


def turned(dcm_GB, angle_rad, mode):
    """The nominal attitude turned by the mode's free angle (docs/model.md §14).

    Solar: ψ about Ox2 (the array normal stays at the Sun): x1 = cosψ x1⁰ − sinψ x3⁰,
    x3 = sinψ x1⁰ + cosψ x3⁰.  Orbital: the pitch bias θ about Ox2 (the orbit normal), same
    formulas.  dcm_GB (…, 3, 3): body axes as columns; angle: scalar or (…)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    x1, x2, x3 = dcm_GB[..., 0], dcm_GB[..., 1], dcm_GB[..., 2]
    c, s = np.asarray(c)[..., None], np.asarray(s)[..., None]
    return np.stack([c * x1 - s * x3, x2, s * x1 + c * x3], axis=-1)


# ---------------------------------------------------------------------------
# the sample revolutions
# ---------------------------------------------------------------------------

def regressed_state(initial, t_s, node_rate_rad_s):
    """The initial state carried t_s seconds on, its plane regressed at the secular J2 rate:
    r, v turned about the true-of-date pole by Ω̇ t (the along-track phase kept; the decay left
    out: at 370 km it is ~0.1 km/day, a 2 % density change over 10 days)."""
    from workbench.dynamics.orbit import InitialState
    ep0 = initial.epoch_utc
    r_G, v_G = np.array(initial.r_G_m), np.array(initial.v_G_m_s)
    v_abs = frames.absolute_velocity_G(r_G, v_G)
    R0 = _r3(gast_at(ep0, 0.0))[0]
    r_T, v_T = R0.T @ r_G, R0.T @ v_abs
    Rn = _r3(np.array([-node_rate_rad_s * t_s]))[0]       # turn by +Ω̇t about z (R3(−x) turns by +x)
    r_T, v_T = Rn @ r_T, Rn @ v_T
    epoch = (np.datetime64(parse_utc(ep0).replace(tzinfo=None)) + np.timedelta64(int(round(t_s * 1e6)), "us"))
    iso = str(epoch) + "Z"
    R1 = _r3(gast_at(iso, 0.0))[0]
    r1 = R1 @ r_T
    v1 = R1 @ v_T - frames.OMEGA_E_RAD_S * np.cross([0.0, 0.0, 1.0], r1)
    return InitialState(f"{initial.name} +{t_s / DAY_S:.2f} d", iso, tuple(map(float, r1)),
                        tuple(map(float, v1)), float("nan"))


def node_rate_rad_s(initial):
    """Secular J2 regression of the initial state's plane: the orbit family's rate (the ISS's mean
    a from the paper's two node instants, docs/model.md §13.1) scaled to this state's osculating a
    and inclination by Ω̇ ∝ a^(−7/2) cos i."""
    from workbench.study import orbit_family as fam
    m = fam.mean_orbit()
    def a_inc(state):
        r, v, inc, _ = fam.node_elements(state)
        mu = tr.load_egm96(2).mu_m3_s2
        return 1.0 / (2.0 / r - v * v / mu), inc
    from workbench.dynamics.orbit import ORBIT_I
    a_I, i_I = a_inc(ORBIT_I)
    a, inc = a_inc(initial)
    return m["raan_rate_rad_s"] * (a / a_I) ** -3.5 * math.cos(inc) / math.cos(i_I)


def revolution_torques(params, state, angle_rad=0.0, n_quad=N_QUAD):
    """Mean external torques over one revolution from ``state`` on the nominal attitude of
    params.mode turned by ``angle_rad`` (``turned``): dict of M_g, M_a (TOD components, N·m),
    the mean orbit normal N and Sun s (TOD), φ (rad), the mean radius (m) and the reference
    axes (TOD, columns) of the attitude at the revolution's start."""
    from workbench.study import simulate as sim
    pr = params.replace(orbit=state, epoch_utc=None, duration_s=None)
    omega0, rev_s, _ = sim._timing(pr)
    span = 1.02 * rev_s
    orbit = tr.propagate(state, span, t_out=np.array([0.0, span]), n_max=params.n_max,
                         c0_m2_kg=params.c0_m2_kg if params.c0_m2_kg is not None else tr.C0_DEFAULT_M2_KG,
                         indices=params.indices)
    # the revolution of the orbital frame, not the Kepler 2π/ω0 (J2 makes them differ by 11 s):
    # its mean rate u̇ = ⟨|r × v_abs|/r²⟩
    t = np.arange(n_quad) * (rev_s / n_quad)
    r, v = orbit.state(t)
    h_rate = np.linalg.norm(np.cross(r, frames.absolute_velocity_G(r, v)), axis=1) / np.einsum("ni,ni->n", r, r)
    u_rate = float(h_rate.mean())
    t = np.arange(n_quad) * (2 * math.pi / u_rate / n_quad)
    r, v = orbit.state(t)
    s = sun_unit_G(state.epoch_utc, t)
    B = turned(sim.nominal_dcm_GB(params.mode, r, v, s, params.orbital_signs), angle_rad, params.mode)
    y = np.zeros((n_quad, att.N_STATE))
    y[:, 0:3], y[:, 3:6] = B[:, 0, :], B[:, 1, :]           # rows b1, b2 of B
    p = sim._kernel_params(pr, orbit, omega0)
    w = att.attitude_terms_many_nb(t, y, p, orbit.dense.rows, orbit.gost_table[None, :])
    def tod(M_B):
        return greenwich_to_tod(np.einsum("nij,nj->ni", B, M_B), state.epoch_utc, t)
    Mg_B, Ma_B = w[:, att.W_MG:att.W_MG + 3], w[:, att.W_MA:att.W_MA + 3]
    Mg = tod(Mg_B).mean(axis=0)
    Ma = tod(Ma_B).mean(axis=0)
    N = greenwich_to_tod(frames.orbit_normal_G(r, v), state.epoch_utc, t).mean(axis=0)
    N /= np.linalg.norm(N)
    sT = greenwich_to_tod(s, state.epoch_utc, t).mean(axis=0)
    sT /= np.linalg.norm(sT)
    ref = np.einsum("ji,jk->ik", _r3(gast_at(state.epoch_utc, 0.0))[0],
                    sim.nominal_dcm_GB(params.mode, r[0], v[0], s[0], params.orbital_signs))
    return {"M_g": Mg, "M_a": Ma, "M_B": (Mg_B + Ma_B).mean(axis=0), "N": N, "s": sT, "phi_rad": float(math.asin(np.clip(sT @ N, -1, 1))),
            "r_m": float(np.linalg.norm(r, axis=1).mean()), "omega0_rad_s": omega0,
            "frame_rate_rad_s": u_rate, "rev_s": 2 * math.pi / u_rate,
            "ref_TOD": ref}


def pitch_stiffness_gg_Nm_rad(r_m, inertia, mu):
    """κ = 3 (μ/r³)(I3 − I1): the gravity-gradient torque about Ox2 of a pitch θ of the orbital
    attitude is −(κ/2) sin 2θ ≈ −κ θ (x = r (cos θ, 0, sin θ) in body axes), N·m/rad."""
    return 3.0 * mu / r_m**3 * (inertia[2] - inertia[0])


def orbital_held_torques(params, state, bias_rad=0.0, n_quad=N_QUAD):
    """``revolution_torques`` of the orbital mode at the attitude the closed loop (14) actually
    holds.  Law (14) about Ox2, m2 = −(I2/I1)(2ξ(ω2 − ω0) + ξ² a33) with a33 = sin(θ − bias) for a
    pitch θ from the orbital frame, in the mean over a revolution where ω2 = u̇ (the frame's own
    rate, which J2 makes differ from the Kepler ω0 of the law by ~2e-6 rad/s):

        ⟨M_2⟩(θ_s) = I2 [2ξ (u̇ − ω0) + ξ² sin(θ_s − bias)]

    so θ_s ≈ bias + (M_2(bias) − 2ξ I2 (u̇ − ω0)) / (κ + I2 ξ²); the wheels then take up ⟨M⟩(θ_s)
    (≈ 14 % less than at the nominal attitude for the paper's ξ = 0.005 1/s: the pitch stiffness
    of the law, I2 ξ² = 0.8 N·m/rad, against the gravity gradient's κ = 0.099 N·m/rad).  One
    step of that linearisation from the commanded bias, evaluated again there."""
    rv = revolution_torques(params, state, bias_rad, n_quad)
    sat = params.satellite
    kappa = pitch_stiffness_gg_Nm_rad(rv["r_m"], sat.inertia, tr.load_egm96(2).mu_m3_s2)
    k_c = sat.I2_kg_m2 * params.xi ** 2 if params.control else 0.0
    if k_c == 0.0:
        return rv
    theta = bias_rad + (rv["M_B"][1] - rate_bias_torque_Nm(params, rv)) / (kappa + k_c)
    return revolution_torques(params, state, theta, n_quad)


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
# H along φ(t): the secular model
# ---------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class SecularH:
    """The secular model's H: at the sample times t_s (s from the epoch), true-of-date components."""
    t_s: np.ndarray
    H_TOD: np.ndarray          # (N, 3) N·m·s
    M_TOD: np.ndarray          # (N, 3) the revolution-mean external torque there, N·m
    phi_rad: np.ndarray

    @property
    def H_norm(self):
        return np.linalg.norm(self.H_TOD, axis=1)

    def days_to(self, capacity_Nms):
        """Days from the epoch until |H| first reaches capacity_Nms (linear between samples);
        inf if not within the model's horizon."""
        Hn = self.H_norm
        k = np.nonzero(Hn >= capacity_Nms)[0]
        if not len(k):
            return math.inf
        k = k[0]
        if k == 0:
            return float(self.t_s[0] / DAY_S)
        f = (capacity_Nms - Hn[k - 1]) / (Hn[k] - Hn[k - 1])
        return float((self.t_s[k - 1] + f * (self.t_s[k] - self.t_s[k - 1])) / DAY_S)

    def rate_Nms_per_day(self, t0_s=None, t1_s=None):
        """|mean of dH/dt| over [t0, t1] (the model's accumulation rate), N·m·s/day."""
        sel = np.ones(len(self.t_s), bool)
        if t0_s is not None:
            sel &= self.t_s >= t0_s
        if t1_s is not None:
            sel &= self.t_s <= t1_s
        k = np.nonzero(sel)[0]
        dH = self.H_TOD[k[-1]] - self.H_TOD[k[0]]
        return float(np.linalg.norm(dH) / ((self.t_s[k[-1]] - self.t_s[k[0]]) / DAY_S))


def secular_H(params, t_start_s, H0_TOD, horizon_s, capacity_Nms=None, sample_s=SAMPLE_S):
    """The secular model from t_start_s (H = H0_TOD there) to t_start_s + horizon_s, stopping one
    sample after |H| passes capacity_Nms (if given)."""
    init = params.initial_state
    rate = node_rate_rad_s(init)
    ts, Ms, Ns, phis = [], [], [], []
    H = [np.asarray(H0_TOD, float)]
    t = float(t_start_s)
    t_end = t_start_s + horizon_s
    I2w = None
    while True:
        st = regressed_state(init, t, rate)
        rv = (orbital_held_torques(params, st) if params.mode == "orbital"
              else revolution_torques(params, st))
        M = rv["M_g"] + rv["M_a"]
        if params.mode == "orbital":   # I ω = I2 ω0 X2' (X2' = ±OX2) turns with the plane
            I2w = params.satellite.I2_kg_m2 * rv["omega0_rad_s"] * params.orbital_signs[1]
        ts.append(t); Ms.append(M); Ns.append(rv["N"]); phis.append(rv["phi_rad"])
        if len(ts) > 1:
            dt = ts[-1] - ts[-2]
            Hn = H[-1] + 0.5 * dt * (Ms[-1] + Ms[-2])
            if I2w is not None:
                Hn = Hn - I2w * (Ns[-1] - Ns[-2])
            H.append(Hn)
        if t >= t_end - 1e-6 or (capacity_Nms is not None and np.linalg.norm(H[-1]) >= capacity_Nms):
            break
        t = min(t + sample_s, t_end)
    return SecularH(np.array(ts), np.array(H), np.array(Ms), np.array(phis))


def secular_from_run(run, horizon_s=HORIZON_MAX_S, capacity_Nms=None, sample_s=SAMPLE_S):
    """The secular model started from a run's H at the end of its first revolution (after the
    transient of the initial rate error)."""
    t = run.t_s
    k = int(np.searchsorted(t, run.rev_s))
    k = min(k, len(t) - 1)
    H0 = H_tod(run)[k]
    return secular_H(run.params, float(t[k]), H0, horizon_s, capacity_Nms, sample_s)


def days_to_capacity(run, capacity_Nms, horizon_s=HORIZON_MAX_S):
    """Days from the epoch until |H| reaches capacity_Nms: from the run itself if it gets there,
    otherwise from the secular model started at the run's first revolution (inf: not within the
    model's horizon)."""
    Hn = run.df["H_norm_Nms"].to_numpy()
    hit = np.nonzero(Hn >= capacity_Nms)[0]
    if len(hit):
        return float(run.t_s[hit[0]] / DAY_S)
    return secular_from_run(run, horizon_s, capacity_Nms).days_to(capacity_Nms)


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


def tea_bias(params, state, n_iter=3):
    """The torque-equilibrium attitude of the orbital mode: the held pitch θ_s at which the
    revolution-mean torque about Ox2 vanishes (secant on ``revolution_torques``), and the bias
    θ_c to command in law (14) for the loop to hold it there: I2 [2ξ(u̇ − ω0) + ξ² sin(θ_s − θ_c)]
    = ⟨M_2⟩(θ_s) = 0.  Returns (θ_c, θ_s, the revolution's dict at θ_s), rad."""
    sat = params.satellite
    mu = tr.load_egm96(2).mu_m3_s2
    rv = revolution_torques(params, state, 0.0)
    kappa = pitch_stiffness_gg_Nm_rad(rv["r_m"], sat.inertia, mu)
    th0, f0 = 0.0, rv["M_B"][1]
    th1 = f0 / kappa                     # M_2(θ) ≈ M_2(0) − κ θ
    for _ in range(n_iter):
        rv = revolution_torques(params, state, th1)
        f1 = rv["M_B"][1]
        if f1 == f0:
            break
        th0, th1, f0 = th1, th1 - f1 * (th1 - th0) / (f1 - f0), f1
    rv = revolution_torques(params, state, th1)
    g = 2.0 * params.xi * sat.I2_kg_m2 * params.orbital_signs[1] * (rv["frame_rate_rad_s"] - rv["omega0_rad_s"])
    theta_c = th1 + math.asin(max(-1.0, min(1.0, g / (sat.I2_kg_m2 * params.xi ** 2))))
    return theta_c, th1, rv


def next_rate(angle, rate, desired, T, rate_max, d_rate_max):
    """The commanded angle's rate for the next update interval T: towards ``desired`` at its end,
    within ±rate_max and within ±d_rate_max of the previous rate (a smooth turn, b quasi-static)."""
    err = desired - angle
    brake = math.sqrt(2.0 * abs(err) * d_rate_max / T)    # the rate that can still stop at it
    want = math.copysign(min(abs(err) / T, brake), err)
    want = min(max(want, rate - d_rate_max), rate + d_rate_max)
    return float(min(max(want, -rate_max), rate_max))

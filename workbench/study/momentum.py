"""The gyro system's angular momentum H over days: the secular (orbit-averaged) model and the days
to wheel capacity from it (docs/model.md §14.1–14.2).

The wheels take up the external torques: with the attitude held (ω small, or ω = ω0 OX2 in orbital
mode) the angular-momentum theorem of the gyrostat, d(Iω + H)/dt = M_g + M_a in inertial axes,
gives H once the torques are averaged over a revolution:

    H_I(t) = H_I(t0) + ∫_{t0}^{t} ⟨M_g + M_a⟩_rev(τ) dτ − I ω(t) + I ω(t0)        (secular model)

⟨·⟩_rev: the mean over one revolution of the torques on the attitude the mode holds (solar: Ox2 at
the Sun, Ox1 in the orbit plane; orbital: the orbital frame, displaced in pitch as law (14) lets
the mean torque push it), in inertial (true-of-date) components (``momentum_law.revolution_mean``,
whose closed form (G), (Gψ) shows the ∝ sin 2φ solar accumulation).  The geometry drifts slowly:
the node regresses at the J2 rate (−5.08°/day for the ISS orbit), the Sun moves ~1°/day, so φ runs
through its ~59-day cycle; the mean is taken on sample revolutions of the orbit itself (the run's,
then propagated on) every ``SAMPLE_S`` and H is the trapezoid integral between them.  Iω is zero in
solar mode (absolute rate ≈ 0) and I2 u̇ X2' in orbital mode (it turns with the orbit normal).

Pure functions of a ``simulate.Run`` (its H after the first revolution and its orbit); the orbit
beyond the run is propagated with the run's own orbit model (``trajectory.propagate``).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from workbench.dynamics import trajectory as tr
from workbench.environment.timescales import parse_utc
from workbench.study.momentum_law import (N_QUAD, greenwich_to_tod, orbital_held_mean, orbital_held_means,
                                          revolution_mean, revolution_means)

DAY_S = 86400.0
SAMPLE_S = 0.5 * DAY_S       # spacing of the sample revolutions: φ moves ≤ 3.2° between them
HORIZON_MAX_S = 60 * DAY_S   # the model looks this far for the capacity (one cycle of φ, ~59 days)


def H_tod(run):
    """The run's H (N, 3) in true-of-date components, N·m·s (body → Greenwich by B, then TOD)."""
    H_B = run.df[["H1_Nms", "H2_Nms", "H3_Nms"]].to_numpy()
    H_G = np.einsum("nij,nj->ni", run.dcm_GB, H_B)
    return greenwich_to_tod(H_G, run.params.initial_state.epoch_utc, run.t_s)


# ---------------------------------------------------------------------------
# the sample revolutions
# ---------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True, eq=False)
class Track:
    """A stretch of the run's orbit: its solution (dense output over [t_begin, t_end], s from the
    run's epoch), and the attitude kernel's parameters for it (the law's ω0 is the run's)."""
    orbit: tr.OrbitSolution
    p: np.ndarray
    t_begin: float        # the orbit's own t = 0, in the run's time
    t_end: float


# The orbit beyond the run only places the sample revolutions: at rtol 1e-10 (atol ×100) a 2-day
# piece departs from the run's 1e-12 by < 5 cm (0.046 m on 15 Nov 2004) for 56 % of the right-hand
# side's evaluations; the days to capacity move by < 1e-6 day.
TRACK_RTOL = 1e-10
TRACK_ATOL = tuple(100.0 * a for a in tr.ORBIT_ATOL)


def track(params, state, span_s, omega0_rad_s=None, c0_m2_kg=None, t_begin=0.0,
          rtol=None, atol=None):
    """Propagate ``state`` (at the run's time t_begin) over span_s with the run's orbit model
    (its tolerances unless rtol/atol are given)."""
    from workbench.study import simulate as sim
    pr = params.replace(orbit=state, epoch_utc=None, duration_s=None)
    if omega0_rad_s is None:
        omega0_rad_s = sim._timing(pr)[0]
    c0 = (params.c0_m2_kg if params.c0_m2_kg is not None else tr.C0_DEFAULT_M2_KG) if c0_m2_kg is None else c0_m2_kg
    tol = {} if rtol is None else {"rtol": rtol, "atol": tr.ORBIT_ATOL if atol is None else atol}
    orbit = tr.propagate(state, span_s, t_out=np.array([0.0, span_s]), n_max=params.n_max,
                         c0_m2_kg=c0, indices=params.indices, **tol)
    gost = params.replace(atmosphere="gost", space_weather="paper")  # the model's density: GOST
    return Track(orbit, sim._kernel_params(gost, orbit, omega0_rad_s), float(t_begin), float(t_begin + span_s))


def _where(params, state, where):
    if where is None:
        rev0 = params.replace(orbit=state, epoch_utc=None, duration_s=None).rev_estimate_s
        where = (track(params, state, 1.02 * rev0), 0.0)
    tk, t_run = where
    return tk.orbit, tk.p, t_run - tk.t_begin


def revolution_torques(params, state=None, angle_rad=0.0, n_quad=N_QUAD, where=None):
    """``momentum_law.revolution_mean`` from ``state`` (propagated over a revolution), or
    ``where`` = (Track, t) along a longer orbit (t in the run's time)."""
    return revolution_mean(params, *_where(params, state, where), angle_rad, n_quad)


def orbital_held_torques(params, state=None, bias_rad=0.0, n_quad=N_QUAD, where=None):
    """``momentum_law.orbital_held_mean`` from ``state`` or along ``where`` (see above)."""
    orbit, p, t0 = _where(params, state, where)
    return orbital_held_mean(params, orbit, p, t0, bias_rad, n_quad=n_quad)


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


# The orbit beyond the run is propagated this much at a time, so that the model, which stops one
# sample after the capacity, propagates at most this much past it (10 days cost a 15 Nov 2004 solar
# run 6 days of orbit it never used).
CHUNK_S = 2 * DAY_S


def secular_H(params, t_start_s, H0_TOD, horizon_s, capacity_Nms=None, sample_s=SAMPLE_S,
              tracks=None, omega0_rad_s=None, c0_m2_kg=None):
    """The secular model from t_start_s (H = H0_TOD there) to t_start_s + horizon_s, stopping one
    sample after |H| passes capacity_Nms (if given).  The sample revolutions lie on the orbit
    itself (its decay and its eccentricity vector matter to the aerodynamic mean: the density
    varies by ~±15 % around an orbit of e = 1e-3 at a 50-km scale height): on ``tracks`` where
    given (e.g. the run's own orbit), beyond them propagated on from the last one in CHUNK_S
    pieces at TRACK_RTOL."""
    tracks = list(tracks or [])
    if not tracks:
        tracks.append(track(params, params.initial_state, min(CHUNK_S, t_start_s + horizon_s + 2 * DAY_S),
                            omega0_rad_s, c0_m2_kg))
    omega0 = float(tracks[0].p.omega0_rad_s)
    rev_need = 1.05 * 2 * math.pi / omega0

    def where(t):
        for tk in tracks:
            if tk.t_begin <= t and t + rev_need <= tk.t_end:
                return tk, t
        last = tracks[-1]
        tb = min(t, last.t_end)
        r, v = last.orbit.state(np.array([tb - last.t_begin]))
        from workbench.dynamics.orbit import InitialState
        ep = (np.datetime64(parse_utc(params.initial_state.epoch_utc).replace(tzinfo=None))
              + np.timedelta64(int(round(tb * 1e6)), "us"))
        st = InitialState(f"{params.initial_state.name} +{tb / DAY_S:.2f} d", str(ep) + "Z",
                          tuple(map(float, r[0])), tuple(map(float, v[0])), float("nan"))
        tk = track(params, st, CHUNK_S + (t - tb), omega0, c0_m2_kg, t_begin=tb,
                   rtol=TRACK_RTOL, atol=TRACK_ATOL)
        tracks.append(tk)
        return tk, t

    t_end = t_start_s + horizon_s
    times = [float(t_start_s)]
    while times[-1] < t_end - 1e-6:
        times.append(min(times[-1] + sample_s, t_end))
    ts, Ms, Ns, phis = [], [], [], []
    H = [np.asarray(H0_TOD, float)]
    I2w = None
    i = 0
    while i < len(times):
        tk, _ = where(times[i])
        j = i + 1          # the following samples whose revolutions lie on the same track: at once
        while j < len(times) and times[j] + rev_need <= tk.t_end:
            j += 1
        t0s = np.array(times[i:j]) - tk.t_begin
        rv = (orbital_held_means(params, tk.orbit, tk.p, t0s) if params.mode == "orbital"
              else revolution_means(params, tk.orbit, tk.p, t0s))
        for m in range(j - i):
            M = rv["M_g"][m] + rv["M_a"][m]
            if params.mode == "orbital":   # I ω = I2 ω0 X2' (X2' = ±OX2) turns with the plane
                I2w = params.satellite.I2_kg_m2 * rv["frame_rate_rad_s"][m] * params.orbital_signs[1]
            ts.append(times[i + m]); Ms.append(M); Ns.append(rv["N"][m]); phis.append(float(rv["phi_rad"][m]))
            if len(ts) > 1:
                dt = ts[-1] - ts[-2]
                Hn = H[-1] + 0.5 * dt * (Ms[-1] + Ms[-2])
                if I2w is not None:
                    Hn = Hn - I2w * (Ns[-1] - Ns[-2])
                H.append(Hn)
            if capacity_Nms is not None and np.linalg.norm(H[-1]) >= capacity_Nms:
                return SecularH(np.array(ts), np.array(H), np.array(Ms), np.array(phis))
        i = j
    return SecularH(np.array(ts), np.array(H), np.array(Ms), np.array(phis))


def secular_from_run(run, horizon_s=HORIZON_MAX_S, capacity_Nms=None, sample_s=SAMPLE_S):
    """The secular model started from a run's H at the end of its first revolution (after the
    transient of the initial rate error), along the run's own orbit and on beyond it."""
    from workbench.study import simulate as sim
    t = run.t_s
    k = min(int(np.searchsorted(t, run.rev_s)), len(t) - 1)
    H0 = H_tod(run)[k]
    gost = run.params.replace(atmosphere="gost", space_weather="paper")
    own = Track(run.orbit, sim._kernel_params(gost, run.orbit, run.omega0_rad_s), 0.0, float(t[-1]))
    return secular_H(run.params, float(t[k]), H0, horizon_s, capacity_Nms, sample_s,
                     tracks=[own], omega0_rad_s=run.omega0_rad_s, c0_m2_kg=run.c0_m2_kg)


def days_to_capacity(run, capacity_Nms, horizon_s=HORIZON_MAX_S):
    """Days from the epoch until |H| reaches capacity_Nms: from the run itself if it gets there,
    otherwise from the secular model started at the run's first revolution (inf: not within the
    model's horizon)."""
    Hn = run.df["H_norm_Nms"].to_numpy()
    hit = np.nonzero(Hn >= capacity_Nms)[0]
    if len(hit):
        return float(run.t_s[hit[0]] / DAY_S)
    return secular_from_run(run, horizon_s, capacity_Nms).days_to(capacity_Nms)

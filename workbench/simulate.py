"""One entry point: a frozen ``Params`` and ``simulate(params) -> Run``.

The orbit is propagated first (it does not depend on the attitude: c₀ is constant, docs/model.md §3),
then the attitude equations (``attitude.py``) are integrated along its dense output, and the
outputs of the paper's figures are computed at the output times: γ, δ, δ′, β, ϑ, φ, u, ω, H,
Ḣ and their magnitudes, and the micro-acceleration b at the body points.
"""
from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import atmosphere_gost as gost
from . import attitude as att
from . import frames, integrator, microaccel
from . import orbit as _o
from . import trajectory as tr
from .orbit import ORBITS, InitialState
from .sun import sun_knots_nb, sun_unit_G

DEG = math.pi / 180.0
MODES = ("solar", "orbital")
XI_DEFAULT_1_S = {"solar": 0.2, "orbital": 0.005}   # paper §2, §3
POINT_P_B_M = (-2.5, 0.7, 0.7)                       # paper §1
DAY_S = 86400.0
MAX_POINT_M = 50.0  # a body point farther than this from the centre of mass is not on board


@dataclass(frozen=True)
class Satellite:
    """The paper's satellite (§1): mass, principal moments of inertia, cylinder and panels."""

    mass_kg: float = 7800.0
    I1_kg_m2: float = 4500.0
    I2_kg_m2: float = 32000.0
    I3_kg_m2: float = 30000.0
    R_m: float = 1.05        # cylinder radius
    L_m: float = 7.3         # cylinder length (axis Ox1)
    S_b_m2: float = 65.0     # total area of the two panels (plane Ox1x3)
    z_c_m: float = 0.3       # x1 of the cylinder's centre
    z_b_m: float = 0.3       # x1 of the panels' centre

    def __post_init__(self):
        for name in ("mass_kg", "I1_kg_m2", "I2_kg_m2", "I3_kg_m2", "R_m", "L_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"satellite.{name}={v} must be > 0")
        if not (self.S_b_m2 >= 0):
            raise ValueError(f"satellite.S_b_m2={self.S_b_m2} must be >= 0")
        I = sorted((self.I1_kg_m2, self.I2_kg_m2, self.I3_kg_m2))
        if I[0] + I[1] < I[2]:
            raise ValueError(f"satellite inertia ({self.I1_kg_m2}, {self.I2_kg_m2}, {self.I3_kg_m2}) "
                             "kg m² violates the triangle inequality I_i + I_j >= I_k")
        for name in ("z_c_m", "z_b_m"):
            if abs(getattr(self, name)) > MAX_POINT_M:
                raise ValueError(f"satellite.{name}={getattr(self, name)} must be within ±{MAX_POINT_M} m")

    @property
    def inertia(self):
        return np.array([self.I1_kg_m2, self.I2_kg_m2, self.I3_kg_m2])


@dataclass(frozen=True)
class Params:
    """Everything a run depends on; defaults are the paper's solar run on orbit I."""

    orbit: str | InitialState = "I"
    mode: str = "solar"
    xi_1_s: float | None = None                  # gain ξ; None: 0.2 (solar) or 0.005 (orbital)
    satellite: Satellite = Satellite()
    points_B_m: tuple = (POINT_P_B_M,)           # body points for b; the first is "P"
    orbital_signs: tuple[int, int] = (1, 1)      # Ox1 = ±OX3, Ox2 = ±OX2 (orbital mode)
    omega0_deg_s: tuple[float, float, float] = (0.01, 0.01, 0.01)  # ω(0), paper §2, §3
    epoch_utc: str | None = None                 # override the initial state's epoch
    duration_s: float | None = None              # None: one revolution + 2 days
    step_first_rev_s: float = 1.0
    step_after_s: float = 10.0
    indices: tr.AtmosphereIndices = tr.AtmosphereIndices()
    c0_m2_kg: float | None = None                # None: S_v/m of the nominal attitude, 1-rev mean
    n_max: int = 16
    gravity_gradient: bool = True
    aero: bool = True
    control: bool = True
    printed_law_8: bool = False                  # True: (8) as printed (2 n1 n2 in m3), to compare
    rtol: float = 1e-9                           # attitude integrator (orbit: trajectory.ORBIT_RTOL)

    def __post_init__(self):
        if isinstance(self.orbit, str) and self.orbit not in ORBITS:
            raise ValueError(f"orbit={self.orbit!r} is not one of {sorted(ORBITS)} or an InitialState")
        if not isinstance(self.orbit, (str, InitialState)):
            raise ValueError(f"orbit={self.orbit!r} must be 'I', 'II' or an InitialState")
        if self.mode not in MODES:
            raise ValueError(f"mode={self.mode!r} is not one of {MODES}")
        if self.xi_1_s is not None and not (np.isfinite(self.xi_1_s) and 0 < self.xi_1_s <= 10):
            raise ValueError(f"xi_1_s={self.xi_1_s} must satisfy 0 < xi <= 10 1/s")
        pts = np.asarray(self.points_B_m, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
            raise ValueError(f"points_B_m={self.points_B_m!r} must be a sequence of (x1, x2, x3) in m")
        far = np.linalg.norm(pts, axis=1) > MAX_POINT_M
        if np.any(far) or not np.all(np.isfinite(pts)):
            bad = pts[far][0] if np.any(far) else pts[~np.isfinite(pts).all(1)][0]
            raise ValueError(f"points_B_m: point {tuple(float(v) for v in bad)} is outside |d| <= {MAX_POINT_M} m")
        if tuple(self.orbital_signs) not in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            raise ValueError(f"orbital_signs={self.orbital_signs!r} must be (±1, ±1)")
        if not all(np.isfinite(self.omega0_deg_s)) or len(self.omega0_deg_s) != 3:
            raise ValueError(f"omega0_deg_s={self.omega0_deg_s!r} must be three finite numbers")
        if self.duration_s is not None and not (np.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"duration_s={self.duration_s} must be > 0")
        for name in ("step_first_rev_s", "step_after_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v} must be > 0")
            if self.duration_s is not None and v > self.duration_s:
                raise ValueError(f"{name}={v} is larger than duration_s={self.duration_s}")
        if self.c0_m2_kg is not None and not (np.isfinite(self.c0_m2_kg) and self.c0_m2_kg >= 0):
            raise ValueError(f"c0_m2_kg={self.c0_m2_kg} must be >= 0")
        if not (1e-13 <= self.rtol <= 1e-6):
            raise ValueError(f"rtol={self.rtol} must be within 1e-13..1e-6")

    @property
    def xi(self) -> float:
        return XI_DEFAULT_1_S[self.mode] if self.xi_1_s is None else float(self.xi_1_s)

    @property
    def initial_state(self) -> InitialState:
        s = ORBITS[self.orbit] if isinstance(self.orbit, str) else self.orbit
        return dataclasses.replace(s, epoch_utc=self.epoch_utc) if self.epoch_utc else s

    @property
    def orbit_name(self) -> str:
        return self.initial_state.name

    def replace(self, **changes) -> "Params":
        return dataclasses.replace(self, **changes)


def preset(orbit: str, mode: str, **changes) -> Params:
    """The paper's runs: ('I', 'solar'), ('II', 'solar'), ('II', 'orbital'), ('I', 'orbital')."""
    return Params(orbit=orbit, mode=mode, **changes)


PAPER_RUNS = (("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital"))


@dataclass(frozen=True, eq=False)
class Run:
    """A finished simulation: ``df`` (indexed by t_s) and the parameters it ran with."""

    params: Params
    df: pd.DataFrame
    orbit: tr.OrbitSolution = field(repr=False)
    dense: integrator.DenseSolution | None = field(repr=False)  # attitude state at any t (None: not kept)
    omega0_rad_s: float = 0.0
    rev_s: float = 0.0                                        # 2π/ω0
    c0_m2_kg: float = 0.0
    G: np.ndarray = field(repr=False, default=None)           # (N,3,3): b(d) = G d + b_drag
    b_drag: np.ndarray = field(repr=False, default=None)      # (N,3)
    dcm_GB: np.ndarray = field(repr=False, default=None)      # (N,3,3) the paper's B
    dcm_OB: np.ndarray = field(repr=False, default=None)      # (N,3,3) the paper's A
    s_B: np.ndarray = field(repr=False, default=None)         # (N,3) Earth→Sun unit vector, body axes
    nfev: int = 0

    @property
    def t_s(self) -> np.ndarray:
        return self.df.index.to_numpy()

    def b_at(self, points_B_m, out=None) -> np.ndarray:
        """b (m/s²) at body point(s): (N,3) for one point, (N,P,3) for several."""
        return microaccel.microaccel(points_B_m, self.G, self.b_drag, out)

    def field_stats(self, points_B_m, steady=True):
        """max|b| (P,) and b's extent per axis (P,3) at each point, over the steady part."""
        first = int(np.searchsorted(self.t_s, self.rev_s)) if steady else 0
        return microaccel.field_stats(points_B_m, self.G, self.b_drag, first)

    def steady(self) -> pd.DataFrame:
        """The rows after the first revolution (the paper's figures "в, г")."""
        return self.df[self.df.index >= self.rev_s]


def _mean_motion(mu, r_G, v_G, omega_E):
    v_abs = frames.absolute_velocity_G(r_G, v_G, omega_E)
    a = 1.0 / (2.0 / np.linalg.norm(r_G) - v_abs @ v_abs / mu)  # vis-viva
    return math.sqrt(mu / a**3)


def nominal_dcm_GB(mode, r_G, v_G, s_G, signs=(1, 1), omega_E=frames.OMEGA_E_RAD_S):
    """Body axes (columns) of the ideal attitude: solar rest (11) with n3 = +n3°, or orbital (13)."""
    N = frames.orbit_normal_G(r_G, v_G, omega_E)
    if mode == "solar":
        c = np.einsum("...i,...i", s_G, N)[..., None]
        q = np.sqrt(1.0 - c**2)
        x1, x2, x3 = np.cross(s_G, N) / q, np.broadcast_to(s_G, N.shape), (N - c * s_G) / q
    else:
        x1 = signs[0] * frames.unit(np.asarray(r_G, float))
        x2 = signs[1] * N
        x3 = np.cross(x1, x2)
    return np.stack([x1, x2, x3], axis=-1)


def _sv_over_m(sat, v_B):
    v1, v2, v3 = np.moveaxis(np.asarray(v_B), -1, 0)
    v = np.sqrt(v1**2 + v2**2 + v3**2)
    return (math.pi * sat.R_m**2 * abs(v1) + sat.S_b_m2 * abs(v2)
            + 2 * sat.R_m * sat.L_m * np.sqrt(v2**2 + v3**2)) / v / sat.mass_kg


def nominal_c0(params: Params, first_rev: tr.OrbitSolution) -> float:
    """S_v/m (m²/kg) of the mode's nominal attitude, averaged over the given revolution."""
    r, v = first_rev.r_G_m, first_rev.v_G_m_s
    dcm = nominal_dcm_GB(params.mode, r, v, first_rev.sun_G(), params.orbital_signs)
    v_B = np.einsum("nji,nj->ni", dcm, v)
    return float(np.mean(_sv_over_m(params.satellite, v_B)))


def output_times(rev_s, duration_s, step_first_s, step_after_s):
    """Every step_first_s through the first revolution, every step_after_s after it, ending
    exactly at duration_s (no output time past the end, whatever the rounding)."""
    eps = 1e-9 * max(1.0, duration_s)
    first = np.arange(0.0, min(rev_s, duration_s) - eps, step_first_s)
    start = first[-1] + step_first_s if len(first) else 0.0
    later = start + np.arange(0.0, max(duration_s - start, 0.0) + eps, step_after_s)
    t = np.concatenate([first, later[later < duration_s - eps]])
    return np.append(t, duration_s)


def _kernel_params(params: Params, orbit: tr.OrbitSolution, omega0):
    sat = params.satellite
    op = orbit.params
    p = np.zeros(att.P_LEN)
    p[att.P_I1], p[att.P_I2], p[att.P_I3] = sat.inertia
    p[att.P_R], p[att.P_L], p[att.P_SB] = sat.R_m, sat.L_m, sat.S_b_m2
    p[att.P_ZC], p[att.P_ZB], p[att.P_MASS] = sat.z_c_m, sat.z_b_m, sat.mass_kg
    p[att.P_MU] = op[_o.P_MU]
    p[att.P_OMEGA_E] = op[_o.P_OMEGA_E]
    p[att.P_XI] = params.xi
    p[att.P_MODE] = att.MODE_SOLAR if params.mode == "solar" else att.MODE_ORBITAL
    p[att.P_OMEGA0] = omega0
    p[att.P_SIGN1], p[att.P_SIGN2] = params.orbital_signs
    for a, o in ((att.P_JD0, _o.P_JD0), (att.P_SEC0, _o.P_SEC0), (att.P_DOY, _o.P_DOY),
                 (att.P_F107, _o.P_F107), (att.P_F81, _o.P_F81), (att.P_KP, _o.P_KP),
                 (att.P_F0, _o.P_F0)):
        p[a] = op[o]
    p[att.P_GRAVITY] = float(params.gravity_gradient)
    p[att.P_AERO] = float(params.aero)
    p[att.P_CONTROL] = float(params.control)
    p[att.P_LAW8_N1N2] = 2.0 if params.printed_law_8 else 1.0  # paperfix (8), see control.py
    p[att.P_YEAR] = op[_o.P_YEAR]
    phi1 = orbit.gost_table[gost.OFF_PHI1]
    p[att.P_COS_PHI1], p[att.P_SIN_PHI1] = math.cos(phi1), math.sin(phi1)
    p[att.P_SUN_T0], p[att.P_SUN_DT] = -SUN_KNOT_S, SUN_KNOT_S
    return p


SUN_KNOT_S = 3600.0  # spacing of the Sun table's knots (bound: attitude.sun_table_nb)


def _work_array(p, duration_s):
    """a3 of the attitude right-hand side: row 0 its work vector, rows 1.. the Sun's knots
    from t = −Δ to past the end (4 knots at least around any t of the run)."""
    n = int(math.ceil(duration_s / SUN_KNOT_S)) + 4
    a3 = np.zeros((1 + n, att.W_LEN))
    knots = np.zeros((n, 4))
    sun_knots_nb(p[att.P_JD0], p[att.P_SEC0], p[att.P_SUN_T0], p[att.P_SUN_DT], knots)
    a3[1:, :4] = knots
    return a3


def attitude_atol(rtol, I1_kg_m2):
    """Absolute tolerances of [b1, b2, ω, h] that go with rtol.

    B and ω at 0.01·rtol (rad, rad/s).  H = I1·h only integrates the control torque (it does
    not feed back), and the controlled modes (time constant 1/ξ) put rounding-level jitter into
    M_c that a tight H tolerance would make the integrator chase with sub-second steps; H is
    therefore held to 1e5·rtol N·m·s (1e-4 N·m·s at the default rtol, against |H| ~ 10–300).
    """
    return np.r_[np.full(6, 1e-2 * rtol), np.full(3, 1e-2 * rtol), np.full(3, 1e5 * rtol / I1_kg_m2)]


# Orbits shared between runs that differ only in the attitude (the ξ sweeps, the claims'
# reference runs): the orbit does not depend on the attitude (docs/model.md §3), so runs with
# the same initial state, duration, geopotential, indices and c₀ propagate it once.  Small
# and for short runs only (a 2-day orbit is ~1 MB); thread-safe, one computation per key.
_ORBIT_CACHE_MAX = 8
_ORBIT_CACHE_MAX_S = 10 * DAY_S
_orbit_cache: dict = {}
_orbit_pending: dict = {}
_orbit_lock = threading.Lock()


def _shared(key, duration_s, compute):
    if duration_s > _ORBIT_CACHE_MAX_S:
        return compute()
    while True:
        with _orbit_lock:
            if key in _orbit_cache:
                return _orbit_cache[key]
            event = _orbit_pending.get(key)
            if event is None:
                event = _orbit_pending[key] = threading.Event()
                break
        event.wait()
    try:
        value = compute()
        with _orbit_lock:
            if len(_orbit_cache) >= _ORBIT_CACHE_MAX:
                _orbit_cache.pop(next(iter(_orbit_cache)))
            _orbit_cache[key] = value
        return value
    finally:
        with _orbit_lock:
            _orbit_pending.pop(key, None)
        event.set()


def _orbit_for(params: Params, init, rev_s, duration, progress):
    """(c₀, the run's orbit): c₀ from the nominal attitude over the first revolution unless given."""
    c0 = params.c0_m2_kg
    if c0 is None:
        span = min(rev_s, duration)
        first = _shared(("c0", init, span, params.n_max, params.indices), span,
                        lambda: tr.propagate(init, span, min(60.0, span), n_max=params.n_max,
                                             indices=params.indices, rtol=1e-10))
        c0 = nominal_c0(params, first)
    orbit = _shared(("orbit", init, duration, params.n_max, params.indices, c0), duration,
                    lambda: tr.propagate(init, duration, t_out=np.array([0.0, duration]),
                                         n_max=params.n_max, c0_m2_kg=c0, indices=params.indices,
                                         progress=progress))
    return c0, orbit


# keep_dense=None: keep the attitude's dense rows (784 B per step, ~7 MB per solar day) for runs
# up to this duration (the paper's runs: one revolution + 2 days), not for longer ones
KEEP_DENSE_MAX_S = 3 * DAY_S


def simulate(params: Params, *, progress=None, keep_dense=None) -> Run:
    """Run the model: orbit, attitude, and the figure quantities at the output times.

    ``progress(t_done_s, duration_s)``: called about every 0.3 s of wall time during the
    integrations (orbit, then attitude; the result does not depend on it).
    ``keep_dense``: keep the attitude's continuous solution (``Run.dense``, 784 B per step);
    None keeps it for runs up to KEEP_DENSE_MAX_S (3 days) and drops it (None) beyond.
    """
    init = params.initial_state
    mu = tr.load_egm96(params.n_max).mu_m3_s2
    omega0 = _mean_motion(mu, np.array(init.r_G_m), np.array(init.v_G_m_s), frames.OMEGA_E_RAD_S)
    rev_s = 2 * math.pi / omega0
    duration = params.duration_s if params.duration_s is not None else rev_s + 2 * DAY_S
    if keep_dense is None:
        keep_dense = duration <= KEEP_DENSE_MAX_S
    orbit_progress = attitude_progress = None
    if progress is not None:  # the orbit takes about a fifth of a run's integration time
        orbit_progress = lambda t, total: progress(0.2 * t, duration)
        attitude_progress = lambda t, total: progress(0.2 * duration + 0.8 * t, duration)
    c0, orbit = _orbit_for(params, init, rev_s, duration, orbit_progress)
    t_out = output_times(rev_s, duration, params.step_first_rev_s, params.step_after_s)
    # initial attitude (paper §2, §3): the ideal one, h(0) = 0, ω(0) from the parameters
    s0 = sun_unit_G(init.epoch_utc, 0.0)
    B0 = nominal_dcm_GB(params.mode, np.array(init.r_G_m), np.array(init.v_G_m_s), s0,
                        params.orbital_signs)
    y0 = np.r_[B0[0], B0[1], np.asarray(params.omega0_deg_s) * DEG, np.zeros(3)]
    p = _kernel_params(params, orbit, omega0)
    gost_table = orbit.gost_table[None, :]
    segments = (tr.day_segments(p, duration, att.P_DOY, att.P_YEAR, att.P_SEC0)
                if params.aero else ())
    status, t_reached, y, n_out, dense, nfev = integrator.solve(
        integrator.MODEL_ATTITUDE, y0, t_out, p, (orbit.dense.rows, gost_table, _work_array(p, duration)),
        t_end=duration, rtol=params.rtol, atol=attitude_atol(params.rtol, params.satellite.I1_kg_m2),
        segments=segments, progress=attitude_progress, keep_dense=keep_dense)
    if status != integrator.STATUS_OK:
        raise RuntimeError(f"attitude integration stopped at t = {t_reached:.1f} s: "
                           f"{integrator.STATUS_TEXT[status]}")
    return _assemble(params, orbit, dense, t_out, y, p, gost_table, omega0, rev_s, c0, nfev)


def _assemble(params, orbit, dense, t, y, p, gost_table, omega0, rev_s, c0, nfev):
    """The run's table and arrays from the states at the output times: one fused kernel
    (attitude.assemble_nb) writes every column; the DataFrame wraps its block without a copy."""
    n = t.size
    cols = np.empty((len(att.OUT_COLUMNS), n))
    G = np.empty((n, 3, 3))
    b_drag = np.empty((n, 3))
    dcm_GB = np.empty((n, 3, 3))
    dcm_OB = np.empty((n, 3, 3))
    s_B = np.empty((n, 3))
    point = np.array(params.points_B_m[0], dtype=np.float64)
    att.assemble_nb(integrator._writable(t), integrator._writable(y), p, orbit.dense.rows,
                    gost_table, point, cols, G, b_drag, dcm_GB, dcm_OB, s_B)
    utc = orbit.utc[0] + np.round(t * 1e9).astype("timedelta64[ns]")
    df = pd.DataFrame(cols.T, index=pd.Index(t, name="t_s"), columns=list(att.OUT_COLUMNS), copy=False)
    df.insert(0, "utc", utc)
    return Run(params, df, orbit, dense, omega0, rev_s, c0, G, b_drag, dcm_GB, dcm_OB, s_B, nfev)

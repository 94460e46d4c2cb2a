"""One entry point: a frozen ``Params`` and ``simulate(params) -> Run``.

The orbit is propagated first (it does not depend on the attitude: c₀ is constant, docs/model.md §3),
then the attitude equations (``attitude.py``) are integrated along its dense output, and the
outputs of the paper's figures are computed at the output times: γ, δ, δ′, β, ϑ, φ, u, ω, H,
Ḣ and their magnitudes, and the micro-acceleration b at the body points.

Every parameter is checked where it enters (``Params``, ``Satellite``): a wrong type is a
``TypeError`` and a value out of range a ``ValueError``, each naming the field, the value and the
allowed range; ``simulate`` refuses, before any work, a run whose output would not fit in memory
(``DoesNotFitError``, a ``ValueError`` saying which step or duration would fit).
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import numbers
import warnings
import threading
import weakref
from pathlib import Path
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from workbench.environment import atmosphere_gost as gost
from workbench.dynamics import attitude as att
from workbench.dynamics import attitude_stiff
from workbench.dynamics.attitude import attitude_atol
from workbench.dynamics import frames, integrator, microaccel
from workbench.dynamics.frames import nominal_dcm_GB  # noqa: F401  (the nominal attitude; re-exported)
from workbench.study import momentum_law
from workbench.dynamics import trajectory as tr
from workbench.study import runstore
from workbench.dynamics.orbit import MU_NOMINAL_M3_S2, ORBITS, InitialState
from workbench.environment.sun import sun_knots_nb, sun_unit_G
from workbench.numerics.kernel_types import make, replaced
from workbench.environment.timescales import EPOCH_MAX_UTC, parse_utc

DEG = math.pi / 180.0
MODES = ("solar", "orbital")
MOMENTUM_MODES = momentum_law.MOMENTUM_MODES
XI_DEFAULT_1_S = {"solar": 0.2, "orbital": 0.005}   # paper §2, §3
POINT_P_B_M = (-2.5, 0.7, 0.7)                       # paper §1
DAY_S = 86400.0
MAX_POINT_M = 50.0  # a body point farther than this from the centre of mass is refused (a unit slip)
PANEL_X1_M = 2.5    # panel side along x1 (the paper gives only the total area S_b; recording.py draws the same)
PANEL_HALF_THICKNESS_M = 0.05   # how far off its plane a point still counts as on a panel
OMEGA0_MAX_DEG_S = 1.0  # |ω(0)| bound: the paper's initial rate error is small (0.01 deg/s per axis,
#                         §2, §3); 1 deg/s is 100× that and 15× the orbital rate (0.065 deg/s)


class OffBoardWarning(UserWarning):
    """A body point of ``Params.points_B_m`` lies outside the satellite's hull (``Satellite.on_board``)."""


class DoesNotFitError(ValueError):
    """A run whose output or integrator storage would not fit in the memory available."""


def _real(name, v, *, none_ok=False):
    """v as a float; TypeError naming the field for anything but a real number (bools excluded)."""
    if v is None and none_ok:
        return None
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise TypeError(f"{name}={v!r} must be a real number{' or None' if none_ok else ''}, "
                        f"not {type(v).__name__}")
    return float(v)


def _vector(name, v, n):
    """v as a tuple of n finite floats; TypeError / ValueError naming the field."""
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__"):
        raise TypeError(f"{name}={v!r} must be a sequence of {n} numbers, not {type(v).__name__}")
    if len(v) != n:
        raise ValueError(f"{name}={_show(v)} has {len(v)} components; it needs exactly {n}")
    out = tuple(_real(f"{name}[{i}]", x) for i, x in enumerate(v))
    if not all(math.isfinite(x) for x in out):
        raise ValueError(f"{name}={_show(v)} must be finite")
    return out


def _show(v):
    try:
        return repr(tuple(float(x) for x in v))
    except (TypeError, ValueError):
        return repr(v)


def _flag(name, v):
    if not isinstance(v, (bool, np.bool_)):
        raise TypeError(f"{name}={v!r} must be True or False, not {type(v).__name__}")


@dataclass(frozen=True)
class Satellite:
    """The paper's satellite (§1): mass, principal moments of inertia, cylinder and panels.

    The hull ("on board", ``on_board``): a cylinder of radius R_m and length L_m along Ox1,
    centred at x1 = z_c_m, and two flat panels in the plane Ox1x3 (total area S_b_m2), each
    PANEL_X1_M long along x1, centred at x1 = z_b_m, reaching from the cylinder's surface to
    x3 = ±(R_m + S_b_m2 / (2 PANEL_X1_M)).
    """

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
        for f in dataclasses.fields(self):
            _real(f"satellite.{f.name}", getattr(self, f.name))
        for name in ("mass_kg", "I1_kg_m2", "I2_kg_m2", "I3_kg_m2", "R_m", "L_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"satellite.{name}={v} must be > 0")
        if not (np.isfinite(self.S_b_m2) and self.S_b_m2 >= 0):
            raise ValueError(f"satellite.S_b_m2={self.S_b_m2} must be >= 0")
        I = sorted((self.I1_kg_m2, self.I2_kg_m2, self.I3_kg_m2))
        if I[0] + I[1] < I[2]:
            raise ValueError(f"satellite inertia ({self.I1_kg_m2}, {self.I2_kg_m2}, {self.I3_kg_m2}) "
                             "kg m² violates the triangle inequality I_i + I_j >= I_k")
        for name in ("z_c_m", "z_b_m"):
            if not abs(getattr(self, name)) <= MAX_POINT_M:
                raise ValueError(f"satellite.{name}={getattr(self, name)} must be within ±{MAX_POINT_M} m")

    @property
    def inertia(self):
        return np.array([self.I1_kg_m2, self.I2_kg_m2, self.I3_kg_m2])

    def on_board(self, points_B_m) -> np.ndarray:
        """(P,) bool: which body points (P, 3), m, lie inside the hull (cylinder or panels)."""
        d = np.atleast_2d(np.asarray(points_B_m, float))
        x1, x2, x3 = d[:, 0], d[:, 1], d[:, 2]
        eps = 1e-9
        in_cyl = (np.abs(x1 - self.z_c_m) <= self.L_m / 2 + eps) & (np.hypot(x2, x3) <= self.R_m + eps)
        reach = self.R_m + self.S_b_m2 / (2 * PANEL_X1_M)
        on_panel = ((np.abs(x1 - self.z_b_m) <= PANEL_X1_M / 2 + eps) & (np.abs(x2) <= PANEL_HALF_THICKNESS_M)
                    & (np.abs(x3) <= reach + eps) & (self.S_b_m2 > 0))
        return in_cyl | on_panel


@dataclass(frozen=True)
class Params:
    """Everything a run depends on; defaults are the paper's solar run on orbit I.

    Allowed values (checked on construction; TypeError for a wrong type, ValueError for a value
    out of range, each naming the field):

    * ``points_B_m``: a non-empty sequence of (x1, x2, x3), m, each within ``MAX_POINT_M`` of the
      centre of mass.  A point outside the hull (``Satellite.on_board``) gives an
      ``OffBoardWarning`` and is kept: formula (1) holds at any point rigidly attached to the
      body (an instrument on a boom), but such a point is more often a slip of units, so it is
      said aloud rather than refused.
    * ``omega0_deg_s``: three finite numbers with |ω(0)| <= ``OMEGA0_MAX_DEG_S`` = 1 deg/s, the
      model's small deliberate initial rate error (the paper's 0.01 deg/s per axis); larger
      rates are a tumbling satellite the controlled modes were not designed to capture.
    * ``epoch_utc`` and the run's end epoch within timescales.EPOCH_MIN_UTC … EPOCH_MAX_UTC.
    * ``step_first_rev_s``, ``step_after_s``: > 0 and not longer than the run (``run_duration_s``).
    """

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
    atmosphere: str = "gost"                     # "gost" (GOST R 25645.166-2004) | "nrlmsis2.1"
    space_weather: str = "paper"                 # "paper": `indices`, constant | "observed": SW-All.csv
    momentum: str = "none"                       # "none": the paper | "limit": momentum management (§14)
    momentum_tau_s: float | None = None          # limit: the feedback's time constant (None: 1 day)
    momentum_angle_max_deg: float | None = None  # limit: |ψ| or |bias| bound (None: 30° solar, 5° orbital)
    capacity_Nms: float = 1000.0                 # the wheels' capacity (an assumption; the paper gives none)

    def __post_init__(self):
        set_ = lambda name, v: object.__setattr__(self, name, v)  # normalised copies (frozen)
        # types first, every field by name
        if not isinstance(self.orbit, (str, InitialState)):
            raise TypeError(f"orbit={self.orbit!r} must be 'I', 'II' or an InitialState, "
                            f"not {type(self.orbit).__name__}")
        if isinstance(self.orbit, str) and self.orbit not in ORBITS:
            raise ValueError(f"orbit={self.orbit!r} is not one of {sorted(ORBITS)} or an InitialState")
        if not isinstance(self.mode, str):
            raise TypeError(f"mode={self.mode!r} must be one of {MODES}, not {type(self.mode).__name__}")
        if self.mode not in MODES:
            raise ValueError(f"mode={self.mode!r} is not one of {MODES}")
        xi = _real("xi_1_s", self.xi_1_s, none_ok=True)
        if xi is not None and not (np.isfinite(xi) and 0 < xi <= 10):
            raise ValueError(f"xi_1_s={self.xi_1_s} must satisfy 0 < xi <= 10 1/s")
        if not isinstance(self.satellite, Satellite):
            raise TypeError(f"satellite={self.satellite!r} must be a Satellite, not {type(self.satellite).__name__}")
        set_("points_B_m", self._checked_points())
        signs = _vector("orbital_signs", self.orbital_signs, 2)
        if signs not in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            raise ValueError(f"orbital_signs={self.orbital_signs!r} must be (±1, ±1)")
        set_("orbital_signs", tuple(int(s) for s in signs))
        w0 = _vector("omega0_deg_s", self.omega0_deg_s, 3)
        if not math.hypot(*w0) <= OMEGA0_MAX_DEG_S:
            raise ValueError(f"omega0_deg_s={w0} has |ω(0)| = {math.hypot(*w0):.4g} deg/s; allowed "
                             f"|ω(0)| <= {OMEGA0_MAX_DEG_S:g} deg/s (a small initial rate error; the paper's "
                             "is 0.01 deg/s per axis)")
        set_("omega0_deg_s", w0)
        if self.epoch_utc is not None:
            if not isinstance(self.epoch_utc, (str, _dt.datetime, np.datetime64)):
                raise TypeError(f"epoch_utc={self.epoch_utc!r} must be an ISO 8601 string (or datetime), "
                                f"not {type(self.epoch_utc).__name__}")
            try:
                parse_utc(self.epoch_utc)
            except ValueError as exc:
                raise ValueError(f"epoch_utc: {exc}") from None
        lo_km, hi_km = self.initial_state.height_range_km()
        if lo_km < tr.GOST_MIN_KM or hi_km > tr.GOST_MAX_KM:
            raise ValueError(tr.height_range_message(self.initial_state, lo_km, hi_km,
                                                     "the attitude model's aerodynamic torque always needs it"))
        dur = _real("duration_s", self.duration_s, none_ok=True)
        if dur is not None and not (np.isfinite(dur) and dur > 0):
            raise ValueError(f"duration_s={self.duration_s} must be > 0")
        for name in ("step_first_rev_s", "step_after_s"):
            v = _real(name, getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v} must be > 0")
        if not isinstance(self.indices, tr.AtmosphereIndices):
            raise TypeError(f"indices={self.indices!r} must be a trajectory.AtmosphereIndices, "
                            f"not {type(self.indices).__name__}")
        c0 = _real("c0_m2_kg", self.c0_m2_kg, none_ok=True)
        if c0 is not None and not (np.isfinite(c0) and c0 >= 0):
            raise ValueError(f"c0_m2_kg={self.c0_m2_kg} must be >= 0")
        if isinstance(self.n_max, (bool, np.bool_)) or not isinstance(self.n_max, numbers.Integral):
            raise TypeError(f"n_max={self.n_max!r} must be an integer, not {type(self.n_max).__name__}")
        if not 0 <= self.n_max <= 360:
            raise ValueError(f"n_max={self.n_max} is outside the allowed range 0..360 (EGM96's degrees)")
        for name in ("gravity_gradient", "aero", "control", "printed_law_8"):
            _flag(name, getattr(self, name))
        rtol = _real("rtol", self.rtol)
        if not (1e-13 <= rtol <= 1e-6):
            raise ValueError(f"rtol={self.rtol} must be within 1e-13..1e-6")
        # the run as a whole: its steps against its length, its end inside the epochs' range
        total = self.run_duration_s
        what = "duration_s" if dur is not None else "the default duration (one revolution + 2 days)"
        for name in ("step_first_rev_s", "step_after_s"):
            v = getattr(self, name)
            if v > total:
                raise ValueError(f"{name}={v:g} s is larger than {what} = {total:g} s; "
                                 f"allowed 0 < {name} <= {total:g} s")
        start = parse_utc(self.initial_state.epoch_utc)
        room_s = (parse_utc(EPOCH_MAX_UTC) - start).total_seconds()
        if total > room_s:
            raise ValueError(f"duration_s={total:g} s runs past {EPOCH_MAX_UTC}, the end of the models' "
                             f"range of validity (timescales.EPOCH_MAX_UTC); allowed duration_s <= "
                             f"{room_s:.6g} s from the epoch {start.isoformat()}Z")
        for name, allowed in (("atmosphere", tr.ATMOSPHERES), ("space_weather", tr.SPACE_WEATHER)):
            v = getattr(self, name)
            if not isinstance(v, str):
                raise TypeError(f"{name}={v!r} must be one of {allowed}, not {type(v).__name__}")
            if v not in allowed:
                raise ValueError(f"{name}={v!r} is not one of {allowed}")
        if not isinstance(self.momentum, str):
            raise TypeError(f"momentum={self.momentum!r} must be one of {MOMENTUM_MODES}, "
                            f"not {type(self.momentum).__name__}")
        if self.momentum not in MOMENTUM_MODES:
            raise ValueError(f"momentum={self.momentum!r} is not one of {MOMENTUM_MODES}")
        for name in ("momentum_tau_s", "momentum_angle_max_deg"):
            v = _real(name, getattr(self, name), none_ok=True)
            if v is not None:
                set_(name, v)
        cap = _real("capacity_Nms", self.capacity_Nms)
        if not (np.isfinite(cap) and cap > 0):
            raise ValueError(f"capacity_Nms={self.capacity_Nms} must be a finite number > 0 N·m·s")
        set_("capacity_Nms", cap)
        momentum_law.check_momentum(self)
        if self.space_weather == "observed":   # the record must cover the run: say which date not
            from workbench.environment import spaceweather as sw  # before any work is done
            ends = sw.utc_from_epoch(self.initial_state.epoch_utc, np.array([0.0, total]))
            try:
                if self.atmosphere == "gost":  # every day the run reads, in GOST's range
                    brk = sw.gost_breaks_s(self.initial_state.epoch_utc, total)
                    sw.gost_indices(sw.utc_from_epoch(self.initial_state.epoch_utc,
                                                      np.r_[0.0, brk, brk - 1e-3, total]))
                else:
                    sw.msis_indices(ends)
            except ValueError as exc:
                raise ValueError(f"space_weather='observed': {exc}") from None
        off = ~self.satellite.on_board(self.points_B_m)
        if np.any(off):
            p = self.points_B_m[int(np.argmax(off))]
            warnings.warn(f"points_B_m: point {p} m is not on board (outside the hull: cylinder "
                          f"R = {self.satellite.R_m:g} m, L = {self.satellite.L_m:g} m, and the panels; "
                          "see Satellite.on_board); b there is that of a point rigidly attached to the body",
                          OffBoardWarning, stacklevel=3)

    def _checked_points(self):
        v = self.points_B_m
        name = "points_B_m"
        if isinstance(v, (str, bytes)) or not hasattr(v, "__len__"):
            raise TypeError(f"{name}={v!r} must be a sequence of (x1, x2, x3) in m, not {type(v).__name__}")
        if len(v) == 0:
            raise ValueError(f"{name}={v!r} is empty; give at least one (x1, x2, x3) in m")
        pts = tuple(_vector(f"{name}[{i}]", p, 3) for i, p in enumerate(v))
        for p in pts:
            if not math.hypot(*p) <= MAX_POINT_M:
                raise ValueError(f"points_B_m: point {p} is outside |d| <= {MAX_POINT_M} m")
        return pts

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

    @property
    def rev_estimate_s(self) -> float:
        """2π/ω0 from the initial state with EGM96's GM (what ``simulate`` computes, before any work)."""
        s = self.initial_state
        return 2 * math.pi / _mean_motion(MU_NOMINAL_M3_S2, np.array(s.r_G_m), np.array(s.v_G_m_s),
                                          frames.OMEGA_E_RAD_S)

    @property
    def tabulated_density(self) -> bool:
        """True when the density reaches the kernels as a table of time along the orbit (NRLMSIS
        2.1, or observed indices; docs/model.md §12.4); False for GOST with constant indices."""
        return (self.atmosphere, self.space_weather) != ("gost", "paper")

    @property
    def run_duration_s(self) -> float:
        """duration_s, or the default one revolution + 2 days."""
        return float(self.duration_s) if self.duration_s is not None else self.rev_estimate_s + 2 * DAY_S

    def replace(self, **changes) -> "Params":
        if "points_B_m" in changes or "satellite" in changes:
            return dataclasses.replace(self, **changes)
        with warnings.catch_warnings():  # the points were warned about once, when they came in
            warnings.simplefilter("ignore", OffBoardWarning)
            return dataclasses.replace(self, **changes)


OX2_CHOICES = ("auto", "+1", "-1")


def ox2_facing_sun(state: InitialState) -> int:
    """The sign of Ox2 = ±OX2 (orbital mode) whose side faces the Sun at the state's epoch: +1 when
    the Sun lies on the orbit normal's side of the plane (φ > 0), −1 when on the other (φ < 0; +1
    at φ = 0).  The light-sensitive side of the arrays (normal Ox2) then sees the Sun at
    ϑ = 90° − |φ| instead of 90° + |φ|."""
    r, v = np.array(state.r_G_m), np.array(state.v_G_m_s)
    s = sun_unit_G(state.epoch_utc)
    return 1 if float(np.dot(frames.orbit_normal_G(r, v), np.ravel(s))) >= 0.0 else -1


def resolve_ox2(ox2, state: InitialState) -> int:
    """``ox2`` ("auto": ``ox2_facing_sun``; "+1", "-1", +1, -1) as the sign of Ox2 = ±OX2."""
    if ox2 in ("auto",):
        return ox2_facing_sun(state)
    if ox2 in ("+1", "1", 1):
        return 1
    if ox2 in ("-1", -1):
        return -1
    raise ValueError(f"ox2={ox2!r} is not one of {OX2_CHOICES}")


def preset(orbit: str, mode: str, **changes) -> Params:
    """The paper's runs: ('I', 'solar'), ('II', 'solar'), ('II', 'orbital'), ('I', 'orbital').

    Orbit I's orbital run is the variant the paper describes for it — "the normal to the
    light-sensitive side of the arrays makes about 30° with s" (§3) — i.e. Ox2 on the side of the
    orbit plane that faces the Sun (φ = −64°: Ox2 = −OX2, ``ox2_facing_sun``; issue 18.6).  Orbit
    II keeps Ox2 = +OX2 (Fig. 3; ϑ ≈ 90° in either variant)."""
    if mode == "orbital" and orbit == "I" and "orbital_signs" not in changes:
        changes["orbital_signs"] = (1, ox2_facing_sun(ORBITS["I"]))
    return Params(orbit=orbit, mode=mode, **changes)


PAPER_RUNS = (("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital"))


@dataclass(frozen=True, eq=False)
class Run:
    """A finished simulation: ``df`` (indexed by t_s) and the parameters it ran with.

    A long run is *streamed* (``simulate(..., stream=...)``): its rows are in a Parquet file
    (``store``, runstore.RowStore) and only t_s stays in memory; ``df``, ``G``, ``b_drag``,
    ``dcm_GB``, ``dcm_OB`` and ``s_B`` are then read from the file when asked for (the object
    read is shared while the caller holds it), ``columns(names)`` reads only some columns and
    ``iter_rows()`` a row group at a time.  An ordinary run keeps them all in memory.
    """

    params: Params
    df_: pd.DataFrame | None = field(repr=False)            # None: streamed (see ``store``)
    orbit: tr.OrbitSolution = field(repr=False)
    dense: integrator.DenseSolution | None = field(repr=False)  # attitude state at any t (None: not kept)
    omega0_rad_s: float = 0.0
    rev_s: float = 0.0                                        # 2π/ω0
    c0_m2_kg: float = 0.0
    G_: np.ndarray = field(repr=False, default=None)          # (N,3,3): b(d) = G d + b_drag
    b_drag_: np.ndarray = field(repr=False, default=None)     # (N,3)
    dcm_GB_: np.ndarray = field(repr=False, default=None)     # (N,3,3) the paper's B
    dcm_OB_: np.ndarray = field(repr=False, default=None)     # (N,3,3) the paper's A
    s_B_: np.ndarray = field(repr=False, default=None)        # (N,3) Earth→Sun unit vector, body axes
    nfev: int = 0
    store: runstore.RowStore | None = field(repr=False, default=None)
    _shared: dict = field(repr=False, default_factory=dict, init=False)

    @property
    def streamed(self) -> bool:
        return self.store is not None
    momentum_log: pd.DataFrame | None = field(repr=False, default=None)  # limit: one row per update

    @property
    def t_s(self) -> np.ndarray:
        return self.store.t_s if self.streamed else self.df_.index.to_numpy()

    @property
    def utc(self) -> np.ndarray:
        """datetime64[ns] of each output time (the table's ``utc`` column)."""
        return _utc(self.orbit, self.t_s)

    def _read(self, key, read):
        """What ``read()`` returns, shared while someone holds it (a weak reference), so a
        streamed run holds none of its rows itself yet is not read twice for one caller."""
        ref = self._shared.get(key)
        value = ref() if ref is not None else None
        if value is None:
            value = read()
            self._shared[key] = weakref.ref(value)
        return value

    @property
    def df(self) -> pd.DataFrame:
        if not self.streamed:
            return self.df_
        return self._read("df", lambda: self.columns(att.OUT_COLUMNS, utc=True))

    def _array(self, name):
        if not self.streamed:
            return getattr(self, name + "_")
        return self._read(name, lambda: self.store.array(name))

    G = property(lambda self: self._array("G"), doc="(N,3,3): b(d) = G d + b_drag")
    b_drag = property(lambda self: self._array("b_drag"), doc="(N,3), m/s²")
    dcm_GB = property(lambda self: self._array("dcm_GB"), doc="(N,3,3) the paper's B")
    dcm_OB = property(lambda self: self._array("dcm_OB"), doc="(N,3,3) the paper's A")
    s_B = property(lambda self: self._array("s_B"), doc="(N,3) Earth→Sun unit vector, body axes")

    def columns(self, names, start: int = 0, stop: int | None = None, *, utc=False) -> pd.DataFrame:
        """The table's columns ``names`` over rows start..stop (indexed by t_s; ``utc=True``: the
        utc column first, as in ``df``); a streamed run reads only these from its file."""
        names = list(names)
        if not self.streamed:
            sub = self.df_.iloc[start:stop]
            return sub[(["utc"] if utc else []) + names]
        t = self.t_s[start:stop]
        return _frame(t, self.store.read(names, start, start + len(t)), names,
                      _utc(self.orbit, t) if utc else None)

    def block(self, names, start: int = 0, stop: int | None = None) -> np.ndarray:
        """The columns ``names`` over rows start..stop as a new (n, k) float64 array, no frame
        around it (a streamed run's values straight from its file, held once)."""
        names = list(names)
        if not self.streamed:
            return self.df_[names].iloc[start:stop].to_numpy(dtype=np.float64, copy=True)
        return self.store.read(names, start, start + len(self.t_s[start:stop]))

    def array_rows(self, name: str, rows) -> np.ndarray:
        """Rows ``rows`` (increasing indices) of the array ``name`` (``G``, ``b_drag``,
        ``dcm_GB``, ``dcm_OB``, ``s_B``): a streamed run reads only the row groups that hold
        them, one at a time, not the whole array."""
        rows = np.asarray(rows, dtype=np.intp)
        if not self.streamed:
            return getattr(self, name + "_")[rows]
        parts = [np.empty((0,) + runstore.ARRAY_SHAPES[name])]
        for a, b in self.store.row_groups():
            k = rows[(rows >= a) & (rows < b)]
            if len(k):
                parts.append(self.store.array(name, a, b)[k - a])
        return np.concatenate(parts)

    def iter_rows(self, names=None, rows: int = runstore.ROW_GROUP_ROWS):
        """The table (or its columns ``names``, with utc) in consecutive pieces of about ``rows``
        rows (a streamed run's row groups): what a long run's consumers read one at a time."""
        names = list(att.OUT_COLUMNS if names is None else names)
        bounds = (self.store.row_groups() if self.streamed else
                  [(a, min(a + rows, len(self.t_s))) for a in range(0, len(self.t_s), rows)])
        for a, b in bounds:
            yield self.columns(names, a, b, utc=True)

    def b_at(self, points_B_m, out=None) -> np.ndarray:
        """b (m/s²) at body point(s): (N,3) for one point, (N,P,3) for several."""
        return microaccel.microaccel(points_B_m, self.G, self.b_drag, out)

    def field_stats(self, points_B_m, steady=True):
        """max|b| (P,) and b's extent per axis (P,3) at each point, over the steady part
        (``steady=False``: the whole run).  A run no longer than one revolution has no steady
        part: ValueError."""
        first = int(np.searchsorted(self.t_s, self.rev_s)) if steady else 0
        if first >= len(self.t_s):
            raise ValueError(f"steady=True: the run ({self.t_s[-1]:g} s) ends before the first revolution "
                             f"({self.rev_s:.0f} s) does; use steady=False or a longer duration_s")
        return microaccel.field_stats(points_B_m, self.G, self.b_drag, first)

    def steady(self) -> pd.DataFrame:
        """The rows after the first revolution (the paper's figures "в, г")."""
        if not self.streamed:
            return self.df_[self.df_.index >= self.rev_s]
        return self.columns(att.OUT_COLUMNS, int(np.searchsorted(self.t_s, self.rev_s)), utc=True)


def _utc(orbit, t):
    return orbit.utc[0] + np.round(t * 1e9).astype("timedelta64[ns]")


def _frame(t, block, names, utc=None):
    """The run's table: the (n, k) block without a copy, indexed by t_s, utc first if given."""
    df = pd.DataFrame(block, index=pd.Index(t, name="t_s"), columns=list(names), copy=False)
    if utc is not None:
        df.insert(0, "utc", utc)
    return df


def _mean_motion(mu, r_G, v_G, omega_E):
    v_abs = frames.absolute_velocity_G(r_G, v_G, omega_E)
    a = 1.0 / (2.0 / np.linalg.norm(r_G) - v_abs @ v_abs / mu)  # vis-viva
    return math.sqrt(mu / a**3)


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


def _kernel_params(params: Params, orbit: tr.OrbitSolution, omega0) -> np.record:
    """The attitude kernels' parameters (attitude.ATTITUDE_PARAMS) of a run."""
    sat = params.satellite
    op = orbit.params
    I1, I2, I3 = sat.inertia
    phi1 = orbit.gost_table[gost.OFF_PHI1]
    return make(
        att.ATTITUDE_PARAMS, I1_kg_m2=I1, I2_kg_m2=I2, I3_kg_m2=I3, R_m=sat.R_m, L_m=sat.L_m,
        S_b_m2=sat.S_b_m2, z_c_m=sat.z_c_m, z_b_m=sat.z_b_m, mass_kg=sat.mass_kg,
        mu_m3_s2=op.mu_m3_s2, omega_E_rad_s=op.omega_E_rad_s, xi_1_s=params.xi,
        mode=att.MODE_SOLAR if params.mode == "solar" else att.MODE_ORBITAL, omega0_rad_s=omega0,
        sign1=params.orbital_signs[0], sign2=params.orbital_signs[1], jd0=op.jd0, sec0_s=op.sec0_s,
        doy=op.doy, F107=op.F107, F81=op.F81, Kp=op.Kp, F0=op.F0,
        gravity_on=params.gravity_gradient, aero_on=params.aero, control_on=params.control,
        law8_n1n2=2.0 if params.printed_law_8 else 1.0,  # paperfix (8), see control.py
        year=op.year, cos_phi1=math.cos(phi1), sin_phi1=math.sin(phi1),
        sun_t0_s=-SUN_KNOT_S, sun_dt_s=SUN_KNOT_S, rho_table_on=params.tabulated_density,
        momentum_on=0.0, cmd_rad=0.0, cmd_rate_rad_s=0.0, cmd_t0_s=0.0)  # the driver sets these (limit)


SUN_KNOT_S = 3600.0  # spacing of the Sun table's knots (bound: attitude.sun_table_nb)


def _sun_table(p, duration_s):
    """The Sun's knots of the attitude right-hand side (attitude.sun_table_nb) from t = −Δ to
    past the end (4 knots at least around any t of the run)."""
    n = int(math.ceil(duration_s / SUN_KNOT_S)) + 4
    knots = np.zeros((n, 4))
    sun_knots_nb(p.jd0, p.sec0_s, p.sun_t0_s, p.sun_dt_s, knots)
    return knots


def attitude_arrays(orbit, density, p, duration_s):
    """The attitude right-hand side's arrays: (orbit rows, density, Sun table, a new work area)."""
    return (orbit.dense.rows, density, _sun_table(p, duration_s), att.new_work())


# --- what a run costs, estimated before it starts ----------------------------------------------
# Measured on the development machine (2 shared cores, warm numba cache, the integrators of
# December 2026; benchmarks/bench_estimate.py re-measures them), orbit I over 2–4 days at rtol 1e-9:
#   attitude integrator: 8.9e3–9.0e3 accepted steps per simulated day (solar), 1.52e3 (orbital);
#   orbit integrator: 750 steps per day; 15–30 µs per attitude step (noisy: shared cores),
#   3–9 µs per output row; the orbit's steps (60 µs each) include the 1-revolution c0 propagation;
#   memory at the peak of simulate: 1058–1136 bytes per output row (tracemalloc: 217.6 MB at
#   178 323 rows against 43.0 MB at 22 803 rows; the Run keeps 816 B per row);
#   dense output: 98 floats (784 B) per attitude step, 50 floats (400 B) per orbit step.
# The estimate errs on the long side (1.3–1.5× the measured wall time).  DOP853 is of order 8,
# so the number of steps scales as rtol^(-1/8).
STEPS_PER_DAY = {"solar": 8.9e3, "orbital": 1.52e3}
ORBIT_STEPS_PER_DAY = 750.0
SECONDS_PER_ATTITUDE_STEP = 20e-6
SECONDS_PER_ORBIT_STEP = 60e-6
SECONDS_PER_ROW = 5e-6
BYTES_PER_ROW = 1200        # the measured 1058–1136 B/row peak, rounded up
# streamed (runstore): the states at the output times (12 floats), the times (t_out, t_s) and
# their temporaries stay in memory; one row group of assembled output (ROW_GROUP_ROWS rows) at a
# time; on disk 57 float64 per row.  Measured (benchmarks/bench_memory.py): 150–170 B/row.
BYTES_PER_STREAMED_ROW = 200
# what claims.metrics (the CLI's summary) adds on top of the run, per row: its spectrum of b
# (claims.metrics_bytes: 340–590 B per steady row, the FFT being 8–16 times the rows)
SUMMARY_BYTES_PER_ROW = 600
STREAM_CHUNK_BYTES = 60e6   # one row group assembled, converted and written, and the file's buffers
DISK_BYTES_PER_ROW = 57 * 8
BYTES_PER_ATTITUDE_STEP = 98 * 8
BYTES_PER_ORBIT_STEP = 50 * 8
MEMORY_FRACTION = 0.8       # of the memory available now that one run may plan to use


@dataclass(frozen=True)
class Estimate:
    """What ``simulate(params)`` will take, estimated before it starts (see the numbers above)."""

    duration_s: float
    rows: float               # output rows (times)
    rows_first_rev: float
    rows_after: float
    attitude_steps: float
    orbit_steps: float
    bytes_rows: float
    bytes_dense: float
    seconds: float
    bytes_per_row: float = BYTES_PER_ROW   # in memory at the peak (BYTES_PER_STREAMED_ROW streamed)
    streamed: bool = False                 # the rows streamed to disk

    @property
    def bytes(self) -> float:
        return self.bytes_rows + self.bytes_dense


def estimate(params: Params, streamed: bool | None = None, summary: bool = False) -> Estimate:
    """Output rows, memory (bytes) and run time (s) of ``simulate(params)``, before any work;
    ``streamed``: of the run with its rows streamed to disk or not (None: as ``simulate`` decides);
    ``summary``: and of claims.metrics on it afterwards (the CLI's ``run``)."""
    rev, dur = params.rev_estimate_s, params.run_duration_s
    first = math.ceil(min(rev, dur) / params.step_first_rev_s)
    after = math.ceil(max(dur - rev, 0.0) / params.step_after_s)
    rows = first + after + 2.0
    days = dur / DAY_S
    steps = days * STEPS_PER_DAY[params.mode] * (1e-9 / params.rtol) ** 0.125 + 100.0
    orbit_steps = days * ORBIT_STEPS_PER_DAY + 100.0
    if streamed is None:
        streamed = rows > STREAM_MIN_ROWS
    per_row = (BYTES_PER_STREAMED_ROW if streamed else BYTES_PER_ROW) + (SUMMARY_BYTES_PER_ROW if summary else 0.0)
    keep_dense = dur <= KEEP_DENSE_MAX_S   # simulate's default
    return Estimate(dur, rows, float(first), float(after), steps, orbit_steps,
                    rows * per_row + (STREAM_CHUNK_BYTES if streamed else 0.0),
                    steps * BYTES_PER_ATTITUDE_STEP * keep_dense + orbit_steps * BYTES_PER_ORBIT_STEP,
                    steps * SECONDS_PER_ATTITUDE_STEP + orbit_steps * SECONDS_PER_ORBIT_STEP
                    + rows * SECONDS_PER_ROW, per_row, bool(streamed))


def _nice_up(x):
    """The smallest of 1, 2, 5 × 10^k that is >= x."""
    k = math.floor(math.log10(x))
    for m in (1, 2, 5, 10):
        if m * 10.0**k >= x * (1 - 1e-12):
            return m * 10.0**k
    return 10.0 ** (k + 1)


def _round_down(x, digits=2):
    """x rounded down to ``digits`` significant digits (a limit that still holds)."""
    if x <= 0:
        return 0.0
    k = math.floor(math.log10(x)) - digits + 1
    return math.floor(x / 10.0**k) * 10.0**k


def _gb(x):
    return f"{x / 1e9:.3g} GB"


_NO_LIMIT = 2 ** 60   # cgroup v1 writes "no limit" as a number near 2^63


def _read_number(path: Path):
    try:
        text = path.read_text().strip()
    except (OSError, ValueError):
        return None
    return None if text in ("", "max") or not text.isdigit() or int(text) >= _NO_LIMIT else int(text)


def _cgroup_room(cgroup_root="/sys/fs/cgroup", proc_cgroup="/proc/self/cgroup"):
    """The room left under this process's memory cgroup limits (its group and every group above
    it; v2 memory.max − memory.current, v1 memory.limit_in_bytes − memory.usage_in_bytes), or None."""
    root = Path(cgroup_root)
    try:
        lines = Path(proc_cgroup).read_text().splitlines()
    except OSError:
        return None
    rooms = []
    for line in lines:
        _, controllers, rel = line.split(":", 2) if line.count(":") >= 2 else ("", "", "")
        if controllers == "":           # v2: files in the unified hierarchy
            base, limit_name, usage_name = root, "memory.max", "memory.current"
            if not (root / "cgroup.controllers").exists() and (root / "unified").is_dir():
                base = root / "unified"
        elif "memory" in controllers.split(","):
            base, limit_name, usage_name = root / "memory", "memory.limit_in_bytes", "memory.usage_in_bytes"
        else:
            continue
        parts = [p for p in rel.strip().split("/") if p]
        for k in range(len(parts), -1, -1):   # the group itself, then each one above it
            folder = base.joinpath(*parts[:k])
            limit, usage = _read_number(folder / limit_name), _read_number(folder / usage_name)
            if limit is not None:
                rooms.append(max(limit - (usage or 0), 0))
    return min(rooms) if rooms else None


def memory_available(cgroup_root="/sys/fs/cgroup", proc_cgroup="/proc/self/cgroup") -> tuple[float, str]:
    """(bytes, which limit): the memory this process can still take, the smallest of the RAM
    available (psutil), the address-space limit (``ulimit -v``, RLIMIT_AS) less what the process
    has mapped, and its memory cgroup's limit less the group's usage (a container's limit)."""
    import resource

    import psutil
    limits = {"available RAM": float(psutil.virtual_memory().available)}
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        limits["the address-space limit (ulimit -v)"] = float(max(soft - psutil.Process().memory_info().vms, 0))
    room = _cgroup_room(cgroup_root, proc_cgroup)
    if room is not None:
        limits["the memory cgroup's limit"] = float(room)
    which = min(limits, key=limits.get)
    return limits[which], which


def check_fits(params: Params, available_bytes: float | None = None, source: str | None = None, *,
               streamed: bool | None = None, store_dir=None, summary: bool = False) -> Estimate:
    """Refuse (``DoesNotFitError``) a run that would not fit in memory, or, streamed
    (``streamed``: as ``estimate``), whose rows would not fit on disk in ``store_dir`` (default:
    the temporary folder); say what would fit.

    The budget is MEMORY_FRACTION of the memory available now (``memory_available``: free RAM,
    ``ulimit -v``, the cgroup's limit, whichever is smallest) unless given; ``source`` names the
    limit that ``available_bytes`` came from.
    """
    e = estimate(params, streamed, summary)
    per_row = e.bytes_per_row
    if available_bytes is None:
        available_bytes, source = memory_available()
    budget = MEMORY_FRACTION * available_bytes
    if e.bytes <= budget:
        if e.streamed:
            _check_disk(params, e, store_dir)
        return e
    have = (f"more than the {_gb(budget)} this machine can give it now ({MEMORY_FRACTION:.0%} of "
            f"{_gb(available_bytes)} available{f', set by {source}' if source else ''})")
    rows_room = (budget - e.bytes_dense) / per_row - 2.0
    if rows_room < 2 or e.bytes_dense > 0.5 * budget:   # the length itself is too much
        per_s = e.bytes_dense / e.duration_s + per_row / params.step_after_s
        fit = _round_down(0.95 * max(budget - e.rows_first_rev * per_row, 0.0) / per_s)
        raise DoesNotFitError(f"duration_s={e.duration_s:g} s needs about {_gb(e.bytes)} "
                              f"({_gb(e.bytes_dense)} of it the integrators' dense output), {have}; "
                              f"allowed here: duration_s <= {fit:g} s")
    rev, dur = params.rev_estimate_s, e.duration_s
    if e.rows_first_rev * per_row >= e.bytes_rows / 2:
        name, span, other = "step_first_rev_s", min(rev, dur), e.rows_after
    else:
        name, span, other = "step_after_s", max(dur - rev, 0.0), e.rows_first_rev
    room = rows_room - other
    if room < 1:           # the other part alone does not fit: give both half the room
        room = rows_room / 2
    v = getattr(params, name)
    rows_part = e.rows_first_rev if name == "step_first_rev_s" else e.rows_after
    raise DoesNotFitError(f"{name}={v:g} s gives {rows_part:.3g} output rows, about {_gb(e.bytes)} in all, "
                          f"{have}; allowed here: {name} >= {_nice_up(span / room):g} s "
                          "(a coarser output step)")


def _check_disk(params, e, store_dir):
    import shutil
    import tempfile
    folder = store_dir if store_dir is not None else tempfile.gettempdir()
    free = shutil.disk_usage(folder).free
    need = e.rows * DISK_BYTES_PER_ROW
    if need <= 0.9 * free:
        return
    rows_room = 0.9 * free / DISK_BYTES_PER_ROW - 2.0
    rev, dur = params.rev_estimate_s, e.duration_s
    if e.rows_first_rev >= e.rows / 2:
        name, span, room = "step_first_rev_s", min(rev, dur), rows_room - e.rows_after
    else:
        name, span, room = "step_after_s", max(dur - rev, 0.0), rows_room - e.rows_first_rev
    allowed = (f"{name} >= {_nice_up(span / room):g} s (a coarser output step)" if room >= 1 and span > 0
               else f"a folder with {_gb(need / 0.9)} free")
    raise DoesNotFitError(f"{name}={getattr(params, name):g} s gives {e.rows:.3g} output rows, about "
                          f"{_gb(need)} on disk when streamed, more than the {_gb(0.9 * free)} free in "
                          f"{folder} can take; allowed here: {allowed}")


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
    key = ("orbit", init, duration, params.n_max, params.indices, c0, params.atmosphere,
           params.space_weather)
    if not params.tabulated_density:
        orbit = _shared(key, duration, lambda: tr.propagate(
            init, duration, t_out=np.array([0.0, duration]), n_max=params.n_max, c0_m2_kg=c0,
            indices=params.indices, progress=progress))
        return c0, orbit, None
    return (c0, *_shared(key, duration, lambda: _orbit_with_tabulated_density(params, init, duration,
                                                                             c0, progress)))


ORBIT_DENSITY_ITERATIONS = 1  # re-propagations with the density of the previous iterate


def _orbit_with_tabulated_density(params: Params, init, duration, c0, progress):
    """(orbit, density table along it) for a density the orbit kernel cannot evaluate itself
    (docs/model.md §12.4): propagate with GOST and the epoch day's indices, tabulate the chosen
    model's density along that orbit as a function of time, propagate again with it; the
    attitude then uses the density tabulated along the final orbit.  One re-propagation leaves
    the orbit within centimetres of its own density (tests/test_atmosphere_runs.py)."""
    start = params.indices
    if params.space_weather == "observed":
        from workbench.environment import spaceweather as sw
        g = sw.gost_indices(sw.utc_from_epoch(init.epoch_utc, np.array([0.0])))
        # the kernels take Ap; the Ap whose table Kp is the day's mean Kp (KP_SUM/80)
        start = tr.AtmosphereIndices(F107=float(g.F107[0]), F81=float(g.F81[0]),
                                     Ap=float(gost.ap_from_kp(g.Kp[0])))
    t_ends = np.array([0.0, duration])
    orbit = tr.propagate(init, duration, t_out=t_ends, n_max=params.n_max, c0_m2_kg=c0, indices=start,
                         progress=progress)
    for _ in range(ORBIT_DENSITY_ITERATIONS):
        table = tr.density_table_along(orbit, duration, params.atmosphere, params.space_weather,
                                       params.indices)
        orbit = tr.propagate(init, duration, t_out=t_ends, n_max=params.n_max, c0_m2_kg=c0,
                             indices=start, progress=progress, rho_table=table)
    return orbit, tr.density_table_along(orbit, duration, params.atmosphere, params.space_weather,
                                         params.indices)


# keep_dense=None: keep the attitude's dense rows (784 B per step, ~7 MB per solar day) for runs
# up to this duration (the paper's runs: one revolution + 2 days), not for longer ones
KEEP_DENSE_MAX_S = 3 * DAY_S


def _timing(params: Params):
    """(ω0, one revolution, run duration), s: the mean motion of the initial state."""
    init = params.initial_state
    mu = tr.load_egm96(params.n_max).mu_m3_s2
    omega0 = _mean_motion(mu, np.array(init.r_G_m), np.array(init.v_G_m_s), frames.OMEGA_E_RAD_S)
    rev_s = 2 * math.pi / omega0
    duration = params.duration_s if params.duration_s is not None else rev_s + 2 * DAY_S
    return omega0, rev_s, duration


def attitude_problem(params: Params, orbit_progress=None) -> dict:
    """``simulate``'s set-up of the attitude integration (also what attitude_stiff's method
    comparisons integrate): dict(orbit, t_out, y0, p, gost_table, arrays, segments, duration,
    omega0, rev_s, c0).  ``arrays``: the right-hand side's (orbit rows, density column or table,
    the Sun's knots, a work area: ``attitude_arrays``); ``segments``: the restarts at 0 h UTC (GOST's day)."""
    init = params.initial_state
    omega0, rev_s, duration = _timing(params)
    c0, orbit, rho_table = _orbit_for(params, init, rev_s, duration, orbit_progress)
    t_out = output_times(rev_s, duration, params.step_first_rev_s, params.step_after_s)
    # initial attitude (paper §2, §3): the ideal one, h(0) = 0, ω(0) from the parameters
    s0 = sun_unit_G(init.epoch_utc, 0.0)
    B0 = nominal_dcm_GB(params.mode, np.array(init.r_G_m), np.array(init.v_G_m_s), s0,
                        params.orbital_signs)
    y0 = np.r_[B0[0], B0[1], np.asarray(params.omega0_deg_s) * DEG, np.zeros(3)]
    p = _kernel_params(params, orbit, omega0)
    # GOST's column, or the density tabulated along the orbit (p.rho_table_on says which)
    gost_table = orbit.gost_table[None, :] if rho_table is None else rho_table
    segments = tr.day_segments(p, duration) if params.aero else ()
    arrays = attitude_arrays(orbit, gost_table, p, duration)
    return dict(orbit=orbit, t_out=t_out, y0=y0, p=p, gost_table=gost_table, arrays=arrays,
                segments=segments, duration=duration, omega0=omega0, rev_s=rev_s, c0=c0)


GOST_BOUNDARY_WARN_SFU = 2.0  # F81 this close to a GOST column boundary: the density jumps 6–14 % there


def gost_f81_report(params: Params) -> dict:
    """Where the run's GOST F81 lies against the standard's column boundaries (the mid-points
    87.5, 112.5, …, 225 sfu between its F0 levels, docs/model.md §9.1): ``gost_f81_min_sfu``,
    ``gost_f81_max_sfu`` over the run's UTC days, ``gost_f81_boundary_sfu`` (the boundary nearest
    to any of them), ``gost_f81_margin_sfu`` (F81 − that boundary, signed) and
    ``gost_near_boundary`` (1.0 when |margin| <= 2 sfu: a small error in F81 moves the column
    and the density by 6–14 %).  NaN for NRLMSIS 2.1, which has no columns."""
    nan = float("nan")
    keys = ("gost_f81_min_sfu", "gost_f81_max_sfu", "gost_f81_boundary_sfu", "gost_f81_margin_sfu",
            "gost_near_boundary")
    if params.atmosphere != "gost":
        return dict.fromkeys(keys, nan)
    from workbench.environment import spaceweather as sw
    if params.space_weather == "observed":
        t0 = sw.as_utc(params.initial_state.epoch_utc)
        days = np.arange(t0.astype("datetime64[D]"),
                         (t0 + np.timedelta64(int(params.run_duration_s * 1e9), "ns")).astype("datetime64[D]")
                         + np.timedelta64(1, "D"))
        f81 = np.atleast_1d(sw.gost_f81(sw.load_space_weather(), days))
    else:
        f81 = np.array([float(params.indices.F81)])
    b, d = sw.f81_boundary(f81)
    k = int(np.argmin(np.abs(d)))
    return {"gost_f81_min_sfu": float(f81.min()), "gost_f81_max_sfu": float(f81.max()),
            "gost_f81_boundary_sfu": float(b[k]), "gost_f81_margin_sfu": float(d[k]),
            "gost_near_boundary": float(abs(d[k]) <= GOST_BOUNDARY_WARN_SFU)}


def gost_f81_text(params: Params) -> str:
    """One line for a run's parameters: its F81 against the nearest GOST column boundary."""
    r = gost_f81_report(params)
    if not np.isfinite(r["gost_f81_margin_sfu"]):
        return "— (NRLMSIS 2.1 has no F81 columns)"
    span = (f"{r['gost_f81_min_sfu']:.2f}" if r["gost_f81_min_sfu"] == r["gost_f81_max_sfu"]
            else f"{r['gost_f81_min_sfu']:.2f}…{r['gost_f81_max_sfu']:.2f}")
    m = r["gost_f81_margin_sfu"]
    where = f"{abs(m):.2f} sfu {'above' if m >= 0 else 'below'} the {r['gost_f81_boundary_sfu']:g}-sfu boundary"
    if r["gost_near_boundary"]:
        return (f"F81 {span} sfu: WITHIN {GOST_BOUNDARY_WARN_SFU:g} sfu of a column boundary ({where}); "
                "the density jumps 6–14 % across it")
    return f"F81 {span} sfu ({where})"


def simulate(params: Params, *, progress=None, keep_dense=None, stream=None) -> Run:
    """Run the model: orbit, attitude, and the figure quantities at the output times.

    Before any work, ``check_fits`` refuses a run that would not fit in memory (or, streamed,
    on disk).
    ``progress(t_done_s, duration_s)``: called at the start, about every 0.3 s of wall time
    during the integrations (orbit, then attitude; the result does not depend on it) and at the end.
    ``keep_dense``: keep the attitude's continuous solution (``Run.dense``, 784 B per step);
    None keeps it for runs up to KEEP_DENSE_MAX_S (3 days) and drops it (None) beyond.
    ``stream``: write the output rows to a Parquet file as they are assembled, keeping only the
    output times in memory (``Run.streamed``; the same numbers, read back when asked for):
    None streams runs of more than STREAM_MIN_ROWS output rows to a temporary file (removed
    with the Run), True always, False never; a path streams to that file and leaves it there.
    """
    return _simulate(params, progress, keep_dense, attitude_stiff.suited(params), stream=stream)


# Runs with more output rows than this stream them (``simulate(stream=None)``): in memory a row
# costs BYTES_PER_ROW at the peak and 448 B kept, streamed BYTES_PER_STREAMED_ROW.  The paper's
# runs have 23 000 rows, a 10-day run 92 000, 30 days of the solar mode 264 000.
STREAM_MIN_ROWS = 150_000


def streams(params: Params, stream=None) -> bool:
    """Whether ``simulate(params, stream=stream)`` streams its rows to disk."""
    if stream is None:
        return estimate(params).rows > STREAM_MIN_ROWS
    return stream is not False


def _simulate(params: Params, progress, keep_dense, stiff, stiff_tolerances=None, stream=None) -> Run:
    """``simulate`` with the attitude integrator chosen by the caller: Rodas5P (``stiff``, at
    ``stiff_tolerances`` = (rtol, atol) or its strict default) or DOP853 at params.rtol."""
    streamed = streams(params, stream)
    path = None if stream is None or isinstance(stream, bool) else stream
    check_fits(params, streamed=streamed, store_dir=None if path is None else _parent(path))
    if progress is not None:
        progress(0.0, params.run_duration_s)
    duration = _timing(params)[2]
    if keep_dense is None:
        keep_dense = duration <= KEEP_DENSE_MAX_S
    orbit_progress = attitude_progress = None
    if progress is not None:  # each stage its share of the estimated time (the rest: the output rows)
        e = estimate(params)
        w_orbit, w_att = e.orbit_steps * SECONDS_PER_ORBIT_STEP, e.attitude_steps * SECONDS_PER_ATTITUDE_STEP
        f_orbit, f_att = w_orbit / e.seconds, w_att / e.seconds
        orbit_progress = lambda t, total: progress(f_orbit * t, duration)
        attitude_progress = lambda t, total: progress(f_orbit * duration + f_att * t, duration)
    prob = attitude_problem(params, orbit_progress)
    y0, t_out, p, arrays, segments = prob["y0"], prob["t_out"], prob["p"], prob["arrays"], prob["segments"]
    if params.momentum == "limit":   # one update interval at a time, the law between them
        return _simulate_managed(params, prob, stiff, stiff_tolerances, attitude_progress, progress)
    if stiff:   # the stiff closed loop of the solar mode: Rodas5P
        status, t_reached, y, n_out, dense, nfev = _solve_stiff(
            params, y0, t_out, p, arrays, duration, segments, attitude_progress, keep_dense,
            stiff_tolerances)
    else:
        status, t_reached, y, n_out, dense, nfev = integrator.solve(
            y0, t_out, p, arrays, t_end=duration, rtol=params.rtol,
            atol=attitude_atol(params.rtol, params.satellite.I1_kg_m2), segments=segments,
            progress=attitude_progress, keep_dense=keep_dense)
    if status != integrator.STATUS_OK:
        raise RuntimeError(f"attitude integration stopped at t = {t_reached:.1f} s: "
                           f"{attitude_stiff.STATUS_TEXT.get(status, integrator.STATUS_TEXT.get(status))}")
    writer = runstore.RowWriter(path) if streamed else None
    run = _assemble(params, prob["orbit"], dense, t_out, y, p, prob["gost_table"], prob["omega0"],
                    prob["rev_s"], prob["c0"], nfev, writer)
    if progress is not None:
        progress(duration, duration)
    return run


def _parent(path):
    import pathlib
    return pathlib.Path(path).absolute().parent


def _solve_stiff(params, y0, t_out, p, arrays, duration, segments, progress, keep_dense,
                 tolerances=None):
    """The attitude by Rodas5P (attitude_stiff, docs/model.md §11), restarted at each segment's
    start (0 h UTC, where GOST's day changes) as integrator.solve does; same return convention.
    Tolerances: attitude_stiff.attitude_tolerances(strict=True), which hold every accuracy test
    of the DOP853 path (max|b| converged to 1e-6 of itself when rtol tightens 10×)."""
    rtol, atol = (attitude_stiff.attitude_tolerances(params.rtol, params.satellite.I1_kg_m2, strict=True)
                  if tolerances is None else tolerances)
    bounds = [0.0] + [float(tb) for tb, _ in segments] + [float(duration)]
    ps = [p] + [pb for _, pb in segments]
    y_out = np.full((t_out.size, y0.size), np.nan)
    rows, nfev, njev, n_done, y_start = [], 0, 0, 0, np.asarray(y0, dtype=np.float64)
    status, t_reached = attitude_stiff.STATUS_OK, 0.0
    for j, pj in enumerate(ps):
        t0, t1 = bounds[j], bounds[j + 1]
        take = np.nonzero((t_out > t0) & (t_out <= t1) | ((j == 0) & (t_out == t0)))[0]
        status, t_reached, yj, nj, dj, fj = attitude_stiff.solve(
            y_start, t_out[take], pj, arrays, t0=t0, t_end=t1,
            rtol=rtol, atol=atol)
        nfev += fj
        y_out[take[:nj]] = yj[:nj]
        n_done += nj
        if status != attitude_stiff.STATUS_OK or dj is None:
            break
        njev += dj.njev
        if keep_dense:
            rows.append(dj.rows)
        y_start = dj(t1)
        if progress is not None:
            progress(t1, duration)
    dense = (attitude_stiff.RosenbrockDense(np.concatenate(rows), y0.size, True, njev)
             if keep_dense and rows and status == attitude_stiff.STATUS_OK else None)
    return status, t_reached, y_out, n_done, dense, nfev


def _assemble_rows(params, orbit, t, y, p, gost_table):
    """(cols (len(OUT_COLUMNS), n), {array name: (n, ...)}) at the output times t (n,), states y
    (n, 12): one fused kernel (attitude.assemble_nb) writes every column."""
    n = t.size
    cols = np.empty((len(att.OUT_COLUMNS), n))
    arrays = {name: np.empty((n,) + shape) for name, shape in runstore.ARRAY_SHAPES.items()}
    point = np.array(params.points_B_m[0], dtype=np.float64)
    att.assemble_nb(t, y, p, orbit.dense.rows, gost_table, point, cols, arrays["G"], arrays["b_drag"],
                    arrays["dcm_GB"], arrays["dcm_OB"], arrays["s_B"])
    return cols, arrays


def _assemble(params, orbit, dense, t, y, p, gost_table, omega0, rev_s, c0, nfev, writer=None, pieces=None):
    """The run's table and arrays from the states at the output times; the DataFrame wraps the
    kernel's block without a copy.  With a ``writer`` (runstore.RowWriter) the rows go to disk
    a row group at a time and the Run reads them back (streamed).  ``pieces``: [(first row, end
    row, p), ...] when the kernel's parameters change along the run (momentum management: dω/dt,
    hence b, depends on the commanded target; not streamed)."""
    t, y = integrator._writable(t), integrator._writable(y)
    if pieces is not None:
        parts = [_assemble_rows(params, orbit, np.ascontiguousarray(t[a:b]), np.ascontiguousarray(y[a:b]),
                                pk, gost_table) for a, b, pk in pieces if b > a]
        cols = np.concatenate([c for c, _ in parts], axis=1)
        a = {name: np.concatenate([x[name] for _, x in parts]) for name in parts[0][1]}
        df = _frame(t, cols.T, att.OUT_COLUMNS, _utc(orbit, t))
        return Run(params, df, orbit, dense, omega0, rev_s, c0, a["G"], a["b_drag"], a["dcm_GB"],
                   a["dcm_OB"], a["s_B"], nfev)
    if writer is None:
        cols, a = _assemble_rows(params, orbit, t, y, p, gost_table)
        df = _frame(t, cols.T, att.OUT_COLUMNS, _utc(orbit, t))
        return Run(params, df, orbit, dense, omega0, rev_s, c0, a["G"], a["b_drag"], a["dcm_GB"],
                   a["dcm_OB"], a["s_B"], nfev)
    try:
        step = runstore.ROW_GROUP_ROWS
        for a in range(0, t.size, step):  # slices of C-contiguous rows: the kernel's one signature
            cols, arrays = _assemble_rows(params, orbit, t[a:a + step], y[a:a + step], p, gost_table)
            writer.write(t[a:a + step], dict(zip(att.OUT_COLUMNS, cols)), arrays)
            del cols, arrays
        store = writer.close()
    except BaseException:
        writer.discard()
        raise
    return Run(params, None, orbit, dense, omega0, rev_s, c0, nfev=nfev, store=store)


# --- momentum management (Params.momentum = "limit"; docs/model.md §14.3–14.5) -----------------

def _commanded(p, angle_rad, rate_rad_s, t0_s):
    """The kernel's parameters with the target turned by angle + rate (t − t0) (p.cmd_rad…)."""
    return replaced(p, momentum_on=1.0, cmd_rad=angle_rad, cmd_rate_rad_s=rate_rad_s, cmd_t0_s=t0_s)


def _solve_span(params, stiff, tolerances, y0, t_out, ps, bounds, arrays):
    """The attitude over [bounds[0], bounds[-1]], the kernel's parameters ps[j] on
    [bounds[j], bounds[j+1]] (GOST's days): (y at t_out, y at the end, nfev)."""
    y_out = np.full((t_out.size, y0.size), np.nan)
    y_out[t_out == bounds[0]] = y0
    nfev, y = 0, y0
    if stiff:
        rtol, atol = (attitude_stiff.attitude_tolerances(params.rtol, params.satellite.I1_kg_m2, strict=True)
                      if tolerances is None else tolerances)
    else:
        rtol, atol = params.rtol, attitude_atol(params.rtol, params.satellite.I1_kg_m2)
    for j, pj in enumerate(ps):
        t0, t1 = bounds[j], bounds[j + 1]
        take = np.nonzero((t_out > t0) & (t_out < t1))[0]
        tj = np.append(t_out[take], t1)
        if stiff:
            status, t_r, yj, nj, _, fj = attitude_stiff.solve(
                y, tj, pj, arrays, t0=t0, t_end=t1, rtol=rtol, atol=atol)
        else:
            status, t_r, yj, nj, _, fj = integrator.solve(
                y, tj, pj, arrays, t0=t0, t_end=t1, rtol=rtol, atol=atol, keep_dense=False)
        nfev += fj
        if status != integrator.STATUS_OK:
            raise RuntimeError(f"attitude integration stopped at t = {t_r:.1f} s: "
                               f"{attitude_stiff.STATUS_TEXT.get(status, integrator.STATUS_TEXT.get(status))}")
        y_out[take] = yj[:-1]
        y = yj[-1]
        if np.any(t_out == t1):
            y_out[np.nonzero(t_out == t1)[0]] = y
    return y_out, y, nfev


def _simulate_managed(params, prob, stiff, tolerances, attitude_progress, progress):
    """The run with momentum management: the attitude integrated one update interval (a
    revolution) at a time with the commanded angle a ramp θ_k + θ̇_k (t − t_k); at the end of
    each, the law (momentum_law: ψ of the solar turn, or the orbital pitch bias held at the
    torque-equilibrium attitude by a PI feedback on H·x2) gives the next interval's rate, within
    the rate bounds that keep b quasi-static.  The first revolution (the transient) is flown
    with the paper's target.  A managed run is held in memory (not streamed: ~1.2 kB a row, 0.3 GB
    for 30 days)."""
    from workbench.environment.sun import sun_unit_G as _sun
    y0, t_out, p, arrays, segments = prob["y0"], prob["t_out"], prob["p"], prob["arrays"], prob["segments"]
    orbit, duration, T = prob["orbit"], prob["duration"], prob["rev_s"]
    sat, I1 = params.satellite, params.satellite.I1_kg_m2
    mu = float(p.mu_m3_s2)
    day_t = [0.0] + [float(tb) for tb, _ in segments]
    day_p = [p] + [pb for _, pb in segments]
    rmax, drmax = momentum_law.rate_bounds(params, params.points_B_m[0])
    tau, amax = momentum_law.tau_s(params), momentum_law.angle_max_rad(params)
    orbital = params.mode == "orbital"
    if orbital:   # the torque-equilibrium attitude from the orbit-mean torques of the first revolution
        o_tea, p_tea = orbit, p
        if duration < 1.05 * T:   # a run shorter than that: the revolution propagated on its own
            o_tea = tr.propagate(params.initial_state, 1.05 * T, t_out=np.array([0.0, 1.05 * T]),
                                 n_max=params.n_max, c0_m2_kg=prob["c0"], indices=params.indices)
            p_tea = _kernel_params(params.replace(atmosphere="gost", space_weather="paper"), o_tea, prob["omega0"])
        theta_c0, theta_s, rv = momentum_law.tea_bias(params, o_tea, p_tea, 0.0)
        kp, ki = momentum_law.orbital_gains(params, rv["r_m"], mu)
    edges = list(np.arange(0.0, duration, T)) + [duration]
    if len(edges) > 2 and edges[-1] - edges[-2] < 1e-6 * T:
        edges.pop(-2)
    y_out = np.full((t_out.size, y0.size), np.nan)
    angle = rate = z = 0.0
    log, pieces, nfev, y = [], [], 0, np.asarray(y0, float)
    epoch = params.initial_state.epoch_utc
    for k in range(len(edges) - 1):
        ta, tb = edges[k], edges[k + 1]
        inside = [d for d in day_t[1:] if ta < d < tb]
        j0 = int(np.searchsorted(day_t, ta, side="right")) - 1
        ps = [_commanded(day_p[j0 + i], angle, rate, ta) for i in range(len(inside) + 1)]
        sel = np.nonzero((t_out > ta) & (t_out <= tb) | ((k == 0) & (t_out == ta)))[0]
        yk, y, fk = _solve_span(params, stiff, tolerances, y, t_out[sel], ps, [ta] + inside + [tb], arrays)
        y_out[sel] = yk
        nfev += fk
        pieces.append((int(sel[0]) if len(sel) else 0, int(sel[-1]) + 1 if len(sel) else 0,
                       _commanded(p, angle, rate, ta)))
        angle_end = angle + rate * (tb - ta)
        # the law, on the mean H of the interval (body axes) and the interval's geometry
        ti = t_out[sel]
        H_B = y_out[sel, 9:12] * I1
        H_mean = (np.trapezoid(H_B, ti, axis=0) / (ti[-1] - ti[0]) if len(ti) > 1 else y[9:12] * I1)
        tm = 0.5 * (ta + tb)
        r_G, v_G = orbit.state(np.array([tm]))
        r_m = float(np.linalg.norm(orbit.state(ti)[0], axis=1).mean()) if len(ti) else float(np.linalg.norm(r_G))
        if orbital:
            h2 = float(H_mean[1])
            want = theta_c0 + kp * h2 + ki * (z + h2 * (tb - ta))
            if abs(want) <= amax:   # conditional integration: no wind-up against the bound
                z += h2 * (tb - ta)
            desired = float(np.clip(theta_c0 + kp * h2 + ki * z, -amax, amax))
            phi = float("nan")
        else:
            s = _sun(epoch, np.array([tm]))[0]
            N = frames.orbit_normal_G(r_G[0], v_G[0])
            phi = math.asin(max(-1.0, min(1.0, float(s @ N))))
            desired = momentum_law.solar_turn_law(H_mean, 0.5 * (angle + angle_end), phi, r_m, sat.inertia,
                                                  mu, tau, amax)
        log.append((ta, tb, angle, rate, desired, *H_mean, phi))
        if k >= 1 or tb >= T * (1 - 1e-9):   # from the end of the first revolution on
            T_next = (edges[k + 2] - tb) if k + 2 < len(edges) else T
            rate = momentum_law.next_rate(angle_end, rate, desired, max(T_next, 1.0), rmax, drmax)
        angle = angle_end
        if attitude_progress is not None:
            attitude_progress(tb, duration)
    run = _assemble(params, orbit, None, t_out, y_out, p, prob["gost_table"], prob["omega0"],
                    prob["rev_s"], prob["c0"], nfev, pieces=pieces)
    logdf = pd.DataFrame(log, columns=["t_start_s", "t_end_s", "angle_rad", "rate_rad_s", "desired_rad",
                                       "H1_mean_Nms", "H2_mean_Nms", "H3_mean_Nms", "phi_rad"])
    # the commanded angle at every output time (piecewise linear)
    idx = np.clip(np.searchsorted(logdf["t_start_s"].to_numpy(), t_out, side="right") - 1, 0, len(logdf) - 1)
    ang = logdf["angle_rad"].to_numpy()[idx] + logdf["rate_rad_s"].to_numpy()[idx] * (t_out - logdf["t_start_s"].to_numpy()[idx])
    run.df["momentum_angle_deg"] = np.degrees(ang)
    object.__setattr__(run, "momentum_log", logdf)
    if orbital:
        run.momentum_log.attrs.update(theta_tea_rad=theta_s, theta_c0_rad=theta_c0, kp=kp, ki=ki)
    if progress is not None:
        progress(duration, duration)
    return run


# --- the attitude by either integrator, whatever the mode: the two compared run for run ---------

def solve_rodas5p_problem(params, prob, *, jacobian="analytic", rtol=None, atol=None, strict=False):
    """Rodas5P on ``attitude_problem(params)`` in one piece (GOST's day of the epoch
    throughout, no restart at 0 h UTC): (status, t_reached, y, n_out, dense, nfev)."""
    r_def, a_def = attitude_stiff.attitude_tolerances(params.rtol, params.satellite.I1_kg_m2, strict)
    return attitude_stiff.solve(prob["y0"], prob["t_out"], prob["p"],
                                prob["arrays"], t_end=prob["duration"], rtol=r_def if rtol is None else rtol,
                                atol=a_def if atol is None else atol, jacobian=jacobian)


def simulate_rodas5p(params, *, rtol=None, atol=None, strict=False):
    """``simulate(params)`` with the attitude integrated by Rodas5P, whatever the mode, at
    ``attitude_stiff.attitude_tolerances(params.rtol, I1, strict)`` (or the given rtol/atol): the
    same set-up, restarts and output assembly, so the two integrators compare run for run."""
    r_def, a_def = attitude_stiff.attitude_tolerances(params.rtol, params.satellite.I1_kg_m2, strict)
    return _simulate(params, None, None, True, (r_def if rtol is None else rtol, a_def if atol is None else atol))


def simulate_dop853(params):
    """``simulate(params)`` with the attitude integrated by DOP853 at params.rtol whatever the
    mode: the independent reference of the Rodas5P accuracy tests."""
    return _simulate(params, None, None, False)

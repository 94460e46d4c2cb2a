"""Rerun recordings of finished runs: the only module that talks to Rerun (rerun-sdk 0.41).

Data.  Each run is logged column-wise (``send_columns``) into an explicit ``RecordingStream``
under ``/orbit_<I|II>/<mode>[/<variant>]``.  Every row of an entity carries a 16-byte row id and
its timelines, so the 19 time series share one entity, ``series`` (order: ``series_of``):
γ, δ′ (δ in orbital mode, drawn without its ±180° jump), β, ϑ (deg), ω1–ω3 (deg/s), b1–b3, |b|
at the point P in **µm/s²** (m/s² × 1e6), H1–H3, |H| (N·m·s), Ḣ1–Ḣ3, |Ḣ| (N·m); each view shows
its series through a ``visible_series`` override.  Besides: ``phi`` (φ, deg) every
``SLOW_STEP_S``; ``phases``: the run's phases as state lanes; ``scene`` (the satellite turning in
the orbital frame, the Sun, b at P) and ``hodograph`` (the steady hodograph of b as one static
line in a cube with numbered ticks, its current tip) every ``SCENE_STEP_S``.  About 235 bytes
per output sample with the blueprint (benchmarks/bench_recording.py).

The time series are on the timeline ``t`` (duration since the run's epoch, on which orbits two
weeks apart line up) and ``utc``.  Runs written into one file share one recording id, so the
viewer shows them side by side.

Blueprint.  A default blueprint in the paper's layout is embedded: the whole run with every
quantity of the runs of one mode overlaid (coloured by run) and the phases; the panels а/в
(angles, ω, b) and б/г (H, Ḣ) over the first revolution (а, б) and the following two days
(в, г) for the runs side by side; the transient on its own; the 3D scenes and hodographs; the
parameters.  Every time-series view of the whole run and of the а–г
windows has an explicit y range from its data after the transient (``transient_s``) with a
margin, widened to two to four numbered ticks, and one scale for the runs of one mode (the
same range, or the same extent where their levels lie apart), so orbits I and II read on one
scale and the start-up spike does not set it (a title says when the spike goes off scale); the
transient view keeps the viewer's automatic range.  Series whose spans differ by more than
``SPLIT_RATIO`` get separate strips.  Files are written to a temporary name and renamed into
place, so an interrupted write leaves the previous recording intact.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
from importlib import metadata
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from workbench.atomic import atomic_target
from workbench.output.figures import group_by_scale, transient_s   # shared with the PNG figures (no Rerun there)

APP_ID = "microaccel_workbench"
UM_S2_PER_M_S2 = 1e6        # b and its hodograph are logged in µm/s²
G0_M_S2 = 9.80665           # standard gravity (CGPM 1901): 1 µg = 9.80665e-6 m/s²
SCENE_STEP_S = 60.0         # 3D scene and hodograph tip: one sample a minute (attitude is slow)
SUN_STEP_S = 600.0          # the Sun turns ~1°/day in the orbital frame's plane angle φ
SLOW_STEP_S = 60.0          # φ
TRAIL_POINTS = 3000         # at most this many points in the static hodograph line
SPLIT_RATIO = 20.0          # a view's span over a series' span above this: the series gets its own strip
LEVEL_RATIO = 3.0           # runs' levels further apart than this × their variation: same extent, own level
LEGEND_ROOM = 0.13          # x axis extended by this fraction where a legend sits at the right
MARGIN = 0.08               # y ranges: the data's extent plus this fraction on each side
PANEL_X1_M = 2.5            # panel side along x1 (the paper gives only the total area S_b)

RED, BLUE, GREEN, PURPLE = [255, 90, 90], [90, 165, 255], [100, 220, 100], [200, 130, 255]
BRIGHT = [255, 225, 60]     # magnitudes |b|, |H|, |Ḣ|: bright on the viewer's dark background
XYZ = [RED, BLUE, GREEN]
RUN_COLORS = [[255, 150, 30], [40, 210, 255], [120, 230, 90], [240, 110, 220], [240, 240, 240], [170, 140, 255]]
COLOR_WORDS = ["orange", "cyan", "green", "pink", "white", "violet"]
KEY_IN_TITLE_MAX = 2   # more runs of one mode: their colours go to a key view, not the titles
FULL_RANGE = rrb.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.infinite(),
                                                  end=rr.TimeRangeBoundary.infinite()))


def run_prefix(run) -> str:
    """/orbit_<I|II>/<mode>[/<variant>]: the entity root of a run."""
    p = run.params
    prefix = f"/orbit_{p.orbit_name}/{p.mode}"
    tags = []
    if p.mode == "orbital" and tuple(p.orbital_signs) != (1, 1):
        s1, s2 = p.orbital_signs
        tags.append(f"x1_{'plus' if s1 > 0 else 'minus'}X3_x2_{'plus' if s2 > 0 else 'minus'}X2")
    if p.xi_1_s is not None and p.xi != {"solar": 0.2, "orbital": 0.005}[p.mode]:
        tags.append(f"xi_{p.xi:g}")
    if p.printed_law_8 and p.mode == "solar":
        tags.append("printed_law_8")
    off = [name for flag, name in ((p.gravity_gradient, "gravity"), (p.aero, "aero"), (p.control, "control"))
           if not flag]
    if off:
        tags.append("no_" + "_".join(off))
    if p.tabulated_density:   # the paper's GOST with constant indices carries no tag
        tags.append(f"{'msis' if p.atmosphere == 'nrlmsis2.1' else 'gost'}_{p.space_weather}")
    return prefix + "".join("/" + t for t in tags)


def run_title(run) -> str:
    p = run.params
    title = f"orbit {p.orbit_name}, {p.mode}"
    if run_prefix(run) != f"/orbit_{p.orbit_name}/{p.mode}":
        title += " (" + run_prefix(run).split("/", 3)[-1].replace("/", ", ") + ")"
    return title


# --- what is logged ----------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Series:
    entity: str      # under the run prefix
    index: int       # scalar index within the entity
    key: str         # stable name of the quantity
    label: str       # symbol shown in the viewer
    unit: str


def series_of(mode: str) -> list[Series]:
    """Every time series of a run of ``mode``, in the order of the run's ``series`` entity."""
    second = "δ′" if mode == "solar" else "δ"
    out = [(k, lab, "deg") for k, lab in [("gamma", "γ"), ("delta", second), ("beta", "β"), ("theta", "ϑ")]]
    out += [(f"omega{i}", f"ω{i}", "deg/s") for i in (1, 2, 3)]
    out += [(f"b{i}", f"b{i}", "µm/s²") for i in (1, 2, 3)] + [("b_norm", "|b|", "µm/s²")]
    out += [(f"H{i}", f"H{i}", "N·m·s") for i in (1, 2, 3)] + [("H_norm", "|H|", "N·m·s")]
    out += [(f"Hdot{i}", f"Ḣ{i}", "N·m") for i in (1, 2, 3)] + [("Hdot_norm", "|Ḣ|", "N·m")]
    return [Series("series", i, k, lab, unit) for i, (k, lab, unit) in enumerate(out)]


SERIES_COLORS = [RED, BLUE, GREEN, PURPLE] + XYZ + (XYZ + [BRIGHT]) * 3
DF_COLUMNS = {"gamma": "gamma_deg", "beta": "beta_deg", "theta": "theta_deg",
              **{f"omega{i}": f"omega{i}_deg_s" for i in (1, 2, 3)},
              **{f"b{i}": f"b{i}_m_s2" for i in (1, 2, 3)}, "b_norm": "b_norm_m_s2",
              **{f"H{i}": f"H{i}_Nms" for i in (1, 2, 3)}, "H_norm": "H_norm_Nms",
              **{f"Hdot{i}": f"Hdot{i}_Nm" for i in (1, 2, 3)}, "Hdot_norm": "Hdot_norm_Nm"}


def _unwrap_180(deg):
    """An angle series moved to [0, 360) when it wraps at ±180° and that removes the jump."""
    deg = np.asarray(deg, dtype=float)
    if len(deg) == 0 or np.nanmax(deg) - np.nanmin(deg) <= 180.0:
        return deg
    alt = np.mod(deg, 360.0)
    return alt if np.nanmax(alt) - np.nanmin(alt) < np.nanmax(deg) - np.nanmin(deg) else deg


def entity_values(run) -> dict[str, np.ndarray]:
    """entity (under the prefix) -> (N, k) float64 in the logged units (b in µm/s²)."""
    df = run.df
    cols = [DF_COLUMNS.get(s.key) or ("delta_prime_deg" if run.params.mode == "solar" else "delta_deg")
            for s in series_of(run.params.mode)]
    v = df[cols].to_numpy(dtype=np.float64, copy=True)
    v[:, 1] = _unwrap_180(v[:, 1])
    v[:, 7:11] *= UM_S2_PER_M_S2
    return {"series": v}


def _every(t_s, step_s):
    """Indices of the first sample in each ``step_s`` interval of t (and the last sample)."""
    t = np.asarray(t_s, float)
    cell = np.floor(t / step_s + 1e-9)
    keep = np.r_[0, np.nonzero(np.diff(cell) != 0)[0] + 1]
    return keep if keep[-1] == len(t) - 1 else np.r_[keep, len(t) - 1]


def _t_col(t_s):
    return rr.TimeColumn("t", duration=np.round(np.asarray(t_s) * 1e9).astype(np.int64).astype("timedelta64[ns]"))


# --- the parameters document -------------------------------------------------------------------
def _versions():
    return dict(_installed_versions())


@functools.lru_cache(maxsize=1)
def _installed_versions():
    """Read once per process: each look-up parses a package's metadata (~2 ms)."""
    out = {}
    for pkg in ("workbench", "numpy", "scipy", "numba", "pandas", "rerun-sdk"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def parameters_document(run, transient: float | None = None) -> str:
    """The values in force as a Markdown table, the units of the recording, then the raw record."""
    from workbench.study.simulate import XI_DEFAULT_1_S, attitude_atol
    from workbench.dynamics.trajectory import ORBIT_RTOL

    def plain(v):
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        return v if isinstance(v, (int, float, str, bool, type(None))) else str(v)

    p, sat, ind = run.params, run.params.satellite, run.params.indices
    init = p.initial_state
    onoff = {True: "on", False: "off"}
    pts = "; ".join(f"({x:g}, {y:g}, {z:g})" for x, y, z in p.points_B_m)
    atol = attitude_atol(p.rtol, sat.I1_kg_m2)
    rows = [
        ("orbit", f"{p.orbit_name} (initial state at its epoch, docs/model.md §8)"),
        ("epoch (UTC), t = 0", init.epoch_utc),
        ("attitude mode", p.mode + (f", Ox1 = {p.orbital_signs[0]:+d}·OX3, Ox2 = {p.orbital_signs[1]:+d}·OX2"
                                    if p.mode == "orbital" else "")),
        ("gain ξ, 1/s", f"{p.xi:g}" + (" (the paper's value)" if p.xi == XI_DEFAULT_1_S[p.mode] else "")),
        ("ballistic coefficient c₀, m²/kg", f"{run.c0_m2_kg:.6g}"
         + (" (given)" if p.c0_m2_kg is not None else " (S_v/m of the nominal attitude, first-revolution mean)")),
        ("atmosphere model", {"gost": "GOST R 25645.166-2004", "nrlmsis2.1": "NRLMSIS 2.1 (pymsis)"}[p.atmosphere]),
        ("atmosphere indices F10.7, F81 (sfu), Ap",
         f"{ind.F107:g}, {ind.F81:g}, {ind.Ap:g} (the paper's, constant)" if p.space_weather == "paper"
         else "observed, each UTC day (CelesTrak SW-All.csv; docs/model.md §12)"),
        ("point P (body axes, m)" + (" and other points" if len(p.points_B_m) > 1 else ""), pts),
        ("ω(0), deg/s", ", ".join(f"{w:g}" for w in p.omega0_deg_s)),
        ("orbital rate ω₀, rad/s; revolution 2π/ω₀, s", f"{run.omega0_rad_s:.6e}; {run.rev_s:.1f}"),
        ("duration, s; output step (first revolution, after), s",
         f"{float(run.t_s[-1]):.0f}; {p.step_first_rev_s:g}, {p.step_after_s:g}"),
        ("transient (ω within 1 % of its initial error), s", "—" if transient is None else f"{transient:.0f}"),
        ("torques: gravity gradient, aerodynamic, control",
         f"{onoff[p.gravity_gradient]}, {onoff[p.aero]}, {onoff[p.control]}"),
        ("control law (8)", "as printed (2 n1 n2)" if p.printed_law_8 else "corrected (n1 n2, paperfix)"),
        ("geopotential", f"EGM96 {p.n_max}×{p.n_max}"),
        ("tolerances: attitude rtol; atol (B, ω, h); orbit rtol",
         f"{p.rtol:g}; {atol[0]:g}, {atol[6]:g} rad/s, {atol[9]:g}; {ORBIT_RTOL:g}"),
        ("satellite: mass kg; I1, I2, I3 kg·m²",
         f"{sat.mass_kg:g}; {sat.I1_kg_m2:g}, {sat.I2_kg_m2:g}, {sat.I3_kg_m2:g}"),
        ("satellite: cylinder R, L m; panels S_b m²", f"{sat.R_m:g}, {sat.L_m:g}; {sat.S_b_m2:g}"),
        ("versions", ", ".join(f"{k} {v}" for k, v in _versions().items())),
    ]
    table = "\n".join(["| quantity | value in force |", "|---|---|"]
                      + [f"| {k} | {str(v).replace('|', '/')} |" for k, v in rows])
    units = ("Units in this recording: b and its hodograph in **µm/s²** (1 µm/s² = 1e-6 m/s²; "
             f"1 µg = {G0_M_S2:g}e-6 m/s² = {G0_M_S2:g} µm/s²; the paper's limit 1e-5 m/s² = 10 µm/s² "
             f"≈ {10 / G0_M_S2:.2f} µg); angles in deg, ω in deg/s, H in N·m·s, Ḣ in N·m; t in s since "
             "the epoch (the `utc` timeline gives UTC).")
    derived = {"epoch_utc": init.epoch_utc, "xi_1_s": p.xi, "omega0_rad_s": run.omega0_rad_s,
               "revolution_s": run.rev_s, "c0_m2_kg": run.c0_m2_kg, "duration_s": float(run.t_s[-1]),
               "transient_s": transient}
    doc = {"derived": derived, "parameters": plain(p), "versions": _versions()}
    return (f"# {run_title(run)}\n\nIgnatov & Sazonov (KIAM preprint 91, 2008) reproduced by the "
            f"micro-acceleration workbench.\n\n## Values in force\n\n{table}\n\n{units}\n\n"
            f"## Raw record\n\n```json\n{json.dumps(doc, indent=2)}\n```\n")


# --- logging -----------------------------------------------------------------------------------
def log_run(rec: rr.RecordingStream, run, prefix: str | None = None, transient: float | None = None) -> str:
    """Log one finished run under ``prefix`` (default ``run_prefix(run)``); returns the prefix."""
    prefix = prefix or run_prefix(run)
    transient = transient_s(run) if transient is None else transient
    series = series_of(run.params.mode)
    path = f"{prefix}/series"
    rec.log(path, rr.SeriesLines(names=[f"{s.label}, {s.unit}" for s in series], colors=SERIES_COLORS),
            static=True)
    rec.send_columns(path, indexes=[_t_col(run.t_s), rr.TimeColumn("utc", timestamp=run.df["utc"].to_numpy())],
                     columns=rr.Scalars.columns(scalars=entity_values(run)["series"]))
    slow = _every(run.t_s, SLOW_STEP_S)
    rec.log(f"{prefix}/phi", rr.SeriesLines(names=["φ, deg"], colors=[BRIGHT]), static=True)
    rec.send_columns(f"{prefix}/phi", indexes=[_t_col(run.t_s[slow])],
                     columns=rr.Scalars.columns(scalars=run.df["phi_deg"].to_numpy()[slow]))
    _log_phases(rec, run, prefix, transient)
    rec.log(f"{prefix}/parameters", rr.TextDocument(parameters_document(run, transient),
                                                    media_type=rr.MediaType.MARKDOWN), static=True)
    _log_scene(rec, run, prefix)
    _log_hodograph(rec, run, prefix)
    return prefix


def _log_phases(rec, run, prefix, transient):
    """Two state lanes: transient/steady, and first revolution/the following days."""
    end = float(run.t_s[-1])
    epoch = run.df["utc"].to_numpy()[0]
    lanes = {"motion": [(0.0, "transient"), (transient, "steady")],
             "window": [(0.0, "first revolution (а, б)"), (run.rev_s, "following days (в, г)")]}
    colors = {"transient": [230, 120, 0], "steady": [60, 160, 60],
              "first revolution (а, б)": [90, 110, 200], "following days (в, г)": [70, 70, 120]}
    for lane, changes in lanes.items():
        changes = [(t, s) for t, s in changes if t <= end]
        path = f"{prefix}/phases/{lane}"
        rec.log(path, rr.StateConfiguration(values=[s for _, s in changes],
                                            colors=[colors[s] for _, s in changes]), static=True)
        t = np.array([c[0] for c in changes])
        t_ns = np.round(t * 1e9).astype(np.int64).astype("timedelta64[ns]")
        rec.send_columns(path, indexes=[rr.TimeColumn("t", duration=t_ns),
                                        rr.TimeColumn("utc", timestamp=epoch + t_ns)],
                         columns=rr.StateChange.columns(state=[c[1] for c in changes]))


def _quat_xyzw(dcm):
    """Unit quaternions (x, y, z, w) of rotation matrices (N, 3, 3), Shepperd's method."""
    m = np.asarray(dcm, float)
    tr = np.trace(m, axis1=1, axis2=2)
    cand = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2], tr], axis=1)
    k = np.argmax(cand, axis=1)
    q = np.empty((len(m), 4))
    for i in range(len(m)):
        a = m[i]
        if k[i] == 3:
            s = 2.0 * math.sqrt(1.0 + tr[i])
            q[i] = [(a[2, 1] - a[1, 2]) / s, (a[0, 2] - a[2, 0]) / s, (a[1, 0] - a[0, 1]) / s, s / 4]
        elif k[i] == 0:
            s = 2.0 * math.sqrt(1.0 + a[0, 0] - a[1, 1] - a[2, 2])
            q[i] = [s / 4, (a[0, 1] + a[1, 0]) / s, (a[0, 2] + a[2, 0]) / s, (a[2, 1] - a[1, 2]) / s]
        elif k[i] == 1:
            s = 2.0 * math.sqrt(1.0 - a[0, 0] + a[1, 1] - a[2, 2])
            q[i] = [(a[0, 1] + a[1, 0]) / s, s / 4, (a[1, 2] + a[2, 1]) / s, (a[0, 2] - a[2, 0]) / s]
        else:
            s = 2.0 * math.sqrt(1.0 - a[0, 0] - a[1, 1] + a[2, 2])
            q[i] = [(a[0, 2] + a[2, 0]) / s, (a[1, 2] + a[2, 1]) / s, s / 4, (a[1, 0] - a[0, 1]) / s]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _log_scene(rec, run, prefix):
    """3D: the satellite turning in the orbital frame, the Sun direction, the orbital axes, b at P."""
    scene = f"{prefix}/scene"
    sat = run.params.satellite
    # labels sit on points at the arrow tips (an arrow's own label sits near its base, where they pile up)
    rec.log(f"{scene}/orbital_axes", rr.Arrows3D(
        vectors=[[14, 0, 0], [0, 14, 0], [0, 0, 14]], colors=[[255, 170, 170], [170, 200, 255], [170, 255, 170]]),
        static=True)
    rec.log(f"{scene}/orbital_axes/labels", rr.Points3D([[15, 0, 0], [0, 15, 0], [0, 0, 15]], radii=[0.05],
                                                        labels=["X1", "X2", "X3 (radial)"],
                                                        colors=[[255, 170, 170], [170, 200, 255], [170, 255, 170]]),
            static=True)
    body = f"{scene}/satellite"
    rec.log(f"{body}/hull", rr.Cylinders3D(
        lengths=[sat.L_m], radii=[sat.R_m], centers=[[sat.z_c_m, 0, 0]],
        rotation_axis_angles=[rr.RotationAxisAngle(axis=[0, 1, 0], degrees=90)],
        colors=[[200, 200, 210]], fill_mode="solid"), static=True)
    half_x3 = sat.S_b_m2 / 2 / PANEL_X1_M           # each plate: S_b/2 = PANEL_X1_M × half_x3
    rec.log(f"{body}/panels", rr.Boxes3D(
        centers=[[sat.z_b_m, 0, sat.R_m + half_x3 / 2], [sat.z_b_m, 0, -sat.R_m - half_x3 / 2]],
        half_sizes=[[PANEL_X1_M / 2, 0.02, half_x3 / 2]] * 2, colors=[[40, 70, 160]] * 2,
        fill_mode="solid"), static=True)
    rec.log(f"{body}/axes", rr.Arrows3D(vectors=np.eye(3) * 7.0, colors=XYZ), static=True)
    rec.log(f"{body}/axes/labels", rr.Points3D(np.eye(3) * 7.6, radii=[0.05], colors=XYZ,
                                               labels=["x1 (body)", "x2 (body)", "x3 (body)"]), static=True)
    k = _every(run.t_s, SCENE_STEP_S)
    t_col = _t_col(run.t_s[k])
    rec.send_columns(body, indexes=[t_col], columns=rr.Transform3D.columns(quaternion=_quat_xyzw(run.dcm_OB[k])))
    b_um = run.df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy()[k] * UM_S2_PER_M_S2
    P = np.asarray(run.params.points_B_m[0], float)
    # 1 µm/s² of b is drawn as 0.5 m of arrow at P
    rec.log(f"{body}/b_at_P", rr.Arrows3D.from_fields(origins=[P], colors=[[255, 140, 0]]), static=True)
    rec.log(f"{body}/P", rr.Points3D([P], radii=[0.12], colors=[[255, 140, 0]], labels=["P"]), static=True)
    rec.send_columns(f"{body}/b_at_P", indexes=[t_col],
                     columns=rr.Arrows3D.columns(vectors=b_um * 0.5).partition([1] * len(k)))
    ks = _every(run.t_s, SUN_STEP_S)
    s_O = np.einsum("nij,nj->ni", run.dcm_OB[ks], run.s_B[ks])       # Sun in the orbital frame
    rec.log(f"{scene}/sun", rr.Arrows3D.from_fields(colors=[[250, 200, 0]]), static=True)
    rec.send_columns(f"{scene}/sun", indexes=[_t_col(run.t_s[ks])],
                     columns=rr.Arrows3D.columns(vectors=s_O * 20.0).partition([1] * len(ks)))
    rec.log(f"{scene}/sun/label", rr.Points3D.from_fields(radii=[0.05], colors=[[250, 200, 0]], labels=["Sun"]),
            static=True)
    rec.send_columns(f"{scene}/sun/label", indexes=[_t_col(run.t_s[ks])],
                     columns=rr.Points3D.columns(positions=s_O * 21.0).partition([1] * len(ks)))


def _nice_step(span):
    """A 1-2-5 step giving about four ticks over ``span``."""
    raw = max(span, 1e-12) / 4
    mag = 10 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)


def hodograph_box(run):
    """(lower, upper) corners (µm/s²) of the cube drawn around the steady hodograph of b."""
    b = run.df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy()[run.t_s >= run.rev_s] * UM_S2_PER_M_S2
    if len(b) == 0:
        b = run.df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy() * UM_S2_PER_M_S2
    lo, hi = b.min(axis=0), b.max(axis=0)
    # a cube (true proportions; ticks on all three edges spread alike) around the steady tip
    half = 0.55 * max(float((hi - lo).max()), 1e-6)
    c = (lo + hi) / 2
    return c - half, c + half


def _log_hodograph(rec, run, prefix):
    """The tip of b in body axes (µm/s²): the steady part as one static line, a box with
    numbered ticks around it, and the current tip (every SCENE_STEP_S)."""
    hod = f"{prefix}/hodograph"
    b = run.df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy() * UM_S2_PER_M_S2
    steady = b[run.t_s >= run.rev_s]
    if len(steady) > 1:
        step = max(1, -(-len(steady) // TRAIL_POINTS))
        rec.log(f"{hod}/steady", rr.LineStrips3D([steady[::step]], radii=[rr.Radius.ui_points(1.0)],
                                                 colors=[[170, 170, 170]]), static=True)
    lo, hi = hodograph_box(run)
    rec.log(f"{hod}/box", rr.Boxes3D(mins=[lo], sizes=[hi - lo], colors=[[110, 110, 110]],
                                     radii=[rr.Radius.ui_points(0.8)]), static=True)
    # ticks numbered in µm/s² along three box edges that do not meet (labels would pile up at a corner)
    ticks, labels = [], []
    edges = [np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])]
    for axis in range(3):
        st = _nice_step(hi[axis] - lo[axis])
        for v in np.arange(math.ceil(lo[axis] / st) * st, hi[axis] + 1e-12, st):
            p = lo + edges[axis] * (hi - lo)
            p[axis] = v
            ticks.append(p)
            labels.append(f"b{axis + 1} = {v:.3g}")
    rec.log(f"{hod}/ticks", rr.Points3D(ticks, radii=[rr.Radius.ui_points(3.0)], colors=[[200, 200, 200]],
                                        labels=labels), static=True)
    if np.all(lo <= 0) and np.all(hi >= 0):
        rec.log(f"{hod}/origin", rr.Points3D([[0, 0, 0]], radii=[rr.Radius.ui_points(5.0)],
                                             colors=[[255, 255, 255]], labels=["b = 0"]), static=True)
    k = _every(run.t_s, SCENE_STEP_S)
    rec.log(f"{hod}/tip", rr.Points3D.from_fields(radii=[rr.Radius.ui_points(6.0)], colors=[[255, 140, 0]]),
            static=True)
    rec.send_columns(f"{hod}/tip", indexes=[_t_col(run.t_s[k])],
                     columns=rr.Points3D.columns(positions=b[k]).partition([1] * len(k)))


# --- blueprint: the paper's figure layout ------------------------------------------------------
def _x_axis(span_s=None):
    """The whole run (None) or a window (start_s, end_s) on the t timeline."""
    if span_s is None:
        return FULL_RANGE
    return rrb.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.absolute(seconds=span_s[0]),
                                                end=rr.TimeRangeBoundary.absolute(seconds=span_s[1])))


def y_range(arrays, margin=MARGIN, max_ticks=4):
    """(lo, hi) covering every finite value of ``arrays``, widened so that it holds two to four
    multiples of a power of ten (the viewer numbers its ticks at powers of ten only, so a
    range of ±8 would show the single tick "0"), plus ``margin`` of the extent each side."""
    vals = np.concatenate([np.ravel(a) for a in arrays]) if arrays else np.array([])
    vals = vals[np.isfinite(vals)]
    if len(vals) == 0:
        return None
    lo, hi = float(vals.min()), float(vals.max())
    span = hi - lo
    if span <= 1e-9 * max(abs(lo), abs(hi)) or span == 0.0:      # a constant: a small band around it
        span = max(abs(hi) * 1e-3, 1e-9)
        lo, hi = lo - span / 2, hi + span / 2
    pad = margin * (hi - lo)
    lo, hi = _ticked(lo - pad, hi + pad, max_ticks)
    edge = 0.02 * (hi - lo)          # keeps a tick that falls on an end off the frame
    return lo - edge, hi + edge


def _multiples(lo, hi, d):
    return math.floor(hi / d + 1e-9) - math.ceil(lo / d - 1e-9) + 1


def _ticked(lo, hi, max_ticks=4):
    """[lo, hi] widened to the nearest multiples of d until it holds 2 to ``max_ticks`` multiples
    of d = 10^k (more are too close together to be numbered: 3 in a strip ~70 px high)."""
    D = 10.0 ** math.ceil(math.log10(hi - lo))            # the smallest power of ten >= the span
    d = D / 10
    n = _multiples(lo, hi, d)
    if 2 <= n <= max_ticks:
        return lo, hi
    step = D if n > max_ticks else d
    while _multiples(lo, hi, step) < 2:                    # widen on the nearer side
        below, above = lo - math.floor(lo / step) * step, math.ceil(hi / step) * step - hi
        below = below if below > 1e-12 * step else step
        above = above if above > 1e-12 * step else step
        if below <= above:
            lo = math.floor(lo / step - 1e-9) * step if below < step else lo - step
        else:
            hi = math.ceil(hi / step + 1e-9) * step if above < step else hi + step
    return lo, hi


def _span(a):
    a = np.asarray(a)
    a = a[np.isfinite(a)]
    return float(a.max() - a.min()) if len(a) else 0.0


def _groups(series, data, ratio=SPLIT_RATIO):
    """``series`` split into strips in which no series is flat beside the others (the rule of
    the PNG figures, ``figures.group_by_scale``)."""
    return [[series[k] for k in g] for g in group_by_scale([data[s.key] for s in series], ratio)]


class _Layout:
    """The runs, their logged values and transients, and the ranges shared per mode."""

    def __init__(self, runs, transients):
        self.runs = list(runs)
        self.prefixes = [run_prefix(r) for r in self.runs]
        self.titles = [run_title(r) for r in self.runs]
        self.transients = list(transients)
        self.values = [entity_values(r) for r in self.runs]
        self.rev = min(r.rev_s for r in self.runs)
        self.end = max(float(r.t_s[-1]) for r in self.runs)
        self._cache: dict = {}

    def window_mask(self, i, window):
        t, tr, rev = self.runs[i].t_s, self.transients[i], self.runs[i].rev_s
        if window == "whole":
            return t >= tr
        if window == "first":
            return (t >= tr) & (t < rev)
        if window == "after":
            return t >= rev
        raise ValueError(window)

    def same_mode(self, i):
        return [j for j, r in enumerate(self.runs) if r.params.mode == self.runs[i].params.mode]

    def data(self, i, window, runs=None):
        """key -> values after the transient within ``window``, for run i or pooled over ``runs``."""
        runs = tuple(runs if runs is not None else [i])
        if (runs, window) not in self._cache:
            out: dict[str, list] = {}
            for j in runs:
                v = self.values[j]["series"][self.window_mask(j, window)]
                for s in series_of(self.runs[j].params.mode):
                    out.setdefault(s.key, []).append(v[:, s.index])
            self._cache[(runs, window)] = {k: np.concatenate(x) for k, x in out.items()}
        return self._cache[(runs, window)]

    def spike(self, i, window, strip):
        """Largest |value| before the transient ended, if outside the strip's range (None if not)."""
        run, tr = self.runs[i], self.transients[i]
        m = run.t_s < tr
        if window == "after" or not m.any():
            return None
        return float(max(np.abs(self.values[i]["series"][m, s.index]).max() for s in strip))


PANEL_QUANTITIES = {"ав": ("gamma", "delta", "beta", "theta", "omega", "b"), "бг": ("H", "Hdot")}
WINDOW_TEXT = {"whole": "whole run", "first": "first revolution", "after": "the following two days"}


def _quantity(series, q):
    """The series of quantity ``q`` (an angle key, or a vector with its magnitude)."""
    keys = {q} if q in ("gamma", "delta", "beta", "theta") else {f"{q}{i}" for i in (1, 2, 3)} | {f"{q}_norm"}
    return [s for s in series if s.key in keys]


def _only(series, keys, color=None, name=None):
    """SeriesLines override showing only the series ``keys`` (hidden ones get a blank name)."""
    vis = [s.key in keys for s in series]
    names = [(name or s.label) if v else "" for s, v in zip(series, vis)]
    kw = {} if color is None else {"colors": [color] * len(series)}
    return rr.SeriesLines(visible_series=vis, names=names, **kw)


def _shared_range(lay, i, strip, window, max_ticks=4):
    """Run i's y range for ``strip``: the range of the runs of its mode pooled, or, where their
    levels lie apart by more than LEVEL_RATIO times their variation (γ of orbit I at −154°, of
    orbit II at −94°), the same extent (one scale) about run i's own data."""
    members = lay.same_mode(i)
    own = {j: np.concatenate([lay.data(j, window)[s.key] for s in strip]) for j in members}
    own = {j: v[np.isfinite(v)] for j, v in own.items() if np.isfinite(v).any()}
    if i not in own:
        return None
    pooled = np.concatenate(list(own.values()))
    if _span(pooled) <= LEVEL_RATIO * max(_span(v) for v in own.values()):
        return y_range([pooled], max_ticks=max_ticks)
    ranges = {j: y_range([v], max_ticks=max_ticks) for j, v in own.items()}
    extent = max(hi - lo for lo, hi in ranges.values())
    lo, hi = ranges[i]
    c = (lo + hi) / 2
    return c - extent / 2, c + extent / 2


def _strip_view(lay, i, strip, window, letter=""):
    """One time-series view of run i: the series of ``strip`` with the mode's shared range."""
    run = lay.runs[i]
    all_series = series_of(run.params.mode)
    rng = _shared_range(lay, i, strip, window, max_ticks=3 if len(strip) == 1 else 4)   # short strips
    names = ", ".join(s.label for s in strip)
    unit = strip[0].unit
    where = WINDOW_TEXT[window] + (f" ({letter})" if letter else "")
    note = ""
    peak = lay.spike(i, window, strip)
    if rng is not None and peak is not None and peak > max(abs(rng[0]), abs(rng[1])):
        note = f"; start-up peak {peak:.3g} {unit} off scale"
    own = lay.data(i, window)            # this run's own data (the range is shared, the max is not)
    if any(s.key == "b_norm" for s in strip) and len(own["b_norm"]):
        bmax = float(np.abs(own["b_norm"]).max())
        note += f"; max|b| {bmax:.3g} µm/s² = {bmax / G0_M_S2:.3g} µg"
    name = f"{lay.titles[i]}: {names} ({unit}) — {where}{note}"
    entity = f"{lay.prefixes[i]}/series"
    overrides = {entity: _only(all_series, {s.key for s in strip})}
    multi = len(strip) > 1
    legend = rrb.PlotLegend(corner="RightTop", visible=multi)
    span = (0.0, run.rev_s) if window == "first" else (run.rev_s, float(run.t_s[-1]))
    # room on the right for the legend, so that it hides no data (every strip, to keep them aligned)
    span = (span[0], span[1] + LEGEND_ROOM * (span[1] - span[0]))
    return rrb.TimeSeriesView(
        name=name, origin=entity, contents=["+ $origin"], overrides=overrides,
        axis_x=_x_axis(None if window == "whole" else span),
        axis_y=None if rng is None else rrb.ScalarAxis(range=rng, zoom_lock=False), plot_legend=legend)


def _phases_view(lay, i, span=None):
    return rrb.StateTimelineView(name=f"{lay.titles[i]}: phases (transient {lay.transients[i]:.0f} s, "
                                      f"revolution {lay.runs[i].rev_s:.0f} s)",
                                 origin=f"{lay.prefixes[i]}/phases", time_view=_x_axis(span))


def _column(lay, i, panel, window, letter=""):
    series = series_of(lay.runs[i].params.mode)
    pooled = lay.data(i, window, lay.same_mode(i))
    views, shares = [], []
    if window == "first":
        views.append(_phases_view(lay, i, (0.0, lay.runs[i].rev_s)))
        shares.append(0.9)
    angles = [_strip_view(lay, i, _quantity(series, q), window, letter)
              for q in PANEL_QUANTITIES[panel] if q in ("gamma", "delta", "beta", "theta")]
    if angles:                         # one strip per angle, two by two
        views.append(rrb.Grid(*angles, grid_columns=2))
        shares.append(2.0)
    for q in PANEL_QUANTITIES[panel]:
        if q in ("gamma", "delta", "beta", "theta"):
            continue
        for strip in _groups(_quantity(series, q), pooled):
            views.append(_strip_view(lay, i, strip, window, letter))
            shares.append(1.0 if len(strip) == 1 else 1.3)
    return rrb.Vertical(*views, row_shares=shares, name=lay.titles[i])


def _transient_column(lay, i):
    run, tr = lay.runs[i], lay.transients[i]
    span = (0.0, min(run.rev_s, float(run.t_s[-1]), max(300.0, 3.0 * tr)))
    p = f"{lay.prefixes[i]}/series"
    series = series_of(run.params.mode)
    what = f"— transient, first {span[1] / 60:.0f} min (automatic range)"
    views = [_phases_view(lay, i, span)]
    # b; ω (not the angles: −150° beside 0.01°/s); Ḣ, the torque that spikes
    for keys, label, unit in ((("b1", "b2", "b3", "b_norm"), "b1, b2, b3, |b|", "µm/s²"),
                              (("omega1", "omega2", "omega3"), "ω1, ω2, ω3", "deg/s"),
                              (("Hdot1", "Hdot2", "Hdot3", "Hdot_norm"), "Ḣ1, Ḣ2, Ḣ3, |Ḣ|", "N·m")):
        views.append(rrb.TimeSeriesView(name=f"{lay.titles[i]}: {label} ({unit}) {what}", origin=p,
                                        contents=["+ $origin"], overrides={p: _only(series, set(keys))},
                                        axis_x=_x_axis(span),
                                        plot_legend=rrb.PlotLegend(corner="RightTop", visible=True)))
    return rrb.Vertical(*views, row_shares=[0.45, 1, 1, 1], name=lay.titles[i])


def _comparison(lay, members):
    """Every quantity of the runs ``members`` (one mode) overlaid on one axis, coloured by run."""
    mode = lay.runs[members[0]].params.mode
    series = series_of(mode)
    pooled = lay.data(members[0], "whole", members)
    short = [_short_title(lay.titles[j], mode) for j in members]
    if len(members) == 1:
        key = short[0]
    elif len(members) <= KEY_IN_TITLE_MAX:
        key = ", ".join(f"{lab} {COLOR_WORDS[n % len(COLOR_WORDS)]}" for n, lab in enumerate(short))
    else:   # a title cannot hold them all: the colours are listed in a key view beside the phases
        key = f"{len(members)} runs, colours in the key"
    views = [rrb.StateTimelineView(
        name="phases (t): " + "; ".join(f"{lay.titles[j]} transient {lay.transients[j]:.0f} s" for j in members),
        origin="/", contents=[f"+ {lay.prefixes[j]}/phases/**" for j in members], time_view=FULL_RANGE)]
    if len(members) > KEY_IN_TITLE_MAX:
        views.append(rrb.TextDocumentView(name=f"key: the runs' colours ({mode})", origin=key_entity(mode)))
    # the quantity leads each title, the runs' colours follow it (a legend here would list every
    # hidden series of the runs' entities and cover the data)
    legend = rrb.PlotLegend(visible=False)
    for s in series:
        rng = y_range([pooled[s.key]])
        ov = {f"{lay.prefixes[j]}/series": _only(series, {s.key}, RUN_COLORS[n % len(RUN_COLORS)], lay.titles[j])
              for n, j in enumerate(members)}
        views.append(rrb.TimeSeriesView(
            name=f"{s.label} ({s.unit}), {mode}, whole run — {key}", origin="/",
            contents=[f"+ {lay.prefixes[j]}/series" for j in members], overrides=ov, axis_x=FULL_RANGE,
            axis_y=None if rng is None else rrb.ScalarAxis(range=rng, zoom_lock=False),
            plot_legend=legend))
    phi = [lay.runs[j].df["phi_deg"].to_numpy()[lay.window_mask(j, "whole")] for j in members]
    views.append(rrb.TimeSeriesView(
        name=f"φ, Sun–orbit-plane angle (deg), {mode}, whole run — {key}", origin="/",
        contents=[f"+ {lay.prefixes[j]}/phi" for j in members], axis_x=FULL_RANGE,
        axis_y=rrb.ScalarAxis(range=y_range(phi)), plot_legend=legend,
        overrides={f"{lay.prefixes[j]}/phi": rr.SeriesLines(colors=[RUN_COLORS[n % len(RUN_COLORS)]],
                                                            names=[lay.titles[j]]) for n, j in enumerate(members)}))
    names = " vs ".join(lay.titles[j] for j in members)
    return rrb.Grid(*views, grid_columns=4, name=f"whole run: {names}")


def _hodograph_view(lay, i):
    run = lay.runs[i]
    lo, hi = hodograph_box(run)
    c = (lo + hi) / 2
    size = float((hi - lo).max())
    eye = rrb.EyeControls3D(kind="Orbital", look_target=c.tolist(),
                            position=(c + np.array([1.1, -1.6, 1.0]) * size).tolist(), eye_up=[0, 0, 1])
    return rrb.Spatial3DView(
        name=f"{lay.titles[i]}: hodograph of b (µm/s², body axes; box {hi[0] - lo[0]:.2g} × {hi[1] - lo[1]:.2g} "
             f"× {hi[2] - lo[2]:.2g} µm/s², after the first revolution; orange: b now)",
        origin=f"{lay.prefixes[i]}/hodograph", eye_controls=eye, line_grid=rrb.LineGrid3D(visible=False))


def blueprint_for(runs, title="", transients=None) -> rrb.Blueprint:
    """The paper's panels for the runs side by side (whole run, а/б, в/г, transient), the runs
    of one mode overlaid, the 3D scenes and hodographs, and the parameters."""
    transients = [transient_s(r) for r in runs] if transients is None else transients
    lay = _Layout(runs, transients)
    n = range(len(lay.runs))

    def tab(panel, window, name, letter=""):
        return rrb.Horizontal(*[_column(lay, i, panel, window, letter) for i in n], name=name)

    tabs, done = [], []
    for i in n:                              # the whole run: runs of one mode overlaid
        members = lay.same_mode(i)
        if members not in done:
            done.append(members)
            tabs.append(_comparison(lay, members))
    if title:
        tabs[0].name = f"{title}: {tabs[0].name}"
    tabs += [tab("ав", "first", "а: first revolution", "а"),
             tab("бг", "first", "б: first revolution", "б"),
             tab("ав", "after", "в: the following two days", "в"),
             tab("бг", "after", "г: the following two days", "г"),
             rrb.Horizontal(*[_transient_column(lay, i) for i in n], name="transient")]
    tabs.append(rrb.Horizontal(*[
        rrb.Vertical(rrb.Spatial3DView(name=f"{lay.titles[i]}: attitude in the orbital frame (m; b at P: "
                                            "0.5 m per µm/s²)", origin=f"{lay.prefixes[i]}/scene",
                                       line_grid=rrb.LineGrid3D(visible=False)),
                     _hodograph_view(lay, i), name=lay.titles[i]) for i in n], name="3D and hodograph"))
    tabs.append(rrb.Horizontal(*[rrb.TextDocumentView(name=f"{lay.titles[i]}: parameters",
                                                      origin=f"{lay.prefixes[i]}/parameters") for i in n],
                               name="parameters"))
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(timeline="t", state="collapsed"), collapse_panels=True)


def _short_title(title: str, mode: str) -> str:
    """A run's title without its mode (the runs a comparison or key lists share it)."""
    return title.replace(f", {mode}", "", 1)


def key_entity(mode: str) -> str:
    return f"key/{mode}"


def colour_key(titles, mode: str) -> str:
    """Markdown: the colour of each run in the whole-run views (RUN_COLORS' order), two runs a
    line (a key view is one grid cell: six runs fit without scrolling)."""
    items = [f"**{COLOR_WORDS[n % len(COLOR_WORDS)]}** {_short_title(t, mode)}" for n, t in enumerate(titles)]
    lines = [" · ".join(items[k:k + 2]) for k in range(0, len(items), 2)]
    return f"{mode} orientation:  \n" + "  \n".join(lines)


def write_recording(path, runs, recording_id: str, *, title: str = "") -> Path:
    """Write runs side by side into one .rrd with the blueprint embedded; atomic replace."""
    runs = list(runs)
    transients = [transient_s(r) for r in runs]
    with atomic_target(path) as tmp:
        with rr.RecordingStream(APP_ID, recording_id=recording_id) as rec:
            rec.save(str(tmp), default_blueprint=blueprint_for(runs, title, transients))
            for run, tr in zip(runs, transients):
                log_run(rec, run, transient=tr)
            for mode in dict.fromkeys(r.params.mode for r in runs):
                titles = [run_title(r) for r in runs if r.params.mode == mode]
                if len(titles) > KEY_IN_TITLE_MAX:
                    rec.log(key_entity(mode), rr.TextDocument(colour_key(titles, mode),
                                                              media_type=rr.MediaType.MARKDOWN), static=True)
    return Path(path)


# --- reading back (tests, notebooks) -----------------------------------------------------------
def read_scalars(path, entity, timeline="t"):
    """(times as int64 ns, values (N, k)) of one Scalars entity of a recording."""
    ts, vs = [], []
    stream = rr.chunk.RrdReader(str(path)).stream().filter(content=entity, is_static=False,
                                                          components="Scalars:scalars")
    for chunk in stream:
        rb = chunk.to_record_batch()
        if timeline not in rb.schema.names:
            continue
        ts.append(rb.column(timeline).cast(pa.int64()).to_numpy())
        lst = rb.column("Scalars:scalars")
        vs.append(lst.flatten().to_numpy().reshape(len(lst), -1))
    if not ts:
        raise ValueError(f"entity={entity!r}: no scalars on timeline {timeline!r} in {path}")
    t, v = np.concatenate(ts), np.concatenate(vs)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def blueprint_views(path) -> list[dict]:
    """The views of a recording's embedded blueprint, as stored: class, display name, origin,
    contents, whether a time-series view shows the whole run (``full_range``), its x window
    (``x_range_s``, None for the whole run), its y range (``y_range``, None for automatic) and
    the visible series per entity set by overrides (``visible``: entity -> [bool])."""
    reader = rr.chunk.RrdReader(str(path))
    comps: dict[str, dict] = {}
    for bp in reader.blueprints():
        for chunk in reader.stream(store=bp):
            rb = chunk.to_record_batch()
            entity = str(chunk.entity_path)
            d = comps.setdefault(entity, {})
            for col in rb.schema.names:
                vals = [v for v in rb.column(col).to_pylist() if v is not None]
                if vals:
                    d[col] = vals[-1]
    views = []
    for entity, d in comps.items():
        if "ViewBlueprint:class_identifier" not in d:
            continue
        axis = comps.get(f"{entity}/TimeAxis", {})
        scalar = comps.get(f"{entity}/ScalarAxis", {})
        y = scalar.get("ScalarAxis:range")
        x = _time_range_s((axis.get("TimeAxis:view_range") or [None])[0])
        contents = comps.get(f"{entity}/ViewContents", {}).get("ViewContents:query") or []
        visible = {}
        marker = f"{entity}/ViewContents/overrides"
        for e, dd in comps.items():
            if e.startswith(marker) and "SeriesLines:visible_series" in dd:
                target = e[len(marker):].split("/visualizers")[0] or "/"
                visible[target] = list(dd["SeriesLines:visible_series"])
        views.append({"class": d["ViewBlueprint:class_identifier"][0],
                      "name": (d.get("ViewBlueprint:display_name") or [""])[0],
                      "origin": (d.get("ViewBlueprint:space_origin") or [""])[0],
                      "contents": list(contents),
                      "full_range": x is not None and x == (None, None),
                      "x_range_s": None if x in (None, (None, None)) else x,
                      "y_range": None if y is None else _as_pair(y),
                      "visible": visible})
    return views


def _as_pair(y):
    y = y[0] if len(y) == 1 else y
    return float(y[0]), float(y[1])


def _time_range_s(v):
    """A stored TimeRange ({'start': ns, 'end': ns}) -> (start_s, end_s), None for an infinite end."""
    if not isinstance(v, dict):
        return None

    def bound(b):
        return None if b is None or abs(int(b)) >= 2**62 else int(b) / 1e9
    return bound(v.get("start")), bound(v.get("end"))


# --- notebooks ---------------------------------------------------------------------------------
def show(runs, title: str = "", width: int = 1100, height: int = 750, recording_id: str | None = None):
    """Show runs in an inline Rerun viewer (rerun-notebook) in the paper's layout.

    Save the recording with ``write_recording`` first: the inline viewer is a convenience.  Works
    offline (the viewer's assets come from the installed wheel: ``RERUN_NOTEBOOK_ASSET=inline``
    unless set otherwise).  With no viewer available, or ``WORKBENCH_VIEWER=off``, it says so in
    one line and returns None; the matplotlib figures do not depend on it.  The viewer displays
    itself: end the call with ``;`` (or assign it) so that Jupyter does not show it twice.
    """
    if os.environ.get("WORKBENCH_VIEWER", "").lower() in ("off", "0", "no"):
        print("Rerun viewer off (WORKBENCH_VIEWER=off): open the saved .rrd with `rerun <file>`.")
        return None
    os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "inline")
    try:
        import rerun.notebook as rrn
    except ImportError as exc:
        print(f"No inline Rerun viewer here ({exc}): open the saved .rrd with `rerun <file>`.")
        return None
    runs = list(runs)
    transients = [transient_s(r) for r in runs]
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id or (title or "notebook").replace(" ", "_"))
    for run, tr in zip(runs, transients):
        log_run(rec, run, transient=tr)
    viewer = rrn.Viewer(recording=rec, blueprint=blueprint_for(runs, title, transients), width=width, height=height)
    viewer.display()
    return viewer


# --- campaigns: figures of merit on an `epoch` timeline --------------------------------------
CAMPAIGN_SERIES = (  # (table column, entity name, unit label, divisor)
    # the ISS quasi-steady requirement, both criteria (|b| ≤ 1 µg and perp ≤ 0.2 µg), leads;
    # the magnitude-only share beside it ("perp", not the glyph: the viewer's font lacks it)
    ("vol_frac_iss", "compartment_iss_compliant", "compartment ISS-compliant, both criteria (share)", 1.0),
    ("vol_frac_le_1ug", "compartment_le_1ug", "compartment |b| ≤ 1 µg only (share)", 1.0),
    ("pt0_iss_compliant", "iss_compliant_at_P", "P ISS-compliant, both criteria (1 yes, 0 no)", 1.0),
    ("pt0_b_max_m_s2", "b_max_at_P_ug", "max|b| at P (µg)", 9.80665e-6),
    ("pt0_perp_max_m_s2", "perp_max_at_P_ug", "max perp part at P, limit 0.2 µg (µg)", 9.80665e-6),
    ("pt0_b_p95_m_s2", "b_p95_at_P_ug", "95th percentile |b| at P (µg)", 9.80665e-6),
    ("pt0_frac_le_1ug", "time_le_1ug_at_P", "time with |b| ≤ 1 µg at P (share)", 1.0),
    ("H_rate_Nms_day", "H_rate_Nms_day", "H accumulation (N·m·s/day)", 1.0),
    ("H_days_to_capacity", "H_days_to_capacity", "days to wheel capacity", 1.0),
    ("array_power_frac", "array_power_frac", "array power fraction", 1.0),
    ("shadow_frac", "shadow_frac", "time in shadow", 1.0),
    ("phi0_deg", "phi0_deg", "φ at the epoch (deg)", 1.0),
)
CAMPAIGN_MODE_COLORS = {"solar": [228, 26, 28], "orbital": [55, 126, 184]}


def write_campaign_recording(path, table, recording_id: str = "campaign") -> Path:
    """A campaign's figures of merit as time series on an ``epoch`` timeline (one value per run's
    date), both modes side by side in one view per quantity; atomic replace."""
    ok = table[table["status"] == "ok"]
    cols = [s for s in CAMPAIGN_SERIES if s[0] in ok.columns]
    views = [rrb.TimeSeriesView(name=label, origin=f"campaign/{name}", plot_legend=rrb.PlotLegend(visible=True))
             for _, name, label, _ in cols]
    bp = rrb.Blueprint(rrb.Grid(*views, name="figures of merit vs epoch"),
                       rrb.TimePanel(timeline="epoch", state="collapsed"), collapse_panels=True)
    with atomic_target(path) as tmp:
        with rr.RecordingStream(APP_ID, recording_id=recording_id) as rec:
            rec.save(str(tmp), default_blueprint=bp)
            for mode, g in ok.groupby("mode"):
                g = g.sort_values("epoch_utc")
                when = np.array([np.datetime64(e.rstrip("Z"), "ns") for e in g["epoch_utc"]])
                idx = [rr.TimeColumn("epoch", timestamp=when)]
                for col, name, label, scale in cols:
                    ent = f"campaign/{name}/{mode}"
                    rec.log(ent, rr.SeriesLines(names=[mode], colors=[CAMPAIGN_MODE_COLORS.get(mode, [0, 0, 0])]),
                            static=True)
                    rec.send_columns(ent, indexes=idx, columns=rr.Scalars.columns(
                        scalars=np.ascontiguousarray(g[col].to_numpy(np.float64) / scale)))
    return Path(path)

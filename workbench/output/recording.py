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
(angles, ω, b) and б/г (H, Ḣ) over the first revolution (а, б) and the rest of the run (в, г: the
paper's "following two days"; their tabs name the runs' own length) for the runs side by side; the
transient on its own; the 3D scenes and hodographs; the parameters.  Every time-series view of the
whole run and of the а–г windows has an explicit y range from its data after the transient
(``transient_s``) with a margin, widened to two to four numbered ticks, and one scale for the runs
of one mode (the same range, or the same extent where their levels lie apart), so orbits I and II
read on one scale and the start-up spike does not set it (a title says when the spike goes off
scale); the transient view keeps the viewer's automatic range.  Series whose spans differ by more
than ``SPLIT_RATIO`` get separate strips.  Files are written to a temporary name and renamed into
place, so an interrupted write leaves the previous recording intact.
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import json
import math
import os
import threading
from importlib import metadata
from pathlib import Path

import numpy as np
import pyarrow as pa


@contextlib.contextmanager
def _purging_allocator():
    """Rerun's Rust side allocates with its own mimalloc, which keeps freed pages for
    ``purge_delay`` (1 s) before handing them back: a recording's writes are one burst, so what
    it has freed stays resident on top of what it holds (a 30-day run's recording: +35 MB peak).
    mimalloc reads its options from the environment when the library loads; the variable is
    set for that import only (a viewer started later keeps mimalloc's default)."""
    key = "MIMALLOC_PURGE_DELAY"
    before = os.environ.get(key)
    if before is None:
        os.environ[key] = "0"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(key, None)


with _purging_allocator():
    import rerun as rr
import rerun.blueprint as rrb

from workbench.atomic import atomic_target
from workbench.output import style
from workbench.output.figures import finite_bounds, finite_span, group_by_scale, transient_s, unwrap_deg, window_length_text   # shared with the PNG figures (no Rerun there)

APP_ID = "microaccel_workbench"   # the prefix of every recording's application id (application_id)
UM_S2_PER_M_S2 = 1e6        # b and its hodograph are logged in µm/s²
G0_M_S2 = 9.80665           # standard gravity (CGPM 1901): 1 µg = 9.80665e-6 m/s²
UG_M_S2 = 9.80665e-6        # 1 µg in m/s² (the campaign table's figures of merit are divided by it)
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
KEY_IN_TITLE_MAX = 2   # more runs of one mode: their colours go to a key view, not the titles
GRID_CELL_PX = 450     # the whole-run grid: views this wide (four a row in the 1800-px window)
FULL_RANGE = rrb.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.infinite(),
                                                  end=rr.TimeRangeBoundary.infinite()))


def application_id(recording_id: str) -> str:
    """The application id of the recording ``recording_id``: one per kind of recording.  The viewer
    keeps one blueprint per application id, so recordings sharing one and opened together (``rerun
    recordings/*.rrd``) all showed the last file's layout, the others' views empty.  Letters,
    digits, ``_`` and ``-`` only (what Rerun accepts as an entry name; it renames others, with a
    warning)."""
    return f"{APP_ID}-" + "".join(c if (c.isascii() and c.isalnum()) or c in "_-" else "_" for c in recording_id)


def _variants(run) -> list[tuple[str, str]]:
    """What sets a run apart from the paper's run of its orbit and mode: (ASCII tag for the entity
    path, the same in words), in one fixed order."""
    p = run.params
    out = []
    if p.mode == "orbital" and tuple(p.orbital_signs) != (1, 1):
        s1, s2 = p.orbital_signs
        ox2 = f"Ox2 = {'' if s2 > 0 else '−'}OX2"
        out.append((f"x1_{'plus' if s1 > 0 else 'minus'}X3_x2_{'plus' if s2 > 0 else 'minus'}X2",
                    f"Ox1 = −OX3, {ox2}" if s1 < 0 else ox2))
    if p.xi_1_s is not None and p.xi != {"solar": 0.2, "orbital": 0.005}[p.mode]:
        out.append((f"xi_{p.xi:g}", f"ξ = {p.xi:g} 1/s"))
    if p.printed_law_8 and p.mode == "solar":
        out.append(("printed_law_8", "law (8) as printed"))
    off = [name for flag, name in ((p.gravity_gradient, "gravity"), (p.aero, "aero"), (p.control, "control"))
           if not flag]
    if off:
        out.append(("no_" + "_".join(off), "no " + ", no ".join(off)))
    if p.tabulated_density:   # the paper's GOST with constant indices carries no tag
        model = "NRLMSIS 2.1" if p.atmosphere == "nrlmsis2.1" else "GOST"
        out.append((f"{'msis' if p.atmosphere == 'nrlmsis2.1' else 'gost'}_{p.space_weather}",
                    model + (", observed" if p.space_weather == "observed" else "")))
    if getattr(p, "momentum", "none") != "none":
        out.append((f"momentum_{p.momentum}", f"momentum {p.momentum}"))
    return out


def run_prefix(run) -> str:
    """/orbit_<I|II>/<mode>[/<variant>]: the entity root of a run."""
    p = run.params
    return f"/orbit_{p.orbit_name}/{p.mode}" + "".join("/" + tag for tag, _ in _variants(run))


def variant_words(run) -> list[str]:
    """What sets a run apart from the paper's run of its orbit and mode, in words (the tags of
    ``run_prefix``, which stay ASCII for the entity paths)."""
    return [words for _, words in _variants(run)]


def run_title(run) -> str:
    """'orbit I, solar', then what sets the run apart in words ('orbit I, orbital, Ox2 = −OX2')."""
    p = run.params
    return ", ".join([f"orbit {p.orbit_name}", p.mode] + variant_words(run))


def run_colors(runs) -> list[tuple[int, int, int]]:
    """One colour per orbit (``style``): orbit I orange, orbit II cyan; further runs of an orbit
    in shades of its colour, in the order given."""
    orbits = [r.params.orbit_name for r in runs]
    return [style.orbit_color(o, k) for o, k in zip(orbits, style.shades_in_order(orbits))]


def run_color_words(runs) -> list[str]:
    orbits = [r.params.orbit_name for r in runs]
    return [style.orbit_color_word(o, k) for o, k in zip(orbits, style.shades_in_order(orbits))]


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


_unwrap_180 = unwrap_deg     # the PNG figures' rule (figures.unwrap_deg): no ±180° square waves


def _series_columns(run) -> list[str]:
    """The table's columns of the ``series`` entity, in its order."""
    return [DF_COLUMNS.get(s.key) or ("delta_prime_deg" if run.params.mode == "solar" else "delta_deg")
            for s in series_of(run.params.mode)]


SERIES_READ_ROWS = 32768    # rows read from the run at a time (a streamed run's row group)


def series_pieces(run, rows: int = SERIES_READ_ROWS):
    """(start, stop, rows start..stop of the ``series`` entity (k, 18) float64, b in µm/s²), in
    consecutive pieces of ``rows``: a long run's series is never whole in memory.  The angles
    are unwrapped over the whole run first (``unwrap_deg`` looks at all of it: a median)."""
    cols = _series_columns(run)
    n = len(run.t_s)
    angles = np.empty((n, 4))
    for k in range(4):                  # γ, δ′/δ, β, ϑ: no square waves from the ±180° wrap
        angles[:, k] = _unwrap_180(_run_column(run, cols[k]).astype(np.float64))
    for a in range(0, n, rows):
        b = min(a + rows, n)
        v = run.block(cols, a, b)       # a new array (a long run: from its file)
        v[:, :4] = angles[a:b]
        v[:, 7:11] *= UM_S2_PER_M_S2
        yield a, b, v


def entity_values(run) -> dict[str, np.ndarray]:
    """entity (under the prefix) -> (N, k) float64 in the logged units (b in µm/s²), filled a
    piece at a time (the table's columns are never read whole beside it)."""
    v = np.empty((len(run.t_s), len(series_of(run.params.mode))))
    for a, b, piece in series_pieces(run):
        v[a:b] = piece
    return {"series": v}


# Rows per Rerun chunk of a run's series, each flushed to the file before the next is made:
# send_columns hands a chunk to the SDK's sink thread through an unbounded channel, so chunks
# made faster than the file writer encodes them pile up in memory (a 30-day run's 264 000 rows:
# +80 MB without the flushes; with them +47 MB at 32 768 rows a chunk, +9 MB at 8 192).
SERIES_CHUNK_ROWS = 8192
# How long one chunk's flush may take (a chunk is ~1 MB; written in milliseconds).  Rerun's
# default wait is forever, and a file writer that has stopped (a full disk) never answers: the
# run's `--out` then hung instead of failing.  Past this the flush raises, and the CLI says so
# in one line (cli._writing; tests/test_robustness.py on a full tmpfs).
FLUSH_TIMEOUT_S = 20.0
# No chunk flush below this much free space on the recording's disk (see write_recording).
FLUSH_MIN_FREE_BYTES = 256 * 2**20


def _free_bytes(folder) -> int:
    try:
        st = os.statvfs(folder)
    except OSError:
        return 0
    return st.f_bavail * st.f_frsize


def _run_column(run, name):
    """One column of the run's table (a long, streamed run reads only it)."""
    return run.columns([name])[name].to_numpy()


B_COLUMNS = ["b1_m_s2", "b2_m_s2", "b3_m_s2"]


def _table_rows(run, names, rows) -> np.ndarray:
    """Rows ``rows`` (increasing indices) of the table's columns ``names``, (len(rows), k),
    read a piece at a time (a long run's whole columns are not read beside them)."""
    rows = np.asarray(rows, dtype=np.intp)
    parts = [np.empty((0, len(names)))]
    for a in range(0, len(run.t_s), SERIES_READ_ROWS):
        k = rows[(rows >= a) & (rows < a + SERIES_READ_ROWS)]
        if len(k):
            parts.append(run.block(names, a, a + SERIES_READ_ROWS)[k - a])
    return np.concatenate(parts)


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
    from workbench.study.simulate import XI_DEFAULT_1_S, attitude_atol, gost_f81_text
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
         else "observed (CelesTrak SW-All.csv; GOST: F10.7 at t − 1.7 d, Kp = KP_SUM/80 at t − 0.6 d; docs/model.md §12)"),
        ("GOST F81 against the column boundaries", gost_f81_text(p)),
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
def log_run(rec: rr.RecordingStream, run, prefix: str | None = None, transient: float | None = None,
            hodograph_half: float | None = None, release=None, flush=None) -> str:
    """Log one finished run under ``prefix`` (default ``run_prefix(run)``); returns the prefix.
    ``hodograph_half``: the half side of the hodograph's cube (µm/s²; default its own);
    ``release``: called after the series, ``flush``: after each chunk of it (``write_recording``)."""
    prefix = prefix or run_prefix(run)
    transient = transient_s(run) if transient is None else transient
    series = series_of(run.params.mode)
    path = f"{prefix}/series"
    rec.log(path, rr.SeriesLines(names=[f"{s.label}, {s.unit}" for s in series], colors=SERIES_COLORS),
            static=True)
    t_s, utc = run.t_s, run.utc
    for a, b, v in series_pieces(run):      # read a piece at a time, sent a chunk at a time
        for c in range(a, b, SERIES_CHUNK_ROWS):
            d = min(c + SERIES_CHUNK_ROWS, b)
            rec.send_columns(path, indexes=[_t_col(t_s[c:d]), rr.TimeColumn("utc", timestamp=utc[c:d])],
                             columns=rr.Scalars.columns(scalars=v[c - a:d - a]))
            if flush is not None:
                flush()                     # written before the next is made (SERIES_CHUNK_ROWS)
    if release is not None:
        release()
    slow = _every(run.t_s, SLOW_STEP_S)
    rec.log(f"{prefix}/phi", rr.SeriesLines(names=["φ, deg"], colors=[BRIGHT]), static=True)
    rec.send_columns(f"{prefix}/phi", indexes=[_t_col(run.t_s[slow])],
                     columns=rr.Scalars.columns(scalars=_run_column(run, "phi_deg")[slow]))
    k, drag = drag_values(run)
    rec.log(f"{prefix}/drag", rr.SeriesLines(names=[f"{q[1]}, {q[2]}" for q in RATIO_QUANTITIES],
                                             colors=[BRIGHT, RED, BLUE, GREEN]), static=True)
    rec.send_columns(f"{prefix}/drag", indexes=[_t_col(run.t_s[k])], columns=rr.Scalars.columns(scalars=drag))
    _log_phases(rec, run, prefix, transient)
    rec.log(f"{prefix}/parameters", rr.TextDocument(parameters_document(run, transient),
                                                    media_type=rr.MediaType.MARKDOWN), static=True)
    _log_scene(rec, run, prefix)
    _log_hodograph(rec, run, prefix, hodograph_half)
    return prefix


def _log_phases(rec, run, prefix, transient):
    """Two state lanes: transient/steady, and first revolution/the following days."""
    end = float(run.t_s[-1])
    epoch = run.utc[0]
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
    # the sampled rows only (a long run's whole dcm_OB is 19 MB a month)
    rec.send_columns(body, indexes=[t_col],
                     columns=rr.Transform3D.columns(quaternion=_quat_xyzw(run.array_rows("dcm_OB", k))))
    b_um = _table_rows(run, B_COLUMNS, k) * UM_S2_PER_M_S2
    P = np.asarray(run.params.points_B_m[0], float)
    # 1 µm/s² of b is drawn as 0.5 m of arrow at P
    rec.log(f"{body}/b_at_P", rr.Arrows3D.from_fields(origins=[P], colors=[[255, 140, 0]]), static=True)
    rec.log(f"{body}/P", rr.Points3D([P], radii=[0.12], colors=[[255, 140, 0]], labels=["P"]), static=True)
    rec.send_columns(f"{body}/b_at_P", indexes=[t_col],
                     columns=rr.Arrows3D.columns(vectors=b_um * 0.5).partition([1] * len(k)))
    ks = _every(run.t_s, SUN_STEP_S)
    s_O = np.einsum("nij,nj->ni", run.array_rows("dcm_OB", ks), run.array_rows("s_B", ks))   # Sun in the orbital frame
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


def _log_hodograph(rec, run, prefix, half=None):
    """The tip of b in body axes (µm/s²): the steady part as one static line, a box with
    numbered ticks around it, and the current tip (every SCENE_STEP_S)."""
    hod = f"{prefix}/hodograph"
    first, n = int(np.searchsorted(run.t_s, run.rev_s, "left")), len(run.t_s)   # t ≥ 2π/ω0 from here
    if n - first > 1:
        step = max(1, -(-(n - first) // TRAIL_POINTS))
        trail = _table_rows(run, B_COLUMNS, np.arange(first, n, step)) * UM_S2_PER_M_S2
        rec.log(f"{hod}/steady", rr.LineStrips3D([trail], radii=[rr.Radius.ui_points(1.0)],
                                                 colors=[[170, 170, 170]]), static=True)
    lo, hi = hodograph_box(run, half)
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
                     columns=rr.Points3D.columns(positions=_table_rows(run, B_COLUMNS, k) * UM_S2_PER_M_S2
                                                 ).partition([1] * len(k)))


# --- blueprint: the paper's figure layout ------------------------------------------------------
def _x_axis(span_s=None):
    """The whole run (None) or a window (start_s, end_s) on the t timeline."""
    if span_s is None:
        return FULL_RANGE
    return rrb.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.absolute(seconds=span_s[0]),
                                                end=rr.TimeRangeBoundary.absolute(seconds=span_s[1])))


EDGE = 0.02         # y ranges end this fraction of their extent beyond the outermost data, …
LABEL_ROOM = 0.06   # … and this fraction beyond a numbered tick near an end (its label, ~7 px of a
                    # ~100-px strip, would be cut in half by the view's edge)


COARSE_MAX = 2.0   # a short strip takes the next power of ten as its step only if that widens it ≤ 2×


def y_range(arrays, margin=MARGIN, max_ticks=None):
    """(lo, hi) covering every finite value of ``arrays`` plus ``margin`` of their extent each
    side, widened where needed so that it holds at least two multiples of the largest power of
    ten not above its extent (the viewer numbers its ticks at powers of ten only: a range of
    ±8 shows the single tick "0"), and ``EDGE`` beyond.  It never widens to a larger power of
    ten, so the range stays within 2.5× the data's extent (the blueprint tests ask ≤ 4.5×) —
    except for a short strip (``max_ticks``: more numbered ticks would sit too close to be
    labelled), which takes the next power of ten where that widens it at most ``COARSE_MAX``×."""
    bounds = finite_bounds(arrays)
    if bounds is None:
        return None
    lo, hi = bounds
    span = hi - lo
    if span <= 1e-9 * max(abs(lo), abs(hi)) or span == 0.0:      # a constant: a small band around it
        span = abs(hi) * 1e-3 if hi != 0 else 1.0     # exactly 0 (a flag, a share): ±0.5, not ±1e-9
        lo, hi = lo - span / 2, hi + span / 2
    pad = margin * (hi - lo)
    lo, hi = lo - pad, hi + pad
    t_lo, t_hi = _ticked(lo, hi)
    if max_ticks is not None and _multiples(t_lo, t_hi, tick_step(t_lo, t_hi)) > max_ticks:
        c_lo, c_hi = _ticked(lo, hi, 10 * tick_step(t_lo, t_hi))
        if c_hi - c_lo <= COARSE_MAX * (hi - lo):
            t_lo, t_hi = c_lo, c_hi
    d = tick_step(t_lo, t_hi)          # the numbered step (two multiples at least, by _ticked)
    ext = t_hi - t_lo
    lo, hi = t_lo - EDGE * ext, t_hi + EDGE * ext
    first, last = math.ceil(lo / d - 1e-9) * d, math.floor(hi / d + 1e-9) * d
    lo = min(lo, first - LABEL_ROOM * ext)
    hi = max(hi, last + LABEL_ROOM * ext)
    return lo, hi


def _multiples(lo, hi, d):
    return math.floor(hi / d + 1e-9) - math.ceil(lo / d - 1e-9) + 1


def tick_step(lo, hi):
    """The step of the numbered ticks in [lo, hi]: the largest power of ten not above its extent."""
    return 10.0 ** math.floor(math.log10(hi - lo) + 1e-12)


def _ticked(lo, hi, d=None):
    """[lo, hi] widened, on the side nearer a multiple, until it holds two multiples of
    d (default ``tick_step(lo, hi)``: it holds one at least, the extent being ≥ d)."""
    d = tick_step(lo, hi) if d is None else d
    while _multiples(lo, hi, d) < 2:
        below = lo - math.floor(lo / d - 1e-9) * d          # distance down to the next multiple
        above = math.ceil(hi / d + 1e-9) * d - hi
        if below <= above:
            lo -= below
        else:
            hi += above
    return lo, hi


def _groups(series, data, ratio=SPLIT_RATIO):
    """``series`` split into strips in which no series is flat beside the others (the rule of
    the PNG figures, ``figures.group_by_scale``)."""
    return [[series[k] for k in g] for g in group_by_scale([data[s.key] for s in series], ratio)]


def _fit(parts, cell_px):
    """A title from ``parts``: the first (the quantity) always, each further part only while the
    whole fits the cell (``style.title_chars``)."""
    budget = style.title_chars(cell_px)
    title = parts[0]
    for p in parts[1:]:
        if p and len(title + p) <= budget:
            title += p
    return title


class _Extremes:
    """Per column of values seen a piece at a time: the smallest and largest finite value and
    whether NaN, +inf or −inf occur — all that the layout asks of a window of a series (its
    range and span over the finite values, max|b|), without keeping the values."""

    def __init__(self, k):
        self.rows = 0
        self.lo, self.hi = np.full(k, np.inf), np.full(k, -np.inf)
        self.finite, self.nan, self.pinf, self.ninf = (np.zeros(k, bool) for _ in range(4))

    def add(self, v):
        self.rows += len(v)
        ok = np.isfinite(v)
        self.lo = np.minimum(self.lo, np.where(ok, v, np.inf).min(axis=0))
        self.hi = np.maximum(self.hi, np.where(ok, v, -np.inf).max(axis=0))
        self.finite |= ok.any(axis=0)
        self.nan |= np.isnan(v).any(axis=0)
        self.pinf |= (v == np.inf).any(axis=0)
        self.ninf |= (v == -np.inf).any(axis=0)

    def column(self, c) -> np.ndarray:
        """Column c's stand-in: [min, max] of its finite values, then one NaN, +inf, −inf for
        each that occurs (empty: no rows).  Its finite extremes, |·|'s max and emptiness are
        those of the column."""
        if self.rows == 0:
            return np.empty(0)
        parts = [self.lo[c], self.hi[c]] if self.finite[c] else []
        parts += [np.nan] * bool(self.nan[c]) + [np.inf] * bool(self.pinf[c]) + [-np.inf] * bool(self.ninf[c])
        return np.array(parts, dtype=np.float64)


def _window_extremes(run, windows, head_rows):
    """(the first ``head_rows`` rows of the run's series, {window: _Extremes of its rows}) for
    ``windows`` {name: slice of rows}, from the series read a piece at a time."""
    k = len(series_of(run.params.mode))
    ext = {w: _Extremes(k) for w in windows}
    head = [np.empty((0, k))]
    for a, b, v in series_pieces(run):
        if a < head_rows:
            head.append(v[:min(b, head_rows) - a].copy())
        for w, rows in windows.items():
            lo, hi = max(rows.start, a), min(rows.stop, b)
            if lo < hi:
                ext[w].add(v[lo - a:hi - a])
    return np.concatenate(head), ext


class _Layout:
    """The runs, what the views ask of their series (each window's extremes), their transients,
    colours, and the ranges shared per mode."""

    def __init__(self, runs, transients, width_px=style.WINDOW_PX):
        self.runs = list(runs)
        self.width = width_px
        self.prefixes = [run_prefix(r) for r in self.runs]
        self.titles = [run_title(r) for r in self.runs]
        self.colors = [list(c) for c in run_colors(self.runs)]
        self.words = run_color_words(self.runs)
        self.transients = list(transients)
        # one hodograph box size per mode (the same scale for the orbits); the boxes before the
        # values, so that reading b does not come on top of them
        self.hod_half = {}
        for r in self.runs:
            lo, hi = hodograph_box(r)
            self.hod_half[r.params.mode] = max(self.hod_half.get(r.params.mode, 0.0), float((hi - lo).max()) / 2)
        self.hod_boxes = [hodograph_box(r, self.hod_half[r.params.mode]) for r in self.runs]
        # what the views ask of the series, read a piece at a time (a 30-day run's series is
        # 38 MB): each window's extremes per series, and the rows before the transient ended
        self.heads, self.extremes = [], []
        for i, r in enumerate(self.runs):
            windows = {w: self.window_rows(i, w) for w in WINDOW_TEXT}
            head, ext = _window_extremes(r, windows, int(np.searchsorted(r.t_s, self.transients[i], "left")))
            self.heads.append(head)
            self.extremes.append(ext)
        self.rev = min(r.rev_s for r in self.runs)
        self.end = max(float(r.t_s[-1]) for r in self.runs)
        self.mixed_modes = len({r.params.mode for r in self.runs}) > 1
        self.grid_cols = max(2, min(4, int(width_px // GRID_CELL_PX)))   # 2 in the 1100-px notebook viewer
        self._cache: dict = {}

    def tab_name(self, i):
        """A short name of run i for a tab: 'I: GOST, observed', 'II solar: ξ = 0.05 1/s'."""
        p = self.runs[i].params
        head = p.orbit_name + (f" {p.mode}" if self.mixed_modes else "")
        return f"{head}: {', '.join(variant_words(self.runs[i])) or 'the paper'}"

    def window_mask(self, i, window):
        t, tr, rev = self.runs[i].t_s, self.transients[i], self.runs[i].rev_s
        if window == "whole":
            return t >= tr
        if window == "first":
            return (t >= tr) & (t < rev)
        if window == "after":
            return t >= rev
        raise ValueError(window)

    def window_rows(self, i, window) -> slice:
        """``window_mask`` as a slice (t is increasing): the rows as a view, not a copy."""
        t, tr, rev = self.runs[i].t_s, self.transients[i], self.runs[i].rev_s
        lo = {"whole": tr, "first": tr, "after": rev}[window]
        hi = len(t) if window != "first" else int(np.searchsorted(t, rev, "left"))
        return slice(int(np.searchsorted(t, lo, "left")), max(hi, int(np.searchsorted(t, lo, "left"))))

    def same_mode(self, i):
        return [j for j, r in enumerate(self.runs) if r.params.mode == self.runs[i].params.mode]

    def data(self, i, window, runs=None):
        """key -> the values after the transient within ``window``, for run i or pooled over
        ``runs``, as their stand-in (``_Extremes.column``: what ranges, spans and max|b| see)."""
        runs = tuple(runs if runs is not None else [i])
        if (runs, window) not in self._cache:
            out: dict[str, list] = {}
            for j in runs:
                ext = self.extremes[j][window]
                for s in series_of(self.runs[j].params.mode):
                    out.setdefault(s.key, []).append(ext.column(s.index))
            self._cache[(runs, window)] = {k: x[0] if len(x) == 1 else np.concatenate(x) for k, x in out.items()}
        return self._cache[(runs, window)]

    def spike(self, i, window, strip, rng):
        """The value furthest outside the strip's range ``rng`` before the transient ended (None
        if every value before it lies inside; angles are unwrapped, so no ±180° wrap counts)."""
        run, tr = self.runs[i], self.transients[i]
        m = run.t_s < tr
        if window == "after" or not m.any() or rng is None:
            return None
        v = np.concatenate([self.heads[i][:, s.index] for s in strip])    # the rows where m
        v = v[np.isfinite(v)]
        out = np.maximum(v - rng[1], rng[0] - v)
        return float(v[np.argmax(out)]) if len(v) and out.max() > 0 else None


PANEL_QUANTITIES = {"ав": ("gamma", "delta", "beta", "theta", "omega", "b"), "бг": ("H", "Hdot")}
WINDOW_TEXT = {"whole": "whole run", "first": "first revolution", "after": "the rest of the run"}
ANGLES = ("gamma", "delta", "beta", "theta")


def _quantity(series, q):
    """The series of quantity ``q`` (an angle key, or a vector with its magnitude)."""
    keys = {q} if q in ANGLES else {f"{q}{i}" for i in (1, 2, 3)} | {f"{q}_norm"}
    return [s for s in series if s.key in keys]


def _only(series, keys, color=None, name=None):
    """SeriesLines override showing only the series ``keys`` (hidden ones get a blank name)."""
    vis = [s.key in keys for s in series]
    names = [(name or s.label) if v else "" for s, v in zip(series, vis)]
    kw = {} if color is None else {"colors": [color] * len(series)}
    return rr.SeriesLines(visible_series=vis, names=names, **kw)


def _shared_range(lay, i, strip, window, max_ticks=None):
    """Run i's y range for ``strip``: the range of the runs of its mode pooled, or, where their
    levels lie apart by more than LEVEL_RATIO times their variation (γ of orbit I at −154°, of
    orbit II at −94°), the same extent (one scale) about run i's own data."""
    members = lay.same_mode(i)
    own = {j: [lay.data(j, window)[s.key] for s in strip] for j in members}   # stand-ins, no copies
    own = {j: v for j, v in own.items() if finite_bounds(v) is not None}
    if i not in own:
        return None
    pooled = [a for v in own.values() for a in v]
    if finite_span(pooled) <= LEVEL_RATIO * max(finite_span(v) for v in own.values()):
        return y_range(pooled, max_ticks=max_ticks)
    ranges = {j: y_range(v, max_ticks=max_ticks) for j, v in own.items()}
    extent = max(hi - lo for lo, hi in ranges.values())
    lo, hi = ranges[i]
    c = (lo + hi) / 2
    return c - extent / 2, c + extent / 2


def _strip_view(lay, i, strip, window, cell_px):
    """One time-series view of run i: the series of ``strip`` with the mode's shared range.  The
    title leads with the quantity; the run is named at the column's head, the window in the tab."""
    run = lay.runs[i]
    all_series = series_of(run.params.mode)
    rng = _shared_range(lay, i, strip, window, max_ticks=3 if len(strip) == 1 else None)
    unit = strip[0].unit
    keys = {s.key for s in strip}
    vector = len(strip) > 1 and strip[0].key[-1] in "123"
    names = (strip[0].label[:-1] + ", |" + strip[0].label[:-1] + "|" if vector and any(k.endswith("_norm") for k in keys)
             else strip[0].label[:-1] if vector and len(strip) == 3 else ", ".join(s.label for s in strip))
    parts = [f"{names} ({unit})"]
    peak = lay.spike(i, window, strip, rng)
    if peak is not None:
        parts.append(f"; start-up {peak:.4g} off scale")
    own = lay.data(i, window)            # this run's own data (the range is shared, the max is not)
    if "b_norm" in keys and len(own["b_norm"]):
        bmax = float(np.abs(own["b_norm"]).max())
        parts.append(f"; max|b| {bmax:.3g} µm/s² ({bmax / G0_M_S2:.3g} µg)")
    entity = f"{lay.prefixes[i]}/series"
    overrides = {entity: _only(all_series, keys)}
    legend = rrb.PlotLegend(corner="RightTop", visible=len(strip) > 1)
    span = (0.0, run.rev_s) if window == "first" else (run.rev_s, float(run.t_s[-1]))
    # room on the right for the legend, so that it hides no data (every strip, to keep them aligned)
    span = (span[0], span[1] + LEGEND_ROOM * (span[1] - span[0]))
    return rrb.TimeSeriesView(
        name=_fit(parts, cell_px), origin=entity, contents=["+ $origin"], overrides=overrides,
        axis_x=_x_axis(None if window == "whole" else span),
        axis_y=None if rng is None else rrb.ScalarAxis(range=rng, zoom_lock=False), plot_legend=legend)


def _phases_view(lay, i, span=None, cell_px=style.WINDOW_PX):
    """The head of a run's column: the run's name and its phases."""
    parts = [lay.titles[i], f" — transient {lay.transients[i]:.0f} s", f", revolution {lay.runs[i].rev_s:.0f} s"]
    return rrb.StateTimelineView(name=_fit(parts, cell_px), origin=f"{lay.prefixes[i]}/phases",
                                 time_view=_x_axis(span))


def _column(lay, i, panel, window, cell_px):
    series = series_of(lay.runs[i].params.mode)
    pooled = lay.data(i, window, lay.same_mode(i))
    span = (0.0, lay.runs[i].rev_s) if window == "first" else (lay.runs[i].rev_s, float(lay.runs[i].t_s[-1]))
    views, shares = [_phases_view(lay, i, (span[0], span[1] + LEGEND_ROOM * (span[1] - span[0])), cell_px)], [0.9]
    cols = 2 if cell_px >= 800 else 1
    angles = [_strip_view(lay, i, _quantity(series, q), window, cell_px / cols)
              for q in PANEL_QUANTITIES[panel] if q in ANGLES]
    if angles:                         # one strip per angle, two by two where the column is wide
        views.append(rrb.Grid(*angles, grid_columns=cols))
        shares.append(2.0 if cols == 2 else 3.2)
    for q in PANEL_QUANTITIES[panel]:
        if q in ANGLES:
            continue
        for strip in _groups(_quantity(series, q), pooled):
            views.append(_strip_view(lay, i, strip, window, cell_px))
            shares.append(1.0 if len(strip) == 1 else 1.3)
    return rrb.Vertical(*views, row_shares=shares, name=lay.titles[i])


def transient_window_s(run, transient):
    """The transient view's window: four times the transient, at least a minute, at most a revolution."""
    return 0.0, min(run.rev_s, float(run.t_s[-1]), max(60.0, 4.0 * transient))


def _transient_column(lay, i, cell_px):
    run, tr = lay.runs[i], lay.transients[i]
    span = transient_window_s(run, tr)
    p = f"{lay.prefixes[i]}/series"
    series = series_of(run.params.mode)
    length = f"{span[1]:.0f} s" if span[1] < 180 else f"{span[1] / 60:.0f} min"
    views = [rrb.StateTimelineView(name=_fit([lay.titles[i], f" — transient {tr:.0f} s", f"; first {length}"],
                                             cell_px), origin=f"{lay.prefixes[i]}/phases", time_view=_x_axis(span))]
    cols = 2 if cell_px >= 800 else 1
    # the angles each on its own automatic axis (−150° beside 0.01°), then b, ω, Ḣ (the torque that spikes)
    angles = [rrb.TimeSeriesView(name=f"{s.label} ({s.unit})", origin=p, contents=["+ $origin"],
                                 overrides={p: _only(series, {s.key})}, axis_x=_x_axis(span),
                                 plot_legend=rrb.PlotLegend(visible=False))
              for s in series if s.key in ANGLES]
    views.append(rrb.Grid(*angles, grid_columns=cols))
    for keys, label, unit in ((("b1", "b2", "b3", "b_norm"), "b, |b|", "µm/s²"),
                              (("omega1", "omega2", "omega3"), "ω", "deg/s"),
                              (("Hdot1", "Hdot2", "Hdot3", "Hdot_norm"), "Ḣ, |Ḣ|", "N·m")):
        views.append(rrb.TimeSeriesView(name=f"{label} ({unit})", origin=p,
                                        contents=["+ $origin"], overrides={p: _only(series, set(keys))},
                                        axis_x=_x_axis(span),
                                        plot_legend=rrb.PlotLegend(corner="RightTop", visible=True)))
    return rrb.Vertical(*views, row_shares=[0.45, 2.0 if cols == 2 else 3.2, 1, 1, 1], name=lay.titles[i])


TRANSIENT_KEYS = ("gamma", "delta", "beta", "theta", "b_norm", "omega1", "omega2", "omega3", "Hdot_norm")


def _transient_overlay(lay, members):
    """More runs than fit side by side: each quantity of the transient on one axis, every run of
    the mode in its colour (automatic ranges), over the longest of their transient windows."""
    mode = lay.runs[members[0]].params.mode
    series = {s.key: s for s in series_of(mode)}
    end = max(transient_window_s(lay.runs[j], lay.transients[j])[1] for j in members)
    span = (0.0, end)
    length = f"{end:.0f} s" if end < 180 else f"{end / 60:.0f} min"
    cell = lay.width / 3
    views = []
    for k in TRANSIENT_KEYS:
        s = series[k]
        ov = {f"{lay.prefixes[j]}/series": _only(list(series.values()), {k}, lay.colors[j], lay.titles[j])
              for j in members}
        views.append(rrb.TimeSeriesView(
            name=_fit([f"{s.label} ({s.unit})", f" — first {length}", "; colours: see the key"], cell), origin="/",
            contents=[f"+ {lay.prefixes[j]}/series" for j in members], overrides=ov, axis_x=_x_axis(span),
            plot_legend=rrb.PlotLegend(visible=False)))
    key = rrb.TextDocumentView(name="colour key", origin=key_entity(mode))
    name = "transient" if not lay.mixed_modes else f"transient, {mode}"
    return rrb.Horizontal(rrb.Grid(*views, grid_columns=3), key, column_shares=[4, 1], name=name)


def _key_text(lay, members):
    return "  \n".join(f"**{lay.words[j]}**: {lay.titles[j]} (transient {lay.transients[j]:.0f} s)" for j in members)


def _colour_names(lay, members, budget):
    """'orbit I orange, orbit II cyan' if that fits ``budget`` characters, else None."""
    if len(members) > KEY_IN_TITLE_MAX:
        return None
    text = ", ".join(f"{_short_title(lay.titles[j], lay.runs[j].params.mode)} {lay.words[j]}" for j in members)
    return text if len(text) <= budget else None


def _comparison(lay, members, title=""):
    """Every quantity of the runs ``members`` (one mode) overlaid on one axis, one colour per orbit;
    the quantity leads each title, the runs' colours follow it where they fit, else a key view."""
    mode = lay.runs[members[0]].params.mode
    series = series_of(mode)
    pooled = lay.data(members[0], "whole", members)
    cell = lay.width / lay.grid_cols
    longest = max(len(f"{s.label} ({s.unit}) — ") for s in series)
    names = _colour_names(lay, members, style.title_chars(cell) - longest)
    suffix = f" — {names}" if names else " — colours: see the key"
    phase_title = _fit([title or f"{mode} orientation", ": phases"] + (
        [f", transient {', '.join(f'{lay.transients[j]:.0f}' for j in members)} s"] if names else []), cell)
    views = [rrb.StateTimelineView(name=phase_title, origin="/",
                                   contents=[f"+ {lay.prefixes[j]}/phases/**" for j in members], time_view=FULL_RANGE)]
    if not names:
        views.append(rrb.TextDocumentView(name="colour key", origin=key_entity(mode)))
    # a legend here would list every hidden series of the runs' entities and cover the data
    legend = rrb.PlotLegend(visible=False)
    for s in series:
        rng = y_range([pooled[s.key]])
        ov = {f"{lay.prefixes[j]}/series": _only(series, {s.key}, lay.colors[j], lay.titles[j]) for j in members}
        views.append(rrb.TimeSeriesView(
            name=f"{s.label} ({s.unit}){suffix}", origin="/",
            contents=[f"+ {lay.prefixes[j]}/series" for j in members], overrides=ov, axis_x=FULL_RANGE,
            axis_y=None if rng is None else rrb.ScalarAxis(range=rng, zoom_lock=False),
            plot_legend=legend))
    phi = [_run_column(lay.runs[j], "phi_deg")[lay.window_rows(j, "whole")] for j in members]   # not the whole table
    views.append(rrb.TimeSeriesView(
        name=f"φ, Sun to orbit plane (deg){suffix}" if len(f"φ, Sun to orbit plane (deg){suffix}")
        <= style.title_chars(cell) else f"φ (deg){suffix}", origin="/",
        contents=[f"+ {lay.prefixes[j]}/phi" for j in members], axis_x=FULL_RANGE,
        axis_y=rrb.ScalarAxis(range=y_range(phi)), plot_legend=legend,
        overrides={f"{lay.prefixes[j]}/phi": rr.SeriesLines(colors=[lay.colors[j]], names=[lay.titles[j]])
                   for j in members}))
    return rrb.Grid(*views, grid_columns=lay.grid_cols, name=f"whole run, {mode}")


def variant_groups(runs) -> list[tuple[int, list[int]]]:
    """(base, others): runs of one orbit and mode in one recording where the base is the paper's
    run (no variant) and the others differ from it in the atmosphere only."""
    out = []
    for i, r in enumerate(runs):
        if run_prefix(r) != f"/orbit_{r.params.orbit_name}/{r.params.mode}":
            continue
        others = [j for j, q in enumerate(runs) if j != i and q.params.orbit_name == r.params.orbit_name
                  and q.params.mode == r.params.mode and q.params.tabulated_density
                  and q.params.replace(atmosphere=r.params.atmosphere, space_weather=r.params.space_weather)
                  == r.params]
        if others:
            out.append((i, others))
    return out


RATIO_QUANTITIES = (("rho", "ρ along the orbit", "ng/m³"), ("drag", "drag part of b, |c ρ |v| v|", "µm/s²"),
                    ("b_norm", "|b| at P", "µm/s²"), ("H_norm", "|H|", "N·m·s"))
NG_M3_PER_KG_M3 = 1e12      # ρ is logged in ng/m³ (1e-12 kg/m³): 1–10 at the ISS's height


def drag_values(run):
    """(indices of the slow grid, (n, 4): ρ (ng/m³), |b_drag| (µm/s²), |b| at P (µm/s²), |H| (N·m·s))."""
    k = _every(run.t_s, SLOW_STEP_S)
    rho = _run_column(run, "rho_kg_m3")[k] * NG_M3_PER_KG_M3
    drag = np.linalg.norm(run.array_rows("b_drag", k), axis=1) * UM_S2_PER_M_S2
    return k, np.column_stack([rho, drag, _run_column(run, "b_norm_m_s2")[k] * UM_S2_PER_M_S2,
                               _run_column(run, "H_norm_Nms")[k]])


def ratio_values(run, base):
    """(times s, (n, 4) ratios variant ÷ paper of ``drag_values``) after the first revolution
    (|H| starts at 0: its ratio means something once the wheels have taken up momentum)."""
    k, v = drag_values(run)
    kb, vb = drag_values(base)
    t = run.t_s[k]
    keep = t >= run.rev_s
    ref = np.column_stack([np.interp(t[keep], base.t_s[kb], vb[:, c]) for c in range(4)])
    return t[keep], v[keep] / ref


def _variant_tabs(lay, groups):
    """The atmosphere variants overlaid, one axis per quantity, and their ratios to the paper's run."""
    members = sorted({i for b, o in groups for i in [b, *o]})
    cell = lay.width * 4 / 5 / 2                 # a 2-column grid in 4/5 of the width, the key beside
    over, ratio = [], []
    for c, (key, label, unit) in enumerate(RATIO_QUANTITIES):
        vals = [drag_values(lay.runs[j])[1][:, c][lay.runs[j].t_s[_every(lay.runs[j].t_s, SLOW_STEP_S)]
                                                    >= lay.transients[j]] for j in members]
        ov = {f"{lay.prefixes[j]}/drag": rr.SeriesLines(
            visible_series=[n == c for n in range(4)], names=[lay.titles[j] if n == c else "" for n in range(4)],
            colors=[lay.colors[j]] * 4) for j in members}
        over.append(rrb.TimeSeriesView(
            name=_fit([f"{label} ({unit})", " — every run; colours: see the key"], cell), origin="/",
            contents=[f"+ {lay.prefixes[j]}/drag" for j in members], overrides=ov, axis_x=FULL_RANGE,
            axis_y=rrb.ScalarAxis(range=y_range(vals), zoom_lock=False), plot_legend=rrb.PlotLegend(visible=False)))
        others = [j for _, o in groups for j in o]
        rv = [ratio_values(lay.runs[j], lay.runs[b])[1][:, c] for b, o in groups for j in o]
        ovr = {f"{lay.prefixes[j]}/ratio": rr.SeriesLines(
            visible_series=[n == c for n in range(4)], names=[lay.titles[j] if n == c else "" for n in range(4)],
            colors=[lay.colors[j]] * 4) for j in others}
        ratio.append(rrb.TimeSeriesView(
            name=_fit([f"{label.split(',')[0]}: variant ÷ paper", " — after the first revolution"], cell),
            origin="/", contents=[f"+ {lay.prefixes[j]}/ratio" for j in others], overrides=ovr, axis_x=FULL_RANGE,
            axis_y=rrb.ScalarAxis(range=y_range(rv + [np.array([1.0])]), zoom_lock=False),
            plot_legend=rrb.PlotLegend(visible=False)))
    modes = list(dict.fromkeys(lay.runs[j].params.mode for j in members))
    def key():     # a view sits in one place only: each tab gets its own key view
        return [rrb.TextDocumentView(name="colour key", origin=key_entity(m)) for m in modes]
    return [rrb.Horizontal(rrb.Grid(*over, grid_columns=2), *key(), column_shares=[4, 1], name="atmosphere: variants"),
            rrb.Horizontal(rrb.Grid(*ratio, grid_columns=2), *key(), column_shares=[4, 1], name="variant ÷ paper")]


def hodograph_box(run, half=None):
    """(lower, upper) corners (µm/s²) of the cube drawn around the steady hodograph of b; ``half``:
    the cube's half side (default: 0.55 × the hodograph's largest extent; a recording gives the
    runs of one mode one size, so that the orbits compare on one scale)."""
    n = len(run.t_s)
    first = int(np.searchsorted(run.t_s, run.rev_s, "left"))   # t ≥ 2π/ω0 from here
    first = 0 if first >= n else first                          # no steady part: the whole run
    lo = hi = None
    for a in range(first, n, SERIES_READ_ROWS):                 # a piece at a time
        b = run.block(B_COLUMNS, a, a + SERIES_READ_ROWS) * UM_S2_PER_M_S2
        lo = b.min(axis=0) if lo is None else np.minimum(lo, b.min(axis=0))
        hi = b.max(axis=0) if hi is None else np.maximum(hi, b.max(axis=0))
    if half is None:   # a cube (true proportions; ticks on all three edges spread alike) around the steady tip
        half = 0.55 * max(float((hi - lo).max()), 1e-6)
    c = (lo + hi) / 2
    return c - half, c + half


def _hodograph_view(lay, i, cell_px):
    lo, hi = lay.hod_boxes[i]
    c = (lo + hi) / 2
    size = float((hi - lo).max())
    eye = rrb.EyeControls3D(kind="Orbital", look_target=c.tolist(),
                            position=(c + np.array([1.1, -1.6, 1.0]) * size).tolist(), eye_up=[0, 0, 1])
    return rrb.Spatial3DView(
        name=_fit(["hodograph of b (µm/s²)", f"; cube side {size:.2g}", ", body axes", "; orange: b now"], cell_px),
        origin=f"{lay.prefixes[i]}/hodograph", eye_controls=eye, line_grid=rrb.LineGrid3D(visible=False))


def _per_run_grid(items, cell_cols):
    return rrb.Grid(*items, grid_columns=cell_cols) if len(items) > 3 else None


def blueprint_for(runs, title="", transients=None, width_px=style.WINDOW_PX) -> rrb.Blueprint:
    """The runs of one mode overlaid over the whole run (one colour per orbit), the atmosphere
    variants and their ratios (where the runs hold some), the paper's panels а–г per run, the
    transient, the 3D scenes and hodographs, and the parameters.  ``width_px``: the window the
    titles must fit (the notebook viewer is narrower than the native one)."""
    transients = [transient_s(r) for r in runs] if transients is None else transients
    lay = _Layout(runs, transients, width_px)
    n = range(len(lay.runs))
    tabs, done = [], []
    groups = variant_groups(lay.runs)
    if groups:
        tabs += _variant_tabs(lay, groups)
    for i in n:                              # the whole run: runs of one mode overlaid
        members = lay.same_mode(i)
        if members not in done:
            done.append(members)
            tabs.append(_comparison(lay, members, title))
    if len(lay.runs) <= 3:                   # the runs side by side, one tab per window
        cell = lay.width / len(lay.runs)

        def tab(panel, window, name):
            return rrb.Horizontal(*[_column(lay, i, panel, window, cell) for i in n], name=name)
        after = window_length_text(float(r.t_s[-1]) - r.rev_s for r in lay.runs)   # what window_rows("after") holds
        tabs += [tab("ав", "first", "а: first revolution"), tab("бг", "first", "б: first revolution"),
                 tab("ав", "after", f"в: next {after}"), tab("бг", "after", f"г: next {after}")]
        tabs.append(rrb.Horizontal(*[_transient_column(lay, i, cell) for i in n], name="transient"))
    else:                                    # too many for side by side: a tab per run, а б в г across
        cell = lay.width / 4
        for i in n:
            tabs.append(rrb.Horizontal(_column(lay, i, "ав", "first", cell), _column(lay, i, "бг", "first", cell),
                                       _column(lay, i, "ав", "after", cell), _column(lay, i, "бг", "after", cell),
                                       name=lay.tab_name(i)))
        done = []
        for i in n:                          # the transient: the runs of one mode overlaid
            members = lay.same_mode(i)
            if members not in done:
                done.append(members)
                tabs.append(_transient_overlay(lay, members))
    cols = min(len(lay.runs), 3)
    cell = lay.width / cols
    scenes = [rrb.Vertical(rrb.Spatial3DView(name=_fit([lay.titles[i], ": attitude in the orbital frame",
                                                        " (b at P: 0.5 m per µm/s²)"], cell),
                                             origin=f"{lay.prefixes[i]}/scene", line_grid=rrb.LineGrid3D(visible=False)),
                           _hodograph_view(lay, i, cell), name=lay.titles[i]) for i in n]
    tabs.append(rrb.Grid(*scenes, grid_columns=cols, name="3D, hodograph"))
    tabs.append(rrb.Grid(*[rrb.TextDocumentView(name=_fit([lay.titles[i], ": parameters"], cell),
                                                origin=f"{lay.prefixes[i]}/parameters") for i in n],
                         grid_columns=cols, name="parameters"))
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(timeline="t", state="collapsed"), collapse_panels=True)


def _short_title(title: str, mode: str) -> str:
    """A run's title without its mode (the runs a comparison or key lists share it)."""
    return title.replace(f", {mode}", "", 1)


def key_entity(mode: str) -> str:
    return f"key/{mode}"


def colour_key(runs, mode: str, transients=None) -> str:
    """Markdown: the colour of each run of ``mode`` in the overlaid views (one colour per orbit,
    shades for further runs of an orbit), one run a line."""
    runs = list(runs)
    words = run_color_words(runs)
    lines = [f"**{w}** {_short_title(run_title(r), mode)}"
             + ("" if transients is None else f" (transient {transients[k]:.0f} s)")
             for k, (r, w) in enumerate(zip(runs, words)) if r.params.mode == mode]
    return f"{mode} orientation:  \n" + "  \n".join(lines)


def log_keys(rec, runs, transients=None):
    """The colour key of each mode (``key/<mode>``), read by the key views."""
    runs = list(runs)
    for mode in dict.fromkeys(r.params.mode for r in runs):
        rec.log(key_entity(mode), rr.TextDocument(colour_key(runs, mode, transients),
                                                  media_type=rr.MediaType.MARKDOWN), static=True)


def log_runs(rec, runs, transients, release=None, flush=None):
    """Every run (``log_run``, hodograph cubes one size per mode), the atmosphere variants' ratios
    to the paper's run, and the colour keys."""
    runs = list(runs)
    half = {}
    for r in runs:
        lo, hi = hodograph_box(r)
        half[r.params.mode] = max(half.get(r.params.mode, 0.0), float((hi - lo).max()) / 2)
    for run, tr in zip(runs, transients):
        log_run(rec, run, transient=tr, hodograph_half=half[run.params.mode], release=release, flush=flush)
    for b, others in variant_groups(runs):
        for j in others:
            t, v = ratio_values(runs[j], runs[b])
            path = f"{run_prefix(runs[j])}/ratio"
            rec.log(path, rr.SeriesLines(names=[f"{q[1]} ÷ paper" for q in RATIO_QUANTITIES],
                                         colors=[list(run_colors(runs)[j])] * 4), static=True)
            rec.send_columns(path, indexes=[_t_col(t)], columns=rr.Scalars.columns(scalars=v))
    log_keys(rec, runs, transients)


def write_recording(path, runs, recording_id: str, *, title: str = "", release=None) -> Path:
    """Write runs side by side into one .rrd with the blueprint embedded; atomic replace.
    ``release``: called between the phases (the blueprint, each run's series, the rest) to hand
    freed memory back to the system (the CLI's ``release_freed_memory``)."""
    runs = list(runs)
    transients = [transient_s(r) for r in runs]
    release = release or (lambda: None)
    with atomic_target(path) as tmp:
        blueprint = blueprint_for(runs, title, transients)
        release()
        rec = rr.RecordingStream(application_id(recording_id), recording_id=recording_id)
        rec.save(str(tmp), default_blueprint=blueprint)
        folder = Path(tmp).parent

        def flush(always=False):
            # A write that fails while a flush waits (a full disk) leaves Rerun 0.41's file writer
            # answering neither that flush nor the stream's closing, where without the flush the
            # failure surfaces at the end as an error: no chunk flush once the disk is nearly full.
            if not always and _free_bytes(folder) <= FLUSH_MIN_FREE_BYTES:
                return
            try:
                rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
            except Exception as exc:   # noqa: BLE001 — whatever Rerun raises: its writer stopped
                # Not rerun's context manager: its exit flushes with no time limit; closing the
                # stream waits for a stopped writer too, so it is closed on a daemon thread that
                # holds it (the process may end meanwhile); atomic_target removes the temporary.
                threading.Thread(target=rec.disconnect, daemon=True, name="rerun-close").start()
                raise RuntimeError(f"Rerun's file writer stopped ({exc})") from None
        log_runs(rec, runs, transients, release=release, flush=flush)
        flush(always=True)
        with rec:   # its exit: the flush (nothing left) and the file sink's finalisation
            pass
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


def blueprint_views(path, window_px=style.WINDOW_PX) -> list[dict]:
    """The views of a recording's embedded blueprint, as stored: class, display name, origin,
    contents, whether a time-series view shows the whole run (``full_range``), its x window
    (``x_range_s``, None for the whole run), its y range (``y_range``, None for automatic), the
    visible series and their colours per entity set by overrides (``visible``: entity -> [bool];
    ``colors``: entity -> [(r, g, b)]), the name of the
    top-level tab it sits in (``tab``, and its place ``tab_index``; the views come in tab order)
    and the width of its cell in a ``window_px`` window
    (``width_px``, from the containers' kinds, shares and grid columns)."""
    comps = _blueprint_components(path)
    place = _places(comps, window_px)
    views = []
    for entity, d in comps.items():
        if "ViewBlueprint:class_identifier" not in d:
            continue
        axis = comps.get(f"{entity}/TimeAxis", {})
        scalar = comps.get(f"{entity}/ScalarAxis", {})
        y = scalar.get("ScalarAxis:range")
        x = _time_range_s((axis.get("TimeAxis:view_range") or [None])[0])
        contents = comps.get(f"{entity}/ViewContents", {}).get("ViewContents:query") or []
        visible, colors = {}, {}
        marker = f"{entity}/ViewContents/overrides"
        for e, dd in comps.items():
            if e.startswith(marker) and "SeriesLines:visible_series" in dd:
                target = e[len(marker):].split("/visualizers")[0] or "/"
                visible[target] = list(dd["SeriesLines:visible_series"])
            if e.startswith(marker) and "SeriesLines:colors" in dd:
                target = e[len(marker):].split("/visualizers")[0] or "/"
                colors[target] = [((int(c) >> 24) & 255, (int(c) >> 16) & 255, (int(c) >> 8) & 255)
                                  for c in dd["SeriesLines:colors"]]
        views.append({"class": d["ViewBlueprint:class_identifier"][0],
                      "name": (d.get("ViewBlueprint:display_name") or [""])[0],
                      "origin": (d.get("ViewBlueprint:space_origin") or [""])[0],
                      "contents": list(contents),
                      "full_range": x is not None and x == (None, None),
                      "x_range_s": None if x in (None, (None, None)) else x,
                      "y_range": None if y is None else _as_pair(y),
                      "visible": visible,
                      "colors": colors,
                      "tab": place.get(entity.strip("/"), (None,) * 4)[0],
                      "tab_index": place.get(entity.strip("/"), (None,) * 4)[2],
                      "width_px": place.get(entity.strip("/"), (None,) * 4)[1],
                      "_key": entity.strip("/")})
    order = {k: v[3] for k, v in place.items()}
    return sorted(views, key=lambda v: order.get(v.pop("_key"), 1 << 30))


def _blueprint_components(path) -> dict[str, dict]:
    """Blueprint entity -> {component column: its last value}, from a recording's blueprint store."""
    reader = rr.chunk.RrdReader(str(path))
    comps: dict[str, dict] = {}
    for bp in reader.blueprints():
        for chunk in reader.stream(store=bp):
            rb = chunk.to_record_batch()
            d = comps.setdefault(str(chunk.entity_path), {})
            for col in rb.schema.names:
                vals = [v for v in rb.column(col).to_pylist() if v is not None]
                if vals:
                    d[col] = vals[-1]
    return comps


def blueprint_reused(path) -> list[str]:
    """Views or containers of the embedded blueprint placed more than once (in two containers, or
    twice in one): the viewer rejects such a blueprint and falls back to its automatic layout,
    and says so only in its log."""
    seen: dict[str, int] = {}
    for d in _blueprint_components(path).values():
        for kid in d.get("ContainerBlueprint:contents") or []:
            seen[kid] = seen.get(kid, 0) + 1
    return sorted(k for k, n in seen.items() if n > 1)


def _places(comps, window_px):
    """blueprint entity ('view/…', 'container/…') -> (top-level tab name, cell width px, tab index)."""
    root = (comps.get("/viewport", {}) or comps.get("viewport", {})).get("ViewportBlueprint:root_container")
    if root is None:
        return {}
    import uuid
    raw = root[0] if isinstance(root[0], (list, bytes)) else root
    start = f"container/{uuid.UUID(bytes=bytes(raw))}"
    out = {}

    def walk(key, width, tab, index):
        d = comps.get("/" + key, comps.get(key, {}))
        out[key] = (tab, width, index, len(out))          # the last: depth-first order, as laid out
        kind = (d.get("ContainerBlueprint:container_kind") or [None])[0]
        kids = d.get("ContainerBlueprint:contents") or []
        if kind is None or not kids:
            return
        if kind == 2:                                            # Horizontal
            shares = d.get("ContainerBlueprint:col_shares") or [1.0] * len(kids)
            widths = [width * sh / sum(shares) for sh in shares]
        elif kind == 4:                                          # Grid
            cols = (d.get("ContainerBlueprint:grid_columns") or [math.ceil(math.sqrt(len(kids)))])[0]
            widths = [width / min(cols, len(kids))] * len(kids)
        else:                                                    # Tabs, Vertical
            widths = [width] * len(kids)
        for n, (k, w) in enumerate(zip(kids, widths)):
            name, at = tab, index
            if kind == 1 and tab is None:
                dk = comps.get("/" + k, comps.get(k, {}))
                name = ((dk.get("ContainerBlueprint:display_name") or dk.get("ViewBlueprint:display_name"))
                        or [""])[0]
                at = n
            walk(k, w, name, at)
    walk(start, float(window_px), None, None)
    return out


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
def show(runs, title: str = "", width: int = 1100, height: int = 750, recording_id: str | None = None,
         layout: str = "paper"):
    """Show runs in an inline Rerun viewer (rerun-notebook) in the paper's layout, or with
    ``layout="momentum"`` in the momentum recordings' (``write_momentum_recording``: runs of one
    mode with momentum none and limit).

    Save the recording with ``write_recording`` first: the inline viewer is a convenience.  Works
    offline (the viewer's assets come from the installed wheel: ``RERUN_NOTEBOOK_ASSET=inline``
    unless set otherwise).  With no viewer available, or ``WORKBENCH_VIEWER=off``, it says so in
    one line and returns None; the matplotlib figures do not depend on it.  The viewer displays
    itself: end the call with ``;`` (or assign it) so that Jupyter does not show it twice.

    The blueprint goes first (the viewer opens on it, not on its automatic layout while the data
    streams in), the side and time panels collapsed, the titles fitted to ``width``; then the
    runs and the colour keys, as ``write_recording`` logs them.
    """
    if layout not in ("paper", "momentum"):
        raise ValueError(f"layout={layout!r} must be 'paper' or 'momentum'")
    if os.environ.get("WORKBENCH_VIEWER", "").lower() in ("off", "0", "no"):
        print("Rerun viewer off (WORKBENCH_VIEWER=off): open the saved .rrd with `rerun <file>`.")
        return None
    os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "inline")
    try:
        # rerun_notebook prints "Loading inline widget due to RERUN_NOTEBOOK_ASSET=inline" as it
        # is imported: a stray line above the first viewer of a session
        with contextlib.redirect_stdout(io.StringIO()):
            import rerun.notebook as rrn
    except ImportError as exc:
        print(f"No inline Rerun viewer here ({exc}): open the saved .rrd with `rerun <file>`.")
        return None
    runs = list(runs)
    transients = [transient_s(r) for r in runs]
    recording_id = recording_id or (title or "notebook").replace(" ", "_")
    rec = rr.RecordingStream(application_id(recording_id), recording_id=recording_id)
    if layout == "momentum":
        values = [momentum_values(r) for r in runs]
        blueprint = momentum_blueprint(runs, values, title, transients, width_px=width)
    else:
        blueprint = blueprint_for(runs, title, transients, width_px=width)
    viewer = rrn.Viewer(recording=rec, blueprint=blueprint, width=width, height=height)
    try:
        viewer.update_panels(blueprint="collapsed", selection="collapsed", time="collapsed")
    except Exception:   # an older widget without panel states: the blueprint still collapses them
        pass
    _display_once(viewer)
    if layout == "momentum":
        log_momentum(rec, runs, values, transients, title)
    else:
        log_runs(rec, runs, transients)
    return viewer


def _display_once(viewer):
    """The viewer alone in its output.  rerun's ``display`` puts its loading spinner above the
    viewer: an ipywidgets HTML, one line high (28 px in JupyterLab) even when empty — the stray
    line above every viewer.  It only shows for table queries, which the workbench makes none of:
    hidden.  (The error widget beside it displays nothing with the inline asset.)"""
    layout = getattr(getattr(viewer, "_loading_widget", None), "layout", None)
    if layout is not None:
        layout.display = "none"
    viewer.display()


# --- campaigns: figures of merit on an `epoch` timeline --------------------------------------
DAYS_SHOWN_MAX = style.DAYS_SHOWN_MAX
CAMPAIGN_CLIPPED = {"H_days_to_capacity": DAYS_SHOWN_MAX}
CAMPAIGN_SERIES = (  # (table column, entity name, title: quantity first, short; divisor)
    # the ISS quasi-steady requirement, both criteria (|b| ≤ 1 µg and perp ≤ 0.2 µg), leads;
    # the magnitude-only share beside it ("perp", not the glyph: the viewer's font lacks it)
    ("vol_frac_iss", "compartment_iss_compliant", "compartment ISS-compliant, both criteria (share)", 1.0),
    ("vol_frac_le_1ug", "compartment_le_1ug", "compartment |b| ≤ 1 µg only (share)", 1.0),
    ("pt0_iss_compliant", "iss_compliant_at_P", "P ISS-compliant, both criteria (1 yes, 0 no)", 1.0),
    ("pt0_b_max_m_s2", "b_max_at_P_ug", "max|b| at P (µg)", UG_M_S2),
    ("pt0_perp_max_m_s2", "perp_max_at_P_ug", "max perp part at P (µg)", UG_M_S2),
    ("pt0_b_p95_m_s2", "b_p95_at_P_ug", "95th percentile |b| at P (µg)", UG_M_S2),
    ("pt0_frac_le_1ug", "time_le_1ug_at_P", "time with |b| ≤ 1 µg at P (share)", 1.0),
    ("H_rate_Nms_per_day", "H_rate_Nms_per_day", "H accumulation (N·m·s/day)", 1.0),
    ("H_days_to_capacity", "H_days_to_capacity", f"days to wheel capacity (over {DAYS_SHOWN_MAX:g}: at {DAYS_SHOWN_MAX:g})", 1.0),
    ("H_max_Nms", "H_max_Nms", "max|H| (N·m·s)", 1.0),
    ("H_unloadings_per_30d", "H_unloadings_per_30d", "unloadings in 30 days", 1.0),
    ("array_power_frac", "array_power_frac", "array power fraction", 1.0),
    ("shadow_frac", "shadow_frac", "time in shadow (share)", 1.0),
    ("phi0_deg", "phi0_deg", "φ at the epoch (deg)", 1.0),
)
# the figures of merit the campaign recording opens on
CAMPAIGN_KEY = ("vol_frac_iss", "pt0_b_max_m_s2", "pt0_perp_max_m_s2", "H_days_to_capacity")
# reference lines: (table column, value in the plotted unit, label); the ISS quasi-steady limits
# (SSP 41000: |b| ≤ 1 µg; the part perpendicular to the orbital average ≤ 0.2 µg, docs/model.md §13)
CAMPAIGN_LIMITS = (("pt0_b_max_m_s2", 1.0, "ISS limit 1 µg"), ("pt0_b_p95_m_s2", 1.0, "ISS limit 1 µg"),
                   ("pt0_perp_max_m_s2", 0.2, "ISS limit 0.2 µg"))


def campaign_modes(table):
    """{label: rows} of the table's runs with status ok, one entry per mode (and momentum value
    where the campaign holds several, ξ where a mode holds several), in date order: "solar",
    "solar, momentum limit", "orbital, ξ = 0.01 1/s"."""
    ok = table[table["status"] == "ok"]
    several_momenta = "momentum" in ok and ok["momentum"].nunique() > 1
    out = {}
    for mode, g in ok.groupby("mode", sort=False):
        for mm, gm in (g.groupby("momentum", sort=False) if several_momenta else [(None, g)]):
            label = mode + (f", momentum {mm}" if mm is not None else "")
            xis = gm["xi_1_s"].dropna().unique() if "xi_1_s" in gm else []
            if len(xis) > 1:
                for xi, gx in gm.groupby("xi_1_s"):
                    out[f"{label}, ξ = {xi:g} 1/s"] = (mode, gx.sort_values("epoch_utc"))
            else:
                out[label] = (mode, gm.sort_values("epoch_utc"))
    return out


def _epochs_ns(g):
    return np.array([np.datetime64(e.rstrip("Z"), "ns") for e in g["epoch_utc"]])


def write_campaign_recording(path, table, recording_id: str = "campaign") -> Path:
    """A campaign's figures of merit on an ``epoch`` timeline (one value per run's date): one view
    per quantity over the whole campaign, a line per mode (``style.MODE_COLORS``, the PNG's) with a
    marker at each epoch, the ISS limits as labelled lines; it opens on the key figures of merit
    (``CAMPAIGN_KEY``), every figure in the next tab; atomic replace."""
    modes = campaign_modes(table)
    if not modes:
        raise ValueError("table: no run with status 'ok' to record")
    ok = table[table["status"] == "ok"]
    cols = [s for s in CAMPAIGN_SERIES if s[0] in ok.columns and ok[s[0]].notna().any()]
    when = np.sort(np.concatenate([_epochs_ns(g) for _, g in modes.values()]))
    # the whole campaign on the x axis, with room so that the first and last markers are whole
    w_ns = when.astype(np.int64)
    pad = max(int(0.03 * (w_ns[-1] - w_ns[0])), 6 * 3600 * 10**9)
    x_axis = rrb.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.absolute(nanos=int(w_ns[0] - pad)),
                                                  end=rr.TimeRangeBoundary.absolute(nanos=int(w_ns[-1] + pad))))
    shades = {m: k for m, k in zip(modes, style.shades_in_order([m for m, _ in modes.values()]))}

    def view(col, name, label, scale, cell_px):
        vals = [_campaign_values(ok, col, scale)] + [np.array([v]) for c, v, _ in CAMPAIGN_LIMITS if c == col]
        rng = y_range(vals)
        return rrb.TimeSeriesView(name=_fit([label], cell_px), origin=f"campaign/{name}", axis_x=x_axis,
                                  axis_y=None if rng is None else rrb.ScalarAxis(range=rng, zoom_lock=False),
                                  plot_legend=rrb.PlotLegend(corner="RightBottom", visible=True))
    key = [view(*c, style.WINDOW_PX / 2) for k in CAMPAIGN_KEY for c in cols if c[0] == k]
    every = [view(*c, style.WINDOW_PX / 4) for c in cols]
    span = f"{str(when[0])[:10]} to {str(when[-1])[:10]}, {len(np.unique(when))} epochs"
    tabs = ([rrb.Grid(*key, grid_columns=2, name="key figures of merit")] if key else []) + [
        rrb.Grid(*every, grid_columns=4, name="every figure of merit")]
    bp = rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(timeline="epoch", state="expanded", play_state="paused"),
                       collapse_panels=True)
    with atomic_target(path) as tmp:
        with rr.RecordingStream(application_id(recording_id), recording_id=recording_id) as rec:
            rec.save(str(tmp), default_blueprint=bp)
            rec.log("campaign", rr.TextDocument(f"campaign {span}"), static=True)
            for label, (mode, g) in modes.items():
                rgb = list(_shade_mode(mode, shades[label]))
                idx = [rr.TimeColumn("epoch", timestamp=_epochs_ns(g))]
                for col, name, _, scale in cols:
                    ent = f"campaign/{name}/{_path_part(label)}"
                    rec.log(ent, rr.SeriesLines(names=[label], colors=[rgb], widths=[1.5]), static=True)
                    rec.log(ent, rr.SeriesPoints(names=[label], colors=[rgb], markers=["circle"],
                                                 marker_sizes=[3.0]), static=True)
                    rec.send_columns(ent, indexes=idx, columns=rr.Scalars.columns(
                        scalars=np.ascontiguousarray(_campaign_values(g, col, scale))))
            ends = [rr.TimeColumn("epoch", timestamp=when[[0, -1]])]
            for col, value, label in CAMPAIGN_LIMITS:
                name = next((c[1] for c in cols if c[0] == col), None)
                if name is None:
                    continue
                ent = f"campaign/{name}/limit"
                rec.log(ent, rr.SeriesLines(names=[label], colors=[[235, 235, 235]], widths=[1.0]), static=True)
                rec.send_columns(ent, indexes=ends, columns=rr.Scalars.columns(scalars=np.array([value, value])))
    return Path(path)


def _campaign_values(rows, col, scale):
    """A column of the table in its plotted unit, clipped where ``CAMPAIGN_CLIPPED`` says."""
    v = rows[col].to_numpy(np.float64) / scale
    return np.minimum(v, CAMPAIGN_CLIPPED[col]) if col in CAMPAIGN_CLIPPED else v


def _shade_mode(mode, k):
    return style._shade(style.mode_color(mode), style.SHADES[k % len(style.SHADES)][0])


def _path_part(label):
    return "".join(ch if ch.isalnum() or ch in "._" else "_" for ch in label.replace("ξ", "xi")).strip("_")


# --- momentum management: managed against unmanaged (docs/model.md §14.6) ---------------------
MOMENTUM_STEP_S = 60.0      # between the first and the last revolution: one sample a minute (|b|'s
#                             twice-per-revolution swing has a 46-min period: ~46 samples a swing)
MOMENTUM_SERIES = (  # (entity under <prefix>/momentum, names, unit); H in true-of-date components
    ("H_norm", ["|H|"], "N·m·s"), ("H_inertial", ["HX", "HY", "HZ"], "N·m·s"), ("angle", ["angle"], "deg"),
    ("b", ["b1", "b2", "b3", "|b|"], "µm/s²"))
ANGLE_TEXT = {"solar": ("ψ", "turn about the array normal"), "orbital": ("θ", "pitch bias")}
MOMENTUM_WINDOWS = (("whole", "whole run: none, limit"), ("first", "first revolution"),
                    ("last", "last revolution"))
CAPACITY_ENTITY = "capacity"
CAPACITY_COLOR = [235, 235, 235]
CAPACITY_NEAR = 0.3         # the capacity line sets the |H| range once some |H| reaches this share of it


def momentum_indices(run):
    """Rows logged by ``write_momentum_recording``: the first and the last revolution at the
    run's output step, one a ``MOMENTUM_STEP_S`` between (a 30-day run: ~50 000 rows, not 260 000)."""
    t = run.t_s
    k = _every(t, MOMENTUM_STEP_S)
    first = np.nonzero(t < run.rev_s)[0]
    last = np.nonzero(t >= t[-1] - run.rev_s)[0]
    return np.unique(np.concatenate([first, k, last]))


def momentum_values(run) -> dict[str, np.ndarray]:
    """entity -> (n, k) at ``momentum_indices``: |H| and H in true-of-date components (N·m·s;
    the body turns once a revolution in orbital mode, so body components of a held H swing by
    2|H|), the commanded angle (deg; 0 for an unmanaged run: the paper's attitude), b1–b3 and |b|
    at P (µm/s²); and "t" (s)."""
    from workbench.study.momentum_law import greenwich_to_tod
    k = momentum_indices(run)
    t = run.t_s[k]
    cols = ["H1_Nms", "H2_Nms", "H3_Nms", "H_norm_Nms", "b1_m_s2", "b2_m_s2", "b3_m_s2", "b_norm_m_s2"]
    v = run.columns(cols).to_numpy(dtype=np.float64)[k]
    H_G = np.einsum("nij,nj->ni", run.dcm_GB[k], v[:, 0:3])
    managed = run.momentum_log is not None
    angle = run.columns(["momentum_angle_deg"]).to_numpy()[k, 0] if managed else np.zeros(len(k))
    return {"t": t, "H_norm": v[:, 3:4], "H_inertial": greenwich_to_tod(H_G, run.params.initial_state.epoch_utc, t),
            "angle": angle[:, None], "b": v[:, 4:8] * UM_S2_PER_M_S2}


def _momentum_window(lay, i, window, t, after_transient=True):
    """The samples ``t`` of run i in ``window`` (the range's data), after the transient where
    ``after_transient`` (b's start-up spike; H and the angle have none: they start at 0)."""
    run, tr = lay.runs[i], (lay.transients[i] if after_transient else float("-inf"))
    end = float(run.t_s[-1])
    if window == "whole":
        return t >= tr
    if window == "first":
        return (t >= tr) & (t < run.rev_s)
    return t >= end - run.rev_s


def _momentum_span(lay, window):
    """The x window of a momentum tab (None: the whole run)."""
    if window == "whole":
        return None
    rev, end = lay.rev, lay.end
    return (0.0, rev) if window == "first" else (end - rev, end)   # no legend there: no room for one


def momentum_blueprint(runs, values, title="", transients=None, width_px=style.WINDOW_PX) -> rrb.Blueprint:
    """Managed against unmanaged runs of one mode, on one scale per quantity: |H| with the wheel
    capacity as a labelled line, H's true-of-date components, the commanded angle (ψ or θ),
    |b| and b1–b3 at P; a tab per window (the whole run, its first and its last revolution),
    the colour key beside (``title`` heads it), then the parameters.  ``values``:
    ``momentum_values`` of each run."""
    transients = [transient_s(r) for r in runs] if transients is None else transients
    lay = _Layout.__new__(_Layout)           # the colours and titles of the other recordings, no series
    lay.runs, lay.width, lay.transients = list(runs), width_px, list(transients)
    lay.prefixes = [run_prefix(r) for r in lay.runs]
    lay.titles = [run_title(r) for r in lay.runs]
    lay.colors = [list(c) for c in run_colors(lay.runs)]
    lay.rev = min(r.rev_s for r in lay.runs)
    lay.end = max(float(r.t_s[-1]) for r in lay.runs)
    modes = list(dict.fromkeys(r.params.mode for r in lay.runs))
    if len(modes) != 1:
        raise ValueError(f"runs: one attitude mode per momentum recording, got {modes}")
    mode = modes[0]
    sym, what = ANGLE_TEXT[mode]
    cap = max(float(r.params.capacity_Nms) for r in lay.runs)
    n = range(len(lay.runs))
    # the legend's names, short so that it covers little (the key view has the runs' titles)
    short = [f"orbit {r.params.orbit_name}, {r.params.momentum}" for r in lay.runs]
    cols = 3 if width_px >= 1500 else 2        # a grid in 4/5 of the width, the key beside (2 columns
    cell = width_px * 4 / 5 / cols             # in the notebook's 1100-px viewer)
    views_of = {"H_norm": [("|H|", 0)], "H_inertial": [("HX", 0), ("HY", 1), ("HZ", 2)],
                "angle": [(sym, 0)], "b": [("|b|", 3), ("b1", 0), ("b2", 1), ("b3", 2)]}
    unit = {e: u for e, _, u in MOMENTUM_SERIES}
    tabs = []
    for window, tab_name in MOMENTUM_WINDOWS:
        span = _momentum_span(lay, window)
        x_axis = _x_axis(span)
        views = []
        for entity, comps in views_of.items():
            if window == "last" and entity == "H_inertial":
                continue    # within a revolution H's components lie flat, far apart per run; |H| says it
            width = len(MOMENTUM_SERIES[[e for e, _, _ in MOMENTUM_SERIES].index(entity)][1])
            for label, c in comps:
                data, early = [], []
                for i in n:
                    t = values[i]["t"]
                    m = _momentum_window(lay, i, window, t, entity == "b")
                    data.append(values[i][entity][m, c])
                    if window != "last" and entity == "b":
                        before = (t < lay.transients[i]) & (t < (lay.runs[i].rev_s if window == "first" else np.inf))
                        early.append(values[i][entity][before, c])
                # the capacity line on the whole run's |H|, in range where |H| gets near it (a short
                # run's |H| would lie flat under a line far above it)
                line = window == "whole" and entity == "H_norm"
                near = line and max((float(np.max(d)) for d in data if len(d)), default=0.0) >= CAPACITY_NEAR * cap
                rng = y_range(data + ([np.array([cap])] if near else []))
                parts = [{"H_norm": "|H| (N·m·s)", "angle": f"{sym}, {what} (deg)" if window != "first"
                          else f"{sym} (deg): 0, the law starts after it"}.get(
                    entity, f"{label}{', true of date' if entity == 'H_inertial' else ' at P'} ({unit[entity]})")]
                if line:
                    parts.append(f"; white: capacity {cap:g}" if near else f"; capacity {cap:g} above")
                if entity == "angle" and mode == "orbital" and window != "first":
                    tea = [f"{math.degrees(r.momentum_log.attrs['theta_c0_rad']):+.2f} ({r.params.orbit_name})"
                           for r in lay.runs if r.momentum_log is not None and "theta_c0_rad" in r.momentum_log.attrs]
                    if tea:     # the bias found from the first revolution's torques, where the feedback starts
                        parts.append("; TEA " + ", ".join(tea))
                if entity == "b" and c == 3:
                    bmax = max(float(np.max(d)) for d in data if len(d)) if any(len(d) for d in data) else math.nan
                    parts.append(f"; max {bmax:.3g} µm/s² ({bmax / G0_M_S2:.3g} µg)")
                ev = np.concatenate(early) if early else np.array([])
                ev = ev[np.isfinite(ev)]
                if rng is not None and len(ev) and (ev.max() > rng[1] or ev.min() < rng[0]):
                    parts.append(f"; start-up {ev[np.argmax(np.maximum(ev - rng[1], rng[0] - ev))]:.4g} off scale")
                ov = {f"{lay.prefixes[i]}/momentum/{entity}": rr.SeriesLines(
                    visible_series=[k == c for k in range(width)],
                    names=[short[i] if k == c else "" for k in range(width)],
                    colors=[lay.colors[i]] * width,
                    # zoomed out on 30 days: each pixel's min and max, not their mean (which would
                    # flatten |b|'s twice-per-revolution swing to a line)
                    aggregation_policy="MinMax") for i in n}
                contents = [f"+ {lay.prefixes[i]}/momentum/{entity}" for i in n]
                if line:
                    contents.append(f"+ /{CAPACITY_ENTITY}")
                # the legend names the runs and the capacity line (where it is in range) at the top
                # left, which a growing |H| leaves empty
                views.append(rrb.TimeSeriesView(
                    name=_fit(parts, cell), origin="/", contents=contents, overrides=ov, axis_x=x_axis,
                    axis_y=None if rng is None else rrb.ScalarAxis(range=rng, zoom_lock=False),
                    plot_legend=rrb.PlotLegend(corner="LeftTop", visible=bool(near))))
        key = rrb.TextDocumentView(name="colour key", origin=key_entity(mode))
        tabs.append(rrb.Horizontal(rrb.Grid(*views, grid_columns=cols), key, column_shares=[4, 1], name=tab_name))
    cols = min(len(lay.runs), 2)
    tabs.append(rrb.Grid(*[rrb.TextDocumentView(name=_fit([lay.titles[i], ": parameters"], width_px / cols),
                                                origin=f"{lay.prefixes[i]}/parameters") for i in n],
                         grid_columns=cols, name="parameters"))
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(timeline="t", state="collapsed"), collapse_panels=True)


def momentum_key(runs, mode, transients=None, title="") -> str:
    """The colour key of a momentum recording: each run's colour, and what the shades mean."""
    from workbench.output.figures import MOMENTUM_FINDING
    return ((f"**{title}**  \n" if title else "") + colour_key(runs, mode, transients)
            + f"  \n\n{MOMENTUM_FINDING[mode][0].upper() + MOMENTUM_FINDING[mode][1:]}.  \n\nThe managed run (momentum limit) is a darker shade "
            "of its orbit's colour; the white line on |H| is the wheels' capacity. Until the end of the first "
            "revolution both runs of an orbit are the same (the law starts after it).")


def log_momentum(rec, runs, values, transients, title=""):
    """What a momentum recording holds (``write_momentum_recording``, ``show(layout="momentum")``):
    ``values`` (``momentum_values``) of each run under ``<prefix>/momentum/…`` on the t and utc
    timelines, its parameters, the capacity line and the colour key."""
    mode = runs[0].params.mode
    for run, v, color, tr in zip(runs, values, run_colors(runs), transients):
        prefix = run_prefix(run)
        t_ns = np.round(v["t"] * 1e9).astype(np.int64).astype("timedelta64[ns]")
        idx = [rr.TimeColumn("t", duration=t_ns), rr.TimeColumn("utc", timestamp=run.utc[0] + t_ns)]
        for entity, names, unit in MOMENTUM_SERIES:
            names = [f"{ANGLE_TEXT[mode][0]}, deg"] if entity == "angle" else [f"{n}, {unit}" for n in names]
            rec.log(f"{prefix}/momentum/{entity}", rr.SeriesLines(names=names, colors=[list(color)] * len(names)),
                    static=True)
            rec.send_columns(f"{prefix}/momentum/{entity}", indexes=idx,
                             columns=rr.Scalars.columns(scalars=np.ascontiguousarray(v[entity])))
        rec.log(f"{prefix}/parameters", rr.TextDocument(parameters_document(run, tr),
                                                        media_type=rr.MediaType.MARKDOWN), static=True)
    cap = max(float(r.params.capacity_Nms) for r in runs)
    end = max(float(r.t_s[-1]) for r in runs)
    rec.log(CAPACITY_ENTITY, rr.SeriesLines(names=[f"wheel capacity {cap:g} N·m·s"], colors=[CAPACITY_COLOR],
                                            widths=[1.0]), static=True)
    ends = np.array([0, round(end * 1e9)], dtype=np.int64).astype("timedelta64[ns]")
    rec.send_columns(CAPACITY_ENTITY, indexes=[rr.TimeColumn("t", duration=ends)],
                     columns=rr.Scalars.columns(scalars=np.array([cap, cap])))
    rec.log(key_entity(mode), rr.TextDocument(momentum_key(runs, mode, transients, title),
                                              media_type=rr.MediaType.MARKDOWN), static=True)


def write_momentum_recording(path, runs, recording_id: str, *, title: str = "") -> Path:
    """The runs of one mode with ``momentum`` none and limit (docs/model.md §14.6) in one .rrd
    (``log_momentum``) with ``momentum_blueprint`` embedded (it opens on the whole run); atomic
    replace."""
    runs = list(runs)
    transients = [transient_s(r) for r in runs]
    values = [momentum_values(r) for r in runs]
    with atomic_target(path) as tmp:
        with rr.RecordingStream(application_id(recording_id), recording_id=recording_id) as rec:
            rec.save(str(tmp), default_blueprint=momentum_blueprint(runs, values, title, transients))
            log_momentum(rec, runs, values, transients, title)
    return Path(path)

"""Rerun recordings of finished runs: the only module that talks to Rerun (rerun-sdk 0.41).

Every time series is logged column-wise (``send_columns``) into an explicit
``RecordingStream`` on two timelines: ``t`` (duration since the run's epoch, on which orbits
two weeks apart line up) and ``utc`` (timestamp).  Entity paths mirror the physics and carry
the run, ``/orbit_I/solar/angles``, ``/orbit_I/solar/b``, ``/orbit_I/solar/b/norm`` …; series
names and colours are logged once, statically.  Runs written into one file share one
recording id, so the viewer shows them side by side.  A default blueprint in the paper's
figure layout is embedded in the file.  Files are written to a temporary name and renamed into
place, so an interrupted write leaves the previous recording intact.
"""
from __future__ import annotations

import json
import os
from importlib import metadata
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from scipy.spatial.transform import Rotation

from .atomic import atomic_target

APP_ID = "microaccel_workbench"
RED, BLUE, GREEN, PURPLE, GREY = [228, 26, 28], [55, 126, 184], [77, 175, 74], [152, 78, 163], [90, 90, 90]
XYZ = [RED, BLUE, GREEN]
B_ARROW_SCALE = 5e5     # m of arrow per m/s² of b in the 3D view (1e-5 m/s² → 5 m)
HODOGRAPH_UNIT = 1e6    # hodograph axes in µm/s²
PANEL_X1_M = 2.5        # panel side along x1 (the paper gives only the total area S_b)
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
    return prefix + "".join("/" + t for t in tags)


def run_title(run) -> str:
    p = run.params
    title = f"orbit {p.orbit_name}, {p.mode}"
    if run_prefix(run) != f"/orbit_{p.orbit_name}/{p.mode}":
        title += " (" + run_prefix(run).split("/", 3)[-1].replace("/", ", ") + ")"
    return title


def _series(run):
    """entity (under the prefix) -> (values (N, k) float64, labels, colours)."""
    df = run.df
    second = ("δ′", "delta_prime_deg") if run.params.mode == "solar" else ("δ", "delta_deg")
    return {
        "angles": (df[["gamma_deg", second[1], "beta_deg", "theta_deg"]].to_numpy(),
                   ["γ, deg", f"{second[0]}, deg", "β, deg", "ϑ, deg"], [RED, BLUE, GREEN, PURPLE]),
        "omega": (df[["omega1_deg_s", "omega2_deg_s", "omega3_deg_s"]].to_numpy(),
                  ["ω1, deg/s", "ω2, deg/s", "ω3, deg/s"], XYZ),
        "b": (df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy(), ["b1, m/s²", "b2, m/s²", "b3, m/s²"], XYZ),
        "b/norm": (df[["b_norm_m_s2"]].to_numpy(), ["|b|, m/s²"], [GREY]),
        "H": (df[["H1_Nms", "H2_Nms", "H3_Nms"]].to_numpy(), ["H1, N·m·s", "H2, N·m·s", "H3, N·m·s"], XYZ),
        "H/norm": (df[["H_norm_Nms"]].to_numpy(), ["|H|, N·m·s"], [GREY]),
        "H_dot": (df[["Hdot1_Nm", "Hdot2_Nm", "Hdot3_Nm"]].to_numpy(), ["Ḣ1, N·m", "Ḣ2, N·m", "Ḣ3, N·m"], XYZ),
        "H_dot/norm": (df[["Hdot_norm_Nm"]].to_numpy(), ["|Ḣ|, N·m"], [GREY]),
        "phi": (df[["phi_deg"]].to_numpy(), ["φ, deg"], [GREY]),
    }


def _time_index(run):
    t_ns = np.round(run.t_s * 1e9).astype(np.int64).astype("timedelta64[ns]")
    return [rr.TimeColumn("t", duration=t_ns), rr.TimeColumn("utc", timestamp=run.df["utc"].to_numpy())]


def parameters_document(run) -> str:
    """The run's parameters, derived values and package versions as Markdown."""
    import dataclasses

    def plain(v):
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        return v if isinstance(v, (int, float, str, bool, type(None))) else str(v)

    versions = {}
    for pkg in ("workbench", "numpy", "scipy", "numba", "pandas", "rerun-sdk"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = "not installed"
    derived = {"epoch_utc": run.params.initial_state.epoch_utc, "xi_1_s": run.params.xi,
               "omega0_rad_s": run.omega0_rad_s, "revolution_s": run.rev_s,
               "c0_m2_kg": run.c0_m2_kg, "duration_s": float(run.t_s[-1])}
    doc = {"parameters": plain(run.params), "derived": derived, "versions": versions}
    return (f"# {run_title(run)}\n\nIgnatov & Sazonov (KIAM preprint 91, 2008) reproduced by "
            f"the micro-acceleration workbench.\n\n```json\n{json.dumps(doc, indent=2)}\n```\n")


def log_run(rec: rr.RecordingStream, run, prefix: str | None = None) -> str:
    """Log one finished run under ``prefix`` (default ``run_prefix(run)``); returns the prefix."""
    prefix = prefix or run_prefix(run)
    idx = _time_index(run)
    for name, (values, labels, colors) in _series(run).items():
        path = f"{prefix}/{name}"
        rec.log(path, rr.SeriesLines(names=labels, colors=colors), static=True)
        rec.send_columns(path, indexes=idx,
                         columns=rr.Scalars.columns(scalars=np.ascontiguousarray(values, np.float64)))
    rec.log(f"{prefix}/parameters", rr.TextDocument(parameters_document(run), media_type=rr.MediaType.MARKDOWN),
            static=True)
    _log_scene(rec, run, prefix, idx)
    _log_hodograph(rec, run, prefix, idx)
    return prefix


def _log_scene(rec, run, prefix, idx):
    """3D: the satellite turning in the orbital frame, the Sun direction, the orbital axes, b at P."""
    scene = f"{prefix}/scene"
    sat = run.params.satellite
    L = 10.0
    rec.log(f"{scene}/orbital_axes", rr.Arrows3D(
        vectors=[[L, 0, 0], [0, L, 0], [0, 0, L]], colors=XYZ, labels=["X1", "X2", "X3 (radial)"]), static=True)
    # body geometry, static in the body frame (child of the moving transform)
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
    rec.log(f"{body}/axes", rr.Arrows3D(vectors=np.eye(3) * 6.0, colors=XYZ, labels=["x1", "x2", "x3"]),
            static=True)
    quat = Rotation.from_matrix(run.dcm_OB).as_quat()          # xyzw: body -> orbital frame
    rec.send_columns(body, indexes=idx, columns=rr.Transform3D.columns(quaternion=quat))
    b = run.df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy()
    P = np.asarray(run.params.points_B_m[0], float)
    rec.log(f"{body}/b_at_P", rr.Arrows3D.from_fields(origins=[P], colors=[[230, 120, 0]]), static=True)
    rec.send_columns(f"{body}/b_at_P", indexes=idx,
                     columns=rr.Arrows3D.columns(vectors=b * B_ARROW_SCALE).partition([1] * len(b)))
    s_O = np.einsum("nij,nj->ni", run.dcm_OB, run.s_B)       # Sun in the orbital frame
    rec.log(f"{scene}/sun", rr.Arrows3D.from_fields(colors=[[250, 200, 0]], labels=["Sun"]), static=True)
    rec.send_columns(f"{scene}/sun", indexes=idx,
                     columns=rr.Arrows3D.columns(vectors=s_O * 12.0).partition([1] * len(s_O)))


def _log_hodograph(rec, run, prefix, idx):
    """The tip of b in body axes (µm/s²): the steady part as a static trail, and the current tip."""
    b = run.df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy() * HODOGRAPH_UNIT
    steady = b[run.t_s >= run.rev_s]
    rec.log(f"{prefix}/hodograph/steady_trail", rr.Points3D(steady, radii=0.01, colors=[[120, 120, 120]]),
            static=True)
    rec.log(f"{prefix}/hodograph/origin", rr.Points3D([[0, 0, 0]], radii=0.05, colors=[[0, 0, 0]],
                                                      labels=["b = 0"]), static=True)
    rec.log(f"{prefix}/hodograph/tip", rr.Points3D.from_fields(radii=0.08, colors=[[230, 120, 0]]), static=True)
    rec.send_columns(f"{prefix}/hodograph/tip", indexes=idx,
                     columns=rr.Points3D.columns(positions=b).partition([1] * len(b)))


# --- blueprint: the paper's figure layout ----------------------------------------------------
def _x_axis(span_s=None):
    """The whole run (None) or a window (start_s, end_s) on the t timeline."""
    if span_s is None:
        return FULL_RANGE
    return rrb.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.absolute(seconds=span_s[0]),
                                                end=rr.TimeRangeBoundary.absolute(seconds=span_s[1])))


def _ts_view(name, origin, contents=None, overrides=None, span_s=None):
    kw = {} if contents is None else {"contents": contents}
    return rrb.TimeSeriesView(name=name, origin=origin, axis_x=_x_axis(span_s), overrides=overrides,
                              plot_legend=rrb.PlotLegend(visible=True), **kw)


def figure_column(run, prefix=None, span_s=None, suffix=""):
    """One run as the paper draws it: а/в (angles; ω; b with |b|), б/г (H with |H|; Ḣ with |Ḣ|)."""
    prefix = prefix or run_prefix(run)
    title = run_title(run)
    second = "δ′" if run.params.mode == "solar" else "δ"
    return rrb.Vertical(
        _ts_view(f"{title}: γ, {second}, β, ϑ (deg){suffix}", f"{prefix}/angles", span_s=span_s),
        _ts_view(f"{title}: ω (deg/s){suffix}", f"{prefix}/omega", span_s=span_s),
        _ts_view(f"{title}: b, |b| (m/s²){suffix}", f"{prefix}/b", span_s=span_s),
        _ts_view(f"{title}: H, |H| (N·m·s){suffix}", f"{prefix}/H", span_s=span_s),
        _ts_view(f"{title}: Ḣ, |Ḣ| (N·m){suffix}", f"{prefix}/H_dot", span_s=span_s),
        name=title)


def blueprint_for(runs, title="") -> rrb.Blueprint:
    """Side-by-side figure columns, an overlay of |b| and |H|, the 3D scenes and hodographs."""
    prefixes = [run_prefix(r) for r in runs]
    palette = [RED, BLUE, GREEN, PURPLE, [255, 127, 0], [166, 86, 40], [247, 129, 191], GREY]
    colors = [palette[i % len(palette)] for i in range(len(prefixes))]
    overlay = rrb.Vertical(*[
        _ts_view(f"{label}, all runs (on t since each run's epoch)", "/",
                 contents=[f"+ {p}/{sub}" for p in prefixes],
                 overrides={f"{p}/{sub}": rr.SeriesLines(names=[run_title(r)], colors=[c])
                            for p, r, c in zip(prefixes, runs, colors)})
        for label, sub in (("|b| (m/s²)", "b/norm"), ("|H| (N·m·s)", "H/norm"))], name="|b|, |H| overlaid")
    scenes = rrb.Horizontal(*[
        rrb.Vertical(rrb.Spatial3DView(name=f"{run_title(r)}: attitude in the orbital frame", origin=f"{p}/scene"),
                     rrb.Spatial3DView(name=f"{run_title(r)}: hodograph of b (µm/s², body axes)",
                                       origin=f"{p}/hodograph"),
                     name=run_title(r))
        for p, r in zip(prefixes, runs)], name="3D and hodograph")
    docs = rrb.Horizontal(*[rrb.TextDocumentView(name=f"{run_title(r)}: parameters", origin=f"{p}/parameters")
                            for p, r in zip(prefixes, runs)], name="parameters")
    rev = min(r.rev_s for r in runs)
    end = max(float(r.t_s[-1]) for r in runs)
    first_rev = rrb.Horizontal(*[figure_column(r, p, (0.0, rev), " — first revolution")
                                 for p, r in zip(prefixes, runs)], name="а, б: first revolution")
    steady = rrb.Horizontal(*[figure_column(r, p, (rev, end), " — after the first revolution")
                              for p, r in zip(prefixes, runs)], name="в, г: the following two days")
    return rrb.Blueprint(
        rrb.Tabs(rrb.Horizontal(*[figure_column(r, p) for p, r in zip(prefixes, runs)],
                                name=title or "figures"),
                 first_rev, steady, overlay, scenes, docs),
        rrb.TimePanel(timeline="t", state="collapsed"),
        collapse_panels=True)


def write_recording(path, runs, recording_id: str, *, title: str = "") -> Path:
    """Write runs side by side into one .rrd with the blueprint embedded; atomic replace."""
    with atomic_target(path) as tmp:
        with rr.RecordingStream(APP_ID, recording_id=recording_id) as rec:
            rec.save(str(tmp), default_blueprint=blueprint_for(runs, title))
            for run in runs:
                log_run(rec, run)
    return Path(path)


# --- reading back (tests, notebooks) ----------------------------------------------------------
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
    t, v = np.concatenate(ts), np.concatenate(vs)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def blueprint_views(path) -> list[dict]:
    """The views of a recording's embedded blueprint: class, display name, origin, and whether a
    time-series view is set to show the whole run (``full_range``)."""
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
        views.append({"class": d["ViewBlueprint:class_identifier"][0],
                      "name": (d.get("ViewBlueprint:display_name") or [""])[0],
                      "origin": (d.get("ViewBlueprint:space_origin") or [""])[0],
                      "full_range": any("view_range" in k for k in axis)})
    return views


# --- notebooks ---------------------------------------------------------------------------------
def show(runs, title: str = "", width: int = 1100, height: int = 750, recording_id: str | None = None):
    """Show runs in an inline Rerun viewer (rerun-notebook) in the paper's layout.

    Save the recording with ``write_recording`` first: the inline viewer is a convenience.  Works
    offline (the viewer's assets come from the installed wheel: ``RERUN_NOTEBOOK_ASSET=inline``
    unless set otherwise).  With no viewer available, or ``WORKBENCH_VIEWER=off``, it says so in
    one line and returns None; the matplotlib figures do not depend on it.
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
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id or (title or "notebook").replace(" ", "_"))
    for run in runs:
        log_run(rec, run)
    viewer = rrn.Viewer(recording=rec, blueprint=blueprint_for(runs, title), width=width, height=height)
    viewer.display()
    return viewer

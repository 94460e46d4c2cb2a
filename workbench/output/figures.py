"""The paper's figures (Ignatov & Sazonov 2008, Fig. 1–3, panels а–г) drawn from a ``Run``.

Each run has four panels:

* "а" — angles γ, δ′ (δ in orbital mode), β, ϑ; ω_i; b_i and |b| over the first revolution
  (the transient), time in minutes;
* "б" — H_i and |H|; Ḣ_i and |Ḣ| over the first revolution, time in minutes;
* "в", "г" — the same as "а", "б" over the rest of the run (t from one revolution to the end:
  the paper's "following two days" in its runs, ``window_length_text`` in general), time in
  hours since the run's epoch.

The Latin letters "a", "b", "c", "d" (in the paper's order) are accepted for the panels and are
used in file names: ``fig1a.png`` … ``fig1d.png`` are Fig. 1а–г.  ("v", "g", the transliterations
used before, are still accepted.)

Units and scales.  b is drawn in µm/s² (m/s² × 1e6) with a µg axis beside it (1 µg =
9.80665e-6 m/s²).  In the first-revolution panels а, б the y limits of ω, b, Ḣ and of the angles
come from the data after the transient (``transient_s``), so that the steady level is readable;
the start-up spike runs off scale and a note on the axes says how high it goes.  Tick labels
never use an offset (no "+1.798e2").

Drawing uses :class:`matplotlib.figure.Figure` objects with an Agg canvas attached directly:
no ``pyplot``, no ``matplotlib.use()``, no numbered figures in a global registry, so the module
works the same from a notebook (a returned Figure displays inline) and from the CLI.

Layout.  "а"/"в": stacked axes sharing x — one thin strip per angle (γ, δ′ or δ, β, ϑ),
then ω_i, then b_i with |b| (a component whose span is over ``SPLIT_RATIO`` times smaller than
its strip's, e.g. ω₁, ω₃ ≈ 0 beside ω₂ ≈ ω₀ in orbital mode, gets a strip of its own).  The angles get a strip each because their scales have nothing in
common: in solar mode γ, δ′ ≈ −90° drifting by ~10°, while β and ϑ stay within ~0.01°; in
orbital mode γ, β ≈ 0, δ ≈ 180°, ϑ ≈ 90°.  On a shared scale (or with ϑ alone on a twin
axis) β's and γ's motion would be flat lines.  "б"/"г": H_i with |H| and Ḣ_i with |Ḣ|, split
by the same rule.  An angle series that wraps at ±180° (δ in orbital mode sits near 180°) is drawn
in the 0…360° representation when that removes the jump.

Decimation.  The first-revolution panels are drawn at the run's full output resolution (1 s).
The panels в, г (two days in the paper's runs) are min/max-decimated to at most ``MAX_POINTS`` (5000) points per line: the
samples are cut into equal consecutive buckets and each bucket contributes its minimum and its
maximum sample, in time order (plus the first and last samples), so the envelope and every
extreme of an oscillating curve survive — plain striding would alias the 2ω₀ oscillations.
A line with at most ``MAX_POINTS`` samples is drawn as is.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from workbench import atomic

if TYPE_CHECKING:   # matplotlib is imported where a figure is drawn: recording.py uses this
    from matplotlib.figure import Figure   # module's helpers without drawing anything

PAPER_FIGURES = {("I", "solar"): "1", ("II", "solar"): "2", ("II", "orbital"): "3"}

PANELS = ("а", "б", "в", "г")                     # Cyrillic, as in the paper
LATIN = {"а": "a", "б": "b", "в": "c", "г": "d"}  # for file names, in the paper's order
_ALIASES = {**{p: p for p in PANELS}, **{v: k for k, v in LATIN.items()}, "v": "в", "g": "г"}
UM_S2_PER_M_S2 = 1e6
G0_M_S2 = 9.80665          # standard gravity (CGPM 1901): 1 µg = 9.80665e-6 m/s² = 9.80665 µm/s²
MARGIN = 0.08              # y limits from the steady data: its extent plus this fraction each side

_TRANSIENTS: dict = {}


def transient_s(run, reference=None) -> float:
    """End of the transient as ``claims.metrics`` measures it: ω within 1 % of its initial
    error from the same run started without that error (first revolution), for good.
    Remembered per parameter set (a run is a function of its parameters).  ``reference``: that
    run if made already (``claims.unperturbed(run)``); used when its parameters are the ones
    this would run, else made here."""
    try:
        return _TRANSIENTS[run.params]
    except (KeyError, TypeError):
        pass
    from workbench.study.analysis import transient_end
    from workbench.study.claims import _omega_target_B
    from workbench.study.simulate import simulate

    p = run.params
    span = min(run.rev_s, float(run.t_s[-1]))
    if span < 10 * p.step_first_rev_s:
        value = float(run.t_s[0])
    else:
        wanted = p.replace(omega0_deg_s=tuple(np.degrees(_omega_target_B(run))), duration_s=span)
        ref = reference if reference is not None and reference.params == wanted else simulate(wanted)
        cols = ["omega1_deg_s", "omega2_deg_s", "omega3_deg_s"]
        n = min(len(ref.t_s), len(run.t_s))   # the first revolution: only these rows are read
        dev = np.linalg.norm(np.radians(run.columns(cols, 0, n).to_numpy() - ref.columns(cols, 0, n).to_numpy()),
                             axis=1)
        value = transient_end(run.t_s[:n], dev)
    try:
        _TRANSIENTS[run.params] = value
    except TypeError:
        pass
    return value

MAX_POINTS = 5000   # per line on the panels в, г (the rest of the run)
DPI = 120
PNG_COMPRESS_LEVEL = 2   # zlib level: ~10 % larger files than the default 6, encoded in half the time
MODE_TEXT = {"solar": "solar orientation", "orbital": "orbital orientation"}


def window_length_text(lengths_s) -> str:
    """How long panels в, г run for runs whose rest after the first revolution lasts
    ``lengths_s`` (t_end − one revolution, s), 3 digits in the largest unit each fills: "2 days"
    (the paper's runs, its "following two days of flight", §2, §3), "29.9 days", "58 min"; runs
    of different lengths in one view give the range, "2–29.9 days", "58 min–2 days".  At most
    18 characters (each number at most 4): a tab name "в: next …" fits the tab bar
    (``style.TAB_CHARS``)."""
    lengths = sorted(max(float(x), 0.0) for x in lengths_s) or [0.0]

    def text(x):
        unit_s, unit = next((u for u in ((86400.0, "days"), (3600.0, "h"), (60.0, "min")) if x >= u[0]), (1.0, "s"))
        v = x / unit_s
        number = f"{v:.3g}" if v < 1000 else f"{v:.0f}"            # no "1e+03"
        return number, "day" if (number, unit) == ("1", "days") else unit

    (lo, lo_unit), (hi, hi_unit) = text(lengths[0]), text(lengths[-1])
    if (lo, lo_unit) == (hi, hi_unit):
        return f"{hi} {hi_unit}"
    if lo_unit == hi_unit or (lo_unit, hi_unit) == ("day", "days"):
        return f"{lo}–{hi} {hi_unit}"
    return f"{lo} {lo_unit}–{hi} {hi_unit}"


def _panel(panel) -> str:
    if isinstance(panel, str) and panel in _ALIASES:
        return _ALIASES[panel]
    raise ValueError(f"panel={panel!r} is not one of 'а', 'б', 'в', 'г' "
                     "(Cyrillic, as in the paper) or the Latin 'a', 'b', 'v', 'g'")


def decimate_minmax(x, y, max_points=MAX_POINTS):
    """(x, y) cut to at most ``max_points`` samples keeping each bucket's min and max, in order.

    Returns the inputs unchanged when they are short enough.  NaN samples are kept where
    ``argmin``/``argmax`` find them, so gaps stay visible.
    """
    if max_points < 4:
        raise ValueError(f"max_points={max_points} must be >= 4")
    x, y = np.asarray(x), np.asarray(y)
    n = len(y)
    if n <= max_points:
        return x, y
    n_buckets = (max_points - 2) // 2
    k = -(-n // n_buckets)                 # samples per bucket (ceil)
    n_buckets = -(-n // k)
    pad = n_buckets * k - n
    yp = np.concatenate([y, np.repeat(y[-1:], pad)]).reshape(n_buckets, k)
    base = np.arange(n_buckets) * k
    lo, hi = base + yp.argmin(axis=1), base + yp.argmax(axis=1)
    idx = np.unique(np.concatenate([[0, n - 1], np.minimum(lo, n - 1), np.minimum(hi, n - 1)]))
    return x[idx], y[idx]


def unwrap_deg(deg):
    """An angle series drawn without its ±180° jumps (the table keeps angles in (−180°, 180°]):
    unwrapped (each step taken the short way round), then moved by whole turns so that its median
    lies in (−175°, 185°] (δ of the orbital mode about 180° stays there).  A series without jumps
    is returned unchanged, bit for bit.  The recordings draw their angles the same way."""
    deg = np.asarray(deg, dtype=float)
    ok = np.isfinite(deg)
    if ok.sum() < 2 or np.abs(np.diff(deg[ok])).max() <= 180.0:
        return deg
    out = deg.copy()
    out[ok] = np.unwrap(deg[ok], period=360.0)
    turns = np.ceil((np.median(out[ok]) - 185.0) / 360.0)
    return out - 360.0 * turns if turns else out


_rewrap = unwrap_deg


def _angles(mode):
    """(column, symbol) of the four angles drawn: δ′ in solar mode, δ in orbital mode."""
    delta = ("delta_deg", "δ") if mode == "orbital" else ("delta_prime_deg", "δ′")
    return [("gamma_deg", "γ"), delta, ("beta_deg", "β"), ("theta_deg", "ϑ")]


COLUMNS = ("gamma_deg", "delta_prime_deg", "delta_deg", "beta_deg", "theta_deg", "omega1_deg_s",
           "omega2_deg_s", "omega3_deg_s", "b1_m_s2", "b2_m_s2", "b3_m_s2", "b_norm_m_s2", "H1_Nms",
           "H2_Nms", "H3_Nms", "H_norm_Nms", "Hdot1_Nm", "Hdot2_Nm", "Hdot3_Nm", "Hdot_norm_Nm")


@dataclasses.dataclass(frozen=True, eq=False)
class PanelData:
    """What the panels need of a run, as plain arrays: picklable and light (no ``Params``, no
    pandas), so another process can draw the figures (``figure_worker``).  ``figure`` and
    ``save_paper_figures`` take it in place of a ``Run``."""
    orbit: str
    mode: str
    rev_s: float
    transient_s: float          # the end of the transient, as ``transient_s(run)`` measures it
    t_s: np.ndarray
    columns: dict               # name in COLUMNS -> float64 array beside t_s

    @classmethod
    def of(cls, run, transient: float | None = None) -> "PanelData":
        df = run.df
        return cls(run.params.orbit_name, run.params.mode, float(run.rev_s),
                   float(transient_s(run) if transient is None else transient), df.index.to_numpy(),
                   {c: df[c].to_numpy() for c in COLUMNS if c in df.columns})


def _data(run, panel) -> PanelData:
    """``run`` as PanelData; the transient (a reference run) only for the first-revolution panels."""
    if isinstance(run, PanelData):
        return run
    return PanelData.of(run, None if panel in "аб" else float("nan"))


def _title(data: PanelData, panel: str) -> str:
    orbit, mode = data.orbit, data.mode
    num = PAPER_FIGURES.get((orbit, mode))
    # "Fig. 1, panel б": run together, "1б" reads as "16" in the default font
    head = f"Fig. {num}, panel {panel}" if num else f"Panel {panel} (no figure in the paper)"
    what = ("transient (first revolution)" if panel in "аб"
            else f"the following {window_length_text([data.t_s[-1] - data.rev_s])} (after the first revolution)")
    subject = ("attitude, angular velocity and micro-acceleration b at P (µm/s²)" if panel in "ав"
               else "angular momentum of the gyro system")
    return f"{head} — orbit {orbit}, {MODE_TEXT.get(mode, mode)}: {what}\n{subject}"


def _window(data: PanelData, panel: str):
    """(selected samples, time scale, x label, decimate) of a panel's time window."""
    sel = data.t_s < data.rev_s if panel in "аб" else data.t_s >= data.rev_s
    if panel in "аб":
        return sel, 60.0, "t (min)", False
    return sel, 3600.0, "t (h)", True


def _plot(ax, t, y, decimate, **kw):
    x = t
    if decimate:
        x, y = decimate_minmax(t, y)
    return ax.plot(x, y, **kw)[0]


def _legend(ax, handles):
    # above the axes' top centre: the off-scale note holds the top right corner, the axis
    # multiplier ("1e−4") the top left
    ax.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=len(handles),
              frameon=False, fontsize=9, handlelength=1.6, columnspacing=1.2, borderaxespad=0.1)


def _style(ax):
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.tick_params(labelsize=9)
    fmt = ax.yaxis.get_major_formatter()
    if hasattr(fmt, "set_powerlimits"):
        fmt.set_powerlimits((-3, 4))
        fmt.set_useOffset(False)       # "−168.0", never "+1.68e2" above the axis


def _steady_limits(ax, t, ys, t_from, unit):
    """y limits from the samples at t >= t_from (plus MARGIN); a note when earlier ones go off scale."""
    late = t >= t_from
    if not late.any():
        return
    vals = np.concatenate([np.asarray(y)[late] for y in ys])
    vals = vals[np.isfinite(vals)]
    if len(vals) == 0:
        return
    lo, hi = float(vals.min()), float(vals.max())
    pad = MARGIN * max(hi - lo, 1e-9 * max(abs(lo), abs(hi)), 1e-300)
    ax.set_ylim(lo - pad, hi + pad)
    early = np.concatenate([np.asarray(y)[~late] for y in ys])
    early = early[np.isfinite(early)]
    if len(early) and (early.max() > hi + pad or early.min() < lo - pad):
        peak = early[np.argmax(np.abs(early))]
        # above the axes' top right corner, where no curve can cross it
        ax.text(1.0, 1.015, f"start-up peak {peak:.4g} {unit} off scale", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=8, color="0.3", clip_on=False)


SPLIT_RATIO = 20.0   # a strip's span over a series' span above this: the series gets its own strip


BOUNDS_BLOCK = 65536     # values looked at a time by finite_bounds


def finite_bounds(arrays):
    """(min, max) of the finite values of ``arrays`` as floats (None if there are none), read a
    block at a time: no copy of a whole series (a 30-day run's column is 2 MB, a strip's 8 MB;
    a recording's layout takes hundreds of these)."""
    lo = hi = None
    for a in arrays:
        a = np.asarray(a)
        if a.ndim != 1:
            a = a.reshape(-1)
        for i in range(0, len(a), BOUNDS_BLOCK):
            blk = a[i:i + BOUNDS_BLOCK]
            ok = np.isfinite(blk)
            if not ok.all():
                blk = blk[ok]
                if len(blk) == 0:
                    continue
            b_lo, b_hi = float(blk.min()), float(blk.max())
            lo = b_lo if lo is None else min(lo, b_lo)
            hi = b_hi if hi is None else max(hi, b_hi)
    return None if lo is None else (lo, hi)


def finite_span(arrays):
    """max − min of the finite values of ``arrays`` (0 if there are none)."""
    bounds = finite_bounds(arrays)
    return 0.0 if bounds is None else bounds[1] - bounds[0]


def group_by_scale(arrays, ratio=SPLIT_RATIO):
    """Indices of ``arrays`` split into strips in which no series is flat beside the others:
    greedily, in order, a series joins the first strip whose span over every member's stays
    ≤ ``ratio`` (spans over finite values)."""
    strips: list[list[int]] = []
    for k in range(len(arrays)):
        for strip in strips:
            members = strip + [k]
            total = finite_span([arrays[m] for m in members])
            if all(total <= ratio * max(finite_span([arrays[m]]), 1e-300) for m in members):
                strip.append(k)
                break
        else:
            strips.append([k])
    return strips


_VECTORS = {  # quantity: (columns, labels, unit, symbol, factor)
    "omega": (["omega1_deg_s", "omega2_deg_s", "omega3_deg_s"], ["ω₁", "ω₂", "ω₃"], "deg/s", "ω", 1.0),
    "b": (["b1_m_s2", "b2_m_s2", "b3_m_s2", "b_norm_m_s2"], ["b₁", "b₂", "b₃", "|b|"], "µm/s²", "b", UM_S2_PER_M_S2),
    "H": (["H1_Nms", "H2_Nms", "H3_Nms", "H_norm_Nms"], ["H₁", "H₂", "H₃", "|H|"], "N·m·s", "H", 1.0),
    "Hdot": (["Hdot1_Nm", "Hdot2_Nm", "Hdot3_Nm", "Hdot_norm_Nm"], ["Ḣ₁", "Ḣ₂", "Ḣ₃", "|Ḣ|"], "N·m", "Ḣ", 1.0),
}


def _new_figure(motion: bool):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(8.5, 11.0 if motion else 6.6), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def figure(run, panel) -> Figure:
    """Panel "а", "б", "в" or "г" (or "a", "b", "c", "d") of ``run``'s paper figure (``run``: a
    ``Run`` or its ``PanelData``)."""
    panel = _panel(panel)
    data = _data(run, panel)
    sel, scale, xlabel, decimate = _window(data, panel)
    t = data.t_s[sel] / scale
    first = panel in "аб"
    t_from = data.transient_s / scale if first else -np.inf
    motion = panel in "ав"
    late = t >= t_from
    col = lambda name: data.columns[name][sel]   # noqa: E731
    # strips: (series as (y, label, colour, width), unit, y label, is b)
    strips, heights = [], []
    if motion:
        for i, (name, sym) in enumerate(_angles(data.mode)):
            y = col(name)
            strips.append(([(unwrap_deg(y), sym, f"C{i}", 0.9)], "deg", f"{sym} (deg)", False))
            heights.append(1.0)
    for q in (("omega", "b") if motion else ("H", "Hdot")):
        cols, labels, unit, sym, factor = _VECTORS[q]
        ys = [col(c) * factor for c in cols]
        for group in group_by_scale([y[late] for y in ys] if late.any() else ys):
            series = [(ys[k], labels[k], "k" if labels[k].startswith("|") else f"C{k}",
                       1.3 if labels[k].startswith("|") else 0.9) for k in group]
            name = sym if len(group) == len(cols) or len(group) > 1 else labels[group[0]]
            strips.append((series, unit, f"{name} ({unit})", q == "b"))
            heights.append(1.8 if len(group) > 1 else 1.1)
    fig = _new_figure(motion)
    axes = list(np.atleast_1d(fig.subplots(len(strips), 1, sharex=True,
                                           gridspec_kw={"height_ratios": heights})))
    for ax, (series, unit, ylabel, is_b) in zip(axes, strips):
        hs = [_plot(ax, t, y, decimate, lw=w, color=c, label=lab) for y, lab, c, w in series]
        if len(series) > 1:
            _legend(ax, hs)
        ax.set_ylabel(ylabel, fontsize=10)
        _style(ax)
        if is_b:
            ug = ax.secondary_yaxis("right", functions=(lambda x: x / G0_M_S2, lambda x: x * G0_M_S2))
            ug.set_ylabel("µg", fontsize=10)
            ug.tick_params(labelsize=9)
            ug.yaxis.get_major_formatter().set_useOffset(False)
        if first:
            _steady_limits(ax, t, [y for y, *_ in series], t_from, unit)
    axes[-1].set_xlabel(xlabel, fontsize=10)
    if len(t):
        axes[-1].set_xlim(t[0], t[-1])
    else:
        axes[0].text(0.5, 0.5, "no data in this time window", transform=axes[0].transAxes,
                     ha="center", va="center")
    fig.suptitle(_title(data, panel), fontsize=11)
    if motion:
        fig.subplots_adjust(left=0.12, right=0.90, bottom=0.05, top=0.92, hspace=0.36)   # room for the µg axis
    else:
        fig.subplots_adjust(left=0.12, right=0.97, bottom=0.08, top=0.87, hspace=0.36)
    return fig


def file_stem(orbit: str, mode: str) -> str:
    """'fig1' for the paper's runs, 'orbitI_orbital_' for the others."""
    num = PAPER_FIGURES.get((orbit, mode))
    return f"fig{num}" if num else f"orbit{orbit}_{mode}_"


def save_paper_figures(runs: dict, out_dir, panels=PANELS) -> list[Path]:
    """Write the four panels (or those in ``panels``) of every run in ``runs`` ({(orbit, mode):
    Run or PanelData}) as PNGs.

    Names: ``fig<N><a|b|c|d>.png`` for the paper's panels а–г (``fig1a.png`` … ``fig3d.png``),
    ``orbit<O>_<mode>_<a|b|c|d>.png`` for the others (``orbitI_orbital_a.png`` …).  Each PNG is
    written to a temporary file beside it and renamed over it, so an interrupted run never
    leaves a corrupt PNG.  Returns the paths written, in order.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for (orbit, mode), run in runs.items():
        stem = file_stem(orbit, mode)
        wanted = [_panel(p) for p in panels]
        data = _data(run, "а" if {"а", "б"} & set(wanted) else "в")
        for panel in wanted:
            path = out_dir / f"{stem}{LATIN[panel]}.png"
            fig = figure(data, panel)   # dropped afterwards, not cleared: clearing costs a third of a draw
            with atomic.atomic_target(path) as tmp:
                fig.savefig(tmp, format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
            paths.append(path)
    return paths


# --- momentum management (docs/model.md §14.6): managed against unmanaged ------------------------
MOMENTUM_KINDS = {"H": "|H|, the wheels' angular momentum (N·m·s)",
                  "angle": {"solar": "ψ, turn about the array normal (deg)", "orbital": "θ, pitch bias (deg)"}}
MOMENTUM_ANGLE = {"solar": "ψ", "orbital": "θ"}
MOMENTUM_FINDING = {   # what the 30-day runs show (docs/model.md §14.3, §14.6)
    "solar": "the turn ψ about the array normal commands one component of H only: "
             "for this satellite it cannot bound |H| (§14.3)",
    "orbital": "the torque-equilibrium pitch bias, held by a feedback on H, keeps |H| bounded (§14.4)"}


def _momentum_label(run) -> str:
    p = run.params
    extra = ", Ox2 = −OX2" if p.mode == "orbital" and tuple(p.orbital_signs)[1] < 0 else ""
    return f"orbit {p.orbit_name}{extra}, momentum {p.momentum}"


def momentum_figure(runs, kind) -> Figure:
    """``kind`` "H": |H| of the runs of one mode (momentum none and limit) over the whole run, in
    days, with the wheel capacity as a labelled line; "angle": the commanded angle (ψ in solar
    mode, the pitch bias θ in orbital; 0 for an unmanaged run).  One colour per orbit, the managed
    run a darker shade of it (``style``)."""
    from workbench.output import style
    if kind not in MOMENTUM_KINDS:
        raise ValueError(f"kind={kind!r} must be one of {sorted(MOMENTUM_KINDS)}")
    runs = list(runs)
    modes = {r.params.mode for r in runs}
    if len(modes) != 1:
        raise ValueError(f"runs: one attitude mode per figure, got {sorted(modes)}")
    mode = modes.pop()
    orbits = [r.params.orbit_name for r in runs]
    fig = _new_figure(False)
    fig.set_size_inches(9.0, 4.8)
    ax = fig.subplots()
    days = 0.0
    for run, o, k in zip(runs, orbits, style.shades_in_order(orbits)):
        t = run.t_s / 86400.0
        days = max(days, float(t[-1]))
        if kind == "H":
            y = run.columns(["H_norm_Nms"]).to_numpy()[:, 0]
        elif run.momentum_log is not None:
            y = run.columns(["momentum_angle_deg"]).to_numpy()[:, 0]
        else:
            y = np.zeros_like(t)
        x, y = decimate_minmax(t, y)
        # the unmanaged run wide and the managed one thin over it: both show where they coincide
        ax.plot(x, y, lw=2.4 if k == 0 else 1.0, color=style.mpl_color(style.orbit_color(o, k)),
                label=_momentum_label(run))
    if kind == "H":
        cap = max(float(r.params.capacity_Nms) for r in runs)
        ax.axhline(cap, color="0.25", lw=1.0, ls="--", label=f"wheel capacity {cap:g} N·m·s")
        ax.set_ylabel("|H| (N·m·s)")
        ax.set_ylim(bottom=0.0)
        title = f"|H| with and without momentum management, {MODE_TEXT[mode]}"
    else:
        sym = MOMENTUM_ANGLE[mode]
        ax.set_ylabel(MOMENTUM_KINDS["angle"][mode])
        title = f"{sym}, the commanded angle of momentum management, {MODE_TEXT[mode]}"
    ax.set_xlabel("t since the epoch (days)")
    ax.set_xlim(0.0, days)
    _style(ax)
    ax.set_title(MOMENTUM_FINDING[mode], fontsize=8.5, color="0.3")
    ax.legend(fontsize=8, loc="upper left", frameon=True, framealpha=0.85)
    fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.12, top=0.87)
    return fig


def save_momentum_figures(runs_by_mode: dict, out_dir) -> list[Path]:
    """``momentum_H_<mode>.png`` and ``momentum_angle_<mode>.png`` for each {mode: runs} in
    ``out_dir``, each written beside its target and renamed over it (never a corrupt PNG)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for mode, runs in runs_by_mode.items():
        for kind in MOMENTUM_KINDS:
            path = out_dir / f"momentum_{kind}_{mode}.png"
            fig = momentum_figure(runs, kind)
            with atomic.atomic_target(path) as tmp:
                fig.savefig(tmp, format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
            paths.append(path)
    return paths

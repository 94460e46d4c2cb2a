"""Figures of a campaign (docs/model.md §13): the figures of merit against the date, one line per
mode, and the compartment map of max|b| on a plane of the cylinder.

Like ``figures.py``: :class:`matplotlib.figure.Figure` objects with an Agg canvas, no ``pyplot``;
PNGs written beside and renamed over their final names (``atomic``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from workbench import atomic
from workbench.study import merit
from workbench.dynamics.orbit import ORBIT_I, ORBIT_II
from workbench.output import style

DPI = 120
UG = merit.MICRO_G_M_S2
# (column, axis label, divisor, (reference line in the plotted unit, its label) or None)
# The ISS quasi-steady requirement (both criteria) leads; the magnitude-only share beside it.
PANELS = (
    ("vol_frac_iss", "compartment ISS-compliant\n(|b| ≤ 1 µg and perp ≤ 0.2 µg; share)", 1.0, (0.5, "half")),
    ("vol_frac_le_1ug", "compartment |b| ≤ 1 µg only (share)", 1.0, (0.5, "half")),
    ("pt0_b_max_m_s2", "max|b| at P (µg)", UG, (1.0, "ISS limit 1 µg")),
    ("pt0_perp_max_m_s2", "max perp part at P (µg)", UG, (0.2, "ISS limit 0.2 µg")),
    ("pt0_b_p95_m_s2", "95th percentile |b| at P (µg)", UG, (1.0, "ISS limit 1 µg")),
    ("H_rate_Nms_per_day", "H accumulation (N·m·s/day)", 1.0, None),
    ("H_days_to_capacity", f"days to wheel capacity\n(over {style.DAYS_SHOWN_MAX:g}: at {style.DAYS_SHOWN_MAX:g})", 1.0, None),
    ("H_max_Nms", "max|H| (N·m·s)", 1.0, None),
    ("array_power_frac", "array power fraction", 1.0, None),
)
CLIPPED = {"H_days_to_capacity": style.DAYS_SHOWN_MAX}
DASHES = {"none": "-", "limit": "--"}   # the momentum axis: the managed runs dashed


def _series(ok):
    """[(label, mode, momentum, rows)]: one line per mode, and per momentum value where the
    campaign holds several (the recording's ``campaign_modes`` labels), a darker shade for the
    second value of a mode."""
    several = "momentum" in ok and ok["momentum"].nunique() > 1
    out = []
    for mode, g in ok.groupby("mode"):
        for k, (mm, gm) in enumerate(g.groupby("momentum", sort=False) if several else [("none", g)]):
            out.append((mode + (f", momentum {mm}" if several else ""), mode, mm, k, gm))
    return out
PAPER_EPOCHS = {"orbit I": ORBIT_I.epoch_utc, "orbit II": ORBIT_II.epoch_utc}


def _dates(table):
    return pd.to_datetime(table["epoch_utc"].str.rstrip("Z"))


def merit_vs_date(table: pd.DataFrame, panels=PANELS) -> Figure:
    """One axis per (column, label, divisor, line) against the epoch's date, one line per mode
    and momentum value (the managed runs dashed and darker; the runs with status 'ok', in date order; the recording's colours, ``style.MODE_COLORS``)
    over the campaign's span only; the paper's epochs dotted where they fall in it, reference
    lines dashed; every line labelled in a legend; a title naming the span."""
    ok = table[table["status"] == "ok"].assign(date=lambda t: _dates(t)).sort_values("date")
    missing = [p[0] for p in panels if p[0] not in ok.columns]
    if missing:
        raise ValueError(f"table has no column(s) {missing}")
    n = len(panels)
    ncol = min(3, n)
    nrow = -(-n // ncol)
    fig = Figure(figsize=(4.4 * ncol, 3.1 * nrow), dpi=100)
    FigureCanvasAgg(fig)
    axs = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, squeeze=False)).ravel()
    first, last = ok["date"].min(), ok["date"].max()
    pad = max((last - first) * 0.03, pd.Timedelta(hours=12))
    for ax, (col, label, scale, line) in zip(axs, panels):
        for name, mode, mm, k, g in _series(ok):
            y = g[col].to_numpy(np.float64) / scale
            if col in CLIPPED:
                y = np.minimum(y, CLIPPED[col])
            ax.plot(g["date"], y, DASHES.get(mm, "-"), marker="." if len(g) < 40 else None, lw=1, ms=4,
                    label=name, color=style.mpl_color(style._shade(style.mode_color(mode), style.SHADES[k][0])))
        if line is not None:
            ax.axhline(line[0], ls="--", lw=0.8, color="k", label=line[1])
        for name, t in PAPER_EPOCHS.items():
            when = pd.Timestamp(t.rstrip("Z"))
            if first - pad <= when <= last + pad:
                ax.axvline(when, ls=":", lw=0.8, color="grey", label=f"{name}'s epoch")
        ax.set_xlim(first - pad, last + pad)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    for ax in axs[n:]:
        ax.set_visible(False)
    days = (last - first).total_seconds() / 86400
    fig.suptitle(f"Figures of merit at each epoch: {first:%Y-%m-%d} to {last:%Y-%m-%d} "
                 f"({ok['epoch_utc'].nunique()} epochs over {days:.0f} days)", fontsize=11)
    for ax in axs:
        for lab in ax.get_xticklabels():
            lab.set_rotation(30)
            lab.set_ha("right")
    fig.tight_layout()
    return fig


def compartment_plane(run, x3_m=0.0, n1=74, n2=22):
    """max|b| over the steady part on the plane x3 = x3_m inside the cylinder: (X1, X2, B) with B in
    m/s², NaN outside the hull."""
    sat = run.params.satellite
    if abs(x3_m) >= sat.R_m:
        raise ValueError(f"x3_m={x3_m} must be within ±R = ±{sat.R_m} m")
    half = np.sqrt(sat.R_m**2 - x3_m**2)
    x1 = np.linspace(sat.z_c_m - sat.L_m / 2, sat.z_c_m + sat.L_m / 2, n1)
    x2 = np.linspace(-half, half, n2)
    X1, X2 = np.meshgrid(x1, x2, indexing="ij")
    pts = np.column_stack([X1.ravel(), X2.ravel(), np.full(X1.size, x3_m)])
    bmax, _ = run.field_stats(pts)
    return X1, X2, bmax.reshape(X1.shape)


def compartment_map(run, x3_m=0.0, threshold_m_s2=UG, title=None) -> Figure:
    """The map of max|b| (µg) on the plane x3 = x3_m, the threshold's contour, the region where
    the part perpendicular to the orbital average exceeds the ISS's 0.2 µg (hatched: there the
    combined requirement fails whatever |b|), P and the quietest point of the plane."""
    X1, X2, B = compartment_plane(run, x3_m)
    pts = np.column_stack([X1.ravel(), X2.ravel(), np.full(X1.size, x3_m)])
    perp = merit.run_perp_field(run, pts).reshape(X1.shape)
    fig = Figure(figsize=(9, 3.4), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    im = ax.pcolormesh(X1, X2, B / UG, shading="auto", cmap="viridis")
    if B.min() < threshold_m_s2 < B.max():
        ax.contour(X1, X2, B, levels=[threshold_m_s2], colors="w", linewidths=1.2)
    fails = np.where(np.isfinite(perp), perp > merit.ISS_PERP_LIMIT_M_S2, True).astype(float)
    if fails.max() > 0:
        ax.contourf(X1, X2, fails, levels=[0.5, 1.5], colors="none", hatches=["////"])
    k = np.unravel_index(np.argmin(B), B.shape)
    ax.plot(X1[k], X2[k], "r+", ms=10)
    p = run.params.points_B_m[0]
    ax.plot(p[0], p[1], "wo", ms=4)
    ax.text(p[0], p[1], " P", color="w")
    ax.set(xlabel="x1 (m)", ylabel="x2 (m)", aspect="equal",
           title=title or f"{run.params.mode}, {run.params.initial_state.epoch_utc[:10]}: "
                          f"max|b| (µg) on x3 = {x3_m:g} m; white: {threshold_m_s2 / UG:g} µg; "
                          f"hatched: perp > 0.2 µg")
    fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    return fig


def _save(fig, path):
    try:
        with atomic.atomic_target(path) as tmp:
            fig.savefig(tmp, format="png", dpi=DPI)
    finally:
        fig.clear()
    return Path(path)


def save_campaign_figures(table: pd.DataFrame, out_dir, runs=None) -> list[Path]:
    """``campaign_merit.png`` (the figures of merit against the date) and, for every run in
    ``runs`` ({name: Run}), ``campaign_map_<name>.png``.  Returns the paths written."""
    out_dir = Path(out_dir)
    paths = [_save(merit_vs_date(table), out_dir / "campaign_merit.png")]
    for name, run in (runs or {}).items():
        paths.append(_save(compartment_map(run), out_dir / f"campaign_map_{name}.png"))
    return paths

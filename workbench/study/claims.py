"""The paper's claims (docs/model.md §7) evaluated on finished runs: claim, measured value, holds or not.

A faithful model need not confirm every claim; the report says which hold and by how much,
and nothing here is tuned to make a claim pass.
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd

from workbench.study import analysis, merit
from workbench.study.simulate import Params, Run, ox2_facing_sun, simulate

B_LIMIT_M_S2 = 1e-5          # paper, abstract and §§2–3
FREQ_TOL = 0.03              # relative, on the dominant frequency of b
SOLAR_XI_SWEEP = (0.05, 0.1, 0.2, 0.4)      # paper §2: 0.2; "weak dependence for ξ > 0.1"
ORBITAL_XI_SWEEP = (0.002, 0.005, 0.01, 0.02)  # paper §3: 0.005; "weak for ξ > 0.005"
WEAK_REL = 0.25              # "weak dependence": < 25 % change over the upper part of a sweep
FLAT_REL = 0.05              # "practically independent": < 5 % change over a sweep spanning 8× in ξ


def _omega_target_B(run: Run):
    """Target angular velocity in body axes: 0 (solar) or (0, ±ω0, 0) (orbital)."""
    if run.params.mode == "solar":
        return np.zeros(3)
    return np.array([0.0, run.params.orbital_signs[1] * run.omega0_rad_s, 0.0])


def unperturbed(run: Run) -> Run:
    """The same run over its first revolution (or all of it, if shorter) started without the
    initial angular-velocity error."""
    target = np.degrees(_omega_target_B(run))
    p = run.params
    span = float(min(run.rev_s, run.t_s[-1]))
    return simulate(p.replace(omega0_deg_s=tuple(target), duration_s=span,
                              step_first_rev_s=min(p.step_first_rev_s, span),
                              step_after_s=min(p.step_after_s, span)))


# How much run each metric needs (measured on the paper's runs, docs/model.md §7):
# * max|b|, the region b sweeps, max|H|, max|Ḣ|, mean and max ϑ, max|β| and the accumulation rate (merit.H_rate_Nms_per_day) are
#   taken over the steady part (after the first revolution) and need at least STEADY_MIN_REV
#   revolutions of it: b, H, ϑ vary with the orbit, so less than a revolution sees only part of a
#   cycle (over one steady revolution max|b| and the region are within 0.5 % of their 2-day values).
# * the dominant frequency of b needs FREQUENCY_MIN_REV steady revolutions: a record T long
#   resolves about 1/T; on orbit II (orbital) the f_orb peak reads 1.41, 0.96 and 0.995 f_orb
#   after 1, 2 and 3 revolutions, on orbit I (solar) the 2 f_orb peak 1.91, 1.9995, 1.9997.
# * the transient needs the run to last until the rate deviation from the unperturbed run has
#   settled (below 1 % of its initial value, to the end of the compared first revolution);
#   otherwise it has not ended within the run and is not reported.
STEADY_MIN_REV = 1.0
FREQUENCY_MIN_REV = 3.0
STEADY_METRICS = ("max_b_m_s2", "b_region_m_s2", "max_H_Nms", "H_rate_Nms_per_day", "max_Hdot_Nm",
                  "theta_mean_deg", "theta_max_deg", "beta_max_abs_deg")


class Metrics(dict):
    """metrics() result: name → value (NaN where the run cannot support it); ``missing`` maps
    each such name to the reason."""

    def __init__(self, values, missing=None):
        super().__init__(values)
        self.missing = dict(missing or {})


def metrics_bytes(steady_rows: float) -> float:
    """Peak memory (bytes) of ``metrics`` on a run with ``steady_rows`` rows after the first
    revolution: the spectrum of b (analysis.dominant_frequency pads the series 8× to nfft, a
    power of two: its spectrum, power and their sum, 16 B per point, and numpy's FFT plan and work
    buffer, ~15 B) and the series it is made from (b, t, the uniform resampling, the window:
    ~80 B a row).  A 30-day solar run at 10 s (259 000 steady rows): 88 MB, against 80 MB
    measured (46 MB of numpy arrays by tracemalloc, ~34 MB in the FFT).  At most
    simulate.SUMMARY_BYTES_PER_ROW per row (what the CLI's memory check counts)."""
    nfft = 2.0 ** math.ceil(math.log2(max(8.0 * steady_rows, 16.0)))
    return 32.0 * nfft + 80.0 * steady_rows


def metrics(run: Run, reference: Run | None = None) -> Metrics:
    """The numbers the claims are judged on (steady part = after the first revolution).

    Transient: the paper's transient is the damping of the initial angular-velocity error, so
    it ends when ω has come within 1 % of that error of the unperturbed run (``reference``,
    made by ``unperturbed`` if not given) and stays there.

    A run too short for a metric (see STEADY_MIN_REV, FREQUENCY_MIN_REV above) gets NaN for it
    and the reason in ``.missing``; runs of any length are accepted.
    """
    omega = ["omega1_deg_s", "omega2_deg_s", "omega3_deg_s"]
    t_all = run.t_s
    first = int(np.searchsorted(t_all, run.rev_s))   # the steady part: t >= rev
    steady_rev = max(run.t_s[-1] - run.rev_s, 0.0) / run.rev_s
    missing = {}
    nan = float("nan")
    out = dict.fromkeys(("max_b_m_s2", "b_region_m_s2", "f_b_over_f_orb", "max_H_Nms",
                         "H_rate_Nms_per_day", "max_Hdot_Nm", "transient_s", "transient_rev",
                         "theta_mean_deg", "theta_max_deg", "beta_max_abs_deg"), nan)
    f_orb = run.omega0_rad_s / (2 * math.pi)
    have = f"the run has {steady_rev:.2f} after the first revolution"
    if steady_rev >= STEADY_MIN_REV:
        # only the columns the metrics use, a few at a time (a long, streamed run reads just
        # these from its file, and never holds them all at once)
        col = lambda name: run.columns([name], first)[name]
        st = run.columns(["b1_m_s2", "b2_m_s2", "b3_m_s2"], first)
        t_st, b = st.index.to_numpy(), st.to_numpy()
        del st
        out["b_region_m_s2"] = analysis.swept_region_size(b)
        if steady_rev >= FREQUENCY_MIN_REV:
            out["f_b_over_f_orb"] = analysis.dominant_frequency(t_st, b, f_max_hz=10 * f_orb) / f_orb
        del b
        out["H_rate_Nms_per_day"] = merit.H_rate_Nms_per_day(
            t_st, run.columns(["H1_Nms", "H2_Nms", "H3_Nms"], first).to_numpy())[0]
        theta = col("theta_deg")
        out.update({
            "max_b_m_s2": float(col("b_norm_m_s2").max()),
            "max_H_Nms": float(col("H_norm_Nms").max()),
            "max_Hdot_Nm": float(col("Hdot_norm_Nm").max()),
            "theta_mean_deg": float(theta.mean()),
            "theta_max_deg": float(theta.max()),
            "beta_max_abs_deg": float(col("beta_deg").abs().max()),
        })
        del theta
    else:
        missing.update({k: f"needs >= {STEADY_MIN_REV:g} revolution after the first; {have}"
                        for k in STEADY_METRICS})
    if steady_rev < FREQUENCY_MIN_REV:
        missing["f_b_over_f_orb"] = f"needs >= {FREQUENCY_MIN_REV:g} revolutions after the first; {have}"
    reference = unperturbed(run) if reference is None else reference
    n = min(len(reference.t_s), len(t_all))
    ref, own = reference.columns(omega, 0, n), run.columns(omega, 0, n)
    t = t_all[:n]
    same = np.isclose(t, ref.index.to_numpy(), rtol=0.0, atol=1e-6)  # compare like instants
    dev = np.linalg.norm(np.radians(own.to_numpy() - ref.to_numpy()), axis=1)[same]
    if len(dev) >= 2 and abs(dev[-1]) <= 0.01 * abs(dev[0]):
        out["transient_s"] = analysis.transient_end(t[same], dev)
        out["transient_rev"] = out["transient_s"] / run.rev_s
    else:
        why = (f"the rate error has not settled by t = {t[same][-1]:.0f} s" if len(dev) >= 2
               else "too few output times")
        missing["transient_s"] = missing["transient_rev"] = why
    return Metrics(out, missing)


def _row(claim, run, measured, criterion, holds):
    return {"claim": claim, "run": run, "measured": measured, "criterion": criterion,
            "holds": bool(holds)}


def claims_report(runs: dict, sweeps: dict | None = None, metrics_by_run: dict | None = None) -> pd.DataFrame:
    """Evaluate docs/model.md §7 on runs keyed (orbit, mode); ``sweeps`` maps mode → ``xi_sweep`` frame."""
    rows = []
    m = metrics_by_run or {k: metrics(r) for k, r in runs.items()}
    for (orbit, mode), x in m.items():
        name = f"orbit {orbit}, {mode}"
        rows.append(_row("|b| ≤ 1e-5 m/s² after the first revolution", name,
                         f"max|b| = {x['max_b_m_s2']:.3e} m/s²", "≤ 1.0e-05", x["max_b_m_s2"] <= B_LIMIT_M_S2))
        k = 2.0 if mode == "solar" else 1.0
        rows.append(_row(f"dominant frequency of b = {k:g} × orbital", name,
                         f"{x['f_b_over_f_orb']:.3f} × f_orb", f"{k:g} ± {FREQ_TOL:.0%}",
                         abs(x["f_b_over_f_orb"] / k - 1) <= FREQ_TOL))
        ratio = x["b_region_m_s2"] / x["max_b_m_s2"]
        if mode == "solar":
            rows.append(_row("region swept by b larger than max|b|", name,
                             f"{x['b_region_m_s2']:.3e} m/s² = {ratio:.2f} max|b|", "> 1 max|b|", ratio > 1))
            rows.append(_row("transient much shorter than a revolution", name,
                             f"{x['transient_s']:.0f} s = {x['transient_rev']:.3f} rev", "< 0.1 rev",
                             x["transient_rev"] < 0.1))
        else:
            rows.append(_row("region swept by b much smaller than max|b| (b ≈ const)", name,
                             f"{x['b_region_m_s2']:.3e} m/s² = {ratio:.3f} max|b|", "< 0.2 max|b|", ratio < 0.2))
            rows.append(_row("transient shorter than a revolution", name,
                             f"{x['transient_s']:.0f} s = {x['transient_rev']:.3f} rev", "< 1 rev",
                             x["transient_rev"] < 1))
            run = runs[(orbit, mode)]
            sign = run.params.orbital_signs[1]
            if orbit == "II":
                target = 90.0
                rows.append(_row(f"ϑ ≈ {target:g}° in orbital mode", name,
                                 f"mean ϑ = {x['theta_mean_deg']:.2f}° (max {x['theta_max_deg']:.2f}°)",
                                 f"{target:g}° ± 5°", abs(x["theta_mean_deg"] - target) <= 5.0))
            else:
                # The paper (§3): on orbit I "the normal to the light-sensitive side of the arrays
                # makes an angle of about 30° with s", power "rather substantial": the variant
                # whose Ox2 faces the Sun (Ox2 = −OX2 at φ = −64°).  Judged on that variant; a run
                # of the other one (the back to the Sun, ϑ ≈ 150°) is reported as such.
                st = run.df[run.df.index >= run.rev_s]
                cos_p = float(np.clip(np.cos(np.radians(st["theta_deg"].to_numpy())), 0, None).mean())
                faces = sign == ox2_facing_sun(run.params.initial_state)
                if faces:
                    rows.append(_row("ϑ ≈ 30° in orbital mode (light-sensitive side to the Sun, "
                                     "substantial power)", name,
                                     f"mean ϑ = {x['theta_mean_deg']:.2f}° (max {x['theta_max_deg']:.2f}°), "
                                     f"mean cos⁺ϑ = {cos_p:.2f} (Ox2 = {sign:+d}·OX2)",
                                     "30° ± 5° and mean cos⁺ϑ ≥ 0.5",
                                     abs(x["theta_mean_deg"] - 30.0) <= 5.0 and cos_p >= 0.5))
                else:
                    rows.append(_row("ϑ ≈ 150° in orbital mode (the arrays' back to the Sun: not the "
                                     "paper's variant, which is Ox2 facing the Sun, --ox2 auto)", name,
                                     f"mean ϑ = {x['theta_mean_deg']:.2f}° (max {x['theta_max_deg']:.2f}°), "
                                     f"Ox2 = {sign:+d}·OX2", "150° ± 5°",
                                     abs(x["theta_mean_deg"] - 150.0) <= 5.0))
    for mode in ("solar", "orbital"):
        if ("I", mode) in m and ("II", mode) in m and mode == "solar":
            a, b = m[("I", mode)], m[("II", mode)]
            rb = a["max_b_m_s2"] / b["max_b_m_s2"]
            rh = a["max_H_Nms"] / b["max_H_Nms"]
            rows.append(_row("orbits I and II differ little in b", "solar, I vs II",
                             f"max|b| ratio {rb:.3f}", "within 0.8 … 1.25", 0.8 <= rb <= 1.25))
            rows.append(_row("orbits I and II differ strongly in accumulated H", "solar, I vs II",
                             f"max|H| ratio {rh:.2f}", "> 2 or < 0.5", rh > 2 or rh < 0.5))
    for orbit in ("I", "II"):
        if (orbit, "solar") in m and (orbit, "orbital") in m:
            hs, ho = m[(orbit, "solar")]["H_rate_Nms_per_day"], m[(orbit, "orbital")]["H_rate_Nms_per_day"]
            rows.append(_row("orbital mode accumulates H slowly (slower than solar)", f"orbit {orbit}",
                             f"H_rate_Nms_per_day (fitted slope): orbital {ho:.1f}, solar {hs:.1f} N·m·s/day",
                             "orbital < solar", ho < hs))
    for mode, sw in (sweeps or {}).items():
        rows += _sweep_rows(mode, sw)
    return pd.DataFrame(rows)


def _sweep_point(base: Params, xi):
    # the attitude's dense rows are not needed for the metrics
    return metrics(simulate(base.replace(xi_1_s=float(xi)), keep_dense=False))


def xi_sweep(base: Params, xis, known: dict | None = None, *, pool=None) -> pd.DataFrame:
    """metrics() for each ξ, indexed by ξ (1/s); ``known`` maps ξ → metrics already computed.

    The runs share their orbit (simulate's orbit cache) and run side by side in threads (the
    integrator releases the GIL): on ``pool`` (a concurrent.futures executor) if given, else on
    two threads.  The result does not depend on how they are scheduled."""
    known = known or {}
    todo = [xi for xi in xis if xi not in known]
    own = pool is None and len(todo) > 1
    if own:
        pool = ThreadPoolExecutor(max_workers=2)
    try:
        if pool is None:
            done = {xi: _sweep_point(base, xi) for xi in todo}
        else:
            futures = {xi: pool.submit(_sweep_point, base, xi) for xi in todo}
            done = {xi: f.result() for xi, f in futures.items()}
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
    out = {xi: known[xi] if xi in known else done[xi] for xi in xis}
    return pd.DataFrame(out).T.rename_axis("xi_1_s")


def _rel_span(v):
    v = np.asarray(v, float)
    return float((v.max() - v.min()) / abs(v).max())


def _sweep_rows(mode, sw: pd.DataFrame):
    rows = []
    name = f"{mode}, ξ = " + ", ".join(f"{x:g}" for x in sw.index)
    upper = sw[sw.index >= (0.1 if mode == "solar" else 0.005)]
    if mode == "solar":
        for col, label in (("theta_max_deg", "max ϑ"), ("beta_max_abs_deg", "max|β|"), ("max_H_Nms", "max|H|")):
            v = sw[col].to_numpy()
            rows.append(_row(f"{label} decreases as ξ grows", name,
                             " → ".join(f"{x:.3g}" for x in v), "monotone decrease", np.all(np.diff(v) < 0)))
            rows.append(_row(f"{label}: weak dependence for ξ > 0.1", name,
                             f"relative span {_rel_span(upper[col]):.1%} over ξ ≥ 0.1 "
                             f"(absolute {upper[col].max() - upper[col].min():.3g})", f"< {WEAK_REL:.0%}",
                             _rel_span(upper[col]) < WEAK_REL))
        for col, label in (("max_b_m_s2", "max|b|"), ("max_Hdot_Nm", "max|Ḣ|")):
            rows.append(_row(f"{label} practically independent of ξ", name,
                             f"relative span {_rel_span(sw[col]):.2%}", f"< {FLAT_REL:.0%}",
                             _rel_span(sw[col]) < FLAT_REL))
    else:
        for col, label in (("max_b_m_s2", "max|b|"), ("max_H_Nms", "max|H|"), ("theta_mean_deg", "mean ϑ")):
            rows.append(_row(f"{label}: weak dependence for ξ > 0.005", name,
                             f"relative span {_rel_span(upper[col]):.2%} over ξ ≥ 0.005", f"< {WEAK_REL:.0%}",
                             _rel_span(upper[col]) < WEAK_REL))
    return rows


SUMMARY_COLUMNS = {
    "max_b_m_s2": "max|b|, m/s²", "b_region_m_s2": "b spread (region), m/s²",
    "f_b_over_f_orb": "dominant f(b) / f_orb", "max_H_Nms": "max|H|, N·m·s",
    "max_Hdot_Nm": "max|Ḣ|, N·m", "theta_mean_deg": "mean ϑ, deg", "theta_max_deg": "max ϑ, deg",
    "beta_max_abs_deg": "max|β|, deg", "transient_s": "transient, s",
}


def summary(runs: dict, metrics_by_run: dict | None = None) -> pd.DataFrame:
    """One row per run (steady part): the figures' headline numbers.  A cell the run is too
    short for is NaN; ``.attrs["missing"]`` says why ({run: {column: reason}})."""
    mets = metrics_by_run or {k: metrics(r) for k, r in runs.items()}
    rows = {f"orbit {o}, {m}": {label: mets[(o, m)][k] for k, label in SUMMARY_COLUMNS.items()}
            for (o, m) in runs}
    out = pd.DataFrame(rows).T.rename_axis("run")
    # which cells are NaN and why (short runs): {run: {column label: reason}}
    out.attrs["missing"] = {f"orbit {o}, {m}": {SUMMARY_COLUMNS[k]: why for k, why in
                                                 getattr(mets[(o, m)], "missing", {}).items()
                                                 if k in SUMMARY_COLUMNS}
                            for (o, m) in runs if getattr(mets[(o, m)], "missing", None)}
    return out


def b_terms(run: Run) -> pd.DataFrame:
    """Which term of (1) does what, steady part: b = G d + b_drag, G d the gravity-gradient and
    rotational terms, b_drag the drag term; each one's dominant frequency (× f_orb), the size of
    the region it sweeps and its largest magnitude (m/s²)."""
    steady = run.t_s >= run.rev_s
    f_orb = run.omega0_rad_s / (2 * math.pi)
    b_P = run.b_at(run.params.points_B_m[0])
    parts = {"gravity gradient + rotation (G d)": (b_P - run.b_drag)[steady],
             "drag (last term)": run.b_drag[steady], "b": b_P[steady]}
    t = run.t_s[steady]
    return pd.DataFrame({name: {"f / f_orb": analysis.dominant_frequency(t, b, f_max_hz=10 * f_orb) / f_orb,
                                "swept region, m/s²": analysis.swept_region_size(b),
                                "max |.|, m/s²": float(np.linalg.norm(b, axis=1).max())}
                         for name, b in parts.items()}).T.rename_axis("term")


def rows(report: pd.DataFrame, text: str) -> pd.DataFrame:
    """The rows of a claims report whose claim contains ``text``."""
    return report[report["claim"].str.contains(text, regex=False)]


# --- momentum management (docs/model.md §14.6): the criteria on the managed runs --------
LATE_RATE_SHARE = 0.05       # bounded: the late accumulation ≤ 5 % of the unmanaged run's
B_MAX_COST_REL = 0.01        # "costs little at P": max|b| within 1 % of the unmanaged run's


def momentum_claims(table: pd.DataFrame) -> pd.DataFrame:
    """The managed runs against the criteria of momentum management (issue 19, docs/model.md
    §14.6), from the ``wheel_budget.comparison_row`` table indexed (orbit, mode, momentum) of runs
    with momentum none and limit: |H| bounded (the late fitted rate ≤ 5 % of the unmanaged one,
    max|H| under the capacity), the rotational part of b at P within its budget, max|b| at P
    within 1 % of the unmanaged run's.  Every managed run gets every row, whatever it shows: the
    solar turn does not bound H for this satellite (§14.3) and its row says so."""
    from workbench.study.momentum_law import B_ROT_BUDGET_M_S2
    out = []
    for (orbit, mode, mom), lim in table.iterrows():
        if mom != "limit" or (orbit, mode, "none") not in table.index:
            continue
        none = table.loc[(orbit, mode, "none")]
        name = f"orbit {orbit}, {mode}, limit"
        cap = float(lim.get("capacity_Nms", 1000.0))
        days = f"days {lim['late_from_days']:.3g}–{lim['days']:.3g}" if "late_from_days" in lim else "late"
        r_l, r_n = float(lim["H_rate_last_Nms_per_day"]), float(none["H_rate_last_Nms_per_day"])
        share = r_l / r_n if r_n > 0 else math.nan
        out.append(_row(f"momentum limit bounds H: fitted rate over {days} ≤ 5 % of the unmanaged", name,
                        f"{r_l:.4g} N·m·s/day = {100 * share:.3g} % of {r_n:.4g}", "≤ 5 %",
                        share <= LATE_RATE_SHARE))
        out.append(_row("momentum limit keeps max|H| under the wheel capacity", name,
                        f"{lim['H_max_Nms']:.4g} N·m·s (unmanaged {none['H_max_Nms']:.4g}); "
                        f"{int(lim['unloadings'])} unloadings (unmanaged {int(none['unloadings'])})",
                        f"< {cap:g} N·m·s", lim["H_max_Nms"] < cap))
        allowed = float(none["b_rot_max_m_s2"]) * 1.01 + B_ROT_BUDGET_M_S2
        out.append(_row("the managed turn keeps b quasi-static: rotational part of b at P within its budget", name,
                        f"{lim['b_rot_max_m_s2']:.3g} m/s² (unmanaged {none['b_rot_max_m_s2']:.3g})",
                        f"≤ unmanaged + 1 % of 1 µg = {allowed:.3g} m/s²", lim["b_rot_max_m_s2"] <= allowed))
        rel = float(lim["b_max_m_s2"]) / float(none["b_max_m_s2"]) - 1.0
        out.append(_row("momentum limit costs little at P: max|b| within 1 % of the unmanaged", name,
                        f"{lim['b_max_m_s2']:.4g} m/s² ({100 * rel:+.2g} %)", "|change| ≤ 1 %",
                        abs(rel) <= B_MAX_COST_REL))
    return pd.DataFrame(out, columns=["claim", "run", "measured", "criterion", "holds"])

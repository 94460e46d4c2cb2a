"""What momentum management buys and costs (docs/model.md §14.6): the wheel budget of a run
(managed or not) — its accumulation, the unloadings it needs, days to capacity — and the cost at P
(max|b|, the ISS combined compliance, the rotational part of b, the arrays' power)."""
from __future__ import annotations

import math

import numpy as np

from workbench.study import merit
from workbench.study.merit import unloadings  # noqa: F401  (here since issue 19's campaign axis counts them)
from workbench.study.momentum import DAY_S, H_tod



def rotational_b(run, d_m):
    """The rotational part of b at the body point d, d × ω̇ + (ω × d) × ω (N, 3), m/s²: ω̇ from the
    antisymmetric part of the affine form's G (G − Gᵀ = −2 [ω̇]×; the other terms are symmetric)."""
    G = run.G
    w_dot = 0.5 * np.stack([G[:, 2, 1] - G[:, 1, 2], G[:, 0, 2] - G[:, 2, 0], G[:, 1, 0] - G[:, 0, 1]], axis=1)
    w = np.radians(run.df[["omega1_deg_s", "omega2_deg_s", "omega3_deg_s"]].to_numpy())
    d = np.asarray(d_m, float)
    return np.cross(d, w_dot) + np.cross(np.cross(w, d), w)


LATE_FROM_DAYS = 20.0      # the late rate: fitted from day 20 (of 30) on, or over the last third of a shorter run


def comparison_row(run, capacity_Nms=None, fit_from_days=None, grid=True):
    """The wheel budget and its cost at P of one run (managed or not): a flat dict.  The late
    rate is fitted from ``fit_from_days`` (default: day 20, or two thirds into a shorter run)."""
    cap = float(run.params.capacity_Nms if capacity_Nms is None else capacity_Nms)
    t = run.t_s
    if fit_from_days is None:
        fit_from_days = min(LATE_FROM_DAYS, 2.0 / 3.0 * float(t[-1]) / DAY_S)
    H = H_tod(run)           # inertial components: the body turns in orbital mode
    sel = t >= fit_from_days * DAY_S
    m = merit.run_merit(run, capacity_Nms=cap, grid=grid)
    steady = t >= run.rev_s
    b_rot = np.linalg.norm(rotational_b(run, run.params.points_B_m[0])[steady], axis=1)
    row = {"orbit": run.params.orbit_name, "mode": run.params.mode, "momentum": run.params.momentum,
           "days": float(t[-1] / DAY_S), "capacity_Nms": cap, "late_from_days": float(fit_from_days),
           "H_rate_last_Nms_per_day": merit.H_rate_Nms_per_day(t[sel], H[sel])[0] if sel.sum() > 2 else math.nan,
           "H_rate_Nms_per_day": m["H_rate_Nms_per_day"], "H_max_Nms": m["H_max_Nms"],
           "H_end_Nms": float(np.linalg.norm(H[-1])),
           # a managed run that does not get there: not within the run (the straight line of a
           # bounded H means nothing)
           "H_days_to_capacity": (m["H_days_to_capacity"] if run.params.momentum == "none"
                                  or m["H_max_Nms"] >= cap else math.inf),
           "unloadings": len(unloadings(t, H, cap)),
           "b_max_m_s2": m["pt0_b_max_m_s2"], "perp_max_m_s2": m["pt0_perp_max_m_s2"],
           "iss_compliant_P": m.get("pt0_iss_compliant", math.nan), "vol_frac_iss": m.get("vol_frac_iss", math.nan),
           "vol_frac_le_1ug": m.get("vol_frac_le_1ug", math.nan),
           "b_rot_max_m_s2": float(b_rot.max()),
           "array_cos_mean": m["array_cos_mean"], "array_power_frac": m["array_power_frac"]}
    if run.momentum_log is not None:
        a = run.df["momentum_angle_deg"].to_numpy()[steady]
        row.update(angle_min_deg=float(a.min()), angle_max_deg=float(a.max()))
    return row

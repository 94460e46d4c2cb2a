"""How much of the paper's result depends on the atmosphere: the paper's four runs under
(a) GOST with the paper's constant indices, (b) GOST with the observed indices of February 2004,
(c) NRLMSIS 2.1 with the observed indices (docs/model.md §12).

Everything drag drives scales with the density: the drag term of b (c ρ |v| v in (1), (3)),
the aerodynamic torque (2) and, through it, the wheels' momentum H. ``compare`` tabulates these
per run and variant, ``verdicts`` lists the claims of the paper whose verdict changes.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from workbench.study import claims, merit
from workbench.study.simulate import DAY_S, PAPER_RUNS, Run, preset, simulate

VARIANTS = {   # name: (Params.atmosphere, Params.space_weather)
    "gost_paper": ("gost", "paper"),
    "gost_observed": ("gost", "observed"),
    "msis_observed": ("nrlmsis2.1", "observed"),
}
VARIANT_TEXT = {"gost_paper": "GOST, paper indices (F10.7 = F81 = 150, Ap = 12)",
                "gost_observed": "GOST, observed indices",
                "msis_observed": "NRLMSIS 2.1, observed indices"}


def run_variants(cases=PAPER_RUNS, variants=tuple(VARIANTS), **changes) -> dict:
    """{(orbit, mode, variant): Run} for every case and variant; ``changes`` go to every Params."""
    out = {}
    for orbit, mode in cases:
        for v in variants:
            atmosphere, space_weather = VARIANTS[v]
            out[(orbit, mode, v)] = simulate(preset(orbit, mode, atmosphere=atmosphere,
                                                    space_weather=space_weather, **changes))
    return out


def H_rate_Nms_per_day(run: Run) -> float:
    """The accumulation rate over the steady part (after the first revolution), N·m·s/day:
    ``merit.H_rate_Nms_per_day`` (|slope vector| of a line fitted to each component of H)."""
    st = run.steady()
    if len(st) < 2:
        return float("nan")
    return merit.H_rate_Nms_per_day(st.index.to_numpy(), st[["H1_Nms", "H2_Nms", "H3_Nms"]].to_numpy())[0]


def drag_numbers(run: Run) -> dict:
    """The density along the orbit and the drag part of b (c ρ |v| v), steady part."""
    steady = run.t_s >= run.rev_s
    drag = np.linalg.norm(run.b_drag[steady], axis=1)
    rho = run.df["rho_kg_m3"].to_numpy()[steady]
    return {"rho_mean_kg_m3": float(rho.mean()), "rho_max_kg_m3": float(rho.max()),
            "b_drag_mean_m_s2": float(drag.mean()), "b_drag_max_m_s2": float(drag.max())}


def compare(runs: dict) -> pd.DataFrame:
    """One row per (orbit, mode, variant): density, max|b|, drag part of b, max|H|, H rate, and
    each one's ratio to the paper's variant of the same run."""
    rows = {}
    for (orbit, mode, v), run in runs.items():
        m = claims.metrics(run)
        rows[(orbit, mode, v)] = {**drag_numbers(run), "max_b_m_s2": m["max_b_m_s2"],
                                  "max_H_Nms": m["max_H_Nms"], "H_rate_Nms_per_day": H_rate_Nms_per_day(run)}
    df = pd.DataFrame(rows).T
    df.index.names = ["orbit", "mode", "variant"]
    for col in ("rho_mean_kg_m3", "b_drag_max_m_s2", "max_b_m_s2", "max_H_Nms", "H_rate_Nms_per_day"):
        base = df[col].xs("gost_paper", level="variant")
        df[col + "/paper"] = [df.loc[k, col] / base.loc[k[:2]] if k[:2] in base.index else np.nan
                              for k in df.index]
    return df


def verdicts(runs: dict) -> pd.DataFrame:
    """The paper's claims whose verdict differs from the paper-indices variant: claim, run, variant,
    measured value, holds (variant) and holds (paper)."""
    variants = sorted({k[2] for k in runs})
    reports = {v: claims.claims_report({k[:2]: r for k, r in runs.items() if k[2] == v}) for v in variants}
    base = reports["gost_paper"].set_index(["claim", "run"])
    out = []
    for v, rep in reports.items():
        if v == "gost_paper":
            continue
        for _, row in rep.iterrows():
            key = (row["claim"], row["run"])
            if key in base.index and bool(base.loc[key, "holds"]) != bool(row["holds"]):
                out.append({"claim": row["claim"], "run": row["run"], "variant": v,
                            "measured": row["measured"], "holds": bool(row["holds"]),
                            "holds with the paper's indices": bool(base.loc[key, "holds"])})
    return pd.DataFrame(out, columns=["claim", "run", "variant", "measured", "holds",
                                      "holds with the paper's indices"])

"""Rodas5P (workbench/dynamics/attitude_stiff.py) against DOP853 (workbench/dynamics/integrator.py) for the attitude,
in the same process: steps/day per mode, right-hand-side and Jacobian evaluations, CPU time of the
attitude integration and of the whole run, accuracy against DOP853 at rtol 1e-11.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_attitude_stiff.py        # ~3 min (reference runs)

The attitude right-hand side and DOP853 here are those of commit 082441a (unchanged on this
branch, checked below with git), so the DOP853 column is that commit's attitude integrator.
"""
import math
import subprocess
import time

import numpy as np

from workbench.dynamics import attitude as att
from workbench.dynamics import attitude_stiff as st
from workbench.dynamics import integrator
from workbench.study import simulate as sim

DAY = 86400.0
N_REP = 3
B_COLS = ["b1_m_s2", "b2_m_s2", "b3_m_s2"]
ANGLE_COLS = ["gamma_deg", "delta_deg", "delta_prime_deg", "beta_deg", "theta_deg"]
CASES = [("II", "solar"), ("I", "solar"), ("II", "orbital"), ("I", "orbital")]


def cpu_best(fn, n=N_REP):
    best, out = math.inf, None
    for _ in range(n):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def dop853(params, prob):
    return integrator.solve(prob["y0"], prob["t_out"], prob["p"],
                            (prob["orbit"].dense.rows, prob["gost_table"], att.NO_SUN_TABLE, att.new_work()),
                            t_end=prob["duration"], rtol=params.rtol,
                            atol=sim.attitude_atol(params.rtol, params.satellite.I1_kg_m2))


def assemble(params, prob, res):
    status, _, y, _, dense, nfev = res
    assert status == 0
    return sim._assemble(params, prob["orbit"], dense, prob["t_out"], y, prob["p"],
                         prob["gost_table"], prob["omega0"], prob["rev_s"], prob["c0"], nfev)


def accuracy(run, ref):
    steady = run.t_s >= run.rev_s
    db = np.max(np.linalg.norm(run.df[B_COLS].to_numpy() - ref.df[B_COLS].to_numpy(), axis=1)[steady])
    da = (run.df[ANGLE_COLS].to_numpy() - ref.df[ANGLE_COLS].to_numpy() + 180.0) % 360.0 - 180.0
    return db, np.max(np.abs(da[steady]), axis=0)


def per_day(rows, t0, t1):
    return np.sum((rows[:, 0] >= t0) & (rows[:, 0] < t1)) / ((t1 - t0) / DAY)


def main():
    diff = subprocess.run(["git", "diff", "-U0", "082441a", "--", "workbench/dynamics/integrator.py",
                           "workbench/numerics/dense.py", "workbench/dynamics/attitude.py", "workbench/dynamics/control.py"],
                          capture_output=True, text=True).stdout
    changed = [ln for ln in diff.splitlines() if ln[:1] in "+-" and ln[:3] not in ("+++", "---")]
    print(f"attitude RHS + DOP853 against 082441a: {len(changed)} changed lines"
          + ("".join(f"\n    {ln}" for ln in changed) if len(changed) <= 4 else " (ratios are vs this tree)"))
    print(f"Paper runs (one revolution + 2 days), CPU seconds best of {N_REP}; DOP853 at Params.rtol "
          f"1e-9, Rodas5P at {st.RTOL_FACTOR:g} × that (attitude_stiff.attitude_tolerances), 'strict' its strict=True; accuracy "
          "after the first revolution against DOP853 at rtol 1e-11\n")
    hdr = (f"{'run':11s}{'method':9s}{'steps/day':>10s}{'steady':>8s}{'nfev':>8s}{'njev':>7s}"
           f"{'att. CPU s':>11s}{'run CPU s':>10s}{'max|Δb| m/s²':>14s}   max angle error ° (γ, δ, δ′, β, θ)")
    print(hdr)
    summary = {}
    for orbit, mode in CASES:
        prm = sim.preset(orbit, mode)
        prob = sim.attitude_problem(prm)
        ref = assemble(prm, prob, integrator.solve(
            prob["y0"], prob["t_out"], prob["p"],
            (prob["orbit"].dense.rows, prob["gost_table"], att.NO_SUN_TABLE, att.new_work()),
            t_end=prob["duration"], rtol=1e-11, atol=sim.attitude_atol(1e-11, prm.satellite.I1_kg_m2)))
        sim.simulate(prm), sim.simulate_rodas5p(prm)                                   # warm-up
        t_whole = {"DOP853": cpu_best(lambda: sim.simulate(prm))[0],
                   "Rodas5P": cpu_best(lambda: sim.simulate_rodas5p(prm))[0],
                   "strict": cpu_best(lambda: sim.simulate_rodas5p(prm, strict=True))[0]}
        for name, fn in (("DOP853", lambda: dop853(prm, prob)),
                         ("Rodas5P", lambda: sim.solve_rodas5p_problem(prm, prob)),
                         ("strict", lambda: sim.solve_rodas5p_problem(prm, prob, strict=True))):
            t_att, res = cpu_best(fn)
            njev = res[4].njev if name != "DOP853" else 0
            run = assemble(prm, prob, res)
            rows = run.dense.rows
            db, da = accuracy(run, ref)
            spd = per_day(rows, 0.0, run.t_s[-1] + 1)
            steady = per_day(rows, run.rev_s, run.t_s[-1] + 1)
            summary[orbit, mode, name] = dict(t_att=t_att, t_run=t_whole[name], spd=spd, db=db)
            print(f"{orbit + ' ' + mode:11s}{name:9s}{spd:10.0f}{steady:8.0f}{res[5]:8d}{njev:7d}"
                  f"{t_att:11.3f}{t_whole[name]:10.3f}{db:14.2e}   {np.array2string(da, precision=1)}")
    print("\nRatios Rodas5P / DOP853 (CPU; 'strict' = attitude_tolerances(strict=True)):")
    for orbit, mode in CASES:
        for name in ("Rodas5P", "strict"):
            a, b = summary[orbit, mode, name], summary[orbit, mode, "DOP853"]
            print(f"  {orbit + ' ' + mode:11s} {name:8s}: attitude integrator {a['t_att'] / b['t_att']:.2f}, "
                  f"whole run {a['t_run'] / b['t_run']:.2f}, steps/day {a['spd'] / b['spd']:.2f}")

    print("\nOrbit II, gain ξ (1/s): steps/day and attitude CPU s (one run each, one revolution + 1 day)")
    for mode, xi in (("solar", 0.02), ("solar", 0.05), ("solar", 0.2), ("solar", 1.0),
                     ("orbital", 0.005), ("orbital", 0.02), ("orbital", 0.05), ("orbital", 0.2)):
        prm = sim.preset("II", mode, xi_1_s=xi)
        prm = prm.replace(duration_s=sim.simulate(prm.replace(duration_s=100.0)).rev_s + DAY)
        prob = sim.attitude_problem(prm)
        out = []
        for name, fn in (("DOP853", lambda: dop853(prm, prob)), ("Rodas5P", lambda: sim.solve_rodas5p_problem(prm, prob))):
            t_att, res = cpu_best(fn, 1)
            out.append(f"{name} {per_day(res[4].rows, 0.0, prob['duration'] + 1):7.0f}/day {t_att:.3f} s")
        print(f"  {mode:8s} ξ = {xi:5.3f}: " + ",  ".join(out))


if __name__ == "__main__":
    main()

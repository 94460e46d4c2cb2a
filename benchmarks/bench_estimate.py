"""Re-measure the numbers behind ``simulate.estimate`` (the up-front estimate of a run's memory
and time that ``simulate.check_fits`` and the CLI's progress bar use) and compare them with the
constants in workbench/study/simulate.py.

Run: python benchmarks/bench_estimate.py   (about 30 s on 2 cores, warm numba cache)

For each mode, orbit I, 4 days at rtol 1e-9 with the output every 10 s and every 2 s:
accepted attitude steps per simulated day (``run.dense.rows``), orbit steps per day, wall time
(best of N_REP); the per-step and per-row costs follow from the two output steps (same steps,
5× the rows).  Peak memory per output row: tracemalloc over ``simulate`` at the two steps.
"""
import time
import tracemalloc

from workbench.study import simulate as sim

DAYS = 4.0
N_REP = 3


def timed(p):
    best, run = float("inf"), None
    for _ in range(N_REP):
        t0 = time.perf_counter()
        run = sim.simulate(p)
        best = min(best, time.perf_counter() - t0)
    return best, run


def peak_bytes(p):
    tracemalloc.start()
    run = sim.simulate(p)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak, len(run.df)


def main():
    for mode in sim.MODES:
        sim.simulate(sim.preset("I", mode, duration_s=600.0))  # warm-up (numba cache)
    print(f"| mode | attitude steps/day (ours: constant) | orbit steps/day | s per attitude step "
          f"| s per output row | bytes per row at the peak | estimate / measured wall time |")
    print("|---|---|---|---|---|---|---|")
    for mode in sim.MODES:
        coarse = sim.preset("I", mode, duration_s=DAYS * 86400.0, step_after_s=10.0)
        fine = coarse.replace(step_after_s=2.0)
        (t_c, r_c), (t_f, r_f) = timed(coarse), timed(fine)
        steps, orbit_steps = len(r_c.dense.rows), len(r_c.orbit.dense.rows)
        per_row = max(t_f - t_c, 0.0) / (len(r_f.df) - len(r_c.df))
        per_step = max(t_c - per_row * len(r_c.df) - orbit_steps * sim.SECONDS_PER_ORBIT_STEP, 0.0) / steps
        (pk_c, n_c), (pk_f, n_f) = peak_bytes(coarse), peak_bytes(fine)
        print(f"| {mode} | {steps / DAYS:.0f} ({sim.STEPS_PER_DAY[mode]:.0f}) | {orbit_steps / DAYS:.0f} "
              f"({sim.ORBIT_STEPS_PER_DAY:.0f}) | {per_step:.2e} ({sim.SECONDS_PER_ATTITUDE_STEP:.1e}) "
              f"| {per_row:.2e} ({sim.SECONDS_PER_ROW:.1e}) | {(pk_f - pk_c) / (n_f - n_c):.0f} "
              f"({sim.BYTES_PER_ROW}) | {sim.estimate(coarse).seconds / t_c:.2f} |")


if __name__ == "__main__":
    main()

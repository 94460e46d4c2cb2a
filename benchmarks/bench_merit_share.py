"""The figures of merit's share of a 10-day run's CPU time (issue 22.3: goal <= 20 %).

    .venv/bin/python benchmarks/bench_merit_share.py                  # this tree
    .venv/bin/python benchmarks/bench_merit_share.py --base 5eae3f8   # against a commit, alternating

12 runs over 2004 (the 15th of every other month × both modes, ``--days`` long, default 10): in
one process each run is simulated and then given to ``merit.run_merit`` (the secular model
included, for a run that does not reach the capacity), CPU time of each; a warm-up run (7000 s)
first.  Prints per run the CPU time of both and the share merit / (simulate + merit).  ``--base C``
measures this tree and commit C (a temporary git worktree) in fresh interpreters, alternating,
``--repeat`` times each, after one unmeasured round per tree (numba caches complete).
"""
import argparse
import contextlib
import json
import os
import subprocess
import sys

from _common import base_tree

MEASURE = r'''
import json, sys, time
from workbench.study import campaign as c, simulate as sim, merit
days = float(sys.argv[1])
epochs = [f"2004-{m:02d}-15T00:00:00Z" for m in (1, 3, 5, 7, 9, 11)]
plist = c.campaign_params(epochs, modes=("solar", "orbital"), duration_s=days * 86400.0)
merit.run_merit(sim.simulate(plist[0].replace(duration_s=7000.0)))   # warm: numba cache, EGM96
cs = cm = 0.0
for p in plist:
    getattr(sim, "_orbit_cache", {}).clear()
    t = time.process_time(); run = sim.simulate(p); cs += time.process_time() - t
    t = time.process_time(); merit.run_merit(run); cm += time.process_time() - t
print(json.dumps({"simulate_cpu_s": cs / len(plist), "merit_cpu_s": cm / len(plist)}))
'''


def measure(tree, days):
    env = dict(os.environ, PYTHONPATH=tree, OPENBLAS_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", MEASURE, str(days)], env=env, cwd=tree,
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"the measurement in {tree} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--days", type=float, default=10.0, help="run length in days (default 10)")
    ap.add_argument("--base", default=None, help="also measure this commit, alternating")
    ap.add_argument("--repeat", type=int, default=2, help="measurements per tree (default 2)")
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    with contextlib.ExitStack() as stack:
        trees = {"this": root}
        if a.base:
            trees["base"] = stack.enter_context(base_tree(a.base))
        for t in trees.values():                 # each tree's numba cache complete (not measured)
            measure(t, a.days)
        res = {k: [] for k in trees}
        for _ in range(a.repeat):
            for k, t in trees.items():
                res[k].append(measure(t, a.days))
        print(f"\n| per run, CPU s (12 runs, {a.days:g} days) | simulate | run_merit | merit share |\n|---|---|---|---|")
        for k, rs in res.items():
            s = sum(r["simulate_cpu_s"] for r in rs) / len(rs)
            m = sum(r["merit_cpu_s"] for r in rs) / len(rs)
            label = "this tree" if k == "this" else f"base {a.base}"
            print(f"| {label} | {s:.3f} | {m:.3f} | {100 * m / (s + m):.1f} % |")


if __name__ == "__main__":
    main()

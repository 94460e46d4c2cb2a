"""The default test suite's time, this tree against a base commit, in one run (issue 22.5).

    .venv/bin/python benchmarks/bench_suite.py [--base ad8aed6] [--repeat 1]

Each tree's suite runs once untimed (numba caches, notebooks' kernels warm), then ``--repeat``
times timed, alternating the trees: wall time, and the CPU time of all its processes (pytest-xdist
workers, the CLIs, notebook kernels and Dask workers they start; ``RUSAGE_CHILDREN``), which a
loaded machine changes much less than the wall time.  Also the slowest tests of the last run.
The goal (≤ 90 s warm) is for a quiet 2-core machine; on a shared one compare the ratios.
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

from _common import base_tree

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def suite(tree, extra=()):
    env = dict(os.environ, PYTHONPATH=tree)
    env.pop("CI", None)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *extra], cwd=tree,
                       env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
    tail = p.stdout.strip().splitlines()
    return wall, cpu, tail[-1] if tail else p.stderr[-500:], p.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="ad8aed6")
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args()
    with base_tree(a.base) as base:
        trees = {"this": ROOT, "base": base}
        for k, t in trees.items():
            print(f"warming {k}: {suite(t)[2]}", flush=True)
        best = {}
        out = ""
        for _ in range(a.repeat):
            for k, t in trees.items():
                print(f"load average {os.getloadavg()[0]:.1f}", flush=True)
                wall, cpu, last, text = suite(t, ["--durations=15"] if k == "this" else [])
                print(f"{k}: {wall:.0f} s wall, {cpu:.0f} s CPU: {last}", flush=True)
                best[k] = min(best.get(k, (float("inf"),) * 2), (wall, cpu))
                out = text if k == "this" else out
        print()
        print(f"| default suite | this | base {a.base} | ratio |")
        print("|---|---|---|---|")
        for i, label in enumerate(("wall s", "CPU s (all processes)")):
            x, y = best["this"][i], best["base"][i]
            print(f"| {label} | {x:.0f} | {y:.0f} | {x / y:.2f} |")
        print()
        keep = False
        for line in out.splitlines():
            keep = keep or "slowest" in line
            if keep and line.strip():
                print(line)
            if keep and "durations" in line and "slowest" not in line:
                break


if __name__ == "__main__":
    main()

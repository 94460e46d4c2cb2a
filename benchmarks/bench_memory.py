"""Peak memory of long runs, this tree against a base commit, in one run (issue 22.2).

    .venv/bin/python benchmarks/bench_memory.py [--base ad8aed6] [--no-cli] [--no-year] [--cli-year]

Each measurement is a fresh interpreter (PYTHONPATH = this tree or a temporary git worktree of
the base, alternating), its peak resident set size from the kernel (``ru_maxrss`` of the child),
which includes the ~280 MB that Python, numpy, pandas, numba and the loaded kernels take before
any run.  Measured:

* ``simulate`` of a 30-day solar run (orbit I, default output steps: 1 s through the first
  revolution, 10 s after: 264 000 rows) and of a year-long orbital run (orbit II, 10 s:
  3.2 million rows), after a short warm-up run (kernels loaded); wall time beside it;
* the command line ``run`` of the 30-day run (and with ``--cli-year`` of the year: the base
  takes tens of minutes) with ``--csv`` (the table), and with ``--out`` (the Rerun recording),
  the claims' summary included: what a user doing it waits for and needs;
* that the two trees' tables are the same numbers (the largest difference over every column of
  the two CSV files, relative to the column's largest magnitude).

The machine is shared: wall times are noisy, the memory is not.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from _common import base_tree

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SIMULATE = r'''
import json, resource, sys, time
try:
    from workbench.study.simulate import simulate, preset
except ImportError:   # the layout before the layer subpackages
    from workbench.simulate import simulate, preset
mode, orbit, days = sys.argv[1], sys.argv[2], float(sys.argv[3])
simulate(preset(orbit, mode, duration_s=3000.0))   # kernels loaded
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
r = simulate(preset(orbit, mode, duration_s=days * 86400.0))
wall = time.perf_counter() - t
print(json.dumps({"rows": len(r.t_s), "wall_s": wall, "before_MB": before / 1024,
                  "peak_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
'''


PEAK_OF = r'''
import json, os, resource, subprocess, sys, time
t = time.perf_counter()
p = subprocess.run(sys.argv[1:], capture_output=True, text=True)
wall = time.perf_counter() - t
if p.returncode != 0:
    sys.stderr.write(p.stdout[-2000:] + p.stderr[-3000:]); sys.exit(1)
print(json.dumps({"peak_MB": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, "wall_s": wall,
                  "last": (p.stdout.strip().splitlines() or [""])[-1]}))
'''


def measured(tree, argv):
    """Run ``python argv`` in ``tree`` inside a fresh wrapper: its own peak RSS (MB), wall time."""
    env = dict(os.environ, PYTHONPATH=tree)
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", PEAK_OF, sys.executable, *argv], env=env, cwd=tree,
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{argv} in {tree} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def csv_difference(a, b):
    """Largest |a − b| / max|a| over the numeric columns of two run tables (CSV), read in pieces."""
    import numpy as np
    import pandas as pd
    worst = 0.0
    scale = None
    for x, y in zip(pd.read_csv(a, chunksize=200_000, index_col=0), pd.read_csv(b, chunksize=200_000, index_col=0)):
        num = [c for c in x.columns if c != "utc" and c in y.columns]
        xv, yv = x[num].to_numpy(float), y[num].to_numpy(float)
        if scale is None:
            scale = np.maximum(np.nanmax(np.abs(xv), axis=0), 1e-300)
        if len(xv) != len(yv) or not np.array_equal(x.index.to_numpy(), y.index.to_numpy()):
            return float("inf")
        worst = max(worst, float(np.nanmax(np.abs(xv - yv) / scale)))
    return worst


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="ad8aed6")
    ap.add_argument("--no-cli", action="store_true", help="simulate only")
    ap.add_argument("--no-year", action="store_true", help="the 30-day solar run only")
    ap.add_argument("--cli-year", action="store_true", help="also the command line of the year-long run")
    a = ap.parse_args()
    cases = [("30-day solar (orbit I)", "solar", "I", 30.0, ["--orbit", "I", "--mode", "solar"])]
    if not a.no_year:
        cases.append(("year-long orbital (orbit II)", "orbital", "II", 365.0, ["--orbit", "II", "--mode", "orbital"]))
    with base_tree(a.base) as base, tempfile.TemporaryDirectory(prefix="bench_memory_") as tmp:
        trees = {"this": ROOT, "base": base}
        for t in trees.values():   # warm each tree's numba cache (not measured)
            measured(t, ["-c", SIMULATE, "solar", "I", "0.05"])
        print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
        rows = []
        for label, mode, orbit, days, cli in cases:
            res = {}
            for k, t in trees.items():
                m = measured(t, ["-c", SIMULATE, mode, orbit, str(days)])
                res[k] = (m["peak_MB"], json.loads(m["last"])["wall_s"])
            rows.append((f"simulate, {label}", res))
            if a.no_cli or (days > 30 and not a.cli_year):
                continue
            outs = {}
            for what, flag in (("--csv", "csv"), ("--out", "rrd")):
                res = {}
                for k, t in trees.items():
                    path = os.path.join(tmp, f"{k}-{mode}.{flag}")
                    outs[(k, flag)] = path
                    m = measured(t, ["-m", "workbench", "run", *cli, "--duration", str(days * 86400.0), what, path])
                    res[k] = (m["peak_MB"], m["wall_s"])
                rows.append((f"cli run {what}, {label}", res))
                for k in trees:
                    if flag == "rrd":
                        os.remove(outs[(k, flag)])
            d = csv_difference(outs[("this", "csv")], outs[("base", "csv")])
            print(f"{label}: largest difference between the two trees' tables {d:.2e} "
                  "(relative to each column's largest magnitude)", flush=True)
            for k in trees:
                os.remove(outs[(k, "csv")])
        print(f"load average at the end: {os.getloadavg()[0]:.1f}")
        print()
        print(f"| {'':44s} | peak RSS MB this | base {a.base} | ratio | wall s this | base | ratio |")
        print("|---|---|---|---|---|---|---|")
        for label, res in rows:
            (m1, w1), (m0, w0) = res["this"], res["base"]
            print(f"| {label:44s} | {m1:.0f} | {m0:.0f} | {m1 / m0:.2f} | {w1:.1f} | {w0:.1f} | {w1 / w0:.2f} |")


if __name__ == "__main__":
    main()

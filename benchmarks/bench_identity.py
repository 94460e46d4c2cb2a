"""The four paper runs of this tree against a baseline commit's, column by column, in one run.

Run: python benchmarks/bench_identity.py [--base ad8aed6]

The baseline is checked out into a temporary git worktree; each tree computes preset('I',
'solar'), ('II', 'solar'), ('II', 'orbital') and ('I', 'orbital') (the orbital runs with the
base's orbital_signs = (1, 1)) in a fresh interpreter and
stores every column of ``run.df`` (and its index) in a temporary .npz, deleted afterwards.  For
every column it prints whether the two are bit-identical (``np.array_equal``) and, if not, the
largest difference relative to the column's largest magnitude.  Exit status 1 if any column
differs by more than 1e-12 of it.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import base_tree  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RUNS = (("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital"))

CODE = r'''
import sys
import numpy as np
try:
    from workbench import preset, simulate            # the public API
except ImportError:
    from workbench.simulate import preset, simulate   # the flat layout of the early commits
out = {}
for orbit, mode in %r:
    # the base's parameters: orbit I's orbital preset now picks the Ox2 sign facing the Sun
    # (a model choice, 85430f0), the base's default was (1, 1)
    pin = dict(orbital_signs=(1, 1)) if mode == "orbital" else {}
    df = simulate(preset(orbit, mode, **pin)).df
    key = f"{orbit}_{mode}"
    out[key + "/t_s"] = df.index.to_numpy()
    out[key + "/utc"] = df["utc"].to_numpy().astype("int64")
    for c in df.columns:
        if c != "utc":
            out[key + "/" + c] = df[c].to_numpy()
np.savez(sys.argv[1], **out)
''' % (RUNS,)


def compute(tree, path):
    subprocess.run([sys.executable, "-c", CODE, path], cwd=tree, check=True,
                   env=dict(os.environ, PYTHONPATH=tree))
    return dict(np.load(path))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="ad8aed6")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, base_tree(args.base) as base:
        this = compute(ROOT, os.path.join(tmp, "this.npz"))
        ref = compute(base, os.path.join(tmp, "base.npz"))
    worst = 0.0
    for orbit, mode in RUNS:
        key = f"{orbit}_{mode}"
        names = sorted(k for k in ref if k.startswith(key + "/"))
        if sorted(k for k in this if k.startswith(key + "/")) != names:
            print(f"{key}: the columns differ"); worst = np.inf; continue
        same, diff = [], []
        for k in names:
            a, b = this[k], ref[k]
            if a.shape != b.shape:
                diff.append((k, np.inf)); continue
            if np.array_equal(a, b):
                same.append(k)
            else:
                scale = max(float(np.max(np.abs(b))), np.finfo(float).tiny)
                diff.append((k, float(np.max(np.abs(a - b))) / scale))
        print(f"preset({orbit!r}, {mode!r}): {len(names[0]) and len(ref[names[0]])} rows, "
              f"{len(same)} of {len(names)} columns bit-identical to {args.base}")
        for k, r in diff:
            print(f"    {k.split('/', 1)[1]}: max |Δ| / max |base| = {r:.3g}")
            worst = max(worst, r)
    print("bit-identical" if worst == 0.0 else f"largest relative difference {worst:.3g}")
    return 1 if worst > 1e-12 else 0


if __name__ == "__main__":
    sys.exit(main())

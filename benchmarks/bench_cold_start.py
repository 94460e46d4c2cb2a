"""First run against warm run of `python -m workbench reproduce`, in the same benchmark run.

usage: .venv/bin/python benchmarks/bench_cold_start.py [--no-sweep] [--no-figures] [--base REV]

A fresh clone has no compiled kernels: numba's on-disk cache (and the parsed EGM96 beside it) is
empty. That is reproduced exactly by pointing NUMBA_CACHE_DIR at an empty temporary folder. The
script runs `reproduce` there twice — cold, then warm — each in a fresh interpreter, and reports
wall time, CPU time (all its processes), the number of numba compilations in the job's own
process and the time they took (numba's "numba:compile" events, outermost only, so nested
compiles are not counted twice), and the compilation time the job announced (warmup.py: wall
time, including its helper process's compilation, which the job's events do not see). Goal
(issue 22.1): the compilation ≤ 20 s wall on 2 cores and cold ≤ 3 × warm wall time.
``--base REV``: the same pair of runs in a temporary worktree of REV too (cold and warm of each
tree, this tree first), and the ratios this / base.
"""
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CODE = r"""
import json, sys, time
import numba.core.event as ev
from workbench import cli
t0 = time.perf_counter()
with ev.install_recorder("numba:compile") as rec:
    rc = cli.main(sys.argv[1:])
wall = time.perf_counter() - t0
depth, n, busy, start, names, outer, top = 0, 0, 0.0, 0.0, {}, None, {}
for ts, e in rec.buffer:
    d = e.data["dispatcher"]
    key = f"{d.py_func.__module__.rpartition('.')[2]}.{d.py_func.__qualname__}"
    if e.is_start:
        if depth == 0:
            start, outer = ts, key
        depth += 1
        n += 1
        names[key] = names.get(key, 0) + 1
    else:
        depth -= 1
        if depth == 0:
            busy += ts - start
            top[outer] = top.get(outer, 0.0) + ts - start
print(json.dumps({"rc": rc, "wall_in_job_s": wall, "compilations": n, "compile_s": busy,
                  "specialisations": names, "outermost_s": top}))
"""


def run(cache_dir, out_dir, extra, tree=ROOT):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONPATH=str(tree))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", CODE, "reproduce", "--out", str(out_dir), *extra],
                       cwd=tree, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit(f"reproduce failed:\n{p.stderr[-3000:]}")
    res = json.loads(p.stdout.strip().splitlines()[-1])
    # the line's last "N s" (the announcement itself says "about 15 s on 2 cores")
    said = re.search(r"compiling the numerical kernels once[^\n]* (\d+) s\s*$", p.stdout, re.M)
    res.update(wall_s=wall, cpu_s=(after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
               announced="compiling the numerical kernels once" in p.stdout,
               announced_s=float(said.group(1)) if said else float("nan"))
    return res


def cold_and_warm(tree, extra):
    with tempfile.TemporaryDirectory() as tmp:
        cache, out = Path(tmp) / "cache", Path(tmp) / "out"
        cache.mkdir()
        cold = run(cache, out, extra, tree)
        warm = run(cache, out, extra, tree)
    return cold, warm


def main():
    print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    extra = [a for a in sys.argv[1:] if a in ("--no-sweep", "--no-figures")]
    base = sys.argv[sys.argv.index("--base") + 1] if "--base" in sys.argv else None
    cold, warm = cold_and_warm(ROOT, extra)
    trees = [("this", cold, warm)]
    if base:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _common import base_tree
        with base_tree(base) as tree:
            trees.append((f"base {base}", *cold_and_warm(tree, extra)))
    print(f"reproduce {' '.join(extra)} — cold (empty cache) vs warm, same run:")
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("| tree | run | wall, s | CPU, s (all processes) | compilations here | their time here, s | "
          "announced compile, s (wall) |")
    print("|---|---|---|---|---|---|---|")
    for tname, c, w in trees:
        for name, r in (("cold", c), ("warm", w)):
            print(f"| {tname} | {name} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['compilations']} | "
                  f"{r['compile_s']:.1f} | {r['announced_s']:.0f} |")
    # the announced time (warmup: from the announcement to the end of its tiny runs) includes the
    # helper process's compilation, which this process's compile events do not see
    for tname, c, w in trees:
        print(f"{tname}: cold / warm wall time {c['wall_s'] / w['wall_s']:.2f} (goal ≤ 3), compilation "
              f"{c['announced_s']:.0f} s wall as announced (goal ≤ 20 s), first-run CPU "
              f"{c['cpu_s'] - w['cpu_s']:.1f} s (cold − warm)")
    if base:
        (_, c0, w0), (_, c1, w1) = trees
        print(f"this / base: cold wall {c0['wall_s'] / c1['wall_s']:.2f}, warm wall "
              f"{w0['wall_s'] / w1['wall_s']:.2f}, announced compilation {c0['announced_s'] / c1['announced_s']:.2f}, "
              f"first-run CPU {(c0['cpu_s'] - w0['cpu_s']) / (c1['cpu_s'] - w1['cpu_s']):.2f}")
    many = {k: v for k, v in cold["specialisations"].items() if v > 1}
    print("kernels compiled more than once on the cold run:", many or "none")
    top = sorted(cold["outermost_s"].items(), key=lambda kv: -kv[1])
    print("outermost compilations of the cold run, s (each with the callees it compiled):")
    print(", ".join(f"{k} {v:.1f}" for k, v in top[:15]))


if __name__ == "__main__":
    main()

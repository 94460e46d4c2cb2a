"""Speed and memory of the kernels and of whole runs, against a baseline commit, in one run.

Run: python benchmarks/bench_speed.py [--base ad8aed6] [--no-reproduce] [--no-memory] [--year] [--compile]

The baseline is checked out into a temporary git worktree and every measurement runs in a
fresh interpreter with PYTHONPATH pointing at either tree (same machine, same minutes, the two
alternating), so the ratios below are "this tree / baseline" under the same load.

Measured (each best of several, CPU seconds unless said):
* ns per right-hand side (CPU time), in an njit loop over 20 000 states of a paper run: attitude (solar
  run, orbit I), orbit with drag and without (EGM96 16×16);
* µs per output row of the output assembly (``simulate._assemble``, solar run, 11 000 rows);
* one solar paper run (orbit I) and one orbital run (orbit II), CPU time, and the attitude's
  steps per simulated day (dense rows / days);
* memory: bytes per attitude step kept (dense row), what a Run keeps per simulated day (its
  arrays, tables and dense rows; runs of 1 and 2.5 days, paper output steps), and the peak RSS
  growth per simulated day (separate processes; between 1 and 2.5 days, where this tree keeps
  the attitude's dense rows, and between 12 and 20 days, where it does not);
* warm ``python -m workbench reproduce`` wall time (full, and --no-figures) and the CPU time of
  that run (all its processes: the figures are drawn in two);
* --year: a one-year orbital run at 60 s output steps (this tree only): peak RSS and time;
* --compile: numba compilations of ``reproduce --no-figures --no-sweep`` with an empty cache
  (every dispatcher's signatures afterwards).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import base_tree  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

MEASURE = r'''
import json, math, sys, time
import numpy as np
import numba as nb
try:                                   # the layered package
    from workbench.study import simulate as sim
    from workbench.dynamics import attitude as att, orbit as orb
except ImportError:                    # the flat layout of the earlier commits
    from workbench import simulate as sim, attitude as att, orbit as orb
simulate, preset = sim.simulate, sim.preset
NAMED = hasattr(att, "WORK")           # kernel inputs with names (p.field, a work record)

def clear():
    getattr(sim, "_orbit_cache", {}).clear()   # no orbit shared between the timed runs

def cpu_best(fn, n):
    best, out = float("inf"), None
    for _ in range(n):
        clear()
        c = time.process_time(); out = fn(); best = min(best, time.process_time() - c)
    return best, out

def wall_best(fn, n):   # CPU time of single-threaded kernels: less disturbed by other jobs than wall time
    best = float("inf")
    for _ in range(n):
        c = time.process_time(); fn(); best = min(best, time.process_time() - c)
    return best

@nb.njit
def loop_att(ts, ys, p, args, out):
    acc = 0.0
    for i in range(ts.size):
        att.attitude_rhs_nb(ts[i], ys[i], p, *args, out)
        acc += out[6]
    return acc

@nb.njit
def loop_orb(ts, ys, p, a1, a2, a3, out):
    acc = 0.0
    for i in range(ts.size):
        orb.orbit_rhs_nb(ts[i], ys[i], p, a1, a2, a3, out)
        acc += out[3]
    return acc

res = {}
simulate(preset("I", "solar")); simulate(preset("II", "orbital"))   # warm caches
res["solar_cpu_s"], rs = cpu_best(lambda: simulate(preset("I", "solar")), 3)
res["orbital_cpu_s"], ro = cpu_best(lambda: simulate(preset("II", "orbital")), 3)
for key, r in (("solar", rs), ("orbital", ro)):
    res[f"{key}_steps_per_day"] = r.dense.rows.shape[0] / (r.t_s[-1] / 86400.0)
res["bytes_per_attitude_step"] = rs.dense.rows.shape[1] * 8

# right-hand sides
rng = np.random.default_rng(0)
ts = np.sort(rng.uniform(0.0, rs.t_s[-1], 20000))
ys = rs.dense(ts)
p = sim._kernel_params(rs.params, rs.orbit, rs.omega0_rad_s)
a2 = np.ascontiguousarray(rs.orbit.gost_table[None, :])
if NAMED:
    rhs_args = sim.attitude_arrays(rs.orbit, a2, p, rs.t_s[-1])
else:
    rhs_args = (rs.orbit.dense.rows, a2, sim._work_array(p, rs.t_s[-1]))
out = np.empty(12)
args = (ts, ys, p, rhs_args, out)
loop_att(*args)
res["rhs_attitude_ns"] = wall_best(lambda: loop_att(*args), 7) / ts.size * 1e9
o = rs.orbit
yo = o.dense(ts)
from workbench.environment import geopotential as gp
# the form of the model propagate passes (this tree: precomputed tables; base: C, S)
C = gp.gravity_tables(o.gravity) if hasattr(gp, "gravity_tables") else o.gravity.C.copy()
S = o.gravity.S.copy()
out6 = np.empty(6)
for drag in (1.0, 0.0):
    if NAMED:
        po = o.params.copy(); po.drag_on = drag
    else:
        po = o.params.copy(); po[orb.P_DRAG] = drag
    oargs = (ts, yo, po, C, S, a2, out6)
    loop_orb(*oargs)
    res["rhs_orbit_%s_ns" % ("drag" if drag else "nodrag")] = wall_best(lambda: loop_orb(*oargs), 7) / ts.size * 1e9

# output assembly
y_out = rs.dense(rs.t_s)
asm = lambda: sim._assemble(rs.params, rs.orbit, rs.dense, rs.t_s, y_out, p, a2, rs.omega0_rad_s,
                            rs.rev_s, rs.c0_m2_kg, rs.nfev)
asm()
res["assembly_us_per_row"] = wall_best(asm, 5) / rs.t_s.size * 1e6

# what a Run keeps, per simulated day (1 and 4 days, paper output steps)
def kept(r):
    n = int(r.df.memory_usage(index=True, deep=True).sum())
    for a in (r.G, r.b_drag, r.dcm_GB, r.dcm_OB, r.s_B):
        n += a.nbytes
    for d in (r.dense, r.orbit.dense):
        if d is not None:
            n += d.rows.nbytes
    return n
k = {}
for days in (1, 2.5):
    clear()
    k[days] = kept(simulate(preset("I", "solar", duration_s=days * 86400.0)))
res["kept_MB_per_day_solar"] = (k[2.5] - k[1]) / 1.5 / 1e6
if "keep_dense" in simulate.__code__.co_varnames:
    k2 = {}
    for days in (1, 2.5):
        clear()
        k2[days] = kept(simulate(preset("I", "solar", duration_s=days * 86400.0), keep_dense=False))
    res["kept_MB_per_day_solar_no_dense"] = (k2[2.5] - k2[1]) / 1.5 / 1e6
print(json.dumps(res))
'''

PEAK = r'''
import json, resource, sys, time
from workbench import simulate, preset
mode, orbit, days, step = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
simulate(preset(orbit, mode, duration_s=3000.0))   # kernels loaded
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
c = time.process_time()
r = simulate(preset(orbit, mode, duration_s=days * 86400.0, step_after_s=step))
cpu = time.process_time() - c
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"peak_growth_MB": (after - before) / 1024, "peak_rss_MB": after / 1024, "cpu_s": cpu}))
'''


def run_py(tree, code, *argv, env_extra=None):
    env = dict(os.environ, PYTHONPATH=tree)
    env.update(env_extra or {})
    out = subprocess.run([sys.executable, "-c", code, *argv], env=env, capture_output=True, text=True,
                         cwd=tree)
    if out.returncode != 0:
        raise RuntimeError(f"measurement in {tree} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def reproduce_times(tree, extra, n=2):
    """Best wall time of ``reproduce`` and the CPU time (all its processes and threads) of that run."""
    best = (float("inf"), float("nan"))
    for _ in range(n):
        with tempfile.TemporaryDirectory() as d:
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "workbench", "reproduce", "--out", d, *extra],
                           env=dict(os.environ, PYTHONPATH=tree), cwd=tree, check=True,
                           capture_output=True)
            wall = time.perf_counter() - t
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
            best = min(best, (wall, cpu))
    return best


def reproduce_wall(tree, extra, n=2):
    return reproduce_times(tree, extra, n)[0]


SIGS = r'''
import contextlib, importlib, io, json, pkgutil, sys
from numba.core.registry import CPUDispatcher
out = sys.argv[1]
sys.argv = sys.argv[:1]
import workbench
from workbench import cli
with contextlib.redirect_stdout(io.StringIO()):
    cli.main(["reproduce", "--no-figures", "--no-sweep", "--out", out])
per = {}
for m in pkgutil.walk_packages(workbench.__path__, "workbench."):
    if m.name.endswith("__main__"):
        continue
    mod = importlib.import_module(m.name)
    for name, obj in vars(mod).items():
        if isinstance(obj, CPUDispatcher) and obj.__module__ == mod.__name__ and obj.signatures:
            per[f"{m.name[len('workbench.'):]}.{name}"] = len(obj.signatures)
print(json.dumps({"total": sum(per.values()), "repeated": {k: v for k, v in per.items() if v > 1}}))
'''


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="ad8aed6")
    ap.add_argument("--no-reproduce", action="store_true")
    ap.add_argument("--repeat", type=int, default=3, help="measurements per tree, alternating")
    ap.add_argument("--no-memory", action="store_true", help="skip the peak-RSS runs (up to 20 days each)")
    ap.add_argument("--year", action="store_true")
    ap.add_argument("--compile", action="store_true")
    args = ap.parse_args()
    with base_tree(args.base) as base:
        trees = {"this": ROOT, "base": base}
        for t in trees.values():
            run_py(t, MEASURE)                       # warms the caches
        res = {}
        for _ in range(args.repeat):                 # alternate the trees; best of each key
            for k, t in trees.items():
                r = run_py(t, MEASURE)
                res[k] = {key: min(v, res.get(k, {}).get(key, v)) for key, v in r.items()}
        peaks = {}
        for k, t in trees.items() if not args.no_memory else ():
            for mode, orbit in (("solar", "I"), ("orbital", "II")):
                for d1, d2 in ((1, 2.5), (12, 20)):
                    a = run_py(t, PEAK, mode, orbit, str(d1), "10")
                    b = run_py(t, PEAK, mode, orbit, str(d2), "10")
                    peaks[(k, mode, d1)] = (b["peak_growth_MB"] - a["peak_growth_MB"]) / (d2 - d1)
        rows = [("attitude RHS, ns", "rhs_attitude_ns"), ("orbit RHS with drag, ns", "rhs_orbit_drag_ns"),
                ("orbit RHS without drag, ns", "rhs_orbit_nodrag_ns"),
                ("assembly, µs per output row", "assembly_us_per_row"),
                ("solar run (orbit I), CPU s", "solar_cpu_s"), ("orbital run (orbit II), CPU s", "orbital_cpu_s"),
                ("solar attitude steps per day", "solar_steps_per_day"),
                ("orbital attitude steps per day", "orbital_steps_per_day"),
                ("bytes per attitude step (dense row)", "bytes_per_attitude_step"),
                ("Run keeps, MB per day (solar)", "kept_MB_per_day_solar")]
        print(f"{'':42s}{'this':>12s}{'base ' + args.base:>16s}{'ratio':>9s}")
        for label, key in rows:
            a, b = res["this"][key], res["base"][key]
            print(f"{label:42s}{a:12.4g}{b:16.4g}{a / b:9.3f}")
        if "kept_MB_per_day_solar_no_dense" in res["this"]:
            print(f"{'Run keeps, MB per day (solar, keep_dense=False)':42s}"
                  f"{res['this']['kept_MB_per_day_solar_no_dense']:12.4g}")
        for mode in ("solar", "orbital") if peaks else ():
            for d1, d2 in ((1, 2.5), (12, 20)):
                a, b = peaks[("this", mode, d1)], peaks[("base", mode, d1)]
                label = f"peak RSS growth, MB/day ({mode}, {d1:g}-{d2:g} d)"
                print(f"{label:42s}{a:12.4g}{b:16.4g}{a / b:9.3f}")
        if not args.no_reproduce:
            for extra in ([], ["--no-figures"]):
                w = {}
                for _ in range(2):  # alternate the trees
                    for k, t in trees.items():
                        w[k] = min(w.get(k, (float("inf"), float("nan"))), reproduce_times(t, extra, n=1))
                label = "warm reproduce wall, s" + (" (--no-figures)" if extra else "")
                print(f"{label:42s}{w['this'][0]:12.4g}{w['base'][0]:16.4g}{w['this'][0] / w['base'][0]:9.3f}")
                label = "  CPU of that run, s (all processes)"
                print(f"{label:42s}{w['this'][1]:12.4g}{w['base'][1]:16.4g}{w['this'][1] / w['base'][1]:9.3f}")
        if args.year:
            y = run_py(ROOT, PEAK, "orbital", "II", "365", "60")
            print(f"one-year orbital run, 60 s output: peak RSS {y['peak_rss_MB']:.0f} MB, "
                  f"CPU {y['cpu_s']:.1f} s (this tree)")
        if args.compile:
            for k, t in trees.items():
                with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
                    c = run_py(t, SIGS, out, env_extra={"NUMBA_CACHE_DIR": cache})
                print(f"compilations, cold reproduce --no-figures --no-sweep ({k}): {c['total']}, "
                      f"repeated: {c['repeated']}")


if __name__ == "__main__":
    main()

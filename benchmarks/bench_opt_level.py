"""numba's LLVM optimisation level: first-run compilation against run time, levels alternating.

usage: .venv/bin/python benchmarks/bench_opt_level.py [--levels 3,2] [--pairs 3]   # ~8 min

The package compiles at NUMBA_OPT=2 (workbench/__init__.py) instead of numba's default 3.  For
each level, in fresh interpreters with NUMBA_OPT set and a cache folder of its own:

* compilation: from an empty cache, one process compiles everything the two modes' runs call
  (warmup's helper share, its own share, a tiny run of each mode; no helper process, so the CPU
  time is the whole compilation), ``--pairs`` times, the levels alternating (the machine is
  shared: paired ratios, not absolute times);
* run time, warm caches, best of 3 rounds alternating: the measurements of bench_speed.py (one
  solar and one orbital paper run, ns per attitude and orbit right-hand side, µs per output row)
  and a 10-day run of each mode (orbit I), CPU seconds;
* identity: every column of the four paper runs and of the 10-day solar run, and b at a point,
  compared bit for bit between the levels.
"""
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_speed  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

COMPILE = r'''
import json, time
t0 = time.process_time()
from workbench import warmup
warmup.compile_helper_kernels()
warmup._compile_here()
warmup.tiny_run("II", "orbital"); warmup.tiny_run("I", "solar")
print(json.dumps({"compile_cpu_s": time.process_time() - t0}))
'''

LONG = r'''
import json, time
from workbench.study import simulate as sim
from workbench import preset, simulate
for mode in ("solar", "orbital"):
    simulate(preset("I", mode, duration_s=3000.0))
res = {}
for mode in ("solar", "orbital"):
    best = float("inf")
    for _ in range(2):
        sim._orbit_cache.clear()
        c = time.process_time()
        simulate(preset("I", mode, duration_s=10 * 86400.0))
        best = min(best, time.process_time() - c)
    res[f"ten_day_{mode}_cpu_s"] = best
print(json.dumps(res))
'''

IDENTITY = r'''
import sys
import numpy as np
from workbench import simulate, preset
out = {}
runs = [(f"{o} {m}", preset(o, m)) for o, m in (("I", "solar"), ("II", "orbital"), ("I", "orbital"), ("II", "solar"))]
for name, params in runs + [("10-day I solar", preset("I", "solar", duration_s=10 * 86400.0))]:
    r = simulate(params)
    for c in r.df.columns:
        out[f"{name} {c}"] = r.df[c].to_numpy()
    out[f"{name} b"] = r.b_at([[1.0, 0.5, 0.5]])
np.savez(sys.argv[1], **out)
'''

KEYS = ("solar_cpu_s", "orbital_cpu_s", "rhs_attitude_ns", "rhs_orbit_drag_ns", "rhs_orbit_nodrag_ns",
        "assembly_us_per_row", "ten_day_solar_cpu_s", "ten_day_orbital_cpu_s")


def main():
    levels = sys.argv[sys.argv.index("--levels") + 1].split(",") if "--levels" in sys.argv else ["3", "2"]
    pairs = int(sys.argv[sys.argv.index("--pairs") + 1]) if "--pairs" in sys.argv else 3
    print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        def env(level, cache):
            return {"NUMBA_OPT": level, "NUMBA_CACHE_DIR": os.path.join(tmp, cache)}
        compile_s = {lv: [] for lv in levels}
        for i in range(pairs):
            for lv in levels:
                cache = f"cold{lv}-{i}"
                os.mkdir(os.path.join(tmp, cache))
                compile_s[lv].append(bench_speed.run_py(ROOT, COMPILE, env_extra=env(lv, cache))["compile_cpu_s"])
            print(f"compilation, pair {i + 1}: " + ", ".join(f"O{lv} {compile_s[lv][-1]:.1f} s" for lv in levels),
                  flush=True)
        for lv in levels:
            os.mkdir(os.path.join(tmp, f"warm{lv}"))
            bench_speed.run_py(ROOT, LONG, env_extra=env(lv, f"warm{lv}"))     # compiles
        runs = {lv: [] for lv in levels}
        for i in range(3):
            for lv in levels:
                r = bench_speed.run_py(ROOT, bench_speed.MEASURE, env_extra=env(lv, f"warm{lv}"))
                r.update(bench_speed.run_py(ROOT, LONG, env_extra=env(lv, f"warm{lv}")))
                runs[lv].append(r)
            print(f"run-time round {i + 1} done", flush=True)
        for lv in levels:
            subprocess.run([sys.executable, "-c", IDENTITY, os.path.join(tmp, f"id{lv}.npz")], check=True, cwd=ROOT,
                           env=dict(os.environ, PYTHONPATH=ROOT, **env(lv, f"warm{lv}")))
        import numpy as np
        arrays = {lv: np.load(os.path.join(tmp, f"id{lv}.npz")) for lv in levels}
        first = arrays[levels[0]]
        differ = {lv: [k for k in first.files if not np.array_equal(first[k], a[k], equal_nan=True)]
                  for lv, a in arrays.items()}
        for a in arrays.values():
            a.close()
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    ref = levels[0]
    print(f"| quantity | " + " | ".join(f"O{lv}" for lv in levels) + " | " +
          " | ".join(f"O{lv} / O{ref}" for lv in levels[1:]) + " |")
    print("|---" * (1 + 2 * len(levels) - 1) + "|")
    mean = {lv: sum(v) / len(v) for lv, v in compile_s.items()}
    paired = {lv: sum(a / b for a, b in zip(compile_s[lv], compile_s[ref])) / pairs for lv in levels}
    print("| cold compilation, CPU s (mean; ratio: mean of pairs) | " + " | ".join(f"{mean[lv]:.1f}" for lv in levels)
          + " | " + " | ".join(f"{paired[lv]:.3f}" for lv in levels[1:]) + " |")
    for k in KEYS:
        best = {lv: min(r[k] for r in runs[lv]) for lv in levels}
        print(f"| {k} (best of 3) | " + " | ".join(f"{best[lv]:.4g}" for lv in levels) + " | " +
              " | ".join(f"{best[lv] / best[ref]:.3f}" for lv in levels[1:]) + " |")
    for lv in levels[1:]:
        print(f"O{lv} against O{ref}: {len(first.files) - len(differ[lv])} of {len(first.files)} output arrays "
              f"bit-identical" + (f"; differ: {differ[lv][:8]}" if differ[lv] else ""))


if __name__ == "__main__":
    main()

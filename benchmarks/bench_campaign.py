"""Campaign throughput: the Dask path against a plain loop, measured in the same run.

    .venv/bin/python benchmarks/bench_campaign.py            # 10 epochs × 2 modes (20 runs)
    .venv/bin/python benchmarks/bench_campaign.py --epochs 40
    .venv/bin/python benchmarks/bench_campaign.py --full     # the year: 365 epochs × 2 modes = 730 runs
    .venv/bin/python benchmarks/bench_campaign.py --days 10 --full --base ad8aed6   # issue 22.3

Every run is the paper's length (one revolution + 2 days), or ``--days`` long, on an orbit-family
epoch of 2004.  ``--base C`` first measures, in fresh interpreters of this tree and of commit C
(a temporary git worktree), the CPU time of ``run_one`` and of ``simulate`` alone on a sample of
the runs (``--base-sample`` epochs × 2 modes, the trees alternating): the figures of merit's
share of a run and the ratios this/base, which a loaded machine changes less than wall times.
Prints: the serial loop of ``campaign.run_one`` (simulate + figures of merit) and of ``simulate``
alone; the Dask campaign on a local cluster of one worker per core (cluster start-up timed apart);
runs per second per core; the Dask overhead per run, (wall × workers − Σ task time) / runs, as a
share of the mean run; and the resident memory of each worker after the campaign.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from workbench import campaign as c  # noqa: E402
from workbench import simulate  # noqa: E402
from _common import base_tree  # noqa: E402


SERIAL = r'''
import json, sys, time
try:
    from workbench.study import campaign as c
    from workbench.study import simulate as sim
except ImportError:   # the layout before the layer subpackages
    from workbench import campaign as c
    from workbench import simulate as sim
days, n = float(sys.argv[1]), int(sys.argv[2])
epochs = c.epoch_range("2004-01-01", "2004-12-31", "1d")[:n]
kw = {"duration_s": days * 86400.0} if days > 0 else {}
plist = c.campaign_params(epochs, modes=("solar", "orbital"), **kw)
c.run_one(plist[0])                          # warm: numba cache, EGM96
cpu_all = cpu_sim = 0.0
for p in plist:
    getattr(sim, "_orbit_cache", {}).clear()  # no orbit shared between the two
    t = time.process_time(); sim.simulate(p); cpu_sim += time.process_time() - t
    getattr(sim, "_orbit_cache", {}).clear()
    t = time.process_time(); row = c.run_one(p); cpu_all += time.process_time() - t
    assert row["status"] == "ok", row
print(json.dumps({"run_one_cpu_s": cpu_all / len(plist), "simulate_cpu_s": cpu_sim / len(plist)}))
'''


def compare_with_base(base_commit, days, n_epochs):
    """{tree: {"run_one_cpu_s", "simulate_cpu_s"}} per run, this tree and the base, alternating."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

    def measure(tree, n):
        env = dict(os.environ, PYTHONPATH=tree, OPENBLAS_NUM_THREADS="1")
        out = subprocess.run([sys.executable, "-c", SERIAL, str(days), str(n)], env=env, cwd=tree,
                             capture_output=True, text=True)
        if out.returncode != 0:
            raise RuntimeError(f"serial sample in {tree} failed:\n{out.stderr[-3000:]}")
        return json.loads(out.stdout.strip().splitlines()[-1])

    with base_tree(base_commit) as base:
        trees = {"this": root, "base": base}
        for t in trees.values():
            measure(t, 1)                    # each tree's numba cache warm (not measured)
        return {k: measure(t, n_epochs) for k, t in trees.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--epochs", type=int, default=10, help="daily epochs from 2004-01-01 (default 10)")
    ap.add_argument("--full", action="store_true", help="the whole year: 365 epochs (730 runs)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--serial-sample", type=int, default=None,
                    help="runs in the serial baseline (default all; the full year uses 40, scaled)")
    ap.add_argument("--days", type=float, default=None, help="run length in days (default: one revolution + 2 days)")
    ap.add_argument("--base", default=None, help="also measure run_one's CPU time against this commit")
    ap.add_argument("--base-sample", type=int, default=3, help="epochs (× 2 modes) of that comparison")
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    if a.base:
        res = compare_with_base(a.base, a.days or 0.0, a.base_sample)
        print(f"\n| per run, CPU s ({2 * a.base_sample} runs{'' if not a.days else f', {a.days:g} days'}) "
              f"| this | base {a.base} | ratio |\n|---|---|---|---|")
        for label, key in (("run_one (simulate + merit)", "run_one_cpu_s"), ("simulate", "simulate_cpu_s")):
            x, y = res["this"][key], res["base"][key]
            print(f"| {label} | {x:.3f} | {y:.3f} | {x / y:.3f} |")
        share = {k: (v["run_one_cpu_s"] - v["simulate_cpu_s"]) / v["run_one_cpu_s"] for k, v in res.items()}
        print(f"| figures of merit, share of run_one | {100 * share['this']:.1f} % | {100 * share['base']:.1f} % | |")
        print(flush=True)
    n_ep = 365 if a.full else a.epochs
    epochs = c.epoch_range("2004-01-01", "2004-12-31", "1d")[:n_ep]
    plist = c.campaign_params(epochs, modes=("solar", "orbital"),
                              **({"duration_s": a.days * 86400.0} if a.days else {}))
    n = len(plist)
    sample = a.serial_sample or (40 if a.full else n)
    sample = min(sample, n)
    length = f"{a.days:g} days" if a.days else "one revolution + 2 days"
    print(f"{n} runs ({n_ep} epochs × 2 modes, {length} each), {a.workers} workers, "
          f"serial baseline on {sample} runs", flush=True)

    c.run_one(plist[0])  # warm: numba cache load, EGM96 parse
    t = time.perf_counter()
    rows = [c.run_one(p) for p in plist[:sample]]
    serial = (time.perf_counter() - t) / sample * n
    t = time.perf_counter()
    for p in plist[:sample]:
        simulate(p)
    sim_only = (time.perf_counter() - t) / sample * n
    print(f"serial loop (run_one = simulate + merit): {serial:.1f} s for {n} runs "
          f"({n / serial:.2f} runs/s on 1 core); simulate alone {sim_only:.1f} s; "
          f"merit {100 * (serial - sim_only) / serial:.1f} % of a run", flush=True)
    del rows

    from dask.distributed import Client
    t = time.perf_counter()
    cluster = c._local_cluster(a.workers)
    client = Client(cluster, set_as_default=False)
    client.run(lambda: c.run_one(plist[0]))  # the same warm-up on every worker
    startup = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        table = c.run_campaign(plist, out=out, scheduler=cluster.scheduler_address, progress=None)
        wall = time.perf_counter() - t
    import psutil
    rss = client.run(lambda: psutil.Process().memory_info().rss / 2**20)
    client.close()
    cluster.close()
    busy = float(table["wall_s"].sum())
    over = (wall * a.workers - busy) / n
    print(f"dask: cluster start + warm-up {startup:.1f} s; campaign {wall:.1f} s "
          f"({n / wall / a.workers:.2f} runs/s per core, {n / wall:.2f} runs/s); "
          f"speed-up over the serial loop {serial / wall:.2f}× on {a.workers} workers")
    print(f"dask overhead per run: {1e3 * over:.0f} ms = {100 * over / (busy / n):.1f} % of the mean run "
          f"({busy / n:.2f} s; goal ≤ 5 %); failed runs: {int((table['status'] != 'ok').sum())}")
    print("worker memory (RSS, MiB): " + ", ".join(f"{v:.0f}" for v in rss.values()))
    if a.full:
        goal = "≤ 6 min with 10-day runs" if a.days else "≤ 3 min"
        print(f"the year: {wall / 60:.1f} min (goal {goal})")
    elif n < 730:
        print(f"the year of 730 runs at this rate: {wall * 730 / n / 60:.1f} min")
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

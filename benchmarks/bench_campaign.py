"""Campaign throughput: the Dask path against a plain loop, measured in the same run.

    .venv/bin/python benchmarks/bench_campaign.py            # 10 epochs × 2 modes (20 runs)
    .venv/bin/python benchmarks/bench_campaign.py --epochs 40
    .venv/bin/python benchmarks/bench_campaign.py --full     # the year: 365 epochs × 2 modes = 730 runs

Every run is the paper's length (one revolution + 2 days) on an orbit-family epoch of 2004.
Prints: the serial loop of ``campaign.run_one`` (simulate + figures of merit) and of ``simulate``
alone; the Dask campaign on a local cluster of one worker per core (cluster start-up timed apart);
runs per second per core; the Dask overhead per run, (wall × workers − Σ task time) / runs, as a
share of the mean run; and the resident memory of each worker after the campaign.
"""
import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from workbench import campaign as c  # noqa: E402
from workbench import simulate  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--epochs", type=int, default=10, help="daily epochs from 2004-01-01 (default 10)")
    ap.add_argument("--full", action="store_true", help="the whole year: 365 epochs (730 runs)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--serial-sample", type=int, default=None,
                    help="runs in the serial baseline (default all; the full year uses 40, scaled)")
    a = ap.parse_args()
    n_ep = 365 if a.full else a.epochs
    epochs = c.epoch_range("2004-01-01", "2004-12-31", "1d")[:n_ep]
    plist = c.campaign_params(epochs, modes=("solar", "orbital"))
    n = len(plist)
    sample = a.serial_sample or (40 if a.full else n)
    sample = min(sample, n)
    print(f"{n} runs ({n_ep} epochs × 2 modes, one revolution + 2 days each), {a.workers} workers, "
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
        print(f"the year: {wall / 60:.1f} min (goal ≤ 3 min)")


if __name__ == "__main__":
    main()

"""Recording size (bytes per output sample) and write time: the current ``recording.write_recording``
against the baseline code of commit 6a61b7d, measured in the same run on the same four runs.

The baseline ``workbench/output/recording.py`` is read with ``git show 6a61b7d:workbench/output/recording.py``
into a temporary file and imported as a module of the ``workbench`` package (its relative
imports resolve against the current package; it uses only ``Run`` fields that both have).

usage: .venv/bin/python benchmarks/bench_recording.py      # ~1 min
"""
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import best_of  # noqa: E402

BASELINE = "6a61b7d"
ROOT = Path(__file__).resolve().parents[1]


def load_baseline(tmp):
    src = subprocess.run(["git", "show", f"{BASELINE}:workbench/output/recording.py"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    path = Path(tmp) / "recording_baseline.py"
    path.write_text(src, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("workbench._recording_baseline", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main():
    import rerun as rr

    from workbench import recording
    from workbench import preset, simulate

    print("simulating the paper's four runs …", flush=True)
    runs = {k: simulate(preset(*k)) for k in (("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital"))}
    files = {"solar_orientation": [runs[("I", "solar")], runs[("II", "solar")]],
             "orbital_orientation": [runs[("II", "orbital")], runs[("I", "orbital")]]}
    t0 = time.perf_counter()
    for r in runs.values():
        recording.transient_s(r)           # the reference runs of the phases, once per parameter set
    t_transients = time.perf_counter() - t0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = load_baseline(tmp)
        for name, rs in files.items():
            n = sum(len(r.df) for r in rs)
            out = {}
            for label, mod in (("baseline 6a61b7d", base), ("current", recording)):
                path = Path(tmp) / f"{name}_{label.split()[0]}.rrd"
                t, _ = best_of(lambda: mod.write_recording(path, rs, name, title=name), n=3)
                out[label] = (t, path.stat().st_size)
            bp = Path(tmp) / f"{name}.rbl"
            recording.blueprint_for(rs, name).save(recording.application_id(name), str(bp))
            rows.append((name, n, out, bp.stat().st_size))
    print(f"\nsamples = output times of the two runs in a file; best of 3 writes; rerun-sdk {rr.__version__}")
    print(f"the phases' transients (one first-revolution reference run each, cached per parameter set): "
          f"{t_transients:.2f} s for the four runs, not in the write times below\n")
    print("| file | samples | baseline B/sample | current B/sample | of which blueprint | size ratio "
          "| baseline write, s | current write, s | time ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, n, out, bp_bytes in rows:
        (tb, sb), (tc, sc) = out["baseline 6a61b7d"], out["current"]
        print(f"| {name} | {n} | {sb / n:.0f} ({sb / 1e6:.1f} MB) | {sc / n:.0f} ({sc / 1e6:.1f} MB) "
              f"| {bp_bytes / n:.0f} | {sc / sb:.2f} | {tb:.2f} | {tc:.2f} | {tc / tb:.2f} |")


if __name__ == "__main__":
    main()

"""Command line: ``python -m workbench reproduce`` (the main job) and ``python -m workbench run``.

Bad arguments print one line naming the argument and exit with status 2, never a traceback.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

RECORDINGS = Path("recordings")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


class _Progress:
    """One line per stage with its time, so a long job shows where it is."""

    def __init__(self, total):
        self.total, self.i, self.t0 = total, 0, time.perf_counter()

    def __call__(self, label, fn, *args, **kw):
        self.i += 1
        print(f"[{self.i}/{self.total}] {label} …", end="", flush=True)
        t = time.perf_counter()
        out = fn(*args, **kw)
        print(f" {time.perf_counter() - t:.1f} s", flush=True)
        return out


def _markdown(df, floatfmt=".4g"):
    cols = [(df.index.name or "").replace("|", "\\|")] + [str(c).replace("|", "\\|") for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for idx, row in df.iterrows():
        cells = [str(idx)] + [format(v, floatfmt) if isinstance(v, float) else str(v) for v in row]
        cells = [c.replace("|", "\\|") for c in cells]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _write_tables(out_dir: Path, summary, report):
    from . import atomic
    atomic.write_text(out_dir / "summary.csv", summary.to_csv())
    atomic.write_text(out_dir / "claims.csv", report.to_csv(index=False))
    text = ("# Reproduction of Ignatov & Sazonov (2008): summary\n\n## Runs (after the first revolution)\n\n"
            + _markdown(summary) + "\n\n## The paper's claims\n\n"
            + _markdown(report.set_index("claim")) + "\n")
    atomic.write_text(out_dir / "summary.md", text)
    return text


def _spawn(paths):
    import shutil
    import subprocess
    exe = shutil.which("rerun")
    if exe is None:
        print("--spawn: no `rerun` viewer on PATH; open the files later with the command above")
        return
    try:
        subprocess.Popen([exe, *map(str, paths)], start_new_session=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        print("viewer started")
    except OSError as exc:
        print(f"--spawn: the viewer could not start ({exc})")


def orbits(args) -> int:
    """Orbits I and II over two days: epoch, φ(0), altitude range, nodal period, density range."""
    import numpy as np

    from . import trajectory as tr
    from .orbit import ORBITS

    print("Propagating orbits I and II (2 days, EGM96 16×16 + GOST drag) …", flush=True)
    print("| orbit | epoch (UTC) | φ(0), deg | altitude, km | nodal period, s | density, kg/m³ |")
    print("|---|---|---|---|---|---|")
    for name in ORBITS:
        sol = tr.propagate(name, 2 * 86400.0, 10.0)
        h, rho, nodes = sol.altitude_km(), sol.density_kg_m3(), sol.ascending_nodes_s()
        print(f"| {name} | {sol.epoch_utc} | {np.degrees(sol.phi_rad()[0]):.3f} | "
              f"{h.min():.1f} … {h.max():.1f} | {np.diff(nodes).mean():.2f} | "
              f"{rho.min():.3e} … {rho.max():.3e} |")
    return 0


def reproduce(args) -> int:
    from . import claims, recording
    from .simulate import PAPER_RUNS, preset, simulate

    out = Path(args.out)
    t0 = time.perf_counter()
    steps = 4 + 2 + (0 if args.no_figures else 1) + 1 + (0 if args.no_sweep else 2)
    step = _Progress(steps)
    # independent runs side by side on two threads (the integrator and the assembly kernel
    # release the GIL; runs of one orbit share it through simulate's orbit cache)
    from concurrent.futures import ThreadPoolExecutor
    work = ThreadPoolExecutor(max_workers=2)
    try:
        jobs = {key: work.submit(simulate, preset(*key)) for key in PAPER_RUNS}
        bases = {"solar": (preset("I", "solar"), claims.SOLAR_XI_SWEEP, 0.2),
                 "orbital": (preset("II", "orbital"), claims.ORBITAL_XI_SWEEP, 0.005)}
        # the sweeps' runs queued at once behind them: both cores stay busy meanwhile
        point_jobs = {} if args.no_sweep else {
            m: {xi: work.submit(claims._sweep_point, b, xi) for xi in x if xi != known}
            for m, (b, x, known) in bases.items()}
        runs = {}
        for orbit, mode in PAPER_RUNS:
            runs[(orbit, mode)] = step(f"orbit {orbit}, {mode} orientation: orbit + attitude + b",
                                       jobs[(orbit, mode)].result)
        pool = fig_job = None
        if not args.no_figures:  # drawn in a thread while the claims' runs (numba, no GIL) go on
            from . import figures
            pool = ThreadPoolExecutor(max_workers=1)
            fig_job = pool.submit(figures.save_paper_figures, runs, out / "figures")
        solar = step("recording recordings/solar_orientation.rrd", recording.write_recording,
                     out / "solar_orientation.rrd", [runs[("I", "solar")], runs[("II", "solar")]],
                     "solar_orientation", title="solar orientation: orbits I and II")
        orbital = step("recording recordings/orbital_orientation.rrd", recording.write_recording,
                       out / "orbital_orientation.rrd", [runs[("II", "orbital")], runs[("I", "orbital")]],
                       "orbital_orientation", title="orbital orientation: orbits II and I")
        met_jobs = {k: work.submit(claims.metrics, r) for k, r in runs.items()}
        mets = step("claims and summary", lambda: {k: f.result() for k, f in met_jobs.items()})
        sweeps = {}
        paper_key = {"solar": ("I", "solar"), "orbital": ("II", "orbital")}
        for m, label in (("solar", "ξ sweep, solar (orbit I)"), ("orbital", "ξ sweep, orbital (orbit II)")):
            if m in point_jobs:
                b, x, known = bases[m]
                sweeps[m] = step(label, lambda: claims.xi_sweep(
                    b, x, {known: mets[paper_key[m]], **{xi: f.result() for xi, f in point_jobs[m].items()}}))
    finally:
        work.shutdown(cancel_futures=True)
    if fig_job is not None:
        pngs = step("figures 1а–3г (PNG, drawn meanwhile)", fig_job.result)
        pool.shutdown()
        print(f"      {len(pngs)} figures in {out / 'figures'}")
    summary = claims.summary(runs, mets)
    report = claims.claims_report(runs, sweeps, mets)
    text = _write_tables(out, summary, report)
    print()
    print(text)
    n_ok = int(report.holds.sum())
    print(f"{n_ok} of {len(report)} claims hold (see {out / 'summary.md'}, {out / 'claims.csv'}).")
    print(f"done in {time.perf_counter() - t0:.1f} s. Look at the runs with:")
    print(f"    rerun {solar}\n    rerun {orbital}")
    if args.spawn:
        _spawn([solar, orbital])
    return 0


def run_one(args) -> int:
    from . import claims, recording
    from .simulate import Params, simulate
    from .trajectory import AtmosphereIndices

    points = tuple(tuple(p) for p in args.point) if args.point else None
    kw = dict(orbit=args.orbit, mode=args.mode, xi_1_s=args.xi, duration_s=args.duration,
              step_after_s=args.step, step_first_rev_s=args.step_first, c0_m2_kg=args.c0,
              indices=AtmosphereIndices(F107=args.F107, F81=args.F81, Ap=args.Ap),
              orbital_signs=tuple(args.signs), n_max=args.n_max)
    if points:
        kw["points_B_m"] = points
    params = Params(**kw)
    t0 = time.perf_counter()
    print(f"running orbit {args.orbit}, {args.mode} …", flush=True)
    r = simulate(params)
    print(f"simulated {r.t_s[-1]:.0f} s in {time.perf_counter() - t0:.1f} s")
    summary = claims.summary({(params.orbit_name, params.mode): r})
    print(_markdown(summary))
    if args.out:
        path = recording.write_recording(args.out, [r], recording_id=Path(args.out).stem)
        print(f"recording: rerun {path}")
    if args.csv:
        from . import atomic
        atomic.write_text(args.csv, r.df.to_csv())
        print(f"table: {args.csv}")
    return 0


def _signed(text):
    v = int(text)
    if v not in (-1, 1):
        raise argparse.ArgumentTypeError(f"{text!r} must be +1 or -1")
    return v


def build_parser():
    parser = _Parser(prog="python -m workbench",
                     description="Micro-acceleration workbench: Ignatov & Sazonov, KIAM preprint 91 (2008).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    rp = sub.add_parser("reproduce", help="the paper's four runs: recordings, figures, summary, claims",
                        description="Run the paper's four runs (orbits I and II in solar orientation, "
                                    "orbits II and I in orbital orientation); write two Rerun recordings, "
                                    "the figures 1а–3г as PNG, a summary and the claims report.")
    rp.add_argument("--out", default=str(RECORDINGS), help="output folder (default: recordings)")
    rp.add_argument("--spawn", action="store_true", help="open the Rerun viewer when done")
    rp.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rp.add_argument("--no-sweep", action="store_true", help="skip the ξ sweeps of the claims report")
    sub.add_parser("orbits", help="orbits I and II alone: a table of φ(0), altitudes, periods, densities")
    ru = sub.add_parser("run", help="one run with any parameter overridden",
                        description="One run of the model; prints its summary, optionally writes a recording.")
    ru.add_argument("--orbit", default="I", choices=["I", "II"])
    ru.add_argument("--mode", default="solar", choices=["solar", "orbital"])
    ru.add_argument("--xi", type=float, default=None, help="gain ξ, 1/s (default 0.2 solar, 0.005 orbital)")
    ru.add_argument("--point", type=float, nargs=3, action="append", metavar=("X1", "X2", "X3"),
                    help="body point for b, m (repeatable; default the paper's P = -2.5 0.7 0.7)")
    ru.add_argument("--duration", type=float, default=None, help="s (default one revolution + 2 days)")
    ru.add_argument("--step", type=float, default=10.0, help="output step after the first revolution, s")
    ru.add_argument("--step-first", type=float, default=1.0, help="output step in the first revolution, s")
    ru.add_argument("--F107", type=float, default=150.0, help="daily solar flux, sfu")
    ru.add_argument("--F81", type=float, default=150.0, help="81-day mean flux, sfu")
    ru.add_argument("--Ap", type=float, default=12.0, help="daily geomagnetic index")
    ru.add_argument("--c0", type=float, default=None, help="orbit ballistic coefficient, m²/kg")
    ru.add_argument("--signs", type=_signed, nargs=2, default=[1, 1], metavar=("S1", "S2"),
                    help="orbital mode: Ox1 = S1·OX3, Ox2 = S2·OX2")
    ru.add_argument("--n-max", type=int, default=16, help="geopotential degree and order")
    ru.add_argument("--out", default=None, help="write a Rerun recording here (.rrd)")
    ru.add_argument("--csv", default=None, help="write the run's table here (.csv)")
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "reproduce":
            return reproduce(args)
        if args.command == "orbits":
            return orbits(args)
        return run_one(args)
    except ValueError as exc:  # bad parameter values: one line naming the field
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"{parser.prog}: run failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted; earlier results are untouched", file=sys.stderr)
        return 130

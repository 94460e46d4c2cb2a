"""Command line: ``python -m workbench reproduce`` (the main job) and ``python -m workbench run``.

Bad arguments print one line naming the argument and exit with status 2, never a traceback;
every output path is checked before the first run starts.  Ctrl-C prints one line and exits
with status 130; ``reproduce`` writes into a temporary folder inside its output folder and
moves the finished set in at the end, so an interrupted job leaves the previous set as it was.
"""
from __future__ import annotations

import argparse
import contextlib
import gc
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

from workbench.atomic import BadOutput, check_output_file, check_output_folder
from workbench.atomic import nearest_existing as _nearest_existing

RECORDINGS = Path("recordings")
PROGRESS_MIN_S = 3.0          # show a progress bar for runs estimated to take longer than this
CLI_MEMORY_SHARE = 0.5        # `run` also holds the transient's reference run and the recording's
#                               columns beside the run itself: plan the run for half the memory
VIEWER_GRACE_S = 1.5          # a viewer still running after this long counts as started
VIEWERS = []                  # viewers started by --spawn (subprocess.Popen), still running
REPRODUCE_PRODUCTS = ("solar_orientation.rrd", "orbital_orientation.rrd", "summary.md",
                      "summary.csv", "claims.csv", "figures")
# options of `run` and the Params fields they set, so an error names both
OPTION_OF_FIELD = {"step_first_rev_s": "--step-first", "step_after_s": "--step", "duration_s": "--duration",
                   "xi_1_s": "--xi", "points_B_m": "--point", "c0_m2_kg": "--c0", "n_max": "--n-max",
                   "orbital_signs": "--signs", "capacity_Nms": "--capacity", "momentum_tau_s": "--momentum-tau",
                   "momentum_angle_max_deg": "--momentum-angle-max", "momentum": "--momentum"}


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


class SimProgress:
    """``simulate(progress=...)``: a tqdm bar of the simulated time with an estimate of the time
    left, on stderr when it is a terminal, only for runs estimated to take more than
    PROGRESS_MIN_S (a log or a pipe gets the one-line estimate ``run`` prints instead)."""

    MININTERVAL_S = 0.5   # redraw at most this often

    def __init__(self, label, expected_s):
        self.label, self.show, self.bar = label, expected_s > PROGRESS_MIN_S, None

    def __call__(self, t_done_s, duration_s):
        if not self.show:
            return
        done = min(float(t_done_s), float(duration_s))
        if self.bar is None:
            from tqdm import tqdm
            self.bar = tqdm(total=float(duration_s), initial=done, desc=self.label, file=sys.stderr,
                            leave=False, dynamic_ncols=True, disable=not sys.stderr.isatty(),
                            mininterval=self.MININTERVAL_S,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s simulated "
                                       "[{elapsed}<{remaining}]")
        elif done > self.bar.n:
            self.bar.update(done - self.bar.n)
        if t_done_s >= duration_s:
            self.close()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _simulate(params, label):
    """simulate(params) with a progress bar when it is expected to be long."""
    from workbench.study.simulate import estimate, simulate
    bar = SimProgress(label, estimate(params).seconds)
    try:
        return simulate(params, progress=bar)
    finally:
        bar.close()


# output paths are checked before any work (workbench.atomic: check_output_file, check_output_folder)


@contextlib.contextmanager
def _loading():
    """Imports without garbage collections, then their objects frozen out of later ones: the
    models, pandas and Rerun make ~10⁵ objects that live to the end, and the collections that
    scan them again and again while they load cost a quarter of the import time."""
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        gc.enable()


def _interrupted(exc) -> bool:
    """A KeyboardInterrupt, or numba's ``SystemError: CPUDispatcher(...) returned a result with an
    exception set`` whose context is one (Ctrl-C while a compiled kernel runs)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


@contextlib.contextmanager
def _sigint_deferred():
    """Hold Ctrl-C off for the few renames that swap a finished set in (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, lambda *a: None)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _swap_in(staging: Path, out: Path):
    """Move the products of a finished `reproduce` from ``staging`` into ``out`` (renames on one
    file system, with Ctrl-C held off), then remove ``staging`` and what it replaced."""
    from workbench import atomic
    out.mkdir(parents=True, exist_ok=True)
    old = staging / ".replaced"
    with _sigint_deferred():
        old.mkdir(exist_ok=True)
        for name in REPRODUCE_PRODUCTS:
            src = staging / name
            if not src.exists():
                continue
            dst = out / name
            if src.is_dir():
                if dst.exists():
                    os.rename(dst, old / name)
                os.rename(src, dst)
            else:
                os.replace(src, dst)
    atomic.discard(staging)


def _markdown(df, floatfmt=".4g"):
    cols = [(df.index.name or "").replace("|", "\\|")] + [str(c).replace("|", "\\|") for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for idx, row in df.iterrows():
        cells = [str(idx)] + [format(v, floatfmt) if isinstance(v, float) else str(v) for v in row]
        cells = [c.replace("|", "\\|") for c in cells]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _plain(markdown: str) -> str:
    """A Markdown table as the terminal shows it: '|' inside cells unescaped (|b|, not \\|b\\|)."""
    return markdown.replace("\\|", "|")


def _write_tables(out_dir: Path, summary, report):
    from workbench import atomic
    atomic.write_text(out_dir / "summary.csv", summary.to_csv())
    atomic.write_text(out_dir / "claims.csv", report.to_csv(index=False))
    text = ("# Reproduction of Ignatov & Sazonov (2008): summary\n\n## Runs (after the first revolution)\n\n"
            + _markdown(summary) + "\n\n## The paper's claims\n\n"
            + _markdown(report.set_index("claim")) + "\n")
    atomic.write_text(out_dir / "summary.md", text)
    return text


def _viewer():
    """The `rerun` viewer of this environment: beside the interpreter (a venv used without being
    activated), else on PATH."""
    import shutil
    here = Path(sys.executable).parent / "rerun"
    if here.is_file() and os.access(here, os.X_OK):
        return str(here)
    return shutil.which("rerun")


def _spawn(paths):
    import subprocess
    import tempfile
    exe = _viewer()
    if exe is None:
        print("--spawn: no `rerun` viewer beside the interpreter or on PATH; open the files later "
              "with the command above")
        return
    with tempfile.TemporaryFile() as log:   # the viewer's stderr, read if it dies at once
        try:
            proc = subprocess.Popen([exe, "--bind", "127.0.0.1", *map(str, paths)], start_new_session=True,
                                    stdout=subprocess.DEVNULL, stderr=log)
        except OSError as exc:
            print(f"--spawn: the viewer could not start ({exc})")
            return
        try:
            status = proc.wait(timeout=VIEWER_GRACE_S)
        except subprocess.TimeoutExpired:
            VIEWERS.append(proc)    # it outlives this call: keep its handle (no ResourceWarning)
            print(f"viewer started ({exe}, listening on 127.0.0.1 only)")
            return
        log.seek(0)
        lines = [ln for ln in log.read().decode(errors="replace").splitlines() if ln.strip()]
    print(f"--spawn: the viewer exited at once (status {status})"
          + (f": {lines[-1].strip()}" if lines else "") + "; open the files later with the command above")


def orbits(args) -> int:
    """Orbits I and II over two days: epoch, φ(0), altitude range, nodal period, density range."""
    import numpy as np

    from workbench.dynamics import trajectory as tr
    from workbench import warmup
    from workbench.dynamics.orbit import ORBITS

    warmup.finish()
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


def _after_compile(compiled_s) -> str:
    """' (and 52 s compiling the kernels before)' when this run compiled them, else ''."""
    return "" if compiled_s is None else f" (and {compiled_s:.0f} s compiling the kernels before)"


def reproduce(args, figure_pool=None) -> int:
    """The paper's four runs, both recordings, the figures, the summary and the claims.  The
    PNGs are drawn by ``figure_pool`` (a ``figure_worker.FigurePool``, started by ``main``
    before the models load; made here if not given), stopped here in any case."""
    with _loading():
        from workbench import atomic, warmup
        from workbench.output import figures
        from workbench.study.simulate import PAPER_RUNS, preset

    out = check_output_folder("--out", args.out)
    for folder in (out, out / "figures"):   # left by killed runs
        atomic.remove_stale_temporaries(folder)
    created = not out.exists()
    # the set is made in out/.reproduce.<pid>.tmp/ (inside out: one file system, so the final
    # moves are renames even when out is a mount point) and moved in when complete
    staging = atomic.temporary_name(out / "reproduce")
    atomic.discard(staging)
    staging.mkdir(parents=True)
    # independent runs side by side on two threads (the integrator and the assembly kernel
    # release the GIL; runs of one orbit share it through simulate's orbit cache)
    from concurrent.futures import ThreadPoolExecutor
    if not args.no_figures and figure_pool is None:
        from workbench.output.figure_worker import FigurePool
        figure_pool = FigurePool()
    work = ThreadPoolExecutor(max_workers=2)
    try:
        # A first run: this process's share of the compilation; then the orbital runs and their
        # sweep start while the helper process still compiles Rodas5P's loop, which only the
        # solar runs call (warmup.finish waits for it).  Warm: both do nothing.
        warmup.finish_here()

        def submit_runs(mode):
            return {key: work.submit(_simulate, preset(*key), f"orbit {key[0]}, {key[1]} orientation")
                    for key in PAPER_RUNS if key[1] == mode}

        jobs = submit_runs("orbital")
        with _loading():              # while the runs go on: the claims' modules and Rerun
            from workbench.study import claims
            from workbench.output import recording
        bases = {"orbital": (preset("II", "orbital"), claims.ORBITAL_XI_SWEEP, 0.005),
                 "solar": (preset("I", "solar"), claims.SOLAR_XI_SWEEP, 0.2)}

        def submit_points(mode):   # a sweep's runs, queued behind the paper runs: both cores stay busy
            b, x, known = bases[mode]
            return {xi: work.submit(claims._sweep_point, b, xi) for xi in x if xi != known}

        point_jobs = {} if args.no_sweep else {"orbital": submit_points("orbital")}
        compiled_s = warmup.finish()
        t0 = time.perf_counter()
        jobs.update(submit_runs("solar"))
        if not args.no_sweep:
            point_jobs["solar"] = submit_points("solar")
        steps = 4 + 2 + (0 if args.no_figures else 1) + 1 + (0 if args.no_sweep else 2)
        step = _Progress(steps)
        runs, references = {}, {}

        def finish(key):
            run = jobs[key].result()
            if figure_pool is not None:   # its figures drawn by the other processes from now on
                ref = references[key] = claims.unperturbed(run)   # the claims' too
                figure_pool.draw(staging / "figures",
                                 {key: figures.PanelData.of(run, figures.transient_s(run, ref))})
            return run

        for orbit, mode in PAPER_RUNS:
            runs[(orbit, mode)] = step(f"orbit {orbit}, {mode} orientation: orbit + attitude + b",
                                       finish, (orbit, mode))
        met_jobs = {k: work.submit(claims.metrics, r, references.get(k)) for k, r in runs.items()}
        step(f"recording {out / 'solar_orientation.rrd'}", recording.write_recording,
             staging / "solar_orientation.rrd", [runs[("I", "solar")], runs[("II", "solar")]],
             "solar_orientation", title="solar orientation: orbits I and II")
        step(f"recording {out / 'orbital_orientation.rrd'}", recording.write_recording,
             staging / "orbital_orientation.rrd", [runs[("II", "orbital")], runs[("I", "orbital")]],
             "orbital_orientation", title="orbital orientation: orbits II and I")
        mets = step("claims and summary", lambda: {k: f.result() for k, f in met_jobs.items()})
        sweeps = {}
        paper_key = {"solar": ("I", "solar"), "orbital": ("II", "orbital")}
        for m, label in (("solar", "ξ sweep, solar (orbit I)"), ("orbital", "ξ sweep, orbital (orbit II)")):
            if m in point_jobs:
                b, x, known = bases[m]
                sweeps[m] = step(label, lambda: claims.xi_sweep(
                    b, x, {known: mets[paper_key[m]], **{xi: f.result() for xi, f in point_jobs[m].items()}}))
        if figure_pool is not None:
            pngs = step("figures 1а–3г (PNG, drawn meanwhile in two processes)", figure_pool.result)
            print(f"      {len(pngs)} figures in {out / 'figures'}")
        summary = claims.summary(runs, mets)
        report = claims.claims_report(runs, sweeps, mets)
        text = _write_tables(staging, summary, report)
        _swap_in(staging, out)
    finally:
        if figure_pool is not None:  # an interrupted job: the figure workers stop first, then clean up
            figure_pool.stop()
        work.shutdown(wait=True, cancel_futures=True)
        atomic.discard(staging)
        if created and not any(out.iterdir()):
            out.rmdir()            # a first run that did not finish leaves no empty folder
    solar, orbital = out / "solar_orientation.rrd", out / "orbital_orientation.rrd"
    print()
    print(_plain(text))
    n_ok = int(report.holds.sum())
    print(f"{n_ok} of {len(report)} claims hold (see {out / 'summary.md'}, {out / 'claims.csv'}).")
    for _, row in report[~report.holds].iterrows():
        print(f"    does not hold: {row['claim']} ({row['run']}): {row['measured']}, wanted {row['criterion']}")
    print(f"done in {time.perf_counter() - t0:.1f} s{_after_compile(compiled_s)}. Look at the runs with:")
    print(f"    rerun {solar}\n    rerun {orbital}")
    if args.spawn:
        _spawn([solar, orbital])
    return 0


MOMENTUM_COLUMNS = {"H_max_Nms": "max|H|, N·m·s", "H_rate_last_Nms_per_day": "late rate, N·m·s/day",
                    "H_days_to_capacity": "days to capacity", "unloadings": "unloadings",
                    "b_max_m_s2": "max|b| at P, m/s²", "perp_max_m_s2": "max perp at P, m/s²",
                    "iss_compliant_P": "ISS-compliant at P", "vol_frac_iss": "compartment ISS-compliant",
                    "b_rot_max_m_s2": "rotational part of b at P, m/s²", "array_cos_mean": "mean cos (array)",
                    "array_power_frac": "array power fraction", "angle_min_deg": "angle min, deg",
                    "angle_max_deg": "angle max, deg"}
MOMENTUM_PRODUCTS = ("momentum_solar.rrd", "momentum_orbital.rrd", "momentum.csv", "momentum.md",
                     "momentum_claims.csv")
MOMENTUM_FIGURES = "momentum"      # the PNGs' folder inside --out (reproduce replaces figures/ whole)


def momentum(args) -> int:
    """The paper's four runs over ``--days`` with and without momentum management: the two
    recordings, the table, the claims of momentum management and the PNGs."""
    from workbench import atomic, warmup
    from workbench.output import figures, recording
    from workbench.study import claims
    from workbench.study import wheel_budget as wb
    from workbench.study.simulate import PAPER_RUNS, preset
    import pandas as pd
    if not (args.days > 0 and args.days <= 60 and args.days == args.days):
        raise ValueError(f"--days={args.days} must be within 0 < days <= 60")
    preset("I", "solar", capacity_Nms=args.capacity)   # refuses a bad --capacity before any work
    out = check_output_folder("--out", args.out)
    for name in MOMENTUM_PRODUCTS:
        check_output_file("--out", str(out / name))
    check_output_folder("--out", str(out / MOMENTUM_FIGURES))
    compiled_s = warmup.finish()
    t0 = time.perf_counter()
    step = _Progress(2 * len(PAPER_RUNS) + 4)
    runs, rows = {}, []
    for orbit, mode in PAPER_RUNS:
        for mom in ("none", "limit"):
            p = preset(orbit, mode, momentum=mom, capacity_Nms=args.capacity, duration_s=args.days * 86400.0)
            r = step(f"orbit {orbit}, {mode}, momentum {mom}, {args.days:g} days", _simulate, p,
                     f"orbit {orbit}, {mode}, {mom}")
            runs[(orbit, mode, mom)] = r
            rows.append(wb.comparison_row(r))
    by_mode = {mode: [runs[k] for k in runs if k[1] == mode] for mode in ("solar", "orbital")}
    for mode, rs in by_mode.items():
        step(f"recording {out / f'momentum_{mode}.rrd'}", recording.write_momentum_recording,
             out / f"momentum_{mode}.rrd", rs, f"momentum_{mode}", title=f"{mode} orientation: momentum none and limit")
    pngs = step(f"figures in {out / MOMENTUM_FIGURES}", figures.save_momentum_figures, by_mode, out / MOMENTUM_FIGURES)
    table = pd.DataFrame(rows).set_index(["orbit", "mode", "momentum"])
    report = claims.momentum_claims(table)
    atomic.write_text(out / "momentum.csv", table.to_csv())
    atomic.write_text(out / "momentum_claims.csv", report.to_csv(index=False))
    late = f"late rate (days {table['late_from_days'].min():.3g}–{table['days'].max():.3g}), N·m·s/day"
    shown = table[[c for c in MOMENTUM_COLUMNS if c in table]].rename(
        columns={**MOMENTUM_COLUMNS, "H_rate_last_Nms_per_day": late})
    n_ok = int(report.holds.sum())
    text = (f"# Momentum management over {args.days:g} days (capacity {args.capacity:g} N·m·s)\n\n"
            + _markdown(shown.set_axis([f"orbit {o}, {m}, {mo}" for o, m, mo in shown.index]).rename_axis("run"))
            + f"\n\n## Claims of momentum management (docs/model.md §14.6)\n\n{n_ok} of {len(report)} hold.\n\n"
            + _markdown(report.set_index("claim")) + "\n")
    atomic.write_text(out / "momentum.md", text)
    print()
    print(_plain(text))
    for _, row in report[~report.holds].iterrows():
        print(f"    does not hold: {row['claim']} ({row['run']}): {row['measured']}, wanted {row['criterion']}")
    print(f"done in {time.perf_counter() - t0:.1f} s{_after_compile(compiled_s)}; table {out / 'momentum.csv'}, {len(pngs)} PNGs in "
          f"{out / MOMENTUM_FIGURES}. Look at the runs with:")
    print(f"    rerun {out / 'momentum_solar.rrd'}\n    rerun {out / 'momentum_orbital.rrd'}")
    return 0


def atmosphere(args) -> int:
    """The paper's four runs under three atmospheres: two recordings and the comparison table."""
    from workbench import atomic, warmup
    from workbench.output import recording
    from workbench.study import sensitivity
    out = check_output_folder("--out", args.out)
    for name in ("atmosphere_solar.rrd", "atmosphere_orbital.rrd", "atmosphere.csv", "atmosphere.md"):
        check_output_file("--out", str(out / name))
    compiled_s = warmup.finish()
    t0 = time.perf_counter()
    step = _Progress(5)
    runs = step("12 runs: 4 cases × 3 atmospheres", sensitivity.run_variants)
    for mode in ("solar", "orbital"):
        rs = [runs[(o, m, v)] for (o, m) in sensitivity.PAPER_RUNS if m == mode for v in sensitivity.VARIANTS]
        step(f"recording {out / f'atmosphere_{mode}.rrd'}", recording.write_recording,
             out / f"atmosphere_{mode}.rrd", rs, f"atmosphere_{mode}", title=f"{mode} orientation: three atmospheres")
    table = step("comparison", sensitivity.compare, runs)
    changed = step("claims whose verdict changes", sensitivity.verdicts, runs)
    atomic.write_text(out / "atmosphere.csv", table.to_csv())
    text = ("# The paper's runs under three atmospheres\n\n"
            + "\n".join(f"* `{k}`: {v}" for k, v in sensitivity.VARIANT_TEXT.items()) + "\n\n"
            + _markdown(table.set_axis([f"orbit {o}, {m}: {v}" for o, m, v in table.index]).rename_axis(
                "run: atmosphere")) + "\n\n## Claims whose verdict changes\n\n"
            + (_markdown(changed.set_index("claim")) if len(changed) else "none") + "\n")
    atomic.write_text(out / "atmosphere.md", text)
    print()
    print(_plain(text))
    print(f"done in {time.perf_counter() - t0:.1f} s{_after_compile(compiled_s)}; table {out / 'atmosphere.csv'}")
    return 0


def _run_params(args):
    """The Params of `run`'s arguments."""
    from workbench.study.simulate import Params, preset
    from workbench.dynamics.trajectory import AtmosphereIndices
    points = tuple(tuple(p) for p in args.point) if args.point else None
    kw = dict(xi_1_s=args.xi, duration_s=args.duration,
              step_after_s=args.step, step_first_rev_s=args.step_first, c0_m2_kg=args.c0,
              indices=AtmosphereIndices(F107=args.F107, F81=args.F81, Ap=args.Ap),
              n_max=args.n_max, atmosphere=args.atmosphere,
              space_weather=args.space_weather, momentum=args.momentum, capacity_Nms=args.capacity,
              momentum_tau_s=args.momentum_tau, momentum_angle_max_deg=args.momentum_angle_max)
    if points:
        kw["points_B_m"] = points
    if args.signs is not None:
        kw["orbital_signs"] = tuple(args.signs)
    if getattr(args, "ox2", None) is not None:
        from workbench.study.simulate import resolve_ox2
        kw["orbital_signs"] = (kw.get("orbital_signs", (1, 1))[0],
                               resolve_ox2(args.ox2, Params(orbit=args.orbit).initial_state))
    return preset(args.orbit, args.mode, **kw)     # neither given: the paper's run (orbit I: Ox2 = −OX2)


def run_one(args) -> int:
    from workbench import atomic, warmup
    from workbench.study import claims
    from workbench.study.simulate import check_fits, estimate, memory_available
    from workbench.dynamics.trajectory import ReentryError

    if args.out:
        check_output_file("--out", args.out)
    if args.csv:
        check_output_file("--csv", args.csv)
    params = _run_params(args)
    room, limit = memory_available()
    # the summary's spectrum of b comes on top of the run (claims.metrics_bytes: ~90 MB for 30
    # days, ~1.3 GB for a year at 10 s)
    check_fits(params, available_bytes=CLI_MEMORY_SHARE * room, source=limit, summary=True)
    for target in (args.out, args.csv):
        if target:
            atomic.remove_stale_temporaries(Path(target).absolute().parent)
    e = estimate(params)
    warmup.finish()                  # the arguments are good: compile what a run needs, if cold
    t0 = time.perf_counter()
    print(f"running orbit {args.orbit}, {args.mode} …", flush=True)
    if e.seconds > PROGRESS_MIN_S:
        print(f"      about {e.rows:.3g} output rows, {e.bytes / 1e9:.2g} GB, {e.seconds:.0f} s (estimated)",
              flush=True)
    try:
        r = _simulate(params, f"orbit {args.orbit}, {args.mode}")
    except ReentryError as exc:     # what was computed is saved, where the message says
        raise RuntimeError(_save_partial(exc, args)) from None
    print(f"simulated {r.t_s[-1]:.0f} s in {time.perf_counter() - t0:.1f} s")
    # the summary before the outputs: its spectrum of b is a long run's largest transient
    # (a 30-day run: ~80 MB), so it comes while the least else is held (printed at the end)
    release_freed_memory()
    summary = claims.summary({(params.orbit_name, params.mode): r})
    release_freed_memory()
    # both files staged beside their targets, then swapped in together (Ctrl-C held off): an
    # interrupted or failed job leaves both old files, a finished one both new ones
    staged = {}
    try:
        if args.out:
            from workbench.output import recording   # Rerun: ~36 MB resident, only when asked for
            staged[args.out] = atomic.temporary_name(args.out)
            with _writing(args.out):
                recording.write_recording(staged[args.out], [r], recording_id=Path(args.out).stem,
                                          release=release_freed_memory)
            release_freed_memory()
        if args.csv:
            staged[args.csv] = atomic.temporary_name(args.csv)
            with _writing(args.csv):
                write_csv(staged[args.csv], r, args.csv)
        with _sigint_deferred(), _writing(", ".join(staged)):
            for final, tmp in staged.items():
                os.replace(tmp, final)
    finally:
        for tmp in staged.values():
            atomic.discard(tmp)
    if args.out:
        print(f"recording: rerun {args.out}")
    if args.csv:
        print(f"table: {args.csv}")
    print(_plain(_markdown(summary)))
    for run_name, cells in summary.attrs.get("missing", {}).items():
        for column, why in cells.items():
            print(f"      {column}: not measured, {why}")
    return 0


def release_freed_memory() -> None:
    """Hand freed heap pages back to the system between the phases of a run: glibc (and
    pyarrow's pool) keep them resident, and a long run's next phase would peak on top of them
    (a 30-day run: ~30 MB).  No effect on any number; a no-op where malloc_trim is missing."""
    import ctypes
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass
    pa = sys.modules.get("pyarrow")
    if pa is not None:
        pa.default_memory_pool().release_unused()


CSV_CHUNK_ROWS = 50_000       # a large table is written in pieces, with a progress bar
CSV_SECONDS_PER_ROW = 80e-6   # pandas' to_csv of a run's table: 250 s for a year at 10 s (3.2e6 rows; issue 21)


def write_csv(path, run, label):
    """A run's table (``run.df``, or a DataFrame) as CSV at ``path``, in pieces read from the run
    (a long, streamed run's table is never whole in memory), with a bar on a terminal and a line
    first when it takes long (a year at 10 s: 3·10⁶ rows, minutes).  The same text as one
    ``to_csv``: pandas formats a datetime column per internal chunk of rows (100 000 cells), so
    the pieces are whole numbers of those chunks."""
    from workbench.dynamics.attitude import OUT_COLUMNS
    if hasattr(run, "iloc"):                          # a DataFrame
        n, cols = len(run), list(run.columns)
        part = lambda a, b: run.iloc[a:b]
    else:
        n, cols = len(run.t_s), ["utc", *OUT_COLUMNS]
        part = lambda a, b: run.columns(OUT_COLUMNS, a, b, utc=True)
    chunk = max(100_000 // max(len(cols), 1), 1)       # pandas' own (csvs.CSVFormatter)
    piece = max(CSV_CHUNK_ROWS // chunk, 1) * chunk
    expected_s = n * CSV_SECONDS_PER_ROW
    if expected_s > PROGRESS_MIN_S:
        print(f"writing the table {label}: {n} rows, about {expected_s:.0f} s …", flush=True)
    from tqdm import tqdm
    with open(path, "w", encoding="utf-8", newline="") as f, \
            tqdm(total=n, desc=f"table {label}", unit="rows", file=sys.stderr, leave=False,
                 disable=not (sys.stderr.isatty() and expected_s > PROGRESS_MIN_S)) as bar:
        for i in range(0, max(n, 1), piece):
            part(i, i + piece).to_csv(f, header=i == 0, chunksize=chunk)
            bar.update(min(piece, n - i))


class OutputError(RuntimeError):
    """Writing an output failed after the up-front checks (a full disk, an I/O error); one line."""


@contextlib.contextmanager
def _writing(path):
    """Turn a failure to write ``path`` into one line naming the file and the errno."""
    import errno
    try:
        yield
    except OSError as exc:
        name = errno.errorcode.get(exc.errno, "") if exc.errno else ""
        raise OutputError(f"writing {path}: {exc.strerror or exc}" + (f" ({name})" if name else "")) from None
    except RuntimeError as exc:   # Rerun's file writer: its errno is only in its own log
        folder = _nearest_existing(Path(str(path).split(", ")[0]).parent)
        try:
            st = os.statvfs(folder)
            free = f"; {st.f_bavail * st.f_frsize / 1e6:.3g} MB free on {folder} now"
        except OSError:
            free = ""
        raise OutputError(f"writing {path}: the recording could not be written ({exc}){free}; "
                          "is the disk full?") from None


def _save_partial(exc, args) -> str:
    """The orbit up to a re-entry, saved as CSV beside the run's outputs (or in recordings/);
    the message, with where it went."""
    import numpy as np
    import pandas as pd
    from workbench import atomic
    sol = exc.partial
    target = Path(args.csv or args.out or RECORDINGS / "run.csv")
    path = target.with_name(f"{target.stem}.partial_orbit.csv")
    text = str(exc).replace("; the partial solution is in .partial", "")
    if sol is None or not len(sol.t_s):
        return text
    df = pd.DataFrame({"utc": sol.utc, "h_km": sol.altitude_km(),
                       **{f"r{i + 1}_G_m": sol.r_G_m[:, i] for i in range(3)},
                       **{f"v{i + 1}_G_m_s": sol.v_G_m_s[:, i] for i in range(3)}},
                      index=pd.Index(np.asarray(sol.t_s), name="t_s"))
    try:
        atomic.write_text(path, df.to_csv())
    except OSError as err:
        return f"{text}; the orbit up to there could not be saved to {path} ({err.strerror or err})"
    return f"{text}; the orbit up to there is in {path}"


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
    rp.add_argument("--out", default=str(RECORDINGS), help="output folder (default: %(default)s)")
    rp.add_argument("--spawn", action="store_true", help="open the Rerun viewer when done")
    rp.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rp.add_argument("--no-sweep", action="store_true", help="skip the ξ sweeps of the claims report")
    sub.add_parser("orbits", help="orbits I and II alone: a table of φ(0), altitudes, periods, densities",
                   description="Orbits I and II alone (no attitude): propagate each over 2 days (EGM96 "
                               "16×16 and GOST drag) and print a table of the epoch, φ(0), the altitude "
                               "range, the nodal period and the density range along the orbit.")
    ru = sub.add_parser("run", help="one run with any parameter overridden",
                        description="One run of the model; prints its summary, optionally writes a recording.")
    ru.add_argument("--orbit", default="I", choices=["I", "II"], help="(default: %(default)s)")
    ru.add_argument("--mode", default="solar", choices=["solar", "orbital"], help="(default: %(default)s)")
    ru.add_argument("--xi", type=float, default=None, help="gain ξ, 1/s (default 0.2 solar, 0.005 orbital)")
    ru.add_argument("--point", type=float, nargs=3, action="append", metavar=("X1", "X2", "X3"),
                    help="body point for b, m (repeatable; default the paper's P = -2.5 0.7 0.7)")
    ru.add_argument("--duration", type=float, default=None, help="s (default one revolution + 2 days)")
    ru.add_argument("--step", type=float, default=10.0, help="output step after the first revolution, s (default: %(default)s)")
    ru.add_argument("--step-first", type=float, default=1.0, help="output step in the first revolution, s (default: %(default)s)")
    ru.add_argument("--F107", type=float, default=150.0, help="daily solar flux, sfu (default: %(default)s)")
    ru.add_argument("--F81", type=float, default=150.0, help="81-day mean flux, sfu (default: %(default)s)")
    ru.add_argument("--Ap", type=float, default=12.0, help="daily geomagnetic index (default: %(default)s)")
    ru.add_argument("--c0", type=float, default=None, help="orbit ballistic coefficient, m²/kg (default: S_v/m of the nominal attitude)")
    ru.add_argument("--signs", type=_signed, nargs=2, default=None, metavar=("S1", "S2"),
                    help="orbital mode: Ox1 = S1·OX3, Ox2 = S2·OX2 (default: the paper's run, as reproduce: "
                         "1 1, orbit I 1 −1, the arrays' side facing the Sun)")
    ru.add_argument("--ox2", default=None, choices=["auto", "+1", "-1"],
                    help="orbital mode: Ox2 = ±OX2, overriding S2; auto: the side facing the Sun at the epoch")
    ru.add_argument("--atmosphere", default="gost", choices=["gost", "nrlmsis2.1"],
                    help="density model (default: %(default)s, GOST R 25645.166-2004)")
    ru.add_argument("--space-weather", default="paper", choices=["paper", "observed"],
                    help="indices: the paper's constant --F107/--F81/--Ap, or the observed ones of each "
                         "day (CelesTrak SW-All.csv) (default: %(default)s)")
    ru.add_argument("--n-max", type=int, default=16, help="geopotential degree and order (default: %(default)s)")
    ru.add_argument("--momentum", default="none", choices=["none", "limit"],
                    help="momentum management: none (the paper) or limit (docs/model.md §14) (default: %(default)s)")
    ru.add_argument("--capacity", type=float, default=1000.0,
                    help="wheel capacity, N·m·s, a parameter of the run (default: %(default)s)")
    ru.add_argument("--momentum-tau", type=float, default=None,
                    help="limit: time constant of the momentum feedback, s (default 1 day; 4 revolutions … 30 days)")
    ru.add_argument("--momentum-angle-max", type=float, default=None,
                    help="limit: bound of the turn ψ (solar, <= 45) or the pitch bias (orbital, <= 10), deg")
    ru.add_argument("--out", default=None, help="write a Rerun recording here (.rrd; default: none)")
    ru.add_argument("--csv", default=None, help="write the run's table here (.csv; default: none)")
    ap = sub.add_parser("atmosphere", help="the paper's four runs under GOST (paper and observed indices) "
                                           "and NRLMSIS 2.1 (observed): recordings and a comparison table",
                        description="How much of the paper's result depends on the atmosphere: the four "
                                    "runs under (a) GOST with the paper's indices, (b) GOST with the observed "
                                    "indices of February 2004, (c) NRLMSIS 2.1 with the observed indices. "
                                    "Writes atmosphere_solar.rrd, atmosphere_orbital.rrd (the variants "
                                    "overlaid), atmosphere.csv and atmosphere.md.")
    ap.add_argument("--out", default=str(RECORDINGS), help="output folder (default: %(default)s)")
    mp = sub.add_parser("momentum", help="the paper's four runs over 30 days with and without momentum "
                                         "management: recordings and the wheel budget",
                        description="The four paper cases, each over --days with momentum none and limit "
                                    "(docs/model.md §14). Writes momentum_solar.rrd, momentum_orbital.rrd "
                                    "(managed against unmanaged), momentum.csv, momentum.md (with the claims "
                                    "of momentum management, also in momentum_claims.csv) and PNGs in "
                                    "momentum/.")
    mp.add_argument("--out", default=str(RECORDINGS), help="output folder (default: %(default)s)")
    mp.add_argument("--days", type=float, default=30.0, help="run length, days (default: %(default)s)")
    mp.add_argument("--capacity", type=float, default=1000.0, help="wheel capacity, N·m·s (default: %(default)s)")
    # listed here; `main` hands `campaign ...` to campaign_cli.campaign_main, which has the options
    sub.add_parser("campaign", help="many runs over the orbit family, reduced to figures of merit, on Dask "
                                    "(see `python -m workbench campaign --help`)")
    return parser


def _what_fits(args) -> str:
    """After a MemoryError in `run`: a run needing half of what this one was estimated to need."""
    if args.command != "run":
        return ""
    try:
        from workbench.study.simulate import DoesNotFitError, MEMORY_FRACTION, check_fits, estimate
        p = _run_params(args)
        check_fits(p, available_bytes=0.5 * estimate(p).bytes / MEMORY_FRACTION)
    except DoesNotFitError as exc:
        hint = str(exc).split("allowed here: ", 1)[-1]
        return f" although about {estimate(p).bytes / 1e9:.2g} GB seemed free; try half: {hint}"
    except Exception:
        pass
    return ""


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"python -m workbench: warning: {message}", file=sys.stderr)


def _error_line(prog, command, exc):
    """One line naming the parameter; for `run`, also the option that set it."""
    text = str(exc).replace("\n", " ")
    if command in ("run", "momentum"):
        for name, option in OPTION_OF_FIELD.items():
            if text.startswith(name):
                text = f"{option}: {text}"
                break
    return f"{prog}: error: {text}"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["campaign"]:   # its own parser (and Dask) only when asked for
        from workbench import warmup
        if not ({"-h", "--help"} & set(argv)):
            warmup.announce()
        from workbench import campaign_cli
        return campaign_cli.campaign_main(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)   # bad arguments and --help end here, before the models load
    # one BLAS thread (unless the user set it): the models' arrays are 3-vectors and 3×3
    # matrices, and idle BLAS threads spin after each call (~10 % of reproduce's CPU time);
    # set before numpy loads, so also for the figure processes
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # Rerun's own log lines (a failed file write logs three) off: its errors reach Python as
    # exceptions, which are reported in one line (RUST_LOG=warn shows them again)
    os.environ.setdefault("RUST_LOG", "off")
    figure_pool = None
    if args.command == "reproduce" and not args.no_figures:
        try:
            check_output_folder("--out", args.out)
        except BadOutput as exc:
            print(_error_line(parser.prog, args.command, exc), file=sys.stderr)
            return 2
        from workbench.output.figure_worker import FigurePool
        try:
            figure_pool = FigurePool()   # matplotlib loads on the other core while the models load here
        except KeyboardInterrupt:
            print(f"{parser.prog}: interrupted; {args.out} is as it was", file=sys.stderr)
            return 130
        except OSError as exc:
            print(f"{parser.prog}: run failed: the figure processes could not start ({exc})", file=sys.stderr)
            return 1
    try:
        return _main(parser, args, figure_pool)
    finally:
        if figure_pool is not None:
            figure_pool.stop()


def _main(parser, args, figure_pool) -> int:
    from workbench import warmup
    warmup.announce()                # says so, before the kernels compile (some at import)
    try:
        with _loading():
            from workbench.study.simulate import OffBoardWarning
    except BaseException as exc:
        if _interrupted(exc):
            warmup.interrupted_line()
            print(f"{parser.prog}: interrupted", file=sys.stderr)
            return 130
        raise
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", OffBoardWarning)
            warnings.showwarning = _one_line_warning
            if args.command == "reproduce":
                return reproduce(args, figure_pool)
            if args.command == "atmosphere":
                return atmosphere(args)
            if args.command == "orbits":
                return orbits(args)
            if args.command == "momentum":
                return momentum(args)
            return run_one(args)
    except BaseException as exc:
        warmup.interrupted_line()
        if _interrupted(exc):   # Ctrl-C, also as numba's SystemError from inside a kernel
            if sys.stdout.isatty():
                print(flush=True)  # end a stage line left open
            where = f"; {args.out} is as it was" if args.command == "reproduce" else ""
            print(f"{parser.prog}: interrupted{where}", file=sys.stderr)
            return 130
        if isinstance(exc, MemoryError):
            print(f"{parser.prog}: run failed: out of memory (MemoryError){_what_fits(args)}", file=sys.stderr)
            return 1
        if isinstance(exc, ValueError):  # bad parameter values: one line naming the field
            print(_error_line(parser.prog, args.command, exc), file=sys.stderr)
            return 2
        if isinstance(exc, RuntimeError):
            print(f"{parser.prog}: run failed: {exc}", file=sys.stderr)
            return 1
        raise

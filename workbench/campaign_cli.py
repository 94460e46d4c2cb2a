"""``python -m workbench campaign``: the command line of a campaign (``workbench.study.campaign``),
its summary and its outputs (the recording and the figures, ``workbench.output``)."""
from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

from workbench.environment.timescales import EPOCH_MAX_UTC, EPOCH_MIN_UTC, parse_utc
from workbench.study import campaign, merit
from workbench.study.campaign import MODES, campaign_params, epoch_range, params_key, run_campaign
from workbench.study.simulate import simulate

_SCHEDULER = re.compile(r"^((tcp|tls|ucx|ws|wss)://)?(\[[0-9A-Fa-f:]+\]|[A-Za-z0-9_.\-]+):\d{1,5}$")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _date(text):
    try:
        return parse_utc(text)
    except ValueError as exc:
        if "outside" in str(exc):   # a date, but not one the models hold
            raise argparse.ArgumentTypeError(f"{text!r} is outside {EPOCH_MIN_UTC[:10]} … {EPOCH_MAX_UTC[:10]}, "
                                             "the models' range of validity") from None
        raise argparse.ArgumentTypeError(f"{text!r} is not a date (YYYY-MM-DD or an ISO date-time)") from None


def add_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--from", dest="start", type=_date, required=True, help="first epoch, UTC (e.g. 2004-01-01)")
    p.add_argument("--to", dest="stop", type=_date, required=True, help="last epoch, UTC, included")
    p.add_argument("--every", default="1d", help="epoch step: 1d, 12h, 90min, 3600s (default 1d)")
    p.add_argument("--mode", nargs="+", default=list(MODES), choices=list(MODES), help="attitude mode(s)")
    p.add_argument("--xi", type=float, nargs="+", default=None,
                   help="gain(s) ξ, 1/s, each with every mode (default: 0.2 solar, 0.005 orbital)")
    p.add_argument("--u", type=float, default=0.0, dest="u_deg",
                   help="argument of latitude at each epoch, deg (default 0: the ascending node)")
    p.add_argument("--duration", type=float, default=None, help="run length, s (default one revolution + 2 days)")
    p.add_argument("--atmosphere", default="gost", choices=["gost", "nrlmsis2.1"],
                   help="density model (default: gost)")
    p.add_argument("--space-weather", default="paper", choices=["paper", "observed"],
                   help="the paper's constant indices or the observed ones of each day (default: paper)")
    p.add_argument("--capacity", type=float, default=merit.DEFAULT_H_CAPACITY_NMS,
                   help=f"wheel capacity, N·m·s (default {merit.DEFAULT_H_CAPACITY_NMS:g})")
    p.add_argument("--out", default="recordings/campaign", help="results folder (default recordings/campaign)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing Dask scheduler (e.g. tcp://10.0.0.5:8786); default a local cluster")
    p.add_argument("--worker-wait", type=float, default=campaign.WORKER_WAIT_S, metavar="S",
                   help="with --scheduler: how long to wait for a worker to join, s (default %(default)g)")
    p.add_argument("--workers", type=int, default=None, help="local cluster: worker processes (default one per core)")
    p.add_argument("--serial", action="store_true", help="no Dask: a plain loop in this process")
    p.add_argument("--retry-failed", action="store_true", help="run again the runs recorded as failed")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the PNGs (OUT/figures: merit vs date, compartment maps)")
    return p


def build_parser(prog="python -m workbench campaign") -> argparse.ArgumentParser:
    return add_arguments(_Parser(prog=prog, description=(
        "A campaign over the orbit family: every epoch × mode × ξ, reduced to the figures of merit; "
        "results in OUT/runs/*.parquet (resumable) and OUT/campaign.parquet.")))


def campaign_main(argv=None, prog="python -m workbench campaign") -> int:
    parser = build_parser(prog)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    return run_from_args(args, prog)


def run_from_args(args, prog="python -m workbench campaign") -> int:
    """The campaign of parsed arguments (also for a subparser built with ``add_arguments``)."""
    try:
        if args.scheduler is not None and not _SCHEDULER.match(args.scheduler):
            raise ValueError(f"--scheduler={args.scheduler!r} must be an address like tcp://HOST:PORT or HOST:PORT")
        if not (np.isfinite(args.worker_wait) and args.worker_wait >= 0):
            raise ValueError(f"--worker-wait={args.worker_wait} must be >= 0 s")
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers={args.workers} must be >= 1")
        if args.xi is not None:
            for x in args.xi:
                if not (np.isfinite(x) and 0 < x <= 10):
                    raise ValueError(f"--xi={x} must satisfy 0 < xi <= 10 1/s")
        if args.duration is not None and not (np.isfinite(args.duration) and args.duration > 0):
            raise ValueError(f"--duration={args.duration} must be > 0 s")
        if not (np.isfinite(args.capacity) and args.capacity > 0):
            raise ValueError(f"--capacity={args.capacity} must be > 0 N·m·s")
        _check_out(args.out)
        epochs = epoch_range(args.start, args.stop, args.every)
        plist = campaign_params(epochs, modes=args.mode, xis=args.xi or (None,), u_deg=args.u_deg,
                                duration_s=args.duration, atmosphere=args.atmosphere,
                                space_weather=args.space_weather)
        if not args.serial and args.scheduler is None:
            campaign.check_loopback()
    except (ValueError, campaign.ClusterError) as exc:
        from workbench import warmup
        warmup.interrupted_line()
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ValueError) else 1
    try:
        with campaign.lock_folder(args.out):   # held to the end: one campaign per folder
            return _run_locked(args, prog, epochs, plist)
    except campaign.FolderInUse as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted; finished runs are kept and a new start resumes", file=sys.stderr)
        return 130
    except campaign.ClusterError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:   # a full or failing disk, a scheduler gone: the file and the errno
        print(f"{prog}: error: {_os_error_text(exc)}", file=sys.stderr)
        return 1


def _os_error_text(exc: OSError) -> str:
    import errno
    name = errno.errorcode.get(exc.errno, "") if exc.errno else ""
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or exc}" + (f" ({name})" if name else "")


def _check_out(out):
    """--out and the folders a campaign writes in it: writable, checked before anything starts."""
    from workbench.atomic import BadOutput, check_output_folder
    try:
        folder = check_output_folder("--out", out)
        for sub in ("runs", "figures"):
            if (folder / sub).exists():
                check_output_folder("--out", str(folder / sub))
    except BadOutput as exc:
        raise ValueError(str(exc)) from None


def _run_locked(args, prog, epochs, plist) -> int:
    from workbench import warmup
    warmup.finish()   # compiled once here, so that the workers load the kernels from the cache
    print(f"campaign: {len(epochs)} epochs × {len(args.mode)} modes × {len(args.xi or [None])} ξ "
          f"= {len(plist)} runs → {args.out}", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    table = run_campaign(plist, out=args.out, scheduler=args.scheduler, n_workers=args.workers,
                         serial=args.serial, retry_failed=args.retry_failed,
                         merit_kwargs={"capacity_Nms": args.capacity}, worker_wait_s=args.worker_wait)
    n_failed = int((table["status"] != "ok").sum())
    print(f"campaign done in {time.perf_counter() - t0:.1f} s: {len(table)} runs, {n_failed} not ok; "
          f"table {Path(args.out) / 'campaign.parquet'}", file=sys.stderr)
    for line in compliance_lines(table):
        print(line, file=sys.stderr)
    if n_failed < len(table):
        from workbench.output import recording
        rrd = recording.write_campaign_recording(Path(args.out) / "campaign.rrd", table)
        print(f"recording: rerun {rrd}  (the figures of merit on the epoch timeline)", file=sys.stderr)
    if not args.no_figures and n_failed < len(table):
        paths = write_figures(table, plist, Path(args.out) / "figures")
        print(f"figures: {', '.join(str(p) for p in paths)}", file=sys.stderr)
    return 0 if n_failed == 0 else 1


def _pct_range(x):
    return f"{100 * x.min():.1f}–{100 * x.max():.1f} %" if len(x) > 1 else f"{100 * x.iloc[0]:.1f} %"


def compliance_lines(table):
    """Per mode one line: the ISS quasi-steady compliance under both criteria first (the share
    of the compartment, and of the runs in which P complies), the magnitude-only share beside it."""
    ok = table[table["status"] == "ok"]
    lines = []
    for mode, g in ok.groupby("mode"):
        if "vol_frac_iss" not in g:
            continue
        lines.append(f"  {mode}: compartment ISS-compliant (|b| <= 1 µg and perp <= 0.2 µg) "
                     f"{_pct_range(g['vol_frac_iss'])} (|b| <= 1 µg alone {_pct_range(g['vol_frac_le_1ug'])}); "
                     f"P compliant in {int((g['pt0_iss_compliant'] == 1).sum())} of {len(g)} runs")
    return lines


def write_figures(table, plist, out_dir):
    """The merit-vs-date PNG and, per mode, the compartment map of the run with the largest share
    of the compartment that meets the ISS requirement (both criteria; ties broken by the share at
    or below 1 µg), that run simulated again here."""
    from workbench.output import campaign_figures
    by_key = {params_key(p): p for p in plist}
    ok = table[table["status"] == "ok"]
    runs = {}
    for mode, g in ok.groupby("mode"):
        best = g.sort_values(["vol_frac_iss", "vol_frac_le_1ug"], ascending=False, kind="stable").iloc[0]
        runs[f"{mode}_{best['epoch_utc'][:10]}"] = simulate(by_key[best["key"]])
    return campaign_figures.save_campaign_figures(table, out_dir, runs)



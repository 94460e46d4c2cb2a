"""``python -m workbench campaign``: the command line of a campaign (``workbench.study.campaign``),
its summary and its outputs (the recording and the figures, ``workbench.output``)."""
from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

# `campaign --help` answers without loading the models (numba, the geopotential: seconds); they load
# when a campaign runs.  These equal simulate.MODES, merit.DEFAULT_H_CAPACITY_NMS and
# orbit_family.FAMILIES (a test checks).
MODES = ("solar", "orbital")
DEFAULT_H_CAPACITY_NMS = 1000.0
FAMILIES = ("station", "fixed")
MOMENTUM_MODES = ("none", "limit")   # equals simulate.MOMENTUM_MODES (a test checks)
WORKER_WAIT_S = 120.0   # equals campaign.WORKER_WAIT_S (a test checks)

_SCHEDULER = re.compile(r"^((tcp|tls|ucx|ws|wss)://)?(\[[0-9A-Fa-f:]+\]|[A-Za-z0-9_.\-]+):\d{1,5}$")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _date(text):
    from workbench.environment.timescales import parse_utc
    try:
        return parse_utc(text)
    except ValueError as exc:
        if "outside" in str(exc):   # a date, but not one the models hold
            from workbench.environment.timescales import EPOCH_MAX_UTC, EPOCH_MIN_UTC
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
                   help="along-track phase at each epoch, deg after the ascending node (default 0: at the node)")
    p.add_argument("--family", default="station", choices=list(FAMILIES),
                   help="orbit family: station (the real ISS's mean height and node through 2004, default) "
                        "or fixed (orbit I's 367 km all year)")
    p.add_argument("--height-km", type=float, nargs="+", default=None, dest="height_km",
                   help="mean height(s), km, each with every epoch (a campaign axis; default the family's own)")
    p.add_argument("--ox2", default="auto", choices=["auto", "+1", "-1"],
                   help="orbital mode: Ox2 = ±OX2; auto (default) the side facing the Sun at each epoch")
    p.add_argument("--duration", type=float, default=None, help="run length, s (default one revolution + 2 days)")
    p.add_argument("--atmosphere", default="gost", choices=["gost", "nrlmsis2.1"],
                   help="density model (default: gost)")
    p.add_argument("--space-weather", default="paper", choices=["paper", "observed"],
                   help="the paper's constant indices or the observed ones of each day (default: paper)")
    p.add_argument("--capacity", type=float, default=DEFAULT_H_CAPACITY_NMS,
                   help=f"wheel capacity, N·m·s (default {DEFAULT_H_CAPACITY_NMS:g}; a parameter of each run)")
    p.add_argument("--momentum", nargs="+", default=["none"], choices=list(MOMENTUM_MODES),
                   help="momentum management, a campaign axis: none (the paper's wheels, default) and/or "
                        "limit (the solar turn ψ, the orbital torque-equilibrium attitude; docs/model.md §14)")
    p.add_argument("--out", default="recordings/campaign", help="results folder (default recordings/campaign)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing Dask scheduler (e.g. tcp://10.0.0.5:8786); default a local cluster")
    p.add_argument("--worker-wait", type=float, default=WORKER_WAIT_S, metavar="S",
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
    from workbench.study import campaign
    from workbench.study.campaign import campaign_params, epoch_range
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
        from workbench.study import orbit_family
        lo_km, hi_km = orbit_family.HEIGHT_RANGE_KM
        for h in args.height_km or ():
            if not (np.isfinite(h) and lo_km <= h <= hi_km):
                raise ValueError(f"--height-km={h:g} must be within {lo_km:g}..{hi_km:g} km")
        if not (np.isfinite(args.u_deg) and -360 <= args.u_deg <= 360):
            raise ValueError(f"--u={args.u_deg:g} must be within -360..360 deg")
        _check_out(args.out)
        epochs = epoch_range(args.start, args.stop, args.every)
        plist = campaign_params(
            epochs, modes=args.mode, xis=args.xi or (None,), u_deg=args.u_deg,
            heights_km=args.height_km or (None,), family=args.family, ox2=args.ox2,
            momenta=args.momentum, duration_s=args.duration, atmosphere=args.atmosphere,
            space_weather=args.space_weather, capacity_Nms=args.capacity)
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
    from workbench.study.campaign import beta_aliasing_warning, parse_every, run_campaign
    alias = beta_aliasing_warning(parse_every(args.every), len(epochs))
    if alias:
        print(f"campaign: {alias}", file=sys.stderr, flush=True)
    warmup.finish()   # compiled once here, so that the workers load the kernels from the cache
    print(f"campaign: {len(epochs)} epochs × {len(args.height_km or [None])} heights × {len(args.mode)} modes "
          f"× {len(set(args.momentum))} momentum × {len(args.xi or [None])} ξ = {len(plist)} runs ({args.family} family) → {args.out}",
          file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    table = run_campaign(plist, out=args.out, scheduler=args.scheduler, n_workers=args.workers,
                         serial=args.serial, retry_failed=args.retry_failed,
                         merit_kwargs={"capacity_Nms": args.capacity}, worker_wait_s=args.worker_wait)
    n_failed = int((table["status"] != "ok").sum())
    print(f"campaign done in {time.perf_counter() - t0:.1f} s: {len(table)} runs, {n_failed} not ok; "
          f"table {Path(args.out) / 'campaign.parquet'}", file=sys.stderr)
    if n_failed < len(table):
        print(summary_text(table))
        near = boundary_line(table)
        if near:
            print(near)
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


UG_M_S2 = 9.80665e-6   # 1 µg (standard gravity, CGPM 1901)


def summary_table(table):
    """One row per mode and momentum value (and ξ where a mode holds several) over its runs with
    status ok, the momentum value in its own column: max|b| at P
    (the worst run) and its time-weighted median and 95th percentile (the runs' median, the worst
    run) in µg, the share of time at or below 1 µg at P (the runs' mean), the ISS quasi-steady
    compliance (both criteria: the compartment's share, min–max over the runs; the runs in which P
    complies), the days to the wheels' capacity (the fewest, and the runs' median), max|H| (the largest) and, for runs of
    30 days or more, the unloadings in 30 days (the most)."""
    import pandas as pd
    ok = table[table["status"] == "ok"]
    if "momentum" not in ok:   # a table from before the momentum axis: the paper's wheels
        ok = ok.assign(momentum="none")
    several_xi = "xi_1_s" in ok and ok.groupby("mode")["xi_1_s"].nunique().max() > 1
    keys = ["mode", "momentum"] + (["xi_1_s"] if several_xi else [])
    names, rows = [], []
    for key, g in ok.groupby(keys, sort=False):
        names.append(key[0] + (f", ξ = {key[2]:g} 1/s" if len(key) > 2 else ""))
        row = {"momentum": key[1], "runs": len(g),
               "epochs": f"{g['epoch_utc'].min()[:10]} to {g['epoch_utc'].max()[:10]}",
               "max|b| at P, µg": g["pt0_b_max_m_s2"].max() / UG_M_S2}
        if "pt0_b_median_m_s2" in g:
            row["median |b| at P, µg"] = g["pt0_b_median_m_s2"].median() / UG_M_S2
        if "pt0_b_p95_m_s2" in g:
            row["95th pct |b| at P, µg"] = g["pt0_b_p95_m_s2"].max() / UG_M_S2
        if "pt0_frac_le_1ug" in g:
            row["time |b| ≤ 1 µg at P"] = f"{100 * g['pt0_frac_le_1ug'].mean():.1f} %"
        if "vol_frac_iss" in g:
            row["compartment ISS-compliant"] = _pct_range(g["vol_frac_iss"])
        if "pt0_iss_compliant" in g:
            row["P ISS-compliant"] = f"{int((g['pt0_iss_compliant'] == 1).sum())} of {len(g)} runs"
        if "H_days_to_capacity" in g:
            row["days to wheel capacity"] = g["H_days_to_capacity"].min()
            row["median days to capacity"] = g["H_days_to_capacity"].median()
        if "H_max_Nms" in g:
            row["max|H|, N·m·s"] = g["H_max_Nms"].max()
        if "H_unloadings_per_30d" in g and g["H_unloadings_per_30d"].notna().any():
            row["unloadings per 30 days"] = g["H_unloadings_per_30d"].max()
        rows.append(row)
    out = pd.DataFrame(rows, index=pd.Index(names, name="mode"))
    return out


def summary_text(table) -> str:
    """The summary table as the terminal shows it (like `reproduce`'s), with a line on the ISS criteria."""
    df = summary_table(table)
    cols = ["mode"] + list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for name, row in df.iterrows():
        lines.append("| " + " | ".join([str(name)] + [format(v, ".4g") if isinstance(v, float) else str(v)
                                                      for v in row]) + " |")
    return ("\n## Campaign summary (after the first revolution of each run)\n\n" + "\n".join(lines)
            + "\n\nISS-compliant: |b| ≤ 1 µg and the part perpendicular to each revolution's average "
              "≤ 0.2 µg (docs/model.md §13).")


def boundary_line(table):
    """One line when runs have GOST's F81 within 2 sfu of a column boundary (density jumps 6–14 %
    there; the columns ``gost_near_boundary``, ``gost_f81_margin_sfu`` of the table), else None."""
    ok = table[table["status"] == "ok"]
    if "gost_near_boundary" not in ok or not (ok["gost_near_boundary"] == 1).any():
        return None
    near = ok[ok["gost_near_boundary"] == 1]
    days = sorted({e[:10] for e in near["epoch_utc"]})
    shown = ", ".join(days[:4]) + (f", … ({len(days)} days)" if len(days) > 4 else "")
    return (f"  GOST F81 within 2 sfu of a column boundary in {len(near)} of {len(ok)} runs ({shown}): "
            "their density may jump 6–14 % for a small change of F81 (gost_f81_margin_sfu)")


def write_figures(table, plist, out_dir):
    """The merit-vs-date PNG and, per mode, the compartment map of the run with the largest share
    of the compartment that meets the ISS requirement (both criteria; ties broken by the share at
    or below 1 µg), that run simulated again here."""
    from workbench.output import campaign_figures
    from workbench.study.campaign import params_key
    from workbench.study.simulate import simulate
    by_key = {params_key(p): p for p in plist}
    ok = table[table["status"] == "ok"]
    runs = {}
    for mode, g in ok.groupby("mode"):
        best = g.sort_values(["vol_frac_iss", "vol_frac_le_1ug"], ascending=False, kind="stable").iloc[0]
        runs[f"{mode}_{best['epoch_utc'][:10]}"] = simulate(by_key[best["key"]])
    return campaign_figures.save_campaign_figures(table, out_dir, runs)



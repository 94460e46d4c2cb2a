"""Campaigns (docs/model.md §13): many runs, reduced to the figures of merit, on Dask.

A campaign is a list of ``simulate.Params`` (``campaign_params`` builds the product of epochs of
the orbit family × modes × gains ξ × …) and gives a tidy pandas table, one row per run, the
figures of merit of ``merit.run_merit`` as columns.

* **Dask.**  By default a ``LocalCluster`` with one single-threaded worker process per core
  (the kernels are single-threaded), its scheduler, nannies, workers and the scheduler's HTTP
  server (dashboard or, without bokeh, health and metrics routes; Dask starts it in any case and
  would otherwise bind all interfaces or clash on port 8787) bound to 127.0.0.1, the HTTP server
  at a free port.  With
  ``scheduler=ADDRESS`` the same campaign runs on an existing cluster; its workers must be able to
  import this ``workbench``.  Results come back to this process, which alone writes them.
* **Results** go to a Parquet dataset ``OUT/runs/<key>.parquet``, one file per run, written
  (write-then-rename) as soon as the run finishes.  ``key`` is the SHA-256 of a canonical JSON of the
  ``Params`` dataclass (sorted keys, floats by repr; ``params_key``), the same in every process and
  on every machine.  A campaign started again with the same ``OUT`` reads what is there and
  submits only the runs that are missing: an interrupted campaign resumes, a finished run is never
  recomputed or lost.  ``OUT/campaign.parquet`` is the whole table, rewritten at the end.
* **Failures.**  An exception inside a run (a re-entry, a bad parameter) is caught on the worker
  and recorded as a row with ``status = "failed"`` and the error; it does not stop the others and
  is not retried on resume (``retry_failed=True`` retries it).  A run lost to the infrastructure
  (its worker died more often than Dask allows) is reported with ``status = "lost"`` and not
  written, so the next resume runs it.
* **Progress.**  After each run: done, failed, left and an estimate of the time left
  (the mean completion interval so far × runs left).
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import fcntl
import hashlib
import json
import math
import os
import re
import signal
import socket
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import pandas as pd

from workbench import atomic
from workbench.study import merit, orbit_family
from workbench.study.simulate import MODES, Params, estimate, gost_f81_report, simulate
from workbench.environment.timescales import parse_utc

KEY_VERSION = 1          # bump when the meaning of a key's JSON changes
MAX_RUNS = 200_000       # a campaign larger than this is almost certainly a typo in --every
ID_COLUMNS = ["key", "status", "error", "epoch_utc", "mode", "xi_1_s", "momentum", "orbit", "phi0_deg",
              "height_km", "duration_s", "wall_s", "params_json"]


# ---------------------------------------------------------------------------
# campaign tables
# ---------------------------------------------------------------------------

def _jsonable(x):
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {"__class__": type(x).__name__,
                **{f.name: _jsonable(getattr(x, f.name)) for f in dataclasses.fields(x)}}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (np.floating, float)):
        return float(x)
    if isinstance(x, (np.integer, int)) and not isinstance(x, bool):
        return int(x)
    if x is None or isinstance(x, (str, bool)):
        return x
    raise TypeError(f"cannot key a parameter of type {type(x).__name__}: {x!r}")


def params_json(params: Params) -> str:
    """Canonical JSON of a Params: sorted keys, no spaces, floats by repr (exact round trip)."""
    return json.dumps({"v": KEY_VERSION, "params": _jsonable(params)}, sort_keys=True,
                      separators=(",", ":"), allow_nan=True)


def params_key(params: Params) -> str:
    """A stable key of a run: SHA-256 (hex, first 24 characters) of ``params_json``."""
    return hashlib.sha256(params_json(params).encode()).hexdigest()[:24]


_EVERY = re.compile(r"^\s*(\d+(?:\.\d*)?)\s*(d|h|min|s)\s*$")


def parse_every(text) -> float:
    """'1d', '12h', '90min', '3600s' -> seconds (> 0)."""
    m = _EVERY.match(str(text))
    if not m:
        raise ValueError(f"--every={text!r} must be a number with a unit d, h, min or s (e.g. 1d, 12h)")
    s = float(m.group(1)) * {"d": 86400.0, "h": 3600.0, "min": 60.0, "s": 1.0}[m.group(2)]
    if not s > 0:
        raise ValueError(f"--every={text!r} must be > 0")
    return s


def epoch_range(start, stop, every) -> list[str]:
    """UTC epochs start, start + every, … up to and including stop (ISO strings with Z)."""
    t0, t1 = parse_utc(start), parse_utc(stop)
    step = parse_every(every) if isinstance(every, str) else float(every)
    if not step > 0:
        raise ValueError(f"every={every!r} must be > 0")
    if t1 < t0:
        raise ValueError(f"--to={stop} is before --from={start}")
    n = int(math.floor((t1 - t0).total_seconds() / step + 1e-9)) + 1
    if n > MAX_RUNS:
        raise ValueError(f"--from {start} --to {stop} --every {every} gives {n} epochs (> {MAX_RUNS})")
    return [(t0 + _dt.timedelta(seconds=k * step)).strftime("%Y-%m-%dT%H:%M:%SZ") for k in range(n)]


BETA_SAMPLES_PER_CYCLE = 6   # epochs per cycle of φ that see its extremes (within ~5° of ±74°)


def beta_cycle_days() -> float:
    """The period of the Sun–orbit-plane angle φ (NASA's β): Ω − α_Sun turns at |dΩ/dt| + 360°
    per tropical year (365.2422 d): 360/(5.083 + 0.986) = 59.3 days for the ISS orbit."""
    rate_deg_day = abs(orbit_family.mean_orbit()["raan_rate_rad_s"]) * 86400.0 * 180.0 / math.pi
    return 360.0 / (rate_deg_day + 360.0 / 365.2422)


def beta_aliasing_warning(step_s: float, n_epochs: int) -> str | None:
    """One line when an epoch step is too coarse to sample φ's ~59-day cycle (fewer than
    BETA_SAMPLES_PER_CYCLE epochs a cycle: the runs then see part of its range, e.g. 30-day steps
    through 2004 saw −26.5…+22.9° of ±74°), naming the whole-day step that would; None if fine."""
    if n_epochs < 2:
        return None
    period_d = beta_cycle_days()
    per_cycle = period_d * 86400.0 / float(step_s)
    if per_cycle >= BETA_SAMPLES_PER_CYCLE:
        return None
    fine_d = int(math.floor(period_d / BETA_SAMPLES_PER_CYCLE))
    return (f"warning: --every {step_s / 86400.0:g}d samples the {period_d:.1f}-day cycle of φ (the "
            f"Sun–orbit-plane angle) {per_cycle:.1f} times a cycle, so the runs see only part of its "
            f"range (aliasing); --every {fine_d}d or finer samples it (>= {BETA_SAMPLES_PER_CYCLE} a cycle)")


def _duration_text(s: float) -> str:
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if s >= 2 * size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.0f} s"


def check_size(axes: dict, examples=(), max_runs=None, cores=None) -> int:
    """The number of runs of a campaign, the product of its axes' lengths (``{"epochs": 91,
    "modes": 2, …}``), counted before anything is built; over ``max_runs`` (MAX_RUNS) a
    ValueError with the count and the time the runs would take on ``cores`` (this machine's),
    from ``simulate.estimate`` of ``examples`` (one Params per mode, their mean)."""
    n = math.prod(int(v) for v in axes.values())
    limit = MAX_RUNS if max_runs is None else max_runs
    if n <= limit:
        return n
    cores = cores or os.cpu_count() or 1
    took = ""
    if examples:
        per_run_s = sum(estimate(p).seconds for p in examples) / len(examples)
        took = f"; they would take about {_duration_text(n * per_run_s / cores)} on {cores} cores"
    shown = " × ".join(f"{v} {k}" for i, (k, v) in enumerate(axes.items()) if v != 1 or i == 0)
    raise ValueError(f"the campaign has {n} runs ({shown}), more than "
                     f"{limit}{took}; use a coarser --every, a shorter --from/--to range or fewer values")


def campaign_params(epochs, modes=MODES, xis=(None,), base: Params | None = None, u_deg=0.0,
                    heights_km=(None,), family="station", ox2="auto", momenta=None,
                    **changes) -> list[Params]:
    """The product epochs × mean heights × modes × momentum × ξ: one Params per combination
    (``momenta``: the values of ``Params.momentum``, "none" the paper's unmanaged wheels, "limit"
    momentum management, docs/model.md §14; default the base's; each checked first), the orbit of
    each epoch from the orbit family (``orbit_family.family_state``: ``family`` "station" — the
    real ISS's mean height and node through 2004 — or "fixed", orbit I's mean orbit; a mean height
    of ``heights_km`` in place of the family's own, None: the family's; u_deg along the track
    after the node); ``changes`` go into every Params (e.g. duration_s, points_B_m).  ξ = None is
    the mode's default.  ``ox2``: the orbital mode's Ox2 = ±OX2 — "auto" (the default: the side
    that faces the Sun at each epoch, ``simulate.ox2_facing_sun``; with +OX2 fixed the arrays get
    no light whenever φ < 0, half the year), "+1" or "-1"."""
    from workbench.study.simulate import OX2_CHOICES, resolve_ox2
    if ox2 not in OX2_CHOICES:
        raise ValueError(f"ox2={ox2!r} is not one of {OX2_CHOICES}")
    from workbench.study.simulate import MOMENTUM_MODES
    base = base or Params()
    for m in modes:
        if m not in MODES:
            raise ValueError(f"mode={m!r} is not one of {MODES}")
    if momenta is None:
        momenta = (changes.pop("momentum", base.momentum),)
    elif "momentum" in changes:
        raise ValueError("give the momentum axis as momenta=(...), not also momentum=")
    momenta = tuple(dict.fromkeys(momenta))
    if not momenta:
        raise ValueError(f"momenta=() is empty; give one or more of {MOMENTUM_MODES}")
    for mm in momenta:
        if mm not in MOMENTUM_MODES:
            raise ValueError(f"momentum={mm!r} is not one of {MOMENTUM_MODES}")
    check_size({"epochs": len(epochs), "heights": len(heights_km), "modes": len(modes),
                "momentum": len(momenta), "ξ": len(xis)},
               [base.replace(mode=m, epoch_utc=None, **changes) for m in modes])
    states = [orbit_family.family_state(e, u_deg, family=family, height_km=h) for e in epochs for h in heights_km]
    out = []
    for s in states:
        for m in modes:
            signs = ({"orbital_signs": (base.orbital_signs[0], resolve_ox2(ox2, s))} if m == "orbital" else {})
            for mm in momenta:
                for xi in xis:
                    out.append(base.replace(orbit=s, mode=m, xi_1_s=xi, epoch_utc=None, momentum=mm,
                                            **signs, **changes))
    return out


# ---------------------------------------------------------------------------
# one run (executed on a worker)
# ---------------------------------------------------------------------------

_HEIGHT_IN_NAME = re.compile(r"\bh=(-?\d+(?:\.\d*)?) km\b")


def _describe(params: Params) -> dict:
    s = params.initial_state
    h = _HEIGHT_IN_NAME.search(s.name)   # orbit_family.family_state names its mean height
    return {"epoch_utc": s.epoch_utc, "mode": params.mode, "xi_1_s": float(params.xi),
            "momentum": params.momentum,
            "orbit": s.name, "phi0_deg": float(s.phi_deg),
            "height_km": float(h.group(1)) if h else float("nan"),
            "duration_s": float("nan") if params.duration_s is None else float(params.duration_s)}


def run_one(params: Params, merit_kwargs: dict | None = None) -> dict:
    """simulate + run_merit, never raising: a row with status 'ok', or 'failed' and the error."""
    t0 = time.perf_counter()
    row = {"key": params_key(params), **_describe(params), "params_json": params_json(params)}
    try:
        m = merit.run_merit(simulate(params), **(merit_kwargs or {}))
        row.update(status="ok", error="", **m, **gost_f81_report(params))
    except Exception as exc:  # the run's own failure: recorded, the campaign goes on
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" ({Path(last[0].filename).name}:{last[0].lineno})" if last else ""
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}{where}")
    row["wall_s"] = time.perf_counter() - t0
    return row


# ---------------------------------------------------------------------------
# the results store
# ---------------------------------------------------------------------------

def _runs_dir(out) -> Path:
    return Path(out) / "runs"


def _order(df: pd.DataFrame) -> pd.DataFrame:
    cols = [c for c in ID_COLUMNS if c in df.columns] + sorted(c for c in df.columns if c not in ID_COLUMNS)
    return df[cols]


def write_row(out, row: dict) -> Path:
    """One run's row to OUT/runs/<key>.parquet (write-then-rename)."""
    path = _runs_dir(out) / f"{row['key']}.parquet"
    with atomic.atomic_target(path) as tmp:
        pd.DataFrame([row]).to_parquet(tmp, index=False)
    return path


DAMAGED_SUFFIX = ".damaged"   # a row file that cannot be read is renamed <key>.parquet.damaged


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _set_aside(path: Path) -> Path:
    """Rename a damaged row file out of the dataset (``<name>.damaged``, ``.damaged.1``, …)."""
    aside = path.with_name(path.name + DAMAGED_SUFFIX)
    k = 0
    while aside.exists():
        k += 1
        aside = path.with_name(f"{path.name}{DAMAGED_SUFFIX}.{k}")
    os.replace(path, aside)
    return aside


def _read_row_file(path: Path) -> pd.DataFrame:
    """One run's row; ValueError if the file is not one (truncated, random, empty, foreign)."""
    try:
        df = pd.read_parquet(path)
    except (OSError, ValueError) as exc:   # pyarrow's ArrowInvalid is a ValueError
        raise ValueError(f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}") from None
    if len(df) != 1 or "key" not in df.columns or df["key"].iloc[0] != path.stem or "status" not in df.columns:
        raise ValueError("not one row of this run")
    return df


def read_results(out, on_damaged=_say, clean=False) -> pd.DataFrame:
    """Every finished run under OUT/runs as one table (empty if none).

    A row file that cannot be read (truncated, random bytes, empty, not the row of its key) is
    set aside (renamed ``<key>.parquet.damaged``) and reported by ``on_damaged(one line)``: its
    run counts as missing, so a resume computes it again.  ``clean=True`` (a campaign holding
    the folder's lock) also removes the temporaries left by interrupted writes of processes that
    are gone; a live process's temporary is never touched."""
    d = _runs_dir(out)
    if not d.is_dir():
        return pd.DataFrame(columns=ID_COLUMNS)
    if clean:
        atomic.remove_stale_temporaries(d)
    frames = []
    for f in sorted(d.glob("*.parquet")):
        try:
            frames.append(_read_row_file(f))
        except ValueError as exc:
            try:
                aside = _set_aside(f)
            except OSError as err:
                raise OSError(err.errno, f"{f} is damaged ({exc}) and cannot be set aside: {err.strerror}") from None
            if on_damaged:
                on_damaged(f"campaign: damaged row file {f} ({exc}) set aside as {aside.name}; its run is computed again")
    if not frames:
        return pd.DataFrame(columns=ID_COLUMNS)
    return _order(pd.concat(frames, ignore_index=True))


# ---------------------------------------------------------------------------
# one campaign per results folder
# ---------------------------------------------------------------------------

LOCK_NAME = ".campaign.lock"
_held_locks: dict[str, int] = {}   # folders this process holds (re-entrant: flock is per open file)


class FolderInUse(RuntimeError):
    """Another campaign (a live process) holds the results folder."""


@contextlib.contextmanager
def lock_folder(out):
    """Hold OUT for this campaign (an exclusive ``flock`` on OUT/.campaign.lock, released by the
    kernel when the process ends, however it ends); ``FolderInUse`` naming the holder otherwise."""
    path = Path(out).absolute() / LOCK_NAME
    key = str(path)
    if key in _held_locks:
        _held_locks[key] += 1
        try:
            yield path
        finally:
            _held_locks[key] -= 1
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 400, 0).decode(errors="replace").strip() or "a process that has not said which"
            raise FolderInUse(f"--out={out} is in use by another campaign ({holder}); wait for it to end, "
                              "or give another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()} since "
                      f"{_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M:%S} UTC\n".encode(), 0)
        _held_locks[key] = 1
        try:
            yield path
        finally:
            del _held_locks[key]
    finally:
        os.close(fd)   # releases the lock; the file stays (removing it would race a waiting opener)


# ---------------------------------------------------------------------------
# running a campaign
# ---------------------------------------------------------------------------

@dataclasses.dataclass
class Progress:
    total: int
    skipped: int = 0     # already in the store when the campaign started
    done: int = 0        # finished in this session (ok or failed)
    failed: int = 0
    lost: int = 0
    t0: float = dataclasses.field(default_factory=time.perf_counter)

    @property
    def left(self) -> int:
        return self.total - self.skipped - self.done - self.lost

    @property
    def eta_s(self) -> float:
        if self.done == 0:
            return float("nan")
        return (time.perf_counter() - self.t0) / self.done * self.left

    def line(self) -> str:
        eta = self.eta_s
        eta_txt = "?" if not np.isfinite(eta) else (f"{eta:.0f} s" if eta < 120 else f"{eta / 60:.1f} min")
        return (f"[{self.skipped + self.done + self.lost}/{self.total}] done {self.skipped + self.done}"
                f" (failed {self.failed}{f', lost {self.lost}' if self.lost else ''}), left {self.left},"
                f" time left ~{eta_txt}")


def _print_progress(p: Progress, row: dict) -> None:
    print(p.line(), file=sys.stderr, flush=True)


CONNECT_TIMEOUT_S = 15.0   # an address that does not answer: give up after this long
WORKER_WAIT_S = 120.0      # a scheduler with no workers: wait this long for one to join
POLL_S = 2.0               # how often a campaign on Dask looks whether any worker is left


class ClusterError(RuntimeError):
    """The Dask side could not run the campaign (no loopback, no scheduler, no workers)."""


def dask_setup(worker):
    """Dask preload hook of the local cluster's workers (``preload=[this module]``): they ignore
    SIGINT.  A Ctrl-C in a terminal reaches the whole process group; the campaign's own process
    prints the one line and closes the cluster, which ends the workers quietly (without this each
    printed a 30-line KeyboardInterrupt traceback).  Run in the worker's main thread."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def check_loopback() -> None:
    """A local cluster listens on 127.0.0.1 only: refuse at once (``ClusterError``) where that
    interface does not answer, rather than waiting for Dask's 60-s start-up timeout."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as srv:
            srv.bind(("127.0.0.1", 0))
            srv.listen(1)
            with socket.create_connection(srv.getsockname(), timeout=2.0):
                pass
    except OSError as exc:
        raise ClusterError(f"a local Dask cluster needs the loopback interface 127.0.0.1, which does not "
                           f"answer here ({exc.strerror or exc}); run with --serial (no Dask), or give "
                           "--scheduler ADDRESS of a cluster") from None


def _local_cluster(n_workers):
    from dask.distributed import LocalCluster
    check_loopback()
    try:
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=50,
                            preload=[__name__])
    except Exception as exc:   # Dask's "Cluster failed to start" and its causes
        raise ClusterError(f"the local Dask cluster failed to start ({type(exc).__name__}: "
                           f"{str(exc).splitlines()[0] if str(exc) else ''}); run with --serial (no Dask)") from None


def run_campaign(params_list, out=None, scheduler=None, n_workers=None, serial=False,
                 retry_failed=False, merit_kwargs=None, progress=_print_progress,
                 on_result=None, say=_say, worker_wait_s=None) -> pd.DataFrame:
    """Run every Params of the list (duplicates once) and return the table, one row per run.

    out: the results folder (None: nothing is written, nothing resumed), held by this campaign
    (``lock_folder``: a second one on it gets ``FolderInUse``); scheduler: the address of an
    existing Dask scheduler (None: a local cluster of n_workers processes, default one per core);
    serial=True: a plain loop in this process, no Dask (the reference the Dask path must match).
    progress(Progress, row) and on_result(row) are called after each run; say(line) tells what
    the campaign waits for (a scheduler without workers, up to worker_wait_s, default
    WORKER_WAIT_S; then ``ClusterError``) and which damaged row files it set aside.
    """
    params_list = list(params_list)
    for p in params_list:
        if not isinstance(p, Params):
            raise TypeError(f"params_list holds {type(p).__name__}, not simulate.Params")
    if n_workers is not None and not (isinstance(n_workers, int) and n_workers >= 1):
        raise ValueError(f"n_workers={n_workers!r} must be an integer >= 1")
    with (lock_folder(out) if out is not None else contextlib.nullcontext()):
        return _run_campaign(params_list, out, scheduler, n_workers, serial, retry_failed, merit_kwargs,
                             progress, on_result, say, WORKER_WAIT_S if worker_wait_s is None else worker_wait_s)


def _run_campaign(params_list, out, scheduler, n_workers, serial, retry_failed, merit_kwargs, progress,
                  on_result, say, worker_wait_s):
    todo = {}
    for p in params_list:
        todo.setdefault(params_key(p), p)
    order = list(todo)
    stored = (read_results(out, on_damaged=say, clean=True) if out is not None
              else pd.DataFrame(columns=ID_COLUMNS))
    keep = stored[stored["key"].isin(order)]
    if retry_failed:
        keep = keep[keep["status"] == "ok"]
    rows = {r["key"]: r for r in keep.to_dict("records")}
    prog = Progress(total=len(order), skipped=len(rows))
    pending = [k for k in order if k not in rows]

    def finish(row):
        if out is not None and row["status"] != "lost":
            write_row(out, row)
        rows[row["key"]] = row
        if row["status"] == "lost":
            prog.lost += 1
        else:
            prog.done += 1
            prog.failed += row["status"] == "failed"
        if progress:
            progress(prog, row)
        if on_result:
            on_result(row)

    if pending and serial:
        for k in pending:
            finish(run_one(todo[k], merit_kwargs))
    elif pending:
        _run_dask(pending, todo, scheduler, n_workers, merit_kwargs, finish, say, worker_wait_s)
    table = _order(pd.DataFrame([rows[k] for k in order if k in rows]))
    if out is not None:
        with atomic.atomic_target(Path(out) / "campaign.parquet") as tmp:
            table.to_parquet(tmp, index=False)
    return table.reset_index(drop=True)


def _connect(address):
    from dask.distributed import Client
    try:
        return Client(address, set_as_default=False, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise ClusterError(f"the Dask scheduler {address} does not answer ({type(exc).__name__}: "
                           f"{str(exc).splitlines()[0] if str(exc) else 'no reply'}); is it running, "
                           "and reachable from here?") from None


def _run_dask(pending, todo, scheduler, n_workers, merit_kwargs, finish, say, worker_wait_s):
    from dask.distributed import wait

    cluster = None
    if scheduler is None:
        cluster = _local_cluster(n_workers or os.cpu_count() or 1)
        address = cluster.scheduler_address
    else:
        address = scheduler
    try:
        with _connect(address) as client:
            futures = {client.submit(run_one, todo[k], merit_kwargs, key=f"run-{k}", pure=False): k
                       for k in pending}
            left, idle_since = set(futures), None
            while left:
                try:
                    with client.as_current():
                        done, left = wait(left, timeout=POLL_S, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                for fut in done:
                    k = futures[fut]
                    if fut.status == "finished":
                        finish(fut.result())
                    else:  # the task itself never raises: this is the infrastructure's failure
                        try:
                            exc = fut.exception()
                        except Exception as e:  # e.g. a cancelled future
                            exc = e
                        finish({"key": k, **_describe(todo[k]), "params_json": params_json(todo[k]),
                                "status": "lost", "error": f"{type(exc).__name__}: {exc}",
                                "wall_s": float("nan")})
                    fut.release()
                if done or not left:
                    continue
                if client.nthreads():     # workers there: they are busy
                    idle_since = None
                elif idle_since is None:
                    idle_since = time.monotonic()
                    say(f"campaign: the scheduler {address} has no workers; waiting up to {worker_wait_s:.0f} s "
                        f"for one (start one with: dask worker {address})")
                elif time.monotonic() - idle_since > worker_wait_s:
                    raise ClusterError(f"no worker joined the scheduler {address} in {worker_wait_s:.0f} s; "
                                       f"start workers with `dask worker {address}` (finished runs are kept)")
    finally:
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------------------
# the wheels over a year, with and without momentum management
# ---------------------------------------------------------------------------

WHEEL_COLUMNS = ["epoch_utc", "phi0_deg", "mode", "momentum", "status", "H_days_to_capacity",
                 "H_max_Nms", "H_rate_Nms_per_day", "H_unloadings_per_30d", "H_unloadings", "duration_s"]


def days_to_capacity_year(start="2004-01-01", stop="2004-12-31", every="1d", days=10.0,
                          modes=MODES, momenta=("none", "limit"), out=None, serial=False,
                          n_workers=None, scheduler=None, progress=None, **changes) -> pd.DataFrame:
    """Days to the wheels' capacity over a period with and without momentum management
    (docs/model.md §14): the campaign epochs (``epoch_range(start, stop, every)``) × modes ×
    ``momenta`` of ``days``-long runs (``changes`` go into every Params, e.g. capacity_Nms), on
    Dask (or ``serial``), resumable in ``out``.  Returns one row per run, ``WHEEL_COLUMNS``:
    ``H_days_to_capacity`` (an unmanaged run: its crossing, else the secular model; a managed one:
    its crossing, else the line of the second half of its steady part), max|H| over the steady
    part, the fitted rate, and the unloadings (per 30 days for runs of 30 days or more).  For the
    side-by-side view: ``.pivot_table(index="epoch_utc", columns=["mode", "momentum"],
    values="H_days_to_capacity")``."""
    if not (isinstance(days, (int, float)) and math.isfinite(days) and days > 0):
        raise ValueError(f"days={days!r} must be a finite number of days > 0")
    plist = campaign_params(epoch_range(start, stop, every), modes=modes, momenta=momenta,
                            duration_s=float(days) * 86400.0, **changes)
    table = run_campaign(plist, out=out, serial=serial, n_workers=n_workers, scheduler=scheduler,
                         progress=progress)
    return table[[c for c in WHEEL_COLUMNS if c in table.columns]].reset_index(drop=True)


# ---------------------------------------------------------------------------
# one run of a campaign opened in full
# ---------------------------------------------------------------------------

def _from_jsonable(x):
    from workbench.dynamics import orbit, trajectory as tr
    from workbench.study import simulate as sim
    classes = {"Params": sim.Params, "Satellite": sim.Satellite, "InitialState": orbit.InitialState,
               "AtmosphereIndices": tr.AtmosphereIndices}
    if isinstance(x, dict) and "__class__" in x:
        cls = classes[x["__class__"]]
        fields = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: _from_jsonable(v) for k, v in x.items() if k in fields})
    if isinstance(x, list):
        return tuple(_from_jsonable(v) for v in x)
    return x


def params_from_json(text: str) -> Params:
    """The Params a row of the store was run with (the inverse of ``params_json``)."""
    doc = json.loads(text)
    return _from_jsonable(doc["params"])


def open_run(out, epoch, mode, xi_1_s=None):
    """The run of ``epoch`` and ``mode`` (and ξ, if the campaign swept it) of the campaign stored in
    ``out``, simulated again in full from its stored parameters: a ``simulate.Run`` (the same
    numbers the figures of merit came from)."""
    table = read_results(out)
    when = parse_utc(epoch)
    ok = table[(table["status"] == "ok") & (table["mode"] == mode)]
    ok = ok[[parse_utc(e) == when for e in ok["epoch_utc"]]]
    if xi_1_s is not None:
        ok = ok[np.isclose(ok["xi_1_s"], float(xi_1_s))]
    if len(ok) != 1:
        have = sorted({(e, m) for e, m in zip(table["epoch_utc"], table["mode"])})[:6]
        raise ValueError(f"epoch={epoch!r}, mode={mode!r}"
                         + (f", xi_1_s={xi_1_s}" if xi_1_s is not None else "")
                         + f": {len(ok)} finished runs match in {out} (runs there include {have})")
    run = simulate(params_from_json(ok["params_json"].iloc[0]))
    return run

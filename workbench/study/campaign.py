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

import dataclasses
import datetime as _dt
import hashlib
import json
import math
import os
import re
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import pandas as pd

from workbench import atomic
from workbench.study import merit, orbit_family
from workbench.study.simulate import MODES, Params, gost_f81_report, simulate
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


def campaign_params(epochs, modes=MODES, xis=(None,), base: Params | None = None, u_deg=0.0,
                    heights_km=(None,), family="station", **changes) -> list[Params]:
    """The product epochs × mean heights × modes × ξ: one Params per combination, the orbit of
    each epoch from the orbit family (``orbit_family.family_state``: ``family`` "station" — the
    real ISS's mean height and node through 2004 — or "fixed", orbit I's mean orbit; a mean height
    of ``heights_km`` in place of the family's own, None: the family's; u_deg along the track
    after the node); ``changes`` go into every Params (e.g. duration_s, points_B_m).  ξ = None is
    the mode's default."""
    base = base or Params()
    for m in modes:
        if m not in MODES:
            raise ValueError(f"mode={m!r} is not one of {MODES}")
    states = [orbit_family.family_state(e, u_deg, family=family, height_km=h) for e in epochs for h in heights_km]
    out = []
    for s in states:
        for m in modes:
            for xi in xis:
                out.append(base.replace(orbit=s, mode=m, xi_1_s=xi, epoch_utc=None, **changes))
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


def read_results(out) -> pd.DataFrame:
    """Every finished run under OUT/runs as one table (empty if none).  Leftover temporaries of an
    interrupted write (hidden ``.*.tmp`` files) are removed: they never hold a finished run."""
    d = _runs_dir(out)
    if not d.is_dir():
        return pd.DataFrame(columns=ID_COLUMNS)
    for tmp in d.glob(".*.tmp"):
        tmp.unlink(missing_ok=True)
    files = sorted(d.glob("*.parquet"))
    if not files:
        return pd.DataFrame(columns=ID_COLUMNS)
    return _order(pd.concat([pd.read_parquet(f) for f in files], ignore_index=True))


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


def _local_cluster(n_workers):
    from dask.distributed import LocalCluster
    return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                        host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=50)


def run_campaign(params_list, out=None, scheduler=None, n_workers=None, serial=False,
                 retry_failed=False, merit_kwargs=None, progress=_print_progress,
                 on_result=None) -> pd.DataFrame:
    """Run every Params of the list (duplicates once) and return the table, one row per run.

    out: the results folder (None: nothing is written, nothing resumed); scheduler: the address of
    an existing Dask scheduler (None: a local cluster of n_workers processes, default one per core);
    serial=True: a plain loop in this process, no Dask (the reference the Dask path must match).
    progress(Progress, row) and on_result(row) are called after each run.
    """
    params_list = list(params_list)
    for p in params_list:
        if not isinstance(p, Params):
            raise TypeError(f"params_list holds {type(p).__name__}, not simulate.Params")
    if n_workers is not None and not (isinstance(n_workers, int) and n_workers >= 1):
        raise ValueError(f"n_workers={n_workers!r} must be an integer >= 1")
    todo = {}
    for p in params_list:
        todo.setdefault(params_key(p), p)
    order = list(todo)
    stored = read_results(out) if out is not None else pd.DataFrame(columns=ID_COLUMNS)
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
        _run_dask(pending, todo, scheduler, n_workers, merit_kwargs, finish)
    table = _order(pd.DataFrame([rows[k] for k in order if k in rows]))
    if out is not None:
        with atomic.atomic_target(Path(out) / "campaign.parquet") as tmp:
            table.to_parquet(tmp, index=False)
    return table.reset_index(drop=True)


def _run_dask(pending, todo, scheduler, n_workers, merit_kwargs, finish):
    from dask.distributed import Client, as_completed

    cluster = None
    if scheduler is None:
        cluster = _local_cluster(n_workers or os.cpu_count() or 1)
        address = cluster.scheduler_address
    else:
        address = scheduler
    try:
        with Client(address, set_as_default=False) as client:
            futures = {client.submit(run_one, todo[k], merit_kwargs, key=f"run-{k}", pure=False): k
                       for k in pending}
            for fut in as_completed(list(futures), loop=client.loop):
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
    finally:
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------------------
# command line: python -m workbench campaign …
# ---------------------------------------------------------------------------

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

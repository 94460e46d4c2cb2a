"""First-run compilation of the numba kernels, announced instead of silent.

numba compiles every kernel the first time it is needed — the kernels with explicit signatures
as soon as their module is imported — and keeps the machine code in its cache (each subpackage's
``__pycache__``, or ``NUMBA_CACHE_DIR``); on 2 cores that takes about a minute. ``warm_up`` looks
at the cache on disk *before* anything is imported, and if it is cold says so in one line,
compiles everything a run needs (the imports plus one tiny run per mode) and reports the time.
With a warm cache it does nothing.
"""
from __future__ import annotations

import glob
import os
import time
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
# kernels whose compilation dominates (module, function): each compiles its callees too
ENTRY_KERNELS = (("dynamics/integrator", "dop853_core_nb"), ("dynamics/integrator", "rhs_nb"),
                 ("dynamics/orbit", "orbit_rhs_nb"), ("dynamics/attitude", "attitude_rhs_nb"),
                 ("dynamics/attitude", "assemble_nb"))


def _index_files(module: str, name: str) -> list[str]:
    """numba's index files of kernel ``name`` of ``module`` ("layer/file", without .py)."""
    folder, _, stem = module.rpartition("/")
    pattern = f"{stem}.{name}-*.nbi"
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return glob.glob(os.path.join(user, "**", pattern), recursive=True)
    return glob.glob(str(PACKAGE / folder / "__pycache__" / pattern))


def cold_kernels() -> list[str]:
    """Entry kernels with no compiled code in numba's on-disk cache, or only code older than
    their source (numba then recompiles); read from the file system, nothing is imported."""
    cold = []
    for module, name in ENTRY_KERNELS:
        source = (PACKAGE / f"{module}.py").stat().st_mtime
        files = _index_files(module, name)
        if not files or max(os.path.getmtime(f) for f in files) < source:
            cold.append(f"{module}.{name}")
    return cold


_started: list[float] = []   # the announcement's time, until finish() reports it


def announce(say=print) -> bool:
    """If the cache is cold, say so (before anything is compiled) and start the clock."""
    if _started or not cold_kernels():
        return bool(_started)
    say("compiling the numerical kernels once (first run only, about a minute on 2 cores) …",
        end="", flush=True)
    _started.append(time.perf_counter())
    return True


def finish(say=print) -> float | None:
    """After ``announce``: compile what a run needs (one tiny run per mode) and report the time;
    does nothing when nothing was announced."""
    if not _started:
        return None
    from workbench.study import claims
    from workbench.study.simulate import preset, simulate
    for orbit, mode in (("I", "solar"), ("II", "orbital")):
        run = simulate(preset(orbit, mode, duration_s=600.0, step_first_rev_s=10.0))
        claims.metrics(run, reference=run)
        run.b_at([[0.0, 0.0, 0.0], [1.0, 0.5, 0.5]])
        run.field_stats([[0.0, 0.0, 0.0]], steady=False)
        run.dense(run.t_s[-1])
    dt = time.perf_counter() - _started.pop()
    say(f" {dt:.0f} s", flush=True)
    return dt


def interrupted_line(say=print) -> None:
    """End an announcement left open by an error before ``finish`` (the error has its own line)."""
    if _started:
        _started.clear()
        say("", flush=True)


def warm_up(say=print) -> float | None:
    """announce + finish: compile the kernels once if the cache is cold; the seconds it took (None if warm)."""
    announce(say)
    return finish(say)

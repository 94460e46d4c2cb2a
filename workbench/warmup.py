"""First-run compilation of the numba kernels, announced instead of silent.

numba compiles every kernel the first time it is called and keeps the machine code in its cache
(``workbench/__pycache__``, or ``NUMBA_CACHE_DIR``); on 2 cores the first compile takes about a
minute. ``warm_up`` checks the cache of the kernels that dominate that time and, if it is cold,
says so in one line, compiles everything a run needs with one tiny run per mode, and reports the
time. With a warm cache it does nothing.
"""
from __future__ import annotations

import importlib
import time

# the kernels whose compilation dominates (module, dispatcher): each compiles its callees too
ENTRY_KERNELS = (("integrator", "dop853_nb"), ("attitude", "attitude_terms_many_nb"),
                 ("microaccel", "_affine_many"), ("dense", "dense_many_nb"))


def cold_kernels() -> list[str]:
    """Names of the entry kernels with no usable compiled code in numba's on-disk cache."""
    cold = []
    for mod, name in ENTRY_KERNELS:
        disp = getattr(importlib.import_module(f"workbench.{mod}"), name, None)
        cache = getattr(disp, "_cache", None)
        if cache is None:
            continue
        try:
            index = cache._cache_file._load_index()   # {} when absent or stale (source changed)
        except Exception:                              # numba internals moved: assume cold
            index = {}
        if not index:
            cold.append(f"{mod}.{name}")
    return cold


def warm_up(say=print) -> float | None:
    """Compile the kernels once if the cache is cold; returns the seconds it took (None if warm)."""
    if not cold_kernels():
        return None
    from . import claims
    from .simulate import preset, simulate
    say("compiling the numerical kernels once (first run only, about a minute on 2 cores) …",
        end="", flush=True)
    t0 = time.perf_counter()
    for orbit, mode in (("I", "solar"), ("II", "orbital")):
        run = simulate(preset(orbit, mode, duration_s=600.0, step_first_rev_s=10.0))
        claims.metrics(run, reference=run)
        run.b_at([[0.0, 0.0, 0.0], [1.0, 0.5, 0.5]])
        run.field_stats([[0.0, 0.0, 0.0]])
        run.dense(run.t_s[-1])
    dt = time.perf_counter() - t0
    say(f" {dt:.0f} s", flush=True)
    return dt

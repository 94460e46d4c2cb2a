"""Micro-acceleration workbench: Ignatov & Sazonov (KIAM preprint 91, 2008) reproduced and extended.

Layers, each a subpackage, imports one way (``tests/test_layering.py`` holds it)::

    cli, campaign_cli, warmup      the command line (top level)
    output                         Rerun recordings, PNG figures
    study                          Params, simulate, Run; claims, merit, campaigns
    dynamics                       equations of motion, control laws, formula (1), integrators
    environment                    time, Sun, gravity, atmosphere, space weather
    numerics                       kernel types, dense output
    atomic                         all-or-nothing file writes (imports nothing of the package)

The public API, loaded on first use (so that ``python -m workbench`` can announce a first-run
compilation before any kernel loads)::

    from workbench import Params, simulate, preset, Run
    from workbench import claims, figures, recording      # the modules the notebooks use
"""
from __future__ import annotations

import importlib
import os

# LLVM at -O2 instead of numba's default -O3, unless the user chose (NUMBA_OPT): a first run's
# compilation takes 0.87x the CPU time, the kernels run as fast (0.97-1.02x) and every output is
# bit-identical (no fast-math: IEEE semantics at either level); benchmarks/bench_opt_level.py
# measures all three, a slow test of tests/test_kernel_versions.py holds the last.  Set before
# numba is imported; if it already was, numba re-reads its environment at the next compilation.
# numba's cache does not depend on the level: a cache made at either level stays valid.
os.environ.setdefault("NUMBA_OPT", "2")
# No loop vectoriser either (numba's default runs it; its SLP vectoriser is off already): the
# compilation takes 0.97x the CPU, the kernels run as fast and every output is bit-identical (no
# fast-math, so it could only vectorise loops without floating-point reductions; the kernels'
# loops run over 3, 6 or 12 components); benchmarks/bench_speed.py and bench_identity.py.
os.environ.setdefault("NUMBA_LOOP_VECTORIZE", "0")

# name -> the module that defines it (attributes) or the module itself (modules)
_ATTRIBUTES = {
    "workbench.study.simulate": ("Params", "Satellite", "Run", "simulate", "preset", "PAPER_RUNS",
                                 "POINT_P_B_M", "OffBoardWarning", "MODES", "DAY_S"),
    "workbench.dynamics.orbit": ("ORBIT_I", "ORBIT_II", "ORBITS", "InitialState"),
    "workbench.dynamics.trajectory": ("AtmosphereIndices",),
}
_MODULES = {
    "claims": "workbench.study.claims", "theory": "workbench.study.theory",
    "merit": "workbench.study.merit", "sensitivity": "workbench.study.sensitivity",
    "orbit_family": "workbench.study.orbit_family", "campaign": "workbench.study.campaign",
    "analysis": "workbench.study.analysis",
    "recording": "workbench.output.recording", "figures": "workbench.output.figures",
    "campaign_figures": "workbench.output.campaign_figures",
    "spaceweather": "workbench.environment.spaceweather",
    "atmosphere_compare": "workbench.environment.atmosphere_compare",
}
_HOME = {name: module for module, names in _ATTRIBUTES.items() for name in names}
__all__ = sorted(_HOME) + sorted(_MODULES)


def __getattr__(name):
    if name in _HOME:
        value = getattr(importlib.import_module(_HOME[name]), name)
    elif name in _MODULES:
        value = importlib.import_module(_MODULES[name])
    else:
        raise AttributeError(f"module 'workbench' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

"""Slow tests run when asked (``--runslow``) and always in CI (CI=true)."""
import os

import pytest

# One BLAS thread in each test process and in what it starts (CLIs, notebook kernels, Dask
# workers): pytest-xdist already runs a process per core, and OpenBLAS's own threads contending
# for the same cores made the small matrix products of the linear-theory tests 10–30× slower
# (loaded 2-core machine: 158 s → 7 s for the four transient tests).  Set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", help="also run tests marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow") or os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow (CI runs it)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

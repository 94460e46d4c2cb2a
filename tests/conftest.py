"""Slow tests run when asked (``--runslow``) and always in CI (CI=true)."""
import os
import sys

import pytest

# One BLAS thread in each test process and in what it starts (CLIs, notebook kernels, Dask
# workers): pytest-xdist already runs a process per core, and OpenBLAS's own threads contending
# for the same cores made the small matrix products of the linear-theory tests 10–30× slower
# (loaded 2-core machine: 158 s → 7 s for the four transient tests).  Set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# nbformat imports jsonschema, which imports rfc3987_syntax if it is installed, to check the "iri"
# string format, and that builds a parser (lark) at import: 1.4 s of CPU in each worker, 90 % of
# nbformat's import.  The notebook schema uses no "format" keyword, so jsonschema without that
# check validates the notebooks alike.
sys.modules.setdefault("rfc3987_syntax", None)


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", help="also run tests marked slow")


# pytest-xdist (--dist loadgroup) hands out the xdist_group modules first (the largest first), then
# the other tests one by one in collection order to whichever worker is free.  The modules whose
# tests run notebooks or start processes (several seconds each) go first among those, so that the
# last tests a worker takes are short ones and neither idles at the end waiting for the other.
LONG_FIRST = ("test_notebook", "test_robustness.py", "test_campaign.py")


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: not item.path.name.startswith(LONG_FIRST))   # stable: modules stay whole
    if config.getoption("--runslow") or os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow (CI runs it)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

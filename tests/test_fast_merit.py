"""The compartment grid's kernels (microaccel.field_max, field_perp_max) skip blocks of rows by a
bound: they must give exactly the maxima of formula (1) evaluated at every row and point
(numpy, (N, P, 3) at once, an independent evaluation), on a real run (smooth: most blocks
skipped) and on rough data (none can be)."""
import numpy as np
import pytest

from workbench import preset, simulate
from workbench.dynamics import microaccel
from workbench.study import merit


@pytest.fixture(scope="module")
def run():
    return simulate(preset("I", "solar", duration_s=30000.0))


def _grid():
    return merit.compartment_grid(1.05, 7.3, 0.3, spacing_m=0.5)


def _full_max(pts, G, b):
    return np.linalg.norm(np.einsum("nij,pj->npi", G, pts) + b[:, None, :], axis=2).max(axis=0)


def _full_perp_max(pts, G, b, Gm, bm):
    m = pts @ Gm.T + bm
    e = m / np.linalg.norm(m, axis=1, keepdims=True)
    bb = np.einsum("nij,pj->npi", G, pts) + b[:, None, :]
    return np.linalg.norm(np.cross(bb, e[None, :, :]), axis=2).max(axis=0)


@pytest.mark.parametrize("block", [1, 3, 16, 200])
def test_grid_maxima_equal_the_full_evaluation_on_a_run(run, monkeypatch, block):
    monkeypatch.setattr(microaccel, "BLOCK_ROWS", block)
    pts = _grid()
    first = int(np.searchsorted(run.t_s, run.rev_s))
    G, b = run.G, run.b_drag
    np.testing.assert_allclose(microaccel.field_max(pts, G, b, first), _full_max(pts, G[first:], b[first:]),
                               rtol=1e-14, atol=0)
    w = slice(first, first + 600)
    Gm, bm = G[w].mean(axis=0), b[w].mean(axis=0)
    np.testing.assert_allclose(microaccel.field_perp_max(pts, G[w], b[w], Gm, bm),
                               _full_perp_max(pts, G[w], b[w], Gm, bm), rtol=1e-12, atol=0)


def test_grid_maxima_equal_the_full_evaluation_on_rough_data():
    rng = np.random.default_rng(11)
    G, b = rng.normal(size=(997, 3, 3)) * 1e-6, rng.normal(size=(997, 3)) * 1e-6
    pts = _grid()
    np.testing.assert_allclose(microaccel.field_max(pts, G, b, 5), _full_max(pts, G[5:], b[5:]), rtol=1e-14)
    Gm, bm = G.mean(axis=0), b.mean(axis=0)
    np.testing.assert_allclose(microaccel.field_perp_max(pts, G, b, Gm, bm), _full_perp_max(pts, G, b, Gm, bm),
                               rtol=1e-12)


def test_field_max_is_field_stats_max(run):
    pts = _grid()
    assert np.array_equal(microaccel.field_max(pts, run.G, run.b_drag, 7),
                          microaccel.field_stats(pts, run.G, run.b_drag, 7)[0])

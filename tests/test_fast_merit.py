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


# --- merit's own two-level kernels (issue 22.3): all revolutions at once, one running maximum ---

def _per_revolution_perp_max(pts, t, G, b, t0, rev):
    """The perpendicular part per cell the way it was computed before (one ``window`` and one
    ``field_perp_max`` per revolution, their maximum), formula (1) at every row: the reference."""
    edges = merit.revolution_edges(t0, t[-1], rev)
    X = np.concatenate([G.reshape(len(t), 9), b], axis=1)
    out = np.zeros(len(pts))
    for e0, e1 in zip(edges[:-1], edges[1:]):
        tw, xw = merit.window(t, X, e0, e1)
        m = merit.time_mean(tw, xw)
        out = np.fmax(out, _full_perp_max(pts, xw[:, :9].reshape(-1, 3, 3), xw[:, 9:], m[:9].reshape(3, 3), m[9:]))
    return out


@pytest.fixture(scope="module")
def long_orbital():
    return simulate(preset("II", "orbital", duration_s=30000.0))


@pytest.mark.parametrize("coarse", [2, 5, 16, 32, 64, 300])
def test_two_level_grid_maxima_equal_the_full_evaluation(run, long_orbital, coarse):
    pts = _grid()
    for r in (run, long_orbital):
        first = int(np.searchsorted(r.t_s, r.rev_s))
        np.testing.assert_allclose(merit.grid_max(pts, r.G, r.b_drag, first, coarse=coarse),
                                   _full_max(pts, r.G[first:], r.b_drag[first:]), rtol=1e-14, atol=0)
        lo = first - 1
        args = (r.t_s[lo:], r.G[lo:], r.b_drag[lo:], r.rev_s, r.rev_s)
        np.testing.assert_allclose(merit.compartment_perp_max(pts, *args, coarse=coarse),
                                   _per_revolution_perp_max(pts, *args), rtol=1e-12, atol=0)


def test_two_level_grid_maxima_on_rough_data():
    rng = np.random.default_rng(12)
    G, b = rng.normal(size=(997, 3, 3)) * 1e-6, rng.normal(size=(997, 3)) * 1e-6
    t = np.cumsum(rng.uniform(0.5, 2.0, 997))
    pts = _grid()
    for coarse in (4, 64):
        np.testing.assert_allclose(merit.grid_max(pts, G, b, 5, coarse=coarse), _full_max(pts, G[5:], b[5:]),
                                   rtol=1e-14)
        rev = (t[-1] - t[3]) / 3.3          # three whole revolutions and a part, edges between samples
        np.testing.assert_allclose(merit.compartment_perp_max(pts, t, G, b, t[3] + 0.25, rev, coarse=coarse),
                                   _per_revolution_perp_max(pts, t, G, b, t[3] + 0.25, rev), rtol=1e-12)


def test_perpendicular_stats_of_all_revolutions_at_once_equal_the_loop(run):
    """``perpendicular_stats`` (one pass over every revolution) against a loop of ``window`` per
    revolution with numpy's cross product and the interval lengths below the limit."""
    t = run.t_s
    lo = int(np.searchsorted(t, run.rev_s)) - 1
    b = run.b_at(run.params.points_B_m[0])[lo:]
    tt = t[lo:]
    edges = merit.revolution_edges(run.rev_s, tt[-1], run.rev_s)
    perp_max = dev_max = below = 0.0
    for e0, e1 in zip(edges[:-1], edges[1:]):
        tw, bw = merit.window(tt, b, e0, e1)
        m = merit.time_mean(tw, bw)
        p = np.linalg.norm(np.cross(bw, m / np.linalg.norm(m)), axis=1)
        perp_max, dev_max = max(perp_max, p.max()), max(dev_max, np.linalg.norm(bw - m, axis=1).max())
        below += merit._below_lengths(tw, p, merit.ISS_PERP_LIMIT_M_S2).sum()
    s = merit.perpendicular_stats(tt, b, run.rev_s, run.rev_s)
    assert s["perp_max_m_s2"] == pytest.approx(perp_max, rel=1e-12)
    assert s["dev_max_m_s2"] == pytest.approx(dev_max, rel=1e-12)
    assert s["frac_perp_le_limit"] == pytest.approx(below / (edges[-1] - edges[0]), rel=1e-12, abs=1e-15)


# --- verdicts only (``levels``): what run_merit reports from the grid, decided early ---

def _levels_at(exact, rng):
    """Levels that test every edge: cells' exact maxima (a tie complies), the next float below
    and above them, and levels between and beyond."""
    picks = rng.choice(exact[np.isfinite(exact)], 4, replace=False)
    return np.concatenate([picks, np.nextafter(picks, 0), np.nextafter(picks, np.inf),
                           np.quantile(exact, [0.0, 0.3, 0.7, 1.0]) * 1.0000001])


def _assert_same_verdicts(kernel, exact, levels):
    """kernel(levels) against the exact field, with all the levels and with those below the
    median only (most points then pass the top level and are dropped early)."""
    for lvs in (levels, levels[levels <= np.median(exact)]):
        lower = kernel(lvs)
        assert np.all(lower <= exact) and np.array_equal(np.isnan(lower), np.isnan(exact))
        for lv in lvs:
            np.testing.assert_array_equal(lower <= lv, exact <= lv, err_msg=f"level {lv!r}")


@pytest.mark.parametrize("coarse", [5, 32, 128])
def test_grid_verdicts_equal_the_exact_maxima(run, long_orbital, coarse):
    """With ``levels`` the kernels stop at a point once its verdicts are known: the value is at
    most the exact maximum (the kernels' own, = formula (1) at every row to 1e-14 above) and
    <= L exactly when that maximum is, for levels at cells' maxima (ties), one float either
    side of them, and between."""
    rng = np.random.default_rng(coarse)
    pts = _grid()
    for r in (run, long_orbital):
        first = int(np.searchsorted(r.t_s, r.rev_s))
        exact = merit.grid_max(pts, r.G, r.b_drag, first, coarse=coarse)
        np.testing.assert_allclose(exact, _full_max(pts, r.G[first:], r.b_drag[first:]), rtol=1e-14, atol=0)
        lv = _levels_at(exact, rng)
        _assert_same_verdicts(lambda v: merit.grid_max(pts, r.G, r.b_drag, first, coarse=coarse, levels=v), exact, lv)
        lo = first - 1
        args = (r.t_s[lo:], r.G[lo:], r.b_drag[lo:], r.rev_s, r.rev_s)
        exact = merit.compartment_perp_max(pts, *args, coarse=coarse)
        np.testing.assert_allclose(exact, _per_revolution_perp_max(pts, *args), rtol=1e-12, atol=0)
        lv = _levels_at(exact, rng)
        _assert_same_verdicts(lambda v: merit.compartment_perp_max(pts, *args, coarse=coarse, levels=v), exact, lv)


def test_grid_verdicts_on_rough_data():
    rng = np.random.default_rng(13)
    G, b = rng.normal(size=(997, 3, 3)) * 1e-6, rng.normal(size=(997, 3)) * 1e-6
    t = np.cumsum(rng.uniform(0.5, 2.0, 997))
    pts = _grid()
    rev = (t[-1] - t[3]) / 3.3
    for coarse in (4, 64):
        exact = merit.grid_max(pts, G, b, 5, coarse=coarse)
        lv = _levels_at(exact, rng)
        _assert_same_verdicts(lambda v: merit.grid_max(pts, G, b, 5, coarse=coarse, levels=v), exact, lv)
        exact = merit.compartment_perp_max(pts, t, G, b, t[3] + 0.25, rev, coarse=coarse)
        lv = _levels_at(exact, rng)
        _assert_same_verdicts(lambda v: merit.compartment_perp_max(pts, t, G, b, t[3] + 0.25, rev, coarse=coarse,
                                                                   levels=v), exact, lv)


def test_compartment_stats_from_verdicts_are_the_exact_ones(run, long_orbital):
    """``verdicts_only`` (what run_merit uses) gives every number of the exact fields: the
    volume fractions at the default thresholds and at thresholds on cells' maxima, the ISS
    verdict with the perpendicular part decided at its limit, the quietest cell and its max."""
    pts = _grid()
    for r in (run, long_orbital):
        first = int(np.searchsorted(r.t_s, r.rev_s))
        exact = merit.grid_max(pts, r.G, r.b_drag, first)
        perp = merit.run_perp_field(r, pts)
        for thr in (merit.THRESHOLDS_M_S2, {"a": float(np.median(exact)), "b": float(np.nextafter(exact[7], 0))}):
            for limit in (merit.ISS_PERP_LIMIT_M_S2, float(np.median(perp))):
                want = merit.compartment_stats(pts, r.G, r.b_drag, first, thr, perp, limit)[0]
                got = merit.compartment_stats(pts, r.G, r.b_drag, first, thr,
                                              merit.run_perp_field(r, pts, levels=(limit,)), limit,
                                              verdicts_only=True)[0]
                assert got == want


def test_run_merit_grid_numbers_are_the_exact_fields(run):
    cells = merit.compartment_grid(1.05, 7.3, 0.3)
    first = int(np.searchsorted(run.t_s, run.rev_s))
    want = merit.compartment_stats(cells, run.G, run.b_drag, first, perp_max=merit.run_perp_field(run, cells))[0]
    got = merit.run_merit(run)
    assert {k: got[k] for k in want} == want


# --- the one-pass statistics of a long series (issue 22.3) against numpy's own ---

def test_one_pass_statistics_equal_numpys(run):
    """magnitude_stats' one pass (fraction below and longest chain, quantiles summing only the
    pieces that straddle their bracket), time_mean's compensated trapezoid, the line fit of the
    wheels' rate, the rows' norms, rotations, the revolutions' edge rows and directions, against
    numpy's own evaluations (pairwise sums, np.linalg.lstsq, einsum, np.interp, matmul)."""
    rng = np.random.default_rng(5)
    t = np.concatenate([np.arange(0, 600.0), np.arange(600.0, 20000.0, 10.0)])
    y = np.abs(np.sin(t / 900.0)) + 0.05 * rng.normal(size=t.size)
    s = merit.magnitude_stats(t, y, {"a": 0.3, "b": 0.9})
    for name, thr in (("a", 0.3), ("b", 0.9)):
        assert s[f"frac_le_{name}"] == pytest.approx(merit._below_lengths(t, y, thr).sum() / (t[-1] - t[0]), rel=1e-14)
        assert s[f"longest_le_{name}_s"] == merit.longest_interval_below(t, y, thr)
    for q, key in ((0.5, "b_median_m_s2"), (0.95, "b_p95_m_s2")):
        f = lambda x: merit._below_lengths(t, y, x).sum() / (t[-1] - t[0])   # F(x) >= q at the root, < q below it
        x = s[key]
        assert f(x) >= q - 1e-15 and f(x * (1 - 1e-12)) < q
    X = rng.normal(size=(t.size, 4)) + 3.0
    np.testing.assert_allclose(merit.time_mean(t, X), np.trapezoid(X, t, axis=0) / (t[-1] - t[0]), rtol=1e-14)
    assert merit.time_mean(t, X[:, 0]) == pytest.approx(np.trapezoid(X[:, 0], t) / (t[-1] - t[0]), rel=1e-14)
    H = np.column_stack([40.0 * t / 86400 + 5 * np.sin(t / 900.0), -3.0 * t / 86400, 2 + 0 * t]) + rng.normal(size=(t.size, 3))
    A = np.column_stack([np.ones_like(t), t / merit.DAY_S])
    (a, sl), *_ = np.linalg.lstsq(A, H, rcond=None)
    rate, a2, s2 = merit.H_rate_Nms_per_day(t, H)
    np.testing.assert_allclose(s2, sl, rtol=1e-11)
    np.testing.assert_allclose(a2, a, rtol=1e-11)
    np.testing.assert_array_equal(merit._row_norms(H), np.linalg.norm(H, axis=1))
    R = run.dcm_GB
    v = rng.normal(size=(len(R), 3))
    np.testing.assert_allclose(merit._rotate_rows(R, v), np.einsum("nij,nj->ni", R, v), rtol=1e-14, atol=1e-15)
    te = np.sort(rng.uniform(t[0], t[-1], 50))
    te[:3] = t[0], t[700], t[-1]                       # edges on samples, and the last one
    rows = merit._interp_rows(te, t, X, np.searchsorted(t, te, side="right"))
    want = np.column_stack([np.interp(te, t, X[:, j]) for j in range(4)])
    np.testing.assert_allclose(rows, want, rtol=1e-15)
    pts = _grid()
    Gb, bb = rng.normal(size=(7, 3, 3)), rng.normal(size=(7, 3))
    E, valid = merit._directions(pts, Gb, bb)
    m = np.matmul(Gb, pts.T) + bb[:, :, None]
    np.testing.assert_allclose(E, m / np.linalg.norm(m, axis=1)[:, None, :], rtol=1e-14, atol=1e-15)
    assert valid.all()

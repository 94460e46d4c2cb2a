"""The cubic-piece tables that carry NRLMSIS density into the numba kernels: exact on cubics,
jumps kept where the inputs jump, and ~1e-10 relative on the density along a real orbit."""
import numpy as np
import pytest

from workbench.environment import density_table as dt


def test_a_cubic_is_reproduced_to_rounding():
    f = lambda t: 3.0 - 0.2 * t + 1e-3 * t**2 - 2e-6 * t**3
    knots = [dt.piece_knots(0.0, 95.0, 10.0)]
    rows = dt.build(knots, [f(k) for k in knots])
    t = np.linspace(0.0, 95.0, 1001)
    assert np.max(np.abs(dt.evaluate(rows, t) - f(t))) < 1e-12


def test_a_jump_between_pieces_stays_a_jump():
    pieces = dt.pieces(200.0, [123.4])
    assert pieces == [(0.0, 123.4), (123.4, 200.0)]
    knots = [dt.piece_knots(a, b, 10.0) for a, b in pieces]
    level = [1.0, 2.0]                                   # e.g. yesterday's and today's indices
    rows = dt.build(knots, [np.full(len(k), v) + 0.01 * np.sin(k / 30) for k, v in zip(knots, level)])
    left, right = dt.evaluate(rows, [123.4 - 1e-9, 123.4])
    assert left == pytest.approx(1.0 + 0.01 * np.sin(123.4 / 30), abs=1e-9)
    assert right == pytest.approx(2.0 + 0.01 * np.sin(123.4 / 30), abs=1e-9)


def test_bad_pieces_are_refused():
    with pytest.raises(ValueError, match="t1 > t0"):
        dt.piece_knots(5.0, 5.0)
    with pytest.raises(ValueError, match="finite"):
        dt.build([np.arange(5.0)], [np.array([1.0, 2.0, np.nan, 4.0, 5.0])])


def test_density_along_orbit_I_is_tabulated_to_1e_9():
    """GOST density along the first revolution of orbit I, against the model at cell midpoints."""
    from workbench.dynamics import trajectory as tr
    sol = tr.propagate("I", 5600.0, 60.0)
    knots = dt.piece_knots(0.0, 5600.0)
    rho_knots = _gost_along(sol, knots)
    rows = dt.build([knots], [rho_knots])
    mid = knots[:-1] + 0.5 * np.diff(knots)
    exact = _gost_along(sol, mid)
    assert np.max(np.abs(dt.evaluate(rows, mid) / exact - 1.0)) < 1e-9


def _gost_along(sol, t):
    from workbench.environment import atmosphere_gost as gost
    from workbench.dynamics import orbit as _orb
    from workbench.environment.sun import sun_ra_dec_nb
    from workbench.environment.timescales import gast_rad
    p = sol.params
    r = sol.state(t)[0]
    out = np.empty(len(t))
    for i, (ti, ri) in enumerate(zip(t, r)):
        sec = p.sec0_s + ti
        ra, dec = sun_ra_dec_nb(p.jd0, sec)
        out[i] = gost.density_at_position_nb(ri, ra, dec, gast_rad(p.jd0, sec), p.doy,
                                             p.F107, p.F81, p.Kp,
                                             p.F0, sol.gost_table)
    return out

"""The fast paths of the kernels against the slow, direct ones they replace, and the integrator's
resumable driver: chunked (progress) runs bit-identical to unchunked ones, day segments for
GOST's day of the year, runs without dense rows, orbits shared between runs."""
import datetime as dt
import math

import numpy as np
import pytest

from workbench.environment import atmosphere_gost as gost
from workbench.environment.geopotential import gravity_tables
from workbench.dynamics import attitude as att
from workbench.dynamics import frames, integrator, microaccel
from workbench.study import simulate as sim
from workbench.dynamics import orbit as orb
from workbench.dynamics import trajectory as tr
from workbench.environment.sun import sun_knots_nb
from workbench.numerics.kernel_types import make, replaced
from workbench.environment.timescales import day_of_year_nb, julian_date_split, parse_utc

DAY = 86400.0


@pytest.fixture(scope="module")
def solar_short():
    # one revolution and a bit (orbit I starts at 01:49 UTC: no midnight inside)
    return sim.simulate(sim.preset("I", "solar", duration_s=6000.0))


# --- GOST's day of the year --------------------------------------------------------------------
@pytest.mark.parametrize("epoch", ["2004-02-15T01:49:26Z", "2004-12-30T23:10:00Z",
                                   "2003-12-31T12:00:00Z", "2099-12-30T05:00:00Z",
                                   "2000-02-28T00:00:00Z"])
def test_day_of_year_advances_like_the_calendar(epoch):
    e = parse_utc(epoch)
    jd0, sec0 = julian_date_split(epoch)
    doy0 = e.timetuple().tm_yday
    for t in np.linspace(0.0, 800 * DAY, 2001):
        expect = (e + dt.timedelta(seconds=float(t))).timetuple().tm_yday
        assert day_of_year_nb(float(e.year), float(doy0), sec0 + t) == expect, (epoch, t)


def test_day_segments_restart_at_each_midnight_with_the_next_day():
    epoch = "2004-12-30T20:00:00Z"
    p, _ = tr._kernel_params(epoch, tr.load_egm96(4), 0.01, tr.AtmosphereIndices(), True,
                             frames.OMEGA_E_RAD_S)
    segs = tr.day_segments(p, 3 * DAY)
    assert [t for t, _ in segs] == [4 * 3600.0, 4 * 3600.0 + DAY, 4 * 3600.0 + 2 * DAY]
    assert [pb.doy for _, pb in segs] == [366.0, 1.0, 2.0]  # 2004 is a leap year
    assert p.doy == 365.0


def test_density_follows_the_day_of_the_later_date():
    """Two days into a run the density is GOST's formula at the day of that instant (d = 48 for
    orbit I on 17 February), not at the epoch's day (46): the semi-annual factor moves."""
    sol = tr.propagate("I", 2.2 * DAY, 600.0)
    k = int(np.searchsorted(sol.t_s, 2.1 * DAY))
    t, r = sol.t_s[k], sol.r_G_m[k]
    when = parse_utc(sol.epoch_utc) + dt.timedelta(seconds=float(t))
    assert when.timetuple().tm_yday == 48
    from workbench.environment.sun import sun_ra_dec
    from workbench.environment.timescales import gast_rad
    jd0, sec0 = julian_date_split(sol.epoch_utc)
    ra, dec = sun_ra_dec(sol.epoch_utc, t)
    gst = gast_rad(jd0, sec0 + t)
    expected = gost.density_at_position(r, ra, dec, gst, 48)
    frozen = gost.density_at_position(r, ra, dec, gst, 46)
    assert sol.density_kg_m3()[k] == pytest.approx(expected, rel=1e-12)
    assert abs(expected / frozen - 1) > 1e-3  # the test can tell the two days apart
    # the right-hand side with the segment's parameters gives the same density
    seg_p = dict(tr.day_segments(sol.params, 2.2 * DAY))
    p2 = [pb for tb, pb in seg_p.items() if tb <= t][-1]
    y = np.r_[r, sol.v_G_m_s[k]]
    with_drag, without = np.empty(6), np.empty(6)
    arrays = (gravity_tables(sol.gravity), sol.gravity.S, sol.gost_table[None, :])
    orb.orbit_rhs_nb(t, y, p2, *arrays, with_drag)
    p0 = replaced(p2, drag_on=0.0)
    orb.orbit_rhs_nb(t, y, p0, *arrays, without)
    v = sol.v_G_m_s[k]
    rho = -(with_drag[3:] - without[3:]) @ v / (p2.c0_m2_kg * np.linalg.norm(v) ** 3)
    assert rho == pytest.approx(expected, rel=1e-9)


# --- the Sun's knot table ----------------------------------------------------------------------
def test_sun_table_within_its_bound_of_the_exact_sun():
    jd0, sec0 = julian_date_split("2004-02-29T02:28:12Z")
    p = make(att.ATTITUDE_PARAMS, **dict.fromkeys(att.ATTITUDE_PARAMS.names, 0.0)
             | dict(jd0=jd0, sec0_s=sec0, sun_t0_s=-sim.SUN_KNOT_S, sun_dt_s=sim.SUN_KNOT_S))
    span = 30 * DAY
    knots = np.zeros((int(span / sim.SUN_KNOT_S) + 4, 4))
    sun_knots_nb(jd0, sec0, p.sun_t0_s, p.sun_dt_s, knots)
    worst = 0.0
    for t in np.random.default_rng(5).uniform(0.0, span, 3000):
        a = np.array(att.sun_table_nb(p, knots, t))
        b = np.array(att.sun_exact_nb(p, t))
        worst = max(worst, np.max(np.abs(a - b)))
    assert worst <= 2e-14
    # the knots themselves are exact
    assert np.max(np.abs(np.array(att.sun_table_nb(p, knots, 7200.0))
                        - np.array(att.sun_exact_nb(p, 7200.0)))) <= 2e-16


def test_rhs_with_sun_table_matches_the_exact_rhs(solar_short):
    run = solar_short
    p = sim._kernel_params(run.params, run.orbit, run.omega0_rad_s)
    sun = sim._sun_table(p, run.t_s[-1])
    gost_t = run.orbit.gost_table[None, :]
    for t in (0.0, 33.3, 1234.5, 5999.0):
        y = run.dense(t)
        fast, exact = np.empty(12), np.empty(12)
        att.attitude_rhs_nb(t, y, p, run.orbit.dense.rows, gost_t, sun, att.new_work(), fast)
        att.attitude_rhs_nb(t, y, p, run.orbit.dense.rows, gost_t, att.NO_SUN_TABLE, att.new_work(), exact)
        # the Sun moves by ≤ 2e-14 rad; the control torque turns that into ≤ ξ² (I2/I1) 2e-14
        # ≈ 6e-15 1/s² (ω̇, ḣ are differences of terms up to 1e-5: only absolute errors count)
        np.testing.assert_allclose(fast, exact, rtol=1e-11, atol=6e-15)


# --- the fused output kernel against the numpy formulas ----------------------------------------
def test_assembly_kernel_equals_the_frame_formulas(solar_short):
    run = solar_short
    p = sim._kernel_params(run.params, run.orbit, run.omega0_rad_s)
    # the states the kernel assembled from: B's rows, ω and H of the run (a re-evaluation of the
    # continuous solution would differ from the integrator's own output values by ~1e-13)
    df = run.df
    omega = np.radians(df[["omega1_deg_s", "omega2_deg_s", "omega3_deg_s"]].to_numpy())
    h = df[["H1_Nms", "H2_Nms", "H3_Nms"]].to_numpy() / run.params.satellite.I1_kg_m2
    y = np.ascontiguousarray(np.hstack([run.dcm_GB[:, 0, :], run.dcm_GB[:, 1, :], omega, h]))
    w = att.attitude_terms_many_nb(run.t_s, y, p, run.orbit.dense.rows, run.orbit.gost_table[None, :])
    r_G, v_G, s_G = w["rv_G"][:, :3], w["rv_G"][:, 3:], w["s_G"]
    B = np.stack([y[:, :3], y[:, 3:6], np.cross(y[:, :3], y[:, 3:6])], axis=1)
    A = np.einsum("nki,nkj->nij", frames.dcm_GO(r_G, v_G), B)
    gamma, delta, beta = frames.angles_from_dcm(A)
    u = frames.argument_of_latitude(r_G, v_G)
    G, b_drag = microaccel.affine_terms(w["domega_rad_s2"], y[:, 6:9], w["x_m"], p.mu_m3_s2, w["sv_1_s"],
                                        w["v_m_s"])
    b = microaccel.microaccel(run.params.points_B_m[0], G, b_drag)
    df = run.df
    deg = 180 / math.pi
    np.testing.assert_allclose(run.dcm_GB, B, rtol=0, atol=1e-15)
    np.testing.assert_allclose(run.dcm_OB, A, rtol=0, atol=1e-14)
    np.testing.assert_allclose(df["gamma_deg"], gamma * deg, rtol=0, atol=1e-9)
    np.testing.assert_allclose(df["beta_deg"], beta * deg, rtol=0, atol=1e-9)
    np.testing.assert_allclose(df["u_deg"], u * deg, rtol=0, atol=1e-9)
    np.testing.assert_allclose(df["phi_deg"], frames.sun_orbit_angle(s_G, r_G, v_G) * deg, rtol=0, atol=1e-9)
    np.testing.assert_allclose(df["theta_deg"], np.degrees(np.arccos(w["s"][:, 1])), rtol=0, atol=1e-7)
    np.testing.assert_allclose(run.G, G, rtol=1e-12, atol=1e-22)
    np.testing.assert_allclose(run.b_drag, b_drag, rtol=1e-12, atol=0)
    np.testing.assert_allclose(df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy(), b, rtol=1e-14, atol=1e-20)
    np.testing.assert_allclose(df["H_norm_Nms"], np.linalg.norm(y[:, 9:] * run.params.satellite.I1_kg_m2, axis=1),
                               rtol=1e-14)
    np.testing.assert_array_equal(df["rho_kg_m3"], w["rho_kg_m3"])
    # the float columns are one block: the table was built without copying it
    assert df.shape[1] == len(att.OUT_COLUMNS) + 1 and df.columns[0] == "utc"


# --- the resumable integrator ------------------------------------------------------------------
def _attitude_inputs(run, duration):
    p = sim._kernel_params(run.params, run.orbit, run.omega0_rad_s)
    y0 = run.dense(0.0)
    t_out = np.arange(0.0, duration, 7.0)
    arrays = sim.attitude_arrays(run.orbit, run.orbit.gost_table[None, :], p, duration)
    return p, y0, t_out, arrays


def test_progress_chunks_change_nothing(solar_short, monkeypatch):
    run = solar_short
    p, y0, t_out, arrays = _attitude_inputs(run, 6000.0)
    kw = dict(t_end=6000.0, rtol=run.params.rtol, atol=sim.attitude_atol(run.params.rtol, 4500.0))
    whole = integrator.solve(y0, t_out, p, arrays, **kw)
    monkeypatch.setattr(integrator, "PROGRESS_EVERY_S", 1e-9)  # a pause every 64 steps
    calls = []
    chunked = integrator.solve(y0, t_out, p, arrays,
                               progress=lambda t, total: calls.append((t, total)), **kw)
    assert len(calls) >= 5 and calls[-1] == (6000.0, 6000.0)
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:]))
    assert whole[0] == chunked[0] == integrator.STATUS_OK
    np.testing.assert_array_equal(whole[2], chunked[2])
    np.testing.assert_array_equal(whole[4].rows, chunked[4].rows)
    assert whole[5] == chunked[5]
    # without dense rows: the same outputs
    lean = integrator.solve(y0, t_out, p, arrays, keep_dense=False, **kw)
    assert lean[4] is None
    np.testing.assert_array_equal(whole[2], lean[2])


def test_orbit_with_progress_is_bit_identical_across_midnight(monkeypatch):
    plain = tr.propagate("I", 1.2 * DAY, 300.0, n_max=8)
    monkeypatch.setattr(integrator, "PROGRESS_EVERY_S", 1e-9)
    seen = []
    chunked = tr.propagate("I", 1.2 * DAY, 300.0, n_max=8, progress=lambda t, T: seen.append(t))
    np.testing.assert_array_equal(plain.r_G_m, chunked.r_G_m)
    np.testing.assert_array_equal(plain.dense.rows, chunked.dense.rows)
    assert len(seen) >= 3
    # 0 h UTC of 16 February is a step boundary (the day's restart)
    midnight = DAY - julian_date_split(plain.epoch_utc)[1]
    assert np.any(plain.dense.rows[:, 0] == midnight)


def test_keyboard_interrupt_from_progress_propagates(monkeypatch):
    monkeypatch.setattr(integrator, "PROGRESS_EVERY_S", 1e-9)

    def stop(t, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sim.simulate(sim.preset("II", "orbital", duration_s=20000.0), progress=stop)


def test_simulate_progress_reaches_the_duration_and_keep_dense(monkeypatch):
    monkeypatch.setattr(integrator, "PROGRESS_EVERY_S", 1e-9)
    seen = []
    params = sim.preset("II", "orbital", duration_s=20000.0, c0_m2_kg=0.002)
    r = sim.simulate(params, progress=lambda t, total: seen.append((t, total)), keep_dense=False)
    assert r.dense is None
    assert seen[-1] == (20000.0, 20000.0) and all(total == 20000.0 for _, total in seen)
    assert all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))
    ref = sim.simulate(params)
    np.testing.assert_array_equal(r.df.to_numpy(), ref.df.to_numpy())


def test_runs_that_differ_in_the_attitude_share_their_orbit():
    a = sim.simulate(sim.preset("II", "orbital", duration_s=8000.0, xi_1_s=0.01))
    b = sim.simulate(sim.preset("II", "orbital", duration_s=8000.0, xi_1_s=0.02))
    c = sim.simulate(sim.preset("II", "solar", duration_s=8000.0))
    assert a.orbit is b.orbit            # same orbit, indices, c₀: propagated once
    assert c.orbit is not a.orbit        # the solar mode's c₀ differs
    assert c.c0_m2_kg != a.c0_m2_kg


# --- the geopotential from precomputed tables ----------------------------------------------------
@pytest.mark.parametrize("n_max", [0, 2, 16, 70])
def test_gravity_tables_give_the_recursion_of_accel_nb(n_max):
    from workbench.environment import geopotential as gp
    m = gp.load_egm96(n_max)
    T = gp.gravity_tables(m)
    assert T is gp.gravity_tables(m)  # computed once per model
    rng = np.random.default_rng(n_max)
    for _ in range(200):
        d = rng.normal(size=3)
        r = d / np.linalg.norm(d) * rng.uniform(6.4e6, 8.5e6)
        fast = np.array(gp.accel_tables_nb(*r, m.mu_m3_s2, m.radius_m, T, n_max))
        ref = gp.accel_nb(r, m.mu_m3_s2, m.radius_m, m.C, m.S, n_max)
        assert np.max(np.abs(fast - ref)) <= 2e-14 * np.linalg.norm(ref)
    # the orbit right-hand side takes the tables only, and says so when given C_nm
    sol = tr.propagate("II", 600.0, 300.0, n_max=n_max)
    y = np.r_[sol.r_G_m[1], sol.v_G_m_s[1]]
    a = np.empty(6)
    orb.orbit_rhs_nb(300.0, y, sol.params, T, m.S, sol.gost_table[None, :], a)
    assert np.all(np.isfinite(a))
    with pytest.raises(ValueError, match="gravity_tables"):
        orb.orbit_rhs_nb(300.0, y, sol.params, m.C, m.S, sol.gost_table[None, :], a)

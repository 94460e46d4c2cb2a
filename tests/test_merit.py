"""Figures of merit (workbench/study/merit.py) on constructed signals whose answers are known in closed form."""
import math
import subprocess
import sys

import numpy as np
import pytest

from workbench import merit as m


def mixed_grid(t_end, t_switch, fine=1.0, coarse=10.0):
    """The runs' output grid: a fine step up to t_switch, a coarse one after (non-uniform)."""
    return np.unique(np.r_[np.arange(0, t_switch, fine), np.arange(t_switch, t_end, coarse), t_end])


def test_constants():
    assert m.MICRO_G_M_S2 == 9.80665e-6
    assert m.ISS_PERP_LIMIT_M_S2 == pytest.approx(1.96133e-6)


def test_ramp_on_a_non_uniform_grid_exact_statistics():
    # y = t/T on [0, T], sampled every 1 s then every 10 s: linear between samples, so the
    # time-weighted answers are exact: fraction <= x is x, quantile q is q, longest = x T.
    T = 1000.0
    t = mixed_grid(T, 137.0)
    y = t / T
    assert m.time_fraction_below(t, y, 0.3) == pytest.approx(0.3, abs=1e-12)
    assert m.time_fraction_below(t, y, 0.0537) == pytest.approx(0.0537, abs=1e-12)
    assert m.time_quantile(t, y, 0.5) == pytest.approx(0.5, abs=1e-10)
    assert m.time_quantile(t, y, 0.95) == pytest.approx(0.95, abs=1e-10)
    assert m.longest_interval_below(t, y, 0.42) == pytest.approx(420.0, abs=1e-9)
    # a sample-count statistic would be wrong here: most samples lie in the first 137 s
    assert np.mean(y <= 0.3) > 0.5
    assert m.time_mean(t, y) == pytest.approx(0.5, abs=1e-12)


def test_sine_magnitude_distribution():
    # |sin ωt| over whole periods: P(|sin| <= x) = (2/π) asin x, quantile q = sin(π q / 2)
    n = 2 * math.pi / 100.0
    t = mixed_grid(1000.0, 300.0, fine=0.05, coarse=0.1)
    y = np.abs(np.sin(n * t))
    assert m.time_fraction_below(t, y, 0.5) == pytest.approx(1 / 3, abs=1e-5)
    assert m.time_quantile(t, y, 0.5) == pytest.approx(math.sin(math.pi / 4), abs=1e-4)
    assert m.time_quantile(t, y, 0.95) == pytest.approx(math.sin(0.95 * math.pi / 2), abs=1e-3)
    # longest interval with |sin| <= 0.5 lies around each zero: 2 asin(0.5)/ω = T/6
    assert m.longest_interval_below(t, y, 0.5) == pytest.approx(100 / 6, abs=1e-3)


def test_longest_interval_chains_and_breaks():
    t = np.array([0.0, 1, 2, 3, 4, 5, 6, 7, 8])
    y = np.array([0.0, 0, 2, 0, 0, 0, 0, 2, 0])
    # below parts: [0, 1.5] (crossing at 1.5), [2.5, 6.5], [7.5, 8] -> longest 4.0
    assert m.longest_interval_below(t, y, 1.0) == pytest.approx(4.0)
    assert m.time_fraction_below(t, y, 1.0) == pytest.approx((1.5 + 4 + 0.5) / 8)
    assert m.longest_interval_below(t, y, -1.0) == 0.0
    assert m.longest_interval_below(t, y, 5.0) == pytest.approx(8.0)


def test_magnitude_stats_keys_and_values():
    t = np.linspace(0, 100, 1001)
    y = np.full_like(t, 0.5 * m.MICRO_G_M_S2)
    y[500:] = 1.01 * m.MICRO_G_M_S2  # above 1 µg, below 1e-5 (1.0197 µg)
    s = m.magnitude_stats(t, y)
    # the step is linear over [49.9, 50.0] s and crosses 1 µg at 49.9 + 0.1·(0.5/0.51) s
    assert s["frac_le_1ug"] == pytest.approx((49.9 + 0.1 * 0.5 / 0.51) / 100, rel=1e-12)
    assert s["longest_le_1ug_s"] == pytest.approx(49.9 + 0.1 * 0.5 / 0.51, rel=1e-12)
    assert s["frac_le_1e-5"] == pytest.approx(1.0)
    assert s["longest_le_1e-5_s"] == pytest.approx(100.0)
    assert s["b_max_m_s2"] == pytest.approx(1.01 * m.MICRO_G_M_S2)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="strictly increasing"):
        m.time_fraction_below([0, 1, 1], [0, 0, 0], 1)
    with pytest.raises(ValueError, match="q=1.5"):
        m.time_quantile([0, 1], [0, 1], 1.5)
    with pytest.raises(ValueError, match="does not match"):
        m.time_mean([0, 1, 2], [0, 1])
    with pytest.raises(ValueError, match="capacity_Nms"):
        m.wheel_stats([0, 1], np.zeros((2, 3)), capacity_Nms=-1)
    with pytest.raises(ValueError, match="spacing_m"):
        m.compartment_grid(1.0, 2.0, 0.0, spacing_m=1.5)


def test_perpendicular_part_of_a_constructed_vector():
    # b = (A + C cos nt) ẑ + B (cos nt, sin nt, 0) ... over whole revolutions the average is A ẑ,
    # the part perpendicular to it is exactly B, the whole deviation peaks at sqrt(B² + C²).
    rev = 5500.0
    n = 2 * math.pi / rev
    A, B, C = 3e-6, 0.1e-6, 0.4e-6
    t = mixed_grid(rev * 4.5, rev, fine=1.0, coarse=10.0)
    b = np.column_stack([B * np.cos(n * t), B * np.sin(n * t), A + C * np.cos(n * t)])
    means, edges = m.orbit_average(t, b, rev, rev)
    assert len(means) == 3  # [rev, 4 rev]: three whole revolutions, the last half excluded
    np.testing.assert_allclose(means, np.tile([0, 0, A], (3, 1)), atol=1e-12)
    s = m.perpendicular_stats(t, b, rev, rev)
    assert s["perp_max_m_s2"] == pytest.approx(B, rel=1e-9)
    assert s["dev_max_m_s2"] == pytest.approx(math.hypot(B, C), rel=1e-6)
    assert s["frac_perp_le_limit"] == 1.0       # B = 0.1 µg < 0.2 µg
    assert s["bbar_norm_m_s2"] == pytest.approx(A, rel=1e-9)
    # a perpendicular part of 0.3 µg fails the ISS limit all the time
    b[:, :2] *= 3 * m.MICRO_G_M_S2 / B / 10
    assert m.perpendicular_stats(t, b, rev, rev)["frac_perp_le_limit"] == 0.0
    # less than a whole revolution: NaN, not a number made up from a partial orbit
    short = m.perpendicular_stats(t[t < 1.5 * rev], b[t < 1.5 * rev], rev, rev)
    assert math.isnan(short["perp_max_m_s2"]) and short["n_revolutions"] == 0


def test_perpendicular_part_follows_each_revolutions_own_average():
    # 1 µg along x in the first revolution, along y in the next two: against each revolution's
    # own average b⊥ is zero except at the switching instant; against one average over the three
    # revolutions it would be >= 0.44 µg all the time (beyond the 0.2 µg limit).
    rev = 100.0
    t = np.linspace(0, 300, 3001)
    b = m.MICRO_G_M_S2 * np.where((t <= 100)[:, None], [1.0, 0, 0], [0, 1.0, 0])
    s = m.perpendicular_stats(t, b, 0.0, rev)
    assert s["n_revolutions"] == 3
    assert s["frac_perp_le_limit"] > 0.999
    bbar = b.mean(axis=0) / np.linalg.norm(b.mean(axis=0))
    assert np.linalg.norm(np.cross(b, bbar), axis=1).min() > 0.2 * m.MICRO_G_M_S2


def test_compartment_grid_is_inside_the_hull_and_fills_it():
    R, L, zc, h = 1.05, 7.3, 0.3, 0.1
    pts = m.compartment_grid(R, L, zc, h)
    assert np.all(np.hypot(pts[:, 1], pts[:, 2]) <= R)
    assert np.all(np.abs(pts[:, 0] - zc) <= L / 2)
    # the cells' volume approaches the cylinder's
    assert len(pts) * h**3 == pytest.approx(math.pi * R**2 * L, rel=0.03)


def test_compartment_stats_ball_and_quietest_point():
    # b(d) = k d + c, constant in time: |b| <= thr inside the ball |d + c/k| <= thr/k.
    R, L, zc, h = 1.0, 6.0, 0.5, 0.05
    k = 1e-6                       # 1/s²
    c = np.array([-0.2e-6, 0.1e-6, 0.0])
    thr = 0.8e-6                   # ball radius 0.8 m, centre (0.2, -0.1, 0): inside the cylinder
    N = 5
    G = np.tile(k * np.eye(3), (N, 1, 1))
    bd = np.tile(c, (N, 1))
    pts = m.compartment_grid(R, L, zc, h)
    out, mx = m.compartment_stats(pts, G, bd, thresholds={"t": thr})
    ball = 4 / 3 * math.pi * 0.8**3
    assert out["vol_frac_le_t"] == pytest.approx(ball / (math.pi * R**2 * L), rel=0.02)
    np.testing.assert_allclose([out["quietest_x1_m"], out["quietest_x2_m"], out["quietest_x3_m"]],
                               [0.2, -0.1, 0.0], atol=h)
    assert out["quietest_b_max_m_s2"] <= k * h


def test_wheel_accumulation_rate_and_capacity():
    day = 86400.0
    t = np.linspace(0, 2 * day, 20001)
    n = 2 * math.pi / 5500.0
    s = np.array([30.0, -40.0, 0.0])            # 50 N·m·s/day
    H = np.outer(t / day, s) + 20.0 * np.column_stack([np.sin(n * t), np.cos(n * t), np.sin(2 * n * t)])
    w = m.wheel_stats(t, H, capacity_Nms=500.0)
    # the periodic part (20 N·m·s, 31.4 periods) biases a 2-day fit by a few 0.1 %
    assert w["H_rate_Nms_per_day"] == pytest.approx(50.0, rel=5e-3)
    assert w["H_days_to_capacity"] == pytest.approx(10.0, rel=1e-2)
    assert w["H_max_Nms"] == pytest.approx(np.linalg.norm(H, axis=1).max())
    # capacity reached within the series: the first sample at or above it
    w2 = m.wheel_stats(t, H, capacity_Nms=60.0)
    first = t[np.argmax(np.linalg.norm(H, axis=1) >= 60.0)] / day
    assert w2["H_days_to_capacity"] == pytest.approx(first)
    # no secular part: the capacity is never reached
    w3 = m.wheel_stats(t, H - np.outer(t / day, s), capacity_Nms=500.0)
    assert w3["H_rate_Nms_per_day"] < 0.5


def test_cylindrical_shadow_fraction_on_constructed_orbits():
    # circular orbit of radius r, Sun at angle β to the orbit plane: the shadowed arc is
    # 2 acos(sqrt(r² - R²) / (r cos β)) (cylindrical shadow), none for |β| >= asin(R/r).
    R = m.EARTH_RADIUS_M
    r = R + 370e3
    u = np.linspace(0, 2 * np.pi, 200001)
    t = u.copy()
    for beta_deg in (0.0, 30.0, 60.0, 75.0):
        beta = math.radians(beta_deg)
        pos = r * np.column_stack([np.cos(u), np.sin(u), np.zeros_like(u)])
        s = np.tile([math.cos(beta), 0.0, math.sin(beta)], (len(u), 1))
        sh = m.in_shadow_cylindrical(pos, s)
        x = math.sqrt(r**2 - R**2) / (r * math.cos(beta))
        expected = math.acos(x) / math.pi if x < 1 else 0.0
        arr = m.solar_array_stats(t, s, sh)
        assert arr["shadow_frac"] == pytest.approx(expected, abs=2e-5)
    assert math.degrees(math.asin(R / r)) < 75.0  # so the 75° case is the always-lit one


def test_solar_array_cosine():
    # array normal Ox2; the Sun turning about Ox3 at a uniform rate: mean of cos⁺ over a turn is 1/π
    t = np.linspace(0, 1, 100001)
    a = 2 * np.pi * t
    s_B = np.column_stack([np.sin(a), np.cos(a), np.zeros_like(a)])
    out = m.solar_array_stats(t, s_B, np.zeros(len(t), bool))
    assert out["array_cos_mean"] == pytest.approx(1 / math.pi, abs=1e-6)
    assert out["array_power_frac"] == pytest.approx(1 / math.pi, abs=1e-6)
    half = t > 0.5  # shadow in the second half, where cos⁺ is already 0 except near the ends
    out2 = m.solar_array_stats(t, s_B, half)
    assert out2["shadow_frac"] == pytest.approx(0.5, abs=1e-4)
    assert out2["array_power_frac"] == pytest.approx(1 / (2 * math.pi), abs=1e-3)
    # Sun-pointing (solar mode): s_B = Ox2, full power
    assert m.solar_array_stats(t, np.tile([0, 1.0, 0], (len(t), 1)), half)["array_cos_mean"] == 1.0


def test_merit_imports_no_top_layer_library():
    code = ("import sys, workbench.study.merit\n"
            "print(sorted(x for x in ('rerun', 'pandas', 'matplotlib') if x in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.fixture(scope="module")
def run_II_two_revs():
    from workbench import Params, simulate
    from workbench import ORBIT_II
    from workbench.dynamics.trajectory import load_egm96
    from workbench.dynamics import frames
    mu = load_egm96(2).mu_m3_s2
    v = frames.absolute_velocity_G(np.array(ORBIT_II.r_G_m), np.array(ORBIT_II.v_G_m_s))
    a = 1 / (2 / np.linalg.norm(ORBIT_II.r_G_m) - v @ v / mu)
    rev = 2 * math.pi * math.sqrt(a**3 / mu)
    return simulate(Params(orbit="II", mode="solar", duration_s=2 * rev, step_after_s=5.0))


def test_run_merit_on_a_real_run_against_independent_geometry(run_II_two_revs):
    r = run_II_two_revs
    out = m.run_merit(r)
    steady = r.df[r.df.index >= r.rev_s]
    # |b| at P: the sample maximum of the run's own column over the steady part
    assert out["pt0_b_max_m_s2"] == pytest.approx(steady["b_norm_m_s2"].max(), rel=1e-12)
    assert out["pt0_b_median_m_s2"] <= out["pt0_b_p95_m_s2"] <= out["pt0_b_max_m_s2"]
    # solar orientation: Ox2 on the Sun (paper (11)), full geometric power
    assert out["array_cos_mean"] > 0.9999
    # one whole steady revolution: the cylindrical shadow fraction of a circular orbit of the mean
    # radius at the run's φ (orbit II: −4.73°), 2·acos(√(r²−R²)/(r cos φ)) / 2π
    rg, _ = r.orbit.state(steady.index.to_numpy())
    rad = np.linalg.norm(rg, axis=1).mean()
    phi = math.radians(steady["phi_deg"].mean())
    expected = math.acos(math.sqrt(rad**2 - m.EARTH_RADIUS_M**2) / (rad * math.cos(phi))) / math.pi
    assert out["shadow_frac"] == pytest.approx(expected, abs=3e-3)
    assert out["array_power_frac"] == pytest.approx(1 - out["shadow_frac"], abs=1e-4)
    # the quietest cell beats P and the volume fractions are fractions
    assert out["quietest_b_max_m_s2"] < out["pt0_b_max_m_s2"]
    assert 0 <= out["vol_frac_le_1ug"] <= out["vol_frac_le_1e-5"] <= 1
    assert out["pt0_n_revolutions"] == 1.0
    assert out["pt0_perp_max_m_s2"] <= out["pt0_dev_max_m_s2"] + 1e-15
    assert all(isinstance(v, float) for v in out.values())


# --- issue 18.1: the ISS quasi-steady requirement, both criteria (SSP 41000) -----------------

def test_iss_compartment_verdict_on_a_constructed_field():
    # b(d) = k d + A ẑ + B (cos nt, sin nt, 0): at each cell the orbital average is m(d) = k d + A ẑ,
    # the part perpendicular to it peaks at exactly B (the rotating term turns through the
    # direction perpendicular to m in the x1x2 plane), and max|b| = sqrt(|m|² + B² + 2 B |m_xy|).
    # With B = 0.1 µg every cell meets the perpendicular criterion; with 0.3 µg none does.
    rev = 500.0
    n = 2 * math.pi / rev
    t = np.linspace(0.0, 3 * rev, 3 * 2000 + 1)
    k, A = 4e-6, 0.3e-6
    pts = m.compartment_grid(1.0, 6.0, 0.5, 0.2)
    for B, perp_ok in ((0.1 * m.MICRO_G_M_S2, True), (0.3 * m.MICRO_G_M_S2, False)):
        G = np.tile(k * np.eye(3), (len(t), 1, 1))
        bd = np.column_stack([B * np.cos(n * t), B * np.sin(n * t), np.full_like(t, A)])
        perp = m.compartment_perp_max(pts, t, G, bd, 0.0, rev)
        np.testing.assert_allclose(perp, B, rtol=1e-5)
        out, mx = m.compartment_stats(pts, G, bd, perp_max=perp)
        mm = k * pts + [0, 0, A]
        bmax = np.sqrt((mm**2).sum(1) + B**2 + 2 * B * np.hypot(mm[:, 0], mm[:, 1]))
        np.testing.assert_allclose(mx, bmax, rtol=1e-5)
        inside = np.mean(bmax <= m.MICRO_G_M_S2 * (1 - 1e-4))
        assert out["vol_frac_le_1ug"] == pytest.approx(inside, abs=2e-3)
        assert out["vol_frac_perp_le_limit"] == (1.0 if perp_ok else 0.0)
        assert out["vol_frac_iss"] == pytest.approx(inside if perp_ok else 0.0, abs=2e-3)
        assert 0.05 < inside < 0.95   # the magnitude criterion splits the volume


def test_iss_point_verdict_and_axis_stats():
    assert m.iss_verdict(0.9 * m.MICRO_G_M_S2, 0.19 * m.MICRO_G_M_S2) == 1.0
    assert m.iss_verdict(0.9 * m.MICRO_G_M_S2, 0.21 * m.MICRO_G_M_S2) == 0.0   # perpendicular fails
    assert m.iss_verdict(1.01 * m.MICRO_G_M_S2, 0.1 * m.MICRO_G_M_S2) == 0.0   # magnitude fails
    assert m.iss_verdict(m.MICRO_G_M_S2, m.ISS_PERP_LIMIT_M_S2) == 1.0        # met at equality
    assert math.isnan(m.iss_verdict(0.5e-6, float("nan")))
    # per-axis min / max / time mean of b = (c + a sin nt, 0, -c) over whole periods
    t = mixed_grid(3000.0, 700.0, fine=0.1, coarse=0.5)
    n = 2 * math.pi / 100.0
    b = np.column_stack([2e-6 + 1e-6 * np.sin(n * t), np.zeros_like(t), np.full_like(t, -2e-6)])
    s = m.axis_stats(t, b)
    assert s["b1_min_m_s2"] == pytest.approx(1e-6, rel=1e-6)
    assert s["b1_max_m_s2"] == pytest.approx(3e-6, rel=1e-6)
    assert s["b1_mean_m_s2"] == pytest.approx(2e-6, rel=1e-6)
    assert s["b3_mean_m_s2"] == pytest.approx(-2e-6, rel=1e-12)


def test_iss_verdict_on_the_paper_runs(run_II_two_revs):
    # orbit II, solar: |b| at P stays below 1 µg (0.84 µg) but b turns with the body against the
    # orbit: the part perpendicular to the orbital average reaches ~7.5 µm/s² (0.77 µg, > 0.2 µg).
    # So P fails the combined requirement and almost no cell passes it although ~89 % of the
    # volume meets the magnitude alone.
    out = m.run_merit(run_II_two_revs)
    assert out["pt0_b_max_m_s2"] <= m.MICRO_G_M_S2
    assert out["pt0_perp_max_m_s2"] > 3 * m.ISS_PERP_LIMIT_M_S2
    assert out["pt0_iss_compliant"] == 0.0
    assert out["vol_frac_le_1ug"] > 0.8
    assert out["vol_frac_iss"] <= min(out["vol_frac_le_1ug"], out["vol_frac_perp_le_limit"])
    assert out["vol_frac_iss"] < 0.01
    # the grid's perpendicular part at P's own position equals the point statistic
    steady = run_II_two_revs
    t = np.asarray(steady.t_s)
    lo = int(np.searchsorted(t, steady.rev_s)) - 1
    p = m.compartment_perp_max(np.atleast_2d(steady.params.points_B_m[0]), t[lo:], steady.G[lo:],
                               steady.b_drag[lo:], steady.rev_s, steady.rev_s)
    assert p[0] == pytest.approx(out["pt0_perp_max_m_s2"], rel=1e-9)
    # per-axis statistics bracket the orbit-average vector
    for i in (1, 2, 3):
        assert out[f"pt0_b{i}_min_m_s2"] <= out[f"pt0_b{i}_mean_m_s2"] <= out[f"pt0_b{i}_max_m_s2"]


def test_inertial_H_of_the_unloadings_is_momentum_H_tod():
    """merit's own rotation of H to true-of-date axes (``_H_inertial``) against momentum.H_tod."""
    from workbench import Params, simulate
    from workbench.study import merit as study_merit, momentum
    for mode in ("solar", "orbital"):
        run = simulate(Params(orbit="II", mode=mode, duration_s=7000.0))
        H = momentum.H_tod(run)        # GAST interpolated hourly: < 1e-9 rad of the direction
        np.testing.assert_allclose(study_merit._H_inertial(run), H, rtol=0,
                                   atol=1e-9 * np.linalg.norm(H, axis=1).max())

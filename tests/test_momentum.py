"""The wheels' physics (docs/model.md §14): the averaged torques against their closed form, the
secular model of H along φ(t) against long runs, one accumulation rate everywhere."""
import math

import numpy as np
import pytest

from workbench import preset, simulate
from workbench.study import merit, momentum as mm
from workbench.study import momentum_law as law
from workbench.study import wheel_budget as wb
from workbench.study.simulate import MU_NOMINAL_M3_S2

from fd_jacobian import worst_row_error

DAY = 86400.0


@pytest.mark.parametrize("orbit", ["I", "II"])
def test_revolution_mean_gravity_gradient_matches_closed_form(orbit):
    """(Gψ), derived from ⟨r̂ r̂ᵀ⟩ = (1 − n nᵀ)/2 on a circular orbit, against the quadrature of
    the kernel's own torque along a propagated revolution (J2–J16 orbit, real eccentricity) on
    the solar attitude turned by ψ: agree to 5 % of the largest component + 3e-5 N·m (2.6 N·m·s/day;
    the quadrature also holds what (Gψ) leaves out: e ≈ 1e-3, the J2 short-period terms, the
    plane's 0.35° regression within the revolution: 5.5e-5 N·m about s at ψ = 0 on orbit I, 2.5e-5
    on orbit II)."""
    pr = preset(orbit, "solar", aero=False)
    st = pr.initial_state
    for psi_deg in (0.0, 20.0, 45.0, -60.0, 90.0):
        psi = math.radians(psi_deg)
        rv = mm.revolution_torques(pr, st, psi)
        ref = rv["ref_TOD"]
        quad = ref.T @ rv["M_g"]
        cf = law.solar_mean_gg_reference(rv["phi_rad"], psi, rv["r_m"], pr.satellite.inertia, MU_NOMINAL_M3_S2)
        assert np.max(np.abs(quad - cf)) <= 0.05 * np.max(np.abs(cf)) + 3e-5, (psi_deg, quad, cf)
        assert np.all(np.abs(rv["M_a"]) == 0.0)
    # the e1⁰ part keeps the sign of sin 2φ and is least at ψ = 0 (the paper's attitude)
    S = math.sin(2 * rv["phi_rad"])
    e1 = [law.solar_mean_gg_reference(rv["phi_rad"], math.radians(a), rv["r_m"], pr.satellite.inertia,
                                     MU_NOMINAL_M3_S2)[0] for a in np.linspace(-90, 90, 37)]
    assert np.all(np.sign(e1) == np.sign(S)) and np.argmin(np.abs(e1)) == 18


def test_closed_form_in_body_axes():
    """⟨M_g⟩ = −(3/2)(μ/r³) n × I n against a direct average of (3μ/r³) r̂ × I r̂ over a circle."""
    rng = np.random.default_rng(1)
    I = np.array([4500.0, 32000.0, 30000.0])
    for _ in range(5):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        a = np.cross(n, rng.normal(size=3))
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        u = np.linspace(0, 2 * np.pi, 721)[:-1]
        r = np.cos(u)[:, None] * a + np.sin(u)[:, None] * b
        direct = (3 * MU_NOMINAL_M3_S2 / 6.75e6**3 * np.cross(r, r * I)).mean(axis=0)
        cf = law.gravity_gradient_mean_closed_form(n, 6.75e6, I, MU_NOMINAL_M3_S2)
        np.testing.assert_allclose(direct, cf, atol=1e-12 * np.abs(cf).max() + 1e-18)


def _compare_with_long_run(orbit, mode, epoch=None, days=15.0):
    if epoch is not None:
        from workbench.study import orbit_family
        orbit = orbit_family.family_state(epoch)
    run = simulate(preset(orbit, mode, duration_s=days * DAY))
    model = mm.secular_from_run(run, horizon_s=days * DAY)
    Hn = run.df["H_norm_Nms"].to_numpy()
    hit = np.nonzero(Hn >= 1000.0)[0]
    if len(hit):
        d_run = run.t_s[hit[0]] / DAY
        return "days", d_run, model.days_to(1000.0)
    return "H_end", Hn[-1], float(np.interp(run.t_s[-1], model.t_s, model.H_norm))


def test_secular_model_against_a_long_run_orbit_I_solar():
    """The 2-day line says 7.1 days; a 15-day run reaches 1000 N·m·s at 6.40 days."""
    kind, ref, model = _compare_with_long_run("I", "solar")
    assert kind == "days" and ref == pytest.approx(6.40, abs=0.02)
    assert model == pytest.approx(ref, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["solar", "orbital"])
@pytest.mark.parametrize("orbit,epoch", [("I", None), ("II", None), ("I", "2004-05-01T00:00:00Z"),
                                         ("I", "2004-08-20T00:00:00Z"), ("I", "2004-11-10T00:00:00Z")])
def test_secular_model_against_long_runs(orbit, epoch, mode):
    """Five epochs × both modes, 15-day runs: days to 1000 N·m·s (or |H| at 15 days where the run
    does not get there) from the secular model within 5 % of the run's."""
    kind, ref, model = _compare_with_long_run(orbit, mode, epoch)
    assert model == pytest.approx(ref, rel=0.05), (kind, ref, model)


def test_days_to_capacity_model_in_merit():
    """run_merit's days to capacity on a paper-length run come from the secular model: orbit II
    solar, whose 2-day line says 24 days, reaches 1000 N·m·s at 9.94 days in a long run."""
    run = simulate(preset("II", "solar"))
    m = merit.run_merit(run, grid=False)
    assert m["H_days_to_capacity_line"] > 15.0
    assert m["H_days_to_capacity"] == pytest.approx(9.94, rel=0.05)


def test_one_accumulation_rate():
    """The claims' rate is merit's fitted slope of the components over the steady part (not
    |H(end)|/days), and equals the slope of a constructed H = s t + periodic terms."""
    from workbench import claims
    run = simulate(preset("I", "solar"))
    st = run.steady()
    H = st[["H1_Nms", "H2_Nms", "H3_Nms"]].to_numpy()
    rate = merit.H_rate_Nms_per_day(st.index.to_numpy(), H)[0]
    assert claims.metrics(run, reference=run)["H_rate_Nms_per_day"] == rate
    assert merit.run_merit(run, grid=False, days_model=False)["H_rate_Nms_per_day"] == pytest.approx(rate, rel=1e-12)
    t = np.linspace(0, 5 * DAY, 5001)
    s = np.array([30.0, -40.0, 0.0])
    Hc = t[:, None] / DAY * s + 20 * np.sin(2 * np.pi * t / 5520.0)[:, None]
    assert merit.H_rate_Nms_per_day(t, Hc)[0] == pytest.approx(50.0, rel=2e-3)


# ---------------------------------------------------------------------------------------
# The turned laws in the kernel (docs/model.md §14.3–14.4)
# ---------------------------------------------------------------------------------------

def _turned_p(run, angle, rate=0.0, t0=0.0):
    from workbench.study.simulate import _kernel_params
    from workbench.numerics.kernel_types import replaced
    return replaced(_kernel_params(run.params, run.orbit, run.omega0_rad_s), momentum_on=1.0, cmd_rad=angle,
                    cmd_rate_rad_s=rate, cmd_t0_s=t0)


def test_turned_solar_law_at_zero_is_law_8():
    from workbench.dynamics import control
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.normal(size=8)
        m0 = control.solar_control_nb(*a, 0.2, 4500 / 30000, 2000 / 4500, 1.0)
        m1 = control.solar_control_turned_nb(*a, 0.2, 4500 / 30000, 2000 / 4500, 1.0, 0.0)
        np.testing.assert_allclose(m1, m0, rtol=1e-15, atol=1e-18)


@pytest.mark.parametrize("orbit,mode", [("II", "solar"), ("I", "orbital")])
def test_turned_law_jacobian_matches_central_differences(orbit, mode):
    """attitude_stiff's analytic Jacobian of the right-hand side with the turned target (an angle
    and a rate), against central differences of attitude_rhs_nb."""
    run = simulate(preset(orbit, mode, duration_s=2000.0, step_first_rev_s=10.0))
    p = _turned_p(run, 0.35, 2e-5, 100.0)
    worst = worst_row_error(run, p)
    assert worst < 1e-7


@pytest.mark.parametrize("mode", ["solar", "orbital"])
def test_turned_law_rests_at_the_turned_attitude(mode):
    """The kernel's turned law has its rest position where momentum_law.turned puts the body: with
    ω at the target's rate, the control torque's restoring part vanishes there (to the torques it
    must balance) and pushes back from a small offset."""
    from workbench.dynamics import attitude as att, frames
    from workbench.environment.sun import sun_unit_G
    run = simulate(preset("I", mode, duration_s=600.0, step_first_rev_s=10.0))
    ang = 0.3 if mode == "solar" else 0.02
    from workbench.numerics.kernel_types import replaced
    p = replaced(_turned_p(run, ang), gravity_on=0.0, aero_on=0.0)
    t = 300.0
    r, v = run.orbit.state(np.array([t]))
    s = sun_unit_G(run.params.initial_state.epoch_utc, np.array([t]))
    signs = run.params.orbital_signs
    B = law.turned(frames.nominal_dcm_GB(mode, r, v, s, signs), ang, mode)[0]
    w = att.new_work()
    om = np.zeros(3) if mode == "solar" else np.array([0.0, signs[1] * run.omega0_rad_s, 0.0])
    y = np.r_[B[0], B[1], om, np.zeros(3)]
    att.attitude_terms_nb(t, y, p, run.orbit.dense.rows, run.orbit.gost_table[None, :], w)
    m = w[0]["M_c_Nm"] / 4500.0
    # at the turned rest: no restoring torque (orbital: the frame's J2 rate differs from ω0 by ~1e-9 rad/s here)
    assert np.max(np.abs(m)) < 1e-9
    p0 = _turned_p(run, 0.0)
    att.attitude_terms_nb(t, y, p0, run.orbit.dense.rows, run.orbit.gost_table[None, :], w)
    assert np.max(np.abs(w[0]["M_c_Nm"] / 4500.0)) > 1e3 * max(np.max(np.abs(m)), 1e-12)


# ---------------------------------------------------------------------------------------
# The momentum laws against their derivation, by the independent quadrature of the torques
# ---------------------------------------------------------------------------------------

def _first_rev(orbit, mode, **kw):
    from workbench.study.simulate import _kernel_params
    run = simulate(preset(orbit, mode, duration_s=7000.0, step_first_rev_s=10.0, **kw))
    return run, _kernel_params(run.params, run.orbit, run.omega0_rad_s)


def test_tea_bias_zeroes_the_mean_pitch_torque():
    """The TEA pitch θ_s: the quadrature's mean torque about Ox2 there is < 1 % of the nominal
    attitude's, and θ_s is the closed-form estimate M_2(0)/κ to 5 %."""
    run, p = _first_rev("II", "orbital")
    theta_c, theta_s, rv = law.tea_bias(run.params, run.orbit, p, 0.0)
    rv0 = law.revolution_mean(run.params, run.orbit, p, 0.0, 0.0)
    kappa = law.pitch_stiffness_gg_Nm_rad(rv0["r_m"], run.params.satellite.inertia, MU_NOMINAL_M3_S2)
    assert abs(rv["M_B"][1]) < 0.01 * abs(rv0["M_B"][1])
    assert theta_s == pytest.approx(rv0["M_B"][1] / kappa, rel=0.05)
    assert math.degrees(abs(theta_s)) == pytest.approx(1.2, abs=0.2)
    assert abs(theta_c - theta_s) < math.radians(0.1)


@pytest.mark.parametrize("H2", [-200.0, 200.0])
def test_orbital_feedback_torque_opposes_H(H2):
    """The pitch bias the PI law commands for H·x2 = H2 makes the mean torque about Ox2, at the
    attitude the loop holds (quadrature), oppose H2 at the derived rate κ′ k_p |H2| (to 10 %)."""
    run, p = _first_rev("II", "orbital")
    theta_c0, theta_s, rv = law.tea_bias(run.params, run.orbit, p, 0.0)
    kp, ki = law.orbital_gains(run.params, rv["r_m"], MU_NOMINAL_M3_S2)
    M = law.orbital_held_mean(run.params, run.orbit, p, 0.0, theta_c0 + kp * H2)["M_B"][1]
    M_tea = law.orbital_held_mean(run.params, run.orbit, p, 0.0, theta_c0)["M_B"][1]
    assert np.sign(M - M_tea) == -np.sign(H2) and np.sign(M) == -np.sign(H2)
    tau = law.tau_s(run.params)
    assert abs(M - M_tea) == pytest.approx(2.0 * abs(H2) / tau, rel=0.10)   # κ′ k_p = 2/τ


@pytest.mark.parametrize("orbit,sign", [("I", 1.0), ("I", -1.0), ("II", 1.0)])
def test_solar_turn_torque_opposes_the_controllable_part(orbit, sign):
    """For H along the controllable direction u = 2cos²φ s − sin2φ e3⁰, the law's ψ changes the
    quadrature's mean torque by ΔM with ΔM·H < 0, at the derived −(H·u)/τ to 15 % (first order
    in ψ), and leaves the e1⁰ part's sign alone."""
    run, p = _first_rev(orbit, "solar")
    rv0 = law.revolution_mean(run.params, run.orbit, p, 0.0, 0.0)
    phi = rv0["phi_rad"]
    u = np.array([0.0, 2 * math.cos(phi) ** 2, -math.sin(2 * phi)])
    u_hat = u / np.linalg.norm(u)
    H_ref = sign * 300.0 * u_hat                      # reference axes = body axes at ψ = 0
    tau = law.tau_s(run.params)
    psi = law.solar_turn_law(H_ref, 0.0, phi, rv0["r_m"], run.params.satellite.inertia, MU_NOMINAL_M3_S2,
                             tau, math.radians(30))
    assert np.sign(psi) == sign and 0 < abs(psi) < math.radians(30)
    rv = law.revolution_mean(run.params, run.orbit, p, 0.0, psi)
    ref = rv0["ref_TOD"]
    dM = ref.T @ (rv["M_g"] + rv["M_a"] - rv0["M_g"] - rv0["M_a"])
    assert dM @ H_ref < 0
    assert dM @ u_hat == pytest.approx(-(H_ref @ u_hat) / tau, rel=0.15)
    assert np.sign(ref.T @ rv["M_g"])[0] == np.sign(math.sin(2 * phi))


@pytest.mark.parametrize("mode", ["solar", "orbital"])
def test_managed_run_keeps_b_quasi_static(mode):
    """Three days with "limit": the commanded angle moves (a ramp within the derived rate bounds),
    and the rotational part of b at P grows by less than the budget (1 % of 1 µg) plus 1 %."""
    kw = dict(duration_s=3 * DAY)
    orbit = "I" if mode == "solar" else "II"
    lim = simulate(preset(orbit, mode, momentum="limit", **kw))
    none = simulate(preset(orbit, mode, **kw))
    steady = lim.t_s >= lim.rev_s
    rot_l = np.linalg.norm(wb.rotational_b(lim, lim.params.points_B_m[0])[steady], axis=1).max()
    rot_n = np.linalg.norm(wb.rotational_b(none, none.params.points_B_m[0])[steady], axis=1).max()
    assert rot_l <= rot_n * 1.01 + law.B_ROT_BUDGET_M_S2
    a = np.radians(lim.df["momentum_angle_deg"].to_numpy())
    rate = np.diff(a) / np.diff(lim.t_s)
    rmax, drmax = law.rate_bounds(lim.params, lim.params.points_B_m[0])
    assert np.abs(a).max() > 1e-3 and np.abs(rate).max() <= rmax * (1 + 1e-9)
    assert np.abs(np.diff(lim.momentum_log["rate_rad_s"])).max() <= drmax * (1 + 1e-9)
    if mode == "orbital":   # the TEA holds H: far below the unmanaged run after 3 days
        assert lim.df["H_norm_Nms"].iloc[-1] < 0.1 * none.df["H_norm_Nms"].iloc[-1]


@pytest.mark.slow
def test_managed_orbital_30_days_bounded():
    """30 days of orbit II, orbital, with the TEA: no secular growth (the fitted slope over days
    20–30 ≤ 5 % of the unmanaged run's) and max|H| well under the capacity."""
    kw = dict(duration_s=30 * DAY)
    lim = wb.comparison_row(simulate(preset("II", "orbital", momentum="limit", **kw)), grid=False)
    none = wb.comparison_row(simulate(preset("II", "orbital", **kw)), grid=False)
    assert lim["H_rate_last_Nms_per_day"] <= 0.05 * none["H_rate_last_Nms_per_day"]
    assert lim["H_max_Nms"] < 0.2 * lim_capacity() and lim["unloadings"] == 0   # 144 N·m·s measured (docs §14.6)
    assert none["unloadings"] >= 4


def lim_capacity():
    return preset("I", "solar").capacity_Nms


def test_unloadings_count():
    """H = s t with |s| = 100 N·m·s/day: 30 days need 3 unloadings of 1000 N·m·s (at 10, 20, 30 d)."""
    t = np.linspace(0, 30 * DAY, 30001)
    H = np.outer(t / DAY, [60.0, 80.0, 0.0])
    np.testing.assert_allclose(wb.unloadings(t, H, 1000.0) / DAY, [10.0, 20.0, 30.0], atol=1e-3)


def test_none_is_bit_identical_to_the_runs_before_management():
    """momentum="none" (the default): the output table of orbit I solar and orbit II orbital is bit
    for bit the one of commit 6cb1e33 (tests/data/momentum_none_fingerprint.json)."""
    import hashlib
    import json
    from pathlib import Path
    ref = json.loads((Path(__file__).parent / "data" / "momentum_none_fingerprint.json").read_text())
    for (orb, mode) in [("I", "solar"), ("II", "orbital")]:
        r = simulate(preset(orb, mode, duration_s=20000.0, momentum="none"))
        arr = np.ascontiguousarray(r.df.drop(columns=["utc"]).to_numpy())
        got = ref[f"{orb}-{mode}"]
        assert arr.shape[0] == got["rows"]
        assert hashlib.sha256(arr.tobytes()).hexdigest() == got["sha256"], (
            orb, mode, float(r.df.H_norm_Nms.iloc[-1]), got["H_end_Nms"])


@pytest.mark.parametrize("argv,option", [
    (["run", "--momentum", "maybe"], "--momentum"),
    (["run", "--capacity", "0"], "--capacity"),
    (["run", "--capacity", "nan"], "--capacity"),
    (["run", "--capacity=-inf"], "--capacity"),
    (["run", "--momentum", "limit", "--momentum-tau", "600"], "--momentum-tau"),
    (["run", "--momentum", "limit", "--momentum-tau", "1e9"], "--momentum-tau"),
    (["run", "--mode", "orbital", "--momentum", "limit", "--momentum-angle-max", "15"], "--momentum-angle-max"),
    (["run", "--momentum", "limit", "--momentum-angle-max", "0"], "--momentum-angle-max"),
    (["campaign", "--from", "2004-01-01", "--to", "2004-01-02", "--momentum", "off"], "--momentum"),
    (["campaign", "--from", "2004-01-01", "--to", "2004-01-02", "--capacity", "-1"], "--capacity"),
    (["momentum", "--capacity", "0"], "--capacity"),
    (["momentum", "--days", "100"], "--days"),
])
def test_bad_momentum_options_one_line_exit_2(argv, option, capsys, tmp_path):
    from workbench.cli import main
    if argv[0] in ("run", "momentum"):
        argv = argv + ["--out", str(tmp_path / ("x.rrd" if argv[0] == "run" else "m"))]
    try:
        code = main(argv)
    except SystemExit as exc:   # argparse's own errors (a choice it does not know)
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and option in err, err
    assert not list(tmp_path.iterdir())


def test_capacity_is_a_recorded_parameter():
    from workbench.output import recording
    from workbench.study import campaign
    r = simulate(preset("I", "orbital", duration_s=600.0, step_first_rev_s=10.0, capacity_Nms=800.0,
                        momentum="limit"))
    assert "800" in recording.parameters_document(r) and "limit" in recording.parameters_document(r)
    rows = campaign.campaign_params(["2004-02-15T00:00:00Z"], modes=("solar",), momentum="limit", capacity_Nms=700.0)
    assert rows[0].momentum == "limit" and rows[0].capacity_Nms == 700.0
    assert campaign._describe(rows[0])["momentum"] == "limit"

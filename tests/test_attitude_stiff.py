"""Rodas5P for the attitude (workbench/dynamics/attitude_stiff.py): order on a linear problem with an exact
solution, its Jacobian against finite differences, accuracy against DOP853 at rtol 1e-11, and the
integrals of motion."""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from workbench.dynamics import attitude_stiff as st
from workbench.study import simulate as sim
from workbench import theory
from workbench.study.simulate import _kernel_params, preset, simulate

from fd_jacobian import worst_row_error

DAY = 86400.0
HOURS_AFTER_REV = 3 * 3600.0
B_COLS = ["b1_m_s2", "b2_m_s2", "b3_m_s2"]
ANGLE_COLS = ["gamma_deg", "delta_deg", "delta_prime_deg", "beta_deg", "theta_deg"]


# ---------------------------------------------------------------------------------------
# The method on y' = A y + g_c cos(w t) + g_s sin(w t): exact solution by a matrix exponential
# ---------------------------------------------------------------------------------------

def _linear_problem(xi=0.2, w=0.05):
    """A closed-loop-like system: a damped pair −ξ(1 ± i), a slow rotation and a slow decay,
    forced at w (the explicit time dependence exercises the ∂f/∂t term)."""
    A = np.zeros((4, 4))
    A[0:2, 0:2] = [[0.0, 1.0], [-2 * xi**2, -2 * xi]]
    A[2:4, 2:4] = [[-1e-3, 0.02], [-0.02, -1e-3]]
    A[0, 2] = 0.3
    G = np.array([[0.1, 0.0], [0.0, 0.2], [0.05, -0.02], [0.0, 0.03]])
    return A, G, w


def _exact(A, G, w, y0, t):
    """y(t) from the augmented autonomous system z = (y, cos wt, sin wt)."""
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4:] = A, G
    M[4, 5], M[5, 4] = -w, w
    return np.array([(expm(M * tk) @ np.r_[y0, 1.0, 0.0])[:4] for tk in np.atleast_1d(t)])


def _solve_linear(h, T, t_out, A, G, w, y0):
    return st.solve(y0, t_out, st.linear_params(w), (A, G), t_end=T, fixed_step=h)


def test_order_five_and_dense_order_four_on_a_linear_problem():
    A, G, w = _linear_problem()
    y0 = np.array([1.0, -0.5, 0.3, 0.2])
    T = 40.0
    t_mid = np.linspace(0.0, T, 41)[1:-1] + 0.37           # between the step points
    y_end, y_mid = _exact(A, G, w, y0, T)[0], _exact(A, G, w, y0, t_mid)
    e_end, e_mid = [], []
    ns = (16, 32, 64, 128)
    for n in ns:
        status, t_r, y, n_out, dense, _ = _solve_linear(T / n, T, np.array([T]), A, G, w, y0)
        assert status == st.STATUS_OK and t_r == T and dense.rows.shape[0] == n
        e_end.append(np.max(np.abs(y[0] - y_end)))
        e_mid.append(np.max(np.abs(dense(t_mid) - y_mid)))
    p_end = np.log2(np.array(e_end[:-1]) / np.array(e_end[1:]))
    p_mid = np.log2(np.array(e_mid[:-1]) / np.array(e_mid[1:]))
    print("end errors", e_end, "orders", p_end, "\ndense errors", e_mid, "orders", p_mid)
    assert np.all(p_end[1:] > 4.7)          # order 5 (Steinebach 2023)
    assert np.all(p_mid[1:] > 3.7)          # continuous extension of order 4


def test_l_stable_on_a_stiff_mode():
    # y' = λ (y − cos t) − sin t, y = cos t exactly; h|λ| = 1e4: the transient is gone in one
    # step and the error is that of the smooth solution (no explicit method survives h|λ| > 6)
    lam = -1e3
    A = np.array([[lam]])
    G = np.array([[-lam, -1.0]])
    T = 3.0
    status, _, y, _, dense, _ = _solve_linear(0.1 * T / 3, T, np.array([T]), A, G, 1.0,
                                              np.array([2.0]))
    assert status == st.STATUS_OK
    err = abs(y[0, 0] - math.cos(T))
    print(f"h|λ| = {0.1 * 1e3:.0f}: |y(T) − cos T| = {err:.1e}")
    assert err < 1e-6


def test_adaptive_run_meets_its_tolerance_on_the_linear_problem():
    A, G, w = _linear_problem()
    y0 = np.array([1.0, -0.5, 0.3, 0.2])
    t_out = np.linspace(0.0, 500.0, 51)
    status, _, y, n_out, dense, _ = st.solve(y0, t_out, st.linear_params(w), (A, G), rtol=1e-9,
                                             atol=1e-11)
    assert status == st.STATUS_OK and n_out == t_out.size
    err = np.max(np.abs(y - _exact(A, G, w, y0, t_out)))
    print(f"steps {dense.rows.shape[0]}, max error {err:.1e}")
    assert err < 1e-8
    assert np.array_equal(dense(t_out), y)          # y_out is the dense output at t_out


def test_bad_arguments_are_refused_before_any_work():
    y0 = np.zeros(1)
    args = (y0, np.array([1.0]), st.linear_params(0.0), (np.zeros((1, 1)), np.zeros((1, 2))))
    with pytest.raises(ValueError, match="jacobian"):
        st.solve(*args, jacobian="numeric")
    with pytest.raises(ValueError, match="rtol"):
        st.solve(*args, rtol=0.0)
    with pytest.raises(ValueError, match="atol"):
        st.solve(*args, atol=-1.0)
    with pytest.raises(ValueError, match="p="):    # a flat vector is no model's parameters
        st.solve(args[0], args[1], np.array([0.0]), args[3])


# ---------------------------------------------------------------------------------------
# The analytic Jacobian of the attitude right-hand side against central differences
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("orbit,mode,law", [("II", "solar", 1.0), ("I", "solar", 2.0),
                                            ("I", "orbital", 1.0)])
def test_attitude_jacobian_matches_central_differences(orbit, mode, law):
    run = simulate(preset(orbit, mode, duration_s=2000.0, printed_law_8=(law == 2.0),
                          step_first_rev_s=10.0))
    p = _kernel_params(run.params, run.orbit, run.omega0_rad_s)
    worst = worst_row_error(run, p)
    print(f"{orbit}-{mode}: max row-relative |J − J_fd| = {worst:.1e}")
    assert worst < 1e-7                    # central differences are good to ~1e-10 here


# ---------------------------------------------------------------------------------------
# The attitude runs against DOP853 at rtol 1e-11 (one revolution + 3 h)
# ---------------------------------------------------------------------------------------

CASES = [("I", "solar"), ("II", "solar"), ("I", "orbital"), ("II", "orbital")]


@pytest.fixture(scope="module")
def runs():
    out = {}
    for orbit, mode in CASES:
        prm = preset(orbit, mode)
        rev = simulate(prm.replace(duration_s=100.0)).rev_s
        prm = prm.replace(duration_s=rev + HOURS_AFTER_REV)
        out[orbit, mode] = (sim.simulate_dop853(prm.replace(rtol=1e-11)), sim.simulate_rodas5p(prm),
                            sim.simulate_rodas5p(prm, strict=True))
    return out


@pytest.mark.parametrize("strict", [False, True])
@pytest.mark.parametrize("orbit,mode", CASES)
def test_microacceleration_and_angles_match_the_tight_reference(runs, orbit, mode, strict):
    ref, run = runs[orbit, mode][0], runs[orbit, mode][1 + strict]
    assert np.array_equal(ref.t_s, run.t_s)
    steady = run.t_s >= run.rev_s
    db = np.max(np.linalg.norm(run.df[B_COLS].to_numpy() - ref.df[B_COLS].to_numpy(), axis=1)[steady])
    da = (run.df[ANGLE_COLS].to_numpy() - ref.df[ANGLE_COLS].to_numpy() + 180.0) % 360.0 - 180.0
    da = np.max(np.abs(da[steady]), axis=0)
    rows = run.dense.rows
    per_day = np.sum(rows[:, 0] >= run.rev_s) / ((run.t_s[-1] - run.rev_s) / DAY)
    bmax = np.max(np.linalg.norm(ref.df[B_COLS].to_numpy(), axis=1))
    print(f"{orbit}-{mode}{' strict' if strict else ''}: steps/day after the transient {per_day:.0f} (all {rows.shape[0]}), "
          f"max|Δb| = {db:.1e} m/s² (max|b| {bmax:.1e}), max angle errors {da} °")
    assert db <= 1e-9
    assert np.all(da <= 1e-5)
    B = run.dcm_GB
    assert np.max(np.abs(np.einsum("nki,nkj->nij", B, B) - np.eye(3))) < 1e-13   # kept orthonormal


def test_dense_output_matches_the_outputs_and_refuses_times_outside(runs):
    run = runs["II", "solar"][1]
    t = run.t_s[::97]
    y = run.dense(t)
    assert np.allclose(y[:, :6], run.dcm_GB[::97, :2, :].reshape(-1, 6), rtol=0, atol=1e-15)
    assert run.dense.step_times[0] == 0.0 and run.dense.t_max == run.t_s[-1]
    with pytest.raises(ValueError, match="outside"):
        run.dense(run.dense.t_max + 1.0)


# ---------------------------------------------------------------------------------------
# Integrals of motion (external torques off), as tests/test_attitude_dynamics.py for DOP853
# ---------------------------------------------------------------------------------------

# The integrator at rtol 1e-11, as the DOP853 tests: Params.rtol 1e-12 × RTOL_FACTOR.  Measured
# (orbit II, 1 day): control on, |ΔK|/|K| = 2.4e-13 (solar), 8.9e-11 (orbital); control off,
# |ΔT|/T = 1.0e-11, 5.8e-12 and |ΔK|/|K| = 1.4e-11, 2.4e-11.  At Params.rtol 1e-11 (integrator
# 1e-10) the orbital runs drift 9e-10 (control on) and the free body 1.4e-10–2.4e-10: there the
# error accumulates along motions no control damps (free body; orbital mode's 1/ξ = 200 s, where
# K ≈ 7.7 N m s is a small difference of |Iω| ≈ |H| ≈ 35 N m s), as the tolerance allows.
RTOL_INTEGRALS = 1e-12
assert RTOL_INTEGRALS * st.RTOL_FACTOR == 1e-11


@pytest.mark.parametrize("mode", ["solar", "orbital"])
def test_total_angular_momentum_conserved_with_control(mode):
    run = sim.simulate_rodas5p(preset("II", mode, duration_s=DAY, gravity_gradient=False, aero=False,
                                  rtol=RTOL_INTEGRALS, step_first_rev_s=60.0, step_after_s=60.0))
    K = theory.K_inertial(run)
    _, H = theory.omega_H(run)
    assert np.max(np.linalg.norm(H, axis=1)) > 1.0          # the gyro system really works
    drift = theory.max_relative_drift(K)
    print(f"{mode}: max |K(t) − K(0)|/|K| = {drift:.2e}, steps {run.dense.rows.shape[0]}")
    assert drift <= 1e-10


@pytest.mark.parametrize("mode", ["solar", "orbital"])
def test_free_rigid_body_keeps_energy_and_momentum(mode):
    run = sim.simulate_rodas5p(preset("II", mode, duration_s=DAY, gravity_gradient=False, aero=False,
                                  control=False, rtol=RTOL_INTEGRALS, step_first_rev_s=60.0,
                                  step_after_s=60.0))
    om, H = theory.omega_H(run)
    assert np.all(H == 0.0)
    assert np.max(np.linalg.norm(om - om[0], axis=1)) > 0.1 * np.linalg.norm(om[0])
    dT = np.max(np.abs(theory.kinetic_energy(run) / theory.kinetic_energy(run)[0] - 1))
    dK = theory.max_relative_drift(theory.K_inertial(run))
    print(f"{mode}: |ΔT|/T = {dT:.2e}, |ΔK|/|K| = {dK:.2e}")
    assert dT <= 1e-10 and dK <= 1e-10


def test_call_convention_matches_the_dop853_integrator():
    # simulate.simulate can call either solve() with the same arguments (module docstring)
    from workbench.dynamics import integrator
    for code in (integrator.STATUS_OK, integrator.STATUS_STEP_TOO_SMALL, integrator.STATUS_NONFINITE,
                 integrator.STATUS_MAX_STEPS):
        assert st.STATUS_TEXT[code] == integrator.STATUS_TEXT[code]

"""Attitude dynamics of ``simulate``: integrals, orthonormality, formula (1) against its
definition, the paper's linear transient theory, convergence, and input validation."""
import functools
import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

from workbench.dynamics import attitude as att
from workbench import theory
from workbench.study.simulate import PAPER_RUNS, OffBoardWarning, Params, Satellite, _kernel_params, preset, simulate
from workbench.study.theory import K_inertial, omega_H

DEG = math.pi / 180.0
DAY = 86400.0
R_IG = theory.dcm_IG          # Greenwich → inertial (docs/model.md §3)
_max_rel_drift = theory.max_relative_drift


# ---------------------------------------------------------------------------------------
# Integrals of motion
# ---------------------------------------------------------------------------------------

# Measured (orbit II, 1 day): with control on, |ΔK|/|K| = 4e-14 (solar) and 1.5e-10 (orbital)
# at the default rtol 1e-9; 1.4e-12 (orbital) at rtol 1e-11.  The gyro momentum H is held to
# 1e5·rtol N m s only (dynamics.attitude.attitude_atol), hence the tighter rtol here.
RTOL_INTEGRALS = 1e-11


@pytest.mark.parametrize("mode", ["solar", "orbital"])
def test_total_angular_momentum_conserved_with_control(mode):
    run = simulate(preset("II", mode, duration_s=DAY, gravity_gradient=False, aero=False,
                          rtol=RTOL_INTEGRALS, step_first_rev_s=60.0, step_after_s=60.0))
    K = K_inertial(run)
    # the gyro system really works: H changes by far more than the tolerance
    _, H = omega_H(run)
    assert np.max(np.linalg.norm(H, axis=1)) > 1.0          # N m s (|K| ≈ 7.7 N m s)
    drift = _max_rel_drift(K)
    print(f"{mode}: max |K(t) − K(0)|/|K| = {drift:.2e}")
    assert drift <= 1e-10


@pytest.mark.parametrize("mode", ["solar", "orbital"])
def test_free_rigid_body_keeps_energy_and_momentum(mode):
    # No torque at all: H stays 0 and the body is a free rigid body.  Measured at the default
    # rtol 1e-9: |ΔK|/|K| = 2.8e-9, |ΔT|/T = 5e-10; at rtol 1e-11: 2.5e-11 and 2.3e-12.
    run = simulate(preset("II", mode, duration_s=DAY, gravity_gradient=False, aero=False,
                          control=False, rtol=RTOL_INTEGRALS, step_first_rev_s=60.0,
                          step_after_s=60.0))
    om, H = omega_H(run)
    assert np.all(H == 0.0)
    T = theory.kinetic_energy(run)
    dT = np.max(np.abs(T / T[0] - 1))
    dK = _max_rel_drift(K_inertial(run))
    # and the body does move (not a trivially constant state)
    assert np.max(np.linalg.norm(om - om[0], axis=1)) > 0.1 * np.linalg.norm(om[0])
    print(f"{mode}: |ΔT|/T = {dT:.2e}, |ΔK|/|K| = {dK:.2e}")
    assert dT <= 1e-10 and dK <= 1e-10


@pytest.mark.parametrize("orbit,mode", [("I", "solar"), ("II", "orbital")])
def test_dcm_stays_orthonormal_over_the_paper_run(orbit, mode):
    run = simulate(preset(orbit, mode))            # one revolution + 2 days, default rtol
    assert run.t_s[-1] > 2 * DAY
    B = run.dcm_GB
    err = np.max(np.abs(np.einsum("nki,nkj->nij", B, B) - np.eye(3)))
    print(f"{orbit}-{mode}: max |BᵀB − I| = {err:.2e}")
    assert err <= 1e-9


# ---------------------------------------------------------------------------------------
# Formula (1) against the definition of b
# ---------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def _point_mass_run(orbit, mode):
    # n_max = 0: the field is −μ r/|r|³ exactly, the same μ as formula (1)'s gradient term.
    # rtol 1e-12: at the default 1e-9 the attitude's dense output is good to ~1e-11 in B, and
    # its second difference over 0.25–1 s resolves P's offset acceleration only to ~1e-10 m/s²
    # (4.5e-5 of |b| in solar mode); the formula itself is fine at 1e-9.
    return simulate(preset(orbit, mode, duration_s=3000.0, n_max=0, rtol=1e-12,
                           step_first_rev_s=1.0))


def _second_difference(f, t, h):
    """Richardson-extrapolated central second difference (error O(h⁴))."""
    d = lambda hh: (f(t + hh) - 2.0 * f(t) + f(t - hh)) / hh**2
    return (4.0 * d(h / 2) - d(h)) / 3.0


@pytest.mark.parametrize("orbit,mode", [("I", "solar"), ("II", "orbital")])
def test_microacceleration_is_gravity_minus_absolute_acceleration(orbit, mode):
    """b(P) = g(r_P) − r̈_P, r_P = R_IG(t) (r_G(t) + dcm_GB(t) d), along the simulated motion.

    Split r̈_P = r̈_O + d²/dt²[R_IG B d].  The offset part (≈ 3 m) is differenced numerically
    (h = 0.5 s, Richardson with 0.25 s).  r̈_O is *not* differenced: |r_O| ≈ 6.7e6 m makes a
    second difference good to ~1e-8 m/s² at best (checked below), against the 1e-10 m/s²
    needed (1e-5 of |b| ≈ 1e-5 m/s²).  Instead r̈_O = g(r_O) − c₀ ρ |v| v is the orbit's own
    equation of motion (the orbit flies with the constant c₀ of docs/model.md §3, which the coarse
    difference confirms and distinguishes from the attitude-dependent c).  Formula (1) uses c
    (docs/model.md §5), so, given this motion, b_(1) − b_def = (c − c₀) ρ |v| v exactly; the test removes
    that term explicitly.  What is left of the mismatch is the O(|d|²) term of the exact
    g(r_P) − g(r_O) that (1) linearises, ~3μ|d|²/r⁴ ≈ 4e-12 m/s² (≈ 4e-7 of |b|).
    """
    run = _point_mass_run(orbit, mode)
    mu = run.orbit.gravity.mu_m3_s2
    d = np.asarray(run.params.points_B_m[0], float)
    c0 = run.c0_m2_kg
    p = _kernel_params(run.params, run.orbit, run.omega0_rad_s)
    b_formula = run.b_at(d)
    g = lambda r: -mu * r / np.linalg.norm(r) ** 3

    def dcm_IB(t):
        y = run.dense(t)
        B = np.array([y[:3], y[3:6], np.cross(y[:3], y[3:6])])
        return R_IG(t) @ B

    offset_I = lambda t: dcm_IB(t) @ d
    r_O_I = lambda t: R_IG(t) @ run.orbit.dense(t)[:3]

    worst = 0.0
    for t in (8.0, 15.0, 30.0, 100.0, 400.0, 1000.0, 1777.0, 2500.0):
        i = int(np.searchsorted(run.t_s, t))
        assert run.t_s[i] == t
        work = att.new_work()
        att.attitude_terms_nb(t, run.dense(t), p, run.orbit.dense.rows,
                              run.orbit.gost_table[None, :], work)
        w = work[0]
        rO = r_O_I(t)
        rP = rO + offset_I(t)
        vG = run.orbit.dense(t)[3:]
        rho = w["rho_kg_m3"]
        assert rho > 0
        drag0_I = -c0 * rho * np.linalg.norm(vG) * (R_IG(t) @ vG)     # orbit's drag, c₀
        a_off = _second_difference(offset_I, t, 0.5)
        b_def_I = g(rP) - (g(rO) + drag0_I) - a_off
        b_def_B = dcm_IB(t).T @ b_def_I
        v_B = w["v_m_s"]
        c_minus_c0 = (w["sv_1_s"] - c0 * rho * np.linalg.norm(v_B)) * v_B
        err = np.linalg.norm(b_formula[i] - c_minus_c0 - b_def_B) / np.linalg.norm(b_formula[i])
        worst = max(worst, err)
        if t >= 100.0:
            # the orbit's own acceleration, coarsely: it carries the c₀ drag, not the c drag
            a_O = _second_difference(r_O_I, t, 20.0)
            assert np.linalg.norm(a_O - g(rO) - drag0_I) < 3e-8               # m/s²
            if np.linalg.norm(c_minus_c0) > 3e-7:
                drag_c_I = dcm_IB(t) @ (-w["sv_1_s"] * v_B)
                assert np.linalg.norm(a_O - g(rO) - drag_c_I) > 1e-7
    print(f"{orbit}-{mode}: max |b_(1) − b_def| / |b| = {worst:.2e}")
    assert worst <= 1e-5


# ---------------------------------------------------------------------------------------
# Small-angle transients against the paper's linear theory
# ---------------------------------------------------------------------------------------
#
# Torques off, control on, a small initial ω.  The reference attitude is not fixed (the Sun
# and the orbit normal move, the orbital frame's rate is not exactly the mean motion ω0), which
# adds a forced response of the same order as the transient (up to 30 % of it on orbit I).
# That response does not depend on the initial rate, so we run ±ε and take the odd part
# θ_odd = (θ(+ε) − θ(−ε))/2: the forced response and all even nonlinear terms cancel, leaving
# the transient of the linearised system (error O(ε³)).

EPS_DEG_S = 0.01
EPS_RAD_S = EPS_DEG_S * DEG
RATE0 = (EPS_RAD_S,) * 3


def _crit(t, a, b, k):
    return (a + b * t) * np.exp(-k * t)


@pytest.mark.parametrize("orbit", ["I", "II"])
def test_solar_transient_follows_linear_theory_12(orbit):
    t, odd, n2, xi = theory.solar_transient_odd(orbit, EPS_DEG_S, duration_s=600.0, step_s=1.0)
    n3 = math.sqrt(1 - n2 * n2)                 # n3 = +n3° (the paper's initial rest)
    lin12 = lambda xi_, t_eval: theory.solar_linear_12(t_eval, xi_, n2, n3, (0.0,) * 3, RATE0)

    lin = lin12(xi, t)
    peak = np.abs(lin).max(axis=0)
    dev = np.abs(odd - lin).max(axis=0) / peak
    # θ1 decays as ε t e^{−ξt}: fit (a + bt) e^{−κt}
    (a, b, k1), _ = curve_fit(_crit, t, odd[:, 0], p0=[0.0, EPS_RAD_S, 1.2 * xi])
    # (θ2, θ3): fit the gain of (12) (one parameter: all its rates scale with ξ)
    fit23 = lambda tt, x: lin12(x, tt)[:, 1:].T.ravel()
    (xi23,), _ = curve_fit(fit23, t, odd[:, 1:].T.ravel(), p0=[1.05 * xi])
    print(f"orbit {orbit}: n2° = {n2:.4f}; max|θ_odd − θ_(12)|/peak = {dev}; "
          f"κ1/ξ − 1 = {k1 / xi - 1:.1e}, ξ23/ξ − 1 = {xi23 / xi - 1:.1e}")
    assert np.all(dev < 1e-2)
    assert abs(k1 / xi - 1) < 1e-2 and abs(a) < 1e-2 * peak[0] and abs(b / EPS_RAD_S - 1) < 1e-2
    assert abs(xi23 / xi - 1) < 1e-2


@functools.lru_cache(maxsize=None)
def _orbital_transient(xi, duration, step):
    return theory.orbital_transient_odd(xi, duration, step, EPS_DEG_S)


def _orbital_linear(t, xi, om0, full):
    """Linearised (15)–(16) about (13), (17), torques off (``theory.orbital_linear``)."""
    return theory.orbital_linear(t, xi, om0, full, RATE0, inertia_kg_m2=Satellite().inertia)


def test_orbital_transient_at_paper_gain_follows_full_linearisation():
    xi = 0.005                                               # the paper's ξ
    t, odd, om0 = _orbital_transient(xi, 3000.0, 1.0)
    lin = _orbital_linear(t, xi, om0, full=True)
    dev = np.abs(odd - lin).max(axis=0) / np.abs(lin).max(axis=0)
    (_, _, k_dd), _ = curve_fit(_crit, t, odd[:, 1], p0=[0.0, EPS_RAD_S, 1.2 * xi])
    print(f"ξ = {xi}: max|angles_odd − linear|/peak (γ, Δδ, β) = {dev}; κ_Δδ/ξ − 1 = {k_dd / xi - 1:.1e}")
    assert np.all(dev < 1e-2)
    assert abs(k_dd / xi - 1) < 1e-2          # Δδ is decoupled: critically damped at ξ


def test_orbital_paper_simplified_theory_is_only_approximate_at_paper_gain():
    """Documents a limitation of the paper's §3 theory (not of the code): at ξ = 0.005 1/s,
    ω0/ξ ≈ 0.23, and the O(ω0) couplings it drops move γ and β by ~24 % of their peaks; the
    true modes are ≈ (−0.73 ± 0.51i)ξ and (−1.68 ± 0.42i)ξ instead of −ξ and −√2ξ."""
    xi = 0.005
    t, odd, om0 = _orbital_transient(xi, 3000.0, 1.0)
    simple = _orbital_linear(t, xi, om0, full=False)
    dev = np.abs(odd - simple).max(axis=0) / np.abs(simple).max(axis=0)
    print(f"ξ = {xi}: paper's decoupled equations off by (γ, Δδ, β) = {dev}")
    assert dev[0] > 0.1 and dev[2] > 0.1 and dev[1] < 1e-2


def test_orbital_transient_rates_match_paper_when_xi_dominates_omega0():
    """For ξ ≫ ω0 (here ξ = 0.5 1/s, ω0/ξ ≈ 0.002) the paper's decoupled equations hold:
    γ, Δδ critically damped at ξ, β at √2 ξ."""
    xi = 0.5
    t, odd, om0 = _orbital_transient(xi, 60.0, 0.125)   # 0.125 s: exact in binary (see report)
    rates = []
    for i, k_th in enumerate((xi, xi, math.sqrt(2) * xi)):
        (_, _, k), _ = curve_fit(_crit, t, odd[:, i], p0=[0.0, EPS_RAD_S, 1.1 * k_th])
        rates.append(k / k_th - 1)
    simple = _orbital_linear(t, xi, om0, full=False)
    dev = np.abs(odd - simple).max(axis=0) / np.abs(simple).max(axis=0)
    print(f"ξ = {xi}: fitted rate / theory − 1 (γ, Δδ, β) = {rates}; trajectory dev = {dev}")
    assert np.all(np.abs(rates) < 1e-2)
    assert np.all(dev < 1e-2)


# ---------------------------------------------------------------------------------------
# Convergence in rtol
# ---------------------------------------------------------------------------------------

def _max_b_steady(orbit, mode, duration, rtol):
    return simulate(preset(orbit, mode, duration_s=duration, rtol=rtol)).steady().b_norm_m_s2.max()


# Measured: max|b| changes by 9e-8 (I solar), 4e-8 (II solar), 3e-11 (orbital) between rtol
# 1e-9 and 1e-10, on the short and the full runs alike.
@pytest.mark.parametrize("orbit,mode", [("I", "solar"), ("II", "orbital")])
def test_max_b_converged_in_rtol_short(orbit, mode):
    dur = simulate(preset(orbit, mode, duration_s=100.0, step_first_rev_s=10.0)).rev_s + 3 * 3600.0
    a, b = (_max_b_steady(orbit, mode, dur, r) for r in (1e-9, 1e-10))
    print(f"{orbit}-{mode}: |Δ max|b|| / max|b| = {abs(a / b - 1):.1e}")
    assert abs(a / b - 1) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("orbit,mode", PAPER_RUNS)
def test_max_b_converged_in_rtol_full(orbit, mode):
    a, b = (_max_b_steady(orbit, mode, None, r) for r in (1e-9, 1e-10))
    assert abs(a / b - 1) < 1e-6


# ---------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("field,value", [("I1_kg_m2", 0.0), ("I2_kg_m2", -32000.0),
                                         ("I3_kg_m2", float("nan"))])
def test_non_positive_inertia_is_rejected(field, value):
    with pytest.raises(ValueError, match=field):
        Satellite(**{field: value})


@pytest.mark.parametrize("xi", [0.0, -0.2])
def test_non_positive_gain_is_rejected(xi):
    with pytest.raises(ValueError, match="xi_1_s"):
        Params(xi_1_s=xi)
    with pytest.raises(ValueError, match="xi_1_s"):
        preset("II", "orbital", xi_1_s=xi)


def test_point_too_far_from_centre_of_mass_is_rejected():
    with pytest.raises(ValueError, match="points_B_m"):
        Params(points_B_m=((-2.5, 0.7, 0.7), (0.0, 50.1, 0.0)))
    with pytest.warns(OffBoardWarning):                      # the limit itself is allowed,
        Params(points_B_m=((0.0, 50.0, 0.0),))               # with a warning: off the hull


@pytest.mark.parametrize("kw,field", [
    (dict(orbit="III"), "orbit"),
    (dict(mode="inertial"), "mode"),
    (dict(duration_s=0.0), "duration_s"),
    (dict(duration_s=-10.0), "duration_s"),
    (dict(duration_s=50.0, step_first_rev_s=60.0), "step_first_rev_s"),
    (dict(duration_s=50.0, step_after_s=60.0), "step_after_s"),
])
def test_bad_run_parameters_are_rejected(kw, field):
    with pytest.raises(ValueError, match=field):
        Params(**kw)


def test_unknown_orbit_in_preset_is_rejected():
    with pytest.raises(ValueError, match="orbit"):
        preset("III", "solar")
    with pytest.raises(ValueError, match="mode"):
        preset("I", "inertial")

"""The attitude kernel against the paper's scaled equations, transcribed literally.

``paper_rhs`` below is the paper's system written in the paper's own variables and units
(section 1, equations (4) and (6); control laws (8) of section 2 and (14) of section 3):

* time unit 1000 s, length unit 1000 km, velocity km/s (= 1000 km / 1000 s, so the units are
  coherent), angular velocity, k_i and h_i in 0.001 1/s, density in kg/m³, E = 1e12;
* μ_E in (1000 km)³/(1000 s)² = 1e12 m³/s², ν = 3 μ_E / r⁵ in (1000 s)⁻² (1000 km)⁻²;
* k_i = K_i / I_i (docs/model.md §4 note; only then do the printed ω–k relations hold);
* m3 of (8) with n1 n2 (docs/model.md §10: paperfix of the printed 2 n1 n2).

Units of p (worked out): p v_i must be a torque per I1 in (1000 s)⁻², i.e. 1e6 × (1/s²).
In SI, ρ (g1|v1| + g2|v2| + g3√(v2²+v3²)) v_i has 1/s² when g are in m/kg (πR²z_c/I1: m³/(kg m²))
and v in m/s.  With v in km/s (= 1e-3 × m/s, twice) the SI value is 1e6 × ρ(g·|v|_km/s) v_km/s
1/s², and in (1000 s)⁻² it is 1e12 × that: p = E ρ (g1|v1| + ...) with E = 1e12, ρ in kg/m³
and g in SI (m/kg).  ``test_scale_factor_E_is_consistent`` checks this against the SI torque.

Our kernel ``attitude_rhs_nb`` integrates SI ω (rad/s) and h = H/I1 (1/s); we convert its
outputs into paper units and compare at random states (random attitude, small/large ω,
random h) at positions/velocities of real orbits, with the density the kernel uses.
"""
import functools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from workbench.dynamics import attitude as att
from workbench.numerics.kernel_types import replaced
from workbench.study.simulate import _kernel_params, preset, simulate
from workbench.environment.sun import sun_unit_G

# paper units
T_U = 1000.0      # s
L_U = 1.0e6       # m
V_U = 1.0e3       # m/s  (= L_U / T_U)
W_U = 1.0e-3      # 1/s  (ω, k, h)
E_SCALE = 1.0e12
REL_TOL = 1e-12

N_STATES = 60


# ---------------------------------------------------------------------------------------
# The paper's equations, literally (paper units throughout)
# ---------------------------------------------------------------------------------------

def paper_constants(I1, I2, I3, R, L, Sb, zc, zb):
    lam = I1 / I3
    mu = (I2 - I3) / I1
    g1 = math.pi * R**2 * zc / I1
    g2 = Sb * zb / I1
    g3 = 2 * R * L * zc / I1
    return lam, mu, g1, g2, g3


def paper_rhs(bkh, r_G, v_G, rho, S_G, X_G, muE, omegaE, xi, omega0, mode, I, geom,
              gravity=True, aero=True, control=True):
    """d/dτ of the paper's state (b11 b12 b13, b21 b22 b23, k1 k2 k3, h1 h2 h3).

    r_G (1000 km), v_G (km/s): position and Earth-relative velocity, Greenwich components;
    S_G: Earth→Sun unit vector; X_G: orbital axes OX1, OX2, OX3 as rows (Greenwich components);
    muE in (1000 km)³/(1000 s)², omegaE, xi, omega0 in 1/(1000 s); rho in kg/m³.
    Returns (db/dτ (6), dk/dτ (3), dh/dτ (3), m (3)).
    """
    b11, b12, b13, b21, b22, b23, k1, k2, k3, h1, h2, h3 = bkh
    I1, I2, I3 = I
    lam, mu, g1, g2, g3 = paper_constants(I1, I2, I3, *geom)
    # third row of ‖b_ij‖ = first row × second row
    b31 = b12 * b23 - b13 * b22
    b32 = b13 * b21 - b11 * b23
    b33 = b11 * b22 - b12 * b21
    b = [[b11, b12, b13], [b21, b22, b23], [b31, b32, b33]]
    # ω from k, h (the printed relations)
    w1 = k1 - h1
    w2 = k2 - lam * h2 / (1 + lam * mu)
    w3 = k3 - lam * h3
    # body components: x_j = Σ_i b_ij y_i (b_ij = cos(y_i, x_j)), etc.
    x1, x2, x3 = (sum(b[i][j] * r_G[i] for i in range(3)) for j in range(3))
    v1, v2, v3 = (sum(b[i][j] * v_G[i] for i in range(3)) for j in range(3))
    s1, s2, s3 = (sum(b[i][j] * S_G[i] for i in range(3)) for j in range(3))
    # a_ij = cos(X_i, x_j) = Σ_k X_i,k b_kj
    a = [[sum(X_G[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    n1, n2, n3 = a[1][0], a[1][1], a[1][2]          # n_i = a_2i
    r = math.sqrt(x1**2 + x2**2 + x3**2)
    nu = 3 * muE / r**5 if gravity else 0.0
    p = E_SCALE * rho * (g1 * abs(v1) + g2 * abs(v2) + g3 * math.sqrt(v2**2 + v3**2)) if aero else 0.0
    # control laws
    if not control:
        m1 = m2 = m3 = 0.0
    elif mode == "solar":                                        # (8), m3 with n1 n2
        m1 = -2 * xi * w1 + xi**2 * s3
        m2 = -(1 + lam * mu) / lam * (2 * xi * w2 - xi**2 * n1 * n3)
        m3 = -(1 / lam) * (2 * xi * w3 + xi**2 * (s1 + n1 * n2))
    else:                                                        # (14)
        m1 = -2 * xi * w1 + xi**2 * a[1][2]
        m2 = -(1 + lam * mu) / lam * (2 * xi * (w2 - omega0) + xi**2 * a[2][2])
        m3 = -(1 / lam) * (2 * math.sqrt(2) * xi * w3 + xi**2 * (a[1][0] - a[2][1]))
    # (4): angular momentum theorem
    dk1 = mu * (w2 * w3 - nu * x2 * x3) + h2 * w3 - h3 * w2
    dk2 = ((1 - lam) / (1 + lam * mu) * (w1 * w3 - nu * x1 * x3)
           + lam / (1 + lam * mu) * (h3 * w1 - h1 * w3 + p * v3))
    dk3 = -(1 - lam + lam * mu) * (w1 * w2 - nu * x1 * x2) + lam * (h1 * w2 - h2 * w1 - p * v2)
    # (4): Poisson equations
    db11 = b12 * w3 - b13 * w2 + omegaE * b21
    db12 = b13 * w1 - b11 * w3 + omegaE * b22
    db13 = b11 * w2 - b12 * w1 + omegaE * b23
    db21 = b22 * w3 - b23 * w2 - omegaE * b11
    db22 = b23 * w1 - b21 * w3 - omegaE * b12
    db23 = b21 * w2 - b22 * w1 - omegaE * b13
    # (6): gyro system
    dh1 = h2 * w3 - h3 * w2 - m1
    dh2 = h3 * w1 - h1 * w3 - m2
    dh3 = h1 * w2 - h2 * w1 - m3
    return (np.array([db11, db12, db13, db21, db22, db23]), np.array([dk1, dk2, dk3]),
            np.array([dh1, dh2, dh3]), np.array([m1, m2, m3]))


# ---------------------------------------------------------------------------------------
# Fixtures and conversions
# ---------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def _case(orbit, mode):
    params = preset(orbit, mode, duration_s=6000.0, step_first_rev_s=100.0, step_after_s=100.0)
    run = simulate(params)
    p = _kernel_params(params, run.orbit, run.omega0_rad_s)
    return params, run, p


CASES = [("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital")]


@pytest.fixture(params=CASES, ids=lambda x: "-".join(x))
def case(request):
    return _case(*request.param)


@pytest.fixture(params=[c for c in CASES if c[1] == "solar"], ids=lambda x: "-".join(x))
def solar_case(request):
    return _case(*request.param)


@pytest.fixture(params=[c for c in CASES if c[1] == "orbital"], ids=lambda x: "-".join(x))
def orbital_case(request):
    return _case(*request.param)


def orbital_axes_G(r, v, omegaE, signs=(1, 1)):
    """Rows OX1', OX2', OX3' in Greenwich components; X3' = s1 r̂, X2' = s2 (r × v_abs)^, X1' = X2' × X3'."""
    v_abs = v + omegaE * np.cross([0.0, 0.0, 1.0], r)
    X3 = signs[0] * r / np.linalg.norm(r)
    X2 = np.cross(r, v_abs)
    X2 = signs[1] * X2 / np.linalg.norm(X2)
    return np.array([np.cross(X2, X3), X2, X3])


def kernel_eval(run, p, t, y):
    out = np.empty(att.N_STATE)
    gost = run.orbit.gost_table[None, :]
    att.attitude_rhs_nb(t, y, p, run.orbit.dense.rows, gost, att.NO_SUN_TABLE, att.new_work(), out)
    work = att.new_work()
    att.attitude_terms_nb(t, y, p, run.orbit.dense.rows, gost, work)
    return out, work[0]


def paper_of_kernel_state(run, p, t, y, signs=(1, 1)):
    """Paper-unit inputs of ``paper_rhs`` for our state y at time t."""
    I = (p.I1_kg_m2, p.I2_kg_m2, p.I3_kg_m2)
    lam, mu = I[0] / I[2], (I[1] - I[2]) / I[0]
    om, h = y[6:9] / W_U, y[9:12] / W_U
    k = om + np.array([h[0], lam * h[1] / (1 + lam * mu), lam * h[2]])
    rv = run.orbit.dense(t)
    r, v = rv[:3], rv[3:]
    X = orbital_axes_G(r, v, p.omega_E_rad_s, signs)
    S = sun_unit_G(run.params.initial_state.epoch_utc, t)
    return dict(bkh=np.r_[y[:6], k, h], r_G=r / L_U, v_G=v / V_U, S_G=S, X_G=X,
                muE=p.mu_m3_s2 * T_U**2 / L_U**3, omegaE=p.omega_E_rad_s * T_U,
                xi=p.xi_1_s * T_U, omega0=signs[1] * p.omega0_rad_s * T_U,
                mode="solar" if p.mode == att.MODE_SOLAR else "orbital",
                I=I, geom=(p.R_m, p.L_m, p.S_b_m2, p.z_c_m, p.z_b_m))


def kernel_in_paper_units(out, p):
    """(db/dτ, dk/dτ, dh/dτ, dω/dτ) from our SI right-hand side."""
    I1, I2, I3 = p.I1_kg_m2, p.I2_kg_m2, p.I3_kg_m2
    lam, mu = I1 / I3, (I2 - I3) / I1
    db = out[:6] * T_U
    dw = out[6:9] * T_U / W_U          # rad/s² → (0.001 1/s) per 1000 s
    dh = out[9:12] * T_U / W_U
    dk = dw + np.array([dh[0], lam * dh[1] / (1 + lam * mu), lam * dh[2]])
    return db, dk, dh, dw


def random_states(rng, n, orbital_target=None):
    """[b1, b2, ω (rad/s), h (1/s)] with random attitude, ω of mixed scale, random h."""
    Bs = Rotation.random(n, random_state=rng).as_matrix()
    ys = []
    for i in range(n):
        kind = i % 4
        scale = (0.0, 1e-4, 1e-2, 0.3)[kind]          # rad/s: rest, small, large, very large
        om = rng.normal(size=3) * scale
        h = rng.normal(size=3) * (0.0 if i % 5 == 0 else 0.05)   # |H| up to ~ 300 N m s
        ys.append(np.r_[Bs[i][0], Bs[i][1], om, h])
    return ys


FLAGS = {  # (gravity, aero, control): the full model, and each torque alone
    "all": (1, 1, 1), "gravity": (1, 0, 0), "aero": (0, 1, 0), "control": (0, 0, 1),
}


def _rel(a, b, scale):
    return np.linalg.norm(a - b) / scale if scale > 0 else np.linalg.norm(a - b)


@pytest.mark.parametrize("flags", list(FLAGS), ids=list(FLAGS))
def test_kernel_matches_paper_equations(case, flags):
    params, run, p0 = case
    g, a, c = FLAGS[flags]
    p = replaced(p0, gravity_on=float(g), aero_on=float(a), control_on=float(c))
    rng = np.random.default_rng(1234 + len(flags))
    worst = dict(db=0.0, dk=0.0, dh=0.0, dw=0.0)
    ts = rng.uniform(0.0, 6000.0, N_STATES)
    for t, y in zip(ts, random_states(rng, N_STATES)):
        out, w = kernel_eval(run, p, t, y)
        rho = w["rho_kg_m3"]
        if a:
            assert 1e-14 < rho < 1e-9, rho          # a real thermosphere at ~350 km
        args = paper_of_kernel_state(run, p, t, y, signs=params.orbital_signs)
        db_p, dk_p, dh_p, m_p = paper_rhs(rho=rho, gravity=bool(g), aero=bool(a),
                                          control=bool(c), **args)
        I1, I2, I3 = args["I"]
        lam, mu = I1 / I3, (I2 - I3) / I1
        D = np.array([1.0, lam / (1 + lam * mu), lam])
        dw_p = dk_p - D * dh_p                     # (7): ω̇ = k̇ − (ḣ1, λḣ2/(1+λμ), λḣ3)
        db, dk, dh, dw = kernel_in_paper_units(out, p)
        # The kernel's k̇ is formed here as ω̇ + Dḣ; with control on both carry ±m and cancel,
        # so its rounding floor is eps·|ω̇|, not eps·|k̇|: the scale is the larger of the two.
        errs = dict(
            db=_rel(db, db_p, np.linalg.norm(db_p)),
            dk=_rel(dk, dk_p, max(np.linalg.norm(dk_p), np.linalg.norm(dw_p))),
            dh=_rel(dh, dh_p, np.linalg.norm(dh_p)),
            dw=_rel(dw, dw_p, max(np.linalg.norm(dw_p), np.linalg.norm(D * dh_p))),
        )
        for key, e in errs.items():
            worst[key] = max(worst[key], e)
    print(f"{params.orbit}-{params.mode} [{flags}] max rel diff: {worst}")
    for key, e in worst.items():
        assert e <= REL_TOL, (key, e)


def test_each_torque_really_enters(case):
    """Guard against a vacuous comparison: every term is far above the 1e-12 tolerance."""
    params, run, p0 = case
    rng = np.random.default_rng(7)
    y = random_states(rng, 2)[1]        # small ω, random h
    t = 1234.5
    args = paper_of_kernel_state(run, p0, t, y, signs=params.orbital_signs)
    _, w = kernel_eval(run, p0, t, y)
    dk_g = paper_rhs(rho=w["rho_kg_m3"], gravity=True, aero=False, control=False, **args)[1]
    dk_a = paper_rhs(rho=w["rho_kg_m3"], gravity=False, aero=True, control=False, **args)[1]
    dk_0 = paper_rhs(rho=w["rho_kg_m3"], gravity=False, aero=False, control=False, **args)[1]
    assert np.linalg.norm(dk_g - dk_0) > 1e-6 * np.linalg.norm(dk_g)   # ν term present
    assert np.linalg.norm(dk_a - dk_0) > 1e-6 * np.linalg.norm(dk_a)   # p term present
    assert np.linalg.norm(w["M_g_Nm"]) > 0 and np.linalg.norm(w["M_a_Nm"]) > 0


def test_scale_factor_E_is_consistent(case):
    """p v_i (paper units) equals the SI aerodynamic torque component / I1, times (1000 s)²."""
    params, run, p0 = case
    rng = np.random.default_rng(99)
    for t, y in zip(rng.uniform(0, 6000, 10), random_states(rng, 10)):
        _, w = kernel_eval(run, p0, t, y)
        args = paper_of_kernel_state(run, p0, t, y, signs=params.orbital_signs)
        I1 = args["I"][0]
        _, _, g1, g2, g3 = paper_constants(*args["I"], *args["geom"])
        vb = w["v_m_s"] / V_U
        p_paper = E_SCALE * w["rho_kg_m3"] * (g1 * abs(vb[0]) + g2 * abs(vb[1])
                                            + g3 * math.hypot(vb[1], vb[2]))
        Ma = w["M_a_Nm"]
        # M_a = ρ v × (|v|P e1) = (0, p v3, −p v2) · I1 in SI
        assert Ma[0] == 0.0
        np.testing.assert_allclose(p_paper * vb[2], Ma[1] / I1 * T_U**2, rtol=1e-13)
        np.testing.assert_allclose(-p_paper * vb[1], Ma[2] / I1 * T_U**2, rtol=1e-13)


# ---------------------------------------------------------------------------------------
# Sign variants of the orbital law
# ---------------------------------------------------------------------------------------

SIGNS = [(1, 1), (1, -1), (-1, 1), (-1, -1)]


@pytest.mark.parametrize("signs", SIGNS, ids=str)
def test_orbital_sign_variants_are_paper_law_for_flipped_axes(orbital_case, signs):
    """(14) written for the flipped target axes X3' = s1 X3, X2' = s2 X2, X1' = X2' × X3'.

    The flipped frame turns at ω0 X2 = s2 ω0 X2', so resting in it means ω2 = s2 ω0: the law's
    ω0 becomes s2 ω0 (``paper_of_kernel_state`` passes it so).
    """
    params, run, p0 = orbital_case
    p = replaced(p0, sign1=float(signs[0]), sign2=float(signs[1]), gravity_on=0.0, aero_on=0.0)
    rng = np.random.default_rng(5)
    worst = 0.0
    for t, y in zip(rng.uniform(0, 6000, 20), random_states(rng, 20)):
        _, w = kernel_eval(run, p, t, y)
        args = paper_of_kernel_state(run, p, t, y, signs=signs)
        m_p = paper_rhs(rho=0.0, gravity=False, aero=False, control=True, **args)[3]
        m = w["M_c_Nm"] / p.I1_kg_m2 * T_U**2
        worst = max(worst, np.linalg.norm(m - m_p) / np.linalg.norm(m_p))
    assert worst <= REL_TOL, worst


# ---------------------------------------------------------------------------------------
# Equilibria (11) and (13), (17)
# ---------------------------------------------------------------------------------------

def test_solar_control_vanishes_at_rest_11(solar_case):
    """s = e2, n1 = 0, ω = 0 (both n3 = ±n3°): m = 0 for any h."""
    params, run, p0 = solar_case
    p = replaced(p0, gravity_on=0.0, aero_on=0.0)
    I1, xi = p.I1_kg_m2, p.xi_1_s
    rng = np.random.default_rng(11)
    for t in rng.uniform(0, 6000, 10):
        rv = run.orbit.dense(t)
        N = orbital_axes_G(rv[:3], rv[3:], p.omega_E_rad_s)[1]
        S = sun_unit_G(params.initial_state.epoch_utc, t)
        c = S @ N
        q = math.sqrt(1 - c * c)
        for sgn in (1, -1):                             # n3 = ±n3°
            x2 = S
            x3 = sgn * (N - c * S) / q
            x1 = np.cross(x2, x3)
            B = np.column_stack([x1, x2, x3])
            y = np.r_[B[0], B[1], 0.0, 0.0, 0.0, rng.normal(size=3) * 0.05]
            _, w = kernel_eval(run, p, t, y)
            n = B.T @ N
            assert abs(n[0]) < 1e-15 and abs(n[2] - sgn * q) < 1e-14
            # 1e-10 of ξ²: the kernel's Sun may differ from sun_unit_G in the last bits
            assert np.linalg.norm(w["M_c_Nm"]) <= 1e-10 * I1 * xi**2


@pytest.mark.parametrize("signs", SIGNS, ids=str)
def test_orbital_control_vanishes_at_target_13_17(orbital_case, signs):
    """γ = β = 0, δ = π in the (flipped) orbital frame, ω = (0, s2 ω0, 0): m = 0."""
    params, run, p0 = orbital_case
    p = replaced(p0, sign1=float(signs[0]), sign2=float(signs[1]), gravity_on=0.0, aero_on=0.0)
    I1, xi, om0 = p.I1_kg_m2, p.xi_1_s, p.omega0_rad_s
    g_, d_, b_ = 0.0, math.pi, 0.0
    A = np.array([   # the paper's a_ij(γ, δ, β)
        [-math.sin(d_) * math.cos(b_),
         math.cos(d_) * math.sin(g_) + math.sin(d_) * math.sin(b_) * math.cos(g_),
         math.cos(d_) * math.cos(g_) - math.sin(d_) * math.sin(b_) * math.sin(g_)],
        [math.sin(b_), math.cos(b_) * math.cos(g_), -math.cos(b_) * math.sin(g_)],
        [-math.cos(d_) * math.cos(b_),
         -math.sin(d_) * math.sin(g_) + math.cos(d_) * math.sin(b_) * math.cos(g_),
         -math.sin(d_) * math.cos(g_) - math.cos(d_) * math.sin(b_) * math.sin(g_)],
    ])
    rng = np.random.default_rng(13)
    for t in rng.uniform(0, 6000, 10):
        rv = run.orbit.dense(t)
        X = orbital_axes_G(rv[:3], rv[3:], p.omega_E_rad_s, signs)   # rows X1', X2', X3'
        B = X.T @ A            # dcm_GB = dcm_GO' · dcm_O'B
        # Ox1 = s1·OX3, Ox2 = s2·OX2
        r_hat = rv[:3] / np.linalg.norm(rv[:3])
        assert np.allclose(B[:, 0], signs[0] * r_hat, atol=1e-15)
        y = np.r_[B[0], B[1], 0.0, signs[1] * om0, 0.0, rng.normal(size=3) * 0.05]
        _, w = kernel_eval(run, p, t, y)
        assert np.linalg.norm(w["M_c_Nm"]) <= 1e-12 * I1 * xi**2
        # and away from the target the law is not trivially zero
        y2 = y.copy()
        y2[7] += 1e-4
        _, w2 = kernel_eval(run, p, t, y2)
        assert np.linalg.norm(w2["M_c_Nm"]) > 1e-3 * I1 * xi * 1e-4

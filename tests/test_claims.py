"""The paper's claims (docs/model.md §7) on the four paper runs, and the measures they are judged by."""
import numpy as np
import pytest

from workbench import analysis, claims
from workbench.dynamics import microaccel
from workbench import PAPER_RUNS, preset, simulate

# one worker runs this module, so its module-scoped runs are computed once (pytest-xdist)
pytestmark = pytest.mark.xdist_group("claims")


@pytest.fixture(scope="module")
def runs():
    return {(o, m): simulate(preset(o, m)) for o, m in PAPER_RUNS}


@pytest.fixture(scope="module")
def report(runs):
    return claims.claims_report(runs)


# --- the measures, on signals whose answer is known -------------------------------------------
def test_dominant_frequency_of_a_known_signal():
    t = np.arange(0.0, 2 * 86400, 10.0)
    f0 = 1 / 5520.0
    x = np.column_stack([3 + np.cos(2 * np.pi * 2 * f0 * t), 0.2 * np.sin(2 * np.pi * f0 * t + 1)])
    assert abs(analysis.dominant_frequency(t, x) / (2 * f0) - 1) < 2e-3


def test_swept_region_of_a_circle_is_its_diameter():
    a = np.linspace(0, 2 * np.pi, 721)
    pts = np.column_stack([1 + 2 * np.cos(a), 5 + 2 * np.sin(a), np.zeros_like(a)])
    assert analysis.swept_region_size(pts) == pytest.approx(4.0, rel=1e-5)


def test_transient_end_of_an_exponential():
    t = np.arange(0.0, 100.0, 0.01)
    assert analysis.transient_end(t, np.exp(-0.2 * t)) == pytest.approx(np.log(100) / 0.2, abs=0.02)


def test_affine_b_equals_formula_1_term_by_term(runs):
    r = runs[("I", "solar")]
    rng = np.random.default_rng(3)
    d = rng.uniform(-3, 3, (5, 3))
    i = rng.integers(0, len(r.df), 50)
    from workbench.dynamics import attitude as att
    from workbench.study.simulate import _kernel_params
    p = _kernel_params(r.params, r.orbit, r.omega0_rad_s)
    y = r.dense(r.t_s[i])
    w = att.attitude_terms_many_nb(r.t_s[i], y, p, r.orbit.dense.rows, r.orbit.gost_table[None, :])
    for k in range(len(d)):
        direct = microaccel.microaccel_direct(d[k], w["domega_rad_s2"], y[:, 6:9], w["x_m"],
                                              p.mu_m3_s2, w["sv_1_s"], w["v_m_s"])
        assert np.allclose(r.b_at(d)[i, k], direct, rtol=0, atol=1e-18)
    mx, ext = r.field_stats(d)
    b = r.b_at(d)[r.t_s >= r.rev_s]
    assert np.allclose(mx, np.linalg.norm(b, axis=2).max(axis=0), rtol=1e-14)
    assert np.allclose(ext, b.max(axis=0) - b.min(axis=0), rtol=1e-12)


# --- the claims a faithful model is expected to satisfy ----------------------------------------
@pytest.mark.parametrize("run", ["orbit I, solar", "orbit II, solar", "orbit II, orbital", "orbit I, orbital"])
def test_b_below_1e_5_after_first_revolution(report, run):
    row = report[(report.run == run) & report.claim.str.startswith("|b| ≤ 1e-5")]
    assert len(row) == 1 and row.holds.iloc[0], row.measured.iloc[0]


@pytest.mark.parametrize("key, k", [(("I", "solar"), 2), (("II", "solar"), 2),
                                    (("II", "orbital"), 1), (("I", "orbital"), 1)])
def test_dominant_frequency_of_b(runs, key, k):
    m = claims.metrics(runs[key])
    assert abs(m["f_b_over_f_orb"] / k - 1) <= 0.03


@pytest.mark.parametrize("key", [("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital")])
def test_region_swept_by_b(runs, key):
    m = claims.metrics(runs[key])
    ratio = m["b_region_m_s2"] / m["max_b_m_s2"]
    if key[1] == "solar":
        assert ratio > 1.0
    else:
        assert ratio < 0.2


@pytest.mark.parametrize("key", [("I", "solar"), ("II", "solar")])
def test_solar_transient_shorter_than_a_tenth_of_a_revolution(runs, key):
    m = claims.metrics(runs[key])
    assert m["transient_rev"] < 0.1
    # linear theory (12): critically damped at ξ, 1 % reached at ξt ≈ 6.64
    assert m["transient_s"] == pytest.approx(6.64 / 0.2, rel=0.1)


def test_theta_near_90_deg_on_orbit_II_orbital(runs):
    assert abs(claims.metrics(runs[("II", "orbital")])["theta_mean_deg"] - 90.0) <= 5.0


def test_report_has_every_claim(report):
    assert {"|b| ≤ 1e-5 m/s² after the first revolution", "orbits I and II differ strongly in accumulated H",
            "orbital mode accumulates H slowly (slower than solar)"} <= set(report.claim)
    assert report.holds.dtype == bool


def test_b_terms_say_which_term_oscillates(runs):
    # paper §2: the 2× orbital oscillation comes from the gravity-gradient term of (1);
    # §3: in orbital mode the variation at the orbital frequency comes from the drag term
    solar = claims.b_terms(runs[("I", "solar")])
    assert abs(solar.loc["gravity gradient + rotation (G d)", "f / f_orb"] / 2 - 1) < 0.03
    orbital = claims.b_terms(runs[("II", "orbital")])
    assert abs(orbital.loc["drag (last term)", "f / f_orb"] - 1) < 0.03
    assert (orbital.loc["gravity gradient + rotation (G d)", "swept region, m/s²"]
            < orbital.loc["drag (last term)", "swept region, m/s²"])


def test_stored_frames_agree_with_frames_module(runs):
    # Run.dcm_OB and Run.s_B (kept for the recordings) against the frame definitions of frames.py
    from workbench.dynamics import frames
    from workbench.environment.sun import sun_unit_G
    r = runs[("II", "orbital")]
    i = slice(0, None, 997)
    rG, vG = r.orbit.state(r.t_s[i])
    A = np.einsum("nki,nkj->nij", frames.dcm_GO(rG, vG), r.dcm_GB[i])
    assert np.allclose(r.dcm_OB[i], A, atol=1e-12)
    s_O = np.einsum("nki,nk->ni", frames.dcm_GO(rG, vG), sun_unit_G(r.params.initial_state.epoch_utc, r.t_s[i]))
    assert np.allclose(np.einsum("nij,nj->ni", r.dcm_OB[i], r.s_B[i]), s_O, atol=1e-12)


# --- issue 18.6: the orbital mode's sign variant ----------------------------------------------

def test_ox2_auto_faces_the_sun_and_the_orbit_I_claim_is_judged_on_the_papers_variant(runs, report):
    from workbench import ORBIT_I, ORBIT_II, orbit_family
    from workbench.study.simulate import ox2_facing_sun, resolve_ox2
    # the side that faces the Sun is the sign of φ (the paper's φ: −64.14° on orbit I)
    assert ox2_facing_sun(ORBIT_I) == -1 and resolve_ox2("auto", ORBIT_I) == -1
    for day in ("2004-01-20", "2004-03-20", "2004-05-01", "2004-07-15", "2004-10-01"):
        s = orbit_family.family_state(day)
        if abs(s.phi_deg) > 1:
            assert ox2_facing_sun(s) == (1 if s.phi_deg > 0 else -1), (day, s.phi_deg)
    assert resolve_ox2("+1", ORBIT_II) == 1 and resolve_ox2("-1", ORBIT_II) == -1
    with pytest.raises(ValueError, match="ox2='up'"):
        resolve_ox2("up", ORBIT_II)
    # the paper (§3): on orbit I the light-sensitive side is ~30° from s, power "rather substantial":
    # ϑ = 90° − |φ| = 25.9° at the epoch for the Sun-facing variant (the preset)
    run = runs[("I", "orbital")]
    assert run.params.orbital_signs == (1, -1)
    row = report[(report.run == "orbit I, orbital") & report.claim.str.startswith("ϑ ≈ 30°")]
    assert len(row) == 1 and row.holds.iloc[0], row.measured.iloc[0]
    theta0 = float(run.df["theta_deg"].iloc[0])
    assert theta0 == pytest.approx(90 - abs(ORBIT_I.phi_deg), abs=1.0)
    # the other variant (+OX2) turns the arrays' back to the Sun: reported as not the paper's
    plus = simulate(preset("I", "orbital", orbital_signs=(1, 1), duration_s=12000.0))
    rep = claims.claims_report({("I", "orbital"): plus})
    row = rep[rep.claim.str.startswith("ϑ ≈ 150°")]
    assert len(row) == 1 and "not the paper's variant" in row.claim.iloc[0]

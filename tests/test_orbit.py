"""Orbit propagation: the integrator against SciPy, conservation, and the paper's orbits I and II."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.dynamics import orbit, trajectory as tr
from workbench.environment.geopotential import gravity_tables, load_egm96

# one worker runs this module, so its module-scoped runs are computed once (pytest-xdist)
pytestmark = pytest.mark.xdist_group("orbit")

ONE_MM = 1e-3
DAY = 86400.0
II_EPOCH_S = 1211926.0  # 2004-02-29 02:28:12 − 2004-02-15 01:49:26 UTC (paper §1)


@pytest.fixture(scope="module")
def orbit_I_2d():
    return tr.propagate("I", 2 * DAY, 10.0)


def _rhs_py(sol):
    g = sol.gravity
    T = gravity_tables(g)
    out = np.empty(6)

    def f(t, y):
        orbit.orbit_rhs_nb(t, y, sol.params, T, g.S, sol.gost_table[None, :], out)
        return out.copy()
    return f


@pytest.mark.parametrize("rtol", [1e-8, tr.ORBIT_RTOL])
def test_dop853_agrees_with_scipy(rtol):
    # Same algorithm, tolerances and first step as scipy's DOP853.  At rtol 1e-8 the error
    # estimates are well above rounding and both take the same steps; at 1e-12 the estimate of
    # the tiny first steps is rounding noise (it depends on summation order), so the step
    # sequences drift apart and only the solutions must agree.
    atol = np.array(tr.ORBIT_ATOL) * rtol / tr.ORBIT_RTOL
    sol = tr.propagate("II", 20000.0, 100.0, n_max=8, rtol=rtol, atol=tuple(atol))
    y0 = np.r_[orbit.ORBIT_II.r_G_m, orbit.ORBIT_II.v_G_m_s]
    h0 = sol.dense.rows[0, 1]
    ref = solve_ivp(_rhs_py(sol), (0.0, 20000.0), y0, method="DOP853", rtol=rtol,
                    atol=atol, first_step=h0, t_eval=sol.t_s, dense_output=True)
    assert ref.status == 0
    t_mid = np.linspace(1.0, 19999.0, 777)
    if rtol == 1e-8:
        assert len(ref.sol.ts) == len(sol.dense.step_times)
        # error estimates differ in the last bits (summation order): steps agree to 1e-6
        assert np.allclose(ref.sol.ts, sol.dense.step_times, rtol=1e-6, atol=0)
        tol_m = 1e-4   # near-identical steps; far below the 0.07 m error budget per step
    else:
        assert abs(len(ref.sol.ts) / len(sol.dense.step_times) - 1) < 0.05
        tol_m = 1e-4   # two solutions within a tolerance of 1e-12 * 7e6 m each
    assert np.max(np.abs(ref.y[:3].T - sol.r_G_m)) < tol_m
    assert np.max(np.abs(ref.y[3:].T - sol.v_G_m_s)) < tol_m * 1e-2
    # dense output against scipy's continuous extension at off-grid instants
    assert np.max(np.abs(ref.sol(t_mid)[:3].T - sol.state(t_mid)[0])) < tol_m


def test_dense_output_matches_output_grid(orbit_I_2d):
    r, v = orbit_I_2d.state(orbit_I_2d.t_s[::97])
    assert np.array_equal(r, orbit_I_2d.r_G_m[::97]) or np.allclose(r, orbit_I_2d.r_G_m[::97], atol=1e-9)
    with pytest.raises(ValueError, match="outside the solution's span"):
        orbit_I_2d.state(3 * DAY)


def test_jacobi_integral_conserved_without_drag():
    # Greenwich frame rotating uniformly: v²/2 − U − |ω×r|²/2 is a first integral.
    sol = tr.propagate("I", 2 * DAY, 60.0, drag=False)
    J = orbit.jacobi_integral(sol.r_G_m, sol.v_G_m_s, sol.gravity)
    assert np.max(np.abs(J / J[0] - 1.0)) <= 1e-10


def test_drag_dissipates_jacobi_integral(orbit_I_2d):
    J = orbit.jacobi_integral(orbit_I_2d.r_G_m[::360], orbit_I_2d.v_G_m_s[::360], orbit_I_2d.gravity)
    assert np.all(np.diff(J) < 0)


@pytest.mark.parametrize("name, phi_deg", [("I", -64.14), ("II", -4.72)])
def test_phi_at_epoch_and_increasing(name, phi_deg):
    sol = tr.propagate(name, 6000.0, 10.0)
    phi = np.degrees(sol.phi_rad())
    assert abs(phi[0] - phi_deg) <= 0.01  # paper §1
    # dφ/dt > 0 (paper §1): compare at the same orbital position, the next ascending node
    t_node = sol.ascending_nodes_s()[0]
    r, v = sol.state(t_node)
    from workbench.dynamics.frames import sun_orbit_angle
    from workbench.environment.sun import sun_unit_G
    phi_next = np.degrees(sun_orbit_angle(sun_unit_G(sol.epoch_utc, t_node), r, v))
    assert phi_next > phi[0]


def test_orbit_I_reaches_orbit_II():
    # Reference note §5.3: orbit I carried over 14.027 d lands on orbit II's plane and node.
    sol = tr.propagate("I", II_EPOCH_S, 600.0)
    phi_end = np.degrees(sol.phi_rad()[-1])
    assert abs(phi_end - (-4.72)) <= 0.05
    nodes = sol.ascending_nodes_s()
    assert len(nodes) >= 220
    assert abs(nodes[219] - II_EPOCH_S) <= 600.0  # 220th node within 10 min


def test_tolerance_halved_changes_position_below_1mm(orbit_I_2d):
    tight = tr.propagate("I", 2 * DAY, 10.0, rtol=tr.ORBIT_RTOL / 2,
                         atol=tuple(a / 2 for a in tr.ORBIT_ATOL))
    assert np.max(np.linalg.norm(tight.r_G_m - orbit_I_2d.r_G_m, axis=1)) < ONE_MM


def test_altitude_and_density_ranges(orbit_I_2d):
    h = orbit_I_2d.altitude_km()
    assert 360 < h.min() < h.max() < 385   # docs/model.md §8: 367.8 ... 379.0 km over a revolution
    rho = orbit_I_2d.density_kg_m3()
    assert 3e-12 < rho.min() < rho.max() < 2e-11  # GOST at ~370 km, F10.7 = 150


def test_reentry_stops_with_clear_error_and_keeps_partial():
    # A 200 km orbit with an absurd ballistic coefficient decays within the run.
    r0 = 6378137.0 + 200e3
    v_abs = np.sqrt(load_egm96().mu_m3_s2 / r0)
    state = orbit.InitialState("low", "2004-02-15T01:49:26Z", (r0, 0.0, 0.0),
                               (0.0, -7.292115e-5 * r0 + v_abs * np.cos(0.9), v_abs * np.sin(0.9)), 0.0)
    with pytest.raises(tr.ReentryError, match=r"re-entry.*120 km.*t = ") as exc:
        tr.propagate(state, DAY, 10.0, c0_m2_kg=2.0)
    part = exc.value.partial
    assert 0 < part.t_s[-1] < DAY
    assert np.all(part.altitude_km() >= 120.0)
    # output asked only at the ends (as simulate does): the partial solution still holds every
    # accepted step up to the re-entry, not only t = 0
    with pytest.raises(tr.ReentryError) as exc:
        tr.propagate(state, DAY, t_out=np.array([0.0, DAY]), c0_m2_kg=2.0)
    part = exc.value.partial
    assert len(part.t_s) > 10 and part.t_s[-1] == pytest.approx(part.dense.t_max) and part.t_s[-1] > 1000.0
    assert part.altitude_km().min() < 130.0 and np.all(part.altitude_km() >= 120.0)


def test_orbit_rising_above_the_model_is_named_so():
    # Passes the up-front check (apogee radius − equatorial radius = 1495 km ≤ 1500 km) but the
    # apogee lies over 51.6° N, where the ellipsoid is 13 km lower: the geodetic height crosses
    # 1500 km half a revolution later and GOST has no density there.
    mu = load_egm96().mu_m3_s2
    lat = np.radians(-51.6)
    r_p, r_a = 6378137.0 + 420e3, 6378137.0 + 1495e3
    r = r_p * np.array([np.cos(lat), 0.0, np.sin(lat)])   # perigee at the southernmost point
    v_abs = np.array([0.0, np.sqrt(mu * (2 / r_p - 2 / (r_p + r_a))), 0.0])   # east, horizontal
    v_G = v_abs - np.cross([0.0, 0.0, 7.292115e-5], r)
    state = orbit.InitialState("high", "2004-02-15T01:49:26Z", tuple(r), tuple(v_G), 0.0)
    assert state.height_range_km()[1] <= tr.GOST_MAX_KM
    with pytest.raises(tr.ReentryError, match=r"rose above the GOST model's 1500 km after t = ") as exc:
        tr.propagate(state, 6000.0, 10.0)
    part = exc.value.partial
    assert 2000.0 < part.t_s[-1] < 3500.0                      # about half a revolution
    assert 1450.0 < part.altitude_km().max() <= tr.GOST_MAX_KM


@pytest.mark.parametrize("kwargs, field", [
    (dict(initial="III"), "orbit"),
    (dict(duration_s=0.0), "duration_s"),
    (dict(duration_s=100.0, step_s=200.0), "step_s"),
    (dict(c0_m2_kg=-1.0), "c0_m2_kg"),
    (dict(n_max=400), "n_max"),
])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        tr.propagate(**kwargs)


def test_bad_atmosphere_indices():
    with pytest.raises(ValueError, match="F81"):
        tr.AtmosphereIndices(F81=-5)
    with pytest.raises(ValueError, match="Ap"):
        tr.AtmosphereIndices(Ap=500)


def test_dop853_tables_are_scipys_and_a_run_loads_no_scipy_integrate():
    """numerics/tableaux executes SciPy's dop853_coefficients on its own (issue 22.2: importing
    it through scipy.integrate loads integrate, optimize, sparse, ~13 MB that no run uses): the
    tables are SciPy's bit for bit, and a run's imports leave scipy.integrate unloaded."""
    import subprocess
    import sys
    from scipy.integrate._ivp import dop853_coefficients as dc
    from workbench.numerics import tableaux
    for name in ("A", "B", "C", "E3", "E5", "D"):
        assert np.array_equal(getattr(tableaux, name), getattr(dc, name)), name
    assert (tableaux.N_STAGES, tableaux.N_EXT) == (dc.N_STAGES, dc.N_STAGES_EXTENDED)
    code = ("import sys\nfrom workbench.study import simulate, claims\nimport workbench.cli\n"
            "print(sorted(m for m in ('scipy.integrate', 'scipy.optimize') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

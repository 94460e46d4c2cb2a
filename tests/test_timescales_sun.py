"""Time scales (GMST, Julian dates, DMV), the Meeus Sun and the frame conventions (docs/model.md §2–§3).

References: ERFA (pyerfa) for GMST (IAU 1982), calendar → JD, the Earth's ephemeris
(epv00), annual aberration (ab) and the bias-precession-nutation matrix (pnm06a);
``docs/model.md`` §8 for the Greenwich Sun vectors at the epochs.
"""
from __future__ import annotations

import datetime as dt
import math
import warnings

import erfa
import numpy as np
import pytest

from workbench.dynamics import frames
from workbench.numerics.kernel_types import replaced
from workbench.environment import sun, timescales as ts
from workbench.environment.geopotential import gravity_tables
from workbench import ORBIT_I, ORBIT_II

ARCSEC = math.pi / (180.0 * 3600.0)
T_START = dt.datetime(1990, 1, 1)
T_END = dt.datetime(2031, 1, 1)  # instants drawn in [1990-01-01, 2030-12-31]


def _random_instants(n, seed):
    """n UTC datetimes (µs resolution) spread over 1990–2030, sorted."""
    rng = np.random.default_rng(seed)
    span = (T_END - T_START).total_seconds()
    secs = np.sort(rng.uniform(0.0, span, n))
    return [T_START + dt.timedelta(microseconds=int(round(s * 1e6))) for s in secs]


def _quiet(fn, *args):
    """Call an ERFA function that may flag 'dubious year' (future leap seconds) as a warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)
        return fn(*args)


def _leap_second_day(e):
    nxt = e.date() + dt.timedelta(days=1)
    return (_quiet(erfa.dat, e.year, e.month, e.day, 0.0)
            != _quiet(erfa.dat, nxt.year, nxt.month, nxt.day, 0.0))


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def _angle(a, b):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b))


def _unit_from_ra_dec(ra, dec):
    return np.array([math.cos(dec) * math.cos(ra), math.cos(dec) * math.sin(ra), math.sin(dec)])


def _R3(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


# ----------------------------------------------------------------------------- time scales

def test_gmst_matches_erfa_gmst82():
    # ERFA stretches leap-second days to 86401 s in dtf2d: leave those days out
    instants = [e for e in _random_instants(250, seed=1) if not _leap_second_day(e)]
    assert len(instants) >= 200
    ours = np.array([ts.gmst(e) for e in instants])
    kernel = np.empty(len(instants))
    ref = np.empty(len(instants))
    for k, e in enumerate(instants):
        jd0, sec = ts.julian_date_split(e)
        kernel[k] = ts.gmst82_rad(jd0, sec)
        # UT1 = UTC here, as in the workbench's default
        d1, d2 = _quiet(erfa.dtf2d, "UTC", e.year, e.month, e.day, e.hour, e.minute,
                        e.second + e.microsecond * 1e-6)
        ref[k] = erfa.gmst82(d1, d2)
    assert np.all((ours >= 0) & (ours < 2 * math.pi))
    assert np.max(np.abs(_wrap(ours - ref))) <= 1e-11
    assert np.max(np.abs(_wrap(kernel - ref))) <= 1e-11
    # the array form agrees with the scalar form
    t = np.array([0.0, 3600.0, 86400.0])
    np.testing.assert_allclose(ts.gmst(instants[0], t),
                               [ts.gmst(instants[0] + dt.timedelta(seconds=x)) for x in t],
                               rtol=0, atol=1e-11)


def test_gmst_at_the_orbit_epochs_matches_reference_note():
    # docs/model.md §8: GMST (IAU 1982) with UT1 − UTC = −0.43 s
    assert math.degrees(ts.gmst(ORBIT_I.epoch_utc, ut1_minus_utc_s=-0.43)) == pytest.approx(171.784170, abs=2e-6)
    assert math.degrees(ts.gmst(ORBIT_II.epoch_utc, ut1_minus_utc_s=-0.43)) == pytest.approx(195.301435, abs=2e-6)


def test_julian_date_matches_erfa_dtf2d():
    worst = 0.0
    n = 0
    for e in _random_instants(250, seed=2):
        if _leap_second_day(e):  # ERFA stretches those days to 86401 s
            continue
        d1, d2 = _quiet(erfa.dtf2d, "UTC", e.year, e.month, e.day, e.hour, e.minute,
                        e.second + e.microsecond * 1e-6)
        worst = max(worst, abs(ts.julian_date(e) - (d1 + d2)))
        jd0, sec = ts.julian_date_split(e)
        assert jd0 == d1 and jd0 % 1.0 == 0.5
        assert abs(sec / 86400.0 - d2) <= 1e-12
        n += 1
    assert n >= 200
    assert worst <= 1e-8


def test_julian_date_known_values():
    assert ts.julian_date("2000-01-01T12:00:00Z") == ts.JD_J2000
    assert ts.julian_date(ORBIT_I.epoch_utc) == pytest.approx(2453050.5759954, abs=1e-7)
    assert ts.julian_date(ORBIT_II.epoch_utc) == pytest.approx(2453064.6029167, abs=1e-7)


def test_moscow_decree_time_is_utc_plus_3h():
    assert ts.utc_from_moscow_decree("2004-02-15 04:49:26") == dt.datetime(2004, 2, 15, 1, 49, 26)
    assert ts.utc_from_moscow_decree("2004-02-29 05:28:12") == dt.datetime(2004, 2, 29, 2, 28, 12)
    assert ts.utc_from_moscow_decree("2004-02-15 04:49:26") == ts.parse_utc(ORBIT_I.epoch_utc)


def test_day_of_year():
    assert ts.day_of_year("2004-01-01T00:00:00Z") == 1
    assert ts.day_of_year("2004-02-29T23:59:59Z") == 60
    assert ts.day_of_year("2004-12-31T12:00:00Z") == 366
    assert ts.day_of_year("2003-12-31T12:00:00Z") == 365
    assert ts.day_of_year(ORBIT_I.epoch_utc) == 46


def test_parse_utc_forms():
    ref = dt.datetime(2004, 2, 15, 1, 49, 26)
    assert ts.parse_utc("2004-02-15T01:49:26Z") == ref
    assert ts.parse_utc("2004-02-15 01:49:26") == ref
    assert ts.parse_utc("2004-02-15T04:49:26+03:00") == ref
    assert ts.parse_utc(np.datetime64("2004-02-15T01:49:26")) == ref
    assert ts.parse_utc(ref) == ref


@pytest.mark.parametrize("bad", ["garbage", "2004-13-45T00:00:00Z", "", 12345, None])
def test_parse_utc_rejects_garbage_naming_epoch(bad):
    with pytest.raises(ValueError, match="epoch"):
        ts.parse_utc(bad)


# ----------------------------------------------------------------------------- Sun

def _erfa_apparent_sun_tod(e):
    """ERFA's apparent geocentric Sun, unit vector, true equator and equinox of date."""
    jd0, sec = ts.julian_date_split(e)
    dat = _quiet(erfa.dat, e.year, e.month, e.day, sec / 86400.0)  # TAI − UTC, s
    tt1, tt2 = jd0, (sec + dat + 32.184) / 86400.0
    pvh, pvb = erfa.epv00(tt1, tt2)
    p = -np.asarray(pvh["p"])                  # Earth → Sun, au (BCRS axes)
    dist = float(np.linalg.norm(p))
    v = np.asarray(pvb["v"]) / erfa.DC          # Earth barycentric velocity / c
    ppr = erfa.ab(p / dist, v, dist, math.sqrt(1.0 - float(v @ v)))
    return erfa.pnm06a(tt1, tt2) @ ppr


def test_meeus_sun_matches_erfa_apparent_sun_to_0p01_deg():
    angles = []
    for e in _random_instants(240, seed=3):
        ra, dec = sun.sun_ra_dec(e)
        assert 0 <= ra < 2 * math.pi and abs(dec) <= math.radians(23.5)
        angles.append(_angle(_unit_from_ra_dec(ra, dec), _erfa_apparent_sun_tod(e)))
    worst = max(angles)
    print(f"Meeus vs ERFA apparent Sun, 1990-2030: max {worst / ARCSEC:.1f} arcsec, "
          f"mean {np.mean(angles) / ARCSEC:.1f} arcsec")
    assert worst <= math.radians(0.01)  # the issue's requirement (Meeus' quoted accuracy)


def _gast(e):
    jd0, sec = ts.julian_date_split(e)
    return ts.gast_rad(jd0, sec)


def test_gast_is_gmst_plus_equation_of_equinoxes():
    # GAST = GMST (IAU 1982) + Δψ cos ε (Meeus' low-accuracy nutation, ~0.5"): against ERFA's eqeq94/gst94
    for e in _random_instants(200, seed=11):
        jd0, sec = ts.julian_date_split(e)
        ee = _wrap(ts.gast_rad(jd0, sec) - ts.gmst82_rad(jd0, sec))
        assert abs(ee) <= 20 * ARCSEC
        assert abs(ee - erfa.eqeq94(jd0, sec / 86400.0)) <= 0.5 * ARCSEC
        assert abs(_wrap(ts.gast_rad(jd0, sec) - erfa.gst94(jd0, sec / 86400.0))) <= 0.5 * ARCSEC


def test_sun_unit_G_is_tod_vector_rotated_by_sidereal_time():
    """s_G = R3(θ) s_TOD with one sidereal time θ for every instant.

    The paper rotates with GMST; sun.py rotates with GAST (paperfix, docs/model.md §3 and §10:
    Meeus' α is true-equinox-of-date, the state vectors were built with GAST), so this checks
    R3(GAST) and that GAST − GMST is only the equation of the equinoxes.
    """
    for e in _random_instants(30, seed=4) + [ts.parse_utc(ORBIT_I.epoch_utc)]:
        ra, dec = sun.sun_ra_dec(e)
        tod = _unit_from_ra_dec(ra, dec)
        s = sun.sun_unit_G(e)
        np.testing.assert_allclose(s, _R3(_gast(e)) @ tod, rtol=0, atol=1e-12)
        # and the GMST-rotated vector differs by no more than |eqeq| (≤ 18")
        assert _angle(s, _R3(ts.gmst(e)) @ tod) <= 18 * ARCSEC
    # time offsets: the same rotation at t_s after the epoch
    t = np.array([0.0, 1234.5, 86400.0])
    s = sun.sun_unit_G(ORBIT_I.epoch_utc, t)
    assert s.shape == (3, 3)
    for k, tk in enumerate(t):
        e = ts.parse_utc(ORBIT_I.epoch_utc) + dt.timedelta(seconds=float(tk))
        ra, dec = sun.sun_ra_dec(ORBIT_I.epoch_utc, tk)
        np.testing.assert_allclose(s[k], _R3(_gast(e)) @ _unit_from_ra_dec(ra, dec),
                                   rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s, axis=1), 1.0, atol=1e-15)


def _density_from_sun_G(sol, t, r):
    """GOST density with the bulge placed from sun_unit_G (Greenwich longitude and latitude of s)."""
    from workbench.environment import atmosphere_gost as gost
    from workbench.dynamics import orbit as orb
    s = sun.sun_unit_G(sol.epoch_utc, t)
    lon, lat = math.atan2(s[1], s[0]), math.asin(s[2])
    p = sol.params
    return gost.density_at_position_nb(r, lon, lat, 0.0, p.doy, p.F107, p.F81,
                                       p.Kp, p.F0, sol.gost_table)


def test_drag_kernel_and_sun_unit_G_use_the_same_sidereal_time():
    """The Sun that places the GOST bulge (orbit RHS, OrbitSolution.density_kg_m3) must be the
    Sun of sun_unit_G (φ, ϑ, attitude): one sidereal time for the whole model."""
    from workbench.dynamics import orbit as orb
    from workbench.dynamics import trajectory
    sol = trajectory.propagate("I", 1200.0, 300.0)
    rho_sol = sol.density_kg_m3()
    rho_sun = np.array([_density_from_sun_G(sol, t, r) for t, r in zip(sol.t_s, sol.r_G_m)])
    np.testing.assert_allclose(rho_sol, rho_sun, rtol=1e-12)
    # the right-hand side itself: the drag term −c0 ρ |v| v gives back ρ
    p_nodrag = replaced(sol.params, drag_on=0.0)
    arrays = (gravity_tables(sol.gravity), sol.gravity.S, sol.gost_table[None, :])
    for t, r, v in zip(sol.t_s, sol.r_G_m, sol.v_G_m_s):
        y = np.concatenate([r, v])
        with_drag, without = np.empty(6), np.empty(6)
        orb.orbit_rhs_nb(t, y, sol.params, *arrays, with_drag)
        orb.orbit_rhs_nb(t, y, p_nodrag, *arrays, without)
        rho_rhs = -(with_drag[3:] - without[3:]) @ v / (sol.params.c0_m2_kg * np.linalg.norm(v) ** 3)
        assert rho_rhs == pytest.approx(_density_from_sun_G(sol, t, r), rel=1e-9)


@pytest.mark.parametrize("orbit, ref", [
    (ORBIT_I, (-0.891627, 0.393426, -0.224094)),
    (ORBIT_II, (-0.822116, 0.552580, -0.137046)),
])
def test_sun_unit_G_matches_reference_note(orbit, ref):
    # the note's vectors: ERFA geometric Sun + GAST; ours: Meeus apparent + GMST (≲ 30")
    ang = _angle(sun.sun_unit_G(orbit.epoch_utc), np.array(ref) / np.linalg.norm(ref))
    assert ang <= math.radians(0.01)


# ----------------------------------------------------------------------------- frames

def _random_angles(rng, n):
    g = rng.uniform(-math.pi, math.pi, n)
    d = rng.uniform(-math.pi, math.pi, n)
    b = rng.uniform(-0.999, 0.999, n) * math.pi / 2
    return g, d, b


def _random_states(rng, n):
    """Near-circular LEO states, Greenwich components, random planes (prograde and retrograde)."""
    r = rng.normal(size=(n, 3))
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    t = rng.normal(size=(n, 3))
    t -= np.einsum("ij,ij->i", t, r)[:, None] * r
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    radius = rng.uniform(6.6e6, 7.2e6, (n, 1))
    v = 7600.0 * t + rng.normal(scale=30.0, size=(n, 3))
    return r * radius, v


def test_dcm_from_angles_is_a_rotation():
    rng = np.random.default_rng(5)
    A = frames.dcm_from_angles(*_random_angles(rng, 200))
    assert A.shape == (200, 3, 3)
    np.testing.assert_allclose(A @ np.swapaxes(A, -1, -2), np.broadcast_to(np.eye(3), A.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(A), 1.0, atol=1e-14)


def test_dcm_from_angles_zero_is_the_paper_rotation():
    # δ + π/2 = π/2 about OX2: x1 = −X3, x2 = X2, x3 = X1
    A = frames.dcm_from_angles(0.0, 0.0, 0.0)
    np.testing.assert_allclose(A, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)


def test_angles_round_trip():
    rng = np.random.default_rng(6)
    g, d, b = _random_angles(rng, 500)
    g2, d2, b2 = frames.angles_from_dcm(frames.dcm_from_angles(g, d, b))
    np.testing.assert_allclose(_wrap(g2 - g), 0.0, atol=1e-9)
    np.testing.assert_allclose(_wrap(d2 - d), 0.0, atol=1e-9)
    np.testing.assert_allclose(b2, b, atol=1e-9)


def test_quasi_inertial_angles_are_orbital_angles_plus_argument_of_latitude():
    """Spec §2: A′ = dcm_GZᵀ dcm_GB is dcm_from_angles(γ, δ + u, β) when A = dcm_from_angles(γ, δ, β)."""
    rng = np.random.default_rng(7)
    n = 100
    r, v = _random_states(rng, n)
    g, d, b = _random_angles(rng, n)
    A = frames.dcm_from_angles(g, d, b)
    GO = frames.dcm_GO(r, v)
    GZ = frames.dcm_GZ(r, v)
    GB = GO @ A                                  # a random body attitude in Greenwich axes
    np.testing.assert_allclose(np.swapaxes(GO, -1, -2) @ GB, A, atol=1e-12)
    u = frames.argument_of_latitude(r, v)
    assert np.all((u >= 0) & (u < 2 * math.pi))
    A_prime = np.swapaxes(GZ, -1, -2) @ GB
    np.testing.assert_allclose(A_prime, frames.dcm_from_angles(g, d + u, b), rtol=0, atol=1e-12)
    # and the angles read back from A′ give δ′ = δ + u
    g2, d2, b2 = frames.angles_from_dcm(A_prime)
    np.testing.assert_allclose(_wrap(d2 - (d + u)), 0.0, atol=1e-9)
    np.testing.assert_allclose(_wrap(g2 - g), 0.0, atol=1e-9)
    np.testing.assert_allclose(b2, b, atol=1e-9)


def test_frames_are_right_handed_and_share_the_normal():
    rng = np.random.default_rng(8)
    r, v = _random_states(rng, 50)
    for M in (frames.dcm_GO(r, v), frames.dcm_GZ(r, v)):
        np.testing.assert_allclose(np.swapaxes(M, -1, -2) @ M, np.broadcast_to(np.eye(3), M.shape), atol=1e-14)
        np.testing.assert_allclose(np.linalg.det(M), 1.0, atol=1e-14)
    GO, GZ = frames.dcm_GO(r, v), frames.dcm_GZ(r, v)
    np.testing.assert_allclose(GO[..., 1], GZ[..., 1], atol=1e-15)  # X2 = Z2
    np.testing.assert_allclose(GO[..., 2], r / np.linalg.norm(r, axis=1, keepdims=True), atol=1e-15)
    # X2 is along r × v_abs, with v_abs = v + ω_E ŷ3 × r
    h = np.cross(r, v + frames.OMEGA_E_RAD_S * np.cross([0.0, 0.0, 1.0], r))
    np.testing.assert_allclose(GO[..., 1], h / np.linalg.norm(h, axis=1, keepdims=True), atol=1e-14)


def test_dcm_GZ_Z3_in_equator_towards_ascending_node():
    rng = np.random.default_rng(9)
    r, v = _random_states(rng, 50)
    Z = frames.dcm_GZ(r, v)
    np.testing.assert_allclose(Z[..., 2, 2], 0.0, atol=1e-15)  # z-component of Z3
    for orbit in (ORBIT_I, ORBIT_II):  # both states are at the ascending node (z = 0, vz > 0)
        r0, v0 = np.array(orbit.r_G_m), np.array(orbit.v_G_m_s)
        assert r0[2] == 0.0 and v0[2] > 0.0
        Z3 = frames.dcm_GZ(r0, v0)[:, 2]
        assert Z3[2] == pytest.approx(0.0, abs=1e-15)
        np.testing.assert_allclose(Z3, r0 / np.linalg.norm(r0), atol=1e-14)
        assert frames.argument_of_latitude(r0, v0) == pytest.approx(0.0, abs=1e-12) or \
            frames.argument_of_latitude(r0, v0) == pytest.approx(2 * math.pi, abs=1e-12)


def test_argument_of_latitude_quarter_orbit():
    # circular equatorial-crossing orbit with Z1 = Z2 × Z3: a quarter turn later u = π/2
    r0, v0 = np.array(ORBIT_I.r_G_m), np.array(ORBIT_I.v_G_m_s)
    Z = frames.dcm_GZ(r0, v0)
    r = np.linalg.norm(r0) * Z[:, 0]
    v_abs = -7660.0 * Z[:, 2]
    v = v_abs - frames.OMEGA_E_RAD_S * np.cross([0.0, 0.0, 1.0], r)
    np.testing.assert_allclose(frames.orbit_normal_G(r, v), Z[:, 1], atol=1e-14)
    assert frames.argument_of_latitude(r, v) == pytest.approx(math.pi / 2, abs=1e-12)


def test_sun_orbit_angle_sign_convention():
    rng = np.random.default_rng(10)
    r, v = _random_states(rng, 20)
    n = frames.orbit_normal_G(r, v)
    X3 = r / np.linalg.norm(r, axis=1, keepdims=True)
    for phi in (-1.2, -0.3, 0.0, 0.4, 1.3):
        # s with s·X2 = sin φ: the X2 < 0 side gives φ < 0
        s = math.sin(phi) * n + math.cos(phi) * X3
        np.testing.assert_allclose(frames.sun_orbit_angle(s, r, v), phi, atol=1e-12)
    assert np.all(frames.sun_orbit_angle(-n, r, v) == pytest.approx(-math.pi / 2))
    assert np.all(frames.sun_orbit_angle(n, r, v) == pytest.approx(math.pi / 2))


@pytest.mark.parametrize("orbit, phi_deg, tol_deg", [(ORBIT_I, -64.14, 0.01), (ORBIT_II, -4.72, 0.01)])
def test_phi_at_the_epochs(orbit, phi_deg, tol_deg):
    # docs/model.md §8: with the Meeus Sun φ = −64.1410° (I) and −4.7257° (II)
    s = sun.sun_unit_G(orbit.epoch_utc)
    phi = frames.sun_orbit_angle(s, np.array(orbit.r_G_m), np.array(orbit.v_G_m_s))
    assert math.degrees(float(phi)) == pytest.approx(phi_deg, abs=tol_deg)

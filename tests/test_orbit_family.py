"""The orbit family (workbench/study/orbit_family.py) against the independent reconstruction of orbits I
and II, the numbers of that reconstruction (docs/model.md §8, §13) and the SGP4 history of the real
ISS plane in February 2004 (docs/model.md §13)."""
import datetime as dt
import math

import numpy as np
import pytest

from workbench.dynamics import frames
from workbench import orbit_family as f
from workbench import ORBIT_I, ORBIT_II

OBLIQUITY_DEG = 23.44  # of the ecliptic, 2004 (23.438°)


def test_mean_orbit_numbers_agree_with_the_reconstruction():
    m = f.mean_orbit()
    # docs/model.md §8: 220 revolutions, 5508.7545 s, mean a 6745.10 km, i = 51.648°
    assert m["node_period_s"] == pytest.approx(5508.7545, abs=1e-4)
    assert m["a_mean_m"] == pytest.approx(6745.10e3, abs=50.0)
    assert math.degrees(m["inc_rad"]) == pytest.approx(51.648, abs=1e-4)
    assert m["r0_m"] == pytest.approx(6745929.0, abs=0.1)
    assert m["v0_m_s"] == pytest.approx(7690.1339, abs=1e-3)
    # the analytic J2 rate of the reconstruction: −5.0832°/day; the real ISS plane's mean rate
    # from two TLEs (10 March – 6 May 2004): −5.0904°/day
    rate = math.degrees(m["raan_rate_rad_s"]) * 86400
    assert rate == pytest.approx(-5.0832, abs=5e-4)
    assert rate == pytest.approx(-5.0904, rel=3e-3)
    assert m["J2"] == pytest.approx(1.0826267e-3, rel=1e-7)  # EGM96


def test_family_is_orbit_I_at_its_epoch():
    r, v = f.state_vectors(ORBIT_I.epoch_utc)
    assert np.linalg.norm(r - ORBIT_I.r_G_m) < 1e-3
    assert np.linalg.norm(v - ORBIT_I.v_G_m_s) < 1e-3
    s = f.family_state(ORBIT_I.epoch_utc)
    assert s.epoch_utc == "2004-02-15T01:49:26Z"
    assert s.phi_deg == pytest.approx(-64.14, abs=0.005)


def test_family_reproduces_orbit_II_within_the_J2_approximation():
    # The reconstruction's analytic J2 regression over the 14.027 days: +0.031° in Ω against
    # orbit II's own reconstruction (docs/model.md §13).  At the node that is r0·ΔΩ along the
    # equator, plus the decay the family leaves out (orbit II's node radius is 1.14 km lower):
    # bound = hypot(r0·0.032°, 1.142 km) = 3.94 km; speed: v0·0.032° = 4.3 m/s.
    d_raan = math.degrees(f.raan_rad(ORBIT_II.epoch_utc) - f.node_elements(ORBIT_II)[3])
    assert d_raan == pytest.approx(0.031, abs=0.001)
    r, v = f.state_vectors(ORBIT_II.epoch_utc)
    r0 = 6745929.0
    bound_m = math.hypot(r0 * math.radians(0.032), 6745929.0 - 6744787.4)
    err_r = np.linalg.norm(r - ORBIT_II.r_G_m)
    assert err_r < bound_m
    assert err_r > 0.9 * r0 * math.radians(0.030)  # the error is the regression's, not something else
    assert np.linalg.norm(v - ORBIT_II.v_G_m_s) < 7690.1 * math.radians(0.032)
    # φ at orbit II: the reconstruction's analytic J2 gives Δφ = −0.024° against the paper's −4.72°
    phi = f.phi_deg(ORBIT_II.epoch_utc)
    phi_II = float(np.degrees(frames.sun_orbit_angle(
        f.sun_unit_G(ORBIT_II.epoch_utc), np.array(ORBIT_II.r_G_m), np.array(ORBIT_II.v_G_m_s))))
    assert phi - phi_II == pytest.approx(-0.024, abs=0.003)
    assert phi == pytest.approx(-4.72, abs=0.024 + 0.011)  # + the Meeus Sun's 0.008° at II


def test_phi_history_of_the_real_ISS_plane_in_february_2004():
    # SGP4 from the ISS TLE of 2004-03-10 (docs/model.md §13): φ has a minimum of −64.96° on
    # 13.8 February and rises through zero on 1 March at about 01:40 UTC.
    t0 = dt.datetime(2004, 2, 12)
    ts = [t0 + dt.timedelta(minutes=20 * k) for k in range(3 * 72)]
    phi = np.array([f.phi_deg(t) for t in ts])
    k = int(np.argmin(phi))
    assert phi[k] == pytest.approx(-64.96, abs=0.05)
    assert (ts[k] - dt.datetime(2004, 2, 13, 19, 12)).total_seconds() / 86400 == pytest.approx(0, abs=0.25)
    t1 = dt.datetime(2004, 3, 1)
    ts = [t1 + dt.timedelta(minutes=5 * k) for k in range(12 * 4)]
    phi = np.array([f.phi_deg(t) for t in ts])
    cross = np.nonzero((phi[:-1] < 0) & (phi[1:] >= 0))[0]
    assert len(cross) == 1
    assert (ts[cross[0]] - dt.datetime(2004, 3, 1, 1, 40)).total_seconds() == pytest.approx(0, abs=1800)


def test_phi_goes_through_its_yearly_cycle():
    # |φ| <= i + ε (the Sun's declination reaches ±ε, the orbit normal is i from the pole); over a
    # year Ω − α turns at |Ω̇| + α̇ ≈ 5.08 + 0.986 °/day: a 59.3-day cycle, two zeros each,
    # so about 366/59.3·2 = 12.3 sign changes in 2004.
    inc = math.degrees(f.mean_orbit()["inc_rad"])
    ts = [dt.datetime(2004, 1, 1) + dt.timedelta(hours=12 * k) for k in range(2 * 366)]
    phi = np.array([f.phi_deg(t) for t in ts])
    assert phi.max() <= inc + OBLIQUITY_DEG and phi.min() >= -(inc + OBLIQUITY_DEG)
    assert phi.max() > inc + OBLIQUITY_DEG - 3.0 and phi.min() < -(inc + OBLIQUITY_DEG - 3.0)
    changes = int(np.sum(np.diff(np.sign(phi)) != 0))
    assert changes in (12, 13)


def test_argument_of_latitude_places_the_satellite_on_the_same_plane():
    ep = "2004-07-01T12:00:00Z"
    r0, v0 = f.state_vectors(ep, 0.0)
    r, v = f.state_vectors(ep, 90.0)
    n0 = frames.orbit_normal_G(r0, v0)
    n = frames.orbit_normal_G(r, v)
    np.testing.assert_allclose(n, n0, atol=1e-12)
    inc = f.mean_orbit()["inc_rad"]
    assert r[2] == pytest.approx(f.mean_orbit()["r0_m"] * math.sin(inc), rel=1e-12)  # the northmost point
    v_abs = frames.absolute_velocity_G(r, v)
    assert abs(r @ v_abs) / (np.linalg.norm(r) * np.linalg.norm(v_abs)) < 1e-14  # circular: no radial speed
    assert math.degrees(frames.argument_of_latitude(r, v)) == pytest.approx(90.0, abs=1e-9)


def test_bad_epochs_and_angles_are_named():
    with pytest.raises(ValueError, match="u_deg=400"):
        f.family_state("2004-01-01", u_deg=400)
    with pytest.raises(ValueError, match="epoch='2004-13-01'"):
        f.family_state("2004-13-01")
    with pytest.raises(ValueError, match="epoch='2200-01-01'.*2100"):    # past the time models' range
        f.family_state("2200-01-01")
    with pytest.raises(ValueError, match="1950..2100"):                   # before the family's
        f.family_state("1920-01-01")


def test_orbit_family_imports_no_top_layer_library():
    import subprocess
    import sys
    code = ("import sys, workbench.study.orbit_family\n"
            "print(sorted(x for x in ('rerun', 'pandas', 'matplotlib') if x in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

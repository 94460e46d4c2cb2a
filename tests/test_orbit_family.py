"""The orbit family (workbench/study/orbit_family.py) against the independent reconstruction of orbits I
and II, the numbers of that reconstruction (docs/model.md §8, §13) and the SGP4 history of the real
ISS plane in February 2004 (docs/model.md §13)."""
import datetime as dt
import math

import numpy as np
from pathlib import Path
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


def test_fixed_family_reproduces_orbit_II_within_the_J2_approximation():
    # The reconstruction's analytic J2 regression over the 14.027 days: +0.031° in Ω against
    # orbit II's own reconstruction (docs/model.md §13).  At the node that is r0·ΔΩ along the
    # equator, plus the decay the family leaves out (orbit II's node radius is 1.14 km lower):
    # bound = hypot(r0·0.032°, 1.142 km) = 3.94 km; speed: v0·0.032° = 4.3 m/s.
    d_raan = math.degrees(f.raan_rad(ORBIT_II.epoch_utc, "fixed") - f.node_elements(ORBIT_II)[3])
    assert d_raan == pytest.approx(0.031, abs=0.001)
    r, v = f.state_vectors(ORBIT_II.epoch_utc, family="fixed")
    r0 = 6745929.0
    bound_m = math.hypot(r0 * math.radians(0.032), 6745929.0 - 6744787.4)
    err_r = np.linalg.norm(r - ORBIT_II.r_G_m)
    assert err_r < bound_m
    assert err_r > 0.9 * r0 * math.radians(0.030)  # the error is the regression's, not something else
    assert np.linalg.norm(v - ORBIT_II.v_G_m_s) < 7690.1 * math.radians(0.032)
    # φ at orbit II: the reconstruction's analytic J2 gives Δφ = −0.024° against the paper's −4.72°
    phi = f.phi_deg(ORBIT_II.epoch_utc, "fixed")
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


# --- issue 18.3: the station's real height and node through 2004 ------------------------------

DATA = Path(__file__).parent / "data"


def element_sets():
    import csv
    with open(DATA / "iss-2004-element-sets.csv") as fh:
        return [{k: (v if k == "epoch_yyddd" else float(v)) for k, v in row.items()} for row in csv.DictReader(fh)]


def tle_pairs():
    lines = [ln.strip() for ln in (DATA / "iss-2004.tle").read_text().splitlines() if ln.strip()]
    return [lines[k:k + 2] for k in range(0, len(lines), 2)]


def inertial_raan_deg(r_G, v_G, utc):
    """Ω (true of date) of the osculating plane of Greenwich states at UTC instants (numpy arrays)."""
    out = []
    for r, v, t in zip(r_G, v_G, utc):
        h = np.cross(r, frames.absolute_velocity_G(r, v))
        out.append(math.degrees(math.atan2(h[0], -h[1]) + f.gast(str(t) + "Z")))
    return np.unwrap(np.radians(out)) * 180 / math.pi


def test_element_sets_in_the_code_are_the_published_ones():
    sets = element_sets()
    assert len(f.ISS_2004_ELEMENT_SETS) == len(sets) == 5
    for (ep, inc, raan, e, n), row in zip(f.ISS_2004_ELEMENT_SETS, sets):
        assert (ep, inc, raan, e, n) == (row["epoch_yyddd"], row["inc_deg"], row["raan_deg"], row["ecc"],
                                         row["mean_motion_rev_day"])
        # SGP4's mean a from n against the table's mean height (0.1 km)
        assert f.sgp4_mean_a_km(n, inc, e) - 6378.137 == pytest.approx(row["mean_height_km"], abs=0.06)
    for l1, l2 in tle_pairs():
        assert any(l1[18:32] == ep for ep, *_ in f.ISS_2004_ELEMENT_SETS)


def test_station_family_node_and_height_at_each_element_set():
    # At each set's epoch the family's node is the set's and its mean height the set's (table)
    for row in element_sets():
        ep = f.tle_epoch_iso(row["epoch_yyddd"])
        d = (f.raan_rad(ep) * 180 / math.pi - row["raan_deg"] + 180) % 360 - 180
        assert d == pytest.approx(0, abs=1e-6), row
        assert f.mean_height_km(ep) == pytest.approx(row["mean_height_km"], abs=0.06), row
    # the real station sank from 369 to 353 km; GOST's density at 352.7 km is 1.39× that at 367 km
    assert f.mean_height_km("2004-12-31T00:28:01Z") - f.mean_height_km("2004-01-05T12:28:09Z") == pytest.approx(-16.3, abs=0.2)


def test_station_family_against_sgp4_of_the_element_sets():
    # Independent: SGP4 (satkit) from each published element set, over one revolution from its
    # epoch, against the family member at that epoch propagated by the workbench's own orbit model:
    # the mean radius within 0.3 km and the mean osculating node within 0.05°.
    sk = pytest.importorskip("satkit")
    from workbench.dynamics import trajectory as tr
    for l1, l2 in tle_pairs():
        tle = sk.TLE.from_lines([l1, l2])[0]
        ep = f.tle_epoch_iso(l1[18:32])
        member = f.family_state(ep)
        P = f.node_period_s(ep)
        t = np.arange(0.0, P, 20.0)
        p, v = sk.sgp4(tle, [tle.epoch + sk.duration.from_seconds(float(x)) for x in t])
        r_sgp4 = np.linalg.norm(p, axis=1).mean() / 1e3 - 6378.137
        h = np.cross(p, v)
        raan_sgp4 = np.degrees(np.unwrap(np.arctan2(h[:, 0], -h[:, 1]))).mean()   # TEME
        sol = tr.propagate(member, P, 20.0)
        keep = sol.t_s < P
        r_fam = np.linalg.norm(sol.r_G_m[keep], axis=1).mean() / 1e3 - 6378.137
        raan_fam = inertial_raan_deg(sol.r_G_m[keep], sol.v_G_m_s[keep], sol.utc[keep]).mean()
        assert r_fam == pytest.approx(r_sgp4, abs=0.3), (ep, r_fam, r_sgp4)
        assert (raan_fam - raan_sgp4 + 180) % 360 - 180 == pytest.approx(0, abs=0.05), (ep, raan_fam, raan_sgp4)


def test_station_family_passes_through_orbits_I_and_II():
    for orb in (ORBIT_I, ORBIT_II):
        r, v = f.state_vectors(orb.epoch_utc)
        assert np.linalg.norm(r - orb.r_G_m) < 1.0          # m
        assert np.linalg.norm(v - orb.v_G_m_s) < 0.01       # m/s
    # the nodal rates between the sets match J2's to <= 0.2 % (the residual spread between anchors)
    A = f.station_anchors()
    for (e0, a0, r0, _), (e1, a1, r1, _) in zip(A[:-1], A[1:]):
        span = f.elapsed_s(e1, e0)
        reg = f._regressed(r0, a0, a1, span) - r0
        resid = (r1 - r0 - reg + math.pi) % (2 * math.pi) - math.pi
        assert abs(resid / reg) < 2e-3


def test_fixed_family_drifts_from_the_real_station_by_december():
    # the reference numbers: by 31 Dec the fixed family's node is +5.35° off the element set's
    ep = f.tle_epoch_iso("04366.01945963")
    d = (f.raan_rad(ep, "fixed") - f.raan_rad(ep)) * 180 / math.pi
    assert (d + 180) % 360 - 180 == pytest.approx(5.35, abs=0.05)
    assert f.mean_height_km(ep, "fixed") == pytest.approx(366.97, abs=0.01)
    assert f.phi_deg(ep, "fixed") - f.phi_deg(ep) == pytest.approx(-2.2, abs=0.1)


def test_height_axis_scales_the_node_state():
    ep = "2004-07-01T00:00:00Z"
    for h in (350.0, 365.0, 380.0):
        assert f.mean_height_km(ep, height_km=h) == pytest.approx(h, abs=1e-9)
        # the station's plane, another height
        assert f.raan_rad(ep, height_km=h) == pytest.approx(f.raan_rad(ep), abs=1e-12)
    r350, _ = f.node_state(ep, height_km=350.0)
    r380, _ = f.node_state(ep, height_km=380.0)
    assert np.linalg.norm(r380) - np.linalg.norm(r350) == pytest.approx(30e3 * 6745929.0 / 6745103.0, rel=1e-6)
    with pytest.raises(ValueError, match="height_km=90"):
        f.family_state(ep, height_km=90.0)
    with pytest.raises(ValueError, match="family='real'"):
        f.family_state(ep, family="real")


# --- issue 18.4: u is an along-track phase ------------------------------------------------------

@pytest.mark.parametrize("u", [90.0, 200.0, -45.0])
def test_u_is_an_along_track_phase_of_the_same_orbit(u):
    # The member at phase u flies the same orbit as u = 0: over one revolution from the epoch its
    # mean radius within 100 m and its mean φ within 0.01° of u = 0's (before: +12 km at u = 90°).
    from workbench.dynamics import trajectory as tr
    ep = "2004-07-01T12:00:00Z"
    P = f.node_period_s(ep)
    out = {}
    for uu in (0.0, u):
        s = f.family_state(ep, u_deg=uu)
        sol = tr.propagate(s, P, 10.0)
        keep = sol.t_s < P
        out[uu] = (np.linalg.norm(sol.r_G_m[keep], axis=1).mean(), np.degrees(sol.phi_rad()[keep]).mean(),
                   s.phi_deg, math.degrees(frames.argument_of_latitude(np.array(s.r_G_m), np.array(s.v_G_m_s))))
    assert out[u][0] - out[0.0][0] == pytest.approx(0, abs=100.0)
    assert out[u][1] - out[0.0][1] == pytest.approx(0, abs=0.01)
    assert out[u][2] == out[0.0][2]                       # the epoch's φ (the mean plane) is u's too
    assert (out[u][3] - u + 180) % 360 - 180 == pytest.approx(0, abs=0.2)   # it is at phase u

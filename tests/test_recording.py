"""Rerun recordings: bit-exact round trip on both timelines, the embedded blueprint, atomic writes."""
import numpy as np
import pytest
import rerun as rr

from workbench import recording
from workbench.simulate import preset, simulate

# one worker runs this module, so its module-scoped runs are computed once (pytest-xdist)
pytestmark = pytest.mark.xdist_group("recording")


@pytest.fixture(scope="module")
def runs():
    return [simulate(preset("I", "solar", duration_s=7000.0)), simulate(preset("II", "solar", duration_s=7000.0))]


@pytest.fixture(scope="module")
def rrd(runs, tmp_path_factory):
    return recording.write_recording(tmp_path_factory.mktemp("rec") / "solar.rrd", runs, "solar_test")


ENTITIES = {
    "angles": ["gamma_deg", "delta_prime_deg", "beta_deg", "theta_deg"],
    "omega": ["omega1_deg_s", "omega2_deg_s", "omega3_deg_s"],
    "b": ["b1_m_s2", "b2_m_s2", "b3_m_s2"], "b/norm": ["b_norm_m_s2"],
    "H": ["H1_Nms", "H2_Nms", "H3_Nms"], "H/norm": ["H_norm_Nms"],
    "H_dot": ["Hdot1_Nm", "Hdot2_Nm", "Hdot3_Nm"], "H_dot/norm": ["Hdot_norm_Nm"],
}


@pytest.mark.parametrize("entity", sorted(ENTITIES))
@pytest.mark.parametrize("k", [0, 1])
def test_round_trip_bit_exact_on_both_timelines(runs, rrd, entity, k):
    run = runs[k]
    prefix = recording.run_prefix(run)
    t_ns, values = recording.read_scalars(rrd, f"{prefix}/{entity}", timeline="t")
    assert np.array_equal(t_ns, np.round(run.t_s * 1e9).astype(np.int64))
    assert np.array_equal(values, run.df[ENTITIES[entity]].to_numpy())   # bit for bit
    utc_ns, values_utc = recording.read_scalars(rrd, f"{prefix}/{entity}", timeline="utc")
    assert np.array_equal(utc_ns, run.df["utc"].to_numpy().astype("datetime64[ns]").astype(np.int64))
    assert np.array_equal(values_utc, values)


def test_one_recording_shared_by_both_orbits(rrd):
    recs = rr.chunk.RrdReader(str(rrd)).recordings()
    assert [(r.application_id, r.recording_id) for r in recs] == [(recording.APP_ID, "solar_test")]


def test_embedded_blueprint_has_the_paper_layout(runs, rrd):
    views = recording.blueprint_views(rrd)
    names = {v["name"] for v in views}
    for run in runs:
        t = recording.run_title(run)
        for panel in ("γ, δ′, β, ϑ (deg)", "ω (deg/s)", "b, |b| (m/s²)", "H, |H| (N·m·s)", "Ḣ, |Ḣ| (N·m)"):
            assert f"{t}: {panel}" in names
        assert f"{t}: attitude in the orbital frame" in names
        assert f"{t}: hodograph of b (µm/s², body axes)" in names
    ts = [v for v in views if v["class"] == "TimeSeries"]
    whole = [v for v in ts if "revolution" not in v["name"]]
    assert len(whole) == 2 * 5 + 2 and all(v["full_range"] for v in whole)   # whole run, not ±30 s
    for part in ("— first revolution", "— after the first revolution"):  # the paper's а/б, в/г
        assert sum(v["name"].endswith(part) for v in ts) == 2 * 5
    assert {v["class"] for v in views} >= {"TimeSeries", "3D", "TextDocument"}


def test_parameters_document_is_stored(runs, rrd):
    doc = recording.parameters_document(runs[0])
    assert '"xi_1_s": 0.2' in doc and "rerun-sdk" in doc
    chunks = list(rr.chunk.RrdReader(str(rrd)).stream().filter(
        content=f"{recording.run_prefix(runs[0])}/parameters"))
    assert chunks


def test_failed_write_keeps_the_previous_file(runs, tmp_path):
    path = recording.write_recording(tmp_path / "r.rrd", runs[:1], "first")
    before = path.read_bytes()

    class Boom(Exception):
        pass

    orig = recording.log_run

    def failing(rec, run, prefix=None):
        orig(rec, run, prefix)
        raise Boom

    recording.log_run = failing
    try:
        with pytest.raises(Boom):
            recording.write_recording(path, runs, "second")
    finally:
        recording.log_run = orig
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.rrd"]   # no temporary left behind


def test_run_prefix_names_variants():
    r = simulate(preset("II", "orbital", duration_s=600.0, orbital_signs=(1, -1), xi_1_s=0.01,
                        step_first_rev_s=10.0))
    assert recording.run_prefix(r) == "/orbit_II/orbital/x1_plusX3_x2_minusX2/xi_0.01"
    r = simulate(preset("I", "solar", duration_s=600.0, printed_law_8=True, aero=False,
                        step_first_rev_s=10.0))
    assert recording.run_prefix(r) == "/orbit_I/solar/printed_law_8/no_aero"

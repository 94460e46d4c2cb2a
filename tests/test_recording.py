"""Rerun recordings: bit-exact round trip on both timelines, the embedded blueprint read back
(y ranges, one scale per quantity for both orbits, units in titles), atomic writes."""
import math
import re

import numpy as np
import pytest
import rerun as rr
from scipy.spatial.transform import Rotation

from workbench import claims
from workbench import recording
from workbench import preset, simulate

# one worker runs this module, so its module-scoped runs are computed once (pytest-xdist)
pytestmark = pytest.mark.xdist_group("recording")
# the recording's series, in entity order, as run.df columns and the factor to the logged unit
COLUMNS = (["gamma_deg", "delta_prime_deg", "beta_deg", "theta_deg", "omega1_deg_s", "omega2_deg_s", "omega3_deg_s"]
           + ["b1_m_s2", "b2_m_s2", "b3_m_s2", "b_norm_m_s2"]
           + ["H1_Nms", "H2_Nms", "H3_Nms", "H_norm_Nms", "Hdot1_Nm", "Hdot2_Nm", "Hdot3_Nm", "Hdot_norm_Nm"])
UNITS = ["deg"] * 4 + ["deg/s"] * 3 + ["µm/s²"] * 4 + ["N·m·s"] * 4 + ["N·m"] * 4
FACTOR = np.array([1.0] * 7 + [1e6] * 4 + [1.0] * 8)        # b: m/s² -> µm/s²


@pytest.fixture(scope="module")
def runs():
    return [simulate(preset("I", "solar", duration_s=9000.0)), simulate(preset("II", "solar", duration_s=9000.0))]


@pytest.fixture(scope="module")
def transients(runs):
    return [claims.metrics(r)["transient_s"] for r in runs]   # the claims' own measurement


@pytest.fixture(scope="module")
def rrd(runs, tmp_path_factory):
    return recording.write_recording(tmp_path_factory.mktemp("rec") / "solar.rrd", runs, "solar_test")


@pytest.fixture(scope="module")
def views(rrd):
    return recording.blueprint_views(rrd)


def _expected(run):
    return run.df[COLUMNS].to_numpy() * FACTOR


@pytest.mark.parametrize("k", [0, 1])
def test_round_trip_bit_exact_on_both_timelines(runs, rrd, k):
    run = runs[k]
    prefix = recording.run_prefix(run)
    t_ns, values = recording.read_scalars(rrd, f"{prefix}/series", timeline="t")
    assert np.array_equal(t_ns, np.round(run.t_s * 1e9).astype(np.int64))
    assert np.array_equal(values, _expected(run))   # bit for bit (b scaled by exactly 1e6)
    utc_ns, values_utc = recording.read_scalars(rrd, f"{prefix}/series", timeline="utc")
    assert np.array_equal(utc_ns, run.df["utc"].to_numpy().astype("datetime64[ns]").astype(np.int64))
    assert np.array_equal(values_utc, values)
    t_phi, phi = recording.read_scalars(rrd, f"{prefix}/phi")
    assert np.all(np.diff(t_phi)[:-1] >= 59e9) and t_phi[-1] == t_ns[-1]   # a minute apart, and the end
    assert np.array_equal(phi[:, 0], run.df["phi_deg"].to_numpy()[np.searchsorted(t_ns, t_phi)])


def test_an_angle_near_180_is_drawn_without_its_jump():
    t = np.linspace(0, 1, 1000)
    true = 180.0 + 0.03 * np.sin(40 * t)                      # δ of the orbital mode, deg
    wrapped = (true + 180.0) % 360.0 - 180.0                  # as the table stores it: ±180° jumps
    assert np.ptp(wrapped) > 359
    np.testing.assert_allclose(recording._unwrap_180(wrapped), true, atol=1e-9)
    solar = -150.0 + 5 * t                                     # no jump: left alone
    assert np.array_equal(recording._unwrap_180(solar), solar)


def test_one_recording_shared_by_both_orbits(rrd):
    recs = rr.chunk.RrdReader(str(rrd)).recordings()
    assert [(r.application_id, r.recording_id) for r in recs] == [(recording.application_id("solar_test"), "solar_test")]


def test_each_kind_of_recording_has_its_own_application_id(rrd, three, tmp_path):
    """The viewer keeps one blueprint per application id: two recordings opened together
    (``rerun a.rrd b.rrd``) each show their own layout only if their application ids differ
    (tools/viewer_check.py opens every kind together and checks the layouts in the viewer)."""
    ids = [rr.chunk.RrdReader(str(p)).recordings()[0].application_id for p in (rrd, three[1])]
    assert ids[0] != ids[1] and all(i.startswith(recording.APP_ID) for i in ids)
    # a notebook's recording id comes from its title: Rerun keeps the id as given (it renames an id
    # that is no entry name, such as one with "." or "ξ", and warns)
    odd = recording.application_id("ξ sweep (orbit I), v1.2")
    path = tmp_path / "odd.rrd"
    with rr.RecordingStream(odd, recording_id="odd") as rec:
        rec.save(str(path))
        rec.log("/x", rr.Scalars(1.0))
    assert rr.chunk.RrdReader(str(path)).recordings()[0].application_id == odd


def _shown(view, runs):
    """(run index, series index) of every series a time-series view draws, from the blueprint."""
    out = []
    for k, run in enumerate(runs):
        path = f"{recording.run_prefix(run)}/series"
        if not any(path in c for c in view["contents"]) and view["origin"] != path:
            continue
        mask = view["visible"].get(path, [True] * len(COLUMNS))
        out += [(k, i) for i, v in enumerate(mask) if v]
    return out


def _window(view, run, transient):
    tab, t = view["tab"], run.t_s                  # the window is named by the view's tab
    if tab.startswith("whole run"):
        return t >= transient
    if tab[0] in "аб":
        return (t >= transient) & (t < run.rev_s)
    if tab[0] in "вг":
        return t >= run.rev_s
    return None


def _series_views(views):
    return [v for v in views if v["class"] == "TimeSeries"]


def _partner_key(view, runs):
    # the same quantity in the same tab; the notes (start-up peak, max|b|) are per run
    return view["tab"], re.sub(r";.*$", "", view["name"])


def test_steady_views_have_a_y_range_that_fits_their_data(runs, transients, views):
    by_key = {}
    for v in _series_views(views):
        by_key.setdefault(_partner_key(v, runs), []).append(v)
    checked = 0
    for v in _series_views(views):
        if v["tab"] == "transient":
            assert v["y_range"] is None, v["name"]           # the transient keeps the automatic range
            continue
        assert v["y_range"] is not None, v["name"]
        lo, hi = v["y_range"]
        shown = _shown(v, runs)
        if not shown:                                         # φ, on its own entity
            assert v["name"].startswith("φ"), v["name"]
            continue
        vals = np.concatenate([_expected(runs[k])[_window(v, runs[k], transients[k]), i] for k, i in shown])
        assert lo <= vals.min() and vals.max() <= hi, v["name"]
        # a range the two orbits' views share is measured against both orbits' data, a shared
        # extent (levels far apart) against the larger variation
        extent = max(np.ptp(vals), 1e-3 * abs(vals).max())
        for w in by_key[_partner_key(v, runs)]:
            if w is v:
                continue
            other = np.concatenate([_expected(runs[k])[_window(w, runs[k], transients[k]), i]
                                    for k, i in _shown(w, runs)])
            if w["y_range"] == v["y_range"]:
                extent = np.ptp(np.concatenate([vals, other]))
            else:
                extent = max(extent, np.ptp(other))
        assert hi - lo <= 4.5 * extent, v["name"]               # the data fill it
        checked += 1
    assert checked >= 50


def test_no_view_mixes_scales_more_than_100x(runs, transients, views):
    for v in _series_views(views):
        if v["y_range"] is None or not _shown(v, runs):
            continue
        spans = [np.ptp(_expected(runs[k])[_window(v, runs[k], transients[k]), i]) for k, i in _shown(v, runs)]
        assert max(spans) <= 100 * min(spans), v["name"]


def test_both_orbits_share_each_quantitys_scale(runs, views):
    by_quantity = {}
    for v in _series_views(views):
        if v["tab"] != "transient" and not v["tab"].startswith("whole run"):
            by_quantity.setdefault(_partner_key(v, runs), []).append(v)
    pairs = list(by_quantity.values())
    assert len(pairs) >= 15
    shared = 0
    for vs in pairs:
        assert len(vs) == 2, vs[0]["name"]
        (a0, b0), (a1, b1) = vs[0]["y_range"], vs[1]["y_range"]
        # one range, or (levels far apart: γ at −154° and −94°) one extent about each run's level
        assert (a0, b0) == (a1, b1) or (math.isclose(b0 - a0, b1 - a1, rel_tol=1e-9) and (b0 < a1 or b1 < a0)), \
            vs[0]["name"]
        shared += (a0, b0) == (a1, b1)
    assert shared >= len(pairs) // 2


def test_every_view_title_carries_a_unit(views):
    unit = re.compile(r"\((deg|deg/s|µm/s²|N·m·s|N·m)\)")
    for v in _series_views(views):
        assert unit.search(v["name"]), v["name"]
    for v in views:
        if v["class"] == "3D":
            assert "µm/s²" in v["name"] or "(m" in v["name"], v["name"]


def test_blueprint_has_the_papers_windows_and_a_comparison(runs, views):
    tabs = {v["tab"] for v in views}
    later = sorted(t for t in tabs if t[:3] in ("в: ", "г: "))        # named by the window: its own test
    assert len(later) == 2 and later[0][3:] == later[1][3:], later
    assert {"а: first revolution", "б: first revolution", "transient"} <= tabs
    for r in runs:
        series = f"{recording.run_prefix(r)}/series"
        for tab in ("а: first revolution", "б: first revolution", *later, "transient"):
            assert any(v["origin"] == series for v in _series_views(views) if v["tab"] == tab), (r, tab)
            head = [v for v in views if v["tab"] == tab and v["class"] == "StateTimeline"
                    and v["origin"].startswith(recording.run_prefix(r))]
            assert head and head[0]["name"].startswith(recording.run_title(r)), tab   # the column's head
        assert any(v["origin"] == f"{recording.run_prefix(r)}/hodograph" for v in views)
    compare = [v for v in _series_views(views) if v["tab"].startswith("whole run")]
    assert len(compare) == len(COLUMNS) + 1                      # every quantity and φ
    for v in compare:
        assert v["full_range"] and len(_shown(v, runs)) in (0, 2)   # φ lives on its own entity
    b_norm = COLUMNS.index("b_norm_m_s2")
    b_first = [v for v in _series_views(views) if v["tab"].startswith("а") and any(
        m[b_norm] for m in v["visible"].values() if len(m) == len(COLUMNS))]
    assert len(b_first) == 2 and all("off scale" in v["name"] and "µg" in v["name"] for v in b_first)
    assert {v["class"] for v in views} >= {"TimeSeries", "3D", "TextDocument", "StateTimeline"}


UNIT_S = {"s": 1.0, "min": 60.0, "h": 3600.0, "day": 86400.0, "days": 86400.0}


def _tab_names(runs):
    return [c.name for c in recording.blueprint_for(runs).root_container.contents]


def _named_lengths_s(name):
    """The window lengths a tab name states ("в: next 2–29.9 days" -> (2 d, 29.9 d)), s."""
    m = re.fullmatch(r"[вг]: next ([0-9.]+) ?(s|min|h|days?)?(?:–([0-9.]+))? (s|min|h|days?)", name)
    assert m, name
    hi = float(m[3] or m[1]) * UNIT_S[m[4]]
    return float(m[1]) * UNIT_S[m[2] or m[4]], hi


def test_later_tabs_name_the_window_they_show(runs):
    """в, г show t from one revolution to the end (``_window``): their tabs say how long that is,
    to the 3 digits printed, for the paper's run (one revolution + 2 days: the paper's "following
    two days"), a 30-day run, both in one recording, and the 2.5-h runs of this module."""
    paper = simulate(preset("I", "solar"))
    month = simulate(preset("II", "solar", duration_s=30 * 86400.0, step_after_s=600.0))   # cheap: 600 s

    def later(name_list):
        return [n for n in name_list if n[:3] in ("в: ", "г: ")]

    assert later(_tab_names([paper])) == ["в: next 2 days", "г: next 2 days"]
    for group in ([month], [paper, month], runs, [runs[0], paper]):
        names = later(_tab_names(group))
        assert [n[0] for n in names] == ["в", "г"] and names[0][3:] == names[1][3:], names
        lengths = [float(r.t_s[-1]) - r.rev_s for r in group]       # what the views of в, г span
        lo, hi = _named_lengths_s(names[0])
        assert math.isclose(lo, min(lengths), rel_tol=5e-3) and math.isclose(hi, max(lengths), rel_tol=5e-3), \
            (names, lengths)
    assert later(_tab_names([month]))[0] == "в: next 29.9 days"        # 30 d − 5520 s
    assert later(_tab_names([paper, month]))[0] == "в: next 2–29.9 days"
    assert later(_tab_names([runs[0], paper]))[0] == "в: next 58 min–2 days"
    from workbench.output import figures, style
    for lengths in ([0.0], [59.94, 3599.0], [3599.0, 86399.0 * 29.9], [59.9, 1e8], [-1.0, 2e5]):  # the longest
        text = f"в: next {figures.window_length_text(lengths)}"
        assert len(text) <= style.TAB_CHARS and "e+" not in text, text


def test_phases_on_the_timeline(runs, rrd, transients):
    for run, tr in zip(runs, transients):
        chunks = list(rr.chunk.RrdReader(str(rrd)).stream().filter(
            content=f"{recording.run_prefix(run)}/phases/motion", is_static=False))
        rb = chunks[0].to_record_batch()
        states = [c for c in rb.schema.names if c.endswith("state")]
        assert rb.column(states[0]).to_pylist() == [["transient"], ["steady"]]
        t = rb.column("t").cast("int64").to_numpy()
        assert t[1] == round(tr * 1e9)


def test_parameters_document_is_a_table_of_values_in_force(runs, rrd):
    doc = recording.parameters_document(runs[0], 33.0)
    assert "| gain ξ, 1/s | 0.2 (the paper's value) |" in doc
    assert "| epoch (UTC), t = 0 | 2004-02-15" in doc
    assert "| point P (body axes, m) | (-2.5, 0.7, 0.7) |" in doc
    assert "9.80665" in doc and "µm/s²" in doc and "rerun-sdk" in doc
    assert doc.index("Values in force") < doc.index("Raw record") < doc.index('"xi_1_s"')
    chunks = list(rr.chunk.RrdReader(str(rrd)).stream().filter(
        content=f"{recording.run_prefix(runs[0])}/parameters"))
    assert chunks


def test_quaternions_match_scipy():
    rng = np.random.default_rng(3)
    R = Rotation.random(500, random_state=rng)
    q = recording._quat_xyzw(R.as_matrix())
    ref = R.as_quat()
    assert np.allclose(np.abs(np.einsum("ij,ij->i", q, ref)), 1.0, atol=1e-12)   # same rotation, ±q


@pytest.mark.parametrize("seed", range(5))
def test_y_range_has_numbered_ticks_and_fits(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        scale = 10 ** rng.uniform(-7, 3)
        lo = rng.uniform(-200, 200) * scale
        x = lo + rng.uniform(0.01, 10) * scale * rng.random(50)
        short = bool(rng.integers(0, 2))
        a, b = recording.y_range([x], max_ticks=3 if short else None)
        assert a <= x.min() and x.max() <= b
        assert b - a <= (4.5 if short else 2.6) * np.ptp(x)         # never widened to a power of ten
        # the viewer numbers multiples of a power of ten d: two at least, none at an end (its
        # label would be cut in half by the edge)
        d = next(10.0 ** k for k in range(6, -14, -1) if math.floor(b / 10.0 ** k) - math.ceil(a / 10.0 ** k) >= 1)
        n = math.floor(b / d) - math.ceil(a / d) + 1
        assert 2 <= n <= 12, (x.min(), x.max(), a, b)
        assert math.ceil(a / d) * d - a >= 0.04 * (b - a) and b - math.floor(b / d) * d >= 0.04 * (b - a)


def test_failed_write_keeps_the_previous_file(runs, tmp_path):
    path = recording.write_recording(tmp_path / "r.rrd", runs[:1], "first")
    before = path.read_bytes()

    class Boom(Exception):
        pass

    orig = recording.log_run

    def failing(rec, run, prefix=None, transient=None, **kw):
        orig(rec, run, prefix, transient, **kw)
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


def test_the_max_b_in_a_title_is_that_runs_own(runs, views):
    """Each b view names max|b| of its own run over its window (the two orbits share the y range,
    not the number); here the steady part after the first revolution."""
    for run in runs:
        steady = [v["name"] for v in _series_views(views) if v["origin"] == f"{recording.run_prefix(run)}/series"
                  and "max|b|" in v["name"] and v["tab"][0] in "вг"]
        assert steady, recording.run_title(run)
        want = run.steady()["b_norm_m_s2"].max() * 1e6
        for name in steady:
            got = float(re.search(r"max\|b\| ([0-9.e+-]+) µm/s²", name).group(1))
            assert got == pytest.approx(want, rel=5e-3), name


ORANGE, CYAN = (255, 150, 30), (40, 200, 255)     # orbit I, orbit II: the rule of every view (style.py)


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    """Three runs of one mode, orbit II first: two of orbit I (the second with the observed indices)."""
    runs = [simulate(preset(o, "solar", duration_s=1200.0, step_after_s=10.0, **kw))
            for o, kw in (("II", {}), ("I", {}), ("I", dict(space_weather="observed")))]
    path = recording.write_recording(tmp_path_factory.mktemp("three") / "three.rrd", runs, "three_test")
    return runs, path, recording.blueprint_views(path)


def _static_text(path, entity):
    chunks = list(rr.chunk.RrdReader(str(path)).stream().filter(content=entity, is_static=True))
    rb = chunks[0].to_record_batch()
    return rb.column([c for c in rb.schema.names if c.endswith("text")][0]).to_pylist()[0][0]


def test_more_runs_than_a_title_holds_get_a_colour_key(three):
    # three runs of one mode: the whole-run titles point to a key view, whose document names
    # every run with the colour word of its orbit (a shade for the second run of orbit I)
    runs, path, views = three
    keys = [v for v in views if v["class"] == "TextDocument" and v["origin"] == recording.key_entity("solar")
            and v["tab"].startswith("whole run")]
    assert len(keys) == 1
    whole = [v for v in _series_views(views) if v["tab"].startswith("whole run")]
    assert whole and all(v["name"].endswith("colours: see the key") for v in whole)
    text = _static_text(path, recording.key_entity("solar"))
    titles = [recording.run_title(r).replace(", solar", "", 1) for r in runs]
    assert len(set(titles)) == 3
    for word, t in zip(["cyan", "orange", "dark orange"], titles):
        assert f"**{word}** {t}" in text, (word, t, text)


def test_one_colour_per_orbit_whatever_the_order(runs, views, three):
    """Orbit I orange and orbit II cyan in every overlaid view, in a recording that lists orbit I
    first and in one that lists orbit II first; a second run of orbit I in a darker orange."""
    for rs, vs in ((runs, views), (three[0], three[2])):
        whole = [v for v in _series_views(vs) if v["tab"].startswith("whole run")]
        assert len(whole) >= 19
        for v in whole:
            for k, r in enumerate(rs):
                for entity in (f"{recording.run_prefix(r)}/series", f"{recording.run_prefix(r)}/phi"):
                    if entity not in v["colors"]:
                        continue
                    want = {"I": ORANGE, "II": CYAN}[r.params.orbit_name]
                    got = set(v["colors"][entity])
                    assert len(got) == 1
                    if rs is three[0] and k == 2:      # the second run of orbit I: a shade of orange
                        (rgb,) = got
                        assert rgb != want and rgb[0] > rgb[1] > rgb[2]
                    else:
                        assert got == {want}, (v["name"], entity, got)


def test_titles_fit_their_cells(views, three):
    """Every view title fits its cell in the 1800-px window (the viewer cuts the rest), every
    tab name fits the tab bar; a time-series title leads with its quantity, not the run."""
    from workbench.output import style
    for vs in (views, three[2]):
        for v in vs:
            assert v["width_px"], v["name"]
            assert len(v["name"]) <= style.title_chars(v["width_px"]), (v["name"], v["width_px"])
            assert len(v["tab"]) <= style.TAB_CHARS, v["tab"]
        for v in _series_views(vs):
            assert not v["name"].startswith("orbit"), v["name"]


def test_the_variant_is_named_in_words():
    run = simulate(preset("I", "orbital", orbital_signs=(1, -1), duration_s=600.0))
    assert recording.run_title(run) == "orbit I, orbital, Ox2 = −OX2"
    assert recording.run_prefix(run) == "/orbit_I/orbital/x1_plusX3_x2_minusX2"     # paths stay ASCII


def test_angles_wrapping_at_180_are_unwrapped_and_centred():
    """Ox2 = −OX2 on orbit I: angles near ±180° wrap in the table; the recording draws them
    without jumps, about their own level, and they remain the same angles."""
    run = simulate(preset("I", "orbital", orbital_signs=(1, -1), duration_s=8000.0))
    v = recording.entity_values(run)["series"]
    for k, col in enumerate(["gamma_deg", "delta_deg", "beta_deg", "theta_deg"]):
        raw = run.df[col].to_numpy()
        assert np.abs(np.diff(v[:, k])).max() < 30, col                    # no ±180° jumps
        assert np.allclose(np.mod(v[:, k] - raw + 180, 360) - 180, 0, atol=1e-9)   # the same angles
        assert -175 < np.median(v[:, k]) <= 185


def test_show_logs_the_key_and_sends_the_blueprint_first(three, monkeypatch, tmp_path):
    """recording.show() with three runs: the key the key view reads is logged, the blueprint is
    given to the viewer before any data (it opens on it) and the side panels are collapsed."""
    import sys
    import types
    sent = {}

    class FakeViewer:
        def __init__(self, recording, blueprint, width, height):
            sent["memory"] = recording.memory_recording()     # everything logged from here on
            sent["blueprint_first"] = blueprint is not None

        def update_panels(self, **panels):
            sent["panels"] = panels

        def display(self):
            sent["displayed"] = True

    fake = types.ModuleType("rerun.notebook")
    fake.Viewer = FakeViewer
    monkeypatch.setitem(sys.modules, "rerun.notebook", fake)
    monkeypatch.setattr(rr, "notebook", fake, raising=False)
    monkeypatch.setenv("WORKBENCH_VIEWER", "on")
    recording.show(three[0], title="three", width=1100)
    assert sent["blueprint_first"] and sent["displayed"]
    assert sent["panels"] == {"blueprint": "collapsed", "selection": "collapsed", "time": "collapsed"}
    out = tmp_path / "shown.rrd"
    out.write_bytes(sent["memory"].drain_as_bytes())
    text = _static_text(out, recording.key_entity("solar"))
    assert "**cyan**" in text and "**orange**" in text and "**dark orange**" in text


def test_ranges_stay_close_to_the_data_for_H():
    """|H| peaking at ~350 N·m·s keeps a range of a few hundred, not the next power of ten."""
    lo, hi = recording.y_range([np.linspace(0, 350, 100)], max_ticks=3)
    assert hi < 450 and lo > -60
    lo, hi = recording.y_range([np.zeros(5)])          # a flag that stays 0: a readable band, not ±1e-9
    assert lo < 0 < hi and hi - lo >= 0.5


def test_titles_fit_the_notebook_viewer_too(runs, three, tmp_path):
    """show() lays the views out for its 1100-px widget: every title fits its cell there."""
    from workbench.output import style
    for k, rs in enumerate((runs, three[0])):
        path = tmp_path / f"nb{k}.rrd"
        with rr.RecordingStream(recording.application_id(f"nb{k}"), recording_id=f"nb{k}") as rec:
            rec.save(str(path), default_blueprint=recording.blueprint_for(rs, "notebook", width_px=1100))
        views = recording.blueprint_views(path, window_px=1100)
        assert len(views) > 30
        for v in views:
            assert len(v["name"]) <= style.title_chars(v["width_px"]), (v["name"], v["width_px"])


def test_no_view_is_placed_twice(rrd, three, tmp_path):
    """The viewer rejects a blueprint that places one view in two containers (and shows its automatic
    layout instead): none of the project's layouts does, and such a layout is caught."""
    assert recording.blueprint_reused(rrd) == [] and recording.blueprint_reused(three[1]) == []
    import rerun.blueprint as rrb
    view = rrb.TimeSeriesView(name="a", origin="/x")
    bad = tmp_path / "shared.rrd"
    with rr.RecordingStream("shared_test", recording_id="shared") as rec:
        rec.save(str(bad), default_blueprint=rrb.Blueprint(rrb.Tabs(rrb.Horizontal(view, name="one"),
                                                                    rrb.Horizontal(view, name="two"))))
        rec.send_columns("/x", indexes=[rr.TimeColumn("t", duration=np.arange(3.0))],
                         columns=rr.Scalars.columns(scalars=np.arange(3.0)))
    assert recording.blueprint_reused(bad) == [f"view/{view.id}"]


SHOW_IN_A_FRESH_KERNEL = r"""
import json, os, sys
import IPython.display, ipywidgets
shown = []
def display(*objs, **kw):                   # IPython's display, outside a kernel
    for o in objs:
        if isinstance(o, ipywidgets.Widget):
            shown.append(o)
        elif hasattr(o, "_ipython_display_"):
            o._ipython_display_()
IPython.display.display = display
from workbench import preset, recording, simulate
viewer = recording.show([simulate(preset("I", "solar", duration_s=600.0, step_first_rev_s=10.0))], title="one")
def visible_leaves(w):
    if w.layout.display == "none":
        return []
    kids = getattr(w, "children", None)
    return [w] if not kids else [leaf for k in kids for leaf in visible_leaves(k)]
leaves = [leaf for w in shown for leaf in visible_leaves(w)]
print(json.dumps({"viewer_only": leaves == [viewer._viewer], "leaves": [type(w).__name__ for w in leaves]}),
      file=sys.stderr)
"""


@pytest.mark.slow   # 8 s: the inline asset (the viewer's wasm, base64) is built in the fresh interpreter
def test_show_puts_nothing_above_the_viewer():
    """The real inline viewer (rerun-notebook) in a fresh interpreter, as in a new kernel: show()
    prints nothing (rerun_notebook's import prints a "Loading inline widget …" line) and what it
    displays holds one visible widget, the viewer (rerun's empty loading HTML above it, a line high
    even when empty, is hidden).  Both were the stray line above each viewer in JupyterLab."""
    import json
    import os
    import subprocess
    import sys
    pytest.importorskip("ipywidgets")
    env = {**os.environ, "WORKBENCH_VIEWER": "on", "RERUN_NOTEBOOK_ASSET": "inline"}
    p = subprocess.run([sys.executable, "-c", SHOW_IN_A_FRESH_KERNEL], capture_output=True, text=True,
                       env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout == ""
    got = json.loads(p.stderr.strip().splitlines()[-1])
    assert got["viewer_only"], got["leaves"]


def test_the_layout_windows_are_the_masks_as_views(runs, transients):
    """The blueprint's windows are the rows of the masks t ≥ transient, t < revolution,
    t ≥ revolution, and it keeps of each only the extremes of every series (a long run's
    columns are never held whole: issue 22.2), those of the rows the masks select."""
    lay = recording._Layout(runs, transients)
    for i in range(len(runs)):
        for w in ("whole", "first", "after"):
            m = lay.window_mask(i, w)
            assert np.array_equal(np.flatnonzero(m), np.arange(len(m))[lay.window_rows(i, w)]), (i, w)
            b = runs[i].df["b_norm_m_s2"].to_numpy()[m] * recording.UM_S2_PER_M_S2
            one = lay.data(i, w)["b_norm"]
            assert len(one) <= 2 and (one.min(), one.max()) == (b.min(), b.max()), (i, w)
        assert not hasattr(lay, "values")


def test_a_windows_stand_in_answers_what_the_layout_asks_as_its_values_do():
    """The blueprint keeps per window only each series' extremes (recording._Extremes, filled a
    piece at a time: issue 22.2): the y ranges, the strips (group_by_scale), max|b| and whether
    the window is empty come out as from the whole values, NaN and ±inf included."""
    from workbench.output.figures import group_by_scale
    rng = np.random.default_rng(7)
    v = rng.standard_normal((5000, 4)) * [1.0, 1e-3, 50.0, 2.0] + [0.0, -154.0, 3.0, 0.0]
    v[[10, 4000], 1] = np.nan
    v[77, 2] = np.inf
    v[:, 3] = np.nan                       # a column with no finite value at all
    for pieces in ([5000], [1, 999, 1700, 2300], [2500, 2500]):
        ext = recording._Extremes(4)
        a = 0
        for n in pieces:
            ext.add(v[a:a + n])
            a += n
        stand = [ext.column(c) for c in range(4)]
        for c in range(4):
            fin = v[np.isfinite(v[:, c]), c]
            assert recording.finite_bounds([v[:, c]]) == ((fin.min(), fin.max()) if len(fin) else None)
            assert recording.y_range([stand[c]]) == recording.y_range([v[:, c]])
            assert recording.y_range([stand[c]], max_ticks=3) == recording.y_range([v[:, c]], max_ticks=3)
            np.testing.assert_array_equal(np.abs(stand[c]).max(), np.abs(v[:, c]).max())   # NaN as NaN
        assert group_by_scale(stand) == group_by_scale(list(v.T))
        assert recording.y_range(stand[:3]) == recording.y_range(list(v.T[:3]))
    assert len(recording._Extremes(4).column(0)) == 0     # no rows: empty, as the window's values

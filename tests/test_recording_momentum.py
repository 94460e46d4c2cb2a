"""The momentum recordings, PNGs and claims (docs/model.md §14.6): managed against unmanaged runs
on one scale per quantity, read back from the file — the logged values against the runs' own
columns (H's true-of-date components against |H|: a rotation keeps the norm), the blueprint's
windows, ranges, colours, the capacity line and titles — and the PNGs and claims of
``python -m workbench momentum``."""
import math

import numpy as np
import pytest
import rerun as rr

from workbench import preset, simulate
from workbench.output import figures, recording, style
from workbench.study import claims, wheel_budget as wb

pytestmark = pytest.mark.xdist_group("recording_momentum")
DURATION_S = 4.2 * 5520.0            # four revolutions: the law has acted three times
ORANGE, CYAN = style.ORBIT_COLORS["I"], style.ORBIT_COLORS["II"]
ORBITS = {"solar": ("I", "II"), "orbital": ("II", "I")}


@pytest.fixture(scope="module", params=["solar", "orbital"])
def made(request, tmp_path_factory):
    mode = request.param
    runs = [simulate(preset(o, mode, momentum=m, duration_s=DURATION_S)) for o in ORBITS[mode]
            for m in ("none", "limit")]
    path = recording.write_momentum_recording(tmp_path_factory.mktemp("mom") / f"momentum_{mode}.rrd", runs,
                                              f"momentum_{mode}", title=f"{mode} orientation: momentum none and limit")
    return mode, runs, path, recording.blueprint_views(path)


def _series(views):
    return [v for v in views if v["class"] == "TimeSeries"]


def test_logged_values_are_the_runs_own(made):
    mode, runs, path, _ = made
    for run in runs:
        prefix = recording.run_prefix(run)
        k = recording.momentum_indices(run)
        t = run.t_s
        # the first and the last revolution at the output step, a minute at most between
        assert np.array_equal(t[k][t[k] < run.rev_s], t[t < run.rev_s])
        assert np.array_equal(t[k][t[k] >= t[-1] - run.rev_s], t[t >= t[-1] - run.rev_s])
        assert np.diff(t[k]).max() <= recording.MOMENTUM_STEP_S + run.params.step_after_s
        t_ns, H = recording.read_scalars(path, f"{prefix}/momentum/H_norm")
        assert np.array_equal(t_ns, np.round(t[k] * 1e9).astype(np.int64))
        assert np.array_equal(H[:, 0], run.df["H_norm_Nms"].to_numpy()[k])
        _, b = recording.read_scalars(path, f"{prefix}/momentum/b")
        assert np.array_equal(b, run.df[["b1_m_s2", "b2_m_s2", "b3_m_s2", "b_norm_m_s2"]].to_numpy()[k] * 1e6)
        _, HI = recording.read_scalars(path, f"{prefix}/momentum/H_inertial")
        # body → true of date is a rotation: the norm is the body components' |H| (to the
        # integrated attitude's orthonormality, ~2e-10)
        np.testing.assert_allclose(np.linalg.norm(HI, axis=1), H[:, 0], rtol=1e-9, atol=1e-9)
        _, a = recording.read_scalars(path, f"{prefix}/momentum/angle")
        want = run.df["momentum_angle_deg"].to_numpy()[k] if run.params.momentum == "limit" else 0.0 * t[k]
        assert np.array_equal(a[:, 0], want)
        if run.params.momentum == "limit":
            assert np.ptp(a[:, 0]) > 1e-3                      # the law turned the body


def test_tabs_windows_and_one_scale_per_quantity(made):
    mode, runs, path, views = made
    tabs = [v["tab"] for v in views]
    assert list(dict.fromkeys(tabs)) == [w[1] for w in recording.MOMENTUM_WINDOWS] + ["parameters"]
    assert tabs[0] == "whole run: none, limit"                  # it opens on the whole run
    transients = [figures.transient_s(r) for r in runs]
    end, rev = float(runs[0].t_s[-1]), min(r.rev_s for r in runs)
    checked, read = 0, {}
    for v in _series(views):
        window = {"whole run: none, limit": "whole", "first revolution": "first", "last revolution": "last"}[v["tab"]]
        # the time axis spans the window's data, and not much more
        if window == "whole":
            assert v["full_range"]
        else:
            a, b = v["x_range_s"]
            lo, hi = (0.0, rev) if window == "first" else (end - rev, end)
            assert a <= lo + 1e-6 and b >= hi - 1e-6 and b - a <= 4.5 * (hi - lo), v["name"]   # stored in ns
        entity = next(iter(v["visible"]))
        name = entity.rsplit("/", 1)[1]
        col = v["visible"][entity].index(True)
        assert len(v["visible"]) == len(runs)                   # managed and unmanaged in every view
        data = []
        for run, tr in zip(runs, transients):
            key = f"{recording.run_prefix(run)}/momentum/{name}"
            if key not in read:                 # each entity read from the file once, not once a view
                read[key] = recording.read_scalars(path, key)[1]
            val = read[key]
            t = recording.momentum_indices(run)
            t = run.t_s[t]
            start = tr if name == "b" else -1.0
            m = {"whole": t >= start, "first": (t >= start) & (t < run.rev_s), "last": t >= t[-1] - run.rev_s}[window]
            data.append(val[m, col])
        vals = np.concatenate(data)
        lo, hi = v["y_range"]
        assert lo <= vals.min() and vals.max() <= hi, v["name"]
        cap = runs[0].params.capacity_Nms
        if any(c.endswith(recording.CAPACITY_ENTITY) for c in v["contents"]) and lo <= cap <= hi:
            vals = np.append(vals, cap)                          # the capacity line is data of its view
        extent = max(np.ptp(vals), 1e-3 * np.abs(vals).max(), 1.0 if np.ptp(vals) == 0 else 0.0)
        assert hi - lo <= 4.5 * extent, v["name"]
        checked += 1
    assert checked == 9 + 9 + 6            # the last revolution: |H| without its components


def test_one_colour_per_orbit_the_managed_run_a_shade(made):
    mode, runs, path, views = made
    for v in _series(views):
        for run in runs:
            ent = next(e for e in v["colors"] if e.startswith(recording.run_prefix(run) + "/momentum/"))
            (rgb,) = set(v["colors"][ent])
            base = {"I": ORANGE, "II": CYAN}[run.params.orbit_name]
            if run.params.momentum == "none":
                assert rgb == base, (v["name"], rgb)
            else:   # a darker shade of the orbit's colour: the same order of its channels
                assert rgb != base and np.array_equal(np.argsort(rgb), np.argsort(base)), (v["name"], rgb)
                assert sum(rgb) < sum(base)


def test_capacity_is_a_labelled_line_on_the_whole_run_H(made):
    mode, runs, path, views = made
    H = [v for v in _series(views) if v["name"].startswith("|H|") and v["tab"].startswith("whole")]
    assert len(H) == 1 and any(c.endswith(recording.CAPACITY_ENTITY) for c in H[0]["contents"])
    assert "capacity 1000" in H[0]["name"]
    t_ns, cap = recording.read_scalars(path, recording.CAPACITY_ENTITY)
    assert np.array_equal(cap[:, 0], [1000.0, 1000.0])
    assert t_ns[0] == 0 and t_ns[-1] == round(runs[0].t_s[-1] * 1e9)
    chunk = next(iter(rr.chunk.RrdReader(str(path)).stream().filter(content=recording.CAPACITY_ENTITY,
                                                                    is_static=True)))
    names = [c for c in chunk.to_record_batch().to_pylist()[0].values() if isinstance(c, list)]
    assert any("wheel capacity 1000 N·m·s" in str(n) for n in names)


def test_titles_fit_name_the_angle_and_hold_no_missing_glyph(made):
    mode, runs, path, views = made
    sym = recording.ANGLE_TEXT[mode][0]
    for v in views:
        assert v["width_px"] and len(v["name"]) <= style.title_chars(v["width_px"]), (v["name"], v["width_px"])
        assert len(v["tab"]) <= style.TAB_CHARS and "⊥" not in v["name"]
    assert sum(v["name"].startswith(f"{sym}") and "(deg)" in v["name"] for v in _series(views)) == 3
    for v in _series(views):
        assert "(" in v["name"] and not v["name"].startswith("orbit"), v["name"]
    if mode == "orbital":   # the TEA bias each managed run started from, in the θ title
        import re
        whole = next(v["name"] for v in _series(views) if v["name"].startswith("θ") and v["tab"].startswith("whole"))
        got = dict((o, float(x)) for x, o in re.findall(r"([+-][0-9.]+) \((I+)\)", whole))
        for r in runs:
            if r.params.momentum == "limit":
                assert got[r.params.orbit_name] == pytest.approx(math.degrees(r.momentum_log.attrs["theta_c0_rad"]),
                                                                 abs=0.006)
    for entity in [recording.key_entity(mode)] + [f"{recording.run_prefix(r)}/parameters" for r in runs]:
        chunk = next(iter(rr.chunk.RrdReader(str(path)).stream().filter(content=entity, is_static=True)))
        text = str(chunk.to_record_batch().to_pylist())
        assert "⊥" not in text


def test_one_mode_per_momentum_recording(tmp_path):
    runs = [simulate(preset("I", m, duration_s=1200.0, step_after_s=10.0)) for m in ("solar", "orbital")]
    with pytest.raises(ValueError, match="runs: one attitude mode"):
        recording.write_momentum_recording(tmp_path / "x.rrd", runs, "x")
    assert not list(tmp_path.iterdir())


def test_momentum_pngs(made, tmp_path):
    """|H| with the capacity line and the commanded angle: orbit colours (the managed run a shade),
    every line labelled, titled; written whole (no temporary left)."""
    mode, runs, _, _ = made
    fig = figures.momentum_figure(runs, "H")
    ax = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert "wheel capacity 1000 N·m·s" in lines and set(lines["wheel capacity 1000 N·m·s"].get_ydata()) == {1000.0}
    for run, shade in zip(runs, [0, 1, 0, 1]):
        label = figures._momentum_label(run)
        rgb = style.orbit_color(run.params.orbit_name, shade)
        assert lines[label].get_color() == style.mpl_color(rgb) or tuple(lines[label].get_color()) == style.mpl_color(rgb)
        assert np.max(lines[label].get_ydata()) == pytest.approx(run.df["H_norm_Nms"].max())   # extremes kept
    assert fig._suptitle.get_text().startswith("|H|") and ax.get_ylabel() == "|H| (N·m·s)"
    fa = figures.momentum_figure(runs, "angle")
    assert fa.axes[0].get_ylabel().startswith(recording.ANGLE_TEXT[mode][0])
    paths = figures.save_momentum_figures({mode: runs}, tmp_path)
    from PIL import Image
    assert [p.name for p in paths] == [f"momentum_H_{mode}.png", f"momentum_angle_{mode}.png"]
    for p in paths:
        with Image.open(p) as im:
            assert im.size[0] > 800
    assert sorted(q.name for q in tmp_path.iterdir()) == sorted(p.name for p in paths)
    with pytest.raises(ValueError, match="kind"):
        figures.momentum_figure(runs, "Hdot")


def _table(rate_lim, rate_none, hmax_lim, brot_lim, bmax_lim):
    import pandas as pd
    base = dict(days=30.0, late_from_days=20.0, capacity_Nms=1000.0, unloadings=0, b_rot_max_m_s2=3.4e-6,
                b_max_m_s2=1.0e-5)
    rows = [dict(orbit="II", mode="orbital", momentum="none", **{**base, "H_rate_last_Nms_per_day": rate_none,
                                                                   "H_max_Nms": 4000.0, "unloadings": 4}),
            dict(orbit="II", mode="orbital", momentum="limit", **{**base, "H_rate_last_Nms_per_day": rate_lim,
                                                                    "H_max_Nms": hmax_lim, "b_rot_max_m_s2": brot_lim,
                                                                    "b_max_m_s2": bmax_lim})]
    return pd.DataFrame(rows).set_index(["orbit", "mode", "momentum"])


def test_momentum_claims_apply_the_issues_criteria():
    ok = claims.momentum_claims(_table(6.0, 180.0, 144.0, 3.41e-6, 1.005e-5))
    assert len(ok) == 4 and ok.holds.all() and set(ok.run) == {"orbit II, orbital, limit"}
    assert "3.33 %" in ok.iloc[0]["measured"]
    bad = claims.momentum_claims(_table(10.0, 180.0, 1200.0, 3.41e-6 + 2e-7, 1.02e-5))
    assert not bad.holds.any()                      # 5.6 % > 5 %; over capacity; over budget; +2 %
    budget = 3.4e-6 * 1.01 + 0.01 * 9.80665e-6
    edge = claims.momentum_claims(_table(9.0, 180.0, 999.0, budget * (1 - 1e-9), 1.0099e-5))
    assert edge.holds.all()                         # 5 % exactly, just under capacity and budget


def test_momentum_command_writes_every_product(tmp_path, capsys):
    """`python -m workbench momentum` (short: 0.3 days): two recordings of the momentum layout, the
    table, the claims (in momentum.md and momentum_claims.csv; the solar turn does not bound H)
    and four PNGs, nothing else."""
    import pandas as pd
    from workbench.cli import main
    out = tmp_path / "m"
    assert main(["momentum", "--days", "0.3", "--out", str(out)]) == 0
    names = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert names == sorted(["momentum.csv", "momentum.md", "momentum_claims.csv", "momentum_orbital.rrd",
                            "momentum_solar.rrd"] + [f"momentum/momentum_{k}_{m}.png" for k in ("H", "angle")
                                                     for m in ("solar", "orbital")])
    rep = pd.read_csv(out / "momentum_claims.csv")
    assert len(rep) == 16 and set(rep.run) == {f"orbit {o}, {m}, limit" for o, m in
                                               (("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital"))}
    assert "## Claims of momentum management" in (out / "momentum.md").read_text()
    for mode in ("solar", "orbital"):
        tabs = {v["tab"] for v in recording.blueprint_views(out / f"momentum_{mode}.rrd")}
        assert "whole run: none, limit" in tabs and "first revolution" in tabs
    table = pd.read_csv(out / "momentum.csv")
    assert math.isclose(table["late_from_days"].iloc[0], 0.2, rel_tol=1e-9)


def test_titles_fit_the_notebook_viewer_too(made, tmp_path):
    """show(layout="momentum") lays the views out for its 1100-px widget: every title fits there."""
    mode, runs, _, _ = made
    path = tmp_path / "nb.rrd"
    values = [recording.momentum_values(r) for r in runs]
    with rr.RecordingStream(recording.application_id("nb"), recording_id="nb") as rec:
        rec.save(str(path), default_blueprint=recording.momentum_blueprint(runs, values, "notebook", width_px=1100))
    views = recording.blueprint_views(path, window_px=1100)
    assert len(_series(views)) == 24
    for v in views:
        assert len(v["name"]) <= style.title_chars(v["width_px"]), (v["name"], v["width_px"])


def test_show_momentum_layout_logs_the_momentum_entities(made, monkeypatch, tmp_path):
    import sys
    import types
    sent = {}

    class FakeViewer:
        def __init__(self, recording, blueprint, width, height):
            sent["memory"] = recording.memory_recording()

        def update_panels(self, **panels):
            pass

        def display(self):
            pass

    fake = types.ModuleType("rerun.notebook")
    fake.Viewer = FakeViewer
    monkeypatch.setitem(sys.modules, "rerun.notebook", fake)
    monkeypatch.setattr(rr, "notebook", fake, raising=False)
    monkeypatch.setenv("WORKBENCH_VIEWER", "on")
    mode, runs, path, _ = made
    recording.show(runs, title="m", layout="momentum")
    out = tmp_path / "shown.rrd"
    out.write_bytes(sent["memory"].drain_as_bytes())
    for run in runs:
        e = f"{recording.run_prefix(run)}/momentum/H_norm"
        assert np.array_equal(recording.read_scalars(out, e)[1], recording.read_scalars(path, e)[1])
    with pytest.raises(ValueError, match="layout"):
        recording.show(runs, layout="atmosphere")

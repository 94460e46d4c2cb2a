"""The headless-viewer check of CI (tools/viewer_check.py) fails where it should: on a title with a
glyph the viewer's font lacks (the viewer panics), on a blueprint it rejects (a view in two tabs),
on a view whose query matches nothing, on a view whose overrides hide every series, and on
recordings that show another file's layout when opened together; sound recordings pass.  Slow (the viewer starts three
times, ~1 min): CI runs it, where .ci/run installs the software Vulkan driver; skipped with one
line where the viewer cannot run."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb

TOOL = Path(__file__).resolve().parents[1] / "tools" / "viewer_check.py"
pytestmark = pytest.mark.slow


def _tool():
    spec = importlib.util.spec_from_file_location("viewer_check", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _write(path, title, contents="+ $origin", visible=None, app="viewer_check_test"):
    bp = rrb.Blueprint(rrb.Tabs(rrb.TimeSeriesView(name=title, origin="/x", contents=[contents],
                                                   overrides=None if visible is None else {
                                                       "/x": rr.SeriesLines(visible_series=visible)}),
                                name="tab"), collapse_panels=True)
    with rr.RecordingStream(app, recording_id=path.stem) as rec:
        rec.save(str(path), default_blueprint=bp)
        rec.log("/x", rr.SeriesLines(names=["a", "b"], colors=[[255, 120, 0], [0, 200, 255]]), static=True)
        t = np.arange(100.0)
        rec.send_columns("/x", indexes=[rr.TimeColumn("t", duration=t)],
                         columns=rr.Scalars.columns(scalars=np.stack([np.sin(t / 9), np.cos(t / 9)], axis=1)))


def test_the_viewer_check_tells_good_from_broken_recordings(tmp_path):
    vc = _tool()
    try:
        vc._probe(tmp_path)
    except (vc.ViewerUnavailable, RuntimeError) as exc:
        pytest.skip(f"the headless viewer cannot run here: {exc}")
    good, glyph, empty, hidden = (tmp_path / f"{n}.rrd" for n in ("good", "glyph", "empty", "hidden"))
    _write(good, "a, b (µm/s²) — orbit I orange")
    _write(glyph, "max \u22a5 part (µg)")                       # ⊥: not in the viewer's font
    _write(empty, "nothing", contents="+ /nowhere")
    _write(hidden, "hidden", visible=[False, False])
    shared = tmp_path / "shared.rrd"       # one view placed in two tabs: a blueprint the viewer rejects
    view = rrb.TimeSeriesView(name="a, b", origin="/x")
    with rr.RecordingStream("viewer_check_test", recording_id="shared") as rec:
        rec.save(str(shared), default_blueprint=rrb.Blueprint(rrb.Tabs(rrb.Horizontal(view, name="one"),
                                                                       rrb.Horizontal(view, name="two"))))
        rec.send_columns("/x", indexes=[rr.TimeColumn("t", duration=np.arange(10.0))],
                         columns=rr.Scalars.columns(scalars=np.arange(10.0)))
    assert vc.check_file(good) == []
    # a blueprint the viewer rejects: its log says so only on some runs, the blueprint always
    assert any("more than once" in p for p in vc.check_file(shared))
    assert vc.reused_views(good) == []
    assert vc.check_file(glyph), "a title the viewer cannot draw passed"
    assert any("matches no entity" in p for p in vc.empty_views(empty))
    assert any("hides every series" in p for p in vc.empty_views(hidden))
    assert vc.empty_views(good) == []


def test_recordings_opened_together_each_show_their_own_layout(tmp_path):
    """The viewer keeps one blueprint per application id: two files sharing one, opened together,
    show one file's tabs for both, and the check says so; with their own ids each shows its own."""
    vc = _tool()
    try:
        vc._probe(tmp_path)
    except (vc.ViewerUnavailable, RuntimeError) as exc:
        pytest.skip(f"the headless viewer cannot run here: {exc}")
    one, two = tmp_path / "one.rrd", tmp_path / "two.rrd"
    _write(one, "first kind")                   # (a Tabs of one view: the viewer names it by the view)
    _write(two, "second kind")                  # the same application id as one.rrd
    assert vc.check_file(one) == [] and vc.check_file(two) == []   # alone, each is sound
    assert any("instead of its own" in p for p in vc.check_together([one, two]))
    _write(two, "second kind", app="viewer_check_other")
    assert vc.check_file(two) == []
    assert vc.check_together([one, two]) == []

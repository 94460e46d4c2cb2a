"""The paper's figures (Fig. 1–3, panels а–г) drawn by ``workbench.output.figures``, on a short run."""
import subprocess
import sys
import time
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from matplotlib.figure import Figure

from workbench import figures
from workbench import preset, simulate

# one worker runs this module, so its module-scoped runs are computed once (pytest-xdist)
pytestmark = pytest.mark.xdist_group("figures")

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MOTION = ["γ", "δ′", "β", "ϑ", "ω₁", "ω₂", "ω₃", "b₁", "b₂", "b₃", "|b|"]
MOMENTUM = ["H₁", "H₂", "H₃", "|H|", "Ḣ₁", "Ḣ₂", "Ḣ₃", "|Ḣ|"]


@pytest.fixture(scope="module")
def run():
    # the first revolution (~5520 s at 1 s) and ~250 samples after it (10 s): nothing decimated
    return simulate(preset("II", "solar", duration_s=8000.0))


def _labels(fig):
    return [ln.get_label() for ax in fig.axes for ln in ax.get_lines()]


def _line(fig, label):
    (line,) = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_label() == label]
    return line


@pytest.mark.parametrize("panel, n_axes, labels", [("а", 6, MOTION), ("б", 2, MOMENTUM),
                                                   ("в", 6, MOTION), ("г", 2, MOMENTUM)])
def test_panels_have_the_papers_axes_and_symbols(run, panel, n_axes, labels):
    fig = figures.figure(run, panel)
    assert isinstance(fig, Figure)
    main = [ax for ax in fig.axes if ax.get_lines()]          # not the µg axis beside b
    assert n_axes <= len(main) <= n_axes + 4                   # strips split where scales differ
    assert _labels(fig) == labels
    title = fig._suptitle.get_text()
    assert title.startswith(f"Fig. 2, panel {panel} — orbit II, solar orientation")
    assert ("transient (first revolution)" in title) == (panel in "аб")
    later = f"the following {(run.t_s[-1] - run.rev_s) / 60:.3g} min (after the first revolution)"   # ~41 min
    assert (later in title) == (panel in "вг") and "two days" not in title, title
    xlabel = fig.axes[-1].get_xlabel()
    assert xlabel == ("t (min)" if panel in "аб" else "t (h)")
    ylabels = " ".join(ax.get_ylabel() for ax in fig.axes)
    for unit in (["deg", "deg/s", "µm/s²"] if n_axes == 6 else ["N·m·s", "N·m"]):
        assert f"({unit})" in ylabels
    if n_axes == 6:
        assert "µm/s²" in title


def test_orbital_mode_draws_delta_not_delta_prime():
    r = simulate(preset("II", "orbital", duration_s=6000.0))
    labels = _labels(figures.figure(r, "а"))
    assert "δ" in labels and "δ′" not in labels
    assert figures.figure(r, "а")._suptitle.get_text().startswith("Fig. 3, panel а — orbit II, orbital")


@pytest.mark.parametrize("latin, cyrillic", [("a", "а"), ("b", "б"), ("c", "в"), ("d", "г"), ("v", "в"), ("g", "г")])
def test_latin_aliases(run, latin, cyrillic):
    a, c = figures.figure(run, latin), figures.figure(run, cyrillic)
    assert a._suptitle.get_text() == c._suptitle.get_text()
    assert _labels(a) == _labels(c)


@pytest.mark.parametrize("panel, window, scale", [("а", "first", 60.0), ("в", "after", 3600.0)])
def test_b_norm_line_is_the_dataframe_column(run, panel, window, scale):
    t = run.df.index.to_numpy()
    sel = t < run.rev_s if window == "first" else t >= run.rev_s
    assert sel.sum() > 0
    if window == "after":
        assert sel.sum() <= figures.MAX_POINTS      # short enough not to be decimated
    line = _line(figures.figure(run, panel), "|b|")
    np.testing.assert_array_equal(line.get_xdata(), t[sel] / scale)
    np.testing.assert_array_equal(line.get_ydata(), run.df["b_norm_m_s2"].to_numpy()[sel] * 1e6)   # µm/s²


def test_first_revolution_is_full_resolution(run):
    line = _line(figures.figure(run, "б"), "|H|")
    assert len(line.get_xdata()) == int((run.t_s < run.rev_s).sum())
    assert np.allclose(np.diff(line.get_xdata()) * 60.0, 1.0)   # 1 s steps, in minutes


def test_minmax_decimation_keeps_extremes_and_order():
    t = np.arange(0.0, 2 * 86400, 10.0)
    rng = np.random.default_rng(1)
    y = np.sin(2 * np.pi * t / 2760.0) + 0.1 * rng.standard_normal(len(t))
    x, yd = figures.decimate_minmax(t, y, 5000)
    assert len(x) <= 5000 and np.all(np.diff(x) > 0)
    assert (x[0], x[-1]) == (t[0], t[-1])
    assert yd.max() == y.max() and yd.min() == y.min()
    # every decimated sample is an original one
    idx = np.searchsorted(t, x)
    np.testing.assert_array_equal(y[idx], yd)
    # the envelope survives: a window's max and min are kept within a bucket (7 samples) of it
    for i in range(20, len(t) - 70, 499):
        m = (x >= t[i - 20]) & (x <= t[i + 69])
        assert yd[m].max() >= y[i:i + 50].max() and yd[m].min() <= y[i:i + 50].min()
    short = np.arange(10.0)
    np.testing.assert_array_equal(figures.decimate_minmax(short, short, 5000)[1], short)


def test_long_panels_are_decimated():
    r = simulate(preset("II", "solar", duration_s=5600.0 + 10 * 6000.0))
    n_after = int((r.t_s >= r.rev_s).sum())
    assert n_after > figures.MAX_POINTS
    line = _line(figures.figure(r, "г"), "|Ḣ|")
    assert len(line.get_ydata()) <= figures.MAX_POINTS
    after = r.df["Hdot_norm_Nm"].to_numpy()[r.t_s >= r.rev_s]
    assert line.get_ydata().max() == after.max() and line.get_ydata().min() == after.min()


@pytest.mark.parametrize("panel", ["д", "A", "ab", "e", "", None, 1])
def test_unknown_panel_is_rejected(run, panel):
    with pytest.raises(ValueError, match="panel"):
        figures.figure(run, panel)


@pytest.fixture(scope="module")
def saved(run, tmp_path_factory):
    """save_paper_figures of two runs into a new folder: (the folder, the paths it returned)."""
    out = tmp_path_factory.mktemp("saved") / "figs"
    return out, figures.save_paper_figures({("II", "solar"): run, ("I", "orbital"): run}, out)


def test_save_paper_figures_writes_valid_pngs(saved):
    out, paths = saved
    expected = [f"fig2{c}.png" for c in "abcd"] + [f"orbitI_orbital_{c}.png" for c in "abcd"]
    assert [p.name for p in paths] == expected
    assert all(isinstance(p, Path) and p.parent == out for p in paths)
    assert sorted(p.name for p in out.iterdir()) == sorted(expected)   # no temp files left
    for p in paths:
        assert p.read_bytes()[:8] == PNG_SIGNATURE
        img = matplotlib.image.imread(p)
        assert img.ndim == 3 and img.shape[0] > 500 and img.shape[1] > 800


def test_paper_figure_numbers():
    assert figures.PAPER_FIGURES == {("I", "solar"): "1", ("II", "solar"): "2", ("II", "orbital"): "3"}


def test_interrupted_save_keeps_the_old_png_and_leaves_no_temp(run, saved, tmp_path, monkeypatch):
    import shutil
    for c in "abcd":                                # the set save_paper_figures wrote for this run
        shutil.copy(saved[0] / f"fig2{c}.png", tmp_path)
    before = (tmp_path / "fig2a.png").read_bytes()

    def broken_savefig(self, fname, **kw):
        Path(fname).write_bytes(PNG_SIGNATURE + b"truncated")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(KeyboardInterrupt):
        figures.save_paper_figures({("II", "solar"): run}, tmp_path)
    assert (tmp_path / "fig2a.png").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"fig2{c}.png" for c in "abcd"]


def test_no_pyplot_and_no_global_figures():
    code = ("import sys, workbench.output.figures; "
            "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("panel, spiky", [("а", "|b|"), ("б", "|Ḣ|")])
def test_first_revolution_shows_the_steady_level(run, panel, spiky):
    """The start-up spike (~300 µm/s², ~3 N·m) runs off scale; every strip's limits fit its data
    after the transient as claims.metrics measures it (~30 s here)."""
    from workbench import claims
    t_tr = claims.metrics(run)["transient_s"]
    fig = figures.figure(run, panel)
    found = False
    for ax in fig.axes:
        lines = ax.get_lines()
        if not lines:
            continue
        x = lines[0].get_xdata() * 60.0                      # s
        late = np.concatenate([ln.get_ydata()[x >= t_tr - 1e-6] for ln in lines])
        lo, hi = ax.get_ylim()
        assert lo <= late.min() and late.max() <= hi, [ln.get_label() for ln in lines]
        assert hi - lo <= 1.5 * np.ptp(late)
        if spiky in [ln.get_label() for ln in lines]:
            spike = max(np.abs(ln.get_ydata()[x < t_tr]).max() for ln in lines)
            assert spike > 10 * max(abs(lo), abs(hi))                       # the spike is off scale …
            assert any("off scale" in txt.get_text() for txt in ax.texts)   # … and the axes say so
            found = True
    assert found


def test_b_has_a_microgravity_axis_and_no_offset_ticks(run):
    fig = figures.figure(run, "а")
    fig.canvas.draw()
    (ax_b,) = [a for a in fig.axes if a.get_lines() and a.get_lines()[0].get_label() == "b₁"]
    ug = [a for a in ax_b.child_axes if "µg" in a.get_ylabel()]
    assert len(ug) == 1
    lo, hi = ax_b.get_ylim()
    ulo, uhi = ug[0].get_ylim()
    np.testing.assert_allclose([ulo, uhi], [lo / 9.80665, hi / 9.80665])      # 1 µg = 9.80665 µm/s²
    for p in "абвг":
        f = figures.figure(run, p)
        f.canvas.draw()
        for ax in f.axes:
            assert ax.yaxis.get_major_formatter().get_offset() in ("", None) or "e" in \
                ax.yaxis.get_major_formatter().get_offset() and "+" not in ax.yaxis.get_major_formatter().get_offset()


def test_orbital_omega_components_get_their_own_strips():
    """ω₂ ≈ ω₀ = 0.065 deg/s beside ω₁, ω₃ within ±1e-4 deg/s: on one axis they would be flat."""
    r = simulate(preset("II", "orbital", duration_s=9000.0))
    fig = figures.figure(r, "в")
    for ax in fig.axes:
        ys = [ln.get_ydata() for ln in ax.get_lines()]
        if len(ys) > 1:
            spans = [np.ptp(y) for y in ys]
            total = np.ptp(np.concatenate(ys))
            assert total <= 20 * min(spans), [ln.get_label() for ln in ax.get_lines()]
    labels = _labels(fig)
    assert {"ω₁", "ω₂", "ω₃", "b₁", "|b|"} <= set(labels)


def test_group_by_scale_splits_a_constructed_offset():
    t = np.linspace(0, 10, 500)
    a, b, c = np.sin(t), 100 + 0.001 * np.sin(t), 2 * np.cos(t)
    assert figures.group_by_scale([a, b, c]) == [[0, 2], [1]]


# ---------------------------------------------------------------- drawing in other processes
def _pixels(fig):
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=figures.DPI)
    buf.seek(0)
    return matplotlib.image.imread(buf)


def test_panel_data_is_drawn_without_pandas_or_numba(run, tmp_path):
    """What the worker processes receive: plain arrays; drawn there with neither pandas nor
    numba loaded, pixel for pixel the figure of the Run."""
    import pickle

    data = figures.PanelData.of(run)
    (tmp_path / "data.pkl").write_bytes(pickle.dumps(data))
    code = ("import pickle, sys\n"
            "from workbench import figures\n"
            f"data = pickle.loads(open({str(tmp_path / 'data.pkl')!r}, 'rb').read())\n"
            f"figures.figure(data, 'а').savefig({str(tmp_path / 'a.png')!r}, dpi=figures.DPI)\n"
            "print(sorted(m for m in ('pandas', 'numba', 'workbench.study.simulate') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    np.testing.assert_array_equal(matplotlib.image.imread(tmp_path / "a.png"), _pixels(figures.figure(run, "а")))


def test_figure_pool_draws_every_panel_once_in_order(run, tmp_path):
    from workbench.output.figure_worker import FigurePool

    pool = FigurePool()
    try:
        data = figures.PanelData.of(run)
        pool.draw(tmp_path, {("II", "solar"): data})
        pool.draw(tmp_path, {("I", "orbital"): data})
        paths = pool.result()
    finally:
        pool.stop()
    assert [p.name for p in paths] == [f"fig2{c}.png" for c in "abcd"] + [f"orbitI_orbital_{c}.png" for c in "abcd"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)   # no temporaries
    for p in paths[:4]:
        np.testing.assert_array_equal(matplotlib.image.imread(p)[..., :3],
                                      _pixels(figures.figure(run, figures._panel(p.name[-5])))[..., :3])
    assert pool._proc.returncode == 0


def _forked(process, timeout_s=30.0):
    t = time.monotonic()
    while not process.children() and time.monotonic() - t < timeout_s:
        time.sleep(0.02)
    return process.children()


def test_figure_pool_failure_is_one_line_and_leaves_no_process(run, tmp_path):
    import psutil

    from workbench.output.figure_worker import FigurePool, FigureWorkerError

    data = figures.PanelData.of(run)
    broken = figures.PanelData(data.orbit, data.mode, data.rev_s, data.transient_s, data.t_s,
                               {k: v for k, v in data.columns.items() if k != "b1_m_s2"})
    pool = FigurePool()
    workers = psutil.Process(pool._proc.pid)
    try:
        pool.draw(tmp_path, {("II", "solar"): broken})
        forked = _forked(workers)                   # forked once the data has come
        with pytest.raises(FigureWorkerError, match=r"orbit II, solar: KeyError: 'b1_m_s2'") as err:
            pool.result()
        assert "\n" not in str(err.value)
    finally:
        pool.stop()
    assert len(forked) == 1
    assert not workers.is_running() and not any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE
                                                for p in forked)


def test_stopping_figure_pool_midway_ends_both_processes(run, tmp_path):
    import psutil

    from workbench.output.figure_worker import FigurePool

    pool = FigurePool()
    first = psutil.Process(pool._proc.pid)
    data = figures.PanelData.of(run)
    for key in (("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital")):
        pool.draw(tmp_path / "figs", {key: data})
    forked = _forked(first)
    time.sleep(0.5)                                 # drawing
    pool.stop()
    assert len(forked) == 1 and not first.is_running()
    assert not any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in forked)
    made = sorted(p.name for p in (tmp_path / "figs").iterdir()) if (tmp_path / "figs").exists() else []
    time.sleep(0.5)                                 # nothing is written afterwards
    assert (sorted(p.name for p in (tmp_path / "figs").iterdir()) if (tmp_path / "figs").exists() else []) == made


def test_fig3a_notes_sit_above_the_curves_and_the_wrap_is_no_peak():
    """Orbit II, orbital (Fig. 3а): δ lies near ±180°, where the table's values wrap; drawn
    unwrapped, its start-up swing is a few degrees; the note names a value the curve takes.  Every off-scale note
    stands above its axes (y ≥ 1 in axes coordinates), where no curve is drawn."""
    run = simulate(preset("II", "orbital", duration_s=6000.0))
    fig = figures.figure(run, "а")
    notes = [(ax, txt) for ax in fig.axes for txt in ax.texts if "off scale" in txt.get_text()]
    assert notes
    for ax, txt in notes:
        assert txt.get_transform() == ax.transAxes and txt.get_position()[1] >= 1.0, txt.get_text()
    # … and no legend covers a note (both sit above the axes)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax, txt in notes:
        if ax.get_legend() is not None:
            box, leg = txt.get_window_extent(renderer), ax.get_legend().get_window_extent(renderer)
            assert not box.overlaps(leg), (txt.get_text(), box, leg)
    for ax in fig.axes:
        if ax.get_ylabel().startswith("δ"):
            y = np.concatenate([ln.get_ydata() for ln in ax.get_lines()])
            assert np.ptp(y) < 30                                   # no ±180° jump drawn
            for txt in ax.texts:
                peak = float(txt.get_text().split("peak ")[1].split()[0])
                assert y.min() - 0.01 <= peak <= y.max() + 0.01, txt.get_text()   # a value the curve takes

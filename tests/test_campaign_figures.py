"""Campaign figures (workbench/output/campaign_figures.py): the lines are the table's values, the map is
max|b| of the run at the plane's points."""
import numpy as np
import pandas as pd
import pytest

from workbench import campaign_figures as cf
from workbench import merit


def table():
    rows = []
    for k, day in enumerate(["2004-03-03", "2004-03-01", "2004-03-02"]):
        for j, mode in enumerate(("solar", "orbital")):
            rows.append({"key": f"{k}{j}", "status": "ok", "epoch_utc": f"{day}T00:00:00Z", "mode": mode,
                         **{c: (k + 1) * (j + 2) * (merit.MICRO_G_M_S2 if c.endswith("m_s2") else 0.1)
                            for c, *_ in cf.PANELS}})
    rows.append({"key": "x", "status": "failed", "epoch_utc": "2004-03-04T00:00:00Z", "mode": "solar"})
    return pd.DataFrame(rows)


def test_merit_lines_are_the_table_in_date_order():
    t = table()
    fig = cf.merit_vs_date(t)
    ax = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines() if not ln.get_label().startswith("_")}
    assert {"solar", "orbital"} <= set(lines)
    y = lines["solar"].get_ydata()
    # the first panel is the ISS-compliant share (both criteria), the one a reader looks at first;
    # dates sorted: 1, 2, 3 March are rows k = 1, 2, 0 → (k+1)·2·0.1; the failed run is not drawn
    assert cf.PANELS[0][0] == "vol_frac_iss"
    np.testing.assert_allclose(y, [0.4, 0.6, 0.2])
    assert len(lines["solar"].get_xdata()) == 3
    with pytest.raises(ValueError, match="no column"):
        cf.merit_vs_date(t.drop(columns="H_rate_Nms_per_day"))


SOLAR_RED, ORBITAL_BLUE = (228, 26, 28), (55, 126, 184)    # the campaign's mode colours (style.py)


def test_merit_figure_spans_the_campaign_with_labelled_lines_and_the_recordings_colours():
    import matplotlib.colors as mc
    import matplotlib.dates as md
    t = table()
    fig = cf.merit_vs_date(t)
    first, last = pd.Timestamp("2004-03-01"), pd.Timestamp("2004-03-03")
    assert fig._suptitle is not None and "2004-03-01 to 2004-03-03" in fig._suptitle.get_text()
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        lo, hi = (md.num2date(x).replace(tzinfo=None) for x in ax.get_xlim())
        # the 3-day campaign, not stretched to the paper's epochs of 15 and 29 February
        assert first - pd.Timedelta(days=1) <= pd.Timestamp(lo) <= first
        assert last <= pd.Timestamp(hi) <= last + pd.Timedelta(days=1)
        labels = [ln.get_label() for ln in ax.get_lines()]
        assert labels and not any(lab.startswith("_") for lab in labels)     # every line labelled
        assert ax.get_legend() is not None
        colours = {ln.get_label(): tuple(round(c * 255) for c in mc.to_rgb(ln.get_color())) for ln in ax.get_lines()}
        assert colours["solar"] == SOLAR_RED and colours["orbital"] == ORBITAL_BLUE
    ax = fig.axes[[p[0] for p in cf.PANELS].index("pt0_b_max_m_s2")]
    assert "ISS limit 1 µg" in [ln.get_label() for ln in ax.get_lines()]


def test_campaign_recording_spans_the_epochs_with_markers_limits_and_mode_colours(tmp_path):
    import rerun as rr
    from workbench import recording
    t = table()
    path = recording.write_campaign_recording(tmp_path / "campaign.rrd", t)
    views = recording.blueprint_views(path)
    series = [v for v in views if v["class"] == "TimeSeries"]
    first_s, last_s = (np.datetime64(f"2004-03-0{d}T00:00:00", "s").astype(np.int64) for d in (1, 3))
    for v in series:                         # the whole campaign with a margin, not a minute of it
        lo, hi = v["x_range_s"]
        assert lo < first_s and last_s < hi and hi - lo <= 1.5 * (last_s - first_s), v["name"]
    first_tab = series[0]["tab"]
    assert first_tab == "key figures of merit"
    assert [v["origin"] for v in series if v["tab"] == first_tab][0] == "campaign/compartment_iss_compliant"
    for v in series:                                              # the data and the limit inside the range
        assert v["y_range"] is not None
    ep = [np.datetime64(f"2004-03-0{d}T00:00:00", "ns").astype(np.int64) for d in (1, 2, 3)]
    t_ns, v = recording.read_scalars(path, "campaign/b_max_at_P_ug/solar", timeline="epoch")
    assert t_ns.tolist() == ep                                    # a point per epoch, in date order
    np.testing.assert_allclose(v[:, 0], [4, 6, 2])                # (k+1)·2 µg at 1, 2, 3 March
    t_ns, v = recording.read_scalars(path, "campaign/b_max_at_P_ug/limit", timeline="epoch")
    assert t_ns.tolist() == [ep[0], ep[-1]] and v[:, 0].tolist() == [1.0, 1.0]   # ISS 1 µg across the span
    static = {}
    for chunk in rr.chunk.RrdReader(str(path)).stream().filter(content="campaign/b_max_at_P_ug/**", is_static=True):
        rb = chunk.to_record_batch()
        for c in rb.schema.names:
            static.setdefault(str(chunk.entity_path).strip("/"), {})[c] = rb.column(c).to_pylist()[0]
    solar = static["campaign/b_max_at_P_ug/solar"]
    assert "SeriesPoints:markers" in solar                        # a marker at each epoch
    rgb = lambda c: ((c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255)
    assert rgb(solar["SeriesLines:colors"][0]) == SOLAR_RED
    assert rgb(static["campaign/b_max_at_P_ug/orbital"]["SeriesLines:colors"][0]) == ORBITAL_BLUE
    assert static["campaign/b_max_at_P_ug/limit"]["SeriesLines:names"] == ["ISS limit 1 µg"]


def test_campaign_summary_has_a_row_per_mode_in_micro_g():
    from workbench import campaign_cli
    t = table()
    df = campaign_cli.summary_table(t)
    assert list(df.index) == ["solar", "orbital"]
    assert df.loc["solar", "max|b| at P, µg"] == pytest.approx(6.0)     # the worst run: (2+1)·2
    assert df.loc["orbital", "max|b| at P, µg"] == pytest.approx(9.0)
    assert df.loc["solar", "runs"] == 3                                # the failed run is left out
    text = campaign_cli.summary_text(t)
    assert text.count("\n| solar |") == 1 and "ISS-compliant" in text


def test_compartment_map_is_max_b_of_the_run():
    from workbench import Params, simulate
    run = simulate(Params(orbit="II", mode="orbital", duration_s=7000.0))
    X1, X2, B = cf.compartment_plane(run, x3_m=0.3, n1=9, n2=5)
    assert np.all(np.hypot(X2, 0.3) <= run.params.satellite.R_m + 1e-12)
    first = int(np.searchsorted(run.t_s, run.rev_s))
    for i, j in [(0, 0), (4, 2), (8, 4)]:
        b = run.b_at([X1[i, j], X2[i, j], 0.3])[first:]
        assert B[i, j] == pytest.approx(np.linalg.norm(b, axis=1).max(), rel=1e-12)
    fig = cf.compartment_map(run)
    assert "orbital" in fig.axes[0].get_title()
    with pytest.raises(ValueError, match="x3_m=2"):
        cf.compartment_plane(run, x3_m=2.0)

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
    assert set(lines) == {"solar", "orbital"}
    y = lines["solar"].get_ydata()
    # the first panel is the ISS-compliant share (both criteria), the one a reader looks at first;
    # dates sorted: 1, 2, 3 March are rows k = 1, 2, 0 → (k+1)·2·0.1; the failed run is not drawn
    assert cf.PANELS[0][0] == "vol_frac_iss"
    np.testing.assert_allclose(y, [0.4, 0.6, 0.2])
    assert len(lines["solar"].get_xdata()) == 3
    with pytest.raises(ValueError, match="no column"):
        cf.merit_vs_date(t.drop(columns="H_rate_Nms_day"))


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

"""notebooks/momentum_management.ipynb runs top to bottom (quick: 2-day runs and two epochs of the
year; CI: 30 days and the year weekly), and what it shows holds on its own tables: the TEA bounds H
in orbital mode, the solar turn does not (docs/model.md §14.3, §14.6), b stays quasi-static, and
over the year the orbital days to capacity grow with management.  Uses the runner of
test_notebooks.py."""
from test_notebooks import _full, execute

PROBE = ('{"table": {"|".join(k): {c: float(v) for c, v in row.items() if isinstance(v, (int, float))}'
         ' for k, row in table.iterrows()},'
         ' "claims": report.to_dict("records"), "days": float(DAYS),'
         ' "e1": [float(M[:, 0].min()), float(M[:, 0].max())],'
         ' "year": year.to_dict("records"), "paths": {m: str(p) for m, p in paths.items()}}')


def test_momentum_management_notebook(tmp_path, pytestconfig):
    c = execute("momentum_management.ipynb", PROBE, tmp_path, _full(pytestconfig))
    t = c["table"]
    # (Gψ): the e1⁰ part keeps one sign for every ψ (orbit I, sin 2φ < 0)
    assert c["e1"][1] < 0
    for orbit in ("I", "II"):
        none, lim = t[f"{orbit}|orbital|none"], t[f"{orbit}|orbital|limit"]
        # the TEA: the late accumulation a fraction of the unmanaged (≤ 5 % over 30 days)
        assert lim["H_rate_last_Nms_per_day"] <= (0.05 if c["days"] >= 30 else 0.5) * none["H_rate_last_Nms_per_day"]
        assert lim["H_max_Nms"] < 0.5 * none["H_max_Nms"] or c["days"] < 3
        s_none, s_lim = t[f"{orbit}|solar|none"], t[f"{orbit}|solar|limit"]
        # the solar turn does not bound H: the managed |H| as large as the unmanaged, within 10 %
        assert s_lim["H_max_Nms"] >= 0.9 * s_none["H_max_Nms"]
        assert s_lim["H_rate_last_Nms_per_day"] >= 0.5 * s_none["H_rate_last_Nms_per_day"]
    claims = c["claims"]
    assert len(claims) == 16
    for row in claims:
        if "quasi-static" in row["claim"] or "costs little" in row["claim"]:
            assert row["holds"], row
        if "bounds H" in row["claim"] and "solar" in row["run"]:
            assert not row["holds"], row          # the finding, stated as it is
        if "bounds H" in row["claim"] and "orbital" in row["run"] and c["days"] >= 30:
            assert row["holds"], row
    # the year: every epoch's orbital days to capacity grow with management
    year = {(r["epoch_utc"], r["mode"], r["momentum"]): r for r in c["year"]}
    epochs = {e for e, _, _ in year}
    assert len(epochs) >= 2
    for e in epochs:
        assert year[(e, "orbital", "limit")]["H_days_to_capacity"] > 2 * year[(e, "orbital", "none")]["H_days_to_capacity"]
    for p in c["paths"].values():
        assert p.endswith(".rrd")
    assert (tmp_path / "momentum_orbital.rrd").stat().st_size > 0

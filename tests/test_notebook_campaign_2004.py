"""notebooks/campaign_2004.ipynb runs top to bottom (quick: three epochs; CI: the year on Dask), and
what it shows holds on its own table.  Uses the runner of test_notebooks.py."""
import math

from test_notebooks import _full, execute

PROBE = ('{"n": len(table), "not_ok": int((table["status"] != "ok").sum()),'
         ' "phi_min": float(phi_year.min()), "phi_max": float(phi_year.max()),'
         ' "inc_deg": float(np.degrees(orbit_family.mean_orbit()["inc_rad"])),'
         ' "rows": ok[["mode", "phi0_deg", "array_cos_mean", "array_power_frac", "shadow_frac"]].to_dict("records"),'
         ' "paper_I": {k: float(v) for k, v in compare["paper run (orbit I)"].items()},'
         ' "family_I": {k: float(v) for k, v in compare["campaign (family at I)"].items()},'
         ' "maps": maps, "wheels": wheels.to_dict("records")}')


def test_campaign_notebook(tmp_path, pytestconfig):
    c = execute("campaign_2004.ipynb", PROBE, tmp_path, _full(pytestconfig))
    assert c["not_ok"] == 0 and c["n"] >= 6
    # a progress line per run, rewritten in place ("\r"), the last one saying all are done; and the
    # campaign recording written where the notebook says
    runs = c["n"]
    progress = [o for o in c["_stdout"] if f"[{runs}/{runs}] done {runs}" in o]
    assert len(progress) == 1 and progress[0].count("\r") == runs, c["_stdout"]
    assert (tmp_path / "campaign_2004.rrd").stat().st_size > 0
    assert any("campaign_2004.rrd" in o for o in c["_stdout"])
    # φ over the year: bounded by ±(i + ε), and it nearly reaches the bound both ways
    bound = c["inc_deg"] + 23.44
    assert -bound <= c["phi_min"] < -(bound - 3) and bound - 3 < c["phi_max"] <= bound
    for r in c["rows"]:
        if r["mode"] == "solar":  # Ox2 on the Sun (paper (11)): full power except in shadow
            assert r["array_cos_mean"] > 0.999
            assert abs(r["array_power_frac"] - (1 - r["shadow_frac"])) < 2e-3
        else:  # Ox2 = ±OX2 facing the Sun at the epoch (--ox2 auto): cos = |sin φ| there, φ moving
            #    by at most ~6°/day over the 2 days
            lo = max(math.sin(math.radians(abs(r["phi0_deg"]) - 13)), 0.0) - 0.01
            hi = math.sin(math.radians(min(abs(r["phi0_deg"]) + 13, 90))) + 0.01
            assert lo <= r["array_cos_mean"] <= hi, r
    # at orbit I's epoch the family is orbit I: the paper run's figures of merit
    for k, v in c["paper_I"].items():
        assert math.isclose(c["family_I"][k], v, rel_tol=1e-6, abs_tol=1e-12), k
    for m in c["maps"].values():
        assert m["min_ug"] < 1.0 < m["max_ug"]  # part of the plane meets 1 µg, part does not
    # with and without momentum management: at every epoch the managed orbital run (the
    # torque-equilibrium attitude) takes longer to fill the wheels and holds less momentum
    runs = {}
    for w in c["wheels"]:
        assert w["status"] == "ok", w
        runs.setdefault((w["epoch_utc"], w["mode"]), {})[w["momentum"]] = w
    orbital = [v for (e, m), v in runs.items() if m == "orbital"]
    assert orbital and all(set(v) == {"none", "limit"} for v in runs.values())
    for v in orbital:
        assert v["limit"]["H_days_to_capacity"] > 3 * v["none"]["H_days_to_capacity"], v
        assert v["limit"]["H_max_Nms"] < v["none"]["H_max_Nms"], v

"""notebooks/atmosphere_sensitivity.ipynb runs top to bottom (quick: one revolution + 6 h per run;
CI: the paper's full runs), and what it shows holds on its own arrays.  Uses the runner of
test_notebooks.py."""
from test_notebooks import _full, execute

PROBE = ('{"table": {"|".join(k): {c: float(v) for c, v in row.items()} for k, row in table.iterrows()},'
         ' "factors": {"|".join(k): {c: float(v) for c, v in row.items()} for k, row in factors.iterrows()},'
         ' "changed": len(changed), "paths": {m: str(p) for m, p in paths.items()}}')


def test_atmosphere_sensitivity_notebook(tmp_path, pytestconfig):
    c = execute("atmosphere_sensitivity.ipynb", PROBE, tmp_path, _full(pytestconfig))
    t, f = c["table"], c["factors"]
    for orbit, mode in (("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital")):
        for v in ("gost_observed", "msis_observed"):
            row = t[f"{orbit}|{mode}|{v}"]
            # the quieter Sun of February 2004: lower density, by the factor the models give
            fac = f[f"{orbit}|{mode}|{v}"]
            assert 0.45 < row["rho_mean_kg_m3/paper"] < 0.8
            assert abs(fac["what the runs saw"] / fac["models along the same positions"] - 1) < 0.01
            # the drag part of b follows the density
            assert abs(row["b_drag_max_m_s2/paper"] / row["rho_mean_kg_m3/paper"] - 1) < 0.35
            if mode == "orbital":   # the aerodynamic torque keeps one sign: H follows the density
                assert abs(row["H_rate_Nms_per_day/paper"] / row["rho_mean_kg_m3/paper"] - 1) < 0.1
        # NRLMSIS 2.1 is thinner still than GOST with the same observed indices
        assert t[f"{orbit}|{mode}|msis_observed"]["rho_mean_kg_m3"] < t[f"{orbit}|{mode}|gost_observed"]["rho_mean_kg_m3"]
    for p in c["paths"].values():
        assert p.endswith(".rrd")

"""GOST R 25645.166-2004 model against the project reference (doc + test vectors).

Reference files live in tests/data/ (provenance: tests/data/README.md). They are required: a
missing file makes the tests fail, not skip.
"""

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest

from workbench.environment import atmosphere_gost as ag
from workbench.environment.geodesy import geodetic_height_m

REF_DIR = Path(__file__).resolve().parent / "data"
DOC = REF_DIR / "gost-r-25645-166-2004-tables.md"
CSV = REF_DIR / "gost-r-25645-166-2004-vectors.csv"
F0S = (75, 100, 125, 150, 175, 200, 250)


def _read(path: Path) -> str:
    if not path.is_file():
        pytest.fail(f"reference file missing: {path} (expected in tests/data/)")
    return path.read_text(encoding="utf-8")


def _reference_rows():
    if not CSV.is_file():
        return [None]  # the test then fails with the path in the message
    with CSV.open(newline="", encoding="utf-8") as f:
        return [r for r in csv.DictReader(f) if r["status"] == "reference"]


REF_ROWS = _reference_rows()


def _md_tables(text):
    """{table name: {row label: [cells]}} for every '**Table X**' block of tests/data/gost-r-25645-166-2004-tables.md §4."""
    out = {}
    for m in re.finditer(r"^\*\*Table ([^*]+)\*\*.*?\n\n((?:\|.*\n)+)", text, re.M):
        rows = [[c.strip() for c in ln.strip().strip("|").split("|")]
                for ln in m.group(2).strip().splitlines()]
        out[m.group(1)] = {r[0]: r[1:] for r in rows[2:]}
    return out


def _column(j):
    return ag.F0_LEVELS[j], ag.column_table(j)


# --- coefficients --------------------------------------------------------------------------------
def test_reference_vector_count():
    assert REF_ROWS != [None], f"reference file missing: {CSV}"
    assert len(REF_ROWS) == 98


def test_coefficients_match_doc_tables():
    T = _md_tables(_read(DOC))
    fam = {"a": 7, "b": 5, "c": 5, "e": 5, "l": 5}
    arrays = {"L-a": ag._L_A, "U-a": ag._U_A, "L-b": ag._L_B, "U-b": ag._U_B, "L-c": ag._L_C,
              "U-c": ag._U_C, "L-e": ag._L_E, "U-e": ag._U_E, "L-l": ag._L_L, "U-l": ag._U_L}
    n_checked = 0
    for name, arr in arrays.items():
        f = name[-1]
        assert arr.shape == (fam[f], 7)
        for k in range(fam[f]):
            np.testing.assert_array_equal(arr[k], [float(x) for x in T[name][f"{f}{k}"]], name)
            n_checked += 7
        if name.startswith("U-"):
            sw = [float(x) for x in T[name][f"h_sw({f}), km"]]
            np.testing.assert_array_equal(ag._H_SW_KM["abcel".index(f)], sw, name)
            n_checked += 7
    for name, arr, labels in (("C-d", ag._C_D, ["d0", "d1", "d2", "d3", "d4"]),
                              ("C-n/phi1", ag._C_N, ["n0", "n1", "n2"]),
                              ("C-n/phi1", ag._C_PHI1_RAD, ["phi1, rad"]),
                              ("C-e5..e8", ag._C_KP, ["e5", "e6", "e7", "e8"]),
                              ("C-et", ag._C_KPT, ["et5", "et6", "et7", "et8"])):
        for k, lab in enumerate(labels):
            np.testing.assert_array_equal(arr[k], [float(x) for x in T[name][lab]], name)
            n_checked += 7
    np.testing.assert_array_equal(ag._A_SEMIANNUAL, [float(x) for x in T["A"]["A_i"]])
    n_checked += 9
    # 76 distinct entries per column x 7 + A_0..A_8 (the doc's "about 709" counts the shared
    # d, n, phi1, e5..e8, et5..et8 rows once per range)
    assert n_checked == 541
    assert set(T) == set(arrays) | {"C-d", "C-n/phi1", "C-e5..e8", "C-et", "A"}
    # the disputed entries, as printed (tests/data/README.md; docs/model.md §9)
    assert ag._U_C[0, 4] == -31.8442 and ag._U_C[0, 6] == -147.859
    assert ag._C_D[4, 5] == -4.27908e-13 and ag._A_SEMIANNUAL[6] == -1.0966e-12
    assert ag._U_A[5, 5] == 3.04913e-14 and ag._U_C[2, 6] == -6.71937e-4


def test_column_table_packing():
    for j in range(7):
        t = ag.column_table(j)
        assert t.dtype == np.float64 and t.shape == (ag.TABLE_LEN,)
        assert t[ag.OFF_F0] == ag.F0_LEVELS[j]
        assert t[ag.OFF_PHI1] == ag._C_PHI1_RAD[0, j]
        np.testing.assert_array_equal(t[ag.OFF_A_HI:ag.OFF_A_HI + 7], ag._U_A[:, j])
        np.testing.assert_array_equal(t[ag.OFF_D:ag.OFF_D + 5], ag._C_D[:, j])
        np.testing.assert_array_equal(t[ag.OFF_A_SEMI:ag.OFF_A_SEMI + 9], ag._A_SEMIANNUAL)
    with pytest.raises(ValueError):
        ag.column_table(7)


@pytest.mark.parametrize("F81,j", [(10, 0), (75, 0), (87.4, 0), (87.5, 1), (112.5, 2),
                                   (137.5, 3), (150, 3), (162.5, 4), (187.5, 5), (224.9, 5),
                                   (225, 6), (400, 6)])
def test_select_column(F81, j):
    assert ag.select_column(F81) == j


def test_kp_from_ap():
    assert ag.kp_from_ap(12) == pytest.approx(8 / 3, abs=1e-15)
    assert ag.kp_from_ap(27) == pytest.approx(4.0, abs=1e-15)
    assert ag.kp_from_ap(50) == pytest.approx(5.0 + 1 / 12, abs=1e-15)
    assert ag.kp_from_ap(0) == 0.0
    assert ag.kp_from_ap(400) == pytest.approx(9.0, abs=1e-15)
    np.testing.assert_allclose(ag.kp_from_ap([0, 12, 27]), [0, 8 / 3, 4], atol=1e-15)
    for bad in (-1, 400.5, float("nan")):
        with pytest.raises(ValueError, match="Ap="):
            ag.kp_from_ap(bad)


# --- the 98 reference vectors ---------------------------------------------------------------------
def _row_id(r):
    return "missing-csv" if r is None else r["case_id"]


@pytest.mark.parametrize("row", REF_ROWS, ids=[_row_id(r) for r in REF_ROWS])
def test_reference_vector(row):
    if row is None:
        pytest.fail(f"reference file missing: {CSV}")
    g = {k: float(v) for k, v in row.items()
         if k not in ("case_id", "group", "implementation", "status", "utc_iso", "note")}
    j = ag.select_column(g["F81"])
    F0, table = _column(j)
    assert F0 == g["F0_selected"]
    assert ag.kp_from_ap(g["Ap"]) == pytest.approx(g["Kp_used"], abs=5e-11)
    r_G = np.array([g["x_km"], g["y_km"], g["z_km"]])
    gst = g["S0_gmst_0hUT_rad"] + ag.OMEGA_EARTH_RAD_S * g["t_ut_s"]
    cphi = ag.cos_phi_apex_nb(r_G, g["sun_ra_rad"], g["sun_dec_rad"], gst, table[ag.OFF_PHI1])
    # cos_phi printed to 1e-10; inputs (xyz to 1 mm, angles to 1e-10 rad) add a few 1e-10
    assert abs(cphi - g["cos_phi"]) < 1e-9
    args = (g["alt_km"], cphi, g["doy_used"], g["F107"], g["F81"], g["Kp_used"], F0, table)
    rho_n, *K = ag.factors_nb(*args)
    rho = ag.density_nb(*args)
    # relative checks written out: pytest.approx's default abs=1e-12 would swamp kg/m^3 values
    assert abs(rho / g["rho_kg_m3"] - 1.0) < 1e-9
    assert abs(rho_n / g["rho_night_kg_m3"] - 1.0) < 1e-9
    # K0..K4 are printed with 8 decimals: agree to half a unit of the last digit
    for k, name in enumerate(("K0", "K1", "K2", "K3", "K4")):
        assert abs(K[k] - g[name]) <= 0.5e-8 + 1e-12, name
    # the numpy-facing API gives the same
    f = ag.factors(g["alt_km"], cphi, g["doy_used"], g["F107"], g["F81"], g["Ap"])
    assert abs(f.rho_kg_m3 / rho - 1.0) < 1e-9 and f.F0 == F0  # Kp from Ap, not rounded Kp_used
    # full chain from the Earth-fixed position: the geodetic height of the xyz (rounded to 1 mm
    # in the file) is alt_km to < 1 mm ...
    r_G_m = r_G * 1e3
    h_geo_km = geodetic_height_m(r_G_m) * 1e-3
    assert abs(h_geo_km - g["alt_km"]) < 1e-6
    rho_pos = ag.density_at_position(r_G_m, g["sun_ra_rad"], g["sun_dec_rad"], gst,
                                     g["doy_used"], g["F107"], g["F81"], g["Ap"])
    Kp = ag.kp_from_ap(g["Ap"])
    rho_h = ag.density_nb(h_geo_km, cphi, g["doy_used"], g["F107"], g["F81"], Kp, F0, table)
    assert abs(rho_pos / rho_h - 1.0) < 1e-12
    # ... so it reproduces the reference except exactly at a switch altitude, where the
    # sub-mm rounding may land on the other side of the discontinuity (docs/model.md §9)
    if g["alt_km"] not in table[ag.OFF_HSW:ag.OFF_HSW + 5]:
        assert abs(rho_pos / g["rho_kg_m3"] - 1.0) < 1e-6


# --- the standard's tabulated values (tables §5) --------------------------------------------------
def _half_unit(printed: str, sig: int | None = None) -> float:
    """Half a unit of the last printed digit (3 significant digits for Table 4 values)."""
    v = float(printed)
    if sig is not None:
        return 0.5 * 10.0 ** (math.floor(math.log10(abs(v))) - sig + 1)
    dec = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0 ** (-dec)


def _section5():
    text = _read(DOC)
    return text[text.index("## 5. Check values"):text.index("## 6.")]


def test_table4_night_density():
    rows = re.findall(r"^\| (\d+) \|((?: [0-9.e+-]+ \([0-9.e+-]+\) \|){7})$", _section5(), re.M)
    assert len(rows) == 10
    for h, cells in rows:
        pairs = re.findall(r"([0-9.e+-]+) \(([0-9.e+-]+)\)", cells)
        for j, (computed, printed) in enumerate(pairs):
            F0, table = _column(j)
            rho_n = ag.factors_nb(float(h), 0.0, 1.0, F0, F0, 0.0, F0, table)[0]
            # the standard's Table 4, 3 significant digits
            assert abs(rho_n - float(printed)) <= _half_unit(printed, 3) * (1 + 1e-6), (h, F0)
            # the tables' own 5-digit evaluation
            assert abs(rho_n - float(computed)) <= _half_unit(computed, 5) * (1 + 1e-6), (h, F0)


def test_height_factors_360km():
    sec = _section5()
    keys = {"l-polynomial (K0')": "K0p", "c-polynomial (K1')": "K1p", "d-polynomial (K2')": "K2p",
            "b-polynomial (K3')": "K3p", "e0..e4-polynomial (K4')": "K4p"}
    for label, key in keys.items():
        line = next(ln for ln in sec.splitlines() if ln.startswith(f"| {label} |"))
        pairs = re.findall(r"([0-9.e+-]+) \(([0-9.e+-]+)\)", line)
        assert len(pairs) == 7
        for j, (computed, printed) in enumerate(pairs):
            v = ag.height_factors(360.0, j)[key]
            assert abs(v - float(printed)) <= 0.0005 + 1e-6, (key, F0S[j])  # standard, 3 dec.
            assert abs(v - float(computed)) <= 0.00005 + 1e-9, (key, F0S[j])
    for j in range(7):
        assert abs(ag.height_factors(360.0, j)["n"] - 3.6574) <= 0.00005
    kp_rows = {"K4''(Kp=0)": 0.0, "K4''(Kp=8/3 (Ap 12))": 8 / 3, "K4''(Kp=4 (Ap 27))": 4.0,
               "K4''(Kp=5.0833 (Ap 50))": 5.0 + 1 / 12}
    for label, kp in kp_rows.items():
        line = next(ln for ln in sec.splitlines() if ln.startswith(f"| {label} |"))
        cells = [c.strip() for c in line.strip().strip("|").split("|")][1:]
        for j, c in enumerate(cells):
            assert abs(ag.kp_polynomial(kp, j) - float(c)) <= _half_unit(c) + 1e-12, (label, j)


def test_semiannual_function():
    expected = {1: -0.02778, 46: -0.01279, 60: 0.03351, 100: 0.09578, 200: -0.22314,
                300: 0.14643}
    for d, a in expected.items():
        assert abs(ag.semiannual_a(d) - a) <= 0.000005 + 1e-12, d
    assert abs(ag.semiannual_a(0) - (-0.0253418)) < 1e-12


# Tables §6: h = 360 km, F10.7 = F81 = 150, Ap = 12; inputs from the vector file's cases.
PROJECT_DENSITIES = {
    "V001": "6.3610e-12", "V002": "7.6847e-12", "V003": "1.2354e-11", "V004": "8.5690e-12",
    "V017": "1.2553e-11", "V018": "6.3571e-12",
    "V009": "6.7694e-12", "V010": "8.6205e-12", "V011": "1.2909e-11", "V012": "8.4091e-12",
}


def test_project_densities_360km():
    rows = {r["case_id"]: r for r in REF_ROWS if r is not None}
    assert set(PROJECT_DENSITIES) <= set(rows), f"reference file missing or incomplete: {CSV}"
    for cid, printed in PROJECT_DENSITIES.items():
        r = rows[cid]
        assert float(r["alt_km"]) == 360.0 and float(r["Ap"]) == 12.0
        gst = float(r["S0_gmst_0hUT_rad"]) + ag.OMEGA_EARTH_RAD_S * float(r["t_ut_s"])
        r_G = np.array([float(r["x_km"]), float(r["y_km"]), float(r["z_km"])])
        cphi = ag.cos_phi_apex_nb(r_G, float(r["sun_ra_rad"]), float(r["sun_dec_rad"]), gst,
                                  ag.column_table(3)[ag.OFF_PHI1])
        rho = ag.density(360.0, cphi, int(r["doy_used"]), 150.0, 150.0, 12.0)
        assert abs(rho - float(printed)) <= _half_unit(printed, 5) * (1 + 1e-6), cid


# --- range checks ------------------------------------------------------------------------------
@pytest.mark.parametrize("h_km", [95.0, 119.999, 1500.001, 2000.0])
def test_out_of_range_altitude(h_km):
    with pytest.raises(ValueError, match=re.escape(f"alt_km={h_km}")):
        ag.density(h_km, 0.5, 46)
    with pytest.raises(ValueError, match="120..1500 km"):
        ag.density(np.array([360.0, h_km]), 0.5, 46)
    F0, table = _column(3)
    assert math.isnan(ag.density_nb(h_km, 0.5, 46.0, 150.0, 150.0, 8 / 3, F0, table))
    assert all(math.isnan(v) for v in ag.factors_nb(h_km, 0.5, 46.0, 150.0, 150.0, 8 / 3,
                                                    F0, table))


def test_error_message_example():
    with pytest.raises(ValueError) as exc:
        ag.density(95.0, 0.0, 46)
    assert str(exc.value) == "alt_km=95.0 is outside the GOST R 25645.166-2004 range 120..1500 km"


def test_range_edges_are_valid():
    rho = ag.density(np.array([120.0, 1500.0]), np.array([1.0, -1.0]), 1)
    assert rho.shape == (2,) and np.all(np.isfinite(rho)) and np.all(rho > 0)


@pytest.mark.parametrize("kwargs,name", [
    (dict(doy=0), "doy"), (dict(doy=367), "doy"), (dict(F107=0.0), "F107"),
    (dict(F81=-5.0), "F81"), (dict(Ap=-1.0), "Ap"), (dict(Ap=401.0), "Ap"),
])
def test_parameter_validation(kwargs, name):
    args = dict(h_km=360.0, cos_phi=0.0, doy=46, F107=150.0, F81=150.0, Ap=12.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=f"^{name}="):
        ag.density(**args)


def test_vectorised_density_matches_scalar():
    h = np.linspace(120.0, 1500.0, 57)
    c = np.cos(np.linspace(0.0, np.pi, 57))
    rho = ag.density(h, c, 60, 170.0, 140.0, 27.0)
    F0, table = _column(ag.select_column(140.0))
    ref = [ag.density_nb(hi, ci, 60.0, 170.0, 140.0, 4.0, F0, table) for hi, ci in zip(h, c)]
    np.testing.assert_array_equal(rho, ref)
    grid = ag.density(h[:, None], c[None, :], 60)
    assert grid.shape == (57, 57)


def test_kernels_callable_from_njit():
    from numba import njit

    from workbench.environment.geodesy import geodetic_height_m

    @njit
    def rhs_like(r_G_m, table):
        h_km = geodetic_height_m(r_G_m) * 1e-3
        c = ag.cos_phi_apex_nb(r_G_m, 5.7240970516, -0.2260471633, 3.0, table[ag.OFF_PHI1])
        return ag.density_nb(h_km, c, 46.0, 150.0, 150.0, 8.0 / 3.0, 150.0, table)

    F0, table = _column(3)
    r = np.array([6738137.0, 0.0, 0.0])
    assert rhs_like(r, table) == ag.density_at_position_nb(r, 5.7240970516, -0.2260471633, 3.0,
                                                           46.0, 150.0, 150.0, 8.0 / 3.0, F0,
                                                           table)

"""GOST R 25645.166-2004 upper-atmosphere density model (120..1500 km).

Standard: GOST R 25645.166-2004 "Earth upper atmosphere. Density model for ballistic support
of flights of artificial Earth satellites" (in force 2005-01-01). The standard's text was not
available; the model and its input conventions are restated in ``docs/model.md`` §9, the
coefficient tables and check values are in ``tests/data/gost-r-25645-166-2004-tables.md`` (its §4,
§5; provenance in ``tests/data/README.md``):

* formulas: docs/model.md §9 (§9.2 switch-altitude rule, §9.3 night density, §9.4-§9.8 K0..K4, §9.9
  result), Kp-ap table: §9.10 (the standard's Table A.1);
* coefficients: the tables' §4, "Plain numbers as printed in the standard", obtained
  from two independent public transcriptions compared number by number:
  Ornstein89/atmosGOST_R_25645_166_2004 (commit c813bc2; table_1/2/3_*.cpp = the standard's
  Tables 1-3) and konelav/gostr25645 (commit 39c25e1; gostr25645.c/.h). Each array below carries
  the tables' name (Table L-a, U-a, ...). Printed values are kept where the standard is
  self-inconsistent (docs/model.md §9): upper c0 for F0 = 175 / 250 = -31.8442 / -147.859
  (Ornstein89 edits them to -31.8432 / -147.828), d4 for F0 = 200 = -4.27908e-13.

Conventions (docs/model.md §9): h = geodetic height above the ellipsoid, km; only the direction of the
Earth-fixed position enters cos(phi); d = day of year with Jan 1 = 1; F10.7, F81 in sfu; daily Kp
in decimal units. Lower-range coefficients are used for 120 <= h <= h_sw, upper for h > h_sw.

Numba kernels (`factors_nb`, `density_nb`, `cos_phi_apex_nb`, `density_at_position_nb`) take
plain floats plus the packed per-column array from `column_table`; they never raise and return NaN
outside 120..1500 km (the caller decides what that means; the model is never extrapolated).
The numpy-facing `density`, `factors`, `density_at_position` validate inputs and raise ValueError.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from numba import types as nt

from workbench.numerics.kernel_types import F8, I8, RO1, kernel
from workbench.environment.geodesy import geodetic_height_m

# --- constants (docs/model.md §9; tables §4) ---
RHO0_KG_M3 = 1.58868e-8  # night density at 120 km, rho_0
OMEGA_EARTH_RAD_S = 7.292115e-5  # Earth rotation rate used by the standard (docs/model.md §9)
H_MIN_KM = 120.0  # validity range of the model (docs/model.md §9)
H_MAX_KM = 1500.0
F0_LEVELS = np.array([75.0, 100.0, 125.0, 150.0, 175.0, 200.0, 250.0])  # docs/model.md §9.1, sfu
AP_MAX = 400.0  # top of the Kp-ap table (Kp = 9)

# Coefficient arrays: rows = coefficient index (a0, a1, ...), columns = the seven F0 levels
# in F0_LEVELS order. Values as printed (tables §4); units: h in km, result dimensionless.

# Switch altitudes h_sw, km, per family (docs/model.md §9.2; the h_sw rows of Tables U-a, U-b, U-c, U-e, U-l).
# Lower range for h <= h_sw, upper for h > h_sw. d (K2), n, phi1, e5..e8 have no switch.
_H_SW_KM = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [         500,          500,          500,          500,          500,          500,          500],  # a  (Table U-a)
    [         600,          660,          760,          800,          860,          900,         1000],  # b  (Table U-b)
    [         640,          700,          760,          820,          860,          920,          980],  # c  (Table U-c)
    [         600,          700,          780,          800,          800,          900,          760],  # e  (Table U-e)
    [         640,          660,          740,          800,          860,          900,          900],  # l  (Table U-l)
], dtype=np.float64)

# Table L-a - night-density exponent, lower range
_L_A = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [     26.8629,      27.4598,      28.6395,      29.6418,      30.1671,      29.7578,      30.7854],  # a0
    [   -0.451674,    -0.463668,    -0.490987,    -0.514957,    -0.527837,    -0.517915,    -0.545695],  # a1
    [  0.00290397,     0.002974,   0.00320649,   0.00341926,   0.00353211,   0.00342699,   0.00370328],  # a2
    [-1.06953e-05,  -1.0753e-05,  -1.1681e-05, -1.25785e-05, -1.30227e-05, -1.24137e-05, -1.37072e-05],  # a3
    [ 2.21598e-08,  2.17059e-08,  2.36847e-08,   2.5727e-08,  2.66455e-08,  2.48209e-08,  2.80614e-08],  # a4
    [-2.42941e-11, -2.30249e-11, -2.51809e-11, -2.75874e-11, -2.85432e-11, -2.58413e-11, -3.00184e-11],  # a5
    [ 1.09926e-14,  1.00123e-14,  1.09536e-14,  1.21091e-14,  1.25009e-14,  1.09383e-14,  1.31142e-14],  # a6
], dtype=np.float64)

# Table U-a - night-density exponent, upper range
_U_A = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [     17.8781,     -2.54909,     -13.9599,     -23.3079,     -14.7264,       -4.912,     -5.40952],  # a0
    [   -0.132025,    0.0140064,    0.0844951,     0.135141,    0.0713256,    0.0108326,   0.00550749],  # a1
    [ 0.000227717,  -0.00016946, -0.000328875, -0.000420802, -0.000228015, -8.10546e-05, -3.78851e-05],  # a2
    [ -2.2543e-07,  3.27196e-07,  5.05918e-07,  5.73717e-07,   2.8487e-07,  1.15712e-07,   2.4808e-08],  # a3
    [ 1.33574e-10,  -2.8763e-10, -3.92299e-10, -4.03238e-10, -1.74383e-10, -8.13296e-11,  4.92183e-12],  # a4
    [-4.50458e-14,  1.22625e-13,  1.52279e-13,  1.42846e-13,  5.08071e-14,  3.04913e-14, -8.65011e-15],  # a5
    [ 6.72086e-18, -2.05736e-17, -2.35576e-17, -2.01726e-17, -5.34955e-18, -4.94989e-18,   1.9849e-18],  # a6
], dtype=np.float64)

# Table L-b - K3 height polynomial, lower range
_L_B = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [   0.0687894,      0.15073,    0.0479451,    0.0223448,  -0.00326391,   -0.0514749,    -0.107255],  # b0
    [ -0.00284077,  -0.00400889,  -0.00239453,   -0.0019798,  -0.00159869, -0.000921059, -0.000174343],  # b1
    [ 1.83922e-05,  2.43937e-05,  1.70335e-05,  1.54101e-05,  1.40443e-05,  1.15147e-05,  9.02759e-06],  # b2
    [ 9.19605e-09, -9.92772e-09, -1.31626e-09,  -2.3543e-09, -3.02287e-09, -1.22901e-09, -3.16512e-10],  # b3
    [-4.16873e-11, -1.82239e-11, -1.74032e-11, -1.24994e-11,  -9.2016e-12, -8.13104e-12,    -6.14e-12],  # b4
], dtype=np.float64)

# Table U-b - K3 height polynomial, upper range
_U_B = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [     23.1584,      33.2732,      39.1961,      43.2469,      49.5738,       11.278,     -52.6184],  # b0
    [  -0.0802147,    -0.111099,     -0.12352,    -0.126973,    -0.138613,   0.00143478,     0.214689],  # b1
    [ 0.000105824,  0.000141421,  0.000149015,  0.000142637,  0.000147851, -3.69846e-05, -0.000294882],  # b2
    [-6.15036e-08, -7.94952e-08,  -7.9705e-08, -7.09985e-08, -6.96361e-08,  3.58318e-08,  1.71171e-07],  # b3
    [ 1.32453e-11,  1.65836e-11,  1.58772e-11,  1.31646e-11,  1.21595e-11, -9.91225e-12, -3.60582e-11],  # b4
], dtype=np.float64)

# Table L-c - K1 height polynomial, lower range
_L_C = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [    -1.04825,     -0.93106,    -0.820867,    -0.744047,    -0.722471,    -0.687482,    -0.739984],  # c0
    [   0.0166305,    0.0141537,    0.0119916,    0.0104743,   0.00980317,   0.00916594,   0.00952854],  # c1
    [-9.24263e-05, -7.29862e-05, -5.79835e-05, -4.78544e-05, -4.25245e-05, -3.80932e-05, -3.62727e-05],  # c2
    [ 2.72382e-07,  2.00294e-07,  1.50707e-07,  1.18513e-07,  9.95544e-08,  8.51275e-08,   7.3887e-08],  # c3
    [-2.41355e-10, -1.62006e-10, -1.13026e-10, -8.31498e-11, -6.55175e-11, -5.29972e-11, -4.23907e-11],  # c4
], dtype=np.float64)

# Table U-c - K1 height polynomial, upper range; c0 for F0=175/250 as printed (docs/model.md §9)
_U_C = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [     50.5034,       61.624,      53.2623,      18.2236,     -31.8442,     -48.7208,     -147.859],  # c0
    [   -0.170541,    -0.192967,    -0.144342,  -0.00840024,     0.168327,     0.222996,     0.531652],  # c1
    [ 0.000217232,  0.000228061,   0.00014659,    -3.88e-05, -0.000262603, -0.000321884, -0.000671937],  # c2
    [-1.21902e-07, -1.18715e-07, -6.46443e-08,  4.31384e-08,  1.65454e-07,  1.91495e-07,  3.64787e-07],  # c3
    [ 2.54037e-11,  2.29638e-11,  1.04227e-11, -1.23832e-11, -3.69355e-11, -4.08067e-11, -7.26268e-11],  # c4
], dtype=np.float64)

# Table L-e - K4 height polynomial, lower range
_L_E = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [   -0.731596,    -0.752175,    -0.570476,    -0.949573,    -0.967598,     -1.02278,    -0.757903],  # e0
    [  0.00597345,   0.00565925,   0.00295802,   0.00813121,   0.00841991,   0.00923633,   0.00606068],  # e1
    [-5.82037e-06,   1.8082e-06,  1.68896e-05, -3.87813e-06,   -3.585e-06, -6.10128e-06,  7.85296e-06],  # e2
    [ 6.84634e-08,  3.33822e-08,  -4.7475e-09,  2.37694e-08,  1.74801e-08,  1.78211e-08, -9.74891e-09],  # e3
    [-9.50483e-11, -5.13965e-11, -1.72711e-11, -2.77469e-11, -1.96221e-11, -1.70073e-11,  1.58377e-12],  # e4
], dtype=np.float64)

# Table U-e - K4 height polynomial, upper range
_U_E = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [     38.6199,       51.249,      68.4746,       58.422,      7.20188,      21.5948,     -88.4076],  # e0
    [   -0.132147,    -0.167373,    -0.215659,    -0.166664,    0.0216109,   -0.0202239,     0.338518],  # e1
    [ 0.000175411,  0.000211832,  0.000262273,  0.000185486, -6.52882e-05, -1.72029e-05, -0.000445581],  # e2
    [-1.02417e-07, -1.18221e-07, -1.40972e-07, -9.12345e-08,  5.37077e-08,  2.83017e-08,  2.51729e-07],  # e3
    [ 2.21446e-11,  2.45055e-11,  2.82285e-11,  1.67118e-11,  -1.4095e-11, -8.94486e-12,   -5.203e-11],  # e4
], dtype=np.float64)

# Table L-l - K0 height polynomial, lower range
_L_L = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [   -0.407768,    -0.902739,    -0.733037,     -1.31444,     -1.20026,     -1.52158,     -1.67664],  # l0
    [  0.00148506,   0.00826803,   0.00523396,    0.0133124,    0.0114087,     0.015704,    0.0177194],  # l1
    [ 1.25357e-05, -1.25448e-05,  6.35667e-06, -2.55585e-05, -1.47324e-05, -3.02859e-05, -3.69498e-05],  # l2
    [ 3.77311e-08,  6.12853e-08,  1.09065e-08,  5.43981e-08,   2.7804e-08,  4.57668e-08,  5.09134e-08],  # l3
    [-7.78953e-11, -7.07966e-11, -2.61427e-11, -4.33784e-11,  -2.2632e-11, -2.82926e-11, -2.82878e-11],  # l4
], dtype=np.float64)

# Table U-l - K0 height polynomial, upper range
_U_L = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [     48.6536,      54.4867,      60.1267,      47.0996,      50.6174,      8.01942,     -15.5728],  # l0
    [   -0.170291,    -0.178298,    -0.183144,     -0.12526,    -0.129047,    0.0185302,    0.0936704],  # l1
    [ 0.000226242,  0.000222725,  0.000212481,  0.000126352,  0.000124842, -6.14733e-05, -0.000149036],  # l2
    [-1.32032e-07,   -1.227e-07, -1.08497e-07, -5.51584e-08, -5.24993e-08,  4.97674e-08,  9.42151e-08],  # l3
    [ 2.85193e-11,  2.51316e-11,   2.0571e-11,  8.75272e-12,  8.08272e-12, -1.26162e-11,  -2.0961e-11],  # l4
], dtype=np.float64)

# Table C-d - K2 height polynomial, whole range; d4(F0=200) as printed (docs/model.md §9)
_C_D = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [   -0.351899,    -0.047813,      0.20981,     0.265174,      0.23047,     0.170074,     0.088141],  # d0
    [  0.00577056,   0.00380813,   0.00262881,   0.00275836,   0.00338331,   0.00406131,   0.00468253],  # d1
    [ 9.95819e-07,  4.22771e-06,  4.24379e-06,  2.08668e-06, -5.52305e-07, -2.82114e-06, -4.24609e-06],  # d2
    [-7.25324e-09, -8.66826e-09, -6.67328e-09, -3.69543e-09, -8.23607e-10,  1.38369e-09,  2.53509e-09],  # d3
    [  2.9759e-12,  3.06712e-12,  2.13496e-12,  1.11862e-12,  2.21349e-13, -4.27908e-13, -7.29031e-13],  # d4
], dtype=np.float64)

# Table C-n/phi1 - exponent n(h) of cos(phi/2), whole range
_C_N = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [       2.058,        2.058,        2.058,        2.058,        2.058,        2.058,        2.058],  # n0
    [    0.005887,     0.005887,     0.005887,     0.005887,     0.005887,     0.005887,     0.005887],  # n1
    [  -4.012e-06,   -4.012e-06,   -4.012e-06,   -4.012e-06,   -4.012e-06,   -4.012e-06,   -4.012e-06],  # n2
], dtype=np.float64)

# Table C-n/phi1 - bulge lag angle phi1, rad
_C_PHI1_RAD = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [      0.5411,       0.5515,       0.5585,       0.5585,       0.5585,       0.5585,       0.5585],  # phi1
], dtype=np.float64)

# Table C-e5..e8 - K4 Kp polynomial, daily Kp
_C_KP = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [     -0.2067,     -0.16971,     -0.14671,      -0.1315,    -0.120916,     -0.11363,     -0.10444],  # e5
    [    0.097533,      0.07983,     0.068808,     0.061603,     0.056538,     0.053178,     0.048551],  # e6
    [   -0.011817,   -0.0094393,   -0.0079836,   -0.0070866,   -0.0064324,   -0.0060436,   -0.0053567],  # e7
    [   0.0016145,    0.0012622,    0.0010535,   0.00092813,   0.00083723,   0.00077982,   0.00068809],  # e8
], dtype=np.float64)

# Table C-et - K4 Kp polynomial for 3-hour kpp (unused; kept for completeness)
_C_KPT = np.array([
    #         F0=75        F0=100        F0=125        F0=150        F0=175        F0=200        F0=250
    [     -0.2061,    -0.169279,    -0.146377,     -0.13121,     -0.12067,    -0.113399,    -0.104243],  # et5
    [    0.094449,     0.077599,     0.067052,     0.060105,     0.055232,     0.051994,     0.047573],  # et6
    [  -0.0087953,   -0.0071375,   -0.0060951,   -0.0054388,    -0.004958,   -0.0046876,   -0.0041711],  # et7
    [  0.00088385,   0.00069025,   0.00057456,   0.00050585,   0.00045512,   0.00042548,   0.00037068],  # et8
], dtype=np.float64)

# Table A - semi-annual function A(d) = sum_i A_i d^i, A_0..A_8 (A6 = -1.0966e-12, docs/model.md §9)
_A_SEMIANNUAL = np.array([-0.0253418, -0.00244075, 3.08389e-06, 2.90115e-06, -4.99606e-08, 3.36327e-10, -1.0966e-12, 1.73227e-15, -1.06271e-18], dtype=np.float64)

# --- packed per-column table for the numba kernels ------------------------------------------
# One float64 vector per F0 column; offsets below (compile-time constants inside the kernels).
OFF_HSW = 0  # 5: h_sw for a, b, c, e, l (km)
OFF_A_LO = 5  # 7: a0..a6 lower
OFF_A_HI = 12  # 7: a0..a6 upper
OFF_B_LO = 19  # 5 each from here on
OFF_B_HI = 24
OFF_C_LO = 29
OFF_C_HI = 34
OFF_E_LO = 39
OFF_E_HI = 44
OFF_L_LO = 49
OFF_L_HI = 54
OFF_D = 59  # 5: d0..d4
OFF_N = 64  # 3: n0..n2
OFF_PHI1 = 67  # 1: phi1, rad
OFF_KP = 68  # 4: e5..e8
OFF_A_SEMI = 72  # 9: A_0..A_8
OFF_F0 = 81  # 1: F0 of the column, sfu
TABLE_LEN = 82


def _build_tables() -> np.ndarray:
    parts = (
        _H_SW_KM, _L_A, _U_A, _L_B, _U_B, _L_C, _U_C, _L_E, _U_E, _L_L, _U_L,
        _C_D, _C_N, _C_PHI1_RAD, _C_KP,
        np.repeat(_A_SEMIANNUAL[:, None], 7, axis=1), F0_LEVELS[None, :],
    )
    packed = np.ascontiguousarray(np.vstack(parts).T)  # (7, TABLE_LEN)
    assert packed.shape == (7, TABLE_LEN)
    packed.setflags(write=False)
    return packed


_TABLES = _build_tables()


def select_column(F81: float) -> int:
    """Index (0..6) of the F0 level nearest to F81 (docs/model.md §9.1): ties upward, clamped to 75..250."""
    F81 = float(F81)
    if not np.isfinite(F81):
        raise ValueError(f"F81={F81} must be finite")
    # Mid-points between levels; F81 equal to a mid-point goes to the upper level.
    mids = 0.5 * (F0_LEVELS[1:] + F0_LEVELS[:-1])
    return int(np.searchsorted(mids, F81, side="right"))


def column_table(F0_index: int) -> np.ndarray:
    """Packed float64 (TABLE_LEN,) vector with every coefficient the kernels need for one column."""
    i = int(F0_index)
    if not 0 <= i < 7:
        raise ValueError(f"F0_index={F0_index} is outside 0..6")
    return _TABLES[i].copy()


# --- Kp from Ap (docs/model.md §9.10, the standard's Table A.1, linear interpolation) -------------------
_KP_THIRDS = np.arange(28, dtype=np.float64)  # 0, 0+, 1-, ..., 9 in thirds
_AP_TABLE = np.array(
    [0, 2, 3, 4, 5, 6, 7, 9, 12, 15, 18, 22, 27, 32,
     39, 48, 56, 67, 80, 94, 111, 132, 154, 179, 207, 236, 300, 400],
    dtype=np.float64,
)


def kp_from_ap(ap):
    """Daily Kp (decimal) from daily Ap by linear interpolation in the Kp-ap table (docs/model.md §9.10)."""
    a = np.asarray(ap, dtype=np.float64)
    bad = ~((a >= 0.0) & (a <= AP_MAX))
    if np.any(bad):
        v = a[bad].flat[0] if a.ndim else float(a)
        raise ValueError(f"Ap={v} is outside the Kp-ap table range 0..{AP_MAX:g}")
    kp = np.interp(a, _AP_TABLE, _KP_THIRDS) / 3.0
    return float(kp) if kp.ndim == 0 else kp


def ap_from_kp(kp):
    """The inverse of ``kp_from_ap`` (the same table, linear): the Ap whose daily Kp is kp (0..9)."""
    k = np.asarray(kp, dtype=np.float64)
    bad = ~((k >= 0.0) & (k <= 9.0))
    if np.any(bad):
        v = k[bad].flat[0] if k.ndim else float(k)
        raise ValueError(f"Kp={v} is outside the Kp-ap table range 0..9")
    ap = np.interp(k * 3.0, _KP_THIRDS, _AP_TABLE)
    return float(ap) if ap.ndim == 0 else ap


# --- numba kernels -----------------------------------------------------------------------------
# One compiled version (the offsets and degrees are compile-time constants at the call sites,
# which would otherwise give one specialisation per literal); any C-contiguous table, read-only
# or not, converts to the read-only type.
@kernel(F8(RO1, I8, I8, F8))
def _poly(t, off, n, x):
    """sum_{k<n} t[off+k] x^k (Horner)."""
    s = t[off + n - 1]
    for k in range(n - 2, -1, -1):
        s = s * x + t[off + k]
    return s


@kernel(nt.UniTuple(F8, 6)(F8, RO1))
def height_polys_nb(h_km, table):
    """Height polynomials (K0', K1', K2', K3', K4', n) at h_km for one column (docs/model.md §9.2-§3.8).

    §3.2: each family uses its lower-range set for h <= h_sw and its upper-range set above.
    """
    h = h_km
    off_b = OFF_B_LO if h <= table[OFF_HSW + 1] else OFF_B_HI
    off_c = OFF_C_LO if h <= table[OFF_HSW + 2] else OFF_C_HI
    off_e = OFF_E_LO if h <= table[OFF_HSW + 3] else OFF_E_HI
    off_l = OFF_L_LO if h <= table[OFF_HSW + 4] else OFF_L_HI
    return (_poly(table, off_l, 5, h), _poly(table, off_c, 5, h), _poly(table, OFF_D, 5, h),
            _poly(table, off_b, 5, h), _poly(table, off_e, 5, h), _poly(table, OFF_N, 3, h))


@kernel(nt.UniTuple(F8, 6)(F8, F8, F8, F8, F8, F8, F8, RO1))
def factors_nb(h_km, cos_phi, doy, F107, F81, Kp, F0, table):
    """(rho_n kg/m^3, K0, K1, K2, K3, K4) of docs/model.md §9.3-§3.8; all NaN outside 120..1500 km."""
    nan = np.nan
    if not (h_km >= H_MIN_KM and h_km <= H_MAX_KM):  # also catches NaN
        return nan, nan, nan, nan, nan, nan
    off_a = OFF_A_LO if h_km <= table[OFF_HSW + 0] else OFF_A_HI
    # §3.3 night density
    rho_n = RHO0_KG_M3 * np.exp(_poly(table, off_a, 7, h_km))
    l_h, c_h, d_h, b_h, e_h, n_h = height_polys_nb(h_km, table)
    # §3.4 K0: departure of F81 from the column level
    K0 = 1.0 + l_h * (F81 - F0) / F0
    # §3.5 K1: diurnal bulge, [cos(phi/2)]^n(h), cos(phi/2) = sqrt((1 + cos phi)/2) >= 0
    cos_half = np.sqrt(max(0.0, 0.5 * (1.0 + cos_phi)))
    K1 = c_h * cos_half**n_h
    # §3.6 K2: semi-annual effect
    K2 = d_h * _poly(table, OFF_A_SEMI, 9, doy)
    # §3.7 K3: day-to-day flux
    dF = F107 - F81
    K3 = b_h * dF / (F81 + abs(dF))
    # §3.8 K4: geomagnetic activity (daily Kp)
    K4 = e_h * _poly(table, OFF_KP, 4, Kp)
    return rho_n, K0, K1, K2, K3, K4


@kernel(F8(F8, F8, F8, F8, F8, F8, F8, RO1))
def density_nb(h_km, cos_phi, doy, F107, F81, Kp, F0, table):
    """Density, kg/m^3 (docs/model.md §9.9); NaN outside 120..1500 km."""
    rho_n, K0, K1, K2, K3, K4 = factors_nb(h_km, cos_phi, doy, F107, F81, Kp, F0, table)
    return rho_n * K0 * (1.0 + K1 + K2 + K3 + K4)


@kernel(F8(RO1, F8, F8, F8, F8))
def cos_phi_apex_nb(r_G, sun_ra_rad, sun_dec_rad, gst_rad, phi1):
    """cos of the angle between Greenwich position r_G (3,) and the bulge apex (docs/model.md §9.5).

    Apex: Greenwich longitude sun_ra - gst + phi1, latitude sun_dec; gst = S + omega*t is the
    Greenwich sidereal time of the instant. Only the direction of r_G is used.
    """
    beta = sun_ra_rad - gst_rad + phi1
    cd = np.cos(sun_dec_rad)
    x = r_G[0]
    y = r_G[1]
    z = r_G[2]
    r = np.sqrt(x * x + y * y + z * z)
    return (x * cd * np.cos(beta) + y * cd * np.sin(beta) + z * np.sin(sun_dec_rad)) / r


@njit(cache=True)
def density_at_position_nb(r_G_m, sun_ra_rad, sun_dec_rad, gst_rad, doy, F107, F81, Kp, F0,
                           table):
    """Density, kg/m^3, at Earth-fixed position r_G_m (3,) in m; NaN outside 120..1500 km."""
    h_km = geodetic_height_m(r_G_m) * 1e-3
    cphi = cos_phi_apex_nb(r_G_m, sun_ra_rad, sun_dec_rad, gst_rad, table[OFF_PHI1])
    return density_nb(h_km, cphi, doy, F107, F81, Kp, F0, table)


# --- numpy-facing API with validation ------------------------------------------------------------
class GostFactors(NamedTuple):
    rho_night_kg_m3: np.ndarray | float
    K0: np.ndarray | float
    K1: np.ndarray | float
    K2: np.ndarray | float
    K3: np.ndarray | float
    K4: np.ndarray | float
    rho_kg_m3: np.ndarray | float
    F0: float
    Kp: float


def _check_alt(h_km: np.ndarray) -> None:
    bad = ~((h_km >= H_MIN_KM) & (h_km <= H_MAX_KM))
    if np.any(bad):
        v = float(h_km[bad].flat[0]) if h_km.ndim else float(h_km)
        raise ValueError(
            f"alt_km={v} is outside the GOST R 25645.166-2004 range "
            f"{H_MIN_KM:g}..{H_MAX_KM:g} km"
        )


def _check_scalars(doy, F107, F81, Ap):
    doy = float(doy)
    if not 1.0 <= doy <= 366.0:
        raise ValueError(f"doy={doy} is outside the allowed range 1..366 (day of year, Jan 1 = 1)")
    for name, v in (("F107", F107), ("F81", F81)):
        if not (np.isfinite(float(v)) and float(v) > 0.0):
            raise ValueError(f"{name}={v} must be a positive finite flux in sfu (allowed: > 0)")
    Kp = kp_from_ap(Ap)  # raises for Ap outside 0..400
    return doy, float(F107), float(F81), float(Kp)


@njit(cache=True)
def _factors_many(h_km, cos_phi, doy, F107, F81, Kp, F0, table, out):
    for i in range(h_km.shape[0]):
        r = factors_nb(h_km[i], cos_phi[i], doy, F107, F81, Kp, F0, table)
        for k in range(6):
            out[k, i] = r[k]
        out[6, i] = r[0] * r[1] * (1.0 + r[2] + r[3] + r[4] + r[5])


def factors(h_km, cos_phi, doy, F107=150.0, F81=150.0, Ap=12.0) -> GostFactors:
    """All factors of docs/model.md §9 (vectorised over broadcastable h_km / cos_phi)."""
    h = np.asarray(h_km, dtype=np.float64)
    c = np.asarray(cos_phi, dtype=np.float64)
    _check_alt(h)
    bad_c = ~((c >= -1.0 - 1e-12) & (c <= 1.0 + 1e-12))
    if np.any(bad_c):
        v = float(c[bad_c].flat[0]) if c.ndim else float(c)
        raise ValueError(f"cos_phi={v} is outside the allowed range -1..1")
    doy, F107, F81, Kp = _check_scalars(doy, F107, F81, Ap)
    j = select_column(F81)
    hb, cb = np.broadcast_arrays(h, c)
    shape = hb.shape
    out = np.empty((7, hb.size))
    _factors_many(np.ascontiguousarray(hb).ravel(), np.ascontiguousarray(cb).ravel(),
                  doy, F107, F81, Kp, F0_LEVELS[j], _TABLES[j].copy(), out)
    vals = [o.reshape(shape) if shape else float(o[0]) for o in out]
    return GostFactors(*vals, F0=float(F0_LEVELS[j]), Kp=Kp)


def density(h_km, cos_phi, doy, F107=150.0, F81=150.0, Ap=12.0):
    """Density, kg/m^3 (docs/model.md §9.9); h_km geodetic height, cos_phi from `cos_phi_apex_nb`."""
    return factors(h_km, cos_phi, doy, F107, F81, Ap).rho_kg_m3


def density_at_position(r_G_m, sun_ra_rad, sun_dec_rad, gst_rad, doy, F107=150.0, F81=150.0,
                        Ap=12.0) -> float:
    """Density, kg/m^3, at one Earth-fixed position r_G_m (3,) in m (geodetic height, WGS-84)."""
    r = np.ascontiguousarray(r_G_m, dtype=np.float64)
    if r.shape != (3,):
        raise ValueError(f"r_G_m must have shape (3,), got {r.shape}")
    h_km = geodetic_height_m(r) * 1e-3
    _check_alt(np.asarray(h_km))
    doy, F107, F81, Kp = _check_scalars(doy, F107, F81, Ap)
    j = select_column(F81)
    return float(density_at_position_nb(r, float(sun_ra_rad), float(sun_dec_rad), float(gst_rad),
                                        doy, F107, F81, Kp, F0_LEVELS[j], _TABLES[j].copy()))


# --- diagnostics (the standard's Tables 5-11 / tables §5 check values) ------------------------------
def height_factors(h_km, F0_index: int) -> dict:
    """Height polynomials at h_km for column F0_index: keys K0p, K1p, K2p, K3p, K4p, n (tables §5)."""
    h = float(h_km)
    _check_alt(np.asarray(h))
    vals = height_polys_nb(h, column_table(F0_index))
    return dict(zip(("K0p", "K1p", "K2p", "K3p", "K4p", "n"), (float(v) for v in vals)))


def semiannual_a(doy) -> float:
    """Semi-annual function A(d) of docs/model.md §9.6 (Table A)."""
    return float(_poly(column_table(0), OFF_A_SEMI, 9, float(doy)))


def kp_polynomial(Kp, F0_index: int) -> float:
    """K4'' = e5 + e6 Kp + e7 Kp^2 + e8 Kp^3 for column F0_index (docs/model.md §9.8)."""
    return float(_poly(column_table(F0_index), OFF_KP, 4, float(Kp)))

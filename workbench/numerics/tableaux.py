"""Coefficients and step-size control of the two integration methods, as published: they know
no physics (the step loops that use them are in ``workbench.dynamics``).

DOP853: Dormand & Prince 8(5,3) with its 7th-degree dense output, SciPy's
``scipy.integrate._ivp.dop853_coefficients`` tables as they are, and SciPy's step control
(rk.py).  Rodas5P: Steinebach, "Construction of Rosenbrock–Wanner method Rodas5P and numerical
benchmarks within the Julia Differential Equations package", BIT Numer. Math. 63, 27 (2023), as
tabulated in OrdinaryDiffEq.jl (``Rodas5PTableau``), in the transformed form of Hairer & Wanner
(see ``dynamics/attitude_stiff.py``), with rodas.f's step-factor limits.
"""
import importlib.util
import sys
from pathlib import Path

import numpy as np

from workbench.numerics.dense import N_POLY


def _scipy_dop853_tables():
    """SciPy's ``dop853_coefficients`` module (it imports only numpy), executed on its own:
    importing it through ``scipy.integrate`` would load scipy.integrate, optimize, sparse and
    special as well — ~1 s and ~13 MB resident that no run uses (issue 22.2)."""
    name = "scipy.integrate._ivp.dop853_coefficients"
    if name in sys.modules:
        return sys.modules[name]
    import scipy       # light: its subpackages load only when asked for
    path = Path(scipy.__file__).parent / "integrate" / "_ivp" / "dop853_coefficients.py"
    spec = importlib.util.spec_from_file_location("workbench.numerics._scipy_dop853_coefficients", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_dc = _scipy_dop853_tables()

# --- DOP853 ------------------------------------------------------------------------------
assert N_POLY == _dc.INTERPOLATOR_POWER
N_STAGES = _dc.N_STAGES          # 12
N_EXT = _dc.N_STAGES_EXTENDED    # 16: 12 stages, f_new, 3 extra stages for dense output
A = np.ascontiguousarray(_dc.A)
B = np.ascontiguousarray(_dc.B)
C = np.ascontiguousarray(_dc.C)
E3 = np.ascontiguousarray(_dc.E3)
E5 = np.ascontiguousarray(_dc.E5)
D = np.ascontiguousarray(_dc.D)

SAFETY = 0.9        # SciPy rk.py (both methods)
MIN_FACTOR = 0.2    # (both methods)
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0  # error estimator order 7

# --- Rodas5P: Steinebach (2023), OrdinaryDiffEq.jl Rodas5PTableau --------------------------
R5P_GAMMA = 0.21193756319429014
R5P_A = np.array([
    [0, 0, 0, 0, 0, 0, 0, 0],
    [3.0, 0, 0, 0, 0, 0, 0, 0],
    [2.849394379747939, 0.45842242204463923, 0, 0, 0, 0, 0, 0],
    [-6.954028509809101, 2.489845061869568, -10.358996098473584, 0, 0, 0, 0, 0],
    [2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641, 0, 0, 0, 0],
    [-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256,
     0.030198172008377946, 0, 0, 0],
    [-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256,
     0.030198172008377946, 1, 0, 0],
    [-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256,
     0.030198172008377946, 1, 1, 0],
])
R5P_C = np.array([
    [0, 0, 0, 0, 0, 0, 0, 0],
    [-14.155112264123755, 0, 0, 0, 0, 0, 0, 0],
    [-17.97296035885952, -2.859693295451294, 0, 0, 0, 0, 0, 0],
    [147.12150275711716, -1.41221402718213, 71.68940251302358, 0, 0, 0, 0, 0],
    [165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306, 0, 0, 0, 0],
    [24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125,
     -0.6610691825249471, 0, 0, 0],
    [30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783,
     -19.097331116725623, -28.087943162872662, 0, 0],
    [37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047,
     -40.06618937091002, -54.66780262877968, -9.48861652309627, 0],
])
R5P_CT = np.array([0, 0.6358126895828704, 0.4095798393397535, 0.9769306725060716,
                   0.4288403609558664, 1, 1, 1])          # stage times c_i
R5P_D = np.array([0.21193756319429014, -0.42387512638858027, -0.3384627126235924,
                  1.8046452872882734, 2.325825639765069, 0, 0, 0])  # γ_i = Σ_j γ_ij
R5P_H = np.array([
    [25.948786856663858, -2.5579724845846235, 10.433815404888879, -2.3679251022685204,
     0.524948541321073, 1.1241088310450404, 0.4272876194431874, -0.17202221070155493],
    [-9.91568850695171, -0.9689944594115154, 3.0438037242978453, -24.495224566215796,
     20.176138334709044, 15.98066361424651, -6.789040303419874, -6.710236069923372],
    [11.419903575922262, 2.8879645146136994, 72.92137995996029, 80.12511834622643,
     -52.072871366152654, -59.78993625266729, -0.15582684282751913, 4.883087185713722],
])
R5P_ORDER = 5
R5P_MAX_FACTOR = 6.0      # Hairer & Wanner rodas.f (FAC1 = 1/6)

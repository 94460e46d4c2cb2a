"""Tests for workbench.environment.geopotential (EGM96 spherical-harmonic gravity)."""

import dataclasses
import importlib.resources

import numpy as np
import pytest
from numba import njit

from workbench.environment.geopotential import (
    GravityModel,
    accel_and_potential_nb,
    accel_nb,
    acceleration,
    load_egm96,
    parse_icgem,
    potential,
    potential_nb,
)

# one worker runs this module, so its module-scoped runs are computed once (pytest-xdist)
pytestmark = pytest.mark.xdist_group("geopotential")

R_E = 6378136.3


def _random_points(n, seed, alt_lo=200e3, alt_hi=2000e3):
    """Points uniform on the sphere at random altitudes, plus exact/near-pole points."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    polar = np.array(
        [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1e-9, 0.0, 1.0],
            [0.0, -1e-7, -1.0],
            [1e-4, 2e-4, 1.0],
            [-3e-3, 1e-3, -1.0],
        ]
    )
    polar /= np.linalg.norm(polar, axis=1)[:, None]
    u = np.vstack([u, polar])
    return u * rng.uniform(R_E + alt_lo, R_E + alt_hi, size=(len(u), 1))


def _model_with(base, n_max, coeffs):
    C = np.zeros((n_max + 1, n_max + 1))
    S = np.zeros((n_max + 1, n_max + 1))
    for (n, m), v in coeffs.items():
        C[n, m] = v
    return GravityModel(base.mu_m3_s2, base.radius_m, n_max, C, S, base.tide_system)


@pytest.fixture(scope="module")
def egm16():
    return load_egm96(16)


# --------------------------------------------------------------------- loader / parser


def test_loader_header_values(egm16):
    # Values straight from the EGM96.gfc header (Lemoine et al. 1998).
    assert egm16.mu_m3_s2 == 3.986004415e14
    assert egm16.radius_m == 6378136.3
    assert egm16.tide_system == "tide_free"
    assert egm16.n_max == 16
    assert egm16.C.shape == egm16.S.shape == (17, 17)
    assert egm16.C.dtype == np.float64
    assert egm16.C[0, 0] == 1.0
    assert egm16.C[2, 0] == -0.484165371736e-03
    assert egm16.S[2, 2] == -0.140016683654e-05
    assert np.all(np.triu(egm16.C, 1) == 0) and np.all(egm16.S[:, 0] == 0)
    assert load_egm96(16) is egm16  # cached
    with pytest.raises(dataclasses.FrozenInstanceError):
        egm16.n_max = 3
    with pytest.raises(ValueError):
        egm16.C[2, 0] = 0.0  # read-only: the cached model is shared


_SYNTH = """\
product_type gravity_field
modelname    TEST
earth_gravity_constant  0.3986004418D+15
radius                  0.6378137000E+07
max_degree   3
norm         fully_normalized
tide_system  zero_tide
key L M C S sigC sigS
end_of_head ======
gfc 0 0 1.0D+00 0.0 0 0
gfc 2 0 -0.4841D-03 0.0D+00 1e-10 0
gfc 2 2 2.0e-06 -1.5D-06
gfc 3 1 1.0E-06 2.5e-07 0 0
"""


def test_parse_icgem_synthetic():
    m = parse_icgem(_SYNTH, 3)
    assert m.mu_m3_s2 == 3.986004418e14 and m.radius_m == 6378137.0
    assert m.tide_system == "zero_tide"
    assert m.C[2, 0] == -0.4841e-3 and m.S[2, 2] == -1.5e-6 and m.S[3, 1] == 2.5e-7
    m2 = parse_icgem(_SYNTH, 2)  # truncation
    assert m2.C.shape == (3, 3) and m2.C[2, 2] == 2.0e-6
    # norm missing -> ICGEM default fully_normalized; unnormalized is rejected.
    assert parse_icgem(_SYNTH.replace("norm         fully_normalized\n", ""), 3).n_max == 3
    with pytest.raises(ValueError, match="norm"):
        parse_icgem(_SYNTH.replace("fully_normalized", "unnormalized"), 3)
    with pytest.raises(ValueError, match="radius"):
        parse_icgem(_SYNTH.replace("radius ", "radiux "), 3)


@pytest.mark.parametrize("bad", [-1, 361, 1000, 16.0, "16", True, None])
def test_n_max_validation(bad):
    with pytest.raises(ValueError, match=r"n_max.*\[0, 360\]") as exc:
        load_egm96(bad)
    assert str(bad) in str(exc.value)


def test_n_max_validation_parser():
    with pytest.raises(ValueError, match=r"n_max must be in \[0, 3\], got 4"):
        parse_icgem(_SYNTH, 4)


# --------------------------------------------------------------------- analytic limits


def test_point_mass_limit():
    m0 = load_egm96(0)
    r = _random_points(300, seed=1)
    rn = np.linalg.norm(r, axis=1)
    a_ref = -m0.mu_m3_s2 * r / rn[:, None] ** 3
    a = acceleration(r, m0)
    rel = np.linalg.norm(a - a_ref, axis=1) / np.linalg.norm(a_ref, axis=1)
    assert rel.max() <= 1e-13
    u = potential(r, m0)
    assert np.max(np.abs(u / (m0.mu_m3_s2 / rn) - 1)) <= 1e-13


def test_j2_limit(egm16):
    """C20-only model vs closed-form J2.

    Tolerances: 1e-13 of the total acceleration, and 1e-10 of the J2 part itself
    (a - a_point_mass): the J2 part is ~1e-3 of the total, so subtracting the point-mass
    term costs ~3 digits of the ~1e-16 rounding, leaving ~1e-13; 1e-10 is a safe margin.
    """
    mu, R = egm16.mu_m3_s2, egm16.radius_m
    c20 = egm16.C[2, 0]
    mj2 = _model_with(egm16, 2, {(0, 0): 1.0, (2, 0): c20})
    J2 = -np.sqrt(5.0) * c20
    r = _random_points(300, seed=2)
    x, y, z = r.T
    rn = np.linalg.norm(r, axis=1)
    zr2 = (z / rn) ** 2
    k = -1.5 * J2 * mu * R**2 / rn**5
    a_j2 = np.column_stack([k * x * (1 - 5 * zr2), k * y * (1 - 5 * zr2), k * z * (3 - 5 * zr2)])
    a_pm = -mu * r / rn[:, None] ** 3
    a = acceleration(r, mj2)
    rel_tot = np.linalg.norm(a - a_pm - a_j2, axis=1) / np.linalg.norm(a_pm + a_j2, axis=1)
    assert rel_tot.max() <= 1e-13
    rel_j2 = np.linalg.norm(a - a_pm - a_j2, axis=1) / np.linalg.norm(a_j2, axis=1)
    assert rel_j2.max() <= 1e-10
    u_ref = mu / rn * (1 - J2 * (R / rn) ** 2 * (3 * zr2 - 1) / 2)
    assert np.max(np.abs(potential(r, mj2) / u_ref - 1)) <= 1e-13


# --------------------------------------------------------------------- reference: satkit


@pytest.fixture(scope="module")
def satkit_mod():
    satkit = pytest.importorskip("satkit")
    # satkit 0.24.1 does not search the satkit-data wheel by itself: point it there.
    satkit.utils.set_datadir(str(importlib.resources.files("satkit_data") / "data"))
    return satkit


def _satkit_accel(satkit, r, n):
    return np.array(
        [satkit.gravity(p, model=satkit.gravmodel.egm96, degree=n, order=n) for p in r]
    )


def test_against_satkit_16x16(egm16, satkit_mod):
    r = _random_points(300, seed=3)
    a = acceleration(r, egm16)
    b = _satkit_accel(satkit_mod, r, 16)
    rel = np.linalg.norm(a - b, axis=1) / np.linalg.norm(b, axis=1)
    assert rel.max() <= 1e-10, rel.max()
    # The non-central part alone (a - mu r/r^3) must agree too, not just the total.
    rn = np.linalg.norm(r, axis=1)
    a_pm = -egm16.mu_m3_s2 * r / rn[:, None] ** 3
    rel_p = np.linalg.norm(a - b, axis=1) / np.linalg.norm(b - a_pm, axis=1)
    assert rel_p.max() <= 1e-9, rel_p.max()


def test_against_satkit_70x70(satkit_mod):
    m70 = load_egm96(70)  # satkit's maximum degree
    r = _random_points(20, seed=4)
    a = acceleration(r, m70)
    b = _satkit_accel(satkit_mod, r, 70)
    rel = np.linalg.norm(a - b, axis=1) / np.linalg.norm(b, axis=1)
    assert rel.max() <= 1e-10, rel.max()


# --------------------------------------------------------------------- consistency


def _fd_grad(model, p, h):
    """Central differences with one Richardson step (truncation O(h^4))."""

    def d(hh):
        g = np.empty(3)
        for i in range(3):
            e = np.zeros(3)
            e[i] = hh
            g[i] = (potential(p + e, model) - potential(p - e, model)) / (2 * hh)
        return g

    return (4 * d(h) - d(2 * h)) / 3


@pytest.mark.parametrize("seed", [5, 6])
def test_acceleration_is_gradient_of_potential(egm16, seed):
    """a = +grad U by finite differences, h = 100 m (Richardson).

    Full model: rounding of U (~6e7 m^2/s^2) gives ~eps*U/h ~ 1e-10 m/s^2 of FD error,
    truncation after Richardson ~ U^(5) h^4 ~ 1e-15 m/s^2, so 1e-8 m/s^2 (~1e-9 rel.).
    Perturbation-only model (C00 = 0, |U| ~ 6e4 m^2/s^2): FD error ~1e-13 m/s^2 against
    a ~1e-2 m/s^2 signal, so 1e-8 relative checks the spherical-harmonic part sharply.
    """
    Cp = egm16.C.copy()
    Cp[0, 0] = 0.0
    pert = GravityModel(egm16.mu_m3_s2, egm16.radius_m, 16, Cp, egm16.S, egm16.tide_system)
    for p in _random_points(4, seed=seed):
        g = _fd_grad(egm16, p, 100.0)
        assert np.max(np.abs(acceleration(p, egm16) - g)) <= 1e-8
        ap = acceleration(p, pert)
        gp = _fd_grad(pert, p, 100.0)
        assert np.linalg.norm(ap - gp) <= 1e-8 * np.linalg.norm(ap)


def test_higher_degree_converges(egm16):
    r = _random_points(50, seed=7)
    a16 = acceleration(r, egm16)
    a50 = acceleration(r, load_egm96(50))
    rel = np.linalg.norm(a50 - a16, axis=1) / np.linalg.norm(a16, axis=1)
    assert 0 < rel.max() < 1e-5
    # Full degree 360, including exactly at the poles: finite and close to degree 50.
    m360 = load_egm96(360)
    pts = np.array([[0, 0, R_E + 300e3], [0, 0, -(R_E + 300e3)], [R_E + 300e3, 0, 0.0]])
    a360 = acceleration(pts, m360)
    assert np.all(np.isfinite(a360)) and np.all(np.isfinite(potential(pts, m360)))
    a50p = acceleration(pts, load_egm96(50))
    assert np.max(np.linalg.norm(a360 - a50p, axis=1) / np.linalg.norm(a50p, axis=1)) < 1e-5


def test_njit_kernels_callable_from_njit(egm16):
    @njit
    def rhs_like(r, mu, R, C, S, n):
        a = accel_nb(r, mu, R, C, S, n)
        u = potential_nb(r, mu, R, C, S, n)
        a2, u2 = accel_and_potential_nb(r, mu, R, C, S, n)
        return a, u, a2, u2

    p = np.array([4.1e6, -3.3e6, 4.4e6])
    args = (egm16.mu_m3_s2, egm16.radius_m, egm16.C, egm16.S, 16)
    a, u, a2, u2 = rhs_like(p, *args)
    assert np.array_equal(a, a2) and u == u2
    assert np.array_equal(a, acceleration(p, egm16)) and u == potential(p, egm16)
    # Kernels accept larger coefficient arrays with a smaller n_max (truncation on the fly).
    m70 = load_egm96(70)
    a_t = accel_nb(p, m70.mu_m3_s2, m70.radius_m, m70.C, m70.S, 16)
    assert np.allclose(a_t, a, rtol=1e-15, atol=0)


def test_wrapper_shapes(egm16):
    p = np.array([7e6, 0.0, 0.0])
    assert acceleration(p, egm16).shape == (3,)
    assert isinstance(potential(p, egm16), float)
    assert acceleration(np.tile(p, (4, 1)), egm16).shape == (4, 3)
    assert potential(np.tile(p, (4, 1)), egm16).shape == (4,)
    with pytest.raises(ValueError):
        acceleration(np.zeros(4), egm16)


def test_parsed_egm96_is_cached_beside_the_numba_cache(tmp_path, monkeypatch):
    """The .npz cache gives exactly the parse of the .gfc text, and a corrupt cache is re-made."""
    from workbench.environment import geopotential as gp
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    gp._egm96_full.cache_clear()
    try:
        direct = gp.parse_icgem(gp._egm96_bytes().decode("ascii"), 70)
        first = gp._egm96_full()                       # parses, writes the cache
        (cached,) = list(tmp_path.glob("egm96-*.npz"))
        gp._egm96_full.cache_clear()
        second = gp._egm96_full()                      # reads the cache
        for m in (first, second):
            assert (m.mu_m3_s2, m.radius_m, m.n_max, m.tide_system) == (
                direct.mu_m3_s2, direct.radius_m, 360, direct.tide_system)
            np.testing.assert_array_equal(m.C[:71, :71], direct.C)
            np.testing.assert_array_equal(m.S[:71, :71], direct.S)
        cached.write_bytes(b"not an npz")
        gp._egm96_full.cache_clear()
        np.testing.assert_array_equal(gp._egm96_full().C[:71, :71], direct.C)
        assert not list(tmp_path.glob(".*.tmp"))
    finally:
        gp._egm96_full.cache_clear()

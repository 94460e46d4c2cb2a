"""Runs under the three atmospheres (docs/model.md §12.4): the density a run uses is the model's,
evaluated independently along the run's own orbit; the orbit is consistent with its density; the
observed indices lower the density and the wheels' momentum follows; bad choices are refused."""
import numpy as np
import pytest

from workbench import atmosphere_compare as ac
from workbench import recording
from workbench import sensitivity
from workbench import spaceweather as sw
from workbench.dynamics import trajectory as tr
from workbench import Params, preset, simulate

pytestmark = pytest.mark.xdist_group("atmosphere_runs")

SPAN_S = 5520.0 + 86400.0   # orbit II starts at 02:28:12 UTC: the run crosses one 0 h UTC


@pytest.fixture(scope="module")
def runs():
    return {v: simulate(preset("II", "orbital", atmosphere=a, space_weather=w, duration_s=SPAN_S,
                               step_after_s=60.0))
            for v, (a, w) in sensitivity.VARIANTS.items()}


def _direct(run):
    p = run.params
    r = run.orbit.state(run.t_s)[0]
    return ac.density_at(r, sw.utc_from_epoch(p.initial_state.epoch_utc, run.t_s), p.atmosphere,
                         p.space_weather, p.indices)


# the kernel's own GOST (one Bowring step: 2e-9 m in height) and the density tables against the
# model evaluated point by point; NRLMSIS 2.1 runs in single precision inside pymsis, and its
# values scatter by ~2e-5 between neighbouring instants, which bounds what a table can match
@pytest.mark.parametrize("variant, tol", [("gost_paper", 1e-12), ("gost_observed", 1e-8),
                                          ("msis_observed", 1e-4)])
def test_the_density_a_run_uses_is_the_models_along_its_orbit(runs, variant, tol):
    run = runs[variant]
    rho = run.df["rho_kg_m3"].to_numpy()
    assert np.max(np.abs(rho / _direct(run) - 1.0)) < tol


def test_one_re_propagation_leaves_the_orbit_consistent_with_its_density(runs):
    run = runs["msis_observed"]
    table = tr.density_table_along(run.orbit, SPAN_S, "nrlmsis2.1", "observed")
    again = tr.propagate(run.params.initial_state, SPAN_S, t_out=np.array([0.0, SPAN_S]),
                         c0_m2_kg=run.c0_m2_kg, rho_table=table)
    moved = np.linalg.norm(again.r_G_m[-1] - run.orbit.r_G_m[-1])
    shift = np.linalg.norm(runs["gost_paper"].orbit.r_G_m[-1] - run.orbit.r_G_m[-1])
    assert moved < 2.0 and moved < 1e-3 * shift     # m, after a day; the model moves it by km


def test_observed_indices_lower_the_density_by_the_models_factor(runs):
    """The ratio the runs see equals the one the models give along the same positions."""
    base = runs["gost_paper"]
    r = base.orbit.state(base.t_s)[0]
    v = ac.density_variants(r, sw.utc_from_epoch(base.params.initial_state.epoch_utc, base.t_s))
    for name in ("gost_observed", "msis_observed"):
        seen = runs[name].df["rho_kg_m3"].mean() / base.df["rho_kg_m3"].mean()
        expected = v[name].mean() / v["gost_paper"].mean()
        assert seen == pytest.approx(expected, rel=5e-3)
        assert 0.45 < seen < 0.75            # February 2004: F10.7 ≈ 110, not the paper's 150


def test_the_wheels_momentum_follows_the_density_in_orbital_mode(runs):
    """In orbital orientation the aerodynamic torque keeps one sign round the orbit (docs/model.md
    §7.3), so H grows at a rate proportional to the mean density."""
    base = runs["gost_paper"]
    for name in ("gost_observed", "msis_observed"):
        rho = runs[name].df["rho_kg_m3"].mean() / base.df["rho_kg_m3"].mean()
        rate = sensitivity.H_rate_Nms_per_day(runs[name]) / sensitivity.H_rate_Nms_per_day(base)
        assert rate == pytest.approx(rho, rel=0.05)


def test_the_variant_is_named_in_the_recording(runs):
    assert recording.run_prefix(runs["gost_paper"]) == "/orbit_II/orbital"
    assert recording.run_prefix(runs["gost_observed"]) == "/orbit_II/orbital/gost_observed"
    assert recording.run_prefix(runs["msis_observed"]) == "/orbit_II/orbital/msis_observed"
    doc = recording.parameters_document(runs["msis_observed"])
    assert "NRLMSIS 2.1" in doc and "observed" in doc


def test_the_atmosphere_recording_overlays_the_variants_and_their_ratios(runs, tmp_path):
    """One axis per quantity with every variant (density, drag part of b, |b|, |H|), the ratio
    variant ÷ paper as logged equal to the runs' own columns divided point by point, and the
    per-run panels in further tabs."""
    rs = [runs[v] for v in sensitivity.VARIANTS]
    path = recording.write_recording(tmp_path / "atm.rrd", rs, "atm_test")
    views = recording.blueprint_views(path)
    tabs = list(dict.fromkeys(v["tab"] for v in views))
    assert tabs[:2] == ["atmosphere: variants", "variant ÷ paper"]
    for tab in tabs[:2]:                     # each with its own colour key
        assert [v["origin"] for v in views if v["tab"] == tab and v["class"] == "TextDocument"] == ["key/orbital"]
    over = [v for v in views if v["tab"] == tabs[0] and v["class"] == "TimeSeries"]
    assert [v["name"].split(" (")[0] for v in over] == ["ρ along the orbit", "drag part of b, |c ρ |v| v|",
                                                        "|b| at P", "|H|"]
    for k, v in enumerate(over):
        assert v["full_range"] and v["y_range"] is not None
        assert sorted(v["contents"]) == sorted(f"+ {recording.run_prefix(r)}/drag" for r in rs)
        for r in rs:                         # each view shows its quantity of every run, nothing else
            assert v["visible"][f"{recording.run_prefix(r)}/drag"] == [n == k for n in range(4)]
    base = runs["gost_paper"]
    for v in ("gost_observed", "msis_observed"):
        run = runs[v]
        t_ns, ratio = recording.read_scalars(path, f"{recording.run_prefix(run)}/ratio")
        t = t_ns / 1e9
        assert t[0] >= run.rev_s and len(t) > 100
        i = np.searchsorted(run.t_s, t)
        assert np.allclose(run.t_s[i], t) and np.array_equal(base.t_s, run.t_s)     # one output grid
        want_rho = run.df["rho_kg_m3"].to_numpy()[i] / base.df["rho_kg_m3"].to_numpy()[i]
        want_H = run.df["H_norm_Nms"].to_numpy()[i] / base.df["H_norm_Nms"].to_numpy()[i]
        np.testing.assert_allclose(ratio[:, 0], want_rho, rtol=1e-12)
        np.testing.assert_allclose(ratio[:, 3], want_H, rtol=1e-12)
        if v == "gost_observed":           # February 2004's observed indices: a thinner atmosphere
            assert np.all(ratio[:, 0] < 1)
    # the per-run panels stay one click away: the paper's windows for each variant's run
    assert {"а: first revolution", "transient", "parameters"} <= set(tabs)
    from workbench.output import style
    for v in views:                          # every title fits its cell, every tab name the tab bar
        assert len(v["name"]) <= style.title_chars(v["width_px"]) and len(v["tab"]) <= style.TAB_CHARS, v


@pytest.mark.parametrize("changes, error, text", [
    ({"atmosphere": "msis"}, ValueError, "atmosphere='msis'"),
    ({"atmosphere": 2.1}, TypeError, "atmosphere=2.1"),
    ({"space_weather": "forecast"}, ValueError, "space_weather='forecast'"),
    ({"space_weather": "observed", "epoch_utc": "2026-06-01T00:00:00Z"}, ValueError, "2026"),
    ({"space_weather": "observed", "atmosphere": "nrlmsis2.1", "epoch_utc": "1957-10-05T00:00:00Z"},
     ValueError, "1957"),
])
def test_bad_atmosphere_choices_are_refused_before_any_work(changes, error, text):
    with pytest.raises(error, match=text):
        Params(duration_s=6000.0, **changes)


def test_the_paper_keeps_gost_with_constant_indices():
    p = Params()
    assert (p.atmosphere, p.space_weather, p.tabulated_density) == ("gost", "paper", False)


def test_the_cli_runs_a_chosen_atmosphere(tmp_path, capsys):
    from workbench import cli
    csv = tmp_path / "run.csv"
    assert cli.main(["run", "--orbit", "II", "--mode", "orbital", "--duration", "6000", "--atmosphere",
                     "nrlmsis2.1", "--space-weather", "observed", "--csv", str(csv)]) == 0
    import pandas as pd
    rho = pd.read_csv(csv)["rho_kg_m3"]
    assert 1e-12 < rho.mean() < 6e-12             # NRLMSIS 2.1 of 29 Feb 2004 near 370 km
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:          # argparse's choices: one line, status 2
        cli.main(["run", "--atmosphere", "msis"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--atmosphere" in err[0] and "nrlmsis2.1" in err[0]


@pytest.mark.slow   # twelve paper-length runs: about 15 s (CI runs it)
def test_the_atmosphere_command_writes_its_set(tmp_path, capsys):
    from workbench import cli
    assert cli.main(["atmosphere", "--out", str(tmp_path)]) == 0
    for name in ("atmosphere_solar.rrd", "atmosphere_orbital.rrd", "atmosphere.csv", "atmosphere.md"):
        assert (tmp_path / name).stat().st_size > 0
    text = (tmp_path / "atmosphere.md").read_text()
    for v in sensitivity.VARIANTS:
        assert f"orbit II, orbital: {v}" in text
    t_ns, _ = recording.read_scalars(tmp_path / "atmosphere_orbital.rrd", "/orbit_II/orbital/msis_observed/series")
    assert len(t_ns) > 20000

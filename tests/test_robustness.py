"""Bad input and faults (issue 9): each case gets a clear error before any work, naming the
field, the value and the allowed range; interrupted or failed jobs leave outputs all-old or
all-new.  API cases: a ValueError/TypeError naming the field; CLI cases (in-process through
``cli.main``): exit status 2 and one stderr line naming the parameter.

Names added by the fixes are looked up inside the tests, so that on the code before them each
case fails on its own rather than the module failing to import.
"""
import errno
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from workbench import atomic, cli
from workbench import claims
from workbench.dynamics import microaccel
from workbench.dynamics import orbit as orb
from workbench.study import simulate as sim
from workbench.dynamics import trajectory as tr
from workbench import Params, Satellite, preset, simulate

MU = 3.986004415e14   # EGM96 GM (Lemoine et al. 1998)
OMEGA_E = 7.292115e-5
R_EQ_M = 6378137.0    # WGS-84


def _state(name, h_km, speed_factor=1.0, incl_rad=0.9):
    """A Greenwich state on the equator, h_km above it, speed_factor × the circular speed."""
    r0 = R_EQ_M + h_km * 1e3
    v = speed_factor * math.sqrt(MU / r0)
    return (name, "2004-02-15T01:49:26Z", (r0, 0.0, 0.0),
            (0.0, -OMEGA_E * r0 + v * math.cos(incl_rad), v * math.sin(incl_rad)), 0.0)


@pytest.fixture(scope="module")
def short_run():
    return simulate(preset("I", "solar", duration_s=300.0, step_first_rev_s=10.0))


# --------------------------------------------------------------------------------------- API
API_CASES = [
    # (case, call, exception, text the message must contain)
    # 10: every field by name, types
    ("xi_1_s is a string", lambda: Params(xi_1_s="0.1"), TypeError, "xi_1_s"),
    ("rtol is None", lambda: Params(rtol=None), TypeError, "rtol"),
    ("ragged points_B_m", lambda: Params(points_B_m=[[1, 2, 3], [4, 5]]), ValueError, "points_B_m[1]"),
    ("points_B_m of strings", lambda: Params(points_B_m=[["a", "b", "c"]]), TypeError, "points_B_m[0]"),
    ("points_B_m flat", lambda: Params(points_B_m=(1.0, 2.0, 3.0)), TypeError, "points_B_m[0]"),
    ("duration_s is a string", lambda: Params(duration_s="100"), TypeError, "duration_s"),
    ("step_after_s is None", lambda: Params(step_after_s=None), TypeError, "step_after_s"),
    ("c0_m2_kg is a string", lambda: Params(c0_m2_kg="0.01"), TypeError, "c0_m2_kg"),
    ("n_max is a float", lambda: Params(n_max=2.5), TypeError, "n_max"),
    ("n_max out of range", lambda: Params(n_max=400), ValueError, "n_max"),
    ("aero is 1", lambda: Params(aero=1), TypeError, "aero"),
    ("control is 'yes'", lambda: Params(control="yes"), TypeError, "control"),
    ("mode is 3", lambda: Params(mode=3), TypeError, "mode"),
    ("orbit is 3", lambda: Params(orbit=3), TypeError, "orbit"),
    ("satellite is a dict", lambda: Params(satellite={"mass_kg": 1.0}), TypeError, "satellite"),
    ("indices is None", lambda: Params(indices=None), TypeError, "indices"),
    ("F107 is a string", lambda: tr.AtmosphereIndices(F107="150"), TypeError, "indices.F107"),
    ("Ap is NaN", lambda: tr.AtmosphereIndices(Ap=float("nan")), ValueError, "Ap"),
    ("epoch_utc is a number", lambda: Params(epoch_utc=2004), TypeError, "epoch_utc"),
    ("omega0_deg_s has 2 components", lambda: Params(omega0_deg_s=(0.01, 0.01)), ValueError, "omega0_deg_s"),
    ("orbital_signs (1, 2)", lambda: Params(orbital_signs=(1, 2)), ValueError, "orbital_signs"),
    ("satellite mass is a string", lambda: Satellite(mass_kg="7800"), TypeError, "satellite.mass_kg"),
    ("satellite S_b is NaN", lambda: Satellite(S_b_m2=float("nan")), ValueError, "satellite.S_b_m2"),
    # 2: epochs outside the models' range 1900-2100 (and datetime64[ns] 1678-2262)
    ("epoch 2500", lambda: Params(epoch_utc="2500-02-15T01:49:26Z"), ValueError, "2100-01-01"),
    ("epoch 1850", lambda: Params(epoch_utc="1850-02-15T01:49:26Z"), ValueError, "1900-01-01"),
    ("run ends after 2100", lambda: Params(epoch_utc="2099-12-31T00:00:00Z", duration_s=3 * 86400.0),
     ValueError, "duration_s"),
    ("duration 1e12 s", lambda: Params(duration_s=1e12, c0_m2_kg=0.0), ValueError, "duration_s"),
    # 4: the initial rate error is small (|ω(0)| <= 1 deg/s)
    ("omega0 1e4 deg/s", lambda: Params(omega0_deg_s=(1e4, 0.0, 0.0)), ValueError, "omega0_deg_s"),
    ("omega0 |ω| = 1.7 deg/s", lambda: Params(omega0_deg_s=(1.0, 1.0, 1.0)), ValueError, "<= 1 deg/s"),
    # 5: a step longer than the default run names the default duration
    ("step 1e9 s, default duration", lambda: Params(step_after_s=1e9), ValueError, "default duration"),
    ("step_first 1e9 s, default duration", lambda: Params(step_first_rev_s=1e9), ValueError, "step_first_rev_s"),
    # 9: initial states
    ("hyperbolic state", lambda: orb.InitialState(*_state("hyp", 400.0, 1.5)), ValueError, "not bound"),
    ("position with 2 components",
     lambda: orb.InitialState("2c", "2004-02-15T01:49:26Z", (7e6, 0.0), (0.0, 7.5e3, 0.0), 0.0),
     ValueError, "r_G_m"),
    ("velocity not finite",
     lambda: orb.InitialState("nan", "2004-02-15T01:49:26Z", (7e6, 0.0, 0.0), (0.0, float("nan"), 0.0), 0.0),
     ValueError, "v_G_m_s"),
    ("position inside the Earth",
     lambda: orb.InitialState("in", "2004-02-15T01:49:26Z", (6e6, 0.0, 0.0), (0.0, 7.5e3, 0.0), 0.0),
     ValueError, "inside the Earth"),
    ("epoch of a state out of range",
     lambda: orb.InitialState("old", "1800-01-01T00:00:00Z", (7e6, 0.0, 0.0), (0.0, 7.5e3, 0.0), 0.0),
     ValueError, "epoch_utc"),
    ("circular 1600 km, propagate", lambda: tr.propagate(orb.InitialState(*_state("high", 1600.0)), 600.0, 60.0),
     ValueError, "above the GOST"),
    ("circular 1600 km, Params", lambda: Params(orbit=orb.InitialState(*_state("high", 1600.0))),
     ValueError, "1500"),
    ("perigee at 60 km", lambda: tr.propagate(orb.InitialState(*_state("low", 300.0, 0.985)), 600.0, 60.0),
     ValueError, "below the GOST"),
    # 1: body points of b_at / field_stats / microaccel must be (N, 3) and finite
    ("b_at 2 coordinates", lambda r: r.b_at([[1.0, 2.0]]), ValueError, "points_B_m"),
    ("b_at two 2-coordinate points", lambda r: r.b_at([[1.0, 2.0], [5.0, 6.0]]), ValueError, "points_B_m"),
    ("b_at 4 coordinates", lambda r: r.b_at([[1.0, 2.0, 3.0, 4.0]]), ValueError, "points_B_m"),
    ("b_at ragged", lambda r: r.b_at([[1.0, 2.0, 3.0], [4.0, 5.0]]), ValueError, "points_B_m"),
    ("b_at NaN", lambda r: r.b_at([[1.0, float("nan"), 0.0]]), ValueError, "finite"),
    ("b_at single (2,)", lambda r: r.b_at([1.0, 2.0]), ValueError, "points_B_m"),
    ("b_at wrong out", lambda r: r.b_at([[1.0, 2.0, 3.0], [0, 0, 0]], out=np.empty((3, 2, 3))), ValueError, "out"),
    ("field_stats 2 coordinates", lambda r: r.field_stats([[1.0, 2.0]], steady=False), ValueError, "points_B_m"),
    ("field_stats inf", lambda r: r.field_stats([[1.0, np.inf, 2.0]], steady=False), ValueError, "finite"),
    ("field_stats steady part of a short run", lambda r: r.field_stats([[1.0, 2.0, 3.0]]), ValueError, "steady"),
]


@pytest.mark.parametrize("case, call, exc, text", API_CASES, ids=[c[0] for c in API_CASES])
def test_api_bad_input_names_the_field(case, call, exc, text, request):
    args = (request.getfixturevalue("short_run"),) if call.__code__.co_argcount else ()
    with pytest.raises(exc) as info:
        call(*args)
    assert text in str(info.value)


def test_b_at_accepts_good_points_and_matches_formula(short_run):
    # the checks must not refuse what was right: one point, several points, an (N, 3) array
    r = short_run
    d = np.array([[1.0, 2.0, 3.0], [-2.5, 0.7, 0.7]])
    b = r.b_at(d)
    assert b.shape == (len(r.t_s), 2, 3)
    np.testing.assert_allclose(r.b_at(d[0]), b[:, 0], rtol=1e-12, atol=1e-18)
    # b(d) is affine in d: b(d1) + b(d2) - b(0) = b(d1 + d2), an independent property of (1)
    b0 = r.b_at([0.0, 0.0, 0.0])
    np.testing.assert_allclose(b[:, 0] + b[:, 1] - b0, r.b_at(d[0] + d[1]), rtol=0, atol=1e-18)


def test_single_point_microaccel_checks_shape():
    G, bd = np.zeros((2, 3, 3)), np.zeros((2, 3))
    with pytest.raises(ValueError, match="points_B_m"):
        microaccel.microaccel([1.0, 2.0, 3.0, 4.0], G, bd)


def test_epoch_range_is_documented_and_inclusive():
    from workbench.environment import timescales as ts
    assert ts.parse_utc(ts.EPOCH_MIN_UTC).year == 1900 and ts.parse_utc(ts.EPOCH_MAX_UTC).year == 2100
    assert "1900" in ts.parse_utc.__doc__ + ts.EPOCH_MIN_UTC
    with pytest.raises(ValueError, match="epoch"):
        ts.parse_utc("2262-04-12T00:00:00Z")   # datetime64[ns] overflow: refused, not wrapped


def test_off_board_point_warns_on_board_points_do_not():
    sat = Satellite()
    # inside the cylinder (the paper's P), the cylinder's end cap edge, a panel tip; outside: 40 m,
    # beyond the cylinder's end, off the panel's plane
    reach = sat.R_m + sat.S_b_m2 / (2 * sim.PANEL_X1_M)
    inside = [sim.POINT_P_B_M, (sat.z_c_m + sat.L_m / 2, 0.0, sat.R_m), (sat.z_b_m, 0.0, -reach)]
    outside = [(40.0, 0.0, 0.0), (sat.z_c_m + sat.L_m / 2 + 0.1, 0.0, 0.0), (sat.z_b_m, 0.5, 5.0)]
    assert sat.on_board(inside).all() and not sat.on_board(outside).any()
    Params(points_B_m=inside)                       # no warning (warnings are errors here)
    for p in outside:
        with pytest.warns(sim.OffBoardWarning, match="not on board"):
            Params(points_B_m=(sim.POINT_P_B_M, p))
    with pytest.raises(ValueError, match="points_B_m"):
        Params(points_B_m=((80.0, 0.0, 0.0),))      # a unit slip: refused


def test_params_normalised_and_hashable():
    p = Params(points_B_m=[[-2.5, 0.7, 0.7]], omega0_deg_s=[0.01, 0.0, 0.0], orbital_signs=[1, -1])
    assert p.points_B_m == ((-2.5, 0.7, 0.7),) and p.omega0_deg_s == (0.01, 0.0, 0.0)
    assert p.orbital_signs == (1, -1) and hash(p) == hash(p.replace())


# ----------------------------------------------------------------- 8: fit in memory, estimate
@pytest.mark.parametrize("kw, name", [
    (dict(step_first_rev_s=1e-6, duration_s=6000.0), "step_first_rev_s"),
    (dict(step_after_s=1e-3), "step_after_s"),
    (dict(duration_s=2.5e9, c0_m2_kg=0.0, step_after_s=1e5), "duration_s"),
])
def test_run_that_cannot_fit_is_refused_with_a_value_that_fits(kw, name):
    avail = 8e9   # a fixed budget: the test does not depend on this machine's free memory
    p = Params(**kw)
    with pytest.raises(sim.DoesNotFitError) as info:
        sim.check_fits(p, available_bytes=avail)
    msg = str(info.value)
    assert msg.startswith(f"{name}=") and "GB" in msg
    # the value the message offers must fit
    suggested = float(msg.rsplit("<=" if name == "duration_s" else ">=", 1)[1].split()[0])
    assert sim.check_fits(p.replace(**{name: suggested}), available_bytes=avail).bytes <= 0.8 * avail


def test_simulate_refuses_before_any_work(monkeypatch):
    calls = []
    monkeypatch.setattr(tr, "propagate", lambda *a, **k: calls.append(1))
    with pytest.raises(sim.DoesNotFitError, match="step_first_rev_s"):
        simulate(Params(step_first_rev_s=1e-6, duration_s=6000.0))
    assert calls == []


@pytest.mark.parametrize("kw", [dict(), dict(duration_s=3000.0), dict(duration_s=90000.0, step_after_s=7.0),
                                dict(duration_s=8000.0, step_first_rev_s=0.5, mode="orbital")])
def test_estimated_rows_match_the_output_times(kw):
    p = Params(**kw)
    n = len(sim.output_times(p.rev_estimate_s, p.run_duration_s, p.step_first_rev_s, p.step_after_s))
    assert abs(sim.estimate(p).rows - n) <= 3


def test_simulate_reports_progress_from_start_to_end():
    seen = []
    run = simulate(preset("II", "orbital", duration_s=200.0, step_first_rev_s=10.0),
                   progress=lambda done, total: seen.append((done, total)))
    assert seen[0] == (0.0, 200.0) and seen[-1] == (200.0, 200.0) and run.t_s[-1] == 200.0
    assert all(b[0] >= a[0] for a, b in zip(seen, seen[1:]))


class _Tty:
    def __init__(self):
        self.text = ""

    def write(self, s):
        self.text += s

    def flush(self):
        pass

    def isatty(self):
        return True


@pytest.mark.parametrize("expected_s, shown", [(30.0, True), (0.5, False)])
def test_progress_bar_only_for_long_runs(monkeypatch, expected_s, shown):
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    monkeypatch.setattr(cli.SimProgress, "MININTERVAL_S", 0.0)
    bar = cli.SimProgress("orbit I, solar", expected_s)
    for t in (0.0, 5e4, 1e5):
        bar(t, 1e5)
    bar.close()
    assert ("s simulated" in tty.text) is shown
    if shown:
        assert "50%" in tty.text and "100000/100000" in tty.text


# -------------------------------------------------------------------- 5: short runs, metrics
@pytest.fixture(scope="module")
def short_runs():
    return {d: simulate(preset("II", "orbital", duration_s=d, step_first_rev_s=5.0, step_after_s=30.0))
            for d in (600.0, 6000.0)}


def test_short_run_metrics_report_only_what_the_length_supports(short_runs):
    m600, m6000 = (claims.metrics(short_runs[d]) for d in (600.0, 6000.0))
    # the orbital transient (~1136 s) has not ended after 600 s: NaN with a reason, not t_end
    assert math.isnan(m600["transient_s"]) and "not settled" in m600.missing["transient_s"]
    # just over one revolution: no steady statistics, no spectrum (was f = 1.078 f_orb)
    for m in (m600, m6000):
        for k in claims.STEADY_METRICS + ("f_b_over_f_orb",):
            assert math.isnan(m[k]) and "revolution" in m.missing[k]
    # what it supports agrees with the paper's length run's value (the transient is over by 6000 s)
    assert 1000.0 < m6000["transient_s"] < 1300.0
    s = claims.summary({("II", "orbital"): short_runs[6000.0]}, {("II", "orbital"): m6000})
    assert "dominant f(b) / f_orb" in s.attrs["missing"]["orbit II, orbital"]


# --------------------------------------------------------------- 6: atomic write never masks
def test_atomic_cleanup_never_masks_the_original_error(tmp_path, monkeypatch):
    def replace_fails(src, dst):
        raise OSError(errno.EIO, "disk gone")

    def unlink_erofs(self, missing_ok=False):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(os, "replace", replace_fails)
    monkeypatch.setattr(Path, "unlink", unlink_erofs)
    with pytest.raises(OSError) as info:
        atomic.write_text(tmp_path / "x.txt", "hello")
    assert info.value.errno == errno.EIO


def _dead_pid():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    dead, live = _dead_pid(), os.getpid()
    stale = tmp_path / f".orbital_orientation.rrd.{dead}.tmp"
    stale.write_bytes(b"x" * 100)
    stale_dir = tmp_path / f".reproduce.{dead}.tmp"
    (stale_dir / "figures").mkdir(parents=True)
    mine = tmp_path / f".summary.md.{live}.tmp"
    mine.write_text("in progress")
    other = tmp_path / ".hidden_user_file"
    other.write_text("keep")
    removed = atomic.remove_stale_temporaries(tmp_path)
    assert sorted(removed) == sorted([stale, stale_dir])
    assert mine.exists() and other.exists() and not stale.exists() and not stale_dir.exists()


# ------------------------------------------------------- CLI: exit 2, one line, before any work
def _no_simulation(monkeypatch):
    def ran(*a, **k):
        raise AssertionError("a simulation started")
    monkeypatch.setattr(sim, "simulate", ran)
    monkeypatch.setattr(tr, "propagate", ran)


CLI_CASES = [
    # (case, argv ({tmp}: a fresh folder with a_dir/ and a_file in it), text the stderr line must contain)
    ("run --out <existing dir>", ["run", "--out", "{tmp}/a_dir"], "--out"),
    ("run --csv <dir>", ["run", "--csv", "{tmp}/a_dir"], "--csv"),
    ("run --out <file>/x.rrd", ["run", "--out", "{tmp}/a_file/x.rrd"], "is a file"),
    ("reproduce --out <existing file>", ["reproduce", "--out", "{tmp}/a_file"], "--out"),
    ("run --out in an unwritable folder", ["run", "--out", "/sys/workbench_test/x.rrd"], "cannot write"),
    ("reproduce --out in an unwritable folder", ["reproduce", "--out", "/sys/workbench_test"], "cannot write"),
    ("run --step 1e9", ["run", "--step", "1e9"], "--step: step_after_s=1e+09"),
    ("run --step-first 1e-6 --duration 6000", ["run", "--step-first", "1e-6", "--duration", "6000"],
     "step_first_rev_s >="),
    ("run --duration 1e12 --c0 0", ["run", "--duration", "1e12", "--c0", "0"], "duration_s"),
    ("run --n-max 500", ["run", "--n-max", "500"], "n_max"),
]


@pytest.mark.parametrize("case, argv, text", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_bad_input_one_line_exit_2_before_any_work(case, argv, text, tmp_path, monkeypatch, capsys):
    (tmp_path / "a_dir").mkdir()
    (tmp_path / "a_file").write_text("")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    if "/sys/" in " ".join(argv) and not Path("/sys/kernel").is_dir():
        pytest.skip("no sysfs (a folder nobody may create files in) on this machine")
    _no_simulation(monkeypatch)
    from workbench import warmup

    def compiled(*a, **k):
        raise AssertionError("the kernels' compilation started")
    monkeypatch.setattr(warmup, "finish", compiled)       # "before any work": not even the compile
    assert cli.main(argv) == 2, case
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and text in err[0], (case, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_dir", "a_file"]


def test_cli_short_run_is_saved_and_reports_what_it_can(tmp_path, capsys):
    csv = tmp_path / "short.csv"
    assert cli.main(["run", "--orbit", "II", "--mode", "orbital", "--duration", "600", "--step-first", "10",
                     "--csv", str(csv)]) == 0
    out = capsys.readouterr().out
    assert csv.stat().st_size > 0 and len(csv.read_text().splitlines()) == 61 + 1
    assert "not measured" in out and "transient" in out


def test_cli_off_board_point_one_warning_line(tmp_path, capsys):
    assert cli.main(["run", "--duration", "60", "--step-first", "10", "--point", "40", "0", "0"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning" in err[0] and "not on board" in err[0]


# ------------------------------------------------------------------------- 7: Ctrl-C, reproduce
def _numba_interrupt(*a, **k):
    """What Ctrl-C inside a numba kernel looks like: SystemError whose context is KeyboardInterrupt."""
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt:
        raise SystemError("CPUDispatcher(<function dop853_nb>) returned a result with an exception set")


def _interrupt(*a, **k):
    raise KeyboardInterrupt


def _old_set(out: Path):
    """A previous reproduce's products (stand-ins) plus a file of the user's."""
    (out / "figures").mkdir(parents=True)
    files = {name: f"old {name}".encode() for name in
             ("solar_orientation.rrd", "orbital_orientation.rrd", "summary.md", "summary.csv", "claims.csv",
              "figures/fig1a.png", "my_run.rrd")}
    for name, data in files.items():
        (out / name).write_bytes(data)
    return files


def _snapshot(out: Path):
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


# (Ctrl-C while recording: tests/test_cli.py::test_interrupted_reproduce_keeps_earlier_results)
@pytest.mark.parametrize("where, target, fn, extra", [
    ("Ctrl-C inside numba, first run", "workbench.study.simulate.simulate", _numba_interrupt, ["--no-sweep"]),
    ("Ctrl-C in the claims, figures being drawn", "workbench.study.claims.metrics", _interrupt, ["--no-sweep"]),
    ("Ctrl-C writing the tables", "workbench.cli._write_tables", _interrupt, ["--no-sweep", "--no-figures"]),
])
def test_interrupted_reproduce_leaves_the_old_set(where, target, fn, extra, tmp_path, monkeypatch, capsys):
    out = tmp_path / "recordings"
    _old_set(out)
    before = _snapshot(out)
    monkeypatch.setattr(target, fn)
    threads = set(threading.enumerate())
    assert cli.main(["reproduce", "--out", str(out), *extra]) == 130, where
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interrupted" in err[0] and "Traceback" not in err[0]
    assert set(threading.enumerate()) <= threads          # the figure thread has stopped
    time.sleep(0.3)                                        # nothing writes afterwards
    assert _snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["recordings"]
    assert not list(out.rglob(".*.tmp"))                  # no temporary file or folder left


def test_reproduce_swaps_in_a_new_set_keeping_other_files(tmp_path, monkeypatch, capsys):
    out = tmp_path / "recordings"
    old = _old_set(out)
    dead = _dead_pid()
    (out / f".orbital_orientation.rrd.{dead}.tmp").write_bytes(b"stale")   # a SIGKILLed run's
    (out / f".reproduce.{dead}.tmp" / "figures").mkdir(parents=True)
    assert cli.main(["reproduce", "--out", str(out), "--no-sweep", "--no-figures"]) == 0
    new = _snapshot(out)
    for name in ("solar_orientation.rrd", "orbital_orientation.rrd", "summary.md", "summary.csv", "claims.csv"):
        assert new[name] != old[name] and len(new[name]) > 100
    assert new["my_run.rrd"] == old["my_run.rrd"] and new["figures/fig1a.png"] == old["figures/fig1a.png"]
    assert [p.name for p in tmp_path.iterdir()] == ["recordings"] and not list(out.rglob(".*.tmp"))


def test_sigint_during_a_numba_run_exits_130_without_traceback(tmp_path):
    # a real process and a real signal: the integrator is inside numba when it arrives
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(cli.__file__).parents[1]),
                                                       os.environ.get("PYTHONPATH", "")]))
    p = subprocess.Popen([sys.executable, "-m", "workbench", "run", "--duration", "3000000", "--step", "1000",
                          "--out", str(tmp_path / "x.rrd")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in p.stdout:                       # wait until the run has started
        if line.startswith("running"):
            break
    time.sleep(0.5)                             # inside the orbit or attitude integrator (numba)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, (p.returncode, out, err)
    assert "Traceback" not in err and err.strip().splitlines()[-1].endswith("interrupted"), err
    assert list(tmp_path.iterdir()) == []


# -------------------------------------------------------------------------------- 11: --spawn
def _fake_viewer(folder: Path, body: str) -> Path:
    exe = folder / "rerun"
    exe.write_text(f"#!/bin/sh\necho \"$@\" > {folder / 'args'}\n{body}\n")
    exe.chmod(0o755)
    return exe


@pytest.mark.parametrize("body, expect", [
    ("echo 'viewer: cannot open display' >&2; exit 3", "exited at once (status 3): viewer: cannot open display"),
    ("/bin/sleep 1", "viewer started"),
])
def test_spawn_finds_the_viewer_beside_python_binds_localhost_reports_death(
        body, expect, tmp_path, monkeypatch, capsys):
    exe = _fake_viewer(tmp_path, body)
    monkeypatch.setattr(sys, "executable", str(tmp_path / "python"))
    monkeypatch.setenv("PATH", "/nonexistent")
    monkeypatch.setattr(cli, "VIEWER_GRACE_S", 0.3)
    assert cli._viewer() == str(exe)
    cli._spawn([tmp_path / "a.rrd"])
    while cli.VIEWERS:                          # the one started here: wait for it to end
        cli.VIEWERS.pop().wait(timeout=10)
    out = capsys.readouterr().out
    assert expect in out
    args = (tmp_path / "args").read_text().split()
    assert args[:2] == ["--bind", "127.0.0.1"] and args[-1].endswith("a.rrd")


def test_interrupted_first_reproduce_leaves_no_folder(tmp_path, monkeypatch, capsys):
    out = tmp_path / "new_recordings"
    monkeypatch.setattr("workbench.study.simulate.simulate", _numba_interrupt)
    assert cli.main(["reproduce", "--out", str(out)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------ the figure processes (issue 11)
def test_failing_figure_process_is_one_line_exit_1_and_the_old_set_stays(tmp_path, monkeypatch, capsys):
    import psutil

    from workbench import figures
    out = tmp_path / "recordings"
    _old_set(out)
    before = _snapshot(out)
    real_of = figures.PanelData.of

    def without_b1(run, transient=None):     # the worker then fails on a missing column
        d = real_of(run, transient)
        return figures.PanelData(d.orbit, d.mode, d.rev_s, d.transient_s, d.t_s,
                                 {k: v for k, v in d.columns.items() if k != "b1_m_s2"})

    monkeypatch.setattr(figures.PanelData, "of", without_b1)
    assert cli.main(["reproduce", "--out", str(out), "--no-sweep"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "run failed: drawing the figures: orbit I, solar: KeyError: 'b1_m_s2'" in err[0], err
    assert _snapshot(out) == before
    assert not list(out.rglob(".*.tmp"))
    def figure_process(p):
        try:
            return "workbench.output.figure_worker" in " ".join(p.cmdline()) and p.status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    assert not [p for p in psutil.Process().children(recursive=True) if figure_process(p)]


def test_ctrl_c_in_a_terminal_while_figures_are_drawn_stops_every_process(tmp_path):
    """A real Ctrl-C: SIGINT to the whole process group, as a terminal sends it, while the
    figure processes draw; one line, status 130, the old set as it was, no process left."""
    import psutil

    out = tmp_path / "recordings"
    _old_set(out)
    before = _snapshot(out)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(cli.__file__).parents[1]),
                                                       os.environ.get("PYTHONPATH", "")]))
    p = subprocess.Popen([sys.executable, "-m", "workbench", "reproduce", "--out", str(out), "--no-sweep"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in p.stdout:                       # the runs are done: the figures are being drawn
        if line.startswith("[5/"):
            break
    t = time.monotonic()
    while len(psutil.Process(p.pid).children(recursive=True)) < 2 and time.monotonic() - t < 30:
        time.sleep(0.02)                        # the second is forked once the first run has come
    family = psutil.Process(p.pid).children(recursive=True)
    os.killpg(p.pid, signal.SIGINT)
    rest, err = p.communicate(timeout=120)
    assert p.returncode == 130, (p.returncode, rest, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith("is as it was") and "interrupted" in lines[0], err
    assert len(family) == 2                     # the two figure processes
    time.sleep(0.3)
    assert not [q for q in family if q.is_running() and q.status() != psutil.STATUS_ZOMBIE]
    assert _snapshot(out) == before and not list(out.rglob(".*.tmp"))


# ==================================================================================================
# Issue 21, second round: campaigns, long runs and the disk — no traceback, no hang, no lost row
# ==================================================================================================
import contextlib
import socket

import pandas as pd

from workbench import campaign_cli
from workbench.study import campaign as camp
from workbench.study import orbit_family

CAMPAIGN_S = 7000.0   # one revolution (5509 s) + a steady part: every figure of merit is measured


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(cli.__file__).parents[1]),
                                                       os.environ.get("PYTHONPATH", "")]))


@contextlib.contextmanager
def _tmpfs(path: Path, size="3m", ro=False):
    """A tmpfs of ``size`` mounted at ``path`` for the test (root only; skipped otherwise)."""
    path.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if ro else "")
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root and CAP_SYS_ADMIN): {res.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _one_error_line(err: str, text: str):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert "Traceback" not in err and lines and text in lines[-1], err
    return lines


@pytest.fixture(scope="module")
def tiny_plist():
    eps = camp.epoch_range("2004-03-01", "2004-03-02", "1d")
    return camp.campaign_params(eps, modes=("orbital",), duration_s=CAMPAIGN_S)


def _no_campaign_work(monkeypatch, runs_only=False):
    def built(*a, **k):
        raise AssertionError("work started")
    if not runs_only:
        monkeypatch.setattr(orbit_family, "family_state", built)
    monkeypatch.setattr(camp, "run_one", built)
    monkeypatch.setattr(sim, "simulate", built)


# ---------------------------------------- 2, 8, 11: the campaign's arguments, checked before work
def _immutable(folder: Path):
    folder.mkdir()
    if subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not supported on this file system")
    return folder


CAMPAIGN_CLI_CASES = [
    # (case, extra argv ({tmp}: a fresh folder), text the one stderr line must contain, set-up)
    ("2: 1.3 M runs counted before anything is built",
     ["--from", "2004-01-01", "--to", "2004-03-31", "--every", "1min", "--xi", "0.1", "0.2", "0.3", "0.4", "0.5"],
     "1296010 runs (129601 epochs × 2 modes × 5 ξ), more than 200000; they would take about", None),
    ("8: --out is a file", ["--out", "{tmp}/a_file"], "--out={tmp}/a_file is an existing file", None),
    ("8: --out inside a file", ["--out", "{tmp}/a_file/camp"], "is a file, not a folder", None),
    ("8: --out in an unwritable folder", ["--out", "/sys/workbench_test/camp"], "cannot write", None),
    ("8: --out on a read-only file system", ["--out", "{tmp}/ro/camp"], "Read-only file system", "ro"),
    ("8: --out an immutable folder", ["--out", "{tmp}/frozen"], "cannot write", "immutable"),
    ("8: --out/runs read-only", ["--out", "{tmp}/camp"], "camp/runs: cannot write", "runs ro"),
    ("11: --from 1850 is outside the models' range", ["--from", "1850-01-01"], "outside 1900-01-01 … 2100-01-01", None),
]


@pytest.mark.parametrize("case, extra, text, setup", CAMPAIGN_CLI_CASES, ids=[c[0] for c in CAMPAIGN_CLI_CASES])
def test_campaign_bad_input_one_line_exit_2_before_any_work(case, extra, text, setup, tmp_path, monkeypatch,
                                                            capsys):
    (tmp_path / "a_file").write_text("")
    if "/sys/" in " ".join(extra) and not Path("/sys/kernel").is_dir():
        pytest.skip("no sysfs (a folder nobody may create files in) on this machine")
    with contextlib.ExitStack() as stack:
        if setup == "ro":
            stack.enter_context(_tmpfs(tmp_path / "ro", "1m", ro=True))
        elif setup == "runs ro":
            stack.enter_context(_tmpfs(tmp_path / "camp" / "runs", "1m", ro=True))
        elif setup == "immutable":
            frozen = _immutable(tmp_path / "frozen")
            stack.callback(subprocess.run, ["chattr", "-i", str(frozen)], capture_output=True)
        argv = ["--from", "2004-03-01", "--to", "2004-03-02", "--serial", "--duration", "7000",
                "--out", str(tmp_path / "unused")]
        argv += [a.replace("{tmp}", str(tmp_path)) for a in extra]
        _no_campaign_work(monkeypatch)
        assert campaign_cli.campaign_main(argv) == 2, case
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and text.replace("{tmp}", str(tmp_path)) in err[0], (case, err)
        assert not (tmp_path / "unused").exists()


# ------------------------------------------------------------------ 1: damaged row files resume
@pytest.mark.parametrize("damage", ["truncated", "random", "empty", "another run's row"])
def test_a_damaged_row_file_is_set_aside_and_its_run_computed_again(damage, tiny_plist, tmp_path):
    out = tmp_path / "camp"
    first = camp.run_campaign(tiny_plist, out=out, serial=True, progress=None)
    assert list(first["status"]) == ["ok", "ok"]
    victim, other = (out / "runs" / f"{k}.parquet" for k in first["key"])
    if damage == "truncated":
        os.truncate(victim, 100)
    elif damage == "random":
        victim.write_bytes(np.random.default_rng(1).bytes(5000))
    elif damage == "empty":
        victim.write_bytes(b"")
    else:
        victim.write_bytes(other.read_bytes())
    said, again = [], []
    table = camp.run_campaign(tiny_plist, out=out, serial=True, progress=None, say=said.append,
                              on_result=again.append)
    assert [r["key"] for r in again] == [victim.stem]          # only the damaged one, recomputed
    pd.testing.assert_frame_equal(table.drop(columns="wall_s"), first.drop(columns="wall_s"))
    assert len(said) == 1 and str(victim) in said[0] and "set aside" in said[0], said
    assert (out / "runs" / f"{victim.name}.damaged").exists() and victim.exists()


def test_a_damaged_row_file_in_the_cli_is_one_line_not_a_traceback(tiny_plist, tmp_path, capsys):
    out = tmp_path / "camp"
    argv = ["--from", "2004-03-01", "--to", "2004-03-02", "--mode", "orbital", "--duration", str(CAMPAIGN_S),
            "--serial", "--no-figures", "--out", str(out)]
    assert campaign_cli.campaign_main(argv) == 0
    victim = sorted((out / "runs").glob("*.parquet"))[0]
    os.truncate(victim, 100)
    capsys.readouterr()
    assert campaign_cli.campaign_main(argv) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err and sum("set aside" in ln for ln in err.splitlines()) == 1, err
    assert len(pd.read_parquet(out / "campaign.parquet")) == 2


# -------------------------------------------------- 7: one campaign per folder; others' temporaries
def test_read_results_removes_only_dead_processes_temporaries(tiny_plist, tmp_path):
    out = tmp_path / "camp"
    camp.run_campaign(tiny_plist[:1], out=out, serial=True, progress=None)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        dead = _dead_pid()
        mine = out / "runs" / f".{'a' * 24}.parquet.{live.pid}.tmp"   # another live writer's
        stale = out / "runs" / f".{'b' * 24}.parquet.{dead}.tmp"
        mine.write_bytes(b"half a row")
        stale.write_bytes(b"half a row")
        assert len(camp.read_results(out)) == 1 and stale.exists()   # reading alone removes nothing
        camp.run_campaign(tiny_plist[:1], out=out, serial=True, progress=None)
        assert mine.exists() and not stale.exists()
    finally:
        live.kill()
        live.wait()


def test_a_second_campaign_on_a_folder_in_use_says_who_holds_it_and_exits_2(tmp_path, monkeypatch, capsys):
    out = tmp_path / "camp"
    out.mkdir()
    # another process holding the folder as lock_folder does (an flock on OUT/.campaign.lock
    # and its line), without the models' imports
    holder = subprocess.Popen(
        [sys.executable, "-c", "import fcntl, os, sys\n"
                               f"fd = os.open({str(out / camp.LOCK_NAME)!r}, os.O_RDWR | os.O_CREAT)\n"
                               "fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)\n"
                               "os.write(fd, f'pid {os.getpid()} on a-host since 2004-02-15 01:49:26 UTC'.encode())\n"
                               "print('held', flush=True)\nsys.stdin.read()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        _no_campaign_work(monkeypatch, runs_only=True)
        rc = campaign_cli.campaign_main(["--from", "2004-03-01", "--to", "2004-03-02", "--serial",
                                         "--out", str(out)])
        assert rc == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "in use by another campaign" in err[0] and f"pid {holder.pid}" in err[0], err
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
        holder.stdout.close()
    with camp.lock_folder(out):     # released with its holder: free again
        with camp.lock_folder(out):  # and re-entrant within one process
            pass


# -------------------------------------------------- 3: memory limits other than free RAM; MemoryError
@pytest.mark.parametrize("layout", ["v1", "v2"])
def test_memory_available_takes_the_cgroup_limit(layout, tmp_path):
    root = tmp_path / "cgroup"
    if layout == "v1":
        (root / "memory" / "job" / "step").mkdir(parents=True)
        (root / "memory" / "memory.limit_in_bytes").write_text(str(2**63 - 4096))   # no limit
        (root / "memory" / "job" / "memory.limit_in_bytes").write_text(str(2 * 10**9))
        (root / "memory" / "job" / "memory.usage_in_bytes").write_text(str(5 * 10**8))
        (root / "memory" / "job" / "step" / "memory.limit_in_bytes").write_text(str(4 * 10**9))
        (root / "memory" / "job" / "step" / "memory.usage_in_bytes").write_text(str(10**8))
        proc = "4:memory:/job/step\n0::/\n"
    else:
        (root / "job" / "step").mkdir(parents=True)
        (root / "cgroup.controllers").write_text("memory")
        (root / "job" / "memory.max").write_text(str(2 * 10**9))
        (root / "job" / "memory.current").write_text(str(5 * 10**8))
        (root / "job" / "step" / "memory.max").write_text("max")
        (root / "job" / "step" / "memory.current").write_text(str(10**8))
        proc = "0::/job/step\n"
    (tmp_path / "cgroup_of_self").write_text(proc)
    room, which = sim.memory_available(str(root), str(tmp_path / "cgroup_of_self"))
    assert which == "the memory cgroup's limit" and room == 1.5e9   # the parent's 2 GB less its 0.5 GB
    p = Params(step_after_s=1e-3)     # ~1.7e8 output rows: more than 1.5 GB however it is stored
    with pytest.raises(sim.DoesNotFitError, match="set by the memory cgroup's limit"):
        sim.check_fits(p, available_bytes=room, source=which)


@pytest.mark.slow
def test_run_under_ulimit_v_is_refused_before_it_starts():
    import resource

    def limit():   # `ulimit -v 3000000` (KiB) in the child only
        resource.setrlimit(resource.RLIMIT_AS, (3_000_000 * 1024, resource.RLIM_INFINITY))

    try:
        # a year at 1-s steps: 6 GB even streamed (at the default 10 s its rows stream to disk and it fits)
        p = subprocess.run([sys.executable, "-m", "workbench", "run", "--orbit", "II", "--mode", "orbital",
                            "--duration", "31536000", "--step", "1"], capture_output=True, text=True, env=_env(),
                           preexec_fn=limit, timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail("the year-long run was started under a 3 GB address-space limit instead of refused")
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    line = _one_error_line(p.stderr, "ulimit -v")[-1]
    assert ("duration_s" in line or "step_after_s" in line) and "allowed here" in line and "running" not in p.stdout


def test_memory_error_in_a_run_is_one_line_with_what_would_fit(monkeypatch, capsys):
    def out_of_memory(*a, **k):
        raise MemoryError
    monkeypatch.setattr("workbench.study.simulate.simulate", out_of_memory)
    assert cli.main(["run", "--duration", "30000", "--step-first", "10"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "out of memory" in err[0] and "allowed here" not in err[0], err
    assert "try half:" in err[0] and ("duration_s <=" in err[0] or "_s >=" in err[0]), err


# --------------------------------------------------------------- 4, 11: a full disk; both files staged
def _old_outputs(folder: Path):
    (folder / "r.rrd").write_bytes(b"old recording")
    (folder / "r.csv").write_text("old table\n")
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_a_full_disk_while_writing_the_table_is_one_line_and_leaves_the_old_files(tmp_path, capsys):
    with _tmpfs(tmp_path / "T", "3m") as T:
        before = _old_outputs(T)
        rc = cli.main(["run", "--duration", "20000", "--step-first", "1", "--out", str(T / "r.rrd"),
                       "--csv", str(T / "r.csv")])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 1 and len(err) == 1, err
        assert f"writing {T / 'r.csv'}: No space left on device (ENOSPC)" in err[0], err
        assert {p.name: p.read_bytes() for p in T.iterdir()} == before   # both old, no temporary


@pytest.mark.slow
def test_a_full_disk_while_writing_the_recording_is_one_line(tmp_path):
    """A real process: Rerun's file writer logs from Rust on its own unless told not to."""
    with _tmpfs(tmp_path / "T", "1m") as T:
        before = _old_outputs(T)
        p = subprocess.run([sys.executable, "-m", "workbench", "run", "--duration", "20000", "--step-first", "1",
                            "--out", str(T / "r.rrd"), "--csv", str(T / "r.csv")],
                           capture_output=True, text=True, env=_env(), timeout=300)
        assert p.returncode == 1, p.stderr
        lines = _one_error_line(p.stderr, "is the disk full?")
        assert len(lines) == 1 and f"writing {T / 'r.rrd'}" in lines[0], p.stderr
        assert {q.name: q.read_bytes() for q in T.iterdir()} == before


def test_ctrl_c_between_runs_two_files_leaves_both_old(tmp_path, monkeypatch, capsys):
    before = _old_outputs(tmp_path)

    def interrupted(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "write_csv", interrupted, raising=False)   # the recording is written by now
    monkeypatch.setattr(atomic, "write_text", interrupted)
    rc = cli.main(["run", "--duration", "600", "--step-first", "10", "--out", str(tmp_path / "r.rrd"),
                   "--csv", str(tmp_path / "r.csv")])
    assert rc == 130 and "interrupted" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_a_large_table_is_written_in_chunks_with_a_line_first(tmp_path, monkeypatch, capsys, short_run):
    monkeypatch.setattr(cli, "CSV_CHUNK_ROWS", 7, raising=False)
    monkeypatch.setattr(cli, "CSV_SECONDS_PER_ROW", 1.0, raising=False)   # as if it took long
    cli.write_csv(tmp_path / "x.csv", short_run.df, "x.csv")
    assert (tmp_path / "x.csv").read_text() == short_run.df.to_csv()      # the same text as in one piece
    assert f"writing the table x.csv: {len(short_run.df)} rows" in capsys.readouterr().out


def test_a_reentry_in_the_cli_saves_the_partial_orbit_it_points_at(tmp_path, capsys):
    csv = tmp_path / "decay.csv"
    assert cli.main(["run", "--c0", "100", "--duration", "7000", "--step-first", "10", "--csv", str(csv)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    partial = tmp_path / "decay.partial_orbit.csv"
    assert len(err) == 1 and "re-entry" in err[0] and str(partial) in err[0] and ".partial " not in err[0], err
    df = pd.read_csv(partial, index_col="t_s")
    # it ends where GOST ends: at the 120 km floor, after a decay from the orbit's ~370 km
    assert df["h_km"].iloc[0] > 300 and 110 < df["h_km"].iloc[-1] < 125 and not csv.exists()


# ------------------------------------------------------------------ 11: the progress of long runs
@pytest.mark.slow
def test_orbital_progress_advances_during_the_attitude_integration():
    # reports come every PROGRESS_EVERY_S of wall time: 30 days' attitude (~1.5 s) spans several
    seen = []
    p = preset("II", "orbital", duration_s=30 * 86400.0)
    simulate(p, progress=lambda done, total: seen.append(done / total))
    e = sim.estimate(p)
    f_orbit = e.orbit_steps * sim.SECONDS_PER_ORBIT_STEP / e.seconds
    between = [f for f in seen if f_orbit + 0.01 < f < 0.99]
    assert seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:]))
    assert len(between) >= 2, seen      # was: 0, 0.2, then 1.0 at the end


# ------------------------------------------------------- 11: figure processes die with `reproduce`
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_figure_processes_end_with_a_killed_reproduce(sig, tmp_path):
    import psutil

    p = subprocess.Popen([sys.executable, "-m", "workbench", "reproduce", "--out", str(tmp_path / "rec"),
                          "--no-sweep"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=_env())
    try:
        for line in p.stdout:                       # the figures are being drawn
            if line.startswith("[2/"):
                break
        t = time.monotonic()
        while len(psutil.Process(p.pid).children(recursive=True)) < 2 and time.monotonic() - t < 30:
            time.sleep(0.02)
        family = psutil.Process(p.pid).children(recursive=True)
        assert len(family) == 2
        os.kill(p.pid, sig)
        p.wait(timeout=30)
        time.sleep(0.3)
        alive = [q for q in family if q.is_running() and q.status() != psutil.STATUS_ZOMBIE]
        assert not alive, alive
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        p.stdout.close()


# --------------------------------------------------------------------- 5, 6, 9: Dask's failures
def _campaign(*extra, out, **kw):
    return subprocess.run([sys.executable, "-m", "workbench", "campaign", "--from", "2004-03-01", "--to",
                           "2004-03-02", "--mode", "orbital", "--duration", str(CAMPAIGN_S), "--no-figures",
                           "--out", str(out), *extra], capture_output=True, text=True, env=_env(), **kw)


@contextlib.contextmanager
def _scheduler(port):
    """A real `dask scheduler` on 127.0.0.1, no workers; stopped at the end."""
    proc = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                             "--port", str(port), "--no-dashboard"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=_env())
    try:
        t = time.monotonic()
        while time.monotonic() - t < 60:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        else:
            pytest.fail("the scheduler did not start listening in 60 s")
        yield f"tcp://127.0.0.1:{port}"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_the_command_lines_worker_wait_is_the_campaigns():
    assert campaign_cli.WORKER_WAIT_S == camp.WORKER_WAIT_S


@pytest.mark.slow
def test_a_scheduler_without_workers_is_waited_for_a_bounded_time(tmp_path):
    with _scheduler(_free_port()) as address:
        try:
            p = _campaign("--scheduler", address, "--worker-wait", "1", out=tmp_path / "camp", timeout=120)
        except subprocess.TimeoutExpired:
            pytest.fail("the campaign waited for workers for more than 120 s")
    assert p.returncode == 1, p.stderr
    lines = _one_error_line(p.stderr, f"no worker joined the scheduler {address} in 1 s")
    assert any("waiting up to 1 s" in ln for ln in lines[:-1]), p.stderr


@pytest.mark.slow
def test_a_scheduler_address_that_does_not_answer_is_one_line_after_a_bounded_time(tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"   # nothing listens there
    p = _campaign("--scheduler", address, out=tmp_path / "camp", timeout=120)
    assert p.returncode == 1, p.stderr
    _one_error_line(p.stderr, f"the Dask scheduler {address} does not answer")


@pytest.mark.slow
def test_no_loopback_interface_is_one_line_with_the_hint_to_use_serial(tmp_path):
    if subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode != 0:
        pytest.skip("cannot make a network namespace here (unshare -n needs root)")
    try:   # a new network namespace: its loopback interface is down
        p = subprocess.run(["unshare", "-n", sys.executable, "-m", "workbench", "campaign", "--from", "2004-03-01",
                            "--to", "2004-03-02", "--duration", str(CAMPAIGN_S), "--out", str(tmp_path / "camp")],
                           capture_output=True, text=True, env=_env(), timeout=45)
    except subprocess.TimeoutExpired:
        pytest.fail("the campaign waited 45 s for a cluster that cannot start")
    assert p.returncode == 1, p.stderr
    lines = _one_error_line(p.stderr, "run with --serial")
    assert len(lines) == 1 and "127.0.0.1" in lines[0], p.stderr


@pytest.mark.slow
def test_ctrl_c_of_a_campaign_stops_the_workers_quietly(tmp_path):
    import psutil

    p = subprocess.Popen([sys.executable, "-m", "workbench", "campaign", "--from", "2004-03-01", "--to", "2004-03-05",
                          "--mode", "solar", "orbital", "--duration", "400000", "--no-figures",
                          "--out", str(tmp_path / "camp")], stderr=subprocess.PIPE, text=True, env=_env(),
                         start_new_session=True)
    try:
        for line in p.stderr:                       # the cluster is up and a run has finished
            if line.startswith("[1/"):
                break
        family = psutil.Process(p.pid).children(recursive=True)
        workers = [q for q in family if "spawn_main" in " ".join(q.cmdline())]
        # they ignore SIGINT (each printed a 30-line KeyboardInterrupt traceback, or not, as its
        # race with the campaign's closing of the cluster went): read from the kernel
        ignored = [int(next(ln for ln in Path(f"/proc/{q.pid}/status").read_text().splitlines()
                            if ln.startswith("SigIgn:")).split()[1], 16) for q in workers]
        assert len(workers) == 2 and all(mask >> (signal.SIGINT - 1) & 1 for mask in ignored), ignored
        os.killpg(p.pid, signal.SIGINT)            # as a terminal's Ctrl-C: the whole group
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1].startswith("interrupted"), err
    assert len(family) >= 2
    time.sleep(0.5)
    assert not [q for q in family if q.is_running() and q.status() != psutil.STATUS_ZOMBIE]

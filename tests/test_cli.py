"""The command line: error paths (one line, exit 2), interruption, and `reproduce` end to end."""
import subprocess
import sys

import pandas as pd
import pytest

from workbench import cli
from workbench import recording

# one worker runs this module, so its module-scoped runs are computed once (pytest-xdist)
pytestmark = pytest.mark.xdist_group("cli")


def _run_cli(*args):
    return subprocess.run([sys.executable, "-m", "workbench", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("args, names", [
    (["run", "--orbit", "III"], "--orbit"),
    (["run", "--mode", "inertial"], "--mode"),
    (["run", "--xi", "abc"], "--xi"),
    (["run", "--xi", "-0.1"], "xi_1_s"),
    (["run", "--duration", "0"], "duration_s"),
    (["run", "--duration", "100", "--step", "500"], "step_after_s"),
    (["run", "--point", "80", "0", "0"], "points_B_m"),
    (["run", "--signs", "1", "2"], "--signs"),
    (["run", "--Ap", "999"], "Ap"),
    (["bogus"], "command"),
])
def test_bad_argument_prints_one_line_and_exits_2(args, names, capsys):
    if names in IN_THIS_PROCESS:
        returncode, stderr = _main_here(args, capsys)
    else:
        p = _run_cli(*args)
        returncode, stderr = p.returncode, p.stderr
    assert returncode == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0], stderr
    assert "Traceback" not in stderr


# The model parameters' checks run after the models load (~1 s of a new interpreter's CPU): one of
# them (xi_1_s) goes through `python -m workbench` like the parser's errors, the others through the
# same cli.main in this process, whose status `python -m workbench` exits with.
IN_THIS_PROCESS = {"duration_s", "step_after_s", "points_B_m", "Ap"}


def _main_here(args, capsys):
    import os
    env = dict(os.environ)
    capsys.readouterr()
    try:
        try:
            code = cli.main(args)
        except SystemExit as exc:
            code = exc.code
        except BaseException:        # what would reach the interpreter: a traceback
            import traceback
            traceback.print_exc()
            code = 1
    finally:
        os.environ.clear()
        os.environ.update(env)       # cli.main sets OPENBLAS_NUM_THREADS and RUST_LOG for its process
    return code, capsys.readouterr().err


def test_help_is_clear():
    p = _run_cli("--help")
    assert p.returncode == 0 and "reproduce" in p.stdout and "run" in p.stdout
    p = _run_cli("run", "--help")
    assert p.returncode == 0 and "--xi" in p.stdout and "--point" in p.stdout
    text = " ".join(p.stdout.split())                # argparse wraps lines
    assert "(default: 10.0)" in text and "(default: 150.0)" in text   # defaults shown
    p = _run_cli("reproduce", "--help")
    assert "(default: recordings)" in p.stdout


def test_terminal_tables_have_plain_pipes():
    md = cli._markdown(pd.DataFrame({"max|b|, m/s²": [1e-5]}, index=pd.Index(["orbit I"], name="run")))
    assert "max\\|b\\|" in md                         # escaped in the Markdown file …
    assert "| run | max|b|, m/s² |" in cli._plain(md)   # … plain in the terminal


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert cli.main(["reproduce", "--out", str(out)]) == 0
    return out


def test_reproduce_writes_everything(reproduced):
    out = reproduced
    for name in ("solar_orientation.rrd", "orbital_orientation.rrd", "summary.md", "summary.csv", "claims.csv"):
        assert (out / name).stat().st_size > 0
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    for fig in ("1", "2", "3"):
        for letter in "abcd":                      # panels а, б, в, г
            assert f"fig{fig}{letter}.png" in pngs
    summary = pd.read_csv(out / "summary.csv", index_col=0)
    assert len(summary) == 4 and (summary["max|b|, m/s²"] <= 1e-5).all()
    claims = pd.read_csv(out / "claims.csv")
    assert len(claims) > 20 and set(claims.holds) <= {True, False}
    # each recording holds its two orbits side by side
    for name, prefixes in (("solar_orientation.rrd", ["/orbit_I/solar", "/orbit_II/solar"]),
                           # orbit I's orbital run is the paper's variant for it, Ox2 = −OX2 (issue 18.6)
                           ("orbital_orientation.rrd", ["/orbit_II/orbital", "/orbit_I/orbital/x1_plusX3_x2_minusX2"])):
        for prefix in prefixes:
            t, v = recording.read_scalars(out / name, f"{prefix}/series")
            assert len(t) > 20000 and (v[t > 5600e9, 10] <= 10.0).all()   # |b| in µm/s² after the first revolution
            assert (out / name).stat().st_size < 250 * 2 * len(t)   # ≤ 250 B per output sample


def test_interrupted_reproduce_keeps_earlier_results(reproduced, monkeypatch, capsys):
    before = {p: p.read_bytes() for p in reproduced.glob("*.rrd")}

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(recording, "log_run", interrupt)
    assert cli.main(["reproduce", "--out", str(reproduced), "--no-figures", "--no-sweep"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in reproduced.glob("*.rrd")} == before
    assert not list(reproduced.glob(".*.tmp"))


@pytest.mark.parametrize("orbit, mode", [("I", "solar"), ("II", "solar"), ("II", "orbital"), ("I", "orbital")])
def test_run_without_sign_options_is_the_paper_run_reproduce_makes(orbit, mode):
    """`run --orbit I --mode orbital` is reproduce's orbit I run (Ox2 = −OX2, the arrays' light side
    towards the Sun, φ = −64°), not the +OX2 variant; --signs and --ox2 still choose."""
    from workbench.study.simulate import ORBITS, ox2_facing_sun, preset
    ap = cli.build_parser()
    got = cli._run_params(ap.parse_args(["run", "--orbit", orbit, "--mode", mode]))
    assert got.orbital_signs == preset(orbit, mode).orbital_signs
    if (orbit, mode) == ("I", "orbital"):
        assert got.orbital_signs == (1, -1) == (1, ox2_facing_sun(ORBITS["I"]))
        assert cli._run_params(ap.parse_args(["run", "--orbit", "I", "--mode", "orbital", "--signs", "1", "1"])
                               ).orbital_signs == (1, 1)
        assert cli._run_params(ap.parse_args(["run", "--orbit", "I", "--mode", "orbital", "--ox2", "+1"])
                               ).orbital_signs == (1, 1)

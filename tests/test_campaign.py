"""Campaigns (workbench/study/campaign.py): the Dask path against the serial loop, resume, failures, keys,
the command line's errors, and a local cluster that listens on 127.0.0.1 only."""
import dataclasses
import os
import re
import signal
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from workbench import campaign_cli
from workbench import recording
from workbench import campaign as c
from workbench import merit, orbit_family
from workbench import Params

SHORT_S = 7000.0  # one revolution (5509 s) + a steady part of 1491 s


def reentry_params():
    """A ballistic coefficient 50 000× the satellite's (100 m²/kg): a valid start 370 km up that
    decays below the GOST atmosphere's 120 km floor after about 2750 s, so the run must fail."""
    s = orbit_family.family_state("2004-03-01T00:00:00Z")
    return Params(orbit=dataclasses.replace(s, name="re-entry"), mode="solar", duration_s=SHORT_S,
                  c0_m2_kg=100.0)


@pytest.fixture(scope="module")
def plist():
    eps = c.epoch_range("2004-03-01", "2004-03-02", "1d")
    return c.campaign_params(eps, modes=("solar", "orbital"), duration_s=SHORT_S) + [reentry_params()]


@pytest.fixture(scope="module")
def serial_table(plist):
    return c.run_campaign(plist, serial=True, progress=None)


def same(a, b):
    pd.testing.assert_frame_equal(a.drop(columns="wall_s").reset_index(drop=True),
                                  b.drop(columns="wall_s").reset_index(drop=True), check_exact=True)


def test_serial_table_is_tidy_and_records_the_failure(serial_table, plist):
    t = serial_table
    assert len(t) == 5 and t["key"].is_unique
    assert list(t["status"]) == ["ok"] * 4 + ["failed"]
    assert "Reentry" in t["error"].iloc[-1] or "120" in t["error"].iloc[-1]
    assert list(t["mode"][:4]) == ["solar", "orbital", "solar", "orbital"]
    assert list(t["epoch_utc"][:4]) == ["2004-03-01T00:00:00Z"] * 2 + ["2004-03-02T00:00:00Z"] * 2
    assert t.loc[:3, "pt0_b_max_m_s2"].between(1e-7, 1e-4).all()
    # the solar mode points Ox2, the arrays' normal, at the Sun (paper (11)); the orbital mode
    # holds Ox2 on the orbit normal, so cos = sin φ, about 0 near φ = 0 on 1–2 March
    assert (t.loc[(t["mode"] == "solar") & (t["status"] == "ok"), "array_cos_mean"] > 0.999).all()
    orb = t[(t["mode"] == "orbital") & (t["status"] == "ok")]
    np.testing.assert_allclose(orb["array_cos_mean"], np.clip(np.sin(np.radians(orb["phi0_deg"])), 0, None),
                               atol=0.01)
    assert np.isnan(t["pt0_b_max_m_s2"].iloc[-1])


# 35 s alone (quiet 2-core machine), a third of the default run's wall time: CI runs it.
@pytest.mark.slow
def test_dask_interrupted_and_resumed_with_a_killed_worker_gives_the_serial_table(plist, serial_table, tmp_path):
    from dask.distributed import Client, LocalCluster

    out = tmp_path / "camp"

    class Stop(Exception):
        pass

    seen = []

    def stop_after_two(row):
        seen.append(row["key"])
        if len(seen) == 2:
            raise Stop

    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address="127.0.0.1:0",
                      silence_logs=50) as cluster, Client(cluster, set_as_default=False) as client:
        with pytest.raises(Stop):
            c.run_campaign(plist, out=out, scheduler=cluster.scheduler_address, progress=None,
                           on_result=stop_after_two)
        stored = c.read_results(out)
        assert set(stored["key"]) == set(seen)  # both finished runs were written, nothing else

        killed = []
        resumed = []
        pids = client.run(os.getpid)  # worker address -> pid, asked while the workers are idle

        def kill_a_busy_worker(row):
            resumed.append(row["key"])
            if not killed:
                busy = [w for w, tasks in client.processing().items() if tasks and w in pids] or list(pids)
                pid = pids[busy[0]]
                os.kill(pid, signal.SIGKILL)  # a worker process this test started
                killed.append(pid)

        table = c.run_campaign(plist, out=out, scheduler=cluster.scheduler_address, progress=None,
                               on_result=kill_a_busy_worker)
    assert killed
    assert sorted(resumed) == sorted(set(table["key"]) - set(seen))  # finished runs not recomputed
    same(table, serial_table)
    same(c.read_results(out).set_index("key").loc[table["key"]].reset_index(), serial_table)
    assert not list((out / "runs").glob(".*"))  # no stray temporaries
    same(pd.read_parquet(out / "campaign.parquet"), serial_table)


def test_default_local_cluster_listens_on_loopback_only_and_resume_skips(plist, serial_table, tmp_path):
    import psutil

    out = tmp_path / "camp"
    lines, listening = [], []
    me = psutil.Process()

    def look(p, row):  # while the campaign's own cluster is up: every listening socket of ours
        lines.append(p.line())
        if not listening:
            procs = [me] + me.children(recursive=True)
            listening.extend(s.laddr.ip for pr in procs for s in pr.net_connections(kind="inet")
                             if s.status == psutil.CONN_LISTEN)

    t1 = c.run_campaign(plist[:2], out=out, n_workers=2, progress=look)
    # scheduler, its HTTP server, 2 nannies, 2 workers: all on the loopback interface
    assert len(listening) >= 5 and set(listening) == {"127.0.0.1"}, listening
    same(t1, serial_table.iloc[:2])
    assert lines[-1].startswith("[2/2] done 2 (failed 0), left 0")
    calls = []
    t2 = c.run_campaign(plist[:2], out=out, serial=True, progress=None, on_result=calls.append)
    assert calls == []  # everything was there: nothing recomputed
    same(t2, t1)


def test_failed_runs_are_not_retried_unless_asked(tmp_path):
    out = tmp_path / "camp"
    p = [reentry_params()]
    c.run_campaign(p, out=out, serial=True, progress=None)
    calls = []
    c.run_campaign(p, out=out, serial=True, progress=None, on_result=calls.append)
    assert calls == []
    c.run_campaign(p, out=out, serial=True, progress=None, on_result=calls.append, retry_failed=True)
    assert len(calls) == 1 and calls[0]["status"] == "failed"


def test_params_key_is_stable_across_processes():
    p = Params(orbit=orbit_family.family_state("2004-05-01"), mode="orbital", xi_1_s=0.01, duration_s=SHORT_S)
    k = c.params_key(p)
    assert c.params_key(dataclasses.replace(p)) == k
    assert c.params_key(p.replace(xi_1_s=0.0100000001)) != k
    assert c.params_key(p.replace(mode="solar")) != k
    code = ("from workbench import campaign as c, orbit_family as f\nfrom workbench import Params\n"
            "print(c.params_key(Params(orbit=f.family_state('2004-05-01'), mode='orbital', xi_1_s=0.01,"
            f" duration_s={SHORT_S!r})))")
    env = dict(os.environ, PYTHONHASHSEED="12345")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert res.stdout.strip() == k


def test_epoch_range_and_product():
    e = c.epoch_range("2004-01-01", "2004-12-31", "1d")
    assert len(e) == 366 and e[0] == "2004-01-01T00:00:00Z" and e[-1] == "2004-12-31T00:00:00Z"
    assert c.epoch_range("2004-01-01", "2004-01-01T12:00", "6h")[-1] == "2004-01-01T12:00:00Z"
    assert c.parse_every("90min") == 5400.0
    pl = c.campaign_params(e[:3], modes=("solar", "orbital"), xis=(None, 0.01))
    assert len(pl) == 12 and len({c.params_key(p) for p in pl}) == 12


def test_height_axis_and_family_in_the_product():
    from workbench.dynamics.orbit import two_body_elements
    pl = c.campaign_params(["2004-07-01"], modes=("orbital",), heights_km=(350.0, 365.0, 380.0))
    assert [c._describe(p)["height_km"] for p in pl] == [350.0, 365.0, 380.0]
    # the osculating a at the node moves with the mean height, 15 km a step (to the node's J2 term)
    a = [two_body_elements(p.initial_state.r_G_m, p.initial_state.v_G_m_s)[0] for p in pl]
    np.testing.assert_allclose(np.diff(a), 15e3, rtol=3e-3)
    station, fixed = (c.campaign_params(["2004-12-31T00:28:01Z"], modes=("solar",), family=fam)[0]
                      for fam in ("station", "fixed"))
    assert c._describe(station)["height_km"] == pytest.approx(352.68, abs=0.01)   # the 31 Dec set
    assert c._describe(fixed)["height_km"] == pytest.approx(366.97, abs=0.01)     # orbit I's


@pytest.mark.parametrize("argv, text", [
    (["--from", "2004-02-01", "--to", "2004-01-01"], "--to=2004-01-01 00:00:00 is before --from"),
    (["--from", "2004-01-01", "--to", "2004-02-01", "--every", "0d"], "--every='0d' must be > 0"),
    (["--from", "2004-01-01", "--to", "2004-02-01", "--every", "1y"], "--every='1y' must be a number"),
    (["--from", "2004-13-01", "--to", "2004-02-01"], "'2004-13-01' is not a date"),
    (["--from", "2004-01-01", "--to", "2004-02-01", "--xi", "-1"], "--xi=-1.0 must satisfy"),
    (["--from", "2004-01-01", "--to", "2004-02-01", "--mode", "inertial"], "invalid choice: 'inertial'"),
    (["--from", "2004-01-01", "--to", "2030-01-01", "--every", "1s"], "epochs (> 200000)"),
    (["--from", "2004-01-01", "--to", "2004-01-02", "--workers", "0"], "--workers=0 must be >= 1"),
    (["--to", "2004-01-01"], "the following arguments are required: --from"),
    (["--from", "2004-01-01", "--to", "2004-01-02", "--scheduler", "my cluster"], "--scheduler='my cluster' must be"),
    (["--from", "2004-01-01", "--to", "2004-01-02", "--height-km", "350", "90"], "--height-km=90 must be within 200..1000 km"),
    (["--from", "2004-01-01", "--to", "2004-01-02", "--family", "real"], "invalid choice: 'real'"),
    (["--from", "2004-01-01", "--to", "2004-01-02", "--u", "400"], "--u=400 must be within -360..360 deg"),
])
def test_cli_errors_are_one_line_exit_2(argv, text, capsys, tmp_path):
    assert campaign_cli.campaign_main(argv + ["--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and text in err, err
    assert not (tmp_path / "x").exists()  # nothing was done


def test_cli_serial_campaign_writes_the_table(tmp_path, capsys):
    out = tmp_path / "camp"
    rc = campaign_cli.campaign_main(["--from", "2004-03-01", "--to", "2004-03-01", "--mode", "orbital",
                          "--duration", str(SHORT_S), "--serial", "--out", str(out)])
    assert rc == 0
    t = pd.read_parquet(out / "campaign.parquet")
    assert len(t) == 1 and t["status"].iloc[0] == "ok" and t["mode"].iloc[0] == "orbital"
    err = capsys.readouterr().err
    assert "[1/1] done 1 (failed 0), left 0" in err
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert pngs == ["campaign_map_orbital_2004-03-01.png", "campaign_merit.png"]
    assert all((out / "figures" / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in pngs)
    # one run opened in full again from the store: its own parameters, the same figures of merit
    run = c.open_run(out, "2004-03-01", "orbital")
    recording.write_recording(tmp_path / "one.rrd", [run], recording_id="one")
    assert c.params_key(run.params) == t["key"].iloc[0]
    assert merit.run_merit(run)["pt0_b_max_m_s2"] == t["pt0_b_max_m_s2"].iloc[0]
    assert (tmp_path / "one.rrd").stat().st_size > 0
    with pytest.raises(ValueError, match="epoch='2004-03-05'"):
        c.open_run(out, "2004-03-05", "orbital")
    # the recording: the table's figures of merit on the epoch timeline, in µg where they are b
    t_ns, v = recording.read_scalars(out / "campaign.rrd", "campaign/b_max_at_P_ug/orbital", timeline="epoch")
    assert t_ns.tolist() == [np.datetime64(t["epoch_utc"].iloc[0].rstrip("Z"), "ns").astype(np.int64)]
    assert v[0, 0] == t["pt0_b_max_m_s2"].iloc[0] / 9.80665e-6


def test_a_run_lost_with_its_worker_is_reported_not_stored_and_resumed(tmp_path):
    import threading

    import dask
    from dask.distributed import Client, LocalCluster

    out = tmp_path / "camp"
    # ten days: about half a second of work, so the 10 ms poll below catches it running (30 000 s,
    # 20 ms since the stiff integrator got faster, could finish first)
    p = [Params(orbit="II", mode="solar", duration_s=10 * 86400.0)]
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address="127.0.0.1:0",
                         silence_logs=50) as cluster, Client(cluster, set_as_default=False) as client:
        pid = list(client.run(os.getpid).values())[0]
        killed = threading.Event()

        def kill_when_running():
            for _ in range(3000):
                if any(client.processing().values()):
                    os.kill(pid, signal.SIGKILL)  # the worker process this test started
                    killed.set()
                    return
                threading.Event().wait(0.01)

        th = threading.Thread(target=kill_when_running)
        th.start()
        table = c.run_campaign(p, out=out, scheduler=cluster.scheduler_address, progress=None)
        th.join()
    assert killed.is_set()
    assert list(table["status"]) == ["lost"] and "KilledWorker" in table["error"].iloc[0]
    assert c.read_results(out).empty  # a lost run is not a finished one
    again = c.run_campaign(p, out=out, serial=True, progress=None)
    assert list(again["status"]) == ["ok"]


def test_the_campaign_subcommand_is_wired_into_the_cli(capsys):
    from workbench import cli
    assert cli.main(["campaign", "--from", "2004-05-01", "--to", "2004-01-01", "--mode", "solar"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--to" in err[0] and "before" in err[0]


def test_steps_that_alias_the_beta_cycle_are_named():
    # φ's cycle: 360°/(|dΩ/dt| + 360°/year) = 59.3 days (docs/model.md §13.1)
    assert c.beta_cycle_days() == pytest.approx(59.3, abs=0.1)
    w = c.beta_aliasing_warning(30 * 86400.0, 13)
    assert w.count("\n") == 0 and "--every 30d" in w and "--every 9d or finer" in w
    assert c.beta_aliasing_warning(12 * 86400.0, 31) is not None
    assert c.beta_aliasing_warning(9 * 86400.0, 41) is None
    assert c.beta_aliasing_warning(86400.0, 366) is None
    assert c.beta_aliasing_warning(30 * 86400.0, 1) is None        # one epoch: nothing to alias
    # what the warning is about, from the family itself: 30-day steps through 2004 see
    # −26.5…+22.9° (the fixed family; the reference's numbers), the step it names nearly all of ±74°
    import datetime as dt
    from workbench import orbit_family

    def seen(step, family):
        ph = [orbit_family.phi_deg(dt.datetime(2004, 1, 1) + dt.timedelta(days=step * k), family)
              for k in range(int(365 / step) + 1)]
        return min(ph), max(ph)
    lo, hi = seen(30, "fixed")
    assert lo == pytest.approx(-26.5, abs=0.1) and hi == pytest.approx(22.9, abs=0.1)
    full = [orbit_family.phi_deg(dt.datetime(2004, 1, 1) + dt.timedelta(hours=6 * k)) for k in range(4 * 366)]
    lo, hi = seen(9, "station")
    assert lo < min(full) + 5 and hi > max(full) - 5


def test_cli_warns_in_one_line_of_an_aliasing_step(tmp_path, capsys, monkeypatch):
    from workbench.study import campaign as study_campaign
    monkeypatch.setattr(study_campaign, "run_campaign", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    rc = campaign_cli.campaign_main(["--from", "2004-01-01", "--to", "2004-03-01", "--every", "30d", "--serial",
                                     "--out", str(tmp_path / "x")])
    assert rc == 130
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "aliasing" in ln]
    assert len(lines) == 1 and "--every 9d or finer" in lines[0]

@pytest.mark.slow
def test_a_cluster_of_separate_processes_gives_the_serial_table(plist, serial_table, tmp_path):
    """`dask scheduler` and two `dask worker` processes, started as a user would on several
    machines (here all on 127.0.0.1), run the campaign to the serial loop's table."""
    import socket
    import time
    from pathlib import Path

    from dask.distributed import Client

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    tree = str(Path(c.__file__).resolve().parents[2])          # the workers import this workbench
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([tree, os.environ.get("PYTHONPATH", "")]))
    run = [sys.executable, "-m"]      # `dask scheduler`, `dask worker` of this interpreter
    procs = [subprocess.Popen(run + ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                                     "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        t = time.monotonic()
        while True:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert time.monotonic() - t < 60, "the scheduler did not start listening in 60 s"
            time.sleep(0.1)
        for _ in range(2):
            procs.append(subprocess.Popen(run + ["distributed.cli.dask_worker", address, "--nthreads", "1",
                                                 "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard"],
                                          env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, set_as_default=False, timeout=30) as client:
            client.wait_for_workers(2, timeout=120)
            workers = client.run(os.getpid)
        assert len(workers) == 2 and not set(workers.values()) & {os.getpid()}
        out = tmp_path / "camp"
        table = c.run_campaign(plist, out=out, scheduler=address, progress=None)
    finally:
        for p in reversed(procs):                                  # the processes this test started
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    same(table, serial_table)
    same(pd.read_parquet(out / "campaign.parquet"), serial_table)


def test_campaign_help_loads_no_model():
    """`campaign --help` answers at once: the parser's defaults are the study's, and building it
    imports neither numba nor the models nor Dask."""
    import subprocess
    import sys
    from workbench import campaign_cli
    from workbench.study import merit as m
    from workbench.study.simulate import MODES
    from workbench.study import orbit_family
    assert campaign_cli.MODES == MODES and campaign_cli.DEFAULT_H_CAPACITY_NMS == m.DEFAULT_H_CAPACITY_NMS
    assert campaign_cli.FAMILIES == orbit_family.FAMILIES
    code = ("import sys; from workbench import campaign_cli; campaign_cli.build_parser().format_help(); "
            "heavy = [m for m in ('numba', 'dask', 'workbench.study.simulate', 'scipy') if m in sys.modules]; "
            "assert not heavy, heavy")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_orbits_help_has_a_description(capsys):
    from workbench import cli
    with pytest.raises(SystemExit):
        cli.main(["orbits", "--help"])
    out = capsys.readouterr().out
    assert "nodal period" in out and "density" in out


def test_campaign_names_runs_near_a_gost_column_boundary():
    # orbit II's epoch day, observed indices: F81 111.87, 0.63 sfu below the 112.5 boundary
    import pandas as pd
    t = pd.DataFrame([{"status": "ok", "epoch_utc": "2004-02-29T02:28:12Z", "gost_near_boundary": 1.0},
                      {"status": "ok", "epoch_utc": "2004-06-01T00:00:00Z", "gost_near_boundary": 0.0}])
    line = campaign_cli.boundary_line(t)
    assert line.count("\n") == 0 and "1 of 2 runs (2004-02-29)" in line
    assert campaign_cli.boundary_line(t.assign(gost_near_boundary=0.0)) is None
    row = c.run_one(c.campaign_params(["2004-02-29T02:28:12Z"], modes=("solar",), space_weather="observed",
                                      duration_s=SHORT_S)[0])
    assert row["status"] == "ok" and row["gost_near_boundary"] == 1.0
    assert row["gost_f81_boundary_sfu"] == 112.5 and -0.64 < row["gost_f81_margin_sfu"] < -0.55


# --- the momentum axis (issue 19): days to capacity with and without management ------------------

WHEEL_DAYS = 3.0   # three days: the TEA's feedback (τ = 1 day) has settled in the second half


@pytest.fixture(scope="module")
def momentum_table():
    pl = c.campaign_params(["2004-03-01", "2004-08-20"], modes=("orbital",), momenta=("none", "limit"),
                           duration_s=WHEEL_DAYS * 86400.0)
    return c.run_campaign(pl, serial=True, progress=None)


def test_momentum_axis_expands_and_keeps_the_unmanaged_keys():
    eps = ["2004-03-01", "2004-03-02"]
    pl = c.campaign_params(eps, modes=("solar", "orbital"), momenta=("none", "limit"), xis=(None, 0.01),
                           duration_s=SHORT_S)
    assert len(pl) == 2 * 2 * 2 * 2 and len({c.params_key(p) for p in pl}) == 16
    assert [p.momentum for p in pl[:4]] == ["none", "none", "limit", "limit"]   # momentum, then ξ
    assert {(p.initial_state.epoch_utc[:10], p.mode, p.momentum) for p in pl} == {
        (e, m, mm) for e in eps for m in ("solar", "orbital") for mm in ("none", "limit")}
    # the unmanaged runs are the campaign without the axis: the same keys, so a store made before
    # the axis is resumed, not recomputed
    before = c.campaign_params(eps, modes=("solar", "orbital"), xis=(None, 0.01), duration_s=SHORT_S)
    assert [c.params_key(p) for p in pl if p.momentum == "none"] == [c.params_key(p) for p in before]
    assert c.campaign_params(eps[:1], modes=("solar",), momentum="limit")[0].momentum == "limit"
    assert len(c.campaign_params(eps[:1], modes=("solar",), momenta=("limit", "limit"))) == 1


def test_momentum_axis_bad_values_refused_before_any_work(monkeypatch, tmp_path, capsys):
    def no_work(*a, **k):
        raise AssertionError("an orbit was built before the momentum values were checked")
    monkeypatch.setattr(orbit_family, "family_state", no_work)
    for bad, text in ((("none", "manage"), "momentum='manage' is not one of"), ((), "momenta=() is empty")):
        with pytest.raises(ValueError, match=re.escape(text)):
            c.campaign_params(["2004-03-01"], momenta=bad)
    with pytest.raises(ValueError, match="not also momentum="):
        c.campaign_params(["2004-03-01"], momenta=("none",), momentum="limit")
    with pytest.raises(ValueError, match="days=0 must be"):
        c.days_to_capacity_year(days=0)
    from workbench.study.simulate import MOMENTUM_MODES
    assert campaign_cli.MOMENTUM_MODES == MOMENTUM_MODES
    rc = campaign_cli.campaign_main(["--from", "2004-01-01", "--to", "2004-01-02", "--momentum", "none", "manage",
                                     "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "--momentum" in err and "'manage'" in err, err
    assert not (tmp_path / "x").exists()


def test_managed_orbital_runs_take_longer_to_fill_the_wheels(momentum_table):
    """The torque-equilibrium attitude (docs/model.md §14.4) cancels the orbit-mean torque about
    Ox2 that fills the unmanaged wheels at ~160 N·m·s/day: at the same epoch the managed run's
    wheels hold a fraction of the momentum and take many times longer to reach the capacity."""
    t = momentum_table
    assert (t["status"] == "ok").all() and len(t) == 4
    for epoch, g in t.groupby("epoch_utc"):
        none, limit = (g[g["momentum"] == m].iloc[0] for m in ("none", "limit"))
        # unmanaged: a 3-day run does not get there, the secular model of §14.2 says 5–8 days
        assert none["H_max_Nms"] < 1000 and 5.0 < none["H_days_to_capacity"] < 8.0
        assert limit["H_days_to_capacity"] > 10 * none["H_days_to_capacity"], (epoch, limit, none)
        assert limit["H_max_Nms"] < none["H_max_Nms"] / 3
        assert limit["H_rate_Nms_per_day"] < none["H_rate_Nms_per_day"] / 3
        # no unloading in three days either way; the count per 30 days needs a 30-day run
        assert none["H_unloadings"] == limit["H_unloadings"] == 0
        assert np.isnan(none["H_unloadings_per_30d"]) and np.isnan(limit["H_unloadings_per_30d"])


def test_unloadings_per_30_days_of_a_steady_ramp(monkeypatch):
    """H = s t along a fixed axis, capacity C: an unloading at every C/s; in 30 days floor(30 s / C)."""
    import types
    from workbench.study import merit as study_merit
    s_day, cap = 170.0, 1000.0
    t = np.arange(0.0, 31 * 86400.0 + 1, 600.0)
    H = np.column_stack([s_day * t / 86400.0, np.zeros_like(t), np.zeros_like(t)])
    monkeypatch.setattr(study_merit, "_H_inertial", lambda run: H[:len(run.t_s)])
    run = types.SimpleNamespace(t_s=t, df=pd.DataFrame({"H_norm_Nms": np.linalg.norm(H, axis=1)}))
    u = merit.unloading_stats(run, cap)
    assert u["H_unloadings_per_30d"] == np.floor(30 * s_day / cap) == 5
    assert u["H_unloadings"] == np.floor(31 * s_day / cap)
    short = types.SimpleNamespace(t_s=t[t <= 10 * 86400.0], df=run.df.iloc[:int((t <= 10 * 86400.0).sum())])
    u = merit.unloading_stats(short, cap)
    assert u["H_unloadings"] == 1 and np.isnan(u["H_unloadings_per_30d"])   # 10 days do not tell


def test_momentum_axis_in_the_summary_recording_and_png(momentum_table, tmp_path):
    t = momentum_table
    s = campaign_cli.summary_table(t)
    assert list(s["momentum"]) == ["none", "limit"] and list(s.index) == ["orbital", "orbital"]
    text = campaign_cli.summary_text(t)
    assert "| orbital | none |" in text and "| orbital | limit |" in text
    # the recording: one series per momentum value, days to capacity drawn at most at 60
    rrd = recording.write_campaign_recording(tmp_path / "c.rrd", t)
    assert set(recording.campaign_modes(t)) == {"orbital, momentum none", "orbital, momentum limit"}
    got = {}
    for mm in ("none", "limit"):
        _, v = recording.read_scalars(rrd, f"campaign/H_days_to_capacity/orbital__momentum_{mm}", timeline="epoch")
        got[mm] = v[:, 0]
    rows = {mm: t[t["momentum"] == mm].sort_values("epoch_utc") for mm in ("none", "limit")}
    np.testing.assert_array_equal(got["none"], rows["none"]["H_days_to_capacity"])
    assert (got["limit"] == 60.0).all() and (rows["limit"]["H_days_to_capacity"] > 60).all()
    # the PNG: a line per momentum value, the managed one dashed
    from workbench.output import campaign_figures
    fig = campaign_figures.merit_vs_date(t)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert lines["orbital, momentum none"].get_linestyle() == "-"
    assert lines["orbital, momentum limit"].get_linestyle() == "--"
    assert lines["orbital, momentum none"].get_color() != lines["orbital, momentum limit"].get_color()

"""One compiled version per kernel and model (issue 22.1): the numba cache the CLI and the test
suite share stays valid, and what warmup.py compiles ahead is what the runs call.

Each property could fail: a caller passing a writable array where another passes a read-only
one, or a record built another way, makes numba compile a second specialisation (and, on a
first run, compile it twice); a helper that compiled other argument types than the runs pass
would leave the runs to compile the kernel again.
"""
import re

import numpy as np
import pytest
from numba import types as nt

from workbench.dynamics import attitude, attitude_stiff, integrator, orbit
from workbench.study.simulate import preset, simulate


@pytest.fixture(scope="module")
def both_modes():
    """A tiny run of each mode (Rodas5P for the solar one, DOP853 for the orbital one)."""
    return [simulate(preset(o, m, duration_s=600.0, step_first_rev_s=10.0))
            for o, m in (("I", "solar"), ("II", "orbital"))]


def _models(dispatcher):
    """The record type (the model) of each compiled signature's parameters argument."""
    out = []
    for sig in dispatcher.signatures:
        recs = [a for a in sig if isinstance(a, nt.Record)]
        out.append(recs[0] if recs else None)
    return out


def test_shared_callees_at_most_one_version(both_modes):
    # called from the right-hand side (integration), assemble_nb (the output rows) and
    # attitude_terms_nb: one version each (none in this process when the callers came from the
    # cache; the cold case: test_cold_cache_compiles_each_kernel_once)
    for k in (attitude.time_terms_nb, attitude.state_terms_nb, attitude.terms_at_nb,
              attitude.assemble_nb, attitude.attitude_rhs_nb, orbit.orbit_rhs_nb):
        assert len(k.signatures) <= 1, (k.py_func.__name__, k.signatures)


def test_step_loops_one_version_per_model(both_modes):
    # DOP853's loop: one version for the orbit, one for the attitude (other tests may add the
    # linear test problem of Rodas5P, never a second version of one model)
    for k in (integrator.dop853_core_nb, attitude_stiff.rosenbrock_nb):
        models = _models(k)
        assert len(models) == len(set(models)), (k.py_func.__name__, k.signatures)


def test_helper_compiles_what_the_solar_run_calls(both_modes):
    # warmup's helper process compiles rosenbrock_nb for example_signature(); the solar run must
    # have called exactly that version (else a first run compiles the loop a second time)
    want = attitude_stiff.example_signature()
    attitude_models = [s for s, m in zip(attitude_stiff.rosenbrock_nb.signatures, _models(attitude_stiff.rosenbrock_nb))
                       if m == attitude.ATTITUDE_PARAMS_T]
    assert attitude_models == [want]
    core = integrator.dop853_core_nb
    assert [s for s, m in zip(core.signatures, _models(core)) if m == attitude.ATTITUDE_PARAMS_T] == \
        [integrator.example_signature(*attitude.example_inputs())]


def test_solve_takes_any_array_flavour(both_modes):
    # a read-only y0 and a strided t_out are converted, not compiled for again
    from workbench.study.simulate import attitude_problem
    prob = attitude_problem(preset("I", "solar", duration_s=300.0, step_first_rev_s=10.0))
    before = list(attitude_stiff.rosenbrock_nb.signatures)
    y0 = np.array(prob["y0"])
    y0.setflags(write=False)
    t_out = np.arange(0.0, 400.0, 10.0)[::2]
    status, _, y, n_out, _, _ = attitude_stiff.solve(y0, t_out, prob["p"], prob["arrays"], t_end=200.0)
    assert status == attitude_stiff.STATUS_OK and n_out == t_out[t_out <= 200.0].size
    assert np.all(np.isfinite(y[:n_out]))
    assert list(attitude_stiff.rosenbrock_nb.signatures) == before


COLD = r"""
import json, sys
import numba.core.event as ev
from workbench import warmup
with ev.install_recorder("numba:compile") as rec:
    if sys.argv[1:] == ["helper"]:
        warmup.compile_helper_kernels()
    elif sys.argv[1] == "reproduce":   # the job itself (a first reproduce) into folder argv[2]
        from workbench import cli
        assert cli.main(["reproduce", "--out", sys.argv[2], "--no-figures", "--no-sweep"]) == 0
    else:
        if sys.argv[1:] == ["failed-helper"]:   # a helper that dies at once
            warmup.HELPER_CODE = "import sys; sys.exit(3)"
        warmup.announce(say=lambda *a, **k: None)
        warmup.finish(say=lambda *a, **k: None)
after = []
if sys.argv[1:] in (["after"], ["failed-helper"]):   # the paper's runs once warmup is done: all loaded, none compiled
    from workbench.study.simulate import preset, simulate
    with ev.install_recorder("numba:compile") as rec_after:
        for orbit, mode in (("I", "solar"), ("II", "orbital")):
            simulate(preset(orbit, mode, duration_s=3600.0))
    after = [e.data["dispatcher"].py_func.__qualname__ for _, e in rec_after.buffer if e.is_start]
seen = {}
for _, e in rec.buffer:
    if e.is_start:
        d = e.data["dispatcher"]
        seen.setdefault(f"{d.py_func.__module__}.{d.py_func.__qualname__}", []).append(str(e.data["args"]))
print(json.dumps([seen, after]))
"""

# numba's text of a shape-mismatch error (an array assigned to a slice or row) and the string
# functions it needs: seconds of the first run's compilation for a message no run prints
ERROR_TEXT = ("raise_with_shape_context", "numba.cpython.unicode.")


def _cold_compilations(tmp_path, *args):
    import json
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", COLD, *args], env=env, capture_output=True, text=True,
                         check=True)
    # (compiled by warmup, by the runs after it) and what the job printed
    return (*json.loads(out.stdout.strip().splitlines()[-1]), out.stdout)


@pytest.mark.slow
def test_cold_cache_compiles_each_kernel_once(tmp_path):
    """A first run (empty cache, warmup.py with its helper process) compiles every kernel of the
    package once, or once per model for the step loops that take either (their parameter record
    differs); the helper's kernels (Rodas5P's loop and its Jacobian, the orbit's right-hand side
    and DOP853's orbit loop) are not compiled here at all: the job waits for them."""
    everything, after, _ = _cold_compilations(tmp_path, "after")
    assert after == []    # warmup left nothing for the runs to compile (nor the helper's loop)
    assert not [n for n in everything if any(k in n for k in ERROR_TEXT)]
    seen = {n: s for n, s in everything.items() if n.startswith("workbench")}
    for name in ("attitude_stiff.rosenbrock_nb", "attitude_stiff.attitude_jacobian_from_terms_nb",
                 "orbit.orbit_rhs_nb"):
        assert f"workbench.dynamics.{name}" not in seen   # loaded from the helper's cache
    assert "workbench.dynamics.attitude.assemble_nb" in seen
    assert len(seen["workbench.dynamics.integrator.dop853_core_nb"]) == 1    # the attitude's; the orbit's from the helper
    for name, sigs in seen.items():
        assert len(sigs) == len(set(sigs)), name
        # the model: the first record's first field (orbit, attitude, Rodas5P's linear test problem)
        models = [s.split("Record(")[1][:30] if "Record(" in s else None for s in sigs]
        assert len(models) == len(set(models)), (name, sigs)


@pytest.mark.slow
def test_cold_reproduce_runs_the_solar_runs_after_the_helper(tmp_path):
    """A first ``reproduce`` (empty cache) starts its orbital runs while the helper process still
    compiles Rodas5P's loop (warmup.finish_here, then finish): the solar runs wait for its last
    line, so this process compiles neither that loop nor the helper's other kernels, compiles
    each kernel once, and the announced compilation ends before the first progress line."""
    seen, _, text = _cold_compilations(tmp_path / "cache", "reproduce", str(tmp_path / "out"))
    for name in ("attitude_stiff.rosenbrock_nb", "attitude_stiff.attitude_jacobian_from_terms_nb",
                 "orbit.orbit_rhs_nb"):
        assert f"workbench.dynamics.{name}" not in seen   # the helper's, loaded from its cache
    for name, sigs in seen.items():
        if name.startswith("workbench"):
            assert len(sigs) == len(set(sigs)), name
    said = text.index("compiling the numerical kernels once")
    first_step = text.index("[1/")
    assert said < first_step
    assert re.search(r" \d+ s\n", text[said:first_step]), text[said:first_step]   # its time, then the steps
    assert (tmp_path / "out" / "summary.md").exists()


@pytest.mark.slow
def test_helper_kernel_compiles_no_error_text(tmp_path):
    """What the first run's helper process compiles (Rodas5P's loop with the attitude model and
    its Jacobian) includes no string formatting: each array row or slice is copied element by
    element, so numba has no shape-mismatch message to compile."""
    everything, _, _ = _cold_compilations(tmp_path, "helper")
    assert "workbench.dynamics.attitude_stiff.rosenbrock_nb" in everything
    assert not [n for n in everything if any(k in n for k in ERROR_TEXT)]


def test_declared_kernel_first_called_from_two_threads():
    """Two threads calling a kernel with a declared signature for the first time at once (as
    reproduce's two runs do) both get its one version; neither sees "compilation disabled"."""
    import threading
    from workbench.numerics.kernel_types import F8, RO1, kernel

    @kernel(F8(RO1))
    def total(x):
        s = 0.0
        for v in x:
            s += v
        return s

    results, errors = [], []
    go = threading.Barrier(2)

    def call():
        go.wait()
        try:
            results.append(total(np.arange(4.0)))
        except Exception as exc:   # noqa: BLE001 — the property: no error at all
            errors.append(exc)

    threads = [threading.Thread(target=call) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and results == [6.0, 6.0]
    assert len(total.signatures) == 1


@pytest.mark.parametrize("child", ["helper", "figures"])
def test_child_processes_import_this_tree_from_another_checkouts_folder(child, tmp_path, monkeypatch):
    """The compile helper and the figure processes run this tree's workbench even when the job
    is started from the folder of another checkout (a ``workbench`` package in the working
    directory): without ``-P`` the helper compiled the other tree's kernels into the other
    tree's cache, and the first run took 35-40 s instead of 17 s."""
    import subprocess
    from pathlib import Path

    import workbench
    from workbench import warmup
    from workbench.output import figure_worker

    decoy = tmp_path / "workbench"
    decoy.mkdir()
    (decoy / "__init__.py").write_text("raise ImportError('the decoy checkout')\n")
    monkeypatch.chdir(tmp_path)
    if child == "helper":
        argv, env = warmup.helper_command()
    else:
        argv, env = figure_worker.worker_command([])
    i = argv.index("-c") if "-c" in argv else argv.index("-m")
    probe = [*argv[:i], "-c", "import workbench; print(workbench.__file__)"]
    out = subprocess.run(probe, env=env, capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-500:]
    assert Path(out.stdout.strip()) == Path(workbench.__file__)


@pytest.mark.slow
def test_a_failed_helper_leaves_nothing_to_compile(tmp_path):
    """If the helper process dies, warmup.finish compiles its share here (a solar tiny run after
    the orbital one): the runs after it still compile nothing, and the helper's loop was compiled
    in this process."""
    everything, after, _ = _cold_compilations(tmp_path, "failed-helper")
    assert after == []
    assert "workbench.dynamics.attitude_stiff.rosenbrock_nb" in everything


def test_kernels_compile_at_o2_unless_the_user_chose(tmp_path):
    """workbench sets numba's LLVM level to 2 and turns its loop vectoriser off (the package's
    __init__), in this process and the helper and figure processes it starts, but keeps what
    the user set."""
    import os
    import subprocess
    import sys
    probe = ("import numba, workbench; from numba.core import config; config.reload_config(); "
             "print(int(config.OPT), int(config.LOOP_VECTORIZE))")
    for env_set, want in (({}, "2 0"), ({"NUMBA_OPT": "3", "NUMBA_LOOP_VECTORIZE": "1"}, "3 1")):
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_OPT", "NUMBA_LOOP_VECTORIZE")}
        out = subprocess.run([sys.executable, "-c", probe], env={**env, **env_set}, capture_output=True,
                             text=True, cwd=tmp_path, check=True)
        assert out.stdout.strip() == want, (env_set, out.stdout)


DIGEST = r"""
import hashlib, json
import numpy as np
from numba.core import config
from workbench.study.simulate import preset, simulate
config.reload_config()
out = {"opt": int(config.OPT)}
for o, m in (("I", "solar"), ("II", "orbital")):
    run = simulate(preset(o, m, duration_s=3600.0, step_first_rev_s=10.0))
    h = hashlib.sha256(run.dense.rows.tobytes())
    for c in run.df.columns:   # column by column: the frame as one array is of objects (utc)
        h.update(np.ascontiguousarray(run.df[c].to_numpy()).tobytes())
    h.update(run.b_at([[1.0, 0.5, 0.5]]).tobytes())
    out[f"{o} {m}"] = h.hexdigest()
print(json.dumps(out))
"""


@pytest.mark.slow
def test_optimisation_level_changes_no_bit_of_a_run(tmp_path):
    """The same runs compiled from an empty cache at numba's default -O3 and at the package's
    -O2 (two processes at once): every output column, dense row and b bit-identical.  Could
    fail: fast-math, or a level that reassociates a sum, changes the last bits."""
    import json
    import os
    import subprocess
    import sys
    procs = {}
    for level in ("3", "2"):
        (tmp_path / level).mkdir()
        env = dict(os.environ, NUMBA_OPT=level, NUMBA_CACHE_DIR=str(tmp_path / level))
        procs[level] = subprocess.Popen([sys.executable, "-c", DIGEST], env=env, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True)
    res = {}
    for level, p in procs.items():
        out, err = p.communicate()
        assert p.returncode == 0, err[-2000:]
        res[level] = json.loads(out.strip().splitlines()[-1])
    assert res["3"].pop("opt") == 3 and res["2"].pop("opt") == 2
    assert res["3"] == res["2"]


def test_cache_of_a_rewritten_unchanged_source_counts_as_warm(tmp_path):
    """warmup's cache check agrees with numba's: numba stamps its cache with the source's
    SHA-256, so a source a checkout rewrote unchanged (a newer time) keeps its compiled code, and
    only a changed source needs compiling.  (The check compared times: after such a checkout the
    job announced a compilation that did not happen and the helper waited 30 s.)"""
    import os
    import subprocess
    import sys
    from workbench import warmup
    layer = tmp_path / "layer"
    layer.mkdir()
    source = layer / "model.py"
    source.write_text("import numba\n\n@numba.njit(cache=True)\ndef f_nb(x):\n    return x + 1.0\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}   # the in-tree cache
    call = [sys.executable, "-c", "import sys; sys.path.insert(0, sys.argv[1]); import model; "
            "model.f_nb(1.0); print(sum(model.f_nb.stats.cache_hits.values()))", str(layer)]

    def hits():
        return int(subprocess.run(call, env=env, capture_output=True, text=True, check=True).stdout)

    assert not warmup._cached("layer/model", "f_nb", tmp_path)
    assert hits() == 0                                    # compiled and saved
    assert warmup._cached("layer/model", "f_nb", tmp_path)
    later = os.path.getmtime(source) + 3600.0
    os.utime(source, (later, later))                      # rewritten, unchanged
    assert warmup._cached("layer/model", "f_nb", tmp_path)
    assert hits() == 1                                    # numba loads it: nothing to compile
    source.write_text(source.read_text() + "# changed\n")
    assert not warmup._cached("layer/model", "f_nb", tmp_path)
    assert hits() == 0                                    # numba compiles it again

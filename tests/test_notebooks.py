"""Every notebook runs top to bottom, and each figure's claims hold on the arrays behind it.

Notebooks run with WORKBENCH_QUICK=1 (shorter sweeps/grids where a full run would be slow)
unless CI=true or --runslow, when they run in full.  The viewer is off in the quick runs
(WORKBENCH_VIEWER=off): the inline viewer embeds ~70 MB of assets per notebook.  After the
notebook, one extra cell prints the quantities a test asserts on, computed from the notebook's
own variables.

The full runs go through a Jupyter kernel of their own (nbclient), as a reader's do.  The quick ones
run in an IPython kernel inside the test process (ipykernel.inprocess: the same shell class, the
inline matplotlib backend, display publisher and stream messages, a fresh namespace per notebook),
which finds numpy, pandas, matplotlib, Rerun and the loaded numba kernels already imported by the
worker: a kernel process per notebook spent ~4 s of its ~10 s starting and importing them.
"""
import ast
import json
import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
MARK = "@@CHECK@@"


def _full(config):
    return config.getoption("--runslow") or os.environ.get("CI", "").lower() in ("1", "true", "yes")


def execute(name, probe, tmp_path, full):
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(f"import json as _j\nprint({MARK!r} + _j.dumps({probe}, default=float))"))
    env = {"WORKBENCH_RECORDINGS": str(tmp_path), "WORKBENCH_QUICK": "0" if full else "1",
           "WORKBENCH_VIEWER": "on" if full else "off"}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        if full:
            NotebookClient(nb, timeout=900, kernel_name="python3",
                           resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
        else:
            _execute_in_process(nb, NOTEBOOKS)
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    for out in nb.cells[-1].outputs:
        if out.get("name") == "stdout" and MARK in out.get("text", ""):
            probed = json.loads(out["text"].split(MARK, 1)[1])
            # what the reader saw printed, cell by cell (progress lines, saved files)
            probed["_stdout"] = ["".join(o.get("text", "") for o in c.get("outputs", []) if o.get("name") == "stdout")
                                 for c in nb.cells[:-1] if c.cell_type == "code"]
            return probed
    raise AssertionError(f"{name}: the probe cell printed nothing")


def _execute_in_process(nb, cwd):
    """Run ``nb``'s code cells top to bottom in an in-process IPython kernel, filling each cell's
    outputs as nbclient does (streams, displays, results); a cell's error fails with its traceback.
    What a notebook may change in this process is put back afterwards: the working directory, the
    environment, matplotlib's backend and rcParams, pandas' and numpy's display options, signal
    handlers, the sys hooks; warnings behave as in a kernel process (Python's default filters,
    not this suite's "error")."""
    import atexit
    import signal
    import sys
    import warnings

    import matplotlib
    import numpy as np
    import pandas as pd
    from ipykernel.inprocess.ipkernel import InProcessInteractiveShell
    from ipykernel.inprocess.manager import InProcessKernelManager

    pd_options = {k: pd.get_option(k) for k in pd._config.config._registered_options
                  if k not in pd._config.config._deprecated_options}
    np_options = np.get_printoptions()
    saved = dict(cwd=os.getcwd(), environ=dict(os.environ), backend=matplotlib.rcParams._get_backend_or_none(),
                 sigint=signal.getsignal(signal.SIGINT),
                 sys={k: getattr(sys, k) for k in ("stdout", "stderr", "displayhook", "excepthook")})
    km = InProcessKernelManager()
    km.start_kernel()
    kc = km.client()
    kc.start_channels()
    shell = km.kernel.shell
    try:
        with matplotlib.rc_context(), warnings.catch_warnings():
            warnings.resetwarnings()                 # a kernel process's filters (Python's defaults)
            for action, category in (("ignore", ResourceWarning), ("ignore", ImportWarning),
                                     ("ignore", PendingDeprecationWarning), ("ignore", DeprecationWarning)):
                warnings.simplefilter(action, category)
            warnings.filterwarnings("default", category=DeprecationWarning, module="__main__")
            os.chdir(cwd)
            for cell in nb.cells:
                if cell.cell_type != "code":
                    continue
                msg_id = kc.execute(cell.source)       # runs here and now
                reply = kc.get_shell_msg(timeout=1)
                for stream in (km.kernel.stdout, km.kernel.stderr):
                    stream.flush()                     # what the cell printed, before its messages are read
                outputs = []
                for msg in kc.iopub_channel.get_msgs():
                    if msg["parent_header"].get("msg_id", msg_id) != msg_id:
                        continue
                    if msg["msg_type"] == "clear_output":
                        outputs.clear()
                    elif msg["msg_type"] in ("stream", "display_data", "execute_result", "error"):
                        outputs.append(nbformat.v4.output_from_msg(msg))
                cell.outputs = outputs
                c = reply["content"]
                if c["status"] != "ok":
                    raise AssertionError(f"cell failed:\n{cell.source}\n" + "\n".join(c.get("traceback", []))
                                         + f"\n{c.get('ename')}: {c.get('evalue')}")
    finally:
        kc.stop_channels()
        shell.atexit_operations()                      # the namespace released, the history closed
        atexit.unregister(shell.atexit_operations)
        km.shutdown_kernel()
        InProcessInteractiveShell.clear_instance()
        os.chdir(saved["cwd"])
        os.environ.clear()
        os.environ.update(saved["environ"])
        if "matplotlib.pyplot" in sys.modules:
            import matplotlib.pyplot as plt
            plt.close("all")
            plt.switch_backend(saved["backend"] or matplotlib.rcsetup._auto_backend_sentinel)
        for k, v in pd_options.items():
            if pd.get_option(k) != v:
                pd.set_option(k, v)
        np.set_printoptions(**np_options)
        signal.signal(signal.SIGINT, saved["sigint"])
        for k, v in saved["sys"].items():
            setattr(sys, k, v)


# --- what each figure shows (docs/model.md §7), on the notebook's own arrays -------------------------------
def check_fig1_fig2(c):
    for key in ("I", "II"):                      # Fig. 1 = orbit I, Fig. 2 = orbit II, solar
        m = c[key]
        assert m["max_b_m_s2"] <= 1e-5
        assert abs(m["f_b_over_f_orb"] / 2 - 1) <= 0.03          # twice the orbital frequency
        assert m["b_region_m_s2"] > m["max_b_m_s2"]              # large variation region
        assert m["transient_rev"] < 0.1                          # transient ≪ one revolution
        assert m["theta_max_deg"] < 0.05                         # Ox2 at the Sun
    assert 0.8 < c["I"]["max_b_m_s2"] / c["II"]["max_b_m_s2"] < 1.25   # I and II: b alike …
    assert c["I"]["max_H_Nms"] / c["II"]["max_H_Nms"] > 2              # … H very different


def check_fig3(c):
    for key in ("II", "I", "I_x2_plus"):
        m = c[key]
        assert m["max_b_m_s2"] <= 1e-5
        assert abs(m["f_b_over_f_orb"] - 1) <= 0.03              # the orbital frequency
        assert m["b_region_m_s2"] < 0.2 * m["max_b_m_s2"]         # b ≈ const
    assert abs(c["II"]["theta_mean_deg"] - 90) <= 5               # little power on orbit II
    assert abs(c["I"]["theta_mean_deg"] - 30) <= 5                # orbit I, Ox2 = −OX2 facing the Sun (the paper's)
    assert abs(c["I_x2_plus"]["theta_mean_deg"] - 150) <= 5       # the Ox2 = +OX2 variant, back to the Sun


def check_gain_sweep(c):
    assert len(c["legend"]) == 3 and not any("_" in label for label in c["legend"]), c["legend"]  # words
    solar, orbital = c["solar"], c["orbital"]
    xs = sorted(solar, key=float)
    theta = [solar[x]["theta_max_deg"] for x in xs]
    assert all(a > b for a, b in zip(theta, theta[1:]))          # errors shrink as ξ grows
    bmax = [solar[x]["max_b_m_s2"] for x in xs]
    assert (max(bmax) - min(bmax)) / max(bmax) < 0.01            # b practically independent of ξ
    xo = [x for x in sorted(orbital, key=float) if float(x) >= 0.005]
    bo = [orbital[x]["max_b_m_s2"] for x in xo]
    assert (max(bo) - min(bo)) / max(bo) < 0.01                  # weak dependence for ξ ≥ 0.005


def check_model_checks(c):
    assert max(c["linear_solar_rel_dev"]) < 1e-2                 # (12) vs simulation
    assert c["conservation_rel_drift"] <= 1e-10                  # I ω + H with M_g = M_a = 0
    assert c["field_quietest_distance_m"] <= c["field_grid_step_m"]   # quietest near the CoM
    assert c["field_max_b_at_P_m_s2"] > c["field_min_max_b_m_s2"]


NOTEBOOK_CHECKS = {
    "fig1_fig2_solar_orientation.ipynb": (
        '{k: __import__("workbench.study.claims", fromlist=["x"]).metrics(runs[(k, "solar")]) for k in ("I", "II")}',
        check_fig1_fig2),
    "fig3_orbital_orientation.ipynb": (
        '{"II": __import__("workbench.study.claims", fromlist=["x"]).metrics(runs[("II", "orbital")]),'
        ' "I": __import__("workbench.study.claims", fromlist=["x"]).metrics(runs[("I", "orbital")]),'
        ' "I_x2_plus": __import__("workbench.study.claims", fromlist=["x"]).metrics(run_x2_plus)}',
        check_fig3),
    "gain_sweep.ipynb": (
        '{"solar": solar_sweep.to_dict(orient="index"), "orbital": orbital_sweep.to_dict(orient="index"),'
        ' "legend": [ln.get_label() for ax in sweep_figure(solar_table, "solar", [(["max_b_m_s2",'
        ' "max_b_first_rev_m_s2", "theta_max_deg"], "x", True)]).axes for ln in ax.get_lines()'
        ' if not ln.get_label().startswith("_")]}',
        check_gain_sweep),
    "model_checks.ipynb": ("checks", check_model_checks),
}


def test_every_notebook_has_a_test():
    # a notebook may instead have a test file of its own, tests/test_notebook_<stem>.py
    own = {p.name for p in NOTEBOOKS.glob("*.ipynb") if (Path(__file__).parent / f"test_notebook_{p.stem}.py").exists()}
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb") if p.name not in own) == sorted(NOTEBOOK_CHECKS)


@pytest.mark.parametrize("name", sorted(NOTEBOOK_CHECKS))
def test_notebook_runs_and_shows_what_the_paper_says(name, tmp_path, pytestconfig):
    probe, check = NOTEBOOK_CHECKS[name]
    check(execute(name, probe, tmp_path, _full(pytestconfig)))


@pytest.mark.parametrize("path", sorted(NOTEBOOKS.glob("*.ipynb")), ids=lambda p: p.name)
def test_committed_notebooks_have_no_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, f"{path.name} has outputs"


@pytest.mark.parametrize("path", sorted(NOTEBOOKS.glob("*.ipynb")), ids=lambda p: p.name)
def test_the_inline_viewer_is_displayed_once(path):
    """recording.show() displays the viewer itself: as a cell's last bare expression Jupyter would
    display the returned viewer a second time."""
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        src = "\n".join(ln for ln in cell.source.splitlines() if not ln.lstrip().startswith(("%", "!")))
        body = ast.parse(src).body
        if not body or not isinstance(body[-1], ast.Expr) or not isinstance(body[-1].value, ast.Call):
            continue
        call = ast.unparse(body[-1].value.func)
        ends_quiet = cell.source.rstrip().split("#")[0].rstrip().endswith(";")
        assert not (call == "recording.show" and not ends_quiet), f"{path.name}: {cell.source[:60]!r}"


def test_the_output_filter_strips_a_saved_notebook_back_to_the_committed_one():
    """tools/strip_notebook.py (the git clean filter of .gitattributes): a committed notebook passes
    through unchanged; the same notebook saved after running (outputs, counts, the widget state
    that holds the inline viewer's bundle) comes out as the committed file, byte for byte."""
    import importlib.util
    tool = Path(__file__).resolve().parents[1] / "tools" / "strip_notebook.py"
    spec = importlib.util.spec_from_file_location("strip_notebook", tool)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    attrs = (Path(__file__).resolve().parents[1] / ".gitattributes").read_text()
    assert "*.ipynb filter=strip-notebook" in attrs
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        text = path.read_text(encoding="utf-8")
        assert mod.strip(text) == text, path.name
        nb = nbformat.reads(text, as_version=4)
        nb.metadata["widgets"] = {"application/vnd.jupyter.widget-state+json": {"state": {"x": "A" * 1000}}}
        for k, cell in enumerate(nb.cells):
            if cell.cell_type == "code":
                cell.execution_count = k + 1
                cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text="ran\n")]
                cell.metadata["execution"] = {"iopub.status.busy": "2026-12-18T10:00:00Z"}
        saved = nbformat.writes(nb)
        assert saved != text
        assert mod.strip(saved) == text, path.name

"""The benchmarks' baseline worktrees (benchmarks/_common.py): one left by a killed benchmark is
removed by the next, one of a benchmark still running is not."""
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import _common  # noqa: E402


def _trees():
    out = subprocess.run(["git", "-C", str(ROOT), "worktree", "list", "--porcelain"], capture_output=True,
                         text=True, check=True).stdout
    return {line.removeprefix("worktree ") for line in out.splitlines() if line.startswith("worktree ")}


def test_a_killed_benchmarks_base_tree_is_removed_a_running_ones_kept():
    ended = subprocess.Popen([sys.executable, "-c", "pass"])
    ended.wait()                              # a process id that no longer runs
    made = {}
    for name, pid in (("killed", ended.pid), ("running", os.getpid())):
        folder = tempfile.mkdtemp(prefix=f"bench_base_{pid}_")
        made[name] = os.path.realpath(os.path.join(folder, "tree"))
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", made[name], "HEAD"],
                       check=True, capture_output=True)
    try:
        assert {made["killed"], made["running"]} <= {os.path.realpath(t) for t in _trees()}
        _common.remove_stale_base_trees(str(ROOT))
        now = {os.path.realpath(t) for t in _trees()}
        assert made["killed"] not in now and not os.path.exists(os.path.dirname(made["killed"]))
        assert made["running"] in now and os.path.isdir(made["running"])
    finally:
        for tree in made.values():
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", tree], capture_output=True)
            shutil.rmtree(os.path.dirname(tree), ignore_errors=True)

"""Shared by the benchmark scripts: best-of-N timing, a fresh interpreter for first-call
(compile/cache) timings, and a temporary worktree of a baseline commit."""
import contextlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time


def fresh_subprocess(code, env_extra=None):
    """Run ``code`` in a new interpreter at the repo root; its last stdout line is JSON."""
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)
    env.update(env_extra or {})
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    if out.returncode != 0:
        raise RuntimeError(f"first-call subprocess failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def best_of(fn, n=5):
    """(best wall time of n calls, last result): the least disturbed of n runs on a shared machine."""
    best, out = float("inf"), None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # another user's process
        pass
    return True


def remove_stale_base_trees(root):
    """Remove the baseline worktrees of benchmarks that were killed (SIGKILL, a machine shut
    down: no ``finally`` ran), found by the process id in their folder's name, and git's entries
    for them; those of running benchmarks are left alone."""
    listing = subprocess.run(["git", "-C", root, "worktree", "list", "--porcelain"], capture_output=True,
                             text=True).stdout
    pattern = re.compile(re.escape(os.path.realpath(tempfile.gettempdir())) + r"/bench_base_(\d+)_[^/]+/tree$")
    trees = [os.path.realpath(line.removeprefix("worktree ")) for line in listing.splitlines()
             if line.startswith("worktree ")]
    for tree in trees:
        m = pattern.match(tree)
        if m and not _alive(int(m.group(1))):
            subprocess.run(["git", "-C", root, "worktree", "remove", "--force", tree], capture_output=True)
            shutil.rmtree(os.path.dirname(tree), ignore_errors=True)
    subprocess.run(["git", "-C", root, "worktree", "prune"], capture_output=True)


@contextlib.contextmanager
def base_tree(commit):
    """A temporary git worktree of ``commit`` (detached), removed afterwards: the baseline of a
    benchmark measured in the same run as this tree.  Those left by killed benchmarks are
    removed first (the folder names the benchmark's process)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    remove_stale_base_trees(root)
    tmp = tempfile.mkdtemp(prefix=f"bench_base_{os.getpid()}_")
    tree = os.path.join(tmp, "tree")
    subprocess.run(["git", "-C", root, "worktree", "add", "--detach", tree, commit], check=True,
                   capture_output=True)
    try:
        yield tree
    finally:
        subprocess.run(["git", "-C", root, "worktree", "remove", "--force", tree], capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)

"""Shared by the benchmark scripts: best-of-N timing, a fresh interpreter for first-call
(compile/cache) timings, and a temporary worktree of a baseline commit."""
import contextlib
import json
import os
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


@contextlib.contextmanager
def base_tree(commit):
    """A temporary git worktree of ``commit`` (detached), removed afterwards: the baseline of a
    benchmark measured in the same run as this tree."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    tmp = tempfile.mkdtemp(prefix="bench_base_")
    tree = os.path.join(tmp, "tree")
    subprocess.run(["git", "-C", root, "worktree", "add", "--detach", tree, commit], check=True,
                   capture_output=True)
    try:
        yield tree
    finally:
        subprocess.run(["git", "-C", root, "worktree", "remove", "--force", tree], capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)

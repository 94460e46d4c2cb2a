"""Shared by the benchmark scripts: a fresh interpreter for first-call (compile/cache) timings."""
import json
import os
import subprocess
import sys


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

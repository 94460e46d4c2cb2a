"""The repository stands alone: no tracked file points outside it, and what the code cites exists."""
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OUTSIDE = re.compile(r"\.\./shared|shared/(?:spec|reference)")  # written so as not to match itself


def _tracked():
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [ROOT / p for p in out.decode().split("\0") if p]


def test_no_tracked_file_points_outside_the_repository():
    hits = []
    for path in _tracked():
        if not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        hits += [f"{path.relative_to(ROOT)}:{n}" for n, line in enumerate(text.splitlines(), 1)
                 if OUTSIDE.search(line)]
    assert not hits, "files point outside the repository: " + ", ".join(hits[:10])


def test_cited_model_sections_exist():
    doc = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    sections = set(re.findall(r"^##+ (\d+(?:\.\d+)?)\.? ", doc, re.M))
    cited = set()
    for path in _tracked():
        if path.suffix in (".py", ".md", ".ipynb") and path.is_file():
            for m in re.finditer(r"docs/model\.md``? §(\d+(?:\.\d+)?)((?:[,–-] ?§?\d+(?:\.\d+)?)*)",
                                 path.read_text(encoding="utf-8")):
                cited.add(m.group(1))
                cited.update(re.findall(r"\d+(?:\.\d+)?", m.group(2)))
    assert cited, "nothing cites docs/model.md"
    assert cited <= sections, f"cited but missing in docs/model.md: {sorted(cited - sections)}"


@pytest.mark.slow   # compiles every kernel from scratch: about a minute (CI runs it)
def test_the_first_run_announces_the_compilation(tmp_path):
    """With an empty kernel cache the CLI says, before compiling, that it compiles and how long it
    took; with the cache warm it says nothing about it."""
    import os
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    run = lambda: subprocess.run([sys.executable, "-m", "workbench", "run", "--duration", "600",
                                  "--step-first", "10"], capture_output=True, text=True, env=env,
                                 cwd=tmp_path, timeout=600)
    from workbench import warmup
    old = os.environ.get("NUMBA_CACHE_DIR")
    os.environ["NUMBA_CACHE_DIR"] = env["NUMBA_CACHE_DIR"]
    try:
        assert warmup.cold_kernels()                       # nothing compiled there yet
        first = run()
        assert first.returncode == 0, first.stderr
        line = first.stdout.splitlines()[0]
        assert line.startswith("compiling the numerical kernels once") and line.endswith(" s")
        assert not warmup.cold_kernels()
        second = run()
        assert second.returncode == 0 and "compiling" not in second.stdout
        # bad input with a cold cache: the error, one line, and no simulation first
        import shutil
        shutil.rmtree(env["NUMBA_CACHE_DIR"])
        bad = subprocess.run([sys.executable, "-m", "workbench", "run", "--xi", "-1"], capture_output=True,
                             text=True, env=env, cwd=tmp_path, timeout=600)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
        assert "xi_1_s" in bad.stderr
    finally:
        if old is None:
            os.environ.pop("NUMBA_CACHE_DIR", None)
        else:
            os.environ["NUMBA_CACHE_DIR"] = old

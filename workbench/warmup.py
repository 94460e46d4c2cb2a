"""First-run compilation of the numba kernels, announced instead of silent, on two cores.

numba compiles a kernel the first time it is called and keeps the machine code in its cache
(each subpackage's ``__pycache__``, or ``NUMBA_CACHE_DIR``).  ``announce`` looks at the cache on
disk *before* anything is imported; if it is cold it says so in one line and starts a helper
process that compiles into the same cache, while this process goes on with its imports, the
attitude's analytic Jacobian, the orbit's kernels (a short propagation) and Rodas5P's step loop
(``attitude_stiff.rosenbrock_nb``, the largest kernel; from the types of its calls, nothing
runs).  ``finish`` compiles here meanwhile the attitude's right-hand side first (the helper's
loop loads it and its terms from the cache rather than compile them again), DOP853's attitude
loop, the output assembly and Rodas5P's continuous extension; then a tiny run of the orbital
mode (the orbit's kernels from the helper's cache, the few small kernels left compiled here)
while the helper is still on its loop.  Once the helper is done nothing is left to compile: the
solar runs load its loop from the cache.  With a warm cache it does nothing.  If the helper
fails, a solar tiny run compiles what is missing here (the same code, later).  A job with work
that needs nothing of the helper's (``reproduce``: the orbital runs) calls ``finish_here``,
starts that work, and then ``finish``, which waits only for the helper's last line.
"""
from __future__ import annotations

import atexit
import glob
import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
# kernels whose compilation dominates (module, function): each compiles its callees too
ENTRY_KERNELS = (("dynamics/integrator", "dop853_core_nb"),
                 ("dynamics/orbit", "orbit_rhs_nb"), ("dynamics/attitude", "attitude_rhs_nb"),
                 ("dynamics/attitude", "assemble_nb"), ("dynamics/attitude_stiff", "rosenbrock_nb"))
HELPER_KERNEL = "dynamics/attitude_stiff.rosenbrock_nb"   # compiled by the helper process


def _cache_files(module: str, name: str, suffix: str, package: Path = PACKAGE) -> list[str]:
    """numba's cache files (``suffix`` "nbi": the index, "nbc": compiled code) of kernel ``name``
    of ``module`` ("layer/file", without .py) of ``package``."""
    folder, _, stem = module.rpartition("/")
    pattern = f"{stem}.{name}-*.{suffix}"
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return glob.glob(os.path.join(user, "**", pattern), recursive=True)
    return glob.glob(str(package / folder / "__pycache__" / pattern))


def _cached(module: str, name: str, package: Path = PACKAGE) -> bool:
    """Compiled code of the kernel in the cache, made from its source as it is now: numba stamps
    an index with the SHA-256 of the source file (numba.core.caching._hash_source_file; the
    digest's 32 bytes are in the index as they are, so it is found without unpickling it, and
    without importing numba), not with its time, so a source that a checkout rewrote unchanged
    keeps its cache.  (Its time, compared here before, made such a cache look cold: the job
    announced a compilation that did not happen and the helper waited 30 s for a file numba had
    no reason to write.)  The code file must be no older than the index: numba writes the index
    first, and a process that loaded in between would find no code and compile again."""
    digest = hashlib.sha256((package / f"{module}.py").read_bytes()).digest()
    code = [os.path.getmtime(f) for f in _cache_files(module, name, "nbc", package)]
    for index in _cache_files(module, name, "nbi", package):
        with open(index, "rb") as f:
            if digest in f.read() and code and max(code) >= os.path.getmtime(index):
                return True
    return False


def cold_kernels() -> list[str]:
    """Entry kernels with no compiled code in numba's on-disk cache, or only code of another
    version of their source (numba then recompiles); read from the file system, nothing is
    imported."""
    return [f"{module}.{name}" for module, name in ENTRY_KERNELS if not _cached(module, name)]


_started: list[float] = []   # the announcement's time, until finish() reports it
_helper: list[subprocess.Popen] = []   # the helper process, until finish() has its last line
_ending: list[subprocess.Popen] = []   # a helper that has said it and is ending (reaped at exit)

HELPER_CODE = "from workbench import warmup; warmup.compile_helper_kernels(wait_s=30.0, say=print)"


def helper_command() -> tuple[list[str], dict]:
    """(argv, environment) of the helper process.  ``-P``: the working directory is not put
    first on sys.path, so that the helper imports this tree's workbench, as PYTHONPATH says,
    even when started from the folder of another checkout (its kernels went to that tree's
    cache, and this run compiled everything a second time: 35-40 s instead of 17 s)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE.parent)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return [sys.executable, "-P", "-c", HELPER_CODE], env


ORBIT_DONE = "orbit"   # the helper's line once the orbit's kernels are in the cache
HELPER_DONE = "done"   # its last line: Rodas5P's loop is in the cache (its process still ends)


def compile_helper_kernels(wait_s: float = 0.0, say=None) -> None:
    """What the helper process does (also callable in-process): compile into the cache the
    attitude's Jacobian and the orbit's kernels, which need nothing of the job's, then say
    ``ORBIT_DONE`` (``say``: the helper prints it for the job, which then makes its orbital tiny
    run); then, once the job has put the attitude's right-hand side into the cache
    (``_compile_here`` starts with it; waited for up to ``wait_s``), Rodas5P's loop for the
    attitude runs' argument types (attitude_stiff.example_signature), which loads it and its
    terms instead of compiling them a second time.  The orbit fills what was the helper's wait.
    Then ``HELPER_DONE``: the job goes on without waiting for this process to end (0.2-0.3 s)."""
    from workbench.dynamics import attitude_stiff, trajectory
    attitude_stiff.attitude_jacobian_from_terms_nb.compile(attitude_stiff.example_jacobian_signature())
    trajectory.propagate("II", 600.0, 60.0)
    if say is not None:
        say(ORBIT_DONE, flush=True)
    deadline = time.perf_counter() + wait_s
    while not _cached("dynamics/attitude", "attitude_rhs_nb") and time.perf_counter() < deadline:
        time.sleep(0.05)
    attitude_stiff.rosenbrock_nb.compile(attitude_stiff.example_signature())
    if say is not None:
        say(HELPER_DONE, flush=True)


def _compile_here() -> None:
    """What this process compiles while the helper runs: the attitude's right-hand side,
    DOP853's attitude loop (for the runs' argument types: integrator.example_signature), the
    output assembly (its declared signature; the attitude's terms are compiled by then) and the
    kernels of Rodas5P's continuous extension."""
    from workbench.dynamics import attitude, attitude_stiff, integrator
    attitude.attitude_rhs_nb.compile(())   # first: the helper's loop waits for it in the cache
    integrator.dop853_core_nb.compile(integrator.example_signature(*attitude.example_inputs()))
    attitude.assemble_nb.compile(())
    attitude_stiff.compile_dense_kernels()


def _start_helper() -> None:
    """Start the helper process (its output a pipe for its two lines, ``ORBIT_DONE`` and
    ``HELPER_DONE``; its errors discarded: a failure only means that this process compiles the
    kernels itself)."""
    argv, env = helper_command()
    try:
        proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
    except OSError:
        return
    _helper.append(proc)
    atexit.register(_stop_helper)


def _stop_helper() -> None:
    """End the helper if it still runs (an interrupted first run; numba writes its cache files
    atomically, so nothing half-written is left) and reap one that has ended."""
    while _helper or _ending:
        proc = (_helper or _ending).pop()
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        proc.stdout.close()


def _helper_says(word: str) -> bool:
    """Wait until the helper has said ``word`` (True) or ended without saying it (False)."""
    return any(line.strip() == word for proc in _helper for line in proc.stdout)


def tiny_run(orbit: str, mode: str) -> None:
    """A 600-s run of the mode with its figures of merit and b at two points: loads from the
    cache or compiles every kernel a run of the mode calls."""
    from workbench.study import claims
    from workbench.study.simulate import preset, simulate
    run = simulate(preset(orbit, mode, duration_s=600.0, step_first_rev_s=10.0))
    claims.metrics(run, reference=run)
    run.b_at([[0.0, 0.0, 0.0], [1.0, 0.5, 0.5]])


def announce(say=print, helper=True) -> bool:
    """If the cache is cold, say so (before anything is compiled), start the clock and (if
    ``helper`` and Rodas5P's loop is cold too) the helper process."""
    if _started:
        return True
    cold = cold_kernels()
    if not cold:
        return False
    say("compiling the numerical kernels once (first run only, about 15 s on 2 cores) …",
        end="", flush=True)
    _started.append(time.perf_counter())
    if helper and HELPER_KERNEL in cold:
        _start_helper()
    return True


_here_done: list[bool] = []   # finish_here() has done this process's share


def finish_here() -> None:
    """After ``announce`` with the helper: this process's share of the compilation, then an
    orbital tiny run once the helper has the orbit in the cache (the helper goes on with
    Rodas5P's loop, which only the solar runs call).  Does nothing when warm or without the
    helper; ``finish`` does it if it was not called."""
    if not (_started and _helper) or _here_done:
        return
    _here_done.append(True)
    _compile_here()
    _helper_says(ORBIT_DONE)
    tiny_run("II", "orbital")     # the orbit's kernels from the helper's cache
    from workbench.output import recording   # noqa: F401 — what reproduce, run, momentum import next; the core is idle


def finish(say=print) -> float | None:
    """After ``announce``: compile what a run needs and report the time; does nothing when
    nothing was announced.  With the helper: ``finish_here``, then the wait for the helper's
    last line (its Rodas5P loop in the cache: the solar runs load it; nothing else is left to
    compile).  Without it, or if it failed: a tiny run of each mode (of the solar one only if
    the orbital one was made)."""
    if not _started:
        return None
    modes = [("II", "orbital"), ("I", "solar")]
    if _helper:
        finish_here()
        modes = [] if _helper_says(HELPER_DONE) else [("I", "solar")]
        _ending.extend(_helper)
        _helper.clear()
        _here_done.clear()
    for orbit, mode in modes:
        tiny_run(orbit, mode)
    dt = time.perf_counter() - _started.pop()
    say(f" {dt:.0f} s", flush=True)
    return dt


def interrupted_line(say=print) -> None:
    """End an announcement left open by an error before ``finish`` (the error has its own line)."""
    _stop_helper()
    if _started:
        _started.clear()
        say("", flush=True)


def warm_up(say=print) -> float | None:
    """announce + finish: compile the kernels once if the cache is cold; the seconds it took (None if warm)."""
    announce(say)
    return finish(say)

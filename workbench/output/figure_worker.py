"""The paper's PNG figures drawn in other processes while ``reproduce`` computes.

Drawing is pure Python under the GIL (matplotlib); in a thread it would take turns with the
recordings and the claims.  Worker processes draw on the other core instead.  One interpreter
starts at once, so its imports (numpy, matplotlib: no numba, no pandas) overlap the parent's,
and forks the second when they are done (it costs no imports of its own).  (Figures made
ahead while the parent loads, axes and ticks ready, were tried: they cost as much CPU as they
saved, on a machine whose two cores are both busy by then.)

Protocol (pickles over one pair of pipes per worker).  Parent → worker: ``("draw", folder,
{(orbit, mode): figures.PanelData}, panels)`` for each run as soon as it is ready, then
``("end",)``.  Worker → parent: ``("warning", one line)`` for each warning while drawing, then
``("done", [paths])`` or, after a failure, ``("error", one line)``.  The workers ignore SIGINT
(a Ctrl-C reaches the whole process group): the parent, which prints the one "interrupted"
line, stops them (``FigurePool.stop``: SIGTERM to the first, which ends the forked one and
waits for it) before it removes the staging folder, so nothing is written afterwards.  A
worker whose parent dies (SIGKILL, SIGTERM) is killed with it by the kernel (``die_with_parent``).
"""
from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import tempfile
import threading
import warnings
from pathlib import Path

STOP_TIMEOUT_S = 10.0


class FigureWorkerError(RuntimeError):
    """Drawing the figures failed; the message is one line saying where and why."""


class FigureWorkerWarning(UserWarning):
    """A warning raised while the worker drew (matplotlib's, say), passed on to the parent."""


class _Channel:
    """One drawing process as the parent sees it: a pipe to it, a pipe from it."""

    def __init__(self, to_worker, from_worker, gone_why):
        self._to, self._from, self._gone_why = to_worker, from_worker, gone_why
        self.finished = False

    def draw(self, folder, runs: dict, panels=None):
        self._send(("draw", str(folder), runs, tuple(panels or ())))

    def end(self):
        self._send(("end",))
        self._to.close()

    def final(self):
        """Its messages up to its last ("done", paths) or ("error", line); warnings re-raised."""
        try:
            while True:
                msg = pickle.load(self._from)
                if msg[0] == "warning":
                    warnings.warn(f"while drawing the figures: {msg[1]}", FigureWorkerWarning, stacklevel=4)
                elif msg[0] in ("done", "error"):
                    self.finished = True
                    return msg
        except EOFError:
            raise FigureWorkerError(f"a figure process ended before finishing{self._gone_why()}") from None

    def _send(self, msg):
        try:
            pickle.dump(msg, self._to, protocol=pickle.HIGHEST_PROTOCOL)
            self._to.flush()
        except (BrokenPipeError, ValueError):   # the process is gone: its last word, if any, says why
            kind, *rest = self.final()
            raise FigureWorkerError(f"drawing the figures: {rest[0]}" if kind == "error" else
                                    "a figure process stopped reading") from None

    def close(self):
        for f in (self._to, self._from):
            try:
                f.close()
            except (OSError, ValueError):   # an unflushed pipe to a dead process
                pass


def worker_command(args) -> tuple[list[str], dict]:
    """(argv, environment) of the figure process.  This tree's workbench first on PYTHONPATH,
    and ``-P``: the working directory is not put before it on sys.path, so that the process
    draws with this tree's code even when started from the folder of another checkout."""
    package_root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, WORKBENCH_FIGURE_PARENT=str(os.getpid()), PYTHONPATH=os.pathsep.join(
        [package_root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    return [sys.executable, "-P", "-m", "workbench.output.figure_worker", *args], env


class FigurePool:
    """Processes drawing the PNGs, each its share of every run's panels (one of the tall а/в
    and one of the short б/г), so the figures go on on whichever core is free.

    One interpreter is started (at once: its imports overlap the parent's); once it has
    imported matplotlib it forks the others, so they cost no imports of their own, and it ends
    them (SIGTERM, then waits for them) when it is ended.  ``draw(folder, runs)`` any number of
    times, then ``result()`` (the paths written, or FigureWorkerError); ``stop()`` always (in a
    ``finally``; again is harmless): it ends the processes unless they have finished.
    """

    SHARES = (("a", "d"), ("b", "c"))   # panels а, г and б, в (Latin names: argv-safe)

    def __init__(self, shares=SHARES):
        if not hasattr(os, "fork"):          # one process draws every panel
            shares = (tuple(p for share in shares for p in share),)
        self.shares = shares
        self._keys = []
        self._stderr = tempfile.TemporaryFile()
        pipes = [(os.pipe(), os.pipe()) for _ in shares[1:]]    # (to a forked one, from it)
        argv = [str(fd) for (r_in, _), (_, w_out) in pipes for fd in (r_in, w_out)]
        command, env = worker_command(argv)
        ends = [fd for (r_in, _), (_, w_out) in pipes for fd in (r_in, w_out)]
        try:
            self._proc = subprocess.Popen(command, env=env,
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
                                          pass_fds=ends)
        finally:
            for fd in ends:          # the workers' ends, theirs alone now
                os.close(fd)
        self._channels = [_Channel(self._proc.stdin, self._proc.stdout, self._why)]
        self._channels += [_Channel(os.fdopen(w_in, "wb"), os.fdopen(r_out, "rb"), self._why)
                           for (_, w_in), (r_out, _) in pipes]

    def draw(self, folder, runs: dict):
        """Queue ``runs`` ({(orbit, mode): figures.PanelData}) to be drawn into ``folder``."""
        self._keys += list(runs)
        for channel, panels in zip(self._channels, self.shares):
            channel.draw(folder, runs, panels)

    def result(self) -> list[Path]:
        """Wait for every queued figure; every path written, in the order of
        ``figures.save_paper_figures``.  Warnings raised while drawing are raised again here
        (``FigureWorkerWarning``); the first failure raises FigureWorkerError."""
        from workbench.output.figures import LATIN, PANELS, file_stem
        for channel in self._channels:
            channel.end()
        finals = [channel.final() for channel in self._channels]
        for kind, what in finals:
            if kind == "error":
                raise FigureWorkerError(f"drawing the figures: {what}")
        paths = [Path(p) for _, what in finals for p in what]
        stems = [file_stem(*key) for key in self._keys]
        letters = [LATIN[p] for p in PANELS]
        return sorted(paths, key=lambda p: (stems.index(p.name[:-5]), letters.index(p.name[-5])))

    def _why(self) -> str:
        self._proc.poll()
        status = "" if self._proc.returncode is None else f" (status {self._proc.returncode})"
        self._stderr.seek(0)
        lines = [ln for ln in self._stderr.read().decode(errors="replace").splitlines() if ln.strip()]
        return status + (f": {lines[-1].strip()}" if lines else "")

    def stop(self):
        """End the processes (at once, unless they have finished) and wait for them."""
        if self._stderr.closed:
            return
        for channel in self._channels[1:]:   # a forked one reads to the end and stops
            channel.close()
        proc = self._proc
        if proc.poll() is None and not all(c.finished for c in self._channels):
            proc.terminate()                 # it ends the forked ones, then itself
        self._channels[0].close()
        try:
            proc.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        self._stderr.close()


def _serve(stdin, stdout):
    """Worker side: draw what arrives, in order; a reader thread takes the parent's messages
    off the pipe at once, so the parent never waits for a figure being drawn.  After a failure
    it reads on to the end (the parent learns of it at ``result``) and draws nothing more."""
    import queue

    from workbench.output import figures

    def say(msg):
        pickle.dump(msg, stdout, protocol=pickle.HIGHEST_PROTOCOL)
        stdout.flush()

    def show(message, category, filename, lineno, file=None, line=None):
        say(("warning", f"{category.__name__}: {message} ({Path(filename).name}:{lineno})"))

    warnings.showwarning = show
    inbox: queue.Queue = queue.Queue()

    def read():
        try:
            while True:
                msg = pickle.load(stdin)
                inbox.put(msg)
                if msg[0] == "end":
                    return
        except EOFError:     # the parent has gone
            inbox.put(("gone",))

    threading.Thread(target=read, daemon=True).start()
    parent = os.getppid()
    paths, failed = [], None
    while True:
        msg = inbox.get()
        if msg[0] == "gone":
            return
        if msg[0] == "end":
            say(("error", failed) if failed else ("done", [str(p) for p in paths]))
            return
        _, folder, runs, panels = msg
        for key, data in runs.items():
            if os.getppid() != parent:   # the parent was killed: draw nothing more
                return
            if failed:
                break
            try:
                paths += figures.save_paper_figures({key: data}, folder, panels or figures.PANELS)
            except Exception as exc:   # one line for the parent, which reports it
                tb = exc.__traceback__
                while tb.tb_next is not None:
                    tb = tb.tb_next
                where = f"{Path(tb.tb_frame.f_code.co_filename).name}:{tb.tb_lineno}"
                failed = (f"orbit {key[0]}, {key[1]}: {type(exc).__name__}: {exc} ({where})"
                          .replace("\n", " "))


def die_with_parent(parent: int) -> None:
    """Be killed (SIGKILL) by the kernel the moment ``parent`` dies (Linux ``PR_SET_PDEATHSIG``):
    a killed or terminated ``reproduce`` leaves no process drawing behind it, not even for the
    length of a figure.  If the parent is already gone, end now.  Elsewhere: the ``getppid``
    check between figures remains."""
    if sys.platform.startswith("linux"):
        import ctypes
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)   # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(0)


def _main(argv, stdin, stdout):
    """The started worker: import, fork one worker per further (fd in, fd out) pair in argv,
    draw its own share, then wait for them; on SIGTERM end them first."""
    import gc
    import traceback

    import matplotlib                               # noqa: F401  the imports, before any data comes
    from matplotlib.backends import backend_agg     # noqa: F401
    from matplotlib.figure import Figure            # noqa: F401

    from workbench.output import figures   # noqa: F401

    gc.freeze()     # the modules' objects (loaded without collections): never scanned while drawing
    gc.enable()
    children = []

    def end_all(signum, frame):
        for pid in children:
            try:
                os.kill(pid, signal.SIGTERM)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
        os._exit(128 + signum)

    signal.signal(signal.SIGTERM, end_all)      # before the forks: no moment without it
    forks = [(int(argv[i]), int(argv[i + 1])) for i in range(0, len(argv) - 1, 2)]
    first = os.getpid()
    for k, (fd_in, fd_out) in enumerate(forks):
        pid = os.fork()
        if pid == 0:      # a forked worker: its own pipes only; SIGTERM ends it at once
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            die_with_parent(first)
            code = 0
            try:
                for a, b in forks[k + 1:]:
                    os.close(a)
                    os.close(b)
                stdin.close()
                stdout.close()
                _serve(os.fdopen(fd_in, "rb"), os.fdopen(fd_out, "wb"))
            except BaseException:
                traceback.print_exc()
                code = 1
            finally:
                os._exit(code)
        children.append(pid)
        os.close(fd_in)
        os.close(fd_out)
    try:
        _serve(stdin, stdout)
    finally:
        for pid in children:   # they end when their pipe from the parent ends
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass


if __name__ == "__main__":
    die_with_parent(int(os.environ.get("WORKBENCH_FIGURE_PARENT", os.getppid())))
    import gc
    gc.disable()                                   # until the imports are done (see _main)
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent handles Ctrl-C and stops these processes
    _protocol = os.fdopen(os.dup(1), "wb")           # the pickles; anything printed goes to stderr
    os.dup2(2, 1)
    _main(sys.argv[1:], sys.stdin.buffer, _protocol)

"""The paper's PNG figures drawn in a second process while ``reproduce`` computes.

Drawing is pure Python under the GIL (matplotlib); in a thread it would take turns with the
recordings and the claims.  A separate interpreter draws on the other core instead, and it
starts at once, so its imports (numpy, matplotlib: no numba, no pandas) overlap the parent's.

Protocol (pickles over pipes).  Parent → worker, on stdin: ``("draw", folder, {(orbit, mode):
figures.PanelData})`` for each run as soon as it is ready, then ``("end",)``.  Worker → parent,
on stdout: ``("warning", one line)`` for each warning while drawing, then ``("done", [paths])``
or, after a failure, ``("error", one line)``.  The worker ignores SIGINT (a Ctrl-C reaches
the whole process group): the parent, which prints the one "interrupted" line, stops it
(``stop``: SIGTERM, then wait) before it removes the staging folder, so nothing is written
afterwards.  A worker whose parent has gone (killed) stops at its next figure.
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
    """The figure worker failed; the message is one line saying where and why."""


class FigureWorkerWarning(UserWarning):
    """A warning raised while the worker drew (matplotlib's, say), passed on to the parent."""


class FigureWorker:
    """Parent side: the constructor starts the process; ``draw(folder, runs)`` any number of
    times, ``result()`` (the paths written, or FigureWorkerError), ``stop()`` (always, e.g. in a
    ``finally``; again is harmless)."""

    def __init__(self):
        self._stderr = tempfile.TemporaryFile()
        package_root = str(Path(__file__).resolve().parents[1])   # this tree's workbench, in the worker too
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [package_root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
        self._proc = subprocess.Popen([sys.executable, "-m", "workbench.figure_worker"], env=env,
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr)
        self._finished = False

    def draw(self, folder, runs: dict, panels=None):
        """Queue ``runs`` ({(orbit, mode): PanelData}) to be drawn into ``folder`` (the panels
        ``panels``, default all four)."""
        self._send(("draw", str(folder), runs, tuple(panels or ())))

    def result(self) -> list[Path]:
        """Wait for every queued figure; the paths written, in order.  Warnings raised while
        drawing are raised again here, as ``FigureWorkerWarning``."""
        self._send(("end",))
        self._proc.stdin.close()
        kind, *rest = self._final()
        if kind == "error":
            raise FigureWorkerError(f"drawing the figures: {rest[0]}")
        return [Path(p) for p in rest[0]]

    def _final(self):
        """The worker's messages up to its last ("done" or "error"); warnings re-raised."""
        try:
            while True:
                msg = pickle.load(self._proc.stdout)
                if msg[0] == "warning":
                    warnings.warn(f"while drawing the figures: {msg[1]}", FigureWorkerWarning, stacklevel=3)
                elif msg[0] in ("done", "error"):
                    self._finished = True
                    return msg
        except EOFError:
            self._proc.wait()
            raise FigureWorkerError(f"the figure worker exited with status {self._proc.returncode} "
                                    f"before finishing{self._last_stderr_line()}") from None

    def _send(self, msg):
        try:
            pickle.dump(msg, self._proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._proc.stdin.flush()
        except (BrokenPipeError, ValueError):   # the worker is gone: its last word, if any, says why
            kind, *rest = self._final()
            raise FigureWorkerError(f"drawing the figures: {rest[0]}" if kind == "error" else
                                    "the figure worker stopped reading") from None

    def _last_stderr_line(self) -> str:
        self._stderr.seek(0)
        lines = [ln for ln in self._stderr.read().decode(errors="replace").splitlines() if ln.strip()]
        return f": {lines[-1].strip()}" if lines else ""

    def stop(self):
        """End the worker (at once, unless it has finished) and wait for it."""
        proc = self._proc
        if self._stderr.closed:
            return
        if proc.poll() is None and not self._finished:
            proc.terminate()
        for f in (proc.stdin, proc.stdout):
            try:
                f.close()
            except (OSError, ValueError):   # an unflushed pipe to a dead worker
                pass
        try:
            proc.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        self._stderr.close()


class FigurePool:
    """Two workers, each drawing its share of every run's panels (one of the tall а/в and one
    of the short б/г), so the figures finish on whichever core is free; ``draw``, ``result``,
    ``stop`` as for one FigureWorker.  The workers are started at once."""

    SHARES = (("а", "г"), ("б", "в"))

    def __init__(self, shares=SHARES):
        self.shares = shares
        self.workers = [FigureWorker() for _ in shares]
        self._keys = []

    def draw(self, folder, runs: dict):
        self._keys += list(runs)
        for w, panels in zip(self.workers, self.shares):
            w.draw(folder, runs, panels)

    def result(self) -> list[Path]:
        """Every path written, in the order of ``figures.save_paper_figures``."""
        from .figures import LATIN, PANELS, file_stem
        paths = [p for w in self.workers for p in w.result()]
        stems = [file_stem(*key) for key in self._keys]
        letters = [LATIN[p] for p in PANELS]
        return sorted(paths, key=lambda p: (stems.index(p.name[:-5]), letters.index(p.name[-5])))

    def stop(self):
        for w in self.workers:
            w.stop()


def _serve(stdin, stdout):
    """Worker side: draw what arrives, in order; a reader thread takes the parent's messages
    off the pipe at once, so the parent never waits for a figure being drawn.  After a failure
    it reads on to the end (the parent learns of it at ``result``) and draws nothing more."""
    import queue

    import matplotlib                               # noqa: F401  the imports, before any data comes
    from matplotlib.backends import backend_agg     # noqa: F401
    from matplotlib.figure import Figure            # noqa: F401

    from . import figures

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


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent handles Ctrl-C and stops this process
    _protocol = os.fdopen(os.dup(1), "wb")           # the pickles; anything printed goes to stderr
    os.dup2(2, 1)
    _serve(sys.stdin.buffer, _protocol)

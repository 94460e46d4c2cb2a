"""Open recordings in the headless native Rerun viewer and fail on a viewer error or an empty view.

usage: python tools/viewer_check.py [--shots DIR] FILE.rrd [FILE.rrd ...]
       python tools/viewer_check.py --make DIR [--shots DIR]   # write every kind of recording the
                                                                # project writes into DIR, then check them

For each file: start the viewer (``rerun_cli``'s binary, ``--headless`` on 127.0.0.1, software
Vulkan where there is no GPU: Debian's ``mesa-vulkan-drivers``), wait until the file is loaded,
then show each top-level tab in turn and wait until the picture settles.  A file fails when the
viewer exits (it panics, e.g., on a glyph its font lacks, such as U+22A5), logs an error, or a
view reports an error, or the blueprint places a view twice (the viewer rejects it), or a view of the tab shows nothing: no coloured pixel (every series, state
lane and 3D object of the project is drawn in colour; axes, grids and text are grey) or, for a
text view, no text.  With ``--shots`` the PNGs of every tab are kept for a person to look at.

Then all the files at once in one viewer (``rerun a.rrd b.rrd …``, as a user compares them): each
recording, made the active one, must show its own layout (the tab names of its embedded
blueprint) and draw data.  The viewer keeps one blueprint per application id, so recordings that
shared one showed the last file's layout with empty views.  Files with the same recording id are
one logical recording by design (the viewer merges them): the first of each is opened.

Where the viewer cannot run at all (no Vulkan driver, no binary) the check says so in one line
and exits 0: a trivial recording is opened first to tell "cannot run here" from "this file breaks
the viewer".  Exit 1 when a file fails.
"""
from __future__ import annotations

import argparse
import copy
import io
import os
import pathlib
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
WINDOW = "1800x1100"
SATURATED = 60          # max(r, g, b) − min(r, g, b) above this: a coloured pixel (data, not axes or text)
MIN_PIXELS = 25         # fewer coloured pixels than this: the view shows nothing
SETTLE_S = 1.0          # between two screenshots when waiting for the picture to settle


class ViewerUnavailable(RuntimeError):
    pass


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _coloured_pixels(png: bytes, text: bool = False, below_px: int = 0) -> int:
    """Coloured pixels of a screenshot (``below_px``: under that many rows only, e.g. without the
    viewer's top bar, whose "software rasterizer" warning is orange)."""
    from PIL import Image
    import numpy as np
    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)[below_px:]
    if text:   # light pixels below the view's title bar
        return int(((a[30:] .min(axis=2)) > 150).sum())
    return int(((a.max(axis=2) - a.min(axis=2)) > SATURATED).sum())


class Viewer:
    """One headless viewer process showing ``files``."""

    def __init__(self, files, log_path):
        import rerun_cli
        exe = pathlib.Path(rerun_cli.__file__).parent / "rerun"
        if not exe.exists():
            raise ViewerUnavailable(f"no viewer binary at {exe}")
        self.port = _free_port()
        self.log_path = log_path
        self._log = open(log_path, "w")
        self.proc = subprocess.Popen(
            [str(exe), "--headless", "--bind", "127.0.0.1", "--port", str(self.port), "--window-size", WINDOW,
             "--hide-welcome-screen", *map(str, files)],
            stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True)
        self.client = None

    def log_tail(self, n=6):
        try:
            return " | ".join(pathlib.Path(self.log_path).read_text(errors="replace").strip().splitlines()[-n:])
        except OSError:
            return ""

    def alive(self):
        return self.proc.poll() is None

    def connect(self, timeout_s=90):
        from rerun.experimental import ViewerClient
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            if not self.alive():
                raise ViewerUnavailable(f"the viewer exited ({self.proc.returncode}): {self.log_tail()}")
            try:
                self.client = ViewerClient.connect(f"rerun+http://127.0.0.1:{self.port}/proxy")
                state = self.client.get_state()
                break
            except Exception:
                time.sleep(0.3)
        else:
            raise ViewerUnavailable("the viewer did not answer in 90 s")
        while not state.recordings or state.loading:
            if time.time() > deadline + 120 or not self.alive():
                raise RuntimeError(f"the recording did not load: {self.log_tail()}")
            time.sleep(0.5)
            state = self.client.get_state()
        return state

    def settle(self, maxwait=60):
        prev, png, deadline = None, None, time.time() + maxwait
        while time.time() < deadline and self.alive():
            time.sleep(SETTLE_S)
            png = self.client.take_screenshot()
            if png == prev:
                break
            prev = png
        return png

    def close(self):
        try:
            os.killpg(self.proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)
        self._log.close()


def _tabs(bp: dict):
    """(container key, [tab keys], names) of the first Tabs container of a blueprint dict."""
    for k, v in bp.items():
        c = v.get("ContainerBlueprint", {})
        if c.get("container_kind") == "Tabs":
            tabs = c.get("contents") or []
            tabs = [tabs] if isinstance(tabs, str) else list(tabs)     # one child: stored bare
            return k, tabs, [bp.get(t, {}).get("ContainerBlueprint", {}).get("display_name")
                             or bp.get(t, {}).get("ViewBlueprint", {}).get("display_name") or str(i)
                             for i, t in enumerate(tabs)]
    return None, [], []


def check_file(path, shots=None) -> list[str]:
    """Problems of one recording in the viewer (empty: it opens and every view shows something)."""
    path = pathlib.Path(path)
    problems = []
    logdir = pathlib.Path(shots) if shots else pathlib.Path(tempfile.mkdtemp(prefix="viewer_check_"))
    logdir.mkdir(parents=True, exist_ok=True)
    v = Viewer([path], logdir / f"{path.stem}.viewer.log")
    try:
        try:
            state = v.connect()
            problems += _walk_tabs(v, state, path, shots, logdir)
        except Exception as exc:              # the viewer died under us (a panic) or stopped answering
            problems.append(f"{path.name}: the viewer failed ({type(exc).__name__}: {exc}); "
                            f"{'it exited: ' if not v.alive() else ''}{v.log_tail()}")
    finally:
        v.close()
    problems += _log_problems(path, v.log_path)
    return sorted(set(problems)) + empty_views(path) + reused_views(path)


OWN_TABS: dict[pathlib.Path, list] = {}   # a file's tab names as the viewer showed it alone (check_file)


def _recording_id(path) -> str:
    import rerun as rr
    return rr.chunk.RrdReader(str(path)).recordings()[0].recording_id


def check_together(files, shots=None) -> list[str]:
    """Problems of the files opened together (empty: each recording shows its own layout, with data)."""
    chosen = {}
    for f in map(pathlib.Path, files):
        chosen.setdefault(_recording_id(f), f)
    logdir = pathlib.Path(shots) if shots else pathlib.Path(tempfile.mkdtemp(prefix="viewer_check_"))
    logdir.mkdir(parents=True, exist_ok=True)
    v = Viewer(list(chosen.values()), logdir / "together.viewer.log")
    problems = []
    try:
        state = v.connect()
        deadline = time.time() + 120
        while len(state.recordings) < len(chosen) and time.time() < deadline:
            time.sleep(1.0)
            state = v.client.get_state()
        shown = {r.store_id.rpartition(":")[2]: r for r in state.recordings}
        for rid, path in chosen.items():
            if rid not in shown:
                problems.append(f"together: {path.name} (recording {rid!r}) is not among the viewer's recordings")
                continue
            v.client.set_location(shown[rid].location)
            _pause(v, shown[rid])
            png = v.settle()
            tabs = _tabs(v.client.get_blueprint().blueprint)[2]
            want = OWN_TABS.get(path.resolve())
            if tabs != want:
                problems.append(f"together: {path.name} shows the tabs {tabs[:3]}… instead of its own {want[:3]}…")
            if shots and png:
                (logdir / f"together_{path.stem}.png").write_bytes(png)
            if png and _coloured_pixels(png, below_px=60) < MIN_PIXELS:
                problems.append(f"together: {path.name} shows nothing in its first tab")
    except Exception as exc:
        problems.append(f"together: the viewer failed ({type(exc).__name__}: {exc}); {v.log_tail()}")
    finally:
        v.close()
    return problems


def reused_views(path) -> list[str]:
    """A view or container placed twice: the viewer rejects the blueprint and shows its automatic
    layout, logging it only at some verbosity, so this is read from the blueprint itself."""
    from workbench.output.recording import blueprint_reused
    return [f"{pathlib.Path(path).name}: the blueprint places {k} more than once (the viewer rejects it)"
            for k in blueprint_reused(path)]


ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _log_problems(path, log_path) -> list[str]:
    """What the viewer's own log says went wrong: a panic, an error, a blueprint it rejected."""
    out = []
    try:
        lines = pathlib.Path(log_path).read_text(errors="replace").splitlines()
    except OSError:
        return out
    for ln in lines:
        ln = ANSI.sub("", ln)
        if "panicked" in ln or " ERROR " in ln or "blueprint::validation" in ln:
            out.append(f"{pathlib.Path(path).name}: viewer log: {ln.strip()[:200]}")
    return out


def _pause(v, rec):
    """The active recording's time cursor well into a run (the 3D scene, b's tip), paused."""
    tl = {t.name: t for t in rec.timelines}
    if "t" in tl and tl["t"].end is not None:
        v.client.set_time("t", duration=min(30000.0, tl["t"].end * 1e-9), play_state="paused")
    elif "epoch" in tl and tl["epoch"].end is not None:
        v.client.set_time("epoch", timestamp=tl["epoch"].end * 1e-9, play_state="paused")


def _walk_tabs(v, state, path, shots, logdir) -> list[str]:
    """Show each top-level tab; the problems seen (viewer exit, errors, a blank tab)."""
    problems = []
    _pause(v, state.recordings[0])
    bp = v.client.get_blueprint().blueprint
    key, tabs, names = _tabs(bp)
    OWN_TABS[pathlib.Path(path).resolve()] = names
    seq = 0
    for i in range(max(1, len(tabs))):
        if tabs:
            d2 = copy.deepcopy(bp)
            d2[key]["ContainerBlueprint"]["active_tab"] = tabs[i]
            v.client.set_blueprint(d2, of="recording")
        png = v.settle()
        label = names[i] if tabs else "layout"
        if not v.alive():
            problems.append(f"{path.name}: the viewer exited on tab {label!r}: {v.log_tail()}")
            break
        if shots and png:
            safe = "".join(ch if ch.isalnum() else "_" for ch in str(label))[:40]
            (logdir / f"{path.stem}_{i}_{safe}.png").write_bytes(png)
        if png and _coloured_pixels(png) < MIN_PIXELS:
            problems.append(f"{path.name}: tab {label!r} shows nothing")
        for view in v.client.get_state().views:
            for r in view.reports:
                if r.severity == "error":
                    problems.append(f"{path.name}: tab {label!r}, view {view.name!r}: {r.summary}")
        logs = v.client.get_logs(after_sequence=seq)
        for e in logs:
            seq = max(seq, e.sequence)
            if e.level == "ERROR" or "blueprint" in e.target:   # e.g. "has broken references"
                problems.append(f"{path.name}: viewer {e.level} on tab {label!r}: {e.message[:200]}")
    return problems


def empty_views(path) -> list[str]:
    """Views of the embedded blueprint that would show nothing: their query matches no entity
    with data, or their overrides hide every series of the entities it matches."""
    import rerun as rr
    from workbench.output.recording import blueprint_views
    reader = rr.chunk.RrdReader(str(path))
    entities = set()
    for chunk in reader.stream():
        entities.add("/" + str(chunk.entity_path).strip("/"))
    out = []
    for v in blueprint_views(path):
        origin = "/" + v["origin"].strip("/")
        rules = v["contents"] or ["+ $origin/**"]
        inc, exc = [], []
        for r in rules:
            sign, pat = r.split(" ", 1) if " " in r else ("+", r)
            pat = pat.replace("$origin", origin.rstrip("/") or "/")
            pat = "/" + pat.strip().strip("/")
            (inc if sign.strip() == "+" else exc).append(pat)

        def match(e, pats):
            for pt in pats:
                if pt.endswith("/**"):
                    base = pt[:-3].rstrip("/") or "/"
                    if base == "/" or e == base or e.startswith(base + "/"):
                        return True
                elif e == pt:
                    return True
            return False
        hit = [e for e in entities if match(e, inc) and not match(e, exc)]
        if not hit:
            out.append(f"{pathlib.Path(path).name}: view {v['name']!r} ({v['class']}) matches no entity")
            continue
        vis = {("/" + k.strip("/")): flags for k, flags in v["visible"].items()}
        if vis and all(not any(vis.get(e, [True])) for e in hit):
            out.append(f"{pathlib.Path(path).name}: view {v['name']!r} hides every series")
    return out


def _probe(tmp: pathlib.Path):
    """Raise ViewerUnavailable when the viewer cannot show even a trivial recording here."""
    import numpy as np
    import rerun as rr
    p = tmp / "probe.rrd"
    with rr.RecordingStream("viewer_check_probe", recording_id="probe") as rec:
        rec.save(str(p))
        rec.send_columns("x", indexes=[rr.TimeColumn("t", duration=np.arange(10.0))],
                         columns=rr.Scalars.columns(scalars=np.sin(np.arange(10.0))))
    v = Viewer([p], tmp / "probe.viewer.log")
    try:
        v.connect()
        if v.settle(maxwait=30) is None:
            raise ViewerUnavailable("the viewer gives no screenshot")
    finally:
        v.close()


def make_all(out: pathlib.Path) -> list[pathlib.Path]:
    """Write every kind of recording the project writes into ``out``: reproduce, run, atmosphere,
    momentum, campaign, and the notebooks (quick, viewer off); returns the .rrd files."""
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    py = sys.executable
    cmds = [
        [py, "-m", "workbench", "reproduce", "--out", str(out / "reproduce"), "--no-figures", "--no-sweep"],
        [py, "-m", "workbench", "run", "--orbit", "I", "--mode", "orbital", "--signs", "1", "-1",
         "--duration", "12000", "--out", str(out / "run" / "run.rrd")],
        [py, "-m", "workbench", "atmosphere", "--out", str(out / "atmosphere")],
        # the momentum layout (managed against unmanaged), short: 0.3 days, ~5 revolutions
        [py, "-m", "workbench", "momentum", "--days", "0.3", "--out", str(out / "momentum")],
        [py, "-m", "workbench", "campaign", "--from", "2004-02-10", "--to", "2004-02-20", "--every", "5d",
         "--serial", "--no-figures", "--out", str(out / "campaign")],
    ]
    for c in cmds:
        print("viewer check: writing", " ".join(c[2:5]), "…", flush=True)
        subprocess.run(c, check=True, env=env, cwd=REPO, stdout=subprocess.DEVNULL)
    nbs = sorted((REPO / "notebooks").glob("*.ipynb"))
    if nbs:
        import nbformat
        from nbclient import NotebookClient
        nb_out = out / "notebooks"
        nb_out.mkdir(parents=True, exist_ok=True)
        os.environ.update({"WORKBENCH_RECORDINGS": str(nb_out), "WORKBENCH_QUICK": "1", "WORKBENCH_VIEWER": "off"})
        for p in nbs:
            print("viewer check: running", p.name, "…", flush=True)
            nb = nbformat.read(p, as_version=4)
            NotebookClient(nb, timeout=900, kernel_name="python3",
                           resources={"metadata": {"path": str(p.parent)}}).execute()
    return sorted(out.rglob("*.rrd"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="*", type=pathlib.Path)
    ap.add_argument("--make", type=pathlib.Path, help="write every kind of the project's recordings here first")
    ap.add_argument("--shots", type=pathlib.Path, help="keep a PNG of every tab here")
    args = ap.parse_args(argv)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="viewer_check_"))
    try:
        _probe(tmp)
    except (ViewerUnavailable, ImportError, RuntimeError) as exc:
        print(f"viewer check skipped: the headless viewer cannot run here ({exc}); "
              "on Debian `apt-get install mesa-vulkan-drivers` gives it a software Vulkan driver")
        return 0
    files = list(args.files)
    if args.make:
        files += make_all(args.make)
    if not files:
        ap.error("no recordings to check")
    t0, bad = time.perf_counter(), []
    for f in files:
        t1 = time.perf_counter()
        problems = check_file(f, args.shots)
        bad += problems
        print(f"viewer check: {f} {'ok' if not problems else 'FAILED'} ({time.perf_counter() - t1:.0f} s)", flush=True)
        for p in problems:
            print("   ", p, flush=True)
    if len(files) > 1 and not bad:
        t1 = time.perf_counter()
        problems = check_together(files, args.shots)
        bad += problems
        print(f"viewer check: the {len(files)} files together {'ok' if not problems else 'FAILED'} "
              f"({time.perf_counter() - t1:.0f} s)", flush=True)
        for p in problems:
            print("   ", p, flush=True)
    print(f"viewer check: {len(files)} recordings, {len(bad)} problems, {time.perf_counter() - t0:.0f} s")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

"""Write-then-rename, so an interrupted or failed write never leaves a corrupt file under the
final name and never destroys the previous file.

Temporaries are named ``.<name>.<pid>.tmp`` beside their target; one left by a process that was
killed (SIGKILL, power loss) is removed by ``remove_stale_temporaries`` at the next run.
Output paths are checked before any work (``check_output_file``, ``check_output_folder``).
"""
from __future__ import annotations

import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

TMP_PATTERN = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.tmp$")


def temporary_name(path, kind="tmp") -> Path:
    """The temporary beside ``path`` that this process uses: ``.<name>.<pid>.<kind>``."""
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.{kind}")


def discard(tmp: Path):
    """Remove a temporary file or folder; never raises (a read-only or vanished folder must not
    mask the exception that is already on its way)."""
    try:
        if tmp.is_dir() and not tmp.is_symlink():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)
    except OSError:
        pass


@contextmanager
def atomic_target(path):
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on error it goes."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        discard(tmp)
        raise


def write_text(path, text: str) -> Path:
    with atomic_target(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    except OverflowError:
        return False
    return True


def remove_stale_temporaries(folder) -> list[Path]:
    """Remove ``.<name>.<pid>.tmp`` files and folders in ``folder`` whose process is gone
    (left by a killed run); returns what was removed.  Live processes' temporaries stay."""
    folder = Path(folder)
    removed = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for p in entries:
        m = TMP_PATTERN.match(p.name)
        if m and not _alive(int(m["pid"])):
            discard(p)
            if not p.exists():
                removed.append(p)
    return removed


# --- output paths, checked before any work -------------------------------------------------------
class BadOutput(ValueError):
    """An output path that cannot be written; raised before any work is done."""


def nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_writable_folder(option, value, folder: Path):
    anc = nearest_existing(folder)
    if not anc.is_dir():
        raise BadOutput(f"{option}={value}: {anc} is a file, not a folder")
    try:
        with tempfile.TemporaryFile(dir=anc):
            pass
    except OSError as exc:
        raise BadOutput(f"{option}={value}: cannot write in {anc} ({exc.strerror or exc})") from None


def check_output_file(option, value):
    """A file to be written: not an existing folder, inside a folder that exists or can be made
    and is writable."""
    path = Path(value)
    if path.is_dir():
        raise BadOutput(f"{option}={value} is an existing folder; give a file name inside it "
                        f"(e.g. {path / 'my_run'}{Path(value).suffix or ''})")
    _check_writable_folder(option, value, path.parent)
    return path


def check_output_folder(option, value):
    """A folder to be written into: not an existing file; it or its nearest ancestor writable."""
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise BadOutput(f"{option}={value} is an existing file; give a folder")
    _check_writable_folder(option, value, path if path.exists() else path.parent)
    return path

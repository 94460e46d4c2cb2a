"""Write-then-rename, so an interrupted or failed write never leaves a corrupt file under the
final name and never destroys the previous file.

Temporaries are named ``.<name>.<pid>.tmp`` beside their target; one left by a process that was
killed (SIGKILL, power loss) is removed by ``remove_stale_temporaries`` at the next run.
"""
from __future__ import annotations

import os
import re
import shutil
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

"""Child processes and temporary directories that do not outlive the runner.

A runner killed with SIGKILL cannot stop its ``vtopa-scenario`` children or
remove its temporary directories.  So each child asks the kernel to kill it
when its parent dies (Linux ``PR_SET_PDEATHSIG``), and each temporary
directory carries its owner's pid in its name (``vtopa-<tag>-<pid>-*``), so
that the next start removes the ones whose owner is gone.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import re
import shutil
import signal
import tempfile
from pathlib import Path
from typing import Callable, Iterator

PR_SET_PDEATHSIG = 1
_LIBC = None
if os.uname().sysname == "Linux":
    try:
        _LIBC = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        _LIBC = None

#: ``vtopa-<tag>-<owner pid>-<random>``: the directories this module makes.
_WORK_DIR = re.compile(r"vtopa-[A-Za-z0-9]+-(\d+)-[A-Za-z0-9_]+")


def die_with_parent() -> Callable[[], None] | None:
    """A ``preexec_fn`` making the child get SIGKILL when this process dies
    (None off Linux).  It also exits at once if the parent died before the
    call took effect."""
    if _LIBC is None:
        return None
    parent = os.getpid()
    prctl = _LIBC.prctl

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:
            os._exit(137)

    return preexec


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_work_dirs(root: str | Path | None = None) -> list[Path]:
    """Remove ``vtopa-<tag>-<pid>-*`` directories in ``root`` (default: the temp
    directory) whose owner pid is dead; the ones removed."""
    base = Path(root or tempfile.gettempdir())
    removed = []
    try:
        entries = list(base.iterdir())
    except OSError:
        return removed
    for path in entries:
        m = _WORK_DIR.fullmatch(path.name)
        if not m or int(m.group(1)) == os.getpid() or _alive(int(m.group(1))):
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


_cleaned = False


def clean_once() -> None:
    """clean_stale_work_dirs once per process (each worker of a cluster, too)."""
    global _cleaned
    if not _cleaned:
        _cleaned = True
        clean_stale_work_dirs()


@contextlib.contextmanager
def work_dir(tag: str) -> Iterator[Path]:
    """A private temporary directory named for its owner; removed on exit."""
    clean_once()
    path = Path(tempfile.mkdtemp(prefix=f"vtopa-{tag}-{os.getpid()}-"))
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)

"""Atomic file writes with the standard library only.

``harness.ns3_install`` runs while ``setup.sh`` is still installing the
project's requirements beside it, so what it imports may need nothing
beyond the standard library; the result store (``harness.store``) and the
benchmarks use the same writer.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def current_umask() -> int:
    """The process umask (read without changing it for long: set and restore)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: Mode of files written here: what open() would give under the umask
#: (mkstemp alone gives 0600, which hides results from the group).
FILE_MODE = 0o666 & ~current_umask()


def write_text_atomic(path: Path, text: str) -> None:
    """``text`` into ``path`` via a uniquely named temporary file in the same
    directory: a reader sees the old file or the new one, never half, and
    two writers at once (two ``./vtopa`` commands) never share a temporary
    file (a fixed ``.tmp`` name made the second one's rename fail)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, FILE_MODE)
        with os.fdopen(fd, "w", newline="") as out:
            out.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise

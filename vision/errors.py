"""One exception type for everything a user can get wrong with an image set.

Each message names the file, the field when there is one, and the fix, so a
user can repair the input without reading the code.
"""
from __future__ import annotations

from pathlib import Path


class VisionError(Exception):
    """Bad input to the vision stage (views.json, images, options)."""

    def __init__(self, file: str | Path | None, problem: str, fix: str = "",
                 field: str | None = None) -> None:
        self.file = str(file) if file is not None else None
        self.field = field
        self.problem = problem
        self.fix = fix
        where = self.file or "<input>"
        if field:
            where += f": field '{field}'"
        msg = f"{where}: {problem}"
        if fix:
            msg += f" (fix: {fix})"
        super().__init__(msg)


class BackendUnavailable(VisionError):
    """An optional detection backend lacks its package, weights or key."""

"""The result store of a campaign: one file per run, named by its key.

    <out>/runs/<key>.json       the run result (vtopa-result/1), complete or absent
    <out>/specs/<key>.json      the run spec it came from
    <out>/failures/<key>.json   a run that failed twice: its stderr and attempts

Every file is written to a temporary name and renamed, so an interrupted
campaign never leaves a half-written result, and "what is missing" is just
the keys without a result file.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to ``path`` via a temporary file in the same directory."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as handle:
            json.dump(data, handle, indent=2, allow_nan=False)
            handle.write("\n")
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class ResultStore:
    """Results of one campaign directory, indexed by run key."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.runs = self.root / "runs"
        self.specs = self.root / "specs"
        self.failures = self.root / "failures"

    def result_path(self, key: str) -> Path:
        return self.runs / f"{key}.json"

    def has_result(self, key: str) -> bool:
        return self.result_path(key).is_file()

    def load_result(self, key: str) -> dict[str, Any]:
        return json.loads(self.result_path(key).read_text())

    def save_spec(self, key: str, spec: dict[str, Any]) -> Path:
        path = self.specs / f"{key}.json"
        if not path.is_file():
            write_json_atomic(path, spec)
        return path

    def save_result(self, key: str, result: dict[str, Any]) -> None:
        write_json_atomic(self.result_path(key), result)
        (self.failures / f"{key}.json").unlink(missing_ok=True)

    def save_failure(self, key: str, failure: dict[str, Any]) -> None:
        write_json_atomic(self.failures / f"{key}.json", failure)

    def load_failure(self, key: str) -> dict[str, Any] | None:
        path = self.failures / f"{key}.json"
        return json.loads(path.read_text()) if path.is_file() else None

    def stale_keys(self, keep: set[str]) -> list[str]:
        """Stored keys (runs, specs, failures) that ``keep`` does not name: results of an
        older simulator or of parameters the campaign no longer has."""
        found = {p.stem for d in (self.runs, self.specs, self.failures) if d.is_dir()
                 for p in d.glob("*.json")}
        return sorted(found - keep)

    def prune(self, keep: set[str]) -> int:
        """Delete every stored file whose key is not in ``keep``; the number of keys removed."""
        stale = self.stale_keys(keep)
        for key in stale:
            for d in (self.runs, self.specs, self.failures):
                (d / f"{key}.json").unlink(missing_ok=True)
        return len(stale)


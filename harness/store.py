"""The result store of a campaign: one file per run, named by its key.

    <out>/runs/<key>.json       the run result (vtopa-result/1), complete or absent
    <out>/specs/<key>.json      the run spec it came from
    <out>/failures/<key>.json   a run that failed twice: its stderr and attempts
    <out>/quarantine/           stored files that failed verification, kept for a look
    <out>/.lock                 held (flock) by the one runner using this directory

Every file is written to a temporary name and renamed, so an interrupted
campaign never leaves a half-written result, and "what is missing" is just
the keys without a valid result file.  Each result carries a ``checksum``
(sha256 of its key and its canonical JSON); a result that is truncated, not
JSON, of another format, a symlink, or whose checksum does not match is
moved to ``quarantine/`` and counts as missing, so the next campaign re-runs
it instead of crashing or aggregating an edited number.
"""

from __future__ import annotations

import datetime as dt
import errno
import fcntl
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, TextIO

from .atomic import FILE_MODE
from .campaign import CampaignError

RESULT_FORMAT = "vtopa-result/1"
CHECKSUM_FIELD = "checksum"
LOCK_FILE = ".lock"


class StoreError(CampaignError):
    """The output directory cannot be used (read-only, full, locked, or a path
    that would leave it); the message names the path and the fix."""


def _oserror(path: Path, exc: OSError, doing: str) -> StoreError:
    """A clear message for a failed write: read-only and full disks named as such."""
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        fix = "the directory is not writable; fix its permissions or choose another --out"
    elif exc.errno in (errno.ENOSPC, errno.EDQUOT):
        fix = ("the disk is full; free space and run the same command again (finished runs "
               "are kept)")
    else:
        fix = "check the path and run the same command again"
    return StoreError(f"{path}: cannot {doing} ({exc.strerror or exc}); {fix}")


def inside(root: Path, path: Path) -> Path:
    """``path`` if it resolves inside ``root``, else a StoreError: no name in a
    campaign, scene or case may make the store write elsewhere."""
    base = Path(root).resolve()
    target = Path(path).resolve()
    if target != base and base not in target.parents:
        raise StoreError(f"{path}: resolves to {target}, outside the output directory {base}; "
                         "a name with '/', '..' or an absolute path cannot name a file "
                         "(use letters, digits, . _ + -)")
    return Path(path)


def write_json_atomic(path: Path, data: Any, root: Path | None = None) -> None:
    """Write JSON to ``path`` via a temporary file in the same directory.

    root: if given, refuse a ``path`` that resolves outside it.  OSErrors
    (read-only, full disk) become StoreErrors naming the path; the target is
    then unchanged (old content or absent), never half-written.
    """
    path = Path(path)
    if root is not None:
        inside(root, path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise _oserror(path, exc, "write") from exc
    try:
        os.fchmod(fd, FILE_MODE)
        with os.fdopen(fd, "w") as handle:
            json.dump(data, handle, indent=2, allow_nan=False)
            handle.write("\n")
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise _oserror(path, exc, "write") from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def checksum(key: str, result: dict[str, Any]) -> str:
    """sha256 of the key and the result without its checksum: a result copied to
    another key's file, or with one number edited, no longer matches."""
    body = {k: v for k, v in result.items() if k != CHECKSUM_FIELD}
    return "sha256:" + hashlib.sha256(_canonical({"key": key, "result": body}).encode()).hexdigest()


def _read_json(path: Path) -> Any:
    """The JSON document at ``path``; ValueError for any content that is not one
    (truncated, not UTF-8, nested too deeply)."""
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, RecursionError) as exc:
        raise ValueError(f"not readable JSON ({type(exc).__name__})") from exc


def result_problem(key: str, path: Path) -> str | None:
    """Why the stored result at ``path`` cannot be used, or None if it can."""
    if path.is_symlink():
        return "is a symbolic link (the store writes regular files only)"
    if not path.is_file():
        return "is not a regular file"
    try:
        data = _read_json(path)
    except (OSError, ValueError) as exc:
        return f"is not valid JSON ({exc})"
    if not isinstance(data, dict) or data.get("format") != RESULT_FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        return f"is not a {RESULT_FORMAT} document (format {got!r})"
    for field in ("ues", "aggregate", "uav"):
        if field not in data:
            return f"lacks the field {field!r}"
    stored = data.get(CHECKSUM_FIELD)
    if stored is not None and stored != checksum(key, data):
        return "does not match its checksum (edited or corrupted)"
    return None


class ResultStore:
    """Results of one campaign directory, indexed by run key.

    log: where notes go (a quarantined file, a legacy result); default: none.
    """

    def __init__(self, root: str | Path, log: Callable[[str], None] | None = None):
        self.root = Path(root)
        self.runs = self.root / "runs"
        self.specs = self.root / "specs"
        self.failures = self.root / "failures"
        self.quarantine_dir = self.root / "quarantine"
        self.log = log or (lambda message: None)
        self._verified: set[str] = set()
        self._lock: TextIO | None = None

    # -- paths and locking ------------------------------------------------

    def result_path(self, key: str) -> Path:
        return inside(self.root, self.runs / f"{key}.json")

    def check_writable(self) -> None:
        """Fail early, before any simulation, if the directory cannot be written."""
        probe = self.root / ".write-test"
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            probe.write_text("")
            probe.unlink()
        except OSError as exc:
            raise _oserror(self.root, exc, "write to the output directory") from exc

    def lock(self) -> None:
        """Take ``<out>/.lock`` (flock), or a StoreError naming the runner that holds it:
        two runners on one directory would both execute every missing run."""
        self.check_writable()
        path = self.root / LOCK_FILE
        try:  # O_NOFOLLOW: a planted symlink must not make us write elsewhere
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, FILE_MODE)
        except OSError as exc:
            raise _oserror(path, exc, "open the lock file (remove it if it is a link)") from exc
        handle = os.fdopen(fd, "r+")
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            owner = handle.read().strip() or "unknown"
            handle.close()
            raise StoreError(f"{self.root}: another runner (pid {owner}) is using this output "
                             "directory; wait for it to finish, or choose another --out") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        self._lock = handle

    def unlock(self) -> None:
        if self._lock is not None:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_UN)
            self._lock.close()
            self._lock = None

    def __enter__(self) -> "ResultStore":
        self.lock()
        return self

    def __exit__(self, *exc: object) -> None:
        self.unlock()

    # -- results ----------------------------------------------------------

    def quarantine(self, path: Path, why: str) -> None:
        """Move a stored file that failed verification aside (never delete it)."""
        stamp = dt.datetime.now().strftime("%Y%m%dT%H%M%S")
        target = inside(self.root, self.quarantine_dir / f"{path.parent.name}-{path.name}.{stamp}.{os.getpid()}")
        try:
            self.quarantine_dir.mkdir(parents=True, exist_ok=True)
            os.replace(path, target)
        except OSError as exc:
            raise _oserror(path, exc, "move a corrupted file to quarantine") from exc
        self.log(f"note: {path} {why}; moved to {target}, the run will be executed again")

    def has_result(self, key: str) -> bool:
        """True if a valid result is stored; an invalid one is quarantined (then False)."""
        if key in self._verified:
            return True
        path = self.result_path(key)
        if not os.path.lexists(path):
            return False
        problem = result_problem(key, path)
        if problem is not None:
            self.quarantine(path, problem)
            return False
        self._verified.add(key)
        return True

    def load_result(self, key: str) -> dict[str, Any]:
        """The stored result (verified by :meth:`has_result`), without its checksum."""
        if not self.has_result(key):
            raise StoreError(f"{self.result_path(key)}: no valid result stored; run the campaign "
                             "again to execute it")
        data = _read_json(self.result_path(key))
        data.pop(CHECKSUM_FIELD, None)
        return data

    def save_spec(self, key: str, spec: dict[str, Any]) -> Path:
        path = inside(self.root, self.specs / f"{key}.json")
        if path.is_symlink() or (os.path.lexists(path) and not path.is_file()):
            self.quarantine(path, "is not a regular file")
        if not path.is_file():
            write_json_atomic(path, spec, self.root)
        return path

    def save_result(self, key: str, result: dict[str, Any]) -> None:
        path = self.result_path(key)
        if os.path.lexists(path) and (path.is_symlink() or not path.is_file()):
            self.quarantine(path, "is not a regular file")
        body = {k: v for k, v in result.items() if k != CHECKSUM_FIELD}
        write_json_atomic(path, {**body, CHECKSUM_FIELD: checksum(key, body)}, self.root)
        self._verified.add(key)
        (self.failures / f"{key}.json").unlink(missing_ok=True)

    def save_failure(self, key: str, failure: dict[str, Any]) -> None:
        write_json_atomic(self.failures / f"{key}.json", failure, self.root)

    def load_failure(self, key: str) -> dict[str, Any] | None:
        """The failure record, or None (an unreadable record is quarantined)."""
        path = inside(self.root, self.failures / f"{key}.json")
        if not os.path.lexists(path):
            return None
        try:
            if path.is_symlink() or not path.is_file():
                raise ValueError("is not a regular file")
            data = _read_json(path)
            if not isinstance(data, dict):
                raise ValueError("is not a JSON object")
            return data
        except (OSError, ValueError) as exc:
            self.quarantine(path, f"is not a valid failure record ({exc})")
            return None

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

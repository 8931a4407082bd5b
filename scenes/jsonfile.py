"""Reading a JSON input file so that every way it can be bad is a message.

Input files are typed by hand or exported by other tools: they may be
unreadable, huge, not UTF-8, not JSON, or nested thousands of levels deep.
Each of those is turned into one error naming the file and the fix, instead
of an OSError, UnicodeDecodeError, JSONDecodeError or RecursionError.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

#: Largest input file read (bytes): a scene at the documented limits is far smaller.
MAX_FILE_BYTES = 64 * 1024 * 1024
#: Deepest nesting of lists and objects accepted (a scene needs 4).
MAX_NESTING = 64


def nesting_depth(data: Any, limit: int = MAX_NESTING) -> int:
    """Depth of nested lists/objects (a scalar is 0), counted up to ``limit + 1``
    without recursion, so a hostile document cannot exhaust the stack."""
    deepest = 0
    stack = [(data, 1)] if isinstance(data, (list, dict)) else []
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        if deepest > limit:
            return deepest
        children = node.values() if isinstance(node, dict) else node
        stack.extend((c, depth + 1) for c in children if isinstance(c, (list, dict)))
    return deepest


def decode_json(raw: bytes, label: str, fail: Callable[[str], Exception]) -> Any:
    """Parse ``raw`` bytes as UTF-8 JSON; ``fail(message)`` builds the error raised."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail(f"{label}: byte {exc.start}: not UTF-8 text ({exc.reason}); save the file "
                   "as UTF-8") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise fail(f"{label}: line {exc.lineno} column {exc.colno}: not valid JSON "
                   f"({exc.msg})") from None
    except RecursionError:
        raise fail(f"{label}: nested too deeply to read; a valid file nests lists and "
                   f"objects at most {MAX_NESTING} levels") from None
    if nesting_depth(data) > MAX_NESTING:
        raise fail(f"{label}: nested more than {MAX_NESTING} levels deep; a valid file "
                   "needs a handful")
    return data


def read_json(path: str | Path, what: str, fail: Callable[[str], Exception],
              max_bytes: int = MAX_FILE_BYTES, label: str | None = None) -> Any:
    """The JSON document in ``path`` (a ``what`` file, e.g. "scene"), or ``fail(message)``;
    ``label`` names the file in messages (default: the path)."""
    label = label or str(path)
    p = Path(path)
    try:
        is_dir, size = p.is_dir(), p.stat().st_size
    except OSError as exc:
        raise fail(f"{label}: cannot read the {what} file: {exc.strerror or exc}") from None
    except ValueError:  # a NUL byte in the path
        raise fail(f"{label[:200]!r}: not a usable path (it holds a NUL byte); give the path of a "
                   f"{what} file") from None
    if is_dir:
        raise fail(f"{label}: is a directory; give the path of a {what} file")
    if size > max_bytes:
        raise fail(f"{label}: {size} bytes is larger than the {max_bytes} bytes a {what} "
                   "file may have (docs/limits.md)")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise fail(f"{label}: cannot read the {what} file: {exc.strerror or exc}") from None
    return decode_json(raw, label, fail)

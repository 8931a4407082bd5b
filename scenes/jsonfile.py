"""Reading a JSON input file so that every way it can be bad is a message.

Input files are typed by hand or exported by other tools: they may be
unreadable, huge, not UTF-8, not JSON, or nested thousands of levels deep.
Each of those is turned into one error naming the file and the fix, instead
of an OSError, UnicodeDecodeError, JSONDecodeError or RecursionError.
"""

from __future__ import annotations

import json
import math
import re
import stat
from pathlib import Path
from typing import Any, Callable, Mapping

from .schema import printable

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


class _Refused(ValueError):
    """Raised by the parser hooks: a document JSON allows but an input must not hold."""

    def __init__(self, field: str | None, problem: str) -> None:
        super().__init__(problem)
        self.field, self.problem = field, problem


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """An object whose keys are all different: with a key twice, which value
    counts is up to the reader (the C++ one refuses it too)."""
    seen: set[str] = set()
    for key, _ in pairs:
        if key in seen:
            raise _Refused(printable(key[:60]), "duplicated key; name each field once in an object")
        seen.add(key)
    return dict(pairs)


def _no_constant(name: str) -> Any:
    raise _Refused(None, f"{name} is not a JSON number; every value must be a finite number "
                         "(NaN and Infinity are not allowed)")


def _finite_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise _Refused(None, f"{text[:30]} is beyond the double range; give a finite number")
    return x


_LITERAL = re.compile(r'(?<![\w".])(NaN|-?Infinity|-?[0-9][0-9.]*[eE][+-]?[0-9]{3,})(?![\w"])')
_SURROGATE = re.compile(r"\\u[dD][89a-fA-F]")
_KEY = re.compile(r'"((?:[^"\\]|\\.){0,60})"\s*:')


def _field_of(text: str, exc: _Refused) -> str:
    """The key an offending value follows (best effort), or "(top level)"."""
    if exc.field is not None:
        return exc.field
    m = _LITERAL.search(text)
    keys = _KEY.findall(text[: m.start()]) if m else []
    return keys[-1] if keys else "(top level)"


def decode_json(raw: bytes, label: str, fail: Callable[[str], Exception]) -> Any:
    """Parse ``raw`` bytes as UTF-8 JSON (a byte-order mark is skipped, as the C++
    reader skips it); ``fail(message)`` builds the error raised.  Duplicated keys,
    NaN, Infinity and numbers beyond the double range are refused."""
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise fail(f"{label}: byte {exc.start}: not UTF-8 text ({exc.reason}); save the file "
                   "as UTF-8") from None
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys, parse_constant=_no_constant,
                          parse_float=_finite_float)
    except _Refused as exc:
        raise fail(f"{label}: {_field_of(text, exc)}: {exc.problem}") from None
    except json.JSONDecodeError as exc:
        raise fail(f"{label}: line {exc.lineno} column {exc.colno}: not valid JSON "
                   f"({exc.msg})") from None
    except RecursionError:
        raise fail(f"{label}: nested too deeply to read; a valid file nests lists and "
                   f"objects at most {MAX_NESTING} levels") from None
    if nesting_depth(data) > MAX_NESTING:
        raise fail(f"{label}: nested more than {MAX_NESTING} levels deep; a valid file "
                   "needs a handful")
    if _SURROGATE.search(text):
        try:
            json.dumps(data, ensure_ascii=False).encode("utf-8")
        except UnicodeEncodeError as exc:
            raise fail(f"{label}: a string holds the lone surrogate "
                       f"\\u{ord(exc.object[exc.start]):04x}, which is not a character; "
                       "write the character itself or a surrogate pair") from None
    return data


def read_json(path: str | Path, what: str, fail: Callable[[str], Exception],
              max_bytes: int = MAX_FILE_BYTES, label: str | None = None) -> Any:
    """The JSON document in ``path`` (a ``what`` file, e.g. "scene"), or ``fail(message)``;
    ``label`` names the file in messages (default: the path)."""
    label = label or str(path)
    p = Path(path)
    try:
        st = p.stat()
        is_dir, size = stat.S_ISDIR(st.st_mode), st.st_size
    except OSError as exc:
        raise fail(f"{label}: cannot read the {what} file: {exc.strerror or exc}") from None
    except ValueError:  # a NUL byte in the path
        raise fail(f"{label[:200]!r}: not a usable path (it holds a NUL byte); give the path of a "
                   f"{what} file") from None
    if is_dir:
        raise fail(f"{label}: is a directory; give the path of a {what} file")
    if not stat.S_ISREG(st.st_mode):
        raise fail(f"{label}: is not a regular file (a device or a pipe); give the path of a {what} file")
    if size > max_bytes:
        raise fail(f"{label}: {size} bytes is larger than the {max_bytes} bytes a {what} "
                   "file may have (docs/limits.md)")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise fail(f"{label}: cannot read the {what} file: {exc.strerror or exc}") from None
    return decode_json(raw, label, fail)


def read_object(source: "str | Path | Mapping[str, Any]", what: str,
                error: Callable[[str], Exception], default_label: str,
                label: str | None = None
                ) -> "tuple[Mapping[str, Any], str, Path | None, Callable[[str, str], Exception]]":
    """A JSON object given as a file or as an already-read mapping (a spec).

    Returns (document, label, the file's folder or None for a mapping, fail) where
    ``fail(field, problem)`` builds ``error("<label>: <field>: <problem>")``; a
    document that is not an object is refused here, naming the file."""
    if isinstance(source, Mapping):
        doc, label, folder = source, label or default_label, None
    else:
        label = label or str(source)
        folder = Path(source).resolve().parent
        doc = read_json(source, what, error, label=label)

    def fail(field_name: str, problem: str) -> Exception:
        return error(f"{label}: {field_name}: {problem}")

    if not isinstance(doc, Mapping):
        raise fail("(top level)", f"expected a JSON object, got {type(doc).__name__}")
    return doc, label, folder, fail

"""Checks driven by a schema file (scenes/scene-schema.json, harness/run-schema.json).

The C++ scenario program compiles the same files in (ns3-scripts/scenario/
input-schema.cc) and words its messages the same way, so an input is
refused by both or by neither, for the same field.  A schema has
``fields`` (per object: ``required`` and ``optional`` names; any other name
is refused) and, for the run spec, ``values`` (per field: type, range,
``what`` it is, default); see the note in harness/run-schema.json.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable

#: fail(field, problem) -> the exception to raise.
Fail = Callable[[str, str], Exception]


def load_schema(path: Path) -> dict[str, Any]:
    """A schema file as a dict."""
    return json.loads(path.read_text())


#: Characters a message shows escaped (as the C++ reader does): control characters,
#: line and paragraph separators, bidirectional and byte-order marks, lone surrogates.
_UNSAFE = re.compile("[\x00-\x1f\x7f-\x9f\u200e\u200f\u2028\u2029\u202a-\u202e\u2066-\u2069"
                     "\ufeff\ud800-\udfff]")


def printable(text: str) -> str:
    """``text`` for a one-line message: what could break the line or reorder what a
    terminal shows is written as a \\uXXXX escape."""
    return _UNSAFE.sub(lambda m: f"\\u{ord(m.group()):04x}", text)


def kind(v: Any) -> str:
    """A JSON value's type in words, as the C++ reader says it."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, (list, tuple)):
        return "a list"
    return "an object"


def snippet(v: Any) -> str:
    """A value as JSON text, cut to 60 characters (as the C++ reader cuts it)."""
    try:
        text = json.dumps(v, ensure_ascii=False, separators=(",", ":"), allow_nan=True)
    except (TypeError, ValueError, RecursionError):
        text = repr(v)
    return printable(text if len(text) <= 60 else text[:57] + "...")


def check_fields(fields: Mapping[str, Any], level: str, obj: Mapping[str, Any], where: str,
                 fail: Fail, sep: str = ".") -> None:
    """Refuse an unknown field (a typo must not silently drop a part) and a missing one."""
    required, optional = fields[level]["required"], fields[level]["optional"]
    known = required + optional
    for key in obj:
        if key not in known:
            near = difflib.get_close_matches(str(key), known, n=1)
            hint = f" (a typo of {near[0]!r}?)" if near else ""
            raise fail(f"{where}{printable(str(key)[:60])}", f"unknown field{hint}; known fields here: "
                                                  f"{', '.join(known)}; fix the name or remove it")
    for key in required:
        if key not in obj:
            raise fail(f"{where}{key}", f"missing; add this field (required: {', '.join(required)})")
    for group in fields[level].get("one_of", []):
        given = [key for key in group if key in obj]
        if len(given) != 1:
            problem = "missing" if not given else "given together"
            raise fail(f"{where}{' / '.join(group)}", f"{problem}; give exactly one of {', '.join(group)}")


def _bound(x: float, integer: bool) -> str:
    return str(int(x)) if integer else f"{x:g}"


def check_number(desc: Mapping[str, Any], v: Any, field: str, fail: Fail) -> float:
    """A number (or integer) within the range ``desc`` gives, else ``fail``."""
    integer = desc["type"] == "integer"
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise fail(field, f"expected a number, got {kind(v)} {snippet(v)}")
    try:
        x = float(v)
    except OverflowError:                       # an int beyond the double range
        x = math.copysign(math.inf, v)
    if isinstance(v, float) and not math.isfinite(x):
        raise fail(field, "is not a finite number; give a finite value")
    if integer and math.isfinite(x) and x != math.floor(x):
        raise fail(field, f"expected an integer, got {snippet(v)}")
    what = desc.get("what", "the value")
    if "enum" in desc:
        if x not in desc["enum"]:
            raise fail(field, f"is {snippet(v)}; {what} must be one of: "
                              f"{', '.join(_bound(e, integer) for e in desc['enum'])}")
        return x
    if desc.get("or_zero") and x == 0:
        return x
    hi = desc["max"]
    if "above" in desc:
        if not desc["above"] < x <= hi:
            raise fail(field, f"is {snippet(v)}; {what} must be > {_bound(desc['above'], integer)} "
                              f"and at most {_bound(hi, integer)}")
    elif not desc["min"] <= x <= hi:
        zero = ", or 0" if desc.get("or_zero") else ""
        raise fail(field, f"is {snippet(v)}; {what} must be {'an integer ' if integer else ''}in "
                          f"[{_bound(desc['min'], integer)}, {_bound(hi, integer)}]{zero}")
    return x


def check_value(schema: Mapping[str, Any], desc: Mapping[str, Any], v: Any, field: str, fail: Fail) -> None:
    """``v`` has the type and range ``desc`` gives (objects checked field by field)."""
    t = desc["type"]
    if t == "any":
        return
    if t in ("number", "integer"):
        check_number(desc, v, field, fail)
    elif t in ("string", "format"):
        if not isinstance(v, str):
            raise fail(field, f"expected a string, got {kind(v)} {snippet(v)}")
        if "enum" in desc and v not in desc["enum"]:
            if t == "format":
                raise fail(field, f"unknown format {snippet(v)}; this program reads {desc['enum'][0]!r}")
            raise fail(field, f"is {snippet(v)}; {desc.get('what', 'it')} must be one of: "
                              f"{', '.join(desc['enum'])}")
    elif t == "point3":
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            raise fail(field, f"expected a list of 3 numbers [x, y, z], got {snippet(v)}")
        for k, c in enumerate(v):
            check_number({**desc, "type": "number"}, c, f"{field}[{k}]", fail)
    elif t == "object":
        if not isinstance(v, Mapping):
            raise fail(field, f"expected an object, got {kind(v)} {snippet(v)}")
        check_object(schema, desc["object"], v, f"{field}.", fail)
    elif t == "map":
        if not isinstance(v, Mapping):
            raise fail(field, f"expected an object {{\"UE id\": value, ...}}, got {kind(v)} {snippet(v)}")
        for key, item in v.items():
            check_value(schema, desc["values"], item, f"{field}.{printable(str(key)[:60])}", fail)
    elif t == "boolean":
        if not isinstance(v, bool):
            raise fail(field, f"expected true or false, got {kind(v)} {snippet(v)}")
    elif t == "list":
        if not isinstance(v, (list, tuple)):
            raise fail(field, f"expected a list, got {kind(v)} {snippet(v)}")
        if not desc["min_items"] <= len(v) <= desc["max_items"]:
            raise fail(field, f"has {len(v)} items; {desc.get('what', 'it')} must have {desc['min_items']} "
                              f"to {desc['max_items']}")
        for k, item in enumerate(v):
            check_value(schema, desc["item"], item, f"{field}[{k}]", fail)
    elif t == "scene":
        if not (isinstance(v, str) and v) and not isinstance(v, Mapping):
            raise fail(field, f"expected a path to a scene file or an inline scene object, got {kind(v)} "
                              f"{snippet(v)}")
    else:
        raise ValueError(f"schema: unknown type {t!r} of {field}")


def check_object(schema: Mapping[str, Any], level: str, obj: Mapping[str, Any], where: str, fail: Fail) -> None:
    """Every field of ``obj`` known, every required one present, each of its type and range."""
    check_fields(schema["fields"], level, obj, where, fail)
    values = schema["values"][level]
    for key, v in obj.items():
        check_value(schema, values[key], v, f"{where}{key}", fail)


def default(schema: Mapping[str, Any], level: str, field: str) -> Any:
    """The default of an optional field."""
    return schema["values"][level][field]["default"]

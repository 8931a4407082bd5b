"""Mutations of JSON documents for the fuzz suites (issue 14).

A careless or hostile user's edits: wrong types, huge, NaN and infinite
numbers, missing and unknown fields, typos, duplicates, deep nesting, names
with slashes and dots; and damaged bytes (truncated, not UTF-8, NUL, BOM).
"""

from __future__ import annotations

import copy
import json
from typing import Any

from hypothesis import strategies as st

WEIRD_NUMBERS = [0, -1, 1e308, -1e308, 1e-300, 2**63, 2**64 + 1, -(2**70), 1e999, float("nan"),
                 float("inf"), float("-inf"), -0.0, 0.5, 65586, 4294967297]
WEIRD_STRINGS = ["", ".", "..", "../../x", "/abs/dir/ABS", "x/../../../../elsewhere/CASE", "a b",
                 "é\u202e", "\x00", "C:\\x", "~", "$HOME", "x" * 10000, "vtopa-scene/9", "NaN"]


class Big:
    """A value built after the draw: Hypothesis prints drawn values, and printing
    a list nested 3000 levels deep exhausts its stack.  ``kind`` is "deep" or "long"."""

    def __init__(self, kind: str, n: int) -> None:
        self.kind, self.n = kind, n

    def __repr__(self) -> str:
        return f"Big({self.kind!r}, {self.n})"

    def build(self) -> Any:
        return _deep(self.n) if self.kind == "deep" else [[0, 0, 0]] * self.n


def weird_values() -> st.SearchStrategy[Any]:
    deep = st.integers(1, 3000).map(lambda n: Big("deep", n))
    return st.one_of(
        st.sampled_from(WEIRD_NUMBERS), st.sampled_from(WEIRD_STRINGS), st.none(), st.booleans(),
        st.integers(), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=30),
        st.just([]), st.just({}), st.lists(st.integers(), max_size=5),
        st.dictionaries(st.text(max_size=8), st.integers(), max_size=3), deep,
        st.integers(0, 3000).map(lambda n: Big("long", n)),
    )


def draw_weird(data: st.DataObject) -> Any:
    v = data.draw(weird_values())
    return v.build() if isinstance(v, Big) else v


def _deep(n: int) -> list:
    out: list = []
    for _ in range(n):
        out = [out]
    return out


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys and indices) into a JSON document, down to depth 12."""
    out = [prefix]
    if len(prefix) >= 12:
        return out
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node[:12]):
            out += _paths(v, prefix + (i,))
    return out


def _get(doc: Any, path: tuple) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _typo(key: str, data: st.DataObject) -> str:
    if len(key) < 2:
        return key + "x"
    i = data.draw(st.integers(0, len(key) - 2))
    return key[:i] + key[i + 1] + key[i] + key[i + 2:]


def mutate(doc: Any, data: st.DataObject, rounds: int = 3) -> Any:
    """1-3 random mutations of a JSON document (a deep copy)."""
    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.integers(1, rounds))):
        paths = _paths(doc)
        path = data.draw(st.sampled_from(paths))
        op = data.draw(st.sampled_from(["replace", "delete", "add", "typo", "duplicate", "wrap"]))
        if not path:
            if op == "replace":
                doc = draw_weird(data)
            continue
        parent, last = _get(doc, path[:-1]), path[-1]
        if op == "replace":
            parent[last] = draw_weird(data)
        elif op == "delete":
            del parent[last]
        elif op == "add" and isinstance(parent, dict):
            parent[data.draw(st.sampled_from(WEIRD_STRINGS + ["extra", "buidlings", "name"]))] = \
                draw_weird(data)
        elif op == "typo" and isinstance(parent, dict) and isinstance(last, str):
            parent[_typo(last, data)] = parent.pop(last)
        elif op == "duplicate" and isinstance(parent, list):
            parent.append(copy.copy(parent[last]))  # shallow: a deep value would exhaust the stack
        elif op == "wrap":
            parent[last] = [parent[last]]
    return doc


def to_bytes(doc: Any, data: st.DataObject) -> bytes:
    """The document as file bytes, sometimes damaged (truncated, not UTF-8)."""
    try:
        raw = json.dumps(doc, allow_nan=True).encode()
    except (ValueError, RecursionError):
        raw = b"[" * 5000
    damage = data.draw(st.sampled_from(["none", "none", "truncate", "utf8", "nul", "bom"]))
    if damage == "truncate":
        raw = raw[: data.draw(st.integers(0, max(0, len(raw) - 1)))]
    elif damage == "utf8":
        at = data.draw(st.integers(0, len(raw)))
        raw = raw[:at] + b"\xff\xfe\xc3" + raw[at:]
    elif damage == "nul":
        raw = raw.replace(b":", b":\x00", 1)
    elif damage == "bom":
        raw = b"\xef\xbb\xbf" + raw
    return raw

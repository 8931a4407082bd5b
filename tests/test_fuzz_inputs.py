"""Fuzzing of every input format's Python reader (issue 14).

Each test takes a valid document (scene, cases, campaign, run spec,
views.json), mutates it as a careless or hostile user would (wrong types,
huge, NaN and infinite numbers, missing and unknown fields, typos, deep
nesting, names with slashes and dots, truncated or non-UTF-8 bytes), and
checks that the reader either returns a valid object or raises the
project's own error type with a message naming the file, in bounded time;
never any other exception.

Budget: VTOPA_FUZZ_EXAMPLES per format (default 50, the CI budget); a long
run is ``VTOPA_FUZZ_EXAMPLES=5000 .venv/bin/python -m pytest
tests/test_fuzz_inputs.py -q`` (docs/limits.md).
"""

from __future__ import annotations

import copy
import datetime as dt
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.campaign import CampaignError, load_campaign, parse_campaign
from harness.runspec import SpecError, check_spec
from scenes import SCENES_DIR, SceneError, load_cases, load_scene

EXAMPLES = int(os.environ.get("VTOPA_FUZZ_EXAMPLES", "50"))
#: An input must be accepted or refused within this many seconds.
BOUND_S = 10.0
FUZZ = settings(max_examples=EXAMPLES, deadline=dt.timedelta(seconds=BOUND_S), derandomize=EXAMPLES <= 100,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.data_too_large, HealthCheck.filter_too_much],
                database=None)

PORTO = json.loads((SCENES_DIR / "porto.json").read_text())
CASES = json.loads((SCENES_DIR / "cases.json").read_text())

# -- mutations -------------------------------------------------------------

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


def expect(call, errors: tuple[type[Exception], ...], label: str, max_len: int | None = 5000) -> Any:
    """Run ``call``: a valid result, or one of ``errors`` naming ``label`` (in a
    message of at most ``max_len`` characters); in bounded time."""
    start = time.perf_counter()
    try:
        return call()
    except errors as exc:
        assert label in str(exc), f"the message does not name {label}: {str(exc)[:500]}"
        assert max_len is None or len(str(exc)) < max_len, "a message must stay readable"
    finally:
        assert time.perf_counter() - start < BOUND_S


# -- the formats -----------------------------------------------------------------

@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@FUZZ
@given(data=st.data())
def test_fuzz_scene_files(work, data):
    path = work / "scene.json"
    path.write_bytes(to_bytes(mutate(PORTO, data), data))
    scene = expect(lambda: load_scene(path), (SceneError,), str(path))
    if scene is not None:
        assert scene.to_dict()["format"] == "vtopa-scene/1"
        load_scene(scene.to_dict())


@FUZZ
@given(data=st.data())
def test_fuzz_cases_files(work, data):
    path = work / "cases.json"
    path.write_bytes(to_bytes(mutate(CASES, data), data))
    scene = load_scene(PORTO)
    cases = expect(lambda: load_cases(path, scene), (SceneError,), str(path))
    for case in (cases or {}).values():
        assert all(0.001 <= v <= 10000 for v in case.demands_mbps.values())


CAMPAIGN = {"format": "vtopa-campaign/1", "name": "fuzz", "scenes": ["porto.json"], "cases": ["A", "B"],
            "mcs": [[0, 0, 0, 0, 1, 1, 1, 1], {"UE1": 5}], "demands": [{"UE1": 20.0}],
            "positions": ["optimal", "left", {"name": "fixed", "at": [50, 50, 40]},
                          {"name": "higher", "from": "optimal", "offset": [0, 0, 5]},
                          {"name": "rl", "method": "rltopa", "options": {"episodes": 10}}],
            "offset_m": 10, "optimizer": {"method": "pso", "model": "paper", "seed": 0}, "runs": 3,
            "first_run": 1, "seed": 1, "duration_s": 2.0, "warmup_s": 1.0, "radio": [{}, {"tx_power_dbm": 15}],
            "timeout_s": 60}


@FUZZ
@given(data=st.data())
def test_fuzz_campaign_files(work, data):
    (work / "porto.json").write_text(json.dumps(PORTO))
    (work / "cases.json").write_text(json.dumps(CASES))
    doc = mutate(CAMPAIGN, data)
    path = work / "campaign.json"
    path.write_bytes(to_bytes(doc, data))
    c = expect(lambda: load_campaign(path), (CampaignError,), str(path), max_len=None)
    if c is not None:
        assert c.runs <= 10000 and c.positions
        assert all(".." not in p.name and "/" not in p.name for p in c.positions)
        assert "/" not in c.name and not c.name.startswith(".")


def _spec() -> dict:
    return {"format": "vtopa-run/1", "scene": copy.deepcopy(PORTO), "uav": [50.0, 50.0, 40.0],
            "demands_mbps": {"UE1": 58.5, "UE2": 0}, "run": 1, "seed": 1, "duration_s": 2.0,
            "warmup_s": 1.0, "radio": {}, "metadata": {"campaign": "x"}}


@FUZZ
@given(data=st.data())
def test_fuzz_run_specs(work, data):
    path = work / "spec.json"
    path.write_bytes(to_bytes(mutate(_spec(), data), data))
    spec = expect(lambda: check_spec(path), (SpecError, SceneError), str(path))
    if spec is not None:
        assert spec["format"] == "vtopa-run/1"


@pytest.fixture(scope="module")
def views_dir(tmp_path_factory) -> Path:
    import cv2

    folder = tmp_path_factory.mktemp("views")
    for name in ("top.png", "o1.png", "o2.png"):
        cv2.imwrite(str(folder / name), np.full((64, 64, 3), 120, np.uint8))
    return folder


VIEWS = {"format": "vtopa-views/1", "venue": {"x": [0, 12.8], "y": [0, 12.8], "z": [0, 30]},
         "views": [{"file": "top.png", "kind": "top",
                    "camera": {"azimuth_deg": -90, "elevation_deg": 90, "gsd_m": 0.2, "look_at": [6.4, 6.4, 0]}},
                   {"file": "o1.png", "kind": "oblique", "camera": {"azimuth_deg": 45, "elevation_deg": 45}},
                   {"file": "o2.png", "kind": "oblique", "camera": {"azimuth_deg": 135, "elevation_deg": 45}}]}


@FUZZ
@given(data=st.data())
def test_fuzz_views_files(views_dir, data):
    from vision.errors import VisionError
    from vision.views import read_views

    path = views_dir / "views.json"
    path.write_bytes(to_bytes(mutate(VIEWS, data), data))
    start = time.perf_counter()
    try:
        s = read_views(views_dir)
        assert s.top is not None and s.obliques
    except VisionError as exc:
        assert exc.file is not None and str(views_dir) in exc.file, exc
    assert time.perf_counter() - start < BOUND_S


# -- the dict-level readers, without a file ------------------------------------

@FUZZ
@given(data=st.data())
def test_fuzz_scene_and_campaign_dicts(work, data):
    expect(lambda: load_scene(mutate(PORTO, data), source="S"), (SceneError,), "S")
    (work / "porto.json").write_text(json.dumps(PORTO))
    (work / "cases.json").write_text(json.dumps(CASES))
    expect(lambda: parse_campaign(mutate(CAMPAIGN, data), "C", work), (CampaignError,), "C", max_len=None)

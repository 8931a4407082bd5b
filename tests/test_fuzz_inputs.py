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

from fuzzkit import mutate, to_bytes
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

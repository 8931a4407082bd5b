"""Scenes: the shipped porto scene and cases load, round-trip, and bad scenes are rejected
with a message that names the file, the building or UE, the field and the fix."""

from __future__ import annotations

import copy
import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scenes import SCENES_DIR, SceneError, load_cases, load_scene
from scenes.polygon import first_self_intersection, points_in_polygon, signed_area

PORTO = SCENES_DIR / "porto.json"


def _base() -> dict:
    return {
        "format": "vtopa-scene/1",
        "name": "t",
        "venue": {"x": [0, 100], "y": [0, 100], "z": [0, 100]},
        "buildings": [
            {"id": "B1",
             "bottom_corners": [[10, 10, 0], [30, 10, 0], [30, 25, 0], [10, 25, 0]],
             "top_corners": [[10, 10, 18], [30, 10, 18], [30, 25, 18], [10, 25, 18]]},
            {"id": "B2",
             "bottom_corners": [[50, 50, 0], [70, 50, 0], [70, 70, 0]],
             "top_corners": [[50, 50, 12], [70, 50, 12], [70, 70, 12]]},
        ],
        "ues": [{"id": "UE1", "position": [45.0, 12.5, 1.5]},
                {"id": "UE2", "position": [80.0, 80.0, 1.5]}],
    }


def test_porto_loads_with_the_papers_counts():
    s = load_scene(PORTO)
    assert s.source == str(PORTO)
    assert s.venue == {"x": (0.0, 100.0), "y": (0.0, 100.0), "z": (0.0, 100.0)}
    assert len(s.buildings) == 3 and len(s.ues) == 8
    assert len({b.height for b in s.buildings}) == 3
    assert "not the paper's coordinates" in s.note.lower().replace("NOT", "not")
    # At least one non-convex footprint, and none is a rectangle.
    def convex(fp):
        d = np.roll(fp, -1, 0) - fp
        cross = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
        return np.all(cross >= 0) or np.all(cross <= 0)
    assert any(not convex(b.footprint) for b in s.buildings)
    assert all(len(b.footprint) != 4 for b in s.buildings)


def test_round_trip_is_exact():
    s = load_scene(PORTO)
    again = load_scene(s.to_dict())
    assert again.to_dict() == s.to_dict()
    assert json.loads(PORTO.read_text())["buildings"][0]["id"] == s.buildings[0].id


def test_porto_cases_match_the_paper():
    s = load_scene(PORTO)
    cases = load_cases(SCENES_DIR / "cases.json", s)
    assert set(cases) >= {"A", "B", "C"}
    assert all(v == 58.5 for v in cases["A"].demands_mbps.values())
    b = cases["B"].demands_mbps
    assert [b[f"UE{i}"] for i in range(1, 9)] == [117.0] * 4 + [58.5] * 4
    c = cases["C"].demands_mbps
    assert [c[f"UE{i}"] for i in range(1, 9)] == [58.5, 117, 175.5, 234, 351, 468, 526.5, 585]


def test_cases_reject_unknown_ue_and_bad_mcs():
    s = load_scene(PORTO)
    with pytest.raises(SceneError, match=r"UE 'UE9' is not in scene"):
        load_cases({"format": "vtopa-cases/1", "cases": {"X": {"mcs": {"UE9": 0}}}}, s)
    with pytest.raises(SceneError, match=r"not an MCS index"):
        load_cases({"format": "vtopa-cases/1", "cases": {"X": {"mcs": {"UE1": 12}}}}, s)
    with pytest.raises(SceneError, match=r"unknown format"):
        load_cases({"format": "cases/0", "cases": {}}, s)
    lst = load_cases({"format": "vtopa-cases/1", "cases": {"L": {"mcs": list(range(8))}}}, s)
    assert lst["L"].demands_mbps["UE8"] == 585.0


def _set(d: dict, path: tuple, value) -> dict:
    out = copy.deepcopy(d)
    node = out
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return out


def _bad_cases():
    b = _base()
    top = b["buildings"][0]["top_corners"]
    bot = b["buildings"][0]["bottom_corners"]
    yield "unknown format", _set(b, ("format",), "vtopa-scene/9"), [r"format", r"unknown format"]
    yield "missing format", {k: v for k, v in b.items() if k != "format"}, [r"unknown format None"]
    yield "two vertices", _set(_set(b, ("buildings", 0, "bottom_corners"), bot[:2]),
                               ("buildings", 0, "top_corners"), top[:2]), \
        [r"buildings\[0\] \(id 'B1'\)", r"bottom_corners", r"at least 3"]
    closed_b = bot + [bot[0]]
    closed_t = top + [top[0]]
    yield "repeated closing vertex", _set(_set(b, ("buildings", 0, "bottom_corners"), closed_b),
                                          ("buildings", 0, "top_corners"), closed_t), \
        [r"id 'B1'", r"bottom_corners\[4\]", r"drop the repeated last vertex"]
    bow_b = [bot[0], bot[2], bot[1], bot[3]]
    bow_t = [top[0], top[2], top[1], top[3]]
    yield "self-intersecting", _set(_set(b, ("buildings", 0, "bottom_corners"), bow_b),
                                    ("buildings", 0, "top_corners"), bow_t), \
        [r"id 'B1'", r"self-intersecting", r"in order around the outline"]
    t2 = copy.deepcopy(top)
    t2[3][2] = 17.0
    yield "roof z disagrees", _set(b, ("buildings", 0, "top_corners"), t2), \
        [r"buildings\[0\] \(id 'B1'\): top_corners\[3\]: z 17 differs from the roof height 18",
         r"give all top corners the same z"]
    t3 = copy.deepcopy(top)
    t3[1][0] = 31.0
    yield "top above the wrong corner", _set(b, ("buildings", 0, "top_corners"), t3), \
        [r"top_corners\[1\]", r"differ from bottom_corners\[1\]"]
    yield "top count differs", _set(b, ("buildings", 0, "top_corners"), top[:3]), \
        [r"id 'B1'", r"top_corners", r"has 3 vertices but bottom_corners has 4"]
    t0 = [[x, y, 0.0] for x, y, _ in top]
    yield "zero height", _set(b, ("buildings", 0, "top_corners"), t0), \
        [r"id 'B1'", r"not positive"]
    tn = [[x, y, -3.0] for x, y, _ in top]
    yield "negative height", _set(b, ("buildings", 0, "top_corners"), tn), \
        [r"id 'B1'", r"not positive"]
    b4 = copy.deepcopy(bot)
    b4[2][2] = 1.0
    yield "bottom above ground", _set(b, ("buildings", 0, "bottom_corners"), b4), \
        [r"bottom_corners\[2\]", r"z = 0"]
    yield "duplicate building id", _set(b, ("buildings", 1, "id"), "B1"), \
        [r"buildings\[1\] \(id 'B1'\)", r"duplicates the id of buildings\[0\]"]
    yield "duplicate UE id", _set(b, ("ues", 1, "id"), "UE1"), \
        [r"ues\[1\] \(id 'UE1'\)", r"duplicates"]
    yield "UE inside a building", _set(b, ("ues", 1, "position"), [20.0, 20.0, 1.5]), \
        [r"ues\[1\] \(id 'UE2'\): position", r"inside building 'B1'", r"move the UE"]
    yield "UE on a wall", _set(b, ("ues", 1, "position"), [30.0, 20.0, 1.5]), \
        [r"id 'UE2'", r"on the wall of building 'B1'"]
    yield "UE outside the venue", _set(b, ("ues", 0, "position"), [120.0, 20.0, 1.5]), \
        [r"ues\[0\] \(id 'UE1'\)", r"x = 120 lies outside the venue"]
    yield "UE below ground", _set(b, ("ues", 0, "position"), [40.0, 20.0, 0.0]), \
        [r"id 'UE1'", r"position\[2\]", r"antenna height"]
    tb = copy.deepcopy(top)
    tb = [[x, y, 150.0] for x, y, _ in tb]
    yield "building taller than the venue", _set(b, ("buildings", 0, "top_corners"), tb), \
        [r"id 'B1'", r"z = 150 lies outside the venue"]
    bo = _set(b, ("buildings", 1, "bottom_corners"), [[50, 50, 0], [170, 50, 0], [70, 70, 0]])
    bo = _set(bo, ("buildings", 1, "top_corners"), [[50, 50, 12], [170, 50, 12], [70, 70, 12]])
    yield "building outside the venue", bo, [r"buildings\[1\] \(id 'B2'\)", r"x = 170"]
    yield "NaN", _set(b, ("ues", 0, "position"), [math.nan, 20.0, 1.5]), \
        [r"x\.json: position: NaN is not a JSON number"]  # in a file: refused as JSON, as the C++ reader does
    yield "infinity", _set(b, ("buildings", 0, "top_corners", 0, 2), math.inf), \
        [r"x\.json: top_corners: Infinity is not a JSON number"]
    yield "string coordinate", _set(b, ("ues", 0, "position"), ["1", 2, 3]), \
        [r"position\[0\]", r"expected a number, got str"]
    yield "bool coordinate", _set(b, ("ues", 0, "position"), [True, 2, 3]), \
        [r"expected a number, got bool"]
    yield "position not a list", _set(b, ("ues", 0, "position"), 5), [r"expected a list of 3"]
    yield "id not a string", _set(b, ("buildings", 0, "id"), 7), [r"buildings\[0\]", r'"id"']
    yield "venue backwards", _set(b, ("venue", "x"), [100, 0]), [r"venue.x", r"not below"]
    yield "no UEs", _set(b, ("ues",), []), [r"ues", r"non-empty"]


@pytest.mark.parametrize("label,scene,patterns", list(_bad_cases()),
                         ids=[c[0] for c in _bad_cases()])
def test_invalid_scene_gives_its_error(label, scene, patterns, tmp_path):
    path = tmp_path / "x.json"
    path.write_text(json.dumps(scene))
    with pytest.raises(SceneError) as exc:
        load_scene(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: "), msg
    for p in patterns:
        assert re.search(p, msg), f"{p!r} not in {msg!r}"


def test_error_from_a_dict_names_the_source():
    bad = _set(_base(), ("ues", 0, "position"), [1, 2, -1])
    with pytest.raises(SceneError, match=r"^<scene>: "):
        load_scene(bad)
    with pytest.raises(SceneError, match=r"^mine.json: "):
        load_scene(bad, source="mine.json")


def test_scene_error_is_a_value_error(tmp_path):
    p = tmp_path / "broken.json"
    p.write_text("{ not json")
    with pytest.raises(ValueError, match=r"broken.json: line 1"):
        load_scene(p)
    with pytest.raises(SceneError, match=r"cannot read"):
        load_scene(tmp_path / "missing.json")


def test_ue_above_a_roof_is_allowed_and_winding_is_free():
    b = _set(_base(), ("ues", 1, "position"), [20.0, 20.0, 19.0])
    s = load_scene(b)
    assert s.ues[1].position[2] == 19.0
    cw = _base()
    cw["buildings"][0]["bottom_corners"].reverse()
    cw["buildings"][0]["top_corners"].reverse()
    assert signed_area(load_scene(cw).buildings[0].footprint) < 0


def test_polygon_helpers():
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    assert signed_area(sq) == 4.0
    assert list(points_in_polygon(np.array([[1, 1], [3, 1]]), sq)) == [True, False]
    assert first_self_intersection(sq) is None
    assert first_self_intersection(sq[[0, 2, 1, 3]]) is not None
    spike = np.array([[0, 0], [4, 0], [2, 0], [2, 3]], float)  # folds back on itself
    assert first_self_intersection(spike) is not None


@st.composite
def random_scene(draw):
    """A valid scene: 1-3 star-shaped (mostly non-convex) buildings, UEs in the streets
    between them (y = 2, 50 or 98 m, which no building reaches)."""
    buildings = []
    for j, (cx, cy) in enumerate([(25, 25), (75, 30), (45, 75)][:draw(st.integers(1, 3))]):
        k = draw(st.integers(3, 9))
        ang = np.linspace(0, 2 * math.pi, k, endpoint=False) + draw(st.floats(0, 1))
        rad = np.array(draw(st.lists(st.floats(4, 15), min_size=k, max_size=k)))
        fp = np.round(np.column_stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)]), 3)
        h = draw(st.floats(1, 60))
        buildings.append({"id": f"B{j}", "bottom_corners": [[x, y, 0.0] for x, y in fp],
                          "top_corners": [[x, y, h] for x, y in fp]})
    ues = [{"id": f"U{i}", "position": [x, y, z]} for i, (x, y, z) in enumerate(
        draw(st.lists(st.tuples(st.floats(0, 100), st.sampled_from([2.0, 50.0, 98.0]),
                                st.floats(0.5, 3)), min_size=1, max_size=6)))]
    return {"format": "vtopa-scene/1", "name": "r", "venue": {"x": [0, 100], "y": [0, 100],
            "z": [0, 100]}, "buildings": buildings, "ues": ues}


@settings(max_examples=40, deadline=None)
@given(random_scene())
def test_random_valid_scenes_round_trip(d):
    s = load_scene(d)
    assert load_scene(s.to_dict()).to_dict() == s.to_dict()
    assert [b.id for b in s.buildings] == [b["id"] for b in d["buildings"]]

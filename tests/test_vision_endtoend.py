"""End-to-end measures of an extraction (issue 15): phantom and missed
buildings, LoS agreement and placement regret, on hand-made scenes whose
answer follows from their geometry."""
from __future__ import annotations

import numpy as np
import pytest

from vision.endtoend import los_agreement, placement_regret
from vision.scene_io import scene_dict
from vision.score import score

VENUE = {"x": [0, 100], "y": [0, 100], "z": [0, 100]}
UES = [(20.0, 50.0), (80.0, 50.0), (50.0, 20.0), (50.0, 80.0)]


def _scene(buildings: list[tuple], ues=UES, name: str = "hand") -> dict:
    """buildings: (x0, y0, x1, y1, height) boxes."""
    return scene_dict(name, VENUE,
                      [{"id": f"B{i + 1}", "footprint": np.array([(x0, y0), (x1, y0), (x1, y1),
                                                                  (x0, y1)], float), "height": h}
                       for i, (x0, y0, x1, y1, h) in enumerate(buildings)],
                      [{"id": f"UE{i + 1}", "position": [x, y, 1.5]} for i, (x, y) in enumerate(ues)])


TRUTH = [(30, 30, 45, 45, 20.0), (55, 55, 70, 70, 25.0)]


def test_identical_scenes_agree_everywhere_and_deterministically():
    a = los_agreement(_scene(TRUTH), _scene(TRUTH), n=500, seed=3)
    assert a["agreement"] == 1.0 and a["false_nlos"] == a["false_los"] == 0
    assert a["links"] == a["samples"] * len(UES) > 0
    assert los_agreement(_scene(TRUTH), _scene(TRUTH), n=500, seed=3) == a


def test_phantom_blocks_only_and_missed_building_clears_only():
    # a thin 30 m phantom in the street west of the centre: footprint IoU would not notice it
    phantom = los_agreement(_scene(TRUTH), _scene(TRUTH + [(22, 40, 26, 60, 30.0)]), n=800)
    assert phantom["false_nlos"] > 0 and phantom["false_los"] == 0
    assert phantom["agreement"] == pytest.approx(1 - phantom["false_nlos"] / phantom["links"])
    missed = los_agreement(_scene(TRUTH), _scene(TRUTH[:1]), n=800)
    assert missed["false_los"] > 0 and missed["false_nlos"] == 0
    # the larger the error, the lower the agreement
    wide = los_agreement(_scene(TRUTH), _scene(TRUTH + [(22, 30, 28, 70, 30.0)]), n=800)
    assert wide["agreement"] < phantom["agreement"] < 1.0


def test_score_lists_phantom_and_missed_buildings():
    ex = _scene([TRUTH[0], (22, 40, 26, 60, 30.0), (90, 90, 91, 91.5, 5.0)])
    s = score(ex, _scene(TRUTH))
    assert [p["id"] for p in s.phantom_buildings] == ["B2"]      # the 1.5 m2 box is too small
    assert s.phantom_buildings[0]["area_m2"] == pytest.approx(80.0)
    assert s.missed_buildings == ["B2"]
    assert s.to_dict()["summary"]["phantom_buildings"] == 1
    # a footprint shifted by a third of its width still matches (IoU > 0.3): neither
    shifted = score(_scene([(35, 30, 50, 45, 20.0), TRUTH[1]]), _scene(TRUTH))
    assert shifted.phantom_buildings == [] and shifted.missed_buildings == []


def test_score_lists_false_and_missed_ues_with_where_they_stand():
    from vision.score import format_score
    # UE1 and UE2 found; UE3 reported 2 m off (missed, and a false UE); UE4 not
    # reported; a false one on the first true roof, 2 m inside its wall x = 30
    got = [UES[0], (UES[1][0] + 0.4, UES[1][1]), (UES[2][0] + 2.0, UES[2][1]), (32.0, 40.0)]
    s = score(_scene(TRUTH, ues=got), _scene(TRUTH))
    assert [u["id"] for u in s.false_ues] == ["UE3", "UE4"]
    on_roof = s.false_ues[1]
    assert on_roof["on_true_roof"] and on_roof["nearest_true_wall_m"] == pytest.approx(2.0)
    assert not s.false_ues[0]["on_true_roof"]
    assert [u["id"] for u in s.missed_ues] == ["UE3", "UE4"]
    assert s.missed_ues[0]["nearest_reported_m"] == pytest.approx(2.0)
    # UE4 (50, 80): nearest the second block's corner (55, 70)
    assert s.missed_ues[1]["nearest_true_wall_m"] == pytest.approx(np.hypot(5, 10), abs=0.01)
    d = s.to_dict()
    assert d["false_ues"] == s.false_ues and d["missed_ues"] == s.missed_ues
    text = format_score(s)
    assert "false UE4 at (32.0, 40.0): on a true roof, 2.0 m from the nearest true wall" in text
    assert "missed UE3 at (50.0, 20.0): " in text and "nearest reported UE 2.0 m away" in text
    # all found: nothing listed
    assert score(_scene(TRUTH), _scene(TRUTH)).false_ues == []


def test_regret_is_one_for_the_truth_and_drops_when_the_extraction_misleads():
    truth = _scene(TRUTH)
    same = placement_regret(truth, _scene(TRUTH), seed=1)
    assert same["ratio"] == pytest.approx(1.0) and same["served_extracted"] == same["served_true"]
    # the extraction moved every UE to the far corner: its optimum serves few true UEs
    far = placement_regret(truth, _scene(TRUTH, ues=[(92.0, 8.0), (95.0, 6.0)]), seed=1)
    assert far["served_extracted"] < far["served_true"]
    assert far["ratio"] < 0.99


def test_score_end_to_end_fields():
    s = score(_scene(TRUTH[:1]), _scene(TRUTH), end_to_end=True, los_samples=300, regret=False)
    summ = s.to_dict()["summary"]
    assert 0.0 < summ["los_agreement"] < 1.0
    assert s.end_to_end["los"]["samples"] <= 300


def test_disagreement_is_put_down_to_the_building_and_the_error():
    """``by_building``: a true building whose extracted outline falls 1.5 m short
    on one side takes the disagreeing links, as "short" by about that much; a
    roof 6 m too low as "height"; identical scenes have none."""
    assert los_agreement(_scene(TRUTH), _scene(TRUTH), n=300)["by_building"] == []
    shrunk = [(30, 30, 43.5, 45, 20.0), TRUTH[1]]
    rows = los_agreement(_scene(TRUTH), _scene(shrunk), n=1500)["by_building"]
    assert rows[0]["truth_id"] == "B1" and rows[0]["short"] > 0
    assert rows[0]["beyond"] == 0 and rows[0]["height"] == 0
    assert rows[0]["median_off_m"] == pytest.approx(1.5, abs=0.3)
    assert sum(r["links"] for r in rows) == sum(r["short"] + r["beyond"] + r["height"] for r in rows)
    low = [TRUTH[0], (55, 55, 70, 70, 19.0)]
    a = los_agreement(_scene(TRUTH), _scene(low), n=1500)
    rows = a["by_building"]
    assert rows[0]["truth_id"] == "B2" and rows[0]["height"] == rows[0]["links"] > 0
    # all but the links that graze the difference finer than the steps
    assert sum(r["links"] for r in rows) >= 0.98 * (a["false_nlos"] + a["false_los"])
    grown = [(30, 30, 46, 45, 20.0), TRUTH[1]]
    rows = los_agreement(_scene(TRUTH), _scene(grown), n=1500)["by_building"]
    assert rows[0]["truth_id"] == "B1" and rows[0]["beyond"] == rows[0]["links"]
    assert rows[0]["median_off_m"] == pytest.approx(1.0, abs=0.3)

"""Render -> extract -> score, measured against ground truth (issue 5's targets).

Targets per scene: footprint IoU >= 0.9 for every building, height error
<= 1 m, every UE found within 1 m and no false UE.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from vision import scene_from_images
from vision.__main__ import main
from vision.extract import extract
from vision.verify import visible_views
from vision.randomscene import random_scene
from vision.render import RenderOptions, render_scene
from vision.score import score
from vision.testscenes import hard_scene, small_scene

ROOT = Path(__file__).resolve().parents[1]
PORTO = ROOT / "scenes" / "porto.json"


def _porto() -> dict:
    if not PORTO.is_file():
        pytest.skip("scenes/porto.json is not there yet")
    return json.loads(PORTO.read_text())


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each scene rendered once and extracted once: {name: (truth, extraction, score)}."""
    base = tmp_path_factory.mktemp("pipeline")
    out = {}
    porto = _porto if PORTO.is_file() else None
    cases = {"porto": (porto, RenderOptions(seed=1)),
             "porto-seed2": (porto, RenderOptions(seed=2)),
             "porto-seed3": (porto, RenderOptions(seed=3)),
             "hard": (hard_scene, RenderOptions(seed=7, street_coloured=("B2",))),
             # a scene of the benchmark's generator that no parameter was tuned on
             "random-302": (lambda: random_scene(302), RenderOptions(seed=302))}
    for name, (make, opt) in cases.items():
        if make is None:
            continue
        truth = make()
        render_scene(truth, base / name, opt)
        ex = extract(base / name)
        out[name] = (truth, ex, score(ex.scene, truth), base / name)
    return out


def _run(runs, name):
    if name not in runs:
        pytest.skip(f"{name} scene unavailable")
    return runs[name]


ALL = ["porto", "porto-seed2", "porto-seed3", "hard", "random-302"]


@pytest.mark.parametrize("name", ALL)
def test_every_building_found_with_iou_at_least_0_9(runs, name):
    truth, ex, s, _ = _run(runs, name)
    assert not s.false_buildings
    ious = {b.truth_id: round(b.iou, 3) for b in s.buildings}
    assert all(v >= 0.9 for v in ious.values()), ious


@pytest.mark.parametrize("name", ALL)
def test_heights_within_1_m(runs, name):
    truth, ex, s, _ = _run(runs, name)
    errs = {b.truth_id: b.height_error_m for b in s.buildings}
    assert all(e is not None and abs(e) <= 1.0 for e in errs.values()), errs


@pytest.mark.parametrize("name", ALL)
def test_every_ue_found_within_1_m_and_no_false_ue(runs, name):
    truth, ex, s, _ = _run(runs, name)
    assert s.ue_recall == 1.0 and s.ue_precision == 1.0, \
        (s.ue_matched, s.ue_truth, s.ue_extracted, s.ue_pairs)


@pytest.mark.parametrize("name", ALL)
def test_ue_detection_floor(runs, name):
    """Every match within 1 m (the fit puts the box on the car, not beside it)
    and the cars against a wall (hard: UE1, UE3) found."""
    truth, ex, s, _ = _run(runs, name)
    assert s.ue_recall >= 0.7 and s.ue_precision >= 0.6, (s.ue_recall, s.ue_precision)
    assert all(p["error_m"] <= 1.0 for p in s.ue_pairs)
    if name == "hard":
        found = {p["truth"] for p in s.ue_pairs}
        assert {"UE1", "UE3"} <= found, found


def test_heights_come_from_the_edge_method_with_spread(runs):
    truth, ex, s, _ = _run(runs, "porto")
    for b, he in zip(ex.scene["buildings"], ex.heights):
        assert b["height_method"] == "edges"
        views = [v for v in he.per_view_m if v is not None]
        assert len(views) >= 1 and len(he.per_view_m) == 4
        # the median of the views' edge heights and the plane sweep's one vote
        votes = views + [b["stereo_height_m"]]
        assert np.isclose(b["top_corners"][0][2], np.median(votes), atol=0.01)
        assert b["height_std_m"] is not None and b["height_std_m"] >= 0


def test_extracted_scene_is_accepted_by_the_scene_loader(runs):
    scenes = pytest.importorskip("scenes")
    for name in runs:
        sc = scenes.load_scene(runs[name][1].scene)
        assert len(sc.buildings) == len(runs[name][1].scene["buildings"])
        assert all(u.position[2] == 1.5 for u in sc.ues)


def test_scene_from_images_is_the_pipeline_and_deterministic(runs):
    truth, ex, s, folder = _run(runs, "hard")
    doc = scene_from_images(folder)
    assert doc["format"] == "vtopa-scene/1"
    assert json.dumps(doc["buildings"]) == json.dumps(ex.scene["buildings"])
    assert json.dumps(doc["ues"]) == json.dumps(ex.scene["ues"])


def test_without_gsd_the_scale_comes_from_the_vehicles(runs, tmp_path):
    truth, ex, s, folder = _run(runs, "porto")
    shutil.copytree(folder, tmp_path / "set")
    vj = tmp_path / "set" / "views.json"
    doc = json.loads(vj.read_text())
    doc.pop("venue")
    for v in doc["views"]:
        v["camera"].pop("gsd_m")
        v["camera"].pop("look_at")
    vj.write_text(json.dumps(doc))
    ex2 = extract(tmp_path / "set")
    assert ex2.scale.source == "vehicles" and ex2.scale.vehicles_used >= 3
    assert abs(ex2.scale.gsd_m / 0.2 - 1) < 0.1, ex2.scale


def test_a_car_in_a_notch_is_hidden_from_some_views(runs):
    truth, ex, s, _ = _run(runs, "hard")
    prisms = [(np.array(b["bottom_corners"])[:, :2], b["top_corners"][0][2])
              for b in truth["buildings"]]
    notch = visible_views(np.array([25.0, 28.0]), 1.0, ex.obl_cams, prisms)
    open_field = visible_views(np.array([62.0, 60.0]), 1.0, ex.obl_cams, prisms)
    assert 0 < len(notch) < 4 and len(open_field) == 4


def test_cli_render_extract_score(tmp_path, capsys):
    scene = tmp_path / "small.json"
    scene.write_text(json.dumps(small_scene()))
    assert main(["render", str(scene), "-o", str(tmp_path / "set"), "--seed", "2",
                 "--trees", "0"]) == 0
    assert main(["extract", str(tmp_path / "set"), "-o", str(tmp_path / "x.json"),
                 "--annotated", str(tmp_path / "ann.png")]) == 0
    assert main(["score", str(tmp_path / "x.json"), str(scene)]) == 0
    out = capsys.readouterr().out
    for f in ("x.json", "ann.png", "ann_map.png", "ann_heights.png", "x.score.json"):
        assert (tmp_path / f).is_file(), f
    doc = json.loads((tmp_path / "x.score.json").read_text())
    assert doc["format"] == "vtopa-vision-score/1" and "IoU" in out
    assert doc["summary"]["buildings_found"] == 1


@pytest.mark.parametrize("cmd", ["render", "extract", "score"])
def test_each_subcommand_has_help(cmd, capsys):
    with pytest.raises(SystemExit) as e:
        main([cmd, "--help"])
    assert e.value.code == 0 and "usage" in capsys.readouterr().out


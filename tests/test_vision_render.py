"""The renderer: seeded, consistent with the camera model, a usable image set."""
from __future__ import annotations

import hashlib
import json

import cv2
import numpy as np
import pytest

from vision.render import RenderOptions, render_scene
from vision.testscenes import small_scene
from vision.views import read_views


def _digest(folder) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def small_sets(tmp_path_factory):
    base = tmp_path_factory.mktemp("render")
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        render_scene(small_scene(), base / name, RenderOptions(seed=seed, trees=1))
    return base


def test_same_seed_same_images_other_seed_other_images(small_sets):
    a, b, c = (_digest(small_sets / n) for n in "abc")
    assert a == b
    assert a["top.png"] != c["top.png"]


def test_image_set_is_valid_and_complete(small_sets):
    s = read_views(small_sets / "a")
    assert s.top.image.shape[:2] == (200, 200)            # 40 m at 0.2 m/px
    assert len(s.obliques) == 4
    azs = sorted(v.azimuth_deg for v in s.obliques)
    assert np.all(np.diff(azs) >= 45) and np.all(np.diff(azs) <= 90)
    doc = json.loads((small_sets / "a" / "views.json").read_text())
    assert doc["format"] == "vtopa-views/1" and "truth" not in json.dumps(doc).lower()


def test_top_view_shows_roof_where_the_camera_says(small_sets):
    """Roof pixels (inside the footprint) and street pixels differ; the
    footprint's edges are where the camera model projects them."""
    s = read_views(small_sets / "a")
    cam = s.top.camera(s.top.gsd_m, s.top.look_at)
    fp = np.array(small_scene()["buildings"][0]["bottom_corners"])
    uv = cam.project(fp)
    mask = np.zeros(s.top.image.shape[:2], np.uint8)
    cv2.fillPoly(mask, [np.round((uv - 0.5) * 16).astype(np.int32)], 1, shift=4)
    inner = cv2.erode(mask, np.ones((5, 5), np.uint8)) > 0
    ring = (cv2.dilate(mask, np.ones((5, 5), np.uint8)) > 0) & ~(mask > 0)
    lab = cv2.cvtColor(s.top.image, cv2.COLOR_RGB2Lab).astype(float)
    gap = np.linalg.norm(lab[inner].mean(0) - lab[ring].mean(0))
    assert gap > 8, gap


def test_cars_are_rendered_at_the_ues(small_sets):
    s = read_views(small_sets / "a")
    cam = s.top.camera(s.top.gsd_m, s.top.look_at)
    g = cv2.cvtColor(s.top.image, cv2.COLOR_RGB2GRAY).astype(float)
    for ue in small_scene()["ues"]:
        u, v = cam.project(np.array([ue["position"]]))[0].astype(int)
        patch = g[v - 4:v + 5, u - 4:u + 5]
        assert patch.std() > 12            # a car's body and windows, not flat street


def test_no_gsd_option_leaves_scale_to_the_vehicles(tmp_path):
    render_scene(small_scene(), tmp_path, RenderOptions(seed=1, write_gsd=False, trees=0))
    s = read_views(tmp_path)
    assert s.top.gsd_m is None and s.top.look_at is None and s.venue is None

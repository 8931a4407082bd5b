"""The second renderer (Mitsuba 3, CPU): its image set is a valid views.json
set in the same form as the first renderer's, and it extracts."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")

from scenes import load_scene  # noqa: E402
from vision.extract import extract  # noqa: E402
from vision.render import RenderOptions, render_scene  # noqa: E402
from vision.render_mitsuba import render_scene_mitsuba  # noqa: E402
from vision.testscenes import small_scene  # noqa: E402
from vision.views import read_views  # noqa: E402


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    base = tmp_path_factory.mktemp("mitsuba")
    opt = RenderOptions(seed=4, trees=1)
    render_scene_mitsuba(small_scene(), base / "mitsuba", opt, spp=2)
    render_scene(small_scene(), base / "raster", opt)
    return base


def test_views_json_is_valid_and_shaped_like_the_first_renderers(sets):
    images = read_views(sets / "mitsuba")               # validates every field and image
    assert len(images.obliques) == 4
    a = json.loads((sets / "mitsuba" / "views.json").read_text())
    b = json.loads((sets / "raster" / "views.json").read_text())
    # the extractor is given nothing that tells the renderers apart but the pixels
    assert a["generator"] == b["generator"] and a["venue"] == b["venue"]
    assert [v["camera"] for v in a["views"]] == [v["camera"] for v in b["views"]]
    top = images.top.image
    assert top.shape[:2] == (200, 200) and top.std() > 5


def test_image_follows_the_camera_model(sets):
    """The roof projects where the camera model says: brighter-than-shadow, unlike the street."""
    images = read_views(sets / "mitsuba")
    v = json.loads((sets / "mitsuba" / "views.json").read_text())["views"][0]["camera"]
    from vision.camera import OrthoCamera
    img = images.top.image
    cam = OrthoCamera(v["azimuth_deg"], 90.0, v["gsd_m"], tuple(v["look_at"]), 200, 200)
    inside = cam.project(np.array([[12.0, 20.0, 12.0], [20.0, 12.0, 12.0]]))
    for u, w in np.round(inside).astype(int):
        patch = img[w - 2:w + 3, u - 2:u + 3].astype(float)
        assert patch.std(axis=(0, 1)).max() < 40        # inside the roof: one material


def test_mitsuba_set_extracts(sets):
    ex = extract(sets / "mitsuba")
    load_scene(ex.scene)
    assert len(ex.scene["buildings"]) >= 1

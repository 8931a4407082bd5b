"""A uniform roof's height comes from its rim, and its outline is no longer shrunk.

On a dark, uniform roof the plane sweep's interior has no texture the views
share (NCC 0.03-0.13 once the equipment on it is left out), so its maximum
was noise: 0.4 m high on average on the development sets, up to 1.2 m, and
the outline snapped at that height came in by 0.2-0.5 m on every edge
(raster dark roofs 201: footprint IoU 0.89 and 0.91, heights 1.0 and 0.8 m
high).  The rim (a metre inside to 0.6 m outside the outline) lines up at
the roof's height only.  Rendered and extracted.
"""
from __future__ import annotations

import numpy as np
import pytest

from vision.extract import extract
from vision.footprints import TEXTURELESS_NCC, _rim_pixels, refine_height
from vision.randomscene import family_case
from vision.render import RenderOptions, render_scene
from vision.score import score
from vision.views import read_views
from visionkit import cameras, footprint_mask


@pytest.fixture(scope="module")
def dark_set(tmp_path_factory):
    scene, opts = family_case("dark_roofs", 201)
    out = tmp_path_factory.mktemp("rim") / "set"
    render_scene(scene, out, RenderOptions(**opts))
    return scene, out


def test_the_extracted_dark_roofs_have_their_height_and_outline(dark_set):
    scene, folder = dark_set
    ex = extract(folder).scene
    s = score(ex, scene)
    by_id = {b["id"]: b for b in ex["buildings"]}
    assert s.missed_buildings == [] and s.phantom_buildings == []
    for b in s.buildings:
        assert b.iou >= 0.95, (b.truth_id, b.iou)
        stereo = by_id[b.extracted_id]["stereo_height_m"]
        assert abs(stereo - b.height_truth_m) <= 0.3, (b.truth_id, stereo, b.height_truth_m)


def test_the_rim_sweep_finds_a_textureless_roof_from_above_it(dark_set):
    scene, folder = dark_set
    images = read_views(folder)
    top = images.top.image
    top_cam, cams = cameras(images)
    views = [v.image for v in images.obliques]
    for b in scene["buildings"]:
        height = b["top_corners"][0][2]
        mask = footprint_mask(top_cam, np.array(b["bottom_corners"], float)[:, :2])
        z_in, ncc = refine_height(top, top_cam, views, cams, mask, height + 0.7)
        assert ncc < TEXTURELESS_NCC           # the case: no texture inside
        z_rim, ncc_rim = refine_height(top, top_cam, views, cams, mask, height + 0.7, rim=True)
        assert abs(z_rim - height) <= 0.2, (b["id"], z_rim, height, z_in)
        assert ncc_rim < TEXTURELESS_NCC       # the score stays the interior's


def test_the_rim_straddles_the_outline():
    mask = np.zeros((100, 100), np.uint8)
    mask[20:80, 30:70] = 1
    uv = _rim_pixels(mask, 0.2)                # 1 m in = 5 px, 0.6 m out = 3 px
    x, y = uv[:, 0] - 0.5, uv[:, 1] - 0.5
    assert x.min() == 27 and x.max() == 72 and y.min() == 17 and y.max() == 82
    inside = (x >= 30) & (x < 70) & (y >= 20) & (y < 80)
    depth = np.minimum.reduce([x - 30, 69 - x, y - 20, 79 - y])[inside]
    assert depth.max() <= 5 and not (((x > 36) & (x < 63) & (y > 26) & (y < 73))).any()


def test_mitsuba_a_uniform_roof_textured_at_one_end_comes_back_whole(tmp_path):
    """Mitsuba dark roofs 303: the plane sweep found the 21.3 m roof at its
    equipment end only, and its confirmation reached 12 m from there; the
    rest, proposed by the colour sweep at 23.5 m and refined to 24.5 m on
    noise, overlapped that roof and was dropped: a third of the roof missing
    (IoU 0.70, LoS agreement 92.1 %).  Now the textureless region is placed
    by its rim and the mask grows on from itself."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    from vision.endtoend import los_agreement
    from visionkit import extracted_family
    scene, ex, s = extracted_family(tmp_path / "views", "dark_roofs", 303, "mitsuba")
    tall = next(b for b in s.buildings if b.height_truth_m > 20.0)
    assert tall.iou >= 0.9, tall
    assert los_agreement(scene, ex)["agreement"] >= 0.985

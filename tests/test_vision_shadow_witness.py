"""A block's shadow along its wall is not a roof (issue 15): its geometry is
the witness.  The sun is measured from the scene's own shadows (views.json
does not record it); a region with neither texture parallax nor a wall that
touches a confirmed building and lies in the shadow that building casts with
that sun is dropped; a dark roof, which shows neither witness either, is
kept when it is not such a shadow."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision.camera import OrthoCamera
from vision.extract import extract
from vision.footprints import Footprint, wall_shadows
from vision.geometry import iou
from vision.heights import vertical_lines
from vision.randomscene import family_case
from vision.render import RenderOptions, render_scene
from vision.scene_io import scene_dict
from vision.shadows import shadow_step
from vision.sun import estimate_sun, shadow_mask
from vision.views import read_views
from visionkit import cameras, footprint_mask

#: an L-shaped block: any footprint shape, not a rectangle's special case
BLOCK = np.array([[30.0, 30.0], [55.0, 30.0], [55.0, 48.0], [42.0, 48.0], [42.0, 68.0],
                  [30.0, 68.0]])
HEIGHT = 18.0
#: (azimuth, elevation) of the sun (deg) and a low roof of the street's
#: colour 1.5 m from the block on the side facing that sun
SUNS = [((200.0, 35.0), np.array([[16.0, 36.0], [28.5, 36.0], [28.5, 60.0], [16.0, 60.0]])),
        ((35.0, 50.0), np.array([[56.5, 31.0], [70.0, 31.0], [70.0, 47.0], [56.5, 47.0]]))]
LOW = 7.0


def _render(tmp_path_factory, sun, low):
    scene = scene_dict("l-block", {"x": [0, 100], "y": [0, 100], "z": [0, 100]},
                       [{"id": "B1", "footprint": BLOCK, "height": HEIGHT},
                        {"id": "B2", "footprint": low, "height": LOW}],
                       [{"id": "UE1", "position": [85.0, 85.0, 1.5]}])
    folder = tmp_path_factory.mktemp(f"sun{int(sun[0])}") / "views"
    render_scene(scene, folder, RenderOptions(seed=5, sun_azimuth_deg=sun[0],
                                              sun_elevation_deg=sun[1], trees=0,
                                              street_coloured=("B2",)))
    images = read_views(folder)
    top_cam, cams = cameras(images)
    return images.top.image, top_cam, [v.image for v in images.obliques], cams, folder


@pytest.fixture(scope="module", params=SUNS, ids=lambda s: f"az{s[0][0]:.0f}-el{s[0][1]:.0f}")
def block(request, tmp_path_factory):
    sun, low = request.param
    return sun, low, _render(tmp_path_factory, sun, low)


def _footprint(top_cam: OrthoCamera, poly_m: np.ndarray, z: float) -> tuple[Footprint, np.ndarray]:
    px = top_cam.project(np.column_stack([poly_m, np.zeros(len(poly_m))]))
    return Footprint(px, poly_m, z, 0.9, 0.0, True), footprint_mask(top_cam, poly_m)


def _region(mask: np.ndarray, top_cam: OrthoCamera, z: float) -> tuple[Footprint, np.ndarray]:
    """A candidate footprint made of a mask (its largest contour's polygon)."""
    cnts, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    px = cv2.approxPolyDP(max(cnts, key=cv2.contourArea), 2, True)[:, 0, :].astype(float) + 0.5
    return Footprint(px, top_cam.to_plane(px, 0.0)[:, :2], z, 0.9, 0.0, True), mask


def _lines(views, cams):
    found = [vertical_lines(v, c) for v, c in zip(views, cams)]
    return lambda: found


def test_the_sun_is_measured_from_the_shadows(block):
    """The shadow step the block's shadow shows is the renderer's sun
    (which the extractor is not told)."""
    (az, el), low, (top, top_cam, _, _, _) = block
    sun = estimate_sun(top, top_cam, [(BLOCK, HEIGHT), (low, LOW)], [BLOCK, low])
    assert sun is not None
    assert abs((sun.azimuth_deg - az + 180) % 360 - 180) <= 4.0
    assert abs(sun.elevation_deg - el) <= 3.0
    assert np.linalg.norm(sun.step - shadow_step(az, el)) * HEIGHT <= 1.5   # metres at the tip


def test_a_wall_shadow_offered_as_a_roof_is_dropped(block):
    """The ground shadow along the block's walls, offered as a roof at the
    block's height, is that shadow; the block stays."""
    (az, el), _, (top, top_cam, views, cams, _) = block
    b, bm = _footprint(top_cam, BLOCK, HEIGHT)
    true_shadow = shadow_mask(top_cam, top.shape[:2], [(BLOCK, HEIGHT)], shadow_step(az, el))
    # the part of the shadow within 6 m of the walls: a strip along the block
    near = cv2.dilate(bm, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (61, 61))) > 0
    strip = (true_shadow & near & (bm == 0)).astype(np.uint8)
    strip = cv2.erode(strip, np.ones((3, 3), np.uint8))
    s, sm = _region(strip, top_cam, HEIGHT)
    assert wall_shadows(top, top_cam, views, cams, [b, s], [bm, sm], _lines(views, cams)) == {1}


def test_a_low_roof_on_the_sunlit_side_is_kept(block):
    """A low roof of the street's colour 1.5 m from the block, on the side
    facing the sun, is beside the block but not in its shadow: both are
    found, and nothing else.  (Under the 200-deg sun the low roof's outline
    is found at IoU 0.68 with or without this witness: buildings this close
    are not handled well; the point here is that it is not dropped.)"""
    _, low, (_, _, _, _, folder) = block
    ex = extract(folder)
    assert len(ex.footprints) == 2
    for t in (BLOCK, low):
        assert max(iou(f.polygon_m, t) for f in ex.footprints) >= 0.6


def _run(tmp_path, family: str, seed: int):
    scene, kw = family_case(family, seed)
    folder = tmp_path / f"{family}-{seed}"
    render_scene(scene, folder, RenderOptions(**kw))
    return scene, extract(folder)


def test_street_trees_301_wall_shadow_is_no_phantom(tmp_path):
    """Development seed: an 18 m block's shadow along its wall, beside a tree's
    (colour parallax 2.26, no texture parallax, no wall) was a 99 m² phantom
    building 41 m tall in the street."""
    scene, ex = _run(tmp_path, "street_trees", 301)
    truth = [np.asarray(b["bottom_corners"], float)[:, :2] for b in scene["buildings"]]
    for f in ex.footprints:
        assert max(iou(f.polygon_m, t) for t in truth) >= 0.3
    assert len(ex.footprints) == len(truth)


def test_dark_roofs_300_without_witnesses_are_still_found(tmp_path):
    """Development seed: both dark roofs show neither texture parallax nor a
    wall (the witnesses a shadow lacks too); neither lies in a confirmed
    building's shadow, so both are found."""
    scene, ex = _run(tmp_path, "dark_roofs", 300)
    truth = [np.asarray(b["bottom_corners"], float)[:, :2] for b in scene["buildings"]]
    assert len(ex.footprints) == len(truth)
    for t in truth:
        print([round(iou(f.polygon_m, t), 3) for f in ex.footprints])
        assert max(iou(f.polygon_m, t) for f in ex.footprints) >= 0.85


def _shaded_edge_offsets(scene: dict, kw: dict, ex) -> np.ndarray:
    """Signed offsets (m, + outside the truth; median along each edge) of the
    extracted edges longer than 3 m whose wall is turned from the renderer's
    sun."""
    from vision.geometry import ccw, outward_normals, point_polygon_distance, points_in_polygon
    from vision.render import build_world
    from vision.scene_io import load_truth
    w = build_world(load_truth(scene), RenderOptions(**kw))
    sun = np.array([np.cos(np.radians(w.sun_az)), np.sin(np.radians(w.sun_az))])
    truth = [ccw(np.asarray(b["bottom_corners"], float)[:, :2]) for b in scene["buildings"]]
    out = []
    for f in ex.footprints:
        p = ccw(f.polygon_m)
        for i, n in enumerate(outward_normals(p)):
            a, b = p[i], p[(i + 1) % len(p)]
            if np.linalg.norm(b - a) < 3.0 or n @ sun >= -0.3:
                continue
            mids = a + np.linspace(0.2, 0.8, 7)[:, None] * (b - a)
            t = min(truth, key=lambda t: point_polygon_distance(mids, t).mean())
            d = point_polygon_distance(mids, t) * np.where(points_in_polygon(mids, t), -1, 1)
            out.append(np.median(d))
    return np.array(out)


def test_edges_turned_from_the_sun_come_in(tmp_path):
    """Development seed dark_roofs 301: the edges whose wall is turned from
    the sun were found 0.06-0.84 m outside it (mean 0.27 m), where the views
    facing the wall show its dark top beside the dark shadow; snapped again
    with the step those views show at the wall's foot, they come in."""
    family, seed = "dark_roofs", 301
    scene, kw = family_case(family, seed)
    folder = tmp_path / f"{family}-{seed}"
    render_scene(scene, folder, RenderOptions(**kw))
    off = _shaded_edge_offsets(scene, kw, extract(folder))
    # the regularised outline (vision.rectify) draws a wall that came in
    # kinked pieces as one edge: fewer, longer edges to judge
    assert len(off) >= 3
    assert off.mean() <= 0.2 and off.max() <= 0.5

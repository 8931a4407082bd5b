"""Shadow-robust footprints (issue 15, item 3): a building must be confirmed
by parallax in the oblique views; a shadow lies on the ground and never
becomes one.  Also the scene families that used to break the footprints:
dark roofs (pieces as phantoms) and street canyons (roofs spreading into
the shadowed street)."""
from __future__ import annotations

import numpy as np
import pytest

from vision.extract import extract
from vision.footprints import (MIN_NCC_GAIN, MIN_PARALLAX, MIN_WALL_CORNERS, sharpen_mask,
                               texture_gain, wall_corners)
from vision.heights import vertical_lines
from vision.geometry import iou
from vision.render import RenderOptions, render_scene
from vision.scene_io import scene_dict
from vision.score import score
from vision.views import read_views
from visionkit import cameras, extracted_family, footprint_mask

BUILDING = np.array([[30.0, 35.0], [50.0, 35.0], [50.0, 65.0], [30.0, 65.0]])
HEIGHT = 20.0


@pytest.fixture(scope="module")
def lone_block(tmp_path_factory):
    """One 20 m block, the sun low in the west: a 35 m shadow to the east."""
    scene = scene_dict("lone-block", {"x": [0, 100], "y": [0, 100], "z": [0, 100]},
                       [{"id": "B1", "footprint": BUILDING, "height": HEIGHT}],
                       [{"id": "UE1", "position": [15.0, 85.0, 1.5]}])
    folder = tmp_path_factory.mktemp("lone") / "views"
    render_scene(scene, folder, RenderOptions(seed=3, sun_azimuth_deg=180.0,
                                              sun_elevation_deg=30.0, trees=0))
    images = read_views(folder)
    top_cam, cams = cameras(images)
    return scene, folder, images.top.image, top_cam, [v.image for v in images.obliques], cams


def test_a_shadow_taken_for_a_roof_is_not_confirmed(lone_block):
    """The shadow region, offered at the block's height, shows no parallax."""
    _, _, top, top_cam, views, cams = lone_block
    shadow = np.array([[53.0, 38.0], [78.0, 38.0], [78.0, 62.0], [53.0, 62.0]])
    mask = footprint_mask(top_cam, shadow)
    sharp, parallax = sharpen_mask(top, top_cam, views, cams, mask, HEIGHT)
    assert parallax < MIN_PARALLAX
    # nor do the second witnesses: the shadow keeps the ground's texture and
    # has no wall of its own
    assert texture_gain(top, top_cam, views, cams, mask, HEIGHT) < MIN_NCC_GAIN
    lines = [vertical_lines(v, c) for v, c in zip(views, cams)]
    assert wall_corners(mask, top_cam, lines, HEIGHT) < MIN_WALL_CORNERS


def test_the_roof_has_texture_parallax_and_walls(lone_block):
    """The witnesses that confirm a roof whose colours are not decisive."""
    _, _, top, top_cam, views, cams = lone_block
    mask = footprint_mask(top_cam, BUILDING)
    assert texture_gain(top, top_cam, views, cams, mask, HEIGHT) >= MIN_NCC_GAIN
    lines = [vertical_lines(v, c) for v, c in zip(views, cams)]
    assert wall_corners(mask, top_cam, lines, HEIGHT) >= MIN_WALL_CORNERS


def test_the_roof_is_confirmed_and_kept_out_of_its_shadow(lone_block):
    """The roof, from a coarse region 1.5 m too large towards the shadow,
    comes back confirmed and the size of the roof."""
    _, _, top, top_cam, views, cams = lone_block
    grown = BUILDING + np.array([[0, 0], [1.5, 0], [1.5, 0], [0, 0]])
    sharp, parallax = sharpen_mask(top, top_cam, views, cams, footprint_mask(top_cam, grown), HEIGHT)
    assert parallax >= MIN_PARALLAX
    truth = footprint_mask(top_cam, BUILDING) > 0
    got = sharp > 0
    assert (got & truth).sum() / (got | truth).sum() > 0.93


def test_the_lone_block_extracts_without_a_phantom(lone_block):
    scene, folder, *_ = lone_block
    s = score(extract(folder).scene, scene)
    assert s.phantom_buildings == [] and s.missed_buildings == []
    assert s.min_iou > 0.9


def test_dark_roofs_come_back_whole_not_in_phantom_pieces(tmp_path):
    """Roofs as dark as the shaded street: the plane sweep finds them in
    pieces; the parallax-confirmed roof grows them back whole."""
    scene, _, s = extracted_family(tmp_path / "views", "dark_roofs", 100)
    assert s.phantom_buildings == [] and s.missed_buildings == []
    assert s.min_iou > 0.8


def test_canyon_roofs_stay_out_of_the_shadowed_street(tmp_path):
    """Blocks 20-30 m tall with narrow shadowed streets: no footprint spreads
    into the street, so the LoS decisions agree end to end."""
    from vision.endtoend import los_agreement
    scene, ex, s = extracted_family(tmp_path / "views", "canyon", 100)
    assert s.phantom_buildings == []
    assert s.min_iou > 0.95
    for b in s.buildings:
        t = next(x for x in scene["buildings"] if x["id"] == b.truth_id)
        e = next(x for x in ex["buildings"] if x["id"] == b.extracted_id)
        # not larger than the truth: the street is not taken for roof
        tp, ep = (np.asarray(x["bottom_corners"])[:, :2] for x in (t, e))
        assert abs(_area(ep)) < abs(_area(tp)) * 1.03, (b.truth_id, iou(tp, ep))
    assert los_agreement(scene, ex, n=1000)["agreement"] >= 0.985


def _area(p: np.ndarray) -> float:
    x, y = p.T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize("family,seed", [("random", 300), ("low_sun", 301)])
def test_a_roof_whose_colours_show_little_parallax_is_not_lost(tmp_path, family, seed):
    """A 10-11 m roof (of the street's colour in random 300) shows roof or
    street at the ground too, so its colour parallax is only 1.7-1.9; its
    texture lines up at roof height and confirms it (it used to be dropped:
    LoS agreement 80.7 % and 70.3 %)."""
    from vision.endtoend import los_agreement
    scene, ex, s = extracted_family(tmp_path / "views", family, seed)
    assert s.phantom_buildings == [] and s.missed_buildings == []
    assert s.min_iou > 0.9
    assert los_agreement(scene, ex, n=1000)["agreement"] >= 0.98

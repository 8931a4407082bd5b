"""Cars the top view cannot tell from a shadow (issue 15, the second renderer).

Mitsuba's black paint mirrors the sky: from above, a black car is a neutral
grey at 0.6-0.85 of the asphalt, as dark as a shadow, and with its own
shadow beside it wide enough to pass for a cast shadow, so the colour
candidates never see it.  Here the first renderer's cars are painted such a
grey: the dark-patch candidates (``detect.dark_blobs``), which only the
oblique views can confirm, must find them, and nothing else.
"""
from __future__ import annotations

import numpy as np
import pytest

import vision.render as render
from vision.detect import dark_blobs
from vision.extract import extract
from vision.randomscene import random_scene
from vision.score import UE_TOL_M

GREY = (0.12, 0.12, 0.126)   # linear albedo: 0.6-0.8 of the sunlit asphalt once rendered


def test_grey_cars_that_look_like_shadows_are_found(tmp_path, monkeypatch):
    for name in list(render.CAR_COLOURS):
        monkeypatch.setitem(render.CAR_COLOURS, name, GREY)
    scene = random_scene(402)
    render.render_scene(scene, tmp_path / "set", render.RenderOptions(seed=402))
    ex = extract(tmp_path / "set")
    true = np.array([u["position"][:2] for u in scene["ues"]])
    got = np.array([u["position"][:2] for u in ex.scene["ues"]]).reshape(-1, 2)
    d = np.linalg.norm(got[:, None] - true[None], axis=2)
    assert (d.min(axis=0) <= UE_TOL_M).all(), f"missed: {d.min(axis=0)}"   # 4 of 5 before
    assert (d.min(axis=1) <= UE_TOL_M).all(), f"false: {d.min(axis=1)}"


def test_dark_patches_are_car_sized_and_apart_from_buildings():
    img = np.full((200, 200, 3), 130, np.uint8)
    img[40:49, 40:62] = 80                     # a grey car, 1.8 m x 4.4 m ...
    img[49:58, 40:62] = 70                     # ... and its shadow
    img[100:190, 100:190] = 75                 # a building's shadow, 18 m across
    img[10:30, 150:190] = 75                   # a shadow against a wall
    buildings = np.zeros((200, 200), np.uint8)
    buildings[0:10, 140:200] = 1
    dark = dark_blobs(img, buildings, 0.2)
    assert dark[40:58, 40:62].mean() > 0.9
    # a large shadow is no dark patch, but for its corners, where the ground
    # median is sunlit: those only the views can reject (it lies on the ground)
    assert not dark[110:180, 110:180].any()
    assert not dark[10:30, 150:190].any()
    assert not dark[buildings > 0].any()


@pytest.mark.parametrize("ratio", [0.9, 1.2])
def test_ground_not_darker_than_its_surroundings_is_no_dark_patch(ratio):
    img = np.full((120, 120, 3), 130, np.uint8)
    img[40:49, 40:62] = int(130 * ratio)
    assert not dark_blobs(img, None, 0.2).any()


def test_a_dark_car_at_a_wall_is_a_dark_patch_but_the_walls_shadow_is_not():
    """A car 0.4 m from a wall touches the footprint mask once blurred; a
    piece of the building's shadow against the same wall, as small, does
    too, but lies in the large shadow (``deshadow``'s mask)."""
    img = np.full((200, 200, 3), 130, np.uint8)
    buildings = np.zeros((200, 200), np.uint8)
    buildings[20:180, 20:60] = 1
    img[20:180, 20:60] = 160                   # a light roof
    img[60:82, 62:71] = 80                     # a grey car 0.4 m from its wall
    img[120:180, 60:100] = 70                  # the building's shadow, 8 m x 12 m ...
    img[120:128, 100:150] = 70                 # ... and a tree's, joined to it
    dark = dark_blobs(img, buildings, 0.2)
    assert dark[62:80, 63:70].mean() > 0.9
    # the shadow's pieces at the wall are out (its far corners, where the
    # ground median is sunlit, are left to the views as before)
    assert not dark[120:180, 60:66].any()
    # without the large shadows' mask, the piece at the wall would be kept
    no_shadows = dark_blobs(img, buildings, 0.2, np.zeros((200, 200), bool))
    assert no_shadows[120:180, 60:66].any()

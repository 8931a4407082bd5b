"""A car parked against a wall is judged against the ground beside it along the wall.

The classical detector compares every pixel with a median of the ground
around it (buildings left out).  Its smaller window (4.55 m) holds 21 m2;
beside a wall half of that is building, and a car 1.5 m from the wall
(7.9 m2) is most of the ground left: the median is the car's own colour,
so the car differs from nothing (Mitsuba development sets: 48 of the 53
missed UEs stood 1.3-1.7 m from a wall; their colour distance from the
wider median was above the threshold, from the smaller one below it).
Near a wall the ground is now the smaller median WALL_SHIFT_M along the
wall either way: beyond the car, and on a paving strip along the wall that
strip again, so the strip stays ground.
"""
from __future__ import annotations

import numpy as np
import pytest

from vision.detect import WALL_NEAR_M, _along_walls, classical

GSD = 0.2


def _street(car_colour: tuple[int, int, int] | None, from_wall_m: float = 1.5,
            strip_m: float = 1.2, rng_seed: int = 0):
    """A 60 x 24 m top view: a 44 m block along the top, a paving strip round
    its walls, a shaded street; a car (4.4 x 1.8 m) parked mid-block,
    from_wall_m (its centre) from the wall.  Returns (image, building mask,
    car centre in pixels)."""
    rng = np.random.default_rng(rng_seed)
    h, w = 120, 300
    s = int(round(strip_m / GSD))
    img = np.empty((h, w, 3), np.float32)
    img[:] = (48, 50, 58)                          # shaded asphalt, a little blue
    img[:30 + s, 40 - s:260 + s] = (70, 70, 74)    # paving strip in the shade
    img[:30, 40:260] = (175, 170, 160)             # the roof
    centre = np.array([150.0, 30 + from_wall_m / GSD])
    if car_colour is not None:
        x0, x1 = int(centre[0] - 11), int(centre[0] + 11)
        y0, y1 = int(centre[1] - 4.5), int(centre[1] + 4.5)
        img[y0:y1, x0:x1] = car_colour
    img += rng.normal(0, 3, img.shape)
    buildings = np.zeros((h, w), np.uint8)
    buildings[:30, 40:260] = 1
    return np.clip(img, 0, 255).astype(np.uint8), buildings, centre


def test_the_wall_direction_is_along_the_wall():
    buildings = np.zeros((100, 100), np.uint8)
    buildings[:40] = 1                             # a wall along x
    buildings[:, 70:] = 1                          # and one along y
    along, near, dist = _along_walls(buildings, GSD)
    assert abs(abs(along[45, 30, 0]) - 1) < 0.05    # beside the first: along x
    assert abs(abs(along[80, 65, 1]) - 1) < 0.05    # beside the second: along y
    assert near[45, 30] and near[80, 65] and not near[95, 20]
    assert not near[10, 10]                        # a building is not ground
    assert dist[45, 30] == pytest.approx(6, abs=0.5) and int(round(WALL_NEAR_M / GSD)) < 50


@pytest.mark.parametrize("from_wall_m", [1.3, 1.5])
@pytest.mark.parametrize("colour", [(45, 52, 85), (90, 90, 95)])   # dark blue, light grey
def test_a_car_in_the_shade_against_a_wall_is_found(colour, from_wall_m):
    # both were missed before: the smaller median there was the car's own colour
    img, buildings, centre = _street(colour, from_wall_m)
    found = classical(img, GSD, buildings)
    assert len(found) == 1 and np.linalg.norm(found[0].centre - centre) < 1.0 / GSD, \
        [d.centre for d in found]


def test_a_car_in_the_open_street_is_found_as_before():
    img, buildings, centre = _street((45, 52, 85), from_wall_m=8.0)
    found = classical(img, GSD, buildings)
    assert len(found) == 1 and np.linalg.norm(found[0].centre - centre) < 1.0 / GSD


@pytest.mark.parametrize("strip_m", [0.8, 1.2])
def test_the_paving_strip_along_the_wall_is_no_car(strip_m):
    img, buildings, _ = _street(None, strip_m=strip_m)
    assert classical(img, GSD, buildings) == []

"""A roof found twice, each time in part, is one roof (``footprints._merged_with``).

Mitsuba dark roofs 303: the plane sweep found a 21.3 m roof at its
equipment end; the rest, proposed again by the colour sweep, overlapped that
find by more than half and was dropped with the third of the roof only it
had.  Now a second find with a part of its own, at the first one's height,
joins it; one with nothing of its own, or overlapping a roof of another
height, is dropped as before.  (Raster dark roofs 306's U-shaped block is
the end-to-end case: ``test_vision_false_ues``.)
"""
from __future__ import annotations

import numpy as np

from vision.footprints import MIN_AREA_M2, Footprint, _merged_with

GSD = 0.2


def _found(x0: int, x1: int, height: float) -> tuple[Footprint, np.ndarray]:
    m = np.zeros((200, 300), np.uint8)
    m[50:150, x0:x1] = 1
    return Footprint(np.zeros((4, 2)), np.zeros((4, 2)), height, 0.5, float(m.sum()) * GSD ** 2,
                     True), m


def _taken(masks) -> np.ndarray:
    return np.any([m > 0 for m in masks], axis=0)


def test_a_second_find_with_a_part_of_its_own_joins_the_first():
    first, m1 = _found(20, 120, 21.4)
    _, again = _found(60, 200, 21.5)          # 60 of its 140 columns its own
    union, joins = _merged_with(again, 21.5, _taken([m1]), [first], [m1], GSD)
    assert joins == 0
    assert union.sum() == 100 * 180 and union[100, 25] and union[100, 190]


def test_nothing_of_its_own_or_another_height_is_dropped():
    first, m1 = _found(20, 120, 21.4)
    _, inside = _found(30, 125, 21.4)         # 5 of 95 columns its own: that roof again
    assert 5 * 100 < MIN_AREA_M2 / GSD ** 2 or 5 / 95 < 0.15
    assert _merged_with(inside, 21.4, _taken([m1]), [first], [m1], GSD) is None
    _, higher = _found(60, 200, 25.0)         # a taller block beside it is not this roof
    assert _merged_with(higher, 25.0, _taken([m1]), [first], [m1], GSD) is None
    # a find over two roofs of different heights joins neither
    low, m2 = _found(200, 280, 8.0)
    _, both = _found(100, 230, 21.4)
    assert _merged_with(both, 21.4, _taken([m1, m2]), [first, low], [m1, m2], GSD) is None


def test_a_find_across_two_blocks_of_one_height_joins_neither():
    # raster canyon 303: a mask over both blocks and the street between them,
    # merged, made one block of the two and the street (LoS 99.1 -> 83.7 %)
    north, m1 = _found(10, 120, 30.0)
    south, m2 = _found(160, 290, 30.2)
    _, across = _found(60, 230, 30.1)
    assert _merged_with(across, 30.1, _taken([m1, m2]), [north, south], [m1, m2], GSD) is None

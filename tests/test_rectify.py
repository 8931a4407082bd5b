"""Rectilinear regularisation of extracted outlines (vision.rectify): nearly
rectilinear outlines come out rectilinear, anything else stays as it was."""
from __future__ import annotations

import numpy as np
import pytest

from vision.rectify import dominant_direction, rectify_outline, without_spikes


def _rot(p, deg: float, shift=(0.0, 0.0)) -> np.ndarray:
    a = np.radians(deg)
    r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return np.asarray(p, float) @ r.T + shift


def _edges_on_axes(p: np.ndarray, alpha: float) -> bool:
    e = np.roll(p, -1, axis=0) - p
    dev = (np.degrees(np.arctan2(e[:, 1], e[:, 0])) - alpha + 45.0) % 90.0 - 45.0
    return bool(np.all(np.abs(dev) < 1e-6))


@pytest.mark.parametrize("turn", [0.0, 23.0, -61.0])
def test_a_tilted_edge_and_a_cut_corner_come_out_rectilinear(turn):
    # 20 x 11.25 m block: the top edge 1.5 deg off, the top-right corner cut by 1.7 m
    drawn = _rot([[0, 0], [20, 0], [20, 10.3], [18.8, 11.5], [0, 11.0]], turn, (40, 50))
    out = rectify_outline(drawn)
    want = _rot([[0, 0], [20, 0], [20, 11.25], [0, 11.25]], turn, (40, 50))
    assert len(out) == 4 and _edges_on_axes(out, turn)
    assert np.abs(np.sort(out, axis=0) - np.sort(want, axis=0)).max() < 0.01


def test_collinear_neighbours_merge_and_an_l_keeps_its_step():
    # an L whose long edge was drawn as two pieces 0.2 m apart; its 8 m step stays
    drawn = [[0, 0], [12, 0], [12.0, 0.2], [24, 0.2], [24, 10], [10, 10], [10, 20], [0, 20]]
    out = rectify_outline(np.array(drawn, float))
    assert len(out) == 6 and _edges_on_axes(out, 0.0)
    ys = sorted({round(float(y), 2) for y in out[:, 1]})
    assert ys == [0.1, 10.0, 20.0]


def test_outlines_that_are_not_rectilinear_stay_as_they_were():
    t = np.radians(np.arange(0, 360, 60))
    hexagon = np.column_stack([10 * np.cos(t), 10 * np.sin(t)])
    assert np.array_equal(rectify_outline(hexagon), hexagon)
    triangle = np.array([[0, 0], [10, 0], [0, 10]], float)
    assert np.array_equal(rectify_outline(triangle), triangle)
    # an edge 30 deg off is not regularised away, and so the outline stays
    wedge = np.array([[0, 0], [20, 0], [20, 10], [5, 18.66], [0, 18.66]], float)
    assert np.allclose(rectify_outline(wedge), wedge)


def test_a_step_too_large_to_merge_leaves_the_outline():
    drawn = np.array([[0, 0], [12, 0], [12.0, 1.5], [24, 1.5], [24, 10], [0, 10]], float)
    # the 1.5 m step edge is on an axis, so it stays; nothing moves
    assert np.allclose(rectify_outline(drawn), drawn)


def test_scale_turns_the_metre_thresholds_into_pixels():
    # the same cut corner in pixels of 0.2 m: 1.7 m = 8.5 px is a cut corner
    drawn = np.array([[0, 0], [100, 0], [100, 51.5], [94, 57.5], [0, 55]], float)
    assert len(rectify_outline(drawn, scale=0.2)) == 4
    # at 1 m per unit the same 8.5-unit diagonal is a real edge: kept
    assert len(rectify_outline(drawn, scale=1.0)) == 5


def test_dominant_direction_ignores_one_edge_off():
    p = _rot([[0, 0], [20, 0], [20, 10.3], [18.8, 11.5], [0, 11.0]], 10.0)
    assert dominant_direction(p) == pytest.approx(10.0, abs=1e-6)


@pytest.mark.parametrize("turn", [0.0, 37.0])
@pytest.mark.parametrize("reverse", [False, True])
def test_a_spike_over_a_car_at_the_wall_is_cut_off(turn, reverse):
    # raster low sun 704's outline: the mask ran 4 m out along a car at the wall
    drawn = _rot([[63.25, 67.31], [63.25, 82.95], [66.93, 83.11], [68.41, 87.18], [69.67, 83.82],
                  [78.59, 83.79], [79.24, 77.26], [92.47, 77.2], [92.33, 67.23]], turn)
    drawn = drawn[::-1] if reverse else drawn
    out = without_spikes(drawn)
    assert len(out) == len(drawn) - 1
    tip = _rot([[68.41, 87.18]], turn)[0]
    kept = np.array([q for q in drawn if np.linalg.norm(q - tip) > 1e-9])
    assert np.allclose(out, kept)                  # only the tip goes


def test_long_sharp_corners_reflex_notches_and_scale_stay():
    wedge = np.array([[0, 0], [30, 0], [0, 20.0]])                 # 34 deg, long edges
    assert np.array_equal(without_spikes(np.vstack([wedge, [[-5, 10]]])),
                          np.vstack([wedge, [[-5, 10]]]))
    notch = np.array([[0, 0], [20, 0], [20, 10], [11, 10], [10, 5], [9, 10], [0, 10.0]])
    assert np.array_equal(without_spikes(notch), notch)             # inwards: not a spike
    spike = np.array([[0, 0], [20, 0], [20, 10], [11, 10], [10, 14], [9, 10], [0, 10.0]])
    assert len(without_spikes(spike)) == 6
    # the same spike in 0.2 m pixels is 20 m long: no spike
    assert len(without_spikes(spike * 5.0, scale=0.2)) == 6
    assert len(without_spikes(spike * 25.0, scale=0.2)) == 7

"""A car on a lawn (issue 15): the second renderer lays lawns on the ground,
and a car parked on one had its box within 1.2 m of green on every side,
so it was dropped as a tree crown after the views had judged it a car at
a car's height (Mitsuba low sun 500).  A box the views judged, of which
at most OWN_GREEN_MAX is itself green, stays; a box the top view alone
reports, or one on the green itself, goes as before."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision.detect import Detection, _match_boxes

GSD = 0.2


def _scene(green_under_box: bool):
    """Evidence of one car-sized blob in a lawn (the lawn: a disc round it)."""
    e = np.zeros((200, 200), bool)
    e[95:104, 89:111] = True                       # 4.4 x 1.8 m
    green = np.zeros((200, 200), np.uint8)
    cv2.circle(green, (100, 100), 40, 1, -1)
    if not green_under_box:
        green[90:109, 84:116] = 0                    # the car and 1 m round it: no lawn
    veg = cv2.dilate(green, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (13, 13))) > 0
    return e, green > 0, veg


def _verify(views: int):
    def check(d: Detection, evidence=None, standing=False):
        return Detection(d.centre, d.corners, d.length_px, d.width_px, d.confidence,
                         d.label, views, {})
    check.takes_evidence = True
    return check


@pytest.mark.parametrize("views,green_under,kept", [
    (2, False, True),      # judged by the views, the box itself not green: a car on a lawn
    (0, False, False),     # the top view alone: near green is a crown's fringe, as before
    (2, True, False),      # green under the box: a crown
])
def test_a_car_the_views_judged_on_a_lawn_stays(views, green_under, kept):
    e, green, veg = _scene(green_under)
    out = _match_boxes(e, GSD, None, None, None, _verify(views), veg, None, None, green)
    assert (len(out) == 1) == kept


def test_mitsuba_low_sun_500_car_on_a_lawn_is_found(tmp_path):
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    from visionkit import extracted_family
    scene, ex, s = extracted_family(tmp_path / "views", "low_sun", 500, "mitsuba")
    lawn_car = np.array([86.1, 66.7])
    assert all(np.hypot(*(np.array(m["position"][:2]) - lawn_car)) > 1.0 for m in s.missed_ues)
    assert s.false_ues == []

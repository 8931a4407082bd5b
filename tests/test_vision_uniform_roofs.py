"""Dark roofs from the path tracer (issue 15): a uniform roof under the
renderer's noise shares no texture with the views, so the plane sweep's NCC
proposed no region on it and whole buildings were missed.  Its colours
still line up at its height (``footprints.colour_elevation``), which
proposes it; the usual checks confirm it.  The ground most views cannot see
(a canyon street), which that sweep proposes too, is never a roof
(``footprints.hidden_ground``)."""
from __future__ import annotations

import numpy as np
import pytest

from vision.camera import OrthoCamera
from vision.footprints import Footprint, hidden_ground
from visionkit import footprint_mask


def _footprint(top_cam: OrthoCamera, poly_m, height: float):
    poly_m = np.asarray(poly_m, float)
    px = top_cam.project(np.column_stack([poly_m, np.zeros(len(poly_m))]))
    return Footprint(px, poly_m, height, 0.5, 0.0, True), footprint_mask(top_cam, poly_m)


def test_a_footprint_in_ground_most_views_cannot_see_is_dropped():
    """A canyon street between two 30 m blocks is hidden from all four views:
    what the colour sweep proposes there has no valid witness.  A low roof
    beside one block only (hidden from two views) stays."""
    top_cam = OrthoCamera(-90.0, 90.0, 0.2, (50.0, 50.0, 0.0), 500, 500)
    cams = [OrthoCamera(a, 45.0, 0.2, (50.0, 50.0, 0.0), 500, 500) for a in (45, 135, 225, 315)]
    north = [[20, 20], [80, 20], [80, 40], [20, 40]]
    south = [[20, 48], [80, 48], [80, 68], [20, 68]]
    street = [[25, 41], [75, 41], [75, 47], [25, 47]]
    annex = [[82, 25], [92, 25], [92, 35], [82, 35]]
    fps, masks = zip(*[_footprint(top_cam, p, h) for p, h in
                       ((north, 30.0), (south, 30.0), (street, 15.0), (annex, 8.0))])
    assert hidden_ground(top_cam, cams, (500, 500), list(fps), list(masks)) == {2}
    # however strong its colour parallax: at its own height the blocks hide it too
    assert hidden_ground(top_cam, cams, (500, 500), list(fps), list(masks), [9.0] * 4) == {2}


def test_a_lower_roof_between_taller_blocks_stays_if_the_views_see_it_there():
    """Mitsuba canyon 501: a 24 m block between 29 m ones across narrow streets.
    Its ground is hidden from most views, but its roof is seen at 24 m: with
    a roof's colour parallax (9.7 there) it stays; with a phantom's (2.2-3.2)
    it goes."""
    top_cam = OrthoCamera(-90.0, 90.0, 0.2, (50.0, 50.0, 0.0), 500, 500)
    cams = [OrthoCamera(a, 45.0, 0.2, (50.0, 50.0, 0.0), 500, 500) for a in (45, 135, 225, 315)]
    west = [[20, 5], [38, 5], [38, 95], [20, 95]]
    middle = [[42, 20], [58, 20], [58, 80], [42, 80]]
    east = [[62, 5], [80, 5], [80, 95], [62, 95]]
    fps, masks = zip(*[_footprint(top_cam, p, h) for p, h in
                       ((west, 29.0), (east, 29.0), (middle, 24.0))])
    assert hidden_ground(top_cam, cams, (500, 500), list(fps), list(masks)) == {2}
    assert hidden_ground(top_cam, cams, (500, 500), list(fps), list(masks),
                         [5.0, 5.0, 9.7]) == set()
    assert hidden_ground(top_cam, cams, (500, 500), list(fps), list(masks),
                         [5.0, 5.0, 3.0]) == {2}


def test_mitsuba_dark_roofs_are_all_found_without_a_phantom(tmp_path):
    """Mitsuba dark_roofs 100: two of the four roofs (27 m and 19 m, bare and
    uniform) had no region at all (2/4 found, a phantom, LoS agreement
    73.2 %)."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    from vision.endtoend import los_agreement
    from visionkit import extracted_family
    scene, ex, s = extracted_family(tmp_path / "views", "dark_roofs", 100, "mitsuba")
    assert s.phantom_buildings == [] and s.missed_buildings == []
    assert s.min_iou > 0.8
    assert los_agreement(scene, ex, n=1000)["agreement"] >= 0.97


def test_mitsuba_canyon_lower_middle_block_is_found(tmp_path):
    """Mitsuba canyon 501: the 24 m middle block between 29 m and 28 m ones
    was found and confirmed, then dropped as hidden ground (2 of 3
    buildings, LoS agreement 79.1 %)."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    from vision.endtoend import los_agreement
    from visionkit import extracted_family
    scene, ex, s = extracted_family(tmp_path / "views", "canyon", 501, "mitsuba")
    assert s.phantom_buildings == [] and s.missed_buildings == []
    assert los_agreement(scene, ex, n=1000)["agreement"] >= 0.98

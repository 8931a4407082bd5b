"""A second snap that overshoots does not throw away a first that fitted (issue 15).

``extract_footprints`` snaps a roof's rough polygon, refines the height on
the snapped outline and snaps again there.  The result must stay within
``SNAPPED_AREA_RATIO`` of the rough polygon's area, else the rough polygon
stands.  When only the second snap overshot, the first snap is kept: on
Mitsuba low sun 903 the rough polygon of a 126 m² roof was 105 m², the
first snap 133 m², the second 141 m² (ratio 1.34), and the rough polygon
stood (IoU 0.84 instead of 0.94).
"""
from __future__ import annotations

import numpy as np
import pytest

from vision import footprints
from vision.extract import extract
from visionkit import extracted_family


def _areas(scene: dict) -> list[float]:
    from vision.geometry import area
    return sorted(abs(area(np.array(b["bottom_corners"], float)[:, :2])) for b in scene["buildings"])


def _extract_with_second_snap(folder, monkeypatch, second) -> dict:
    """The extraction with the second snap of every roof (the snap of the
    first snap's own output) replaced by ``second(first_output)``."""
    real = footprints.snap_polygon
    last: list = [None]

    def snap(poly, *args, **kwargs):
        if last[0] is not None and poly is last[0]:
            last[0] = None
            return second(poly)
        out = real(poly, *args, **kwargs)
        last[0] = out
        return out
    monkeypatch.setattr(footprints, "snap_polygon", snap)
    try:
        return extract(folder).scene
    finally:
        monkeypatch.setattr(footprints, "snap_polygon", real)


def _grown(poly: np.ndarray) -> np.ndarray:
    """The polygon scaled by 1.25 about its centroid: 1.56 times the area."""
    c = poly.mean(axis=0)
    return c + 1.25 * (poly - c)


def test_an_overshooting_second_snap_keeps_the_first(tmp_path, monkeypatch):
    folder = tmp_path / "views"
    scene, _, _ = extracted_family(folder, "low_sun", 100)
    first_kept = _extract_with_second_snap(folder, monkeypatch, lambda p: p)
    overshot = _extract_with_second_snap(folder, monkeypatch, _grown)
    assert len(first_kept["buildings"]) == len(scene["buildings"])
    # the overshooting second snap changes nothing: the first snap stands
    # (before the fix every roof fell back to its rough polygon)
    assert _areas(overshot) == pytest.approx(_areas(first_kept), abs=1e-6)
    rough_only = _extract_with_second_snap(folder, monkeypatch, lambda p: None)
    assert _areas(rough_only) == pytest.approx(_areas(first_kept), abs=1e-6)


def test_mitsuba_low_sun_903_turned_roof_keeps_its_first_snap(tmp_path):
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    scene, ex, s = extracted_family(tmp_path / "views", "low_sun", 903, "mitsuba")
    iou = {b.truth_id: b.iou for b in s.buildings}
    assert iou["B4"] >= 0.9           # 0.84 with the rough polygon
    assert s.phantom_buildings == [] and s.missed_buildings == []

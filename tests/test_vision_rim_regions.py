"""A uniform roof the ground's colour is found by its rim (``footprints.rim_regions``).

Mitsuba dark roofs 200, 304, 800 and 801: a dark roof with the asphalt's
grey, 131-469 m2, 6-12 m tall, was missed.  The plane sweep matched only
its rim (the NCC's window across the roof's edge), a ring too thin and
broken to survive ``roof_regions``' opening; the colour sweep saw the
ground's colours at any height.  A blob the NCC could not place, ringed by
pixels it placed at one height and not on the ground, is now a proposal of
its own, its edge moved to the top view's colour edge
(``_watershed_edge``).  A canyon street's floor (walls of two heights on
either side) and a shadow on the ground (ringed by ground) are not.
"""
from __future__ import annotations

import numpy as np
import pytest

from vision.footprints import _watershed_edge, rim_regions
from vision.stereo import ElevationMap

GSD = 0.2            # top view, m per pixel
SCALE = 2            # the elevation map's grid: 0.4 m
SHAPE = (160, 160)   # elevation map


def _ground(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Heights and NCC scores of textured ground: matched at 0 on about 60 %."""
    rng = np.random.default_rng(seed)
    height = np.where(rng.random(SHAPE) < 0.6, 0.0, rng.uniform(0, 40, SHAPE)).astype(np.float32)
    score = np.where(height == 0.0, 0.7, 0.2).astype(np.float32)
    return height, score


def _roof(height, score, rows, cols, z, rim_z=None, gaps=()):
    """A uniform roof over rows x cols (elevation-map pixels): its interior
    unmatched, its rim (2 px either side of the edge) matched at rim_z
    (default z), except at gaps (slices of the rim's rows or columns)."""
    r0, r1 = rows
    c0, c1 = cols
    rng = np.random.default_rng(1)
    height[r0:r1, c0:c1] = rng.uniform(0, 40, (r1 - r0, c1 - c0))
    score[r0:r1, c0:c1] = 0.15
    ring = np.zeros(SHAPE, bool)
    ring[r0 - 2:r1 + 2, c0 - 2:c1 + 2] = True
    ring[r0 + 2:r1 - 2, c0 + 2:c1 - 2] = False
    for g in gaps:
        ring[g] = False
    rz = np.full(SHAPE, z, np.float32) if rim_z is None else rim_z
    height[ring] = rz[ring]
    score[ring] = 0.8
    return ring


def _full(mask_rows, mask_cols) -> np.ndarray:
    m = np.zeros((SHAPE[0] * SCALE, SHAPE[1] * SCALE), bool)
    m[mask_rows[0] * SCALE:mask_rows[1] * SCALE, mask_cols[0] * SCALE:mask_cols[1] * SCALE] = True
    return m


def _top() -> np.ndarray:
    return np.full((SHAPE[0] * SCALE, SHAPE[1] * SCALE, 3), 110, np.uint8)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def _covers(region: np.ndarray, roof: np.ndarray) -> bool:
    """The whole roof and not much more: the watershed places the edge after
    (``_watershed_edge``), within RIM_BAND_M of the region's."""
    return (region & roof).sum() >= 0.95 * roof.sum() and region.sum() <= 1.35 * roof.sum()


def test_a_broken_rim_at_one_height_around_an_unmatched_roof_is_a_region():
    height, score = _ground()
    # 16 x 12 m, 9 m tall; its rim broken twice (1.2 m and 2 m)
    _roof(height, score, (40, 70), (50, 90), 9.0,
          gaps=[(slice(36, 42), slice(60, 63)), (slice(55, 60), slice(86, 94))])
    regions = rim_regions(ElevationMap(height, score, SCALE), _top(), GSD)
    assert len(regions) == 1
    mask, z = regions[0]
    assert abs(z - 9.0) < 0.5
    assert _covers(mask > 0, _full((40, 70), (50, 90)))


def test_equipment_across_the_roof_leaves_one_region():
    height, score = _ground()
    _roof(height, score, (40, 70), (40, 110), 12.0)
    # a line of boxes across the middle, matched a metre above the roof
    height[40:70, 73:77] = 13.0
    score[40:70, 73:77] = 0.8
    regions = rim_regions(ElevationMap(height, score, SCALE), _top(), GSD)
    assert len(regions) == 1
    assert _covers(regions[0][0] > 0, _full((40, 70), (40, 110)))


def test_a_street_between_walls_of_two_heights_is_no_region():
    # a canyon street's floor no view sees, its rim matched on the blocks'
    # edges either side: 20 m on one side, 30 m on the other, ground at the ends
    height, score = _ground()
    rim_z = np.zeros(SHAPE, np.float32)
    rim_z[:, :70] = 20.0
    rim_z[:, 70:] = 30.0
    ring = _roof(height, score, (20, 140), (55, 85), 0.0, rim_z=rim_z)
    ends = ring & ((np.arange(SHAPE[0])[:, None] < 24) | (np.arange(SHAPE[0])[:, None] >= 136))
    height[ends] = 0.0
    assert rim_regions(ElevationMap(height, score, SCALE), _top(), GSD) == []


def test_a_shadow_in_a_corner_between_two_blocks_is_no_region():
    # a uniform shadow, two of its sides along 15 m blocks' roof edges (matched
    # there), the other two on the ground
    height, score = _ground()
    rim_z = np.zeros(SHAPE, np.float32)
    rim_z[:44, :] = 15.0
    rim_z[:, :54] = 15.0
    _roof(height, score, (40, 70), (50, 90), 0.0, rim_z=rim_z)
    assert rim_regions(ElevationMap(height, score, SCALE), _top(), GSD) == []


@pytest.mark.parametrize("offset_px", [-5, 4])
def test_the_watershed_moves_a_coarse_edge_to_the_roof_edge(offset_px):
    rng = np.random.default_rng(2)
    img = np.clip(rng.normal(170, 6, (300, 300, 3)), 0, 255).astype(np.uint8)   # bright paving
    img[100:200, 80:220] = np.clip(rng.normal(90, 6, (100, 140, 3)), 0, 255)    # the dark roof
    coarse = np.zeros((300, 300), np.uint8)
    coarse[100 - offset_px:200 + offset_px, 80:220 + offset_px] = 1
    coarse[140:160, 220:232] = 1                          # and a bulge over the paving
    roof = np.zeros((300, 300), bool)
    roof[100:200, 80:220] = True
    out = _watershed_edge(img, coarse, 8) > 0             # band 1.6 m
    assert _iou(out, roof) >= 0.97


def test_mitsuba_a_dark_roof_of_the_asphalts_grey_is_found(tmp_path):
    """Mitsuba dark roofs 800: the 469 m2, 6.8 m roof (B2) was missed; no
    sweep proposed it.  Rendered by the second renderer and extracted."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    from visionkit import extracted_family
    _, _, s = extracted_family(tmp_path / "set", "dark_roofs", 800, "mitsuba")
    assert s.missed_buildings == [] and s.phantom_buildings == []
    found = {b.truth_id: b.iou for b in s.buildings}
    assert found["B2"] >= 0.9, found

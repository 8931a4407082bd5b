"""A uniform roof's outline without bites (issue 15).

``footprints.sharpen_mask`` marks the pixels the views call ground, the
pixels they place on the roof, and lets the watershed on the top view's
colours settle the rest.  Where the views cannot place part of a uniform
roof (nothing to match, or the other blocks hide it), two things bit
into the outline, 1-5 m deep on the second renderer's canyons and dark
roofs: a few pixels where the ground's re-projection happened to match
better, each flooding the undecided roof around it; and the roof farther
than NEAR_M from the part the views confirmed, made ground outright.

The views' disagreement maps are given here (``roof_disagreement``
replaced by the maps a uniform roof produces), so the marker logic and the
watershed run on a real top view with the ambiguity placed exactly.
"""
from __future__ import annotations

import numpy as np
import pytest

from vision.footprints import _roof_colour_distance, _roof_coloured, _without_specks
from visionkit import sharpened_with_maps

GSD = 0.2
SHAPE = (300, 300)
ROOF = (slice(100, 200), slice(100, 200))      # a 20 m square roof, in pixels


def _top(ground_rgb=(200, 198, 188), roof_rgb=(120, 140, 134), seed=0) -> np.ndarray:
    """A top view: a uniform roof on distinct ground, with sensor noise."""
    rng = np.random.default_rng(seed)
    img = np.empty(SHAPE + (3,), np.float32)
    img[:] = ground_rgb
    img[ROOF] = roof_rgb
    img += rng.normal(0, 3.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def _maps(ambiguous: np.ndarray, specks: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """(d_roof, d_ground) over the image: the roof matches at its height, the
    ground at the ground; on ``ambiguous`` roof pixels both match alike (a
    uniform roof the views cannot place); at each speck (2 x 2 px) the
    ground's re-projection happens to match better."""
    roof = np.zeros(SHAPE, bool)
    roof[ROOF] = True
    d_roof = np.where(roof, 2.0, 10.0).astype(np.float32)
    d_ground = np.where(roof, 8.0, 2.0).astype(np.float32)
    d_roof[ambiguous], d_ground[ambiguous] = 3.0, 3.0
    for r, c in specks:
        d_roof[r:r + 2, c:c + 2], d_ground[r:r + 2, c:c + 2] = 3.0, 1.0
    return d_roof, d_ground


def _sharpened(monkeypatch, top, coarse, d_roof, d_ground) -> np.ndarray:
    return sharpened_with_maps(monkeypatch, top, coarse, d_roof, d_ground, GSD, 12.0)


def _iou(mask: np.ndarray) -> float:
    roof = np.zeros(SHAPE, bool)
    roof[ROOF] = True
    return float((mask & roof).sum() / (mask | roof).sum())


def test_a_notch_the_views_cannot_place_is_roof_where_its_colour_is(monkeypatch):
    """A 3 x 8 m part of the roof at its edge, which the views cannot place,
    lies beyond NEAR_M of what they confirmed: made ground, it was a bite
    (28 % of it kept); it has the roof's colour up to the roof's edge."""
    notch = np.zeros(SHAPE, bool)
    notch[130:170, 185:200] = True
    coarse = np.zeros(SHAPE, bool)
    coarse[ROOF] = True
    coarse &= ~notch
    out = _sharpened(monkeypatch, _top(), coarse, *_maps(notch, []))
    assert out[130:170, 185:199].mean() > 0.95        # (the last column: the watershed line)
    assert _iou(out) > 0.95                    # (0.96: the watershed line round it)


def test_specks_of_ground_on_an_undecided_roof_do_not_bite(monkeypatch):
    """Undecided roof within NEAR_M of the confirmed part, with 2 x 2 px specks
    where the ground matched better: each speck flooded the roof around it
    (38 % of the band kept)."""
    band = np.zeros(SHAPE, bool)
    band[110:190, 192:200] = True
    specks = [(120, 195), (140, 194), (160, 196), (180, 195)]
    coarse = np.zeros(SHAPE, bool)
    coarse[ROOF] = True
    out = _sharpened(monkeypatch, _top(), coarse, *_maps(band, specks))
    assert out[110:190, 192:199].mean() > 0.95
    assert _iou(out) > 0.95                    # (0.96: the watershed line round it)


def test_a_roof_interior_the_ground_matches_as_well_is_no_bite(monkeypatch):
    """A uniform roof wider than its height: in the views on the far side
    the ground's re-projection of its interior lands on the same roof, so
    the better half agrees at the ground a little better than at the roof
    (which matches at its noise floor).  That half of the roof was made
    ground by parallax and bitten out (Mitsuba canyon 102: 9 m deep); of
    the roof's colour and matched at roof height, it stays roof.  The
    ground beside the roof, with the same maps, stays ground."""
    inner = np.zeros(SHAPE, bool)
    inner[100:150, 120:180] = True               # the far half's interior
    outside = np.zeros(SHAPE, bool)
    outside[60:95, 120:180] = True               # ground of another colour
    d_roof, d_ground = _maps(np.zeros(SHAPE, bool), [])
    for m in (inner, outside):
        d_roof[m], d_ground[m] = 2.0, 1.4
    coarse = np.zeros(SHAPE, bool)
    coarse[ROOF] = True                          # the sweep's region: the whole roof
    out = _sharpened(monkeypatch, _top(), coarse, d_roof, d_ground)
    assert out[100:150, 120:180].mean() > 0.95
    assert not out[60:95, 120:180].any()
    assert _iou(out) > 0.95


def test_mitsuba_canyon_102_roof_keeps_its_interior(tmp_path):
    """Mitsuba canyon 102: the 21 m block's interior bitten out 9 m deep
    (IoU 0.84) and a false UE in the street beside the gap."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    from visionkit import extracted_family
    scene, ex, s = extracted_family(tmp_path / "views", "canyon", 102, "mitsuba")
    assert s.phantom_buildings == [] and s.missed_buildings == []
    assert s.min_iou > 0.95
    assert s.false_ues == []


def test_roof_coloured_ground_is_left_to_the_views(monkeypatch):
    """Where the ground around the roof has the roof's colour, the colour says
    nothing: the part the views cannot place stays out (no roof grows over
    a street of its colour)."""
    notch = np.zeros(SHAPE, bool)
    notch[130:170, 185:200] = True
    coarse = np.zeros(SHAPE, bool)
    coarse[ROOF] = True
    coarse &= ~notch
    top = _top(ground_rgb=(122, 139, 135))
    out = _sharpened(monkeypatch, top, coarse, *_maps(notch, []))
    assert out[130:170, 193:200].mean() < 0.2


def test_roof_coloured_pixels_stay_within_reach_and_off_parallax_ground():
    """``_roof_coloured``: the sure roof's colour, connected to it, within
    ROOF_COLOUR_REACH_M of the confirmed roof, never where the parallax
    calls ground."""
    from vision.footprints import NEAR_M, ROOF_COLOUR_REACH_M, _disc, _lab
    tl = _lab(_top())
    confirmed = np.zeros(SHAPE, bool)
    confirmed[100:200, 100:150] = True          # the views placed the left half
    sure = np.zeros(SHAPE, bool)
    sure[105:195, 105:145] = True
    parallax = np.zeros(SHAPE, bool)
    parallax[100:110, 150:200] = True           # the views see ground there
    near = _disc(confirmed, int(round(NEAR_M / GSD))) > 0
    like = _roof_coloured(_roof_colour_distance(tl, sure), sure, confirmed, near, parallax, GSD)
    reach = int(ROOF_COLOUR_REACH_M / GSD)
    assert like[120:180, 150:150 + reach - 2].mean() > 0.95
    assert not like[:, 150 + reach + 2:].any()
    assert not like[100:110, 150:200].any()
    assert not like[~np.pad(np.ones((100, 100), bool), 100)].any()   # never off the roof's colour


def test_without_specks_keeps_regions():
    m = np.zeros((50, 50), bool)
    m[:, :20] = True
    m[30:32, 40:42] = True
    out = _without_specks(m, 10)
    assert out[:, :20].all() and not out[30:32, 40:42].any()


def test_mitsuba_dark_roofs_201_outline_keeps_its_part_the_views_cannot_place(tmp_path):
    """Mitsuba dark roofs 201: an L-shaped roof lost a 4 x 6 m part the views
    could not place (LoS agreement 97.3 % over 1000 positions; 99.2 % with it)."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    from vision.endtoend import los_agreement
    from visionkit import extracted_family
    scene, ex, s = extracted_family(tmp_path / "views", "dark_roofs", 201, "mitsuba")
    assert s.phantom_buildings == [] and s.missed_buildings == []
    assert los_agreement(scene, ex, n=1000)["agreement"] >= 0.985

"""A street in its canyon's shade is no roof (issue 15).

Dark, uniform ground matches dark anything at roof height: in a canyon the
street beside a block lies in the block's own shadow, and re-projected at
the roof's height each view lands on another dark, shaded surface (the
street further on, the other block's shaded wall).  Where the plane
sweep's region reached over the roof's edge into that shade, the views
"confirmed" it and the outline bulged 3 m over the street (Mitsuba canyon
602, LoS agreement 97.98 %).  ``sharpen_mask`` now leaves confirmed pixels
far darker than the roof and as dark as the shade on the ground around it
to the watershed; a taller building's shadow on a roof is lighter than the
street's (the roof's albedo), so a shaded part of a roof stays.

The views' disagreement maps are given (``roof_disagreement`` replaced by
maps placing the ambiguity exactly), so the marker logic and the watershed
run on a real top view.
"""
from __future__ import annotations

import numpy as np
import pytest

from vision.footprints import SHADE_GROUND_DL, SHADOW_DL, _shade_like
from visionkit import sharpened_with_maps

GSD = 0.2
SHAPE = (300, 300)
ROOF = (slice(100, 200), slice(100, 200))      # a 20 m square roof, in pixels
SALMON, SHADED_SALMON = (200, 130, 110), (100, 62, 52)    # L* 61 and 30
LIT_GROUND, SHADE = (120, 120, 125), (45, 48, 58)         # L* 50 and 20


def _top(regions: list[tuple[tuple[slice, slice], tuple[int, int, int]]], seed: int = 0
         ) -> np.ndarray:
    """Lit ground with the given (rows, cols) regions painted, and sensor noise."""
    img = np.empty(SHAPE + (3,), np.float32)
    img[:] = LIT_GROUND
    for where, rgb in regions:
        img[where] = rgb
    img += np.random.default_rng(seed).normal(0, 3.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def _sharpened(monkeypatch, top, coarse, d_roof, d_ground) -> np.ndarray:
    return sharpened_with_maps(monkeypatch, top, coarse, d_roof, d_ground, GSD, 24.0)


def _maps(roof_like: np.ndarray, hidden: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(d_roof, d_ground): ``roof_like`` matches at roof height, the rest of
    the ground at the ground; ``hidden`` ground no view sees at the ground
    (the canyon's street) matches badly there."""
    d_roof = np.where(roof_like, 2.0, 10.0).astype(np.float32)
    d_ground = np.where(roof_like, 8.0, 2.0).astype(np.float32)
    d_ground[hidden] = 8.0
    return d_roof, d_ground


def test_the_shaded_street_the_sweep_reached_stays_ground(monkeypatch):
    """The street north of the roof lies in its shade (rows 0-100); the
    sweep's region reached 2.4 m into it and the views match that strip at
    roof height as well as the roof.  It was roof (a bulge 12 px deep); it
    is ground now, and the roof is whole."""
    street = (slice(0, 100), slice(0, 300))
    top = _top([(street, SHADE), (ROOF, SALMON)])
    roof = np.zeros(SHAPE, bool)
    roof[ROOF] = True
    strip = np.zeros(SHAPE, bool)
    strip[88:100, 100:200] = True
    coarse = roof | strip
    hidden = np.zeros(SHAPE, bool)
    hidden[street] = True
    out = _sharpened(monkeypatch, top, coarse, *_maps(roof | strip, hidden & ~strip))
    assert out[88:98, 100:200].mean() < 0.05
    assert out[101:199, 101:199].mean() > 0.98


def test_a_roof_part_in_a_taller_neighbours_shadow_stays_roof(monkeypatch):
    """The roof's north third in a taller building's shadow: far darker than
    its lit part (L* 30 against 61), but lighter than the street's shade
    (L* 11 there) by more than SHADE_GROUND_DL: roof."""
    street = (slice(0, 100), slice(0, 300))
    shaded = (slice(100, 135), slice(100, 200))
    top = _top([(street, (30, 30, 36)), (ROOF, SALMON), (shaded, SHADED_SALMON)])
    roof = np.zeros(SHAPE, bool)
    roof[ROOF] = True
    hidden = np.zeros(SHAPE, bool)
    hidden[street] = True
    out = _sharpened(monkeypatch, top, roof, *_maps(roof, hidden))
    assert out[103:134, 102:198].mean() > 0.98


def test_shade_like_needs_both_far_darker_than_the_roof_and_like_the_shade():
    lightness = np.full(SHAPE, 50.0, np.float32)       # lit ground
    lightness[:60] = 12.0                              # the street's shade, beyond reach
    lightness[ROOF] = 61.0
    lightness[100:110, 100:200] = 20.0                 # street-dark: shade
    lightness[110:120, 100:200] = 30.0                 # shaded roof: lighter than the shade + DL
    lightness[120:130, 100:200] = 45.0                 # not far darker than the roof
    inner = np.zeros(SHAPE, bool)
    inner[130:200, 100:200] = True
    reach = np.zeros(SHAPE, bool)
    reach[70:230, 70:230] = True
    like = _shade_like(lightness, inner, reach)
    assert 20.0 < 12.0 + SHADE_GROUND_DL < 30.0 and 45.0 > 61.0 - SHADOW_DL
    assert like[100:110, 100:200].all()
    assert not like[110:200, 100:200].any()
    assert not _shade_like(lightness, np.zeros(SHAPE, bool), reach).any()   # nothing to judge by


def test_mitsuba_canyon_602_block_does_not_bulge_over_the_shaded_street(tmp_path):
    """Mitsuba canyon 602: the south block's outline bulged 3 m over the
    shaded street for 25 m (IoU 0.92, LoS agreement 97.98 %; now 0.97 and
    99.38 % over 3000 positions)."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    from vision.endtoend import los_agreement
    from visionkit import extracted_family
    scene, ex, s = extracted_family(tmp_path / "views", "canyon", 602, "mitsuba")
    assert s.phantom_buildings == [] and s.missed_buildings == []
    assert s.min_iou > 0.95
    assert los_agreement(scene, ex, n=1000)["agreement"] >= 0.99

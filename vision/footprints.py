"""Building footprints from the top view, with the obliques as witnesses.

1. Segmentation: pixels the plane sweep (``vision.stereo``) puts at least
   ``MIN_HEIGHT_M`` up with a good match, grouped into connected regions;
   a region is a roof when it is large, mostly at one height (roofs are
   flat; noise is not) and not vegetation.  Where the NCC cannot place a
   pixel (a uniform, noisy roof), a sweep on the views' colours proposes
   regions of its own (``colour_elevation``), and so does a rim the NCC
   placed at one height around pixels it could not place (``rim_regions``).
2. Contour and polygon simplification (``cv2.findContours``,
   ``cv2.approxPolyDP``); non-convex shapes are kept as they are.
3. Edge snapping: every polygon edge is moved (and turned slightly) to the
   strongest nearby image edge that is present both in the top view and in
   the oblique views re-projected to the roof's height.  A shadow, curb or
   car edge on the ground is not at roof height, so it is ignored.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera import OrthoCamera, view_to_view
from .geometry import area as polygon_area, is_simple, line_intersection
from .stereo import WINDOW_M, ElevationMap, _index_affine

MIN_HEIGHT_M = 2.5        # lower than this is a car, a hedge or noise
MIN_WIDTH_M = 3.0          # a building holds a disc this wide
MIN_AREA_M2 = 30.0        # smallest building footprint reported
MIN_SCORE = 0.45          # plane-sweep NCC for a pixel to count as matched
FLAT_TOL_M = 1.5          # roof pixels lie within this of the roof's median height
MIN_FLAT_FRAC = 0.5
VEG_EXG = 0.12            # excess-green index above which a region is vegetation
SIMPLIFY_M = 0.5          # approxPolyDP tolerance
MIN_EDGE_M = 1.5          # shorter edges of the rough polygon are merged away
SNAP_RANGE_M = 1.2        # how far an edge may move when snapped
MERGE_ANGLE_DEG = 6.0
MIN_CORNER_M2 = 0.6       # corners cutting off less area than this are noise
#: a snapped outline stands if its area is within this of the rough polygon's;
#: the second snap (at the height refined on the first) replaces the first
#: only within it too, else a second snap that overshot threw away a first
#: that fitted (Mitsuba low sun 903: rough 105 m2, first snap 133, second
#: 141 against a true 126, so the rough stayed, IoU 0.84 instead of 0.94)
SNAPPED_AREA_RATIO = (0.75, 1.33)
SURE_ROOF_RATIO = 0.75     # ... and surely roof when this much better
SHADOW_DL = 25.0          # Lab lightness below the roof's that marks its shadow
SHADE_PERCENTILE = 5      # the darkest share of the ground around a roof: its shade ...
SHADE_GROUND_DL = 10.0    # ... and what lies within this lightness of it looks like it
NEAR_M = 1.5              # unconfirmed roof pixels stay this close to the coarse region
GROW_M = 12.0            # parallax-confirmed roof pixels may reach this far beyond it
GROW_PASSES = 3          # ... and a mask that reaches that limit grows on from itself
GROW_MIN_GAIN = 1.05     # ... while each pass adds this much
MERGE_OWN_SHARE = 0.15   # a roof found again with this much of its own joins the first find
#: mean disagreement at the ground over that at roof height, on the roof's
#: border band: a roof shifts between the views, so it is far worse at the
#: ground; a shadow or a marking looks the same there.  At or above
#: MIN_PARALLAX the colours confirm the roof ...
MIN_PARALLAX = 2.0
#: ... between MIN_PARALLAX_TEXTURE and it they are not decisive (a roof of
#: the street's colour or a low uniform roof shows roof or street at the
#: ground too: 1.7-1.9 measured; a dark path-traced roof 2.2), and a second
#: witness must confirm the roof: its texture, whose normalised
#: cross-correlation with the views (blind to colour and brightness) is
#: MIN_NCC_GAIN higher at roof height than at the ground (a shadow or a
#: marking keeps the ground's texture, which lines up only at the ground; a
#: uniform shadow or a street floor no view sees lines up at no height), or
#: a wall: a corner whose vertical edge in the obliques rises to the roof's
#: height (``heights.estimate_height``'s filtered corners; a shadow has no
#: wall of its own)
MIN_PARALLAX_TEXTURE = 1.2
MIN_NCC_GAIN = 0.3
MIN_WALL_CORNERS = 1
#: A wall witness skips only the corners with a wall seen nearly end-on (its
#: image within this angle of vertical), not the height stage's 25 deg: a
#: building turned 26-64 deg from the axes has, in every 45-deg view, a wall
#: within 25 deg of vertical at each of its corners, so the height stage's
#: rule left it no corner at all (raster dark roofs 800's low dark roof,
#: walls plain in all four views: missed).  A ground line slanted 10 deg
#: leaves the traced column after about 3 m, short of the roof height the
#: edge must reach (within 2 m) on any roof above 5 m
WITNESS_END_ON_DEG = 10.0
#: A block's shadow along its wall is hidden from the views behind the block,
#: so its colours can show a roof's parallax (2.3-3.1 measured); it has no
#: texture parallax and no wall of its own, but neither do some dark roofs.
#: Its geometry tells them apart: a region with neither witness that touches
#: (within ADJACENT_M) a witnessed building is explained by it where it lies
#: in that building's predicted ground shadow (its height times the shadow
#: step the scene's shadows show, ``vision.sun``) or in the ground it hides
#: from more than half the views (the same prism swept away from each
#: camera), SHADOW_TOL_M for the edges and the measured sun.  Explained for
#: SHADOW_COVER of its area, or with too little left to be a building by
#: itself (MIN_AREA_M2, MIN_WIDTH_M, or a colour parallax under MIN_PARALLAX),
#: it is that ground, not a roof
#: An edge whose wall is turned from the sun (outward normal against the sun
#: direction by more than SHADED_COS) is snapped 0.3-1 m too far out: the
#: views facing that wall show its dark top where the top view shows the
#: dark shadow beside it, so they agree beyond the outline.  At the ground
#: those views step at the wall's foot, the true outline: once the sun is
#: measured, that step is added (GROUND_STEP_WEIGHT) on those edges alone,
#: which may then only come in, by up to SHADED_MAX_IN_M
SHADED_COS = 0.3
GROUND_STEP_WEIGHT = 1.0
SHADED_MAX_IN_M = 1.0
SHADED_AGREE_M = 0.4
ADJACENT_M = 2.0
SHADOW_COVER = 0.8
SHADOW_TOL_M = 1.0
#: The colour and texture checks take the better half of the views.  Ground
#: the other buildings hide from more than half of them (a canyon street, the
#: pit between three blocks) is compared, in that half, with a wall or a roof
#: that view sees instead, and these can line up with it at some height
#: (colour parallax 2.2-3.2, texture gain 0.35, the blocks' walls as its own
#: measured): a footprint with more than HIDDEN_COVER of its area in that
#: ground has no valid witness and is dropped (on the development sets: such
#: phantoms 0.80-1.00, true roofs at most 0.17)
HIDDEN_COVER = 0.5
#: ... unless the views see it at its own height (the other roofs hide less
#: than HIDDEN_COVER of it there) and its colour parallax is this strong: a
#: roof lower than its neighbours across narrow streets (Mitsuba canyon 501's
#: 24 m block between 28 and 29 m ones: parallax 9.7; the phantoms 2.2-3.2)
HIDDEN_ROOF_PARALLAX = 5.0
BAND_M = 2.5
VEHICLE_NEAR_M = 1.0      # a car's corner this close to an edge's line parks beside it
VEHICLE_CLEAR_M = 0.4     # ... and the samples this close to the car are left out
VEHICLE_MAX_IN_M = 0.7    # ... when its edge is snapped again, inwards only (the car's
                          # error: 0.5-0.7 m out where it covers much of the edge)
ROOF_RATIO = 0.75        # a pixel is roof when it matches at roof height this much better
#: a pixel confirmed as roof matches the views at roof height within this
#: factor of the roof's own typical disagreement (its noise floor) ...
CONFIRM_FACTOR = 1.8
#: ... and one that disagrees more than this factor is ground (or a wall's
#: foot), whatever it does at the ground: shadows, shaded walls and streets
#: no view sees are never roof
REJECT_FACTOR = 3.0
#: sure-ground markers smaller than this (m2) are the parallax test's noise on
#: a uniform roof (a few pixels where the ground's re-projection happens to
#: match better); each floods the undecided roof around it and bites the
#: outline (Mitsuba canyon 304: specks of 5-6 px, bites 1-2 m deep).  Left
#: undecided, the watershed settles them at the top view's colour edge
MIN_MARKER_M2 = 1.0
#: where the views cannot place part of a uniform roof (nothing to match
#: there, or the other blocks hide it from them), NEAR_M and REJECT_FACTOR
#: made it ground and the outline took a bite out of the roof (Mitsuba
#: canyon 304, dark roofs 201: 3-5 m).  Pixels within ROOF_COLOUR_DE of the
#: sure roof's colour, reached from it through such pixels and within
#: ROOF_COLOUR_REACH_M of the confirmed roof, are left to the watershed
#: instead, where the roof's colour stands out from the ground around it
#: (the median over the ring NEAR_M-ROOF_RING_M outside the confirmed roof
#: more than ROOF_RING_FACTOR times ROOF_COLOUR_DE away); pixels the
#: parallax calls ground stay ground
ROOF_COLOUR_DE = 6.0
ROOF_COLOUR_REACH_M = 4.0
ROOF_RING_M = 3.0
ROOF_RING_FACTOR = 2.0
#: The plane sweep's NCC needs texture the views share; a uniform roof under
#: sensor or path-tracing noise has none (NCC 0.1-0.4 inside, below
#: MIN_SCORE), so no region is proposed there at all.  Its colour still
#: lines up at its height and not at the ground: a second sweep on the Lab
#: colour disagreement (the better half of the views, averaged over
#: COLOUR_BOX_M, which spans the edges that pin a uniform interior down)
#: proposes the pixels the NCC could not place where the best height above
#: MIN_HEIGHT_M disagrees at most COLOUR_RATIO of the ground's, as regions
#: of their own after the NCC's.  They are only candidates: the same
#: parallax, texture and wall checks decide
COLOUR_BOX_M = 3.0
COLOUR_STEP_M = 1.0
COLOUR_RATIO = 0.6
#: A roof whose own pixels (``refine_height``'s interior) match the views no
#: better than this has no texture to sweep (dark roofs: 0.03-0.13 on the
#: development sets; textured roofs 0.22 and up), and its height comes from
#: its rim too: RIM_IN_M inside to RIM_OUT_M outside the outline
TEXTURELESS_NCC = 0.2
RIM_IN_M = 1.0
RIM_OUT_M = 0.6
#: A textureless region's height is swept on its sharpened mask's rim this far
#: (m) either way, and the mask sharpened again there when it moved at least
#: RIM_RESHARPEN_M (Mitsuba dark roofs 303: a 21.3 m roof proposed at 23.5 m
#: and refined to 24.5 m on noise came out with a third cut off)
RIM_SPAN_M = 3.0
RIM_RESHARPEN_M = 0.3
#: A uniform roof's interior gives the NCC nothing to match, but its rim (the
#: roof's edge against the ground beside it) does, at the roof's height: a
#: blob of unmatched pixels (opened over UNMATCHED_OPEN_M, so the ground's
#: scattered misses go) in a ring of matched ones, the ring often too thin
#: and broken to survive ``roof_regions``' opening.  In the band RIM_BAND_M
#: around the blob, a roof's rim is matched above MIN_HEIGHT_M on at least
#: RIM_HIGH_FRAC, at one height (FLAT_TOL_M) on RIM_AT_FRAC, on the ground on
#: at most RIM_GROUND_FRAC (development sets: roofs 0.67-0.89, 0.43-0.80,
#: 0.00-0.20; ground 0.00-0.30 high; a canyon street's floor, walls on either
#: side, 0.53-0.89 high but 0.10-0.36 at one height).  The blob and its rim
#: are then a proposal of their own, after the NCC's and the colour sweep's
UNMATCHED_OPEN_M = 1.2
RIM_BAND_M = 1.6
RIM_HIGH_FRAC = 0.6
RIM_AT_FRAC = 0.4
RIM_GROUND_FRAC = 0.25
RIM_EQUIPMENT_M = 4.0


@dataclass
class Footprint:
    """A detected building: polygon in top-view pixels and in world metres."""

    polygon_px: np.ndarray     # (k, 2) continuous pixel coordinates
    polygon_m: np.ndarray      # (k, 2) world x, y
    stereo_height_m: float     # plane-sweep roof height
    stereo_score: float
    area_m2: float
    snapped: bool


def _lab(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img.astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab)


def colour_elevation(top: np.ndarray, top_cam: OrthoCamera, views, cams, z_max: float,
                     scale: int) -> tuple[np.ndarray, np.ndarray]:
    """(height, ratio) on the elevation map's grid: per pixel the height in
    [MIN_HEIGHT_M, z_max] where the views' colours agree best with the top
    view, and that disagreement over the ground's (see COLOUR_RATIO)."""
    h, w = top.shape[0] // scale, top.shape[1] // scale
    tl = cv2.resize(_lab(top), (w, h), interpolation=cv2.INTER_AREA)
    labs = [_lab(v) for v in views]
    k = max(3, int(round(COLOUR_BOX_M / (top_cam.gsd_m * scale))) | 1)

    def dis(z: float) -> np.ndarray:
        ds = []
        for v, c in zip(labs, cams):
            m = _index_affine(view_to_view(top_cam, c, float(z)), 1.0, scale)
            wv = cv2.warpAffine(v, m, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_REFLECT)
            ds.append(np.abs(wv - tl).sum(-1))
        return cv2.boxFilter(_best_half(ds), -1, (k, k))
    ground = dis(0.0)
    best = np.full((h, w), np.inf, np.float32)
    best_z = np.zeros((h, w), np.float32)
    for z in np.arange(MIN_HEIGHT_M, z_max + 1e-9, COLOUR_STEP_M):
        d = dis(z)
        upd = d < best
        best[upd] = d[upd]
        best_z[upd] = z
    return best_z, best / (ground + 1e-3)


def colour_regions(em: ElevationMap, colour: tuple[np.ndarray, np.ndarray], top: np.ndarray,
                   gsd_m: float) -> list[tuple[np.ndarray, float]]:
    """``roof_regions`` of the pixels the NCC sweep could not place and the
    colour sweep (``colour_elevation``'s maps) puts up (see COLOUR_RATIO)."""
    up = (em.score < MIN_SCORE) & (colour[1] < COLOUR_RATIO)
    return roof_regions(ElevationMap(colour[0], np.where(up, 1.0, -1.0).astype(np.float32),
                                     em.scale), top, gsd_m)


def roof_regions(em: ElevationMap, top: np.ndarray, gsd_m: float) -> list[tuple[np.ndarray, float]]:
    """Masks (full top-view resolution, uint8) of roof regions and their median heights."""
    hm = cv2.medianBlur(em.height.astype(np.float32), 5)
    cand = ((hm >= MIN_HEIGHT_M) & (em.score >= MIN_SCORE)).astype(np.uint8)
    cand = cv2.morphologyEx(cand, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(cand, connectivity=8)
    px_area = (gsd_m * em.scale) ** 2
    rgb = cv2.resize(top, (em.height.shape[1], em.height.shape[0]),
                     interpolation=cv2.INTER_AREA).astype(np.float32) + 1.0
    chrom = rgb / rgb.sum(axis=2, keepdims=True)
    exg = 2 * chrom[..., 1] - chrom[..., 0] - chrom[..., 2]
    out = []
    for i in range(1, n):
        if stats[i, cv2.CC_STAT_AREA] * px_area < MIN_AREA_M2 * 0.5:
            continue
        comp = lab == i
        free = comp.copy()
        # split the component by height: neighbouring roofs and noise merge in 2-D
        hist, edges = np.histogram(hm[comp], bins=np.arange(0, hm[comp].max() + 2.0, 1.0))
        for b in np.argsort(hist)[::-1]:
            if hist[b] * px_area < MIN_AREA_M2 * MIN_FLAT_FRAC:
                break
            zp = float(np.median(hm[free & (hm >= edges[b]) & (hm < edges[b + 1])])) \
                if np.any(free & (hm >= edges[b]) & (hm < edges[b + 1])) else None
            if zp is None:
                continue
            sub = (free & (np.abs(hm - zp) <= FLAT_TOL_M)).astype(np.uint8)
            sub = cv2.morphologyEx(sub, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
            ns, sl, sst, _ = cv2.connectedComponentsWithStats(sub, connectivity=8)
            for j in range(1, ns):
                if sst[j, cv2.CC_STAT_AREA] * px_area < MIN_AREA_M2:
                    continue
                part = sl == j
                free &= ~part
                m = cv2.morphologyEx(part.astype(np.uint8), cv2.MORPH_CLOSE,
                                     np.ones((5, 5), np.uint8))
                m = _fill_holes(m)
                if float(np.mean(exg[m > 0])) > VEG_EXG:
                    continue
                full = cv2.resize(m, (top.shape[1], top.shape[0]),
                                  interpolation=cv2.INTER_NEAREST)
                out.append((full, float(np.median(hm[part]))))
    return out


def rim_regions(em: ElevationMap, top: np.ndarray, gsd_m: float) -> list[tuple[np.ndarray, float]]:
    """Blobs the NCC could not place inside a rim it placed at one height (see
    UNMATCHED_OPEN_M), with that rim, as ``roof_regions`` gives them."""
    hm = cv2.medianBlur(em.height.astype(np.float32), 5)
    matched = em.score >= MIN_SCORE
    px = gsd_m * em.scale
    unmatched = cv2.morphologyEx((~matched).astype(np.uint8), cv2.MORPH_CLOSE, _disc_se(1))
    unmatched = cv2.morphologyEx(unmatched, cv2.MORPH_OPEN,
                                 _disc_se(max(1, int(round(UNMATCHED_OPEN_M / px)))))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(unmatched, connectivity=8)
    band = _disc_se(max(1, int(round(RIM_BAND_M / px))))
    half_window = _disc_se(max(1, int(round(WINDOW_M / 2 / px))))
    out = []
    for j in range(1, n):
        if stats[j, cv2.CC_STAT_AREA] * px ** 2 < MIN_AREA_M2:
            continue
        x, y, w, h = (int(v) for v in stats[j, :4])
        r = band.shape[0]
        sl = (slice(max(y - r, 0), y + h + r), slice(max(x - r, 0), x + w + r))
        blob = lab[sl] == j
        ring = (cv2.dilate(blob.astype(np.uint8), band) > 0) & ~blob
        m, hh = matched[sl] & ring, hm[sl]
        high = m & (hh >= MIN_HEIGHT_M)
        if not high.any() or high.sum() < RIM_HIGH_FRAC * ring.sum() or \
                (m & (hh < MIN_HEIGHT_M)).sum() > RIM_GROUND_FRAC * ring.sum():
            continue
        zp = float(np.median(hh[high]))
        at = high & (np.abs(hh - zp) <= FLAT_TOL_M)
        if at.sum() < RIM_AT_FRAC * ring.sum():
            continue
        # the roof: the blob, and what the NCC placed at its rim's height (or on
        # equipment up to RIM_EQUIPMENT_M above it) joined to that rim (its
        # textured parts), closed over the band (no notch at a box on the
        # roof's edge), less the half window the NCC matched beyond the edge
        level = matched[sl] & (hh >= zp - FLAT_TOL_M) & (hh <= zp + RIM_EQUIPMENT_M)
        _, parts = cv2.connectedComponents(level.astype(np.uint8), connectivity=8)
        on_roof = np.isin(parts, np.unique(parts[at])) & level
        region = np.zeros(hm.shape, np.uint8)
        region[sl] = cv2.erode(_fill_holes(cv2.morphologyEx(
            (blob | on_roof).astype(np.uint8), cv2.MORPH_CLOSE, band)), half_window)
        if region.sum() * px ** 2 < MIN_AREA_M2:
            continue
        # equipment across a roof splits its interior in two: blobs sharing a
        # rim at one height are one roof
        for i, (other, zo) in enumerate(out):
            if abs(zo - zp) <= FLAT_TOL_M and (other & region).any():
                region = _fill_holes(region | other)
                del out[i]
                break
        out.append((region, zp))
    return [(cv2.resize(r, (top.shape[1], top.shape[0]), interpolation=cv2.INTER_NEAREST), zp)
            for r, zp in out]


def _watershed_edge(top: np.ndarray, mask: np.ndarray, band_px: int) -> np.ndarray:
    """A coarse roof mask whose edge lies within band_px of the roof's, that
    edge moved to the top view's strongest colour edge in the band (the
    watershed from the mask's core and from the ground beyond the band):
    ``sharpen_mask`` for a roof whose colours the views match at any height."""
    x0, y0, x1, y1 = _window(mask, 2 * band_px + 2)
    m = np.ascontiguousarray(mask[y0:y1, x0:x1])
    markers = np.zeros(m.shape, np.int32)
    markers[_disc(m, band_px) == 0] = 1
    markers[cv2.erode(m, _disc_se(band_px)) > 0] = 2
    out = np.zeros_like(mask)
    if not (markers == 2).any():
        return out
    roof = _watershed_roof(top[y0:y1, x0:x1], markers)
    if roof is not None:
        out[y0:y1, x0:x1] = roof
    return out


def _watershed_roof(window: np.ndarray, markers: np.ndarray) -> np.ndarray | None:
    """The roof (marker 2) the watershed grows on a top-view window's colours
    against the ground (marker 1): its largest part, holes filled; None if
    nothing is left."""
    blur = cv2.GaussianBlur(np.ascontiguousarray(window), (0, 0), 0.8)
    cv2.watershed(cv2.cvtColor(blur, cv2.COLOR_RGB2BGR), markers)
    m = cv2.morphologyEx((markers == 2).astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=4)
    if n <= 1:
        return None
    return _fill_holes((lab == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))).astype(np.uint8))


def _window(mask: np.ndarray, pad: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1): the mask's bounding box grown by pad pixels, within the image."""
    ys, xs = np.nonzero(mask)
    return (max(xs.min() - pad, 0), max(ys.min() - pad, 0),
            min(xs.max() + pad + 1, mask.shape[1]), min(ys.max() + pad + 1, mask.shape[0]))


def _disc_se(radius_px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius_px + 1,) * 2)


def _fill_holes(mask: np.ndarray) -> np.ndarray:
    cnts, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = np.zeros_like(mask)
    cv2.drawContours(out, cnts, -1, 1, thickness=cv2.FILLED)
    return out


def _noise_floor(d_roof: np.ndarray, roofish: np.ndarray, core: np.ndarray) -> float:
    """Typical disagreement at roof height on the roof's interior: the level a
    confirmed roof pixel reaches, whatever the renderer's noise and texture."""
    inner = cv2.erode((roofish & core).astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
    vals = d_roof[inner] if inner.sum() >= 50 else d_roof[roofish]
    return float(np.median(vals)) + 1e-3


def _best_half(per_view: list[np.ndarray]) -> np.ndarray:
    """Mean of the better-matching half of the views, per pixel.

    A ground point next to a wall is hidden from the views behind the
    building, but seen by the others; a roof point is seen by all.
    """
    d = np.sort(np.stack(per_view), axis=0)
    return d[: max(1, (len(per_view) + 1) // 2)].mean(axis=0)


def roof_disagreement(top: np.ndarray, top_cam: OrthoCamera, views, cams, z: float,
                      x0: int, y0: int, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """(d_roof, d_ground) on a top-view window: the better half of the views'
    colour disagreement with the top view, re-projected to height z and to
    the ground, smoothed over 1 m."""
    gsd = top_cam.gsd_m
    tl = _lab(np.ascontiguousarray(top[y0:y0 + h, x0:x0 + w]))
    k = max(int(round(1.0 / gsd)) | 1, 3)

    def dis(zz: float) -> np.ndarray:
        d = _best_half([np.abs(_warped_lab(v, top_cam, c, zz, x0, y0, w, h) - tl).sum(-1)
                        for v, c in zip(views, cams)])
        return cv2.boxFilter(d, -1, (k, k))
    return dis(z), dis(0.0)


def _disc(mask: np.ndarray, radius_px: int) -> np.ndarray:
    return cv2.dilate(mask.astype(np.uint8), _disc_se(radius_px))


def _component_on(cand: np.ndarray, core: np.ndarray) -> np.ndarray:
    """The connected component of cand that overlaps core the most (bool)."""
    n, lab, _, _ = cv2.connectedComponentsWithStats(cand.astype(np.uint8), connectivity=4)
    if n <= 1:
        return np.zeros(cand.shape, bool)
    ov = np.bincount(lab[core], minlength=n)
    ov[0] = 0
    return lab == int(np.argmax(ov)) if ov.max() > 0 else np.zeros(cand.shape, bool)


def sharpen_mask(top: np.ndarray, top_cam: OrthoCamera, views, cams, mask: np.ndarray,
                 z: float) -> tuple[np.ndarray, float]:
    """Full-resolution roof mask of a coarse region, and its parallax ratio.

    Roof where the obliques re-projected to the roof's height agree with the
    top view better than re-projected to the ground *and* about as well as
    on the roof's core (its noise floor): a parallax confirmation that a
    shadow, a shaded wall's foot or a street no view sees never passes.
    Confirmed pixels may reach GROW_M beyond the coarse region, so a roof
    the plane sweep only found in pieces (dark, texture-poor) comes back
    whole.  The ratio is the mean disagreement at the ground over that at
    roof height on the mask: a roof is far worse at the ground, a shadow or
    anything else painted on the ground is not (``MIN_PARALLAX``).
    """
    gsd = top_cam.gsd_m
    x0, y0, x1, y1 = _window(mask, int(round(max(3.0, GROW_M + 1.0) / gsd)))
    w, h = x1 - x0, y1 - y0
    tl = _lab(np.ascontiguousarray(top[y0:y1, x0:x1]))
    k = max(int(round(1.0 / gsd)) | 1, 3)
    d_roof, d_ground = roof_disagreement(top, top_cam, views, cams, z, x0, y0, w, h)
    core = mask[y0:y1, x0:x1] > 0
    near = _disc(core, int(round(NEAR_M / gsd))) > 0
    reach = _disc(core, int(round(GROW_M / gsd))) > 0
    out = np.zeros_like(mask)
    # markers: surely roof, surely ground; the watershed on the top view's
    # colours settles the rest at the strongest edge in between
    roofish = ((d_roof < SURE_ROOF_RATIO * d_ground) & reach).astype(np.uint8)
    roofish = cv2.morphologyEx(roofish, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8)) > 0
    roofish = _component_on(roofish, core)
    if not roofish.any():
        return out, 0.0
    # parallax confirmation, relative to the roof's own noise floor (so it
    # holds for any renderer's noise and texture)
    floor = _noise_floor(d_roof, roofish, core)
    confirmed = (roofish & (d_roof < CONFIRM_FACTOR * floor)).astype(np.uint8)
    confirmed = cv2.morphologyEx(confirmed, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8)) > 0
    confirmed = _component_on(confirmed, core | near)
    # dark uniform ground matches dark anything at roof height (a street in
    # the shade of its own canyon: Mitsuba canyon 602, a 3 m bulge over it);
    # confirmed pixels far darker than the roof and as dark as the shade on
    # the ground around are that ground, and the watershed places them
    confirmed = _component_on(confirmed & ~_shade_like(tl[..., 0], confirmed & core, reach),
                              core | near)
    near_confirmed = _disc(confirmed, int(round(NEAR_M / gsd))) > 0
    allowed = near | near_confirmed
    sure_roof = cv2.erode(confirmed.astype(np.uint8), np.ones((k, k), np.uint8))
    if not sure_roof.any():
        return out, 0.0
    d_col = _roof_colour_distance(tl, sure_roof > 0)
    # on a uniform roof wider than its height the ground's re-projection
    # lands, in the views on the far side, on the same roof: the better half
    # agrees at the ground as well as at the roof's height.  A pixel of the
    # roof's colour matching at roof height as well as the roof does is
    # therefore no ground by parallax; the watershed places it (Mitsuba
    # canyon 102: a 9 m bite of the interior, IoU 0.84 -> 0.97)
    parallax_ground = (d_ground < ROOF_RATIO * d_roof) & ~(
        (d_col < ROOF_COLOUR_DE) & (d_roof < CONFIRM_FACTOR * floor))
    unplaced = ~allowed | (d_roof > REJECT_FACTOR * floor)
    unplaced &= ~_roof_coloured(d_col, sure_roof > 0, confirmed, near_confirmed, parallax_ground,
                                gsd)
    # undecided pixels far darker than the roof are its shadow on the ground
    # (texture-poor, so the obliques cannot place them)
    roof_l = np.median(tl[..., 0][sure_roof > 0])
    sure_ground = parallax_ground | unplaced | ((tl[..., 0] < roof_l - SHADOW_DL) & (sure_roof == 0))
    sure_ground = _without_specks(sure_ground, MIN_MARKER_M2 / gsd ** 2)
    markers = np.zeros((h, w), np.int32)
    markers[sure_ground] = 1
    markers[sure_roof > 0] = 2
    big = _watershed_roof(top[y0:y1, x0:x1], markers)
    if big is None:
        return out, 0.0
    out[y0:y1, x0:x1] = big
    return out, _parallax(big, d_roof, d_ground, gsd)


def _shade_like(lightness: np.ndarray, inner: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Pixels of the window (bool) darker than the roof's interior ``inner`` by
    SHADOW_DL and within SHADE_GROUND_DL of the shade on the ground beyond
    ``reach`` (its darkest SHADE_PERCENTILE); none when the interior is too
    small to judge.  A taller building's shadow on a roof is lighter than the
    one on the street (the roof's albedo is kept: raster low sun 501's shaded
    roof part L* 39, the street's shadow 12), so a shaded roof stays."""
    if inner.sum() < 50:
        return np.zeros(lightness.shape, bool)
    beyond = lightness[~reach] if (~reach).sum() > 100 else lightness.ravel()
    shade = float(np.percentile(beyond, SHADE_PERCENTILE))
    return lightness < min(np.median(lightness[inner]) - SHADOW_DL, shade + SHADE_GROUND_DL)


def _roof_colour_distance(tl: np.ndarray, sure_roof: np.ndarray) -> np.ndarray:
    """Delta E of each pixel of the window (Lab tl, lightly smoothed) from the
    sure roof's median colour."""
    sm = cv2.GaussianBlur(tl, (0, 0), 1.0)
    return np.linalg.norm(sm - np.median(sm[sure_roof], axis=0), axis=2)


def _roof_coloured(d_col: np.ndarray, sure_roof: np.ndarray, confirmed: np.ndarray,
                   near_confirmed: np.ndarray, parallax_ground: np.ndarray, gsd: float
                   ) -> np.ndarray:
    """Undecided pixels of the sure roof's colour that the views could not place
    (bool; see ROOF_COLOUR_DE), or none where the ground around the roof has
    its colour too.  d_col: the window's ``_roof_colour_distance``; masks on
    the same window (near_confirmed: within NEAR_M of the confirmed roof)."""
    ring = (_disc(confirmed, int(round(ROOF_RING_M / gsd))) > 0) & ~near_confirmed
    if not ring.any() or np.median(d_col[ring]) <= ROOF_RING_FACTOR * ROOF_COLOUR_DE:
        return np.zeros(d_col.shape, bool)
    like = (d_col < ROOF_COLOUR_DE) & ~parallax_ground & \
        (_disc(confirmed, int(round(ROOF_COLOUR_REACH_M / gsd))) > 0)
    return _component_on(like | sure_roof, sure_roof) & ~sure_roof


def _without_specks(mask: np.ndarray, min_px: float) -> np.ndarray:
    """mask (bool) without its 8-connected parts smaller than min_px pixels."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    keep = stats[:, cv2.CC_STAT_AREA] >= min_px
    keep[0] = False
    return keep[lab]


def _grown_on(top: np.ndarray, top_cam: OrthoCamera, views, cams, core: np.ndarray,
              sharp: np.ndarray, z: float) -> np.ndarray:
    """The sharpened mask grown on from itself while it reaches GROW_M's limit around
    the coarse region (at most GROW_PASSES more passes, each GROW_MIN_GAIN larger).

    A roof the plane sweep found at one end (its texture: the equipment, a
    marking) is confirmed only GROW_M from there, and the rest, proposed later
    as a region of its own, then overlaps a taken roof and is dropped (Mitsuba
    dark roofs 303: a third of a 27 m roof cut off along that limit).  A pass
    adds only what lies beyond the reach of the one before: what that one
    judged (a courtyard notch left out, say) stays judged.
    """
    gsd = top_cam.gsd_m
    seed = core > 0
    out = sharp > 0
    for _ in range(GROW_PASSES):
        limit = _disc(seed, int(round((GROW_M - 1.0) / gsd))) > 0
        if not out.any() or not (out & ~limit).any():
            break
        wider, _ = sharpen_mask(top, top_cam, views, cams, out.astype(np.uint8), z)
        beyond = (wider > 0) & ~(_disc(seed, int(round(GROW_M / gsd))) > 0)
        grown = _fill_holes(_component_on(out | beyond, out).astype(np.uint8)) > 0
        if grown.sum() < GROW_MIN_GAIN * out.sum():
            break
        seed, out = out, grown
    return out.astype(sharp.dtype)


def _merged_with(mask: np.ndarray, z: float, taken: np.ndarray, fps: list[Footprint],
                 masks: list[np.ndarray], gsd: float) -> tuple[np.ndarray, int] | None:
    """(union mask, index of the footprint it joins) for a confirmed roof mask that
    overlaps a roof already taken but has a part of its own (MERGE_OWN_SHARE of it, at
    least MIN_AREA_M2), if that roof is at its height (within FLAT_TOL_M) and the only
    one it touches; else None.

    The same roof found twice, each time in part (its textured end by the
    plane sweep, the rest by the colour sweep), is one roof: the second find
    used to be dropped with the part only it had (Mitsuba dark roofs 303: a
    third of a roof).
    """
    m = mask > 0
    own = int((m & ~taken).sum())
    if own < max(MERGE_OWN_SHARE * m.sum(), MIN_AREA_M2 / gsd ** 2):
        return None
    touched = [i for i, k in enumerate(masks) if (m & (k > 0)).any()]
    if len(touched) != 1 or abs(fps[touched[0]].stereo_height_m - z) > FLAT_TOL_M:
        return None                       # two roofs (and the street between), or another height
    i = touched[0]
    return _fill_holes((m | (masks[i] > 0)).astype(np.uint8)), i


def texture_gain(top: np.ndarray, top_cam: OrthoCamera, views, cams, mask: np.ndarray,
                 z: float) -> float:
    """NCC of the views with the top view on the mask re-projected at height z,
    less that at the ground (``refine_height``'s aggregate of the views)."""
    _, at_z = refine_height(top, top_cam, views, cams, mask, z, span=0.0)
    _, at_0 = refine_height(top, top_cam, views, cams, mask, 0.0, span=0.0)
    return at_z - at_0


def wall_corners(mask: np.ndarray, top_cam: OrthoCamera, lines, z: float,
                 others: list[np.ndarray] = ()) -> int:
    """Corners of the mask's rough polygon whose vertical edge in the obliques
    (``lines``: ``heights.vertical_lines`` per view) reaches the roof height z
    (within the height stage's agreement tolerance).  Corners within
    ADJACENT_M of a footprint in ``others`` (world polygons) are not counted:
    the edge there may be that building's wall, not one of the region's own."""
    from .geometry import point_polygon_distance
    from .heights import estimate_height
    poly = _rough_polygon(mask, top_cam.gsd_m)
    if len(poly) < 3:
        return 0
    world = top_cam.to_plane(poly, 0.0)[:, :2]
    est = estimate_height(world, lines, z, float("inf"), WITNESS_END_ON_DEG)
    if not len(others) or not est.corners_used:
        return est.corners_used
    own = np.ones(len(world), bool)
    for o in others:
        own &= point_polygon_distance(world, o) > ADJACENT_M
    n = 0
    for vl, found in zip(lines, est.lines):
        feet = vl.cam.project(np.column_stack([world, np.zeros(len(world))]))
        for u, _, v, _ in found:          # the corner whose foot this edge stands on
            n += int(own[int(np.argmin(np.hypot(feet[:, 0] - u, feet[:, 1] - v)))])
    return n


def _confirmed(top, top_cam, views, cams, mask, z, parallax, lines) -> bool:
    """A roof by its colour parallax, or, where the colours are not decisive,
    by its texture's parallax or a wall (see MIN_PARALLAX)."""
    if parallax >= MIN_PARALLAX:
        return True
    if parallax < MIN_PARALLAX_TEXTURE:
        return False
    if texture_gain(top, top_cam, views, cams, mask, z) >= MIN_NCC_GAIN:
        return True
    return wall_corners(mask, top_cam, lines(), z) >= MIN_WALL_CORNERS


def witnessed(top, top_cam, views, cams, mask, z, lines, others=()) -> bool:
    """A roof's second witness: its texture's parallax or a wall of its own
    (not at a corner it shares with ``others``, see ``wall_corners``)."""
    if texture_gain(top, top_cam, views, cams, mask, z) >= MIN_NCC_GAIN:
        return True
    return wall_corners(mask, top_cam, lines(), z, others) >= MIN_WALL_CORNERS


def wall_shadows(top: np.ndarray, top_cam: OrthoCamera, views, cams, fps: list[Footprint],
                 masks: list[np.ndarray], lines) -> set[int]:
    """Indices of the footprints that are ground beside a witnessed neighbour
    (see ADJACENT_M): no texture parallax, no wall of their own, touching the
    neighbour and inside the shadow its height casts with the measured sun
    or the ground it hides from most views."""
    from .sun import estimate_sun, shadow_mask
    gsd = top_cam.gsd_m
    near = [_disc(m > 0, int(round(ADJACENT_M / gsd))) > 0 for m in masks]
    adj = [[j for j in range(len(fps)) if j != i and (near[i] & (masks[j] > 0)).any()]
           for i in range(len(fps))]
    if not any(adj):
        return set()
    # a caster counts every corner; a candidate only walls of its own (a
    # shadow along a wall ends at that wall's corners)
    wit = [witnessed(top, top_cam, views, cams, m, f.stereo_height_m, lines)
           for f, m in zip(fps, masks)]
    weak = [i for i in range(len(fps)) if any(wit[j] for j in adj[i]) and not (
        wit[i] and witnessed(top, top_cam, views, cams, masks[i], fps[i].stereo_height_m, lines,
                             [fps[j].polygon_m for j in adj[i]]))]
    caster = [w and i not in weak for i, w in enumerate(wit)]
    weak = [i for i in weak if any(caster[j] for j in adj[i])]
    if not weak:
        return set()
    sun = estimate_sun(top, top_cam, [(f.polygon_m, f.stereo_height_m)
                                      for f, c in zip(fps, caster) if c],
                       [f.polygon_m for f in fps])
    if sun is None:
        return set()
    tol = int(round(SHADOW_TOL_M / gsd))
    core = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(MIN_WIDTH_M / gsd) | 1,) * 2)
    shape = top.shape[:2]
    out = set()
    for i in weak:
        mi = masks[i] > 0
        near_c = [j for j in adj[i] if caster[j]]
        prisms = [(fps[j].polygon_m, fps[j].stereo_height_m) for j in near_c]
        # the ground the neighbours shade, and the ground they hide from more
        # than half the views (a camera is a sun for what it cannot see): the
        # colour parallax takes the better half of the views, so there it
        # reads a roof's
        sh = shadow_mask(top_cam, shape, prisms, sun.step) | hidden_from_most(
            top_cam, cams, shape, prisms)
        sh = (_disc(sh, tol) > 0) & ~np.any([masks[j] > 0 for j in near_c], axis=0)
        if not (mi & sh).any():
            continue
        # what they leave must stand as a building by itself: large enough (a
        # tree's shadow beside the wall's is not) and a roof by its colours'
        # parallax alone (it has no other witness)
        rest = (mi & ~sh).astype(np.uint8)
        cover = 1.0 - rest.sum() / max(int(mi.sum()), 1)
        if cover >= SHADOW_COVER or rest.sum() * gsd ** 2 < MIN_AREA_M2 \
                or not cv2.erode(rest, core).any() \
                or _rest_parallax(top, top_cam, views, cams, rest, fps[i].stereo_height_m) \
                < MIN_PARALLAX:
            out.add(i)
    return out


def hidden_per_view(top_cam: OrthoCamera, cams, shape: tuple[int, int],
                    casters: list[tuple[np.ndarray, float]]) -> list[np.ndarray]:
    """Per view, (H, W) bool: the top-view ground that the casters (world
    polygon, height) hide from it, their footprints included (a camera is a
    sun for what it cannot see)."""
    from .sun import shadow_mask
    return [shadow_mask(top_cam, shape, casters,
                        c.horizontal / np.tan(np.radians(c.elevation_deg))) for c in cams]


def hidden_from_most(top_cam: OrthoCamera, cams, shape: tuple[int, int],
                     casters: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """(H, W) bool: the ground the casters hide from more than half the views."""
    hidden = sum(m.astype(int) for m in hidden_per_view(top_cam, cams, shape, casters))
    return hidden > len(cams) / 2


def _hidden_cover(top_cam: OrthoCamera, cams, shape: tuple[int, int],
                  casters: list[tuple[np.ndarray, float]], mask: np.ndarray) -> float:
    """Share of mask's pixels that the casters hide from more than half the views."""
    casters = [(p, h) for p, h in casters if h > 0]
    if not casters:
        return 0.0
    mi = mask > 0
    return float((mi & hidden_from_most(top_cam, cams, shape, casters)).sum()
                 / max(int(mi.sum()), 1))


def hidden_ground(top_cam: OrthoCamera, cams, shape: tuple[int, int], fps: list[Footprint],
                  masks: list[np.ndarray], parallax: list[float] | None = None) -> set[int]:
    """Indices of the footprints that lie (HIDDEN_COVER) in ground the other
    footprints hide from more than half the views (see HIDDEN_COVER), unless
    (``parallax``: each one's colour parallax) the views see it at its own
    height and its parallax is a roof's beyond doubt (HIDDEN_ROOF_PARALLAX)."""
    out = set()
    for i, m in enumerate(masks):
        others = [(f.polygon_m, f.stereo_height_m) for j, f in enumerate(fps) if j != i]
        if _hidden_cover(top_cam, cams, shape, others, m) <= HIDDEN_COVER:
            continue
        z = fps[i].stereo_height_m
        if parallax is not None and parallax[i] >= HIDDEN_ROOF_PARALLAX and _hidden_cover(
                top_cam, cams, shape, [(p, h - z) for p, h in others], m) <= HIDDEN_COVER:
            continue
        out.add(i)
    return out


def _rest_parallax(top, top_cam: OrthoCamera, views, cams, mask: np.ndarray, z: float) -> float:
    """``_parallax`` of a full-resolution mask at height z (see MIN_PARALLAX)."""
    x0, y0, x1, y1 = _window(mask, int(round(3.0 / top_cam.gsd_m)))
    d_roof, d_ground = roof_disagreement(top, top_cam, views, cams, z, x0, y0, x1 - x0, y1 - y0)
    return _parallax(np.ascontiguousarray(mask[y0:y1, x0:x1]), d_roof, d_ground, top_cam.gsd_m)


def _parallax(roof: np.ndarray, d_roof: np.ndarray, d_ground: np.ndarray, gsd: float) -> float:
    """Mean disagreement at the ground over that at roof height, on the roof's
    border band (BAND_M wide), where a roof at any height h >= MIN_HEIGHT_M
    shifts between the views by more than the band (h / tan(e)); deep inside
    a large uniform roof both heights agree and would only dilute it."""
    inner = cv2.erode(roof, np.ones((3, 3), np.uint8), iterations=max(1, int(BAND_M / gsd)))
    band = (roof > 0) & (inner == 0)
    if band.sum() < 20:
        band = roof > 0
    return float(d_ground[band].mean() / max(d_roof[band].mean(), 1e-3))


def _rough_polygon(mask: np.ndarray, gsd_m: float) -> np.ndarray:
    cnts, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = max(cnts, key=cv2.contourArea)
    p = cv2.approxPolyDP(c, SIMPLIFY_M / gsd_m, True)[:, 0, :].astype(float) + 0.5
    p = _drop_small_corners(p, MIN_CORNER_M2 / gsd_m ** 2)
    return _drop_short_edges(p, MIN_EDGE_M / gsd_m)


def _drop_short_edges(p: np.ndarray, min_len: float) -> np.ndarray:
    """Replace edges shorter than min_len by the meeting point of their neighbours."""
    p = [np.asarray(v, float) for v in p]
    changed = True
    while changed and len(p) > 3:
        changed = False
        k = len(p)
        lens = [np.linalg.norm(p[(i + 1) % k] - p[i]) for i in range(k)]
        i = int(np.argmin(lens))
        if lens[i] >= min_len:
            break
        a0, a1 = p[(i - 1) % k], p[i]
        b0, b1 = p[(i + 1) % k], p[(i + 2) % k]
        x = line_intersection(a0, a1 - a0, b1, b0 - b1)
        mid = (a1 + b0) / 2
        if x is None or np.linalg.norm(x - mid) > 2.5 * min_len:
            x = mid
        j = (i + 1) % k
        p[i] = x
        del p[j]
        changed = True
    return np.array(p)


def _warped_lab(view_img: np.ndarray, top_cam: OrthoCamera, cam: OrthoCamera, z: float,
                x0: int, y0: int, w: int, h: int) -> np.ndarray:
    """The oblique view re-projected into a top-view window, as if all were at height z."""
    m = _index_affine(view_to_view(top_cam, cam, z))
    shift = np.array([[1, 0, x0], [0, 1, y0], [0, 0, 1]], float)
    m = (np.vstack([m, [0, 0, 1]]) @ shift)[:2]
    wv = cv2.warpAffine(view_img, m, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                        borderMode=cv2.BORDER_REFLECT)
    return _lab(wv)


def refine_height(top: np.ndarray, top_cam: OrthoCamera, views, cams, mask: np.ndarray,
                  z0: float, span: float = 1.0, step: float = 0.1,
                  rim: bool = False) -> tuple[float, float]:
    """Plane-sweep the roof region around z0; returns (height, the interior's NCC there).

    The interior (eroded by a metre, what stands on the roof left out) decides
    where the roof has texture.  Where it has none (best NCC under
    TEXTURELESS_NCC) the sweep's maximum is noise: on the development sets
    it landed 0.4 m high on average on dark roofs (up to 1.2 m), and the
    outline snapped at that height came in by 0.2-0.5 m.  With ``rim`` (the
    mask is an outline, not a coarse region) the rim's curve (RIM_IN_M
    inside to RIM_OUT_M outside the outline, whose roof-to-ground step lines
    up at the roof's height only) is then added to the interior's; a maximum
    at either end of the sweep is no peak, and the interior's alone decides.
    """
    g_all = cv2.cvtColor(top, cv2.COLOR_RGB2GRAY).astype(np.float32)
    grays = [cv2.cvtColor(v, cv2.COLOR_RGB2GRAY).astype(np.float32) for v in views]
    zs = np.arange(max(z0 - span, 0), z0 + span + 1e-9, step)
    if len(zs) == 0:
        return z0, -2.0
    inner = _ncc_curve(g_all, _interior_pixels(g_all, mask, top_cam.gsd_m), grays,
                       top_cam, cams, zs)
    best = int(np.argmax(inner))
    if rim and len(zs) >= 3 and inner.max() < TEXTURELESS_NCC:
        both = inner + _ncc_curve(g_all, _rim_pixels(mask, top_cam.gsd_m), grays,
                                  top_cam, cams, zs)
        i = int(np.argmax(both))
        if 0 < i < len(zs) - 1:
            best = i
    return float(zs[best]), float(inner[best])


def _interior_pixels(gray: np.ndarray, mask: np.ndarray, gsd_m: float) -> np.ndarray:
    """(N, 2) pixel centres of the roof a metre in from its outline (all of it if
    too small), without what stands on it (robust outliers of the top's grey)."""
    k = int(round(1.0 / gsd_m)) * 2 + 1
    inner = cv2.erode(mask, np.ones((k, k), np.uint8))
    ys, xs = np.nonzero(inner if inner.sum() > 200 else mask)
    vals = gray[ys, xs]
    med = np.median(vals)
    mad = np.median(np.abs(vals - med)) + 1.0
    keep = np.abs(vals - med) < 3.0 * mad
    return _at_most(np.column_stack([xs[keep] + 0.5, ys[keep] + 0.5]))


def _rim_pixels(mask: np.ndarray, gsd_m: float) -> np.ndarray:
    """(N, 2) pixel centres from RIM_IN_M inside the outline to RIM_OUT_M outside it."""
    m = (mask > 0).astype(np.uint8)
    inside = cv2.distanceTransform(m, cv2.DIST_L2, 5) * gsd_m
    outside = cv2.distanceTransform(1 - m, cv2.DIST_L2, 5) * gsd_m
    ys, xs = np.nonzero(((m > 0) & (inside <= RIM_IN_M)) | ((m == 0) & (outside <= RIM_OUT_M)))
    return _at_most(np.column_stack([xs + 0.5, ys + 0.5]))


def _at_most(uv: np.ndarray, n: int = 6000) -> np.ndarray:
    """A seeded sample of n of the points (all if fewer): the sweep's cost bound."""
    if len(uv) <= n:
        return uv
    return uv[np.random.default_rng(0).choice(len(uv), n, replace=False)]


def _ncc_curve(gray: np.ndarray, uv: np.ndarray, grays: list[np.ndarray],
               top_cam: OrthoCamera, cams, zs: np.ndarray) -> np.ndarray:
    """(len(zs),) NCC of the top view's grey at uv with each oblique re-projected
    to each height, the worst view left out (three or more) and the rest averaged."""
    if len(uv) < 2:
        return np.full(len(zs), -2.0)
    g_top = gray[np.floor(uv[:, 1]).astype(int), np.floor(uv[:, 0]).astype(int)]
    a_ = g_top - g_top.mean()
    out = np.empty(len(zs))
    for n, z in enumerate(zs):
        nccs = []
        for g, cam in zip(grays, cams):
            a = view_to_view(top_cam, cam, float(z))
            q = uv @ a[:, :2].T + a[:, 2] - 0.5
            s = cv2.remap(g, q[:, 0].astype(np.float32).reshape(1, -1),
                          q[:, 1].astype(np.float32).reshape(1, -1), cv2.INTER_LINEAR)[0]
            b_ = s - s.mean()
            nccs.append(float(np.sum(a_ * b_) / np.sqrt(np.sum(a_ ** 2) * np.sum(b_ ** 2) + 1e-6)))
        nccs = np.sort(nccs)
        out[n] = float(np.mean(nccs[1:] if len(nccs) >= 3 else nccs))
    return out


def _sample(img: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear sample of (H, W[, C]) at continuous pixel coords (..., 2)."""
    shp = pts.shape[:-1]
    q = pts.reshape(-1, 2).astype(np.float32) - 0.5
    out = cv2.remap(img, q[:, 0].reshape(1, -1), q[:, 1].reshape(1, -1), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REFLECT)
    return out.reshape(shp + img.shape[2:])


def _step_curve(d: np.ndarray, band: int) -> np.ndarray:
    """(O - 2 band,) outside-minus-inside mean of a disagreement profile d (O,)."""
    c = np.concatenate([[0.0], np.cumsum(d)])
    idx = np.arange(band, len(d) - band)
    inside = (c[idx + 1] - c[idx + 1 - band]) / band
    outside = (c[idx + 1 + band] - c[idx + 1]) / band
    return outside - inside


def _step_offset(dis: np.ndarray, offs: np.ndarray, band: int,
                 ground: np.ndarray | None = None) -> tuple[float, float]:
    """Where the roof stops matching, from per-view disagreement dis (K, S, O).

    Each view's step curve is normalised and the curves are added: a view
    whose wall happens to look like the ground outside only weakens the
    evidence, it does not move it.  Returns (offset, mean step strength).
    """
    total = 0.0
    strength = []
    for dk in dis:
        st = _step_curve(np.median(dk, axis=0), band)
        m = st.max()
        strength.append(m)
        if m > 0:
            total = total + st / m
    # at the ground, a view facing the wall agrees outside (open ground) and
    # not inside (the wall): the step the other way, at the wall's foot
    for dk in (ground if ground is not None else []):
        st = -_step_curve(np.median(dk, axis=0), band)
        m = st.max()
        if m > 0:
            total = total + GROUND_STEP_WEIGHT * st / m
    if np.ndim(total) == 0:
        return 0.0, 0.0
    i = int(np.argmax(total))
    sub = 0.0
    if 0 < i < len(total) - 1:
        y0, y1, y2 = total[i - 1], total[i], total[i + 1]
        den = y0 - 2 * y1 + y2
        sub = float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5)) if abs(den) > 1e-9 else 0.0
    k = band + i
    step = offs[1] - offs[0]
    return float(offs[k] + 0.5 * step + sub * step), float(np.mean(strength))


def _snap_edge(a, b, n, top_lab, view_labs, gsd_m, ground_labs=(), exclude=None):
    """Move edge a->b along outward normal n to the roof outline; returns (point, dir) or None.

    The outline is where the top view stops agreeing with the obliques
    re-projected to the roof's height: inside, both show the same roof;
    outside, the top view shows ground and the obliques walls or ground
    elsewhere.  Image edges on the ground (shadows, curbs, markings) and on
    walls do not move it.  ``exclude`` (a mask of the window): samples whose
    profile crosses it are left out (a car parked at the wall).
    """
    d = b - a
    length = np.linalg.norm(d)
    t = d / length
    s = np.arange(0.12 * length, 0.88 * length, 1.0)
    rng = SNAP_RANGE_M / gsd_m
    step = 0.25
    offs = np.arange(-rng, rng + 1e-9, step)
    band = max(int(round(3.0 / step)), 2)
    if exclude is not None and len(s):
        cross = a + s[:, None, None] * t + offs[None, :, None] * n
        q = np.clip(np.floor(cross).astype(int), 0, [exclude.shape[1] - 1, exclude.shape[0] - 1])
        s = s[~exclude[q[..., 1], q[..., 0]].any(axis=1)]
    if len(s) < 6:
        return None
    pts = a + s[:, None, None] * t + offs[None, :, None] * n          # (S, O, 2)
    lt = _sample(top_lab, pts)
    dis = np.stack([np.abs(_sample(v, pts) - lt).sum(axis=-1) for v in view_labs])
    gdis = np.stack([np.abs(_sample(v, pts) - lt).sum(axis=-1) for v in ground_labs]) \
        if len(ground_labs) else None
    off, strength = _step_offset(dis, offs, band, gdis)
    if strength <= 0:
        return None
    if gdis is not None:
        # the wall's foot, as each facing view alone sees it: they must agree
        # with each other and with the result, or the ground step is not the
        # wall's (a car at its foot, a wall the roof's colour)
        feet = [offs[band + int(np.argmax(-_step_curve(np.median(dk, axis=0), band)))]
                for dk in gdis]
        if len(feet) < 2 or max(feet + [off]) - min(feet + [off]) > SHADED_AGREE_M / gsd_m:
            return None
    # the edge's direction: the step in each third of the edge
    thirds = np.array_split(np.arange(len(s)), 3)
    loc, pos = [], []
    for part in thirds:
        o, st = _step_offset(dis[:, part], offs, band, None if gdis is None else gdis[:, part])
        if st > 0.3 * strength and abs(o - off) < 2.0:
            loc.append(o)
            pos.append(s[part].mean())
    coef = np.array([0.0, off])
    if len(loc) == 3:
        c = np.polyfit(pos, loc, 1)
        if np.max(np.abs(np.polyval(c, pos) - loc)) < 0.6 and abs(c[0]) * length < 3.0:
            coef = c
    p0 = a + n * np.polyval(coef, 0.0)
    p1 = a + t * length + n * np.polyval(coef, length)
    return p0, (p1 - p0) / np.linalg.norm(p1 - p0)


def _moved_in(line, a, b, n, max_in_px: float) -> bool:
    """The snapped line (point, dir) lies inside edge a->b (outward normal n) at both
    ends, by at most max_in_px."""
    p0, d0 = line
    for q in (a, b):
        x = line_intersection(p0, d0, q, n)
        if x is None or not -max_in_px <= np.dot(x - q, n) <= 0.0:
            return False
    return True


def _outward(poly: np.ndarray) -> np.ndarray:
    """(k, 2) outward unit normals in pixel coordinates (any winding)."""
    x, y = poly.T
    signed = np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))
    d = np.roll(poly, -1, axis=0) - poly
    n = np.column_stack([d[:, 1], -d[:, 0]]) * (1 if signed > 0 else -1)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def snap_polygon(poly: np.ndarray, top: np.ndarray, top_cam: OrthoCamera, views, cams,
                 z: float, sun_dir: np.ndarray | None = None,
                 hidden: list[np.ndarray] | None = None, edges: set[int] | None = None,
                 exclude: np.ndarray | None = None,
                 max_in_m: float | None = None) -> np.ndarray | None:
    """Snap each edge of a rough roof polygon to the roof outline at height z.

    With ``sun_dir`` (unit ground vector towards the sun) only the edges
    whose wall is turned from the sun move, only inwards, and the views
    facing that wall add the step they show at the ground (SHADED_COS),
    those that see the ground in front of it (``hidden``: per view, the
    top-view pixels of ground the buildings hide from it).  ``edges``: only
    these (edge i runs from vertex i to i + 1) move, the others stay;
    ``exclude``: a top-view mask whose pixels the snapping leaves out;
    ``max_in_m``: an edge may only come in, by at most this (else it stays)."""
    gsd = top_cam.gsd_m
    pad = int(SNAP_RANGE_M / gsd) + 6
    x0, y0 = np.maximum(np.floor(poly.min(0)).astype(int) - pad, 0)
    x1 = min(int(np.ceil(poly[:, 0].max())) + pad, top.shape[1])
    y1 = min(int(np.ceil(poly[:, 1].max())) + pad, top.shape[0])
    w, h = x1 - x0, y1 - y0
    top_lab = _lab(np.ascontiguousarray(top[y0:y1, x0:x1]))
    view_labs = [_warped_lab(v, top_cam, c, z, x0, y0, w, h) for v, c in zip(views, cams)]
    local = poly - [x0, y0]
    normals = _outward(local)
    lines = []
    k = len(local)
    skip = exclude[y0:y1, x0:x1] > 0 if exclude is not None else None
    if sun_dir is not None:
        ground_labs = [_warped_lab(v, top_cam, c, 0.0, x0, y0, w, h) for v, c in zip(views, cams)]
        o = top_cam.to_plane(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), 0.0)[:, :2]
        nw = normals @ np.column_stack([o[1] - o[0], o[2] - o[0]]).T
        nw /= np.linalg.norm(nw, axis=1, keepdims=True)
        facing = np.array([[c.horizontal @ n < -SHADED_COS for c in cams] for n in nw])
        if hidden is not None:
            # a facing view sees the wall's foot only if the ground in front of
            # it is not hidden (by the block across a canyon street, say)
            for i in range(k):
                a, b = local[i], local[(i + 1) % k]
                front = (a + np.linspace(0.1, 0.9, 9)[:, None, None] * (b - a)
                         + np.linspace(0.3, 2.0, 4)[None, :, None] / gsd * normals[i]).reshape(-1, 2)
                q = np.clip(np.floor(front + [x0, y0]).astype(int), 0,
                            [top.shape[1] - 1, top.shape[0] - 1])
                for j, hm in enumerate(hidden):
                    if facing[i, j] and hm[q[:, 1], q[:, 0]].mean() > 0.2:
                        facing[i, j] = False
    for i in range(k):
        if edges is not None and i not in edges:
            a, b = local[i], local[(i + 1) % k]
            lines.append((a, (b - a) / np.linalg.norm(b - a)))
            continue
        if sun_dir is not None:
            a, b = local[i], local[(i + 1) % k]
            keep = (a, (b - a) / np.linalg.norm(b - a))
            r = None
            if nw[i] @ sun_dir < -SHADED_COS and facing[i].any():
                r = _snap_edge(a, b, normals[i], top_lab, view_labs, gsd,
                               [g for g, f in zip(ground_labs, facing[i]) if f])
            if r is not None and not _moved_in(r, a, b, normals[i], SHADED_MAX_IN_M / gsd):
                r = None        # the spill is outwards: the edge may only come in
            lines.append(r if r is not None else keep)
            continue
        r = _snap_edge(local[i], local[(i + 1) % k], normals[i], top_lab, view_labs, gsd,
                       exclude=skip)
        if r is not None and max_in_m is not None and not _moved_in(
                r, local[i], local[(i + 1) % k], normals[i], max_in_m / gsd):
            r = None
        if r is None:
            a, b = local[i], local[(i + 1) % k]
            r = (a, (b - a) / np.linalg.norm(b - a))
        lines.append(r)
    verts = []
    for i in range(k):
        p1, d1 = lines[i - 1]
        p2, d2 = lines[i]
        ang = np.degrees(np.arccos(np.clip(abs(np.dot(d1, d2)), 0, 1)))
        x = line_intersection(p1, d1, p2, d2) if ang > 20 else None
        if x is None or np.linalg.norm(x - local[i]) > 3 * SNAP_RANGE_M / gsd:
            # nearly collinear neighbours: keep the vertex on both lines' average
            q1 = p1 + np.dot(local[i] - p1, d1) * d1
            q2 = p2 + np.dot(local[i] - p2, d2) * d2
            x = (q1 + q2) / 2
        verts.append(x)
    out = _merge_collinear(np.array(verts) + [x0, y0])
    return _drop_small_corners(out, MIN_CORNER_M2 / gsd ** 2)


def _drop_small_corners(p: np.ndarray, min_area_px: float) -> np.ndarray:
    """Visvalingam: remove vertices whose corner triangle is tiny (spikes, nicks)."""
    p = np.asarray(p, float)
    while len(p) > 3:
        a, b, c = np.roll(p, 1, axis=0), p, np.roll(p, -1, axis=0)
        tri = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                           - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
        i = int(np.argmin(tri))
        if tri[i] >= min_area_px:
            break
        p = np.delete(p, i, axis=0)
    return p


def _merge_collinear(p: np.ndarray) -> np.ndarray:
    """Drop vertices where the outline goes straight on (within MERGE_ANGLE_DEG)."""
    changed = True
    while changed and len(p) > 3:
        changed = False
        k = len(p)
        for i in range(k):
            a, b, c = p[i - 1], p[i], p[(i + 1) % k]
            u, v = b - a, c - b
            cosang = np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v) + 1e-12)
            if cosang > np.cos(np.radians(MERGE_ANGLE_DEG)):
                p = np.delete(p, i, axis=0)
                changed = True
                break
    return p


def _simple(poly: np.ndarray | None) -> bool:
    """A simple polygon of at least three vertices."""
    return poly is not None and len(poly) >= 3 and is_simple(poly)


def _fits(poly: np.ndarray | None, rough: np.ndarray) -> bool:
    """A simple polygon whose area is within SNAPPED_AREA_RATIO of the rough one's."""
    if not _simple(poly):
        return False
    ratio = abs(polygon_area(poly)) / max(abs(polygon_area(rough)), 1e-9)
    return SNAPPED_AREA_RATIO[0] < ratio < SNAPPED_AREA_RATIO[1]


def extract_footprints(top: np.ndarray, top_cam: OrthoCamera, views: list[np.ndarray],
                       cams: list[OrthoCamera], em: ElevationMap,
                       view_lines: list | None = None) -> list[Footprint]:
    """All roofs of the top view as polygons (pixels and metres); ``view_lines``:
    the obliques' ``heights.vertical_lines`` if already known."""
    gsd = top_cam.gsd_m
    out = []
    masks = []
    parallaxes = []                    # each footprint's colour parallax (hidden_ground)
    taken = np.zeros(top.shape[:2], bool)          # roofs found so far
    colour = colour_elevation(top, top_cam, views, cams, float(em.height.max()), em.scale)
    # the NCC's regions first, largest first; the colour sweep's and the
    # rims' only where they leave a roof to find
    regions = [(m, zm, found_by) for found_by, found in (
                   ("ncc", roof_regions(em, top, gsd)),
                   ("colour", colour_regions(em, colour, top, gsd)),
                   ("rim", rim_regions(em, top, gsd)))
               for m, zm in sorted(found, key=lambda r: -int(r[0].sum()))]
    cache: list = [view_lines] if view_lines is not None else []

    def lines():
        """The obliques' vertical edges (``heights.vertical_lines``), once, when asked."""
        if not cache:
            from .heights import vertical_lines
            cache.append([vertical_lines(v, c) for v, c in zip(views, cams)])
        return cache[0]
    for mask, zm, found_by in regions:
        if (taken & (mask > 0)).sum() > 0.5 * mask.sum():
            continue                      # a piece of a roof already grown whole
        z, score = refine_height(top, top_cam, views, cams, mask, zm)
        if found_by == "rim":
            # inside the rim the colours are the ground's at any height, so
            # the views cannot sharpen the mask; the top view's edge can
            z, _ = refine_height(top, top_cam, views, cams, mask, z, span=RIM_SPAN_M, rim=True)
            sharp = _watershed_edge(top, mask, int(round(RIM_BAND_M / gsd)))
            parallax = _rest_parallax(top, top_cam, views, cams, sharp, z)
        else:
            sharp, parallax = sharpen_mask(top, top_cam, views, cams, mask, z)
        if found_by != "rim" and score < TEXTURELESS_NCC and sharp.sum() * gsd ** 2 >= MIN_AREA_M2:
            # no texture inside: the region's height is the sweep's (the colour
            # sweep's 1 m steps over 3 m boxes) give or take the noise; the
            # sharpened mask's rim places it, and the mask is sharpened again there
            z_rim, _ = refine_height(top, top_cam, views, cams, sharp, z, span=RIM_SPAN_M,
                                     rim=True)
            if abs(z_rim - z) >= RIM_RESHARPEN_M:
                z = z_rim
                sharp, parallax = sharpen_mask(top, top_cam, views, cams, mask, z)
        sharp = _grown_on(top, top_cam, views, cams, mask, sharp, z)
        if sharp.sum() * gsd ** 2 < MIN_AREA_M2:
            continue
        if found_by == "rim":
            # the rim is matched at the roof's height already (``rim_regions``);
            # a uniform roof the ground's colour shows little colour parallax,
            # so a wall of its own is enough
            if parallax < MIN_PARALLAX and wall_corners(sharp, top_cam, lines(), z) < MIN_WALL_CORNERS:
                continue
        elif not _confirmed(top, top_cam, views, cams, sharp, z, parallax, lines):
            continue                      # not confirmed by the views: on the ground
        mask = sharp
        joins = None                      # the roof this one joins, once it is built
        if (taken & (mask > 0)).sum() > 0.5 * mask.sum():
            # (a rim more than half on a roof found is that roof's, and what it
            # has of its own the ground beside it)
            merged = None if found_by == "rim" else _merged_with(mask, z, taken, out, masks, gsd)
            if merged is None:
                continue                  # nothing of its own: that roof again
            mask, joins = merged
        core = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(MIN_WIDTH_M / gsd) | 1,) * 2)
        if not cv2.erode(mask, core).any():
            continue                      # a sliver beside a roof, not a building
        rough = _rough_polygon(mask, gsd)
        if len(rough) < 3:
            continue
        snapped = snap_polygon(rough, top, top_cam, views, cams, z)
        if _simple(snapped):
            m2 = np.zeros_like(mask)
            cv2.fillPoly(m2, [np.round((snapped - 0.5) * 16).astype(np.int32)], 1, shift=4)
            z, score = refine_height(top, top_cam, views, cams, m2, z, rim=True)
            again = snap_polygon(snapped, top, top_cam, views, cams, z)
            if _fits(again, rough) or (_simple(again) and not _fits(snapped, rough)):
                snapped = again           # else the first snap, if it fits
        ok = _fits(snapped, rough)
        poly = snapped if ok else rough
        simpler = [cv2.approxPolyDP(max(cv2.findContours(mask, cv2.RETR_EXTERNAL,
                                                         cv2.CHAIN_APPROX_NONE)[0],
                                        key=cv2.contourArea), e / gsd, True)[:, 0, :] + 0.5
                   for e in (1.0, 1.6)]
        world = _valid_world_polygon(top_cam, [poly, rough] + [p.astype(float) for p in simpler]
                                     + [mask])
        if world is None:
            continue
        poly = top_cam.project(np.column_stack([world, np.zeros(len(world))]))
        if joins is not None:             # joined: the first find goes only now
            del out[joins], masks[joins], parallaxes[joins]
        taken |= mask > 0                 # a union holds the roof it joined
        out.append(Footprint(poly, world, z, score, abs(polygon_area(world)), ok))
        masks.append(mask)
        parallaxes.append(parallax)
    drop = wall_shadows(top, top_cam, views, cams, out, masks, lines)
    drop |= hidden_ground(top_cam, cams, top.shape[:2], out, masks, parallaxes)
    out = [f for i, f in enumerate(out) if i not in drop]
    return resnap_shaded(top, top_cam, views, cams, out)


def resnap_shaded(top: np.ndarray, top_cam: OrthoCamera, views, cams,
                  fps: list[Footprint]) -> list[Footprint]:
    """The edges turned from the measured sun snapped again with the ground
    step at their wall's foot (see SHADED_COS); a footprint stays as it was
    where no sun is measured or the result is not a valid polygon."""
    from .sun import estimate_sun
    if not fps:
        return fps
    sun = estimate_sun(top, top_cam, [(f.polygon_m, f.stereo_height_m) for f in fps],
                       [f.polygon_m for f in fps])
    if sun is None:
        return fps
    sun_dir = -sun.step / np.linalg.norm(sun.step)
    prisms = [(f.polygon_m, f.stereo_height_m) for f in fps]
    hidden = hidden_per_view(top_cam, cams, top.shape[:2], prisms)
    return [_resnapped(f, snap_polygon(f.polygon_px, top, top_cam, views, cams,
                                       f.stereo_height_m, sun_dir, hidden),
                       top_cam, (0.85, 1.01), True) for f in fps]


def _resnapped(f: Footprint, poly: np.ndarray | None, top_cam: OrthoCamera,
               area_ratio: tuple[float, float], snapped: bool) -> Footprint:
    """Footprint f with its outline snapped again to poly (top-view pixels), if that is a
    valid simple polygon whose area stays within area_ratio of f's; else f as it was."""
    world = _valid_world_polygon(top_cam, [poly]) if _simple(poly) else None
    if world is None or not area_ratio[0] < abs(polygon_area(world)) / f.area_m2 < area_ratio[1]:
        return f
    return Footprint(top_cam.project(np.column_stack([world, np.zeros(len(world))])),
                     world, f.stereo_height_m, f.stereo_score, abs(polygon_area(world)), snapped)


def resnap_beside_vehicles(top: np.ndarray, top_cam: OrthoCamera, views, cams,
                           fps: list[Footprint], boxes_px: list[np.ndarray]) -> list[Footprint]:
    """The edges with a car parked beside them snapped again without the car.

    Seen from above, the strip between a wall and a car parked against it
    matches the views re-projected to the roof as well as the roof does, so
    where a car covers a good part of an edge the step is found at the car's
    side, 0.5-0.7 m out: just the error that matters most downstream, since
    the links of a car at a wall graze that edge.  Once the cars are known,
    such an edge is snapped again with the samples across a car (grown by
    VEHICLE_CLEAR_M) left out; it stays where it was if too few are left.
    The car's error is outwards, so the edge may only come in, by up to
    VEHICLE_MAX_IN_M.
    """
    if not fps or not boxes_px:
        return fps
    gsd = top_cam.gsd_m
    cars = np.zeros(top.shape[:2], np.uint8)
    for c in boxes_px:
        cv2.fillPoly(cars, [np.round((np.asarray(c) - 0.5) * 16).astype(np.int32)], 1, shift=4)
    cars = _disc(cars, int(round(VEHICLE_CLEAR_M / gsd)))
    near = VEHICLE_NEAR_M / gsd
    corners = np.concatenate([np.asarray(c, float) for c in boxes_px])
    out = []
    for f in fps:
        p = f.polygon_px
        k = len(p)
        beside = set()
        for i in range(k):
            a, b = p[i], p[(i + 1) % k]
            t = (b - a) / np.linalg.norm(b - a)
            w = corners - a
            along, across = w @ t, np.abs(w @ np.array([-t[1], t[0]]))
            if np.any((across < near) & (along > 0) & (along < np.linalg.norm(b - a))):
                beside.add(i)
        if not beside:
            out.append(f)
            continue
        q = snap_polygon(p, top, top_cam, views, cams, f.stereo_height_m, edges=beside,
                         exclude=cars, max_in_m=VEHICLE_MAX_IN_M)
        out.append(_resnapped(f, q, top_cam, (0.9, 1.02), f.snapped))
    return out


def rectify_footprints(top_cam: OrthoCamera, fps: list[Footprint]) -> list[Footprint]:
    """Every outline without its spikes and regularised to its two main directions
    (``vision.rectify``) where it is nearly rectilinear already; the others as they were."""
    from .rectify import rectify_outline, without_spikes
    out = []
    for f in fps:
        # spikes cut off before (a mask's run-out) and after (an edge turned onto a
        # direction can sharpen the corner it makes with a short one)
        q = without_spikes(rectify_outline(without_spikes(f.polygon_px, top_cam.gsd_m),
                                           scale=top_cam.gsd_m), top_cam.gsd_m)
        same = q.shape == f.polygon_px.shape and np.allclose(q, f.polygon_px)
        out.append(f if same else _resnapped(f, q, top_cam, (0.85, 1.15), f.snapped))
    return out


def _valid_world_polygon(top_cam: OrthoCamera, candidates) -> np.ndarray | None:
    """The first candidate that is a simple polygon in metres (vertices 5 cm apart);
    a mask candidate falls back to its convex hull."""
    for c in candidates:
        if c.ndim == 2 and c.shape[1] == 2 and c.dtype != np.uint8:
            w = top_cam.to_plane(c, 0.0)[:, :2]
        else:
            cnts, _ = cv2.findContours(c, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            if not cnts:
                continue
            hull = cv2.convexHull(max(cnts, key=cv2.contourArea))[:, 0, :].astype(float) + 0.5
            w = top_cam.to_plane(hull, 0.0)[:, :2]
        keep = np.linalg.norm(w - np.roll(w, 1, axis=0), axis=1) > 0.05
        w = np.round(w[keep], 3)
        if len(w) >= 3 and is_simple(w, 0.05):
            return w
    return None



"""Vehicle detection in the top view; a vehicle's box centre is a UE.

Backends, chosen by name:

* ``classical`` (default, OpenCV only, nothing to download): the ground is
  modelled by median filters larger than a car with the buildings left
  out (beside a wall, the ground either side of a pixel along the wall);
  pixels unlike the ground that are not shadow (only darker than the
  ground, with its hue) nor vegetation are object pixels, kept where they
  are objects both with the large cast shadows divided out and without
  (``_both_lightings``); where oblique views see the ground, whatever
  disagrees with all of them stands on it and is object evidence too
  (``offground``).  With a known scale a matched filter of rotated
  car-sized boxes proposes candidates (``_match_boxes``), each refitted to
  its blob and offered to the caller's ``verify`` (the pipeline's
  multi-view fit, ``verify.VehicleCheck``), which may move and resize the
  box, before it may suppress a neighbour; without a scale, car-shaped
  blobs (size, aspect ratio, rectangularity) are returned for the scale
  estimate.
* ``yolo``: an Ultralytics YOLO model whose weights file you give
  (``--weights``); ``pip install ultralytics``.
* ``roboflow``: the paper's hosted model through ``inference-sdk``; model id
  from ``VTOPA_ROBOFLOW_MODEL`` (default ``satellite/6``), key from
  ``ROBOFLOW_API_KEY``; confidence threshold 0.05 by default, as in the paper.

Optional packages are imported only when their backend is used; each
backend fails with a BackendUnavailable that says what to install or set.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import cv2
import numpy as np

from .errors import BackendUnavailable

#: sizes of a typical car (m): used to accept blobs and, without a ground
#: sampling distance, to find the image scale (as the paper does)
VEHICLE_LENGTH_M = 4.4
VEHICLE_WIDTH_M = 1.8
LENGTH_RANGE_M = (3.2, 5.8)
WIDTH_RANGE_M = (1.4, 2.3)
ASPECT_RANGE = (1.5, 3.8)
MIN_RECTANGULARITY = 0.65
DIFF_THRESHOLD = 16.0         # colour distance (Lab, Delta E) from the ground
#: the ground's lightness (L*) from which colour distances count in full; in
#: shade two things differ by less, down to a third (``shade_factor``)
SHADE_FULL_L = 45.0
SHADOW_RATIO = (0.28, 0.8)    # darker than the ground by this factor, same hue: shadow
SHADOW_CHROMA = 10.0
MATCH_SCORE = 0.4            # matched-filter score of a vehicle (inside share - ring share)
MATCH_RING_M = 0.6            # width of the ring around the box that must be free
MATCH_ANGLE_DEG = 7.5
SIDE_BAND_M = 1.2             # bands beside a car checked for open ground
SIDE_MAX = 0.3
MAX_VEG_FRAC = 0.2             # share of a box that may lie near vegetation
VEG_GROW_M = 1.2               # ... that is, within this of a green area
#: ... unless the views judged it a car (it stands at a car's height, not a
#: crown's) and at most this share of the box itself is green: a car parked
#: on or beside a lawn (the second renderer's lawns; Mitsuba low sun 500)
OWN_GREEN_MAX = 0.2
REFINE_MAX_SHIFT_M = 0.6
REFINE_GROW_M = 0.8           # the fixed-size match is refitted within this margin
LIT_MAX_OVER_MEDIAN = 1.9     # brighter than the local median by more: not sunlit ground
MIN_OBJECT_FRAC = 0.5         # share of a box that must look like neither ground nor shadow
VEG_EXG = 0.12
#: a green area narrower than this is no tree crown (crowns are 4 m wide and
#: more; a green car is 1.7-2 m, and up to 2.6 m with blur and the green light
#: its paint bounces onto the asphalt, as a path tracer renders it)
GREEN_MIN_WIDTH_M = 3.2
SHADOW_MIN_WIDTH_M = 2.6      # a cast shadow divided out is at least this wide (a car and its own shadow are not)
SHADOW_MAX_OF_SUNLIT = 0.68    # shadow: at most this share of the sunlit ground nearby
MIN_VEHICLE_PX = 15            # without a scale, vehicles must be this long (gsd <= 0.3 m/px)
BACKGROUND_M = 7.0            # median-filter size: larger than a car
#: ground this close to a building is judged against the ground WALL_SHIFT_M
#: either way along its wall, where the wall runs on that far at the same
#: distance (WALL_SAME_M): ``_ground_along_walls``
WALL_NEAR_M = 3.0
WALL_SHIFT_M = 4.5
WALL_SAME_M = 0.5
ROBOFLOW_CONFIDENCE = 0.05
OFF_GROUND_DE = 6.0           # disagreeing (Delta E) with every view that sees it: not ground
MAX_ROOF_SHARE = 0.2          # box share over an extracted footprint (its edge is dm off)
REJECTED_RADIUS_M = 1.0       # a candidate this close to a rejected one is not checked again
MAX_VEHICLE_M = 2.5           # a blob whose plane-sweep height is above this is not a car
#: dark compact patches (``dark_blobs``): darker than this share of the
#: ground's wide median (Mitsuba's black paint mirroring the sky: 0.6-0.85),
#: no larger than a car with its own shadow (m2)
DARK_MAX_RATIO = 0.85
DARK_MAX_AREA_M2 = 40.0
#: ... and, touching a building, no larger than this and mostly out of the
#: large shadows: a car parked 0.3-0.5 m from a wall (blur and its own shadow
#: join it to the footprint mask), not a piece of the building's shadow (on 102
#: development sets: 3 more cars of 621, no false one; with the shadow pieces
#: a raster building's shadow at its wall was taken for a black car)
DARK_AT_WALL_MAX_M2 = 20.0
DARK_AT_WALL_MAX_SHADOW = 0.5
#: a box no oblique view judges stands on the top view alone: its object
#: blob must fill this share of its own minimum-area rectangle (a car is a
#: solid rectangle; a shadow's corner on a kerb or a sunlit patch's edge,
#: a line with a triangle, is not)
TOP_ALONE_FILL = 0.58
#: a box whose colour, and that of the ground between it and the nearest roof
#: (within ROOF_NEAR_M), is that roof's to this Delta E is a roof part the
#: footprints missed (``_roof_continues``: on 90 development sets such false
#: boxes 0.5-1.2, true cars 2.1 and up, mostly over 10)
ROOF_NEAR_M = 3.0
ROOF_ALIKE_DE = 3.0


@dataclass
class Detection:
    """A vehicle in top-view pixels: centre (2,), box corners (4, 2), sizes, confidence."""

    centre: np.ndarray
    corners: np.ndarray
    length_px: float
    width_px: float
    confidence: float
    label: str = "car"
    views: int = 0             # oblique views that confirmed it (multi-view fit), 0: top view only
    shares: dict | None = None  # the multi-view fit's prediction shares (carfit)
    fill: float = 1.0          # share of its min-area rectangle the object blob fills (_refine)


def shade_factor(lightness: np.ndarray) -> np.ndarray:
    """In [1/3, 1]: how much less two things differ in colour at this L* than in the
    sun (in a shadow everything is lit by the sky alone)."""
    return np.clip(lightness / SHADE_FULL_L, 1.0 / 3.0, 1.0)


def _lab(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img.astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab)


def ground_estimate(top: np.ndarray, buildings: np.ndarray | None, size_px: int) -> np.ndarray:
    """The image without small objects: a median filter larger than a car.

    Building pixels are left out of the median by filling them with a
    checkerboard of black and white: adding as many values below as above
    every ground value leaves the median of the ground pixels unchanged, so
    a car parked against a wall is judged against the street, not the roof.
    """
    filled = top
    if buildings is not None and buildings.any():
        yy, xx = np.indices(buildings.shape)
        board = np.where((yy + xx) % 2 == 0, 0, 255).astype(np.uint8)
        filled = top.copy()
        sel = buildings > 0
        filled[sel] = board[sel][:, None]
    size = max(int(size_px) | 1, 5)
    return np.dstack([cv2.medianBlur(np.ascontiguousarray(filled[..., c]), size)
                      for c in range(3)])


def _bright_ground(gray: np.ndarray, px: float, buildings: np.ndarray | None) -> np.ndarray:
    """Local 85th percentile of the ground's grey level: the sunlit ground nearby.

    Computed at quarter resolution, where a car is a small minority of any
    window; buildings are left out.
    """
    from scipy.ndimage import percentile_filter
    h, w = gray.shape
    small = cv2.resize(gray, (max(w // 4, 1), max(h // 4, 1)), interpolation=cv2.INTER_AREA)
    if buildings is not None and buildings.any():
        bm = cv2.resize(buildings.astype(np.uint8), small.shape[::-1],
                        interpolation=cv2.INTER_NEAREST) > 0
        small = small.copy()
        small[bm] = np.median(small[~bm]) if (~bm).any() else float(np.median(small))
    size = max(int(round(BACKGROUND_M / (4 * px))) | 1, 3)
    hi = percentile_filter(small, 85, size=size)
    return cv2.resize(hi, (w, h), interpolation=cv2.INTER_LINEAR) + 1


def _blobs(cand: np.ndarray, close_px: int) -> list[np.ndarray]:
    m = cv2.morphologyEx(cand.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px))
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, k)
    cnts, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return [c for c in cnts if cv2.contourArea(c) >= 12]


def _car_like(c: np.ndarray, shape, diff: np.ndarray, gsd_m: float | None) -> Detection | None:
    filled = np.zeros(shape, np.uint8)
    cv2.drawContours(filled, [c], -1, 1, cv2.FILLED)
    (cx, cy), (w, h), ang = cv2.minAreaRect(c)
    length, width = max(w, h), min(w, h)
    if width < 2:
        return None
    aspect = length / width
    rect = float(filled.sum()) / (w * h + 1e-9)
    if not (ASPECT_RANGE[0] <= aspect <= ASPECT_RANGE[1]) or rect < MIN_RECTANGULARITY:
        return None
    if gsd_m:
        if not (LENGTH_RANGE_M[0] <= length * gsd_m <= LENGTH_RANGE_M[1]
                and WIDTH_RANGE_M[0] <= width * gsd_m <= WIDTH_RANGE_M[1]):
            return None
    elif not (MIN_VEHICLE_PX <= length <= 120):
        return None
    sel = filled > 0
    contrast = float(np.clip(np.mean(diff[sel]) / 40.0, 0, 1))
    size_fit = 1.0
    if gsd_m:
        size_fit = float(np.exp(-0.5 * ((length * gsd_m - VEHICLE_LENGTH_M) / 1.0) ** 2))
    conf = float(np.clip(0.4 * rect + 0.3 * contrast + 0.3 * size_fit, 0, 1))
    corners = cv2.boxPoints(((cx, cy), (w, h), ang)) + 0.5
    return Detection(np.array([cx + 0.5, cy + 0.5]), corners, length, width, conf)


def deshadow(img: np.ndarray, buildings: np.ndarray | None, px: float
             ) -> tuple[np.ndarray, np.ndarray, float]:
    """Undo the large cast shadows on the ground: (image, shadow mask, factor).

    Large shadows (of buildings and trees) are neutral regions darker than
    the sunlit ground nearby by the sky-to-sun light ratio; opening with a
    disc wider than a car keeps them and drops cars and their own small
    shadows.  The ratio is measured at the shadows' edges (same material on
    both sides) and divided out, so the ground model below sees one uniform
    illumination and a car in a shadow is compared with shaded ground.
    """
    g = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(np.float32) + 1
    lab = _lab(img)
    neutral = (np.abs(lab[..., 1]) + np.abs(lab[..., 2])) < 12
    r = g / _bright_ground(g, px, buildings)
    cand = neutral & (r > 0.25) & (r < 0.68)
    if buildings is not None:
        cand &= buildings == 0
    disc = lambda m: cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(m / px) | 1,) * 2)
    big = cv2.morphologyEx(cand.astype(np.uint8), cv2.MORPH_OPEN, disc(SHADOW_MIN_WIDTH_M))
    big = cv2.morphologyEx(big, cv2.MORPH_CLOSE, disc(0.8))
    if buildings is not None:
        big[buildings > 0] = 0
    if big.sum() < 50:
        return img, big.astype(bool), 1.0
    # the light ratio across the shadows' edges, from local means on either
    # side (the same material on both sides of any one piece of edge)
    # bands 0.4-1.2 m either side of the edge: clear of the penumbra
    inside = (cv2.erode(big, disc(0.8)) > 0) & (cv2.erode(big, disc(2.4)) == 0) & neutral
    outside = (cv2.dilate(big, disc(2.4)) > 0) & (cv2.dilate(big, disc(0.8)) == 0) & neutral
    if buildings is not None:
        outside &= buildings == 0
    if inside.sum() < 50 or outside.sum() < 50:
        return img, big.astype(bool), 1.0
    k = (int(3.0 / px) | 1,) * 2
    mean = lambda m: cv2.boxFilter(g * m, -1, k, normalize=False) / \
        np.maximum(cv2.boxFilter(m.astype(np.float32), -1, k, normalize=False), 1e-6)
    m_in, m_out = mean(inside.astype(np.float32)), mean(outside.astype(np.float32))
    both = cv2.boxFilter(inside.astype(np.float32), -1, k) * cv2.boxFilter(
        outside.astype(np.float32), -1, k) > 0.02
    sel = both & (inside | outside)
    if sel.sum() < 30:
        return img, big.astype(bool), 1.0
    factor = float(np.median(m_in[sel] / np.maximum(m_out[sel], 1.0)))
    factor = float(np.clip(factor, 0.2, 0.9))
    # soften the mask over the penumbra so its edge leaves no line
    soft = cv2.GaussianBlur(big.astype(np.float32), (0, 0), 0.8)
    gain = 1.0 / (1.0 - soft * (1.0 - factor))
    out = np.clip(img.astype(np.float32) * gain[..., None], 0, 255).astype(np.uint8)
    return out, big.astype(bool), factor


def dark_blobs(smooth: np.ndarray, buildings: np.ndarray | None, px: float,
               shadows: np.ndarray | None = None) -> np.ndarray:
    """Compact patches darker than the ground around them, apart from the buildings (bool).

    A black car whose paint mirrors the sky, or a grey one, can be as dark
    against the asphalt as a shadow is, with no hue of its own; with its own
    shadow beside it, it is wide enough to pass for a cast shadow, so the
    object pixels (``_both_lightings``) call it shadow or ground.  Patches
    darker than DARK_MAX_RATIO of the wide ground median, no larger than a
    car and its shadow (DARK_MAX_AREA_M2) and, touching a building, smaller
    still and out of the large shadows (``shadows``, ``deshadow``'s mask,
    computed if not given; a building's or a tree's shadow is larger, or
    lies against its wall), are candidates that only the oblique views can
    confirm (``_match_boxes``' ``standing``): a shadow lies on the ground,
    which every view agrees on.
    """
    bg = ground_estimate(smooth, buildings, int(round(BACKGROUND_M * 1.2 / px)))
    g = cv2.cvtColor(smooth, cv2.COLOR_RGB2GRAY).astype(np.float32) + 1
    ratio = g / (cv2.cvtColor(bg, cv2.COLOR_RGB2GRAY).astype(np.float32) + 1)
    dark = (ratio < DARK_MAX_RATIO).astype(np.uint8)
    if buildings is not None:
        dark[buildings > 0] = 0
    dark = cv2.morphologyEx(dark, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
    keep = stats[:, cv2.CC_STAT_AREA] * px * px <= DARK_MAX_AREA_M2
    keep[0] = False
    if buildings is not None and buildings.any():
        near = cv2.dilate(buildings.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        if shadows is None:
            _, shadows, _ = deshadow(smooth, buildings, px)
        area = stats[:, cv2.CC_STAT_AREA]
        shaded = np.bincount(lab.ravel(), weights=shadows.ravel().astype(np.float64),
                             minlength=n) / np.maximum(area, 1)
        touching = np.unique(lab[near & (dark > 0)])
        keep[touching] &= ((area[touching] * px * px <= DARK_AT_WALL_MAX_M2)
                           & (shaded[touching] < DARK_AT_WALL_MAX_SHADOW))
    return keep[lab]


def green_areas(img: np.ndarray, px: float) -> np.ndarray:
    """Tree crowns and lawns: green regions too wide to be a car (uint8 0/1).

    Opening with a disc wider than a car (``GREEN_MIN_WIDTH_M``) keeps
    crowns and removes a green car, also where blur and the light its paint
    bounces onto the ground around it widen it in the top view.
    """
    rgb = img.astype(np.float32) + 1
    chrom = rgb / rgb.sum(axis=2, keepdims=True)
    exg = 2 * chrom[..., 1] - chrom[..., 0] - chrom[..., 2]
    green = (exg > VEG_EXG).astype(np.uint8)
    return cv2.morphologyEx(green, cv2.MORPH_OPEN, _disc(GREEN_MIN_WIDTH_M, px))


def _disc(size_m: float, px: float) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(size_m / px) | 1,) * 2)


def vegetation(green: np.ndarray, px: float) -> np.ndarray:
    """The green areas (``green_areas``) grown by VEG_GROW_M: a box this much on
    them is a crown, not a car."""
    return cv2.dilate(green, _disc(VEG_GROW_M * 2, px)) > 0


def _note(debug: list | None, d: Detection, why: str) -> None:
    if debug is not None:
        debug.append((d.centre.copy(), why))


def classical(top: np.ndarray, gsd_m: float | None, buildings: np.ndarray | None = None,
              elevation: np.ndarray | None = None, debug: list | None = None,
              verify=None, views=None) -> list[Detection]:
    """Classical OpenCV vehicle detector; see the module docstring.

    elevation (optional, metres per top-view pixel, from the plane sweep):
    blobs standing higher than MAX_VEHICLE_M are tree crowns or roof parts.
    verify (optional): a test every candidate must pass before it can
    suppress its weaker neighbours; it may return a refitted Detection (the
    pipeline's multi-view fit, ``verify.VehicleCheck``).
    views (optional, ``offground.ViewMaps``): where an oblique view sees the
    ground, what stands on it (disagrees with every view that sees it) is
    object evidence too, whatever the light; with a verify that
    ``takes_standing``, dark compact patches there (``dark_blobs``) are
    offered to it as a second tier, for the views alone to confirm.
    """
    px = gsd_m if gsd_m else 0.2          # until the scale is known, assume a common GSD
    smooth = cv2.GaussianBlur(top, (0, 0), 0.8)
    cand, strict, diff, shadows = _both_lightings(smooth, buildings, px)
    if not gsd_m:
        return _blob_boxes(cand, strict, diff, gsd_m, debug)
    green = green_areas(top, gsd_m)
    veg = vegetation(green, gsd_m)
    base = strict
    if views is not None:
        base = strict | ((views.seen > 0) & (views.off_ground() > OFF_GROUND_DE))
    off_roofs = (None if buildings is None else
                 cv2.dilate(buildings.astype(np.uint8), np.ones((3, 3), np.uint8)) == 0)
    ev = base & ~veg
    if off_roofs is not None:
        ev = base & off_roofs
    standing, by_views = None, []
    if views is not None and getattr(verify, "takes_standing", False):
        standing = dark_blobs(smooth, buildings, gsd_m, shadows) & (views.seen > 0) & ~veg
        if off_roofs is not None:
            standing &= off_roofs
        if buildings is not None and hasattr(verify, "views_candidates"):
            # where a car's colour may match the wall's shadow or the shaded
            # asphalt relit, the views alone offer candidates too
            by_views = verify.views_candidates((views.seen > 0) & ~veg & off_roofs)
    if debug is not None:
        debug.append(("maps", {"strict": strict, "evidence": ev, "standing": standing}))
    return _match_boxes(ev, gsd_m, buildings, elevation, debug, verify, veg, standing,
                        None if buildings is None else _lab(smooth), green > 0, by_views)


def _both_lightings(smooth: np.ndarray, buildings: np.ndarray | None, px: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Object pixels (cand, strict) found both with the large shadows divided out
    and without, the colour distance from the ground (divided image), and
    the large shadows (``deshadow``'s mask).

    A vehicle differs from the ground around it either way; where the
    shadow mask is patchy (deep inside a large shadow, away from any sunlit
    ground to compare with) the division leaves blotches that only the
    divided image calls objects, and a shadow's edge is an object only in
    the undivided one.
    """
    lit, shadows, _ = deshadow(smooth, buildings, px)
    walls = _wall_sides(buildings, px) if buildings is not None and buildings.any() else None
    cand, strict, diff = _object_pixels(lit, buildings, px, walls)
    cand_raw, strict_raw, _ = _object_pixels(smooth, buildings, px, walls)
    k = np.ones((3, 3), np.uint8)
    cand &= cv2.dilate(cand_raw.astype(np.uint8), k) > 0
    strict &= cv2.dilate(strict_raw.astype(np.uint8), k) > 0
    return cand, strict, diff, shadows


def _object_pixels(smooth: np.ndarray, buildings: np.ndarray | None, px: float,
                   walls: tuple | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels unlike the ground around them and not shadow: (cand, strict, diff).

    ``strict`` also leaves out neutral pixels as light as the sunlit ground
    nearby; ``diff`` is the colour distance (Delta E) from the ground.
    ``walls``: ``_wall_sides`` of the buildings, if already known.
    """
    lab = _lab(smooth)
    # two ground estimates: a median that just exceeds a car, and a wider
    # one; near a shadow's corner one of them is wrong, a vehicle differs
    # from both
    diffs, bgs = [], []
    for size_m in (BACKGROUND_M * 0.65, BACKGROUND_M * 1.2):
        bgk = ground_estimate(smooth, buildings, int(round(size_m / px)))
        diffs.append(np.linalg.norm(lab - _lab(bgk), axis=2))
        bgs.append(bgk)
    diff = np.minimum(*diffs)
    bg = bgs[0]
    if buildings is not None and buildings.any():
        beside, d_along, bg_along = _ground_along_walls(
            lab, bgs[0], walls if walls is not None else _wall_sides(buildings, px))
        diff = np.where(beside, np.minimum(d_along, diffs[1]), diff)
        bg = np.where(beside[..., None], bg_along, bg)
    lab_bg = _lab(bg)
    g = cv2.cvtColor(smooth, cv2.COLOR_RGB2GRAY).astype(np.float32) + 1
    g_bg = cv2.cvtColor(bg, cv2.COLOR_RGB2GRAY).astype(np.float32) + 1
    ratio = g / g_bg
    chroma = np.abs(lab[..., 1] - lab_bg[..., 1]) + np.abs(lab[..., 2] - lab_bg[..., 2])
    shadow = (ratio > SHADOW_RATIO[0]) & (ratio < SHADOW_RATIO[1]) & (chroma < SHADOW_CHROMA)
    # in shadow the same paint differs less from the ground: scale the threshold
    thr = DIFF_THRESHOLD * shade_factor(lab_bg[..., 0])
    # shadows and sunlit ground judged against the sunlit ground nearby: near
    # a shadow's edge the median is neither, and would make a shadow or a
    # sunlit patch look like an object
    neutral = chroma < SHADOW_CHROMA
    r_hi = g / _bright_ground(g, px, buildings)
    shadow |= neutral & (r_hi > SHADOW_RATIO[0]) & (r_hi < SHADOW_MAX_OF_SUNLIT)
    # a white car beside bright paving is as light as the paving, but far
    # lighter than the street it stands on
    lit = neutral & (np.abs(r_hi - 1) < 0.15) & (ratio < LIT_MAX_OVER_MEDIAN)
    # much darker than the shaded ground too: black paint or glass, even in shadow
    very_dark = (ratio < 0.5) & (r_hi < 0.3)
    cand = ((diff > thr) & ~shadow) | very_dark
    if buildings is not None:
        cand &= buildings == 0
    return cand, cand & ~lit, diff


def _ground_along_walls(lab: np.ndarray, bg_small: np.ndarray, walls: tuple
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Beside a wall, the ground either side along it (see WALL_NEAR_M):
    (where it applies, the colour distance from the nearer of the two, that
    ground (RGB)).

    The smaller median window holds 21 m2; beside a wall half of it is
    building and a car parked there is most of the ground left, so the
    median is the car's own colour and the car differs from nothing.  The
    same median WALL_SHIFT_M along the wall either way lies beyond the car; a
    paving strip along the wall is that strip there too.  Only where the wall
    runs on that far both ways, as far from it (not round a building's
    corner, where one side lies on another strip or in another light, nor
    off the image).
    """
    near, shifts = walls
    sides, d_sides = [], []
    for mx, my, runs_on in shifts:
        side = cv2.remap(bg_small, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        sides.append(side)
        d_sides.append(np.where(runs_on, np.linalg.norm(lab - _lab(side), axis=2), np.inf))
    beside = near & np.isfinite(np.maximum(*d_sides))
    nearer = (d_sides[0] <= d_sides[1])[..., None]
    return beside, np.minimum(*d_sides), np.where(nearer, sides[0], sides[1])


def _wall_sides(buildings: np.ndarray, px: float) -> tuple:
    """The geometry ``_ground_along_walls`` samples, which depends on the buildings
    alone: (ground within WALL_NEAR_M of a wall, [(map x, map y, wall runs on
    there)] for WALL_SHIFT_M either way along it)."""
    along, near, dist = _along_walls(buildings, px)
    yy, xx = np.indices(buildings.shape).astype(np.float32)
    step = along * (WALL_SHIFT_M / px)
    shifts = []
    for sgn in (1, -1):
        mx, my = xx + sgn * step[..., 0], yy + sgn * step[..., 1]
        d_there = cv2.remap(dist, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                            borderValue=-1.0)
        shifts.append((mx, my, (d_there > 0) & (np.abs(d_there - dist) * px <= WALL_SAME_M)))
    return near, shifts


def _along_walls(buildings: np.ndarray, px: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(unit vector along the nearest wall per pixel (h, w, 2: x, y), ground
    within WALL_NEAR_M of a building, distance to the nearest building in pixels)."""
    ground = (buildings == 0).astype(np.uint8)
    dist = cv2.distanceTransform(ground, cv2.DIST_L2, 5)
    sm = cv2.GaussianBlur(dist, (0, 0), 2.0)
    gx = cv2.Sobel(sm, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(sm, cv2.CV_32F, 0, 1, ksize=3)
    norm = np.maximum(np.hypot(gx, gy), 1e-6)
    along = np.dstack([-gy / norm, gx / norm])
    return along, (ground > 0) & (dist * px < WALL_NEAR_M), dist


def _blob_boxes(cand, strict, diff, gsd_m, debug) -> list[Detection]:
    """Scale-free detection: car-shaped connected blobs (used before the scale is known)."""
    out: list[Detection] = []
    found: list[Detection] = []
    for mask in (cand, strict):
        for close_px in (3, 7):             # 7 bridges a windscreen across the body
            for c in _blobs(mask, close_px):
                d = _car_like(c, cand.shape, diff, gsd_m)
                if d is None:
                    continue
                box = np.zeros(cand.shape, np.uint8)
                cv2.fillPoly(box, [np.round((d.corners - 0.5) * 16).astype(np.int32)], 1, shift=4)
                if box.any() and strict[box > 0].mean() < MIN_OBJECT_FRAC:
                    _note(debug, d, "mostly ground or shadow")
                    continue
                found.append(d)
    for d in sorted(found, key=lambda t: -t.confidence):
        if any(np.linalg.norm(d.centre - o.centre) < 0.6 * max(d.length_px, o.length_px)
               for o in out):
            continue
        out.append(d)
    return out


def _box_kernel(length: float, width: float, margin: float, angle: float) -> np.ndarray:
    """+1/n inside a length x width box, -1/n in a ring `margin` wide around it."""
    half = int(np.ceil(0.5 * np.hypot(length + 2 * margin, width + 2 * margin))) + 1
    yy, xx = np.mgrid[-half:half + 1, -half:half + 1].astype(np.float32)
    c, s = np.cos(angle), np.sin(angle)
    a = np.abs(xx * c + yy * s)
    b = np.abs(-xx * s + yy * c)
    inner = (a <= length / 2) & (b <= width / 2)
    outer = (a <= length / 2 + margin) & (b <= width / 2 + margin) & ~inner
    k = np.zeros_like(xx)
    k[inner] = 1.0 / inner.sum()
    k[outer] = -1.0 / outer.sum()
    return k


def _candidates(evidence: np.ndarray, gsd_m: float, buildings: np.ndarray | None,
                debug: list | None = None) -> tuple[list[tuple], np.ndarray]:
    """Matched-filter candidates over an object-pixel map, best first, as
    (box refitted to its blob (``_refine``), match centre, match heading);
    and the closed map they were found on.

    Score = share of object pixels inside a VEHICLE_LENGTH_M x VEHICLE_WIDTH_M
    box minus the share in a ring around it: a car scores high whatever
    touches it (a lane marking, its shadow, a wall), a patch of ground does
    not.  Peaks above MATCH_SCORE are candidates.
    """
    e = cv2.morphologyEx(evidence.astype(np.uint8), cv2.MORPH_CLOSE,
                         np.ones((3, 3), np.uint8)).astype(np.float32)   # fills windows
    L, W, m = VEHICLE_LENGTH_M / gsd_m, VEHICLE_WIDTH_M / gsd_m, MATCH_RING_M / gsd_m
    angles = np.radians(np.arange(0, 180, MATCH_ANGLE_DEG))
    scores = np.stack([cv2.filter2D(e, -1, _box_kernel(L, W, m, t), borderType=cv2.BORDER_CONSTANT)
                       for t in angles])
    best = scores.max(axis=0)
    arg = scores.argmax(axis=0)
    if debug is not None:
        debug.append(("scores", best))
    out = []
    for y, x in local_peaks(best, gsd_m, MATCH_SCORE, None if buildings is None else buildings == 0):
        t = angles[arg[y, x]]
        c = np.array([x + 0.5, y + 0.5])
        # sub-pixel centre from the score's local quadratic shape
        if 0 < x < best.shape[1] - 1 and 0 < y < best.shape[0] - 1:
            sl = scores[arg[y, x]]
            for ax, (lo, mid, hi) in enumerate(((sl[y, x - 1], sl[y, x], sl[y, x + 1]),
                                                 (sl[y - 1, x], sl[y, x], sl[y + 1, x]))):
                den = lo - 2 * mid + hi
                if den < 0:
                    c[ax] += float(np.clip(0.5 * (lo - hi) / den, -0.5, 0.5))
        d = _refine(Detection(c, _corners(c, t, L, W), L, W, float(best[y, x])), e, gsd_m)
        out.append((d, c, t))
    return out, e


def local_peaks(score: np.ndarray, gsd_m: float, floor: float,
                where: np.ndarray | None = None) -> list[tuple[int, int]]:
    """(y, x) of the pixels that are the highest within 2 m and at least floor
    (and in where, if given), best first: one candidate per car-sized peak."""
    k = int(round(2.0 / gsd_m)) | 1
    peak = (score >= cv2.dilate(score, np.ones((k, k), np.uint8))) & (score >= floor)
    if where is not None:
        peak &= where
    ys, xs = np.nonzero(peak)
    return [(int(ys[i]), int(xs[i])) for i in np.argsort(-score[ys, xs])]


def _match_boxes(evidence, gsd_m, buildings, elevation, debug, verify=None,
                 vegetation_mask=None, standing=None, lab=None, green=None,
                 by_views=()) -> list[Detection]:
    """Vehicles among the matched-filter candidates (``_candidates``) of the
    object-pixel map, each checked by ``verify`` before it may suppress its
    weaker neighbours.

    standing (optional, with a verify that ``takes_standing``): a second map
    of object pixels (dark compact blobs, ``dark_blobs``) whose candidates
    come after the first map's and stand only on the views: ``verify`` is
    called with ``standing=True`` and must return a box the views judged.
    by_views (optional, with such a verify): candidates (box, centre,
    heading) from the views alone, after the second map's, judged like them
    with ``by_views=True`` too.
    """
    L, W = VEHICLE_LENGTH_M / gsd_m, VEHICLE_WIDTH_M / gsd_m
    cands, e = _candidates(evidence, gsd_m, buildings, debug)
    tiers = [(*x, None) for x in cands]       # (box, centre, heading, views-only tier)
    if standing is not None and verify is not None and standing.any():
        tiers += [(*x, "dark") for x in _candidates(standing, gsd_m, buildings)[0]]
    if verify is not None:
        tiers += [(*x, "views") for x in by_views]
    elev = elevation
    if elevation is not None and buildings is not None and buildings.any():
        # the plane sweep blurs a roof's height over the ground next to its walls
        near = cv2.dilate(buildings.astype(np.uint8), cv2.getStructuringElement(
            cv2.MORPH_ELLIPSE, (int(2 * 1.4 / gsd_m) | 1,) * 2)) > 0
        elev = np.where(near, 0.0, elevation)
    out: list[Detection] = []
    rejected: list[np.ndarray] = []
    for d, c, t, tier in tiers:
        if any(np.linalg.norm(d.centre - o.centre) < 0.7 * L for o in out):
            continue
        # a template box may lean over the wall its car is parked against;
        # the fitted box may not
        if buildings is not None and \
                _share(buildings, d.corners) > (0.3 if verify is not None else MAX_ROOF_SHARE):
            _note(debug, d, "on a roof")
            continue
        if verify is not None:
            if vegetation_mask is not None and _share(vegetation_mask, d.corners) > 0.5:
                _note(debug, d, "a tree crown")
                continue
            if any(np.linalg.norm(d.centre - r) < REJECTED_RADIUS_M / gsd_m for r in rejected):
                continue                      # a neighbour's check already looked here
            if tier == "views":
                r = verify(d, e, standing=True, by_views=True)
            elif tier == "dark":
                r = verify(d, e, standing=True)
            else:
                r = verify(d, e) if getattr(verify, "takes_evidence", False) else verify(d)
            if r is None or r is False:
                rejected.append(d.centre)
                _note(debug, d, "failed the multi-view check")
                continue
            if isinstance(r, Detection):
                d = r
                if any(np.linalg.norm(d.centre - o.centre) < 0.7 * L for o in out):
                    continue
            if buildings is not None and _share(buildings, d.corners) > MAX_ROOF_SHARE:
                _note(debug, d, "on a roof")
                continue
        if vegetation_mask is not None and _share(vegetation_mask, d.corners) > MAX_VEG_FRAC \
                and not (d.views and green is not None
                         and _share(green, d.corners) <= OWN_GREEN_MAX):
            _note(debug, d, "under or beside a tree crown")
            continue
        if lab is not None and buildings is not None and _roof_continues(lab, buildings, d, gsd_m):
            _note(debug, d, "the roof beside it continues to it (a roof part the footprints missed)")
            continue
        if not d.views and d.fill < TOP_ALONE_FILL:
            _note(debug, d, "top view alone, and not a solid car-shaped blob")
            continue
        if not d.views and _crowded_sides(e, c, t, L, W, SIDE_BAND_M / gsd_m) > SIDE_MAX:
            _note(debug, d, "busy on both long sides (tree crown, crossing)")
            continue
        if elevation is not None and not d.views:
            box = _box_mask(evidence.shape, d.corners)
            if box.any() and float(np.median(elev[box > 0])) > MAX_VEHICLE_M:
                _note(debug, d, "stands too high (tree crown, roof part)")
                continue
        out.append(d)
    return out


def _roof_continues(lab: np.ndarray, buildings: np.ndarray, d: Detection, gsd_m: float) -> bool:
    """Is the box a part of the nearest roof that its footprint missed?

    A car parked beside a building differs in colour from the roof, or the
    ground between them does; a roof part left outside an extracted outline
    (an edge snapped a metre or more inside, on a roof as light as the
    paving beside it) has the roof's colour all the way to the outline.
    """
    c = d.centre
    r = int(np.ceil(ROOF_NEAR_M / gsd_m))
    x0, y0 = max(int(c[0]) - r, 0), max(int(c[1]) - r, 0)
    win = buildings[y0:int(c[1]) + r + 1, x0:int(c[0]) + r + 1] > 0
    if not win.any():
        return False
    ys, xs = np.nonzero(win)
    k = int(np.argmin(np.hypot(xs + x0 + 0.5 - c[0], ys + y0 + 0.5 - c[1])))
    q = np.array([xs[k] + x0 + 0.5, ys[k] + y0 + 0.5])
    dist = float(np.hypot(*(q - c)))
    if dist * gsd_m > ROOF_NEAR_M:
        return False
    u = (q - c) / max(dist, 1e-6)
    v = np.array([-u[1], u[0]])
    h, w = buildings.shape

    def colour(pts: np.ndarray, on_roof: bool) -> np.ndarray | None:
        ij = np.round(pts - 0.5).astype(int)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
        ij = ij[ok]
        ij = ij[(buildings[ij[:, 1], ij[:, 0]] > 0) == on_roof]
        return lab[ij[:, 1], ij[:, 0]].mean(axis=0) if len(ij) else None

    m = 1.0 / gsd_m
    roof = colour(np.array([q + u * s * m + v * t * m for s in (1.0, 1.5, 2.0)
                            for t in (-1.5, -0.75, 0.0, 0.75, 1.5)]), True)
    inner = _box_mask(buildings.shape, c + (d.corners - c) * 0.6)
    car = lab[inner > 0].mean(axis=0) if inner.any() else None
    gap = colour(np.array([c + u * s for s in np.linspace(0.5 * d.width_px, dist, 6)]), False)
    if roof is None or car is None:
        return False
    alike = lambda x: x is None or float(np.linalg.norm(x - roof)) < ROOF_ALIKE_DE
    return alike(car) and alike(gap)


def _box_mask(shape, corners: np.ndarray) -> np.ndarray:
    m = np.zeros(shape, np.uint8)
    cv2.fillPoly(m, [np.round((corners - 0.5) * 16).astype(np.int32)], 1, shift=4)
    return m


def _share(mask: np.ndarray, corners: np.ndarray) -> float:
    """Share of a box's pixels that are set in mask."""
    box = _box_mask(mask.shape, corners)
    return float(mask[box > 0].mean()) if box.any() else 0.0


def _refine(d: Detection, e: np.ndarray, gsd_m: float) -> Detection:
    """Fit the box to the object pixels it holds (the template has one fixed size).

    The largest blob of object pixels within REFINE_GROW_M of the match
    gives a minimum-area rectangle that replaces the match when it has a
    car's size and stays within REFINE_MAX_SHIFT_M of it.  Either way the
    returned box carries the blob's ``fill`` of that rectangle: what a box
    no oblique view can judge is held to (TOP_ALONE_FILL).  A blob longer
    as long as a car and narrower than any fills nothing: it is a strip (a
    sunlit strip at a wall's foot between the street's shadow and the wall,
    a kerb), not a car, whether it runs on past the box or has gaps (on 55
    development sets the cars no view sees: 1.6 m wide and up; raster
    canyon 504's false UE on a wall's paving strip, 1.2 m).
    """
    grow = _corners(d.centre, np.arctan2(*(d.corners[1] - d.corners[0])[::-1]),
                    d.length_px + 2 * REFINE_GROW_M / gsd_m, d.width_px + 2 * 0.25 / gsd_m)
    m = np.zeros(e.shape, np.uint8)
    cv2.fillPoly(m, [np.round((grow - 0.5) * 16).astype(np.int32)], 1, shift=4)
    m &= (e > 0).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n < 2:
        return Detection(d.centre, d.corners, d.length_px, d.width_px, d.confidence, fill=0.0)
    big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    ys, xs = np.nonzero(lab == big)
    (cx, cy), (w, h), ang = cv2.minAreaRect(np.column_stack([xs, ys]).astype(np.float32))
    length, width = max(w, h) + 1, min(w, h) + 1
    fill = float(len(xs) / (length * width))
    if length * gsd_m >= LENGTH_RANGE_M[0] and width * gsd_m < WIDTH_RANGE_M[0]:
        fill = 0.0                # as long as a car, narrower than any: a kerb, a wall's foot
    keep = Detection(d.centre, d.corners, d.length_px, d.width_px, d.confidence, fill=fill)
    if not (LENGTH_RANGE_M[0] <= length * gsd_m <= LENGTH_RANGE_M[1]
            and WIDTH_RANGE_M[0] <= width * gsd_m <= WIDTH_RANGE_M[1]):
        return keep
    centre = np.array([cx + 0.5, cy + 0.5])
    if np.linalg.norm(centre - d.centre) * gsd_m > REFINE_MAX_SHIFT_M:
        return keep                           # pulled away by something else: keep the match
    corners = cv2.boxPoints(((cx, cy), (w + 1, h + 1), ang)) + 0.5
    return Detection(centre, corners, length, width, d.confidence, fill=fill)


def _crowded_sides(e: np.ndarray, c: np.ndarray, t: float, length: float, width: float,
                   band: float) -> float:
    """The lesser share of object pixels in the bands beside the box's long sides.

    A car has open ground on at least one long side (a wall is not object);
    a tree crown or a zebra crossing continues on both.
    """
    a = np.array([np.cos(t), np.sin(t)])
    b = np.array([-a[1], a[0]])
    shares = []
    for sgn in (-1, 1):
        off = c + sgn * b * (width / 2 + band / 2 + 1)
        pts = np.array([off - a * length / 2 - b * band / 2, off + a * length / 2 - b * band / 2,
                        off + a * length / 2 + b * band / 2, off - a * length / 2 + b * band / 2])
        m = np.zeros(e.shape, np.uint8)
        cv2.fillPoly(m, [np.round((pts - 0.5) * 16).astype(np.int32)], 1, shift=4)
        shares.append(float(e[m > 0].mean()) if m.any() else 0.0)
    return min(shares)


def _corners(c: np.ndarray, t: float, length: float, width: float) -> np.ndarray:
    a = np.array([np.cos(t), np.sin(t)])
    b = np.array([-a[1], a[0]])
    return np.array([c - a * length / 2 - b * width / 2, c + a * length / 2 - b * width / 2,
                     c + a * length / 2 + b * width / 2, c - a * length / 2 + b * width / 2])


def yolo(top: np.ndarray, weights: str | None, confidence: float = 0.25) -> list[Detection]:
    """Ultralytics YOLO on the top view; weights file given by path."""
    if not weights:
        raise BackendUnavailable(None, "the yolo backend needs a weights file",
                                 "pass --weights PATH/TO/model.pt")
    if not os.path.isfile(weights):
        raise BackendUnavailable(weights, "weights file not found",
                                 "give the path of a trained YOLO .pt file")
    try:
        from ultralytics import YOLO  # type: ignore
    except ImportError as exc:
        raise BackendUnavailable(None, "the yolo backend needs the 'ultralytics' package",
                                 "pip install ultralytics") from exc
    model = YOLO(weights)
    res = model.predict(top[..., ::-1], conf=confidence, verbose=False)[0]
    names = getattr(res, "names", {}) or {}
    out = []
    for (x0, y0, x1, y1), conf, cls in zip(res.boxes.xyxy.tolist(), res.boxes.conf.tolist(),
                                           res.boxes.cls.tolist()):
        label = str(names.get(int(cls), "car"))
        out.append(_axis_box(x0, y0, x1, y1, conf, label))
    return out


def roboflow(top: np.ndarray, confidence: float = ROBOFLOW_CONFIDENCE) -> list[Detection]:
    """The paper's hosted Roboflow model (network access, API key)."""
    key = os.environ.get("ROBOFLOW_API_KEY")
    model_id = os.environ.get("VTOPA_ROBOFLOW_MODEL", "satellite/6")
    if not key:
        raise BackendUnavailable(None, "the roboflow backend needs an API key",
                                 "export ROBOFLOW_API_KEY=... (and optionally "
                                 "VTOPA_ROBOFLOW_MODEL=project/version)")
    try:
        from inference_sdk import InferenceConfiguration, InferenceHTTPClient  # type: ignore
    except ImportError as exc:
        raise BackendUnavailable(None, "the roboflow backend needs the 'inference-sdk' package",
                                 "pip install inference-sdk") from exc
    client = InferenceHTTPClient(api_url=os.environ.get("ROBOFLOW_API_URL",
                                                        "https://detect.roboflow.com"),
                                 api_key=key)
    client.configure(InferenceConfiguration(confidence_threshold=confidence))
    result = client.infer(np.ascontiguousarray(top[..., ::-1]), model_id=model_id)
    out = []
    for p in result.get("predictions", []):
        if float(p.get("confidence", 0)) < confidence:
            continue
        x, y, w, h = (float(p[k]) for k in ("x", "y", "width", "height"))
        out.append(_axis_box(x - w / 2, y - h / 2, x + w / 2, y + h / 2,
                             float(p["confidence"]), str(p.get("class", "car"))))
    return out


def _axis_box(x0, y0, x1, y1, conf, label) -> Detection:
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    w, h = x1 - x0, y1 - y0
    return Detection(np.array([(x0 + x1) / 2, (y0 + y1) / 2]), corners, max(w, h), min(w, h),
                     float(conf), label)


BACKENDS = ("classical", "yolo", "roboflow")


def detect_vehicles(top: np.ndarray, backend: str = "classical", gsd_m: float | None = None,
                    buildings: np.ndarray | None = None, weights: str | None = None,
                    confidence: float | None = None,
                    elevation: np.ndarray | None = None, verify=None,
                    views=None) -> list[Detection]:
    """Run the chosen backend; raises BackendUnavailable with the fix when it cannot run."""
    if backend == "classical":
        return classical(top, gsd_m, buildings, elevation, verify=verify, views=views)
    if backend == "yolo":
        return yolo(top, weights, confidence if confidence is not None else 0.25)
    if backend == "roboflow":
        return roboflow(top, confidence if confidence is not None else ROBOFLOW_CONFIDENCE)
    raise BackendUnavailable(None, f"unknown detector backend {backend!r}",
                             f"choose one of {', '.join(BACKENDS)}")

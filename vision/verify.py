"""Multi-view check of a vehicle candidate: does it stand like a car?

``VehicleCheck`` (the pipeline's): where oblique views see the candidate,
the box is fitted to them (``carfit``) and kept if it stands like a car.
Where none does, the patch-height test: a car's roof is about 1.5 m up, so
the candidate's top-view patch must match the oblique views best when they
are re-projected to that height (a road marking or a patch of shadow
matches at the ground, a tree crown higher).  Only the views that can see
the candidate are asked: a building extracted from the same images hides
it from the others.
"""
from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from .camera import OrthoCamera
from .carfit import CarFitter, box_corners
from .detect import Detection, local_peaks
from .offground import ViewMaps
from .stereo import patch_height


#: a vehicle's top matches the obliques between these heights (a car is ~1.5 m tall)
CAR_TOP_M = (0.75, 2.25)
CAR_FIT = 0.9
CAR_MIN_NCC = 0.35


def _car_top(shape: tuple[int, int], centre: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Mask (uint8) of a box shrunk to 80 %: the car's top, without ground or shadow."""
    inner = centre + (np.asarray(corners) - centre) * 0.8
    m = np.zeros(shape, np.uint8)
    cv2.fillPoly(m, [np.round((inner - 0.5) * 16).astype(np.int32)], 1, shift=4)
    return m


def _very_dark(top: np.ndarray, mask: np.ndarray) -> bool:
    """A box mostly darker than a third of the sunlit ground around it (black paint, glass)."""
    g = cv2.cvtColor(top, cv2.COLOR_RGB2GRAY).astype(np.float32)
    ring = cv2.dilate(mask, np.ones((25, 25), np.uint8)) > 0
    ground = np.percentile(g[ring & (mask == 0)], 85) if np.any(ring & (mask == 0)) else 255.0
    return bool(np.mean(g[mask > 0] < 0.3 * ground) > 0.6)


def visible_views(xy: np.ndarray, z: float, cams: list[OrthoCamera],
                  prisms: list[tuple[np.ndarray, float]]) -> list[int]:
    """Indices of the views in which the point (x, y, z) is not hidden by a building.

    The ray towards a parallel camera climbs tan(e) metres per metre; it is
    blocked when, while still below a roof, it passes over that footprint.
    """
    from .geometry import points_in_polygon
    out = []
    for k, cam in enumerate(cams):
        back = -cam.horizontal
        rise = np.tan(np.radians(cam.elevation_deg))
        hidden = False
        for fp, h in prisms:
            reach = (h - z) / rise
            if reach <= 0:
                continue
            t = np.arange(0.25, reach + 1e-9, 0.25)
            if points_in_polygon(xy + t[:, None] * back, fp).any():
                hidden = True
                break
        if not hidden:
            out.append(k)
    return out


def stands_like_a_car(d: Detection, top: np.ndarray, top_cam: OrthoCamera,
                       views: list[np.ndarray], cams: list[OrthoCamera],
                       prisms: list[tuple[np.ndarray, float]] = ()) -> bool:
    """Multi-view check: the candidate's top sits at a car's height, not on the
    ground (a marking, a patch of shadow) nor up in a tree.  Only the views
    that can see it (not hidden behind an extracted building) are asked."""
    xy = top_cam.to_plane(d.centre[None], 0.0)[0, :2]
    seen = visible_views(xy, 1.0, cams, list(prisms))
    if not seen:
        return True                          # no view sees it: the top view alone decides
    views = [views[k] for k in seen]
    cams = [cams[k] for k in seen]
    m = _car_top(top.shape[:2], d.centre, d.corners)
    if _very_dark(top, m):
        return True                          # black paint: no texture to match
    return _car_height_fits(top, top_cam, views, cams, m)


def _car_height_fits(top, top_cam, views, cams, m) -> bool:
    """The patch's match with the obliques peaks at a car's height."""
    zs = np.arange(0.0, 6.01, 0.25)
    z, score, curve = patch_height(top, top_cam, views, cams, m, zs)
    if not np.isfinite(z):
        return False
    band = np.nonzero((zs >= CAR_TOP_M[0]) & (zs <= CAR_TOP_M[1]))[0]
    peaks = [i for i in band if curve[i] >= curve[i - 1] and curve[i] >= curve[i + 1]]
    if not peaks:
        return False
    at_car = max(curve[i] for i in peaks)
    if z > CAR_TOP_M[1] + 0.5 and at_car < 0.85 * score:
        return False                         # best match well above a car: a tree crown
    return bool(at_car >= max(CAR_MIN_NCC, CAR_FIT * score))


#: a fitted box stands like a car when, over the views that judge it, the
#: ground behind it is hidden or its top agrees at car height (mean of the
#: two shares) at least this much ...
STANDS_MIN = 0.53
#: ... and the ground just past the hidden band is seen (taller things, a
#: wall or a roof the footprints missed, hide it too) at least this much (on
#: 90 development sets: cars 0.66 and up; boxes on the sidewalk strip beside
#: a wall, in the strip's shadow or at a roof's corner, 0.36-0.45)
BEYOND_MIN = 0.55
#: where no view sees the band behind the box (a car against a wall is seen
#: only from the street), its top must agree, and either the top view see
#: an object there, or the box match better at car height than at the
#: ground, or the top view show black paint there (in a shadow the object
#: map takes black paint for more shadow, and gives it no object share)
TOP_ALONE_MIN = 0.65
APPEARANCE_ALONE_MIN = 0.55
LIFT_ALONE_MIN = 0.3
#: ... and, when it stands on the top view's object share, the views must not
#: see it as flat as the ground: its raised share at most this much short of
#: its top's disagreement (on 55 development sets: cars -0.07 and up; a box
#: on a wall's paving strip, which matches at every height, -0.26).  Black
#: paint has no texture to lift either (canyon 805's car: -0.31): it stands
#: on ``black_paint``
FLAT_LIFT_MIN = -0.15
#: where the band behind the box is seen, its hiding that ground is not
#: enough: anything taller hides more (a roof part the footprints missed,
#: whose top disagrees at car height), and a shadow's or a kerb's edge
#: disagrees along the band too.  The views must also see the roof at a
#: car's height on at least this share of the box ...
TOP_MIN = 0.5
#: ... and, unless they see it on TOP_UNSEEN_MIN of it (the second
#: renderer's grey cars hardly differ from the asphalt in the top view:
#: on 90 development sets such cars 0.75 and up, boxes on the sidewalk
#: strip along a wall or at a roof's corner 0.66-0.71), the top view must
#: see an object on at least this share of it (cars below TOP_UNSEEN_MIN
#: 0.58 and up, mostly over 0.9; those boxes 0.42-0.43)
TOP_UNSEEN_MIN = 0.73
APPEARANCE_MIN = 0.5


def stands(shares: dict[str, float], appearance: float,
           black_paint: Callable[[], bool] | None = None) -> bool:
    """Does a fitted box stand like a car? (shares: ``carfit.CarFitter.shares``;
    appearance: share of the box the top view calls object; black_paint: does
    the top view show black paint on the box, asked only where it decides)."""
    top = shares.get("top", 0.0)
    if shares.get("beyond", 1.0) < BEYOND_MIN:
        return False
    if "hidden" in shares:
        # a highlight left out of ``top`` excuses the roof, not the standing
        standing = 0.5 * (shares.get("top_all", top) + shares["hidden"])
        return (standing >= STANDS_MIN and top >= TOP_MIN
                and (top >= TOP_UNSEEN_MIN or appearance >= APPEARANCE_MIN))
    lift = shares.get("raised", 0.0) - (1.0 - top)
    return top >= TOP_ALONE_MIN and ((appearance >= APPEARANCE_ALONE_MIN
                                      and lift >= FLAT_LIFT_MIN)
                                     or lift >= LIFT_ALONE_MIN
                                     or (black_paint is not None and black_paint()))


#: a views-only candidate (``VehicleCheck.views_candidates``) whose band no
#: view sees (a car against a wall, seen only from the street) stands if its
#: top agrees at car height and its lift (``stands``) is at least this (on
#: 78 development sets: such cars 0.06-0.35, other such peaks along the
#: walls 0.03 and below, mostly under 0)
VIEWS_LIFT_MIN = 0.08


def stands_by_views(shares: dict[str, float]) -> bool:
    """Does a box with nothing in the top view to stand on, and no hidden band
    any view sees, stand like a car?  The obliques must see its top at car
    height and its box off the ground: the lift that ``stands`` asks of a
    box the top view alone judges, without the top view's object share."""
    if "hidden" in shares or shares.get("beyond", 1.0) < BEYOND_MIN:
        return False
    top = shares.get("top", 0.0)
    return top >= TOP_ALONE_MIN and shares.get("raised", 0.0) - (1.0 - top) >= VIEWS_LIFT_MIN


def heading(d: Detection) -> float:
    """The direction (rad) of a box's long side.

    A refitted box's corners (``cv2.boxPoints``) may start on either side,
    so the first edge is not always the long one: the fit would start
    across the car.
    """
    e01, e12 = d.corners[1] - d.corners[0], d.corners[2] - d.corners[1]
    axis = e01 if np.hypot(*e01) >= np.hypot(*e12) else e12
    return float(np.arctan2(axis[1], axis[0]))


#: a dark patch is fitted only if, at its matched box, the views see the
#: ground behind it hidden or its top off the ground on this share, judged
#: with the shade's contrast like its fit (a shadow: 0.00-0.18, mostly under
#: 0.05; a black car's patch with its shadow, 0.3-0.8; without the shade's
#: contrast a black car in a shadow had 0.10-0.21)
STANDING_SCREEN = 0.15
#: ... and kept only if the ground around the fitted box agrees this much: a
#: car the top view cannot see stands in open ground (0.95-0.99), a roof part
#: the footprints missed shows walls around it in the obliques (0.6-0.83)
STANDING_GROUND_MIN = 0.9


#: where the top view sees nothing, a peak of the views-only car model
#: (``carfit.CarFitter.score_map``) at least this high on the ground the
#: views see is a candidate (on 61 Mitsuba development sets: 23 of the 32
#: cars parked against a wall that neither object map saw score 0.72 or
#: more, against 1.7 peaks per set elsewhere along the walls, which the
#: check rejects; on the open ground too, 3 more cars on 135 sets, none false)
VIEWS_PEAK_MIN = 0.72
#: ... and kept only if the views see its box off the ground (its ``raised``
#: share) at least this much: with nothing in the top view to stand on, the
#: band it hides is not enough (a raster paving strip along a wall in the
#: shade: 0.02-0.04, its edge passing for the band; the cars the views alone
#: found: 0.14 and up; every car the other tiers keep, 0.07 and up)
VIEWS_RAISED_MIN = 0.1
#: ... and, where a view sees the band behind it, the views must see that
#: ground hidden on this share of it (the cars the views alone found: 0.86
#: and up; boxes on a paving strip along a wall in the shade, its edge
#: passing for the band: 0.24-0.40)
VIEWS_HIDDEN_MIN = 0.6
VIEWS_HEADINGS = np.radians(np.arange(0.0, 180.0, 22.5))


class VehicleCheck:
    """The pipeline's test of a vehicle candidate, with the box refitted.

    Where oblique views see the candidate, the box is fitted to them
    (``carfit``) and kept if it stands like a car (``stands``); the fitted
    box replaces the candidate.  Where none does (a courtyard, a narrow gap
    between buildings), the top view's box is kept if the patch-height test
    above passes (it passes when no view sees the candidate at all).
    """

    takes_evidence = True      # the detector passes its object-pixel map
    takes_standing = True      # ... and offers dark patches (``standing=True``)

    def __init__(self, top: np.ndarray, top_cam: OrthoCamera, views: list[np.ndarray],
                 cams: list[OrthoCamera], prisms: list[tuple[np.ndarray, float]],
                 maps: ViewMaps) -> None:
        self.top, self.top_cam, self.views, self.cams = top, top_cam, views, cams
        self.prisms = list(prisms)
        self.fitter = CarFitter(maps, top_cam.gsd_m)
        # a dark patch is judged with the shade's contrast (``carfit.shade_scale``)
        self.dark_fitter = CarFitter(maps, top_cam.gsd_m, top)

    def __call__(self, d: Detection, evidence: np.ndarray | None = None,
                 standing: bool = False, by_views: bool = False) -> Detection | None:
        """The fitted box if the candidate is a car, else None.

        standing: the candidate has nothing but the views to stand on (a
        dark patch the top view cannot tell from a shadow,
        ``detect.dark_blobs``): it is first screened (``screened``) and kept
        only if oblique views judge the fitted box and see open ground
        around it (STANDING_GROUND_MIN).  Such a patch is judged with the
        shade's contrast (``carfit.shade_scale``): a black car in a shadow
        differs from the shaded asphalt it hides by 3-5 Delta E only.  Its
        open-ground gate keeps the dark roof parts the footprints missed out,
        which the first tier, judged without it, has no gate for.
        by_views (with standing): the candidate came from the views alone
        (``views_candidates``): it must also show VIEWS_RAISED_MIN and
        VIEWS_HIDDEN_MIN, stands on its lift where no view sees its band
        (``stands_by_views``), and never on black paint.
        """
        if standing and not self.screened(d):
            return None
        fitter = self.dark_fitter if standing else self.fitter
        f = fitter.fit(d.centre, heading(d), d.length_px, d.width_px, evidence)
        if f.views == 0:
            if standing:
                return None
            ok = stands_like_a_car(d, self.top, self.top_cam, self.views, self.cams, self.prisms)
            return d if ok else None
        shares = fitter.shares(f.centre, f.angle, f.length_px, f.width_px, f.used)
        # black paint is no evidence where the top view saw no object: a wall's
        # shadow is as dark (a paving strip in it passed for a row of cars)
        black = None if by_views else \
            lambda: _very_dark(self.top, _car_top(self.top.shape[:2], f.centre, f.corners))
        if not (stands(shares, f.appearance, black) or (by_views and stands_by_views(shares))):
            return None
        if standing and shares.get("ground", 0.0) < STANDING_GROUND_MIN:
            return None
        if by_views and (shares.get("raised", 0.0) < VIEWS_RAISED_MIN
                         or shares.get("hidden", 1.0) < VIEWS_HIDDEN_MIN):
            return None
        shares["appearance"] = f.appearance
        return Detection(f.centre, f.corners, f.length_px, f.width_px, f.score, d.label,
                         f.views, shares)

    def views_candidates(self, zone: np.ndarray) -> list[tuple[Detection, np.ndarray, float]]:
        """Candidates from the views alone, in the zone (bool, top-view pixels),
        best first, as the detector's (box, centre, heading): peaks of the
        views-only car model (``carfit.CarFitter.score_map``, judged with the
        shade's contrast like a dark patch) of at least VIEWS_PEAK_MIN.  A
        grey car in a building's shadow beside its wall can match the shaded
        asphalt relit, or the wall's shadow, in the top view; the views that
        see it still see it stand.  They are judged like the dark patches
        (``standing=True``)."""
        if not zone.any():
            return []
        best, heads = self.dark_fitter.score_map(VIEWS_HEADINGS)
        L, W = self.dark_fitter.typical
        out = []
        for y, x in local_peaks(best, self.top_cam.gsd_m, VIEWS_PEAK_MIN, zone):
            c, t = np.array([x + 0.5, y + 0.5]), float(heads[y, x])
            out.append((Detection(c, box_corners(c, t, L, W), L, W, float(best[y, x])), c, t))
        return out

    def screened(self, d: Detection) -> bool:
        """A cheap look before the fit (a few ms, the fit takes 0.1-0.2 s): does
        anything stand at the candidate's box?  A shadow lies on the ground,
        where the views agree with the top view."""
        sh = self.dark_fitter.shares(d.centre, heading(d), d.length_px, d.width_px)
        return max(sh.get("hidden", 0.0), sh.get("raised", 0.0)) >= STANDING_SCREEN

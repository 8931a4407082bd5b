"""Fit a vehicle box so that the oblique views see it standing there.

A box of a car's size with its roof at height H (``offground.CAR_TOP_M``)
at some centre and heading predicts, for each oblique view k that sees it
(``offground.ViewMaps``):

* ``top``: on the box, the top view agrees with view k re-projected to
  the roof plane z = H (both see the roof);
* ``hidden``: on the band of ground the box hides from view k (the box
  swept by H / tan(e) away from the camera), the top view, which sees that
  ground, disagrees with view k re-projected to z = 0, which sees the car;
* ``side``: on the band in front of it, view k re-projected to z = H sees
  the car's side where the top view sees ground: they disagree;
* ``ground``: around the box, outside the hidden band, they agree at z = 0;
* ``beyond``: so does the ground just past the hidden band (a wall, or a
  roof the footprints missed, hides more than a car does);
* ``raised``: the box disagrees at z = 0 (its content is not on the ground).

``CarFitter.fit`` maximises the mean share of the first five, averaged over
the views (each weighted by how much of the box it sees), plus a little of
the share of the box the top view calls object, by a pattern search over
centre, heading, length and width started from a local matched filter of
the same model.  Nothing here looks at brightness: a car's own shadow, a
shadow's edge across it, or a black car on dark asphalt change nothing,
and the hidden bands pin each side of the box.  ``verify.stands`` decides
from the shares whether the fitted box is a car.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from .detect import VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, shade_factor
from .offground import ViewMaps

#: colour distances (Delta E) below AGREE count as agreement, above DISAGREE as
#: disagreement, linearly in between (sensor noise and resampling stay below)
AGREE_DE = 4.0
DISAGREE_DE = 12.0
RING_M = 0.8               # ground around the box that must agree
BEYOND_M = 0.8             # ... and past the band it hides
MIN_VISIBLE = 0.4          # a view judges a candidate if it sees this share of its box
FIT_MIN_VISIBLE = 0.1      # ... and goes on judging the fit while it sees this share
BAND_MIN_SEEN = 0.3        # a band or ring counts if the view sees this share of it
MAX_SHIFT_M = 2.5          # the fit stays this close to the candidate
LENGTH_M = (3.4, 5.6)
WIDTH_M = (1.5, 2.2)
APPEARANCE_WEIGHT = 0.3    # weight of the top view's object share in the fit
START_STEP_DEG = 22.5      # headings of the local matched filter
START_HEADINGS = 2         # ... of which the best start a search
#: pattern-search levels: (step in metres, turn in degrees)
LEVELS = ((0.6, 10.0), (0.3, 5.0), (0.15, 2.5))
LEVEL_ROUNDS = 4           # rounds of moves per level at most (each takes the first improvement)
SHARES = ("top", "hidden", "side", "ground", "beyond", "raised")
#: a view's ``top`` share is a highlight when the other views' (weighted mean)
#: is at least HIGHLIGHT_REST and exceeds it by HIGHLIGHT_GAP (highlights:
#: 0.0-0.36 against 0.64-0.94; a missed roof part: 0.4-0.6 in every view)
HIGHLIGHT_REST = 0.6
HIGHLIGHT_GAP = 0.4
#: where the top view is dark, full disagreement comes sooner (``shade_scale``),
#: but never within MIN_RAMP_DE of the agreement floor
MIN_RAMP_DE = 2.0


@dataclass
class BoxFit:
    """A fitted box in top-view pixels: centre (2,), heading (rad), sizes, and how well it fits."""

    centre: np.ndarray
    angle: float
    length_px: float
    width_px: float
    score: float            # mean share of the predictions that hold (0 when no view judges)
    views: int              # views that judge it
    appearance: float = 0.0  # share of the box the top view calls object
    objective: float = 0.0   # what the fit maximised
    used: list[int] = field(default_factory=list)

    @property
    def corners(self) -> np.ndarray:
        return box_corners(self.centre, self.angle, self.length_px, self.width_px)


def box_corners(c: np.ndarray, t: float, length: float, width: float) -> np.ndarray:
    """(4, 2) corners of a length x width box at centre c, long axis at angle t."""
    ca, sa = math.cos(t), math.sin(t)
    ax, ay, bx, by = ca * length / 2, sa * length / 2, -sa * width / 2, ca * width / 2
    x, y = float(c[0]), float(c[1])
    return np.array([[x - ax - bx, y - ay - by], [x + ax - bx, y + ay - by],
                     [x + ax + bx, y + ay + by], [x - ax + bx, y - ay + by]])


def without_highlight(vals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """(share, weight) per view, less the worst view's when it is a highlight.

    Glossy paint mirrors the sun into the one view near the sun's mirror
    direction: that view's car roof is white where the top view's is not,
    so it disagrees at car height on nearly the whole box while the other
    views agree.  A box on the ground or on a roof part the footprints
    missed agrees middlingly in every view, so no view stands out.
    """
    if len(vals) < 2:
        return vals
    worst, *rest = sorted(vals)
    mean = sum(a * w for a, w in rest) / max(sum(w for _, w in rest), 1e-9)
    if mean >= HIGHLIGHT_REST and mean - worst[0] >= HIGHLIGHT_GAP:
        return rest
    return vals


def _ramp(d: np.ndarray, shade: np.ndarray | float = 1.0) -> np.ndarray:
    """Disagreement share of a colour distance: 0 up to AGREE_DE, 1 from DISAGREE_DE
    (from DISAGREE_DE x shade where the top view is dark, ``shade_scale``)."""
    full = np.maximum(DISAGREE_DE * shade, AGREE_DE + MIN_RAMP_DE)
    return np.clip((d - AGREE_DE) / (full - AGREE_DE), 0.0, 1.0).astype(np.float32)


def shade_scale(top: np.ndarray) -> np.ndarray:
    """(H, W) in [1/3, 1]: how much less two things differ in colour where the top
    view is this dark: the detector's own threshold scaling (``detect.shade_factor``).

    In a shadow everything is lit by the sky alone, so a car's body and the
    shaded asphalt beside it differ by a fraction of what they would in the
    sun (a black car in shade: 3-5 Delta E on the ground it hides, against
    1.4-1.8 on the ground around it, with the path tracer); the agreement
    floor (noise, resampling) stays where it is, so agreeing ground still
    agrees.
    """
    lab = cv2.cvtColor(cv2.GaussianBlur(top, (0, 0), 1.0).astype(np.float32) / 255.0,
                       cv2.COLOR_RGB2Lab)
    return shade_factor(lab[..., 0]).astype(np.float32)


class CarFitter:
    """Scores and fits vehicle boxes against the per-view agreement maps.

    top (optional, the top view): judge the ground-plane agreement with the
    shade's contrast (``shade_scale``), where full disagreement comes sooner
    the darker the top view is; the car-roof plane is judged as it is.
    """

    def __init__(self, maps: ViewMaps, gsd_m: float, top: np.ndarray | None = None) -> None:
        self.maps = maps
        self.gsd = gsd_m
        self.h = maps.car_top_m
        shade = 1.0 if top is None else shade_scale(top)
        self.q_ground = [_ramp(d, shade) for d in maps.ground]
        self.q_top = [_ramp(d) for d in maps.car_top]
        self.vis_ground = [v.astype(np.uint8) for v in maps.visible]
        self.vis_top = [(v & np.isfinite(d)).astype(np.uint8)
                        for v, d in zip(maps.visible, maps.car_top)]
        # ... with what a view does not see neither agreeing nor disagreeing
        self.q_top_seen = [np.where(v > 0, q, 0.5).astype(np.float32)
                           for v, q in zip(self.vis_top, self.q_top)]
        self.q_ground_seen = [np.where(v > 0, q, 0.5).astype(np.float32)
                              for v, q in zip(self.vis_ground, self.q_ground)]
        self.shape = maps.ground[0].shape
        reach = max(float(np.linalg.norm(s)) for s in maps.sweep_px) * self.h
        self.margin = int(np.ceil(reach + (RING_M + BEYOND_M) / gsd_m)) + 3
        self.typical = (VEHICLE_LENGTH_M / gsd_m, VEHICLE_WIDTH_M / gsd_m)
        self._kernels: dict = {}

    # -- the model ---------------------------------------------------------

    def terms(self, centre: np.ndarray, angle: float, length_px: float, width_px: float,
              views: list[int] | None = None, min_visible: float = MIN_VISIBLE
              ) -> dict[int, dict[str, float]]:
        """Per view that sees at least ``min_visible`` of the box: the share of
        each prediction (module docstring) that holds, over the part of its
        region the view sees (a region it sees too little of is left out),
        and ``_seen``, the share of the box it sees."""
        corners = box_corners(centre, angle, length_px, width_px)
        h, w = self.shape
        lo = np.maximum(np.floor(corners.min(axis=0)).astype(int) - self.margin, 0)
        hi = np.minimum(np.ceil(corners.max(axis=0)).astype(int) + self.margin, [w, h])
        if np.any(hi - lo < 4):
            return {}
        win = (slice(lo[1], hi[1]), slice(lo[0], hi[0]))
        size = (hi[1] - lo[1], hi[0] - lo[0])
        local = corners - lo
        box = _mask(local, size)
        grow = 2 * RING_M / self.gsd
        ring = _mask(box_corners(centre - lo, angle, length_px + grow, width_px + grow), size)
        ring[box > 0] = 0
        not_box = 1 - box
        n_box = max(cv2.countNonZero(box), 1)
        out = {}
        for k in (range(len(self.maps.sweep_px)) if views is None else views):
            s = self.maps.sweep_px[k] * self.h
            vis, vis_top = self.vis_ground[k][win], self.vis_top[k][win]
            n_seen = cv2.countNonZero(cv2.bitwise_and(box, vis_top))
            if n_seen < max(min_visible * n_box, 1):
                continue
            swept = _mask_convex(np.vstack([local, local + s]), size)
            past = s * (1.0 + BEYOND_M / (np.linalg.norm(s) * self.gsd))
            beyond = cv2.bitwise_and(_mask_convex(np.vstack([local, local + past]), size),
                                     1 - swept)
            front = cv2.bitwise_and(_mask_convex(np.vstack([local, local - s]), size), not_box)
            qt, qg = self.q_top[k][win], self.q_ground[k][win]
            t = {}
            for name, q, region, v, agree in (
                    ("top", qt, box, vis_top, True),
                    ("hidden", qg, cv2.bitwise_and(swept, not_box), vis, False),
                    ("side", qt, front, vis_top, False),
                    ("ground", qg, cv2.bitwise_and(ring, 1 - swept), vis, True),
                    ("beyond", qg, beyond, vis, True),
                    ("raised", qg, box, vis, False)):
                seen = cv2.bitwise_and(region, v)
                n = cv2.countNonZero(seen)
                if n == 0 or n < BAND_MIN_SEEN * cv2.countNonZero(region):
                    continue
                share = cv2.mean(q, mask=seen)[0]
                t[name] = 1.0 - share if agree else share
            if "hidden" in t or "side" in t:
                t["_seen"] = n_seen / n_box
                out[k] = t
        return out

    def score(self, centre: np.ndarray, angle: float, length_px: float, width_px: float,
              views: list[int] | None = None, min_visible: float = MIN_VISIBLE
              ) -> tuple[float, int]:
        """(mean share of the predictions but ``raised``, over the views weighted by
        how much of the box each sees; the number of views)."""
        terms = self.terms(centre, angle, length_px, width_px, views, min_visible)
        if not terms:
            return 0.0, 0
        w = np.array([t["_seen"] for t in terms.values()])
        s = np.array([np.mean([v for k, v in t.items() if k not in ("_seen", "raised")])
                      for t in terms.values()])
        return float(np.dot(w, s) / w.sum()), len(terms)

    def shares(self, centre: np.ndarray, angle: float, length_px: float, width_px: float,
               views: list[int] | None = None) -> dict[str, float]:
        """Each prediction's share over the views that judge it, weighted by how
        much of the box each sees (a prediction no view can judge is absent).

        ``top`` leaves out a highlight (``without_highlight``); ``top_all``,
        present then, is the share over every view.
        """
        terms = self.terms(centre, angle, length_px, width_px, views, FIT_MIN_VISIBLE)
        mean = lambda vals: sum(a * w for a, w in vals) / sum(w for _, w in vals)
        out = {}
        for name in SHARES:
            vals = [(t[name], t["_seen"]) for t in terms.values() if name in t]
            if not vals:
                continue
            out[name] = mean(vals)
            if name == "top" and len(kept := without_highlight(vals)) < len(vals):
                out["top_all"], out["top"] = out["top"], mean(kept)
        return out

    def appearance(self, centre: np.ndarray, angle: float, length_px: float,
                   width_px: float, evidence: np.ndarray | None) -> float:
        """Share of the box that the top view alone calls object (0 without a map)."""
        if evidence is None:
            return 0.0
        corners = box_corners(centre, angle, length_px, width_px)
        h, w = self.shape
        lo = np.maximum(np.floor(corners.min(axis=0)).astype(int), 0)
        hi = np.minimum(np.ceil(corners.max(axis=0)).astype(int) + 1, [w, h])
        if np.any(hi - lo < 2):
            return 0.0
        box = _mask(corners - lo, (hi[1] - lo[1], hi[0] - lo[0])) > 0
        return float(evidence[lo[1]:hi[1], lo[0]:hi[0]][box].mean()) if box.any() else 0.0

    # -- the fit -----------------------------------------------------------

    def fit(self, centre: np.ndarray, angle: float, length_px: float | None = None,
            width_px: float | None = None, evidence: np.ndarray | None = None) -> BoxFit:
        """The best box near a candidate (``views`` 0 when no view can judge it).

        The views that see the candidate judge every box of the search, over
        what they see of it (a car half hidden behind a wall is not pulled
        into view).  Starts: the best boxes of a local matched filter of the
        model and the candidate itself; the coarsest search level runs from
        each, the finer ones from the best.  evidence (optional, (H, W) in
        [0, 1]): the top view's object pixels, which the fit rewards
        covering (APPEARANCE_WEIGHT): it holds a box seen by one view on its car.
        """
        L0, W0 = length_px or self.typical[0], width_px or self.typical[1]
        c0 = np.asarray(centre, float)
        views = [k for k in range(len(self.maps.sweep_px))
                 if self.terms(c0, angle, L0, W0, [k])]
        if not views:
            return BoxFit(c0, float(angle), float(L0), float(W0), 0.0, 0)
        starts = [(c, t, *self.typical) for c, t in self._local_starts(c0, views, evidence)]
        starts.append((c0, angle, L0, W0))
        coarse = [self._search(c0, c, t, L, W, views, evidence, LEVELS[:1])
                  for c, t, L, W in starts]
        f = max(coarse, key=lambda f: f.objective)
        return self._search(c0, f.centre, f.angle, f.length_px, f.width_px, views, evidence,
                            LEVELS[1:])

    def _local_starts(self, c0: np.ndarray, views: list[int], evidence: np.ndarray | None
                      ) -> list[tuple[np.ndarray, float]]:
        """The START_HEADINGS best (centre, heading) of a typical box within MAX_SHIFT_M of c0.

        The model's shares as correlations of the maps with the box, band,
        front and ring shapes (``_kernels``), per heading; ground a view does
        not see counts as neither agreeing nor disagreeing, and each view is
        weighted by how much of the box it sees.
        """
        L, W = self.typical
        ring = RING_M / self.gsd
        reach = int(np.ceil(MAX_SHIFT_M / self.gsd))
        pad = int(np.ceil(0.5 * np.hypot(L + 2 * ring, W + 2 * ring) + max(
            np.linalg.norm(self.maps.sweep_px[k]) * self.h for k in views))) + 2
        n = 2 * (reach + pad) + 1                     # window side
        h, w = self.shape
        x0, y0 = int(round(c0[0])) - reach - pad, int(round(c0[1])) - reach - pad
        x1, y1 = x0 + n, y0 + n
        win = (slice(max(y0, 0), min(y1, h)), slice(max(x0, 0), min(x1, w)))
        border = (max(-y0, 0), max(y1 - h, 0), max(-x0, 0), max(x1 - w, 0))

        def crop(a: np.ndarray, fill: float) -> np.ndarray:
            """The window of a full-size map, padded with fill beyond the image."""
            return cv2.copyMakeBorder(np.ascontiguousarray(a[win], np.float32), *border,
                                      cv2.BORDER_CONSTANT, value=fill)

        maps = []
        for k in views:
            vis = crop(self.vis_top[k], 0.0)
            qt, qg = crop(self.q_top_seen[k], 0.5), crop(self.q_ground_seen[k], 0.5)
            maps.append((k, vis, qt, qg))
        ev = crop(evidence, 0.0) if evidence is not None else None
        inner = (slice(pad, pad + 2 * reach + 1),) * 2
        yy, xx = np.mgrid[-reach:reach + 1, -reach:reach + 1]
        near = np.hypot(xx, yy) <= reach
        filt = lambda a, k: cv2.filter2D(a, -1, k, borderType=cv2.BORDER_REPLICATE)[inner]
        best = []
        for t in np.radians(np.arange(0.0, 180.0, START_STEP_DEG)):
            sc = self._model_score(t, maps, filt)
            if ev is not None:
                sc += APPEARANCE_WEIGHT * filt(ev, self._kernel(views[0], t)[0])
            sc = np.where(near, sc, -np.inf)
            iy, ix = np.unravel_index(int(np.argmax(sc)), sc.shape)
            centre = np.array([x0 + pad + ix + 0.5, y0 + pad + iy + 0.5])
            best.append((float(sc[iy, ix]), centre, float(t)))
        best.sort(key=lambda b: -b[0])
        return [(c, t) for _, c, t in best[:START_HEADINGS]]

    def _model_score(self, t: float, maps: list[tuple], filt: Callable,
                     min_seen: float = 0.0) -> np.ndarray:
        """The model's mean share (``score`` without ``raised``) of a typical box
        at heading t centred on each pixel, from the correlations ``filt`` of
        the maps [(view, vis_top, q_top_seen, q_ground_seen)] with the box,
        band, front and ring shapes; each view weighted by how much of the
        box it sees (a view seeing less than min_seen of it left out)."""
        num = den = 0.0
        for k, vis, qt, qg in maps:
            k_box, k_band, k_front, k_ring = self._kernel(k, t)
            v = filt(vis, k_box)
            if min_seen:
                v = np.where(v >= min_seen, v, 0.0)
            num = num + v * (2.0 + filt(qt, k_front - k_box) + filt(qg, k_band - k_ring)) / 4.0
            den = den + v
        return np.where(den > 1e-3, num / np.maximum(den, 1e-3), 0.0).astype(np.float32)

    def score_map(self, headings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(best score, its heading (rad)) of a typical box centred on each
        top-view pixel, over the headings, from the views alone: where the
        top view cannot tell a car from the ground or a shadow, the views may
        still see one standing there (every view that sees at least
        MIN_VISIBLE of the box judges it)."""
        maps = [(k, self.vis_top[k].astype(np.float32), self.q_top_seen[k], self.q_ground_seen[k])
                for k in range(len(self.maps.sweep_px))]
        filt = lambda a, k: cv2.filter2D(a, -1, k, borderType=cv2.BORDER_REPLICATE)
        scores = np.stack([self._model_score(t, maps, filt, MIN_VISIBLE) for t in headings])
        arg = scores.argmax(axis=0)
        return np.take_along_axis(scores, arg[None], 0)[0], np.asarray(headings)[arg]

    def _kernel(self, k: int, t: float) -> tuple[np.ndarray, ...]:
        key = (k, round(float(t), 6))
        if key not in self._kernels:
            self._kernels[key] = _kernels(*self.typical, RING_M / self.gsd, t,
                                          self.maps.sweep_px[k] * self.h)
        return self._kernels[key]

    def _search(self, c0: np.ndarray, c: np.ndarray, t: float, L: float, W: float,
                views: list[int], evidence: np.ndarray | None, levels: tuple) -> BoxFit:
        """Pattern search (first improvement) over moves in the box's own frame:
        shift along and across, turn, and move one end or one side (a box
        over part of a car must grow at that part's far end, not
        symmetrically); the centre stays within MAX_SHIFT_M of c0."""
        g = self.gsd
        lim_L, lim_W = np.array(LENGTH_M) / g, np.array(WIDTH_M) / g
        c, t = np.asarray(c, float).copy(), float(t)
        L, W = float(np.clip(L, *lim_L)), float(np.clip(W, *lim_W))

        def value(c, t, L, W):
            sc, n = self.score(c, t, L, W, views, FIT_MIN_VISIBLE)
            app = self.appearance(c, t, L, W, evidence)
            return sc + APPEARANCE_WEIGHT * app, sc, n, app

        cur = value(c, t, L, W)
        for step_m, turn_deg in levels:
            d, turn = step_m / g, math.radians(turn_deg)
            for _ in range(LEVEL_ROUNDS):
                a = np.array([math.cos(t), math.sin(t)])
                b = np.array([-a[1], a[0]])
                moves = [(c + a * d, t, L, W), (c - a * d, t, L, W),
                         (c + b * d, t, L, W), (c - b * d, t, L, W),
                         (c, t + turn, L, W), (c, t - turn, L, W)]
                for sgn in (1, -1):
                    for end in (1, -1):
                        moves.append((c + end * a * sgn * d / 2, t, L + sgn * d, W))
                        moves.append((c + end * b * sgn * d / 4, t, L, W + sgn * d / 2))
                for cm, tm, Lm, Wm in moves:
                    if not (lim_L[0] <= Lm <= lim_L[1] and lim_W[0] <= Wm <= lim_W[1]) \
                            or np.linalg.norm(cm - c0) * g > MAX_SHIFT_M:
                        continue
                    v = value(cm, tm, Lm, Wm)
                    if v[0] > cur[0] + 1e-6:
                        c, t, L, W, cur = cm, tm, Lm, Wm, v
                        break
                else:
                    break
        return BoxFit(c, t, L, W, float(cur[1]), int(cur[2]), float(cur[3]), float(cur[0]),
                      list(views))


def _kernels(L: float, W: float, ring: float, t: float, sweep: np.ndarray
             ) -> tuple[np.ndarray, ...]:
    """Correlation kernels, each summing to 1, of a box at the kernel's centre:
    the box, the band it hides, the band in front of it, the ring around it."""
    half = int(np.ceil(0.5 * np.hypot(L + 2 * ring, W + 2 * ring) + np.linalg.norm(sweep))) + 1
    n, sup = 2 * half + 1, 4
    c = np.array([half + 0.5, half + 0.5]) * sup
    corners = box_corners(c, t, L * sup, W * sup)
    size = (n * sup, n * sup)
    box = _mask(corners, size) > 0
    swept = _mask_convex(np.vstack([corners, corners + sweep * sup]), size) > 0
    front = (_mask_convex(np.vstack([corners, corners - sweep * sup]), size) > 0) & ~box
    grown = _mask(box_corners(c, t, (L + 2 * ring) * sup, (W + 2 * ring) * sup), size) > 0
    out = []
    for m in (box, swept & ~box, front, grown & ~box & ~swept):
        k = cv2.resize(m.astype(np.float32), (n, n), interpolation=cv2.INTER_AREA)
        out.append(k / max(float(k.sum()), 1e-6))
    return tuple(out)


def _mask(poly: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """uint8 0/1 raster of a polygon in pixel-centre coordinates (1/16 px vertices)."""
    m = np.zeros(size, np.uint8)
    cv2.fillPoly(m, [np.round((np.asarray(poly) - 0.5) * 16).astype(np.int32)], 1, shift=4)
    return m


def _mask_convex(points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """uint8 0/1 raster of the convex hull of points (the box swept along a vector)."""
    m = np.zeros(size, np.uint8)
    cv2.fillConvexPoly(m, cv2.convexHull(np.round((points - 0.5) * 16).astype(np.int32)), 1,
                       shift=4)
    return m

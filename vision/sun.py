"""The sun's shadow step from the top view's own shadows, and the shadow a
confirmed building must cast with it.

``views.json`` does not record the sun, and a real image set need not
know it, so the extractor measures it: every confirmed building (footprint
and height) casts, for a shadow step d (ground displacement per metre of
height, ``vision.shadows.shadow_step``), a predicted shadow on the ground.
At the true d the predicted shadow is dark and the ground just around it
is lit; too short a step leaves shadow in the ring, too long a one puts lit
ground inside.  So d is the one that maximises the contrast (mean log grey
level of the ring less that of the shadow), searched over every azimuth
and elevation, coarse to fine.  Ground only: every extracted footprint is
left out of both sides, so a dark roof or a roof's own shadow cannot pull d.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera import OrthoCamera
from .shadows import prism_shadow

CELL_M = 0.6               # working resolution of the search
RING_M = 2.0               # width of the lit ring compared with the predicted shadow
EL_RANGE_DEG = (10.0, 80.0)
MIN_CONTRAST = 0.12        # mean log grey, ring over shadow: weaker is no measured sun
MIN_SHADOW_M2 = 20.0       # predicted shadow (on open ground) needed to judge a step


@dataclass(frozen=True)
class Sun:
    """A measured shadow step and how clearly the shadows show it."""

    step: np.ndarray        # (2,) ground displacement per metre of height
    contrast: float         # ring over shadow, mean log grey

    @property
    def azimuth_deg(self) -> float:
        return float(np.degrees(np.arctan2(-self.step[1], -self.step[0])) % 360.0)

    @property
    def elevation_deg(self) -> float:
        return float(np.degrees(np.arctan2(1.0, np.linalg.norm(self.step))))


class _Grid:
    """Top-view pixels binned to CELL_M cells: world polygons to cell masks."""

    def __init__(self, top_cam: OrthoCamera, shape: tuple[int, int]) -> None:
        self.f = max(int(round(CELL_M / top_cam.gsd_m)), 1)
        self.shape = (int(np.ceil(shape[0] / self.f)), int(np.ceil(shape[1] / self.f)))
        # the nadir view is affine in (x, y): fixed-point (1/16) cell coordinates
        o = top_cam.project(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]))
        self.a = np.column_stack([o[1] - o[0], o[2] - o[0]]) * (16 / self.f)
        self.b = (o[0] / self.f - 0.5) * 16

    def cells(self, poly_m: np.ndarray) -> np.ndarray:
        return np.asarray(poly_m, float) @ self.a.T + self.b

    def fill(self, polys_m: list[np.ndarray]) -> np.ndarray:
        m = np.zeros(self.shape, np.uint8)
        for p in polys_m:                   # one at a time: their union, not their parity
            cv2.fillPoly(m, [np.round(self.cells(p)).astype(np.int32)], 1, shift=4)
        return m

    def fill_shadows(self, casters_cells: list[tuple[np.ndarray, float]],
                     step_m: np.ndarray) -> np.ndarray:
        """Mask of the casters (footprints in cells, height) and their ground
        shadows (``vision.shadows.prism_shadow``: both ends and every edge's
        parallelogram, exact for non-convex footprints)."""
        m = np.zeros(self.shape, np.uint8)
        step = self.a @ step_m
        for a, h in casters_cells:
            b = a + h * step
            quads = np.stack([a, np.roll(a, -1, 0), np.roll(b, -1, 0), b], 1)
            for q in np.round(quads).astype(np.int32):
                cv2.fillConvexPoly(m, q, 1, shift=4)
            for end in (a, b):              # apart: one call would fill their parity
                cv2.fillPoly(m, [np.round(end).astype(np.int32)], 1, shift=4)
        return m


def ground_shadow(casters: list[tuple[np.ndarray, float]], step: np.ndarray) -> list[np.ndarray]:
    """Polygons whose union is the ground shadow of the prisms (footprint, height)."""
    return [p for f, h in casters for p in prism_shadow(np.asarray(f, float), 0.0, h, 0.0, step)]


def _steps(az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
    a, e = np.radians(az_deg), np.radians(el_deg)
    return -np.stack([np.cos(a), np.sin(a)], -1) / np.tan(e)[..., None]


def estimate_sun(top: np.ndarray, top_cam: OrthoCamera,
                 casters: list[tuple[np.ndarray, float]],
                 footprints: list[np.ndarray]) -> Sun | None:
    """The shadow step that the casters' shadows on open ground show best
    (None when they show none clearly: too few, or no contrast)."""
    if not casters:
        return None
    grid = _Grid(top_cam, top.shape[:2])
    g = cv2.cvtColor(top, cv2.COLOR_RGB2GRAY).astype(np.float32)
    g = cv2.resize(g, grid.shape[::-1], interpolation=cv2.INTER_AREA)
    logg = np.log(g + 4.0)
    # every footprint, with a margin, is left out of both sides
    off = cv2.dilate(grid.fill(footprints), np.ones((3, 3), np.uint8)) > 0
    ring_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * int(round(RING_M / CELL_M)) + 1,) * 2)
    cell_m2 = (grid.f * top_cam.gsd_m) ** 2
    cc = [(grid.cells(f), float(h)) for f, h in casters]

    def contrast(a_deg: float, e_deg: float) -> float:
        s = grid.fill_shadows(cc, _steps(np.array(a_deg), np.array(e_deg)))
        ring = (cv2.dilate(s, ring_k) > 0) & (s == 0) & ~off
        sh = (s > 0) & ~off
        if sh.sum() * cell_m2 < MIN_SHADOW_M2 or ring.sum() < 20:
            return -np.inf
        return float(logg[ring].mean() - logg[sh].mean())

    lo, hi = EL_RANGE_DEG
    # coarse grid, then the best few cells refined: the contrast has narrow
    # ridges in azimuth (a long wall's shadow) and flat stretches in elevation
    coarse = [(contrast(a, e), a, e) for a in np.arange(0.0, 360.0, 10.0)
              for e in np.arange(lo + 5.0, hi, 10.0)]
    best = (-np.inf, 0.0, 45.0)
    for c, a, e in sorted(coarse, reverse=True)[:3]:
        for da, de in ((4.0, 2.5), (1.5, 1.0)):
            cand = [(contrast(a + i * da, float(np.clip(e + j * de, lo, hi))), a + i * da,
                     float(np.clip(e + j * de, lo, hi)))
                    for i in (-2, -1, 0, 1, 2) for j in (-2, -1, 0, 1, 2)]
            c, a, e = max(cand + [(c, a, e)])
        best = max(best, (c, a, e))
    c, a, e = best
    if not np.isfinite(c) or c < MIN_CONTRAST:
        return None
    return Sun(_steps(np.array(a), np.array(e)), c)


def shadow_mask(top_cam: OrthoCamera, shape: tuple[int, int],
                casters: list[tuple[np.ndarray, float]], step: np.ndarray) -> np.ndarray:
    """(H, W) bool, top-view pixels: the casters' ground shadows, their own
    footprints included."""
    m = np.zeros(shape, np.uint8)
    for p in ground_shadow(casters, step):
        uv = top_cam.project(np.column_stack([p, np.zeros(len(p))]))
        cv2.fillPoly(m, [np.round((uv - 0.5) * 16).astype(np.int32)], 1, shift=4)
    return m > 0

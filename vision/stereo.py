"""Plane-sweep elevation map: how high above the ground each top-view pixel is.

For each trial height z, every oblique view is warped into the top view's
pixel grid as if the scene were the plane at height z (an affine warp under
the parallel camera), and compared with the top view by windowed normalised
cross-correlation.  The best-matching z per pixel is its elevation.  Used to
tell roofs from ground whatever their colour (a roof of the street's colour
still sits 10 m up), and as the reference that flags implausible edge-based
height measurements.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera import OrthoCamera, view_to_view

#: NCC window side in metres; larger is more robust, blurs boundaries more
WINDOW_M = 1.6
#: height step of the sweep in metres
STEP_M = 0.5


@dataclass
class ElevationMap:
    """Per-pixel elevation (m) and match score (NCC in [-1, 1]) on a grid.

    ``scale`` is the grid's pixel size relative to the top view's (2 = half
    resolution).
    """

    height: np.ndarray
    score: np.ndarray
    scale: int


def _index_affine(a: np.ndarray, src_scale: float = 1.0, dst_scale: float = 1.0) -> np.ndarray:
    """Turn a continuous-coordinate map dst->src into OpenCV index coordinates."""
    d = np.array([[dst_scale, 0, 0.5 * dst_scale], [0, dst_scale, 0.5 * dst_scale], [0, 0, 1]])
    s = np.array([[1 / src_scale, 0, -0.5], [0, 1 / src_scale, -0.5], [0, 0, 1]])
    return (s @ np.vstack([a, [0, 0, 1]]) @ d)[:2]


def gray(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(np.float32)


def elevation_map(top: np.ndarray, top_cam: OrthoCamera, obliques: list[np.ndarray],
                  obl_cams: list[OrthoCamera], z_max: float, scale: int = 2,
                  step_m: float = STEP_M) -> ElevationMap:
    """Sweep z in [0, z_max]; aggregate views by dropping the worst (occlusion)."""
    g_top = gray(top)
    h, w = g_top.shape
    if scale > 1:
        g_top = cv2.resize(g_top, (w // scale, h // scale), interpolation=cv2.INTER_AREA)
    hs, ws = g_top.shape
    k = max(3, int(round(WINDOW_M / (top_cam.gsd_m * scale))) | 1)
    box = lambda x: cv2.boxFilter(x, -1, (k, k), normalize=True, borderType=cv2.BORDER_REFLECT)
    mt = box(g_top)
    vt = np.maximum(box(g_top * g_top) - mt * mt, 0)
    grays = [gray(o) for o in obliques]
    best = np.full((hs, ws), -2.0, np.float32)
    best_z = np.zeros((hs, ws), np.float32)
    for z in np.arange(0.0, z_max + 1e-9, step_m):
        scores = []
        for g, cam in zip(grays, obl_cams):
            m = _index_affine(view_to_view(top_cam, cam, float(z)), 1.0, scale)
            wv = cv2.warpAffine(g, m, (ws, hs), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
            valid = np.isfinite(wv)
            wv = np.where(valid, wv, mt)
            mw = box(wv)
            vw = np.maximum(box(wv * wv) - mw * mw, 0)
            ncc = (box(g_top * wv) - mt * mw) / np.sqrt(vt * vw + 4.0)
            ncc[~valid] = -1
            scores.append(ncc)
        s = np.stack(scores)
        if len(s) >= 3:
            agg = (s.sum(0) - s.min(0)) / (len(s) - 1)
        else:
            agg = s.mean(0)
        upd = agg > best
        best[upd] = agg[upd]
        best_z[upd] = z
    return ElevationMap(best_z, best, scale)


def patch_height(top: np.ndarray, top_cam: OrthoCamera, obliques: list[np.ndarray],
                 obl_cams: list[OrthoCamera], mask: np.ndarray, zs: np.ndarray
                 ) -> tuple[float, float, np.ndarray]:
    """Height at which the masked top-view patch best matches the obliques.

    The plane sweep for one small region (a vehicle candidate): NCC of the
    patch with each oblique view re-projected at each z, averaged over the
    better-matching half of the views (a car by a wall is hidden in some).
    Returns (best z, its score, the score for every z).
    """
    ys, xs = np.nonzero(mask)
    if len(xs) < 10:
        return float("nan"), -1.0, np.full(len(zs), -1.0)
    g_top = gray(top)[ys, xs]
    a_ = g_top - g_top.mean()
    uv = np.column_stack([xs + 0.5, ys + 0.5])
    grays = [gray(o) for o in obliques]
    best = (float("nan"), -2.0)
    curve = []
    for z in zs:
        nccs = []
        for g, cam in zip(grays, obl_cams):
            a = view_to_view(top_cam, cam, float(z))
            q = (uv @ a[:, :2].T + a[:, 2] - 0.5).astype(np.float32)
            s = cv2.remap(g, q[:, 0].reshape(1, -1), q[:, 1].reshape(1, -1), cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REFLECT)[0]
            b_ = s - s.mean()
            nccs.append(float(np.sum(a_ * b_) / np.sqrt(np.sum(a_ ** 2) * np.sum(b_ ** 2) + 1e-6)))
        nccs = np.sort(nccs)[::-1]
        agg = float(np.mean(nccs[: max(1, (len(nccs) + 1) // 2)]))
        curve.append(agg)
        if agg > best[1]:
            best = (float(z), agg)
    return best[0], best[1], np.array(curve)

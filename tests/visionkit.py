"""Helpers for vision tests that render a member of a scene family and extract it."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from vision.camera import OrthoCamera
from vision.extract import extract
from vision.randomscene import family_case
from vision.render import RenderOptions, render_scene
from vision.score import Score, score
from vision.views import ImageSet


def extracted_family(folder: Path, family: str, seed: int,
                     renderer: str = "raster") -> tuple[dict, dict, Score]:
    """(true scene, extracted scene, its score) of ``family_case(family, seed)`` rendered
    into folder by the raster or the mitsuba renderer."""
    scene, opts = family_case(family, seed)
    if renderer == "mitsuba":
        from vision.render_mitsuba import render_scene_mitsuba
        render_scene_mitsuba(scene, folder, RenderOptions(**opts))
    else:
        render_scene(scene, folder, RenderOptions(**opts))
    ex = extract(folder).scene
    return scene, ex, score(ex, scene)


def cameras(images: ImageSet) -> tuple[OrthoCamera, list[OrthoCamera]]:
    """The top view's and the obliques' cameras of an image set that gives its gsd_m
    and look_at, as ``vision.extract`` builds them."""
    t = images.top
    h, w = t.image.shape[:2]
    look = (t.look_at[0], t.look_at[1], 0.0)
    return (OrthoCamera(t.azimuth_deg, 90.0, t.gsd_m, t.look_at, w, h),
            [v.camera(t.gsd_m, look) for v in images.obliques])


def footprint_mask(top_cam: OrthoCamera, poly_m) -> np.ndarray:
    """(H, W) uint8 top-view mask of a world polygon (k, 2), filled at 1/16 px."""
    poly_m = np.asarray(poly_m, float)
    px = top_cam.project(np.column_stack([poly_m, np.zeros(len(poly_m))]))
    m = np.zeros((top_cam.height, top_cam.width), np.uint8)
    cv2.fillPoly(m, [np.round((px - 0.5) * 16).astype(np.int32)], 1, shift=4)
    return m


def sharpened_with_maps(monkeypatch, top: np.ndarray, coarse: np.ndarray, d_roof: np.ndarray,
                        d_ground: np.ndarray, gsd: float, z: float) -> np.ndarray:
    """``footprints.sharpen_mask`` of a coarse region on a straight-down top view,
    with the views' disagreement maps given (``roof_disagreement`` replaced by
    d_roof and d_ground over the whole image): the marker logic and the
    watershed run on a real top view with the ambiguity placed exactly."""
    from vision import footprints
    monkeypatch.setattr(footprints, "roof_disagreement",
                        lambda top, top_cam, views, cams, z, x0, y0, w, h:
                        (d_roof[y0:y0 + h, x0:x0 + w], d_ground[y0:y0 + h, x0:x0 + w]))
    h, w = top.shape[:2]
    cam = OrthoCamera(-90.0, 90.0, gsd, (w * gsd / 2, h * gsd / 2, 0.0), w, h)
    out, _ = footprints.sharpen_mask(top, cam, [], [], coarse.astype(np.uint8), z)
    return out > 0

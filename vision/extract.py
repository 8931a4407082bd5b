"""The extraction pipeline: image set in, vtopa-scene/1 out.

Order: read and validate views.json; the scale (from views.json, else a
first estimate from the vehicles); plane-sweep elevation map; footprints;
heights; the views' agreement maps and the vehicles, fitted to the views;
UEs; scene.  Without a scale in views.json the fitted vehicles' lengths
give a better one and everything after the scale runs again with it.
Only the images and views.json are read; nothing about the truth.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .camera import OrthoCamera
from .detect import Detection, detect_vehicles
from .errors import VisionError
from .footprints import Footprint, extract_footprints, rectify_footprints, resnap_beside_vehicles
from .heights import HeightEstimate, estimate_height, vertical_lines
from .offground import crown_prisms, view_maps
from .scale import Scale, scale_from_fits, scale_from_vehicles
from .scene_io import scene_dict
from .stereo import elevation_map
from .verify import VehicleCheck
from .views import ImageSet, read_views

UE_HEIGHT_M = 1.5           # antenna height given to every detected UE
HEIGHT_METHODS = ("edges", "stereo")


@dataclass
class Extraction:
    """Everything the pipeline found, for the scene file and the figures."""

    scene: dict
    images: ImageSet
    top_cam: OrthoCamera
    obl_cams: list[OrthoCamera]
    scale: Scale
    footprints: list[Footprint]
    heights: list[HeightEstimate]
    detections: list[Detection]
    seconds: dict = field(default_factory=dict)
    view_lines: list = field(default_factory=list)   # per oblique view: heights.ViewLines


def _venue(images: ImageSet, top: OrthoCamera) -> dict:
    if images.venue is not None:
        return images.venue
    corners = top.to_plane(np.array([[0, 0], [top.width, top.height]], float), 0.0)[:, :2]
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    return {"x": [float(lo[0]), float(hi[0])], "y": [float(lo[1]), float(hi[1])],
            "z": [0.0, 100.0]}


def extract(folder: str | Path, backend: str = "classical", weights: str | None = None,
            confidence: float | None = None, height_method: str = "edges",
            ue_height_m: float = UE_HEIGHT_M, name: str | None = None) -> Extraction:
    """Run the whole extraction on an image set folder; see the module docstring."""
    if height_method not in HEIGHT_METHODS:
        raise VisionError(None, f"unknown height method {height_method!r}",
                          f"choose one of {', '.join(HEIGHT_METHODS)}")
    t0 = time.perf_counter()
    images = read_views(folder)
    read_s = time.perf_counter() - t0
    run = lambda sc: _extract_at(images, sc, backend, weights, confidence, height_method,
                                 ue_height_m, name, t0, read_s)
    if images.top.gsd_m:
        return run(Scale(images.top.gsd_m, "views.json"))
    # no scale given: from the vehicles' size, as the paper does; a first
    # estimate from car-shaped blobs, then, with the multi-view fits that
    # estimate allows, from the fitted lengths, and the extraction again
    rough = scale_from_vehicles(detect_vehicles(images.top.image, backend, None, None, weights,
                                                confidence))
    first = run(rough)
    fitted = scale_from_fits(first.detections, rough)
    if fitted is rough:
        return first
    t = time.perf_counter()
    ex = run(fitted)
    ex.seconds["scale"] = t - t0 - read_s          # the first estimate and the first pass
    ex.seconds["total"] = time.perf_counter() - t0
    ex.scene["extraction"]["seconds"] = round(ex.seconds["total"], 3)
    return ex


def _extract_at(images: ImageSet, scale: Scale, backend: str, weights: str | None,
                confidence: float | None, height_method: str, ue_height_m: float,
                name: str | None, t0: float, read_s: float) -> Extraction:
    """Everything after the scale is known (see ``extract``)."""
    times = {"read": read_s, "scale": 0.0}
    top_img = images.top.image
    h, w = top_img.shape[:2]
    t = time.perf_counter()
    gsd = scale.gsd_m
    look = images.top.look_at or (w / 2 * gsd, h / 2 * gsd, 0.0)
    top_cam = OrthoCamera(images.top.azimuth_deg, 90.0, gsd, look, w, h)
    obl_cams = [v.camera(gsd, (look[0], look[1], 0.0)) for v in images.obliques]
    obl_imgs = [v.image for v in images.obliques]
    venue = _venue(images, top_cam)
    z_max = float(venue["z"][1])
    times["scale"] = time.perf_counter() - t

    t = time.perf_counter()
    em = elevation_map(top_img, top_cam, obl_imgs, obl_cams, min(z_max, 80.0))
    times["elevation"] = time.perf_counter() - t

    t = time.perf_counter()
    lines = [vertical_lines(img, cam) for img, cam in zip(obl_imgs, obl_cams)]
    times["lines"] = time.perf_counter() - t

    t = time.perf_counter()
    fps = extract_footprints(top_img, top_cam, obl_imgs, obl_cams, em, lines)
    times["footprints"] = time.perf_counter() - t

    t = time.perf_counter()
    heights = [estimate_height(f.polygon_m, lines, f.stereo_height_m, z_max) for f in fps]
    times["heights"] = time.perf_counter() - t

    t = time.perf_counter()
    mask = np.zeros((h, w), np.uint8)
    for f in fps:
        cv2.fillPoly(mask, [np.round((f.polygon_px - 0.5) * 16).astype(np.int32)], 1, shift=4)
    prisms = [(f.polygon_m, f.stereo_height_m) for f in fps]
    verify = maps = None
    if backend == "classical":
        # buildings and tree crowns hide the ground behind them from the obliques
        elev = cv2.resize(em.height, (w, h), interpolation=cv2.INTER_NEAREST)
        maps = view_maps(top_img, top_cam, obl_imgs, obl_cams,
                         prisms + crown_prisms(top_img, top_cam, elev))
        verify = VehicleCheck(top_img, top_cam, obl_imgs, obl_cams, prisms, maps)
    dets = detect_vehicles(top_img, backend, gsd, mask, weights, confidence, verify=verify,
                           views=maps)
    cx = np.clip(np.array([d.centre for d in dets]).reshape(-1, 2).astype(int), 0, [w - 1, h - 1])
    dets = [d for d, c in zip(dets, cx) if mask[c[1], c[0]] == 0]   # not on a roof
    dets.sort(key=lambda d: (d.centre[1], d.centre[0]))
    times["vehicles"] = time.perf_counter() - t
    t = time.perf_counter()
    fps = resnap_beside_vehicles(top_img, top_cam, obl_imgs, obl_cams, fps,
                                 [d.corners for d in dets])
    times["edges_beside_vehicles"] = time.perf_counter() - t
    fps = rectify_footprints(top_cam, fps)

    buildings = []
    for i, (f, he) in enumerate(zip(fps, heights)):
        height = he.height_m if height_method == "edges" else f.stereo_height_m
        if not np.isfinite(height):
            height = f.stereo_height_m
        buildings.append({
            "id": f"B{i + 1}", "footprint": f.polygon_m, "height": float(height),
            "height_std_m": None if not np.isfinite(he.std_m) else round(he.std_m, 3),
            "height_method": he.method if height_method == "edges" else "stereo",
            "height_per_view_m": [None if v is None else round(v, 2) for v in he.per_view_m],
            "stereo_height_m": round(f.stereo_height_m, 2)})
    from .geometry import points_in_polygon
    ues = []
    kept = []
    for d in dets:
        xy = top_cam.to_plane(d.centre[None], 0.0)[0, :2]
        if any(points_in_polygon(xy[None], f.polygon_m)[0] for f in fps):
            continue                          # under a roof: not a UE on the ground
        kept.append(d)
    dets = kept
    for i, d in enumerate(dets):
        xy = top_cam.to_plane(d.centre[None], 0.0)[0, :2]
        ues.append({"id": f"UE{i + 1}", "position": [float(xy[0]), float(xy[1]), ue_height_m],
                    "confidence": round(d.confidence, 3), "views": d.views})
    times["total"] = time.perf_counter() - t0
    doc = scene_dict(name or f"extracted-{Path(images.folder).name}", venue, buildings, ues,
                     extraction={"tool": "python -m vision extract", "detector": backend,
                                 "height_method": height_method,
                                 "scale": {"gsd_m": round(gsd, 5), "source": scale.source,
                                           "method": scale.method,
                                           "vehicles_used": scale.vehicles_used},
                                 "seconds": round(times["total"], 3)})
    return Extraction(doc, images, top_cam, obl_cams, scale, fps, heights, dets, times, lines)

"""Pixel-to-metre scale of the top view.

From the ground sampling distance in views.json when it is given; otherwise
from the detected vehicles' size, as the paper does, in two steps:

1. ``scale_from_vehicles``: car-shaped blobs of the top view against a
   typical car (VEHICLE_LENGTH_M x VEHICLE_WIDTH_M), the mean of
   length_ref / mean length and width_ref / mean width.  Blobs take in
   shadows and neighbours, so this is a first estimate.
2. ``scale_from_fits``: with that estimate the pipeline fits every vehicle
   to the oblique views (``carfit``); the median of the fitted lengths
   (along the car's axis; outliers do not move a median; the width, less
   than half as long, would add more pixel error than it averages out)
   against the typical length gives the scale.

Cars of mixed models make a few per cent of scale error, so positions far
from the image origin are off by that fraction; give gsd_m whenever it is
known (docs/vision.md has the measured error).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .detect import VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, Detection
from .errors import VisionError


BLOB_MARGIN_PX = 1.0
#: a fitted box is about a pixel longer than its car: the images' blur
FIT_MARGIN_PX = 1.0
#: fitted vehicles needed to replace the first estimate
MIN_FITTED = 3


@dataclass
class Scale:
    gsd_m: float
    source: str             # "views.json" or "vehicles"
    vehicles_used: int = 0
    spread: float = 0.0     # relative std of the per-vehicle estimates
    method: str = ""        # for "vehicles": "blob sizes" or "fitted lengths"


def scale_from_vehicles(dets: list[Detection], length_m: float = VEHICLE_LENGTH_M,
                        width_m: float = VEHICLE_WIDTH_M) -> Scale:
    """Metres per pixel from vehicle sizes; outliers beyond 35 % of the median dropped."""
    if not dets:
        raise VisionError(None, "no gsd_m in views.json and no vehicle found to derive the scale",
                          "add \"gsd_m\" to the top view's camera in views.json", field="gsd_m")
    # a blob's rectangle is about a pixel wider than the vehicle: the optics'
    # and the detector's smoothing blur its outline
    lengths = np.array([d.length_px for d in dets]) - BLOB_MARGIN_PX
    widths = np.array([d.width_px for d in dets]) - BLOB_MARGIN_PX
    per = 0.5 * (length_m / lengths + width_m / widths)
    med = np.median(per)
    keep = np.abs(per - med) <= 0.35 * med
    s = 0.5 * (length_m / lengths[keep].mean() + width_m / widths[keep].mean())
    return Scale(float(s), "vehicles", int(keep.sum()), float(np.std(per[keep]) / s),
                 "blob sizes")


def scale_from_fits(dets: list[Detection], first: Scale,
                    length_m: float = VEHICLE_LENGTH_M) -> Scale:
    """Metres per pixel from the median length of the vehicles fitted to the oblique
    views (``Detection.views`` > 0); ``first`` itself when fewer than MIN_FITTED."""
    lengths = np.array([d.length_px for d in dets if d.views > 0]) - FIT_MARGIN_PX
    if len(lengths) < MIN_FITTED:
        return first
    s = length_m / float(np.median(lengths))
    return Scale(s, "vehicles", len(lengths), float(np.std(length_m / lengths) / s),
                 "fitted lengths")


"""Reader, validator and writer of ``views.json`` (format ``vtopa-views/1``).

An image set is a folder holding the images and a ``views.json`` that says,
per image, which file it is, whether it is the ``top`` (nadir) view or an
``oblique`` view, and its camera (see ``vision.camera`` for the projection)::

    {"format": "vtopa-views/1",
     "venue": {"x": [0, 100], "y": [0, 100], "z": [0, 100]},
     "views": [
       {"file": "top.png", "kind": "top",
        "camera": {"azimuth_deg": -90, "elevation_deg": 90,
                   "gsd_m": 0.2, "look_at": [50, 50, 0]}},
       {"file": "oblique_045.png", "kind": "oblique",
        "camera": {"azimuth_deg": 45, "elevation_deg": 45}}]}

Exactly one top view and at least one oblique view (four or more, 45-90 deg
apart, as in the paper, for robust heights).  Optional fields and their
defaults: ``venue`` (derived from the top view's extent), top
``azimuth_deg`` -90, top ``elevation_deg`` 90, ``gsd_m`` (top: estimated
from the vehicles' mean size; oblique: the top view's), ``look_at`` (top:
the point that puts the world origin at the image's top-left corner;
oblique: the top view's ``look_at`` at ground level).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .camera import OrthoCamera
from .errors import VisionError

FORMAT = "vtopa-views/1"
KINDS = ("top", "oblique")


@dataclass
class View:
    """One image of the set with its camera parameters as given."""

    file: Path
    kind: str
    azimuth_deg: float
    elevation_deg: float
    gsd_m: float | None
    look_at: tuple[float, float, float] | None
    image: np.ndarray            # (H, W, 3) uint8, RGB

    @property
    def size(self) -> tuple[int, int]:
        return self.image.shape[1], self.image.shape[0]

    def camera(self, gsd_m: float, look_at: tuple[float, float, float]) -> OrthoCamera:
        w, h = self.size
        return OrthoCamera(self.azimuth_deg, self.elevation_deg,
                           self.gsd_m or gsd_m, self.look_at or look_at, w, h)


@dataclass
class ImageSet:
    """A validated image set: the top view, the oblique views, the venue."""

    folder: Path
    top: View
    obliques: list[View]
    venue: dict | None
    meta: dict


def _num(value, where: str, path: Path, lo: float = -math.inf, hi: float = math.inf,
         open_lo: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise VisionError(path, f"must be a finite number, got {value!r}",
                          "write a number such as 45.0", field=where)
    if value < lo or value > hi or (open_lo and value == lo):
        rng = f"({lo}, {hi}]" if open_lo else f"[{lo}, {hi}]"
        raise VisionError(path, f"{value} is outside {rng}",
                          f"give a value in {rng}", field=where)
    return float(value)


def _read_image(file: Path, where: str, views_path: Path) -> np.ndarray:
    if not file.is_file():
        raise VisionError(views_path, f"image '{file}' does not exist",
                          "put the image beside views.json or correct the file name",
                          field=where)
    img = cv2.imread(str(file), cv2.IMREAD_COLOR)
    if img is None or img.size == 0:
        raise VisionError(file, "is not a readable image (OpenCV could not decode it)",
                          "re-export it as PNG or JPEG", field=where)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _venue(raw, path: Path) -> dict | None:
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise VisionError(path, "must be an object {x: [lo, hi], y: [...], z: [...]}",
                          field="venue")
    out = {}
    for axis in ("x", "y", "z"):
        rng = raw.get(axis)
        if (not isinstance(rng, list) or len(rng) != 2
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in rng)
                or not rng[0] < rng[1]):
            raise VisionError(path, f"must be [lo, hi] with lo < hi, got {rng!r}",
                              "e.g. [0, 100]", field=f"venue.{axis}")
        out[axis] = [float(rng[0]), float(rng[1])]
    return out


def read_views(folder: str | Path, load_images: bool = True) -> ImageSet:
    """Read and validate ``folder/views.json`` and its images.

    Raises VisionError naming the file, the field and the fix on any problem.
    """
    folder = Path(folder)
    path = folder / "views.json" if folder.is_dir() else folder
    folder = path.parent
    if not path.is_file():
        raise VisionError(path, "not found",
                          "give a folder holding views.json (python -m vision render makes one)")
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise VisionError(path, f"is not valid JSON ({exc})", "fix the JSON syntax") from exc
    if not isinstance(doc, dict):
        raise VisionError(path, "must hold a JSON object", field="(top level)")
    if doc.get("format") != FORMAT:
        raise VisionError(path, f"unknown format {doc.get('format')!r}",
                          f"set \"format\": \"{FORMAT}\"", field="format")
    views = doc.get("views")
    if not isinstance(views, list) or not views:
        raise VisionError(path, "must be a non-empty list of views", field="views")
    venue = _venue(doc.get("venue"), path)
    top, obliques = None, []
    for i, raw in enumerate(views):
        at = f"views[{i}]"
        if not isinstance(raw, dict):
            raise VisionError(path, "must be an object with file, kind and camera", field=at)
        file = raw.get("file")
        if not isinstance(file, str) or not file:
            raise VisionError(path, "missing or not a string", "name the image file",
                              field=f"{at}.file")
        kind = raw.get("kind")
        if kind not in KINDS:
            raise VisionError(path, f"must be one of {KINDS}, got {kind!r}",
                              field=f"{at}.kind")
        cam = raw.get("camera", {} if kind == "top" else None)
        if not isinstance(cam, dict):
            raise VisionError(path, "missing or not an object",
                              "give {\"azimuth_deg\": .., \"elevation_deg\": ..}",
                              field=f"{at}.camera")
        c = f"{at}.camera"
        if kind == "top":
            az = _num(cam.get("azimuth_deg", -90.0), f"{c}.azimuth_deg", path, -360, 360)
            el = _num(cam.get("elevation_deg", 90.0), f"{c}.elevation_deg", path)
            if el != 90:
                raise VisionError(path, f"is {el}, but the top view looks straight down",
                                  "set it to 90, or give this image \"kind\": \"oblique\"",
                                  field=f"{c}.elevation_deg")
        else:
            for key in ("azimuth_deg", "elevation_deg"):
                if key not in cam:
                    raise VisionError(path, "is required for an oblique view",
                                      "give the camera's angle in degrees", field=f"{c}.{key}")
            az = _num(cam["azimuth_deg"], f"{c}.azimuth_deg", path, -360, 360)
            el = _num(cam["elevation_deg"], f"{c}.elevation_deg", path, 5, 85)
        gsd = cam.get("gsd_m")
        if gsd is not None:
            gsd = _num(gsd, f"{c}.gsd_m", path, 0, 100, open_lo=True)
        look = cam.get("look_at")
        if look is not None:
            if (not isinstance(look, list) or len(look) != 3):
                raise VisionError(path, f"must be [x, y, z], got {look!r}", field=f"{c}.look_at")
            look = tuple(_num(v, f"{c}.look_at[{k}]", path) for k, v in enumerate(look))
        image = (_read_image(folder / file, f"{at}.file", path) if load_images
                 else np.zeros((1, 1, 3), np.uint8))
        view = View(folder / file, kind, az, el, gsd, look, image)
        if kind == "top":
            if top is not None:
                raise VisionError(path, "more than one view has kind 'top'",
                                  "keep exactly one nadir view", field=f"{at}.kind")
            top = view
        else:
            obliques.append(view)
    if top is None:
        raise VisionError(path, "no view has kind 'top'",
                          "add the nadir image with \"kind\": \"top\"", field="views")
    if not obliques:
        raise VisionError(path, "no oblique view: heights cannot be measured",
                          "add at least one (better four) oblique views", field="views")
    meta = {k: v for k, v in doc.items() if k not in ("format", "views", "venue")}
    return ImageSet(folder, top, obliques, venue, meta)


def write_views(folder: str | Path, views: list[dict], venue: dict | None = None,
                **extra) -> Path:
    """Write ``folder/views.json``; views are dicts {file, kind, camera}."""
    folder = Path(folder)
    doc = {"format": FORMAT}
    if venue is not None:
        doc["venue"] = venue
    doc.update(extra)
    doc["views"] = views
    path = folder / "views.json"
    path.write_text(json.dumps(doc, indent=2) + "\n")
    return path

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

#: Input limits (docs/limits.md): they keep the extraction's memory bounded.
#: Pixels of one image, of all images, sides of an image, and the views.
MAX_IMAGE_PIXELS = 25_000_000
MAX_TOTAL_PIXELS = 100_000_000
MIN_IMAGE_SIDE = 32
MAX_VIEWS = 16
#: Finest ground sampling distance (m/px), and the most pixels across the venue.
MIN_GSD_M = 0.01
MAX_VENUE_PIXELS = 20_000
#: Coordinates (venue, look_at) within +-MAX_COORD_M metres.
MAX_COORD_M = 1_000_000.0
#: Largest views.json read (bytes).
MAX_VIEWS_BYTES = 16 * 1024 * 1024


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


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _num(value, where: str, path: Path, lo: float = -math.inf, hi: float = math.inf,
         open_lo: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise VisionError(path, f"must be a finite number, got {_short(value)}",
                          "write a number such as 45.0", field=where)
    if value < lo or value > hi or (open_lo and value == lo):
        rng = f"({lo}, {hi}]" if open_lo else f"[{lo}, {hi}]"
        raise VisionError(path, f"{value} is outside {rng}",
                          f"give a value in {rng}", field=where)
    return float(value)


def _image_size(file: Path, where: str) -> tuple[int, int] | None:
    """(width, height) from the image's header, before decoding it: a 20000^2
    image would need gigabytes just to be refused.  None for a format Pillow
    does not know (OpenCV may; its size is checked once decoded)."""
    from PIL import Image

    bomb, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None  # only the header is read
    try:
        with Image.open(file) as im:
            return im.size
    except Exception:  # PIL raises many types for a file it cannot read
        return None
    finally:
        Image.MAX_IMAGE_PIXELS = bomb


def _check_image_size(file: Path, where: str, size: tuple[int, int] | None = None) -> None:
    """The image's size within the limits of docs/limits.md."""
    size = size or _image_size(file, where)
    if size is None:
        return
    w, h = size
    if w * h > MAX_IMAGE_PIXELS:
        raise VisionError(file, f"is {w} x {h} pixels, more than the {MAX_IMAGE_PIXELS:,} "
                          "an image may have (docs/limits.md)",
                          "downscale it and scale gsd_m accordingly", field=where)
    if min(w, h) < MIN_IMAGE_SIDE:
        raise VisionError(file, f"is {w} x {h} pixels; an image needs at least "
                          f"{MIN_IMAGE_SIDE} pixels per side", "give the real image", field=where)


def _read_image(file: Path, where: str, views_path: Path) -> np.ndarray:
    if not file.is_file():
        raise VisionError(views_path, f"image '{file}' does not exist",
                          "put the image beside views.json or correct the file name",
                          field=where)
    _check_image_size(file, where)
    img = cv2.imread(str(file), cv2.IMREAD_COLOR)
    if img is None or img.size == 0:
        raise VisionError(file, "is not a readable image (OpenCV could not decode it)",
                          "re-export it as PNG or JPEG", field=where)
    _check_image_size(file, where, (img.shape[1], img.shape[0]))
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
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool)
                           and abs(c) <= MAX_COORD_M for c in rng)
                or not rng[0] < rng[1]):
            raise VisionError(path, f"must be [lo, hi] with lo < hi, finite, within "
                              f"+-{MAX_COORD_M:g} m, got {_short(rng)}",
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
    if path.stat().st_size > MAX_VIEWS_BYTES:
        raise VisionError(path, f"is larger than {MAX_VIEWS_BYTES} bytes",
                          "a views.json lists a handful of views")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise VisionError(path, f"is not valid JSON ({_short(str(exc))})",
                          "fix the JSON syntax (UTF-8 text)") from None
    except RecursionError:
        raise VisionError(path, "is nested too deeply", "a views.json nests a few levels") from None
    if not isinstance(doc, dict):
        raise VisionError(path, "must hold a JSON object", field="(top level)")
    if doc.get("format") != FORMAT:
        raise VisionError(path, f"unknown format {doc.get('format')!r}",
                          f"set \"format\": \"{FORMAT}\"", field="format")
    views = doc.get("views")
    if not isinstance(views, list) or not views:
        raise VisionError(path, "must be a non-empty list of views", field="views")
    if len(views) > MAX_VIEWS:
        raise VisionError(path, f"has {len(views)} views; at most {MAX_VIEWS} (docs/limits.md)",
                          "keep the top view and a few obliques", field="views")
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
            gsd = _num(gsd, f"{c}.gsd_m", path, MIN_GSD_M, 100)
        look = cam.get("look_at")
        if look is not None:
            if (not isinstance(look, list) or len(look) != 3):
                raise VisionError(path, f"must be [x, y, z], got {_short(look)}", field=f"{c}.look_at")
            look = tuple(_num(v, f"{c}.look_at[{k}]", path, -MAX_COORD_M, MAX_COORD_M)
                         for k, v in enumerate(look))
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
    _check_totals(path, [top, *obliques], venue, load_images)
    meta = {k: v for k, v in doc.items() if k not in ("format", "views", "venue")}
    return ImageSet(folder, top, obliques, venue, meta)


def _check_totals(path: Path, views: list[View], venue: dict | None, loaded: bool) -> None:
    """All images together, and the venue at the finest gsd, within docs/limits.md."""
    if loaded:
        total = sum(v.image.shape[0] * v.image.shape[1] for v in views)
        if total > MAX_TOTAL_PIXELS:
            raise VisionError(path, f"the images have {total:,} pixels in all, more than "
                              f"{MAX_TOTAL_PIXELS:,} (docs/limits.md)",
                              "downscale them or use fewer views", field="views")
    gsds = [v.gsd_m for v in views if v.gsd_m is not None]
    if venue is not None and gsds:
        span = max(venue["x"][1] - venue["x"][0], venue["y"][1] - venue["y"][0])
        if span / min(gsds) > MAX_VENUE_PIXELS:
            raise VisionError(path, f"the venue spans {span:g} m, {span / min(gsds):,.0f} pixels "
                              f"at gsd_m {min(gsds):g}; at most {MAX_VENUE_PIXELS:,} "
                              "(docs/limits.md)", "give a coarser gsd_m or a smaller venue",
                              field="venue")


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

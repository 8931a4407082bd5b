"""The "V" of VTOPA: from aerial images to a vtopa-scene/1 scene.

Stages, one module each: ``views`` (the image-set format), ``camera`` (the
projection), ``render`` (synthetic image sets with ground truth),
``footprints``, ``heights``, ``detect`` and ``scale`` (extraction),
``offground`` (where the views agree about the ground), ``carfit`` and
``verify`` (multi-view vehicle fit and check), ``extract`` (the pipeline),
``score`` (accuracy against ground truth), ``annotate`` (figures).
See docs/vision.md.
"""
from __future__ import annotations

from .errors import BackendUnavailable, VisionError

__all__ = ["VisionError", "BackendUnavailable", "scene_from_images"]


def scene_from_images(folder, **options) -> dict:
    """Extract a vtopa-scene/1 dict from an image set folder (views.json + images)."""
    from .extract import extract
    return extract(folder, **options).scene

"""Helpers for vision tests that render a member of a scene family and extract it."""

from __future__ import annotations

from pathlib import Path

from vision.extract import extract
from vision.randomscene import family_case
from vision.render import RenderOptions, render_scene
from vision.score import Score, score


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

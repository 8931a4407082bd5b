"""The vision bench's --keep folder: an image set made from the same scene, options
and renderer sources is reused; anything else is rendered again."""
from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from bench_vision import STAMP, render_once  # noqa: E402
from vision.testscenes import small_scene  # noqa: E402


def test_a_kept_image_set_is_reused_only_when_it_is_the_same(tmp_path):
    d = tmp_path / "raster-small-1"
    kw = {"seed": 1}
    first = render_once("raster", small_scene(), d, kw)
    top = d / "top.png"
    made = top.stat().st_mtime_ns
    assert first > 0 and json.loads((d / STAMP).read_text())["render_s"] == first
    assert render_once("raster", small_scene(), d, kw) == first      # reused, not re-made
    assert top.stat().st_mtime_ns == made
    render_once("raster", small_scene(), d, {"seed": 2})            # other options: re-made
    assert top.stat().st_mtime_ns != made
    (d / STAMP).write_text("{torn")                                 # a torn stamp: re-made
    again = top.stat().st_mtime_ns
    render_once("raster", small_scene(), d, {"seed": 2})
    assert top.stat().st_mtime_ns != again

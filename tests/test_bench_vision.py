"""The vision bench: its --keep folder (an image set made from the same scene, options
and renderer sources is reused; anything else is rendered again) and its comparison
of LoS margins (--los-margins)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import pytest  # noqa: E402

from bench_vision import STAMP, main, render_once  # noqa: E402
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


def test_margins_compared_on_a_rendered_scene(tmp_path):
    out = tmp_path / "vision.md"
    rc = main(["--renderers", "raster", "--families", "canyon", "--scenes", "1", "--seed0", "3",
               "--no-scale", "--los-samples", "200", "--keep", str(tmp_path / "sets"),
               "--out", str(out), "--los-margins", "0,auto,0"])
    assert rc == 0
    doc = json.loads(out.with_suffix(".json").read_text())
    rows = doc["los_margins"]["raster"]
    assert [r["los_margin_m"] for r in rows] == ["0.0", "auto"]        # duplicates dropped
    run = doc["runs"][0]
    for r in rows:
        m = run["margins"][r["los_margin_m"]]
        assert r["scenes"] == 1 and r["regret_min"] == m["ratio"]
        assert r["served_same"] == int(m["served_extracted"] >= m["served_true"])
    # the auto row is the scene's own regret (the same placement)
    assert run["margins"]["auto"]["ratio"] == run["score"]["summary"]["regret_ratio"]
    assert "## Placement regret by LoS margin" in out.read_text()


def test_a_margin_list_that_is_no_margin_is_refused(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--los-margins", "1,wide"])
    assert e.value.code == 2 and "expected metres from 0 to 10 or 'auto'" in capsys.readouterr().err

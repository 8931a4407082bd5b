"""views.json (vtopa-views/1): a reader that names the file, the field and the fix."""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from vision.__main__ import main
from vision.errors import VisionError
from vision.views import read_views, write_views


def _image_set(tmp_path: Path, views=None, **top_level) -> Path:
    img = np.full((40, 50, 3), 90, np.uint8)
    for name in ("top.png", "o1.png", "o2.png"):
        cv2.imwrite(str(tmp_path / name), img)
    if views is None:
        views = [{"file": "top.png", "kind": "top", "camera": {"gsd_m": 0.2}},
                 {"file": "o1.png", "kind": "oblique",
                  "camera": {"azimuth_deg": 45, "elevation_deg": 45}},
                 {"file": "o2.png", "kind": "oblique",
                  "camera": {"azimuth_deg": 135, "elevation_deg": 50}}]
    write_views(tmp_path, views, **top_level)
    return tmp_path


def _error(tmp_path: Path) -> VisionError:
    with pytest.raises(VisionError) as info:
        read_views(tmp_path)
    return info.value


def test_valid_set_reads_with_defaults(tmp_path):
    s = read_views(_image_set(tmp_path))
    assert s.top.gsd_m == 0.2 and s.top.azimuth_deg == -90 and s.top.elevation_deg == 90
    assert [v.azimuth_deg for v in s.obliques] == [45, 135]
    assert s.top.image.shape == (40, 50, 3)
    assert s.obliques[0].gsd_m is None          # defaults to the top view's at extraction


def test_missing_views_json_says_how_to_make_one(tmp_path):
    e = _error(tmp_path)
    assert "views.json" in str(e) and "render" in e.fix


def test_invalid_json_names_file(tmp_path):
    (tmp_path / "views.json").write_text("{not json")
    e = _error(tmp_path)
    assert e.file.endswith("views.json") and "JSON" in e.problem


def test_unknown_format_is_rejected(tmp_path):
    _image_set(tmp_path)
    doc = json.loads((tmp_path / "views.json").read_text())
    doc["format"] = "vtopa-views/9"
    (tmp_path / "views.json").write_text(json.dumps(doc))
    e = _error(tmp_path)
    assert e.field == "format" and "vtopa-views/1" in e.fix


@pytest.mark.parametrize("mutate, field", [
    (lambda v: v[1].update(kind="side"), "views[1].kind"),
    (lambda v: v[1]["camera"].pop("elevation_deg"), "views[1].camera.elevation_deg"),
    (lambda v: v[1]["camera"].update(elevation_deg=95), "views[1].camera.elevation_deg"),
    (lambda v: v[1]["camera"].update(azimuth_deg="north"), "views[1].camera.azimuth_deg"),
    (lambda v: v[0]["camera"].update(gsd_m=-1), "views[0].camera.gsd_m"),
    (lambda v: v[2].pop("file"), "views[2].file"),
    (lambda v: v[2].update(kind="top", camera={}), "views[2].kind"),
    (lambda v: v[0]["camera"].update(elevation_deg=60), "views[0].camera.elevation_deg"),
    (lambda v: v[2]["camera"].update(look_at=[1, 2]), "views[2].camera.look_at"),
])
def test_malformed_fields_are_named(tmp_path, mutate, field):
    views = [{"file": "top.png", "kind": "top", "camera": {"gsd_m": 0.2}},
             {"file": "o1.png", "kind": "oblique", "camera": {"azimuth_deg": 45, "elevation_deg": 45}},
             {"file": "o2.png", "kind": "oblique", "camera": {"azimuth_deg": 135, "elevation_deg": 45}}]
    mutate(views)
    _image_set(tmp_path, views)
    e = _error(tmp_path)
    assert e.field == field, str(e)
    assert str(tmp_path / "views.json") in str(e)


def test_no_top_view_and_no_oblique(tmp_path):
    _image_set(tmp_path, [{"file": "o1.png", "kind": "oblique",
                           "camera": {"azimuth_deg": 45, "elevation_deg": 45}}])
    assert "top" in _error(tmp_path).problem
    _image_set(tmp_path, [{"file": "top.png", "kind": "top"}])
    assert "oblique" in _error(tmp_path).problem


def test_missing_image_names_file_field_and_fix(tmp_path):
    _image_set(tmp_path)
    (tmp_path / "o2.png").unlink()
    e = _error(tmp_path)
    assert e.field == "views[2].file" and "o2.png" in e.problem and e.fix


def test_unreadable_image_names_the_image(tmp_path):
    _image_set(tmp_path)
    (tmp_path / "o1.png").write_bytes(b"\x89PNG but not really an image")
    e = _error(tmp_path)
    assert e.file.endswith("o1.png") and e.field == "views[1].file" and "PNG" in e.fix


def test_cli_reports_errors_without_traceback(tmp_path, capsys):
    _image_set(tmp_path)
    (tmp_path / "top.png").unlink()
    rc = main(["extract", str(tmp_path), "-o", str(tmp_path / "scene.json")])
    err = capsys.readouterr().err
    assert rc == 2 and "top.png" in err and "views[0].file" in err and "Traceback" not in err

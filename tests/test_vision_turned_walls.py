"""A building turned about 45 degrees from the axes keeps its wall witness.

In every 45-deg oblique view one wall at each of its corners is seen nearly
end-on (raster dark roofs 800: walls at 57 and 147 deg, 12 deg from two
camera azimuths); the height stage skips such corners, and with them the
wall witness had none left, so this low (6.8 m) dark, uniform roof, whose
colour and texture parallax are not decisive, was missed, and a car was
reported on it.  Rendered and extracted; every building must be found and
every UE be a true one.
"""
from __future__ import annotations

import numpy as np

from vision.extract import extract
from vision.randomscene import family_case
from vision.render import RenderOptions, render_scene
from vision.score import UE_TOL_M, score


def test_a_turned_low_dark_roof_is_found(tmp_path):
    scene, opts = family_case("dark_roofs", 800)
    turned = [b for b in scene["buildings"] if b["top_corners"][0][2] < 8.0]
    assert turned, "the scene lost its low building: pick another seed"
    c = np.array(turned[0]["bottom_corners"])[:, :2]
    edge = np.degrees(np.arctan2(*(c[1] - c[0])[::-1])) % 90
    assert 26 < edge < 64                  # the case this test is about: turned from the axes
    render_scene(scene, tmp_path / "set", RenderOptions(**opts))
    s = score(extract(tmp_path / "set").scene, scene)
    assert s.missed_buildings == [] and s.phantom_buildings == []
    assert s.ue_precision == 1.0 and s.ue_recall == 1.0, (s.ue_matched, s.ue_truth, s.ue_extracted)
    assert s.ue_error_max_m <= UE_TOL_M

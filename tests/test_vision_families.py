"""The scene families of the benchmark (issue 15): valid, seeded, and what
they claim to be; the street-canyon family extracts with no phantom building."""
from __future__ import annotations

import numpy as np
import pytest

from scenes import load_scene
from vision.geometry import polygon_distance
from vision.randomscene import FAMILIES, family_case
from vision.render import RenderOptions
from visionkit import extracted_family


@pytest.mark.parametrize("family", FAMILIES)
def test_family_scenes_are_valid_and_seeded(family):
    scene, opts = family_case(family, 11)
    load_scene(scene)                                   # the project's validator accepts it
    RenderOptions(**opts)                               # and the renderers take the options
    assert family_case(family, 11) == (scene, opts)
    assert family_case(family, 12)[0] != scene
    assert scene["ues"]


def test_canyon_streets_are_narrow_and_blocks_tall():
    for seed in range(5):
        scene, _ = family_case("canyon", seed)
        fps = [np.array(b["bottom_corners"])[:, :2] for b in scene["buildings"]]
        assert 2 <= len(fps) <= 3
        gaps = sorted(polygon_distance(a, b) for i, a in enumerate(fps) for b in fps[i + 1:])
        assert 6.0 - 1e-6 <= gaps[0] <= 15.0 + 1e-6
        assert all(b["top_corners"][0][2] >= 18 for b in scene["buildings"])
        assert all(np.ptp(f, axis=0).max() >= 50 for f in fps)        # long blocks


def test_low_sun_and_shadow_cars_options():
    _, low = family_case("low_sun", 3)
    assert 15 <= low["sun_elevation_deg"] <= 25
    scene, opts = family_case("shadow_cars", 3)
    a = np.radians(opts["sun_azimuth_deg"])
    away = -np.array([np.cos(a), np.sin(a)])
    # the cars against a wall stand on its side away from the sun, in its shadow
    fps = [np.array(b["bottom_corners"])[:, :2] for b in scene["buildings"]]
    from vision.geometry import point_polygon_distance
    near = [u for u in scene["ues"]
            if min(point_polygon_distance(np.array([u["position"][:2]]), f)[0] for f in fps) < 2.2]
    assert near
    for u in near:
        f = min(fps, key=lambda f: point_polygon_distance(np.array([u["position"][:2]]), f)[0])
        assert (np.array(u["position"][:2]) - f.mean(axis=0)) @ away > 0


def test_canyon_has_no_phantom_building(tmp_path):
    scene, _, s = extracted_family(tmp_path / "views", "canyon", 2)
    assert s.phantom_buildings == []
    assert s.missed_buildings == []

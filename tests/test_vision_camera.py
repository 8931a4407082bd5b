"""The parallel camera shared by the renderer and the extractor."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vision.camera import OrthoCamera, view_to_view
from vision.geometry import iou, points_in_polygon
from vision.shadows import prism_shadow, shadow_step

angles = st.floats(-180, 180, allow_nan=False)
elev = st.floats(10, 90, allow_nan=False)
coord = st.floats(-200, 200, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(angles, elev, coord, coord, st.floats(0, 80))
def test_project_unproject_roundtrip(az, el, x, y, z):
    cam = OrthoCamera(az, el, 0.25, (10.0, 20.0, 0.0), 640, 480)
    p = np.array([[x, y, z]])
    back = cam.unproject(cam.project(p), cam.depth(p))
    assert np.allclose(back, p, atol=1e-6)
    assert np.allclose(cam.to_plane(cam.project(p), z), p, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(angles, st.floats(10, 85), st.floats(1, 60))
def test_vertical_edge_is_a_column_of_known_length(az, el, h):
    cam = OrthoCamera(az, el, 0.2, (0.0, 0.0, 0.0), 800, 800)
    foot, top = cam.project(np.array([[3.0, -4.0, 0.0], [3.0, -4.0, h]]))
    assert abs(foot[0] - top[0]) < 1e-9
    assert np.isclose(foot[1] - top[1], h * np.cos(np.radians(el)) / 0.2)


def test_default_top_view_puts_origin_top_left_and_y_down():
    cam = OrthoCamera(-90, 90, 0.5, (50.0, 25.0, 0.0), 200, 100)
    assert np.allclose(cam.project(np.array([[0.0, 0.0, 0.0]])), [[0.0, 0.0]])
    assert np.allclose(cam.project(np.array([[10.0, 20.0, 7.0]])), [[20.0, 40.0]])


@settings(max_examples=30, deadline=None)
@given(angles, elev, st.floats(0, 40))
def test_view_to_view_matches_projection(az, el, z):
    top = OrthoCamera(-90, 90, 0.2, (50.0, 50.0, 0.0), 500, 500)
    obl = OrthoCamera(az, el, 0.2, (50.0, 50.0, 0.0), 700, 700)
    uv = np.array([[10.0, 20.0], [300.0, 400.0]])
    a = view_to_view(top, obl, z)
    expect = obl.project(top.to_plane(uv, z))
    assert np.allclose(uv @ a[:, :2].T + a[:, 2], expect, atol=1e-6)


def test_iou_and_point_in_nonconvex_polygon():
    u = np.array([(0, 0), (30, 0), (30, 20), (20, 20), (20, 10), (10, 10), (10, 20), (0, 20)], float)
    assert np.isclose(iou(u, u), 1.0)
    assert iou(u, u + [100, 0]) == 0.0
    sq = np.array([(0, 0), (10, 0), (10, 10), (0, 10)], float)
    assert abs(iou(sq, sq + [5, 0]) - 50 / 150) < 0.01
    inside = points_in_polygon(np.array([[15.0, 15.0], [5.0, 15.0], [15.0, 5.0]]), u)
    assert inside.tolist() == [False, True, True]


def test_shadow_of_a_prism_falls_away_from_the_sun():
    step = shadow_step(0.0, 45.0)                  # sun towards +x, 45 deg up
    assert np.allclose(step, [-1.0, 0.0])
    sq = np.array([(0, 0), (10, 0), (10, 10), (0, 10)], float)
    polys = prism_shadow(sq, 0.0, 20.0, 0.0, step)
    far = polys[1]
    assert np.allclose(far, sq + [-20.0, 0.0])     # roof's shadow 20 m away, opposite the sun

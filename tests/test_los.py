"""Line of sight: named cases, and properties against an independent scalar reference.

The reference below is written from the rule in optimizer/los.py's docstring,
face by face (a wall is a rectangle, a roof the footprint polygon), without
triangles, so it checks the triangulation, the internal-diagonal handling and
the vectorisation together.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from optimizer.geometry import prism_triangles, scene_triangles, triangulate_polygon
from optimizer.los import (EDGE_TOL, END_TOL, PARALLEL_TOL, blocked_from_origin,
                           line_of_sight, segments_blocked)
from scenes import load_scene, SCENES_DIR
from scenes.polygon import distance_to_boundary, points_in_polygon, signed_area

BOX = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
#: A U-shaped building: a notch x 3-7, y 0-6 open to the south.
U = np.array([[0, 0], [3, 0], [3, 6], [7, 6], [7, 0], [10, 0], [10, 10], [0, 10]], float)


def tris(*prisms):
    return np.concatenate([prism_triangles(fp, h) for fp, h in prisms])


def los1(a, b, triangles) -> bool:
    return bool(line_of_sight(np.array([a], float), np.array([b], float), triangles)[0, 0])


# ---------------------------------------------------------------- named cases
def test_through_a_wall_is_blocked():
    t = tris((BOX, 10.0))
    assert not los1([15, 5, 5], [-5, 5, 1.5], t)


def test_over_a_roof_is_clear_and_just_below_is_blocked():
    t = tris((BOX, 10.0))
    assert los1([15, 5, 60], [-5, 5, 1.5], t)       # at x = 0 the segment is at 16.1 m
    assert not los1([15, 5, 30], [-5, 5, 1.5], t)   # at x = 0 it is at 8.6 m


def test_through_a_concave_notch():
    t = tris((U, 12.0))
    ue = [5, 3, 1.5]                                  # inside the notch
    assert los1([5, -20, 20], ue, t)                  # out through the open side
    assert los1([5, 3, 40], ue, t)                    # straight up
    assert not los1([5, 30, 20], ue, t)               # through the back of the U
    assert not los1([-20, 3, 5], ue, t)               # through the left arm
    # Low across the notch's mouth from arm tip to arm tip: air only.
    assert los1([3.5, -1, 1.5], [6.5, -1, 1.5], t)
    # A convex-hull test would block this one: it only crosses the notch's air.
    assert los1([4, -2, 2], [6, 5, 2], t)


def test_grazing_a_roof_edge_is_los():
    t = tris((BOX, 10.0))
    # Slope exactly 1: the segment touches the roof edge x = 0, z = 10, then rises.
    assert los1([20, 5, 30], [-8.5, 5, 1.5], t)
    assert not los1([20, 5, 29.9], [-8.5, 5, 1.5], t)


def test_touching_a_corner_or_running_along_a_wall_is_los():
    t = tris((BOX, 10.0))
    assert los1([-5, 5, 3], [5, -5, 3], t)            # touches the vertical edge at (0, 0)
    assert los1([-5, 0, 3], [15, 0, 3], t)            # runs along the wall y = 0
    assert los1([-5, 5, 10], [15, 5, 10], t)          # runs over the roof, in its plane
    assert los1([0, 5, 3], [-5, 5, 1.5], t)           # ends on the wall


def test_uav_exactly_above_a_ue():
    t = tris((BOX, 10.0))
    assert los1([12, 5, 50], [12, 5, 1.5], t)
    assert los1([10.5, 5, 50], [10.5, 5, 1.5], t)     # 0.5 m from the wall


def test_crossing_on_the_triangulation_diagonals_is_blocked():
    t = tris((BOX, 10.0))
    # (5, 0, 5) and (5, 10, 5) lie on the diagonals of the walls' quads.
    assert not los1([5, 15, 5], [5, -5, 5], t)
    # (5, 5, 10) lies on the roof's diagonal whichever way it was cut.
    assert bool(segments_blocked(np.array([[5, 5, 20.0]]), np.array([[5, 5, 5.0]]), t)[0])


def test_entering_and_leaving_through_corners_is_blocked():
    t = tris((BOX, 10.0))
    # Exactly along the footprint's diagonal: in at corner (0, 0), out at corner (10, 10).
    assert not los1([-5, -5, 3], [15, 15, 3], t)
    # The other diagonal, through corners (0, 10) and (10, 0).
    assert not los1([-5, 15, 1], [15, -5, 1], t)
    # The same lines outside the box touch one corner only, or none: LoS.
    assert los1([-5, -5, 3], [0, 0, 3], t)
    assert los1([-5, 5, 3], [5, -5, 3], t)


def test_porto_has_los_and_nlos_links():
    s = load_scene(SCENES_DIR / "porto.json")
    t = scene_triangles(s)
    ue = s.ue_positions()
    high = line_of_sight(np.array([[50.0, 50.0, 100.0]]), ue, t)[0]
    low = line_of_sight(np.array([[50.0, 50.0, 25.0]]), ue, t)[0]
    assert low.sum() < high.sum()
    assert not low.all()


def test_ear_clipping_non_convex():
    tri = triangulate_polygon(U)
    assert tri.shape == (len(U) - 2, 3)
    area = sum(abs(signed_area(U[t])) for t in tri)
    assert area == pytest.approx(abs(signed_area(U)))
    assert all(signed_area(U[t]) > 0 for t in tri)    # counter-clockwise
    # The roof covers the footprint and nothing else: sample the notch.
    cents = np.array([U[t].mean(axis=0) for t in tri])
    assert points_in_polygon(cents, U).all()


# -------------------------------------------------------- scalar reference
def ref_blocked(a, b, prisms) -> bool:
    """Face by face: a wall rectangle or the roof polygon, crossed >= EDGE_TOL inside."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    d = b - a
    dl = math.sqrt(float(d @ d))
    for fp, h in prisms:
        k = len(fp)
        hits = []                 # where the segment meets a wall's line on or beside the wall
        for i in range(k):
            p, q = fp[i], fp[(i + 1) % k]
            e = q - p
            el = math.hypot(*e)
            n = np.array([e[1], -e[0], 0.0])
            den = float(n @ d)
            if abs(den) <= PARALLEL_TOL * dl * el:
                continue
            t = float(n[:2] @ (p - a[:2])) / den
            if not END_TOL < t < 1 - END_TOL:
                continue
            x = a + t * d
            s = float((x[:2] - p) @ e) / el
            if EDGE_TOL <= s <= el - EDGE_TOL and EDGE_TOL <= x[2] <= h - EDGE_TOL:
                return True
            if -EDGE_TOL <= s <= el + EDGE_TOL:
                hits.append(t)
        # in through one corner and out through another: no wall crossed inside
        # its face, yet the segment runs through the building between them
        hits.sort()
        for t0, t1 in zip(hits, hits[1:]):
            x = a + 0.5 * (t0 + t1) * d
            if (EDGE_TOL <= x[2] <= h - EDGE_TOL and points_in_polygon(x[None, :2], fp)[0]
                    and distance_to_boundary(x[None, :2], fp)[0] >= EDGE_TOL):
                return True
        if abs(d[2]) > PARALLEL_TOL * dl:
            t = (h - a[2]) / d[2]
            if END_TOL < t < 1 - END_TOL:
                x = a + t * d
                if (points_in_polygon(x[None, :2], fp)[0]
                        and distance_to_boundary(x[None, :2], fp)[0] >= EDGE_TOL):
                    return True
    return False


@st.composite
def star_polygon(draw, cx=None, cy=None):
    """A random simple, usually non-convex, polygon (star-shaped about its centre)."""
    k = draw(st.integers(5, 10))
    cx = draw(st.floats(20, 80)) if cx is None else cx
    cy = draw(st.floats(20, 80)) if cy is None else cy
    r = draw(st.floats(6, 15))
    angles = np.sort(np.array(draw(st.lists(st.floats(0, 2 * math.pi - 1e-3), min_size=k,
                                            max_size=k, unique=True))))
    gaps = np.diff(np.concatenate([angles, [angles[0] + 2 * math.pi]]))
    # A gap of pi or more leaves the centre outside: the closing edge may cross others.
    if gaps.min() < 0.15 or gaps.max() >= 0.9 * math.pi:
        angles = np.linspace(0, 2 * math.pi, k, endpoint=False) + angles[0]
    radii = np.array(draw(st.lists(st.floats(0.35, 1.0), min_size=k, max_size=k))) * r
    return np.column_stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)])


@st.composite
def world(draw):
    """1-3 random non-convex prisms spread over a 100 m square."""
    n = draw(st.integers(1, 3))
    centres = [(25, 25), (72, 30), (45, 75)][:n]
    return [(draw(star_polygon(cx=c[0], cy=c[1])), draw(st.floats(3, 30))) for c in centres]


point = st.tuples(st.floats(-5, 105), st.floats(-5, 105), st.floats(0.5, 60))


def ends(segs) -> tuple[np.ndarray, np.ndarray]:
    """Segments [(a, b), ...] as start and end arrays, (n, 3) each."""
    return np.array([s[0] for s in segs], float), np.array([s[1] for s in segs], float)


#: found by a CI run: a ray along a star's diagonal, in through one corner
#: and out through the opposite one (the reference used to call it clear)
_CORNER_TO_CORNER = (
    [(np.array([[31.0, 25.0], [25 + 1.5 * 2 ** 0.5, 25 + 1.5 * 2 ** 0.5], [25.0, 31.0],
                [25 - 3 * 2 ** 0.5, 25 + 3 * 2 ** 0.5], [19.0, 25.0],
                [25 - 3 * 2 ** 0.5, 25 - 3 * 2 ** 0.5], [25.0, 19.0],
                [25 + 3 * 2 ** 0.5, 25 - 3 * 2 ** 0.5]]), 3.0)],
    [((0.0, 0.0, 1.0), (28.0, 28.0, 1.0))])


@settings(max_examples=60, deadline=None)
@given(world(), st.lists(st.tuples(point, point), min_size=1, max_size=40))
@example(*_CORNER_TO_CORNER)
def test_vectorised_equals_scalar_reference(prisms, segs):
    t = tris(*prisms)
    a, b = ends(segs)
    expect = np.array([ref_blocked(x, y, prisms) for x, y in zip(a, b)])
    assert np.array_equal(segments_blocked(a, b, t), expect)
    # The shared-origin path (used by line_of_sight) agrees too.
    got = np.array([blocked_from_origin(x, y[None], t)[0] for x, y in zip(a, b)])
    assert np.array_equal(got, expect)


@settings(max_examples=40, deadline=None)
@given(world(), st.lists(point, min_size=1, max_size=12), st.lists(point, min_size=1, max_size=6))
def test_los_is_symmetric(prisms, uavs, ues):
    t = tris(*prisms)
    u = np.array(uavs, float)
    e = np.array(ues, float)
    assert np.array_equal(line_of_sight(u, e, t), line_of_sight(e, u, t).T)
    a = np.repeat(u, len(e), axis=0)
    b = np.tile(e, (len(u), 1))
    assert np.array_equal(segments_blocked(a, b, t), segments_blocked(b, a, t))


@settings(max_examples=40, deadline=None)
@given(world(), st.lists(st.tuples(point, point), min_size=1, max_size=20), st.floats(0.01, 30))
def test_segment_above_the_tallest_roof_is_los(prisms, segs, lift):
    t = tris(*prisms)
    top = max(h for _, h in prisms)
    a, b = ends(segs)
    a[:, 2] = top + lift + (a[:, 2] % 5)
    b[:, 2] = top + lift + (b[:, 2] % 7)
    assert not segments_blocked(a, b, t).any()


@settings(max_examples=40, deadline=None)
@given(world(), st.lists(st.tuples(point, point), min_size=1, max_size=20))
def test_a_point_well_inside_a_prism_means_blocked(prisms, segs):
    t = tris(*prisms)
    a, b = ends(segs)
    got = segments_blocked(a, b, t)
    s = np.linspace(0.0, 1.0, 201)
    for i in range(len(a)):
        pts = a[i] + s[:, None] * (b[i] - a[i])
        deep = np.zeros(len(pts), bool)
        for fp, h in prisms:
            deep |= (points_in_polygon(pts[:, :2], fp)
                     & (distance_to_boundary(pts[:, :2], fp) > 1e-3)
                     & (pts[:, 2] > 1e-3) & (pts[:, 2] < h - 1e-3))
        if deep.any():
            assert got[i], (a[i], b[i])


@settings(max_examples=60, deadline=None)
@given(star_polygon())
def test_ear_clipping_covers_random_polygons(poly):
    tri = triangulate_polygon(poly)
    # k - 2 triangles, fewer when collinear vertices are dropped (no zero-area triangles)
    assert len(tri) <= len(poly) - 2
    assert sum(abs(signed_area(poly[t])) for t in tri) == pytest.approx(abs(signed_area(poly)),
                                                                        rel=1e-9)

"""Buildings as triangles: walls and roofs of the prisms, for the LoS test.

Each building is a vertical prism.  Its walls are split into two triangles
per footprint edge; its roof is the footprint triangulated by ear clipping,
which is correct for non-convex (simple) footprints.  No floor: both ends of
every UAV-UE segment are above the ground, so a segment never reaches z = 0.
"""

from __future__ import annotations

import numpy as np

from scenes import Scene
from scenes.polygon import signed_area

#: Cross products below this (m^2) make a vertex collinear with its neighbours.
COLLINEAR_TOL = 1e-12


def _cross2(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _in_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
    """p inside or on the counter-clockwise triangle abc."""
    return (_cross2(a, b, p) >= -COLLINEAR_TOL and _cross2(b, c, p) >= -COLLINEAR_TOL
            and _cross2(c, a, p) >= -COLLINEAR_TOL)


def triangulate_polygon(poly: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon.

    poly : (k, 2) float, either winding.  Returns (k - 2, 3) int vertex
    indices, each triangle counter-clockwise; zero-area ears (collinear
    vertices) are clipped without emitting a triangle, so fewer rows may come
    back.  O(k^3), fine for building footprints.
    """
    k = len(poly)
    idx = list(range(k))
    if signed_area(poly) < 0:
        idx.reverse()
    tris: list[tuple[int, int, int]] = []
    guard = 0
    while len(idx) > 3 and guard < 10 * k * k:
        guard += 1
        n = len(idx)
        clipped = False
        for j in range(n):
            i0, i1, i2 = idx[(j - 1) % n], idx[j], idx[(j + 1) % n]
            a, b, c = poly[i0], poly[i1], poly[i2]
            turn = _cross2(a, b, c)
            if turn < -COLLINEAR_TOL:
                continue  # reflex vertex
            if abs(turn) <= COLLINEAR_TOL:
                del idx[j]  # collinear: drop the vertex, no triangle
                clipped = True
                break
            if any(_in_triangle(poly[q], a, b, c) for q in idx if q not in (i0, i1, i2)
                   and not (np.array_equal(poly[q], a) or np.array_equal(poly[q], b)
                            or np.array_equal(poly[q], c))):
                continue
            tris.append((i0, i1, i2))
            del idx[j]
            clipped = True
            break
        if not clipped:
            raise ValueError("ear clipping found no ear; is the polygon simple?")
    if len(idx) == 3 and abs(_cross2(*(poly[q] for q in idx))) > COLLINEAR_TOL:
        tris.append(tuple(idx))
    return np.array(tris, dtype=int).reshape(-1, 3)


def prism_triangles(footprint: np.ndarray, height: float) -> np.ndarray:
    """(2k + k - 2, 3, 3) float: the walls, then the roof, of one prism."""
    fp = np.asarray(footprint, float)
    k = len(fp)
    nxt = np.roll(np.arange(k), -1)
    p0 = np.column_stack([fp, np.zeros(k)])
    p1 = np.column_stack([fp[nxt], np.zeros(k)])
    q0 = np.column_stack([fp, np.full(k, height)])
    q1 = np.column_stack([fp[nxt], np.full(k, height)])
    # The diagonal of each wall quad is p0-q1, the edge v1-v2 of both triangles.
    walls = np.concatenate([np.stack([p1, p0, q1], axis=1), np.stack([q0, q1, p0], axis=1)])
    tri = triangulate_polygon(fp)
    roof = np.concatenate([fp[tri], np.full(tri.shape + (1,), height)], axis=2)
    return np.concatenate([walls, roof])


def scene_triangles(scene: Scene) -> np.ndarray:
    """(t, 3, 3) float: the triangles of every building's walls and roof."""
    parts = [prism_triangles(b.footprint, b.height) for b in scene.buildings]
    return np.concatenate(parts) if parts else np.zeros((0, 3, 3))


def inside_buildings(points: np.ndarray, scene: Scene) -> np.ndarray:
    """(m,) bool: point (m, 3) strictly inside, or on the surface of, a building."""
    from scenes.polygon import points_in_polygon, points_on_boundary
    pts = np.asarray(points, float)
    out = np.zeros(len(pts), bool)
    for b in scene.buildings:
        low = pts[:, 2] <= b.height
        if not low.any():
            continue
        sub = pts[low, :2]
        out[np.flatnonzero(low)] |= (points_in_polygon(sub, b.footprint)
                                     | points_on_boundary(sub, b.footprint))
    return out

"""Polygon helpers shared by the renderer, the extractor and the scorer.

Polygons are (k, 2) float arrays, vertices in order, first not repeated.
"""
from __future__ import annotations

import cv2
import numpy as np

#: raster resolution (m) of IoU computations; 2 cm keeps IoU error < 0.5 %.
IOU_RES_M = 0.02


def area(poly: np.ndarray) -> float:
    """Signed shoelace area; > 0 for counter-clockwise in (x, y)."""
    x, y = np.asarray(poly, float).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def line_intersection(p1, d1, p2, d2) -> np.ndarray | None:
    """Where the lines p1 + t d1 and p2 + s d2 meet; None if (nearly) parallel."""
    a = np.array([d1, -d2]).T
    if abs(np.linalg.det(a)) < 1e-9:
        return None
    t = np.linalg.solve(a, p2 - p1)
    return p1 + t[0] * d1


def ccw(poly: np.ndarray) -> np.ndarray:
    """The polygon with counter-clockwise winding (in x-right, y-up terms)."""
    poly = np.asarray(poly, float)
    return poly if area(poly) > 0 else poly[::-1].copy()


def outward_normals(poly: np.ndarray) -> np.ndarray:
    """(k, 2) unit outward normals of edges i -> i+1 of a ccw polygon."""
    d = np.roll(poly, -1, axis=0) - poly
    n = np.column_stack([d[:, 1], -d[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def points_in_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(n,) bool: even-odd rule, vectorised over points and edges."""
    pts = np.asarray(pts, float)
    a = np.asarray(poly, float)
    b = np.roll(a, -1, axis=0)
    px, py = pts[:, 0:1], pts[:, 1:2]
    cond = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (np.sum(cond & (px < xint), axis=1) % 2) == 1


def point_polygon_distance(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(n,) distance from points to the polygon's boundary."""
    pts = np.asarray(pts, float)[:, None, :]
    a = np.asarray(poly, float)[None]
    d = np.roll(a, -1, axis=1) - a
    t = np.clip(np.sum((pts - a) * d, -1) / np.maximum(np.sum(d * d, -1), 1e-12), 0, 1)
    proj = a + t[..., None] * d
    return np.min(np.linalg.norm(pts - proj, axis=-1), axis=1)


def nearest_outline_distance(pts: np.ndarray, polys) -> np.ndarray:
    """(n,) distance from points to the nearest boundary of any of polys (inf if none)."""
    pts = np.asarray(pts, float)
    if not len(polys):
        return np.full(len(pts), np.inf)
    return np.min([point_polygon_distance(pts, p) for p in polys], axis=0)


def segments_intersect(p1, p2, q1, q2, eps: float = 1e-9) -> bool:
    """Segments p1p2 and q1q2 cross or touch (collinear overlap included)."""
    def orient(a, b, c):
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return 0 if abs(v) <= eps else (1 if v > 0 else -1)

    def on_segment(a, b, c):
        return (min(a[0], b[0]) - eps <= c[0] <= max(a[0], b[0]) + eps
                and min(a[1], b[1]) - eps <= c[1] <= max(a[1], b[1]) + eps)
    o1, o2 = orient(p1, p2, q1), orient(p1, p2, q2)
    o3, o4 = orient(q1, q2, p1), orient(q1, q2, p2)
    if o1 != o2 and o3 != o4:
        return True
    return ((o1 == 0 and on_segment(p1, p2, q1)) or (o2 == 0 and on_segment(p1, p2, q2))
            or (o3 == 0 and on_segment(q1, q2, p1)) or (o4 == 0 and on_segment(q1, q2, p2)))


def is_simple(poly: np.ndarray, min_edge: float = 1e-6) -> bool:
    """True when no two non-adjacent edges cross or touch and no edge is degenerate."""
    poly = np.asarray(poly, float)
    k = len(poly)
    if k < 3:
        return False
    if np.min(np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)) <= min_edge:
        return False
    for i in range(k):
        for j in range(i + 1, k):
            if (j + 1) % k == i or (i + 1) % k == j:
                continue
            if segments_intersect(poly[i], poly[(i + 1) % k], poly[j], poly[(j + 1) % k]):
                return False
    # adjacent edges folding back onto each other
    for i in range(k):
        a, b, c = poly[i - 1], poly[i], poly[(i + 1) % k]
        u, v = b - a, c - b
        cross = u[0] * v[1] - u[1] * v[0]
        if abs(cross) <= 1e-9 * np.linalg.norm(u) * np.linalg.norm(v) and np.dot(u, v) < 0:
            return False
    return True


def rasterize(polys: list[np.ndarray], origin: np.ndarray, res: float,
              shape: tuple[int, int]) -> np.ndarray:
    """uint8 mask (rows = y, cols = x) of the union of polygons.

    Pixel (row i, col j) covers origin + res * [j, j+1) x [i, i+1).
    """
    mask = np.zeros(shape, np.uint8)
    pts = [np.round(((np.asarray(p, float) - origin) / res - 0.5) * 16).astype(np.int32)
           for p in polys]
    for p in pts:                       # one call per polygon: fillPoly is even-odd
        cv2.fillPoly(mask, [p], 1, lineType=cv2.LINE_8, shift=4)
    return mask


def iou(a: np.ndarray, b: np.ndarray, res: float = IOU_RES_M) -> float:
    """Intersection over union of two polygons, by fine rasterisation."""
    both = np.vstack([a, b])
    lo = both.min(axis=0) - 2 * res
    hi = both.max(axis=0) + 2 * res
    shape = (int(np.ceil((hi[1] - lo[1]) / res)) + 1, int(np.ceil((hi[0] - lo[0]) / res)) + 1)
    ma = rasterize([a], lo, res, shape).astype(bool)
    mb = rasterize([b], lo, res, shape).astype(bool)
    union = np.count_nonzero(ma | mb)
    return float(np.count_nonzero(ma & mb) / union) if union else 0.0


def polygon_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance between two non-intersecting polygons' boundaries."""
    return float(min(point_polygon_distance(a, b).min(), point_polygon_distance(b, a).min()))

"""Plane polygon predicates the scene validator and the optimiser share.

Footprints are simple polygons given as (k, 2) float vertex arrays in order,
the closing edge implicit.  Tolerances are absolute, in metres.
"""

from __future__ import annotations

import numpy as np

#: Two footprint vertices closer than this are the same point (metres).
VERTEX_TOL = 1e-9
#: A point closer than this to a footprint edge is on the boundary (metres).
BOUNDARY_TOL = 1e-9


def signed_area(poly: np.ndarray) -> float:
    """Shoelace area of ``poly`` (k, 2): positive when counter-clockwise."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray, tol: float) -> bool:
    """p within ``tol`` of the closed segment ab."""
    ab = b - a
    L2 = float(ab @ ab)
    if L2 == 0.0:
        return float(np.hypot(*(p - a))) <= tol
    t = min(1.0, max(0.0, float((p - a) @ ab) / L2))
    return float(np.hypot(*(a + t * ab - p))) <= tol


def segments_touch(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray,
                   tol: float = BOUNDARY_TOL) -> bool:
    """True if the closed segments ab and cd share a point (within ``tol``)."""
    d1, d2 = _orient(c, d, a), _orient(c, d, b)
    d3, d4 = _orient(a, b, c), _orient(a, b, d)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0 not in (d1, d2, d3, d4):
        return True
    return (_on_segment(c, d, a, tol) or _on_segment(c, d, b, tol)
            or _on_segment(a, b, c, tol) or _on_segment(a, b, d, tol))


def first_self_intersection(poly: np.ndarray) -> tuple[int, int] | None:
    """The first pair of edges (i, j) of ``poly`` that touch, else None.

    Edge i joins vertex i to vertex i+1 (mod k).  Neighbouring edges share a
    vertex by construction and are only reported if they fold back onto each
    other (a spike).  O(k^2), fine for building footprints.
    """
    k = len(poly)
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        for j in range(i + 1, k):
            c, d = poly[j], poly[(j + 1) % k]
            if j == i + 1 or (i == 0 and j == k - 1):
                # Adjacent edges: shared vertex; a spike is a fold-back.
                shared = b if j == i + 1 else a
                other_i = a if j == i + 1 else b
                other_j = d if j == i + 1 else c
                u, v = other_i - shared, other_j - shared
                cross = u[0] * v[1] - u[1] * v[0]
                if abs(cross) <= BOUNDARY_TOL * max(np.hypot(*u), np.hypot(*v)) and u @ v > 0:
                    return (i, j)
                continue
            if segments_touch(a, b, c, d):
                return (i, j)
    return None


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd test of points (n, 2) against ``poly`` (k, 2); (n,) bool.

    Points on the boundary come out either way; use
    :func:`points_on_boundary` when the boundary matters.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    x, y = pts[:, 0:1], pts[:, 1:2]
    x1, y1 = poly[:, 0][None, :], poly[:, 1][None, :]
    x2, y2 = np.roll(poly[:, 0], -1)[None, :], np.roll(poly[:, 1], -1)[None, :]
    straddle = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xcross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return np.count_nonzero(straddle & (x < xcross), axis=1) % 2 == 1


def distance_to_boundary(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(n,) float: distance of each point (n, 2) to the edges of ``poly`` (k, 2)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    a = poly[None, :, :]
    ab = np.roll(poly, -1, axis=0)[None, :, :] - a
    ap = pts[:, None, :] - a
    L2 = np.maximum(np.einsum("nkd,nkd->nk", ab, ab), 1e-300)
    t = np.clip(np.einsum("nkd,nkd->nk", ap, ab) / L2, 0.0, 1.0)
    diff = ap - t[..., None] * ab
    return np.sqrt(np.einsum("nkd,nkd->nk", diff, diff)).min(axis=1)


def points_on_boundary(points: np.ndarray, poly: np.ndarray,
                       tol: float = BOUNDARY_TOL) -> np.ndarray:
    """(n,) bool: the point lies within ``tol`` of an edge of ``poly``."""
    return distance_to_boundary(points, poly) <= tol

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


def is_collinear(poly: np.ndarray, tol: float = BOUNDARY_TOL) -> bool:
    """True if every vertex lies within ``tol`` of one line: a footprint without area
    (reported as such, not as self-intersecting)."""
    pts = np.asarray(poly, float)
    far = pts[np.argmax(np.hypot(*(pts - pts[0]).T))]
    d = far - pts[0]
    length = float(np.hypot(*d))
    if length <= tol:
        return True
    off = np.abs(d[0] * (pts[:, 1] - pts[0, 1]) - d[1] * (pts[:, 0] - pts[0, 0])) / length
    return bool(np.all(off <= tol))


def _near_segment(ax, ay, bx, by, px, py, tol: float) -> np.ndarray:
    """(n,) bool: point p within ``tol`` of the closed segment ab (arrays of coordinates)."""
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    t = ((px - ax) * dx + (py - ay) * dy) / np.where(L2 > 0, L2, 1.0)
    t = np.clip(np.where(L2 > 0, t, 0.0), 0.0, 1.0)
    ex, ey = ax + t * dx - px, ay + t * dy - py
    return ex * ex + ey * ey <= tol * tol


def first_self_intersection(poly: np.ndarray) -> tuple[int, int] | None:
    """The first pair of edges (i, j), i < j, of ``poly`` that touch, else None.

    Edge i joins vertex i to vertex i+1 (mod k).  Neighbouring edges share a
    vertex by construction and are only reported if they fold back onto each
    other (a spike).  All pairs at once with numpy: O(k^2) memory and time, but
    milliseconds at the 256-vertex limit (docs/limits.md) instead of seconds.
    """
    P = np.asarray(poly, float)
    k = len(P)
    Q = np.roll(P, -1, axis=0)
    i, j = np.triu_indices(k, 1)
    ax, ay, bx, by = P[i, 0], P[i, 1], Q[i, 0], Q[i, 1]
    cx, cy, dx, dy = P[j, 0], P[j, 1], Q[j, 0], Q[j, 1]
    d1 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d2 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    d3 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d4 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    with np.errstate(invalid="ignore", over="ignore"):
        proper = ((d1 > 0) != (d2 > 0)) & ((d3 > 0) != (d4 > 0)) & (d1 * d2 * d3 * d4 != 0)
        tol = BOUNDARY_TOL
        touch = (proper | _near_segment(cx, cy, dx, dy, ax, ay, tol)
                 | _near_segment(cx, cy, dx, dy, bx, by, tol)
                 | _near_segment(ax, ay, bx, by, cx, cy, tol)
                 | _near_segment(ax, ay, bx, by, dx, dy, tol))
        # Adjacent edges share a vertex; a spike is a fold-back (collinear, same way).
        nxt = j == i + 1
        adjacent = nxt | ((i == 0) & (j == k - 1))
        sx, sy = np.where(nxt, bx, ax), np.where(nxt, by, ay)
        ux, uy = np.where(nxt, ax, bx) - sx, np.where(nxt, ay, by) - sy
        vx, vy = np.where(nxt, dx, cx) - sx, np.where(nxt, dy, cy) - sy
        scale = np.maximum(np.hypot(ux, uy), np.hypot(vx, vy))
        spike = (np.abs(ux * vy - uy * vx) <= tol * scale) & (ux * vx + uy * vy > 0)
    hit = np.where(adjacent, spike, touch)
    first = np.flatnonzero(hit)
    return None if first.size == 0 else (int(i[first[0]]), int(j[first[0]]))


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

"""Random test scenes: non-overlapping, possibly non-convex buildings and
cars on the ground, some parked against walls.

Gives the renderer scenes with exact ground truth for the tests and the
benchmark.  Every draw comes from the seeded generator passed in.
"""
from __future__ import annotations

import numpy as np

from .geometry import ccw, point_polygon_distance, points_in_polygon, polygon_distance
from .scene_io import scene_dict

#: free space kept between buildings (a street), metres
STREET_M = 8.0
#: half of a typical car's diagonal plus a margin: a car centre this far
#: from every wall can take any heading without touching it
CAR_CLEAR_M = 3.2
#: closest distance between two car centres, so cars stay separate objects
CAR_SPACING_M = 6.5


def _shape(rng: np.random.Generator) -> np.ndarray:
    """A footprint in local coordinates: rectangle, L, T or U."""
    w, d = rng.uniform(12, 30), rng.uniform(12, 26)
    kind = rng.choice(["rect", "L", "T", "U"], p=[0.25, 0.3, 0.2, 0.25])
    if kind == "rect":
        p = [(0, 0), (w, 0), (w, d), (0, d)]
    elif kind == "L":
        a, b = rng.uniform(0.35, 0.65) * w, rng.uniform(0.35, 0.65) * d
        p = [(0, 0), (w, 0), (w, b), (a, b), (a, d), (0, d)]
    elif kind == "T":
        a = rng.uniform(0.25, 0.4) * w
        b = rng.uniform(0.35, 0.6) * d
        p = [(0, 0), (w, 0), (w, b), (w - a, b), (w - a, d), (a, d), (a, b), (0, b)]
    else:
        a = rng.uniform(0.25, 0.35) * w
        b = rng.uniform(0.4, 0.65) * d
        p = [(0, 0), (w, 0), (w, d), (w - a, d), (w - a, b), (a, b), (a, d), (0, d)]
    p = np.array(p, float)
    return p - p.mean(axis=0)


def random_scene(seed: int, n_buildings: tuple[int, int] = (2, 4), n_ues: tuple[int, int] = (4, 9),
                 venue_m: float = 100.0, wall_car_prob: float = 0.35,
                 height_m: tuple[float, float] = (6.0, 32.0)) -> dict:
    """A random vtopa-scene/1 dict; the same seed gives the same scene."""
    rng = np.random.default_rng(seed)
    venue = {"x": [0.0, venue_m], "y": [0.0, venue_m], "z": [0.0, 100.0]}
    polys: list[np.ndarray] = []
    want = int(rng.integers(n_buildings[0], n_buildings[1] + 1))
    for _ in range(400):
        if len(polys) == want:
            break
        p = _shape(rng)
        if rng.random() < 0.5:
            t = np.radians(rng.uniform(0, 90))
            p = p @ np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
        c = rng.uniform(8, venue_m - 8, size=2)
        p = p + c
        if p.min() < 6 or p.max() > venue_m - 6:
            continue
        if any(polygon_distance(p, q) < STREET_M or points_in_polygon(p[:1], q)[0]
               or points_in_polygon(q[:1], p)[0] for q in polys):
            continue
        polys.append(ccw(np.round(p, 2)))
    heights = np.round(rng.uniform(*height_m, size=len(polys)), 1)
    ues: list[np.ndarray] = []
    want_ues = int(rng.integers(n_ues[0], n_ues[1] + 1))
    for _ in range(2000):
        if len(ues) == want_ues:
            break
        if polys and rng.random() < wall_car_prob:
            q = polys[int(rng.integers(len(polys)))]
            i = int(rng.integers(len(q)))
            a, b = q[i], q[(i + 1) % len(q)]
            edge = b - a
            length = np.linalg.norm(edge)
            if length < 7:
                continue
            n = np.array([edge[1], -edge[0]]) / length
            pos = a + rng.uniform(0.3, 0.7) * edge + n * (0.95 + rng.uniform(0.35, 0.8))
            clear = [point_polygon_distance(pos[None], p)[0] for p in polys]
            inside = any(points_in_polygon(pos[None], p)[0] for p in polys)
            # against exactly one wall, clear of every other wall
            if inside or sorted(clear)[0] > 2.0 or (len(clear) > 1 and sorted(clear)[1] < CAR_CLEAR_M):
                continue
            if min(point_polygon_distance(pos[None], q)[0], 99) < 0.9:
                continue
            # no other wall of the same building within the car's length
            d_edges = _edge_distances(pos, q)
            if np.sum(d_edges < 3.0) > 1:
                continue
        else:
            pos = rng.uniform(5, venue_m - 5, size=2)
            if any(points_in_polygon(pos[None], p)[0]
                   or point_polygon_distance(pos[None], p)[0] < CAR_CLEAR_M for p in polys):
                continue
        if not (5 <= pos[0] <= venue_m - 5 and 5 <= pos[1] <= venue_m - 5):
            continue
        if any(np.linalg.norm(pos - u) < CAR_SPACING_M for u in ues):
            continue
        ues.append(pos)
    return scene_dict(
        f"random-{seed}", venue,
        [{"id": f"B{i + 1}", "footprint": p, "height": float(h)}
         for i, (p, h) in enumerate(zip(polys, heights))],
        [{"id": f"UE{i + 1}", "position": [float(u[0]), float(u[1]), 1.5]}
         for i, u in enumerate(ues)])


def _edge_distances(pt: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(k,) distance from a point to each edge of a polygon."""
    a = poly
    d = np.roll(poly, -1, axis=0) - a
    t = np.clip(np.sum((pt - a) * d, 1) / np.sum(d * d, 1), 0, 1)
    return np.linalg.norm(pt - (a + t[:, None] * d), axis=1)

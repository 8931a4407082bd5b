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
    want_ues = int(rng.integers(n_ues[0], n_ues[1] + 1))
    ues = _place_ues(rng, polys, want_ues, venue_m, wall_car_prob, along=(0.3, 0.7), tries=2000)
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


# --- scene families that stress the extractor -------------------------------------------
#: the families of :func:`family_case`; "random" is :func:`random_scene` as it was
FAMILIES = ("random", "canyon", "low_sun", "dark_roofs", "shadow_cars", "street_trees")


def canyon_scene(seed: int, venue_m: float = 100.0) -> dict:
    """Street canyons: 2-3 long tall parallel blocks with 6-15 m streets between them.

    The streets lie in deep shadow for most sun directions, the case that
    once turned shadows into buildings.  Cars park in the streets, many
    against the walls.
    """
    rng = np.random.default_rng(seed)
    venue = {"x": [0.0, venue_m], "y": [0.0, venue_m], "z": [0.0, 100.0]}
    for _ in range(200):
        n = int(rng.integers(2, 4))
        depth = rng.uniform(12, 20, size=n)
        streets = rng.uniform(6, 15, size=n - 1)
        length = rng.uniform(50, 80)
        starts = [0.0]
        for k in range(n - 1):
            starts.append(starts[-1] + depth[k] + streets[k])
        total = starts[-1] + depth[-1]
        t = np.radians(rng.choice([0.0, 90.0, rng.uniform(0, 180)]))
        rot = np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
        c = venue_m / 2 + rng.uniform(-6, 6, size=2)
        polys = []
        for s, d in zip(starts, depth):
            p = np.array([(0, s), (length, s), (length, s + d), (0, s + d)], float)
            p -= [length / 2, total / 2]
            polys.append(ccw(np.round(p @ rot + c, 2)))
        allp = np.vstack(polys)
        if allp.min() >= 6 and allp.max() <= venue_m - 6:
            break
    else:                                  # pragma: no cover - the loop always succeeds
        raise RuntimeError("no canyon layout fits the venue")
    heights = np.round(rng.uniform(18, 32, size=len(polys)), 1)
    ues = _place_ues(rng, polys, int(rng.integers(5, 10)), venue_m, wall_car_prob=0.6)
    return _scene_from(f"canyon-{seed}", venue, polys, heights, ues)


def _scene_from(name: str, venue: dict, polys: list[np.ndarray], heights, ues) -> dict:
    return scene_dict(
        name, venue,
        [{"id": f"B{i + 1}", "footprint": p, "height": float(h)}
         for i, (p, h) in enumerate(zip(polys, heights))],
        [{"id": f"UE{i + 1}", "position": [float(u[0]), float(u[1]), 1.5]}
         for i, u in enumerate(ues)])


def _clear_of_buildings(pos: np.ndarray, polys: list[np.ndarray]) -> bool:
    """A free-standing car: outside every footprint, CAR_CLEAR_M from every wall."""
    return not any(points_in_polygon(pos[None], p)[0]
                   or point_polygon_distance(pos[None], p)[0] < CAR_CLEAR_M for p in polys)


def _fits(pos: np.ndarray, ues: list[np.ndarray], venue_m: float) -> bool:
    """Inside the venue's 5 m margin and CAR_SPACING_M from every car placed."""
    return (5 <= pos[0] <= venue_m - 5 and 5 <= pos[1] <= venue_m - 5
            and not any(np.linalg.norm(pos - u) < CAR_SPACING_M for u in ues))


def _place_ues(rng: np.random.Generator, polys: list[np.ndarray], want: int, venue_m: float,
               wall_car_prob: float, shade_dir: np.ndarray | None = None,
               along: tuple[float, float] = (0.15, 0.85), tries: int = 3000) -> list[np.ndarray]:
    """Car centres on the ground: free standing or against one wall, at a share
    ``along`` of the wall's length, at most ``tries`` draws.

    With ``shade_dir`` (unit ground vector pointing away from the sun) the
    wall cars go to walls that face away from the sun, i.e. into shadow.
    """
    ues: list[np.ndarray] = []
    for _ in range(tries):
        if len(ues) == want:
            break
        if polys and rng.random() < wall_car_prob:
            q = polys[int(rng.integers(len(polys)))]
            i = int(rng.integers(len(q)))
            a, b = q[i], q[(i + 1) % len(q)]
            edge = b - a
            length = float(np.linalg.norm(edge))
            if length < 7:
                continue
            n = np.array([edge[1], -edge[0]]) / length       # outward for a ccw polygon
            if shade_dir is not None and float(n @ shade_dir) < 0.3:
                continue
            pos = a + rng.uniform(*along) * edge + n * (0.95 + rng.uniform(0.35, 0.8))
            clear = sorted(point_polygon_distance(pos[None], p)[0] for p in polys)
            if any(points_in_polygon(pos[None], p)[0] for p in polys) or clear[0] > 2.0 \
                    or clear[0] < 0.9 or (len(clear) > 1 and clear[1] < CAR_CLEAR_M):
                continue
            if np.sum(_edge_distances(pos, q) < 3.0) > 1:
                continue
        else:
            pos = rng.uniform(5, venue_m - 5, size=2)
            if not _clear_of_buildings(pos, polys):
                continue
        if _fits(pos, ues, venue_m):
            ues.append(pos)
    return ues


def family_case(family: str, seed: int) -> tuple[dict, dict]:
    """(scene, render options) of one member of a family; seeded, renderer-neutral.

    The options are keyword arguments of ``vision.render.RenderOptions``
    (both renderers take them): the sun, the roof palette, the trees.
    """
    rng = np.random.default_rng([seed, 77])
    sun_az = float(rng.uniform(0, 360))
    opts: dict = {"seed": seed, "sun_azimuth_deg": sun_az}
    if family == "random":
        opts.pop("sun_azimuth_deg")
        scene = random_scene(seed)
        if seed % 3 == 0 and scene["buildings"]:
            opts["street_coloured"] = (scene["buildings"][0]["id"],)
        return scene, opts
    if family == "canyon":
        return canyon_scene(seed), opts
    if family == "low_sun":
        opts["sun_elevation_deg"] = float(rng.uniform(15, 25))
        return random_scene(seed, height_m=(10.0, 32.0)), opts
    if family == "dark_roofs":
        opts["roof_palette"] = "dark"
        return random_scene(seed), opts
    if family == "shadow_cars":
        el = float(rng.uniform(30, 45))
        opts["sun_elevation_deg"] = el
        a = np.radians(sun_az)
        away = -np.array([np.cos(a), np.sin(a)])
        base = random_scene(seed, n_ues=(0, 0), height_m=(12.0, 30.0))
        polys = [np.asarray(b["bottom_corners"], float)[:, :2] for b in base["buildings"]]
        heights = [b["top_corners"][0][2] for b in base["buildings"]]
        ues = _place_ues(rng, polys, int(rng.integers(5, 9)), 100.0, 0.75, shade_dir=away)
        return _scene_from(f"shadow-cars-{seed}", base["venue"], polys, heights, ues), opts
    if family == "street_trees":
        opts["trees"] = 5
        opts["tree_placement"] = "street"
        return canyon_scene(seed) if seed % 2 else random_scene(seed), opts
    raise ValueError(f"unknown scene family {family!r}; choose one of {', '.join(FAMILIES)}")

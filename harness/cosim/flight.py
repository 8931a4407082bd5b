"""How the UAV gets to where the controller wants it: a path that stays inside
the venue and outside buildings, flown at no more than the maximum speed.

The path is a straight line when that line misses every building; otherwise
the UAV climbs vertically to a safe height (the tallest roof + a clearance,
within the venue), crosses over, and descends onto the target.  Vertical legs
cannot enter a building (prisms are vertical and the UAV starts and ends
outside them), and the level leg lies above every roof, so the path never
touches a building.  Each slot the UAV advances ``speed x slot`` metres along
the path (the rest is flown in later slots, unless the controller re-plans).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optimizer.geometry import inside_buildings, scene_triangles
from optimizer.los import segments_blocked
from scenes import Scene

from .errors import CosimError

#: Height above the tallest roof at which the UAV crosses over buildings (m).
CLEARANCE_M = 2.0


@dataclass(frozen=True)
class Leg:
    """Straight flight from ``start`` over [t0, t1] at constant ``velocity`` (m/s)."""

    t0: float
    t1: float
    start: np.ndarray
    velocity: np.ndarray

    def at(self, t: float) -> np.ndarray:
        return self.start + self.velocity * (min(max(t, self.t0), self.t1) - self.t0)


class FlightPlanner:
    """Paths and per-slot legs for one scene."""

    def __init__(self, scene: Scene, max_speed_mps: float):
        self.scene = scene
        self.max_speed = float(max_speed_mps)
        self.triangles = scene_triangles(scene)
        v = scene.venue
        self.lo = np.array([v[a][0] for a in "xyz"], float)
        self.hi = np.array([v[a][1] for a in "xyz"], float)
        self.safe_z = min(scene.max_height + CLEARANCE_M, self.hi[2])

    def check_target(self, target: np.ndarray, who: str) -> np.ndarray:
        """The target as (3,) float, or a CosimError naming ``who`` chose a bad one."""
        p = np.asarray(target, float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise CosimError(f"{who}: the target {target!r} is not a finite position (x, y, z)")
        if np.any(p < self.lo) or np.any(p > self.hi) or p[2] <= 0:
            raise CosimError(f"{who}: the target ({p[0]:g}, {p[1]:g}, {p[2]:g}) lies outside the venue "
                             f"{self.lo.tolist()} - {self.hi.tolist()} or not above the ground")
        if inside_buildings(p[None, :], self.scene)[0]:
            raise CosimError(f"{who}: the target ({p[0]:g}, {p[1]:g}, {p[2]:g}) is inside a building")
        return p

    def path(self, start: np.ndarray, target: np.ndarray) -> list[np.ndarray]:
        """Waypoints from ``start`` to ``target`` (both included) missing every building."""
        a, b = np.asarray(start, float), np.asarray(target, float)
        if np.allclose(a, b) or not segments_blocked(a[None, :], b[None, :], self.triangles)[0]:
            return [a, b]
        z = self.safe_z
        return [a, np.array([a[0], a[1], z]), np.array([b[0], b[1], z]), b]

    def legs(self, path: list[np.ndarray], t0: float, t1: float) -> tuple[list[Leg], list[np.ndarray]]:
        """Fly along ``path`` at full speed over [t0, t1]: the legs flown (covering
        [t0, t1], the last one hovering if the path ends early) and the path left."""
        legs: list[Leg] = []
        t = t0
        pos = np.asarray(path[0], float)
        rest = [np.asarray(p, float) for p in path[1:]]
        while rest and t < t1 - 1e-12:
            nxt = rest[0]
            d = float(np.linalg.norm(nxt - pos))
            if d < 1e-9:
                rest.pop(0)
                continue
            v = (nxt - pos) / d * self.max_speed
            dt = d / self.max_speed
            if t + dt <= t1 + 1e-12:
                legs.append(Leg(t, t + dt, pos, v))
                t, pos = t + dt, nxt
                rest.pop(0)
            else:
                legs.append(Leg(t, t1, pos, v))
                pos = pos + v * (t1 - t)
                t = t1
        if t < t1 - 1e-12:
            legs.append(Leg(t, t1, pos, np.zeros(3)))
        return legs, [pos] + rest


def fly(planner: FlightPlanner, path: list[np.ndarray], pending: list[tuple[float, np.ndarray]],
        t0: float, t1: float) -> tuple[list[Leg], list[np.ndarray], list[tuple[float, np.ndarray]]]:
    """Fly [t0, t1] along ``path``, turning towards each pending (time, target) at its
    time: a controller's decision takes effect only after its latency
    (``controller_delay_s``), so until then the UAV keeps to its old path.  Returns the
    legs flown, the path left, and the decisions still pending after t1."""
    legs: list[Leg] = []
    t = t0
    later = []
    for ta, target in pending:
        if ta >= t1 - 1e-12:
            later.append((ta, target))
            continue
        if ta > t + 1e-12:
            part, path = planner.legs(path, t, ta)
            legs += part
            t = ta
        path = planner.path(path[0], target)
    part, path = planner.legs(path, t, t1)
    return legs + part, path, later

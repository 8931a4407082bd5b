"""Where the UEs are at any time: piecewise-linear tracks from a trace CSV or a
seeded random-waypoint walk, validated against the scene (outside buildings,
inside the venue, no leg through a wall).

A track is a list of breakpoints (t, x, y, z); between two the UE moves in a
straight line at constant speed (linear interpolation), before the first and
after the last it stands still.  The co-simulation moves ns-3's nodes along
the same legs (a ConstantVelocityMobilityModel per leg), so the time series
and the simulator agree on every position.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from optimizer.geometry import inside_buildings, scene_triangles
from optimizer.los import segments_blocked
from scenes import Scene

from .errors import CosimError

#: Columns of a mobility trace, in this order.
TRACE_COLUMNS = ("t", "id", "x", "y", "z")
#: Attempts to draw a waypoint whose leg misses every building before giving up.
MAX_WAYPOINT_DRAWS = 2000
#: Most rows read from a trace or demand CSV (docs/limits.md spirit: bounded memory).
MAX_CSV_ROWS = 1_000_000


@dataclass(frozen=True)
class Track:
    """One UE's breakpoints: times (k,) strictly increasing, points (k, 3)."""

    times: np.ndarray
    points: np.ndarray

    def at(self, t: float) -> np.ndarray:
        """(3,) the position at time ``t`` (clamped to the first and last breakpoint)."""
        return np.array([np.interp(t, self.times, self.points[:, a]) for a in range(3)])

    def breaks(self, t0: float, t1: float) -> np.ndarray:
        """The breakpoint times strictly inside (t0, t1): where the UE turns."""
        return self.times[(self.times > t0 + 1e-9) & (self.times < t1 - 1e-9)]


class Mobility:
    """The tracks of a scene's UEs (a UE without a track stays at its scene position)."""

    def __init__(self, scene: Scene, tracks: Mapping[str, Track], kind: str):
        self.scene = scene
        self.kind = kind
        self.ue_ids = scene.ue_ids
        base = scene.ue_positions()
        self.tracks = {uid: tracks.get(uid) or Track(np.array([0.0]), base[j][None, :].copy())
                       for j, uid in enumerate(self.ue_ids)}

    def positions(self, t: float) -> np.ndarray:
        """(n, 3) every UE's position at ``t``, in the scene's order."""
        return np.array([self.tracks[u].at(t) for u in self.ue_ids])

    def breaks(self, t0: float, t1: float) -> np.ndarray:
        """Sorted times inside (t0, t1) where some UE turns."""
        parts = [self.tracks[u].breaks(t0, t1) for u in self.ue_ids]
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0)

    def moving(self) -> list[str]:
        """The UEs that move at some time."""
        return [u for u in self.ue_ids
                if np.ptp(self.tracks[u].points, axis=0).max(initial=0.0) > 0]


def _check_points(scene: Scene, points: np.ndarray, where: list[str], label: str) -> None:
    """Each point (m, 3) inside the venue, above the ground, outside every building."""
    v = scene.venue
    for k, axis in enumerate("xyz"):
        bad = np.flatnonzero((points[:, k] < v[axis][0]) | (points[:, k] > v[axis][1]))
        if bad.size:
            i = int(bad[0])
            raise CosimError(f"{label}: {where[i]}: {axis} = {points[i, k]:g} lies outside the venue "
                             f"{list(v[axis])}; move the point inside")
    low = np.flatnonzero(points[:, 2] <= 0)
    if low.size:
        raise CosimError(f"{label}: {where[int(low[0])]}: z must be > 0 (a UE's antenna height)")
    inside = np.flatnonzero(inside_buildings(points, scene))
    if inside.size:
        i = int(inside[0])
        raise CosimError(f"{label}: {where[i]}: ({points[i, 0]:g}, {points[i, 1]:g}, {points[i, 2]:g}) is "
                         "inside a building; UEs walk outside buildings")


def _check_legs(scene: Scene, tracks: Mapping[str, Track], where: Mapping[str, list[str]], label: str) -> None:
    """No straight leg between two breakpoints passes through a building."""
    tri = scene_triangles(scene)
    for uid, tr in tracks.items():
        if len(tr.times) < 2:
            continue
        a, b = tr.points[:-1], tr.points[1:]
        moving = np.linalg.norm(b - a, axis=1) > 0
        blocked = np.zeros(len(a), bool)
        blocked[moving] = segments_blocked(a[moving], b[moving], tri)
        hit = np.flatnonzero(blocked)
        if hit.size:
            k = int(hit[0])
            raise CosimError(f"{label}: {where[uid][k + 1]}: UE {uid} would walk through a building from "
                             f"t = {tr.times[k]:g} s to {tr.times[k + 1]:g} s; add a breakpoint around it")


def _number(text: str, what: str, where: str, label: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise CosimError(f"{label}: {where}: {what} = {text!r} is not a number") from None
    if not math.isfinite(x):
        raise CosimError(f"{label}: {where}: {what} = {text!r} is not a finite number")
    return x


def read_csv(path: Path, columns: tuple[str, ...], label: str) -> list[tuple[str, dict[str, str]]]:
    """The rows of a CSV with exactly ``columns`` as its header, each with its
    'file: line N' for messages."""
    try:
        handle = path.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise CosimError(f"{label}: cannot read {path}: {exc.strerror or exc}") from None
    with handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if header is None or tuple(h.strip() for h in header) != columns:
            raise CosimError(f"{path}: line 1: the header must be {','.join(columns)} (got "
                             f"{','.join(header or [])!r})")
        rows = []
        for n, row in enumerate(reader, start=2):
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != len(columns):
                raise CosimError(f"{path}: line {n}: expected {len(columns)} values "
                                 f"({','.join(columns)}), got {len(row)}")
            if len(rows) >= MAX_CSV_ROWS:
                raise CosimError(f"{path}: more than {MAX_CSV_ROWS} rows; split or thin the file")
            rows.append((f"{path}: line {n}", dict(zip(columns, (c.strip() for c in row)))))
    return rows


def load_trace(path: Path, scene: Scene, label: str) -> Mobility:
    """A trace CSV ``t,id,x,y,z``: per UE, rows in increasing t (any interleaving)."""
    rows = read_csv(path, TRACE_COLUMNS, label)
    if not rows:
        raise CosimError(f"{path}: no rows; give at least one t,id,x,y,z row")
    per: dict[str, list[tuple[float, np.ndarray, str]]] = {}
    for where, r in rows:
        uid = r["id"]
        if uid not in scene.ue_ids:
            raise CosimError(f"{where}: id: unknown UE {uid!r}; the scene's UEs are: "
                             f"{', '.join(scene.ue_ids[:20])}")
        t = _number(r["t"], "t", where, label)
        if t < 0:
            raise CosimError(f"{where}: t = {t:g} is negative; times start at 0")
        p = np.array([_number(r[a], a, where, label) for a in "xyz"])
        if per.get(uid) and t <= per[uid][-1][0]:
            raise CosimError(f"{where}: t = {t:g} is not after the previous row of {uid} "
                             f"(t = {per[uid][-1][0]:g}); a UE's rows go forward in time")
        per.setdefault(uid, []).append((t, p, where))
    tracks, where_of = {}, {}
    for uid, items in per.items():
        tracks[uid] = Track(np.array([t for t, _, _ in items]), np.array([p for _, p, _ in items]))
        where_of[uid] = [w for _, _, w in items]
        _check_points(scene, tracks[uid].points, where_of[uid], label)
    _check_legs(scene, tracks, where_of, label)
    return Mobility(scene, tracks, "trace")


def random_waypoint(scene: Scene, ues: list[str], duration_s: float, speed: tuple[float, float],
                    pause_s: float, seed: int, margin_m: float) -> Mobility:
    """A seeded random-waypoint walk of ``ues`` on the ground (each at its antenna
    height) from its scene position: a destination drawn uniformly in the venue
    (``margin_m`` from its edge) outside buildings, reached in a straight line
    that misses every building, at a speed drawn in ``speed``; then a pause."""
    rng = np.random.default_rng(seed)
    tri = scene_triangles(scene)
    v = scene.venue
    lo = np.array([v["x"][0] + margin_m, v["y"][0] + margin_m])
    hi = np.array([v["x"][1] - margin_m, v["y"][1] - margin_m])
    if np.any(hi <= lo):
        raise CosimError(f"mobility.margin_m: {margin_m:g} m leaves no room in the venue; lower it")
    base = dict(zip(scene.ue_ids, scene.ue_positions()))
    tracks = {}
    for uid in ues:                       # in the spec's order: the same draws for the same spec
        p = base[uid].copy()
        times, points = [0.0], [p.copy()]
        t = 0.0
        while t < duration_s:
            for _ in range(MAX_WAYPOINT_DRAWS):
                q = np.array([*rng.uniform(lo, hi), p[2]])
                if inside_buildings(q[None, :], scene)[0]:
                    continue
                if np.allclose(q, p) or segments_blocked(p[None, :], q[None, :], tri)[0]:
                    continue
                break
            else:
                raise CosimError(f"mobility: no waypoint reachable from ({p[0]:g}, {p[1]:g}) by a straight "
                                 f"walk that misses the buildings in {MAX_WAYPOINT_DRAWS} draws (UE {uid}); "
                                 "give a trace instead")
            s = rng.uniform(*speed)
            t += float(np.linalg.norm(q - p)) / s
            times.append(t)
            points.append(q)
            p = q
            if pause_s > 0:
                t += pause_s
                times.append(t)
                points.append(q.copy())
        tracks[uid] = Track(np.array(times), np.array(points))
    return Mobility(scene, tracks, "random-waypoint")


def make_mobility(doc: Any, scene: Scene, duration_s: float, base: Path, label: str,
                  schema: Mapping[str, Any], fail) -> Mobility:
    """The spec's ``mobility`` object (default: static) as tracks."""
    from scenes.schema import check_object, default

    if doc is None:
        return Mobility(scene, {}, "static")
    if not isinstance(doc, Mapping) or doc.get("type") not in ("static", "trace", "random-waypoint"):
        raise fail("mobility", "expected an object with \"type\": \"static\", \"trace\" or "
                               f"\"random-waypoint\", got {doc!r:.60}")
    level = "mobility_" + doc["type"].replace("-", "_")
    check_object(schema, level, doc, "mobility.", fail)
    if doc["type"] == "static":
        return Mobility(scene, {}, "static")
    if doc["type"] == "trace":
        path = Path(doc["file"])
        return load_trace(path if path.is_absolute() else base / path, scene, label)
    ues = doc.get("ues", scene.ue_ids)
    if not isinstance(ues, list) or not all(isinstance(u, str) for u in ues) or not ues:
        raise fail("mobility.ues", "expected a non-empty list of UE ids")
    for u in ues:
        if u not in scene.ue_ids:
            raise fail("mobility.ues", f"unknown UE {u!r}; the scene's UEs are: {', '.join(scene.ue_ids[:20])}")
    speed = doc.get("speed_mps", default(schema, level, "speed_mps"))
    if (not isinstance(speed, list) or len(speed) != 2
            or not all(isinstance(s, (int, float)) and not isinstance(s, bool) for s in speed)
            or not 0 < speed[0] <= speed[1] <= 50):
        raise fail("mobility.speed_mps", f"expected [lowest, highest] with 0 < lowest <= highest <= 50 m/s, "
                                         f"got {speed!r:.60}")
    return random_waypoint(scene, ues, duration_s, (float(speed[0]), float(speed[1])),
                           float(doc.get("pause_s", default(schema, level, "pause_s"))),
                           int(doc.get("seed", default(schema, level, "seed"))),
                           float(doc.get("margin_m", default(schema, level, "margin_m"))))

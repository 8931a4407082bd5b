"""Read and validate ``vtopa-scene/1`` files.

Every problem is a :class:`SceneError` whose message names the file, the
building or UE (index and id), the field, what is wrong, and how to fix it,
because a scene is usually typed by hand or exported by a detector and the
person fixing it needs to find the line.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .jsonfile import MAX_NESTING, nesting_depth, read_json
from .model import FORMAT, UE, Building, Scene
from .polygon import VERTEX_TOL, first_self_intersection, is_collinear, points_in_polygon, \
    points_on_boundary, signed_area
from .schema import check_fields

#: The fields and limits of vtopa-scene/1, shared with the C++ reader (run-spec.cc).
SCHEMA_PATH = Path(__file__).with_name("scene-schema.json")
SCHEMA: dict[str, Any] = json.loads(SCHEMA_PATH.read_text())
FIELDS: dict[str, dict[str, list[str]]] = SCHEMA["fields"]
LIMITS: dict[str, float] = SCHEMA["limits"]

#: Corner coordinates that should agree (top vs bottom x, y; roof z) may
#: differ by this much (metres) and still count as equal.
COORD_TOL = 1e-6
#: Smallest footprint area accepted (m^2); below it a footprint is degenerate.
MIN_AREA = 1e-6


class SceneError(ValueError):
    """A scene file that cannot be used, with a message that says why and how to fix it."""


class _Ctx:
    """Builds error messages that locate the problem."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, what: str) -> SceneError:
        return SceneError(f"{self.source}: {where}: {what}")


def _check_fields(ctx: _Ctx, where: str, obj: Mapping[str, Any], level: str) -> None:
    """Unknown and missing fields as the C++ reader treats them (scene-schema.json):
    a typo must not silently drop a part of the scene."""
    check_fields(FIELDS, level, obj, where, ctx.fail)


def _check_count(ctx: _Ctx, where: str, n: int, limit_name: str, what: str) -> None:
    """Size limits (docs/limits.md) keep the loader, optimiser and simulator bounded."""
    limit = int(LIMITS[limit_name])
    if n > limit:
        raise ctx.fail(where, f"has {n} {what}; at most {limit} are supported "
                              "(docs/limits.md); split or simplify the scene")


def _short(v: Any) -> str:
    """A value in a message, cut short: a message must stay readable for a huge input."""
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(ctx: _Ctx, where: str, v: Any) -> float:
    if not _is_number(v):
        raise ctx.fail(where, f"expected a number, got {type(v).__name__} {_short(v)}; "
                              "write a plain JSON number")
    f = float(v)
    if not math.isfinite(f):
        raise ctx.fail(where, f"{v!r} is not finite; give a finite number of metres")
    return f


def _point(ctx: _Ctx, where: str, v: Any, dim: int) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != dim:
        raise ctx.fail(where, f"expected a list of {dim} numbers [x, y{', z' if dim == 3 else ''}]"
                              f", got {_short(v)}")
    return np.array([_number(ctx, f"{where}[{k}]", c) for k, c in enumerate(v)])


def _venue(ctx: _Ctx, v: Any) -> dict[str, tuple[float, float]]:
    if not isinstance(v, Mapping):
        raise ctx.fail("venue", 'expected an object {"x": [lo, hi], "y": [lo, hi], "z": [lo, hi]}')
    _check_fields(ctx, "venue.", v, "venue")
    out = {}
    for axis in "xyz":
        r = v[axis]
        if not isinstance(r, (list, tuple)) or len(r) != 2:
            raise ctx.fail(f"venue.{axis}", f"expected [lo, hi], got {_short(r)}")
        lo = _number(ctx, f"venue.{axis}[0]", r[0])
        hi = _number(ctx, f"venue.{axis}[1]", r[1])
        if not lo < hi:
            raise ctx.fail(f"venue.{axis}", f"lo {lo:g} is not below hi {hi:g}; swap or widen them")
        if max(abs(lo), abs(hi)) > LIMITS["coordinate_abs_m"] or hi - lo > LIMITS["venue_span_m"]:
            raise ctx.fail(f"venue.{axis}", f"[{lo:g}, {hi:g}] is too large: a venue spans at most "
                                            f"{LIMITS['venue_span_m']:g} m per axis within "
                                            f"+-{LIMITS['coordinate_abs_m']:g} m (docs/limits.md)")
        out[axis] = (lo, hi)
    if out["z"][0] > 0.0:
        raise ctx.fail("venue.z", f"lo {out['z'][0]:g} is above the ground z = 0; start it at 0")
    return out


def _in_venue(p: np.ndarray, venue: dict[str, tuple[float, float]]) -> str | None:
    """The first axis on which point p lies outside the venue, else None."""
    for k, axis in enumerate("xyz"[: len(p)]):
        lo, hi = venue[axis]
        if not (lo - COORD_TOL <= p[k] <= hi + COORD_TOL):
            return axis
    return None


def _entry_id(ctx: _Ctx, kind: str, i: int, entry: Any) -> tuple[str, str]:
    """The id of ``kind[i]`` (an object with a non-empty string id) and where it is."""
    if not isinstance(entry, Mapping):
        raise ctx.fail(f"{kind}[{i}]", f"expected an object, got {type(entry).__name__}")
    eid = entry.get("id")
    if not isinstance(eid, str) or not eid:
        raise ctx.fail(f"{kind}[{i}]", f'"id" must be a non-empty string, got {_short(eid)}')
    return eid, f"{kind}[{i}] (id {_short(eid)})"


def _building(ctx: _Ctx, i: int, b: Any, venue: dict) -> Building:
    bid, where = _entry_id(ctx, "buildings", i, b)
    _check_fields(ctx, f"{where}: ", b, "building")
    corners = {}
    for key in ("bottom_corners", "top_corners"):
        raw = b.get(key)
        if not isinstance(raw, (list, tuple)):
            raise ctx.fail(f"{where}: {key}",
                           f"missing or not a list of [x, y, z] points; got {_short(raw)}")
        if len(raw) < 3:
            raise ctx.fail(f"{where}: {key}",
                           f"has {len(raw)} vertices; a footprint needs at least 3")
        _check_count(ctx, f"{where}: {key}", len(raw), "vertices_per_footprint", "vertices")
        corners[key] = np.array([_point(ctx, f"{where}: {key}[{j}]", p, 3)
                                 for j, p in enumerate(raw)])
    bot, top = corners["bottom_corners"], corners["top_corners"]
    if len(bot) != len(top):
        raise ctx.fail(f"{where}: top_corners",
                       f"has {len(top)} vertices but bottom_corners has {len(bot)}; "
                       "give one top corner above each bottom corner, in the same order")
    for j, p in enumerate(bot):
        if abs(p[2]) > COORD_TOL:
            raise ctx.fail(f"{where}: bottom_corners[{j}]",
                           f"z {p[2]:g} is not the ground; bottom corners sit at z = 0")
    roof = top[0, 2]
    for j, p in enumerate(top):
        if abs(p[2] - roof) > COORD_TOL:
            raise ctx.fail(f"{where}: top_corners[{j}]",
                           f"z {p[2]:g} differs from the roof height {roof:g} of the other top "
                           "corners; give all top corners the same z")
        if np.max(np.abs(p[:2] - bot[j, :2])) > COORD_TOL:
            raise ctx.fail(f"{where}: top_corners[{j}]",
                           f"x, y ({p[0]:g}, {p[1]:g}) differ from bottom_corners[{j}] "
                           f"({bot[j, 0]:g}, {bot[j, 1]:g}); top corners must lie straight "
                           "above the bottom corners, in the same order")
    if roof <= 0.0:
        raise ctx.fail(f"{where}: top_corners",
                       f"roof height {roof:g} is not positive; a building needs a height > 0")
    fp = bot[:, :2].copy()
    k = len(fp)
    if np.max(np.abs(fp[0] - fp[-1])) <= VERTEX_TOL:
        raise ctx.fail(f"{where}: bottom_corners[{k - 1}]",
                       "repeats the first vertex; the ring is closed implicitly, "
                       "so drop the repeated last vertex")
    for j in range(k):
        nxt = (j + 1) % k
        if np.max(np.abs(fp[j] - fp[nxt])) <= VERTEX_TOL:
            raise ctx.fail(f"{where}: bottom_corners[{nxt}]",
                           f"repeats vertex {j}; the footprint does not close into a simple "
                           "ring; remove the duplicate")
    if is_collinear(fp):
        raise ctx.fail(f"{where}: bottom_corners",
                       "the footprint has no area (its vertices are collinear); "
                       "give the outline of the building")
    hit = first_self_intersection(fp)
    if hit is not None:
        e1, e2 = hit
        raise ctx.fail(f"{where}: bottom_corners",
                       f"the footprint is self-intersecting: edge {e1} (vertex {e1} to "
                       f"{(e1 + 1) % k}) touches edge {e2} (vertex {e2} to {(e2 + 1) % k}); "
                       "list the vertices in order around the outline")
    if abs(signed_area(fp)) < MIN_AREA:
        raise ctx.fail(f"{where}: bottom_corners",
                       "the footprint has no area (its vertices are collinear); "
                       "give the outline of the building")
    for j, p in enumerate(top):
        axis = _in_venue(p, venue)
        if axis is not None:
            raise ctx.fail(f"{where}: top_corners[{j}]",
                           f"{axis} = {p['xyz'.index(axis)]:g} lies outside the venue "
                           f"{axis} range {list(venue[axis])}; move the building or enlarge "
                           "the venue")
    return Building(id=bid, footprint=fp, height=float(roof))


def _ue(ctx: _Ctx, i: int, u: Any, venue: dict) -> UE:
    uid, where = _entry_id(ctx, "ues", i, u)
    _check_fields(ctx, f"{where}: ", u, "ue")
    p = _point(ctx, f"{where}: position", u.get("position"), 3)
    if p[2] <= 0.0:
        raise ctx.fail(f"{where}: position[2]",
                       f"z {p[2]:g} is not above the ground; give the antenna height, e.g. 1.5")
    axis = _in_venue(p, venue)
    if axis is not None:
        raise ctx.fail(f"{where}: position",
                       f"{axis} = {p['xyz'.index(axis)]:g} lies outside the venue {axis} range "
                       f"{list(venue[axis])}; move the UE or enlarge the venue")
    return UE(id=uid, position=p)


def _check_ues_outside(ctx: _Ctx, ues: list[UE], buildings: list[Building]) -> None:
    """No UE inside or on the wall of a building below its roof.  Each building
    tests only the UEs in its bounding box, all at once, so the limits
    (2000 buildings, 256 UEs) stay well under a second."""
    if not ues or not buildings:
        return
    pos = np.array([u.position for u in ues])
    hits: dict[int, tuple[Building, bool, bool]] = {}
    for b in buildings:
        lo, hi = b.footprint.min(axis=0) - COORD_TOL, b.footprint.max(axis=0) + COORD_TOL
        near = np.flatnonzero(np.all((pos[:, :2] >= lo) & (pos[:, :2] <= hi), axis=1)
                              & (pos[:, 2] <= b.height + COORD_TOL))
        if near.size == 0:
            continue
        inside = points_in_polygon(pos[near, :2], b.footprint)
        on_edge = points_on_boundary(pos[near, :2], b.footprint, COORD_TOL)
        for n, k in enumerate(near):
            if (inside[n] or on_edge[n]) and k not in hits:
                hits[int(k)] = (b, bool(inside[n]), bool(on_edge[n]))
    if hits:
        k = min(hits)
        b, inside_k, on_edge_k = hits[k]
        p = ues[k].position
        raise ctx.fail(f"ues[{k}] (id {_short(ues[k].id)}): position",
                       f"({p[0]:g}, {p[1]:g}, {p[2]:g}) is "
                       f"{'inside' if inside_k and not on_edge_k else 'on the wall of'} "
                       f"building {_short(b.id)}; move the UE outside its footprint or above "
                       f"its roof ({b.height:g} m)")


def _check_unique(ctx: _Ctx, kind: str, ids: list[str]) -> None:
    seen: dict[str, int] = {}
    for i, x in enumerate(ids):
        if x in seen:
            raise ctx.fail(f"{kind}[{i}] (id {_short(x)})",
                           f"duplicates the id of {kind}[{seen[x]}]; give each a unique id")
        seen[x] = i


def load_scene(path_or_dict: str | Path | Mapping[str, Any],
               source: str | None = None) -> Scene:
    """Read a ``vtopa-scene/1`` scene from a JSON file or a dict, validated.

    ``source`` names the scene in error messages (defaults to the path, or
    ``<scene>`` for a dict).  Raises :class:`SceneError`.
    """
    path: str | None = None
    if isinstance(path_or_dict, Mapping):
        data = path_or_dict
        label = source or "<scene>"
        if nesting_depth(data) > MAX_NESTING:
            raise SceneError(f"{label}: nested more than {MAX_NESTING} levels deep; a scene "
                             "needs a handful")
    else:
        path = str(path_or_dict)
        label = source or path
        data = read_json(path, "scene", SceneError, label=label)
    ctx = _Ctx(label)
    if not isinstance(data, Mapping):
        raise ctx.fail("top level", f"expected a JSON object, got {type(data).__name__}")
    fmt = data.get("format")
    if fmt != FORMAT:
        raise ctx.fail("format", f"unknown format {_short(fmt)}; this reader knows {FORMAT!r} "
                                 f'(add "format": "{FORMAT}" if the file follows it)')
    _check_fields(ctx, "", data, "scene")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ctx.fail("name", f"expected a string, got {_short(name)}")
    note = data.get("note")
    if note is not None and not isinstance(note, str):
        raise ctx.fail("note", f"expected a string, got {_short(note)}")
    venue = _venue(ctx, data.get("venue"))
    raw_b = data.get("buildings")
    if not isinstance(raw_b, list):
        raise ctx.fail("buildings", "expected a list of buildings (may be empty: [])")
    _check_count(ctx, "buildings", len(raw_b), "buildings", "buildings")
    buildings = [_building(ctx, i, b, venue) for i, b in enumerate(raw_b)]
    _check_unique(ctx, "buildings", [b.id for b in buildings])
    raw_u = data.get("ues")
    if not isinstance(raw_u, list) or not raw_u:
        raise ctx.fail("ues", "expected a non-empty list of UEs")
    _check_count(ctx, "ues", len(raw_u), "ues", "UEs")
    ues = [_ue(ctx, i, u, venue) for i, u in enumerate(raw_u)]
    _check_ues_outside(ctx, ues, buildings)
    _check_unique(ctx, "ues", [u.id for u in ues])
    extra = {k: v for k, v in data.items() if k not in ("format", "name", "note", "venue",
                                                        "buildings", "ues")}
    return Scene(name=name, venue=venue, buildings=buildings, ues=ues,
                 source=path, note=note, extra=extra)

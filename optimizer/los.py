"""Line of sight: Moller-Trumbore segment-triangle tests, vectorised, with a broad phase.

Reading taken (the paper's, and the one the ns-3 simulator must share): a
UAV-UE segment is blocked iff it *crosses* a wall or a roof, i.e. passes
through a face at a point at least ``EDGE_TOL`` metres inside the face's
outline, not parallel to it, and not within ``END_TOL`` of the segment's
ends.  So a segment that grazes a roof edge, touches a building corner,
runs along a wall or over a roof (in its plane), or ends on a surface, is
LoS.  The triangulation's own diagonals (inside a wall quad or a roof) are
not outlines: a hit on one counts, found by :func:`mesh_info`, which marks
an edge shared by two coplanar triangles as internal.

A segment that enters and leaves a prism only through edges or corners
(touching no face inside its outline, e.g. exactly from one corner of a box
to the opposite one) is caught by a second look: when a segment touches a
building's outline (within ``EDGE_TOL``) at two or more distinct points and
crosses no face, the midpoint between consecutive touches is tested for
lying inside the prism by more than ``EDGE_TOL``.  Together: blocked iff the
segment passes through the interior of a prism, deeper than ``EDGE_TOL``.

Broad phase: triangles are grouped into connected components (one per
building), and a segment is tested against a group only if it meets the
group's bounding box (slab test, box grown by ``BOX_TOL``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

#: All tolerances of the LoS test, in one place.
#: EDGE_TOL: metres; a crossing closer than this to a face's outline is a graze.
EDGE_TOL = 1e-7
#: PARALLEL_TOL: |cos| of the angle between segment and face normal below which
#: the segment runs along the face (no crossing).
PARALLEL_TOL = 1e-12
#: END_TOL: fraction of the segment at either end where touching a face does not count.
END_TOL = 1e-9
#: BOX_TOL: metres the broad-phase boxes are grown by (conservative).
BOX_TOL = 1e-6
#: VERTEX_KEY: metres; vertices closer than this are the same vertex for mesh_info.
VERTEX_KEY = 1e-7
#: Work arrays hold at most this many segment-triangle pairs at a time.
CHUNK_PAIRS = 1 << 20

#: Segment-triangle tests done since import (the benchmark reads this).
COUNTERS = {"pairs": 0}


@dataclass(frozen=True)
class MeshInfo:
    """What the exact test needs beyond the raw triangles (built once per mesh).

    v0, e1, e2 : (t, 3) float; margins : (t, 3) float, barycentric margins for
    (u, v, w) (positive on face outlines, negative on internal diagonals);
    groups : list of (t_g,) int triangle indices; boxes : (G, 2, 3) float;
    roofs : per group, the indices of its flat top triangles; zlo, zhi : (G,)
    float, the group's floor and roof heights.
    """

    v0: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    nrm: np.ndarray
    margins: np.ndarray
    groups: list
    boxes: np.ndarray
    roofs: list
    zlo: np.ndarray
    zhi: np.ndarray


_CACHE: dict[bytes, MeshInfo] = {}


def _key(p: np.ndarray) -> tuple:
    return tuple(np.round(p / VERTEX_KEY).astype(np.int64).tolist())


def mesh_info(triangles: np.ndarray) -> MeshInfo:
    """Precompute edges, margins, internal diagonals and groups of ``triangles`` (t, 3, 3)."""
    tris = np.ascontiguousarray(triangles, dtype=float).reshape(-1, 3, 3)
    h = hashlib.sha1(tris.tobytes()).digest()
    if h in _CACHE:
        return _CACHE[h]
    v0, v1, v2 = tris[:, 0], tris[:, 1], tris[:, 2]
    e1, e2 = v1 - v0, v2 - v0
    nrm = np.cross(e1, e2)
    area2 = np.linalg.norm(nrm, axis=1)
    unit = nrm / np.maximum(area2, 1e-300)[:, None]
    # Opposite-edge lengths: u=0 is edge v0-v2, v=0 edge v0-v1, w=0 edge v1-v2.
    lens = np.stack([np.linalg.norm(v2 - v0, axis=1), np.linalg.norm(v1 - v0, axis=1),
                     np.linalg.norm(v2 - v1, axis=1)], axis=1)
    heights = area2[:, None] / np.maximum(lens, 1e-300)
    internal = np.zeros((len(tris), 3), bool)
    vkeys = [[_key(p) for p in t] for t in tris]
    edge_of = {0: (0, 2), 1: (0, 1), 2: (1, 2)}
    owners: dict[tuple, list[tuple[int, int]]] = {}
    for i, ks in enumerate(vkeys):
        for slot, (a, b) in edge_of.items():
            owners.setdefault(tuple(sorted((ks[a], ks[b]))), []).append((i, slot))
    for lst in owners.values():
        if len(lst) == 2:
            (i, si), (j, sj) = lst
            coplanar = (np.linalg.norm(np.cross(unit[i], unit[j])) < 1e-9
                        and abs(np.dot(unit[i], v0[j] - v0[i])) < 1e-9)
            if coplanar:
                internal[i, si] = internal[j, sj] = True
    margins = np.where(internal, -1.0, 1.0) * EDGE_TOL / np.maximum(heights, 1e-300)
    # Connected components over shared vertices (union-find).
    parent = list(range(len(tris)))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    first: dict[tuple, int] = {}
    for i, ks in enumerate(vkeys):
        for k in ks:
            if k in first:
                ra, rb = find(i), find(first[k])
                if ra != rb:
                    parent[ra] = rb
            else:
                first[k] = i
    roots: dict[int, list[int]] = {}
    for i in range(len(tris)):
        roots.setdefault(find(i), []).append(i)
    groups = [np.array(v, dtype=int) for v in roots.values()]
    boxes = (np.array([[tris[g].reshape(-1, 3).min(0), tris[g].reshape(-1, 3).max(0)]
                       for g in groups]).reshape(-1, 2, 3)
             + np.array([-BOX_TOL, BOX_TOL])[None, :, None])
    zlo = np.array([tris[g][..., 2].min() for g in groups])
    zhi = np.array([tris[g][..., 2].max() for g in groups])
    roofs = [g[np.all(np.abs(tris[g][..., 2] - zhi[k]) <= VERTEX_KEY, axis=1)]
             for k, g in enumerate(groups)]
    info = MeshInfo(v0=v0, e1=e1, e2=e2, nrm=nrm, margins=margins, groups=groups, boxes=boxes,
                    roofs=roofs, zlo=zlo, zhi=zhi)
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[h] = info
    return info


def _nonzero(d: np.ndarray) -> np.ndarray:
    """Direction components below TINY in size replaced by +-TINY (no inf, no 0 * inf)."""
    return np.where(np.abs(d) < TINY, np.where(d < 0, -TINY, TINY), d)


#: Below this many UAV-UE pairs, :func:`line_of_sight` tests all pairs in one pass
#: (measured on porto: 3-6x faster for 30-100 positions, slower from about 300).
SMALL_BATCH_PAIRS = 2048

#: Stand-in for a (near) zero direction component in the slab test: 1 / TINY times
#: any coordinate difference stays finite.
TINY = 1e-200


def segments_hit_boxes(a: np.ndarray, b: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(s, G) bool: segment a->b (s, 3) meets closed box g (G, 2, 3) (slab test)."""
    inv = 1.0 / _nonzero(b - a)[:, None, :]
    t0 = (boxes[None, :, 0, :] - a[:, None, :]) * inv
    t1 = (boxes[None, :, 1, :] - a[:, None, :]) * inv
    lo = np.maximum(np.minimum(t0, t1).max(axis=2), 0.0)
    hi = np.minimum(np.maximum(t0, t1).min(axis=2), 1.0)
    return lo <= hi


def _box_from_origin(o: np.ndarray, inv: np.ndarray, box: np.ndarray) -> np.ndarray:
    """(s,) bool: segments o -> o + d (inv = 1 / d, (s, 3)) meet the closed box (2, 3)."""
    lo = np.zeros(len(inv))
    hi = np.ones(len(inv))
    for k in range(3):
        t0 = (box[0, k] - o[k]) * inv[:, k]
        t1 = (box[1, k] - o[k]) * inv[:, k]
        lo = np.maximum(lo, np.minimum(t0, t1))
        hi = np.minimum(hi, np.maximum(t0, t1))
    return lo <= hi


def _inside_prism(p: np.ndarray, info: MeshInfo, g: int) -> bool:
    """Point p (3,) lies inside prism group g by more than EDGE_TOL (roof footprint, heights)."""
    if not info.zlo[g] + EDGE_TOL < p[2] < info.zhi[g] - EDGE_TOL:
        return False
    for i in info.roofs[g]:
        v0, e1, e2 = info.v0[i, :2], info.e1[i, :2], info.e2[i, :2]
        det = e1[0] * e2[1] - e1[1] * e2[0]
        if det == 0.0:
            continue
        w = p[:2] - v0
        u = (w[0] * e2[1] - w[1] * e2[0]) / det
        v = (e1[0] * w[1] - e1[1] * w[0]) / det
        m = info.margins[i]
        if u >= m[0] and v >= m[1] and 1.0 - u - v >= m[2]:
            return True
    return False


def _through_edges(a: np.ndarray, d: np.ndarray, t: np.ndarray, touch: np.ndarray,
                   info: MeshInfo, g: int) -> np.ndarray:
    """(k,) bool: rows that touch the outline at >= 2 points and pass inside between them.

    a, d : (k, 3) segment starts and directions; t, touch : (k, t_g) hit parameters and
    the pairs that touch a face within EDGE_TOL of its outline.
    """
    out = np.zeros(len(a), bool)
    for r in range(len(a)):
        ts = np.unique(t[r, touch[r]])
        if len(ts) < 2:
            continue
        for t0, t1 in zip(ts[:-1], ts[1:]):
            if t1 - t0 > END_TOL and _inside_prism(a[r] + 0.5 * (t0 + t1) * d[r], info, g):
                out[r] = True
                break
    return out


def _mt_any(a: np.ndarray, d: np.ndarray, info: MeshInfo, g: int) -> np.ndarray:
    """(s,) bool: segment a + t d, t in (0, 1), passes through prism group g (general).

    Moller-Trumbore written out per component on (s, t) arrays (np.cross on
    stacked vectors is slow).
    """
    tri = info.groups[g]
    v0, e1, e2 = info.v0[tri], info.e1[tri], info.e2[tri]
    nn, mg = np.linalg.norm(info.nrm[tri], axis=1), info.margins[tri]
    e1x, e1y, e1z = (e1[:, k][None, :] for k in range(3))
    e2x, e2y, e2z = (e2[:, k][None, :] for k in range(3))
    out = np.zeros(len(a), bool)
    step = max(1, CHUNK_PAIRS // max(1, len(tri)))
    for s0 in range(0, len(a), step):
        A, D = a[s0:s0 + step], d[s0:s0 + step]
        COUNTERS["pairs"] += A.shape[0] * len(tri)
        dx, dy, dz = (D[:, k][:, None] for k in range(3))
        px = dy * e2z - dz * e2y                       # pvec = d x e2
        py = dz * e2x - dx * e2z
        pz = dx * e2y - dy * e2x
        det = e1x * px + e1y * py + e1z * pz
        dlen = np.sqrt(np.einsum("sk,sk->s", D, D))[:, None]
        along = np.abs(det) <= PARALLEL_TOL * dlen * nn[None]
        tx, ty, tz = (A[:, k][:, None] - v0[:, k][None, :] for k in range(3))
        qx = ty * e1z - tz * e1y                       # qvec = tvec x e1
        qy = tz * e1x - tx * e1z
        qz = tx * e1y - ty * e1x
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            u = (tx * px + ty * py + tz * pz) * inv
            v = (dx * qx + dy * qy + dz * qz) * inv
            t = (e2x * qx + e2y * qy + e2z * qz) * inv
            hit, touch = _classify(u, v, t, along, mg)
        out[s0:s0 + step] = _decide(hit, touch, A, D, t, info, g)
    return out


def _classify(u: np.ndarray, v: np.ndarray, t: np.ndarray, along: np.ndarray,
              mg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, t) crossings (inside a face by EDGE_TOL) and touches (within EDGE_TOL of an outline)."""
    w = 1.0 - u - v
    mid = ~along & (t > END_TOL) & (t < 1.0 - END_TOL)
    am = np.abs(mg)
    near = mid & (u >= -am[None, :, 0]) & (v >= -am[None, :, 1]) & (w >= -am[None, :, 2])
    hit = near & (u >= mg[None, :, 0]) & (v >= mg[None, :, 1]) & (w >= mg[None, :, 2])
    return hit, near & ~hit


def _decide(hit: np.ndarray, touch: np.ndarray, a: np.ndarray, d: np.ndarray, t: np.ndarray,
            info: MeshInfo, g: int) -> np.ndarray:
    """(s,) bool blocked: a crossing, or (rare) touches with the interior between them."""
    out = hit.any(axis=1)
    rows = np.flatnonzero(~out & (np.count_nonzero(touch, axis=1) >= 2))
    if rows.size:
        aa = np.broadcast_to(a, (len(out), 3))[rows] if a.ndim == 1 else a[rows]
        out[rows] = _through_edges(aa, d[rows], t[rows], touch[rows], info, g)
    return out


def _mt_from_origin(o: np.ndarray, d: np.ndarray, info: MeshInfo, g: int) -> np.ndarray:
    """(s,) bool: as :func:`_mt_any` for segments sharing the origin ``o`` (3,).

    With a fixed origin every Moller-Trumbore quantity is a dot product of the
    direction d with a per-triangle constant vector (scalar triple products),
    so the whole test is three (s, 3) @ (3, t) matrix products.
    """
    tri = info.groups[g]
    v0, e1, e2 = info.v0[tri], info.e1[tri], info.e2[tri]
    nn, mg = np.linalg.norm(info.nrm[tri], axis=1), info.margins[tri]
    tvec = o[None, :] - v0
    qvec = np.cross(tvec, e1)
    c_det = np.cross(e2, e1).T.copy()          # det = d . (e2 x e1)
    c_u = np.cross(e2, tvec).T.copy()          # u det = d . (e2 x tvec)
    c_v = qvec.T.copy()                        # v det = d . qvec
    t_num = np.einsum("gk,gk->g", e2, qvec)    # t det = e2 . qvec
    out = np.zeros(len(d), bool)
    step = max(1, CHUNK_PAIRS // max(1, len(tri)))
    for s0 in range(0, len(d), step):
        D = d[s0:s0 + step]
        COUNTERS["pairs"] += D.shape[0] * len(tri)
        det = D @ c_det
        dlen = np.sqrt(np.einsum("sk,sk->s", D, D))
        along = np.abs(det) <= PARALLEL_TOL * dlen[:, None] * nn[None]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            u = (D @ c_u) * inv
            v = (D @ c_v) * inv
            t = np.broadcast_to(t_num[None, :] * inv, u.shape)
            hit, touch = _classify(u, v, t, along, mg)
        out[s0:s0 + step] = _decide(hit, touch, o, D, t, info, g)
    return out


def segments_blocked(a: np.ndarray, b: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(s,) bool: segment a[i] -> b[i] (both (s, 3)) crosses a wall or roof (True = NLoS)."""
    a = np.asarray(a, float).reshape(-1, 3)
    b = np.asarray(b, float).reshape(-1, 3)
    blocked = np.zeros(len(a), bool)
    if len(triangles) == 0 or len(a) == 0:
        return blocked
    info = mesh_info(triangles)
    d = b - a
    step = max(1, CHUNK_PAIRS // max(1, len(info.groups)))
    for s0 in range(0, len(a), step):
        sl = slice(s0, s0 + step)
        near = segments_hit_boxes(a[sl], b[sl], info.boxes)
        for g, tri in enumerate(info.groups):
            idx = np.flatnonzero(near[:, g] & ~blocked[sl])
            if idx.size:
                idx += s0
                blocked[idx] |= _mt_any(a[idx], d[idx], info, g)
    return blocked


def blocked_from_origin(origin: np.ndarray, ends: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(s,) bool: segment origin (3,) -> ends[i] (s, 3) crosses a wall or roof."""
    o = np.asarray(origin, float).reshape(3)
    ends = np.asarray(ends, float).reshape(-1, 3)
    blocked = np.zeros(len(ends), bool)
    if len(triangles) == 0 or len(ends) == 0:
        return blocked
    info = mesh_info(triangles)
    d = ends - o[None, :]
    inv = 1.0 / _nonzero(d)
    for g, tri in enumerate(info.groups):
        idx = np.flatnonzero(_box_from_origin(o, inv, info.boxes[g]) & ~blocked)
        if idx.size:
            blocked[idx] |= _mt_from_origin(o, d[idx], info, g)
    return blocked


def line_of_sight(uav_positions: np.ndarray, ue_positions: np.ndarray,
                  triangles: np.ndarray) -> np.ndarray:
    """(m, n) bool, True = LoS, for every UAV position (m, 3) and UE (n, 3).

    triangles : (t, 3, 3) float, e.g. :func:`optimizer.geometry.scene_triangles`.
    """
    uav = np.asarray(uav_positions, float).reshape(-1, 3)
    ue = np.asarray(ue_positions, float).reshape(-1, 3)
    m, n = len(uav), len(ue)
    out = np.ones((m, n), bool)
    if m == 0 or n == 0 or len(triangles) == 0:
        return out
    if m * n <= SMALL_BATCH_PAIRS:
        # a few positions (a PSO iteration): one pass over all pairs beats the
        # per-origin passes, whose set-up per origin and prism dominates here
        a = np.repeat(uav, n, axis=0)
        b = np.tile(ue, (m, 1))
        return ~segments_blocked(a, b, triangles).reshape(m, n)
    # LoS is symmetric: put the shared origin on the shorter side.
    if n <= m:
        for j in range(n):
            out[:, j] = ~blocked_from_origin(ue[j], uav, triangles)
    else:
        for i in range(m):
            out[i, :] = ~blocked_from_origin(uav[i], ue, triangles)
    return out

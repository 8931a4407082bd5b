"""Rectilinear regularisation of a building outline.

The snapped outline follows the image evidence edge by edge, and where that
evidence is weak (a dark roof over its own shadow, a car at the wall) an
edge comes out a few degrees off, or the rough polygon keeps a short
diagonal across a corner.  Most buildings are rectilinear: when most of an
outline's length already lies within ``TOL_DEG`` of two perpendicular
directions, those edges are turned onto them about their midpoints (a line
fitted to the edge at that direction passes through its midpoint), short
diagonals between two perpendicular edges are dropped (the corner comes
back), and collinear neighbours a few decimetres apart (with the jog between
them) become one edge.
Edges far from both directions stay as they are, and an outline that would
change too much (area, vertex shift) or stop being simple is left alone: a
building that is not rectilinear keeps the outline its evidence gave.

Before that, spikes go (``without_spikes``): a sharp convex corner between
two short edges, where the roof mask ran out along a car or a shadow by the
wall (raster low sun 704: a 4 m spike over a car at the wall, 1.6 points of
LoS agreement).
"""
from __future__ import annotations

import numpy as np

from .geometry import area, is_simple, line_intersection

#: an edge this close (deg) to the outline's dominant directions is turned onto them
TOL_DEG = 12.0
#: ... when such edges make up this share of the outline's length
MIN_SHARE = 0.6
#: neighbouring edges on the same direction less than this apart (m) merge
MERGE_M = 0.6
#: an off-direction edge at most this long (m) between two perpendicular ones is a cut corner
CHAMFER_M = 2.0
#: the result is refused if its area changes by more than this share ...
MAX_AREA_CHANGE = 0.15
#: ... or a vertex lands farther than this (m) from every old one
MAX_SHIFT_M = 3.0
#: a convex corner sharper than this (deg) between two edges no longer than
#: SPIKE_EDGE_M is a spike: none of the 234 true buildings behind the
#: development sets has a corner under 60 deg, while their extracted outlines
#: had 13 such spikes (a true acute corner has long edges)
SPIKE_ANGLE_DEG = 60.0
SPIKE_EDGE_M = 6.5
#: ... and it is cut off only if that changes the area by less than this share
SPIKE_MAX_AREA = 0.1


def _wrap90(deg: np.ndarray | float) -> np.ndarray | float:
    """Angle folded into [-45, 45) degrees: the deviation from the nearest axis."""
    return (np.asarray(deg) + 45.0) % 90.0 - 45.0


def dominant_direction(poly: np.ndarray, tol_deg: float = TOL_DEG) -> float:
    """The outline's main direction (deg, modulo 90): length-weighted mean of 4 x the
    edge angles, so perpendicular edges vote for the same direction; then moved
    by the length-weighted median deviation of the edges within ``tol_deg`` of
    it (one edge a few degrees off, or a cut corner's diagonal, would pull a
    mean)."""
    return _direction(*_edge_lengths_angles(np.asarray(poly, float)), tol_deg)


def _edge_lengths_angles(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each edge's length and direction (deg) of a closed outline."""
    e = np.roll(p, -1, axis=0) - p
    return np.hypot(*e.T), np.degrees(np.arctan2(e[:, 1], e[:, 0]))


def _direction(weight: np.ndarray, angle: np.ndarray, tol_deg: float) -> float:
    """``dominant_direction`` from the edges' lengths and angles."""
    alpha = float(np.degrees(np.angle(np.sum(weight * np.exp(4j * np.radians(angle))))) / 4.0)
    dev = _wrap90(angle - alpha)
    near = np.abs(dev) <= tol_deg
    if near.any():
        order = np.argsort(dev[near])
        cum = np.cumsum(weight[near][order])
        alpha += float(dev[near][order][np.searchsorted(cum, 0.5 * cum[-1])])
    return alpha


def rectify_outline(poly: np.ndarray, scale: float = 1.0, tol_deg: float = TOL_DEG,
                    merge_m: float = MERGE_M, chamfer_m: float = CHAMFER_M) -> np.ndarray:
    """The outline (k, 2) regularised (see the module docstring), or ``poly`` unchanged.

    scale: metres per unit of ``poly`` (1 for world metres, the GSD for
    top-view pixels); the module's distances are in metres.
    """
    p = np.asarray(poly, float)[:, :2]
    if len(p) < 4:
        return p
    e = np.roll(p, -1, axis=0) - p
    length, angle = _edge_lengths_angles(p)
    if np.any(length <= 0):
        return p
    alpha = _direction(length, angle, tol_deg)
    dev = _wrap90(angle - alpha)
    on = np.abs(dev) <= tol_deg
    if length[on].sum() < MIN_SHARE * length.sum():
        return p
    # lines: [point, unit direction, axis (0, 1; None off-direction), length]
    lines = []
    for i in range(len(p)):
        mid = p[i] + 0.5 * e[i]
        if on[i]:
            a = np.radians(angle[i] - dev[i])
            axis = int(round(((angle[i] - dev[i] - alpha) % 180.0) / 90.0)) % 2
            lines.append([mid, np.array([np.cos(a), np.sin(a)]), axis, length[i]])
        else:
            lines.append([mid, e[i] / length[i], None, length[i]])
    lines = _without_cut_corners(lines, chamfer_m / scale, merge_m / scale)
    lines = _merged(lines, merge_m / scale)
    if lines is None or len(lines) < 3:
        return p
    out = []
    for i in range(len(lines)):
        a, b = lines[i - 1], lines[i]
        x = line_intersection(a[0], a[1], b[0], b[1])
        if x is None:
            return p
        out.append(x)
    out = np.array(out)
    before, after = abs(area(p)), abs(area(out))
    if not is_simple(out) or abs(after - before) > MAX_AREA_CHANGE * before:
        return p
    shift = np.min(np.linalg.norm(out[:, None] - p[None], axis=2), axis=1).max()
    return out if shift * scale <= MAX_SHIFT_M else p


def without_spikes(poly: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """The outline (k, 2) without its spikes (SPIKE_ANGLE_DEG, SPIKE_EDGE_M), one at a
    time, sharpest first; scale: metres per unit of ``poly``."""
    p = np.asarray(poly, float)[:, :2]
    while len(p) > 4:
        a, c = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)
        u, w = a - p, c - p
        lu, lw = np.hypot(*u.T), np.hypot(*w.T)
        cos = np.einsum("ij,ij->i", u, w) / np.maximum(lu * lw, 1e-12)
        turn = (p[:, 0] - a[:, 0]) * (c[:, 1] - p[:, 1]) - (p[:, 1] - a[:, 1]) * (c[:, 0] - p[:, 0])
        convex = np.sign(turn) == np.sign(area(p))
        spike = convex & (cos > np.cos(np.radians(SPIKE_ANGLE_DEG))) \
            & (np.maximum(lu, lw) * scale <= SPIKE_EDGE_M)
        cut = None
        for i in np.argsort(-cos):
            if not spike[i]:
                break
            q = np.delete(p, i, axis=0)
            if is_simple(q) and abs(abs(area(q)) - abs(area(p))) < SPIKE_MAX_AREA * abs(area(p)):
                cut = q
                break
        if cut is None:
            return p
        p = cut
    return p


def _without_cut_corners(lines: list, chamfer: float, jog: float) -> list:
    """Drop short off-direction edges that join two perpendicular on-direction ones
    (a cut corner), and edges shorter than ``jog`` between two on the same direction
    (a jog, which ``_merged`` then closes)."""
    changed = True
    while changed and len(lines) > 4:
        changed = False
        for i in range(len(lines)):
            a, b, c = lines[i - 1], lines[i], lines[(i + 1) % len(lines)]
            ends_on = a[2] is not None and c[2] is not None
            cut = b[2] is None and b[3] <= chamfer and ends_on and a[2] != c[2]
            jogged = b[3] < jog and ends_on and a[2] == c[2] and b[2] != a[2]
            if cut or jogged:
                lines.pop(i)
                changed = True
                break
    return lines


def _merged(lines: list, merge: float) -> list | None:
    """Neighbours on the same direction merged into one line (length-weighted); None
    when two of them are farther apart than ``merge`` (a step this rule cannot draw)."""
    changed = True
    while changed and len(lines) > 3:
        changed = False
        for i in range(len(lines)):
            j = (i + 1) % len(lines)
            a, b = lines[i], lines[j]
            if a[2] is None or a[2] != b[2]:
                continue
            normal = np.array([-a[1][1], a[1][0]])
            if abs(np.dot(b[0] - a[0], normal)) >= merge:
                return None
            w = a[3] + b[3]
            lines[i] = [(a[0] * a[3] + b[0] * b[3]) / w, a[1], a[2], w]
            lines.pop(j)
            changed = True
            break
    return lines

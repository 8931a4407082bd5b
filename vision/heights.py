"""Building heights from the oblique views: vertical edges, as in the paper.

Per oblique view: grayscale, Sobel in x (vertical edges), normalisation,
probabilistic Hough transform for line segments, near-vertical segments
kept.  Under the parallel camera a building corner's vertical edge is the
image column above the corner's ground point, of length h cos(e) / gsd; so a
segment standing on a corner's foot measures that corner's height.  One
estimate per view (median over its corners); the views combined by the
median, their standard deviation reported.  Implausible measurements are
filtered: outside [MIN_HEIGHT_M, venue top], or far from the plane-sweep
height of the same roof (a shadow line, a lamp post, a roof edge seen
end-on).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .camera import OrthoCamera
from .geometry import ccw, outward_normals

MIN_HEIGHT_M = 2.5
U_TOL_PX = 1.0            # segment column within this of the corner's column
FOOT_TOL_M = 2.2          # a parked car may hide this much of the foot
GAP_PX = 4                # collinear segments closer than this form one edge
MIN_LINE_M = 2.0          # shortest vertical edge considered
END_ON_DEG = 25.0         # walls whose image is this close to vertical are skipped
SMOOTH_V_PX = 2.5          # vertical smoothing before the Sobel operator
EDGE_PERCENTILE = 93.0    # Sobel responses above this percentile are edges
AGREE_M = 2.0             # |edge height - plane-sweep height| allowed ...
AGREE_FRAC = 0.1          # ... or this fraction of the height, whichever is larger


@dataclass
class ViewLines:
    """Near-vertical Hough segments of one oblique view: (n, 4) u_top, v_top, u_bot, v_bot."""

    cam: OrthoCamera
    segments: np.ndarray
    edges: np.ndarray          # normalised |Sobel x| image, uint8
    thin: np.ndarray           # bool, one-pixel-wide vertical edges (NMS in x)
    raw: np.ndarray            # float, |Sobel x| without vertical smoothing


@dataclass
class HeightEstimate:
    height_m: float
    std_m: float
    per_view_m: list[float | None]
    corners_used: int
    method: str                # "edges" (paper) or "stereo" (fallback)
    lines: list[list[tuple]] = field(default_factory=list)   # per view: (u, v_top, v_bot, h)


def vertical_lines(img: np.ndarray, cam: OrthoCamera) -> ViewLines:
    """Sobel-x, normalise, threshold, HoughLinesP; keep near-vertical segments."""
    g = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(np.float32)
    unsmoothed = np.abs(cv2.Sobel(cv2.GaussianBlur(g, (0, 0), 0.7), cv2.CV_32F, 1, 0, ksize=3))
    # smoothing along the columns keeps long vertical edges and averages
    # texture and noise away
    g = cv2.GaussianBlur(g, (0, 0), sigmaX=0.7, sigmaY=SMOOTH_V_PX)
    sx = np.abs(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3))
    norm = cv2.normalize(sx, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    thr = max(12.0, float(np.percentile(norm, EDGE_PERCENTILE)))
    # thin to one pixel: keep horizontal maxima of the response (edge NMS)
    left = np.pad(norm, ((0, 0), (1, 0)), mode="edge")[:, :-1]
    right = np.pad(norm, ((0, 0), (0, 1)), mode="edge")[:, 1:]
    thin = (norm > thr) & (norm >= left) & (norm > right)
    # a sub-pixel edge zig-zags between two columns: a 3-pixel band holds it
    binary = cv2.dilate(thin.astype(np.uint8), np.ones((1, 3), np.uint8)) * 255
    min_len = max(int(MIN_LINE_M * np.cos(np.radians(cam.elevation_deg)) / cam.gsd_m), 5)
    raw = cv2.HoughLinesP(binary, 1, np.pi / 180, threshold=max(min_len, 8),
                          minLineLength=min_len, maxLineGap=4)
    segs = np.zeros((0, 4))
    if raw is not None:
        s = raw[:, 0, :].astype(float) + 0.5
        dx, dy = s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
        vert = np.abs(dx) <= 0.06 * np.abs(dy)
        s = s[vert]
        top_first = s[:, 1] <= s[:, 3]
        segs = np.where(top_first[:, None], s, s[:, [2, 3, 0, 1]])
    return ViewLines(cam, segs, norm, thin, unsmoothed)


def _corner_height(vl: ViewLines, foot_uv: np.ndarray) -> tuple[float, float, float] | None:
    """Height (m) of the vertical edge standing on foot_uv, with its top and bottom v.

    The camera model fixes the line a corner's edge must lie on (theta = 0,
    rho = the foot's u), so the Hough accumulator is read at that one cell:
    the thinned edge pixels within U_TOL_PX of the column are traced upwards
    from the foot, bridging gaps of up to GAP_PX rows, and the traced segment
    must collect votes on at least 60 % of its rows.
    """
    cam = vl.cam
    h_img, w_img = vl.thin.shape
    c0 = int(np.floor(foot_uv[0] - 0.5 - U_TOL_PX + 0.5))
    c1 = int(np.floor(foot_uv[0] - 0.5 + U_TOL_PX + 0.5)) + 1
    c0, c1 = max(c0, 0), min(c1, w_img)
    if c1 <= c0:
        return None
    present = vl.thin[:, c0:c1].any(axis=1)
    px_per_m = np.cos(np.radians(cam.elevation_deg)) / cam.gsd_m
    foot_row = int(np.floor(foot_uv[1]))
    lo = max(int(np.floor(foot_uv[1] - FOOT_TOL_M * px_per_m)) - 1, 0)
    hi = min(foot_row + 2, h_img - 1)
    if hi <= lo:
        return None
    starts = np.nonzero(present[lo:hi + 1])[0]
    if len(starts) == 0:
        return None
    r0 = lo + int(starts[-1])
    last, gap, r = r0, 0, r0
    while r > 0:
        r -= 1
        if present[r]:
            last, gap = r, 0
        else:
            gap += 1
            if gap > GAP_PX:
                break
    length = r0 - last + 1
    if length < MIN_LINE_M * px_per_m or present[last:r0 + 1].mean() < 0.6:
        return None
    # the smoothing stretched the edge's ends: find the top on the raw response
    prof = vl.raw[:, c0:c1].max(axis=1)
    s2 = int(np.ceil(2 * SMOOTH_V_PX))
    body = float(np.median(prof[min(last + s2, r0):r0 + 1]))
    top = float(last) + 0.5          # the edge ends inside its last pixel row
    for r in range(max(last - 2, 0), min(last + 2 * s2, r0) + 1):
        if np.all(prof[r:min(last + 2 * s2, r0) + 1] >= 0.5 * body):
            top = float(r) + 0.5
            break
    return float((foot_uv[1] - top) / px_per_m), top, float(r0 + 1)


def estimate_height(footprint: np.ndarray, views: list[ViewLines], stereo_m: float | None,
                    z_max: float, end_on_deg: float = END_ON_DEG) -> HeightEstimate:
    """Median over views of the per-view median corner height, with the plane
    sweep's height as one more vote; see the module doc.  end_on_deg: a corner
    with a wall whose image is this close to vertical is skipped in that view."""
    fp = ccw(np.asarray(footprint, float))
    normals = outward_normals(fp)
    k = len(fp)
    per_view: list[float | None] = []
    lines_all = []
    used = 0
    for vl in views:
        cam = vl.cam
        h_dir = cam.horizontal
        feet = cam.project(np.column_stack([fp, np.zeros(k)]))
        tops = cam.project(np.column_stack([fp, np.ones(k)]))
        hs, lines = [], []
        for i in range(k):
            prev_n, next_n = normals[i - 1], normals[i]
            if not (np.dot(prev_n, h_dir) < 0 or np.dot(next_n, h_dir) < 0):
                continue                          # corner hidden behind its own walls
            end_on = False
            for j in ((i - 1) % k, (i + 1) % k):
                d = feet[j] - feet[i]
                ang = np.degrees(np.arctan2(abs(d[0]), abs(d[1]) + 1e-12))
                if ang < end_on_deg:
                    end_on = True
            if end_on or abs(tops[i][0] - feet[i][0]) > 1e-6:
                continue
            r = _corner_height(vl, feet[i])
            if r is None:
                continue
            h, vt, vb = r
            if not (MIN_HEIGHT_M <= h <= z_max):
                continue                          # implausible: below a car or above the venue
            if stereo_m is not None and abs(h - stereo_m) > max(AGREE_M, AGREE_FRAC * stereo_m):
                continue                          # implausible: not this roof's edge
            hs.append(h)
            lines.append((float(feet[i][0]), vt, float(feet[i][1]), h))
        lines_all.append(lines)
        if hs:
            per_view.append(float(np.median(hs)))
            used += len(hs)
        else:
            per_view.append(None)
    vals = np.array([v for v in per_view if v is not None])
    if len(vals) == 0:
        h = float(stereo_m) if stereo_m is not None else float("nan")
        return HeightEstimate(h, float("nan"), per_view, 0, "stereo", lines_all)
    # the plane sweep's roof height is one more, independent vote: a corner's
    # foot comes from the footprint, so a vertex 0.5 m off towards a camera
    # moves that view's edge height by 0.5 m; the median of views and sweep
    # keeps one such shift from deciding
    votes = vals if stereo_m is None or not np.isfinite(stereo_m) else np.append(vals, stereo_m)
    return HeightEstimate(float(np.median(votes)), float(np.std(vals)), per_view, used,
                          "edges", lines_all)

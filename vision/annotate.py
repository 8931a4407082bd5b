"""Figures of an extraction, like the paper's Figs. 3 and 4.

* ``annotated_top``: the top view with the footprints, their heights, and a
  box per vehicle labelled with its number and confidence.
* ``annotated_heights``: the oblique views with the near-vertical Hough
  segments (thin) and the corner edges that measured each building (thick,
  labelled with the view's estimate): the paper's Fig. 4.
* ``map_2d``: a white canvas with the footprints, vertex coordinates and UE
  positions in metres (the paper's Fig. 3), y up as in the optimiser's top
  view, with a scale bar.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .extract import Extraction

FONT = cv2.FONT_HERSHEY_SIMPLEX


def label_point(poly: np.ndarray) -> np.ndarray:
    """A point well inside a (possibly non-convex) polygon, for its label."""
    from .geometry import point_polygon_distance, points_in_polygon
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 25), np.linspace(lo[1], hi[1], 25)),
                 -1).reshape(-1, 2)
    g = g[points_in_polygon(g, poly)]
    if len(g) == 0:
        return poly.mean(axis=0)
    return g[int(np.argmax(point_polygon_distance(g, poly)))]


def _upscale(img: np.ndarray, target: int = 1000) -> tuple[np.ndarray, float]:
    f = max(1.0, target / max(img.shape[:2]))
    out = cv2.resize(img, None, fx=f, fy=f, interpolation=cv2.INTER_CUBIC) if f > 1 else img.copy()
    return out, f


def _label(img, text, org, colour, scale=0.5):
    cv2.putText(img, text, org, FONT, scale, (255, 255, 255), 3, cv2.LINE_AA)
    cv2.putText(img, text, org, FONT, scale, colour, 1, cv2.LINE_AA)


def annotated_top(ex: Extraction) -> np.ndarray:
    """(H, W, 3) BGR image of the top view with footprints, heights and vehicle boxes."""
    img, f = _upscale(cv2.cvtColor(ex.images.top.image, cv2.COLOR_RGB2BGR))
    for i, (fp, b) in enumerate(zip(ex.footprints, ex.scene["buildings"])):
        pts = np.round(fp.polygon_px * f * 16).astype(np.int32)
        cv2.polylines(img, [pts], True, (0, 200, 255), 2, cv2.LINE_AA, shift=4)
        c = label_point(fp.polygon_px) * f
        h = b["top_corners"][0][2]
        _label(img, f"{b['id']} h={h:.1f} m", (int(c[0]) - 40, int(c[1])), (0, 90, 200), 0.55)
    for k, d in enumerate(ex.detections):
        pts = np.round(d.corners * f * 16).astype(np.int32)
        cv2.polylines(img, [pts], True, (0, 0, 255), 2, cv2.LINE_AA, shift=4)
        x, y = (d.corners.min(axis=0) * f).astype(int)
        _label(img, f"car {k + 1} {d.confidence:.2f}", (x, max(y - 4, 12)), (0, 0, 200), 0.45)
    return img


def annotated_heights(ex: Extraction) -> np.ndarray:
    """The oblique views side by side with the measuring vertical edges drawn."""
    tiles = []
    for j, (view, cam) in enumerate(zip(ex.images.obliques, ex.obl_cams)):
        img = cv2.cvtColor(view.image, cv2.COLOR_RGB2BGR).copy()
        if j < len(ex.view_lines):                 # all near-vertical Hough segments, thin
            for u0, v0, u1, v1 in ex.view_lines[j].segments:
                cv2.line(img, (int(u0), int(v0)), (int(u1), int(v1)), (255, 160, 0), 1)
        for b, he in zip(ex.scene["buildings"], ex.heights):
            lines = he.lines[j] if j < len(he.lines) else []
            for u, vt, vb, h in lines:
                cv2.line(img, (int(u), int(vt)), (int(u), int(vb)), (0, 0, 255), 2)
            if lines:
                u, vt = lines[0][0], lines[0][1]
                pv = he.per_view_m[j]
                txt = f"{b['id']} {pv:.1f} m" if pv is not None else f"{b['id']} -"
                _label(img, txt, (int(u) + 4, int(vt) + 12), (0, 0, 200), 0.45)
        _label(img, f"azimuth {cam.azimuth_deg:.0f}", (8, 20), (0, 0, 0), 0.6)
        tiles.append(img)
    hmax = max(t.shape[0] for t in tiles)
    tiles = [cv2.copyMakeBorder(t, 0, hmax - t.shape[0], 0, 4, cv2.BORDER_CONSTANT,
                                value=(255, 255, 255)) for t in tiles]
    return np.hstack(tiles)


def map_figure(ex: Extraction):
    """Fig. 3 as a matplotlib figure: the footprints with their vertex coordinates
    and heights and the UE positions, in metres, with a scale bar; y up as in
    the optimiser's top view (the default top view shows +y downwards, so the
    map is that photograph mirrored top to bottom)."""
    from harness import plotstyle
    plt = plotstyle.pyplot()
    venue = ex.scene["venue"]
    fig, ax = plt.subplots(figsize=(7, 7))
    for b in ex.scene["buildings"]:
        xy = np.array(b["bottom_corners"])[:, :2]
        ax.fill(xy[:, 0], xy[:, 1], facecolor="#cfd8e3", edgecolor="#1f4e79", lw=1.5)
        c = label_point(xy)
        ax.text(c[0], c[1], f"{b['id']}\n{b['top_corners'][0][2]:.1f} m", ha="center",
                va="center", fontsize=9, color="#1f4e79")
        for x, y in xy:
            ax.plot(x, y, "o", color="#1f4e79", ms=3)
            ax.annotate(f"({x:.1f}, {y:.1f})", (x, y), fontsize=6, color="#444",
                        xytext=(2, 2), textcoords="offset points")
    nlos = plotstyle.NLOS
    for u in ex.scene["ues"]:
        x, y = u["position"][:2]
        ax.plot(x, y, nlos["marker"], color=nlos["color"], mec="black", mew=0.5, ms=6)
        ax.annotate(f"{u['id']} ({x:.1f}, {y:.1f})", (x, y), fontsize=7, color=nlos["color"],
                    xytext=(4, -8), textcoords="offset points")
    ax.set_xlim(*venue["x"])
    ax.set_ylim(*venue["y"])                      # y up, as in the optimiser's top view
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    plotstyle.scale_bar(ax)
    ax.plot([], [], nlos["marker"], color=nlos["color"], mec="black", mew=0.5, label="UE")
    ax.fill([], [], facecolor="#cfd8e3", edgecolor="#1f4e79", label="building, roof height")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=2, frameon=False)
    ax.set_title(f"{ex.scene['name']}: the 2-D map (m)")
    return fig


def map_2d(ex: Extraction, path: str | Path) -> None:
    """Write :func:`map_figure` as a PNG to ``path``."""
    from harness import plotstyle
    plt = plotstyle.pyplot()
    fig = map_figure(ex)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def write_figures(ex: Extraction, annotated: str | Path, map_path: str | Path | None = None,
                  heights_path: str | Path | None = None) -> list[Path]:
    """Write the three figures; names derived from ``annotated`` when not given."""
    a = Path(annotated)
    map_path = Path(map_path) if map_path else a.with_name(a.stem + "_map.png")
    heights_path = Path(heights_path) if heights_path else a.with_name(a.stem + "_heights.png")
    a.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(a), annotated_top(ex))
    cv2.imwrite(str(heights_path), annotated_heights(ex))
    map_2d(ex, map_path)
    return [a, map_path, heights_path]

"""The top view of one UAV position as a small SVG: buildings, UEs, the UAV and
its link to each UE, solid for line of sight and dashed for none (so that the
two stay apart in grey-scale print too), y pointing up as in the optimiser's
figure.  With several UAVs (:func:`top_view_svg`'s ``uavs``) every UAV is a
star labelled with its index and channel, and each UE's link and marker take
its UAV's colour (still solid or dashed, circle or square, for LoS or NLoS).  Written by hand, not by matplotlib: a few kB per position, the same
bytes for the same input, and no fonts or images to embed."""

from __future__ import annotations

import math
from html import escape
from typing import Any, Sequence

from .plotstyle import LOS, NLOS

#: Drawing area (px) of the longer venue side, and the margins around it.
SIZE_PX = 360.0
MARGIN = {"left": 44.0, "right": 14.0, "top": 30.0, "bottom": 86.0}
LOS_COLOUR = LOS["color"]
NLOS_COLOUR = NLOS["color"]


def _nice_step(span: float) -> float:
    """A tick step of 1, 2 or 5 times a power of ten giving 4-8 ticks."""
    raw = span / 5.0
    power = 10.0 ** math.floor(math.log10(raw)) if raw > 0 else 1.0
    for factor in (1.0, 2.0, 5.0, 10.0):
        if raw <= factor * power:
            return factor * power
    return 10.0 * power


def _f(v: float) -> str:
    """A coordinate with at most one decimal (stable bytes for stable input)."""
    text = f"{v:.1f}"
    return text[:-2] if text.endswith(".0") else text


#: The colours of several UAVs (and their UEs), in order; then they repeat.
UAV_COLOURS = ("#1b9e77", "#7570b3", "#d95f02", "#e7298a", "#66a61e", "#a6761d")
#: A UE without a UAV (not associated) in a multi-UAV view.
NO_UAV_COLOUR = "#777777"


def top_view_svg(scene: dict[str, Any], uav: Sequence[float], ues: Sequence[dict[str, Any]],
                 title: str, uavs: Sequence[dict[str, Any]] | None = None) -> str:
    """The SVG document of one position.

    scene: a vtopa-scene/1 document (venue, buildings with bottom/top corners);
    uav: (x, y, z) in m; ues: dicts with ``id``, ``position`` (x, y, z) and ``los``
    (True, False, or None when no result says).  uavs: for several UAVs, dicts with
    ``position`` and ``channel``; each UE then has ``uav`` (the index of its UAV,
    None for none: drawn grey, without a link) and ``los`` to that UAV.
    """
    if uavs:
        return _multi_view(scene, uavs, ues, title)
    out, fx, fy, bottom = _frame(scene, title, 0.0)
    h = bottom - MARGIN["top"]

    def px(x: float) -> str:
        return _f(fx(x))

    def py(y: float) -> str:
        return _f(fy(y))

    ux, uy = float(uav[0]), float(uav[1])
    for u in ues:
        x, y = u["position"][0], u["position"][1]
        los = u.get("los")
        colour = "#777777" if los is None else LOS_COLOUR if los else NLOS_COLOUR
        dash = "" if los else ' stroke-dasharray="5 3"'
        out.append(f'<line x1="{px(ux)}" y1="{py(uy)}" x2="{px(x)}" y2="{py(y)}" stroke="{colour}" '
                   f'stroke-width="1.4"{dash}><title>{escape(str(u["id"]))}: '
                   f'{"unknown" if los is None else "LoS" if los else "NLoS"}</title></line>')
    for u in ues:
        x, y = u["position"][0], u["position"][1]
        los = u.get("los")
        colour = "#777777" if los is None else LOS_COLOUR if los else NLOS_COLOUR
        shape = (f'<circle cx="{px(x)}" cy="{py(y)}" r="4" fill="{colour}" stroke="black" stroke-width="0.6"/>'
                 if los or los is None else
                 f'<rect x="{_f(float(px(x)) - 3.5)}" y="{_f(float(py(y)) - 3.5)}" width="7" height="7" '
                 f'fill="{colour}" stroke="black" stroke-width="0.6"/>')
        out.append(shape + f'<text x="{_f(float(px(x)) + 6)}" y="{_f(float(py(y)) - 5)}">'
                   f'{escape(str(u["id"]))}</text>')
    star = _star(float(px(ux)), float(py(uy)), 9.0)
    out.append(f'<polygon points="{star}" fill="#f1a340" stroke="black" stroke-width="0.8"/>')
    # Legend under the axes: it covers nothing.
    ly = MARGIN["top"] + h + 46
    lx = MARGIN["left"]
    out.append(f'<line x1="{_f(lx)}" y1="{_f(ly)}" x2="{_f(lx + 24)}" y2="{_f(ly)}" stroke="{LOS_COLOUR}" '
               f'stroke-width="1.4"/><circle cx="{_f(lx + 24)}" cy="{_f(ly)}" r="4" fill="{LOS_COLOUR}" '
               f'stroke="black" stroke-width="0.6"/><text x="{_f(lx + 32)}" y="{_f(ly + 3)}">UE, line of sight</text>')
    lx2 = lx + 150
    out.append(f'<line x1="{_f(lx2)}" y1="{_f(ly)}" x2="{_f(lx2 + 24)}" y2="{_f(ly)}" stroke="{NLOS_COLOUR}" '
               f'stroke-width="1.4" stroke-dasharray="5 3"/><rect x="{_f(lx2 + 20.5)}" y="{_f(ly - 3.5)}" '
               f'width="7" height="7" fill="{NLOS_COLOUR}" stroke="black" stroke-width="0.6"/>'
               f'<text x="{_f(lx2 + 32)}" y="{_f(ly + 3)}">UE, no line of sight</text>')
    ly2 = ly + 18
    out.append(f'<polygon points="{_star(lx + 12, ly2, 7.0)}" fill="#f1a340" stroke="black" stroke-width="0.8"/>'
               f'<text x="{_f(lx + 32)}" y="{_f(ly2 + 3)}">UAV at ({", ".join(f"{c:g}" for c in uav)}) m</text>'
               f'<rect x="{_f(lx2 + 14)}" y="{_f(ly2 - 5)}" width="14" height="10" fill="#c8c8c8" stroke="#404040"/>'
               f'<text x="{_f(lx2 + 32)}" y="{_f(ly2 + 3)}">building, roof height</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def inside_point(corners: Sequence[Sequence[float]]) -> tuple[float, float]:
    """A point surely inside a (possibly non-convex) footprint, for its label:
    the centroid of its largest triangle, as the optimiser's figure does."""
    import numpy as np

    from optimizer.geometry import triangulate_polygon

    poly = np.asarray([c[:2] for c in corners], float)
    tri = poly[triangulate_polygon(poly)]
    areas = np.abs(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
    c = tri[int(np.argmax(areas))].mean(axis=0)
    return float(c[0]), float(c[1])


def _star(cx: float, cy: float, r: float) -> str:
    """The points of a five-pointed star centred on (cx, cy)."""
    pts = []
    for i in range(10):
        a = math.pi / 2 + i * math.pi / 5
        rr = r if i % 2 == 0 else r * 0.45
        pts.append(f"{_f(cx + rr * math.cos(a))},{_f(cy - rr * math.sin(a))}")
    return " ".join(pts)


def _frame(scene: dict[str, Any], title: str, extra_bottom: float):
    """The SVG's opening, axes and buildings, and the venue -> px mappings."""
    (x0, x1), (y0, y1) = scene["venue"]["x"], scene["venue"]["y"]
    scale = SIZE_PX / max(x1 - x0, y1 - y0, 1e-9)
    w, h = (x1 - x0) * scale, (y1 - y0) * scale
    width = MARGIN["left"] + w + MARGIN["right"]
    height = MARGIN["top"] + h + MARGIN["bottom"] + extra_bottom

    def px(x: float) -> float:
        return MARGIN["left"] + (x - x0) * scale

    def py(y: float) -> float:  # y up: the venue's y1 is at the top
        return MARGIN["top"] + (y1 - y) * scale

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{_f(width)}" height="{_f(height)}" '
           f'viewBox="0 0 {_f(width)} {_f(height)}" font-family="sans-serif" font-size="10">',
           f"<title>{escape(title)}</title>",
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="{_f(width / 2)}" y="16" text-anchor="middle" font-size="11">{escape(title)}</text>',
           f'<rect x="{_f(px(x0))}" y="{_f(py(y1))}" width="{_f(w)}" height="{_f(h)}" fill="none" stroke="#444"/>']
    step = _nice_step(max(x1 - x0, y1 - y0))
    for x in [x0 + i * step for i in range(int((x1 - x0) / step + 1e-9) + 1)]:
        out.append(f'<line x1="{_f(px(x))}" y1="{_f(py(y0))}" x2="{_f(px(x))}" y2="{_f(py(y0) + 4)}" '
                   f'stroke="#444"/><text x="{_f(px(x))}" y="{_f(py(y0) + 14)}" text-anchor="middle">{x:g}</text>')
    for y in [y0 + i * step for i in range(int((y1 - y0) / step + 1e-9) + 1)]:
        out.append(f'<line x1="{_f(px(x0) - 4)}" y1="{_f(py(y))}" x2="{_f(px(x0))}" y2="{_f(py(y))}" '
                   f'stroke="#444"/><text x="{_f(px(x0) - 6)}" y="{_f(py(y) + 3)}" text-anchor="end">{y:g}</text>')
    out.append(f'<text x="{_f(MARGIN["left"] + w / 2)}" y="{_f(MARGIN["top"] + h + 28)}" '
               'text-anchor="middle">x (m)</text>')
    out.append(f'<text x="12" y="{_f(MARGIN["top"] + h / 2)}" text-anchor="middle" '
               f'transform="rotate(-90 12 {_f(MARGIN["top"] + h / 2)})">y (m)</text>')
    for b in scene.get("buildings", []):
        pts = " ".join(f"{_f(px(c[0]))},{_f(py(c[1]))}" for c in b["bottom_corners"])
        top = max(c[2] for c in b["top_corners"])
        cx, cy = inside_point(b["bottom_corners"])
        out.append(f'<polygon points="{pts}" fill="#c8c8c8" stroke="#404040" stroke-width="1.2"/>'
                   f'<text x="{_f(px(cx))}" y="{_f(py(cy))}" text-anchor="middle" fill="#303030">'
                   f'{escape(str(b["id"]))} {top:g} m</text>')
    return out, px, py, MARGIN["top"] + h


def _multi_view(scene: dict[str, Any], uavs: Sequence[dict[str, Any]], ues: Sequence[dict[str, Any]],
                title: str) -> str:
    """The view of several UAVs: links and UEs coloured by UAV, dashed and square for NLoS."""
    out, px, py, bottom = _frame(scene, title, 16.0 * len(uavs))

    def colour(k: Any) -> str:
        return NO_UAV_COLOUR if k is None else UAV_COLOURS[int(k) % len(UAV_COLOURS)]

    for u in ues:
        k = u.get("uav")
        if k is None or not 0 <= int(k) < len(uavs):
            continue
        a, (x, y) = uavs[int(k)]["position"], u["position"][:2]
        los = u.get("los")
        dash = "" if los or los is None else ' stroke-dasharray="5 3"'
        out.append(f'<line x1="{_f(px(a[0]))}" y1="{_f(py(a[1]))}" x2="{_f(px(x))}" y2="{_f(py(y))}" '
                   f'stroke="{colour(k)}" stroke-width="1.4"{dash}><title>{escape(str(u["id"]))}: UAV {int(k)}, '
                   f'{"unknown" if los is None else "LoS" if los else "NLoS"}</title></line>')
    for u in ues:
        x, y = px(u["position"][0]), py(u["position"][1])
        los, c = u.get("los"), colour(u.get("uav"))
        shape = (f'<circle cx="{_f(x)}" cy="{_f(y)}" r="4" fill="{c}" stroke="black" stroke-width="0.6"/>'
                 if los or los is None else
                 f'<rect x="{_f(x - 3.5)}" y="{_f(y - 3.5)}" width="7" height="7" fill="{c}" stroke="black" '
                 'stroke-width="0.6"/>')
        out.append(shape + f'<text x="{_f(x + 6)}" y="{_f(y - 5)}">{escape(str(u["id"]))}</text>')
    for k, a in enumerate(uavs):
        x, y = px(a["position"][0]), py(a["position"][1])
        right = x > px(scene["venue"]["x"][1]) - 50  # near the right edge: the label to the left
        anchor = ' text-anchor="end"' if right else ""
        out.append(f'<polygon points="{_star(x, y, 9.0)}" fill="{colour(k)}" stroke="black" stroke-width="0.8"/>'
                   f'<text x="{_f(x - 10 if right else x + 10)}" y="{_f(y + 14)}" font-weight="bold"'
                   f'{anchor}>UAV {k}</text>')
    ly, lx = bottom + 46, MARGIN["left"]
    out.append(f'<line x1="{_f(lx)}" y1="{_f(ly)}" x2="{_f(lx + 24)}" y2="{_f(ly)}" stroke="#333" '
               f'stroke-width="1.4"/><circle cx="{_f(lx + 24)}" cy="{_f(ly)}" r="4" fill="#333" stroke="black" '
               f'stroke-width="0.6"/><text x="{_f(lx + 32)}" y="{_f(ly + 3)}">UE, line of sight</text>')
    lx2 = lx + 150
    out.append(f'<line x1="{_f(lx2)}" y1="{_f(ly)}" x2="{_f(lx2 + 24)}" y2="{_f(ly)}" stroke="#333" '
               f'stroke-width="1.4" stroke-dasharray="5 3"/><rect x="{_f(lx2 + 20.5)}" y="{_f(ly - 3.5)}" '
               f'width="7" height="7" fill="#333" stroke="black" stroke-width="0.6"/>'
               f'<text x="{_f(lx2 + 32)}" y="{_f(ly + 3)}">UE, no line of sight</text>')
    for k, a in enumerate(uavs):
        y = ly + 18 * (k + 1)
        ch = a.get("channel")
        served = ", ".join(str(u["id"]) for u in ues if u.get("uav") is not None and int(u["uav"]) == k)
        out.append(f'<polygon points="{_star(lx + 12, y, 7.0)}" fill="{colour(k)}" stroke="black" '
                   f'stroke-width="0.8"/><text x="{_f(lx + 32)}" y="{_f(y + 3)}">UAV {k}'
                   f'{"" if ch is None else f", channel {int(ch)}"} at '
                   f'({", ".join(f"{c:g}" for c in a["position"])}) m: {escape(served) or "no UE"}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"

"""Top-view figure of a placement, like the paper's Figures 6-8."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scenes import Scene

from .geometry import triangulate_polygon
from .placement import Placement


def _footprint_kinds(placement: Placement, ues: dict, venue: dict, z: float) -> dict[str, int]:
    """How many sphere footprints at height z are drawn (cut the venue), cover the
    whole venue (nothing to draw inside it) or do not reach that height."""
    corners = np.array([(x, y) for x in venue["x"] for y in venue["y"]], float)
    kinds = {"drawn": 0, "cover": 0, "none": 0}
    for u in placement.ues:
        p = ues[u["id"]].position
        r2 = u["d_max_m"] ** 2 - (z - p[2]) ** 2
        if r2 <= 0:
            kinds["none"] += 1
        elif np.all(np.sum((corners - p[:2]) ** 2, axis=1) <= r2):
            kinds["cover"] += 1
        else:
            kinds["drawn"] += 1
    return kinds


def placement_figure(scene: Scene, placement: Placement):
    """The top view as a matplotlib figure: buildings with roof heights, UEs
    with their demands (LoS or not: colour and marker), each UE's sphere
    footprint at the UAV's height, P_a (where every footprint of the UEs in
    P_a overlaps) shaded and outlined, the tied optimal positions and the UAV;
    the legend says what is drawn, including footprints that cover the venue."""
    from harness import plotstyle
    plt = plotstyle.pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch, Polygon, Rectangle

    fig, ax = plt.subplots(figsize=(7.5, 7.9))
    ax.grid(False)
    v = scene.venue
    ax.set_xlim(*v["x"])
    ax.set_ylim(*v["y"])
    ax.set_aspect("equal")
    for b in scene.buildings:
        ax.add_patch(Polygon(b.footprint, closed=True, fc="0.78", ec="0.25", lw=1.2, zorder=1))
        tri = b.footprint[triangulate_polygon(b.footprint)]
        areas = np.abs(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
        c = tri[int(np.argmax(areas))].mean(axis=0)   # a point surely inside the footprint
        ax.text(c[0], c[1], f"{b.id}\n{b.height:g} m", ha="center", va="center", fontsize=8,
                color="0.2")
    z = float(placement.position[2])
    ues = {u.id: u for u in scene.ues}
    pa_mask = None
    xs = np.linspace(*v["x"], 301)
    ys = np.linspace(*v["y"], 301)
    X, Y = np.meshgrid(xs, ys)
    in_pa_colour, other_colour = plotstyle.PALETTE[0], plotstyle.PALETTE[7]
    for u in placement.ues:
        p = ues[u["id"]].position
        r2 = u["d_max_m"] ** 2 - (z - p[2]) ** 2
        inside = (X - p[0]) ** 2 + (Y - p[1]) ** 2 <= max(r2, 0.0)
        if u["in_pa"]:
            pa_mask = inside if pa_mask is None else pa_mask & inside
        if r2 > 0:
            ax.add_patch(Circle(p[:2], np.sqrt(r2), fill=False, ls=":", lw=1.0,
                                ec=in_pa_colour if u["in_pa"] else other_colour, zorder=2))
        style = plotstyle.LOS if u["los"] else plotstyle.NLOS
        ax.plot(*p[:2], style["marker"], color=style["color"], mec="black", mew=0.6, ms=7, zorder=4)
        ax.annotate(f"{u['id']}, {u['demand_mbps']:g} Mbit/s", p[:2], xytext=(4, 4),
                    textcoords="offset points", fontsize=7.5, zorder=5)
    kinds = _footprint_kinds(placement, ues, v, z)
    venue_box = Rectangle((v["x"][0], v["y"][0]), v["x"][1] - v["x"][0], v["y"][1] - v["y"][0])
    if pa_mask is None or not pa_mask.any():
        pa_label = "P_a at that height: empty"
    elif pa_mask.all():   # no boundary inside the venue: outline the venue itself
        ax.add_patch(Rectangle(venue_box.get_xy(), venue_box.get_width(), venue_box.get_height(),
                               fc=in_pa_colour, alpha=0.10, ec="none", zorder=0))
        ax.add_patch(Rectangle(venue_box.get_xy(), venue_box.get_width(), venue_box.get_height(),
                               fill=False, ec=in_pa_colour, ls="--", lw=2.0, zorder=2, clip_on=False))
        pa_label = "P_a at that height: the whole venue"
    else:
        ax.contourf(X, Y, pa_mask.astype(float), levels=[0.5, 1.5], colors=[in_pa_colour],
                    alpha=0.10, zorder=0)
        ax.contour(X, Y, pa_mask.astype(float), levels=[0.5], colors=[in_pa_colour],
                   linestyles="--", linewidths=1.4, zorder=2)
        pa_label = "P_a at that height (shaded)"
    parts = [f"{n} {what}" for n, what in ((kinds["drawn"], "drawn"), (kinds["cover"], "cover the whole venue"),
                                           (kinds["none"], "do not reach it")) if n]
    opt = np.asarray(placement.optimal_positions)
    handles = [Line2D([], [], marker="*", color="#f1a340", mec="black", ms=14, ls="none"),
               Line2D([], [], marker=plotstyle.LOS["marker"], color=plotstyle.LOS["color"], mec="black",
                      ls="none"),
               Line2D([], [], marker=plotstyle.NLOS["marker"], color=plotstyle.NLOS["color"], mec="black",
                      ls="none"),
               Line2D([], [], ls=":", color=in_pa_colour),
               Patch(fc=(*matplotlib_rgb(in_pa_colour), 0.10), ec=in_pa_colour, ls="--")]
    labels = [f"UAV ({', '.join(f'{c:g}' for c in placement.position)}) m",
              "UE with a line of sight to the UAV", "UE without a line of sight",
              f"sphere footprints at z = {z:g} m: " + ", ".join(parts), pa_label]
    if len(opt) > 1:
        ax.plot(opt[1:, 0], opt[1:, 1], "x", color="#D55E00", ms=5, zorder=5)
        handles.insert(1, Line2D([], [], marker="x", color="#D55E00", ls="none"))
        labels.insert(1, f"tied optimal positions ({len(opt)} listed)")
    uavs = placement.extra.get("uavs") or []
    if len(uavs) > 1:       # several UAVs: each its colour, channel and links (K = 1 as before)
        del handles[0], labels[0]
        for k, c in enumerate(uavs):
            col = UAV_COLOURS[k % len(UAV_COLOURS)]
            q = c["position"]
            for u in placement.ues:
                if u.get("uav") == k:
                    p = ues[u["id"]].position
                    ax.plot([q[0], p[0]], [q[1], p[1]], color=col, lw=1.3, alpha=0.85,
                            ls=plotstyle.LOS["linestyle"] if u["los"] else plotstyle.NLOS["linestyle"],
                            zorder=3)
            ax.plot(q[0], q[1], "*", color=col, mec="k", ms=16, zorder=6)
            ax.annotate(f"UAV {k}, ch {c['channel']}", q[:2], xytext=(6, -10),
                        textcoords="offset points", fontsize=8, color=col, zorder=6)
            handles.insert(k, Line2D([], [], marker="*", color=col, mec="black", ms=14))
            labels.insert(k, f"UAV {k} on channel {c['channel']} at ({', '.join(f'{v:g}' for v in q)}) "
                             f"m: {', '.join(c['ues'])}")
        handles.append(Line2D([], [], color="0.3", ls=plotstyle.NLOS["linestyle"]))
        labels.append("link to its UAV: solid LoS, dashed NLoS")
    else:
        ax.plot(*placement.position[:2], "*", color="#f1a340", mec="k", ms=16, zorder=6)
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=7.5,
              frameon=False)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    case = placement.extra.get("case")
    ax.set_title(f"{scene.name}{' case ' + case if case else ''}: {placement.method}, "
                 + (f"{len(uavs)} UAVs, " if len(uavs) > 1 else "")
                 + f"{placement.model['name']} model, R = {placement.aggregate_mbps:.1f} Mbit/s")
    return fig


#: Colours of UAV 0, 1, ... in a multi-UAV top view (harness.plotstyle's palette,
#: without the P_a blue and the grey of the other footprints).
UAV_COLOURS = ["#E69F00", "#882255", "#56B4E9", "#44AA99", "#332288", "#D55E00"]


def matplotlib_rgb(colour: str) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb
    return to_rgb(colour)


def plot_placement(scene: Scene, placement: Placement, out: str | Path) -> Path:
    """Draw the top view (see :func:`placement_figure`) and save it as a PNG to ``out``."""
    from harness import plotstyle
    plt = plotstyle.pyplot()
    fig = placement_figure(scene, placement)
    out = Path(out)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_training(placement: Placement, out: str | Path) -> Path:
    """RLTOPA's training curve: per-episode mean reward, the greedy policy's reward, epsilon."""
    from harness import plotstyle
    plt = plotstyle.pyplot()

    info = placement.extra["rltopa"]
    c = info["curve"]
    ep = np.arange(1, len(c["episode_mean_reward"]) + 1)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ax.plot(ep, c["episode_mean_reward"], color=plotstyle.PALETTE[0], lw=0.8, alpha=0.6,
            label="episode mean reward")
    ax.plot(c["greedy_episode"], c["greedy_reward"], "o-", color=plotstyle.PALETTE[1], ms=3,
            mfc="none", label="greedy policy's final reward")
    conv = info.get("converged_episode")
    if conv:
        ax.axvline(conv, color="0.5", ls=":", lw=1, label=f"converged (episode {conv})")
    ax.set_xlabel("episode")
    ax.set_ylabel("reward  0.8 nLoS/N + 0.2 thr/demand")
    ax2 = ax.twinx()
    ax2.plot(ep, c["epsilon"], color=plotstyle.PALETTE[7], ls="--", lw=0.8)
    ax2.set_ylabel("epsilon (dashed)", color=plotstyle.PALETTE[7])
    ax2.set_ylim(0, 1.05)
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, frameon=False)
    case = placement.extra.get("case")
    ax.set_title(f"RLTOPA training on {placement.scene}{' case ' + case if case else ''}, "
                 f"seed {placement.seed}")
    out = Path(out)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out

"""Top-view figure of a placement, like the paper's Figures 6-8."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scenes import Scene

from .geometry import triangulate_polygon
from .placement import Placement


def plot_placement(scene: Scene, placement: Placement, out: str | Path) -> Path:
    """Draw buildings, UEs with demands, sphere footprints at the UAV's height, P_a, and
    the tied optimal positions; save a PNG to ``out``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    v = scene.venue
    ax.set_xlim(*v["x"])
    ax.set_ylim(*v["y"])
    ax.set_aspect("equal")
    for b in scene.buildings:
        ax.add_patch(Polygon(b.footprint, closed=True, fc="0.75", ec="0.25", lw=1.2, zorder=1))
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
    for u in placement.ues:
        p = ues[u["id"]].position
        r2 = u["d_max_m"] ** 2 - (z - p[2]) ** 2
        inside = (X - p[0]) ** 2 + (Y - p[1]) ** 2 <= max(r2, 0.0)
        if u["in_pa"]:
            pa_mask = inside if pa_mask is None else pa_mask & inside
        if r2 > 0:
            ax.add_patch(Circle(p[:2], np.sqrt(r2), fill=False, ls=":", lw=0.8,
                                ec="tab:blue" if u["in_pa"] else "tab:gray", zorder=2))
        color = "tab:green" if u["los"] else "tab:red"
        ax.plot(*p[:2], "o", color=color, ms=7, zorder=4)
        ax.annotate(f"{u['id']} {u['demand_mbps']:g}", p[:2], xytext=(4, 4),
                    textcoords="offset points", fontsize=8, zorder=5)
    if pa_mask is not None and pa_mask.any():
        ax.contourf(X, Y, pa_mask.astype(float), levels=[0.5, 1.5], colors=["tab:blue"],
                    alpha=0.08, zorder=0)
        ax.contour(X, Y, pa_mask.astype(float), levels=[0.5], colors=["tab:blue"],
                   linestyles="--", linewidths=1.0, zorder=2)
    opt = np.asarray(placement.optimal_positions)
    if len(opt) > 1:
        ax.plot(opt[1:, 0], opt[1:, 1], "x", color="tab:orange", ms=5, zorder=5,
                label=f"tied optimal positions (listed {len(opt)})")
    ax.plot(*placement.position[:2], "*", color="tab:orange", mec="k", ms=16, zorder=6,
            label=f"UAV ({', '.join(f'{c:g}' for c in placement.position)})")
    ax.plot([], [], "o", color="tab:green", label="UE, LoS")
    ax.plot([], [], "o", color="tab:red", label="UE, NLoS")
    ax.plot([], [], ":", color="tab:blue", label=f"sphere footprints at z = {z:g} m")
    ax.plot([], [], "--", color="tab:blue", label="P_a at that height")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=3, fontsize=7,
              frameon=False)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    case = placement.extra.get("case")
    ax.set_title(f"{scene.name}{' case ' + case if case else ''}: {placement.method}, "
                 f"{placement.model['name']} model, R = {placement.aggregate_mbps:.1f} Mbit/s",
                 fontsize=10)
    out = Path(out)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_training(placement: Placement, out: str | Path) -> Path:
    """RLTOPA's training curve: per-episode mean reward, the greedy policy's reward, epsilon."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    info = placement.extra["rltopa"]
    c = info["curve"]
    ep = np.arange(1, len(c["episode_mean_reward"]) + 1)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ax.plot(ep, c["episode_mean_reward"], color="tab:blue", lw=0.8, alpha=0.6,
            label="episode mean reward")
    ax.plot(c["greedy_episode"], c["greedy_reward"], "o-", color="tab:orange", ms=3,
            label="greedy policy's final reward")
    conv = info.get("converged_episode")
    if conv:
        ax.axvline(conv, color="0.5", ls=":", lw=1, label=f"converged (episode {conv})")
    ax.set_xlabel("episode")
    ax.set_ylabel("reward  0.8 nLoS/N + 0.2 thr/demand")
    ax2 = ax.twinx()
    ax2.plot(ep, c["epsilon"], color="tab:gray", ls="--", lw=0.8)
    ax2.set_ylabel("epsilon (dashed)", color="tab:gray")
    ax2.set_ylim(0, 1.05)
    ax.legend(loc="lower right", fontsize=8)
    case = placement.extra.get("case")
    ax.set_title(f"RLTOPA training on {placement.scene}{' case ' + case if case else ''}, "
                 f"seed {placement.seed}", fontsize=10)
    out = Path(out)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out

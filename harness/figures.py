"""Figures for a campaign, per scene, workload and radio variant: the paper's
Figures 9-11 (the CCDF of the aggregate throughput and the CDF of the mean
delay over runs, one curve per UAV position), and two of this project's:
service and fairness per position (served UEs, Jain's index) and the
throughput of every UE at every position beside its demand."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pandas as pd

from . import plotstyle
from .aggregate import SERVED_FRACTION
from .plotstyle import LABELS, bar_style, plural

plt = plotstyle.pyplot()
log = logging.getLogger(__name__)

#: The methods' line styles (colour, dash, marker), from the project's one style module.
STYLES = plotstyle.METHODS
__all__ = ["LABELS", "STYLES", "bar_style", "campaign_figure_objects", "campaign_figures", "ecdf", "line_style",
           "load_sweep_figure_objects", "load_sweep_figures"]


def ecdf(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted values and P(X <= x) at each."""
    x = np.sort(np.asarray(values, float))
    return x, np.arange(1, len(x) + 1) / len(x)


def _others(positions: list[str]) -> dict[str, int]:
    """Index of each non-method position, for its colour, line style and marker."""
    rest = [p for p in positions if p not in STYLES]
    return {p: i for i, p in enumerate(rest)}


def line_style(position: str, index: int, marker_every=None) -> dict:
    """A series' colour, line style and hollow marker (see :mod:`harness.plotstyle`)."""
    return plotstyle.line_style(position, index, marker_every)


def _label(position: str, g: pd.DataFrame) -> str:
    row = g.iloc[0]
    return f"{LABELS.get(position, position)} ({row.uav_x:g}, {row.uav_y:g}, {row.uav_z:g})"


def _save(fig, out: Path) -> list[Path]:
    return plotstyle.save(fig, out)


def _plot(runs: pd.DataFrame, metric: str, complementary: bool, xlabel: str, title: str,
          name: str):
    """One step curve per position; runs without a value (a delay when nothing
    was received) are left out, with a warning and a note under the axes."""
    fig, ax = plt.subplots(figsize=(7.6, 4.4))
    order = list(dict.fromkeys(runs["position"]))
    index = _others(order)
    left_out = []
    for position, g in runs.groupby("position", sort=False):
        values = g[metric].to_numpy(float)
        finite = values[np.isfinite(values)]
        if len(finite) < len(values):
            left_out.append(f"{LABELS.get(position, position)} {len(values) - len(finite)} of {len(values)}")
        if len(finite) == 0:
            continue
        x, p = ecdf(finite)
        y = 1.0 - p if complementary else p  # CCDF: P(X > x), right-continuous steps
        # A hollow marker at every run's value: curves that coincide still show each other's.
        ax.step(np.r_[x[0], x], np.r_[1.0 if complementary else 0.0, y], where="post",
                label=_label(position, g),
                **line_style(position, index.get(position, 0), marker_every=slice(1, None)))
    measured = xlabel.split(" (")[0].replace(" per run", "")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"fraction of runs with {measured} > x   (CCDF)" if complementary
                  else f"fraction of runs with {measured} \u2264 x   (CDF)")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title(title)
    plotstyle.legend_right(ax, title="UAV position (x, y, z) m")
    if left_out:
        note = f"runs without a {measured} (nothing received) left out: " + ", ".join(left_out)
        log.warning("%s: %s", name, note)
        fig.text(0.01, -0.02, note, fontsize=7, color="firebrick", va="top")
    fig.tight_layout()
    return fig


def _position_order(runs: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(runs["position"]))


def _service(runs: pd.DataFrame, title: str):
    """Two panels of bars per position: served UEs and Jain's index, the bar
    the median over runs, the whisker the runs' range, a dot per run."""
    order = _position_order(runs)
    index = _others(order)
    by = runs.groupby("position", sort=False)
    demand_ues = int(np.nanmax(runs["demand_ues"])) if runs["demand_ues"].notna().any() else 0
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.2))
    rng = np.random.default_rng(0)
    panels = (("served_ues", f"served UEs (\u2265 {SERVED_FRACTION:.0%} of min(demand, best UE))"),
              ("jain_index", "Jain's index of throughput / demand"))
    for ax, (metric, ylabel) in zip(axes, panels):
        for i, position in enumerate(order):
            v = by.get_group(position)[metric].to_numpy(float)
            v = v[np.isfinite(v)]
            if len(v) == 0:
                continue
            med = float(np.median(v))
            ax.bar(i, med, width=0.7, **bar_style(position, index.get(position, 0)))
            ax.errorbar(i, med, yerr=[[med - v.min()], [v.max() - med]], fmt="none", ecolor="black",
                        elinewidth=1.0, capsize=4, zorder=6)
            ax.scatter(i + rng.uniform(-0.18, 0.18, len(v)), v, s=9, facecolor="white",
                       edgecolor="black", linewidth=0.6, zorder=7)
            ax.annotate(f"{med:.2f}" if metric == "jain_index" else f"{med:g}", (i, v.max()),
                        xytext=(0, 4), textcoords="offset points", ha="center", va="bottom", fontsize=8)
        ax.set_xticks(range(len(order)), [LABELS.get(p, p) for p in order], rotation=30, ha="right")
        ax.set_xlabel("UAV position")
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", alpha=0.3)
    if demand_ues:
        axes[0].axhline(demand_ues, color="firebrick", linestyle="--", linewidth=1.2,
                        label=f"UEs with a demand ({demand_ues})")
        axes[0].set_ylim(0, demand_ues * 1.18 + 0.5)
        axes[0].yaxis.get_major_locator().set_params(integer=True)
    axes[1].set_ylim(0, 1.16)
    axes[1].axhline(1.0, color="firebrick", linestyle="--", linewidth=1.2, label="1 = equal shares")
    for ax in axes:  # the handles: a bar, a whisker, a dot, the reference line
        handles, labels = ax.get_legend_handles_labels()
        handles += [plt.Rectangle((0, 0), 1, 1, facecolor="0.7", edgecolor="black"),
                    plt.Line2D([], [], color="black", marker="|", markersize=10, linestyle="none"),
                    plt.Line2D([], [], marker="o", markersize=4, markerfacecolor="white",
                               markeredgecolor="black", linestyle="none")]
        labels += ["median over runs", "range over runs", "one run"]
        ax.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _per_ue(runs: pd.DataFrame, ues: pd.DataFrame, title: str):
    """Grouped bars: per UE (x), the median throughput over runs at each
    position, its range as a whisker; the demand marked, and a cross under
    every UE that is not served (optimizer.service) in most runs there."""
    order = _position_order(runs)
    index = _others(order)
    ues = ues[ues["offered_mbps"] > 0]
    ue_order = list(dict.fromkeys(ues["ue"]))
    stats = (ues.groupby(["ue", "position"], sort=False)["throughput_mbps"]
             .agg(["median", "min", "max"]))
    served_most = ues.groupby(["ue", "position"], sort=False)["served"].mean() >= 0.5
    demand = ues.groupby("ue", sort=False)["offered_mbps"].max().reindex(ue_order)
    width = 0.84 / max(len(order), 1)
    fig, ax = plt.subplots(figsize=(max(7.0, 1.0 + 0.9 * len(ue_order) * max(1, len(order) / 5)), 4.4))
    top_thr = float(np.nanmax(stats["max"])) if len(stats) else 1.0
    # Demands far above what any UE gets (saturated cases) would squash the bars: clip and label them.
    ceiling = max(top_thr * 1.3, 1e-9)
    clip = float(demand.max()) > ceiling
    unserved = []
    for j, position in enumerate(order):
        xs, med, lo, hi = [], [], [], []
        for i, ue in enumerate(ue_order):
            if (ue, position) in stats.index:
                s = stats.loc[(ue, position)]
                xs.append(i - 0.42 + width * (j + 0.5))
                med.append(s["median"]), lo.append(s["min"]), hi.append(s["max"])
        if not xs:
            continue
        med, lo, hi = np.array(med), np.array(lo), np.array(hi)
        label = _label(position, runs[runs["position"] == position])
        ax.bar(xs, med, width=width, label=label, **bar_style(position, index.get(position, 0)))
        ax.errorbar(xs, med, yerr=np.vstack([med - lo, hi - med]), fmt="none", ecolor="black", elinewidth=0.7,
                    capsize=1.5, zorder=6)
        unserved.append((np.array(xs), ~np.array(
            [bool(served_most.loc[(ue, position)]) for ue in ue_order if (ue, position) in stats.index])))
    # A bar too low to see is not an absent one: a cross marks every UE not served.
    xs = np.concatenate([x[off] for x, off in unserved]) if unserved else []
    if len(xs):
        ax.scatter(xs, np.zeros(len(xs)), marker="x", s=22, color="black", linewidth=1.0, zorder=8,
                   clip_on=False, label="not served in most runs")
    for i, (ue, d) in enumerate(demand.items()):
        shown = min(d, ceiling * 0.97) if clip else d
        ax.hlines(shown, i - 0.45, i + 0.45, color="firebrick", linewidth=2.0, zorder=7,
                  label=("demand (\u2191 value: beyond the axis)" if clip else "demand") if i == 0 else None)
        if d > shown:
            ax.annotate(f"\u2191 {d:g}", (i, shown), xytext=(0, -3), textcoords="offset points",
                        ha="center", va="top", fontsize=7, color="firebrick")
    if clip:
        ax.set_ylim(0, ceiling)
    else:
        ax.set_ylim(0, max(float(demand.max()), top_thr) * 1.15)
    ax.set_xticks(range(len(ue_order)), ue_order)
    ax.set_xlabel("UE (with a demand)")
    ax.set_ylabel("throughput (Mbit/s), median over runs")
    ax.grid(True, axis="y", alpha=0.3)
    plotstyle.legend_right(ax, title="UAV position (x, y, z) m")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def campaign_figure_objects(runs: pd.DataFrame, ues: pd.DataFrame | None = None) -> Iterator[tuple[str, Any]]:
    """(file stem, matplotlib figure) of :func:`campaign_figures`, one at a time
    (the caller saves and closes each before the next is drawn)."""
    several_radios = runs["radio"].nunique() > 1
    for (scene, workload, radio), g in runs.groupby(["scene", "workload", "radio"], sort=False):
        stem = f"{scene}-{workload}" + (f"-radio{radio}" if several_radios else "")
        counts = g.groupby("position").size()
        n = plural(int(counts.min()), "run") + (" or more" if counts.nunique() > 1 else "")
        what = f"{scene}, use case {workload}" + (f", radio variant {radio}" if several_radios else "")
        yield f"{stem}-throughput-ccdf", _plot(g, "throughput_mbps", True, "aggregate throughput per run (Mbit/s)",
                                               f"{what}: aggregate throughput, {n} per position",
                                               f"{stem}-throughput-ccdf")
        yield f"{stem}-delay-cdf", _plot(g, "mean_delay_ms", False, "mean delay per run (ms)",
                                         f"{what}: mean packet delay, {n} per position", f"{stem}-delay-cdf")
        if {"served_ues", "jain_index", "demand_ues"} <= set(g.columns) and g["served_ues"].notna().any():
            yield f"{stem}-service", _service(g, f"{what}: service and fairness, {n} per position")
        if ues is not None and not ues.empty:
            u = ues[(ues["scene"] == scene) & (ues["workload"] == workload) & (ues["radio"] == radio)]
            if not u.empty:
                yield f"{stem}-per-ue", _per_ue(g, u, f"{what}: throughput per UE, {n} per position")


#: Where :func:`drawn_once` keeps what the figures of a folder were drawn from.
DRAWN_STAMP = ".drawn.json"


def drawn_once(out_dir: Path, inputs: list[str], draw: "Callable[[], list[Path]]") -> list[Path]:
    """The figures ``draw()`` makes in ``out_dir``, drawn again only when something
    they depend on changed: the tables they are drawn from (``inputs``), the figure
    code (this module and the style module) or matplotlib.  A resumed campaign with
    nothing new, or one re-aggregated, keeps its figures without redrawing them
    (drawing is most of the time of such a run)."""
    import hashlib
    import json
    import os

    import matplotlib
    digest = hashlib.sha256()
    for text in [*inputs, Path(__file__).read_text(), Path(plotstyle.__file__).read_text(),
                 matplotlib.__version__]:
        digest.update(text.encode())
        digest.update(b"\0")
    key = digest.hexdigest()
    stamp = Path(out_dir) / DRAWN_STAMP
    try:
        old = json.loads(stamp.read_text())
        files = [Path(out_dir) / name for name in old["files"]]
        if old.get("key") == key and all(f.is_file() for f in files):
            return files
    except (OSError, ValueError, KeyError, TypeError):
        pass
    paths = draw()
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    tmp = stamp.with_name(stamp.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps({"key": key, "files": [Path(q).name for q in paths]}))
    os.replace(tmp, stamp)
    return paths


def campaign_figures(runs: pd.DataFrame, out_dir: Path, ues: pd.DataFrame | None = None) -> list[Path]:
    """Per scene, workload and radio variant, PNG and PDF: the throughput CCDF,
    the delay CDF, service and fairness (with the runs' service columns) and
    per-UE throughput (with ``ues``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for stem, fig in campaign_figure_objects(runs, ues):
        paths += _save(fig, out_dir / stem)
    return paths


def _base_workload(name: str, scale: float) -> str:
    suffix = f"-x{scale:g}"
    return name[:-len(suffix)] if name.endswith(suffix) else name


def load_sweep_figures(runs: pd.DataFrame, offsets_of: dict[str, list[str]],
                       out_dir: Path) -> list[Path]:
    """Where the paper's claim holds: per scene and swept workload, each method
    position's median throughput, and its gain over the best of its offsets,
    against the offered load.  ``offsets_of``: method position -> the offset
    positions it is compared with (its own, or all of them)."""
    paths: list[Path] = []
    for stem, fig in load_sweep_figure_objects(runs, offsets_of):
        paths += _save(fig, out_dir / stem)
    return paths


def load_sweep_figure_objects(runs: pd.DataFrame, offsets_of: dict[str, list[str]]) -> Iterator[tuple[str, Any]]:
    """(file stem, figure) of :func:`load_sweep_figures`, one at a time."""
    if runs.empty or runs["load_scale"].nunique() < 2:
        return
    runs = runs.assign(base=[_base_workload(w, s) for w, s in zip(runs["workload"], runs["load_scale"])])
    for (scene, base, radio), g in runs.groupby(["scene", "base", "radio"], sort=False):
        if g["load_scale"].nunique() < 2:
            continue
        med = (g.groupby(["load_scale", "position"]).agg(thr=("throughput_mbps", "median"),
                                                        offered=("offered_mbps", "median"),
                                                        served=("served_ues", "median"))
               .reset_index())
        fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0))
        for ref, offs in offsets_of.items():
            r = med[med["position"] == ref].sort_values("load_scale")
            if r.empty:
                continue
            style = {k: v for k, v in line_style(ref, len(offsets_of)).items() if k != "zorder"}
            best = (med[med["position"].isin(offs)].groupby("load_scale")["thr"].max()
                    .reindex(r["load_scale"]).to_numpy())
            gain = 100.0 * (r["thr"].to_numpy() - best) / best
            kw = dict(label=LABELS.get(ref, ref), **style)
            axes[0].plot(r["offered"], r["thr"], **kw)
            axes[1].plot(r["offered"], gain, **kw)
            if ref == "optimal":
                axes[0].plot(r["offered"], best, color="0.45", linestyle=":", marker="x",
                             label="best 10 m offset of VTOPA")
        axes[0].plot(med["offered"].sort_values().unique(), med["offered"].sort_values().unique(),
                     color="0.8", linewidth=1, label="offered = carried")
        axes[0].set_ylabel("aggregate throughput, median over runs (Mbit/s)")
        axes[1].axhline(0.0, color="0.3", linewidth=0.8)
        axes[1].set_ylabel("median throughput gain over the best offset (%)")
        for ax in axes:
            ax.set_xlabel("offered load, all UEs (Mbit/s)")
            ax.grid(True, alpha=0.3)
        n = int(g.groupby(["load_scale", "position"]).size().min())
        fig.suptitle(f"{scene}, use case {base}: load sweep ({plural(n, 'run')} per point); "
                     "a gain > 0 means the method beats all five offsets")
        fig.tight_layout()
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=len(labels),
                   frameon=False)
        yield f"{scene}-{base}-load-sweep", fig

"""What a co-simulation writes into its directory, each file atomically:
``timeseries.csv``, ``summary.json``, the figures, and with several policies
``compare.csv``, ``compare.md`` and ``figures/compare.png``."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from harness.atomic import write_text_atomic
from harness.store import write_json_atomic

from .loop import COLUMNS
from .spec import CosimSpec

SUMMARY_FORMAT = "vtopa-cosim-summary/1"


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6f}".rstrip("0").rstrip(".") if v == v else ""
    return str(v)


def timeseries_csv(runs: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for run in runs:
        for r in run["rows"]:
            w.writerow([_cell(r[c]) for c in COLUMNS])
    return buf.getvalue()


#: The columns of the comparison table.
COMPARE = (("served_ue_seconds", "served UE-s", "{:.0f}"),
           ("mean_aggregate_throughput_mbps", "mean aggregate Mbit/s", "{:.1f}"),
           ("mean_served_ues", "mean served UEs", "{:.2f}"),
           ("jain_index_mean", "Jain's index (mean)", "{:.3f}"),
           ("flight_distance_m", "flight m", "{:.0f}"))


def compare_rows(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per policy, with the gain of each over ``static`` and ``oracle-static`` (when run)."""
    by = {r["summary"]["policy"]: r["summary"] for r in runs}
    out = []
    for name, s in by.items():
        row = {"policy": name, **{k: s[k] for k, _, _ in COMPARE},
               "controller_ms_per_slot": 1e3 * s["controller_s_per_slot"]["mean"]}
        for ref in ("static", "oracle-static"):
            if ref in by and ref != name:
                b = by[ref]
                for key, short in (("mean_aggregate_throughput_mbps", "throughput"),
                                   ("served_ue_seconds", "served")):
                    row[f"{short}_gain_vs_{ref}_pct"] = (100.0 * (s[key] - b[key]) / b[key]
                                                         if b[key] else None)
        out.append(row)
    return out


def compare_markdown(rows: list[dict[str, Any]]) -> str:
    head = ["policy"] + [h for _, h, _ in COMPARE] + ["controller ms/slot", "gain vs static (thr., served)",
                                                        "gain vs oracle-static (thr., served)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["policy"]] + [("-" if r[k] is None else f.format(r[k])) for k, _, f in COMPARE]
        cells.append(f"{r['controller_ms_per_slot']:.1f}")
        for ref in ("static", "oracle-static"):
            g1, g2 = r.get(f"throughput_gain_vs_{ref}_pct"), r.get(f"served_gain_vs_{ref}_pct")
            cells.append("-" if g1 is None else f"{g1:+.1f} %, {g2:+.1f} %" if g2 is not None else f"{g1:+.1f} %")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _figures(cs: CosimSpec, runs: list[dict[str, Any]], out: Path) -> list[Path]:
    from harness.plotstyle import legend_below, line_style, save, style

    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    written = []
    with style() as plt:
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
        for i, run in enumerate(runs):
            s = run["summary"]
            t = cs.slot_times()
            st = line_style(s["policy"], i, marker_every=max(1, len(t) // 12))
            a1.step(t, s["aggregate_throughput_mbps"], where="post", label=s["policy"], **st)
            a2.step(t, s["served_ues"], where="post", label=s["policy"], **st)
        a1.set_ylabel("aggregate throughput (Mbit/s)")
        a2.set_ylabel("served UEs")
        a2.set_xlabel("time (s), each slot from its start")
        change = cs.demands.change_times()
        for ax in (a1, a2):
            for tc in change:
                ax.axvline(tc, color="0.5", linewidth=0.8, linestyle=":")
        a1.set_title(f"{cs.scene.name}: {len(runs)} polic{'y' if len(runs) == 1 else 'ies'}, "
                     f"{cs.slot_s:g} s slots ({runs[0]['summary']['backend']})")
        legend_below(a2, ncol=min(4, len(runs)))
        written += save(fig, figs / "timeseries", (".png",))
        for i, run in enumerate(runs):
            written += _trajectory(plt, cs, run, figs / f"trajectory-{run['summary']['policy']}")
        if len(runs) > 1:
            fig, axes = plt.subplots(1, 2, figsize=(6.4, 2.8))
            names = [r["summary"]["policy"] for r in runs]
            for ax, key, title in ((axes[0], "served_ue_seconds", "served UE-seconds"),
                                   (axes[1], "mean_aggregate_throughput_mbps", "mean aggregate Mbit/s")):
                vals = [r["summary"][key] for r in runs]
                from harness.plotstyle import bar_style
                for j, (n, v) in enumerate(zip(names, vals)):
                    ax.bar(j, v, **bar_style(n, j))
                    ax.text(j, v, f"{v:.0f}", ha="center", va="bottom", fontsize=7)
                ax.set_xticks(range(len(names)), names, rotation=20)
                ax.set_title(title)
            written += save(fig, figs / "compare", (".png",))
    return written


def _trajectory(plt, cs: CosimSpec, run: dict[str, Any], out: Path) -> list[Path]:
    """The UAV's path over the top view (buildings, the UEs' tracks)."""
    from harness.plotstyle import PALETTE, scale_bar

    fig, ax = plt.subplots(figsize=(5.0, 5.0))
    for b in cs.scene.buildings:
        xy = np.vstack([b.footprint, b.footprint[:1]])
        ax.fill(xy[:, 0], xy[:, 1], color="0.8", edgecolor="0.3", linewidth=0.8, zorder=1)
        c = b.footprint.mean(axis=0)
        ax.text(c[0], c[1], f"{b.id}\n{b.height:g} m", ha="center", va="center", fontsize=7, color="0.25")
    ues = sorted({r["ue"] for r in run["rows"]}, key=cs.scene.ue_ids.index)
    for j, u in enumerate(ues):
        rs = [r for r in run["rows"] if r["ue"] == u]
        x, y = [r["ue_x"] for r in rs], [r["ue_y"] for r in rs]
        ax.plot(x, y, color=PALETTE[j % len(PALETTE)], linewidth=1.0, linestyle="--", zorder=2)
        ax.plot(x[0], y[0], "o", color=PALETTE[j % len(PALETTE)], markersize=4, zorder=3)
        ax.annotate(u, (x[0], y[0]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    tr = np.array(run["uav_track"])
    ax.plot(tr[:, 1], tr[:, 2], color="black", linewidth=1.6, zorder=4, label="UAV")
    ax.plot(tr[0, 1], tr[0, 2], "^", color="black", markersize=7, zorder=5, label="UAV start")
    ax.plot(tr[-1, 1], tr[-1, 2], "*", color="black", markersize=10, zorder=5, label="UAV end")
    v = cs.scene.venue
    ax.set_xlim(*v["x"])
    ax.set_ylim(*v["y"])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    s = run["summary"]
    ax.set_title(f"{s['policy']}: UAV flight {s['flight_distance_m']:.0f} m, "
                 f"z {tr[:, 3].min():.0f}-{tr[:, 3].max():.0f} m; UE tracks dashed")
    ax.legend(loc="lower left", fontsize=7, framealpha=0.8)
    scale_bar(ax)
    from harness.plotstyle import save
    return save(fig, out, (".png",))


def write_outputs(cs: CosimSpec, runs: list[dict[str, Any]], out: Path, figures: bool = True) -> list[Path]:
    """timeseries.csv, summary.json, figures; the comparison with several policies."""
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "timeseries.csv", out / "summary.json"]
    write_text_atomic(out / "timeseries.csv", timeseries_csv(runs))
    summary: dict[str, Any] = {
        "format": SUMMARY_FORMAT, "spec": cs.label, "scene": cs.scene.name,
        "slot_s": cs.slot_s, "duration_s": cs.duration_s, "uav_max_speed_mps": cs.uav_max_speed_mps,
        "controller_delay_s": cs.controller_delay_s, "optimizer": cs.optimizer, "mobility": cs.mobility.kind, "moving_ues": cs.mobility.moving(),
        "demand_changes_s": cs.demands.change_times(),
        "policies": {r["summary"]["policy"]: r["summary"] for r in runs},
    }
    if len(runs) > 1:
        rows = compare_rows(runs)
        summary["compare"] = rows
        write_text_atomic(out / "compare.md", compare_markdown(rows))
        buf = io.StringIO()
        keys = sorted({k for r in rows for k in r}, key=lambda k: (k != "policy", k))
        w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k)) for k in keys})
        write_text_atomic(out / "compare.csv", buf.getvalue())
        written += [out / "compare.md", out / "compare.csv"]
    write_json_atomic(out / "summary.json", _json_safe(summary))
    if figures:
        written += _figures(cs, runs, out)
    return written


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not np.isfinite(x) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x

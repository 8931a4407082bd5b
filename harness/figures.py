"""The paper's Figures 9-11 for a campaign: per workload, the CCDF of the
aggregate throughput and the CDF of the mean delay over runs, one curve per
UAV position."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

#: VTOPA's position (optimal) and RLTOPA's stand out from the offsets, as in the paper.
STYLES = {"optimal": {"color": "black", "linewidth": 2.4, "zorder": 5},
          "rltopa": {"color": "darkmagenta", "linewidth": 2.0, "linestyle": "--", "zorder": 4}}
LABELS = {"optimal": "VTOPA", "rltopa": "RLTOPA"}


def ecdf(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted values and P(X <= x) at each."""
    x = np.sort(np.asarray(values, float))
    return x, np.arange(1, len(x) + 1) / len(x)


def _label(position: str, g: pd.DataFrame) -> str:
    row = g.iloc[0]
    return f"{LABELS.get(position, position)} ({row.uav_x:g}, {row.uav_y:g}, {row.uav_z:g})"


def _plot(runs: pd.DataFrame, metric: str, complementary: bool, xlabel: str, title: str,
          out: Path) -> list[Path]:
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for position, g in runs.groupby("position", sort=False):
        x, p = ecdf(g[metric].to_numpy())
        y = 1.0 - p if complementary else p  # CCDF: P(X > x), right-continuous steps
        ax.step(np.r_[x[0], x], np.r_[1.0 if complementary else 0.0, y], where="post",
                label=_label(position, g), **STYLES.get(position, {"linewidth": 1.4}))
    ax.set_xlabel(xlabel)
    ax.set_ylabel("CCDF  P(X > x)" if complementary else "CDF  P(X \u2264 x)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best", title="UAV position (x, y, z) m", title_fontsize=7)
    fig.tight_layout()
    paths = []
    for suffix in (".png", ".pdf"):
        path = out.with_suffix(suffix)
        fig.savefig(path, dpi=150)
        paths.append(path)
    plt.close(fig)
    return paths


def campaign_figures(runs: pd.DataFrame, out_dir: Path) -> list[Path]:
    """Two figures (PNG and PDF) per scene, workload and radio variant."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for (scene, workload, radio), g in runs.groupby(["scene", "workload", "radio"], sort=False):
        stem = f"{scene}-{workload}" + (f"-radio{radio}" if runs["radio"].nunique() > 1 else "")
        n = g.groupby("position").size().min()
        what = f"{scene}, use case {workload}" + (f", radio variant {radio}" if runs["radio"].nunique() > 1 else "")
        paths += _plot(g, "throughput_mbps", True, "aggregate throughput (Mbit/s)",
                       f"{what}: aggregate throughput, {n} runs per position",
                       out_dir / f"{stem}-throughput-ccdf")
        paths += _plot(g, "mean_delay_ms", False, "mean delay (ms)",
                       f"{what}: mean delay, {n} runs per position", out_dir / f"{stem}-delay-cdf")
    return paths

"""Tables from a campaign's results: per run, per run and UE, the improvement
of the optimal position over the others (with bootstrap confidence
intervals), and the optimiser's prediction beside what ns-3 measured."""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np
import pandas as pd

#: The paper's headline results (Section 5.2): improvement of VTOPA's
#: position over the offsets, "up to", in % (throughput gain, delay reduction).
PAPER_HEADLINES = {
    "A": {"throughput_gain_pct": 49.0, "delay_reduction_pct": 50.0},
    "B": {"throughput_gain_pct": 38.0, "delay_reduction_pct": 40.0},
    "C": {"throughput_gain_pct": 38.0, "delay_reduction_pct": 35.0},
}
#: The same for RLTOPA's position (Section 5.2 gives B's two numbers and C's delay).
PAPER_RLTOPA_HEADLINES = {
    "B": {"throughput_gain_pct": 32.0, "delay_reduction_pct": 25.0},
    "C": {"delay_reduction_pct": 22.0},
}
#: Paper headline numbers by the position they describe.
PAPER_BY_REFERENCE = {"optimal": PAPER_HEADLINES, "rltopa": PAPER_RLTOPA_HEADLINES}

RUN_COLUMNS = ["key", "scene", "workload", "radio", "position", "run", "uav_x", "uav_y", "uav_z",
               "throughput_mbps", "offered_mbps", "mean_delay_ms", "tx_packets", "rx_packets",
               "lost_packets", "los_ues", "ues", "events", "wall_seconds", "ns3_version"]


def run_rows(labelled: Iterable[tuple[Any, dict[str, Any]]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(runs, ues) tables from (planned run, result) pairs: one row per run,
    and one per run and UE."""
    runs, ues = [], []
    for planned, result in labelled:
        labels = {"key": planned.key, "scene": planned.scene, "workload": planned.workload,
                  "radio": planned.radio, "position": planned.position, "run": planned.run}
        agg = result["aggregate"]
        runs.append({**labels,
                     "uav_x": result["uav"][0], "uav_y": result["uav"][1], "uav_z": result["uav"][2],
                     "throughput_mbps": agg["throughput_mbps"], "offered_mbps": agg.get("offered_mbps"),
                     "mean_delay_ms": agg["mean_delay_ms"], "tx_packets": agg.get("tx_packets"),
                     "rx_packets": agg.get("rx_packets"), "lost_packets": agg.get("lost_packets"),
                     "los_ues": sum(1 for u in result["ues"] if u["los"]), "ues": len(result["ues"]),
                     "events": result.get("events"), "wall_seconds": result.get("wall_seconds"),
                     "ns3_version": result.get("ns3_version")})
        for ue in result["ues"]:
            ues.append({**labels, "ue": ue["id"], "los": ue["los"], "distance_m": ue.get("distance_m"),
                        "offered_mbps": ue["offered_mbps"], "throughput_mbps": ue["throughput_mbps"],
                        "mean_delay_ms": ue["mean_delay_ms"], "tx_packets": ue["tx_packets"],
                        "rx_packets": ue["rx_packets"], "lost_packets": ue["lost_packets"],
                        "path_loss_db": ue["path_loss_db"], "snr_db": ue["snr_db"], "mcs": ue.get("mcs")})
    return pd.DataFrame(runs, columns=RUN_COLUMNS), pd.DataFrame(ues)


def _gain(opt: np.ndarray, other: np.ndarray, stat, higher_is_better: bool) -> float:
    a, b = stat(opt), stat(other)
    if b == 0 or not np.isfinite(b):
        return float("nan")
    return float(100.0 * ((a - b) / b if higher_is_better else (b - a) / b))


def bootstrap_ci(opt: np.ndarray, other: np.ndarray, stat, higher_is_better: bool,
                 n_boot: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap CI of the % gain, resampling the runs of each
    position independently (vectorised: n_boot x runs index matrices)."""
    opt = np.asarray(opt, float)
    other = np.asarray(other, float)
    if len(opt) < 2 or len(other) < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    a = stat(opt[rng.integers(0, len(opt), (n_boot, len(opt)))], axis=1)
    b = stat(other[rng.integers(0, len(other), (n_boot, len(other)))], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = 100.0 * ((a - b) / b if higher_is_better else (b - a) / b)
    g = g[np.isfinite(g)]
    if len(g) == 0:
        return float("nan"), float("nan")
    lo, hi = np.percentile(g, [50 * (1 - level), 100 - 50 * (1 - level)])
    return float(lo), float(hi)


def improvement_table(runs: pd.DataFrame, reference: str = "optimal", n_boot: int = 2000,
                      seed: int = 0) -> pd.DataFrame:
    """Per scene, workload and radio variant: the reference position against
    every other one — median and mean throughput gain and delay reduction in
    %, each with a 95 % bootstrap CI over runs."""
    rows = []
    for (scene, workload, radio), group in runs.groupby(["scene", "workload", "radio"], sort=False):
        ref = group[group["position"] == reference]
        if ref.empty:
            continue
        for position, other in group.groupby("position", sort=False):
            if position == reference:
                continue
            row = {"scene": scene, "workload": workload, "radio": radio, "reference": reference,
                   "position": position, "runs_optimal": len(ref), "runs_other": len(other)}
            for metric, better, label in (("throughput_mbps", True, "throughput_gain"),
                                          ("mean_delay_ms", False, "delay_reduction")):
                a, b = ref[metric].to_numpy(float), other[metric].to_numpy(float)
                for stat_name, stat in (("median", np.median), ("mean", np.mean)):
                    row[f"{stat_name}_{label}_pct"] = _gain(a, b, stat, better)
                    lo, hi = bootstrap_ci(a, b, stat, better, n_boot=n_boot, seed=seed)
                    row[f"{stat_name}_{label}_ci_low"] = lo
                    row[f"{stat_name}_{label}_ci_high"] = hi
            rows.append(row)
    return pd.DataFrame(rows)


def improvement_tables(runs: pd.DataFrame, references: Iterable[str] = ("optimal",),
                       n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """:func:`improvement_table` for each reference position (e.g. VTOPA's and
    RLTOPA's), stacked; the column ``reference`` says which."""
    parts = [improvement_table(runs, r, n_boot, seed) for r in references]
    parts = [p for p in parts if not p.empty]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def headline_table(improvement: pd.DataFrame, compared: Iterable[str] | None = None) -> pd.DataFrame:
    """'Up to' gains per workload and reference position (the largest over the
    ``compared`` positions, by median; default all others), beside the paper's
    numbers for VTOPA's ("optimal") and RLTOPA's ("rltopa") positions in A-C."""
    if compared is not None:
        improvement = improvement[improvement["position"].isin(list(compared))]
    rows = []
    for (scene, workload, radio, reference), g in improvement.groupby(
            ["scene", "workload", "radio", "reference"], sort=False):
        paper = PAPER_BY_REFERENCE.get(str(reference), {}).get(str(workload), {})
        rows.append({
            "scene": scene, "workload": workload, "radio": radio, "reference": reference,
            "up_to_throughput_gain_pct": g["median_throughput_gain_pct"].max(),
            "vs_position_throughput": g.loc[g["median_throughput_gain_pct"].idxmax(), "position"]
            if g["median_throughput_gain_pct"].notna().any() else None,
            "paper_throughput_gain_pct": paper.get("throughput_gain_pct"),
            "up_to_delay_reduction_pct": g["median_delay_reduction_pct"].max(),
            "vs_position_delay": g.loc[g["median_delay_reduction_pct"].idxmax(), "position"]
            if g["median_delay_reduction_pct"].notna().any() else None,
            "paper_delay_reduction_pct": paper.get("delay_reduction_pct"),
        })
    return pd.DataFrame(rows)


def prediction_table(groups, ues: pd.DataFrame) -> pd.DataFrame:
    """The optimiser's predicted per-UE rate (and LoS) at each position beside
    the mean throughput ns-3 measured there."""
    rows = []
    measured = (ues.groupby(["scene", "workload", "radio", "position", "ue"], sort=False)
                .agg(measured_mbps=("throughput_mbps", "mean"), measured_los=("los", "first"),
                     measured_snr_db=("snr_db", "mean"), runs=("run", "count"))
                if not ues.empty else None)
    for g in groups:
        for position, placement in g.predictions.items():
            for ue in placement["ues"]:
                key = (g.scene, g.workload, g.radio, position, ue["id"])
                m = measured.loc[key] if measured is not None and key in measured.index else None
                rows.append({
                    "scene": g.scene, "workload": g.workload, "radio": g.radio, "position": position,
                    "ue": ue["id"], "demand_mbps": ue["demand_mbps"],
                    "predicted_los": ue["los"], "predicted_snr_db": ue["snr_db"],
                    "predicted_mbps": ue["rate_mbps"],
                    "measured_los": None if m is None else bool(m["measured_los"]),
                    "measured_snr_db": None if m is None else float(m["measured_snr_db"]),
                    "measured_mbps": None if m is None else float(m["measured_mbps"]),
                    "runs": 0 if m is None else int(m["runs"]),
                })
    return pd.DataFrame(rows)


def summary_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per group and position: runs, median and mean throughput and delay."""
    if runs.empty:
        return pd.DataFrame()
    return (runs.groupby(["scene", "workload", "radio", "position"], sort=False)
            .agg(runs=("run", "count"), median_throughput_mbps=("throughput_mbps", "median"),
                 mean_throughput_mbps=("throughput_mbps", "mean"),
                 median_delay_ms=("mean_delay_ms", "median"), mean_delay_ms=("mean_delay_ms", "mean"),
                 los_ues=("los_ues", "first"), ues=("ues", "first"))
            .reset_index())


def to_markdown(df: pd.DataFrame, floatfmt: str = ".1f") -> str:
    """A GitHub-style Markdown table (no extra dependency)."""
    if df.empty:
        return "(no rows)\n"
    cols = list(df.columns)

    def fmt(v):
        if isinstance(v, (float, np.floating)):
            return "" if np.isnan(v) else format(v, floatfmt)
        return "" if v is None else str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines) + "\n"

"""Tables from a campaign's results: per run, per run and UE, the improvement
of the optimal position over the others (with bootstrap confidence
intervals), and the optimiser's prediction beside what ns-3 measured.

Besides throughput and delay, every run gets service and fairness metrics
over the UEs with a demand (offered_mbps > 0), on the demand-normalised
throughputs x_i = throughput_i / demand_i (the satisfaction, not capped):

* ``served_ues``: UEs that carry at least 10 % (:data:`SERVED_FRACTION`) of
  min(demand, fair share), the fair share being the max-min fair level of
  what their UAV's channel carried (:mod:`optimizer.service`; below
  saturation simply x_i >= 0.1);
* ``jain_index``: Jain's index (sum x)^2 / (n sum x^2), n = UEs with a
  demand; 1 when every UE gets the same share of its demand, 1/n when one UE
  gets everything, and 0 by definition when no UE receives anything (so that
  a dead position does not look perfectly fair);
* ``min_satisfaction``: min x_i.

A delay is undefined when nothing was received: results give null for it
(older ones 0.0 with rx_packets 0); both become NaN here, and every gain with
a NaN side is NaN.
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np
import pandas as pd

from optimizer.service import SERVED_SHARE, jain_index, served_in_cells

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

#: A UE counts as served when it receives at least this share of its demand.
SERVED_FRACTION = SERVED_SHARE

DELAY_FIELDS = ("mean_delay_ms", "p50_delay_ms", "p95_delay_ms")
#: Counters that only newer results give (NaN for older ones).
DROP_FIELDS = ("queue_drops", "mac_drops", "arp_drops")
SERVICE_COLUMNS = ["demand_ues", "served_ues", "jain_index", "min_satisfaction"]

RUN_COLUMNS = ["key", "scene", "workload", "load_scale", "radio", "position", "run", "uav_x", "uav_y",
               "uav_z", "throughput_mbps", "offered_mbps", *DELAY_FIELDS, "tx_packets", "rx_packets",
               "lost_packets", *DROP_FIELDS, *SERVICE_COLUMNS, "los_ues", "ues", "events",
               "wall_seconds", "ns3_version", "uavs"]


def number(v: Any) -> float:
    """A result field as a float: null, missing or not a number -> NaN."""
    try:
        return float(v) if v is not None else float("nan")
    except (TypeError, ValueError):
        return float("nan")


def delays(entry: dict[str, Any]) -> dict[str, float]:
    """The delay fields of a UE or aggregate entry, NaN where nothing was
    received (null in newer results, 0.0 with rx_packets 0 in older ones)."""
    nothing = entry.get("rx_packets") == 0
    return {f: float("nan") if nothing else number(entry.get(f)) for f in DELAY_FIELDS}


def satisfaction(offered: np.ndarray, throughput: np.ndarray) -> np.ndarray:
    """x_i = throughput_i / demand_i for the UEs with a demand (others dropped)."""
    offered = np.asarray(offered, float)
    throughput = np.asarray(throughput, float)
    has = offered > 0
    return throughput[has] / offered[has]


def served_ue_mask(offered: np.ndarray, throughput: np.ndarray, cells: np.ndarray | None = None,
                   served_fraction: float = SERVED_FRACTION) -> np.ndarray:
    """(n,) bool: which UEs of one run are served, with one fair share per UAV
    (``cells``: the UAV each UE is associated with, -1 or NaN for none; None: one UAV)."""
    offered = np.asarray(offered, float)
    c = np.zeros(len(offered), int) if cells is None else np.where(
        np.isfinite(np.asarray(cells, float)), np.asarray(cells, float), -1).astype(int)
    return served_in_cells(np.asarray(throughput, float), offered, c, served_fraction)


def service_metrics(offered: np.ndarray, throughput: np.ndarray, cells: np.ndarray | None = None,
                    served_fraction: float = SERVED_FRACTION) -> dict[str, float]:
    """demand_ues, served_ues, jain_index and min_satisfaction of one run (see
    the module docstring); NaN index and minimum when no UE has a demand."""
    x = satisfaction(offered, throughput)
    n = len(x)
    if n == 0:
        return {"demand_ues": 0, "served_ues": 0, "jain_index": float("nan"),
                "min_satisfaction": float("nan")}
    served = int(served_ue_mask(offered, throughput, cells, served_fraction).sum())
    return {"demand_ues": n, "served_ues": served, "jain_index": float(jain_index(x)),
            "min_satisfaction": float(np.min(x))}


def run_rows(labelled: Iterable[tuple[Any, dict[str, Any]]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(runs, ues) tables from (planned run, result) pairs: one row per run,
    and one per run and UE."""
    runs, ues = [], []
    for planned, result in labelled:
        labels = {"key": planned.key, "scene": planned.scene, "workload": planned.workload,
                  "load_scale": getattr(planned, "load_scale", 1.0), "radio": planned.radio,
                  "position": planned.position, "run": planned.run}
        agg = result["aggregate"]
        offered = np.array([number(u.get("offered_mbps")) for u in result["ues"]])
        thr = np.array([number(u.get("throughput_mbps")) for u in result["ues"]])
        # the UAV ns-3 associated each UE with (0 with one UAV; NaN: none)
        cells = np.array([number(u.get("uav", 0 if "uavs" not in result else None))
                          for u in result["ues"]])
        served = served_ue_mask(offered, thr, cells)
        runs.append({**labels,
                     "uav_x": result["uav"][0], "uav_y": result["uav"][1], "uav_z": result["uav"][2],
                     "throughput_mbps": number(agg.get("throughput_mbps")),
                     "offered_mbps": number(agg.get("offered_mbps")), **delays(agg),
                     "tx_packets": agg.get("tx_packets"), "rx_packets": agg.get("rx_packets"),
                     "lost_packets": agg.get("lost_packets"),
                     **{f: number(agg.get(f)) for f in DROP_FIELDS},
                     **service_metrics(offered, thr, cells),
                     "los_ues": sum(1 for u in result["ues"] if u["los"]), "ues": len(result["ues"]),
                     "events": result.get("events"), "wall_seconds": result.get("wall_seconds"),
                     "ns3_version": result.get("ns3_version"),
                     # a multi-UAV run: uav_x/y/z are its first UAV's
                     "uavs": len(result.get("uavs") or [result["uav"]])})
        for ue, o, t, c, s in zip(result["ues"], offered, thr, cells, served):
            x = t / o if o > 0 else float("nan")
            ues.append({**labels, "ue": ue["id"], "los": ue["los"], "distance_m": ue.get("distance_m"),
                        "offered_mbps": o, "throughput_mbps": t, "satisfaction": x,
                        "served": bool(s), **delays(ue),
                        "tx_packets": ue.get("tx_packets"), "rx_packets": ue.get("rx_packets"),
                        "lost_packets": ue.get("lost_packets"),
                        **{f: number(ue.get(f)) for f in DROP_FIELDS},
                        "path_loss_db": ue.get("path_loss_db"), "snr_db": ue.get("snr_db"),
                        "mcs": ue.get("mcs"),
                        "uav": c})
    return pd.DataFrame(runs, columns=RUN_COLUMNS), pd.DataFrame(ues)


def _median(values: pd.Series) -> float:
    """The median of the values there are; NaN (without a warning) if none."""
    values = values.dropna()
    return float(values.median()) if len(values) else float("nan")


def _column(frame: pd.DataFrame, name: str) -> pd.Series:
    """A column, or NaN for hand-made or older tables that lack it."""
    return frame[name] if name in frame else pd.Series(np.nan, index=frame.index)


def _gain(opt: np.ndarray, other: np.ndarray, stat, higher_is_better: bool) -> float:
    if len(opt) == 0 or len(other) == 0:
        return float("nan")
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
            for metric in ("served_ues", "jain_index"):
                row[f"{metric}_reference"] = _median(_column(ref, metric))
                row[f"{metric}_other"] = _median(_column(other, metric))
            for metric, better, label in (("throughput_mbps", True, "throughput_gain"),
                                          ("mean_delay_ms", False, "delay_reduction")):
                # Runs without a delay (nothing received) have none to compare: left out;
                # a side without any gives NaN gains.
                a, b = ref[metric].to_numpy(float), other[metric].to_numpy(float)
                a, b = a[np.isfinite(a)], b[np.isfinite(b)]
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


def _best(g: pd.DataFrame, column: str) -> tuple[float, Any, float]:
    """The largest value of ``column`` in g, the position that gives it, and
    that position's served UEs (NaN, None, NaN when there is none)."""
    values = g[column] if column in g else pd.Series(dtype=float)
    if not values.notna().any():
        return float("nan"), None, float("nan")
    at = values.idxmax()
    return float(values[at]), g.loc[at, "position"], float(_column(g, "served_ues_other")[at])


def headline_table(improvement: pd.DataFrame, compared: Iterable[str] | None = None) -> pd.DataFrame:
    """'Up to' gains per workload and reference position (the largest over the
    ``compared`` positions, by median; default all others), beside the paper's
    numbers for VTOPA's ("optimal") and RLTOPA's ("rltopa") positions in A-C.

    A position that leaves UEs unserved frees airtime for the others, so each
    "up to" also says how many UEs both sides serve, and is given again over
    the positions that serve at least as many UEs as the reference
    (``*_same_service*``: a like-for-like comparison)."""
    if compared is not None:
        improvement = improvement[improvement["position"].isin(list(compared))]
    rows = []
    for (scene, workload, radio, reference), g in improvement.groupby(
            ["scene", "workload", "radio", "reference"], sort=False):
        paper = PAPER_BY_REFERENCE.get(str(reference), {}).get(str(workload), {})
        served_ref = float(_column(g, "served_ues_reference").iloc[0])
        same = g[_column(g, "served_ues_other") >= served_ref]
        row = {"scene": scene, "workload": workload, "radio": radio, "reference": reference,
               "served_ues_reference": served_ref,
               "jain_index_reference": float(_column(g, "jain_index_reference").iloc[0])}
        for metric, label in (("throughput_gain", "throughput"), ("delay_reduction", "delay")):
            column = f"median_{metric}_pct"
            up_to, vs, served = _best(g, column)
            up_to_same, vs_same, served_same = _best(same, column)
            row.update({f"up_to_{metric}_pct": up_to, f"vs_position_{label}": vs,
                        f"served_ues_vs_{label}": served,
                        f"up_to_{metric}_same_service_pct": up_to_same,
                        f"vs_position_{label}_same_service": vs_same,
                        f"served_ues_vs_{label}_same_service": served_same,
                        f"paper_{metric}_pct": paper.get(f"{metric}_pct")})
        rows.append(row)
    return pd.DataFrame(rows)


def prediction_table(groups, ues: pd.DataFrame) -> pd.DataFrame:
    """The optimiser's predicted per-UE rate (and LoS) at each position beside
    the mean throughput ns-3 measured there."""
    rows = []
    if not ues.empty:
        ues = ues.assign(mean_delay_ms=pd.to_numeric(ues["mean_delay_ms"], errors="coerce"),
                         mcs=pd.to_numeric(ues["mcs"], errors="coerce"))
    measured = (ues.groupby(["scene", "workload", "radio", "position", "ue"], sort=False)
                .agg(measured_mbps=("throughput_mbps", "mean"), measured_los=("los", "first"),
                     measured_snr_db=("snr_db", "mean"), measured_mcs=("mcs", "median"),
                     measured_delay_ms=("mean_delay_ms", "median"),
                     measured_served_share=("served", "mean"), runs=("run", "count"))
                if not ues.empty else None)
    for g in groups:
        for position, placement in g.predictions.items():
            for ue in placement["ues"]:
                key = (g.scene, g.workload, g.radio, position, ue["id"])
                m = measured.loc[key] if measured is not None and key in measured.index else None
                rows.append({
                    "scene": g.scene, "workload": g.workload, "radio": g.radio, "position": position,
                    "ue": ue["id"], "demand_mbps": ue["demand_mbps"],
                    "model": placement.get("model", {}).get("name"),
                    "predicted_los": ue["los"], "predicted_snr_db": ue["snr_db"],
                    "predicted_mbps": ue["rate_mbps"], "predicted_served": ue.get("served"),
                    "predicted_mcs": ue.get("link_mcs"),
                    "predicted_delay_ms": ue.get("predicted_delay_ms"),
                    "measured_los": None if m is None else bool(m["measured_los"]),
                    "measured_snr_db": None if m is None else float(m["measured_snr_db"]),
                    "measured_mbps": None if m is None else float(m["measured_mbps"]),
                    "measured_mcs": None if m is None else number(m["measured_mcs"]),
                    "measured_delay_ms": None if m is None else number(m["measured_delay_ms"]),
                    # served (optimizer.service, per UAV) in at least half of the runs
                    "measured_served": None if m is None else bool(m["measured_served_share"] >= 0.5),
                    "runs": 0 if m is None else int(m["runs"]),
                })
    return pd.DataFrame(rows)


def prediction_summary(prediction: pd.DataFrame) -> pd.DataFrame:
    """Per position: the predicted aggregate beside the measured one (mean over runs), its
    error, and how many UEs' service the prediction got right."""
    if prediction.empty or prediction["measured_mbps"].isna().all():
        return pd.DataFrame()
    p = prediction.dropna(subset=["measured_mbps"])
    served_ok = p["predicted_served"].astype(bool) == p["measured_served"].astype(bool)
    out = (p.assign(served_ok=served_ok)
           .groupby(["scene", "workload", "radio", "position"], sort=False)
           .agg(model=("model", "first"), predicted_mbps=("predicted_mbps", "sum"),
                measured_mbps=("measured_mbps", "sum"), served_right=("served_ok", "sum"),
                ues=("ue", "count"))
           .reset_index())
    out["error_pct"] = 100.0 * (out["predicted_mbps"] - out["measured_mbps"]) / out["measured_mbps"]
    return out


def summary_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per group and position: runs, median and mean throughput and delay
    (over the runs with a delay: ``delay_runs``), and the service metrics'
    median over runs (under their per-run names) with their range."""
    if runs.empty:
        return pd.DataFrame()
    runs = runs.assign(**{c: _column(runs, c) for c in
                          ["load_scale", "p50_delay_ms", "p95_delay_ms", "queue_drops", *SERVICE_COLUMNS]
                          if c not in runs})
    if "uavs" not in runs:  # tables from before several UAVs: one each
        runs = runs.assign(uavs=1)
    return (runs.groupby(["scene", "workload", "radio", "position"], sort=False)
            .agg(load_scale=("load_scale", "first"), runs=("run", "count"),
                 median_throughput_mbps=("throughput_mbps", "median"),
                 mean_throughput_mbps=("throughput_mbps", "mean"),
                 median_delay_ms=("mean_delay_ms", "median"), mean_delay_ms=("mean_delay_ms", "mean"),
                 delay_runs=("mean_delay_ms", "count"),
                 median_p50_delay_ms=("p50_delay_ms", "median"),
                 median_p95_delay_ms=("p95_delay_ms", "median"),
                 median_queue_drops=("queue_drops", "median"),
                 demand_ues=("demand_ues", "max"),
                 served_ues=("served_ues", "median"), served_ues_min=("served_ues", "min"),
                 served_ues_max=("served_ues", "max"),
                 jain_index=("jain_index", "median"), jain_index_min=("jain_index", "min"),
                 jain_index_max=("jain_index", "max"),
                 min_satisfaction=("min_satisfaction", "median"),
                 los_ues=("los_ues", "first"), ues=("ues", "first"), uavs=("uavs", "max"))
            .reset_index())


#: Markdown number formats by column-name fragment (first match; else floatfmt).
MARKDOWN_FORMATS = (("jain_index", ".3f"), ("satisfaction", ".3f"))


def to_markdown(df: pd.DataFrame, floatfmt: str = ".1f") -> str:
    """A GitHub-style Markdown table (no extra dependency); NaN and None are "-"."""
    if df.empty:
        return "(no rows)\n"
    cols = list(df.columns)
    formats = [next((f for frag, f in MARKDOWN_FORMATS if frag in str(c)), floatfmt) for c in cols]

    def fmt(v, f: str) -> str:
        if v is None or (isinstance(v, (float, np.floating)) and np.isnan(v)) or v is pd.NA:
            return "-"
        if isinstance(v, (float, np.floating)):
            return format(v, f)
        return str(v)

    lines = ["| " + " | ".join(map(str, cols)) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(v, f) for v, f in zip(row, formats)) + " |"
              for row in df.itertuples(index=False)]
    return "\n".join(lines) + "\n"

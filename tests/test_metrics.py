"""Service and fairness metrics, undefined delays and the like-for-like
headline, on hand-made run results."""

from __future__ import annotations

import logging
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from harness import aggregate, figures


def result(thr: list[float], demand: list[float], delay: list[float | None] | None = None,
           **aggregate_extra) -> dict:
    """A vtopa-result/1 with just what the tables read; delay None = nothing received."""
    delay = delay if delay is not None else [5.0] * len(thr)
    ues = [{"id": f"UE{i + 1}", "los": True, "offered_mbps": d, "throughput_mbps": t,
            "mean_delay_ms": dl, "tx_packets": 100, "rx_packets": 0 if dl is None else 50,
            "lost_packets": 100 if dl is None else 50, "path_loss_db": 80.0, "snr_db": 20.0}
           for i, (t, d, dl) in enumerate(zip(thr, demand, delay))]
    received = [dl for dl in delay if dl is not None]
    agg = {"throughput_mbps": sum(thr), "offered_mbps": sum(demand),
           "mean_delay_ms": float(np.mean(received)) if received else None,
           "tx_packets": 100 * len(thr), "rx_packets": 50 * len(received), "lost_packets": 0}
    agg.update(aggregate_extra)
    return {"format": "vtopa-result/1", "uav": [1.0, 2.0, 3.0], "aggregate": agg, "ues": ues}


def planned(position: str = "optimal", run: int = 1, workload: str = "A") -> SimpleNamespace:
    return SimpleNamespace(key=f"{position}-{run}", scene="s", workload=workload, radio=0,
                           position=position, run=run)


# --- the three metrics -------------------------------------------------------------------------

def test_two_ues_one_at_half_its_demand():
    m = aggregate.service_metrics([10, 10], [10, 5])
    assert m == {"demand_ues": 2, "served_ues": 2, "jain_index": pytest.approx(0.9),
                 "min_satisfaction": pytest.approx(0.5)}


def test_a_ue_at_four_percent_of_its_demand_beside_one_at_half_is_not_served():
    m = aggregate.service_metrics([100, 100, 58.5], [4, 50, 5.85])  # 0.04, 0.5, exactly 0.1
    assert m["served_ues"] == 2
    assert m["min_satisfaction"] == pytest.approx(0.04)
    x = np.array([0.04, 0.5, 0.1])
    assert m["jain_index"] == pytest.approx(x.sum() ** 2 / (3 * (x ** 2).sum()))


def test_below_a_tenth_of_a_light_demand_is_not_served():
    # nobody is short of the channel: UE2's 0.9 of 10 Mbit/s is a lost UE, not a share
    assert aggregate.service_metrics([10, 10], [10, 0.9])["served_ues"] == 1
    assert aggregate.service_metrics([10, 10], [10, 1.0])["served_ues"] == 2


def test_at_saturation_every_ue_with_its_dcf_share_is_served():
    # 4 UEs asking 350 Mbit/s each share a 110 Mbit/s channel; one never associates.
    # Every associated UE is far below 10 % of its demand, but gets its turn: served.
    m = aggregate.service_metrics([350] * 4, [30, 28, 25, 0])
    assert m["served_ues"] == 3
    # one starved to under a tenth of what the best-off UE carries is not
    assert aggregate.service_metrics([350] * 3, [30, 28, 2.9])["served_ues"] == 2


def test_dropping_a_ue_never_raises_the_served_count_at_saturation():
    # the perverse incentive of "10 % of demand": with the UE dropped, the others'
    # shares rise; the served count must not
    kept = aggregate.service_metrics([300] * 5, [24, 24, 24, 24, 24])["served_ues"]
    dropped = aggregate.service_metrics([300] * 5, [30, 30, 30, 30, 0])["served_ues"]
    assert kept == 5 and dropped == 4


def test_each_uav_is_its_own_channel():
    # UE3 shares UAV 1 with UE4, both far below their demands: served there (equal
    # shares of a slow channel); on UAV 0's channel beside UE1 UE3 would not be
    offered, thr = [100, 100, 100, 100], [80, 70, 2, 2.5]
    assert aggregate.service_metrics(offered, thr, cells=[0, 0, 1, 1])["served_ues"] == 4
    assert aggregate.service_metrics(offered, thr)["served_ues"] == 2
    # a UE alone on its UAV is held to its demand
    assert aggregate.service_metrics(offered, thr, cells=[0, 0, 1, 2])["served_ues"] == 2
    assert aggregate.service_metrics([100, 100], [80, 10], cells=[0, 1])["served_ues"] == 2
    # a UE associated with no UAV (NaN) is never served
    assert aggregate.service_metrics(offered, thr, cells=[0, 0, np.nan, 1])["served_ues"] == 2


def test_nobody_receives_anything():
    m = aggregate.service_metrics([10, 20, 30], [0, 0, 0])
    assert m == {"demand_ues": 3, "served_ues": 0, "jain_index": 0.0, "min_satisfaction": 0.0}


def test_ues_without_demand_do_not_count_and_shares_are_not_capped():
    # UE3 has no demand; UE1 gets twice its demand (x = 2, not capped at 1).
    m = aggregate.service_metrics([10, 10, 0], [20, 10, 7])
    assert m["demand_ues"] == 2 and m["served_ues"] == 2
    assert m["jain_index"] == pytest.approx(9 / (2 * 5)) and m["min_satisfaction"] == pytest.approx(1.0)
    empty = aggregate.service_metrics([0, 0], [1, 1])
    assert empty["demand_ues"] == 0 and empty["served_ues"] == 0 and np.isnan(empty["jain_index"])


def test_equal_shares_give_one_and_one_winner_gives_one_over_n():
    assert aggregate.service_metrics([10, 20, 40], [5, 10, 20])["jain_index"] == pytest.approx(1.0)
    assert aggregate.service_metrics([10] * 4, [10, 0, 0, 0])["jain_index"] == pytest.approx(0.25)


def test_run_rows_carry_the_metrics_the_new_fields_and_nan_for_old_results():
    new = result([10, 5], [10, 10], p50_delay_ms=3.0, p95_delay_ms=9.5, queue_drops=7)
    old = result([10, 0.5], [10, 10])  # an older result: no p50/p95/queue_drops
    runs, ues = aggregate.run_rows([(planned(run=1), new), (planned(run=2), old)])
    assert list(runs.columns) == aggregate.RUN_COLUMNS
    first, second = runs.iloc[0], runs.iloc[1]
    assert (first["served_ues"], first["jain_index"], first["min_satisfaction"]) == (2, pytest.approx(0.9), 0.5)
    assert first["p50_delay_ms"] == 3.0 and first["p95_delay_ms"] == 9.5 and first["queue_drops"] == 7
    assert second["served_ues"] == 1 and second["min_satisfaction"] == pytest.approx(0.05)
    for column in ("p50_delay_ms", "p95_delay_ms", "queue_drops", "mac_drops", "arp_drops"):
        assert np.isnan(second[column]), column
    assert first["load_scale"] == 1.0
    assert list(ues["satisfaction"]) == [1.0, 0.5, 1.0, 0.05]
    assert list(ues["served"]) == [True, True, True, False]


# --- delays that are undefined ------------------------------------------------------------------

def test_none_delays_become_nan_and_old_zero_delays_of_nothing_received_too():
    dead = result([0, 0], [10, 10], [None, None], p50_delay_ms=None, p95_delay_ms=None)
    half = result([10, 0], [10, 10], [4.0, None])
    old_dead = result([0, 0], [10, 10], [None, None])
    old_dead["aggregate"]["mean_delay_ms"] = 0.0  # what older results wrote when rx_packets was 0
    for ue in old_dead["ues"]:
        ue["mean_delay_ms"] = 0.0
    runs, ues = aggregate.run_rows([(planned(run=1), dead), (planned(run=2), half),
                                    (planned(run=3), old_dead)])
    assert runs["mean_delay_ms"].isna().tolist() == [True, False, True]
    assert runs["p95_delay_ms"].isna().all()
    assert ues["mean_delay_ms"].isna().tolist() == [True, True, False, True, True, True]
    assert runs.loc[0, "jain_index"] == 0.0 and runs.loc[0, "served_ues"] == 0
    md = aggregate.to_markdown(runs[["run", "mean_delay_ms", "jain_index"]])
    assert md.splitlines()[2:] == ["| 1 | - | 0.000 |", "| 2 | 4.0 | 0.500 |", "| 3 | - | 0.000 |"]


def test_gains_with_a_nan_side_are_nan_not_computed_from_zero():
    rows = []
    for position, thr, delays in (("optimal", 10.0, [None, None]), ("left", 8.0, [4.0, 4.0]),
                                  ("up", 5.0, [2.0, None])):
        for run, d in enumerate(delays, 1):
            rows.append((planned(position, run), result([thr], [10], [d])))
    runs, _ = aggregate.run_rows(rows)
    imp = aggregate.improvement_table(runs, n_boot=50).set_index("position")
    assert imp.loc["left", "median_throughput_gain_pct"] == pytest.approx(25.0)
    for col in ("median_delay_reduction_pct", "mean_delay_reduction_pct", "median_delay_reduction_ci_low"):
        assert np.isnan(imp.loc["left", col]) and np.isnan(imp.loc["up", col]), col
    # the reverse: left against up, whose one run without a delay is left out
    imp = aggregate.improvement_table(runs, reference="left", n_boot=50).set_index("position")
    assert imp.loc["up", "median_delay_reduction_pct"] == pytest.approx(-100.0)
    assert np.isnan(imp.loc["optimal", "median_delay_reduction_pct"])
    summary = aggregate.summary_table(runs).set_index("position")
    assert summary.loc["up", "delay_runs"] == 1 and summary.loc["up", "median_delay_ms"] == 2.0
    assert summary.loc["optimal", "delay_runs"] == 0 and np.isnan(summary.loc["optimal", "median_delay_ms"])


def test_delay_cdf_leaves_out_runs_without_delay_and_says_so(tmp_path, caplog):
    rows = [(planned(p, r), result([t], [10], [d])) for p, t, d in
            (("optimal", 10.0, None), ("left", 8.0, 4.0), ("up", 5.0, 2.0)) for r in (1, 2)]
    runs, ues = aggregate.run_rows(rows)
    with caplog.at_level(logging.WARNING, logger="harness.figures"):
        paths = figures.campaign_figures(runs, tmp_path, ues)
    assert "VTOPA 2 of 2" in caplog.text and "delay-cdf" in caplog.text
    names = {p.name for p in paths}
    for stem in ("throughput-ccdf", "delay-cdf", "service", "per-ue"):
        for suffix in (".png", ".pdf"):
            assert f"s-A-{stem}{suffix}" in names and (tmp_path / f"s-A-{stem}{suffix}").stat().st_size > 1000


# --- per position and the headline ----------------------------------------------------------

def test_summary_gives_the_medians_under_the_run_names_and_their_range():
    rows = [(planned("optimal", 1), result([10, 5], [10, 10])),
            (planned("optimal", 2), result([10, 0.5], [10, 10])),
            (planned("optimal", 3), result([10, 10], [10, 10]))]
    runs, _ = aggregate.run_rows(rows)
    s = aggregate.summary_table(runs).iloc[0]
    assert s["served_ues"] == 2 and s["served_ues_min"] == 1 and s["served_ues_max"] == 2
    assert s["jain_index"] == pytest.approx(0.9) and s["jain_index_max"] == pytest.approx(1.0)
    assert s["min_satisfaction"] == pytest.approx(0.5) and s["demand_ues"] == 2 and s["load_scale"] == 1.0


def hand_runs(positions: dict[str, tuple[float, float, int]]) -> pd.DataFrame:
    """Two identical runs per position: (throughput, delay, served UEs)."""
    rows = [{"scene": "s", "workload": "A", "radio": 0, "position": p, "run": r, "throughput_mbps": thr,
             "mean_delay_ms": delay, "served_ues": served, "jain_index": served / 8}
            for p, (thr, delay, served) in positions.items() for r in (1, 2)]
    return pd.DataFrame(rows)


def test_headline_says_who_serves_how_many_and_restricts_to_the_same_service():
    runs = hand_runs({"optimal": (300, 100, 8), "front": (150, 400, 5), "left": (270, 110, 8),
                      "up": (240, 80, 8), "right": (330, 50, 7)})
    imp = aggregate.improvement_table(runs, n_boot=50)
    row = imp.set_index("position").loc["front"]
    assert (row["served_ues_reference"], row["served_ues_other"]) == (8, 5)
    assert row["jain_index_reference"] == 1.0 and row["jain_index_other"] == 5 / 8
    head = aggregate.headline_table(imp).iloc[0]
    assert head["served_ues_reference"] == 8 and head["jain_index_reference"] == 1.0
    # over all positions: front, which serves 5 UEs, gives the largest gains
    assert head["up_to_throughput_gain_pct"] == pytest.approx(100.0) and head["vs_position_throughput"] == "front"
    assert head["served_ues_vs_throughput"] == 5
    assert head["up_to_delay_reduction_pct"] == pytest.approx(75.0) and head["vs_position_delay"] == "front"
    # like for like: only left and up serve 8 (right serves 7)
    assert head["up_to_throughput_gain_same_service_pct"] == pytest.approx(25.0)
    assert head["vs_position_throughput_same_service"] == "up"
    assert head["served_ues_vs_throughput_same_service"] == 8
    assert head["up_to_delay_reduction_same_service_pct"] == pytest.approx(100 * 10 / 110)
    assert head["vs_position_delay_same_service"] == "left"


def test_headline_without_a_position_of_the_same_service_is_nan():
    runs = hand_runs({"optimal": (300, 100, 8), "front": (150, 400, 5)})
    head = aggregate.headline_table(aggregate.improvement_table(runs, n_boot=50)).iloc[0]
    assert head["up_to_throughput_gain_pct"] == pytest.approx(100.0)
    assert np.isnan(head["up_to_throughput_gain_same_service_pct"])
    assert head["vs_position_throughput_same_service"] is None
    assert np.isnan(head["served_ues_vs_delay_same_service"])
    md = aggregate.to_markdown(aggregate.headline_table(aggregate.improvement_table(runs, n_boot=50)))
    assert "| - |" in md

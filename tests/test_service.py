"""Who is served (optimizer.service): one rule for the model, the runs, the per-UAV
counts of the scenario program and the co-simulation.  Hand-made numbers, then a
real saturated two-UAV ns-3 run whose C++ count must equal the Python rule."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness import aggregate
from optimizer.service import SERVED_SHARE, served_in_cells, served_mask


def test_light_load_is_ten_percent_of_demand():
    assert served_mask([10.0, 1.0, 0.99], [10.0, 10.0, 10.0]).tolist() == [True, True, False]


def test_saturation_is_ten_percent_of_the_best_off_other_ue():
    # 3 UEs asking 500 Mbit/s share ~90: all far below 10 % of demand, all served
    assert served_mask([30.0, 32.0, 28.0], [500.0] * 3).all()
    # the best-off UE is held to the second best, not to itself
    assert served_mask([300.0, 20.0], [500.0, 500.0]).tolist() == [True, False]
    assert served_mask([300.0, 30.0], [500.0, 500.0]).tolist() == [True, True]


def test_a_lone_ue_is_held_to_its_demand_and_nothing_is_never_served():
    assert served_mask([5.0], [100.0]).tolist() == [False]
    assert served_mask([10.0], [100.0]).tolist() == [True]
    assert not served_mask([0.0, 0.0], [10.0, 10.0]).any()
    # no demand: never served, and not a reference for the others
    assert served_mask([50.0, 1.0], [0.0, 100.0]).tolist() == [False, False]


def test_rows_are_positions():
    thr = np.array([[30.0, 30.0], [30.0, 2.0]])
    assert served_mask(thr, np.array([500.0, 500.0])).tolist() == [[True, True], [True, False]]


def test_cells_are_channels():
    thr, d = [80.0, 70.0, 2.0, 2.5], [100.0] * 4
    assert served_in_cells(thr, d, [0, 0, 1, 1]).tolist() == [True, True, True, True]
    assert served_in_cells(thr, d, [0, 0, 0, 0]).tolist() == [True, True, False, False]
    assert served_in_cells(thr, d, [0, 0, -1, 1]).tolist() == [True, True, False, False]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(1.0, 1000.0), min_size=2, max_size=12),
       st.floats(0.01, 0.5), st.integers(0, 11))
def test_dropping_a_ue_under_equal_sharing_never_adds_served_ues(demands, per_ue_share, drop):
    """The perverse incentive of "10 % of demand": a channel of capacity C shared
    equally (DCF at saturation).  Dropping a UE raises the others' shares; the count
    of the others that are served must not change, and the dropped one is lost."""
    d = np.array(demands)
    n = len(d)
    drop %= n
    cap = per_ue_share * d.sum()
    def share(active):  # equal throughput, capped by demand (water-filling)
        thr = np.zeros(n)
        left, idx = cap, [i for i in np.argsort(d) if active[i]]
        for k, i in enumerate(idx):
            thr[i] = min(d[i], left / (len(idx) - k))
            left -= thr[i]
        return thr
    everyone = np.ones(n, bool)
    without = everyone.copy()
    without[drop] = False
    before = served_mask(share(everyone), d)
    after = served_mask(share(without), d)
    assert before.all(), "equal sharing serves everyone"
    assert not after[drop] and after.sum() == n - 1


def test_the_campaign_metric_is_this_rule():
    thr, d = np.array([30.0, 32.0, 0.0, 2.0]), np.array([500.0, 500.0, 500.0, 500.0])
    assert aggregate.service_metrics(d, thr)["served_ues"] == int(served_mask(thr, d).sum()) == 2
    assert SERVED_SHARE == pytest.approx(0.1)


@pytest.mark.ns3
def test_the_scenario_programs_per_uav_count_is_the_same_rule(tmp_path):
    """Two UAVs, each with two saturated UEs (5 Gbit/s asked of a channel that carries
    about 600): every UE far below 10 % of its demand.  ns-3's per-UAV served_ues,
    the harness's served_ues and the rule on the per-UE throughputs agree."""
    from simkit import simulate
    from test_multi_uav_ns3 import two_uavs

    doc = two_uavs()
    # 0.2 s measured after the 0.4 s warm-up: a UE carries 240-300 Mbit/s either way, and the
    # cost of a run is the 20 Gbit/s offered (0.8 s: about 16 CPU-seconds, 0.6 s: 9)
    doc["demands_mbps"] = {u: 5000.0 for u in doc["demands_mbps"]}
    doc["duration_s"] = 0.6
    result = simulate(tmp_path, doc)
    ues = {u["id"]: u for u in result["ues"]}
    for k, uav in enumerate(result["uavs"]):
        ids = uav["assigned_ues"]
        thr = np.array([ues[i]["throughput_mbps"] for i in ids])
        assert (thr < 0.1 * 5000.0).all() and (thr > 0).all(), thr
        assert uav["served_ues"] == int(served_mask(thr, np.full(len(ids), 5000.0)).sum()) == 2
    planned = type("P", (), {"key": "k", "scene": "s", "workload": "w", "radio": "r",
                             "position": "p", "run": 1})()
    runs, table = aggregate.run_rows([(planned, result)])
    assert runs["served_ues"].tolist() == [4] and table["served"].all()


def test_the_prediction_summary_compares_with_the_measured_rule():
    # UE2 carries 20 of 500 Mbit/s beside UE1's 25: served (its DCF share) though
    # below 10 % of its demand; a prediction that says so is right
    pred = pd.DataFrame({
        "scene": "s", "workload": "C", "radio": 0, "position": "p", "model": "airtime",
        "ue": ["UE1", "UE2", "UE3"], "demand_mbps": [500.0, 500.0, 500.0],
        "predicted_mbps": [24.0, 24.0, 0.0], "predicted_served": [True, True, False],
        "measured_mbps": [25.0, 20.0, 0.0], "measured_served": [True, True, False]})
    out = aggregate.prediction_summary(pred)
    assert out["served_right"].tolist() == [3] and out["ues"].tolist() == [3]

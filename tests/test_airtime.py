"""The airtime model on hand-made numbers: water-filling, MAC timing, calibration
tables, objectives.  (Against ns-3 itself: tests/test_airtime_ns3.py.)"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from optimizer import evaluate_at, place
from optimizer.airtime import (AirtimeModel, Calibration, CalibrationError, Queues,
                               calibration_from_dict, check_calibration, jain_index, link_mcs,
                               load_calibration, share_airtime, window_mean_delay_s)
from optimizer.mac80211ac import AccessTable, MacConfig, block_ack_us, max_mpdus, ppdu_us
from optimizer import mcs
from optimizer.api import build_problem
from optimizer.methods import METHODS

from simkit import building, scene

RADIO = {"standard": "802.11ac", "channel_width_mhz": 160, "guard_interval_ns": 800,
         "packet_size_bytes": 1400, "station_manager": "ns3::IdealWifiManager"}


def cal(**kw) -> Calibration:
    doc = {"format": "vtopa-airtime-calibration/1",
           "contention": {"1": {"base_us": 110.0, "per_ppdu": 0.0},
                          "2": {"base_us": 80.0, "per_ppdu": 0.1},
                          "4": {"base_us": 70.0, "per_ppdu": 0.2},
                          "8": {"base_us": 75.0, "per_ppdu": 0.4}},
           "queue_start_s": 0.2, "min_rx_dbm": -82.0, "radio": dict(RADIO),
           "simulator": {"ns3_version": "3.37", "simulator_id": "abc"}}
    doc.update(kw)
    return calibration_from_dict(doc, "test-cal.json")


def wf(demand, full, fixed, bits, upb, part=None):
    a = [np.atleast_2d(np.asarray(v, float)) for v in (demand, full, fixed, bits, upb)]
    p = np.ones_like(a[0], bool) if part is None else np.atleast_2d(np.asarray(part, bool))
    return share_airtime(a[0], p, a[1], a[2], a[3], a[4])


def test_water_filling_all_saturated_get_equal_bits_per_access():
    thr, sat, lam = wf([100, 100], [1000, 500], [100, 100], [10000, 10000], [0.09, 0.04])
    assert sat.all()
    assert lam[0] == pytest.approx(1 / 1500)
    np.testing.assert_allclose(thr[0], [10000 / 1500] * 2)


def test_water_filling_light_station_gets_its_demand_and_frees_airtime():
    thr, sat, lam = wf([1, 100], [1000, 500], [100, 100], [10000, 10000], [0.09, 0.04])
    assert sat[0].tolist() == [False, True]
    # lambda = (1 - 1 Mbit/s * 0.09 us/bit) / (500 + 100) accesses per us
    assert lam[0] == pytest.approx(0.91 / 600)
    np.testing.assert_allclose(thr[0], [1.0, 10000 * 0.91 / 600])


def test_water_filling_unsaturated_channel_gives_every_demand():
    thr, sat, lam = wf([1, 2], [1000, 500], [100, 100], [10000, 10000], [0.09, 0.04])
    assert not sat.any() and math.isnan(lam[0])
    np.testing.assert_allclose(thr[0], [1.0, 2.0])


def test_water_filling_ignores_stations_that_do_not_take_part():
    thr, sat, _ = wf([100, 100], [1000, 500], [100, 100], [10000, 10000], [0.09, 0.04],
                     part=[False, True])
    np.testing.assert_allclose(thr[0], [0.0, 10000 / 500])
    assert sat[0].tolist() == [False, True]


def test_water_filling_is_vectorised_over_positions():
    d = np.array([[100, 100], [1, 100], [1, 2]], float)
    full = np.array([[1000, 500]] * 3, float)
    thr, sat, _ = share_airtime(d, np.ones_like(d, bool), full, np.full_like(d, 100.0),
                                np.full_like(d, 10000.0), np.array([[0.09, 0.04]] * 3))
    np.testing.assert_allclose(thr[:, 1], [10000 / 1500, 10000 * 0.91 / 600, 2.0])


def test_performance_anomaly_slow_station_slows_the_fast_one():
    """Two saturated stations at MCS 0 and MCS 8: equal accesses, so the fast one gets
    about as much as the slow one's round allows, far below its rate alone."""
    tab = AccessTable.build(MacConfig())
    m = np.array([[0, 8]])
    x = 75.0
    thr, sat, _ = share_airtime(np.array([[100.0, 800.0]]), np.ones((1, 2), bool),
                                tab.full_us[m] + x, tab.fixed_us[m] + x, tab.bits_full[m],
                                tab.us_per_bit[m])
    round_us = tab.full_us[0] + tab.full_us[8] + 2 * x
    np.testing.assert_allclose(thr[0], [tab.bits_full[0] / round_us, tab.bits_full[8] / round_us])
    assert thr[0, 1] < 0.2 * tab.bits_full[8] / (tab.full_us[8] + x)


def test_mac_timing_matches_the_standard_by_hand():
    cfg = MacConfig()
    assert cfg.subframe_bytes == 1472          # 4 + 1400 + 66, padded to 4
    k = max_mpdus(cfg, np.arange(10))
    assert k[0] == 27                          # 5.484 ms limit at 58.5 Mbit/s
    assert (k[1:] == 44).all()                 # 65 535-byte limit
    # MCS 5, 44 MPDUs: 16 + 8 * 64766 + 6 bits over 1872 bits per 4 us symbol = 277 symbols
    assert ppdu_us(cfg, np.array([5]), np.array([44]))[0] == pytest.approx(40 + 4 * 277)
    # BlockAck at 6, 12 and 24 Mbit/s: 12, 6 and 3 symbols after a 20 us preamble
    np.testing.assert_allclose(block_ack_us(cfg, np.array([0, 1, 2, 3, 9])), [68, 44, 44, 32, 32])


def test_link_mcs_is_idealwifimanagers_choice():
    thr = mcs.SNR_REQ_DB
    snr = np.array([-5.0, thr[0], thr[3] - 0.01, thr[3], thr[9] + 10])
    assert link_mcs(snr).tolist() == [0, 0, 2, 3, 9]


def test_jain_index_by_hand():
    assert jain_index(np.array([1.0, 0.5])) == pytest.approx(0.9)
    assert jain_index(np.array([1.0, 1.0, 1.0])) == pytest.approx(1.0)
    assert jain_index(np.array([1.0, 0.0, 0.0, 0.0])) == pytest.approx(0.25)
    assert jain_index(np.zeros(3)) == 0.0


def test_window_delay_of_a_filling_queue_by_hand():
    q = Queues(tc_queue_max_packets=10**9, mac_queue_max_packets=10**9,
               mac_queue_max_delay_ms=1e12, warmup_s=1.0, duration_s=5.0)
    # offered twice the carried: the delay grows at 1/2 s per s from t0 = 0.2 s;
    # mean of 0.5 (t - 0.2) over [1, 5] = 0.5 * (3 - 0.2)
    d = window_mean_delay_s(np.array([2000.0]), np.array([1000.0]), q, 0.2)
    assert d[0] == pytest.approx(0.5 * 2.8)
    # a queue of 1000 packets at 1000 packets/s caps the delay at 1 s (+ the MAC's 0.1 s)
    q = Queues(tc_queue_max_packets=1000, mac_queue_max_packets=100, mac_queue_max_delay_ms=500,
               warmup_s=1.0, duration_s=5.0)
    capped = window_mean_delay_s(np.array([2000.0]), np.array([1000.0]), q, 0.2)
    t_cap = 0.2 + 1.1 / 0.5                     # reached at t = 2.4 s
    want = (0.5 * ((t_cap - 0.2) ** 2 - 0.8 ** 2) / 2 + 1.1 * (5 - t_cap)) / 4
    assert capped[0] == pytest.approx(want)


def test_calibration_round_trip_and_validation(tmp_path):
    c = cal()
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(c.to_dict()))
    back = load_calibration(path)
    assert back.contention == c.contention and back.min_rx_dbm == c.min_rx_dbm
    assert back.queue_start_s == c.queue_start_s and back.radio == c.radio
    # between and beyond the measured station counts, for 1000 us accesses
    np.testing.assert_allclose(back.overhead(np.array([1, 3, 8, 10]), 1000.0),
                               [110, 75 + 150, 75 + 400, 77.5 + 500])
    path.write_text("{not json")
    with pytest.raises(CalibrationError, match="cal.json.*calibrate"):
        load_calibration(path)
    with pytest.raises(CalibrationError, match="contention"):
        cal(contention={"0": {"base_us": 5, "per_ppdu": 0}})
    with pytest.raises(CalibrationError, match="contention"):
        cal(contention={"2": 5})
    with pytest.raises(CalibrationError, match="min_rx_dbm"):
        cal(min_rx_dbm="low")
    with pytest.raises(CalibrationError, match="no airtime calibration"):
        load_calibration(tmp_path / "missing.json")


def test_calibration_refuses_another_radio_and_warns_on_another_build():
    c = cal()
    with pytest.raises(CalibrationError, match="radio.channel_width_mhz.*calibrate"):
        check_calibration(c, MacConfig(channel_width_mhz=80))
    with pytest.raises(CalibrationError, match="ns3_version"):
        check_calibration(c, MacConfig(), {"ns3_version": "3.40", "simulator_id": "abc"})
    warnings = check_calibration(c, MacConfig(), {"ns3_version": "3.37", "simulator_id": "xyz"})
    assert len(warnings) == 1 and "abc" in warnings[0] and "xyz" in warnings[0]
    assert check_calibration(c, MacConfig(), {"ns3_version": "3.37", "simulator_id": "abc"}) == []


def canyon_scene() -> dict:
    """Two UEs either side of a tall wall, close to it: low positions see only one."""
    return scene([building("W", [(48, 10), (52, 10), (52, 90), (48, 90)], 40.0)],
                 {"UE1": (44, 50, 1.5), "UE2": (56, 50, 1.5), "UE3": (30, 30, 1.5)})


def test_airtime_placement_fields_and_served_count():
    demands = {"UE1": 50.0, "UE2": 50.0, "UE3": 50.0}
    p = place(canyon_scene(), demands, method="exhaustive", model="airtime",
              objective="served-throughput", calibration=cal()).to_dict()
    assert p["model"]["name"] == "airtime"
    assert p["served_count"] == sum(u["served"] for u in p["ues"])
    assert set(p["airtime"]) >= {"load", "saturated_ues", "calibration"}
    for u in p["ues"]:
        assert {"rate_mbps", "predicted_delay_ms", "served", "link_mcs"} <= set(u)
    assert p["aggregate_mbps"] == pytest.approx(sum(u["rate_mbps"] for u in p["ues"]), abs=1e-3)


def test_served_throughput_never_chooses_a_position_serving_fewer():
    """Exhaustive and PSO under served-throughput serve as many UEs as the best
    candidate anywhere in the search space."""
    demands = {"UE1": 200.0, "UE2": 200.0, "UE3": 200.0}
    prob = build_problem(canyon_scene(), demands, model=AirtimeModel.for_scene(
        _scene_obj(canyon_scene()), calibration=cal()), objective="served-throughput")
    best_served = 0
    for s in range(0, len(prob.valid_idx), 20000):
        ev = prob.evaluate_indices(prob.valid_idx[s:s + 20000])
        best_served = max(best_served, int(ev.served_count.max()))
    for method in ("exhaustive", "pso"):
        res = METHODS[method](prob, seed=0)
        ev = prob.evaluate_indices(np.array([res.best]))
        assert ev.served_count[0] == best_served, method


def test_proportional_fair_penalises_a_lost_ue_without_bound():
    demands = {"UE1": 50.0, "UE2": 50.0, "UE3": 50.0}
    sc = canyon_scene()
    low = evaluate_at(sc, demands, [40, 50, 41], model="airtime", calibration=cal(),
                      objective="proportional-fair")
    assert low.extra["served_count"] == 2       # the wall hides UE2
    prob = build_problem(sc, demands, model="airtime", calibration=cal(),
                         objective="proportional-fair")
    ev = prob.evaluate(np.array([[40.0, 50.0, 41.0], [50.0, 50.0, 80.0]]))
    k = ev.keys()
    lost = ev.served_count < 3
    assert lost.tolist() == [True, False]
    assert np.isinf(k[0, 0]) and np.isfinite(k[1, 0])
    assert ev.keys()[1:, 0] < np.inf


def test_paper_objective_keys_unchanged_by_the_airtime_work():
    """The paper's reproduction keeps its fitness: R, then LoS count, then mean distance."""
    demands = {"UE1": 58.5, "UE2": 58.5, "UE3": 58.5}
    prob = build_problem(canyon_scene(), demands)
    ev = prob.evaluate(np.array([[50.0, 50.0, 80.0]]))
    k = ev.keys()[0]
    assert k[0] == -np.round(ev.R[0] / 1e-6) and k[1] == -ev.n_los[0]
    assert k.shape == (6,)


def _scene_obj(doc):
    from scenes import load_scene
    return load_scene(doc)


def test_the_issue_command_prints_the_airtime_fields():
    """./vtopa optimize scenes/porto.json --case A --model airtime --objective
    served-throughput --json, and --at and --demands, as a user runs them."""
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parent.parent
    base = [sys.executable, "-m", "optimizer", "scenes/porto.json", "--model", "airtime", "--json"]
    for extra in (["--case", "A", "--objective", "served-throughput"],
                  ["--case", "A", "--at", "86,54,53"],
                  ["--demands", "10,10,10,10,-,5,5,5"]):
        proc = subprocess.run(base + extra, cwd=repo, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        doc = json.loads(proc.stdout)
        assert {"aggregate_mbps", "served_count", "jain_index", "airtime"} <= set(doc)
        assert {"load", "saturated_ues", "calibration"} <= set(doc["airtime"])
        for u in doc["ues"]:
            assert {"rate_mbps", "predicted_delay_ms", "served"} <= set(u)
    assert [u["id"] for u in doc["ues"]] == ["UE1", "UE2", "UE3", "UE4", "UE6", "UE7", "UE8"]
    bad = subprocess.run(base + ["--demands", "10,10"], cwd=repo, capture_output=True, text=True)
    assert bad.returncode == 2 and "--demands" in bad.stderr and "8 UEs" in bad.stderr


def test_hidden_ue_pairs_are_reported_for_ues_that_do_not_hear_each_other():
    """Two UEs 350 m apart (ITU LoS beyond its breakpoint: below ns-3's preamble floor)
    do not hear each other, while both reach a UAV between them; two UEs 20 m apart
    do.  The placement lists the hidden pairs (the model assumes none)."""
    from optimizer import evaluate_at
    from optimizer.airtime import hidden_ue_pairs
    from optimizer.geometry import scene_triangles
    from scenes import load_scene
    doc = {"format": "vtopa-scene/1", "name": "hidden",
           "venue": {"x": [0, 600], "y": [0, 600], "z": [0, 200]}, "buildings": [],
           "ues": [{"id": "A", "position": [100, 300, 1.5]},
                   {"id": "B", "position": [450, 300, 1.5]},
                   {"id": "C", "position": [120, 300, 1.5]}]}
    sc = load_scene(doc)
    model = AirtimeModel.for_scene(sc)
    pos = np.array([u.position for u in sc.ues])
    pairs = hidden_ue_pairs(model, pos, scene_triangles(sc), np.ones(3, bool))
    assert pairs == [(0, 1), (1, 2)]
    assert hidden_ue_pairs(model, pos, scene_triangles(sc), np.array([True, False, True])) == []
    placed = evaluate_at(sc, {"A": 5.0, "B": 5.0, "C": 5.0}, [275, 300, 90], model=model)
    assert all(u["served"] for u in placed.ues)
    assert placed.extra["airtime"]["hidden_pairs"] == [["A", "B"], ["B", "C"]]
    assert "hidden from each other" in placed.to_table()


def test_capture_gives_a_stronger_saturated_station_more_and_leaves_equal_ones_alone():
    """Saturated stations at one MCS: without capture (or with equal SNRs) equal
    shares; with capture, the one 6 dB above the others (its SINR over each clears
    the 4 dB preamble rule) wins more accesses, the others fewer; unsaturated
    stations still get their demand."""
    m = AirtimeModel(calibration=cal(min_rx_dbm=-84.935 + 4.0))
    strong = AirtimeModel(calibration=cal(min_rx_dbm=-84.935 + 4.0, capture={"scale_db": 3.0}))
    snr = np.array([[33.0, 27.0, 27.0, 27.0], [27.0, 27.0, 27.0, 27.0]])
    d = np.full(4, 780.0)
    base = m.predict(snr, d).throughput_mbps
    cap = strong.predict(snr, d).throughput_mbps
    np.testing.assert_allclose(base[0], base[0, 0])                  # equal shares
    np.testing.assert_allclose(cap[1], base[1])                      # nobody captures
    assert cap[0, 0] > 1.2 * base[0, 0] and np.all(cap[0, 1:] < base[0, 1:])
    assert cap[0].sum() == pytest.approx(base[0].sum(), rel=1e-9)    # same MCS: same total
    light = strong.predict(snr, np.array([780.0, 5.0, 5.0, 5.0])).throughput_mbps
    np.testing.assert_allclose(light[:, 1:], 5.0)

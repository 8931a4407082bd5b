"""The simulated radio: PHY settings read back from ns-3, path loss equal to
ns-3's own ITU-R P.1411 models, throughput behaviour, determinism."""

from __future__ import annotations

import pytest

from simkit import building, scene, simulate, spec

pytestmark = pytest.mark.ns3

TOWER = building("T", [(40, 40), (60, 40), (60, 60), (40, 60)], 20.0)
OTHER = building("O", [(70, 10), (90, 10), (80, 30)], 12.0)


@pytest.fixture(scope="module")
def mixed_result(tmp_path_factory):
    """One run with a LoS and an NLoS UE."""
    sc = scene([TOWER, OTHER], {"near": (30, 50, 1.5), "hidden": (70, 50, 1.5)})
    doc = spec(sc, (20, 50, 30), {"near": 10.0, "hidden": 10.0}, duration=1.5, warmup=1.0)
    return simulate(tmp_path_factory.mktemp("mixed"), doc)


def mobility(ns, pos):
    m = ns.CreateObject("ConstantPositionMobilityModel")
    m.SetPosition(ns.Vector(*map(float, pos)))
    return m


def test_phy_really_operates_on_channel_50_at_160_mhz(mixed_result):
    phy = mixed_result["phy"]
    assert phy["channel_number"] == 50
    assert phy["channel_width_mhz"] == 160
    assert phy["frequency_mhz"] == 5250
    assert phy["guard_interval_ns"] == 800
    assert phy["tx_power_dbm"] == 20
    assert phy["noise_dbm"] == pytest.approx(-84.935, abs=0.001)


def test_path_loss_is_what_ns3s_itu_models_give(ns, mixed_result):
    by_id = {u["id"]: u for u in mixed_result["ues"]}
    assert by_id["near"]["los"] and not by_id["hidden"]["los"]
    uav = mobility(ns, mixed_result["uav"])  # the receiver: the traffic is uplink
    prop = mixed_result["propagation"]

    los = ns.CreateObject("ItuR1411LosPropagationLossModel")
    los.SetAttribute("Frequency", ns.DoubleValue(5.25e9))
    near = mobility(ns, by_id["near"]["position"])
    assert by_id["near"]["path_loss_db"] == pytest.approx(los.GetLoss(near, uav), abs=1e-3)

    nlos = ns.CreateObject("ItuR1411NlosOverRooftopPropagationLossModel")
    nlos.SetAttribute("Frequency", ns.DoubleValue(5.25e9))
    nlos.SetAttribute("RooftopLevel", ns.DoubleValue(prop["rooftop_level_m"]))
    nlos.SetAttribute("StreetsWidth", ns.DoubleValue(prop["street_width_m"]))
    nlos.SetAttribute("BuildingSeparation", ns.DoubleValue(prop["building_separation_m"]))
    nlos.SetAttribute("BuildingsExtend", ns.DoubleValue(prop["buildings_extend_m"]))
    nlos.SetAttribute("StreetsOrientation", ns.DoubleValue(prop["street_orientation_deg"]))
    hidden = mobility(ns, by_id["hidden"]["position"])
    assert by_id["hidden"]["path_loss_db"] == pytest.approx(nlos.GetLoss(hidden, uav), abs=1e-3)
    for ue in mixed_result["ues"]:
        assert ue["rx_power_dbm"] == pytest.approx(20 - ue["path_loss_db"], abs=1e-3)
        assert ue["snr_db"] == pytest.approx(ue["rx_power_dbm"] - mixed_result["phy"]["noise_dbm"], abs=1e-3)


def test_itu_parameters_follow_the_scene_rule_and_spec_overrides(tmp_path, mixed_result):
    prop = mixed_result["propagation"]
    assert prop["rooftop_level_m"] == pytest.approx((20 + 12) / 2)
    assert prop["buildings_extend_m"] == pytest.approx(50.0)  # x from 40 to 90
    sc = scene([TOWER, OTHER], {"near": (30, 50, 1.5)})
    doc = spec(sc, (20, 50, 30), {"near": 1.0}, duration=1.1, warmup=1.0,
               radio={"rooftop_level_m": 7.5, "street_width_m": 12.0})
    prop = simulate(tmp_path, doc)["propagation"]
    assert prop["rooftop_level_m"] == 7.5 and prop["street_width_m"] == 12.0


def test_a_close_los_ue_receives_its_whole_demand(tmp_path):
    sc = scene([TOWER], {"UE1": (30, 50, 1.5)})
    # 0.5 s measured: about 2600 packets, so 2 % is some 50 of them
    result = simulate(tmp_path, spec(sc, (30, 45, 25), {"UE1": 58.5}, duration=1.5, warmup=1.0))
    ue = result["ues"][0]
    assert ue["los"]
    assert ue["throughput_mbps"] == pytest.approx(58.5, rel=0.02)
    assert result["aggregate"]["throughput_mbps"] == pytest.approx(ue["throughput_mbps"])
    assert ue["rx_packets"] == pytest.approx(ue["tx_packets"], abs=3) and ue["lost_packets"] == 0
    assert 0 < ue["p50_delay_ms"] <= ue["p95_delay_ms"] < 5.0 and ue["mean_delay_ms"] > 0


def test_throughput_falls_as_the_uav_moves_away(tmp_path):
    sc = scene([], {"UE1": (10, 10, 1.5)}, size=1000.0)
    demand = {"UE1": 400.0}  # more than the far links can carry
    throughputs = []
    for x in (20, 200, 450):
        result = simulate(tmp_path, spec(sc, (x, 10, 30), demand, duration=0.6, warmup=0.4), name=f"x{x}")
        throughputs.append(result["ues"][0]["throughput_mbps"])
    assert throughputs[0] > throughputs[1] > throughputs[2], throughputs


def test_same_spec_and_run_give_identical_numbers(tmp_path):
    sc = scene([TOWER], {"A": (30, 50, 1.5), "B": (35, 30, 1.5), "C": (65, 70, 1.5)})
    doc = spec(sc, (30, 40, 30), {"A": 58.5, "B": 117.0, "C": 58.5}, duration=0.6, warmup=0.4, run=3)
    first = simulate(tmp_path, doc, name="first")
    second = simulate(tmp_path, doc, name="second")
    strip = ("wall_seconds", "simulation_seconds", "spec")
    assert {k: v for k, v in first.items() if k not in strip} == {k: v for k, v in second.items() if k not in strip}
    other = simulate(tmp_path, dict(doc, run=4), name="other")
    assert other["run"] == 4 and first["run"] == 3


def test_nlos_loss_is_taken_in_the_uplink_direction(ns, tmp_path):
    """Below the rooftop level ns-3's over-rooftop model depends on which node
    transmits; the result reports the uplink (UE -> UAV) loss the PHY used."""
    sc = scene([TOWER, OTHER], {"hidden": (70, 50, 1.5)})
    result = simulate(tmp_path, spec(sc, (20, 50, 10), {"hidden": 1.0}, duration=1.1, warmup=1.0))
    ue = result["ues"][0]
    prop = result["propagation"]
    assert not ue["los"] and result["uav"][2] < prop["rooftop_level_m"]
    nlos = ns.CreateObject("ItuR1411NlosOverRooftopPropagationLossModel")
    nlos.SetAttribute("Frequency", ns.DoubleValue(5.25e9))
    for attr, key in (("RooftopLevel", "rooftop_level_m"), ("StreetsWidth", "street_width_m"),
                      ("BuildingSeparation", "building_separation_m"), ("BuildingsExtend", "buildings_extend_m"),
                      ("StreetsOrientation", "street_orientation_deg")):
        nlos.SetAttribute(attr, ns.DoubleValue(prop[key]))
    uav, hidden = mobility(ns, result["uav"]), mobility(ns, ue["position"])
    uplink, downlink = nlos.GetLoss(hidden, uav), nlos.GetLoss(uav, hidden)
    assert abs(uplink - downlink) > 1.0, "the case must tell the directions apart"
    assert ue["path_loss_db"] == pytest.approx(uplink, abs=1e-3)


@pytest.mark.parametrize("which", ["porto", "random"])
def test_simulator_and_optimiser_derive_the_same_itu_parameters(tmp_path, which):
    import json

    import numpy as np

    from optimizer.itu import derive_itu_params
    from scenes import load_scene
    from simkit import REPO
    from test_sim_geometry import random_star_polygon

    if which == "porto":
        sc = json.loads((REPO / "scenes" / "porto.json").read_text())
    else:
        rng = np.random.default_rng(11)
        sc = scene([building(f"S{i}", random_star_polygon(rng, c, 9, 8), h)
                    for i, (c, h) in enumerate((((20, 20), 12.0), ((60, 30), 25.0), ((35, 70), 18.0), ((80, 80), 9.0)))],
                   {"UE1": (50, 50, 1.5)})
    first = sc["ues"][0]["id"]
    prop = simulate(tmp_path, spec(sc, (50, 50, 40), {first: 1.0}, duration=1.05, warmup=1.0))["propagation"]
    expected = derive_itu_params(load_scene(sc))
    for key in ("rooftop_level_m", "street_width_m", "building_separation_m", "buildings_extend_m",
                "street_orientation_deg", "environment", "city_size"):
        assert prop[key] == pytest.approx(expected[key], abs=1e-5), key

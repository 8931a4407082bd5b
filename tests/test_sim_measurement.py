"""What a run measures: payload received by the UAV in the window, the delay
of the packets received in it, offered vs carried load and the drops, with
the same meaning below and above saturation; the queue sizes of the spec."""

from __future__ import annotations

import pytest

from simkit import building, scene, simulate, spec

pytestmark = pytest.mark.ns3

TOWER = building("T", [(40, 40), (60, 40), (60, 60), (40, 60)], 20.0)
OPEN = scene([], {"A": (30, 30, 1.5), "B": (35, 25, 1.5), "C": (25, 35, 1.5)})
UAV = (30, 30, 20)
PACKET_BITS = 1400 * 8
NS3_QUEUES = {"tc_root_queue_disc": "ns3::MqQueueDisc", "tc_queue_disc": "ns3::FqCoDelQueueDisc",
              "tc_queue_discs": 4, "tc_queue_max_packets": 10240, "mac_queue": "ns3::WifiMacQueue",
              "mac_queue_max_packets": 500, "mac_queue_max_delay_ms": 500}
SATURATING = {"A": 300.0, "B": 300.0, "C": 300.0}  # far more than one 160 MHz channel carries
SMALL_QUEUES = {"tc_queue_max_packets": 50, "mac_queue_max_packets": 20, "mac_queue_max_delay_ms": 20}


def lost_is_the_sum_of_the_drops(m: dict) -> None:
    assert m["lost_packets"] == m["queue_drops"] + m["mac_drops"] + m["arp_drops"]


@pytest.fixture(scope="module")
def light(tmp_path_factory):
    doc = spec(OPEN, UAV, {"A": 10.0, "B": 20.0}, duration=2.0, warmup=1.0)
    return simulate(tmp_path_factory.mktemp("light"), doc)


@pytest.fixture(scope="module")
def saturated(tmp_path_factory):
    doc = spec(OPEN, UAV, SATURATING, duration=1.6, warmup=1.0)
    return simulate(tmp_path_factory.mktemp("saturated"), doc)


@pytest.fixture(scope="module")
def saturated_small_queues(tmp_path_factory):
    doc = spec(OPEN, UAV, SATURATING, duration=1.6, warmup=1.0, radio=SMALL_QUEUES)
    return simulate(tmp_path_factory.mktemp("small"), doc)


def test_the_measurement_is_described_in_the_result(light):
    m = light["measurement"]
    assert m["window_s"] == [1.0, 2.0]
    assert "received" in m["throughput"] and "received" in m["delay"]


def test_unsaturated_ues_carry_their_demand_with_a_small_delay(light):
    for ue in light["ues"]:
        demand = ue["offered_mbps"]
        sent = demand * 1e6 / PACKET_BITS  # datagrams in the 1 s window
        assert ue["tx_packets"] == pytest.approx(sent, abs=2)
        assert ue["rx_packets"] == pytest.approx(ue["tx_packets"], abs=3)
        assert ue["throughput_mbps"] == pytest.approx(demand, rel=0.01)
        assert ue["throughput_mbps"] == pytest.approx(ue["rx_packets"] * PACKET_BITS / 1e6)
        assert 0 < ue["p50_delay_ms"] <= ue["p95_delay_ms"] < 5.0
        assert 0 < ue["mean_delay_ms"] < 5.0
        assert ue["queue_drops"] == ue["mac_drops"] == ue["arp_drops"] == ue["lost_packets"] == 0
    agg = light["aggregate"]
    assert agg["offered_mbps"] == 30.0
    assert agg["throughput_mbps"] == pytest.approx(sum(u["throughput_mbps"] for u in light["ues"]), abs=1e-5)
    assert agg["rx_packets"] == sum(u["rx_packets"] for u in light["ues"])
    assert agg["p50_delay_ms"] <= agg["p95_delay_ms"]
    lost_is_the_sum_of_the_drops(agg)


def test_saturated_ues_all_carry_some_traffic_and_the_queues_drop(saturated):
    agg = saturated["aggregate"]
    assert 0 < agg["throughput_mbps"] < 0.8 * agg["offered_mbps"]
    for ue in saturated["ues"]:
        assert 0 < ue["throughput_mbps"] < ue["offered_mbps"], ue["id"]
        assert ue["rx_packets"] > 0 and ue["mean_delay_ms"] is not None
        assert 0 < ue["p50_delay_ms"] <= ue["p95_delay_ms"]
        lost_is_the_sum_of_the_drops(ue)
    assert agg["queue_drops"] > 0 and agg["lost_packets"] >= agg["queue_drops"]
    assert agg["p50_delay_ms"] <= agg["p95_delay_ms"]
    # Drops and backlog explain what was sent and not received.
    assert agg["tx_packets"] > agg["rx_packets"]


def test_default_queues_are_ns3s_and_are_read_back(light, saturated):
    assert light["queues"] == NS3_QUEUES
    assert saturated["queues"] == NS3_QUEUES


def test_queue_sizes_of_the_spec_are_applied(saturated, saturated_small_queues):
    small = saturated_small_queues
    assert small["queues"] == dict(NS3_QUEUES, **SMALL_QUEUES)
    # At saturation the delay is what the queues hold: small queues, short delays...
    assert small["aggregate"]["p95_delay_ms"] < 0.5 * saturated["aggregate"]["p50_delay_ms"]
    # ... and more of the offered load is discarded as it arrives.
    assert small["aggregate"]["queue_drops"] > saturated["aggregate"]["queue_drops"]
    for ue in small["ues"]:
        assert ue["throughput_mbps"] > 0 and ue["queue_drops"] > 0


def test_a_ue_that_cannot_associate_has_no_throughput_and_no_delay(tmp_path):
    sc = scene([TOWER], {"near": (30, 50, 1.5), "hidden": (70, 50, 1.5)})
    result = simulate(tmp_path, spec(sc, (20, 50, 30), {"near": 5.0, "hidden": 5.0}, duration=1.5, warmup=1.0))
    by_id = {u["id"]: u for u in result["ues"]}
    hidden, near = by_id["hidden"], by_id["near"]
    assert not hidden["los"] and hidden["snr_db"] < 0, "the case needs a UE that cannot associate"
    assert hidden["throughput_mbps"] == 0 and hidden["rx_packets"] == 0 and hidden["mcs"] is None
    for key in ("mean_delay_ms", "p50_delay_ms", "p95_delay_ms"):
        assert hidden[key] is None, key
        assert near[key] is not None and near[key] > 0, key
        assert result["aggregate"][key] is not None, key
    # Its datagrams die in ARP: the UAV's address never resolves.
    assert hidden["tx_packets"] > 0
    assert hidden["arp_drops"] > 0.9 * hidden["tx_packets"]
    lost_is_the_sum_of_the_drops(hidden)


def test_a_run_that_receives_nothing_has_a_null_delay(tmp_path):
    sc = scene([TOWER], {"hidden": (70, 50, 1.5)})
    result = simulate(tmp_path, spec(sc, (20, 50, 30), {"hidden": 2.0}, duration=1.2, warmup=1.0))
    agg = result["aggregate"]
    assert agg["throughput_mbps"] == 0 and agg["rx_packets"] == 0
    assert agg["mean_delay_ms"] is None and agg["p50_delay_ms"] is None and agg["p95_delay_ms"] is None

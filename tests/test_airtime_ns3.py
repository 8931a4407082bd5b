"""The airtime model against real (short) ns-3 runs on a tiny scene it was not
calibrated on: unsaturated and saturated, with a UE that a building hides."""

from __future__ import annotations

import pytest

from optimizer import evaluate_at
from optimizer.airtime import AirtimeModel, Queues
from scenes import load_scene

from simkit import building, scene, simulate, spec

pytestmark = pytest.mark.ns3

DURATION, WARMUP = 4.0, 1.0
UAV = (50.0, 50.0, 30.0)


def tiny() -> dict:
    """Three UEs in sight of the UAV, at different MCS, and one behind a 25 m block."""
    return scene([building("B", [(70, 40), (85, 40), (85, 60), (70, 60)], 25.0)],
                 {"U1": (40.0, 50.0, 1.5), "U2": (50.0, 15.0, 1.5), "U3": (20.0, 80.0, 1.5),
                  "H": (90.0, 50.0, 1.5)})


def predict(doc: dict, demands: dict[str, float]):
    sc = load_scene(doc)
    model = AirtimeModel.for_scene(sc, queues=Queues(warmup_s=WARMUP, duration_s=DURATION))
    return evaluate_at(sc, demands, UAV, model=model).to_dict()


@pytest.mark.parametrize("demand, saturated", [(20.0, False), (400.0, True)])
def test_predicted_throughput_and_service_match_ns3(tmp_path, demand, saturated):
    doc = tiny()
    demands = {u: demand for u in ("U1", "U2", "U3", "H")}
    pred = predict(doc, demands)
    res = simulate(tmp_path, spec(doc, UAV, demands, duration=DURATION, warmup=WARMUP))
    meas = {u["id"]: u for u in res["ues"]}
    assert bool(pred["airtime"]["saturated_ues"]) == saturated
    for u in pred["ues"]:
        m = meas[u["id"]]
        assert u["served"] == (m["throughput_mbps"] >= 0.1 * demand), u["id"]
        if u["served"]:
            assert u["link_mcs"] == m["mcs"], u["id"]
            # ns-3's DCF gives faster stations a little more than an equal share at
            # saturation (up to about 10 % over a 3 s window here), which the model does not: 12 % per UE
            assert u["rate_mbps"] == pytest.approx(m["throughput_mbps"], rel=0.12), u["id"]
    assert not meas["H"]["throughput_mbps"] and not pred["ues"][3]["served"]
    total = sum(u["throughput_mbps"] for u in res["ues"])
    assert pred["aggregate_mbps"] == pytest.approx(total, rel=0.05)

"""The co-simulation with ns-3 in the loop (in this process, through cppyy): what the
time series says is what ns-3 simulated, slot by slot.  Short runs on the shipped
Porto-like block; every expected value comes from the geometry or from an
independent ./vtopa simulate run, never from an earlier co-simulation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harness.cosim import load_spec, run_policy
from harness.simulate import run_simulation
from optimizer.geometry import inside_buildings, scene_triangles
from optimizer.los import line_of_sight

REPO = Path(__file__).resolve().parent.parent
PORTO = REPO / "scenes" / "porto.json"


def cosim(tmp_path: Path, name: str, trace: str | None = None, schedule: str | None = None, **doc):
    base = {"format": "vtopa-cosim/1", "scene": str(PORTO), "backend": "ns3"}
    if trace:
        (tmp_path / f"{name}.csv").write_text(trace)
        base["mobility"] = {"type": "trace", "file": f"{name}.csv"}
    if schedule:
        (tmp_path / f"{name}-demands.csv").write_text(schedule)
        base["demand_schedule"] = f"{name}-demands.csv"
    base.update(doc)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(base))
    return load_spec(path)


def by_ue(rows, ue, key):
    return [r[key] for r in rows if r["ue"] == ue]


# UE4 walks north along B2's east wall (x = 95) at 2 m/s from y = 30; the UAV hovers
# low south of B2 at (60, 30, 10).  The segment UAV-UE crosses the wall line x = 92 at
# y = 30 + (y_UE - 30) * 32 / 35, inside B2's footprint (y >= 40, below its 18 m roof)
# once y_UE > 30 + 10 * 35 / 32 = 40.94 m, i.e. t > 5.47 s: the slot starting at 6 s.
WALK_NORTH = "t,id,x,y,z\n0,UE4,95,30,1.5\n8,UE4,95,46,1.5\n"
SHADOW_T = (10 * 35 / 32) / 2.0


def shadow_spec(tmp_path):
    return cosim(tmp_path, "shadow", WALK_NORTH, demands_mbps={"UE4": 5}, duration_s=8.0,
                 uav_start=[60.0, 30.0, 10.0], policy="python",
                 controller={"class": "harness.cosim.policies:Hold"})


def test_a_ue_walking_behind_a_building_loses_los_at_the_right_slot(tmp_path):
    cs = shadow_spec(tmp_path)
    res = run_policy(cs, "python", workdir=tmp_path, progress=None)
    rows = res["rows"]
    los = by_ue(rows, "UE4", "los")
    first_nlos = int(np.ceil(SHADOW_T))
    assert los == [k < first_nlos for k in range(8)], los
    # the optimiser's own geometry agrees with ns-3's loss model on every row
    pts = np.array([[r["ue_x"], r["ue_y"], r["ue_z"]] for r in rows])
    geo = line_of_sight(np.array([[60.0, 30.0, 10.0]]), pts, scene_triangles(cs.scene))[0]
    assert list(geo) == los
    # (ns-3's ITU-R P.1411 NLoS loss at 35 m with the UAV below the rooftop level is
    # about the LoS one here, so the SNR barely moves: LoS is the model's decision)
    thr = by_ue(rows, "UE4", "throughput_mbps")
    assert min(thr[1:first_nlos]) > 4.5                      # carried while in sight
    # ... and the same spec gives the same series (a second simulation in this process)
    again = run_policy(shadow_spec(tmp_path), "python", workdir=tmp_path, progress=None)
    assert again["rows"] == rows


# UE4 runs round B2's north-east corner and along the north street to the west side of
# B1, 10 m/s: a UAV planned at t = 0 east of B2 loses it behind the buildings.
RUN_ROUND = "t,id,x,y,z\n0,UE4,95,60,1.5\n3.7,UE4,95,97,1.5\n12.7,UE4,5,97,1.5\n17.9,UE4,5,45,1.5\n"


def test_replan_keeps_a_moving_ue_served_where_static_loses_it(tmp_path):
    def spec():
        return cosim(tmp_path, "round", RUN_ROUND, demands_mbps={"UE4": 5}, duration_s=18.0,
                     uav_start=[90.0, 50.0, 30.0], uav_max_speed_mps=25.0,
                     optimizer={"model": "airtime", "objective": "served-throughput"})
    static = run_policy(spec(), "static", workdir=tmp_path, progress=None)
    replan = run_policy(spec(), "replan", workdir=tmp_path, progress=None)
    s, r = by_ue(static["rows"], "UE4", "served"), by_ue(replan["rows"], "UE4", "served")
    assert sum(s) <= 8 and not any(s[6:16]), s               # static: lost behind B1/B2
    assert sum(r) >= 13 and sum(r[6:16]) >= 8, r             # replan follows it
    # what ns-3's mobility model says the UAV did: the planned flight, within the
    # speed limit, never inside a building
    cs = spec()
    for res in (static, replan):
        ns3 = np.array(res["uav_track_ns3"])
        plan = np.array(res["uav_track"])
        for t, *p in ns3:
            want = [np.interp(t, plan[:, 0], plan[:, k]) for k in (1, 2, 3)]
            assert np.allclose(p, want, atol=1e-6)
        fine = np.vstack([np.interp(np.arange(0, 18, 0.05), plan[:, 0], plan[:, k]) for k in (1, 2, 3)]).T
        assert not inside_buildings(fine, cs.scene).any()
        steps = np.linalg.norm(np.diff(ns3[:, 1:], axis=0), axis=1)
        assert np.all(steps <= 25.0 * np.diff(ns3[:, 0]) + 1e-6)


def test_a_constant_scenario_gives_what_vtopa_simulate_gives(tmp_path):
    """Fixed UAV, UEs and demands: the co-simulation's slot [1, 2) s against one
    ./vtopa simulate run of the same spec with a 1 s warm-up (UE4, behind B2, served
    by neither)."""
    demands = {"UE1": 30.0, "UE2": 30.0, "UE3": 30.0, "UE4": 30.0}
    uav = [52.0, 58.0, 30.0]
    cs = cosim(tmp_path, "constant", demands_mbps=demands, duration_s=2.0, uav_start=uav,
               policy="python", controller={"class": "harness.cosim.policies:Hold"})
    res = run_policy(cs, "python", workdir=tmp_path, progress=None)
    run = dict(cs.run_spec(), warmup_s=1.0)
    (tmp_path / "run.json").write_text(json.dumps(run))
    ref = run_simulation(tmp_path / "run.json", tmp_path / "run.result.json")
    window = {u["id"]: u["throughput_mbps"] for u in ref["ues"]}
    got = {u: float(np.mean(by_ue(res["rows"], u, "throughput_mbps")[1:])) for u in demands}
    agg_ref, agg = sum(window.values()), sum(got.values())
    assert window["UE4"] < 3.0 and got["UE4"] < 3.0            # not served in either
    assert agg == pytest.approx(agg_ref, rel=0.03)
    for u in demands:
        assert got[u] == pytest.approx(window[u], rel=0.10, abs=1.0), (u, got, window)
    link = {u["id"]: u for u in ref["ues"]}
    for r in res["rows"]:
        assert r["los"] == link[r["ue"]]["los"]
        assert r["snr_db"] == pytest.approx(link[r["ue"]]["snr_db"], abs=1e-3)


def test_each_ues_sending_rate_follows_its_demand_schedule(tmp_path):
    """UE1 10 -> 30 Mbit/s at 2 s, UE3 10 -> 0 at 2 s, UE2 0 -> 20 at 1 s (a client
    started mid-run): each slot carries what was demanded in it."""
    cs = cosim(tmp_path, "rates", schedule="t,id,demand_mbps\n2,UE1,30\n2,UE3,0\n1,UE2,20\n",
               demands_mbps={"UE1": 10, "UE3": 10}, duration_s=4.0, uav_start=[52.0, 58.0, 30.0],
               policy="python", controller={"class": "harness.cosim.policies:Hold"})
    res = run_policy(cs, "python", workdir=tmp_path, progress=None)
    thr = {u: by_ue(res["rows"], u, "throughput_mbps") for u in ("UE1", "UE3", "UE2")}
    assert thr["UE1"][1] == pytest.approx(10, rel=0.02) and thr["UE1"][3] == pytest.approx(30, rel=0.02)
    assert thr["UE3"][1] == pytest.approx(10, rel=0.02) and thr["UE3"][3] == 0
    assert thr["UE2"][0] == 0 and thr["UE2"][2] == pytest.approx(20, rel=0.02)
    assert by_ue(res["rows"], "UE2", "demand_mbps") == [0, 20, 20, 20]


def test_ns3_holds_the_uav_until_the_controller_delay_has_passed(tmp_path):
    """controller_delay_s = 1.5: the UAV ns-3 moves stays at its start until 1.5 s, then
    flies south at 10 m/s; UE5, in sight at (83.4, 18.7), is carried all along."""
    (tmp_path / "goto.py").write_text("class Goto:\n    def decide(self, obs):\n"
                                      "        return [60.0, 10.0, 20.0] if obs.slot == 0 else None\n")
    cs = cosim(tmp_path, "delay", demands_mbps={"UE5": 5}, duration_s=3.0, uav_start=[60.0, 30.0, 20.0],
               policy="python", controller={"class": "goto.py:Goto"}, controller_delay_s=1.5)
    res = run_policy(cs, "python", workdir=tmp_path, progress=None)
    ns3 = np.array(res["uav_track_ns3"])                    # ns-3's own position at each slot's end
    assert ns3[:, 0].tolist() == [1.0, 2.0, 3.0]
    assert np.allclose(ns3[:, 2], [30.0, 25.0, 15.0], atol=1e-6) and np.allclose(ns3[:, [1, 3]], [60.0, 20.0])
    assert by_ue(res["rows"], "UE5", "uav_y") == pytest.approx([30.0, 30.0, 25.0])
    assert min(by_ue(res["rows"], "UE5", "throughput_mbps")[1:]) > 4.5

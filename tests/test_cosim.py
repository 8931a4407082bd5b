"""The co-simulation's spec, mobility, flight and policies, on the airtime-model
backend (no ns-3: the simulation claims are in test_cosim_ns3.py)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from harness.cosim import CosimError, load_spec, run_policy
from harness.cosim.cli import _parser, main
from harness.cosim.flight import FlightPlanner
from optimizer.geometry import inside_buildings

REPO = Path(__file__).resolve().parent.parent
PORTO = REPO / "scenes" / "porto.json"


def spec(tmp_path: Path, **over) -> Path:
    doc = {"format": "vtopa-cosim/1", "scene": str(PORTO), "demands_mbps": {"UE1": 10, "UE4": 10},
           "duration_s": 4.0, "uav_start": [50.0, 50.0, 40.0], "policy": "replan",
           "optimizer": {"model": "paper", "objective": "paper"}, "backend": "model"}
    doc.update(over)
    for k in [k for k, v in doc.items() if v is None]:
        del doc[k]
    p = tmp_path / "cosim.json"
    p.write_text(json.dumps(doc))
    return p


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("over, field, fix", [
    ({"duraton_s": 3}, "duraton_s", "a typo of 'duration_s'"),
    ({"duration_s": None}, "duration_s", "missing"),
    ({"duration_s": 2.5, "slot_s": 1.0}, "duration_s", "multiple of slot_s"),
    ({"uav_start": [85.0, 60.0, 10.0]}, "uav_start", "inside building 'B2'"),
    ({"uav_start": [150.0, 60.0, 10.0]}, "uav_start", "outside the scene's venue"),
    ({"demands_mbps": {"UE9": 5}}, "demands_mbps.UE9", "unknown UE"),
    ({"demands_mbps": None}, "demands_mbps", "demand_schedule"),
    ({"policy": "python"}, "controller", "needs"),
    ({"uav_max_speed_mps": 0}, "uav_max_speed_mps", "must be > 0"),
    ({"mobility": {"type": "teleport"}}, "mobility", "random-waypoint"),
    ({"mobility": {"type": "random-waypoint", "speed_mps": [2, 1]}}, "mobility.speed_mps", "lowest <= highest"),
    ({"optimizer": {"method": "annealing"}}, "optimizer.method", "must be one of"),
    ({"radio": {"channel_width_mhz": 30}}, "radio.channel_width_mhz", "must be one of"),
    ({"controller_delay_s": -1}, "controller_delay_s", "latency (s) must be in [0, 3600]"),
    ({"controller_delay_s": 4.0}, "controller_delay_s", "not less than duration_s"),
    ({"controller_delay_s": "1 s"}, "controller_delay_s", "number"),
])
def test_a_bad_spec_names_the_file_the_field_and_the_fix(tmp_path, capsys, over, field, fix):
    path = spec(tmp_path, **over)
    assert main([str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert f"{path}: {field}" in err and fix in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("rows, where, fix", [
    ("t,id,x,y\n0,UE1,1,2\n", "line 1", "header must be t,id,x,y,z"),
    ("t,id,x,y,z\n0,UE1,47.6,71.3,1.5\n0,UE1,47.6,72,1.5\n", "line 3", "not after the previous row"),
    ("t,id,x,y,z\n0,UE9,74.9,93.6,1.5\n", "line 2", "unknown UE"),
    ("t,id,x,y,z\n0,UE1,47.6,71.3,1.5\n3,UE1,85,60,1.5\n", "line 3", "inside a building"),
    # from the street east of B1 straight through B2 to the east side: the leg crosses walls
    ("t,id,x,y,z\n0,UE1,47.6,71.3,1.5\n3,UE1,95,60,1.5\n", "line 3", "walk through a building"),
    ("t,id,x,y,z\n0,UE1,47.6,71.3,abc\n", "line 2", "not a number"),
])
def test_a_bad_trace_names_its_line(tmp_path, rows, where, fix):
    trace = write(tmp_path, "walk.csv", rows)
    with pytest.raises(CosimError) as e:
        load_spec(spec(tmp_path, mobility={"type": "trace", "file": "walk.csv"}))
    assert f"{trace}: {where}" in str(e.value) and fix in str(e.value), str(e.value)


def test_a_bad_demand_schedule_names_its_line(tmp_path):
    sched = write(tmp_path, "d.csv", "t,id,demand_mbps\n0,UE1,5\n2,UE1,-3\n")
    with pytest.raises(CosimError, match=f"{sched}: line 3: demand_mbps = -3"):
        load_spec(spec(tmp_path, demand_schedule="d.csv"))


def test_a_trace_is_interpolated_linearly_and_held_at_its_ends(tmp_path):
    write(tmp_path, "walk.csv", "t,id,x,y,z\n1,UE1,47.6,71.3,1.5\n3,UE1,47.6,61.3,1.5\n")
    cs = load_spec(spec(tmp_path, mobility={"type": "trace", "file": "walk.csv"}))
    j = cs.scene.ue_ids.index("UE1")
    for t, y in ((0.0, 71.3), (1.0, 71.3), (2.0, 66.3), (2.5, 63.8), (3.0, 61.3), (9.0, 61.3)):
        assert cs.mobility.positions(t)[j, 1] == pytest.approx(y)
    assert list(cs.mobility.breaks(0.0, 4.0)) == [1.0, 3.0]
    assert cs.mobility.moving() == ["UE1"]


def test_a_demand_schedule_steps_at_its_rows(tmp_path):
    write(tmp_path, "d.csv", "t,id,demand_mbps\n2,UE1,30\n3,UE4,0\n3,UE1,5\n")
    cs = load_spec(spec(tmp_path, demand_schedule="d.csv"))
    i, k = cs.scene.ue_ids.index("UE1"), cs.scene.ue_ids.index("UE4")
    assert [cs.demands.at(t)[i] for t in (0, 1.9, 2, 2.5, 3)] == [10, 10, 30, 30, 5]
    assert [cs.demands.at(t)[k] for t in (0, 2.9, 3)] == [10, 10, 0]
    assert cs.demands.peak()[i] == 30


def _walkers(tmp_path, seed=3, policy="replan", speed=12.0, duration=8.0, method="pso"):
    return load_spec(spec(tmp_path, duration_s=duration, policy=policy, uav_max_speed_mps=speed,
                          optimizer={"model": "paper", "objective": "paper", "method": method},
                          uav_start=[10.0, 45.0, 15.0],
                          demands_mbps={"UE1": 10, "UE3": 10, "UE5": 10, "UE8": 10},
                          mobility={"type": "random-waypoint", "ues": ["UE1", "UE5", "UE8"],
                                    "speed_mps": [3, 6], "pause_s": 0.5, "seed": seed}))


def test_random_waypoint_walks_outside_buildings_and_is_seeded(tmp_path):
    a, b, c = _walkers(tmp_path), _walkers(tmp_path), _walkers(tmp_path, seed=4)
    ts = np.linspace(0, 12, 241)
    pa = np.array([a.mobility.positions(t) for t in ts])
    assert np.array_equal(pa, np.array([b.mobility.positions(t) for t in ts]))
    assert not np.array_equal(pa, np.array([c.mobility.positions(t) for t in ts]))
    flat = pa.reshape(-1, 3)
    assert not inside_buildings(flat, a.scene).any()
    assert np.allclose(flat[:, 2], 1.5)
    assert sorted(a.mobility.moving()) == ["UE1", "UE5", "UE8"]


def test_the_uav_never_exceeds_its_speed_nor_enters_a_building(tmp_path):
    """Along the whole flight, sampled every 20 ms: speed <= max, outside buildings, in the venue."""
    cs = _walkers(tmp_path, speed=12.0, duration=10.0, method="centroid")
    res = run_policy(cs, "replan", backend="model", progress=None)
    track = np.array(res["uav_track"])
    assert res["summary"]["flight_distance_m"] > 20        # it does fly
    dt = np.diff(track[:, 0])
    step = np.linalg.norm(np.diff(track[:, 1:], axis=0), axis=1)
    assert np.all(step <= 12.0 * dt + 1e-6)
    assert res["summary"]["max_speed_mps"] <= 12.0 + 1e-9
    fine = np.vstack([np.interp(np.arange(0, 10, 0.02), track[:, 0], track[:, k]) for k in (1, 2, 3)]).T
    assert not inside_buildings(fine, cs.scene).any()
    v = cs.scene.venue
    assert np.all((fine[:, 0] >= v["x"][0]) & (fine[:, 0] <= v["x"][1]) & (fine[:, 2] > 0))


def test_a_blocked_straight_flight_goes_over_the_roofs(tmp_path):
    cs = load_spec(spec(tmp_path))
    planner = FlightPlanner(cs.scene, 10.0)
    a, b = np.array([50.0, 60.0, 10.0]), np.array([96.0, 60.0, 10.0])   # B2 (18 m) in between
    path = planner.path(a, b)
    assert len(path) == 4 and path[1][2] == path[2][2] == pytest.approx(cs.scene.max_height + 2)
    legs, rest = planner.legs(path, 0.0, 1.0)
    assert np.linalg.norm(legs[-1].at(1.0) - a) == pytest.approx(10.0)  # climbed 10 m in 1 s
    assert len(rest) == 4
    assert planner.path(a, np.array([48.0, 30.0 + 15, 10.0]))[-1].tolist() == [48, 45, 10]


def test_the_same_spec_gives_the_same_series_and_policies_differ(tmp_path):
    cs = _walkers(tmp_path, duration=5.0)
    one = run_policy(cs, "replan", backend="model", progress=None)
    two = run_policy(_walkers(tmp_path, duration=5.0), "replan", backend="model", progress=None)
    assert one["rows"] == two["rows"]
    static = run_policy(cs, "static", backend="model", progress=None)
    assert static["rows"] != one["rows"]


def test_oracle_static_is_the_best_fixed_position_in_hindsight(tmp_path):
    """By its own model, no fixed position of the static plan or of replan's targets beats it."""
    cs = _walkers(tmp_path)
    oracle = run_policy(cs, "oracle-static", backend="model", progress=None)
    static = run_policy(cs, "static", backend="model", progress=None)
    assert oracle["summary"]["controller_reset_s"] > 0
    # after the flight to their positions, each holds one: compare their scores over the run
    from harness.cosim.policies import OracleStaticPolicy, predict  # noqa: F401
    o, s = np.array(oracle["uav_track"][-1][1:]), np.array(static["uav_track"][-1][1:])
    pol = OracleStaticPolicy()
    from harness.cosim.loop import run_policy as _  # noqa: F401
    from harness.cosim.policies import CosimContext
    rows = np.flatnonzero(cs.demands.peak() > 0)
    ctx = CosimContext(cs.scene, [cs.scene.ue_ids[j] for j in rows], cs.slot_s, cs.n_slots, cs.uav_start,
                       cs.uav_max_speed_mps, cs.optimizer, {},
                       lambda t: (cs.mobility.positions(t)[rows], cs.demands.at(t)[rows]))
    pol.reset(ctx)
    states = [ctx.hindsight(k * cs.slot_s) for k in range(cs.n_slots)]
    best = pol._best(np.vstack([o, s]), states, cs.optimizer["objective"])
    assert np.allclose(best, o)


CONTROLLER = '''
import numpy as np

class Circle:
    """Flies round the venue's centre: a target every slot."""

    def __init__(self, radius=20.0, height=40.0):
        self.radius, self.height = radius, height

    def reset(self, context):
        self.centre = np.array([50.0, 50.0])
        self.seen = []

    def decide(self, obs):
        self.seen.append((obs.slot, obs.last is None))
        a = obs.slot * np.pi / 2
        return [*(self.centre + self.radius * np.array([np.cos(a), np.sin(a)])), self.height]
'''


def test_a_python_controller_plugs_in(tmp_path):
    write(tmp_path, "circle.py", CONTROLLER)
    cs = load_spec(spec(tmp_path, policy="python", uav_max_speed_mps=100.0,
                        controller={"class": "circle.py:Circle", "options": {"radius": 10.0}}))
    res = run_policy(cs, "python", backend="model", progress=None)
    uav = [(r["uav_x"], r["uav_y"], r["uav_z"]) for r in res["rows"] if r["ue"] == "UE1"]
    assert uav[1] == pytest.approx((60.0, 50.0, 40.0)) and uav[2] == pytest.approx((50.0, 60.0, 40.0))


def test_a_controller_that_is_not_one_is_refused(tmp_path):
    write(tmp_path, "bad.py", "class Nope:\n    pass\n")
    cs = load_spec(spec(tmp_path, policy="python", controller={"class": "bad.py:Nope"}))
    with pytest.raises(CosimError, match="no class 'Nope' with a decide"):
        run_policy(cs, "python", backend="model", progress=None)
    write(tmp_path, "far.py", "class Far:\n    def decide(self, obs):\n        return [500, 0, 10]\n")
    cs = load_spec(spec(tmp_path, policy="python", controller={"class": "far.py:Far"}))
    with pytest.raises(CosimError, match="outside the venue"):
        run_policy(cs, "python", backend="model", progress=None)


def test_the_command_writes_the_series_the_summary_the_figures_and_the_comparison(tmp_path, capsys):
    path = spec(tmp_path, duration_s=2.0, optimizer={"method": "centroid", "model": "paper"})
    out = tmp_path / "out"
    assert main([str(path), "-o", str(out), "--compare", "static,replan", "-q"]) == 0
    head = (out / "timeseries.csv").read_text().splitlines()
    assert head[0].startswith("policy,slot,t,uav_x,uav_y,uav_z,ue,ue_x,ue_y,ue_z,demand_mbps,los,snr_db,mcs,"
                              "throughput_mbps,delay_ms,served")
    assert len(head) == 1 + 2 * 2 * 2                 # policies x slots x UEs
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["policies"]) == {"static", "replan"}
    for key in ("served_ue_seconds", "mean_aggregate_throughput_mbps", "jain_index_mean",
                "flight_distance_m", "controller_s_per_slot"):
        assert key in summary["policies"]["replan"]
    for f in ("compare.md", "compare.csv", "figures/timeseries.png", "figures/compare.png",
              "figures/trajectory-static.png", "figures/trajectory-replan.png"):
        assert (out / f).is_file(), f
    assert not list(out.rglob("*.tmp"))


def test_every_option_has_help():
    parser = _parser()
    for action in parser._actions:
        if not isinstance(action, argparse._HelpAction):
            assert action.help, action.dest
    assert parser.prog == "./vtopa cosim"


def test_the_manifest_names_the_commit_and_a_foreign_directory_is_refused(tmp_path, capsys):
    path = spec(tmp_path, duration_s=2.0, optimizer={"method": "centroid", "model": "paper"})
    out = tmp_path / "out"
    assert main([str(path), "-o", str(out), "--compare", "static,replan", "-q"]) == 0
    m = json.loads((out / "manifest.json").read_text())
    assert m["format"] == "vtopa-cosim-manifest/1" and len(m["git"]["commit"]) == 40
    assert isinstance(m["git"]["dirty"], bool) and m["simulator"] == {"backend": "model"}
    assert m["policies"] == ["static", "replan"] and m["command"][:3] == ["./vtopa", "cosim", str(path)]
    assert len(m["spec"]["sha256"]) == 16 and len(m["spec"]["scene_sha256"]) == 16
    # one policy into the same directory: the comparison and the other trajectory go
    assert main([str(path), "-o", str(out), "--compare", "replan", "-q"]) == 0
    assert not (out / "compare.md").exists() and not (out / "figures" / "compare.png").exists()
    assert not (out / "figures" / "trajectory-static.png").exists()
    assert (out / "figures" / "trajectory-replan.png").is_file()
    assert set(json.loads((out / "summary.json").read_text())["policies"]) == {"replan"}
    # a directory of something else is refused before anything runs, unless --force
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main([str(path), "-o", str(other), "-q"]) == 2
    err = capsys.readouterr().err
    assert f"{other}: holds files but no co-simulation's results" in err and "--force" in err
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]
    assert main([str(path), "-o", str(other), "-q", "--force"]) == 0
    assert (other / "notes.txt").read_text() == "mine" and (other / "summary.json").is_file()


GOTO = '''
class Goto:
    """Names targets[k] in slot k, then None (keep flying)."""

    def __init__(self, targets):
        self.targets = targets

    def decide(self, obs):
        return self.targets[obs.slot] if obs.slot < len(self.targets) else None
'''


def _uav_at_slots(res) -> list[float]:
    return [r["uav_y"] for r in res["rows"] if r["ue"] == "UE1"]


@pytest.mark.parametrize("delay, want_y", [
    (0.0, [50, 40, 30, 20, 20]),
    (1.5, [50, 50, 45, 35, 25]),          # holds until 1.5 s, then 10 m/s south
    (2.5, [50, 50, 50, 45, 35]),          # a latency longer than a slot
])
def test_a_decision_takes_effect_after_the_controller_delay(tmp_path, delay, want_y):
    write(tmp_path, "goto.py", GOTO)
    cs = load_spec(spec(tmp_path, policy="python", duration_s=5.0, controller_delay_s=delay,
                        controller={"class": "goto.py:Goto", "options": {"targets": [[50, 20, 40]]}}))
    assert cs.controller_delay_s == delay
    res = run_policy(cs, "python", backend="model", progress=None)
    assert _uav_at_slots(res) == pytest.approx(want_y)
    track = np.array(res["uav_track"])
    still = np.interp([0.0, delay - 1e-6], track[:, 0], track[:, 2])
    assert still == pytest.approx([50, 50])                          # not a metre before the delay
    assert res["summary"]["controller_delay_s"] == delay


def test_delayed_decisions_take_effect_in_order(tmp_path):
    """Slot 0 names (50, 20), slot 1 (80, 50); with 1.5 s of latency the UAV heads
    south from 1.5 s to 2.5 s, then turns east towards the second target."""
    write(tmp_path, "goto.py", GOTO)
    cs = load_spec(spec(tmp_path, policy="python", duration_s=4.0, controller_delay_s=1.5,
                        controller={"class": "goto.py:Goto",
                                    "options": {"targets": [[50, 20, 40], [80, 50, 40]]}}))
    res = run_policy(cs, "python", backend="model", progress=None)
    track = np.array(res["uav_track"])
    at = [np.array([np.interp(t, track[:, 0], track[:, k]) for k in (1, 2, 3)]) for t in (1.5, 2.5, 4.0)]
    assert at[0] == pytest.approx([50, 50, 40]) and at[1] == pytest.approx([50, 40, 40])
    toward = np.array([80.0, 50.0, 40.0]) - at[1]
    assert at[2] == pytest.approx(at[1] + 15.0 * toward / np.linalg.norm(toward))
    assert res["summary"]["max_speed_mps"] <= 10.0 + 1e-9


def test_a_missing_or_broken_controller_is_refused_before_ns3_starts(tmp_path, capsys):
    """--compare ...,python with the ns3 backend: the parent checks the controller,
    so no policy's ns-3 process starts (exit 2 at once, nothing written)."""
    path = spec(tmp_path, policy="replan")
    out = tmp_path / "out"
    assert main([str(path), "-o", str(out), "--compare", "static,python", "--backend", "ns3", "-q"]) == 2
    assert 'controller: missing; policy "python" needs' in capsys.readouterr().err
    write(tmp_path, "bad.py", "class Nope:\n    pass\n")
    path = spec(tmp_path, policy="replan", controller={"class": "bad.py:Nope"})
    assert main([str(path), "-o", str(out), "--compare", "static,python", "--backend", "ns3", "-q"]) == 2
    assert "no class 'Nope' with a decide" in capsys.readouterr().err
    assert not out.exists()

"""Several UAVs in ns-3 (issue 11): a run spec with ``uavs`` builds one access
point per UAV, each on its own channel and SSID, over the same obstacle-aware
loss model; every UE associates as the spec says, and the result carries
per-UAV aggregates and the UAV each UE really associated with.  Bad
multi-UAV specs are refused by harness/runspec.py and by the scenario program
alike, naming the field and the fix.  Real ns-3 runs, smoke-sized."""

from __future__ import annotations

import copy
import json

import pytest

from simkit import building, cli_simulate, run_program, scene, simulate, spec

pytestmark = pytest.mark.ns3

#: A 30 m-high wall splits the venue: two UEs west of it, two east.
WALL = building("W", [(48, 0), (52, 0), (52, 100), (48, 100)], 30.0)
SPLIT_SCENE = scene([WALL], {"UE1": (20, 30, 1.5), "UE2": (25, 70, 1.5),
                             "UE3": (80, 30, 1.5), "UE4": (75, 70, 1.5)})
WEST, EAST = [25.0, 50.0, 12.0], [75.0, 50.0, 12.0]
DEMANDS = {"UE1": 5.0, "UE2": 5.0, "UE3": 5.0, "UE4": 5.0}


def two_uavs(**extra) -> dict:
    """The split scene with a UAV on each side, each assigned its side's UEs."""
    doc = spec(SPLIT_SCENE, WEST, DEMANDS, duration=0.8, warmup=0.4, **extra)
    del doc["uav"]
    doc["uavs"] = [{"position": WEST, "channel": 50, "ues": ["UE1", "UE2"]},
                   {"position": EAST, "channel": 114, "ues": ["UE3", "UE4"]}]
    return doc


def by_id(result: dict) -> dict[str, dict]:
    return {ue["id"]: ue for ue in result["ues"]}


def test_two_uavs_on_two_channels_serve_their_own_ues(tmp_path):
    result = simulate(tmp_path, two_uavs())
    uavs = result["uavs"]
    assert [(u["channel_number"], u["channel_width_mhz"], u["frequency_mhz"]) for u in uavs] == \
        [(50, 160, 5250), (114, 160, 5570)], "each AP's channel as ns-3 operates it"
    assert len({u["ssid"] for u in uavs}) == 2, "one SSID per UAV"
    assert [u["propagation_frequency_hz"] for u in uavs] == [5.25e9, 5.57e9]
    ues = by_id(result)
    for uid, k in (("UE1", 0), ("UE2", 0), ("UE3", 1), ("UE4", 1)):
        assert ues[uid]["assigned_uav"] == k and ues[uid]["uav"] == k, (uid, ues[uid])
        assert ues[uid]["los"], "the UE sees its own UAV"
        assert ues[uid]["throughput_mbps"] > 0.9 * DEMANDS[uid], ues[uid]
    assert [u["associated_ues"] for u in uavs] == [["UE1", "UE2"], ["UE3", "UE4"]]
    assert [u["served_ues"] for u in uavs] == [2, 2]
    # The per-UAV aggregates partition the whole.
    for key in ("rx_packets", "tx_packets", "lost_packets"):
        assert sum(u["aggregate"][key] for u in uavs) == result["aggregate"][key]
    assert sum(u["aggregate"]["throughput_mbps"] for u in uavs) == \
        pytest.approx(result["aggregate"]["throughput_mbps"], abs=1e-5)
    assert result["uav"] == WEST and result["phy"]["channel_number"] == 50, "the first UAV, for old readers"


def test_a_ue_assigned_across_the_wall_is_worse_off(tmp_path):
    """The assignment is obeyed even when it is a bad one: UE3 on the west UAV is NLoS."""
    doc = two_uavs()
    doc["uavs"][0]["ues"], doc["uavs"][1]["ues"] = ["UE1", "UE2", "UE3"], ["UE4"]
    ues = by_id(simulate(tmp_path, doc))
    good = by_id(simulate(tmp_path, two_uavs(), name="good"))
    assert ues["UE3"]["assigned_uav"] == 0 and not ues["UE3"]["los"]
    assert ues["UE3"]["path_loss_db"] > good["UE3"]["path_loss_db"] + 5
    assert ues["UE3"]["uav"] in (0, None), "associated with its assigned UAV, or none"


def test_strongest_association_picks_the_ues_own_side(tmp_path):
    doc = two_uavs(association="strongest")
    for u in doc["uavs"]:
        del u["ues"]
    # The east UAV first: the choice follows the signal, not the order.
    doc["uavs"].reverse()
    result = simulate(tmp_path, doc)
    ues = by_id(result)
    for uid, k in (("UE1", 1), ("UE2", 1), ("UE3", 0), ("UE4", 0)):
        assert ues[uid]["assigned_uav"] == k and ues[uid]["uav"] == k, (uid, ues[uid])
    assert result["association"]["rule"] == "strongest"


def strip_multi(result: dict) -> dict:
    """A result without what only a "uavs" spec adds, nor what varies run to run."""
    out = copy.deepcopy(result)
    for key in ("uavs", "association", "wall_seconds", "simulation_seconds", "spec"):
        out.pop(key, None)
    for ue in out["ues"]:
        ue.pop("uav", None)
        ue.pop("assigned_uav", None)
    return out


def test_one_uav_in_uavs_gives_exactly_the_uav_result(tmp_path):
    one = spec(SPLIT_SCENE, WEST, {"UE1": 20.0, "UE2": 20.0, "UE3": 5.0}, duration=0.8, warmup=0.4)
    old = simulate(tmp_path, one, name="uav")
    assert "uavs" not in old and all("uav" not in ue for ue in old["ues"]), "today's fields only"
    new_doc = dict(copy.deepcopy(one), uavs=[{"position": WEST}])
    del new_doc["uav"]
    new = simulate(tmp_path, new_doc, name="uavs")
    assert strip_multi(new) == strip_multi(old)
    assert new["uavs"][0]["assigned_ues"] == ["UE1", "UE2", "UE3"]
    assert old["aggregate"]["rx_packets"] > 0


def test_co_channel_uavs_share_the_air(tmp_path):
    """Two UAVs on one channel contend (and collide) in ns-3; on two channels they do not."""
    open_scene = scene([], {"UE1": (40, 50, 1.5), "UE2": (60, 50, 1.5)})
    radio = {"channel_width_mhz": 20}
    demands = {"UE1": 60.0, "UE2": 60.0}

    def run(channels, name):
        doc = spec(open_scene, [45, 50, 10], demands, duration=0.5, warmup=0.25, radio=radio)
        del doc["uav"]
        doc["uavs"] = [{"position": [45, 50, 10], "channel": channels[0], "ues": ["UE1"]},
                       {"position": [55, 50, 10], "channel": channels[1], "ues": ["UE2"]}]
        if channels[0] == channels[1]:
            doc["co_channel"] = True
        return simulate(tmp_path, doc, name=name)

    apart, shared = run((36, 40), "apart"), run((36, 36), "shared")
    assert [u["channel_number"] for u in shared["uavs"]] == [36, 36]
    assert [u["uav"] for u in shared["ues"]] == [0, 1], "each UE still on its own BSS"
    assert shared["aggregate"]["throughput_mbps"] < 0.8 * apart["aggregate"]["throughput_mbps"], \
        (shared["aggregate"], apart["aggregate"])


BAD = {
    "both-uav-and-uavs": (lambda d: d.update(uav=WEST), ["uav / uavs", "given together", "exactly one"]),
    "neither": (lambda d: d.pop("uavs"), ["uav / uavs", "missing"]),
    "empty-uavs": (lambda d: d.update(uavs=[]), ["uavs", "has 0 items"]),
    "uav-without-position": (lambda d: d["uavs"][1].pop("position"), ["uavs[1].position", "missing"]),
    "uav-unknown-field": (lambda d: d["uavs"][0].update(chanel=50), ["uavs[0].chanel", "unknown field"]),
    "uav-outside-venue": (lambda d: d["uavs"][1].update(position=[75, 50, 150]),
                          ["uavs[1].position", "outside the scene's venue"]),
    "uav-inside-building": (lambda d: d["uavs"][1].update(position=[50, 50, 10]),
                            ["uavs[1].position", "inside building 'W'"]),
    "more-uavs-than-channels": (lambda d: d["uavs"].append({"position": [75, 20, 12], "ues": []}),
                                ["uavs", "3 UAVs", "only 2 non-overlapping", "50, 114",
                                 "radio.channel_width_mhz (80", "co_channel true"]),
    "duplicate-channel": (lambda d: d["uavs"][1].update(channel=50),
                          ["uavs[1].channel", "also uavs[0]'s", "50, 114", "co_channel true"]),
    "channel-of-another-width": (lambda d: d["uavs"][1].update(channel=42),
                                 ["uavs[1].channel", "not a 5 GHz 160 MHz channel", "50, 114"]),
    "co-channel-not-a-boolean": (lambda d: d.update(co_channel="yes"), ["co_channel", "true or false"]),
    "unknown-association": (lambda d: d.update(association="nearest"), ["association", "assigned, strongest"]),
    "unknown-ue-listed": (lambda d: d["uavs"][1]["ues"].append("UE9"), ["uavs[1].ues[2]", "unknown UE 'UE9'"]),
    "ue-listed-twice": (lambda d: d["uavs"][1]["ues"].append("UE1"),
                        ["uavs[1].ues[2]", "UE 'UE1'", "also listed by uavs[0]"]),
    "sending-ue-unassigned": (lambda d: d["uavs"][1]["ues"].remove("UE4"),
                              ["uavs", "UE 'UE4' sends", "strongest"]),
    "lists-with-strongest": (lambda d: d.update(association="strongest"),
                             ["uavs[0].ues", "strongest", "drop the lists"]),
    "radio-channel-with-uavs": (lambda d: d.update(radio={"channel_number": 114}),
                                ["radio.channel_number", "uavs[k].channel"]),
}

#: Cases only the scenario program can check (ns-3's channel table).
NS3_ONLY = ("channel-of-another-width",)


@pytest.mark.parametrize("reader", ["simulate", "program"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_multi_uav_spec_names_field_and_fix(tmp_path, scenario, case, reader):
    fn, needles = BAD[case]
    doc = two_uavs()
    fn(doc)
    spec_path = tmp_path / "bad.json"
    spec_path.write_text(json.dumps(doc))
    out = tmp_path / "out.json"
    proc = cli_simulate(spec_path, out) if reader == "simulate" else run_program(scenario, spec_path, out)
    assert proc.returncode == 2, proc.stderr
    assert str(spec_path) in proc.stderr
    for needle in needles:
        assert needle in proc.stderr, (needle, proc.stderr)
    assert not out.exists()
    if reader == "simulate" and case not in NS3_ONLY:
        assert "vtopa-scenario" not in proc.stderr, "refused in Python, before ns-3 starts"


def test_more_uavs_than_channels_may_share_with_co_channel(tmp_path):
    """The limit's fix works: 3 UAVs at 160 MHz with co_channel pass both readers' checks."""
    from harness.runspec import check_spec

    doc = two_uavs(co_channel=True)
    doc["uavs"].append({"position": [75, 20, 12], "ues": []})
    check_spec(doc)
    doc["uavs"][2].pop("ues")
    doc["radio"] = {"channel_width_mhz": 80}
    for u, ch in zip(doc["uavs"], (42, 58, 106)):
        u["channel"] = ch
    doc.pop("co_channel")
    check_spec(doc)


def test_campaign_tables_carry_the_uavs_and_each_ues_uav(tmp_path):
    from harness import aggregate
    from harness.plan import PlannedRun

    result = simulate(tmp_path, two_uavs())
    planned = PlannedRun("k", {}, "split", "w", 0, "multi", 1)
    runs, ues = aggregate.run_rows([(planned, result)])
    assert runs["uavs"].tolist() == [2] and runs["served_ues"].tolist() == [4]
    assert dict(zip(ues["ue"], ues["uav"])) == {"UE1": 0, "UE2": 0, "UE3": 1, "UE4": 1}
    assert aggregate.summary_table(runs)["uavs"].tolist() == [2]

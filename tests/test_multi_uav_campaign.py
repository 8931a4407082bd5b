"""Several UAVs in campaigns and figures (issue 11): a campaign position may be a
multi-UAV placement (``uavs: K | auto``), simulated only for the workloads it
names; an offset from it moves every UAV by the same vector; its runs are
``uavs`` specs that both readers accept; the top view draws every UAV, its
channel and its UEs.  The optimiser is real; no ns-3 run here."""

from __future__ import annotations

import json
import re

import pytest

from harness.campaign import DEFAULT_CAMPAIGN, CampaignError, parse_campaign
from harness.plan import make_plan
from harness.runspec import check_spec
from harness.topview import UAV_COLOURS, top_view_svg
from simkit import building, scene

#: A wall as high as the venue: no single UAV sees both sides.
WALL = building("W", [(48, 0), (52, 0), (52, 100), (48, 100)], 40.0)
SCENE = scene([WALL], {"UE1": (20, 30, 1.5), "UE2": (25, 70, 1.5), "UE3": (80, 30, 1.5),
                       "UE4": (75, 70, 1.5)})


@pytest.fixture()
def scene_file(tmp_path):
    path = tmp_path / "split.json"
    path.write_text(json.dumps(dict(SCENE, venue={"x": [0, 100], "y": [0, 100], "z": [0, 40]})))
    return path


def campaign(scene_file, positions, **extra):
    doc = {"format": "vtopa-campaign/1", "name": "multi", "scenes": [str(scene_file)],
           "demands": [{"UE1": 20, "UE2": 20, "UE3": 20, "UE4": 20}, {"UE1": 20, "UE2": 20}],
           "positions": positions, "runs": 1, "duration_s": 1.0, "warmup_s": 0.5, **extra}
    return parse_campaign(doc, "campaign.yaml", scene_file.parent)


def test_a_multi_uav_position_runs_uavs_specs_and_its_offset_moves_every_uav(scene_file):
    c = campaign(scene_file, ["optimal",
                              {"name": "multi", "method": "pso", "uavs": "auto", "workloads": ["demands-1"]},
                              {"name": "multi-down", "from": "multi", "offset": [0, 0, -3]}])
    plan = make_plan(c, "sim")
    by = {(r.workload, r.position): r.spec for r in plan.runs}
    assert set(by) == {("demands-1", "optimal"), ("demands-1", "multi"), ("demands-1", "multi-down"),
                       ("demands-2", "optimal")}, "multi and its offset only for the workload named"
    multi, up = by[("demands-1", "multi")], by[("demands-1", "multi-down")]
    assert "uav" not in multi and len(multi["uavs"]) == 2
    assert [u["channel"] for u in multi["uavs"]] == [50, 114]
    assert sorted(uid for u in multi["uavs"] for uid in u["ues"]) == ["UE1", "UE2", "UE3", "UE4"]
    sides = [{uid for uid in u["ues"]} for u in multi["uavs"]]
    assert {"UE1", "UE2"} in sides and {"UE3", "UE4"} in sides, "each UAV serves its side of the wall"
    for a, b in zip(multi["uavs"], up["uavs"]):
        assert b["position"] == [a["position"][0], a["position"][1], a["position"][2] - 3]
        assert b["ues"] == a["ues"] and b["channel"] == a["channel"]
    for doc in (multi, up, by[("demands-1", "optimal")]):
        check_spec(doc)
    assert "uav" in by[("demands-1", "optimal")], "single-UAV positions keep today's spec"
    group = next(g for g in plan.groups if g.workload == "demands-1")
    # each UAV's cell predicted alone with the campaign's model, as a one-UAV position is
    from optimizer import evaluate_at
    model = group.predictions["optimal"]["model"]["name"]
    for name, spec_doc in (("multi", multi), ("multi-down", up)):
        pred = group.predictions[name]
        assert pred["model"]["name"] == model
        assert sorted(u["id"] for u in pred["ues"]) == ["UE1", "UE2", "UE3", "UE4"]
        total = 0.0
        for k, u in enumerate(spec_doc["uavs"]):
            cell = evaluate_at(SCENE | {"venue": {"x": [0, 100], "y": [0, 100], "z": [0, 40]}},
                               {ue: 20.0 for ue in u["ues"]}, u["position"], model=model)
            total += cell.aggregate_mbps
            assert {p["id"] for p in pred["ues"] if p["uav"] == k} == set(u["ues"])
        assert pred["aggregate_mbps"] == pytest.approx(total, rel=1e-6)
    assert group.predictions["multi"]["channel_plan"]["channels"] == [50, 114]


def test_an_offset_that_puts_a_uav_out_of_the_venue_is_named(scene_file):
    c = campaign(scene_file, [{"name": "multi", "method": "pso", "uavs": 2},
                              {"name": "high", "from": "multi", "offset": [0, 0, 40]}])
    with pytest.raises(CampaignError, match=r"positions: high .*uavs\[\d\]\.position.*outside the "
                                            r"scene's venue.*moves every UAV"):
        make_plan(c, "sim")


@pytest.mark.parametrize("entry, needle", [
    ({"name": "m", "method": "pso", "uavs": 0}, "positions[0].uavs"),
    ({"name": "m", "method": "pso", "uavs": "many"}, "'auto'"),
    ({"name": "m", "method": "pso", "workloads": ["heavy"]}, "unknown workload 'heavy'"),
    ({"name": "m", "method": "pso", "workloads": []}, "positions[0].workloads"),
])
def test_bad_multi_uav_positions_name_the_field(scene_file, entry, needle):
    with pytest.raises(CampaignError) as err:
        campaign(scene_file, [entry])
    assert needle in str(err.value) and "campaign.yaml" in str(err.value)


def test_a_radio_channel_number_conflicts_with_several_uavs(scene_file):
    c = campaign(scene_file, [{"name": "multi", "method": "pso", "uavs": 2}],
                 radio=[{"channel_number": 114}])
    with pytest.raises(CampaignError, match="channel_number.*its own channel"):
        make_plan(c, "sim")


def test_a_narrower_radio_width_gets_that_widths_channels(scene_file):
    c = campaign(scene_file, [{"name": "multi", "method": "pso", "uavs": 2}],
                 radio=[{"channel_width_mhz": 80}])
    spec = make_plan(c, "sim").runs[0].spec
    assert [u["channel"] for u in spec["uavs"]] == [42, 58]
    check_spec(spec)


def test_the_default_reproduction_adds_case_c_with_several_uavs():
    multi = [p for p in DEFAULT_CAMPAIGN["positions"] if isinstance(p, dict) and p.get("uavs")]
    assert multi == [{"name": "vtopa-multi", "method": "pso", "uavs": "auto", "workloads": ["C"]}]


def test_the_top_view_draws_every_uav_its_channel_and_its_ues():
    uavs = [{"position": [25, 50, 12], "channel": 50}, {"position": [75, 50, 12], "channel": 114}]
    ues = [{"id": "UE1", "position": [20, 30, 1.5], "los": True, "uav": 0},
           {"id": "UE3", "position": [80, 30, 1.5], "los": False, "uav": 1},
           {"id": "UE4", "position": [75, 70, 1.5], "los": None, "uav": None}]
    svg = top_view_svg(SCENE, uavs[0]["position"], ues, "two UAVs", uavs)
    assert "UAV 0, channel 50 at (25, 50, 12) m: UE1" in svg
    assert "UAV 1, channel 114 at (75, 50, 12) m: UE3" in svg
    links = re.findall(r'<line [^>]*stroke="(#[0-9a-f]+)"[^>]*><title>([^<]*)</title>', svg)
    assert ("%s" % UAV_COLOURS[0], "UE1: UAV 0, LoS") in links
    assert ("%s" % UAV_COLOURS[1], "UE3: UAV 1, NLoS") in links
    assert not any(t.startswith("UE4") for _, t in links), "no link for a UE without a UAV"
    nlos = next(m for m in re.findall(r"<line [^>]*>", svg) if 'x2="' in m and "dasharray" in m
                and UAV_COLOURS[1] in m)
    assert nlos, "NLoS links are dashed"
    assert svg == top_view_svg(SCENE, uavs[0]["position"], ues, "two UAVs", uavs), "deterministic"
    one = top_view_svg(SCENE, uavs[0]["position"], ues[:1], "one UAV")
    assert "channel" not in one, "one UAV: today's view"


@pytest.mark.parametrize("argv, multi, name", [
    ([], True, "paper-porto"),
    (["--cases", "C"], True, "paper-porto-cases-C"),
    (["--cases", "A", "--quick"], False, "paper-porto-quick-cases-A"),
    (["--mcs", "0,0,0,0,0,0,0,0"], False, "paper-porto-mcs-00000000"),
])
def test_the_command_line_keeps_vtopa_multi_with_case_c_only(argv, multi, name):
    """Dropping case C drops its multi-UAV position, and that is not a change of positions."""
    from run_experiments import parse_args, resolve_campaign

    c = resolve_campaign(parse_args(argv))
    assert ("vtopa-multi" in [p.name for p in c.positions]) is multi
    assert c.name == name

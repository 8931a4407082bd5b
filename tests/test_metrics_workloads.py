"""--demands and load_scales: parsing, validation with the file and field
named, and what the planner makes of them."""

from __future__ import annotations

import json

import pytest

from harness.campaign import CampaignError, default_campaign, load_campaign, parse_campaign
from harness.plan import make_plan
from run_experiments import parse_args, parse_demands, resolve_campaign

PORTO = str(default_campaign().scenes[0])
UES = [f"UE{i}" for i in range(1, 9)]


def test_demands_parse_numbers_zero_and_dash():
    assert parse_demands("20,0,5.5,-, 1e1,0,0,3") == [20.0, 0.0, 5.5, 0.0, 10.0, 0.0, 0.0, 3.0]


@pytest.mark.parametrize(("text", "needles"), [
    ("10,x,0", ["--demands 10,x,0", "value 2", "'x'", "not a number"]),
    ("10,-3", ["--demands 10,-3", "value 2", ">= 0"]),
    ("10,inf", ["value 2", "finite"]),
    ("10,,2", ["value 2", "not a number"]),
    ("0,-,0", ["--demands 0,-,0", "every demand is 0"]),
])
def test_bad_demands_are_errors_naming_the_flag(text, needles):
    with pytest.raises(CampaignError) as err:
        parse_demands(text)
    for needle in needles:
        assert needle in str(err.value)


def test_demands_flag_becomes_a_demands_workload_in_scene_order():
    c = resolve_campaign(parse_args(["--demands", "-,20,0,5.5,10,10,10,10", "--positions", "optimal"]))
    assert len(c.workloads) == 1
    w = c.workloads[0]
    assert w.kind == "demands" and w.name == "demands-0-20-0-5.5-10-10-10-10"
    assert w.value == {"UE2": 20.0, "UE4": 5.5, "UE5": 10.0, "UE6": 10.0, "UE7": 10.0, "UE8": 10.0}


def test_demands_flag_of_the_wrong_length_or_with_mcs_is_an_error():
    with pytest.raises(CampaignError) as err:
        resolve_campaign(parse_args(["--demands", "10,10"]))
    assert "--demands 10,10" in str(err.value) and "2 values for 8 UEs" in str(err.value)
    with pytest.raises(CampaignError) as err:
        resolve_campaign(parse_args(["--demands", "10,10", "--mcs", "0,0"]))
    assert "--demands" in str(err.value) and "--mcs" in str(err.value)


def test_demands_list_in_a_campaign_file(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(f"format: vtopa-campaign/1\nscenes: [{json.dumps(PORTO)}]\n"
                    "demands: [[1, 2, 0, 0, 0, 0, 0, 3], {UE1: 4.0}]\n")
    c = load_campaign(path)
    assert [(w.name, w.value) for w in c.workloads] == [
        ("demands-1-2-0-0-0-0-0-3", {"UE1": 1.0, "UE2": 2.0, "UE8": 3.0}), ("demands-2", {"UE1": 4.0})]
    path.write_text(f"format: vtopa-campaign/1\nscenes: [{json.dumps(PORTO)}]\ndemands: [[1, -2]]\n")
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    assert str(path) in str(err.value) and "demands[0][1]" in str(err.value)


def test_load_scales_expand_every_workload_with_a_suffix():
    c = parse_campaign({"format": "vtopa-campaign/1", "cases": ["A", "B"], "load_scales": [0.25, 1.0]})
    assert [(w.name, w.value, w.scale) for w in c.workloads] == [
        ("A-x0.25", "A", 0.25), ("A-x1", "A", 1.0), ("B-x0.25", "B", 0.25), ("B-x1", "B", 1.0)]
    assert c.resolved()["load_scales"] == [0.25, 1.0]
    default = parse_campaign({"format": "vtopa-campaign/1", "cases": ["A", "B"]})
    assert [w.name for w in default.workloads] == ["A", "B"] and default.load_scales == [1.0]
    assert [w.name for w in default_campaign().workloads][:3] == ["A", "B", "C"]


def test_load_scales_multiply_the_demands_the_planner_and_the_runs_get():
    c = parse_campaign({"format": "vtopa-campaign/1", "cases": ["A", "C"], "runs": 1,
                        "load_scales": [0.1, 0.5], "positions": [{"name": "fixed", "at": [50, 50, 40]}]})
    plan = make_plan(c, "sim")
    groups = {g.workload: g for g in plan.groups}
    assert set(groups) == {"A-x0.1", "A-x0.5", "C-x0.1", "C-x0.5"}
    assert groups["A-x0.1"].demands == {uid: 5.85 for uid in UES}
    assert groups["A-x0.5"].demands == {uid: 29.25 for uid in UES}
    assert groups["C-x0.5"].load_scale == 0.5
    by_name = {r.workload: r for r in plan.runs}
    assert by_name["A-x0.1"].spec["demands_mbps"]["UE1"] == 5.85 and by_name["A-x0.1"].load_scale == 0.1
    assert by_name["C-x0.5"].load_scale == 0.5


@pytest.mark.parametrize(("value", "needles"), [
    ("[0.5, 0]", ["load_scales[1]", "> 0"]),
    ("[-1]", ["load_scales[0]", "> 0"]),
    ("[.inf]", ["load_scales[0]", "finite"]),
    ("[.nan]", ["load_scales[0]", "finite"]),
    ("[half]", ["load_scales[0]", "finite number"]),
    ("[]", ["load_scales", "non-empty list"]),
    ("0.5", ["load_scales", "list"]),
    ("[0.5, 0.5]", ["load_scales", "repeated"]),
])
def test_bad_load_scales_name_the_file_the_field_and_the_fix(tmp_path, value, needles):
    path = tmp_path / "c.yaml"
    path.write_text(f"format: vtopa-campaign/1\ncases: [A]\nload_scales: {value}\n")
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    assert str(path) in str(err.value)
    for needle in needles:
        assert needle in str(err.value)


def test_a_load_scale_that_makes_a_demand_impossible_names_load_scales():
    c = parse_campaign({"format": "vtopa-campaign/1", "cases": ["A"], "runs": 1, "load_scales": [1e5],
                        "positions": [{"name": "fixed", "at": [50, 50, 40]}]})
    with pytest.raises(CampaignError) as err:
        make_plan(c, "sim")
    assert "load_scales: 100000" in str(err.value) and "smaller factor" in str(err.value)

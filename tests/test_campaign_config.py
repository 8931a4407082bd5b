"""Campaign files are validated like scenes, and expand to the runs they name."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.campaign import CampaignError, default_campaign, load_campaign, parse_campaign
from run_experiments import parse_args, resolve_campaign


def write(tmp_path, text: str, name: str = "c.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_default_campaign_is_the_papers_evaluation_extended():
    c = default_campaign()
    assert [w.name for w in c.workloads] == ["A", "B", "C", "A-x0.1", "A-x0.25", "A-x0.5", "A-x0.75"]
    assert [w.scale for w in c.workloads][3:] == [0.1, 0.25, 0.5, 0.75]
    names = [p.name for p in c.positions]
    assert names[:8] == ["optimal", "vtopa-airtime", "rltopa", "left", "right", "front", "back", "up"]
    assert c.runs == 2 and c.duration_s == 3.0
    airtime = c.positions[1]
    assert (airtime.method, airtime.model, airtime.objective) == ("pso", "airtime",
                                                                  "served-throughput")
    offsets = {p.name: (p.base, p.offset) for p in c.positions if p.kind == "offset"}
    for d, v in {"left": (0, -10, 0), "right": (0, 10, 0), "front": (10, 0, 0),
                 "back": (-10, 0, 0), "up": (0, 0, 10)}.items():
        assert offsets[d] == ("optimal", v)
        assert offsets[f"airtime-{d}"] == ("vtopa-airtime", v)
    # the shipped file says the same
    f = load_campaign(Path(__file__).resolve().parent.parent / "campaigns" / "paper-porto.yaml")
    assert f.resolved()["positions"] == c.resolved()["positions"]
    assert [w.name for w in f.workloads] == [w.name for w in c.workloads]


def test_load_scales_per_workload_and_its_errors(tmp_path):
    scene = json.dumps(str(default_campaign().scenes[0]))
    path = write(tmp_path, "format: vtopa-campaign/1\nscenes: [%s]\ncases: [A, B]\n"
                 "load_scales: {B: [0.5, 2]}\n" % scene)
    c = load_campaign(path)
    assert [w.name for w in c.workloads] == ["A", "B-x0.5", "B-x2"]
    bad = write(tmp_path, "format: vtopa-campaign/1\nscenes: [%s]\ncases: [A]\n"
                "load_scales: {Z: [0.5]}\n" % scene, "bad.yaml")
    with pytest.raises(CampaignError, match="load_scales.Z.*no such workload"):
        load_campaign(bad)
    # a command line that replaces the cases drops a sweep of cases it removed
    c = resolve_campaign(parse_args(["--cases", "B", "--quick"]))
    assert [w.name for w in c.workloads] == ["B"]
    c = resolve_campaign(parse_args(["--cases", "A", "--quick"]))
    assert [w.name for w in c.workloads] == ["A", "A-x0.1", "A-x0.25", "A-x0.5", "A-x0.75"]


def test_quick_and_flags_override_the_file(tmp_path):
    path = write(tmp_path, "format: vtopa-campaign/1\nname: mine\nscenes: [%s]\ncases: [A, B]\nruns: 7\n"
                 % (json.dumps(str(default_campaign().scenes[0]))))
    c = resolve_campaign(parse_args([str(path), "--quick", "--cases", "C", "--positions", "optimal,up"]))
    # every override is in the name, so the results go to their own directory
    assert c.name == "mine-quick-cases-C-pos-optimal+up" and c.runs == 2 and [w.name for w in c.workloads] == ["C"]
    assert [p.name for p in c.positions] == ["optimal", "up"]
    c = resolve_campaign(parse_args([str(path), "--runs", "3", "--duration", "2.5"]))
    assert c.runs == 3 and c.duration_s == 2.5


def test_sweep_lists_and_position_kinds(tmp_path):
    scene = json.dumps(str(default_campaign().scenes[0]))
    path = write(tmp_path, f"""
format: vtopa-campaign/1
scenes: [{scene}]
mcs: [[0, 0, 0, 0, 1, 1, 1, 1], {{UE1: 3}}]
demands: [{{UE2: 20.0}}]
positions:
  - optimal
  - centroid
  - {{name: fixed, at: [50, 50, 40]}}
  - {{name: higher, from: centroid, offset: [0, 0, 5]}}
  - rltopa
  - {{name: rl-short, method: rltopa, options: {{episodes: 20, start: [50, 50, 40]}}}}
radio: [{{}}, {{tx_power_dbm: 15}}]
""")
    c = load_campaign(path)
    assert [w.kind for w in c.workloads] == ["mcs", "mcs", "demands"]
    assert [p.kind for p in c.positions] == ["method", "method", "at", "offset", "method", "method"]
    assert dict(c.positions[-1].options) == {"episodes": 20, "start": (50, 50, 40)}
    assert len(c.radio) == 2


def test_method_options_give_their_own_placement():
    """Two RLTOPA positions with different options are two placements; the same
    method without options is shared."""
    from harness.plan import make_plan

    c = parse_campaign({"format": "vtopa-campaign/1", "cases": ["A"], "runs": 1,
                        "positions": ["optimal", "rltopa",
                                      {"name": "rl-short", "method": "rltopa",
                                       "options": {"episodes": 30, "steps": 40}},
                                      {"name": "vtopa", "method": "pso"}]})
    plan = make_plan(c, "sim")
    g = plan.groups[0]
    assert sorted(g.placements) == ["pso", 'rltopa', 'rltopa:[["episodes",30],["steps",40]]']
    assert g.placements['rltopa:[["episodes",30],["steps",40]]']["rltopa"]["options"]["episodes"] == 30
    assert g.positions["optimal"] == g.positions["vtopa"]
    assert len(plan.runs) == 4


@pytest.mark.parametrize(
    ("body", "needles"),
    [
        ("format: vtopa-campaign/2\ncases: [A]\n", ["format", "vtopa-campaign/1"]),
        ("format: vtopa-campaign/1\ncases: [A]\nrun: 3\n", ["run", "unknown field"]),
        ("format: vtopa-campaign/1\ncases: [A]\nruns: 0\n", ["runs", ">= 1"]),
        ("format: vtopa-campaign/1\ncases: [A]\nduration_s: 1\nwarmup_s: 2\n", ["duration_s", "warmup_s"]),
        ("format: vtopa-campaign/1\ncases: [A]\npositions: [sideways]\n", ["positions[0]", "sideways"]),
        ("format: vtopa-campaign/1\ncases: [A]\npositions: [left]\n", ["positions", "optimal"]),
        ("format: vtopa-campaign/1\ncases: [A]\nscenes: [nowhere.json]\n", ["scenes[0]", "does not exist"]),
        ("format: vtopa-campaign/1\nmcs: [[0, 12]]\n", ["mcs[0]", "MCS index"]),
        ("format: vtopa-campaign/1\n", ["cases", "no traffic"]),
        ("format: vtopa-campaign/1\ncases: [A]\noptimizer: {method: magic}\n", ["optimizer.method"]),
        ("format: vtopa-campaign/1\ncases: [A\n", ["not valid YAML"]),
        ("format: vtopa-campaign/1\ncases: [A]\npositions: [optimal, {name: r, method: rltopa, "
         "options: {episdes: 3}}]\n", ["positions[1].options.episdes", "known: episodes"]),
        ("format: vtopa-campaign/1\ncases: [A]\npositions: [optimal, {name: r, method: rltopa, "
         "options: 3}]\n", ["positions[1].options", "mapping"]),
    ],
)
def test_invalid_campaign_names_file_and_field(tmp_path, body, needles):
    path = write(tmp_path, body)
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    assert str(path) in str(err.value)
    for needle in needles:
        assert needle in str(err.value)


def test_unknown_case_is_reported_with_the_cases_file():
    from harness.plan import make_plan

    c = parse_campaign({"format": "vtopa-campaign/1", "cases": ["Z"], "runs": 1})
    with pytest.raises(CampaignError) as err:
        make_plan(c, "sim")
    assert "cases.json" in str(err.value) and "'Z'" in str(err.value)


@pytest.mark.parametrize("name", ["paper-porto.yaml", "sweep-mcs-height.yaml"])
def test_shipped_campaign_files_are_valid(name):
    from simkit import REPO

    c = load_campaign(REPO / "campaigns" / name)
    assert c.scenes and c.workloads and c.positions


def test_paper_campaign_file_equals_the_default():
    from simkit import REPO

    assert load_campaign(REPO / "campaigns" / "paper-porto.yaml").resolved() | {"source": None, "description": None} \
        == default_campaign().resolved() | {"source": None, "description": None}


def test_a_method_position_may_keep_a_los_margin():
    """los_margin_m gives a placement of its own, made with the margin (optimizer
    --los-margin), and is refused where it means nothing."""
    from harness.plan import make_plan

    c = parse_campaign({"format": "vtopa-campaign/1", "cases": ["A"], "runs": 1,
                        "positions": ["optimal",
                                      {"name": "robust", "method": "pso", "los_margin_m": 1.0}]})
    assert c.positions[1].los_margin_m == 1.0
    plan = make_plan(c, "sim")
    g = plan.groups[0]
    assert sorted(g.placements) == ["pso", "pso|los_margin_m=1"]
    assert g.placements["pso|los_margin_m=1"]["los_margin_m"] == 1.0
    assert "los_margin_m" not in g.placements["pso"]
    for bad, why in ((-1, "0 to 10"), (11, "0 to 10"), ("x", "los_margin_m")):
        with pytest.raises(CampaignError, match=why):
            parse_campaign({"format": "vtopa-campaign/1", "cases": ["A"], "positions": [
                {"name": "r", "method": "pso", "los_margin_m": bad}]})
    with pytest.raises(CampaignError, match="one UAV"):
        parse_campaign({"format": "vtopa-campaign/1", "cases": ["A"], "positions": [
            {"name": "r", "method": "pso", "uavs": 2, "los_margin_m": 1}]})


def test_a_method_position_may_take_the_widest_margin():
    """los_margin_m: auto places with optimizer.place_widest_margin: its own placement,
    which records the margin it chose and what each one tried gave."""
    from harness.plan import make_plan

    c = parse_campaign({"format": "vtopa-campaign/1", "cases": ["A"], "runs": 1,
                        "positions": ["optimal",
                                      {"name": "robust", "method": "pso", "los_margin_m": "auto"}]})
    assert c.positions[1].los_margin_m == "auto"
    g = make_plan(c, "sim").groups[0]
    assert sorted(g.placements) == ["pso", "pso|los_margin_m=auto"]
    auto = g.placements["pso|los_margin_m=auto"]
    assert [t["los_margin_m"] for t in auto["los_margin_auto"]] == [3.0, 2.0, 1.0, 0.0]
    assert auto["los_margin_m"] in (3.0, 2.0, 1.0, 0.0)
    for bad in ("wide", "", True):
        with pytest.raises(CampaignError, match="los_margin_m"):
            parse_campaign({"format": "vtopa-campaign/1", "cases": ["A"], "positions": [
                {"name": "r", "method": "pso", "los_margin_m": bad}]})
    with pytest.raises(CampaignError, match="one UAV"):
        parse_campaign({"format": "vtopa-campaign/1", "cases": ["A"], "positions": [
            {"name": "r", "method": "pso", "uavs": "auto", "los_margin_m": "auto"}]})

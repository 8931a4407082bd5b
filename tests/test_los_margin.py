"""The placement's LoS margin: a link counts as LoS only when it holds a margin
away from the UAV, so a search on uncertain geometry (a scene extracted from
images) keeps off LoS knife edges; margin 0 is the paper's search, unchanged."""
from __future__ import annotations

import numpy as np
import pytest

import optimizer
from optimizer.links import make_model
from optimizer.problem import Problem
from scenes import SCENES_DIR, load_cases, load_scene
from optimizer.margin import parse_los_margin
from vision.endtoend import placement_regret, placement_regrets
from vision.scene_io import scene_dict

VENUE = {"x": [0, 100], "y": [0, 100], "z": [0, 100]}
UES = [(20.0, 50.0), (80.0, 50.0), (50.0, 20.0), (50.0, 80.0)]


def _scene(box: tuple, h: float) -> dict:
    x0, y0, x1, y1 = box
    return scene_dict("knife", VENUE,
                      [{"id": "B1", "footprint": np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)],
                                                         float), "height": h}],
                      [{"id": f"UE{i + 1}", "position": [x, y, 1.5]} for i, (x, y) in enumerate(UES)])


def test_margin_los_is_plain_los_at_every_offset():
    porto = load_scene(SCENES_DIR / "porto.json")
    dem = load_cases(SCENES_DIR / "cases.json", porto)["C"].demands_mbps
    model = make_model("paper", porto)
    plain, kept = (Problem.build(porto, dem, model, los_margin_m=m) for m in (0.0, 1.5))
    pts = plain.grid.points(plain.valid_idx[::37])
    base, robust = plain.line_of_sight(pts), kept.line_of_sight(pts)
    assert not (robust & ~base).any()                 # a margin only takes LoS away
    assert (base & ~robust).any()                     # ... and porto has knife edges
    want = base.copy()
    for d in np.vstack([np.eye(3), -np.eye(3)]) * 1.5:
        want &= plain.line_of_sight(pts + d)
    assert np.array_equal(robust, want)


def test_margin_zero_is_the_paper_search():
    porto = load_scene(SCENES_DIR / "porto.json")
    dem = load_cases(SCENES_DIR / "cases.json", porto)["A"].demands_mbps
    a = optimizer.place(porto, dem, method="pso", seed=2)
    b = optimizer.place(porto, dem, method="pso", seed=2, los_margin_m=0.0)
    assert list(a.position) == list(b.position) and a.aggregate_mbps == b.aggregate_mbps
    with pytest.raises(ValueError, match="one UAV"):
        optimizer.place(porto, dem, uavs=2, los_margin_m=1.0)


def test_margin_keeps_the_extracted_placement_off_a_knife_edge():
    # the extraction drew the block 0.4 m too small on every side and 0.3 m too low:
    # the plain search on it picks a tie at the edge of a LoS region that the true block
    # closes; with a 1 m margin the same search keeps inside it
    truth = _scene((30, 30, 45, 45), 20.0)
    extracted = _scene((30.4, 30.4, 44.6, 44.6), 19.7)
    plain = placement_regret(truth, extracted, los_margin_m=0.0)
    kept = placement_regret(truth, extracted, los_margin_m=1.0)
    assert plain["served_extracted"] < plain["served_true"] and plain["ratio"] < 0.99
    assert kept["served_extracted"] == kept["served_true"] and kept["ratio"] == pytest.approx(1.0)
    assert kept["los_margin_m"] == 1.0


def test_several_margins_at_once_are_each_margin_alone():
    # the true optimum is placed once for all of them; each row is what
    # placement_regret gives for its margin alone
    truth = _scene((30, 30, 45, 45), 20.0)
    extracted = _scene((30.4, 30.4, 44.6, 44.6), 19.7)
    rows = placement_regrets(truth, extracted, [0.0, 1.0, "auto"])
    for row, m in zip(rows, [0.0, 1.0, "auto"]):
        assert row == placement_regret(truth, extracted, los_margin_m=m)
    assert [r["los_margin_m"] for r in rows] == [0.0, 1.0, "auto"]


@pytest.mark.parametrize("text, want", [("auto", "auto"), (" AUTO ", "auto"), ("0", 0.0),
                                        ("2.5", 2.5), (10, 10.0), (0.5, 0.5)])
def test_the_one_margin_parser_takes_metres_or_auto(text, want):
    assert parse_los_margin(text) == want


@pytest.mark.parametrize("bad", ["wide", "-1", "10.5", "nan", "inf", True, None, [1]])
def test_the_one_margin_parser_says_what_it_expected(bad):
    with pytest.raises(ValueError, match="expected metres from 0 to 10 or 'auto'"):
        parse_los_margin(bad)


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_a_margin_that_is_no_distance_is_refused(bad):
    porto = load_scene(SCENES_DIR / "porto.json")
    dem = load_cases(SCENES_DIR / "cases.json", porto)["A"].demands_mbps
    with pytest.raises(ValueError, match="los_margin_m"):
        Problem.build(porto, dem, make_model("paper", porto), los_margin_m=bad)


def test_auto_margin_is_the_widest_that_costs_no_ue():
    # a tall block drawn 0.4 m small: the plain search loses two UEs on the true
    # block, a 3 m margin leaves no position that sees all four; auto takes 2 m
    truth = _scene((25, 25, 60, 60), 40.0)
    extracted = _scene((25.4, 25.4, 59.6, 59.6), 39.7)
    wide = placement_regret(truth, extracted, los_margin_m=3.0)
    auto = placement_regret(truth, extracted, los_margin_m="auto")
    assert wide["served_extracted"] < wide["served_true"] == 4
    assert auto["served_extracted"] == 4 and auto["ratio"] == pytest.approx(1.0)
    assert auto["los_margin_m"] == "auto" and auto["los_margin_chosen_m"] == 2.0
    pl = optimizer.place_widest_margin(load_scene(extracted), {f"UE{i}": 20.0 for i in range(1, 5)},
                                       method="pso", model="airtime",
                                       objective="served-throughput")
    tried = pl.extra["los_margin_auto"]
    assert [t["los_margin_m"] for t in tried] == [3.0, 2.0, 1.0, 0.0]
    assert pl.extra["los_margin_m"] == 2.0
    assert max(t["served_count"] for t in tried) == pl.extra["served_count_plain"] == 4


def test_auto_margin_on_the_command_line(capsys):
    from optimizer.cli import main
    assert main([str(SCENES_DIR / "porto.json"), "--case", "A", "--los-margin", "auto"]) == 0
    out = capsys.readouterr().out
    assert "LoS margin" in out and "the widest that serves as many UEs as any" in out
    with pytest.raises(SystemExit) as exc:
        main([str(SCENES_DIR / "porto.json"), "--case", "A", "--los-margin", "wide"])
    assert exc.value.code == 2
    assert "expected metres from 0 to 10 or 'auto'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="one UAV"):
        optimizer.place_widest_margin(load_scene(SCENES_DIR / "porto.json"), {"UE1": 10.0},
                                      uavs=2)

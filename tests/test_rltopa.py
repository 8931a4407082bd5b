"""RLTOPA, the paper's RL baseline: its MDP, learning, determinism, errors and CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import optimizer
from optimizer import mcs, rltopa
from optimizer.links import make_model
from optimizer.problem import Problem
from scenes import SCENES_DIR, load_cases, load_scene

from simkit import building, scene as make_scene

ROOT = Path(__file__).resolve().parent.parent
FAST = {"episodes": 120, "steps": 60}


@pytest.fixture(scope="module")
def courtyard():
    """One 10 m x 10 m block of 12 m with a UE at the foot of each wall: just above the
    roof (where the centroid start is) the roof hides every UE; higher up all are seen."""
    ues = {"N": (20, 31.5, 1.5), "S": (20, 8.5, 1.5), "E": (31.5, 20, 1.5), "W": (8.5, 20, 1.5)}
    raw = make_scene([building("B", [(15, 15), (25, 15), (25, 25), (15, 25)], 12)], ues,
                     size=40, name="courtyard")
    return load_scene(raw), {u: mcs.RATES_MBPS[3] for u in ues}, raw


@pytest.fixture(scope="module")
def problem(courtyard):
    sc, dem, _ = courtyard
    return Problem.build(sc, dem, make_model("paper", sc))


def test_reward_improves_over_training(problem):
    res = rltopa.train(problem, np.random.default_rng(0), **FAST)
    c = res.curve
    start = rltopa.GridWorld(problem, 0.8, 0.2).reward(res.start_idx)
    assert start < 0.5                                   # the start sees few UEs
    k = len(c.episode_mean_reward) // 10
    assert np.mean(c.episode_mean_reward[-k:]) > np.mean(c.episode_mean_reward[:k]) + 0.1
    assert c.greedy_reward[-1] >= max(c.greedy_reward[0], start) + 0.3
    assert res.final_reward == pytest.approx(c.greedy_reward[-1])
    assert res.final_reward > 0.8 + 0.1                  # every UE in LoS at the end
    assert problem.evaluate_indices(np.array([res.final_idx])).n_los[0] == 4


def test_reward_is_the_original_weighting(problem):
    env = rltopa.GridWorld(problem, 0.8, 0.2)
    idx = problem.valid_idx[::997][:20]
    ev = problem.evaluate_indices(idx)
    want = 0.8 * ev.n_los / 4 + 0.2 * ev.R / problem.demands.sum()
    assert [env.reward(int(i)) for i in idx] == pytest.approx(want.tolist())


def test_moves_are_one_metre_and_never_leave_the_valid_set(problem):
    env = rltopa.GridWorld(problem, 0.8, 0.2)
    pts = problem.grid.points
    rng = np.random.default_rng(3)
    s = rltopa.start_index(problem, None)
    rejected = 0
    for a in rng.integers(0, 7, 3000):
        t = env.move(s, int(a))
        assert problem.valid[t]
        step = pts(np.array([t]))[0] - pts(np.array([s]))[0]
        if t == s:
            rejected += int(a) != rltopa.STAY
        else:
            assert np.array_equal(step, np.array(rltopa.ACTIONS[int(a)], float))
        s = t
    assert rejected > 0                                  # the walk met the boundary


def test_boundary_moves_are_rejected(problem):
    """Onto the roof (not a valid position) or out of the search space: refused."""
    env = rltopa.GridWorld(problem, 0.8, 0.2)
    s = rltopa.start_index(problem, None)
    assert list(problem.grid.points(np.array([s]))[0]) == [20, 20, 13]   # just above the roof
    assert env.move(s, rltopa.ACTION_NAMES.index("-z")) == s
    top = int(problem.grid.nearest_index(np.array([[20.0, 20.0, 100.0]]))[0][0])
    assert problem.valid[top] and env.move(top, rltopa.ACTION_NAMES.index("+z")) == top
    assert env.move(top, rltopa.ACTION_NAMES.index("-z")) != top


def test_same_seed_same_result(courtyard):
    sc, dem, _ = courtyard
    a = optimizer.place(sc, dem, method="rltopa", seed=5, **FAST).to_dict()
    b = optimizer.place(sc, dem, method="rltopa", seed=5, **FAST).to_dict()
    for d in (a, b):
        d.pop("seconds")
    assert a == b
    assert a["rltopa"]["curve"]["episode_mean_reward"] == b["rltopa"]["curve"]["episode_mean_reward"]


def test_start_outside_every_sphere_is_a_clear_error():
    """Two UE groups 280 m apart: P_a covers the left group; (150, 50, 30) lies in no
    UE's sphere of maximum distance at MCS 7."""
    sc = load_scene(make_scene([], {f"U{i}": (x, 50.0, 1.5) for i, x in
                                    enumerate([5.0, 10.0, 15.0, 285.0, 290.0])},
                               size=300, name="two"))
    dem = {f"U{i}": mcs.RATES_MBPS[7] for i in range(5)}
    with pytest.raises(rltopa.StartError, match=r"start \(150, 50, 30\) lies outside every "
                                                r"UE's sphere.*U0, U1, U2 \(P_a\)"):
        optimizer.place(sc, dem, method="rltopa", start=[150, 50, 30], **FAST)
    with pytest.raises(rltopa.StartError, match=r"inside the spheres of U3, U4 only, not "
                                                r"inside the intersection P_a"):
        optimizer.place(sc, dem, method="rltopa", start=[287, 50, 10], **FAST)


def test_start_inside_a_building_and_bad_options(problem):
    with pytest.raises(rltopa.StartError, match="inside a building"):
        rltopa.start_index(problem, [20, 20, 12])
    with pytest.raises(ValueError, match="unknown rltopa option.*episdes"):
        rltopa.train(problem, np.random.default_rng(0), episdes=3)
    with pytest.raises(ValueError, match="gamma = 1.0 is out of range"):
        rltopa.train(problem, np.random.default_rng(0), gamma=1.0)


def test_porto_agent_serves_every_demand_with_mostly_los():
    """On porto A (all demands servable anywhere in P_a) the agent ends with R equal to
    the optimum and at least 6 of 8 LoS links (VTOPA reaches 8)."""
    sc = load_scene(SCENES_DIR / "porto.json")
    dem = load_cases(SCENES_DIR / "cases.json", sc)["A"].demands_mbps
    p = optimizer.place(sc, dem, method="rltopa", seed=0, episodes=150, steps=100)
    assert p.aggregate_mbps == pytest.approx(sum(dem.values()))
    assert p.los_count >= 6
    info = p.extra["rltopa"]
    assert info["converged_episode"] is not None
    assert 0 < p.evaluations <= info["positions_scored"]


def test_cli_writes_placement_and_training_curve(tmp_path, courtyard):
    _, _, raw = courtyard
    scene_file = tmp_path / "courtyard.json"
    scene_file.write_text(json.dumps(raw))
    out = tmp_path / "top.png"
    cmd = [sys.executable, "-m", "optimizer", str(scene_file), "--mcs", "3,3,3,3",
           "--method", "rltopa", "--episodes", "60", "--steps", "40", "--seed", "2"]
    proc = subprocess.run(cmd + ["--plot", str(out)], cwd=ROOT, capture_output=True,
                          text=True, check=True)
    assert "RLTOPA: 60 episodes x 40 steps" in proc.stdout
    assert out.stat().st_size > 10_000 and (tmp_path / "top-training.png").stat().st_size > 10_000
    js = json.loads(subprocess.run(cmd + ["--json"], cwd=ROOT, capture_output=True, text=True,
                                   check=True).stdout)
    assert js["method"] == "rltopa" and len(js["rltopa"]["curve"]["episode_mean_reward"]) == 60
    bad = subprocess.run(cmd + ["--start", "1,1,500"], cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "outside the search space" in bad.stderr
    wrong = subprocess.run(cmd[:6] + ["--episodes", "5"], cwd=ROOT, capture_output=True,
                           text=True)
    assert wrong.returncode != 0 and "need --method rltopa" in wrong.stderr

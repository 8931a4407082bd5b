"""Several UAVs (optimizer.multi, optimizer.channels): the channel plan and its limit,
K = 1 equal to today's place(), assignment and separation rules, porto case C with
--uavs auto, optimality against every assignment on a tiny scene, errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import optimizer
from optimizer import channels
from optimizer.links import Radio
from optimizer.geometry import inside_buildings, scene_triangles
from optimizer.los import line_of_sight
from optimizer.multi import (Context, MultiUavError, best_search, exhaustive_assignments,
                             partitions,
                             place_many, search)
from scenes import SCENES_DIR, load_cases, load_scene

ROOT = Path(__file__).resolve().parent.parent
PORTO = SCENES_DIR / "porto.json"


def box(bid: str, x0: float, y0: float, x1: float, y1: float, h: float) -> dict:
    fp = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    return {"id": bid, "bottom_corners": [[x, y, 0.0] for x, y in fp],
            "top_corners": [[x, y, h] for x, y in fp]}


def scene(ues: list[tuple[float, float]], buildings: list[dict], size=(60, 30, 40)) -> dict:
    return {"format": "vtopa-scene/1", "name": "tiny",
            "venue": {"x": [0, size[0]], "y": [0, size[1]], "z": [0, size[2]]},
            "buildings": buildings,
            "ues": [{"id": f"U{i + 1}", "position": [x, y, 1.5]} for i, (x, y) in enumerate(ues)]}


#: Two clusters 50 m apart with 780 Mbit/s demands and a 0 dBm transmitter: the paper
#: model's Shannon capacity meets 780 Mbit/s only within 15.3 m, so one UAV cannot serve
#: both clusters; a 10 m wall between them keeps the UAVs at 10 m or higher.
TWO_CLUSTERS = scene([(4, 8), (6, 20), (9, 14), (52, 10), (56, 22)],
                     [box("B1", 28, 4, 32, 26, 10.0)])
TWO_DEMANDS = {f"U{i}": 780.0 for i in range(1, 6)}
RADIO = Radio(tx_power_dbm=0.0)


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "optimizer", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


# ------------------------------------------------------------------ channel plan
def test_channel_plan_per_width():
    assert channels.CHANNELS[160] == (50, 114)
    assert channels.CHANNELS[80] == (42, 58, 106, 122, 138, 155)
    assert [channels.channel_count(w) for w in (20, 40, 80, 160)] == [25, 12, 6, 2]
    assert channels.frequency_mhz(50) == 5250 and channels.frequency_mhz(114) == 5570
    # non-overlapping: the channels of one width are at least the width apart
    for w, chans in channels.CHANNELS.items():
        f = np.array([channels.frequency_mhz(c) for c in chans])
        assert np.all(np.diff(f) >= w), w
    assert channels.assign_channels(2, 160) == [50, 114]
    assert channels.assign_channels(1, 80) == [42]


def test_channels_beyond_the_limit_name_the_limit_and_the_fix():
    with pytest.raises(channels.ChannelError) as e:
        channels.assign_channels(3, 160)
    msg = str(e.value)
    assert "only 2 non-overlapping" in msg and "--channel-width 80" in msg
    assert "--co-channel" in msg and "simulated" in msg
    with pytest.raises(channels.ChannelError, match="fewer UAVs"):
        channels.assign_channels(26, 20)
    assert channels.assign_channels(3, 160, co_channel=True) == [50, 114, 50]
    assert channels.describe([50, 114, 50], 160, True)["co_channel"] is True


def test_cli_refuses_more_uavs_than_channels():
    r = run_cli(str(PORTO), "--case", "C", "--uavs", "3")
    assert r.returncode == 2
    assert "only 2 non-overlapping" in r.stderr and "--channel-width 80" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("args, text", [
    (["--uavs", "0"], "at least 1"), (["--uavs", "two"], "number of UAVs"),
    (["--max-uavs", "3"], "only with --uavs"), (["--uavs", "2", "--max-uavs", "3"], "auto"),
    (["--uavs", "2", "--min-separation", "-1"], "distance"),
    (["--uavs", "2", "--at", "50,50,30"], "--at")])
def test_cli_bad_multi_uav_options(args, text):
    r = run_cli(str(PORTO), "--case", "A", *args)
    assert r.returncode == 2 and text in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_api_bad_arguments_name_the_option():
    for kw, text in (({"uavs": 0}, "--uavs"), ({"uavs": "two"}, "--uavs"),
                     ({"uavs": 2, "min_separation_m": -1.0}, "--min-separation"),
                     ({"uavs": "auto", "max_uavs": 0}, "--max-uavs"),
                     ({"uavs": 6, "co_channel": True}, "at most 5")):
        with pytest.raises(ValueError, match=text):
            place_many(TWO_CLUSTERS, TWO_DEMANDS, radio=RADIO, **kw)


# ------------------------------------------------------------------ K = 1
def test_k1_is_todays_place():
    p0 = optimizer.place(TWO_CLUSTERS, TWO_DEMANDS, radio=RADIO).to_dict()
    assert optimizer.place(TWO_CLUSTERS, TWO_DEMANDS, uavs=1, radio=RADIO).to_dict().keys() \
        == p0.keys()
    p1 = place_many(TWO_CLUSTERS, TWO_DEMANDS, uavs=1, radio=RADIO).to_dict()
    added = {"uavs", "channel_plan", "multi_uav"}
    assert set(p1) - set(p0) == added
    for k in p0:
        if k not in ("seconds", "ues"):
            assert p1[k] == p0[k], k
    assert [{k: v for k, v in u.items() if k not in ("uav", "satisfied")} for u in p1["ues"]] \
        == p0["ues"]
    assert all(u["uav"] == 0 for u in p1["ues"])
    assert p1["uavs"][0]["position"] == p0["position"] and p1["uavs"][0]["channel"] == 50


# ------------------------------------------------------------------ porto case C
@pytest.fixture(scope="module")
def porto_c_auto():
    r = run_cli(str(PORTO), "--case", "C", "--uavs", "auto", "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_porto_c_one_uav_leaves_ue4_without_los():
    sc = load_scene(PORTO)
    dem = load_cases(SCENES_DIR / "cases.json", sc)["C"].demands_mbps
    p = optimizer.place(sc, dem, method="exhaustive")
    assert [u["id"] for u in p.ues if not u["los"]] == ["UE4"]


def test_porto_c_auto_gives_every_ue_los(porto_c_auto):
    d = porto_c_auto
    sc = load_scene(PORTO)
    assert d["format"] == "vtopa-placement/1"
    k = len(d["uavs"])
    assert k >= 2 and d["multi_uav"]["uavs"] == k and d["multi_uav"]["all_satisfied"]
    assert d["position"] == d["uavs"][0]["position"]
    assert [c["channel"] for c in d["uavs"]] == list(channels.CHANNELS[160][:k])
    # every UE has exactly one UAV, named both ways
    for q, c in enumerate(d["uavs"]):
        assert c["ues"] == [u["id"] for u in d["ues"] if u["uav"] == q]
    assert sorted(sum((c["ues"] for c in d["uavs"]), [])) == sorted(sc.ue_ids)
    # LoS checked again here, each UE to its own UAV
    pos = np.array([c["position"] for c in d["uavs"]])
    ue_pos = {u.id: u.position for u in sc.ues}
    tris = scene_triangles(sc)
    for u in d["ues"]:
        los = line_of_sight(pos[u["uav"]][None, :], np.array([ue_pos[u["id"]]]), tris)
        assert los[0, 0] and u["los"] and u["rate_mbps"] >= u["demand_mbps"] - 1e-6
    # valid positions: inside the venue, outside buildings, apart
    v = sc.venue
    for p in pos:
        assert all(v[a][0] <= p[i] <= v[a][1] for i, a in enumerate("xyz"))
    assert not inside_buildings(pos, sc).any()
    assert d["multi_uav"]["separation_m"] >= 5.0
    assert d["multi_uav"]["tried"][0] == {"uavs": 1, "satisfied": 7}
    assert d["multi_uav"]["cost"]["position_evaluations"] > 0


# ------------------------------------------------------------------ rules
def test_assignment_is_stable_against_every_single_move():
    """No UE moved to another UAV improves the joint key, and each UE's UAV satisfies it
    whenever some UAV would (paper model: LoS and demand met)."""
    ctx = Context(load_scene(TWO_CLUSTERS), TWO_DEMANDS, "paper", RADIO, 20.0, "paper", None,
                  "pso", 0, 5.0, {})
    cfg = search(ctx, 2)
    lk = ctx.links(cfg.positions)
    cur = cfg.assign
    base = tuple(ctx.joint(lk, cur).keys[0])
    for j in range(ctx.n):
        for k in range(2):
            if k != cur[j]:
                a = cur.copy()
                a[j] = k
                assert tuple(ctx.joint(lk, a).keys[0]) >= base
    alone = ctx.alone(lk)
    for j in range(ctx.n):
        assert alone[cur[j], j] or not alone[:, j].any()
    assert cfg.joint.satisfied[0].all()
    # the two clusters go to different UAVs (a 780 Mbit/s sphere is 40.9 m)
    assert len(set(cur[:3])) == 1 and len(set(cur[3:])) == 1 and cur[0] != cur[3]


def test_separation_is_kept_and_binds():
    sc = scene([(10, 10), (11, 10), (10.5, 11)], [], size=(30, 30, 30))
    dem = {"U1": 58.5, "U2": 58.5, "U3": 58.5}
    free = place_many(sc, dem, uavs=2, min_separation_m=0.0).to_dict()
    kept = place_many(sc, dem, uavs=2, min_separation_m=6.0).to_dict()
    assert free["multi_uav"]["separation_m"] < 6.0       # the rule has something to do
    assert kept["multi_uav"]["separation_m"] >= 6.0 - 1e-9
    assert kept["multi_uav"]["min_separation_m"] == 6.0
    for d in (free, kept):            # K UAVs asked for: each serves at least one UE
        assert all(c["ues"] for c in d["uavs"])


def test_deterministic():
    a = place_many(TWO_CLUSTERS, TWO_DEMANDS, uavs=2, seed=3, radio=RADIO).to_dict()
    b = place_many(TWO_CLUSTERS, TWO_DEMANDS, uavs=2, seed=3, radio=RADIO).to_dict()
    for d in (a, b):
        d.pop("seconds")
        d["multi_uav"]["cost"].pop("seconds")
    assert a == b


# ------------------------------------------------------------------ optimality
def test_partitions_count_is_the_stirling_sum():
    # S(5,1) + S(5,2) = 1 + 15; S(4,1) + S(4,2) + S(4,3) = 1 + 7 + 6
    assert len(list(partitions(5, 2))) == 16
    assert len(list(partitions(4, 3))) == 14
    assert all(p[0] == 0 for p in partitions(4, 3))


def test_search_matches_every_assignment_on_a_tiny_scene():
    ctx = Context(load_scene(TWO_CLUSTERS), TWO_DEMANDS, "paper", RADIO, 20.0, "paper", None,
                  "pso", 0, 5.0, {})
    heur = search(ctx, 2)
    ref_ctx = Context(load_scene(TWO_CLUSTERS), TWO_DEMANDS, "paper", RADIO, 20.0, "paper",
                      None, "exhaustive", 0, 5.0, {})
    ref, count = exhaustive_assignments(ref_ctx, 2)
    assert count == 16
    # satisfied UEs, R and LoS links (the additive columns) are the reference's
    assert heur.key[:3] == ref.key[:3]
    assert ref.joint.satisfied[0].all()


# ------------------------------------------------------------------ auto
def test_auto_uses_one_uav_when_one_suffices():
    sc = scene([(10, 10), (20, 12), (15, 20)], [], size=(30, 30, 30))
    d = place_many(sc, {"U1": 58.5, "U2": 58.5, "U3": 58.5}, uavs="auto").to_dict()
    assert len(d["uavs"]) == 1 and d["multi_uav"]["tried"] == [{"uavs": 1, "satisfied": 3}]


def test_auto_says_why_a_ue_cannot_be_served():
    # a 20 m tower keeps every UAV 18.5 m or more from U2, whose 780 Mbit/s need 15.3 m
    sc = scene([(5, 5), (50, 25)], [box("T", 25, 10, 30, 15, 20.0)], size=(60, 30, 100))
    with pytest.raises(MultiUavError) as e:
        place_many(sc, {"U1": 58.5, "U2": 780.0}, uavs="auto", radio=RADIO)
    msg = str(e.value)
    assert "U2 (no position of the search space serves it, even alone)" in msg
    assert "--uavs 2 gives the best placement" in msg


def test_place_forwards_uavs():
    d = optimizer.place(TWO_CLUSTERS, TWO_DEMANDS, uavs="auto", radio=RADIO).to_dict()
    assert len(d["uavs"]) == 2 and d["multi_uav"]["uavs_requested"] == "auto"


# ------------------------------------------------------------------ figure
def test_top_view_draws_every_uav_and_keeps_one_uav_as_before():
    from optimizer.plotting import placement_figure

    sc = load_scene(TWO_CLUSTERS)
    many = place_many(sc, TWO_DEMANDS, uavs=2, radio=RADIO)
    fig = placement_figure(sc, many)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[0].startswith("UAV 0 on channel 50") and labels[1].startswith("UAV 1 on channel 114")
    assert "link to its UAV: solid LoS, dashed NLoS" in labels
    assert "2 UAVs" in fig.axes[0].get_title()
    # one link per UE, in its UAV's colour
    cols = {tuple(ln.get_xdata()): ln.get_color() for ln in fig.axes[0].get_lines()
            if len(ln.get_xdata()) == 2}
    assert len(cols) == len(sc.ues) and len(set(cols.values())) == 2
    one = placement_figure(sc, optimizer.place(sc, TWO_DEMANDS, radio=RADIO))
    labels1 = [t.get_text() for t in one.axes[0].get_legend().get_texts()]
    assert labels1[0].startswith("UAV (") and not any("channel" in t for t in labels1)
    assert "UAVs" not in one.axes[0].get_title()


def test_cli_narrower_width_gives_more_channels(tmp_path):
    f = tmp_path / "two.json"
    f.write_text(json.dumps(TWO_CLUSTERS))
    r = run_cli(str(f), "--demands", "780,780,780,780,780", "--uavs", "3",
                "--channel-width", "80", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert [c["channel"] for c in d["uavs"]] == [42, 58, 106]
    assert d["channel_plan"]["width_mhz"] == 80 and d["model"]["bandwidth_hz"] == 80e6
    assert d["model"]["noise_dbm"] == pytest.approx(-85.0 - 10 * np.log10(2))
    assert sorted(u["uav"] for u in d["ues"]) == sorted(
        q for q, c in enumerate(d["uavs"]) for _ in c["ues"])
    r = run_cli(str(f), "--demands", "780,780,780,780,780")
    assert r.returncode == 0 and "UAV 0" not in r.stdout and "channel" not in r.stdout


#: A tiny scene (bench_multi_uav's tiny-0) where the alternation from both starts ends in
#: a local optimum (R 1722.9 of 1868.4 Mbit/s) and polishing reaches every-assignment's.
LOCAL = scene([(11.6, 10.7), (17.9, 20.2), (22.0, 38.8), (31.1, 24.6), (38.6, 9.2)],
              [box("B1", 24.149848, 21.962342, 28.275884, 26.463174, 18.5),
               box("B2", 8.094775, 22.782112, 15.080123, 28.121786, 11.6)], size=(40, 40, 40))
LOCAL_DEMANDS = {"U1": 526.5, "U2": 702.0, "U3": 117.0, "U4": 702.0, "U5": 526.5}


def test_polish_reaches_every_assignments_optimum():
    radio = Radio(tx_power_dbm=-5.0)
    args = (load_scene(LOCAL), LOCAL_DEMANDS, "paper", radio, 20.0, "paper", None)
    ref, _ = exhaustive_assignments(Context(*args, "exhaustive", 0, 5.0, {}), 2)
    plain = best_search(Context(*args, "pso", 0, 5.0, {}), 2)
    polished = best_search(Context(*args, "pso", 0, 5.0, {}), 2, polished=True)
    assert plain.key[:3] > ref.key[:3]           # the case polishing is for
    assert polished.key[:3] == ref.key[:3]
    d = place_many(LOCAL, LOCAL_DEMANDS, uavs=2, radio=radio, polished=True).to_dict()
    assert d["multi_uav"]["polished"] and d["aggregate_mbps"] == pytest.approx(
        float(ref.joint.R[0]), abs=1e-6)

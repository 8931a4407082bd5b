"""The optimiser: MCS table, link models, spheres and P_a, snapping, PSO vs the exhaustive
optimum on porto, the placement format and the command line."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

import optimizer
from optimizer import cli, itu, mcs
from optimizer.links import PaperModel, Radio, make_model
from optimizer.methods import METHODS
from optimizer.problem import Problem
from scenes import SCENES_DIR, load_cases, load_scene
from scenes.polygon import signed_area

ROOT = Path(__file__).resolve().parent.parent
PORTO = SCENES_DIR / "porto.json"


@pytest.fixture(scope="module")
def porto():
    return load_scene(PORTO)


@pytest.fixture(scope="module")
def cases(porto):
    return load_cases(SCENES_DIR / "cases.json", porto)


@pytest.fixture(scope="module")
def problems(porto, cases):
    model = make_model("paper", porto)
    return {c: Problem.build(porto, cases[c].demands_mbps, model) for c in "ABC"}


# ------------------------------------------------------------------ MCS table
def test_mcs_rates_are_the_standards():
    # 802.11ac, 160 MHz, 1 SS, 800 ns GI: 468 data subcarriers * bits * rate / 4 us.
    bits = [1, 2, 2, 4, 4, 6, 6, 6, 8, 8]
    code = [1 / 2, 1 / 2, 3 / 4, 1 / 2, 3 / 4, 2 / 3, 3 / 4, 5 / 6, 3 / 4, 5 / 6]
    expect = [468 * b * r / 4.0 for b, r in zip(bits, code)]
    assert mcs.RATES_MBPS == pytest.approx(expect)


def test_mcs_for_demand():
    assert mcs.mcs_for_demand(58.5) == 0
    assert mcs.mcs_for_demand(58.6) == 1
    assert mcs.mcs_for_demand(1.0) == 0
    assert mcs.mcs_for_demand(780.0) == 9
    with pytest.raises(ValueError, match="exceeds the fastest MCS"):
        mcs.mcs_for_demand(781.0)


def test_mcs_thresholds_rise_and_match_their_db():
    lin = np.array(mcs.SNR_REQ_LINEAR)
    assert np.all(np.diff(lin) > 0)
    assert np.array(mcs.SNR_REQ_DB) == pytest.approx(10 * np.log10(lin))


def test_mcs_thresholds_rederived_from_ns3_tables():
    """Re-derive the thresholds from ns-3's own table header: the installed build's
    (``include/ns3``, present wherever ns-3 was set up), else a source tree."""
    from harness.ns3_install import installed_prefix
    from optimizer.mcs_derive import calculate_snr, parse_bcc32
    prefix = installed_prefix()
    heads = [Path(prefix) / "include" / "ns3" / "error-rate-tables.h"] if prefix else []
    heads = [h for h in heads if h.is_file()]
    heads += sorted(Path("/tmp/ns3src").glob("*/ns-3.37/src/wifi/model/reference/"
                                            "error-rate-tables.h"))
    if not heads:
        pytest.skip("no ns-3 build or source tree here (./setup.sh builds one)")
    tables = parse_bcc32(heads[0].read_text())
    assert [calculate_snr(t) for t in tables] == pytest.approx(list(mcs.SNR_REQ_LINEAR),
                                                               rel=1e-12)


# ---------------------------------------------------------------- link models
def test_dmax_is_eq9_in_linear_units():
    r = Radio()
    lam = 299792458.0 / r.frequency_hz
    pt = 10 ** (r.tx_power_dbm / 10) / 1e3          # W
    n0w = 10 ** (r.noise_dbm / 10) / 1e3             # W
    for m in range(10):
        snr = mcs.SNR_REQ_LINEAR[m]
        expect = math.sqrt(pt * 1 * 1 * lam ** 2 / ((4 * math.pi) ** 2 * 1 * n0w * snr))
        got = PaperModel().dmax_m(np.array([mcs.SNR_REQ_DB[m]]), np.zeros((1, 3)), 30.0)[0]
        assert got == pytest.approx(expect, rel=1e-12)
    # MCS 0 reaches far beyond the venue; MCS 7 does not.
    assert PaperModel().dmax_m(np.array([mcs.SNR_REQ_DB[0]]), None, 0)[0] > 600
    assert PaperModel().dmax_m(np.array([mcs.SNR_REQ_DB[7]]), None, 0)[0] < 80


def test_paper_snr_at_dmax_is_the_requirement():
    m = PaperModel()
    req = np.array(mcs.SNR_REQ_DB)
    d = m.dmax_m(req, None, 0.0)
    uav = np.column_stack([d, np.zeros(10), np.full(10, 1.5)])
    snr = np.array([m.snr_db(uav[i:i + 1], np.array([[0, 0, 1.5]]), np.ones((1, 1), bool))[0, 0]
                    for i in range(10)])
    assert snr == pytest.approx(req, abs=1e-9)
    nlos = m.snr_db(uav[:1], np.array([[0, 0, 1.5]]), np.zeros((1, 1), bool))[0, 0]
    assert nlos == pytest.approx(req[0] - 20.0)


def test_itu_dmax_inverts_the_los_loss():
    for z in (20.0, 35.0, 80.0):
        for loss in (70.0, 85.0, 100.0, 140.0):
            d = itu.los_dmax_m(np.array(loss), 1.5, z, 5.25e9)
            assert itu.los_loss_db(d, 1.5, z, 5.25e9) == pytest.approx(loss, abs=1e-9)


def test_itu_nlos_falls_back_to_free_space_at_rooftop(porto):
    p = itu.derive_itu_params(porto)
    a = np.array([10.0, 10.0, p["rooftop_level_m"]])   # lower node at the rooftop level
    b = np.array([60.0, 60.0, 50.0])
    d = np.linalg.norm(a - b)
    lbf = 32.4 + 20 * math.log10(d / 1000) + 20 * math.log10(5250)
    assert itu.nlos_over_rooftop_loss_db(a, b, 5.25e9, **p) == pytest.approx(lbf)


def test_itu_params_rule(porto):
    p = itu.derive_itu_params(porto)
    assert p["rooftop_level_m"] == pytest.approx(np.mean([b.height for b in porto.buildings]))
    assert 0 < p["street_width_m"] < p["building_separation_m"]
    assert p["environment"] == "Urban" and p["city_size"] == "Large"
    # two unit-spaced squares: centroids 30 m apart, a 10 m street between them
    two = load_scene({**porto.to_dict(), "ues": porto.to_dict()["ues"][:1], "buildings": [
        {"id": "W", "bottom_corners": [[0, 0, 0], [20, 0, 0], [20, 20, 0], [0, 20, 0]],
         "top_corners": [[0, 0, 10], [20, 0, 10], [20, 20, 10], [0, 20, 10]]},
        {"id": "E", "bottom_corners": [[30, 0, 0], [50, 0, 0], [50, 20, 0], [30, 20, 0]],
         "top_corners": [[30, 0, 20], [50, 0, 20], [50, 20, 20], [30, 20, 20]]}]})
    q = itu.derive_itu_params(two)
    assert q["building_separation_m"] == pytest.approx(30.0)
    assert q["street_width_m"] == pytest.approx(10.0)
    assert q["buildings_extend_m"] == pytest.approx(50.0)
    assert q["rooftop_level_m"] == pytest.approx(15.0)
    one = load_scene({**porto.to_dict(), "buildings": porto.to_dict()["buildings"][:1]})
    q = itu.derive_itu_params(one)
    assert (q["building_separation_m"], q["street_width_m"]) == (50.0, 20.0)  # ns-3's defaults
    none = load_scene({**porto.to_dict(), "buildings": []})
    assert itu.derive_itu_params(none)["street_width_m"] == 20.0


def test_itu_nlos_loses_more_than_los(porto):
    m = make_model("itu", porto)
    uav = np.array([[50.0, 50.0, 40.0]])
    ues = porto.ue_positions()
    los = m.path_loss_db(uav, ues, np.ones((1, 8), bool))
    nlos = m.path_loss_db(uav, ues, np.zeros((1, 8), bool))
    assert np.all(nlos > los + 10)


# ------------------------------------------------------- spheres, P_a, grid
def test_search_space_is_table1s(problems, porto):
    p = problems["A"]
    ue = porto.ue_positions()
    b = p.grid.bounds
    assert b["x"] == (pytest.approx(ue[:, 0].min() - 2), pytest.approx(ue[:, 0].max() + 2))
    assert b["z"] == (porto.max_height, 100.0)
    pts = p.grid.points(p.valid_idx)
    assert np.all(pts == np.round(pts))                     # 1 m grid
    assert pts[:, 2].min() == porto.max_height


def test_case_c_pa_is_limited_by_the_small_spheres(problems):
    a, c = problems["A"], problems["C"]
    assert len(c.valid_idx) < 0.5 * len(a.valid_idx)
    assert c.pa.ues == tuple(range(8))


@pytest.mark.parametrize("model", ["paper", "itu"])
def test_grid_coverage_equals_pointwise_coverage(porto, cases, problems, model):
    from optimizer.spheres import coverage_masks, grid_coverage_masks
    p = problems["C"] if model == "paper" else Problem.build(
        porto, cases["C"].demands_mbps, make_model("itu", porto))
    fast = grid_coverage_masks(p.model, p.grid, p.ue_pos, p.snr_req_db)
    slow = coverage_masks(p.model, p.grid.points(), p.ue_pos, p.snr_req_db)
    assert np.array_equal(fast, slow)
    assert len(np.unique(slow)) > 2                     # the spheres really cut the grid


def test_two_groups_give_two_intersections():
    scene = load_scene({
        "format": "vtopa-scene/1", "name": "two",
        "venue": {"x": [0, 300], "y": [0, 100], "z": [0, 100]},
        "buildings": [],
        "ues": [{"id": f"U{i}", "position": [x, 50.0, 1.5]}
                for i, x in enumerate([5.0, 10.0, 15.0, 285.0, 290.0])]})
    dem = {f"U{i}": mcs.RATES_MBPS[7] for i in range(5)}
    prob = Problem.build(scene, dem, make_model("paper", scene))
    groups = [i.ues for i in prob.intersections]
    assert groups[0] == (0, 1, 2) and (3, 4) in groups
    pl = optimizer.place(scene, dem, method="exhaustive")
    assert pl.pa_ues == ["U0", "U1", "U2"]
    assert [i["ues"] for i in pl.intersections][1] == ["U3", "U4"]
    assert all(u["in_pa"] == (u["id"] in pl.pa_ues) for u in pl.ues)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-20, 120), st.floats(-20, 120), st.floats(0, 130)),
                min_size=1, max_size=40))
def test_snap_gives_the_closest_valid_position(problems, targets):
    p = problems["C"]
    t = np.array(targets)
    got = p.grid.points(p.snapper.snap(t))
    tree = cKDTree(p.grid.points(p.valid_idx))
    best, _ = tree.query(t)
    assert np.linalg.norm(got - t, axis=1) == pytest.approx(best, abs=1e-9)
    assert p.valid[p.snapper.snap(t)].all()


# --------------------------------------------------------- methods on porto
@pytest.fixture(scope="module")
def exhaustive_keys(problems):
    return {c: METHODS["exhaustive"](problems[c]) for c in "ABC"}


@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_pso_reaches_the_exhaustive_optimum_for_10_seeds(problems, exhaustive_keys, case):
    p = problems[case]
    ex = exhaustive_keys[case]
    best = p.evaluate_indices(np.array([ex.best]))
    for seed in range(10):
        res = METHODS["pso"](p, seed=seed)
        got = p.evaluate_indices(np.array([res.best]))
        assert got.R[0] == pytest.approx(best.R[0], abs=1e-6), seed
        assert got.n_los[0] == best.n_los[0], seed


def test_exhaustive_is_the_best_of_everything(problems, exhaustive_keys):
    p = problems["C"]
    ex = exhaustive_keys["C"]
    keys = ex.all_keys
    ev = p.evaluate_indices(np.array([ex.best]))
    k = ev.keys()[0]
    assert len(keys) == len(p.valid_idx)
    # Nothing has a larger R, nor the same R with more LoS links, nor the same R and LoS
    # count with a smaller mean distance.
    same_r = keys[:, 0] == k[0]
    assert np.all(keys[:, 0] >= k[0])
    assert np.all(keys[same_r, 1] >= k[1])
    assert np.all(keys[same_r & (keys[:, 1] == k[1]), 2] >= k[2])
    # Ties are all tied and sorted by mean distance.
    tie = p.evaluate_indices(ex.ties[:50])
    assert np.all(tie.n_los == ev.n_los[0]) and np.all(np.diff(tie.mean_dist) >= -1e-9)


def test_cases_give_different_optima_and_los_matters(problems, exhaustive_keys):
    pos = {c: tuple(problems[c].grid.points(np.array([exhaustive_keys[c].best]))[0])
           for c in "ABC"}
    assert pos["C"] != pos["A"]
    # LoS really matters: many candidates have NLoS links.
    keys = exhaustive_keys["A"].all_keys
    assert (keys[:, 1] > -8).mean() > 0.5


def test_same_seed_same_answer(porto, cases):
    a = optimizer.place(porto, cases["B"].demands_mbps, seed=3).to_dict()
    b = optimizer.place(porto, cases["B"].demands_mbps, seed=3).to_dict()
    for d in (a, b):
        d.pop("seconds")
    assert a == b


@pytest.mark.parametrize("model", ["paper", "itu"])
def test_scene_without_buildings(model):
    scene = load_scene({
        "format": "vtopa-scene/1", "name": "open",
        "venue": {"x": [0, 60], "y": [0, 60], "z": [0, 100]}, "buildings": [],
        "ues": [{"id": "A", "position": [10.0, 10.0, 1.5]},
                {"id": "B", "position": [50.0, 40.0, 1.5]}]})
    dem = {"A": 351.0, "B": 58.5}
    ex = optimizer.place(scene, dem, method="exhaustive", model=model)
    ps = optimizer.place(scene, dem, method="pso", model=model)
    assert ex.position[2] >= 1.0 and ex.los_count == 2
    assert ps.aggregate_mbps == pytest.approx(ex.aggregate_mbps)
    assert ex.aggregate_mbps == pytest.approx(sum(dem.values()))


def test_centroid_method(problems):
    p = problems["A"]
    r = METHODS["centroid"](p)
    pos = p.grid.points(np.array([r.best]))[0]
    c = p.ue_pos[:, :2].mean(axis=0)
    assert np.allclose(pos[:2], np.round(c))
    assert pos[2] == p.grid.points(p.valid_idx)[:, 2].min()


# ---------------------------------------------------------- placement format
FORMAT_FIELDS = {"format", "method", "position", "aggregate_mbps", "optimal_positions",
                 "pa_ues", "candidates", "evaluations", "seconds", "model", "ues"}
MODEL_FIELDS = {"name", "frequency_hz", "bandwidth_hz", "tx_power_dbm", "noise_dbm",
                "tx_gain_dbi", "rx_gain_dbi", "nlos_loss_db"}
UE_FIELDS = {"id", "demand_mbps", "snr_req_db", "d_max_m", "in_pa", "los", "distance_m",
             "snr_db", "capacity_mbps", "rate_mbps"}


def test_placement_carries_every_field(porto, cases):
    d = optimizer.place(porto, cases["C"].demands_mbps, count_ties=True).to_dict()
    assert FORMAT_FIELDS <= set(d)
    assert d["format"] == "vtopa-placement/1" and d["method"] == "pso"
    assert MODEL_FIELDS <= set(d["model"])
    assert all(UE_FIELDS <= set(u) for u in d["ues"])
    assert len(d["position"]) == 3 and d["position"] == d["optimal_positions"][0]
    assert d["aggregate_mbps"] == pytest.approx(sum(u["rate_mbps"] for u in d["ues"]))
    assert all(u["rate_mbps"] == pytest.approx(min(u["demand_mbps"], u["capacity_mbps"]))
               for u in d["ues"])
    assert d["tied_total"] >= d["tied_visited"] >= 1
    json.dumps(d)


def test_itu_placement_reports_its_parameters(porto, cases):
    d = optimizer.place(porto, cases["A"].demands_mbps, model="itu").to_dict()
    assert d["model"]["name"] == "itu"
    assert {"rooftop_level_m", "street_width_m", "building_separation_m"} <= set(d["model"])


# ---------------------------------------------------------------- command line
def run_cli(capsys, *args):
    code = cli.main([str(PORTO), *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_table(capsys):
    code, out, _ = run_cli(capsys, "--case", "A")
    assert code == 0
    for word in ("position", "aggregate", "LoS", "tied optimal positions", "ms"):
        assert word in out
    assert out.count("UE") >= 8


def test_cli_json_and_at(capsys):
    code, out, _ = run_cli(capsys, "--mcs", "0,0,1,1,0,0,2,2", "--at", "50,50,30", "--json")
    d = json.loads(out)
    assert code == 0 and d["method"] == "at" and d["position"] == [50.0, 50.0, 30.0]
    assert [u["demand_mbps"] for u in d["ues"]] == [58.5, 58.5, 117, 117, 58.5, 58.5, 175.5, 175.5]
    assert FORMAT_FIELDS <= set(d)


def test_cli_cases_file_and_errors(capsys, tmp_path):
    f = tmp_path / "mine.json"
    f.write_text(json.dumps({"format": "vtopa-cases/1",
                             "cases": {"Z": {"demands_mbps": {"UE1": 300, "UE5": 100}}}}))
    code, out, _ = run_cli(capsys, "--case", "Z", "--cases", str(f), "--json",
                           "--method", "exhaustive")
    d = json.loads(out)
    assert code == 0 and [u["id"] for u in d["ues"]] == ["UE1", "UE5"]
    with pytest.raises(SystemExit, match="no case 'Q'"):
        run_cli(capsys, "--case", "Q")
    code, _, err = run_cli(capsys, "--mcs", "0,0,0,0,0,0,0,0", "--at", "20,70,5")
    assert code == 2 and "inside a building" in err


def test_cli_plot(capsys, tmp_path):
    out = tmp_path / "c.png"
    code, text, _ = run_cli(capsys, "--case", "C", "--plot", str(out))
    assert code == 0 and out.stat().st_size > 10_000


def test_python_m_optimizer_help():
    r = subprocess.run([sys.executable, "-m", "optimizer", "--help"], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "--case" in r.stdout and "--mcs" in r.stdout


@pytest.mark.parametrize("flags", [["--nlos-loss-db", "nan"], ["--nlos-loss-db", "1e308"],
                                   ["--method", "rltopa", "--episodes", "1000000000"],
                                   ["--method", "rltopa", "--planning-sweeps", "1000000000"],
                                   ["--method", "rltopa", "--gamma", "2"]])
def test_out_of_range_options_are_refused_up_front(flags, capsys):
    """NaN or absurd option values exit 2 naming the option, before any search."""
    from optimizer.cli import main
    with pytest.raises(SystemExit) as exc:
        main(["scenes/porto.json", "--case", "A", *flags])
    assert exc.value.code == 2
    assert flags[-2] in capsys.readouterr().err


def test_nearest_index_of_far_and_non_finite_points_is_outside_without_warnings():
    import warnings

    from optimizer.grid import Grid
    g = Grid(axes=(np.arange(5.0), np.arange(4.0), np.arange(3.0)),
             bounds={"x": (0, 4), "y": (0, 3), "z": (0, 2)}, step=1.0)
    pts = np.array([[1e308, 1, 1], [np.nan, 1, 1], [-np.inf, 0, 0], [2.2, 1.1, 0.9]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        idx, ok = g.nearest_index(pts)
    assert ok.tolist() == [False, False, False, True]
    assert idx[3] == (2 * 4 + 1) * 3 + 1

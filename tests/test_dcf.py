"""Bianchi's contention model and its fit (optimizer.dcf), on hand-made numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optimizer.airtime import AirtimeModel, calibration_from_dict, load_calibration
from optimizer.dcf import (DcfFit, _tau_of_p, bianchi_tau, capture_access_weights,
                           capture_margin_db, contention_terms, dcf_from_dict, fit_dcf,
                           mean_pairwise_max, survival_share)


@pytest.mark.parametrize("n", [2, 5, 16, 40])
def test_bianchi_fixed_point_holds(n):
    tau, p = bianchi_tau(n, 15, 1023)
    w, m = 16.0, 6
    assert p == pytest.approx(1 - (1 - tau) ** (n - 1))
    rhs = 2 * (1 - 2 * p) / ((1 - 2 * p) * (w + 1) + p * w * (1 - (2 * p) ** m))
    assert tau == pytest.approx(rhs, rel=1e-9)


def test_more_stations_collide_more_and_idle_less():
    idle, coll = contention_terms(np.array([1, 2, 4, 8, 16, 32]))
    assert coll[0] == 0.0 and idle[0] == 7.5          # alone: mean backoff CWmin / 2
    assert np.all(np.diff(coll) > 0)
    assert np.all(np.diff(idle[1:]) < 0)


def test_mean_pairwise_max_by_hand():
    t = np.array([[1.0, 5.0, 3.0, 9.0], [2.0, 2.0, 2.0, 2.0], [4.0, 7.0, 0.0, 0.0]])
    mask = np.array([[True, True, True, False], [True, True, False, False],
                     [True, False, False, False]])
    # row 0: pairs (1,5) (1,3) (5,3) -> 5 + 3 + 5 = 13 over 3 pairs; the masked 9 is ignored
    np.testing.assert_allclose(mean_pairwise_max(t, mask), [13 / 3, 2.0, 4.0])


def test_fit_recovers_the_scales_it_was_made_with():
    truth = DcfFit(idle_scale=0.9, collision_scale=1.7, collision_extra_us=-25.0)
    n = np.repeat([1, 2, 4, 8, 16], 4).astype(float)
    t = np.tile([756.0, 1196.0, 2304.0, 5560.0], 5)
    x = truth.overhead_us(n, t)
    got = fit_dcf(n, t, x)
    assert got.idle_scale == pytest.approx(0.9, rel=1e-6)
    assert got.collision_scale == pytest.approx(1.7, rel=1e-6)
    assert got.collision_extra_us == pytest.approx(-25.0, abs=1e-4)


def test_dcf_round_trip_and_refusal():
    f = DcfFit(0.88, 1.7, -27.8)
    assert dcf_from_dict(f.to_dict()) == f
    with pytest.raises(ValueError):
        dcf_from_dict({**f.to_dict(), "model": "other"})
    with pytest.raises(ValueError):
        dcf_from_dict({**f.to_dict(), "cw_max": 3})


def test_shipped_calibration_has_a_dcf_fit_that_matches_its_runs():
    """The table's own saturation runs, predicted by its Bianchi fit: within a few %."""
    cal = load_calibration()
    assert cal.dcf is not None
    doc = json.loads(open(cal.source).read())
    assert calibration_from_dict(doc, cal.source).dcf == cal.dcf
    model = AirtimeModel()
    tab = model.table
    err = []
    for r in doc["runs"]:
        if r["kind"] != "saturation":
            continue
        t = tab.full_us[r["mcs"]]
        x = float(cal.overhead(np.array([r["stations"]]), t)[0])
        err.append(tab.bits_full[r["mcs"]] / (t + x) / r["throughput_mbps"] - 1)
    assert np.mean(np.abs(err)) < 0.05


def test_mixed_mcs_collisions_cost_more_than_the_mean_access():
    """Stations at different MCS: a collision lasts the longer access, so the overhead
    per access is larger than with the contenders' mean access."""
    cal = load_calibration()
    n = np.array([8])
    t = np.array([[756.0] * 4 + [5560.0] * 4])
    mask = np.ones_like(t, bool)
    pair_max = mean_pairwise_max(t, mask)
    assert pair_max[0] > t.mean()
    assert cal.overhead(n, t.mean(), pair_max)[0] > cal.overhead(n, t.mean())[0]


def test_calibrate_refit_rewrites_the_contention_fit_without_ns3(tmp_path):
    """`./vtopa calibrate --refit TABLE -o OUT` fits the dcf scales from the stored runs."""
    import subprocess
    import sys
    from pathlib import Path
    cal = load_calibration()
    doc = json.loads(open(cal.source).read())
    doc.pop("dcf", None)
    src = tmp_path / "old.json"
    src.write_text(json.dumps(doc))
    out = tmp_path / "new.json"
    root = Path(__file__).resolve().parent.parent
    done = subprocess.run([sys.executable, "-m", "harness.calibrate", "--refit", str(src),
                           "-o", str(out)], cwd=root, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    new = calibration_from_dict(json.loads(out.read_text()), str(out))
    assert new.dcf == cal.dcf
    assert json.loads(src.read_text()).get("dcf") is None      # the input is left alone
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    done = subprocess.run([sys.executable, "-m", "harness.calibrate", "--refit", str(bad)],
                          cwd=root, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "bad.json" in done.stderr


def test_preamble_capture_follows_ns3s_sinr_rule():
    """The stronger of two colliding stations survives when its SINR over noise plus
    the other clears 4 dB: 34 vs 27 dB (SINR 7 dB) yes, 29 vs 27 dB (2 dB) no; never
    the weaker, never a station with itself or an absent one."""
    snr = np.array([[34.0, 27.0, 29.0, 40.0]])
    mask = np.array([[True, True, True, False]])
    s = capture_margin_db(snr, mask, 4.0)[0] >= 0
    assert s[0, 1] and s[0, 2] and not s[1, 0] and not s[2, 1] and not s[2, 0]
    assert not s.diagonal().any() and not s[3].any() and not s[:, 3].any()
    # the SINR, not the SNR gap: an interferer at the noise floor costs 3 dB
    assert capture_margin_db(np.array([[7.5, 0.0]]), np.ones((1, 2), bool), 4.0)[0, 0, 1] >= 0
    assert capture_margin_db(np.array([[6.5, 0.0]]), np.ones((1, 2), bool), 4.0)[0, 0, 1] < 0


def test_survival_share_grows_with_the_margin_from_zero_at_the_threshold():
    snr = np.array([[37.0, 33.0, 27.0]])
    margin = capture_margin_db(snr, np.ones((1, 3), bool), 4.0)[0]
    assert margin[0, 2] == pytest.approx(37.0 - 27.0 - 4.0, abs=0.01)
    assert margin[1, 2] == pytest.approx(2.0, abs=0.01) and margin[2, 0] < 0
    assert np.isneginf(margin.diagonal()).all()
    share = survival_share(margin, 5.0)
    assert share[0, 2] == pytest.approx(1 - np.exp(-6.0 / 5.0), abs=1e-3)
    assert 0 < share[1, 2] < share[0, 2] < 1 and share[2, 0] == 0 and share[2, 2] == 0
    assert survival_share(margin, 0.0).max() == 0.0                 # no capture
    assert survival_share(np.array([0.0]), 5.0)[0] == 0.0
    # one scale per pair (the mix runs' for pairs at different MCS): each pair its own
    per_pair = np.where(np.eye(3, dtype=bool), 5.0, 2.0)
    per_pair[0, 1] = 0.0                                            # none for this pair
    both = survival_share(margin, per_pair)
    assert both[0, 2] == pytest.approx(1 - np.exp(-6.0 / 2.0), abs=1e-3)
    assert both[0, 1] == 0.0 and both[1, 2] > share[1, 2]


def test_a_mixed_scale_moves_only_pairs_at_different_mcs():
    """capture_mixed_scale_db applies to pairs whose MCS differ: a ring of one MCS is
    predicted as before, a 9/7 mix gives its faster, stronger stations more."""
    import dataclasses
    cal = dataclasses.replace(load_calibration(), capture_mixed_scale_db=None)
    strong = dataclasses.replace(cal, capture_mixed_scale_db=0.5 * cal.capture_scale_db)
    one = np.array([[30.0, 36.0, 30.0, 36.0]])                       # all MCS 9
    mix = np.array([[28.9, 22.6, 28.9, 22.6]])                       # MCS 9 and 7
    dem = np.full(4, 2000.0)
    for snr, moves in ((one, False), (mix, True)):
        a, b = (AirtimeModel(calibration=c).predict(snr, dem).throughput_mbps[0]
                for c in (cal, strong))
        if not moves:
            np.testing.assert_allclose(a, b)
        else:
            assert b[0] / b[1] > a[0] / a[1] > 1.0


def test_transmission_probability_form_is_bianchis():
    for n in (2, 8, 20):
        tau, p = bianchi_tau(n)
        assert _tau_of_p(np.array([p]), 15, 1023)[0] == pytest.approx(tau, rel=1e-9)
    assert np.isfinite(_tau_of_p(np.array([0.5]), 15, 1023)[0])     # the 0/0 of the usual form


def test_capture_weights_without_capture_are_equal_shares():
    mask = np.array([[True] * 6 + [False] * 2, [True] * 8])
    none = np.zeros((2, 8, 8), bool)
    w = capture_access_weights(none, mask)
    np.testing.assert_allclose(w, np.where(mask, 1.0, 0.0), atol=1e-9)
    survive = capture_margin_db(np.array([[34.0] + [27.0] * 7] * 2), mask, 4.0) >= 0
    np.testing.assert_array_equal(capture_access_weights(0.0 * survive, mask),
                                  np.where(mask, 1.0, 0.0))


def test_a_station_that_survives_its_collisions_wins_more_accesses():
    """One of 8 stations survives its collisions with the other 7: it keeps CWmin and
    wins more accesses, the others fewer; the mean stays 1; more strength, more share."""
    mask = np.ones((1, 8), bool)
    survive = capture_margin_db(np.array([[34.0] + [27.0] * 7]), mask, 4.0) >= 0
    shares = [capture_access_weights(q * survive, mask)[0] for q in (0.25, 0.5, 1.0)]
    for w in shares:
        assert w.mean() == pytest.approx(1.0)
        assert w[0] > 1.0 and np.all(w[1:] < 1.0) and np.ptp(w[1:]) < 1e-9
    assert shares[0][0] < shares[1][0] < shares[2][0]
    # a station that cannot collide with anyone it loses to: p = 0, tau = 2 / (CWmin + 2)
    w = capture_access_weights(survive, mask, iterations=2000)[0]
    assert w[0] / w[1] > (2.0 / 17.0) / bianchi_tau(8)[0]


def test_capture_fit_recovers_the_scale_it_was_made_with():
    """Capture runs whose throughputs the model made with a 4 dB scale: the fit (a
    grid of 0.1 dB of the strong / weak ratios) finds 4.0; the runs at and below the
    4 dB preamble rule carry no capture."""
    import dataclasses

    from harness.calibrate import fit_capture, plan_capture_runs
    from optimizer import evaluate_at
    from optimizer.mac80211ac import MacConfig
    from scenes import load_scene
    mac = MacConfig()
    base = dataclasses.replace(load_calibration(), capture_scale_db=0.0)
    made = dataclasses.replace(base, capture_scale_db=4.0)
    rows = []
    for _key, spec, labels in plan_capture_runs(mac, stations=(4, 8), runs=(1,)):
        sc = load_scene(spec["scene"])
        ev = evaluate_at(sc, {k: 780.0 for k in spec["demands_mbps"]}, spec["uav"],
                         model=AirtimeModel.for_scene(sc, calibration=made, mac=mac))
        rows.append({**labels, "scene": spec["scene"],
                     "per_station_mbps": {u["id"]: u["rate_mbps"] for u in ev.ues}})
    got = fit_capture(rows, base, mac)
    assert got["scale_db"] == pytest.approx(4.0, abs=0.051)
    assert got["threshold_db"] == pytest.approx(4.0, abs=0.01)
    ratios = dict(zip(zip(got["fit"]["delta_db"], got["fit"]["stations"]),
                      got["fit"]["measured_ratio"]))
    assert ratios[(2.0, 4)] == pytest.approx(1.0) and ratios[(4.0, 8)] == pytest.approx(1.0)
    assert 1.1 < ratios[(6.0, 8)] < ratios[(10.0, 8)]
    with pytest.raises(RuntimeError, match="capture runs"):
        fit_capture(rows[:1], base, mac)
    broken = [dict(rows[0], strong=["S99"])] + rows[1:]
    with pytest.raises(RuntimeError, match="capture run 1 of .*strong/weak"):
        fit_capture(broken, base, mac)


def test_calibration_capture_field_is_validated_and_optional():
    cal = load_calibration()
    doc = json.loads(open(cal.source).read())
    doc.pop("capture", None)
    assert calibration_from_dict(doc).capture_scale_db == 0.0        # an older table
    for bad in ({"scale_db": 0}, {"scale_db": -2}, {"scale_db": "high"}, {"scale_db": True},
                {"strength": 0.3}, [0.3], {"scale_db": float("inf")}):
        with pytest.raises(ValueError, match="capture"):
            calibration_from_dict({**doc, "capture": bad})
    assert calibration_from_dict({**doc, "capture": {"scale_db": 3.5}}).capture_scale_db == 3.5
    one = calibration_from_dict({**doc, "capture": {"scale_db": 3.5}})
    assert one.capture_mixed_scale_db is None                         # before the mix runs
    assert calibration_from_dict({**doc, "capture": {"scale_db": 3.5, "mixed_scale_db": 2}}
                                 ).capture_mixed_scale_db == 2.0
    for bad in (0, -1, "low", True, float("nan")):
        with pytest.raises(ValueError, match="capture.mixed_scale_db"):
            calibration_from_dict({**doc, "capture": {"scale_db": 3.5, "mixed_scale_db": bad}})


def test_shipped_calibration_has_a_capture_fit_that_its_runs_reproduce():
    """The shipped table's capture scale is what its own capture runs give (the fit is
    deterministic), and the runs show ns-3's rule: no capture at or below the 4 dB
    preamble threshold, more the further above it."""
    from harness.calibrate import fit_capture
    from optimizer.mac80211ac import MacConfig
    cal = load_calibration()
    doc = json.loads(open(cal.source).read())
    rows = [r for r in doc["runs"] if r["kind"] == "capture"]
    mix = [r for r in doc["runs"] if r["kind"] == "mix"]
    assert len(rows) >= 12 and len(mix) >= 12 and cal.capture_scale_db > 0
    again = fit_capture(rows + mix, cal, MacConfig())
    assert again["scale_db"] == cal.capture_scale_db
    # the mix runs' faster, stronger stations win more than the one-MCS scale predicts
    assert again["mixed_scale_db"] == cal.capture_mixed_scale_db < cal.capture_scale_db
    assert again["fit"]["mix"]["rms_log_error"] < again["fit"]["mix"]["rms_log_error_at_scale_db"]
    assert {k: again["cost"][k] for k in cal.capture_cost} == cal.capture_cost
    # the totals fall where the groups lie far apart, and the cost follows them
    fit = again["cost"]["fit"]
    assert fit["rms_log_error"] < 0.5 * fit["rms_log_error_without"]
    total = {}
    for r, v in zip(rows, fit["measured_mbps"]):
        total.setdefault((r["delta_db"], r["stations"]), []).append(v)
    assert np.mean(total[(10.0, 16)]) < 0.85 * np.mean(total[(2.0, 16)])
    # the mix rings of MCS 9 with 3 (accesses 3 times apart) pay no cost, those of 9
    # with 5 do
    assert fit["kind"] == ["capture"] * len(rows) + ["mix"] * len(mix)
    for r, pred, bare in zip(mix, fit["predicted_mbps"][len(rows):],
                             fit["without_cost_mbps"][len(rows):]):
        if r["mcs_set"][:2] in ([9, 3], [9, 5]):
            assert (pred < 0.99 * bare) == (r["mcs_set"][:2] == [9, 5])
    by_delta = {}
    for r, v in zip(rows, again["fit"]["measured_ratio"]):
        by_delta.setdefault(r["delta_db"], []).append(v)
    mean = {k: float(np.mean(v)) for k, v in by_delta.items()}
    assert abs(mean[2.0] - 1.0) < 0.1 and abs(mean[4.0] - 1.0) < 0.1
    assert 1.15 < mean[6.0] < mean[10.0]


def test_large_gap_load_on_hand_made_snrs():
    """N times the share of pairs far apart: two stations at 30 dB and two at 40 dB
    give 4 of 6 pairs 10 dB apart; a pair 8 dB apart weighs half on a 6-10 dB ramp;
    stations outside the mask do not count."""
    from optimizer.dcf import large_gap_load
    snr = np.array([[30.0, 30.0, 40.0, 40.0], [30.0, 38.0, 30.0, 99.0]])
    mask = np.array([[True] * 4, [True, True, True, False]])
    got = large_gap_load(snr, mask, 6.0, 10.0)
    assert got[0] == pytest.approx(4 * 4 / 6)
    assert got[1] == pytest.approx(3 * (0.5 + 0.5) / 3)
    assert large_gap_load(snr[:, :1], mask[:, :1], 6.0, 10.0).tolist() == [0.0, 0.0]


def test_large_gap_load_scales_pairs_by_the_overlap_of_their_accesses():
    """With an overlap ramp (0.4-0.8) a pair whose accesses last 1 and 1.5 ms (overlap
    0.67) weighs 2/3, one of 1 and 3 ms (0.33) nothing, one of equal accesses 1;
    without the ramp every pair 10 dB apart weighs 1."""
    from optimizer.dcf import large_gap_load
    snr = np.array([[30.0, 40.0]] * 3)
    access = np.array([[1000.0, 1500.0], [1000.0, 3000.0], [800.0, 800.0]])
    mask = np.ones_like(snr, bool)
    assert large_gap_load(snr, mask, 6.0, 10.0).tolist() == [2.0, 2.0, 2.0]
    got = large_gap_load(snr, mask, 6.0, 10.0, access, 0.4, 0.8)
    assert got == pytest.approx([2.0 * (2 / 3 - 0.4) / 0.4, 0.0, 2.0])


def _ring_rows(cal, stations=(4, 8), deltas=None, mix_sets=()):
    """Capture runs (and mix runs of ``mix_sets``) whose throughputs the model ``cal``
    made."""
    from harness.calibrate import CAPTURE_DELTAS_DB, plan_capture_runs, plan_mix_runs
    from optimizer import evaluate_at
    from optimizer.mac80211ac import MacConfig
    from scenes import load_scene
    rows = []
    planned = plan_capture_runs(MacConfig(), stations=stations, runs=(1,),
                                deltas=deltas or CAPTURE_DELTAS_DB)
    planned += plan_mix_runs(MacConfig(), sets=mix_sets, runs=(1,)) if mix_sets else []
    for _key, spec, labels in planned:
        sc = load_scene(spec["scene"])
        ev = evaluate_at(sc, {k: 780.0 for k in spec["demands_mbps"]}, spec["uav"],
                         model=AirtimeModel.for_scene(sc, calibration=cal))
        rows.append({**labels, "scene": spec["scene"],
                     "per_station_mbps": {u["id"]: u["rate_mbps"] for u in ev.ues}})
    return rows


def test_capture_cost_lowers_only_rings_far_apart_by_its_factor():
    """Saturated stations at one MCS: the cost leaves equal SNRs alone and divides the
    total of a ring 10 dB apart by exp(per_load x load)."""
    import dataclasses

    from optimizer.dcf import large_gap_load
    base = dataclasses.replace(load_calibration(), capture_cost={})
    cost = {"per_load": 0.05, "from_db": 6.0, "full_db": 10.0}
    made = dataclasses.replace(base, capture_cost=cost)
    for delta in (2.0, 10.0):
        (without,), (with_cost,) = (_ring_rows(c, stations=(8,), deltas=(delta,))
                                    for c in (base, made))
        total = lambda r: sum(r["per_station_mbps"].values())  # noqa: E731
        load = large_gap_load(np.array([[27.0] * 4 + [27.0 + delta] * 4]),
                              np.ones((1, 8), bool), 6.0, 10.0)[0]
        assert total(with_cost) == pytest.approx(total(without) * np.exp(-0.05 * load),
                                                 rel=1e-6)
        assert (total(with_cost) < total(without)) == (delta == 10.0)


def test_capture_fit_recovers_the_cost_it_was_made_with():
    """Capture runs made by the model with a known ramp and loss: the fit finds them
    (the gaps 2-12 dB pin a 6-10 dB ramp), and reports the error without the cost."""
    import dataclasses

    from harness.calibrate import fit_capture
    from optimizer.mac80211ac import MacConfig
    base = dataclasses.replace(load_calibration(), capture_scale_db=4.0, capture_cost={})
    made = dataclasses.replace(base, capture_cost={"per_load": 0.04, "from_db": 6.0,
                                                   "full_db": 10.0})
    got = fit_capture(_ring_rows(made), base, MacConfig())
    assert got["scale_db"] == pytest.approx(4.0, abs=0.051)
    assert (got["cost"]["from_db"], got["cost"]["full_db"]) == (6.0, 10.0)
    assert got["cost"]["per_load"] == pytest.approx(0.04, abs=2e-4)
    assert got["cost"]["fit"]["rms_log_error"] < 1e-3 < got["cost"]["fit"]["rms_log_error_without"]


def test_cost_fit_finds_the_overlap_that_the_mix_runs_demand():
    """Rings made by the model with a cost only between accesses that overlap by 0.4
    or more: on the capture runs (one MCS, overlap 1) and mix runs (MCS 9 with 7, 5
    and 3: overlaps 0.75, 0.58, 0.29) the fit reproduces every total, finds the loss,
    and leaves the MCS 9 / 3 rings at no cost."""
    import dataclasses

    from harness.calibrate import fit_capture
    from optimizer.mac80211ac import MacConfig
    base = dataclasses.replace(load_calibration(), capture_scale_db=4.0, capture_cost={})
    truth = {"per_load": 0.04, "from_db": 6.0, "full_db": 10.0,
             "overlap_from": 0.35, "overlap_full": 0.75}
    made = dataclasses.replace(base, capture_cost=truth)
    rows = _ring_rows(made, mix_sets=((9, 3) * 4, (9, 5) * 4, (9, 7) * 4, (7, 2) * 4))
    got = fit_capture(rows, base, MacConfig())["cost"]
    assert got["fit"]["rms_log_error"] < 2e-3 < got["fit"]["rms_log_error_without"]
    assert got["per_load"] == pytest.approx(0.04, rel=0.05)
    assert "overlap_from" in got
    kinds = got["fit"]["kind"]
    mix = [r for r in rows if r["kind"] == "mix"]
    assert kinds.count("mix") == len(mix) == 4
    for i, r in zip([i for i, k in enumerate(kinds) if k == "mix"], mix):
        unchanged = got["fit"]["predicted_mbps"][i] == pytest.approx(
            got["fit"]["without_cost_mbps"][i], rel=1e-9)
        assert unchanged == (r["mcs_set"][:2] in ([9, 3], [7, 2]))


def test_calibration_capture_cost_is_validated_and_optional():
    cal = load_calibration()
    doc = json.loads(open(cal.source).read())
    cap = {k: v for k, v in doc["capture"].items() if k != "cost"}
    assert calibration_from_dict({**doc, "capture": cap}).capture_cost == {}   # older table
    for bad in ({"per_load": -0.1, "from_db": 6, "full_db": 10},
                {"per_load": 0.1, "from_db": 10, "full_db": 6},
                {"per_load": 0.1, "from_db": 6}, {"per_load": "x", "from_db": 6, "full_db": 10},
                {"per_load": float("nan"), "from_db": 6, "full_db": 10}, [0.1, 6, 10],
                {"per_load": 0.1, "from_db": 6, "full_db": 10, "overlap_from": 0.8,
                 "overlap_full": 0.4},
                {"per_load": 0.1, "from_db": 6, "full_db": 10, "overlap_from": 0.5,
                 "overlap_full": 1.5},
                {"per_load": 0.1, "from_db": 6, "full_db": 10, "overlap_from": 0.5}):
        with pytest.raises(ValueError, match="capture.cost"):
            calibration_from_dict({**doc, "capture": {**cap, "cost": bad}})
    ok = calibration_from_dict({**doc, "capture": {**cap, "cost": {
        "per_load": 0.03, "from_db": 5, "full_db": 9}}})
    assert ok.capture_cost == {"per_load": 0.03, "from_db": 5.0, "full_db": 9.0}
    assert calibration_from_dict(ok.to_dict()).capture_cost == ok.capture_cost
    lapped = calibration_from_dict({**doc, "capture": {**cap, "cost": {
        "per_load": 0.03, "from_db": 5, "full_db": 9, "overlap_from": 0.4, "overlap_full": 0.8}}})
    assert lapped.capture_cost["overlap_full"] == 0.8
    assert calibration_from_dict(lapped.to_dict()).capture_cost == lapped.capture_cost


def test_mixed_scale_fit_recovers_the_scale_it_was_made_with():
    """Mix runs whose throughputs the model made with a 2.5 dB scale between MCS (and
    the table's one-MCS scale): the fit of the MCS groups' shares finds 2.5."""
    import dataclasses

    from harness.calibrate import fit_mixed_scale, plan_mix_runs
    from optimizer import evaluate_at
    from optimizer.mac80211ac import MacConfig
    from scenes import load_scene
    mac = MacConfig()
    base = dataclasses.replace(load_calibration(), capture_mixed_scale_db=None, capture_cost={})
    made = dataclasses.replace(base, capture_mixed_scale_db=2.5)
    rows, cases = [], []
    for _key, spec, labels in plan_mix_runs(mac, runs=(1,))[:8]:
        sc = load_scene(spec["scene"])
        ev = evaluate_at(sc, {k: 780.0 for k in spec["demands_mbps"]}, spec["uav"],
                         model=AirtimeModel.for_scene(sc, calibration=made, mac=mac))
        rows.append({**labels, "scene": spec["scene"],
                     "per_station_mbps": {u["id"]: u["rate_mbps"] for u in ev.ues}})
        ids = list(rows[-1]["per_station_mbps"])
        snr = {u["id"]: u["snr_db"] for u in ev.ues}
        cases.append((AirtimeModel.for_scene(sc, calibration=base, mac=mac), ids,
                      np.array([[snr[k] for k in ids]]), np.full(len(ids), 780.0)))
    got, fit = fit_mixed_scale(rows, cases, base)
    assert got == pytest.approx(2.5, abs=0.051)
    assert fit["rms_log_error"] < 1e-3 < fit["rms_log_error_at_scale_db"]

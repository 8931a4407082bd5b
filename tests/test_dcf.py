"""Bianchi's contention model and its fit (optimizer.dcf), on hand-made numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optimizer.airtime import AirtimeModel, calibration_from_dict, load_calibration
from optimizer.dcf import (DcfFit, bianchi_tau, contention_terms, dcf_from_dict, fit_dcf,
                           mean_pairwise_max)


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

"""The airtime bench's long-run truth: the model and one short run against the mean
of each position's long runs, and one long run against the mean of the others (ns-3's
own spread), on hand-made numbers."""

import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))

import bench_airtime  # noqa: E402


def _rows(run: int, thr: dict, duration: float = 2.0, **extra) -> list[dict]:
    return [{"set": "random", "scene": "random-0", "load": "saturated", "position": "centroid",
             "run": run, "ue": ue, "measured_mbps": v, "duration_s": duration, "warmup_s": 1.0,
             **{k: e[ue] for k, e in extra.items()}} for ue, v in thr.items()]


def test_long_window_judges_against_the_mean_of_the_long_runs():
    short = pd.DataFrame(_rows(1, {"U1": 30.0, "U2": 10.0},
                               predicted_mbps={"U1": 22.0, "U2": 18.0}))
    long = pd.DataFrame(_rows(1, {"U1": 24.0, "U2": 16.0, "U3": 5.0}, 11.0)
                        + _rows(2, {"U1": 16.0, "U2": 24.0, "U3": 0.0}, 11.0)
                        + _rows(3, {"U1": 20.0, "U2": 20.0}, 11.0))   # U3: not in run 3
    long["measured_served"] = long.measured_mbps > 0
    got = bench_airtime.long_window(short, long).iloc[0]
    assert got["positions"] == 1 and got["UE-positions"] == 2 and got["long runs"] == "3"
    assert got["long window s"] == 10.0
    # the means are 20 and 20: the model is off by 2 each, the short run by 10 each
    assert got["per-UE, model vs mean of long runs, MAE %"] == pytest.approx(10.0)
    assert got["per-UE, short run vs mean of long runs, MAE %"] == pytest.approx(50.0)
    assert got["aggregate, model vs mean of long runs, MAE %"] == pytest.approx(0.0)
    # run 1 vs the mean of runs 2 and 3 (18, 22): |24-18|/18, |16-22|/22; and so on
    one = [(6 / 18 + 6 / 22) / 2, (6 / 22 + 6 / 18) / 2, 0.0]
    assert got["per-UE, one long run vs mean of the others, MAE %"] == pytest.approx(
        100 * sum(one) / 3)
    # (2/20)^2 each, less the mean's variance over 3 runs, (16 / 3) / 20^2 each: the
    # model's error is within the mean's own noise
    assert got["per-UE, model rms %, the long runs' noise removed"] == 0.0
    far = short.assign(predicted_mbps=[30.0, 10.0])
    got = bench_airtime.long_window(far, long).iloc[0]
    assert got["per-UE, model rms %, the long runs' noise removed"] == pytest.approx(
        100 * (0.25 - 16 / 3 / 400) ** 0.5)


def test_long_positions_follow_the_benchs_order():
    df = pd.DataFrame([{"set": s, "scene": sc, "load": ld, "position": p}
                       for s, sc, ld, p in [
                           ("random", "random-10", "saturated", "vtopa-paper"),
                           ("random", "random-2", "saturated", "centroid"),
                           ("random", "random-2", "saturated", "vtopa-paper"),
                           ("random", "random-2", "unsaturated", "vtopa-paper"),
                           ("porto", "porto-A", "case", "vtopa-paper")]])
    got = bench_airtime.long_positions(df, 2)
    assert list(zip(got.scene, got.position)) == [("porto-A", "vtopa-paper"),
                                                  ("random-2", "vtopa-paper"),
                                                  ("random-2", "centroid")]


def test_long_table_splits_by_data_set():
    short = pd.DataFrame(_rows(1, {"U1": 20.0}, predicted_mbps={"U1": 22.0})
                         + [dict(r, set="porto", scene="porto-A", load="case")
                            for r in _rows(1, {"U1": 10.0}, predicted_mbps={"U1": 9.0})])
    long = pd.DataFrame(_rows(1, {"U1": 20.0}, 11.0) + _rows(2, {"U1": 20.0}, 11.0)
                        + [dict(r, set="porto", scene="porto-A", load="case")
                           for r in _rows(1, {"U1": 10.0}, 11.0)])
    long["measured_served"] = True
    got = bench_airtime.long_table(short, long).set_index("data")
    assert list(got.index) == ["porto / case", "random / saturated", "all"]
    assert got.loc["random / saturated", "per-UE, model vs mean of long runs, MAE %"] == pytest.approx(10.0)
    assert got.loc["porto / case", "long runs"] == "1" and got.loc["all", "long runs"] == "1-2"
    assert got.loc["all", "positions"] == 2

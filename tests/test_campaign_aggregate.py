"""Aggregation maths on hand-made data."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from harness import aggregate
from harness.figures import ecdf


def runs_frame(values: dict[str, tuple[list[float], list[float]]], workload: str = "A") -> pd.DataFrame:
    rows = []
    for position, (thr, delay) in values.items():
        for i, (t, d) in enumerate(zip(thr, delay)):
            rows.append({"scene": "s", "workload": workload, "radio": 0, "position": position, "run": i + 1,
                         "throughput_mbps": t, "mean_delay_ms": d, "uav_x": 0, "uav_y": 0, "uav_z": 0,
                         "los_ues": 1, "ues": 1})
    return pd.DataFrame(rows)


def test_gains_and_reductions_in_percent():
    runs = runs_frame({"optimal": ([300, 300, 300], [2, 2, 2]),
                       "left": ([200, 200, 200], [4, 4, 4]),
                       "up": ([300, 300, 300], [1, 1, 1])})
    imp = aggregate.improvement_table(runs).set_index("position")
    assert imp.loc["left", "median_throughput_gain_pct"] == pytest.approx(50.0)
    assert imp.loc["left", "mean_delay_reduction_pct"] == pytest.approx(50.0)
    assert imp.loc["up", "median_throughput_gain_pct"] == pytest.approx(0.0)
    assert imp.loc["up", "median_delay_reduction_pct"] == pytest.approx(-100.0)
    # constant samples: the bootstrap has nothing to vary
    assert imp.loc["left", "median_throughput_gain_ci_low"] == pytest.approx(50.0)
    assert imp.loc["left", "median_throughput_gain_ci_high"] == pytest.approx(50.0)
    head = aggregate.headline_table(imp.reset_index()).iloc[0]
    assert head["up_to_throughput_gain_pct"] == pytest.approx(50.0) and head["vs_position_throughput"] == "left"
    assert head["up_to_delay_reduction_pct"] == pytest.approx(50.0) and head["vs_position_delay"] == "left"
    assert head["paper_throughput_gain_pct"] == 49.0 and head["paper_delay_reduction_pct"] == 50.0


def test_mean_and_median_differ_on_skewed_samples():
    runs = runs_frame({"optimal": ([100, 100, 400], [1, 1, 1]), "left": ([100, 100, 100], [1, 1, 1])})
    imp = aggregate.improvement_table(runs).iloc[0]
    assert imp["median_throughput_gain_pct"] == pytest.approx(0.0)
    assert imp["mean_throughput_gain_pct"] == pytest.approx(100.0)


def test_bootstrap_interval_covers_the_estimate_and_is_seeded():
    rng = np.random.default_rng(1)
    a, b = rng.normal(300, 20, 30), rng.normal(250, 20, 30)
    lo, hi = aggregate.bootstrap_ci(a, b, np.median, True, n_boot=4000, seed=3)
    point = 100 * (np.median(a) - np.median(b)) / np.median(b)
    assert lo < point < hi and 0 < hi - lo < 40
    assert (lo, hi) == aggregate.bootstrap_ci(a, b, np.median, True, n_boot=4000, seed=3)


def test_zero_reference_gives_nan_not_infinity():
    runs = runs_frame({"optimal": ([10, 10], [1, 1]), "left": ([0, 0], [0, 0])})
    imp = aggregate.improvement_table(runs).iloc[0]
    assert np.isnan(imp["median_throughput_gain_pct"]) and np.isnan(imp["median_delay_reduction_pct"])


def test_ecdf():
    x, p = ecdf(np.array([3.0, 1.0, 2.0, 2.0]))
    assert list(x) == [1, 2, 2, 3] and list(p) == [0.25, 0.5, 0.75, 1.0]


def test_markdown_table():
    md = aggregate.to_markdown(pd.DataFrame({"a": [1.234, float("nan")], "b": ["x", None]}))
    assert md.splitlines() == ["| a | b |", "|---|---|", "| 1.2 | x |", "| - | - |"]

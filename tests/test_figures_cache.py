"""Figures are drawn again only when what they are drawn from changes
(harness.figures.drawn_once): a resumed campaign with nothing new keeps them."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from harness import figures  # noqa: E402
from harness.figures import DRAWN_STAMP, drawn_once  # noqa: E402


def _drawer(out, calls):
    def draw():
        calls.append(1)
        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, len(calls)])
        return figures.plotstyle.save(fig, out / "curve")
    return draw


def test_unchanged_inputs_are_not_drawn_again(tmp_path):
    calls = []
    first = drawn_once(tmp_path, ["runs v1"], _drawer(tmp_path, calls))
    again = drawn_once(tmp_path, ["runs v1"], _drawer(tmp_path, calls))
    assert calls == [1] and again == first and all(p.is_file() for p in first)
    assert json.loads((tmp_path / DRAWN_STAMP).read_text())["files"] == ["curve.png", "curve.pdf"]


def test_changed_inputs_or_a_missing_file_are_drawn_again(tmp_path):
    calls = []
    drawn_once(tmp_path, ["runs v1"], _drawer(tmp_path, calls))
    drawn_once(tmp_path, ["runs v2"], _drawer(tmp_path, calls))
    assert len(calls) == 2
    (tmp_path / "curve.pdf").unlink()
    paths = drawn_once(tmp_path, ["runs v2"], _drawer(tmp_path, calls))
    assert len(calls) == 3 and all(p.is_file() for p in paths)
    (tmp_path / DRAWN_STAMP).write_text("{not json")
    drawn_once(tmp_path, ["runs v2"], _drawer(tmp_path, calls))
    assert len(calls) == 4, "a damaged stamp is not trusted"


def test_campaign_figures_through_the_cache(tmp_path):
    runs = pd.DataFrame({"position": ["optimal", "up"] * 2, "run": [1, 1, 2, 2],
                         "throughput_mbps": [10.0, 8.0, 11.0, 7.5],
                         "mean_delay_ms": [1.0, 2.0, 1.5, 2.5],
                         "scene": "s", "workload": "A", "radio": 0, "load_scale": 1.0,
                         "uav_x": 10.0, "uav_y": 20.0, "uav_z": 30.0, "uavs": 1,
                         "demand_ues": 2, "served_ues": 2, "jain_index": 0.9,
                         "min_satisfaction": 0.5})
    calls = []

    def draw():
        calls.append(1)
        return figures.campaign_figures(runs, tmp_path)

    first = drawn_once(tmp_path, [runs.to_csv()], draw)
    stamp_mtime = (tmp_path / DRAWN_STAMP).stat().st_mtime_ns
    png_mtime = first[0].stat().st_mtime_ns
    assert drawn_once(tmp_path, [runs.to_csv()], draw) == first and calls == [1]
    assert first[0].stat().st_mtime_ns == png_mtime
    assert (tmp_path / DRAWN_STAMP).stat().st_mtime_ns == stamp_mtime

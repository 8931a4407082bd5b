"""The airtime bench keeps going when a run fails, and says which runs it left out.

ns-3.37 aborts on rare specs ("Invalid WifiPhy state", deterministic for a seed), and
before this the first such run ended the whole 154-run bench with its results unwritten.
"""

import sys
from pathlib import Path

import pytest

from harness.ns3_install import installed_prefix

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))

import bench_airtime  # noqa: E402

pytestmark = pytest.mark.skipif(installed_prefix() is None, reason="ns-3 is not set up")


def _case(name: str, demands: dict) -> dict:
    scene = {"format": "vtopa-scene/1", "name": name, "buildings": [],
             "ues": [{"id": "U1", "position": [50.0, 30.0, 1.5]},
                     {"id": "U2", "position": [52.0, 30.0, 1.5]}],
             "venue": {"x": [0, 100], "y": [0, 100], "z": [0, 100]}}
    return {"set": "random", "scene": name, "doc": scene, "load": "unsaturated",
            "demands": demands, "positions": {"centroid": [50.0, 50.0, 15.0]}}


def test_a_failed_run_is_listed_and_the_others_are_kept(tmp_path):
    good = _case("good", {"U1": 5.0, "U2": 5.0})
    bad = _case("bad", {"U1": 5.0, "U9": 5.0})          # the run is refused: no UE U9
    partial = tmp_path / "airtime-ues.partial.csv"
    rows, failed = bench_airtime.run_all([good, bad], 0.4, 0.2, jobs=2, partial=partial)
    assert sorted(rows.ue) == ["U1", "U2"] and set(rows.scene) == {"good"}
    assert rows.measured_mbps.between(4.0, 6.0).all(), "a light demand is carried whole"
    assert list(failed.columns) == bench_airtime.FAILURE_COLUMNS
    assert len(failed) == 1
    f = failed.iloc[0]
    assert (f.scene, f.load, f.position, f.run) == ("bad", "unsaturated", "centroid", 1)
    assert "U9" in f.error
    lines = bench_airtime.failure_lines(failed, "airtime-failures.csv")
    assert "did not finish 1 run(s)" in lines[0] and "airtime-failures.csv" in lines[0]
    assert any("bad unsaturated `centroid` run 1 (0.2 s window)" in ln and "U9" in ln
               for ln in lines)


def test_a_bench_with_no_failure_says_so():
    import pandas as pd
    empty = pd.DataFrame(columns=bench_airtime.FAILURE_COLUMNS)
    assert bench_airtime.failure_lines(empty, "x.csv") == ["ns-3 finished every run.", ""]

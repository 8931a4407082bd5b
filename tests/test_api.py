"""The Python API (docs/api.md): harness.run on a tiny real campaign, harness.load
and to_xarray on what it stored and on the committed results, and ./vtopa export."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import harness
from harness.api import ResultsError
from simkit import REPO, building, scene

PORTO = REPO / "results" / "paper-porto"


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A campaign dict over a 3-UE scene: 2 workloads x 2 positions x 2 runs of 0.5 s
    (0.3 s warm-up), the second workload with a radio override, run with harness.run
    without figures (these tests read the tables and the stored runs)."""
    root = tmp_path_factory.mktemp("api")
    sc = scene([building("B1", [(20, 20), (35, 20), (35, 30), (20, 30)], 15.0)],
               {"UE1": (15, 25, 1.5), "UE2": (40, 35, 1.5), "UE3": (30, 10, 1.5)}, size=60.0, name="tiny")
    (root / "tiny.json").write_text(json.dumps(sc))
    campaign = {"format": "vtopa-campaign/1", "name": "api-tiny", "scenes": [str(root / "tiny.json")],
                "mcs": [[0, 0, 1]], "demands": [{"UE1": 20.0, "UE3": 10.0}],
                "positions": ["optimal", "up"], "runs": 2, "duration_s": 0.5, "warmup_s": 0.3,
                "radio": [{"tx_power_dbm": 18}]}
    out = root / "out"
    summary = harness.run(campaign, out=out, jobs=2, figures=False)
    return campaign, out, summary


@pytest.mark.ns3
def test_run_returns_the_summary_it_wrote(tiny_run):
    _, out, summary = tiny_run
    written = pd.read_csv(out / "tables" / "summary.csv")
    assert len(summary) == 4 and list(summary["position"]) == list(written["position"])
    assert not (out / "figures").exists(), "figures=False draws none"
    np.testing.assert_allclose(summary["median_throughput_mbps"], written["median_throughput_mbps"])


@pytest.mark.ns3
def test_load_has_the_parameters_results_and_metrics_of_every_run_and_ue(tiny_run):
    _, out, _ = tiny_run
    ues = harness.load(out)
    # mcs workload: 3 UEs send; demands workload: 2 (UE2 idle is not in the result)
    assert len(ues) == 2 * 2 * 3 + 2 * 2 * 2
    for col in ("scene", "workload", "workload_kind", "case", "load_scale", "radio", "radio.tx_power_dbm",
                "position", "run", "seed",
                "duration_s", "warmup_s", "uav_x", "uav_y", "uav_z", "ue", "demand_mbps", "ue_x",
                "throughput_mbps", "mean_delay_ms", "p95_delay_ms", "lost_packets", "queue_drops", "mcs",
                "snr_db", "los", "satisfaction", "served", "served_ues", "jain_index", "min_satisfaction",
                "aggregate_throughput_mbps", "phy.channel_width_mhz", "key"):
        assert col in ues.columns, col
    assert (ues["radio.tx_power_dbm"] == 18).all() and (ues["duration_s"] == 0.5).all()
    assert (ues["phy.tx_power_dbm"] == 18).all(), "phy.* is what the simulator set"
    assert set(ues["workload_kind"]) == {"mcs", "demands"} and ues["case"].isna().all()
    demands = ues[ues.workload == "demands-1"].set_index(["position", "run", "ue"])["demand_mbps"]
    assert set(demands.xs("UE1", level="ue")) == {20.0} and set(demands.xs("UE3", level="ue")) == {10.0}
    np.testing.assert_allclose(ues["satisfaction"], ues["throughput_mbps"] / ues["demand_mbps"])
    up = ues[ues.position == "up"]
    opt = ues[ues.position == "optimal"]
    assert (up["uav_z"].to_numpy() == opt["uav_z"].to_numpy() + 10).all()

    runs = harness.load(out, per="run")
    table = pd.read_csv(out / "tables" / "runs.csv")
    assert len(runs) == len(table) == 8
    merged = runs.merge(table, on=["key", "workload", "position", "run"], suffixes=("", "_csv"))
    assert len(merged) == 8
    for col in ("throughput_mbps", "served_ues", "jain_index", "min_satisfaction", "uav_z"):
        np.testing.assert_allclose(merged[col], merged[f"{col}_csv"], err_msg=col)


@pytest.mark.ns3
def test_to_xarray_is_indexed_by_the_sweep(tiny_run):
    pytest.importorskip("xarray")
    _, out, _ = tiny_run
    ds = harness.to_xarray(harness.load(out, per="run"))
    assert dict(ds.sizes) == {"scene": 1, "workload": 2, "radio": 1, "position": 2, "run": 2}
    thr = ds["throughput_mbps"].sel(workload="demands-1", position="up", run=2).item()
    runs = harness.load(out, per="run").set_index(["workload", "position", "run"])
    assert thr == runs.loc[("demands-1", "up", 2), "throughput_mbps"]
    per_ue = harness.to_xarray(harness.load(out))
    assert per_ue.sizes["ue"] == 3
    assert np.isnan(per_ue["throughput_mbps"].sel(workload="demands-1", ue="UE2")).all()


@pytest.mark.ns3
def test_rerun_of_the_same_campaign_reuses_every_run(tiny_run):
    campaign, out, summary = tiny_run
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    again = harness.run(campaign, out=out, figures=False)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")} == before
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs_executed"] == 0 and manifest["runs_reused"] == 8
    pd.testing.assert_frame_equal(again, summary)


@pytest.mark.ns3
@pytest.mark.parametrize("fmt, suffix", [("csv", ".csv"), ("parquet", ".parquet"), ("netcdf", ".nc")])
def test_export_writes_what_load_gives(tiny_run, tmp_path, fmt, suffix):
    _, out, _ = tiny_run
    target = tmp_path / f"results{suffix}"
    proc = subprocess.run([sys.executable, "-m", "harness.export", str(out), "--format", fmt, "-o", str(target)],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert str(target) in proc.stdout
    expected = harness.load(out)
    if fmt == "csv":
        got = pd.read_csv(target)
    elif fmt == "parquet":
        got = pd.read_parquet(target)
    else:
        import xarray as xr

        with xr.open_dataset(target, engine="scipy") as ds:
            got = ds["throughput_mbps"].to_dataframe().dropna().reset_index()
        assert len(got) == len(expected)
        np.testing.assert_allclose(np.sort(got["throughput_mbps"]), np.sort(expected["throughput_mbps"]))
        return
    assert list(got.columns) == list(expected.columns) and len(got) == len(expected)
    np.testing.assert_allclose(got["throughput_mbps"], expected["throughput_mbps"])


def committed_counts() -> tuple[int, int]:
    """(planned runs, distinct ns-3 runs) of the committed campaign, from its own
    files: tables/runs.csv and runs/ (the numbers change when it is made again)."""
    return (len(pd.read_csv(PORTO / "tables" / "runs.csv")),
            len(list((PORTO / "runs").glob("*.json"))))


def test_load_of_the_committed_campaign_matches_its_tables():
    runs = harness.load(PORTO, per="run")
    table = pd.read_csv(PORTO / "tables" / "runs.csv")
    planned, distinct = committed_counts()
    # coinciding positions (if the campaign has any) share a run
    assert planned >= distinct > 100
    assert len(runs) == len(table) == planned and runs["key"].nunique() == distinct
    merged = runs.merge(table, on=["key", "workload", "position", "run"], suffixes=("", "_csv"))
    assert len(merged) == planned, "every position of tables/runs.csv, coinciding ones included"
    for col in ("throughput_mbps", "jain_index", "served_ues", "load_scale"):
        np.testing.assert_allclose(merged[col], merged[f"{col}_csv"], err_msg=col)
    ues = harness.load(PORTO)
    assert len(ues) == len(pd.read_csv(PORTO / "tables" / "ues.csv")) == planned * 8
    assert list(runs["workload"].unique()) == ["A", "B", "C", "A-x0.1", "A-x0.25", "A-x0.5", "A-x0.75"]
    assert set(runs.loc[runs.workload.str.startswith("A"), "case"]) == {"A"}


def test_load_names_a_directory_that_is_not_a_campaigns(tmp_path):
    with pytest.raises(ResultsError, match=str(tmp_path)):
        harness.load(tmp_path)
    with pytest.raises(ValueError, match="per='runs'"):
        harness.load(PORTO, per="runs")
    proc = subprocess.run([sys.executable, "-m", "harness.export", str(tmp_path)],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and "no runs/ folder" in proc.stderr


def test_load_skips_a_damaged_result_without_touching_it(tmp_path):
    import shutil

    copy = tmp_path / "porto"
    shutil.copytree(PORTO / "specs", copy / "specs")
    shutil.copytree(PORTO / "runs", copy / "runs")
    victim = sorted((copy / "runs").glob("*.json"))[0]
    victim.write_text(victim.read_text().replace('"throughput_mbps": ', '"throughput_mbps": 1', 1))
    with pytest.warns(UserWarning, match="checksum"):
        runs = harness.load(copy, per="run")
    assert victim.stem not in set(runs["key"]) and runs["key"].nunique() == committed_counts()[1] - 1
    assert victim.is_file(), "the loader only reads"


def test_to_xarray_without_xarray_says_how_to_install_it():
    code = ("import sys; sys.modules['xarray'] = None\n"
            "import harness\n"
            "try:\n    harness.to_xarray(harness.load('results/paper-porto', per='run'))\n"
            "except ImportError as e:\n    print(e)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert "pip install xarray" in proc.stdout, proc.stdout + proc.stderr

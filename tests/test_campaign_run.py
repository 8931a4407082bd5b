"""Campaigns end to end with real ns-3 runs of tiny duration: every artefact,
resume after a kill, and the Dask executor, each against the same reference
campaign (a failing run, the input flags and --from-images: test_campaign_inputs.py,
so that the two files can run on two workers)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from campaignkit import numbers, run_cli, tiny_campaigns
from simkit import REPO

pytestmark = pytest.mark.ns3


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A small scene with its cases file, and a campaign over it."""
    return tiny_campaigns(tmp_path_factory.mktemp("tiny"))


@pytest.fixture(scope="module")
def reference(tiny, tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    proc = run_cli(str(tiny("smoke")), "--out", str(out), "--jobs", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, proc


def test_smoke_campaign_writes_every_artefact(reference):
    out, proc = reference
    assert len(list((out / "runs").glob("*.json"))) == 2 * 3 * 2
    assert len(list((out / "specs").glob("*.json"))) == 12
    for table in ("runs.csv", "ues.csv", "summary.csv", "improvement.csv", "improvement.md", "headline.csv",
                  "prediction.csv", "prediction.md", "results.md"):
        assert (out / "tables" / table).stat().st_size > 0, table
    for workload in ("T", "U"):
        for figure in ("throughput-ccdf", "delay-cdf", "service", "per-ue"):
            for suffix in (".png", ".pdf"):
                assert (out / "figures" / f"tiny-{workload}-{figure}{suffix}").stat().st_size > 1000
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs_total"] == 12 and manifest["runs_executed"] == 12 and manifest["runs_reused"] == 0
    assert manifest["ns3"]["version"].startswith("3.")
    # The commit git itself gives for this clone; none outside a git checkout (a copy of
    # the files, an unpacked archive), which is what the manifest must then say, not fail.
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True)
    assert manifest["git"]["commit"] == (head.stdout.strip() if head.returncode == 0 else None)
    assert set(manifest["optimiser"]) == {"tiny/T/radio0", "tiny/U/radio0"}
    assert manifest["campaign"]["runs"] == 2
    ues = pd.read_csv(out / "tables" / "ues.csv")
    assert set(ues["ue"]) == {"UE1", "UE2", "UE3"} and len(ues[ues.workload == "U"]) == 2 * 3 * 2
    prediction = pd.read_csv(out / "tables" / "prediction.csv")
    assert {"predicted_mbps", "measured_mbps"} <= set(prediction.columns)
    assert prediction["measured_mbps"].notna().all()
    imp = pd.read_csv(out / "tables" / "improvement.csv")
    assert set(imp["position"]) == {"left", "up"}
    assert "largest median gains" in proc.stdout and "runs: 12 in the campaign" in proc.stdout
    runs = pd.read_csv(out / "tables" / "runs.csv")
    service = ["served_ues", "jain_index", "min_satisfaction"]
    assert {"load_scale", "p50_delay_ms", "p95_delay_ms", "queue_drops", *service} <= set(runs.columns)
    assert (runs["load_scale"] == 1.0).all() and runs["served_ues"].between(0, 3).all()
    assert runs["jain_index"].between(0, 1).all()
    summary = pd.read_csv(out / "tables" / "summary.csv")
    assert {"load_scale", "served_ues_min", *service} <= set(summary.columns)
    assert {"served_ues_reference", "served_ues_other", "jain_index_reference", "jain_index_other"} <= set(imp.columns)
    headline = pd.read_csv(out / "tables" / "headline.csv")
    assert {"served_ues_reference", "up_to_throughput_gain_same_service_pct",
            "vs_position_throughput_same_service", "up_to_delay_reduction_same_service_pct"} <= set(headline.columns)
    assert "same service" in proc.stdout


def test_rerun_reuses_everything(reference, tiny):
    out, _ = reference
    proc = run_cli(str(tiny("smoke")), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs_executed"] == 0 and manifest["runs_reused"] == 12
    assert len(manifest["invocations"]) == 2


def test_stale_runs_are_reported_and_pruned_only_on_request(reference, tiny, tmp_path):
    """Dropping a position leaves its stored runs: counted, and removed with --prune
    (--force: the directory holds the campaign with every position)."""
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference[0], out)
    proc = run_cli(str(tiny("smoke")), "--out", str(out), "--positions", "optimal,left", "--force", "--no-figures")
    assert proc.returncode == 0, proc.stderr
    assert "4 stored runs" in proc.stdout and "--prune removes them" in proc.stdout
    assert len(list((out / "runs").glob("*.json"))) == 12
    proc = run_cli(str(tiny("smoke")), "--out", str(out), "--positions", "optimal,left", "--prune", "--force",
                   "--no-figures")
    assert proc.returncode == 0, proc.stderr
    assert "pruned 4 stored runs" in proc.stdout and "8 reused, 0 executed" in proc.stdout
    assert len(list((out / "runs").glob("*.json"))) == 8
    assert len(list((out / "specs").glob("*.json"))) == 8


def test_killed_campaign_resumes_without_redoing_finished_runs(reference, tiny, tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, str(REPO / "run_experiments.py"), "--no-progress", str(tiny("smoke")),
                             "--out", str(out), "--jobs", "1"], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "runs").glob("*.json"))) < 3:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    assert 3 <= len(done) < 12, "the kill must land part-way through"
    resumed = run_cli(str(tiny("smoke")), "--out", str(out), "--no-figures")
    assert resumed.returncode == 0, resumed.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs_executed"] == 12 - len(done) and manifest["runs_reused"] == len(done)
    for name, mtime in done.items():
        assert (out / "runs" / name).stat().st_mtime_ns == mtime, "a finished run was redone"
    pd.testing.assert_frame_equal(numbers(out), numbers(reference[0]))


def test_dask_local_cluster_gives_the_same_numbers(reference, tiny, tmp_path):
    """One use case of the smoke campaign (6 of its 12 runs: every position, both
    runs) on a LocalCluster of 2 workers: the same numbers as the local executor's."""
    out = tmp_path / "dask"
    proc = run_cli(str(tiny("smoke")), "--out", str(out), "--cases", "U", "--executor", "dask",
                   "--scheduler", "local:2", "--no-figures")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["invocations"][-1]["executor"]["executor"] == "dask"
    assert manifest["invocations"][-1]["executor"]["workers"] == 2
    assert manifest["runs_executed"] == 6
    # --no-figures: the tables and the report, no figures (drawing them is most of the CPU time
    # of this campaign; the reference campaign's are checked above)
    assert not (out / "figures").exists() and (out / "report" / "index.html").is_file()
    assert "figures not drawn (--no-figures)" in proc.stdout
    local = numbers(reference[0])
    pd.testing.assert_frame_equal(numbers(out), local[local.workload == "U"].reset_index(drop=True))

"""Campaigns end to end with real ns-3 runs of tiny duration: every artefact,
resume after a kill, a failing run, and the Dask executor."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from simkit import REPO, building, scene

pytestmark = pytest.mark.ns3

NUMBERS = ["throughput_mbps", "mean_delay_ms", "tx_packets", "rx_packets", "lost_packets", "events"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A small scene with its cases file, and a campaign over it."""
    root = tmp_path_factory.mktemp("tiny")
    sc = scene([building("B1", [(20, 20), (35, 20), (35, 30), (27, 30), (27, 40), (20, 40)], 15.0)],
               {"UE1": (15, 25, 1.5), "UE2": (40, 35, 1.5), "UE3": (30, 10, 1.5)}, size=60.0, name="tiny")
    (root / "tiny.json").write_text(json.dumps(sc))
    (root / "cases.json").write_text(json.dumps({
        "format": "vtopa-cases/1",
        "cases": {"T": {"mcs": {"UE1": 0, "UE2": 0, "UE3": 1}}, "U": {"demands_mbps": {"UE1": 20.0, "UE3": 30.0}}},
    }))

    def campaign(name: str, **extra) -> Path:
        body = {"format": "vtopa-campaign/1", "name": name, "scenes": ["tiny.json"], "cases": ["T", "U"],
                "positions": ["optimal", "left", "up"], "runs": 2, "duration_s": 1.3, "warmup_s": 1.0}
        body.update(extra)
        path = root / f"{name}.json"
        path.write_text(json.dumps(body))
        return path

    return campaign


def run_cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "run_experiments.py"), "--no-progress", *args],
                          capture_output=True, text=True, cwd=REPO, **kw)


def numbers(out: Path) -> pd.DataFrame:
    runs = pd.read_csv(out / "tables" / "runs.csv")
    return runs.sort_values(["workload", "position", "run"])[["workload", "position", "run", *NUMBERS]].reset_index(drop=True)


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
    proc = run_cli(str(tiny("smoke")), "--out", str(out), "--positions", "optimal,left", "--force")
    assert proc.returncode == 0, proc.stderr
    assert "4 stored runs" in proc.stdout and "--prune removes them" in proc.stdout
    assert len(list((out / "runs").glob("*.json"))) == 12
    proc = run_cli(str(tiny("smoke")), "--out", str(out), "--positions", "optimal,left", "--prune", "--force")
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
    resumed = run_cli(str(tiny("smoke")), "--out", str(out))
    assert resumed.returncode == 0, resumed.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs_executed"] == 12 - len(done) and manifest["runs_reused"] == len(done)
    for name, mtime in done.items():
        assert (out / "runs" / name).stat().st_mtime_ns == mtime, "a finished run was redone"
    pd.testing.assert_frame_equal(numbers(out), numbers(reference[0]))


def test_a_failing_run_is_recorded_and_the_others_finish(tiny, tmp_path):
    out = tmp_path / "failing"
    path = tiny("failing", cases=["T"], positions=["optimal"],
                radio=[{}, {"channel_number": 42}])  # the scenario rejects the second variant (ns-3's
    # channel table: 42 is an 80 MHz channel, not 160 MHz); a variant outside the run schema
    # (channel_width_mhz 33) is refused when the campaign is read (test_hardening.py)
    proc = run_cli(str(path), "--out", str(out))
    assert proc.returncode == 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs_total"] == 4 and manifest["runs_failed"] == 2
    assert len(list((out / "runs").glob("*.json"))) == 2
    failures = [json.loads(p.read_text()) for p in (out / "failures").glob("*.json")]
    assert len(failures) == 2
    for failure in failures:
        assert failure["attempts"] == 2 and "radio.channel_number" in failure["stderr"]
    assert "FAILED T/optimal/run" in proc.stdout


def test_dask_local_cluster_gives_the_same_numbers(reference, tiny, tmp_path):
    """One use case of the smoke campaign (6 of its 12 runs: every position, both
    runs) on a LocalCluster of 2 workers: the same numbers as the local executor's."""
    out = tmp_path / "dask"
    proc = run_cli(str(tiny("smoke")), "--out", str(out), "--cases", "U", "--executor", "dask",
                   "--scheduler", "local:2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["invocations"][-1]["executor"]["executor"] == "dask"
    assert manifest["invocations"][-1]["executor"]["workers"] == 2
    assert manifest["runs_executed"] == 6
    local = numbers(reference[0])
    pd.testing.assert_frame_equal(numbers(out), local[local.workload == "U"].reset_index(drop=True))


def test_from_images_runs_images_to_scene_to_optimiser_to_ns3(tmp_path):
    views = tmp_path / "views"
    render = subprocess.run([sys.executable, "-m", "vision", "render", str(REPO / "scenes" / "porto.json"),
                             "-o", str(views), "--seed", "1"], capture_output=True, text=True, cwd=REPO)
    assert render.returncode == 0, render.stderr
    out = tmp_path / "from-images"
    proc = run_cli("--from-images", str(views), "--positions", "optimal", "--runs", "1",
                   "--duration", "1.2", "--out", str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    scene = json.loads((out / "scene-from-images.json").read_text())
    assert len(scene["buildings"]) == 3 and len(scene["ues"]) >= 6
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["campaign"]["scenes"] == [str(out / "scene-from-images.json")]
    assert manifest["runs_executed"] == 1
    result = json.loads(next((out / "runs").glob("*.json")).read_text())
    assert len(result["ues"]) == len(scene["ues"])


def test_from_images_of_a_folder_without_views_is_a_clear_error(tmp_path):
    proc = run_cli("--from-images", str(tmp_path), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "views.json" in proc.stderr


def test_demands_flag_and_load_scales_reach_the_simulator(tiny, tmp_path):
    out = tmp_path / "scaled"
    path = tiny("scaled", positions=["optimal"], runs=1, load_scales=[0.5, 1.0])
    proc = run_cli(str(path), "--demands", "5,-,10", "--out", str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    runs = pd.read_csv(out / "tables" / "runs.csv").set_index("workload")
    assert sorted(runs.index) == ["demands-5-0-10-x0.5", "demands-5-0-10-x1"]
    assert runs.loc["demands-5-0-10-x0.5", "load_scale"] == 0.5
    assert runs.loc["demands-5-0-10-x0.5", "offered_mbps"] == pytest.approx(7.5)
    assert runs.loc["demands-5-0-10-x1", "offered_mbps"] == pytest.approx(15.0)
    assert (runs["demand_ues"] == 2).all()
    ues = pd.read_csv(out / "tables" / "ues.csv")
    assert set(ues["ue"]) == {"UE1", "UE3"}

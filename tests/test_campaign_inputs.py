"""Campaigns end to end with real ns-3 runs of tiny duration, without the
reference campaign of test_campaign_run.py: a failing run is recorded and the
others finish, --demands and load_scales reach the simulator, and --from-images
goes from images to scene to optimiser to ns-3."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from campaignkit import run_cli, tiny_campaigns
from simkit import REPO

pytestmark = pytest.mark.ns3


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A small scene with its cases file, and a campaign over it."""
    return tiny_campaigns(tmp_path_factory.mktemp("tiny"))


def test_a_failing_run_is_recorded_and_the_others_finish(tiny, tmp_path):
    out = tmp_path / "failing"
    path = tiny("failing", cases=["T"], positions=["optimal"],
                radio=[{}, {"channel_number": 42}])  # the scenario rejects the second variant (ns-3's
    # channel table: 42 is an 80 MHz channel, not 160 MHz); a variant outside the run schema
    # (channel_width_mhz 33) is refused when the campaign is read (test_hardening.py)
    proc = run_cli(str(path), "--out", str(out), "--no-figures")
    assert proc.returncode == 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs_total"] == 4 and manifest["runs_failed"] == 2
    assert len(list((out / "runs").glob("*.json"))) == 2
    failures = [json.loads(p.read_text()) for p in (out / "failures").glob("*.json")]
    assert len(failures) == 2
    for failure in failures:
        assert failure["attempts"] == 2 and "radio.channel_number" in failure["stderr"]
    assert "FAILED T/optimal/run" in proc.stdout


def test_from_images_runs_images_to_scene_to_optimiser_to_ns3(tmp_path):
    views = tmp_path / "views"
    render = subprocess.run([sys.executable, "-m", "vision", "render", str(REPO / "scenes" / "porto.json"),
                             "-o", str(views), "--seed", "1"], capture_output=True, text=True, cwd=REPO)
    assert render.returncode == 0, render.stderr
    out = tmp_path / "from-images"
    proc = run_cli("--from-images", str(views), "--positions", "optimal", "--runs", "1",
                   "--duration", "0.5", "--warmup", "0.3", "--out", str(out), "--no-figures")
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
    # the load sweep's figure, from the campaign's own tables and offsets (this test draws figures)
    assert (out / "figures" / "tiny-demands-5-0-10-load-sweep.png").stat().st_size > 1000

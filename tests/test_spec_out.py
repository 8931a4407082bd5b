"""``./vtopa optimize --spec-out``: the optimiser's answer as a run spec that
``./vtopa simulate`` runs as it is (issue 11: "simulate of that placement
serves every UE in ns-3").  The spec is built from the placement and checked
as the simulator checks it; one real ns-3 run of porto case C with two UAVs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from simkit import REPO

PORTO = REPO / "scenes" / "porto.json"


def optimize(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "optimizer", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=600)


def test_single_uav_spec_has_the_placement_position(tmp_path):
    out = tmp_path / "a.json"
    r = optimize(str(PORTO), "--case", "A", "--json", "--spec-out", str(out),
                 "--duration", "2", "--warmup", "0.5")
    assert r.returncode == 0, r.stderr
    placement = json.loads(r.stdout)
    spec = json.loads(out.read_text())
    assert spec["format"] == "vtopa-run/1"
    assert spec["uav"] == placement["position"] and "uavs" not in spec
    assert spec["demands_mbps"] == {u["id"]: u["demand_mbps"] for u in placement["ues"]}
    assert (spec["duration_s"], spec["warmup_s"]) == (2.0, 0.5)
    assert spec["scene"] == json.loads(PORTO.read_text())


def test_bad_spec_options_are_refused_and_nothing_is_written(tmp_path):
    out = tmp_path / "bad.json"
    r = optimize(str(PORTO), "--case", "A", "--spec-out", str(out), "--duration", "1", "--warmup", "1")
    assert r.returncode == 2 and "--duration 1 must be greater than --warmup 1" in r.stderr
    assert not out.exists()
    r = optimize(str(PORTO), "--case", "A", "--spec-out", str(out), "--duration", "-3")
    assert r.returncode == 2 and "--duration" in r.stderr and not out.exists()


@pytest.mark.ns3
def test_case_c_with_two_uavs_serves_every_ue_in_ns3(tmp_path):
    out = tmp_path / "c.json"
    r = optimize(str(PORTO), "--case", "C", "--uavs", "auto", "--json", "--spec-out", str(out),
                 "--duration", "0.6", "--warmup", "0.3")
    assert r.returncode == 0, r.stderr
    placement = json.loads(r.stdout)
    spec = json.loads(out.read_text())
    assert len(placement["uavs"]) >= 2
    assert spec["uavs"] == [{"position": u["position"], "channel": u["channel"], "ues": u["ues"]}
                            for u in placement["uavs"]]
    result_path = tmp_path / "c.result.json"
    sim = subprocess.run([str(REPO / "vtopa"), "simulate", str(out), "-o", str(result_path), "-q",
                          "--no-progress"], cwd=REPO, capture_output=True, text=True, timeout=900)
    assert sim.returncode == 0, sim.stderr
    result = json.loads(result_path.read_text())
    assigned = {ue: k for k, u in enumerate(placement["uavs"]) for ue in u["ues"]}
    for ue in result["ues"]:
        assert ue["uav"] == assigned[ue["id"]], ue  # associated with its own UAV
        assert ue["throughput_mbps"] >= 0.1 * ue["offered_mbps"], ue  # served
    assert {u["channel_number"] for u in result["uavs"]} == {u["channel"] for u in placement["uavs"]}

"""harness.mac_counters: ns-3's own per-station MAC counters of a real (short) run."""

import json
import subprocess
import sys

import pytest

from harness.ns3_install import installed_prefix

pytestmark = pytest.mark.skipif(installed_prefix() is None, reason="ns-3 is not set up")

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


def _spec(tmp_path, n=2):
    """n saturated UEs (demand far above what the channel carries) 2 m apart, 25 m
    from the UAV, no buildings."""
    ues = [{"id": f"U{i + 1}", "position": [50.0 + 2.0 * i, 30.0, 1.5]} for i in range(n)]
    scene = {"format": "vtopa-scene/1", "name": "mac-counters", "buildings": [], "ues": ues,
             "venue": {"x": [0, 100], "y": [0, 100], "z": [0, 100]}}
    spec = {"format": "vtopa-run/1", "scene": scene, "uav": [50.0, 50.0, 15.0],
            "demands_mbps": {u["id"]: 2000.0 for u in ues}, "run": 1,
            "duration_s": 0.5, "warmup_s": 0.2}
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    return path


def test_saturated_stations_send_full_ampdus_and_a_bar_after_each_missed_blockack(tmp_path):
    from harness.mac_counters import mac_counters
    table, failures = mac_counters(_spec(tmp_path))
    ue = table[table.role == "ue"]
    assert sorted(ue.id) == ["U1", "U2"]
    assert (ue.data_psdus > 10).all()
    # 65 535-byte A-MPDUs of 1 500-byte packets: at most 44 MPDUs, and full at saturation
    assert ue.mpdus_per_psdu.between(40.0, 44.0).all()
    # ns-3 sends a BlockAckRequest in an access of its own after a missed BlockAck;
    # the window's edges can cut one pair per station
    assert ((ue.bar_psdus - ue.response_timeouts).abs() <= 1).all()
    # the UAV answers every access that reached it (BlockAcks), and sends beacons too
    uav = table[table.role == "uav"].iloc[0]
    answered = int((ue.data_psdus + ue.bar_psdus - ue.response_timeouts).sum())
    assert uav.other_psdus >= answered - len(ue)
    assert uav.data_psdus == 0
    assert all(v > 0 for v in failures.values())


def test_a_missing_spec_is_named_with_exit_2(tmp_path):
    missing = tmp_path / "nope.json"
    p = subprocess.run([sys.executable, "-m", "harness.mac_counters", str(missing)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "nope.json" in p.stderr

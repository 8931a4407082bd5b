"""Every kind of bad run spec is rejected before simulating, with a message
that names the file and the field: by ``simulate`` (harness/runspec.py, before
ns-3 starts) and by the scenario program itself (run-spec.cc, the second line
of defence), both from the same schema files, so each case runs both ways."""

from __future__ import annotations

import copy
import json

import pytest

from simkit import REPO, building, cli_simulate, run_program, scene, spec

pytestmark = pytest.mark.ns3

GOOD_SCENE = scene(
    [building("B1", [(10, 10), (30, 10), (30, 25), (10, 25)], 18.0)],
    {"UE1": (45, 12.5, 1.5), "UE2": (50, 50, 1.5)},
)
GOOD = spec(GOOD_SCENE, (40, 40, 30), {"UE1": 58.5, "UE2": 58.5}, duration=1.2, warmup=1.0)


def mutate(fn):
    doc = copy.deepcopy(GOOD)
    fn(doc)
    return doc


def set_footprint(doc, footprint, height=18.0):
    doc["scene"]["buildings"][0] = building("B1", footprint, height)


CASES = {
    "missing-uav": (lambda d: d.pop("uav"), ["uav", "missing"]),
    "missing-scene-ues": (lambda d: d["scene"].pop("ues"), ["ues: missing", "required: format, venue, buildings, ues"]),
    "mistyped-duration": (lambda d: d.update(duration_s="ten"), ["duration_s", "expected a number"]),
    "demands-a-list": (lambda d: d.update(demands_mbps=[58.5, 58.5]), ["demands_mbps", "expected an object"]),
    "mistyped-uav": (lambda d: d.update(uav=[40, 40]), ["uav", "3 numbers"]),
    "unknown-format": (lambda d: d.update(format="vtopa-run/9"), ["format", "vtopa-run/9", "vtopa-run/1"]),
    "unknown-scene-format": (lambda d: d["scene"].update(format="scene/0"), ["format: unknown format 'scene/0'"]),
    "unknown-field": (lambda d: d.update(warmup=1.0), ["warmup", "unknown field"]),
    "non-closed-footprint": (lambda d: set_footprint(d, [(10, 10), (30, 10), (30, 25), (10, 25), (10, 10)]),
                             ["B1", "bottom_corners", "last vertex"]),
    "degenerate-footprint": (lambda d: set_footprint(d, [(10, 10), (20, 10), (30, 10)]),
                             ["B1", "bottom_corners"]),
    "self-intersecting-footprint": (lambda d: set_footprint(d, [(10, 10), (30, 25), (30, 10), (10, 25)]),
                                    ["B1", "bottom_corners", "self-intersecting"]),
    "too-few-vertices": (lambda d: set_footprint(d, [(10, 10), (30, 10)]), ["B1", "at least 3"]),
    "top-bottom-disagree": (lambda d: d["scene"]["buildings"][0]["top_corners"][2].__setitem__(2, 12.0),
                            ["B1", "top_corners[2]", "same z"]),
    "zero-height": (lambda d: set_footprint(d, [(10, 10), (30, 10), (30, 25), (10, 25)], 0.0), ["B1", "height"]),
    "ue-inside-building": (lambda d: d["scene"]["ues"][1].update(position=[20, 20, 1.5]),
                           ["ues[1]", "UE2", "inside building 'B1'"]),
    "uav-inside-building": (lambda d: d.update(uav=[20, 20, 10]), ["uav", "inside building 'B1'"]),
    "ue-height-zero": (lambda d: d["scene"]["ues"][0].update(position=[45, 12.5, 0]),
                       ["ues[0]", "UE1", "position[2]: z 0 is not above the ground; give the antenna height"]),
    "unknown-ue-in-demands": (lambda d: d["demands_mbps"].update(UE9=10), ["demands_mbps.UE9", "unknown UE", "UE1, UE2"]),
    "ue-outside-venue": (lambda d: d["scene"]["ues"][0].update(position=[145, 12.5, 1.5]), ["UE1", "outside the venue"]),
    "duplicate-ue-id": (lambda d: d["scene"]["ues"][1].update(id="UE1"), ["ues[1]", "duplicates the id of", "ues[0]", "a unique id"]),
    "unknown-radio-key": (lambda d: d.update(radio={"tx_power": 10}), ["radio.tx_power", "unknown field", "known fields here", "tx_power_dbm"]),
    "warmup-not-before-end": (lambda d: d.update(warmup_s=5.0), ["duration_s", "warmup_s"]),
    "tc-queue-zero": (lambda d: d.update(radio={"tc_queue_max_packets": 0}),
                      ["radio.tc_queue_max_packets", "integer in [1, 1000000]", "10240"]),
    "tc-queue-huge": (lambda d: d.update(radio={"tc_queue_max_packets": 1e30}),
                      ["radio.tc_queue_max_packets", "is 1e+30", "integer in [1, 1000000]"]),
    "mac-queue-fraction": (lambda d: d.update(radio={"mac_queue_max_packets": 2.5}),
                           ["radio.mac_queue_max_packets", "expected an integer"]),
    "mac-queue-wraps": (lambda d: d.update(radio={"mac_queue_max_packets": 4294967297}),
                        ["radio.mac_queue_max_packets", "integer in [1, 1000000]"]),
    "mac-queue-string": (lambda d: d.update(radio={"mac_queue_max_packets": "500p"}),
                         ["radio.mac_queue_max_packets", "expected a number"]),
    "mac-delay-zero": (lambda d: d.update(radio={"mac_queue_max_delay_ms": 0}),
                       ["radio.mac_queue_max_delay_ms", "> 0", "500"]),
    "mac-delay-negative": (lambda d: d.update(radio={"mac_queue_max_delay_ms": -5}),
                           ["radio.mac_queue_max_delay_ms", "> 0"]),
    # Numeric ranges (issue 14).
    "uav-outside-venue": (lambda d: d.update(uav=[40, 40, 150]), ["uav", "outside the scene's venue", "z [0, 100]"]),
    "uav-outside-venue-xy": (lambda d: d.update(uav=[-5, 40, 30]), ["uav", "outside the scene's venue"]),
    "demand-negative": (lambda d: d["demands_mbps"].update(UE1=-1), ["demands_mbps.UE1", "or 0"]),
    "demand-too-large": (lambda d: d["demands_mbps"].update(UE1=20000), ["demands_mbps.UE1", "10000"]),
    "demand-too-small": (lambda d: d["demands_mbps"].update(UE1=1e-300), ["demands_mbps.UE1", "0.001"]),
    "duration-too-long": (lambda d: d.update(duration_s=7200), ["duration_s", "3600"]),
    "duration-negative": (lambda d: d.update(duration_s=-1, warmup_s=0), ["duration_s", "> 0"]),
    "warmup-negative": (lambda d: d.update(warmup_s=-0.5), ["warmup_s", "in [0, 3600]"]),
    "channel-wraps-around": (lambda d: d.update(radio={"channel_number": 65536 + 50}),
                             ["radio.channel_number", "[1, 255]"]),
    "channel-huge": (lambda d: d.update(radio={"channel_number": 1e300}), ["radio.channel_number", "is 1e+300", "integer in [1, 255]"]),
    "channel-not-of-the-width": (lambda d: d.update(radio={"channel_number": 42}),
                                 ["radio.channel_number", "not a 5 GHz 160 MHz channel", "50, 114, 163"]),
    "width-without-its-channel": (lambda d: d.update(radio={"channel_width_mhz": 80}),
                                  ["radio.channel_width_mhz", "channel 50", "42, 58"]),
    "channel-of-2.4-ghz": (lambda d: d.update(radio={"channel_number": 6, "channel_width_mhz": 20}),
                           ["radio.channel_number", "36, 40"]),
    "tx-power-out-of-range": (lambda d: d.update(radio={"tx_power_dbm": 80}), ["radio.tx_power_dbm", "[-50, 50]"]),
    "gain-out-of-range": (lambda d: d.update(radio={"rx_gain_dbi": -400}), ["radio.rx_gain_dbi", "[-50, 50]"]),
    "noise-figure-negative": (lambda d: d.update(radio={"rx_noise_figure_db": -3}),
                              ["radio.rx_noise_figure_db", "[0, 50]"]),
    "frequency-not-the-channels": (lambda d: d.update(radio={"frequency_hz": 2.4e9}),
                                   ["radio.frequency_hz", "centre of channel 50", "5250 MHz"]),
    "frequency-of-another-channel": (lambda d: d.update(radio={"frequency_hz": 5.57e9}),
                                     ["radio.frequency_hz", "5250 MHz"]),
    "station-manager-unknown": (lambda d: d.update(radio={"station_manager": "ns3::NoSuchWifiManager"}),
                                ["radio.station_manager", "must be one of", "ns3::IdealWifiManager"]),
    "station-manager-not-a-manager": (lambda d: d.update(radio={"station_manager": "ns3::YansWifiPhy"}),
                                      ["radio.station_manager", "must be one of"]),
    "station-manager-abstract": (lambda d: d.update(radio={"station_manager": "ns3::WifiRemoteStationManager"}),
                                 ["radio.station_manager", "must be one of"]),
    "station-manager-without-vht": (lambda d: d.update(radio={"station_manager": "ns3::ArfWifiManager"}),
                                    ["radio.station_manager", "802.11ac"]),
    "rooftop-zero": (lambda d: d.update(radio={"rooftop_level_m": 0}), ["radio.rooftop_level_m", "> 0"]),
    "street-width-zero": (lambda d: d.update(radio={"street_width_m": 0}), ["radio.street_width_m", "> 0"]),
    "orientation-out-of-range": (lambda d: d.update(radio={"street_orientation_deg": 120}),
                                 ["radio.street_orientation_deg", "[0, 90]"]),
    "packet-size-wraps-around": (lambda d: d.update(radio={"packet_size_bytes": 4294967296 + 1400}),
                                 ["radio.packet_size_bytes", "[12, 65000]"]),
}


#: Cases only the scenario program can check (ns-3's channel table).
NS3_ONLY = ("channel-not-of", "width-without", "channel-of-2.4", "frequency-")


@pytest.mark.parametrize("reader", ["simulate", "program"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_spec_is_rejected_with_file_and_field(tmp_path, scenario, case, reader):
    fn, needles = CASES[case]
    spec_path = tmp_path / "bad.json"
    spec_path.write_text(json.dumps(mutate(fn)))
    out = tmp_path / "out.json"
    proc = cli_simulate(spec_path, out) if reader == "simulate" else run_program(scenario, spec_path, out)
    assert proc.returncode == 2, proc.stderr
    assert str(spec_path) in proc.stderr
    for needle in needles:
        assert needle in proc.stderr, (needle, proc.stderr)
    assert not out.exists(), "a rejected spec must not leave a result"
    if reader == "simulate" and not case.startswith(NS3_ONLY):
        assert "vtopa-scenario" not in proc.stderr, "refused in Python, before ns-3 starts"


@pytest.mark.parametrize("literal", ["NaN", "Infinity"])
def test_non_finite_numbers_are_rejected(tmp_path, literal):
    text = json.dumps(GOOD).replace('"uav": [40.0, 40.0, 30.0]', f'"uav": [40.0, {literal}, 30.0]')
    assert literal in text
    spec_path = tmp_path / "nan.json"
    spec_path.write_text(text)
    proc = cli_simulate(spec_path, tmp_path / "out.json")
    assert proc.returncode == 2
    assert str(spec_path) in proc.stderr and "finite" in proc.stderr


def test_overflowing_number_is_not_finite(tmp_path):
    text = json.dumps(GOOD).replace('"duration_s": 1.2', '"duration_s": 1e999')
    spec_path = tmp_path / "inf.json"
    spec_path.write_text(text)
    proc = cli_simulate(spec_path, tmp_path / "out.json")
    assert proc.returncode == 2 and "duration_s" in proc.stderr and "finite" in proc.stderr


def test_errors_in_a_scene_file_name_the_scene_file(tmp_path):
    bad_scene = copy.deepcopy(GOOD_SCENE)
    bad_scene["ues"][0]["position"][2] = -1.0
    (tmp_path / "scene.json").write_text(json.dumps(bad_scene))
    doc = dict(copy.deepcopy(GOOD), scene="scene.json")
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(json.dumps(doc))
    proc = cli_simulate(spec_path, tmp_path / "out.json")
    assert proc.returncode == 2
    assert str(tmp_path / "scene.json") in proc.stderr and "UE1" in proc.stderr


def test_missing_scene_file_is_named(tmp_path):
    doc = dict(copy.deepcopy(GOOD), scene="nowhere.json")
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(json.dumps(doc))
    proc = cli_simulate(spec_path, tmp_path / "out.json")
    assert proc.returncode == 2 and "nowhere.json: cannot read the scene file: No such file" in proc.stderr


def test_a_valid_channel_moves_the_propagation_frequency_with_it(tmp_path):
    """The loss model runs at the channel's centre; frequency_hz may only repeat it."""
    from simkit import simulate

    radio = {"channel_number": 114, "frequency_hz": 5.57e9, "station_manager": "ns3::MinstrelHtWifiManager"}
    result = simulate(tmp_path, dict(copy.deepcopy(GOOD), duration_s=1.05, radio=radio))
    assert result["phy"]["channel_number"] == 114 and result["phy"]["frequency_mhz"] == 5570
    assert result["propagation"]["frequency_hz"] == 5.57e9
    assert result["phy"]["station_manager"] == "ns3::MinstrelHtWifiManager"


def test_an_ns3_fault_is_said_to_be_ns3s_and_leaves_no_result(tmp_path):
    """A spec ns-3.37 cannot simulate (std::bad_alloc in its BlockAck code, run 2 of an
    airtime-bench position, tests/data/ns3-fault-ampdu.json): the run fails in about
    a second, writes no result, and the message keeps ns-3's text and says that the
    spec was accepted and what avoids the fault."""
    from harness.simulate import SimulationError, run_simulation
    spec = REPO / "tests" / "data" / "ns3-fault-ampdu.json"
    out = tmp_path / "result.json"
    with pytest.raises(SimulationError) as info:
        run_simulation(spec, out, timeout=600)
    message = str(info.value)
    assert "std::bad_alloc" in message and "ns-3 failed while simulating" in message
    assert "another run number" in message and str(spec) in message
    assert info.value.returncode == 1 and not out.exists()

"""Regression tests of issue 14 that run the scenario program: paths with
spaces (defect 8), children that die with a killed runner and temporary
directories cleaned at the next start (defect 7), result file modes and
timeout messages (defects 9 and 10)."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from simkit import REPO, building, cli_simulate, scene, spec

pytestmark = pytest.mark.ns3

SCENE = scene([building("B1", [(20, 20), (35, 20), (35, 30), (20, 30)], 15.0)],
              {"UE1": (10, 10, 1.5), "UE2": (45, 40, 1.5)}, size=60.0, name="tiny")


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


def test_simulate_a_spec_in_a_directory_with_spaces(tmp_path):
    """The issue's reproducer: simulate "dir with spaces/spec.json", the scene
    given by a relative path with a space, and a TMPDIR with a space."""
    folder = tmp_path / "dir with spaces"
    folder.mkdir()
    (folder / "my scene.json").write_text(json.dumps(SCENE))
    doc = spec("my scene.json", [30, 10, 30], {"UE1": 5.0, "UE2": 5.0}, duration=1.2, warmup=1.0)
    path = folder / "spec.json"
    path.write_text(json.dumps(doc))
    out = folder / "result file.json"
    tmpdir = tmp_path / "tmp with space"
    tmpdir.mkdir()
    proc = subprocess.run([sys.executable, "-m", "harness", "simulate", str(path), "-o", str(out), "-q"],
                          capture_output=True, text=True, cwd=REPO, env={**os.environ, "TMPDIR": str(tmpdir)})
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert result["format"] == "vtopa-result/1" and result["spec"] == str(path)
    assert result["scene"] == str(folder / "my scene.json")
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~_umask()
    assert list(tmpdir.iterdir()) == [], "the work directory is removed"


def test_errors_name_the_users_spec_not_the_staged_copy(tmp_path):
    folder = tmp_path / "a b"
    folder.mkdir()
    doc = spec(SCENE, [30, 10, 30], {"UE9": 5.0}, duration=1.2, warmup=1.0)
    path = folder / "bad spec.json"
    path.write_text(json.dumps(doc))
    proc = cli_simulate(path, folder / "out.json")
    assert proc.returncode == 2
    assert f"{path}: demands_mbps.UE9" in proc.stderr, proc.stderr


def test_timeout_message_names_the_run_not_a_deleted_file():
    from harness.executors import execute_spec

    key, result, error, _ = execute_spec("0123456789abcdef0123",
                                         spec(SCENE, [30, 10, 30], {"UE1": 50.0}, duration=60.0), timeout=0.5)
    assert result is None
    assert error["message"] == "run 0123456789abcdef0123: the simulation exceeded its time limit of 0.5 s"


def _children_named(parent: int, name: str) -> list[int]:
    """Pids of the processes whose parent is ``parent`` and whose command names ``name``."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == parent and name in (d / "cmdline").read_bytes().decode(errors="replace"):
                out.append(int(d.name))
        except (OSError, IndexError, ValueError):
            continue
    return out


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_kill_9_of_the_runner_leaves_no_scenario_and_no_temp_dir(tmp_path):
    (tmp_path / "tiny.json").write_text(json.dumps(SCENE))
    (tmp_path / "c.json").write_text(json.dumps({
        "format": "vtopa-campaign/1", "name": "kill", "scenes": ["tiny.json"], "demands": [{"UE1": 50.0, "UE2": 50.0}],
        "positions": [{"name": "a", "at": [30, 10, 30]}, {"name": "b", "at": [30, 45, 30]}],
        "runs": 2, "duration_s": 120.0, "warmup_s": 1.0}))
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    env = {**os.environ, "TMPDIR": str(tmpdir)}
    runner = subprocess.Popen([sys.executable, str(REPO / "run_experiments.py"), str(tmp_path / "c.json"),
                               "--out", str(tmp_path / "out"), "--jobs", "2", "--no-progress"],
                              cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        children: list[int] = []
        while time.time() < deadline and len(children) < 2:
            time.sleep(0.2)
            children = _children_named(runner.pid, "vtopa-scenario")
        assert children, "the runner started no scenario program"
        assert len(list(tmpdir.glob(f"vtopa-*-{runner.pid}-*"))) >= 1
        runner.send_signal(signal.SIGKILL)
        runner.wait()
        deadline = time.time() + 10
        while time.time() < deadline and any(_alive(c) for c in children):
            time.sleep(0.1)
        assert not any(_alive(c) for c in children), "vtopa-scenario outlived its runner"
        history = json.loads((tmp_path / "out" / "manifest.json").read_text())["invocations"]
        assert history[-1]["status"] == "running", "the killed invocation is in the history"
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()
    from harness.children import clean_stale_work_dirs

    left = list(tmpdir.glob(f"vtopa-*-{runner.pid}-*"))
    assert left, "a killed runner cannot remove its temporary directories"
    assert sorted(clean_stale_work_dirs(tmpdir)) == sorted(left)
    assert not list(tmpdir.glob("vtopa-*"))


def test_simulate_refuses_a_scene_beyond_the_limits_before_starting(tmp_path):
    """The issue's reproducer: a spec with 10^5 buildings (loader and simulator)."""
    many = dict(SCENE, buildings=[building(f"B{i}", [(1 + (i % 50), 1), (1.5 + (i % 50), 1), (1.5 + (i % 50), 1.5)], 3.0)
                                  for i in range(100000)])
    path = tmp_path / "big.json"
    path.write_text(json.dumps(spec(many, [30, 10, 30], {"UE1": 5.0}, duration=1.2, warmup=1.0)))
    proc = cli_simulate(path, tmp_path / "out.json")
    assert proc.returncode == 2
    assert f"{path}: scene: buildings: has 100000 buildings; at most 2000" in proc.stderr


# -- issue 14, item 4: the reproducers' classes with other inputs, in both readers --------------

def _doc(**radio) -> dict:
    return spec(json.loads(json.dumps(SCENE)), [30, 10, 30], {"UE1": 5.0}, duration=0.06, warmup=0.05,
                **({"radio": radio} if radio else {}))


def _text(doc) -> str:
    return json.dumps(doc)


def _with(path: tuple, value) -> str:
    doc = _doc()
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return _text(doc)


def _deep(n: int) -> list:
    out: list = []
    for _ in range(n):
        out = [out]
    return out


#: name -> (spec text, scene file text or None, what both messages must hold).
VARIANTS = {
    # duplicate keys: which value counts would be up to the reader
    "duplicate-key-top": ('{"uav": [30, 10, 30], ' + _text(_doc())[1:], None, ["uav: duplicated key"]),
    "duplicate-key-radio": (_text(_doc(tx_power_dbm=10)).replace('"tx_power_dbm": 10',
                                                                  '"tx_power_dbm": 10, "tx_power_dbm": 20'),
                            None, ["tx_power_dbm: duplicated key"]),
    # NaN, Infinity and overflowing numbers, even where any value is allowed
    "nan-in-metadata": (_text(dict(_doc(), metadata={"x": 1})).replace('"x": 1', '"x": NaN'), None, ["NaN"]),
    "infinity-in-note": (_text(dict(_doc(), note=1)).replace('"note": 1', '"note": -Infinity'), None,
                         ["Infinity"]),
    "overflow-in-metadata": (_text(dict(_doc(), metadata={"x": 1})).replace('"x": 1', '"x": 1e999'), None,
                             ["beyond the double range"]),
    # booleans and strings as numbers
    "boolean-run": (_with(("run",), True), None, ["run: expected a number, got a boolean true"]),
    "boolean-coordinate": (_with(("uav",), [True, 10, 30]), None, ["uav[0]: expected a number, got a boolean"]),
    "boolean-demand": (_with(("demands_mbps", "UE1"), False), None, ["demands_mbps.UE1: expected a number"]),
    "string-guard-interval": (_text(_doc(guard_interval_ns="800")), None,
                              ["radio.guard_interval_ns: expected a number, got a string"]),
    "boolean-queue": (_text(_doc(mac_queue_max_packets=True)), None, ["radio.mac_queue_max_packets: expected a number"]),
    # negative zero and huge numbers
    "negative-zero-height": (_with(("uav",), [30, 10, -0.0]), None, ["uav[2]", "> 0"]),
    "negative-zero-run": (_text(_doc()).replace('"run": 1', '"run": -0'), None,
                          ["run: is 0; the ns-3 run number must be an integer in [1, 4294967295]"]),
    "huge-run": (_text(_doc()).replace('"run": 1', '"run": 18446744073709551617'), None,
                 ["run: is ", "must be an integer in [1, 4294967295]"]),
    "huge-coordinate": (_with(("uav",), [1e308, 10, 30]), None, ["uav[0]: is 1e+308", "in [-1e+06, 1e+06]"]),
    "huge-seed-fraction": (_with(("seed",), 4294967295.5), None, ["seed: expected an integer"]),
    "huge-venue": (_with(("scene", "venue", "x"), [0, 1e308]), None, ["venue.x", "too large"]),
    "venue-above-ground": (_with(("scene", "venue", "z"), [5, 100]), None, ["venue.z", "above the ground"]),
    # empty lists and ids, duplicates, UEs on walls
    "empty-ues": (_with(("scene", "ues"), []), None, ["ues", "non-empty list of UEs"]),
    "empty-uav": (_with(("uav",), []), None, ["uav: expected a list of 3 numbers"]),
    "empty-footprint": (_with(("scene", "buildings", 0), {"id": "B1", "bottom_corners": [], "top_corners": []}),
                        None, ["B1", "at least 3"]),
    "empty-ue-id": (_with(("scene", "ues", 0, "id"), ""), None, ["ues[0]", '"id" must be a non-empty string']),
    "duplicate-building-id": (_with(("scene", "buildings"), [building("B1", [(20, 20), (35, 20), (35, 30)], 15.0),
                                                             building("B1", [(40, 40), (50, 40), (50, 50)], 9.0)]),
                              None, ["buildings[1]", "duplicates the id of", "buildings[0]"]),
    "ue-on-a-wall": (_with(("scene", "ues", 1, "position"), [20, 25, 1.5]), None,
                     ["UE2", "on the wall of building 'B1'"]),
    "scene-name-number": (_with(("scene", "name"), 5), None, ["name: expected a string"]),
    "scene-note-number": (_with(("scene", "note"), 5), None, ["note: expected a string"]),
    # typos at every level of a scene file
    "typo-in-a-scene-file": (_with(("scene",), "scene.json"), _text(dict(SCENE, buidlings=[])),
                             ["scene.json", "buidlings: unknown field"]),
    "typo-in-a-building": (_with(("scene", "buildings", 0, "heigth_m"), 3), None, ["heigth_m: unknown field"]),
    "typo-in-the-venue": (_with(("scene", "venue", "zz"), [0, 1]), None, ["venue.zz: unknown field"]),
    "scene-file-not-an-object": (_with(("scene",), "scene.json"), "[1, 2]",
                                 ["scene.json", "top level", "expected a JSON object"]),
    # paths: devices, directories, absolute and relative tricks, no file at all
    "scene-is-a-device": (_with(("scene",), "/dev/zero"), None, ["/dev/zero", "is not a regular file"]),
    "scene-is-a-directory": (_with(("scene",), "."), None, ["is a directory"]),
    "scene-absolute-missing": (_with(("scene",), "/abs/dir/ABS"), None, ["/abs/dir/ABS", "cannot read the scene file"]),
    "scene-relative-escape": (_with(("scene",), "x/../../../../elsewhere/CASE"), None,
                              ["elsewhere/CASE", "cannot read the scene file"]),
    # characters that would break the one-line message or reorder a terminal's text
    "line-separator-in-a-value": (_text(_doc(city_size="A\u0085B")), None, ["radio.city_size", "A\\u0085B"]),
    "bidi-mark-in-a-key": (_text(_doc(**{"x\u202e": 1})), None, ["radio.x\\u202e: unknown field"]),
    "lone-surrogate-in-an-id": (_with(("scene", "ues", 0, "id"), "\ud800"), None, ["surrogate"]),
    # ns-3 attributes out of their checkers' range (setting one aborts the program)
    "street-width-beyond-ns3": (_text(_doc(street_width_m=1500)), None, ["radio.street_width_m", "at most 1000"]),
    "derived-street-width-beyond-ns3": (
        _with(("scene",), scene([building("B1", [(10, 10), (20, 10), (20, 20)], 15.0),
                                 building("B2", [(2000, 10), (2010, 10), (2010, 20)], 15.0)],
                                {"UE1": (30, 30, 1.5)}, size=3000.0)), None,
        ["radio.street_width_m", "not set, and the scene's buildings give", "set radio.street_width_m"]),
    # nesting, and loads beyond the time and memory bounds
    "deep-nesting": (_with(("metadata",), _deep(100)), None, ["nested more than 64 levels"]),
    "packet-rate": (_text(dict(_doc(packet_size_bytes=12), demands_mbps={"UE1": 10000})), None,
                    ["demands_mbps.UE1", "more than 1e+06 packets per second"]),
    "packets-per-run": (_text(dict(_doc(), duration_s=3600, demands_mbps={"UE1": 10000})), None,
                        ["duration_s", "more than 2e+08 packets in a run"]),
    "queued-bytes": (_text(dict(_doc(tc_queue_max_packets=1000000, mac_queue_max_packets=1000000,
                                     packet_size_bytes=65000), demands_mbps={"UE1": 5, "UE2": 5})), None,
                     ["radio.tc_queue_max_packets", "queues can hold"]),
}


def _program(path: Path) -> subprocess.CompletedProcess:
    from harness.simulate import find_scenario

    return subprocess.run([str(find_scenario()), f"--spec={path.name}", "--result=result.json"], cwd=path.parent,
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)


@pytest.mark.parametrize("reader", ["python", "program"])
@pytest.mark.parametrize("case", sorted(VARIANTS))
def test_each_class_of_bad_input_is_refused_by_both_readers(tmp_path, case, reader):
    from harness.runspec import SpecError, check_spec

    text, scene_text, needles = VARIANTS[case]
    path = tmp_path / "spec.json"
    path.write_text(text)
    if scene_text is not None:
        (tmp_path / "scene.json").write_text(scene_text)
    if reader == "python":
        with pytest.raises(SpecError) as err:
            check_spec(path)
        message = str(err.value)
        assert message.startswith(f"{path}: "), message
    else:
        proc = _program(path)
        assert proc.returncode == 2, proc.stderr
        message = proc.stderr.strip()
        assert len(message.splitlines()) == 1 and message.startswith("vtopa-scenario: error: "), message
        assert not (tmp_path / "result.json").exists()
    for needle in needles:
        assert needle in message, (needle, message)


def test_the_same_inputs_are_valid_in_both_readers(tmp_path):
    """A byte-order mark, negative zero where 0 is allowed (a warm-up, an idle UE)
    and integers written as floats are accepted by both, with the same meaning."""
    from harness.runspec import check_spec

    doc = dict(_doc(packet_size_bytes=1.4e3, channel_number=50.0), run=2.0, warmup_s=-0.0,
               demands_mbps={"UE1": 5.0, "UE2": -0.0})
    path = tmp_path / "spec.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(doc).encode())
    assert check_spec(path)["run"] == 2.0
    proc = _program(path)
    assert proc.returncode == 0, proc.stderr
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["run"] == 2 and result["warmup_s"] == 0 and result["idle_ues"] == ["UE2"]
    assert [u["id"] for u in result["ues"]] == ["UE1"] and result["phy"]["channel_number"] == 50


def test_a_parse_error_near_a_huge_token_gives_a_short_message(tmp_path):
    """Found by the scenario fuzz: nlohmann quotes the token it last read, and a
    10 000-character key made a 6 000-character message."""
    path = tmp_path / "spec.json"
    path.write_bytes(b'{"' + b"x" * 10000 + b'\xff": 1}')
    proc = _program(path)
    assert proc.returncode == 2 and "not valid JSON" in proc.stderr
    assert len(proc.stderr) < 1000

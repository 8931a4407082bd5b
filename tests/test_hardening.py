"""Regression tests of issue 14 (hardening), pure Python: each reproducer of the
issue gives a clear error naming the file, the field and the fix, or the
correct result, in bounded time.  The ns-3 parts are in test_hardening_ns3.py."""

from __future__ import annotations

import copy
import json
import os
import stat
import time
from pathlib import Path

import numpy as np
import pytest

from harness.campaign import CampaignError, parse_campaign
from harness.store import ResultStore, StoreError, checksum, inside, write_json_atomic
from scenes import SCENES_DIR, SceneError, load_cases, load_scene
from scenes.names import check_name, name_problem, slug

PORTO = json.loads((SCENES_DIR / "porto.json").read_text())


def porto(**changes) -> dict:
    doc = copy.deepcopy(PORTO)
    doc.update(changes)
    return doc


def campaign(tmp_path: Path, **fields) -> dict:
    """A campaign dict over a copy of porto in tmp_path."""
    (tmp_path / "porto.json").write_text(json.dumps(fields.pop("scene", PORTO)))
    (tmp_path / "cases.json").write_text((SCENES_DIR / "cases.json").read_text())
    body = {"format": "vtopa-campaign/1", "name": "t", "scenes": ["porto.json"], "cases": ["A"],
            "positions": [{"name": "fixed", "at": [50, 50, 40]}], "runs": 1, "duration_s": 1.5,
            "warmup_s": 1.0}
    body.update(fields)
    return body


# -- defect 1: nothing is written outside the output directory ---------------

@pytest.mark.parametrize("bad", ["..", ".", ".hidden", "a/b", "/abs/dir/ABS", "x/../../../../elsewhere/CASE",
                                 "", "a b", "a\x00b", "é", "x" * 101])
def test_unsafe_names_are_refused_with_the_fix(bad):
    assert name_problem(bad) is not None
    with pytest.raises(ValueError, match="letters, digits"):
        check_name(bad, "f.json: name")


@pytest.mark.parametrize("good", ["paper-porto", "A", "mcs-00001111", "x0.25", "a+b_c.d"])
def test_safe_names_pass_and_slug_is_identity(good):
    assert check_name(good, "n") == good and slug(good) == good


@pytest.mark.parametrize("label", ["/abs/dir/ABS", "x/../../../../elsewhere/CASE", "..", "porto block", ""])
def test_slug_maps_any_label_to_one_safe_distinct_name(label):
    s = slug(label)
    assert name_problem(s) is None and "/" not in s
    assert slug(label + "!") != s


def test_campaign_name_dotdot_is_refused(tmp_path):
    with pytest.raises(CampaignError, match=r"c\.yaml: name: '\.\.' starts with a dot"):
        parse_campaign(campaign(tmp_path, name=".."), "c.yaml", tmp_path)


def test_case_and_position_names_with_slashes_are_refused(tmp_path):
    with pytest.raises(CampaignError, match=r"cases\[0\]"):
        parse_campaign(campaign(tmp_path, cases=["x/../../../../elsewhere/CASE"]), "c.yaml", tmp_path)
    with pytest.raises(CampaignError, match=r"positions\[0\]\.name"):
        parse_campaign(campaign(tmp_path, positions=[{"name": "../up", "at": [50, 50, 40]}]),
                       "c.yaml", tmp_path)


def test_cases_file_refuses_a_case_name_with_a_path(tmp_path):
    f = tmp_path / "cases.json"
    f.write_text(json.dumps({"format": "vtopa-cases/1",
                             "cases": {"x/../../../../elsewhere/CASE": {"mcs": {"UE1": 0}}}}))
    with pytest.raises(SceneError, match=rf"{f}: cases: case name .*letters, digits"):
        load_cases(f)


def test_writer_refuses_a_path_outside_the_output_directory(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(StoreError, match="outside the output directory"):
        write_json_atomic(out / "placements" / "/abs/dir/ABS-A.json", {}, root=out)
    with pytest.raises(StoreError, match="outside the output directory"):
        inside(out, out / "placements" / ".." / ".." / "x.json")
    assert list(tmp_path.iterdir()) == [out]


def test_scene_named_by_an_absolute_path_plans_inside_out(tmp_path):
    """The issue's reproducer: scene name "/abs/dir/ABS" wrote /abs/dir/ABS-A.json."""
    from harness.plan import make_plan

    c = parse_campaign(campaign(tmp_path, scene=porto(name=str(tmp_path / "abs" / "ABS"))), "c.yaml", tmp_path)
    plan = make_plan(c, "sim")
    label = plan.groups[0].scene
    assert name_problem(label) is None and label.startswith("-") is False
    assert {r.scene for r in plan.runs} == {label}


# -- defect 5: unknown and missing fields, as the C++ reader ------------------

def test_buidlings_typo_is_refused_with_file_field_and_fix(tmp_path):
    doc = porto()
    doc["buidlings"] = doc.pop("buildings")
    f = tmp_path / "typo.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(SceneError) as err:
        load_scene(f)
    msg = str(err.value)
    assert msg.startswith(f"{f}: buidlings: unknown field (a typo of 'buildings'?)")
    assert "fix the name or remove it" in msg


def test_missing_buildings_is_refused_as_the_simulator_does():
    doc = porto()
    del doc["buildings"]
    with pytest.raises(SceneError, match="<scene>: buildings: missing; add this field"):
        load_scene(doc)
    assert load_scene(porto(buildings=[])).buildings == []


@pytest.mark.parametrize("level,mutate,field", [
    ("building", lambda d: d["buildings"][1].update(top_corner=[]), r"buildings\[1\] \(id 'B2'\): top_corner"),
    ("building", lambda d: d["buildings"][0].pop("top_corners"), r"buildings\[0\] \(id 'B1'\): top_corners"),
    ("ue", lambda d: d["ues"][2].update(postion=[1, 2, 3]), r"ues\[2\] \(id 'UE3'\): postion: unknown"),
    ("ue", lambda d: d["ues"][0].pop("position"), r"ues\[0\] \(id 'UE1'\): position: missing"),
    ("venue", lambda d: d["venue"].update(w=[0, 1]), r"venue\.w: unknown field"),
    ("venue", lambda d: d["venue"].pop("z"), r"venue\.z: missing"),
])
def test_unknown_and_missing_fields_at_every_level(level, mutate, field):
    doc = porto()
    mutate(doc)
    with pytest.raises(SceneError, match=field):
        load_scene(doc)


def test_the_schema_is_one_data_file_with_the_cpp_required_fields():
    from scenes.loader import FIELDS, SCHEMA_PATH

    schema = json.loads(SCHEMA_PATH.read_text())
    assert schema["fields"] == FIELDS
    assert FIELDS["scene"]["required"] == ["format", "venue", "buildings", "ues"]
    cpp = (SCENES_DIR.parent / "ns3-scripts" / "scenario" / "run-spec.cc").read_text()
    for level, fields in (("scene", ["venue", "buildings", "ues"]), ("building", ["id", "bottom_corners", "top_corners"]),
                          ("ue", ["id", "position"])):
        for f in fields:
            assert f in FIELDS[level]["required"] and f'"{f}"' in cpp


def test_vision_extras_are_known_fields():
    from vision.testscenes import small_scene

    doc = small_scene()
    doc["extraction"] = {"tool": "x"}
    doc["buildings"][0].update(stereo_height_m=12.1, height_method="edges", height_std_m=None,
                               height_per_view_m=[12.0])
    doc["ues"][0].update(confidence=0.9, views=3)
    assert load_scene(doc).extra == {"extraction": {"tool": "x"}}


# -- defect 10: messages, not tracebacks --------------------------------------

def test_non_utf8_scene_names_the_file(tmp_path):
    f = tmp_path / "bad.json"
    f.write_bytes(json.dumps(PORTO).encode().replace(b"porto-block", b"porto-\xff\xfe"))
    with pytest.raises(SceneError, match=rf"{f}: byte \d+: not UTF-8 text .*save the file as UTF-8"):
        load_scene(f)


def test_non_utf8_cases_file_names_the_file(tmp_path):
    f = tmp_path / "cases.json"
    f.write_bytes(b'{"format": "vtopa-cases/1", "cases": {"\xff": {}}}')
    with pytest.raises(SceneError, match=rf"{f}: byte \d+: not UTF-8"):
        load_cases(f)


def test_deeply_nested_scene_is_a_message(tmp_path):
    f = tmp_path / "deep.json"
    f.write_text('{"format": "vtopa-scene/1", "note": ' + "[" * 100000 + "]" * 100000 + "}")
    with pytest.raises(SceneError, match=rf"{f}: nested too deeply"):
        load_scene(f)
    f.write_text(json.dumps(porto(extraction=json.loads("[" * 200 + "]" * 200))))
    with pytest.raises(SceneError, match="nested more than 64 levels"):
        load_scene(f)


def test_huge_venue_is_a_message():
    with pytest.raises(SceneError, match=r"venue\.x: \[0, 1e\+308\] is too large.*docs/limits.md"):
        load_scene(porto(venue={"x": [0, 1e308], "y": [0, 100], "z": [0, 100]}))


def test_collinear_footprint_has_no_area():
    doc = porto()
    line = [[0, 0], [10, 0], [20, 0], [5, 0]]
    doc["buildings"][0]["bottom_corners"] = [[x, y, 0] for x, y in line]
    doc["buildings"][0]["top_corners"] = [[x, y, 24] for x, y in line]
    with pytest.raises(SceneError, match="has no area"):
        load_scene(doc)


def test_bowtie_is_still_self_intersecting():
    doc = porto()
    bow = [[0, 0], [10, 10], [10, 0], [0, 10]]
    doc["buildings"][2]["bottom_corners"] = [[x, y, 0] for x, y in bow]
    doc["buildings"][2]["top_corners"] = [[x, y, 12] for x, y in bow]
    with pytest.raises(SceneError, match="self-intersecting"):
        load_scene(doc)


def test_directory_as_scene_is_a_message(tmp_path):
    with pytest.raises(SceneError, match=rf"{tmp_path}: is a directory"):
        load_scene(tmp_path)


def test_positions_empty_is_refused(tmp_path):
    with pytest.raises(CampaignError, match=r"positions: .*no position"):
        parse_campaign(campaign(tmp_path, positions=[]), "c.yaml", tmp_path)


# -- defect 2: limits (docs/limits.md) ------------------------------------------

def _many_buildings(n: int, k: int = 4) -> dict:
    """n small k-gons on a grid in a 10 km venue, one UE."""
    side = int(np.ceil(np.sqrt(n)))
    th = np.linspace(0, 2 * np.pi, k, endpoint=False)
    blds = []
    for i in range(n):
        cx, cy = 10 + 20 * (i % side), 10 + 20 * (i // side)
        fp = np.c_[cx + 5 * np.cos(th), cy + 5 * np.sin(th)].round(6)
        blds.append({"id": f"B{i}", "bottom_corners": [[x, y, 0] for x, y in fp.tolist()],
                     "top_corners": [[x, y, 10] for x, y in fp.tolist()]})
    return {"format": "vtopa-scene/1", "name": "many", "venue": {"x": [0, 10000], "y": [0, 10000], "z": [0, 100]},
            "buildings": blds, "ues": [{"id": f"UE{j}", "position": [1 + j * 0.1, 1, 1.5]} for j in range(256)]}


def test_too_many_buildings_fails_fast():
    doc = _many_buildings(2001)
    with pytest.raises(SceneError, match=r"buildings: has 2001 buildings; at most 2000.*docs/limits.md"):
        load_scene(doc)


def test_scene_at_the_limits_loads_in_bounded_time():
    doc = _many_buildings(2000, 8)
    assert len(load_scene(doc).buildings) == 2000


def test_footprint_vertex_limit_and_check_time():
    th = np.linspace(0, 2 * np.pi, 256, endpoint=False)
    fp = np.c_[60 + 8 * np.cos(th), 30 + 8 * np.sin(th)].tolist()
    doc = porto(buildings=[{"id": "R", "bottom_corners": [[x, y, 0] for x, y in fp],
                            "top_corners": [[x, y, 10] for x, y in fp]}])
    load_scene(doc)
    th = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    fp = np.c_[60 + 8 * np.cos(th), 30 + 8 * np.sin(th)].tolist()
    doc["buildings"][0] = {"id": "R", "bottom_corners": [[x, y, 0] for x, y in fp],
                           "top_corners": [[x, y, 10] for x, y in fp]}
    with pytest.raises(SceneError, match=r"bottom_corners: has 2000 vertices; at most 256"):
        load_scene(doc)


def test_too_many_ues():
    doc = porto(ues=[{"id": f"U{i}", "position": [1 + (i % 90), 1 + 0.01 * i, 1.5]} for i in range(100000)])
    with pytest.raises(SceneError, match=r"ues: has 100000 UEs; at most 256"):
        load_scene(doc)


@pytest.mark.parametrize("demand", [1e12, 1e-300, 0, -1, 10000.5, float("nan")])
def test_demand_out_of_range_in_cases(demand):
    s = load_scene(PORTO)
    with pytest.raises(SceneError, match=r"demands_mbps\.UE1: .* is not a rate in \[0.001, 10000\] Mbit/s"):
        load_cases({"format": "vtopa-cases/1", "cases": {"X": {"demands_mbps": {"UE1": demand}}}}, s)


def test_huge_and_tiny_demands_are_refused_in_campaign(tmp_path):
    from harness.plan import make_plan

    for v in (1e12, 1e-300):
        body = campaign(tmp_path, demands=[{"UE1": v}])
        del body["cases"]
        with pytest.raises(CampaignError, match=r"demands_mbps\.UE1: .* is not a rate in \[0.001, 10000\]"):
            make_plan(parse_campaign(body, "c.yaml", tmp_path), "sim")


@pytest.mark.parametrize("runs,match", [(10**9, r"runs: must be <= 10000"), (10001, r"runs: must be <= 10000")])
def test_runs_limit(tmp_path, runs, match):
    with pytest.raises(CampaignError, match=match):
        parse_campaign(campaign(tmp_path, runs=runs), "c.yaml", tmp_path)


def test_total_runs_limit(tmp_path):
    body = campaign(tmp_path, runs=10000, positions=[{"name": f"p{i}", "at": [50, 50, 40]} for i in range(101)])
    with pytest.raises(CampaignError, match=r"runs: .*1010000 runs in all; at most 1000000"):
        parse_campaign(body, "c.yaml", tmp_path)


# -- defect 6: the store heals --------------------------------------------------

def fake_result(spec: dict) -> dict:
    """A vtopa-result/1 shaped like the scenario program's, without ns-3."""
    ues = [{"id": u, "los": True, "distance_m": 10.0, "offered_mbps": d, "throughput_mbps": d * 0.9,
            "mean_delay_ms": 1.0, "tx_packets": 10, "rx_packets": 9, "lost_packets": 1,
            "path_loss_db": 80.0, "snr_db": 30.0, "mcs": 5} for u, d in spec["demands_mbps"].items()]
    agg = {"throughput_mbps": sum(u["throughput_mbps"] for u in ues), "offered_mbps": 1.0,
           "mean_delay_ms": 1.0, "tx_packets": 10, "rx_packets": 9, "lost_packets": 1}
    return {"format": "vtopa-result/1", "uav": spec["uav"], "run": spec["run"], "ues": ues,
            "aggregate": agg, "ns3_version": "fake", "wall_seconds": 0.0, "events": 1}


class FakeExecutor:
    """Runs nothing: returns fake results, and counts what it was asked to run."""

    name = "fake"

    def __init__(self):
        self.executed: list[str] = []

    def run(self, tasks, timeout):
        for key, spec in tasks:
            self.executed.append(key)
            yield key, fake_result(spec), None, 0.0

    def describe(self):
        return {"executor": self.name}

    def close(self):
        pass


@pytest.fixture(autouse=True)
def _no_figures(monkeypatch):
    """Figures cost seconds per campaign and are not what these tests check."""
    import harness.figures

    monkeypatch.setattr(harness.figures, "campaign_figures", lambda *a, **k: [])


def run_fake(tmp_path: Path, out: Path, **fields):
    from harness.runner import run_campaign

    c = parse_campaign(campaign(tmp_path, runs=2, **fields), "c.yaml", tmp_path)
    ex = FakeExecutor()
    notes: list[str] = []
    report = run_campaign(c, out, ex, show_progress=False, log=notes.append, command=["test"])
    return report, ex, notes


def test_result_carries_a_checksum_of_key_and_content(tmp_path):
    out = tmp_path / "out"
    report, ex, _ = run_fake(tmp_path, out)
    assert report.runs_executed == 2 and len(ex.executed) == 2
    for key in ex.executed:
        data = json.loads((out / "runs" / f"{key}.json").read_text())
        assert data["checksum"] == checksum(key, data)
        assert ResultStore(out).load_result(key).get("checksum") is None
        assert stat.S_IMODE((out / "runs" / f"{key}.json").stat().st_mode) == 0o666 & ~_umask()


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


@pytest.mark.parametrize("damage", ["truncated", "invalid", "empty-object", "wrong-format", "symlink",
                                    "edited", "not-utf8", "directory", "swapped-key"])
def test_damaged_result_is_quarantined_and_rerun(tmp_path, damage):
    out = tmp_path / "out"
    _, ex, _ = run_fake(tmp_path, out)
    key, other = ex.executed
    path = out / "runs" / f"{key}.json"
    text = path.read_text()
    if damage == "truncated":
        path.write_text(text[: len(text) // 2])
    elif damage == "invalid":
        path.write_text("{not json")
    elif damage == "empty-object":
        path.write_text("{}")
    elif damage == "wrong-format":
        path.write_text(text.replace("vtopa-result/1", "vtopa-result/9"))
    elif damage == "symlink":
        path.unlink()
        path.symlink_to(out / "runs" / f"{other}.json")
    elif damage == "edited":
        data = json.loads(text)
        data["aggregate"]["throughput_mbps"] *= 2
        path.write_text(json.dumps(data))
    elif damage == "not-utf8":
        path.write_bytes(b"\xff\xfe" + text.encode())
    elif damage == "directory":
        path.unlink()
        path.mkdir()
    elif damage == "swapped-key":
        path.write_text((out / "runs" / f"{other}.json").read_text())
    report, ex2, notes = run_fake(tmp_path, out)
    assert ex2.executed == [key]
    assert report.runs_reused == 1 and report.runs_executed == 1
    assert any("moved to" in n and str(path) in n for n in notes), notes
    assert len(list((out / "quarantine").iterdir())) == 1
    data = json.loads(path.read_text())
    assert data["checksum"] == checksum(key, data)


def test_result_without_checksum_from_an_older_store_is_still_read(tmp_path):
    out = tmp_path / "out"
    _, ex, _ = run_fake(tmp_path, out)
    path = out / "runs" / f"{ex.executed[0]}.json"
    data = json.loads(path.read_text())
    del data["checksum"]
    path.write_text(json.dumps(data))
    _, ex2, _ = run_fake(tmp_path, out)
    assert ex2.executed == []


def test_corrupt_manifest_and_failure_record_do_not_crash(tmp_path):
    out = tmp_path / "out"
    _, ex, _ = run_fake(tmp_path, out)
    (out / "manifest.json").write_text("{trunc")
    (out / "failures").mkdir(exist_ok=True)
    (out / "failures" / f"{ex.executed[0]}.json").write_text("[")
    assert ResultStore(out).load_failure(ex.executed[0]) is None
    run_fake(tmp_path, out)
    assert len(json.loads((out / "manifest.json").read_text())["invocations"]) == 1


def test_second_runner_on_one_out_is_refused_with_the_pid(tmp_path):
    out = tmp_path / "out"
    first = ResultStore(out)
    first.lock()
    try:
        with pytest.raises(StoreError, match=rf"another runner \(pid {os.getpid()}\) is using this output directory"):
            run_fake(tmp_path, out)
    finally:
        first.unlock()
    report, _, _ = run_fake(tmp_path, out)
    assert report.runs_executed == 2


def test_lock_held_by_another_process(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import fcntl, sys, time; f = open(sys.argv[1], 'a+'); "
                               "fcntl.flock(f, fcntl.LOCK_EX); f.write('%d\\n' % __import__('os').getpid()); "
                               "f.flush(); print('locked', flush=True); time.sleep(60)", str(out / ".lock")],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(StoreError, match=rf"pid {holder.pid}\)"):
            ResultStore(out).lock()
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes to read-only directories")
def test_read_only_output_directory_is_a_clear_error(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    try:
        with pytest.raises(StoreError, match=rf"{out}: cannot write to the output directory .*not writable"):
            run_fake(tmp_path, out)
        assert list(out.iterdir()) == []
    finally:
        out.chmod(0o755)


def test_write_failure_leaves_the_old_file(tmp_path, monkeypatch):
    """A full disk mid-write: StoreError naming the path, the old content kept, no temp file left."""
    import errno

    target = tmp_path / "r.json"
    write_json_atomic(target, {"a": 1})

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(StoreError, match=rf"{target}: cannot write \(No space left on device\); the disk is full"):
        write_json_atomic(target, {"a": 2})
    assert json.loads(target.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]


def test_read_only_dir_in_a_real_run(tmp_path):
    """Even as root: runs/ replaced by a file makes writes fail; the message names it."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs").write_text("not a directory")
    with pytest.raises(StoreError, match=r"runs"):
        run_fake(tmp_path, out)


# -- vision input limits (defects 2 and 10) -------------------------------------

def _png(path: Path, w: int, h: int) -> Path:
    """A PNG whose header says w x h (no pixel data needed to be refused)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                     + chunk(b"IEND", b""))
    return path


def _views(folder: Path, top_camera: dict | None = None, sizes=((64, 64), (64, 64)), venue=None) -> Path:
    import cv2

    folder.mkdir(exist_ok=True)
    files = []
    for i, (w, h) in enumerate(sizes):
        f = folder / f"v{i}.png"
        if w * h <= 10**6:
            cv2.imwrite(str(f), np.zeros((h, w, 3), np.uint8))
        else:
            _png(f, w, h)
        files.append(f.name)
    doc = {"format": "vtopa-views/1",
           "views": [{"file": files[0], "kind": "top", "camera": top_camera or {}},
                     {"file": files[1], "kind": "oblique", "camera": {"azimuth_deg": 45, "elevation_deg": 45}}]}
    if venue:
        doc["venue"] = venue
    (folder / "views.json").write_text(json.dumps(doc))
    return folder


def test_views_limits_and_messages(tmp_path):
    from vision.errors import VisionError
    from vision.views import read_views

    cases = [
        (dict(top_camera={"look_at": [1e308, 0, 0]}), r"look_at\[0\]'.*outside"),
        (dict(sizes=((1, 1), (64, 64))), r"v0.png: field 'views\[0\]\.file': is 1 x 1 pixels; .*at least 32"),
        (dict(sizes=((20000, 20000), (64, 64))), r"is 20000 x 20000 pixels, more than"),
        (dict(top_camera={"gsd_m": 1e-6}), r"gsd_m'.*outside \[0.01, 100\]"),
        (dict(top_camera={"gsd_m": 0.01}, venue={"x": [0, 1000], "y": [0, 100], "z": [0, 100]}),
         r"venue'.*100,000 pixels"),
        (dict(venue={"x": [0, 1e308], "y": [0, 100], "z": [0, 100]}), r"venue\.x"),
    ]
    for i, (kw, match) in enumerate(cases):
        folder = _views(tmp_path / f"set{i}", **kw)
        with pytest.raises(VisionError, match=match):
            read_views(folder)
    ok = read_views(_views(tmp_path / "ok", {"gsd_m": 0.2, "look_at": [5, 5, 0]}))
    assert ok.top.gsd_m == 0.2


def test_views_non_utf8_and_deep(tmp_path):
    from vision.errors import VisionError
    from vision.views import read_views

    folder = _views(tmp_path / "s")
    (folder / "views.json").write_bytes(b'{"format": "\xff"}')
    with pytest.raises(VisionError, match="views.json: is not valid JSON"):
        read_views(folder)
    (folder / "views.json").write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(VisionError, match="nested too deeply"):
        read_views(folder)


def test_vision_extract_to_a_directory_is_refused(tmp_path):
    from vision.__main__ import main

    rc = main(["extract", str(tmp_path), "-o", str(tmp_path)])
    assert rc == 2


def test_optimize_with_100000_ues_fails_fast(tmp_path):
    import subprocess
    import sys

    doc = porto(ues=[{"id": f"U{i}", "position": [1 + (i % 90), 1 + 0.0009 * i, 1.5]} for i in range(100000)])
    f = tmp_path / "many.json"
    f.write_text(json.dumps(doc))
    proc = subprocess.run([sys.executable, "-m", "optimizer", str(f), "--mcs", "0"], capture_output=True,
                          text=True, cwd=SCENES_DIR.parent, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert f"{f}: ues: has 100000 UEs; at most 256" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_non_utf8_and_deep_campaign_files_name_the_file(tmp_path):
    from harness.campaign import load_campaign

    f = tmp_path / "c.yaml"
    f.write_bytes(b"format: vtopa-campaign/1\nname: caf\xe9\n")
    with pytest.raises(CampaignError, match=rf"{f}: byte \d+: not UTF-8 text"):
        load_campaign(f)
    g = tmp_path / "c.json"
    g.write_text('{"format": "vtopa-campaign/1", "x": ' + "[" * 100000 + "]" * 100000 + "}")
    with pytest.raises(CampaignError, match=rf"{g}: nested too deeply"):
        load_campaign(g)


# -- defect 9: exposure ---------------------------------------------------------

def test_local_dask_cluster_listens_on_loopback_without_dashboard():
    from harness.executors import DaskExecutor

    ex = DaskExecutor("local:1")
    try:
        sched = ex.cluster.scheduler
        assert ex.cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        assert {sock.getsockname()[0] for sock in sched.http_server._sockets.values()} == {"127.0.0.1"}
        http = ex.client.run(lambda dask_worker: [s.getsockname()[0]
                                                  for s in dask_worker.http_server._sockets.values()])
        for address, hosts in http.items():
            assert address.startswith("tcp://127.0.0.1:") and set(hosts) <= {"127.0.0.1"}
    finally:
        ex.close()


def test_store_files_get_the_umask_mode(tmp_path):
    target = tmp_path / "x.json"
    write_json_atomic(target, {"a": 1})
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~_umask()


# -- defect 7: temporary directories of dead runners ------------------------------

def test_stale_work_dirs_of_dead_owners_are_removed(tmp_path):
    import subprocess
    import sys

    from harness.children import clean_stale_work_dirs

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale = tmp_path / f"vtopa-0123456789abcdef0123-{dead}-abc_1"
    mine = tmp_path / f"vtopa-run-{os.getpid()}-xyz"
    foreign = tmp_path / "vtopa-images-xyz"
    alive = tmp_path / "vtopa-run-1-xyz"  # pid 1 is alive
    for d in (stale, mine, foreign, alive):
        d.mkdir()
        (d / "spec.json").write_text("{}")
    assert clean_stale_work_dirs(tmp_path) == [stale]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in (mine, foreign, alive))


def test_a_killed_invocation_stays_in_the_manifest_history(tmp_path):
    """An invocation is entered as running at its start; one still running at the
    next start was killed, and is kept as such."""
    from harness.runner import record_start

    out = tmp_path / "out"
    run_fake(tmp_path, out)
    record_start(out, time.time(), ["killed-runner"])        # as a runner killed -9 leaves it
    history = json.loads((out / "manifest.json").read_text())["invocations"]
    assert [i["status"] for i in history] == ["finished", "running"]
    run_fake(tmp_path, out)
    history = json.loads((out / "manifest.json").read_text())["invocations"]
    assert [i["status"] for i in history] == ["finished", "killed", "finished"]
    assert history[1]["command"] == ["killed-runner"]


@pytest.mark.parametrize("field,value", [("mcs", 5), ("demands", True), ("scenes", ["a\x00b"]),
                                         ("cases_file", "a\x00"), ("cases_file", 5), ("first_run", 4294967296)])
def test_fuzz_found_campaign_values_are_messages(tmp_path, field, value):
    """Found by tests/test_fuzz_inputs.py: TypeError / ValueError before the fix."""
    with pytest.raises(CampaignError, match=rf"c\.yaml: {field}"):
        parse_campaign(campaign(tmp_path, **{field: value}), "c.yaml", tmp_path)


def test_nul_byte_in_a_scene_path_is_a_message():
    with pytest.raises(SceneError, match="holds a NUL byte"):
        load_scene("a\x00b.json")
    with pytest.raises(SceneError, match="holds a NUL byte"):
        load_cases("a\x00b.json")


def _deep_list(n: int) -> list:
    out: list = []
    for _ in range(n):
        out = [out]
    return out


def test_more_fuzz_findings_are_messages(tmp_path):
    """Found by the long fuzz budget: a scene path too long for the OS, a deeply
    nested campaign value, a spec's scene file, and a 10000-character field name."""
    from harness.runspec import SpecError, check_spec

    with pytest.raises(CampaignError, match=r"c\.yaml: scenes\[0\]: .* does not exist"):
        parse_campaign(campaign(tmp_path, scenes=["x" * 10000]), "c.yaml", tmp_path)
    with pytest.raises(CampaignError, match=r"c\.yaml: \(top level\): nested more than 64"):
        parse_campaign(campaign(tmp_path, positions=[{"name": "p", "at": _deep_list(3000)}]),
                       "c.yaml", tmp_path)
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"format": "vtopa-run/1", "scene": "../nowhere.json", "uav": [1, 2, 3],
                                "demands_mbps": {}}))
    with pytest.raises(SpecError, match=rf"{spec}: scene: .*nowhere.json: cannot read the scene file"):
        check_spec(spec)
    doc = porto()
    doc["buildings"][0]["x" * 10000] = 1
    with pytest.raises(SceneError) as err:
        load_scene(doc)
    assert len(str(err.value)) < 1000


def test_lock_file_symlink_is_not_followed(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim"
    victim.write_text("keep")
    (out / ".lock").symlink_to(victim)
    with pytest.raises(StoreError, match=r"\.lock: cannot open the lock file"):
        ResultStore(out).lock()
    assert victim.read_text() == "keep"


@pytest.mark.parametrize("folder", ["tables", "placements", "runs", "quarantine"])
def test_a_symlinked_output_folder_does_not_lead_outside(tmp_path, folder):
    out = tmp_path / "out"
    out.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / folder).symlink_to(elsewhere, target_is_directory=True)
    if folder == "quarantine":
        _, ex, _ = run_fake(tmp_path, tmp_path / "out2")
        (tmp_path / "out2" / "quarantine").symlink_to(elsewhere, target_is_directory=True)
        (tmp_path / "out2" / "runs" / f"{ex.executed[0]}.json").write_text("{}")
        out = tmp_path / "out2"
    with pytest.raises(StoreError, match="outside the output directory"):
        run_fake(tmp_path, out)
    assert list(elsewhere.iterdir()) == []


# -- defect 5: one schema for the Python readers and the scenario program -------------

def test_the_run_schema_types_every_field_and_ranges_every_number():
    from harness.runspec import SCHEMA

    for level, fields in SCHEMA["fields"].items():
        names = fields["required"] + fields["optional"]
        assert sorted(names) == sorted(SCHEMA["values"][level]), level
        for name in names:
            desc = SCHEMA["values"][level][name]
            if desc["type"] in ("number", "integer", "point3"):
                assert "enum" in desc or ("max" in desc and ("min" in desc or "above" in desc)), name
            one_of = {n for group in fields.get("one_of", []) for n in group}
            if name in fields["optional"] and desc["type"] not in ("any", "object") and name not in one_of:
                # a UAV's channel and UEs default by the other UAVs and the association
                assert "default" in desc or name in ("frequency_hz", "rooftop_level_m", "street_width_m",
                                                     "building_separation_m", "street_orientation_deg",
                                                     "buildings_extend_m", "channel", "ues"), f"{name}: no default"
        for desc in SCHEMA["values"][level].values():
            if desc["type"] == "map":
                assert "max" in desc["values"]


def test_the_scenario_program_compiles_in_the_same_schema_files():
    """The generated header holds the schema files verbatim (CMake re-generates it
    when they change), and the C++ reader lists no field names of its own."""
    from harness.project_build import SCRIPTS_BUILD, SCRIPTS_SOURCE
    from harness.runspec import SCHEMA_PATH
    from scenes.loader import SCHEMA_PATH as SCENE_SCHEMA_PATH

    header = SCRIPTS_BUILD / "generated" / "input-schemas.h"
    if not header.is_file():
        pytest.skip("the scenario program is not built")
    text = header.read_text()
    assert SCHEMA_PATH.read_text() in text and SCENE_SCHEMA_PATH.read_text() in text
    cpp = (SCRIPTS_SOURCE / "scenario" / "run-spec.cc").read_text()
    assert '"tx_gain_dbi", "rx_gain_dbi"' not in cpp and "known fields" not in cpp
    assert "InputSchema::Run()" in cpp and "InputSchema::Scene()" in cpp


@pytest.mark.parametrize("raw,message", [
    (b'{"a": 1, "a": 2}', r"F: a: duplicated key"),
    (b'{"x": {"y": [1, NaN]}}', r"F: y: NaN is not a JSON number"),
    (b'{"d": -Infinity}', r"F: d: -Infinity is not a JSON number"),
    (b'{"d": 1e999}', r"F: d: 1e999 is beyond the double range"),
])
def test_json_inputs_refuse_what_the_cpp_reader_refuses(raw, message):
    from scenes.jsonfile import decode_json

    with pytest.raises(ValueError, match=message):
        decode_json(raw, "F", ValueError)
    assert decode_json(b"\xef\xbb\xbf" + b'{"a": -0.0}', "F", ValueError) == {"a": 0.0}


def test_a_scene_path_that_is_a_device_or_a_pipe_is_not_read(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for path in (Path("/dev/zero"), fifo):
        with pytest.raises(SceneError, match=rf"{path}: is not a regular file"):
            load_scene(path)


@pytest.mark.parametrize("fields,message", [
    ({"timeout_s": 1e308}, r"c\.yaml: timeout_s: 1e\+308 s is not a wall-time limit in \(0, 604800\]"),
    ({"duration_s": 1e308}, r"c\.yaml: duration_s: is 1e\+308; .* at most 3600"),
    ({"radio": [{"tx_power_dbm": 1e308}]}, r"c\.yaml: radio\[0\]\.tx_power_dbm: is 1e\+308; .* \[-50, 50\]"),
    ({"radio": [{}, {"tx_powr_dbm": 10}]}, r"c\.yaml: radio\[1\]\.tx_powr_dbm: unknown field \(a typo of 'tx_power_dbm'\?\)"),
    ({"radio": [{"station_manager": "ns3::NoSuchManager"}]}, r"radio\[0\]\.station_manager: .* must be one of"),
    ({"radio": [{"channel_number": True}]}, r"radio\[0\]\.channel_number: expected a number, got a boolean"),
])
def test_a_campaigns_run_fields_are_checked_once_against_the_run_schema(tmp_path, fields, message):
    """Huge numbers, typos and unknown TypeIds in what a campaign puts into every
    spec fail when the campaign is read, not in each of its runs (or as an
    OverflowError of the OS timer, for a timeout of 1e308 s)."""
    with pytest.raises(CampaignError, match=message):
        parse_campaign(campaign(tmp_path, **fields), "c.yaml", tmp_path)


def test_simulate_refuses_an_unusable_timeout_before_starting():
    from harness.simulate import SimulationError, run_simulation

    for timeout in (1e308, float("inf"), 0, -1):
        with pytest.raises(SimulationError, match=r"timeout: .* is not a wall-time limit") as err:
            run_simulation(SCENES_DIR.parent / "examples" / "porto-run.json", "/nonexistent/out.json", timeout=timeout)
        assert err.value.bad_spec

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
    t = time.perf_counter()
    proc = cli_simulate(path, tmp_path / "out.json")
    assert proc.returncode == 2
    assert f"{path}: scene.buildings: has 100000 buildings; at most 2000" in proc.stderr
    assert time.perf_counter() - t < 30

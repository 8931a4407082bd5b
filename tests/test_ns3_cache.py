"""The ns-3 cache: its build lock between set-ups, its key, and an install that
does not depend on the build machine's CPU or the cache's path."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from harness import ns3_install
from simkit import REPO

#: A set-up in its own process: ``install_once`` with a build that stages into
#: ``<prefix>.partial`` the way build_ns3 does (clearing a stale one first),
#: takes a few seconds, and publishes.
SETUP = textwrap.dedent("""
    import json, os, shutil, sys, time
    from pathlib import Path
    from harness import ns3_install
    prefix, seconds = Path(sys.argv[1]), float(sys.argv[2])

    def build():
        staging = prefix.with_name(prefix.name + ".partial")
        if staging.exists():
            shutil.rmtree(staging)
        staging.mkdir()
        (staging / "built-by").write_text(str(os.getpid()))
        print("building", flush=True)
        time.sleep(seconds)
        ns3_install.publish(staging, prefix, {"key": prefix.name, "pid": os.getpid()})
        return prefix

    _, built = ns3_install.install_once(prefix, build)
    print(json.dumps({"pid": os.getpid(), "built": built, "done": time.time()}), flush=True)
""")


def start_setup(prefix: Path, seconds: float) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-c", SETUP, str(prefix), str(seconds)],
                            stdout=subprocess.PIPE, text=True, env=env)


def wait_for_line(proc: subprocess.Popen, text: str) -> None:
    assert proc.stdout is not None
    for line in proc.stdout:
        if text in line:
            return
    raise AssertionError(f"the set-up ended without printing {text!r}")


def test_second_setup_waits_for_the_first_and_reuses_its_install(tmp_path):
    prefix = tmp_path / "ns-3.37-abc"
    first = start_setup(prefix, 3.0)
    wait_for_line(first, "building")  # the first holds the lock and has a staging dir
    second = start_setup(prefix, 0.0)
    out_second, _ = second.communicate(timeout=60)
    out_first, _ = first.communicate(timeout=60)
    assert first.returncode == 0 and second.returncode == 0
    result_first = json.loads(out_first.strip().splitlines()[-1])
    result_second = json.loads(out_second.strip().splitlines()[-1])
    assert result_first["built"] is True
    assert "waiting for another set-up" in out_second
    assert result_second["built"] is False, "the second set-up must reuse the first one's install"
    assert result_second["done"] >= result_first["done"] - 0.5
    marker = ns3_install.read_marker(prefix)
    assert marker is not None and marker["pid"] == result_first["pid"]
    assert (prefix / "built-by").read_text() == str(result_first["pid"])
    assert not prefix.with_name(prefix.name + ".partial").exists()


def test_lock_of_a_killed_setup_is_released(tmp_path):
    prefix = tmp_path / "ns-3.37-def"
    first = start_setup(prefix, 600.0)
    wait_for_line(first, "building")
    first.send_signal(signal.SIGKILL)
    first.wait(timeout=10)
    second = start_setup(prefix, 0.0)
    out, _ = second.communicate(timeout=60)
    assert second.returncode == 0
    assert json.loads(out.strip().splitlines()[-1])["built"] is True
    assert ns3_install.read_marker(prefix) is not None


def test_cache_key_covers_the_flags_that_matter(monkeypatch, tmp_path):
    source = ns3_install.Source("tarball", tmp_path / "a.tar.bz2", "3.37", "0" * 64)
    monkeypatch.delenv("CXXFLAGS", raising=False)
    options = ns3_install.build_options()
    assert options["native"] is False
    monkeypatch.setenv("CXXFLAGS", "-march=haswell")
    assert ns3_install.install_key(source, ns3_install.build_options()) != ns3_install.install_key(source, options)
    for name, value in (("machine", "aarch64"), ("unity_batch", 0), ("native", True)):
        assert ns3_install.install_key(source, dict(options, **{name: value})) != ns3_install.install_key(source, options)


@pytest.mark.ns3
def test_installed_ns3_is_relocatable_and_not_built_for_this_cpu():
    prefix = ns3_install.installed_prefix()
    assert prefix is not None, "ns-3 is not set up: run ./setup.sh"
    marker = ns3_install.read_marker(prefix)
    assert marker["options"]["native"] is False
    libraries = sorted((prefix / "lib").glob("libns3*.so"))
    assert libraries, f"no ns-3 libraries in {prefix / 'lib'}"
    for library in libraries:
        dynamic = subprocess.run(["readelf", "-d", str(library)], capture_output=True, text=True, check=True).stdout
        paths = [line for line in dynamic.splitlines() if "RUNPATH" in line or "RPATH" in line]
        assert paths and all("[$ORIGIN]" in line for line in paths), (library.name, paths)
    log = ns3_install.cache_root() / "logs" / f"{prefix.name}.log"
    if log.is_file():
        assert "-march=native" not in log.read_text(errors="replace")

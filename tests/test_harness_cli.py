"""The user-facing commands: `python -m harness simulate` and the ns-3 set-up."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from harness import ns3_install
from simkit import REPO, building, cli_simulate, scene, spec, write_json

# The fields formats.md requires of vtopa-result/1.
RESULT_FIELDS = {"format", "ns3_version", "run", "phy", "aggregate", "ues", "wall_seconds"}
PHY_FIELDS = {"channel_number", "channel_width_mhz", "frequency_mhz", "guard_interval_ns"}
AGGREGATE_FIELDS = {"throughput_mbps", "mean_delay_ms"}
UE_FIELDS = {"id", "los", "offered_mbps", "throughput_mbps", "mean_delay_ms", "tx_packets",
             "rx_packets", "lost_packets", "path_loss_db", "rx_power_dbm", "snr_db"}


def check_result_fields(result: dict) -> None:
    assert RESULT_FIELDS <= result.keys()
    assert PHY_FIELDS <= result["phy"].keys()
    assert AGGREGATE_FIELDS <= result["aggregate"].keys()
    for ue in result["ues"]:
        assert UE_FIELDS <= ue.keys(), UE_FIELDS - ue.keys()


@pytest.mark.ns3
def test_simulate_prints_a_table_and_writes_every_field(tmp_path):
    sc = scene([building("B1", [(10, 10), (30, 10), (30, 25), (10, 25)], 18.0)],
               {"UE1": (45, 12.5, 1.5), "UE2": (5, 17, 1.5), "UE3": (60, 60, 1.5)})
    spec_path = write_json(tmp_path / "spec.json", spec(sc, (40, 30, 30), {"UE1": 58.5, "UE2": 10.0}, duration=1.5))
    out = tmp_path / "deep" / "result.json"
    proc = cli_simulate(spec_path, out)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    check_result_fields(result)
    assert result["format"] == "vtopa-result/1" and result["ns3_version"].startswith("3.")
    assert [u["id"] for u in result["ues"]] == ["UE1", "UE2"] and result["idle_ues"] == ["UE3"]
    for uid in ("UE1", "UE2"):
        assert any(line.startswith(uid) for line in proc.stdout.splitlines()), proc.stdout
    assert "aggregate:" in proc.stdout and str(out) in proc.stdout
    assert not list(out.parent.glob("*.part")), "no temporary file may stay behind"


@pytest.mark.ns3
def test_shipped_example_runs(tmp_path):
    """examples/porto-run.json as shipped (its scene by its relative path, UAV and
    demands), simulated for 1.5 s instead of its 10 s (0.5 s measured after the
    1 s warm-up; the 10-s run costs ~7x the CPU and shows nothing more here); the
    shipped file itself, 10 s included, passes the spec check unchanged."""
    from harness.runspec import check_spec

    shipped = REPO / "examples" / "porto-run.json"
    doc = json.loads(shipped.read_text())
    check_spec(shipped)
    assert doc["duration_s"] == 10.0 and doc["scene"] == "../scenes/porto.json"
    (tmp_path / "examples").mkdir()
    (tmp_path / "scenes").mkdir()
    shutil.copy2(REPO / "scenes" / "porto.json", tmp_path / "scenes" / "porto.json")
    example = write_json(tmp_path / "examples" / "porto-run.json", dict(doc, duration_s=1.5))
    out = tmp_path / "porto.result.json"
    proc = cli_simulate(example, out)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    check_result_fields(result)
    assert len(result["ues"]) == 8


def test_missing_scenario_program_says_how_to_build_it(tmp_path):
    env = dict(os.environ, VTOPA_SCENARIO=str(tmp_path / "no-such-program"))
    spec_path = write_json(tmp_path / "spec.json", {"format": "vtopa-run/1"})
    proc = subprocess.run([sys.executable, "-m", "harness", "simulate", str(spec_path)],
                          capture_output=True, text=True, cwd=REPO, env=env)
    assert proc.returncode == 1
    assert "not built" in proc.stderr and "./setup.sh" in proc.stderr


def test_missing_spec_file_is_named(tmp_path):
    proc = cli_simulate(tmp_path / "absent.json", tmp_path / "out.json")
    assert proc.returncode == 2 and "absent.json" in proc.stderr


def fake_ns3_tree(root: Path, cmakelists: str) -> Path:
    """A directory shaped like an ns-3 tree whose build fails as given."""
    tree = root / "ns-3.99"
    (tree / "src" / "core").mkdir(parents=True)
    (tree / "ns3").write_text("#!/bin/sh\n")
    (tree / "VERSION").write_text("3.99\n")
    (tree / "CMakeLists.txt").write_text(cmakelists)
    return tree


@pytest.mark.parametrize(
    ("cmakelists", "needle"),
    [
        ("cmake_minimum_required(VERSION 3.10)\nproject(x CXX)\n"
         "file(WRITE ${CMAKE_BINARY_DIR}/bad.cc \"int main() { return undeclared_thing; }\")\n"
         "add_executable(bad ${CMAKE_BINARY_DIR}/bad.cc)\n", "undeclared_thing"),
        ("cmake_minimum_required(VERSION 3.10)\nproject(x NONE)\nmessage(FATAL_ERROR \"broken configure\")\n",
         "broken configure"),
    ],
    ids=["compile-error", "configure-error"],
)
def test_failed_ns3_build_shows_the_error_and_leaves_no_install(tmp_path, monkeypatch, capsys, cmakelists, needle):
    monkeypatch.setenv("VTOPA_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(ns3_install, "POINTER_FILE", tmp_path / "pointer.json")
    tree = fake_ns3_tree(tmp_path, cmakelists)
    with pytest.raises(ns3_install.BuildError) as err:
        ns3_install.ensure_ns3(str(tree), jobs=1)
    message = str(err.value)
    assert needle in message
    log = next((tmp_path / "cache" / "logs").glob("ns-3.99-*.log"))
    assert str(log) in message
    leftovers = [p.name for p in (tmp_path / "cache").iterdir() if p.name.startswith("ns-3.99")]
    assert leftovers == [], "a failed build must leave no install, finished or partial"
    assert not (tmp_path / "pointer.json").exists()


def test_ns3_cache_key_changes_with_source_and_options(tmp_path):
    a = ns3_install.Source("tarball", tmp_path / "a.tar.bz2", "3.37", "0" * 64)
    b = ns3_install.Source("tarball", tmp_path / "b.tar.bz2", "3.37", "1" * 64)
    options = {"modules": ["core"], "profile": "optimized", "compiler": "g++ 12", "recipe": 1}
    assert ns3_install.install_key(a, options) == ns3_install.install_key(a, dict(options))
    assert ns3_install.install_key(a, options) != ns3_install.install_key(b, options)
    assert ns3_install.install_key(a, options) != ns3_install.install_key(a, dict(options, profile="debug"))
    assert ns3_install.prefix_for(a, options).name.startswith("ns-3.37-")


def test_debian_dsc_checksums_are_parsed(tmp_path):
    dsc = tmp_path / "ns3_3.37-2.dsc"
    dsc.write_text("Format: 3.0 (quilt)\nSource: ns3\nVersion: 3.37-2\nChecksums-Sha256:\n"
                   " " + "a" * 64 + " 39515477 ns3_3.37.orig.tar.bz2\n"
                   " " + "b" * 64 + " 19652 ns3_3.37-2.debian.tar.xz\nFiles:\n x\n")
    version, sums = ns3_install._parse_dsc(dsc)
    assert version == "3.37"
    assert sums == {"ns3_3.37.orig.tar.bz2": "a" * 64, "ns3_3.37-2.debian.tar.xz": "b" * 64}

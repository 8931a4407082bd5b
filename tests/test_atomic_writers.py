"""Two commands writing one file at once (``harness.atomic.write_text_atomic``).

Two ``./vtopa`` commands started together both record the ns-3 install in
``build/ns3.json``; each wrote it through the same fixed ``ns3.tmp`` and
renamed that into place, so the second rename found no file and its
command died with FileNotFoundError before doing anything.  Every writer of
a shared file now goes through a uniquely named temporary file.
"""
from __future__ import annotations

import json
import multiprocessing as mp
from pathlib import Path

from harness.atomic import write_text_atomic


def _write_many(path: str, tag: int, n: int) -> None:
    for i in range(n):
        write_text_atomic(Path(path), json.dumps({"writer": tag, "i": i}) + "\n")


def test_concurrent_writers_all_succeed_and_leave_one_whole_file(tmp_path):
    target = tmp_path / "build" / "ns3.json"
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_write_many, args=(str(target), k, 200)) for k in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0, 0, 0]
    doc = json.loads(target.read_text())
    assert doc["i"] == 199 and doc["writer"] in (0, 1, 2)
    assert [f.name for f in target.parent.iterdir()] == ["ns3.json"]   # no temporary left


def test_a_failed_write_leaves_the_old_file(tmp_path, monkeypatch):
    import os

    import pytest
    target = tmp_path / "out.md"
    write_text_atomic(target, "old\n")

    def broken(src, dst):
        raise OSError("disk full")
    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        write_text_atomic(target, "new\n")
    monkeypatch.undo()
    assert target.read_text() == "old\n"
    assert [f.name for f in tmp_path.iterdir()] == ["out.md"]


def test_the_ns3_installer_imports_with_the_standard_library_alone():
    """``setup.sh`` starts ``python -m harness.ns3_install`` while pip is still
    installing the requirements beside it: the writer it records the install
    with came from ``harness.store`` (which needs PyYAML) and a fresh clone's
    set-up died with ModuleNotFoundError: yaml.  Run without site-packages."""
    import subprocess
    import sys
    root = Path(__file__).resolve().parents[1]
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import harness.ns3_install as m; "
            "assert m.write_text_atomic.__module__ == 'harness.atomic'")
    r = subprocess.run([sys.executable, "-S", "-c", code, str(root)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr

"""``./vtopa bench vision_compare``: two runs of the vision benchmark, set by set.

The committed held-out result (``bench/results/vision.json``, written by
the benchmark) is one side; the other is the same file with one set's
figures changed as an extractor change would change them.
"""
from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import pytest  # noqa: E402

from bench_vision_compare import CompareError, compare, load_sets  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "bench" / "results" / "vision.json"


def _changed_copy(tmp_path: Path) -> tuple[Path, tuple]:
    doc = json.loads(RESULT.read_text())
    new = copy.deepcopy(doc)
    run = new["runs"][0]
    run["score"]["end_to_end"]["los"]["agreement"] -= 0.0125          # 1.25 points down
    run["score"]["missed_ues"] = run["score"]["missed_ues"] + [{"position": [1.0, 2.0]}]
    path = tmp_path / "new.json"
    path.write_text(json.dumps(new))
    return path, (run["renderer"], run["family"], run["seed"])


def test_only_the_changed_set_is_listed_and_the_totals_follow(tmp_path):
    new, key = _changed_copy(tmp_path)
    old_sets, new_sets = load_sets(str(RESULT)), load_sets(str(new))
    assert len(old_sets) == len(json.loads(RESULT.read_text())["runs"])
    lines = compare(old_sets, new_sets)
    rows = [ln for ln in lines if ln.startswith(f"| {key[0]} | {key[1]} | {key[2]} |")]
    assert len(rows) == 1
    a, b = old_sets[key]["los"], new_sets[key]["los"]
    assert f"{a:.2f} -> {b:.2f}" in rows[0] and round(a - b, 2) == 1.25
    m = old_sets[key]["missed_ues"]
    assert f"| {m} -> {m + 1} |" in rows[0]
    assert lines[2:lines.index("")] == rows              # no other set listed
    n = len(old_sets)
    total = [ln for ln in lines if ln.startswith(f"{n} image sets in both")][0]
    mean_old = sum(s["los"] for s in old_sets.values()) / n
    assert f"LoS mean {mean_old:.3f} -> {mean_old - 1.25 / n:.3f} %" in total
    # --all lists every set
    assert sum(ln.startswith("| raster |") or ln.startswith("| mitsuba |")
               for ln in compare(old_sets, new_sets, everything=True)) >= n


def test_the_command_writes_the_report_and_refuses_what_it_cannot_read(tmp_path):
    new, _ = _changed_copy(tmp_path)
    out = tmp_path / "cmp.md"
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_vision_compare.py"),
                        str(RESULT), str(new), "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.read_text() == r.stdout
    md = RESULT.with_suffix(".md")
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_vision_compare.py"),
                        str(md), str(new)], capture_output=True, text=True)
    assert r.returncode == 2 and "vision.md: not JSON" in r.stderr and ".json" in r.stderr
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"groups": []}))
    with pytest.raises(CompareError, match="no 'runs' list"):
        load_sets(str(other))
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps({"runs": [{"renderer": "raster", "family": "canyon",
                                             "seed": 1, "score": {}}]}))
    with pytest.raises(CompareError, match=r"runs\[0\] lacks 'end_to_end'"):
        load_sets(str(broken))
    elsewhere = tmp_path / "elsewhere.json"
    doc = json.loads(RESULT.read_text())
    for run in doc["runs"]:
        run["seed"] += 1000
    elsewhere.write_text(json.dumps(doc))
    with pytest.raises(CompareError, match="share no image set"):
        compare(load_sets(str(RESULT)), load_sets(str(elsewhere)))

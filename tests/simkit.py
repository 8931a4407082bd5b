"""Helpers for tests that run the scenario program on scenes made in the test."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from scenes.polygon import points_in_polygon

REPO = Path(__file__).resolve().parent.parent


def building(bid: str, footprint, height: float) -> dict:
    """A vtopa-scene/1 building from a footprint [(x, y), ...] and a roof height."""
    return {
        "id": bid,
        "bottom_corners": [[float(x), float(y), 0.0] for x, y in footprint],
        "top_corners": [[float(x), float(y), float(height)] for x, y in footprint],
    }


def scene(buildings: list[dict], ues: dict[str, tuple], size: float = 100.0, name: str = "test") -> dict:
    return {
        "format": "vtopa-scene/1",
        "name": name,
        "venue": {"x": [0, size], "y": [0, size], "z": [0, 100]},
        "buildings": buildings,
        "ues": [{"id": uid, "position": [float(v) for v in pos]} for uid, pos in ues.items()],
    }


def spec(scene_obj, uav, demands: dict[str, float], run: int = 1, duration: float = 2.0,
         warmup: float = 1.0, **extra) -> dict:
    doc = {
        "format": "vtopa-run/1",
        "scene": scene_obj,
        "uav": [float(v) for v in uav],
        "demands_mbps": demands,
        "run": run,
        "duration_s": duration,
        "warmup_s": warmup,
    }
    doc.update(extra)
    return doc


def write_json(path: Path, doc) -> Path:
    path.write_text(json.dumps(doc))
    return path


def run_program(scenario: Path, spec_path: Path, out: Path) -> subprocess.CompletedProcess:
    """The scenario program on a spec, as harness/simulate.py invokes it (no Python check
    first): how the bad-spec tests reach the C++ reader."""
    return subprocess.run([str(scenario), f"--spec={spec_path}", f"--result={out}"],
                          capture_output=True, text=True, cwd=spec_path.parent)


def cli_simulate(spec_path: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    """``python -m harness simulate`` as a user runs it."""
    return subprocess.run(
        [sys.executable, "-m", "harness", "simulate", str(spec_path), "-o", str(out), *extra],
        capture_output=True, text=True, cwd=REPO, timeout=1800,  # a hang fails, never blocks CI
    )


def simulate(tmp_path: Path, doc: dict, name: str = "spec") -> dict:
    """Run a spec dict through the CLI and return the result (asserting success)."""
    spec_path = write_json(tmp_path / f"{name}.json", doc)
    out = tmp_path / f"{name}.result.json"
    proc = cli_simulate(spec_path, out)
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text())


def sampled_los(a, b, buildings: list[dict], step: float = 0.005) -> tuple[bool, int]:
    """An independent LoS check by dense sampling: is any sample point of the
    segment inside a prism?  Returns (los, inside_samples) so that callers can
    skip near-degenerate segments that clip a prism by only millimetres."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    n = max(2, int(np.linalg.norm(b - a) / step))
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    inside = 0
    for bld in buildings:
        fp = np.array(bld["bottom_corners"], float)[:, :2]
        h = bld["top_corners"][0][2]
        below = (pts[:, 2] > 0) & (pts[:, 2] < h)
        if below.any():
            inside += int(points_in_polygon(pts[below, :2], fp).sum())
    return inside == 0, inside

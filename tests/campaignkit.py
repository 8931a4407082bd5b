"""The tiny campaign of the campaign tests (test_campaign_run.py, test_campaign_inputs.py):
a small scene with its cases file, and run_experiments.py as a user runs it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd

from simkit import REPO, building, scene

NUMBERS = ["throughput_mbps", "mean_delay_ms", "tx_packets", "rx_packets", "lost_packets", "events"]


def tiny_campaigns(root: Path):
    """Write the tiny scene and its cases into ``root``; return ``campaign(name, **extra)``,
    which writes a campaign over them (2 cases x 3 positions x 2 runs of 0.5 s by default: the
    clients start at 0.1-0.2 s, so the 0.2 s measured after a 0.3 s warm-up hold hundreds of
    packets per UE, and a run costs about 1 CPU-second, a quarter of a 1.3 s run)."""
    sc = scene([building("B1", [(20, 20), (35, 20), (35, 30), (27, 30), (27, 40), (20, 40)], 15.0)],
               {"UE1": (15, 25, 1.5), "UE2": (40, 35, 1.5), "UE3": (30, 10, 1.5)}, size=60.0, name="tiny")
    (root / "tiny.json").write_text(json.dumps(sc))
    (root / "cases.json").write_text(json.dumps({
        "format": "vtopa-cases/1",
        "cases": {"T": {"mcs": {"UE1": 0, "UE2": 0, "UE3": 1}}, "U": {"demands_mbps": {"UE1": 20.0, "UE3": 30.0}}},
    }))

    def campaign(name: str, **extra) -> Path:
        body = {"format": "vtopa-campaign/1", "name": name, "scenes": ["tiny.json"], "cases": ["T", "U"],
                "positions": ["optimal", "left", "up"], "runs": 2, "duration_s": 0.5, "warmup_s": 0.3}
        body.update(extra)
        path = root / f"{name}.json"
        path.write_text(json.dumps(body))
        return path

    return campaign


def run_cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "run_experiments.py"), "--no-progress", *args],
                          capture_output=True, text=True, cwd=REPO, **kw)


def numbers(out: Path) -> pd.DataFrame:
    runs = pd.read_csv(out / "tables" / "runs.csv")
    return runs.sort_values(["workload", "position", "run"])[["workload", "position", "run", *NUMBERS]].reset_index(drop=True)

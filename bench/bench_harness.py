"""Benchmark of the campaign harness.

    ./vtopa bench harness

Runs a small fixed campaign (porto, use case A at its full load, VTOPA's
position and its 5 offsets, 2 runs of 1.5 s: 12 runs; ``BENCH_CAMPAIGN``)
from an empty results directory with 1 job and with 2 jobs, and reports the
harness overhead per run (campaign wall time minus the scenario processes'
own wall time, over the runs, with 1 job), the speed-up from 1 to 2 jobs,
and the wall time of the full default campaign if results/paper-porto/ holds
one.  The campaign is fixed here, not derived from the default one, so that
the measurement does not grow when the default campaign does.  Results go to
bench/results/harness.md.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))
from _report import write_report  # noqa: E402

#: The campaign measured: what the harness does per run, on few short runs.
BENCH_CAMPAIGN = {
    "format": "vtopa-campaign/1", "name": "bench-harness",
    "scenes": [str(REPO / "scenes" / "porto.json")], "cases": ["A"],
    "positions": ["optimal", "left", "right", "front", "back", "up"], "offset_m": 10,
    "optimizer": {"method": "pso", "model": "paper", "objective": "paper", "seed": 0},
    "runs": 2, "duration_s": 1.5, "warmup_s": 0.5, "timeout_s": 600,
}


def campaign(out: Path, jobs: int) -> dict:
    spec = out.parent / f"{out.name}-campaign.json"
    spec.write_text(json.dumps(BENCH_CAMPAIGN, indent=1))
    start = time.perf_counter()
    subprocess.run([sys.executable, str(REPO / "run_experiments.py"), str(spec), "--no-progress",
                    "--jobs", str(jobs), "--out", str(out)], check=True, cwd=REPO,
                   stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    results = [json.loads(p.read_text()) for p in (out / "runs").glob("*.json")]
    sim = sum(r["wall_seconds"] for r in results)
    return {"jobs": jobs, "wall_s": wall, "runs": len(results), "scenario_s": sim}


def main() -> int:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for jobs in (1, 2):
            rows.append(campaign(Path(tmp) / f"j{jobs}", jobs))
            print(rows[-1], flush=True)
    one, two = rows
    overhead = (one["wall_s"] - one["scenario_s"]) / one["runs"]
    lines = [
        "# Harness benchmark", "",
        f"{os.cpu_count()} cores; {time.strftime('%Y-%m-%d')}. Campaign: `BENCH_CAMPAIGN` of "
        f"`bench/bench_harness.py` ({one['runs']} runs of {BENCH_CAMPAIGN['duration_s']:g} s "
        "simulated, porto case A, 8 UEs, VTOPA's position and its 5 offsets), empty results "
        "directory.", "",
        "| jobs | campaign wall time | scenario processes (sum) | harness overhead per run |",
        "|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['jobs']} | {r['wall_s']:.1f} s | {r['scenario_s']:.1f} s | "
                     f"{(r['wall_s'] - r['scenario_s'] / r['jobs']) / r['runs']:.2f} s |")
    lines += ["", f"Harness overhead per run with 1 job (everything but ns-3's own time: Python start-up, "
              f"optimiser, specs, store, tables, figures): **{overhead:.2f} s**.",
              f"Speed-up from 1 to 2 jobs: **{one['wall_s'] / two['wall_s']:.2f}x**."]
    manifest = REPO / "results" / "paper-porto" / "manifest.json"
    if manifest.is_file():
        m = json.loads(manifest.read_text())
        full = [i for i in m["invocations"] if i["runs_executed"] == i["runs_total"] and i["runs_total"]]
        if full:
            i = full[0]
            lines += ["", f"Full default campaign (`./vtopa run`): {i['runs_total']} runs in "
                      f"{i['seconds'] / 60:.1f} min with {i['executor'].get('jobs', '?')} jobs "
                      f"({i['started']})."]
    write_report("harness", lines, "./vtopa bench harness")
    return 0


if __name__ == "__main__":
    sys.exit(main())

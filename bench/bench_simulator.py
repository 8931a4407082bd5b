"""Benchmark of the simulator: one 8-UE run, and the ns-3 build.

    ./vtopa bench simulator            # the 8-UE run (3 repetitions)
    ./vtopa bench simulator --build    # also the ns-3 build: empty cache, warm ccache, cache hit

The 8-UE run: the shipped porto scene, every UE at 58.5 Mbit/s (use case A),
10 simulated seconds (1 s warm-up).  Reported: wall time, events per second
and peak resident memory of the scenario process.  Results go to
bench/results/simulator.md (and are printed).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from harness import ns3_install  # noqa: E402
from harness.simulate import find_scenario  # noqa: E402

sys.path.insert(0, str(REPO / "bench"))
from _report import write_report  # noqa: E402


def bench_run(repetitions: int) -> list[dict]:
    scene = json.loads((REPO / "scenes" / "porto.json").read_text())
    spec = {
        "format": "vtopa-run/1",
        "scene": str(REPO / "scenes" / "porto.json"),
        "uav": json.loads((REPO / "examples" / "porto-run.json").read_text())["uav"],
        "demands_mbps": {ue["id"]: 58.5 for ue in scene["ues"]},
        "run": 1,
        "duration_s": 10.0,
        "warmup_s": 1.0,
    }
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        spec_path = Path(tmp) / "spec.json"
        spec_path.write_text(json.dumps(spec))
        for rep in range(repetitions):
            out = Path(tmp) / f"r{rep}.json"
            # A fresh child per repetition: ru_maxrss of RUSAGE_CHILDREN is the
            # largest child so far, so run each under its own Python wrapper.
            code = (
                "import resource, subprocess, sys, time;"
                "t = time.perf_counter();"
                f"subprocess.run([{str(find_scenario())!r}, '--spec={spec_path}', '--result={out}'], check=True);"
                "w = time.perf_counter() - t;"
                "print(w, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
            )
            wall, rss_kb = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                          check=True).stdout.split()
            result = json.loads(out.read_text())
            rows.append({
                "wall_s": float(wall),
                "simulation_s": result["simulation_seconds"],
                "events": result["events"],
                "events_per_s": result["events"] / result["simulation_seconds"],
                "peak_rss_mb": int(rss_kb) / 1024,
                "throughput_mbps": result["aggregate"]["throughput_mbps"],
            })
            print(f"run {rep + 1}/{repetitions}: {rows[-1]['wall_s']:.2f} s, "
                  f"{rows[-1]['events_per_s'] / 1e6:.2f} M events/s, {rows[-1]['peak_rss_mb']:.0f} MB", flush=True)
    return rows


def bench_build() -> dict:
    """Build ns-3 into an empty cache (empty ccache too), again with a warm
    ccache, then look it up (cache hit)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, VTOPA_CACHE=tmp, CCACHE_DIR=str(Path(tmp) / "ccache"))
        # The Debian source download is reused from the real cache (not timed).
        downloads = ns3_install.cache_root() / "downloads"
        if downloads.is_dir():
            os.symlink(downloads, Path(tmp) / "downloads")
        cmd = [sys.executable, "-m", "harness.ns3_install"]
        timings = {}
        for label, extra in (("empty cache", []), ("warm ccache (--rebuild)", ["--rebuild"]), ("cache hit", [])):
            start = time.perf_counter()
            subprocess.run(cmd + extra, env=env, cwd=REPO, check=True, stdout=subprocess.DEVNULL)
            timings[label] = time.perf_counter() - start
            print(f"ns-3 build, {label}: {timings[label]:.1f} s", flush=True)
    # The pointer file now names the temporary prefix: point it back.
    subprocess.run([sys.executable, "-m", "harness.ns3_install"], cwd=REPO, check=True, stdout=subprocess.DEVNULL)
    return timings


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repetitions", type=int, default=3)
    parser.add_argument("--build", action="store_true", help="also time the ns-3 build (about 10 min)")
    args = parser.parse_args()
    rows = bench_run(args.repetitions)
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    lines = [
        "# Simulator benchmark",
        "",
        f"Machine: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}; {time.strftime('%Y-%m-%d')}.",
        "",
        "One run, porto scene, 8 UEs at 58.5 Mbit/s, 10 s simulated (1 s warm-up), "
        f"median of {len(rows)}:",
        "",
        "| wall time | Simulator::Run | events | events/s | peak RSS | aggregate throughput |",
        "|---|---|---|---|---|---|",
        f"| {med['wall_s']:.2f} s | {med['simulation_s']:.2f} s | {med['events']:,.0f} | "
        f"{med['events_per_s'] / 1e6:.2f} M | {med['peak_rss_mb']:.0f} MB | {med['throughput_mbps']:.1f} Mbit/s |",
    ]
    if args.build:
        timings = bench_build()
        from harness.ns3_install import NS3_MODULES
        lines += ["", f"ns-3.37 build ({len(NS3_MODULES)} modules and their dependencies, the "
                  f"set-up's recipe (docs/setup.md), Python bindings, {os.cpu_count()} jobs):",
                  "", "| case | wall time |", "|---|---|"]
        lines += [f"| {label} | {seconds / 60:.1f} min |" if seconds > 60 else f"| {label} | {seconds:.1f} s |"
                  for label, seconds in timings.items()]
    write_report("simulator", lines, "./vtopa bench simulator" + (" --build" if args.build else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())

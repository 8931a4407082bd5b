"""Benchmark of the co-simulation: stepping overhead, wall time per simulated second, controller time.

    ./vtopa bench cosim                          # all of it (the example co-simulation too)
    ./vtopa bench cosim --from results/cosim-porto-walk   # its summary instead of running it again
    ./vtopa bench cosim --overhead-only          # only the stepping overhead

* Stepping overhead: the example's network (porto, 8 UEs x 20 Mbit/s, fixed
  positions, 20 simulated s) built by the scenario library in a fresh process,
  run (a) in one Simulator::Run, (b) in 1 s slots with the whole per-slot
  interface (SetUavMotion, SetUeMotion and SetDemand for every node, GetLink
  and EndSlot), (c) as (b) with every UE walking at 1.5 m/s (the loss model
  then recomputes LoS on every frame: the cost of mobility, not of stepping).
  CPU seconds of the process while ns-3 runs (the machine is shared; wall
  seconds are reported too).  Repeated, the median reported.
* Wall time per simulated second of each policy of the example co-simulation
  (summary.json), against one vtopa-scenario run of the same length, UEs and
  demands at the static plan's position (a static run).
* Controller time per slot (mean, max) and oracle-static's hindsight search.

Results: bench/results/cosim.md (and printed).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))
from _report import write_report  # noqa: E402

EXAMPLE = REPO / "examples" / "cosim" / "porto-walk.json"

CHILD = r'''
import json, sys, time
sys.path.insert(0, {repo!r})
from harness.ns3_bindings import load_vtopa_scenario
ns = load_vtopa_scenario()
import cppyy
V = cppyy.gbl.ns3.Vector
mode, spec, duration = sys.argv[1], sys.argv[2], float(sys.argv[3])
net = cppyy.gbl.vtopa_cosim.NewScenarioNetwork(True)
net.BuildFromFile(spec)
n = net.GetNUes()
pos = [net.GetUePosition(i) for i in range(n)]
p0 = [(p.x, p.y, p.z) for p in pos]
u = net.GetUavPosition(0); uav = (u.x, u.y, u.z)
dem = [net.GetDemand(i) for i in range(n)]
net.RunUntil(0.0)     # initialise before timing
c, w = time.process_time(), time.perf_counter()
if mode == "once":
    net.RunUntil(duration)
else:
    for k in range(int(duration)):
        net.SetUavMotion(0, V(*uav), V(0, 0, 0))
        for i in range(n):
            if mode == "moving":
                # walk east-west along x, 1.5 m/s, turning every slot (stays within +-1.5 m)
                s = 1.5 if k % 2 == 0 else -1.5
                x = p0[i][0] + (0 if k % 2 == 0 else 1.5)
                net.SetUeMotion(i, V(x, p0[i][1], p0[i][2]), V(s, 0, 0))
            else:
                net.SetUeMotion(i, V(*p0[i]), V(0, 0, 0))
            net.SetDemand(i, dem[i])
        links = [net.GetLink(i) for i in range(n)]
        net.RunUntil(float(k + 1))
        stats = net.EndSlot()
cpu, wall = time.process_time() - c, time.perf_counter() - w
rx = sum(net.GetLedger().Get(i).rxBytes for i in range(n))
print(json.dumps({{"cpu_s": cpu, "wall_s": wall, "rx_bytes": rx,
                   "events": int(cppyy.gbl.ns3.Simulator.GetEventCount())}}))
'''


def overhead(spec: Path, duration: float, repetitions: int) -> dict[str, list[dict]]:
    code = CHILD.format(repo=str(REPO))
    out: dict[str, list[dict]] = {"once": [], "stepped": [], "moving": []}
    for rep in range(repetitions):
        for mode in out:
            print(f"bench cosim: overhead {mode}, repetition {rep + 1}/{repetitions}", file=sys.stderr, flush=True)
            proc = subprocess.run([sys.executable, "-c", code, mode, str(spec), str(duration)],
                                  capture_output=True, text=True, check=True)
            out[mode].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return out


def static_run(run_spec: dict, tmp: Path) -> float:
    from harness.simulate import find_scenario

    path = tmp / "static.json"
    path.write_text(json.dumps(run_spec))
    t = time.perf_counter()
    subprocess.run([str(find_scenario()), f"--spec={path}", f"--result={tmp / 'static.result.json'}"], check=True,
                   capture_output=True)
    return time.perf_counter() - t


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="./vtopa bench cosim", description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="source", help="a co-simulation directory (summary.json) instead of running "
                                                  "the example")
    ap.add_argument("--overhead-only", action="store_true", help="only the stepping overhead")
    ap.add_argument("--repetitions", type=int, default=3, help="repetitions of the overhead runs (default 3)")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds of the overhead runs")
    ap.add_argument("-o", "--output", help="the report (default bench/results/cosim.md)")
    args = ap.parse_args(argv)

    from harness.cosim import load_spec

    cs = load_spec(EXAMPLE)
    lines = [f"Machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start "
             "(shared with other work).", ""]
    with tempfile.TemporaryDirectory(prefix="vtopa-bench-cosim-") as tmp:
        tmp = Path(tmp)
        run_spec = cs.run_spec(duration_s=args.duration)
        run_spec["demands_mbps"] = {u: 20.0 for u in run_spec["demands_mbps"]}
        spec_path = tmp / "overhead.json"
        spec_path.write_text(json.dumps(run_spec))
        res = overhead(spec_path, args.duration, args.repetitions)
        med = {m: {k: statistics.median(r[k] for r in rs) for k in ("cpu_s", "wall_s")} for m, rs in res.items()}
        base = med["once"]["cpu_s"]
        lines += [f"## Stepping overhead ({args.duration:g} simulated s, 8 UEs x 20 Mbit/s, 1 s slots, "
                  f"median of {args.repetitions})", "",
                  "| run | CPU s | wall s | CPU vs one Run | events | received MB |", "|---|---|---|---|---|---|"]
        for m, label in (("once", "one Simulator::Run"), ("stepped", "1 s slots, full per-slot interface"),
                         ("moving", "1 s slots, every UE walking")):
            r0 = res[m][0]
            lines.append(f"| {label} | {med[m]['cpu_s']:.2f} | {med[m]['wall_s']:.2f} | "
                         f"{100 * (med[m]['cpu_s'] / base - 1):+.1f} % | {r0['events']} | "
                         f"{r0['rx_bytes'] / 1e6:.1f} |")
        lines.append("")
        if not args.overhead_only:
            src = Path(args.source) if args.source else tmp / "example"
            if not args.source:
                subprocess.run([sys.executable, "-m", "harness.cosim", str(EXAMPLE), "-o", str(src),
                                "--compare", "static,replan,oracle-static", "--no-figures"], check=True, cwd=REPO)
            source = args.source or f"{EXAMPLE.relative_to(REPO)}, run by this benchmark"
            summary = json.loads((src / "summary.json").read_text())
            pol = summary["policies"]
            static_spec = cs.run_spec()
            import csv
            with (src / "timeseries.csv").open() as f:
                last = [r for r in csv.DictReader(f) if r["policy"] == "static"]
            if last:   # the static plan's position: where its flight ended
                static_spec["uav"] = [float(last[-1][k]) for k in ("uav_x", "uav_y", "uav_z")]
            print("bench cosim: the static run (vtopa-scenario)", file=sys.stderr, flush=True)
            static_wall = static_run(static_spec, tmp)
            d = summary["duration_s"]
            lines += [f"## The example co-simulation ({source}): {d:g} s in {summary['slot_s']:g} s slots", "",
                      f"A static run of the same length (vtopa-scenario, the UEs' peak demands, UAV at "
                      f"{static_spec['uav']}): {static_wall:.1f} s wall, {static_wall / d:.2f} s per simulated s.", "",
                      "| policy | wall s per simulated s | of which ns-3 | controller ms per slot (mean / max) | "
                      "hindsight search s |", "|---|---|---|---|---|"]
            for name, s in pol.items():
                c = s["controller_s_per_slot"]
                lines.append(f"| {name} | {s['wall_s'] / d:.2f} | {s['simulation_s'] / d:.2f} | "
                             f"{1e3 * c['mean']:.1f} / {1e3 * c['max']:.1f} | {s['controller_reset_s']:.2f} |")
            lines.append("")
            lines.append("Wall time per policy includes loading ns-3 through cppyy and building the network "
                         "(one process per policy).")
    path = write_report("cosim", lines, "./vtopa bench cosim " + " ".join(argv or sys.argv[1:]),
                        Path(args.output) if args.output else None)
    print("\n".join(lines))
    print(f"report: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

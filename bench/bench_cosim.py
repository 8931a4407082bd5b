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
* CPU and wall time per simulated second of a short co-simulation (the
  example's first seconds, UAV held, UEs walking) against one vtopa-scenario
  run of the same length, demands and UAV position (a static run); and the
  wall time per simulated second of each policy of the example (summary.json).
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
run_cpu = 0.0
if mode == "once":
    net.RunUntil(duration)
    run_cpu = time.process_time() - c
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
        r = time.process_time()
        net.RunUntil(float(k + 1))
        run_cpu += time.process_time() - r
        stats = net.EndSlot()
cpu, wall = time.process_time() - c, time.perf_counter() - w
rx = sum(net.GetLedger().Get(i).rxBytes for i in range(n))
print(json.dumps({{"cpu_s": cpu, "wall_s": wall, "rx_bytes": rx, "run_cpu_s": run_cpu,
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


def child_cpu(cmd: list[str], **kw) -> tuple[float, float]:
    """(wall, CPU user + system) seconds of a child process."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, **kw)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.perf_counter() - t, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def cosim_vs_static(cs, seconds: float, tmp: Path) -> dict[str, float]:
    """The example's first ``seconds`` with the UAV held at its start (a co-simulation with
    moving UEs, policy python + Hold), against one vtopa-scenario run of the same length,
    demands and UAV position (UEs at their t = 0 positions)."""
    from harness.simulate import find_scenario

    doc = dict(cs.doc)
    doc.update(scene=str(cs.scene_ref), duration_s=seconds, policy="python", backend="ns3",
               controller={"class": "harness.cosim.policies:Hold"})
    doc["mobility"] = dict(doc["mobility"], file=str((EXAMPLE.parent / doc["mobility"]["file"]).resolve()))
    doc.pop("demand_schedule", None)      # the first 15 s have the constant demands
    spec = tmp / "short.json"
    spec.write_text(json.dumps(doc))
    out = tmp / "short"
    wall_c, cpu_c = child_cpu([sys.executable, "-m", "harness.cosim", str(spec), "-o", str(out), "--no-figures",
                               "-q", "--jobs", "1"], cwd=REPO)
    summary = json.loads((out / "summary.json").read_text())["policies"]["python"]
    from harness.cosim import load_spec

    run = load_spec(spec).run_spec()
    for uid in run["demands_mbps"]:
        run["demands_mbps"][uid] = float(doc["demands_mbps"][uid])
    (tmp / "static.json").write_text(json.dumps(run))
    wall_s, cpu_s = child_cpu([str(find_scenario()), f"--spec={tmp / 'static.json'}",
                               f"--result={tmp / 'static.result.json'}"])
    return {"seconds": seconds, "cosim_wall": wall_c, "cosim_cpu": cpu_c,
            "cosim_sim_cpu": summary["simulation_cpu_s"], "static_wall": wall_s, "static_cpu": cpu_s}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="./vtopa bench cosim", description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="source", help="a co-simulation directory (summary.json) instead of running "
                                                  "the example")
    ap.add_argument("--overhead-only", action="store_true", help="only the stepping overhead")
    ap.add_argument("--repetitions", type=int, default=3, help="repetitions of the overhead runs (default 3)")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds of the overhead runs")
    ap.add_argument("--static-duration", type=float, default=6.0,
                    help="simulated seconds of the co-simulation against a static run (default 6)")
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
        med = {m: {k: statistics.median(r[k] for r in rs) for k in ("cpu_s", "wall_s", "run_cpu_s")}
               for m, rs in res.items()}
        lines += [f"## Stepping overhead ({args.duration:g} simulated s, 8 UEs x 20 Mbit/s, 1 s slots, "
                  f"median of {args.repetitions})", "",
                  "| run | CPU s | of which in Simulator::Run | per-slot interface (outside Run) | interface / Run "
                  "| wall s | events | received MB |", "|---|---|---|---|---|---|---|---|"]
        for m, label in (("once", "one Simulator::Run"), ("stepped", "1 s slots, full per-slot interface"),
                         ("moving", "1 s slots, every UE walking")):
            r0 = res[m][0]
            outside = med[m]["cpu_s"] - med[m]["run_cpu_s"]
            lines.append(f"| {label} | {med[m]['cpu_s']:.2f} | {med[m]['run_cpu_s']:.2f} | {outside:.4f} | "
                         f"{100 * outside / med[m]['run_cpu_s']:.3f} % | {med[m]['wall_s']:.2f} | {r0['events']} | "
                         f"{r0['rx_bytes'] / 1e6:.1f} |")
        lines += ["", "The stepped runs process the same events (plus one Stop per slot) and deliver the same "
                  "bytes as the single Run; their overhead is the per-slot interface's CPU time against the "
                  "CPU time inside Simulator::Run, both measured in the same process (robust to the machine's "
                  "load, unlike a comparison of separate runs' totals).", ""]
        if not args.overhead_only:
            src = Path(args.source) if args.source else tmp / "example"
            if not args.source:
                subprocess.run([sys.executable, "-m", "harness.cosim", str(EXAMPLE), "-o", str(src),
                                "--compare", "static,replan,oracle-static", "--no-figures"], check=True, cwd=REPO)
            source = args.source or f"{EXAMPLE.relative_to(REPO)}, run by this benchmark"
            summary = json.loads((src / "summary.json").read_text())
            pol = summary["policies"]
            d = summary["duration_s"]
            print("bench cosim: a short co-simulation against a static run", file=sys.stderr, flush=True)
            cmp = cosim_vs_static(cs, float(args.static_duration or 6.0), tmp)
            n = cmp["seconds"]
            lines += [f"## Per simulated second: co-simulation against a static run ({n:g} s of the example, "
                      "UAV held at its start, UEs walking; the static run: vtopa-scenario, same demands and "
                      "UAV, UEs at their t = 0 positions)", "",
                      "| run | CPU s per simulated s | wall s per simulated s |", "|---|---|---|",
                      f"| static run (vtopa-scenario, whole process) | {cmp['static_cpu'] / n:.2f} | "
                      f"{cmp['static_wall'] / n:.2f} |",
                      f"| co-simulation, inside Simulator::Run | {cmp['cosim_sim_cpu'] / n:.2f} | - |",
                      f"| co-simulation, whole run (parent + worker: Python, cppyy's load of ns-3, the loop) | "
                      f"{cmp['cosim_cpu'] / n:.2f} | {cmp['cosim_wall'] / n:.2f} |", ""]
            lines += [f"## The example co-simulation ({source}): {d:g} s in {summary['slot_s']:g} s slots", "",
                      "Wall times as measured during that run (its policies side by side, as many at a time as "
                      "cores, on a shared machine; its manifest.json gives the load).", "",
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

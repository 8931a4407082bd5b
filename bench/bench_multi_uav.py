"""Benchmark of several UAVs: placement time for K = 1, 2, 3, optimality vs every assignment, ns-3 time per run.

    ./vtopa bench multi_uav [--scenes 3] [--tiny 8] [--ns3-runs 2] [--ns3-duration 1.0]
                            [--only-ns3] [-o bench/results/multi_uav.md]

Porto (cases A and C, paper and airtime models) and random scenes of
bench_optimizer.random_scene: the placement's CPU time, its cost (single-UAV
searches, positions and assignments scored) and what it reaches, for K = 1, 2,
3 and ``auto``.  K = 3 exceeds the two 160 MHz channels, so it runs with
``co_channel=True`` (timing only: interference is not modelled).  Then, on tiny
random scenes, the search against the exhaustive reference (every partition of
the UEs into at most 2 groups, each UAV placed by the exhaustive method).  One
core (BLAS threads pinned to 1).  Last, the ns-3 wall time of one run against K
(porto case C, each K's placement as a ``uavs`` run spec; K = 1 also as ``uav``;
K = 3 co-channel at 160 MHz and on its own channels at 80 MHz), median over
``--ns3-runs`` runs of ``--ns3-duration`` simulated seconds.  Not a test:
nothing asserts.
"""

from __future__ import annotations

import _onecore  # noqa: F401 - pins BLAS threads to one before numpy loads

import os  # noqa: E402

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = _onecore.ROOT

from bench_optimizer import random_scene  # noqa: E402
from optimizer import mcs  # noqa: E402
from optimizer.links import Radio  # noqa: E402
from optimizer.multi import Context, best_search, exhaustive_assignments, place_many  # noqa: E402
from scenes import SCENES_DIR, load_cases, load_scene  # noqa: E402

HEAD = ("| scene | case | model | K | UAVs | CPU s | wall s | single-UAV searches | "
        "positions scored | assignments scored | satisfied | R Mbit/s | LoS | "
        "min separation m |")


def _row(name: str, case: str, model: str, k, scene, dem, polished: bool = False) -> str:
    c0, w0 = time.process_time(), time.perf_counter()
    d = place_many(scene, dem, uavs=k, model=model, polished=polished,
                   co_channel=(k != "auto" and k > 2)).to_dict()
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    mu = d["multi_uav"]
    c = mu["cost"]
    sep = mu["separation_m"]
    return (f"| {name} | {case} | {model} | {k}{' polished' if polished else ''} | {len(d['uavs'])} | {cpu:.2f} | {wall:.2f} | "
            f"{c['single_uav_searches'] or 1} | {c['position_evaluations']} | "
            f"{c['assignment_evaluations']} | {mu['satisfied_count']}/{len(d['ues'])} | "
            f"{d['aggregate_mbps']:.1f} | {d['los_count']} | "
            f"{'-' if sep is None else f'{sep:.1f}'} |")


def porto_rows() -> list[str]:
    scene = load_scene(SCENES_DIR / "porto.json")
    cases = load_cases(SCENES_DIR / "cases.json", scene)
    rows = [HEAD, "|" + "---|" * 14]
    for case, model in (("A", "paper"), ("C", "paper"), ("C", "airtime")):
        for k in (1, 2, 3, "auto"):
            rows.append(_row("porto", case, model, k, scene, cases[case].demands_mbps))
            print(rows[-1], flush=True)
        rows.append(_row("porto", case, model, 2, scene, cases[case].demands_mbps, True))
        print(rows[-1], flush=True)
    return rows


def random_rows(n: int) -> list[str]:
    rng = np.random.default_rng(2024)
    rows = [HEAD, "|" + "---|" * 14]
    for i in range(n):
        sd, dem = random_scene(rng, i)
        sc = load_scene(sd)
        for k in (1, 2, 3):
            rows.append(_row(f"random-{i} ({len(sc.buildings)} bldg, {len(sc.ues)} UEs)", "-",
                             "paper", k, sc, dem))
            print(rows[-1], flush=True)
    return rows


def tiny_scene(rng: np.random.Generator, i: int) -> tuple[dict, dict]:
    """40 m x 40 m, one or two box buildings 8-20 m tall, 5 UEs, demands MCS 0-9."""
    bl = []
    for j in range(int(rng.integers(1, 3))):
        x0, y0 = rng.uniform(8, 26, 2)
        w, h = rng.uniform(3, 8, 2)
        top = float(round(rng.uniform(8, 20), 1))
        fp = [[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]]
        bl.append({"id": f"B{j + 1}", "bottom_corners": [[x, y, 0.0] for x, y in fp],
                   "top_corners": [[x, y, top] for x, y in fp]})
    ues = []
    while len(ues) < 5:
        p = [float(round(v, 1)) for v in rng.uniform(1, 39, 2)]
        if any(b["bottom_corners"][0][0] - 0.5 <= p[0] <= b["bottom_corners"][1][0] + 0.5 and
               b["bottom_corners"][0][1] - 0.5 <= p[1] <= b["bottom_corners"][2][1] + 0.5
               for b in bl):
            continue
        ues.append({"id": f"U{len(ues) + 1}", "position": p + [1.5]})
    sd = {"format": "vtopa-scene/1", "name": f"tiny-{i}",
          "venue": {"x": [0, 40], "y": [0, 40], "z": [0, 40]}, "buildings": bl, "ues": ues}
    return sd, {u["id"]: mcs.RATES_MBPS[int(rng.integers(0, 10))] for u in ues}


def tiny_rows(n: int) -> list[str]:
    """The search (PSO per UAV) against every assignment (exhaustive per UAV), K = 2."""
    rng = np.random.default_rng(7)
    radio = Radio(tx_power_dbm=-5.0)    # short links: one UAV cannot serve everything
    rows = ["| scene | buildings | demands (MCS) | search: satisfied, R, LoS | polished | "
            "exhaustive | search = exhaustive | polished = exhaustive | search CPU s | "
            "polished CPU s | exhaustive CPU s | partitions |", "|" + "---|" * 12]
    same = same_p = 0
    for i in range(n):
        sd, dem = tiny_scene(rng, i)
        sc = load_scene(sd)
        c0 = time.process_time()
        h = best_search(Context(sc, dem, "paper", radio, 20.0, "paper", None, "pso", 0, 5.0, {}),
                        2)
        t_h = time.process_time() - c0
        c0 = time.process_time()
        hp = best_search(Context(sc, dem, "paper", radio, 20.0, "paper", None, "pso", 0, 5.0,
                                 {}), 2, polished=True)
        t_p = time.process_time() - c0
        c0 = time.process_time()
        ref, count = exhaustive_assignments(
            Context(sc, dem, "paper", radio, 20.0, "paper", None, "exhaustive", 0, 5.0, {}), 2)
        t_e = time.process_time() - c0

        def trio(cfg) -> tuple[int, float, int]:
            return (int(cfg.joint.satisfied[0].sum()), round(float(cfg.joint.R[0]), 3),
                    int(cfg.joint.los[0].sum()))
        a, p, b = trio(h), trio(hp), trio(ref)
        same += a == b
        same_p += p == b
        mix = ",".join(str(mcs.mcs_for_demand(v)) for v in dem.values())
        rows.append(f"| {sd['name']} | {len(sd['buildings'])} | {mix} | {a[0]}, {a[1]:g}, {a[2]} | "
                    f"{p[0]}, {p[1]:g}, {p[2]} | {b[0]}, {b[1]:g}, {b[2]} | "
                    f"{'yes' if a == b else 'NO'} | {'yes' if p == b else 'NO'} | {t_h:.2f} | "
                    f"{t_p:.2f} | {t_e:.2f} | {count} |")
        print(rows[-1], flush=True)
    rows.append(f"\nOn (satisfied, R, LoS) the search equals the exhaustive reference in "
                f"{same} of {n} tiny scenes, the polished search (`--polish`) in {same_p} of "
                f"{n}.")
    return rows


def _ns3_spec(scene_path: Path, dem: dict, placement: dict, width: int, as_uav: bool,
              duration: float, run: int) -> dict:
    """The run spec of a placement: ``uav`` (K = 1 only) or ``uavs`` with the channels of ``width``."""
    from optimizer.channels import CHANNELS, assign_channels

    spec = {"format": "vtopa-run/1", "scene": str(scene_path), "demands_mbps": dem, "run": run,
            "duration_s": duration, "warmup_s": min(0.5, duration / 2),
            "radio": {"channel_width_mhz": width}}
    if as_uav:
        spec["uav"] = placement["position"]
        spec["radio"]["channel_number"] = CHANNELS[width][0]
        return spec
    k = len(placement["uavs"])
    co = k > len(CHANNELS[width])
    spec["uavs"] = [{"position": u["position"], "channel": ch, "ues": u["ues"]}
                    for u, ch in zip(placement["uavs"], assign_channels(k, width, co))]
    if co:
        spec["co_channel"] = True
    return spec


def ns3_rows(runs: int, duration: float) -> list[str]:
    """The scenario program's wall time per run against K (porto case C), median over runs."""
    import json
    import tempfile

    from harness.simulate import run_simulation

    scene_path = SCENES_DIR / "porto.json"
    scene = load_scene(scene_path)
    dem = dict(load_cases(SCENES_DIR / "cases.json", scene)["C"].demands_mbps)
    rows = ["| K | spec | width MHz | channels | wall s (median) | Simulator::Run s | events | "
            "aggregate Mbit/s | served UEs (>= 10 %) | associated UEs |", "|" + "---|" * 10]
    configs = [(1, 160, True), (1, 160, False), (2, 160, False), (3, 160, False), (3, 80, False)]
    placements = {k: place_many(scene, dem, uavs=k, co_channel=k > 2).to_dict() for k in (1, 2, 3)}
    with tempfile.TemporaryDirectory(prefix="bench-multi-ns3-") as tmp:
        for k, width, as_uav in configs:
            walls, sims, last = [], [], None
            for run in range(1, runs + 1):
                spec = _ns3_spec(scene_path, dem, placements[k], width, as_uav, duration, run)
                path = Path(tmp) / f"k{k}-{width}-{int(as_uav)}-{run}.json"
                path.write_text(json.dumps(spec))
                t0 = time.perf_counter()
                last = run_simulation(path, path.with_suffix(".result.json"))
                walls.append(time.perf_counter() - t0)
                sims.append(last["simulation_seconds"])
            served = sum(1 for u in last["ues"] if u["throughput_mbps"] >= 0.1 * u["offered_mbps"])
            chans = (str(last["phy"]["channel_number"]) if as_uav else
                     ", ".join(str(u["channel_number"]) for u in last["uavs"]))
            assoc = ("-" if as_uav else
                     f"{sum(1 for u in last['ues'] if u.get('uav') is not None)}/{len(last['ues'])}")
            rows.append(f"| {k} | {'uav' if as_uav else 'uavs'} | {width} | {chans} | "
                        f"{float(np.median(walls)):.2f} | {float(np.median(sims)):.2f} | "
                        f"{last['events']:,} | {last['aggregate']['throughput_mbps']:.1f} | "
                        f"{served}/{len(last['ues'])} | {assoc} |")
            print(rows[-1], flush=True)
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=3, help="random scenes (default 3)")
    ap.add_argument("--tiny", type=int, default=8,
                    help="tiny scenes for the optimality check (default 8)")
    ap.add_argument("--ns3-runs", type=int, default=2,
                    help="ns-3 runs per K for the simulator's time (default 2; 0: none)")
    ap.add_argument("--ns3-duration", type=float, default=1.0,
                    help="simulated seconds of each ns-3 run, 0.5 s of warm-up (default 1.0)")
    ap.add_argument("--only-ns3", action="store_true", help="only the ns-3 part")
    ap.add_argument("-o", "--output", type=Path,
                    default=ROOT / "bench" / "results" / "multi_uav.md",
                    help="the Markdown report (default bench/results/multi_uav.md)")
    args = ap.parse_args(argv)
    cmd = "./vtopa bench multi_uav" + (
        f" --scenes {args.scenes}" if args.scenes != 3 else "") + (
        f" --tiny {args.tiny}" if args.tiny != 8 else "") + (
        f" --ns3-runs {args.ns3_runs}" if args.ns3_runs != 2 else "") + (
        f" --ns3-duration {args.ns3_duration:g}" if args.ns3_duration != 1.0 else "") + (
        " --only-ns3" if args.only_ns3 else "")
    out = ["# Multi-UAV placement benchmark\n", f"Command: `{cmd}`  ",
           f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
           f"(run on one: BLAS threads = 1), Python {platform.python_version()}, numpy "
           f"{np.__version__}; date {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.  ",
           "CPU seconds of this process (time.process_time); wall seconds depend on the "
           "machine's other jobs. Per-UAV method PSO (seed 0), objective paper. K = 3 runs "
           "with co_channel (160 MHz has two channels; timing only). K = 1 is place(); "
           "`auto` stops at the first K that satisfies every UE (LoS and demand met; "
           "airtime: served).\n"]
    if not args.only_ns3:
        out.append("## Porto\n")
        out += porto_rows()
        out.append(f"\n## {args.scenes} random scenes (bench_optimizer.random_scene, seed 2024)\n")
        out += random_rows(args.scenes)
        out.append(f"\n## Optimality against every assignment ({args.tiny} tiny scenes, K = 2)\n")
        out.append("40 m x 40 m, 1-2 box buildings, 5 UEs with demands of MCS 0-9, paper model with "
                   "a -5 dBm transmitter (780 Mbit/s reach 8.6 m, 58.5 Mbit/s 85 m: often no K = 2 placement satisfies every UE). Reference: each of "
                   "the 16 partitions of the UEs into at most 2 groups, each group's UAV placed by "
                   "the exhaustive method; the columns compared are the joint key's additive ones.\n")
        out += tiny_rows(args.tiny)
    if args.ns3_runs > 0:
        out.append(f"\n## ns-3 time per run against K (porto case C, {args.ns3_duration:g} s simulated, "
                   f"median of {args.ns3_runs} runs)\n")
        out.append("Each K's placement (place_many, paper model, PSO seed 0) as a run spec: `uav` "
                   "(K = 1, today's spec) or `uavs` (each UAV its own channel, its UEs assigned). "
                   "K = 3 at 160 MHz shares channel 50 (co_channel: ns-3 simulates the "
                   "interference), at 80 MHz each UAV has its own channel. Wall seconds of the "
                   "whole run (process start to result), Simulator::Run's own, on the machine's "
                   "other load; served and associated as ns-3 measured them.\n")
        out += ns3_rows(args.ns3_runs, args.ns3_duration)
    text = "\n".join(out) + "\n"
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(text)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()

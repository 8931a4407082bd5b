"""Benchmark of the optimiser: wall time, LoS test rate, PSO optimality on random scenes.

    ./vtopa bench optimizer [--seeds 20] [--scenes 20] [-o bench/results/optimizer.md]

Runs on one core (BLAS threads pinned to 1 before numpy loads).  Writes a
Markdown report and copies it between the markers in docs/optimizer.md
(``--no-docs`` to skip).  Not a test: nothing asserts.
"""

from __future__ import annotations

import _onecore  # noqa: F401 - pins BLAS threads to one before numpy loads

import os  # noqa: E402

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = _onecore.ROOT

import optimizer  # noqa: E402
from optimizer import los, mcs  # noqa: E402
from optimizer.geometry import scene_triangles  # noqa: E402
from optimizer.links import make_model  # noqa: E402
from optimizer.problem import Problem  # noqa: E402
from scenes import SCENES_DIR, SceneError, load_cases, load_scene  # noqa: E402


def porto_table(seeds: int, model: str) -> tuple[list[str], dict]:
    scene = load_scene(SCENES_DIR / "porto.json")
    cases = load_cases(SCENES_DIR / "cases.json", scene)
    rows = ["| case | PSO CPU s (median, max) | PSO wall s (median) | exhaustive CPU s | "
            "candidates | R_pso / R_exh (min) "
            "| LoS count = exhaustive's | same position | tied (PSO visited, median / "
            "whole set) |", "|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    for c in "ABC":
        dem = cases[c].demands_mbps
        t0 = time.process_time()
        ex = optimizer.place(scene, dem, method="exhaustive", model=model)
        t_ex = time.process_time() - t0
        times, walls, ratios, los_ok, same, tv = [], [], [], 0, 0, []
        for seed in range(seeds):
            t0, w0 = time.process_time(), time.perf_counter()
            p = optimizer.place(scene, dem, method="pso", model=model, seed=seed)
            times.append(time.process_time() - t0)
            walls.append(time.perf_counter() - w0)
            ratios.append(p.aggregate_mbps / ex.aggregate_mbps)
            los_ok += p.los_count == ex.los_count
            same += list(p.position) == list(ex.position)
            tv.append(p.tied_visited)
        rows.append(f"| {c} | {statistics.median(times):.3f}, {max(times):.3f} | "
                    f"{statistics.median(walls):.3f} | {t_ex:.2f} | "
                    f"{ex.candidates} | {min(ratios):.4f} | {los_ok}/{seeds} | {same}/{seeds} | "
                    f"{statistics.median(tv):.0f} / {ex.tied_total} |")
        summary[c] = {"position": list(ex.position), "R": ex.aggregate_mbps,
                      "los": ex.los_count, "tied_total": ex.tied_total}
    return rows, summary


def los_rate() -> list[str]:
    scene = load_scene(SCENES_DIR / "porto.json")
    tri = scene_triangles(scene)
    prob = Problem.build(scene, {u: 58.5 for u in scene.ue_ids}, make_model("paper", scene))
    pts = prob.grid.points(prob.valid_idx)
    ue = scene.ue_positions()
    los.COUNTERS["pairs"] = 0
    t0 = time.process_time()
    vis = los.line_of_sight(pts, ue, tri)
    dt = time.process_time() - t0
    pairs = los.COUNTERS["pairs"]
    segs = vis.size
    rng = np.random.default_rng(0)
    a = rng.uniform([0, 0, 0.5], [100, 100, 60], (200_000, 3))
    b = rng.uniform([0, 0, 0.5], [100, 100, 60], (200_000, 3))
    los.COUNTERS["pairs"] = 0
    t1 = time.process_time()
    los.segments_blocked(a, b, tri)
    dt2 = time.process_time() - t1
    pairs2 = los.COUNTERS["pairs"]
    return [
        "| workload | segments | triangles | exact segment-triangle tests | CPU s | "
        "tests / s | segments / s |", "|---|---|---|---|---|---|---|",
        f"| porto grid x 8 UEs (`line_of_sight`, shared origin) | {segs} | {len(tri)} | {pairs} | "
        f"{dt:.2f} | {pairs / dt:.3g} | {segs / dt:.3g} |",
        f"| 200 000 random segments (`segments_blocked`, general) | {len(a)} | {len(tri)} | "
        f"{pairs2} | {dt2:.2f} | {pairs2 / dt2:.3g} | {len(a) / dt2:.3g} |",
        f"\n(Broad phase: a segment meets a building's box before its triangles are tested; "
        f"without it the porto grid would need {segs * len(tri)} tests.)",
    ]


def star(rng: np.random.Generator, cx: float, cy: float, r: float) -> np.ndarray:
    k = int(rng.integers(5, 10))
    ang = np.sort(rng.uniform(0, 2 * math.pi, k))
    ang = np.linspace(0, 2 * math.pi, k, endpoint=False) + ang[0] if np.diff(ang).min() < 0.2 \
        else ang
    rad = rng.uniform(0.35, 1.0, k) * r
    return np.round(np.column_stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)]), 2)


def random_scene(rng: np.random.Generator, i: int) -> tuple[dict, dict]:
    slots = [(25, 25), (75, 25), (25, 75), (75, 75), (50, 50)]
    rng.shuffle(slots)
    nb = int(rng.integers(2, 5))
    buildings = []
    for j in range(nb):
        cx, cy = slots[j]
        fp = star(rng, cx + rng.uniform(-5, 5), cy + rng.uniform(-5, 5), rng.uniform(10, 18))
        h = float(round(rng.uniform(8, 30), 1))
        buildings.append({"id": f"B{j + 1}", "bottom_corners": [[x, y, 0.0] for x, y in fp],
                          "top_corners": [[x, y, h] for x, y in fp]})
    nu = int(rng.integers(5, 21))
    ues = []
    while len(ues) < nu:
        p = [float(round(v, 2)) for v in rng.uniform(2, 98, 2)] + [1.5]
        cand = {"format": "vtopa-scene/1", "name": "x", "venue": {"x": [0, 100], "y": [0, 100],
                "z": [0, 100]}, "buildings": buildings,
                "ues": ues + [{"id": f"U{len(ues) + 1}", "position": p}]}
        try:
            load_scene(cand)
        except SceneError:
            continue
        ues = cand["ues"]
    scene = dict(cand, name=f"random-{i}")
    demand = {u["id"]: mcs.RATES_MBPS[int(rng.integers(0, 8))] for u in ues}
    return scene, demand


def random_table(n: int) -> list[str]:
    rng = np.random.default_rng(2024)
    rows = ["| scene | buildings | UEs | MCS mix | candidates (paper) | R_pso / R_exh paper | "
            "LoS pso / exh paper | R_pso / R_exh itu | LoS pso / exh itu | PSO CPU s paper, itu "
            "| exhaustive CPU s paper, itu |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    ratios: dict[str, list[float]] = {"paper": [], "itu": []}
    for i in range(n):
        sd, dem = random_scene(rng, i)
        scene = load_scene(sd)
        cells, t_p, t_e, cand = [], [], [], 0
        for model in ("paper", "itu"):
            t0 = time.process_time()
            ex = optimizer.place(scene, dem, method="exhaustive", model=model)
            t_e.append(time.process_time() - t0)
            t0 = time.process_time()
            p = optimizer.place(scene, dem, method="pso", seed=0, model=model)
            t_p.append(time.process_time() - t0)
            ratio = p.aggregate_mbps / ex.aggregate_mbps
            ratios[model].append(ratio)
            cells += [f"{ratio:.4f}", f"{p.los_count} / {ex.los_count}"]
            cand = cand or ex.candidates
        mix = ",".join(str(mcs.mcs_for_demand(v)) for v in dem.values())
        rows.append(f"| {i} | {len(scene.buildings)} | {len(scene.ues)} | {mix} | {cand} | "
                    + " | ".join(cells)
                    + f" | {t_p[0]:.3f}, {t_p[1]:.3f} | {t_e[0]:.2f}, {t_e[1]:.2f} |")
    for model, r in ratios.items():
        rows.append(f"\n`{model}`: minimum ratio {min(r):.4f}, mean {statistics.mean(r):.4f} "
                    f"over {n} scenes (scene seed 2024; PSO seed 0).")
    return rows


DOCS = ROOT / "docs" / "optimizer.md"
START, END = "<!-- bench:optimizer:start -->", "<!-- bench:optimizer:end -->"


def update_docs(report: str, docs: Path = DOCS) -> None:
    """Copy the report's sections between the markers of docs/optimizer.md."""
    body = report.split("\n", 1)[1].replace("\n## ", "\n### ")
    text = docs.read_text()
    if START not in text or END not in text:
        raise SystemExit(f"{docs}: markers {START} / {END} not found")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    docs.write_text(f"{head}{START}\n{body.strip()}\n{END}{tail}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="PSO seeds per porto case")
    ap.add_argument("--scenes", type=int, default=20, help="random scenes")
    ap.add_argument("-o", "--output", type=Path,
                    default=ROOT / "bench" / "results" / "optimizer.md")
    ap.add_argument("--no-docs", action="store_true", help="do not update docs/optimizer.md")
    ap.add_argument("--docs-only", action="store_true",
                    help="only copy the existing report into docs/optimizer.md")
    args = ap.parse_args(argv)
    if args.docs_only:
        update_docs(args.output.read_text())
        return
    cmd = "./vtopa bench optimizer" + (
        f" --seeds {args.seeds}" if args.seeds != 20 else "") + (
        f" --scenes {args.scenes}" if args.scenes != 20 else "")
    out = [f"# Optimiser benchmark\n", f"Command: `{cmd}`  ",
           f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
           f"(run on one: BLAS threads = 1), Python {platform.python_version()}, numpy "
           f"{np.__version__}; date {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.  ",
           "Times are CPU seconds of this process (time.process_time), which stay meaningful "
           "when other jobs share the cores; wall time is given for PSO too.\n"]
    for model in ("paper", "itu"):
        rows, summary = porto_table(args.seeds, model)
        out.append(f"## Porto, model `{model}`: PSO ({args.seeds} seeds) vs exhaustive\n")
        out += rows
        out.append("\nExhaustive optima: " + "; ".join(
            f"{c}: ({', '.join(f'{v:g}' for v in s['position'])}), R = {s['R']:g} Mbit/s, "
            f"{s['los']} LoS" for c, s in summary.items()) + "\n")
    out.append("## LoS test rate\n")
    out += los_rate()
    out.append(f"\n## R_pso / R_exhaustive on {args.scenes} random scenes\n")
    out.append("Random non-convex (star-shaped) buildings, 2-4 per scene, 8-30 m tall; 5-20 UEs "
               "outside them; each UE a random MCS 0-7.\n")
    out += random_table(args.scenes)
    text = "\n".join(out) + "\n"
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(text)
    if not args.no_docs:
        update_docs(text)
    print(text)


if __name__ == "__main__":
    main()

"""The paper's Table 3, measured: PSO (VTOPA), exhaustive, RLTOPA and centroid.

    ./vtopa bench table3 [--scenes 20] [--seeds 3] [-o bench/results/table3.md]

For the three porto cases and random scenes (the generator of
bench_optimizer.py), each method's wall time, peak memory, fitness
evaluations (distinct positions scored), LoS links and R / R_exhaustive.
Peak memory is the tracemalloc peak of one method call (numpy arrays
included) on an already set-up problem, measured in a second, separate call so
that tracing does not slow the timed one; the common set-up is listed apart.  Runs on one core (BLAS threads pinned to 1).  Not a test:
nothing asserts.
"""

from __future__ import annotations

import _onecore  # noqa: F401 - pins BLAS threads to one before numpy loads

import os  # noqa: E402

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = _onecore.ROOT

from bench_optimizer import random_scene  # noqa: E402
from optimizer.api import build_problem  # noqa: E402
from optimizer.methods import METHODS as METHODS_REGISTRY  # noqa: E402
from scenes import SCENES_DIR, load_cases, load_scene  # noqa: E402
from _report import write_report  # noqa: E402

METHODS = ("pso", "exhaustive", "rltopa", "centroid")
LABELS = {"pso": "VTOPA (PSO)", "exhaustive": "exhaustive", "rltopa": "RLTOPA (Q-learning)",
          "centroid": "centroid"}
STOCHASTIC = {"pso", "rltopa"}


def timed_then_traced(fn, *args, **kwargs) -> tuple[object, float, float]:
    """fn's result, the wall time of one call, and the tracemalloc peak (MB) of a second."""
    w0 = time.perf_counter()
    out = fn(*args, **kwargs)
    wall = time.perf_counter() - w0
    tracemalloc.start()
    fn(*args, **kwargs)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return out, wall, peak / 2**20


def measure(problem, method: str, seed: int) -> dict:
    """One method on a set-up problem: time, memory, evaluations and what it found."""
    res, wall, peak = timed_then_traced(METHODS_REGISTRY[method], problem, seed=seed)
    ev = problem.evaluate_indices(np.array([res.best]))
    return {"wall": wall, "peak_mb": peak, "evals": res.evaluations,
            "R": float(ev.R[0]), "los": int(ev.n_los[0]),
            "episodes": res.info.get("converged_episode")}


def setup(scene, demands: dict) -> tuple[object, dict]:
    """Algorithm 1's set-up, common to every method: time and peak memory."""
    problem, wall, peak = timed_then_traced(build_problem, scene, demands)
    return problem, {"wall": wall, "peak_mb": peak, "candidates": len(problem.valid_idx)}


def run_scene(scene, demands: dict, seeds: int) -> dict[str, list[dict]]:
    problem, su = setup(scene, demands)
    out: dict[str, list[dict]] = {"setup": [su]}
    for m in METHODS:
        out[m] = [measure(problem, m, s) for s in (range(seeds) if m in STOCHASTIC else [0])]
    r_ex = out["exhaustive"][0]["R"]
    for m in METHODS:
        for row in out[m]:
            row["ratio"] = row["R"] / r_ex if r_ex > 0 else float("nan")
            row["los_ex"] = out["exhaustive"][0]["los"]
    return out


def _med(rows: list[dict], k: str) -> float:
    return statistics.median(r[k] for r in rows)


def porto_rows(seeds: int, progress) -> list[str]:
    scene = load_scene(SCENES_DIR / "porto.json")
    cases = load_cases(SCENES_DIR / "cases.json", scene)
    rows = ["| case | method | wall s (median) | peak memory MB | evaluations | R Mbit/s | "
            "R / R_exh (min over seeds) | LoS (exhaustive's) | RLTOPA converged at episode |",
            "|---|---|---|---|---|---|---|---|---|"]
    for c in "ABC":
        progress(f"porto {c}")
        res = run_scene(scene, cases[c].demands_mbps, seeds)
        su = res["setup"][0]
        rows.append(f"| {c} | set-up (common) | {su['wall']:.3f} | {su['peak_mb']:.1f} | "
                    f"{su['candidates']} candidates | | | | |")
        for m in METHODS:
            rs = res[m]
            conv = ", ".join(str(r["episodes"]) for r in rs) if m == "rltopa" else ""
            rows.append(f"| {c} | {LABELS[m]} | {_med(rs, 'wall'):.3f} | {max(r['peak_mb'] for r in rs):.1f} "
                        f"| {_med(rs, 'evals'):.0f} | {_med(rs, 'R'):.1f} "
                        f"| {min(r['ratio'] for r in rs):.4f} "
                        f"| {min(r['los'] for r in rs)}-{max(r['los'] for r in rs)} ({rs[0]['los_ex']}) "
                        f"| {conv} |")
    return rows


def random_rows(n: int, seeds: int, progress) -> list[str]:
    rng = np.random.default_rng(2024)
    per: dict[str, list[dict]] = {m: [] for m in ("setup", *METHODS)}
    for i in range(n):
        progress(f"random scene {i + 1}/{n}")
        sd, dem = random_scene(rng, i)
        res = run_scene(load_scene(sd), dem, seeds)
        for m in per:
            per[m] += res[m]
    rows = ["| method | wall s median (max) | peak memory MB median (max) | evaluations median "
            "| R / R_exh mean (min) | LoS = exhaustive's | runs |",
            "|---|---|---|---|---|---|---|"]
    su = per["setup"]
    rows.append(f"| set-up (common) | {_med(su, 'wall'):.3f} ({max(r['wall'] for r in su):.3f}) "
                f"| {_med(su, 'peak_mb'):.1f} ({max(r['peak_mb'] for r in su):.1f}) "
                f"| {_med(su, 'candidates'):.0f} candidates | | | {len(su)} |")
    for m in METHODS:
        rs = per[m]
        rows.append(f"| {LABELS[m]} | {_med(rs, 'wall'):.3f} ({max(r['wall'] for r in rs):.3f}) "
                    f"| {_med(rs, 'peak_mb'):.1f} ({max(r['peak_mb'] for r in rs):.1f}) "
                    f"| {_med(rs, 'evals'):.0f} "
                    f"| {statistics.mean(r['ratio'] for r in rs):.4f} ({min(r['ratio'] for r in rs):.4f}) "
                    f"| {sum(r['los'] >= r['los_ex'] for r in rs)} / {len(rs)} | {len(rs)} |")
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=20, help="random scenes (default 20)")
    ap.add_argument("--seeds", type=int, default=3,
                    help="seeds of the stochastic methods (PSO, RLTOPA) per scene (default 3)")
    ap.add_argument("-o", "--output", type=Path, default=None,
                    help="report (default bench/results/table3.md)")
    args = ap.parse_args(argv)

    def progress(msg: str) -> None:
        print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    porto = porto_rows(args.seeds, progress)
    rand = random_rows(args.scenes, args.seeds, progress)
    cmd = "./vtopa bench table3" + (f" --scenes {args.scenes}" if args.scenes != 20 else "") \
        + (f" --seeds {args.seeds}" if args.seeds != 3 else "")
    lines = [
        "# Table 3 measured: VTOPA (PSO) vs RLTOPA vs exhaustive vs centroid", "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores (one used: BLAS threads = 1), "
        f"Python {platform.python_version()}, numpy {np.__version__}; "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {time.perf_counter() - t0:.0f} s "
        "in all.  Paper link model; PSO with Table 1's options; RLTOPA with the defaults of "
        "optimizer/rltopa.py (400 episodes x 120 steps, Dyna-Q with 20 sweeps); "
        f"{args.seeds} seeds for PSO and RLTOPA.  A method's wall time and peak memory "
        "(tracemalloc, numpy included) exclude Algorithm 1's set-up (spheres, P_a, the "
        "valid positions), which every method shares and which is listed on its own row; "
        "evaluations are distinct positions scored.", "",
        "## Porto use cases A-C", "", *porto, "",
        f"## {args.scenes} random scenes (bench_optimizer.py's generator, seed 2024)", "", *rand,
    ]
    if args.output is None:
        write_report("table3", lines, cmd)
    else:
        args.output.write_text("\n".join([*lines, "", f"Command: `{cmd}`", ""]))
        print("\n".join(lines))


if __name__ == "__main__":
    main()

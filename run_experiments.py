#!/usr/bin/env python3
"""Reproduce the VTOPA paper's evaluation, or run any campaign of simulations.

With no arguments: the shipped Porto-like scene, use cases A, B and C, 30 ns-3
runs each at VTOPA's optimal position and 10 m left, right, front, back and
up (5 s per run, 1 s warm-up), then the tables and figures, in
results/paper-porto/.  --quick is the smoke version (2 short runs each).

    ./vtopa run                                # the full reproduction
    ./vtopa run --quick                        # a couple of minutes on 2 cores
    ./vtopa run campaigns/sweep.yaml --jobs 2  # a campaign file
    ./vtopa run --executor dask --scheduler tcp://HOST:8786
    ./vtopa run --from-images DIR --quick      # images -> scene -> optimiser -> ns-3

Interrupted campaigns resume: a rerun executes only the missing runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from harness import aggregate  # noqa: E402
from harness.campaign import (QUICK, CampaignError, default_campaign, load_campaign,  # noqa: E402
                              parse_campaign)
from harness.executors import make_executor  # noqa: E402
from harness.runner import run_campaign  # noqa: E402


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="run_experiments.py", description=__doc__.split("\n\n")[0],
                                     epilog="Campaign files: docs/campaigns.md.",
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("campaign", nargs="?", help="a campaign file (YAML or JSON, vtopa-campaign/1); "
                        "default: the paper's evaluation")
    parser.add_argument("--quick", action="store_true", help="smoke campaign: 2 runs of 1.5 s per position")
    parser.add_argument("--out", help="results directory (default: results/<campaign name>/)")
    parser.add_argument("--jobs", "-j", type=int, help="parallel runs (default: all cores)")
    parser.add_argument("--executor", choices=["local", "dask"], default="local")
    parser.add_argument("--scheduler", help="Dask scheduler address tcp://HOST:PORT, or local[:N] for a LocalCluster")
    parser.add_argument("--runs", type=int, help="runs per position (overrides the campaign)")
    parser.add_argument("--duration", type=float, help="simulated seconds per run, warm-up included")
    parser.add_argument("--warmup", type=float, help="warm-up seconds per run")
    parser.add_argument("--cases", help="comma-separated use cases, e.g. A,C")
    parser.add_argument("--mcs", help="one MCS mix instead of the cases: an MCS index per UE in the scene's "
                        "order, e.g. 0,0,1,1,0,0,2,2")
    parser.add_argument("--from-images", metavar="DIR", help="extract the scene from an image set (views.json "
                        "and its images, see docs/vision.md) and run the campaign on it; without --mcs every "
                        "extracted UE demands MCS 0 (use case A)")
    parser.add_argument("--positions", help="comma-separated positions, e.g. optimal,rltopa,left,up "
                                             "(optimal = the campaign's optimiser method; rltopa, "
                                             "pso, exhaustive, centroid = that method's answer)")
    parser.add_argument("--name", help="campaign name (names the default results directory)")
    parser.add_argument("--timeout", type=float, help="wall-time limit per run in seconds")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--prune", action="store_true",
                        help="when every run is done, delete stored runs this campaign does not "
                             "name (results of an older simulator build or dropped parameters)")
    return parser.parse_args(argv)


def resolve_campaign(args: argparse.Namespace, scene_override: Path | None = None):
    """The campaign file (or the default) with the command line's overrides."""
    base = load_campaign(args.campaign) if args.campaign else default_campaign()
    data = dict(base.raw)
    if scene_override is not None:
        data["scenes"] = [str(scene_override)]
        data["name"] = data.get("name", "campaign") + "-images"
        if not args.mcs and not args.cases:
            ues = json.loads(scene_override.read_text())["ues"]
            data["mcs"] = [[0] * len(ues)]
            data.pop("cases", None)
            data.pop("demands", None)
    if args.quick:
        data.update({k: v for k, v in QUICK.items() if k != "name_suffix"})
        data["name"] = data.get("name", "campaign") + QUICK["name_suffix"]
    for flag, key in (("runs", "runs"), ("duration", "duration_s"), ("warmup", "warmup_s"),
                      ("timeout", "timeout_s"), ("name", "name")):
        if getattr(args, flag) is not None:
            data[key] = getattr(args, flag)
    if args.cases:
        data["cases"] = [c.strip() for c in args.cases.split(",") if c.strip()]
        data.pop("mcs", None)
        data.pop("demands", None)
    if args.mcs:
        try:
            data["mcs"] = [[int(v) for v in args.mcs.split(",")]]
        except ValueError:
            raise CampaignError(f"--mcs {args.mcs}: expected comma-separated MCS indices, e.g. 0,0,1") from None
        data.pop("cases", None)
        data.pop("demands", None)
    if args.positions:
        data["positions"] = [p.strip() for p in args.positions.split(",") if p.strip()]
    return parse_campaign(data, base.source, base.base_dir)


def extract_scene(args: argparse.Namespace) -> Path:
    """Run the vision pipeline on --from-images and keep the scene in a file."""
    import tempfile

    from vision import scene_from_images
    from vision.errors import VisionError

    try:
        scene = scene_from_images(args.from_images)
    except VisionError as exc:
        raise CampaignError(f"--from-images: {exc}") from exc
    path = Path(tempfile.mkdtemp(prefix="vtopa-images-")) / "scene-from-images.json"
    path.write_text(json.dumps(scene, indent=2))
    return path


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        scene = extract_scene(args) if args.from_images else None
        campaign = resolve_campaign(args, scene)
        executor = make_executor(args.executor, args.jobs, args.scheduler)
    except (CampaignError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else ROOT / "results" / campaign.name
    if scene is not None:
        out.mkdir(parents=True, exist_ok=True)
        kept = out / "scene-from-images.json"
        kept.write_text(scene.read_text())
        campaign = resolve_campaign(args, kept)  # the campaign names the kept copy
        print(f"scene extracted from {args.from_images}: {kept}")
    print(f"campaign {campaign.name} -> {out}  ({executor.describe()})", flush=True)
    try:
        report = run_campaign(campaign, out, executor, show_progress=not args.no_progress,
                              log=lambda m: print(m, flush=True), command=[sys.argv[0], *(argv or sys.argv[1:])],
                              prune=args.prune)
    except CampaignError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        executor.close()
    print(f"\nruns: {report.runs_total} in the campaign, {report.runs_reused} reused, "
          f"{report.runs_executed} executed, {report.runs_failed} failed")
    if report.interrupted:
        print("interrupted: the finished runs are stored; run the same command again to resume.")
        return 130
    if report.summary is not None and not report.summary.empty:
        cols = ["workload", "position", "runs", "median_throughput_mbps", "median_delay_ms", "los_ues", "ues"]
        print("\n" + aggregate.to_markdown(report.summary[cols]))
    if report.headline is not None and not report.headline.empty:
        print("largest median gains of each optimiser's position (reference) over the offsets, "
              "the paper's 'up to' numbers beside:")
        print(aggregate.to_markdown(report.headline.drop(columns=["scene", "radio"])))
    for failure in report.failures:
        print(f"FAILED {failure['workload']}/{failure['position']}/run {failure['run']}: {failure['message']}")
    print(f"tables: {out / 'tables'}   figures: {out / 'figures'}   manifest: {out / 'manifest.json'}")
    return 1 if report.runs_failed else 0


if __name__ == "__main__":
    sys.exit(main())

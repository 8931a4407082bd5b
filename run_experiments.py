#!/usr/bin/env python3
"""Reproduce the VTOPA paper's evaluation, or run any campaign of simulations.

With no arguments: the shipped Porto-like scene, use cases A, B and C (and case
A at 0.1-0.75 of its load), 2 ns-3 runs of 3 s (1 s warm-up) at each of
VTOPA's positions, RLTOPA's and 10 m left, right, front, back and up of
VTOPA's, then the tables and figures, in results/paper-porto/.

    ./vtopa run                                # the reproduction
    ./vtopa run --quick                        # every case and position, 2 runs of 1.5 s
    ./vtopa run campaigns/sweep.yaml --jobs 2  # a campaign file
    ./vtopa run --executor dask --scheduler tcp://HOST:8786
    ./vtopa run --from-images DIR --quick      # images -> scene -> optimiser -> ns-3

Interrupted campaigns resume: a rerun executes only the missing runs.  An
override of what runs (--runs, --duration, --warmup, --cases, --mcs,
--demands, --positions) adds a suffix to the campaign's name and so to the
default results directory (results/paper-porto-runs1-dur1.5/): it never
writes over the campaign's own results.  A directory holding another
campaign's results is refused unless --force.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# The project's modules (pandas, the optimiser, ns-3's helpers) are imported where
# they are used, so that --help answers at once.

#: Where results go by default: $VTOPA_RESULTS, else results/ of the clone, or of
#: the current directory when the project is pip-installed (no clone around it).
RESULTS = Path(os.environ.get("VTOPA_RESULTS") or
               (ROOT / "results" if (ROOT / "ns3-scripts").is_dir() else Path.cwd() / "results"))


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="./vtopa run", description=__doc__.split("\n\n")[0],
                                     epilog="Campaign files: docs/campaigns.md.",
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("campaign", nargs="?", help="a campaign file (YAML or JSON, vtopa-campaign/1); "
                        "default: the paper's evaluation")
    parser.add_argument("--quick", action="store_true", help="smoke campaign: 2 runs of 1.5 s per position")
    parser.add_argument("--out", help="results directory (default: results/<campaign name>/, the name "
                        "with a suffix for each override, e.g. results/paper-porto-runs1/)")
    parser.add_argument("--force", action="store_true",
                        help="run into --out even if it holds another campaign's results (they mix)")
    parser.add_argument("--jobs", "-j", type=int, help="parallel runs (default: all cores)")
    parser.add_argument("--executor", choices=["local", "dask"], default="local",
                        help="where runs execute: local processes (default) or a Dask cluster "
                             "(--scheduler; docs/campaigns.md)")
    parser.add_argument("--scheduler", help="Dask scheduler address tcp://HOST:PORT, or local[:N] for a LocalCluster")
    parser.add_argument("--runs", type=int, help="runs per position (overrides the campaign)")
    parser.add_argument("--duration", type=float, help="simulated seconds per run, warm-up included")
    parser.add_argument("--warmup", type=float, help="warm-up seconds per run")
    parser.add_argument("--cases", help="comma-separated use cases, e.g. A,C")
    parser.add_argument("--mcs", help="one MCS mix instead of the cases: an MCS index per UE in the scene's "
                        "order, e.g. 0,0,1,1,0,0,2,2")
    parser.add_argument("--demands", help="one demand mix instead of the cases: Mbit/s per UE in the scene's "
                        "order, 0 or - for a UE that sends nothing, e.g. 20,20,0,5.5,-,10,10,10")
    parser.add_argument("--from-images", metavar="DIR", help="extract the scene from an image set (views.json "
                        "and its images, see docs/vision.md) and run the campaign on it; without --mcs or "
                        "--demands every extracted UE demands MCS 0 (use case A)")
    parser.add_argument("--positions", help="comma-separated positions, e.g. optimal,rltopa,left,up "
                                             "(optimal = the campaign's optimiser method; rltopa, "
                                             "pso, exhaustive, centroid = that method's answer)")
    parser.add_argument("--name", help="campaign name (names the default results directory; "
                        "no override suffix is added to it)")
    parser.add_argument("--timeout", type=float, help="wall-time limit per run in seconds")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-figures", action="store_true",
                        help="tables, manifest and report only, no figures (drawing them is most of "
                             "a small campaign's time); figures/ is left as it was")
    parser.add_argument("--prune", action="store_true",
                        help="when every run is done, delete stored runs this campaign does not "
                             "name (results of an older simulator build or dropped parameters)")
    return parser.parse_args(_join_demands(sys.argv[1:] if argv is None else argv))


def _join_demands(argv: list[str]) -> list[str]:
    """'--demands -,20' as '--demands=-,20': argparse takes a leading '-' for an option."""
    out = list(argv)
    for i, a in enumerate(out[:-1]):
        if a == "--demands" and out[i + 1].startswith("-"):
            out[i:i + 2] = [f"--demands={out[i + 1]}"]
            break
    return out


def resolve_campaign(args: argparse.Namespace, scene_override: Path | None = None):
    """The campaign file (or the default) with the command line's overrides."""
    from harness.campaign import QUICK, CampaignError, default_campaign, load_campaign, parse_campaign

    base = load_campaign(args.campaign) if args.campaign else default_campaign()
    data = dict(base.raw)
    if scene_override is not None:
        data["scenes"] = [str(scene_override)]
        data["name"] = data.get("name", "campaign") + "-images"
        if not args.mcs and not args.cases and not args.demands:
            ues = json.loads(scene_override.read_text())["ues"]
            data["mcs"] = [[0] * len(ues)]
            data.pop("cases", None)
            data.pop("demands", None)
    if args.quick:
        data.update({k: v for k, v in QUICK.items() if k != "name_suffix"})
        data["name"] = data.get("name", "campaign") + QUICK["name_suffix"]
    before = dict(data)  # what the flags below override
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
    if args.demands:
        if args.mcs or args.cases:
            raise CampaignError("--demands replaces the cases and the MCS mix: give --demands, --mcs "
                                "or --cases, not several")
        data["demands"] = [parse_demands(args.demands)]
        data.pop("cases", None)
        data.pop("mcs", None)
    if args.positions:
        data["positions"] = [p.strip() for p in args.positions.split(",") if p.strip()]
    _follow_cases(data)
    # --from-images replaced the cases before the flags; the positions dropped with the
    # cases are not a change of positions (no "pos-" suffix)
    _follow_cases(before, data.get("cases") or [])
    try:
        campaign = parse_campaign(data, base.source, base.base_dir)
        if args.name is None:
            suffix = override_suffix(parse_campaign(before, base.source, base.base_dir), campaign)
            if suffix:
                data["name"] = f"{campaign.name}-{suffix}"
                campaign = parse_campaign(data, base.source, base.base_dir)
        return campaign
    except CampaignError as exc:
        if args.demands and "demands[0]" in str(exc):
            raise CampaignError(f"--demands {args.demands}: {exc}") from None
        raise


def _follow_cases(data: dict, cases: list | None = None) -> None:
    """A per-workload load sweep ({A: [...]}), and a position simulated only for some
    workloads (with the offsets from it), follow the cases the command line keeps
    (``cases``: those of another data, default its own)."""
    if isinstance(data.get("load_scales"), dict):
        kept = {k: v for k, v in data["load_scales"].items() if k in (data.get("cases") or [])}
        if kept:
            data["load_scales"] = kept
        else:
            data.pop("load_scales")
    if isinstance(data.get("positions"), list):
        cases = set(data.get("cases") or [] if cases is None else cases)
        dropped: set = set()
        kept_positions = []
        for p in data["positions"]:
            only = p.get("workloads") if isinstance(p, dict) else None
            base = p.get("from") if isinstance(p, dict) else None
            if (isinstance(only, list) and not cases & set(only)) or base in dropped:
                dropped.add(p.get("name"))
                continue
            kept_positions.append(p)
        data["positions"] = kept_positions


def override_suffix(before, after) -> str:
    """A readable, deterministic name suffix for what the command line changed in a
    campaign (runs1-dur1.5, cases-A+C, mcs-00001111, pos-optimal+up): the results of
    an override go to their own directory, never over the campaign's."""
    from scenes.names import MAX_NAME_LENGTH

    parts = []
    for attr, tag in (("runs", "runs"), ("duration_s", "dur"), ("warmup_s", "warm")):
        if getattr(after, attr) != getattr(before, attr):
            parts.append(f"{tag}{getattr(after, attr):g}")
    names = [w.name for w in after.workloads]
    if names != [w.name for w in before.workloads]:
        cases = list(dict.fromkeys(str(w.value) for w in after.workloads if w.kind == "case"))
        if cases:
            parts.append("cases-" + "+".join(cases))
        # an MCS mix or demand list by its workload label, without a load-scale suffix
        parts += dict.fromkeys(re.sub(r"-x[0-9.e+-]+$", "", w.name)
                               for w in after.workloads if w.kind != "case")
    positions = [p.name for p in after.positions]
    if positions != [p.name for p in before.positions]:
        parts.append("pos-" + "+".join(positions))
    suffix = "-".join(parts)
    limit = MAX_NAME_LENGTH - len(after.name) - 1
    if len(suffix) > limit:  # a name is a file name: keep it short, and still unique
        digest = hashlib.sha256(suffix.encode()).hexdigest()[:8]
        suffix = suffix[:max(0, limit - 9)].rstrip("-+.") + "-" + digest
    return suffix


def parse_demands(text: str) -> list[float]:
    """--demands D1,D2,...: Mbit/s per UE in the scene's order; 0 or - sends nothing
    (the optimiser's parser, :func:`optimizer.cli.demand_list`)."""
    from harness.campaign import CampaignError
    from optimizer.cli import demand_list

    try:
        return demand_list(text)
    except ValueError as exc:
        raise CampaignError(str(exc)) from None


def headline_view(headline: pd.DataFrame) -> pd.DataFrame:
    """The headline table narrowed for the terminal: the gains, the position
    each is over with the UEs it serves, and the same-service gains."""
    import pandas as pd

    def over(position, served) -> str:
        return "-" if position is None or pd.isna(position) else f"{position} ({served:g} UEs)"

    rows = []
    for h in headline.itertuples(index=False):
        rows.append({"workload": h.workload, "reference": h.reference,
                     "served UEs": h.served_ues_reference,
                     "thr gain %": h.up_to_throughput_gain_pct,
                     "over": over(h.vs_position_throughput, h.served_ues_vs_throughput),
                     "same service": h.up_to_throughput_gain_same_service_pct,
                     "over (same service)": over(h.vs_position_throughput_same_service,
                                                 h.served_ues_vs_throughput_same_service),
                     "paper": h.paper_throughput_gain_pct,
                     "delay red. %": h.up_to_delay_reduction_pct,
                     "over (delay)": over(h.vs_position_delay, h.served_ues_vs_delay),
                     "same service (delay)": h.up_to_delay_reduction_same_service_pct,
                     "over (delay, same service)": over(h.vs_position_delay_same_service,
                                                        h.served_ues_vs_delay_same_service),
                     "paper (delay)": h.paper_delay_reduction_pct})
    return pd.DataFrame(rows)


def extract_scene(args: argparse.Namespace) -> Path:
    """Run the vision pipeline on --from-images and keep the scene in a file."""
    import tempfile

    from harness.campaign import CampaignError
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
    from harness import aggregate
    from harness.campaign import CampaignError
    from harness.executors import make_executor
    from harness.runner import OtherCampaignError, check_same_campaign, run_campaign

    try:
        scene = extract_scene(args) if args.from_images else None
        campaign = resolve_campaign(args, scene)
        executor = make_executor(args.executor, args.jobs, args.scheduler)
    except (CampaignError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else RESULTS / campaign.name
    try:
        if not args.force:  # before anything is written into it
            check_same_campaign(campaign, out)
    except OtherCampaignError as exc:
        executor.close()
        print(f"error: {exc}", file=sys.stderr)
        return 2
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
                              prune=args.prune, force=args.force, figures=not args.no_figures)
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
        cols = ["workload", "position", "runs", "median_throughput_mbps", "median_delay_ms", "served_ues",
                "jain_index", "los_ues", "ues", "uavs"]
        print("\n" + aggregate.to_markdown(report.summary[[c for c in cols if c in report.summary]]))
    if report.headline is not None and not report.headline.empty:
        print("largest median gains of each optimiser's position (reference) over the offsets, "
              "the paper's 'up to' numbers beside; served = UEs served by the reference / by the "
              "position compared; same service = only over positions serving as many UEs:")
        print(aggregate.to_markdown(headline_view(report.headline)))
    for failure in report.failures:
        print(f"FAILED {failure['workload']}/{failure['position']}/run {failure['run']}: {failure['message']}")
    drawn = "not drawn (--no-figures)" if args.no_figures else out / "figures"
    print(f"tables: {out / 'tables'}   figures: {drawn}   manifest: {out / 'manifest.json'}")
    return 1 if report.runs_failed else 0


if __name__ == "__main__":
    sys.exit(main())

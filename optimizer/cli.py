"""Command line: ``./vtopa optimize SCENE (--case A | --mcs 0,0,1,... | --demands D1,...) [options]``."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from scenes import SceneError, cases_path_for, load_cases, load_scene

from . import mcs
from .api import AUTO_LOS_MARGINS_M, evaluate_at, place
from .links import MODELS
from .margin import los_margin_arg
from . import rltopa
from .airtime import CalibrationError
from .methods import METHODS
from .problem import OBJECTIVES
from .channels import CHANNELS
from .multi import MAX_UAVS, MIN_SEPARATION_M


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="./vtopa optimize",
        description="Place the UAV as VTOPA does (the paper's Algorithm 1) for a scene and "
                    "the UEs' demands; print a table, or vtopa-placement/1 JSON with --json.",
        epilog="examples: ./vtopa optimize scenes/porto.json --case A --method exhaustive;  "
               "./vtopa optimize scenes/porto.json --case A --model airtime "
               "--objective served-throughput --json;  "
               "./vtopa optimize scenes/porto.json --case C --uavs auto --json")
    ap.add_argument("scene", type=Path, help="scene file (vtopa-scene/1)")
    demand = ap.add_mutually_exclusive_group(required=True)
    demand.add_argument("--case", help="use case name from the cases file (e.g. A, B, C)")
    demand.add_argument("--mcs", help="one 802.11ac MCS index (0-9) per UE, in the scene's "
                                      "order, comma-separated; -1 = the UE sends nothing")
    demand.add_argument("--demands", help="one demand in Mbit/s per UE, in the scene's order, "
                                          "comma-separated, e.g. 20,20,5.5,0; 0 = the UE sends "
                                          "nothing")
    ap.add_argument("--cases", type=Path, default=None,
                    help="cases file (vtopa-cases/1); default: <scene>.cases.json or "
                         "cases.json beside the scene")
    ap.add_argument("--method", choices=sorted(METHODS), default="pso",
                    help="search method (default pso)")
    ap.add_argument("--model", choices=MODELS, default="paper",
                    help="link model: paper (Friis + L_obs, Eq. 2), itu (ITU-R P.1411 as "
                         "ns-3) or airtime (ITU links + ns-3's MAC: served UEs, MCS, DCF "
                         "airtime sharing; predicts what ns-3 measures); default paper")
    ap.add_argument("--objective", choices=OBJECTIVES, default="paper",
                    help="what the search maximises: paper (R, then LoS links, then mean "
                         "distance), served-throughput (UEs served, then R, then Jain's "
                         "index, then airtime headroom) or proportional-fair (sum of log "
                         "throughputs of P_a's UEs); default paper")
    ap.add_argument("--calibration", type=Path, default=None,
                    help="airtime model's calibration table (default: the shipped "
                         "optimizer/data/airtime-calibration.json, made by ./vtopa calibrate)")
    ap.add_argument("--nlos-loss-db", type=bounded(float, 0.0, 300.0), default=20.0,
                    help="L_obs of the paper model (dB, default 20)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    ap.add_argument("--los-margin", type=los_margin_arg, default=0.0, metavar="M|auto",
                    help="count a link as LoS only when it is LoS M metres away from the UAV "
                         "along each axis too: keeps the search off LoS knife edges on an "
                         "uncertain scene, e.g. one extracted from images (default 0, the "
                         "paper; one UAV); auto: the widest of "
                         f"{', '.join(f'{m:g}' for m in AUTO_LOS_MARGINS_M)} m that serves as "
                         "many UEs as any of them")
    ap.add_argument("--at", help="evaluate this position X,Y,Z instead of searching")
    ap.add_argument("--count-ties", action="store_true",
                    help="also count the whole tied set for pso/centroid (one exhaustive "
                         "evaluation, ~1-3 s on porto)")
    ap.add_argument("--plot", type=Path, help="write a top-view figure (PNG) here; with "
                                              "--method rltopa also the training curve, "
                                              "as <name>-training.png")
    ap.add_argument("--json", action="store_true", help="print vtopa-placement/1 JSON")
    sim = ap.add_argument_group("simulating the answer")
    sim.add_argument("--spec-out", type=Path, default=None, metavar="FILE",
                     help="also write a run spec (vtopa-run/1) of the placement, its UAV or "
                          "UAVs with their channels and UEs, for ./vtopa simulate FILE")
    sim.add_argument("--duration", type=bounded(float, 0.001, 3600.0), default=10.0,
                     help="with --spec-out: simulated seconds, warm-up included (default 10)")
    sim.add_argument("--warmup", type=bounded(float, 0.0, 3600.0), default=1.0,
                     help="with --spec-out: warm-up seconds (default 1)")
    mu = ap.add_argument_group("several UAVs (docs/optimizer.md, 'Several UAVs')")
    mu.add_argument("--uavs", default=None, metavar="K|auto",
                    help="place K UAVs, each on its own channel, or 'auto': the fewest (up to "
                         "--max-uavs) that satisfy every UE (LoS and demand met; airtime "
                         "model: served); default: one UAV, as without this option")
    mu.add_argument("--max-uavs", type=int, default=None,
                    help=f"with --uavs auto: the most UAVs tried (default {MAX_UAVS}, at most "
                         "the channel count of the width)")
    mu.add_argument("--min-separation", type=float, default=MIN_SEPARATION_M, metavar="M",
                    help=f"least distance between two UAVs in metres (default "
                         f"{MIN_SEPARATION_M:g})")
    mu.add_argument("--channel-width", type=int, choices=sorted(CHANNELS), default=None,
                    help="channel width in MHz of every UAV (default 160, the paper's); "
                         "sets the link model's bandwidth and noise too; narrower widths "
                         "have more non-overlapping channels (20: 25, 40: 12, 80: 6, 160: 2)")
    mu.add_argument("--polish", action="store_true",
                    help="after the search, try every single-UE move with the two UAVs "
                         "concerned placed again (slower; reaches assignments the search "
                         "alone can miss)")
    mu.add_argument("--co-channel", action="store_true",
                    help="let UAVs share a channel when K exceeds the channel count "
                         "(co-channel interference is neither modelled nor simulated yet)")
    rl = ap.add_argument_group("RLTOPA options (--method rltopa; defaults in "
                               "optimizer/rltopa.py)")
    for flag, key, kind, text in RLTOPA_FLAGS:
        rl.add_argument(flag, dest=f"rl_{key}", type=kind, default=None,
                        help=f"{text} (default {rltopa.DEFAULTS[key]})")
    rl.add_argument("--start", dest="rl_start", default=None,
                    help="start position X,Y,Z of every episode (default: the centroid "
                         "method's position); must lie inside the UE spheres' intersection")
    return ap


def bounded(kind: type, lo: float, hi: float):
    """An argparse type: a finite number of ``kind`` in [lo, hi] (so that NaN, 1e308 or
    a billion episodes are refused up front with exit 2, not run for hours)."""
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a {kind.__name__}, got {text!r}") from None
        if not (lo <= v <= hi):     # False for NaN too
            raise argparse.ArgumentTypeError(f"{text}: expected {lo:g} to {hi:g}")
        return v
    parse.__name__ = kind.__name__
    return parse


#: (flag, option, type, help) of the RLTOPA options on the command line.
RLTOPA_FLAGS = [
    ("--episodes", "episodes", bounded(int, 1, 100_000), "training episodes"),
    ("--steps", "steps", bounded(int, 1, 100_000), "moves per episode"),
    ("--learning-rate", "learning_rate", bounded(float, 0.0, 1.0), "Q-learning step size"),
    ("--gamma", "gamma", bounded(float, 0.0, 1.0), "discount factor"),
    ("--epsilon-start", "epsilon_start", bounded(float, 0.0, 1.0),
     "exploration rate at the first episode"),
    ("--epsilon-end", "epsilon_end", bounded(float, 0.0, 1.0), "final exploration rate"),
    ("--explore-fraction", "explore_fraction", bounded(float, 0.0, 1.0),
     "fraction of the episodes over which epsilon falls linearly"),
    ("--planning-sweeps", "planning_sweeps", bounded(int, 0, 1000),
     "Dyna-Q value-iteration sweeps over the transitions seen, after each episode"),
]


def _method_options(args: argparse.Namespace) -> dict[str, object]:
    opts = {k[3:]: v for k, v in vars(args).items() if k.startswith("rl_") and v is not None}
    if opts and args.method != "rltopa":
        flags = ", ".join(f"--{k.replace('_', '-')}" for k in opts)
        raise SystemExit(f"{flags}: RLTOPA options need --method rltopa")
    if "start" in opts:
        opts["start"] = _xyz("--start", str(opts["start"]))
    return opts


def _multi_options(args: argparse.Namespace) -> dict[str, object]:
    """--uavs and its options as place()'s keywords ({} without --uavs)."""
    if args.uavs is None:
        for flag, v in (("--max-uavs", args.max_uavs), ("--co-channel", args.co_channel or None),
                        ("--polish", args.polish or None),
                        ("--min-separation", None if args.min_separation == MIN_SEPARATION_M
                         else args.min_separation)):
            if v is not None:
                raise ValueError(f"{flag}: only with --uavs K or --uavs auto")
        return {}
    text = args.uavs.strip().lower()
    if text == "auto":
        uavs: int | str = "auto"
    else:
        try:
            uavs = int(text)
        except ValueError:
            raise ValueError(f"--uavs {args.uavs}: expected a number of UAVs (1, 2, ...) or "
                             "auto") from None
        if uavs < 1:
            raise ValueError(f"--uavs {args.uavs}: expected at least 1 UAV, or auto")
        if args.max_uavs is not None:
            raise ValueError("--max-uavs: only with --uavs auto (--uavs K asks for K)")
    if args.max_uavs is not None and args.max_uavs < 1:
        raise ValueError(f"--max-uavs {args.max_uavs}: expected at least 1")
    if not math.isfinite(args.min_separation) or args.min_separation < 0:
        raise ValueError(f"--min-separation {args.min_separation:g}: expected a distance "
                         ">= 0 m")
    out: dict[str, object] = {"uavs": uavs, "min_separation_m": args.min_separation,
                              "co_channel": args.co_channel, "polished": args.polish}
    if args.max_uavs is not None:
        out["max_uavs"] = args.max_uavs
    return out


def width_model(args: argparse.Namespace, scene) -> dict[str, object]:
    """--channel-width W as place()'s model or radio: the bandwidth W, the noise scaled
    with it (paper, itu: -85 dBm at 160 MHz), the airtime model's MAC at W."""
    w = int(args.channel_width)
    if args.model == "airtime":
        from .airtime import AirtimeModel, load_calibration
        from .mac80211ac import MacConfig
        cal = load_calibration(args.calibration)
        return {"model": AirtimeModel.for_scene(scene, None, calibration=cal,
                                                mac=MacConfig(channel_width_mhz=w)),
                "calibration": None}
    from .links import Radio
    base = Radio()
    return {"radio": Radio(bandwidth_hz=w * 1e6,
                           noise_dbm=base.noise_dbm + 10 * math.log10(w * 1e6 / base.bandwidth_hz))}


def _xyz(flag: str, text: str) -> list[float]:
    """A position given as X,Y,Z on the command line."""
    try:
        xyz = [float(v) for v in text.split(",")]
    except ValueError:
        xyz = []
    if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
        raise SystemExit(f"{flag}: expected X,Y,Z (three finite numbers, metres), got {text!r}")
    return xyz


def demand_list(text: str, flag: str = "--demands") -> list[float]:
    """``D1,D2,...``: Mbit/s per UE in the scene's order, 0 or - for a UE that sends
    nothing; ValueError naming the flag and the value otherwise."""
    values = []
    for i, item in enumerate(text.split(",")):
        item = item.strip()
        if item == "-":
            values.append(0.0)
            continue
        try:
            v = float(item)
        except ValueError:
            raise ValueError(f"{flag} {text}: value {i + 1} ({item!r}) is not a number; give Mbit/s "
                             "per UE in the scene's order, 0 or - for none, e.g. 20,20,0,5.5") from None
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"{flag} {text}: value {i + 1} ({item}) must be a finite rate >= 0 "
                             "in Mbit/s (0 or - for a UE that sends nothing)")
        if v > mcs.MAX_DEMAND_MBPS:
            raise ValueError(f"{flag} {text}: value {i + 1} ({item}) exceeds "
                             f"{mcs.MAX_DEMAND_MBPS:g} Mbit/s")
        values.append(v)
    if not any(values):
        raise ValueError(f"{flag} {text}: every demand is 0; give at least one UE a rate in Mbit/s")
    return values


def parse_demands(text: str, ue_ids: list[str], flag: str = "--demands") -> dict[str, float]:
    """:func:`demand_list` as {UE id: Mbit/s} for the scene's UEs (those with a demand)."""
    vals = demand_list(text, flag)
    if len(vals) != len(ue_ids):
        raise ValueError(f"{flag}: {len(vals)} values for {len(ue_ids)} UEs "
                         f"({', '.join(ue_ids)}); give one per UE in order")
    return {uid: v for uid, v in zip(ue_ids, vals) if v > 0}


def _demands(args: argparse.Namespace, scene) -> dict[str, float]:
    if args.demands is not None:
        return parse_demands(args.demands, scene.ue_ids)
    if args.mcs is not None:
        try:
            vals = [int(v) for v in args.mcs.split(",")]
        except ValueError:
            raise SystemExit(f"--mcs: expected comma-separated integers, got {args.mcs!r}")
        if len(vals) != len(scene.ues):
            raise SystemExit(f"--mcs: {len(vals)} values for {len(scene.ues)} UEs "
                             f"({', '.join(scene.ue_ids)}); give one per UE in order")
        out = {}
        for uid, m in zip(scene.ue_ids, vals):
            if m == -1:
                continue
            if not 0 <= m < len(mcs.RATES_MBPS):
                raise SystemExit(f"--mcs: {m} for {uid} is not an MCS index 0-9 (or -1)")
            out[uid] = mcs.RATES_MBPS[m]
        return out
    path = args.cases or cases_path_for(args.scene)
    cases = load_cases(path, scene)
    if args.case not in cases:
        raise SystemExit(f"--case: no case {args.case!r} in {path} (it has: "
                         f"{', '.join(cases)})")
    return cases[args.case].demands_mbps


def _write_spec(args: argparse.Namespace, demands: dict[str, float], placement: dict) -> None:
    """--spec-out: the placement as a run spec, checked, written atomically."""
    from harness.runspec import spec_from_placement
    from harness.store import write_json_atomic
    from scenes.jsonfile import read_json

    if args.duration <= args.warmup:
        raise ValueError(f"--duration {args.duration:g} must be greater than --warmup {args.warmup:g}")
    scene_doc = read_json(args.scene, "scene", SceneError)
    spec = spec_from_placement(scene_doc, placement, demands, args.duration, args.warmup,
                               args.channel_width)
    write_json_atomic(args.spec_out, spec)
    print(f"run spec: {args.spec_out} (./vtopa simulate {args.spec_out})", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        options = _method_options(args)
        scene = load_scene(args.scene)
        demands = _demands(args, scene)
        if args.calibration is not None and args.model != "airtime":
            raise SystemExit("--calibration: only the airtime model uses a calibration "
                             "(add --model airtime)")
        common = dict(model=args.model, nlos_loss_db=args.nlos_loss_db,
                      objective=args.objective, calibration=args.calibration)
        multi = _multi_options(args)
        if args.channel_width is not None:
            common.update(width_model(args, scene))
        if args.at is not None:
            if multi or args.los_margin:
                raise ValueError("--at scores one UAV position; it takes no --uavs and no "
                                 "--los-margin")
            pos = _xyz("--at", args.at)
            result = evaluate_at(scene, demands, pos, **common)
        else:
            result = place(scene, demands, method=args.method, seed=args.seed,
                           count_ties=args.count_ties, los_margin_m=args.los_margin, **common,
                           **options, **multi)
    except (SceneError, CalibrationError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.case:
        result.extra["case"] = args.case
    if result.extra.get("channel_plan", {}).get("co_channel"):
        print("warning: --co-channel: UAVs share channels "
              f"{result.extra['channel_plan']['channels']}; the optimiser does not model their "
              "interference (ns-3 simulates it: --spec-out, then ./vtopa simulate)", file=sys.stderr)
    if args.spec_out is not None:
        try:
            _write_spec(args, demands, result.to_dict())
        except (SceneError, ValueError, OSError) as exc:  # StoreError is a ValueError
            print(f"error: --spec-out {args.spec_out}: {exc}", file=sys.stderr)
            return 2
    if args.plot is not None:
        from .plotting import plot_placement
        plot_placement(scene, result, args.plot)
        if "rltopa" in result.extra:
            from .plotting import plot_training
            curve_png = plot_training(result, args.plot.with_name(args.plot.stem + "-training.png"))
    try:
        if args.json:
            print(json.dumps(result.to_dict(), indent=2))
        else:
            print(result.to_table())
            if args.plot is not None:
                print(f"figure: {args.plot}")
                if "rltopa" in result.extra:
                    print(f"training curve: {curve_png}")
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into head
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0

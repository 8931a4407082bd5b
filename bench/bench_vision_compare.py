"""Two runs of the vision benchmark compared image set by image set (an extractor change's effect).

    ./vtopa bench vision_compare OLD.json[,OLD2.json...] NEW.json[,NEW2.json...] [--all] [--out F.md]

Each argument is one or more ``bench vision`` result files (the ``.json``
beside its ``--out`` report), comma-separated; the image sets (renderer,
family, seed) found in both sides are compared: LoS agreement, false and
missed UEs, phantom and missed buildings, the worst footprint IoU.  Printed
are the sets that changed (all of them with ``--all``), each family and
renderer's LoS mean, and the totals.  Run the benchmark twice on the same
kept image sets (``--keep DIR``), before and after a change, to see what
the change did on each.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.atomic import write_text_atomic  # noqa: E402

#: a set's LoS agreement (percentage points) that moved less than this is unchanged
LOS_SAME_PP = 0.005
#: the target the issue sets, for the count of sets below it
LOS_TARGET_PCT = 99.0


class CompareError(ValueError):
    """A file that is not a vision benchmark result, or nothing to compare."""


def load_sets(paths: str) -> dict[tuple[str, str, int], dict]:
    """{(renderer, family, seed): the set's figures} over comma-separated result files."""
    out: dict[tuple[str, str, int], dict] = {}
    for name in paths.split(","):
        path = Path(name)
        try:
            doc = json.loads(path.read_text())
        except OSError as exc:
            raise CompareError(f"{path}: cannot read it ({exc.strerror})") from exc
        except json.JSONDecodeError as exc:
            raise CompareError(f"{path}: not JSON ({exc.msg} at line {exc.lineno}); give the "
                               "benchmark's .json, not its .md report") from exc
        runs = doc.get("runs") if isinstance(doc, dict) else None
        if not isinstance(runs, list):
            raise CompareError(f"{path}: no 'runs' list; give a file `./vtopa bench vision` "
                               "wrote (the .json beside its --out report)")
        for i, r in enumerate(runs):
            try:
                s = r["score"]
                out[(str(r["renderer"]), str(r["family"]), int(r["seed"]))] = dict(
                    los=100.0 * float(s["end_to_end"]["los"]["agreement"]),
                    false_ues=len(s["false_ues"]), missed_ues=len(s["missed_ues"]),
                    phantoms=len(s["phantom_buildings"]), missed=len(s["missed_buildings"]),
                    min_iou=float(s["summary"]["min_iou"]))
            except (KeyError, TypeError, ValueError) as exc:
                raise CompareError(f"{path}: runs[{i}] lacks {exc} (a vision benchmark run with "
                                   "LoS agreement, i.e. made with its default options)") from exc
    return out


def _changed(a: dict, b: dict) -> bool:
    return abs(a["los"] - b["los"]) >= LOS_SAME_PP or any(
        a[k] != b[k] for k in ("false_ues", "missed_ues", "phantoms", "missed"))


def compare(old: dict, new: dict, everything: bool = False) -> list[str]:
    """The report's lines (markdown) for two ``load_sets`` results."""
    keys = sorted(set(old) & set(new))
    if not keys:
        raise CompareError("the two sides share no image set (renderer, family, seed): run "
                           "the benchmark on the same --families, --seed0 and --scenes")
    lines = ["| renderer | family | seed | LoS agreement (%) | false UEs | missed UEs | "
             "phantom / missed buildings | min IoU |", "|---|---|---|---|---|---|---|---|"]
    for k in keys:
        a, b = old[k], new[k]
        if everything or _changed(a, b):
            lines.append(f"| {k[0]} | {k[1]} | {k[2]} | {a['los']:.2f} -> {b['los']:.2f} | "
                         f"{a['false_ues']} -> {b['false_ues']} | "
                         f"{a['missed_ues']} -> {b['missed_ues']} | "
                         f"{a['phantoms']} / {a['missed']} -> {b['phantoms']} / {b['missed']} | "
                         f"{a['min_iou']:.3f} -> {b['min_iou']:.3f} |")
    if len(lines) == 2:
        lines.append("| (no set changed) | | | | | | | |")
    lines += ["", "| renderer | family | sets | LoS mean (%) |", "|---|---|---|---|"]
    for group in sorted({k[:2] for k in keys}):
        ks = [k for k in keys if k[:2] == group]
        lines.append(f"| {group[0]} | {group[1]} | {len(ks)} | "
                     f"{_mean(old, ks):.3f} -> {_mean(new, ks):.3f} |")

    def total(side: dict, field: str) -> int:
        return sum(side[k][field] for k in keys)

    def below(side: dict) -> int:
        return sum(side[k]["los"] < LOS_TARGET_PCT for k in keys)
    lines += ["", f"{len(keys)} image sets in both: LoS mean {_mean(old, keys):.3f} -> "
              f"{_mean(new, keys):.3f} %, under {LOS_TARGET_PCT:g} % {below(old)} -> {below(new)}; "
              f"false UEs {total(old, 'false_ues')} -> {total(new, 'false_ues')}, missed UEs "
              f"{total(old, 'missed_ues')} -> {total(new, 'missed_ues')}; phantom buildings "
              f"{total(old, 'phantoms')} -> {total(new, 'phantoms')}, missed "
              f"{total(old, 'missed')} -> {total(new, 'missed')}"]
    only = len(set(old) ^ set(new))
    if only:
        lines.append(f"({only} image sets in one side only, left out)")
    return lines


def _mean(side: dict, keys: list) -> float:
    return sum(side[k]["los"] for k in keys) / len(keys)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="./vtopa bench vision_compare",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("old", help="the first run's result file(s), comma-separated")
    ap.add_argument("new", help="the second run's result file(s), comma-separated")
    ap.add_argument("--all", action="store_true", help="list every set, not only those that changed")
    ap.add_argument("--out", help="also write the report (markdown) to this file")
    args = ap.parse_args(argv)
    try:
        lines = compare(load_sets(args.old), load_sets(args.new), args.all)
    except CompareError as exc:
        print(f"vision_compare: {exc}", file=sys.stderr)
        return 2
    text = "\n".join(lines) + "\n"
    if args.out:
        write_text_atomic(Path(args.out), text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())

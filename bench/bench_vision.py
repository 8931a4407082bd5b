"""Benchmark of the vision stage: render random scenes, extract, score.

Writes a Markdown table (accuracy per scene and overall, extraction time
per image set, and the error of the scale the extractor finds from the
vehicles when views.json gives none) and a JSON file beside it.

    ./vtopa bench vision --scenes 20 --out bench/results/vision.md
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vision.extract import extract  # noqa: E402
from vision.randomscene import random_scene  # noqa: E402
from vision.render import RenderOptions, render_scene  # noqa: E402
from vision.score import score  # noqa: E402


def without_scale(folder: Path, out: Path) -> Path:
    """A copy of an image set whose views.json gives no gsd_m, look_at nor venue."""
    shutil.copytree(folder, out)
    doc = json.loads((out / "views.json").read_text())
    doc.pop("venue", None)
    for v in doc["views"]:
        v["camera"].pop("gsd_m", None)
        v["camera"].pop("look_at", None)
    (out / "views.json").write_text(json.dumps(doc))
    return out


def run_one(seed: int, work: Path, height_method: str, scale: bool = True) -> dict:
    scene = random_scene(seed)
    street = (scene["buildings"][0]["id"],) if seed % 3 == 0 and scene["buildings"] else ()
    d = work / f"s{seed}"
    t = time.perf_counter()
    opt = RenderOptions(seed=seed, street_coloured=street)
    render_scene(scene, d, opt)
    t_render = time.perf_counter() - t
    t = time.perf_counter()
    ex = extract(d, height_method=height_method)
    t_extract = time.perf_counter() - t
    sc = score(ex.scene, scene)
    row = {"seed": seed, "render_s": t_render, "extract_s": t_extract,
           "seconds": ex.seconds, "score": sc.to_dict(),
           "buildings": len(scene["buildings"]), "ues": len(scene["ues"]),
           "street_coloured": bool(street), "scale": ex.scale.gsd_m}
    if scale:
        # the same images with the scale left for the extractor to find
        t = time.perf_counter()
        ex2 = extract(without_scale(d, work / f"s{seed}-noscale"), height_method=height_method)
        row["noscale"] = {"gsd_m": ex2.scale.gsd_m, "error": ex2.scale.gsd_m / opt.gsd_m - 1,
                          "method": ex2.scale.method, "vehicles_used": ex2.scale.vehicles_used,
                          "extract_s": time.perf_counter() - t}
    return row


def summarise(rows: list[dict]) -> dict:
    b = [x for r in rows for x in r["score"]["buildings"]]
    ious = np.array([x["iou"] for x in b])
    herr = np.array([abs(x["height_error_m"]) for x in b if x["height_error_m"] is not None])
    verr = np.array([x["vertex_mean_m"] for x in b if x["vertex_mean_m"] is not None])
    tp = sum(r["score"]["ue_matched"] for r in rows)
    nt = sum(r["score"]["ue_truth"] for r in rows)
    ne = sum(r["score"]["ue_extracted"] for r in rows)
    ue_err = [p["error_m"] for r in rows for p in r["score"]["ue_pairs"]]
    return {"scenes": len(rows), "buildings": len(b),
            "buildings_found": int(sum(x["extracted_id"] is not None for x in b)),
            "false_buildings": int(sum(len(r["score"]["false_buildings"]) for r in rows)),
            "iou_mean": float(ious.mean()), "iou_min": float(ious.min()),
            "iou_ge_0.9": float((ious >= 0.9).mean()),
            "vertex_err_mean_m": float(verr.mean()) if len(verr) else None,
            "height_err_mean_m": float(herr.mean()) if len(herr) else None,
            "height_err_max_m": float(herr.max()) if len(herr) else None,
            "height_err_le_1m": float((herr <= 1.0).mean()) if len(herr) else None,
            "ue_truth": nt, "ue_reported": ne, "ue_matched": tp,
            "ue_precision": tp / ne if ne else 1.0, "ue_recall": tp / nt if nt else 1.0,
            "ue_err_mean_m": float(np.mean(ue_err)) if ue_err else None,
            "ue_err_max_m": float(np.max(ue_err)) if ue_err else None,
            "extract_s_mean": float(np.mean([r["extract_s"] for r in rows])),
            "extract_s_median": float(np.median([r["extract_s"] for r in rows])),
            "extract_s_max": float(np.max([r["extract_s"] for r in rows])),
            "render_s_mean": float(np.mean([r["render_s"] for r in rows])),
            **_scale_summary([r["noscale"] for r in rows if "noscale" in r])}


def _scale_summary(runs: list[dict]) -> dict:
    """Scale found from the vehicles (no gsd_m given): relative error of gsd_m."""
    if not runs:
        return {}
    e = np.array([r["error"] for r in runs])
    return {"scale_err_mean": float(e.mean()), "scale_err_sd": float(e.std()),
            "scale_err_abs_mean": float(np.abs(e).mean()),
            "scale_err_abs_max": float(np.abs(e).max()),
            "extract_s_mean_noscale": float(np.mean([r["extract_s"] for r in runs]))}


def markdown(rows: list[dict], summ: dict, cmd: str, height_method: str) -> str:
    out = [f"# Vision benchmark ({summ['scenes']} random rendered scenes)", "",
           f"Command: `{cmd}`", "",
           f"Height method: `{height_method}`; detector: `classical`; 0.2 m/px; "
           "4 oblique views at 45 deg elevation.", "",
           "| metric | value |", "|---|---|"]
    f = lambda v, p=3: "-" if v is None else (f"{v:.{p}f}" if isinstance(v, float) else str(v))
    for k, v in summ.items():
        out.append(f"| {k} | {f(v)} |")
    out += ["", "| seed | buildings found | min IoU | max height err (m) | UEs found/true/reported "
            "| UE max err (m) | extract (s) | scale err without gsd_m |",
            "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s = r["score"]["summary"]
        ns = f"{r['noscale']['error'] * 100:+.1f} %" if "noscale" in r else "-"
        out.append(f"| {r['seed']} | {s['buildings_found']}/{s['buildings_truth']} "
                   f"| {f(s['min_iou'])} | {f(s['max_height_error_m'], 2)} "
                   f"| {r['score']['ue_matched']}/{r['score']['ue_truth']}/{r['score']['ue_extracted']} "
                   f"| {f(s['ue_error_max_m'], 2)} | {r['extract_s']:.2f} | {ns} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--seed0", type=int, default=100)
    ap.add_argument("--height-method", default="edges", choices=["edges", "stereo"])
    ap.add_argument("--out", default="bench/results/vision.md")
    ap.add_argument("--keep", help="keep the rendered image sets in this folder")
    ap.add_argument("--no-scale", action="store_true",
                    help="skip the second extraction of each scene without gsd_m")
    args = ap.parse_args(argv)
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="vision-bench-"))
    rows = []
    try:
        for seed in range(args.seed0, args.seed0 + args.scenes):
            r = run_one(seed, work, args.height_method, scale=not args.no_scale)
            s = r["score"]["summary"]
            print(f"seed {seed}: IoU min {s['min_iou']:.3f}, height err max "
                  f"{s['max_height_error_m']:.2f} m, UEs {r['score']['ue_matched']}/"
                  f"{r['score']['ue_truth']}/{r['score']['ue_extracted']}, "
                  f"extract {r['extract_s']:.2f} s"
                  + (f", scale err without gsd_m {r['noscale']['error'] * 100:+.1f} %"
                     if "noscale" in r else ""), flush=True)
            rows.append(r)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    summ = summarise(rows)
    cmd = "./vtopa bench vision " + " ".join(argv if argv is not None else sys.argv[1:])
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(markdown(rows, summ, cmd.strip(), args.height_method))
    out.with_suffix(".json").write_text(json.dumps({"summary": summ, "runs": rows}, indent=1,
                                                   default=float))
    print(json.dumps(summ, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

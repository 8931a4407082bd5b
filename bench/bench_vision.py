"""Benchmark of the vision stage: render scenes of each family, extract, score.

Families (``vision.randomscene.FAMILIES``): random, street canyons, low
sun, dark roofs, cars in shadow against walls, trees over streets; each
rendered by both renderers (the built-in rasteriser and Mitsuba 3), side by
side.  Per family and renderer: phantom and missed buildings, LoS agreement
and placement regret (``vision.endtoend``), UE precision and recall,
footprint IoU, height error, extraction time; on the random family the
error of the scale found from the vehicles when views.json gives none.
With ``--los-margins 0,1,2,3,auto`` the extracted scenes are also placed
with each margin, and their regrets compared in a table of their own.
Writes Markdown, JSON and a PNG plot (atomically).

    ./vtopa bench vision --scenes 3 --out bench/results/vision.md
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.atomic import write_text_atomic  # noqa: E402
from vision.extract import extract  # noqa: E402
from vision.randomscene import FAMILIES, family_case  # noqa: E402
from vision.render import RenderOptions, render_scene  # noqa: E402
from vision.score import score  # noqa: E402
from vision.endtoend import placement_regrets  # noqa: E402
from optimizer.margin import los_margin_arg  # noqa: E402


def without_scale(folder: Path, out: Path) -> Path:
    """A copy of an image set whose views.json gives no gsd_m, look_at nor venue."""
    shutil.rmtree(out, ignore_errors=True)           # a kept folder from an earlier run
    shutil.copytree(folder, out)
    doc = json.loads((out / "views.json").read_text())
    doc.pop("venue", None)
    for v in doc["views"]:
        v["camera"].pop("gsd_m", None)
        v["camera"].pop("look_at", None)
    (out / "views.json").write_text(json.dumps(doc))
    return out


def _render(renderer: str, scene: dict, folder: Path, opt: RenderOptions) -> None:
    if renderer == "mitsuba":
        from vision.render_mitsuba import render_scene_mitsuba
        render_scene_mitsuba(scene, folder, opt)
    else:
        render_scene(scene, folder, opt)


#: the renderers' sources: an image set kept by --keep is reused only if none changed
RENDER_SOURCES = ("vision/render.py", "vision/render_mitsuba.py", "vision/textures.py",
                  "vision/camera.py", "vision/randomscene.py")
STAMP = "bench-render.json"


def render_key(renderer: str, scene: dict, opt: dict) -> str:
    """What an image set was made from: the renderer, its sources, the scene and options."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(json.dumps([renderer, scene, opt], sort_keys=True, default=str).encode())
    for src in RENDER_SOURCES:
        f = root / src
        h.update(f.read_bytes() if f.exists() else b"-")
    return h.hexdigest()


def render_once(renderer: str, scene: dict, folder: Path, kw: dict) -> float:
    """Render into folder unless it holds this very image set already; the render's seconds
    (those of the first render when the set is reused)."""
    key = render_key(renderer, scene, kw)
    stamp = folder / STAMP
    if stamp.exists() and (folder / "views.json").exists():
        try:
            made = json.loads(stamp.read_text())
            if made.get("key") == key:
                return float(made["render_s"])
        except (ValueError, KeyError, TypeError):
            pass                                   # a torn or foreign stamp: render again
    stamp.unlink(missing_ok=True)
    t = time.perf_counter()
    _render(renderer, scene, folder, RenderOptions(**kw))
    seconds = time.perf_counter() - t
    write_text_atomic(stamp, json.dumps({"key": key, "render_s": seconds}))
    return seconds


def run_one(family: str, seed: int, renderer: str, work: Path, height_method: str,
            scale: bool = True, los_samples: int = 3000, regret: bool = True,
            los_margins: list | None = None) -> dict:
    """Render one member of a family, extract it (and without gsd_m if scale), score it."""
    scene, kw = family_case(family, seed)
    d = work / f"{renderer}-{family}-{seed}"
    opt = RenderOptions(**kw)
    t_render = render_once(renderer, scene, d, kw)
    t = time.perf_counter()
    ex = extract(d, height_method=height_method)
    t_extract = time.perf_counter() - t
    t = time.perf_counter()
    sc = score(ex.scene, scene, end_to_end=los_samples > 0, los_samples=los_samples,
               regret=regret)
    row = {"family": family, "renderer": renderer, "seed": seed, "render_s": t_render,
           "extract_s": t_extract, "score_s": time.perf_counter() - t,
           "seconds": ex.seconds, "score": sc.to_dict(),
           "buildings": len(scene["buildings"]), "ues": len(scene["ues"]),
           "street_coloured": bool(kw.get("street_coloured")), "scale": ex.scale.gsd_m}
    if los_margins:
        # the placement regret at each LoS margin asked for, the true optimum placed once
        row["margins"] = {str(r["los_margin_m"]): {k: r.get(k) for k in (
            "ratio", "served_true", "served_extracted", "los_margin_chosen_m")}
            for r in placement_regrets(scene, ex.scene, los_margins)}
    if scale:
        # the same images with the scale left for the extractor to find
        t = time.perf_counter()
        ex2 = extract(without_scale(d, work / f"{d.name}-noscale"), height_method=height_method)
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
            **_end_to_end_summary(rows),
            **_scale_summary([r["noscale"] for r in rows if "noscale" in r])}


def _end_to_end_summary(rows: list[dict]) -> dict:
    """Phantom/missed buildings, LoS agreement, regret, false UEs over a group of runs."""
    out = {"phantom_buildings": int(sum(r["score"]["summary"]["phantom_buildings"] for r in rows)),
           "missed_buildings": int(sum(r["score"]["summary"]["missed_buildings"] for r in rows)),
           "false_ues": int(sum(r["score"]["ue_extracted"] - r["score"]["ue_matched"]
                                for r in rows))}
    los = [r["score"]["summary"]["los_agreement"] for r in rows
           if "los_agreement" in r["score"]["summary"]]
    if los:
        out.update(los_agreement_mean=float(np.mean(los)), los_agreement_min=float(np.min(los)))
    reg = [r["score"]["summary"] for r in rows if "regret_ratio" in r["score"]["summary"]]
    if reg:
        out.update(regret_min=float(min(x["regret_ratio"] for x in reg)),
                   regret_mean=float(np.mean([x["regret_ratio"] for x in reg])),
                   served_same=float(np.mean([x["served_extracted"] >= x["served_true"]
                                              for x in reg])))
    return out


def margin_summary(rows: list[dict]) -> list[dict]:
    """Per LoS margin over the runs: scenes at the true optimum's served count, and
    the regret (mean, min, share >= 0.99 at that count)."""
    out = []
    for m in dict.fromkeys(k for r in rows for k in r.get("margins", {})):
        reg = [r["margins"][m] for r in rows if m in r.get("margins", {})]
        same = [x["served_extracted"] >= x["served_true"] for x in reg]
        out.append({"los_margin_m": m, "scenes": len(reg), "served_same": int(sum(same)),
                    "regret_mean": float(np.mean([x["ratio"] for x in reg])),
                    "regret_min": float(min(x["ratio"] for x in reg)),
                    "target_met": int(sum(s and x["ratio"] >= 0.99 for s, x in zip(same, reg)))})
    return out


def _margin_table(rows: list[dict]) -> list[str]:
    """The section comparing LoS margins (``--los-margins``), empty without them."""
    if not any("margins" in r for r in rows):
        return []
    out = ["## Placement regret by LoS margin", "",
           "The extracted scene's placement with each margin, scored on the true scene "
           "(`auto`: the widest of 3, 2, 1, 0 m that costs no extracted UE).", "",
           "| renderer | LoS margin (m) | scenes | same served count | regret >= 0.99 at it "
           "| regret mean | regret min |", "|---|---|---|---|---|---|---|"]
    for ren in dict.fromkeys(r["renderer"] for r in rows):
        for x in margin_summary([r for r in rows if r["renderer"] == ren]):
            out.append(f"| {ren} | {x['los_margin_m']} | {x['scenes']} | {x['served_same']} "
                       f"| {x['target_met']} | {x['regret_mean']:.3f} | {x['regret_min']:.3f} |")
    return out + [""]


def _scale_summary(runs: list[dict]) -> dict:
    """Scale found from the vehicles (no gsd_m given): relative error of gsd_m."""
    if not runs:
        return {}
    e = np.array([r["error"] for r in runs])
    return {"scale_err_mean": float(e.mean()), "scale_err_sd": float(e.std()),
            "scale_err_abs_mean": float(np.abs(e).mean()),
            "scale_err_abs_max": float(np.abs(e).max()),
            "extract_s_mean_noscale": float(np.mean([r["extract_s"] for r in runs]))}


#: per family and renderer, the figures of the summary table: (label, key, format)
COLUMNS = [("scenes", "scenes", "d"), ("phantom / missed bldgs", ("phantom_buildings", "missed_buildings"), "d"),
           ("LoS agreement mean (min)", ("los_agreement_mean", "los_agreement_min"), "%"),
           ("regret min (mean)", ("regret_min", "regret_mean"), ".3f"),
           ("same served count", "served_same", "%0"),
           ("UE precision / recall", ("ue_precision", "ue_recall"), ".2f"),
           ("false UEs", "false_ues", "d"),
           ("footprint IoU mean (min)", ("iou_mean", "iou_min"), ".3f"),
           ("height err max (m)", "height_err_max_m", ".2f"),
           ("extract s mean", "extract_s_mean", ".1f")]


def _fmt(v, f: str) -> str:
    if v is None:
        return "-"
    if f == "%":
        return f"{v * 100:.2f} %"
    if f == "%0":
        return f"{v * 100:.0f} %"
    if f == "d":
        return str(int(v))
    return format(v, f)


def _cell(summ: dict, label: str, key, f: str) -> str:
    """One table cell; a pair of keys as "a / b" or "a (b)", as the label says."""
    if isinstance(key, tuple):
        a, b = (_fmt(summ.get(k), f) for k in key)
        return f"{a} ({b})" if "(" in label else f"{a} / {b}"
    return _fmt(summ.get(key), f)


def markdown(rows: list[dict], groups: dict, cmd: str, height_method: str) -> str:
    renderers = sorted({r for _, r in groups}, key=["raster", "mitsuba"].index)
    families = [f for f in FAMILIES if any(g[0] == f for g in groups)]
    out = [f"# Vision benchmark ({len(rows)} rendered image sets)", "",
           f"Command: `{cmd}`", "",
           f"Height method: `{height_method}`; detector: `classical`; 0.2 m/px; 4 oblique "
           "views at 45 deg elevation. Renderers: `raster` (built in) and `mitsuba` (Mitsuba 3 "
           "path tracer, CPU). LoS agreement over 3000 seeded UAV positions per scene; regret: "
           "airtime model, 20 Mbit/s per UE, PSO on both scenes, the extracted scene's with "
           "the widest LoS margin that costs no UE (`optimizer --los-margin auto`).", ""]
    for fam in families:
        out += [f"## {fam}", "", "| metric | " + " | ".join(renderers) + " |",
                "|---|" + "---|" * len(renderers)]
        for label, key, f in COLUMNS:
            out.append(f"| {label} | " + " | ".join(
                _cell(groups[(fam, r)], label, key, f) if (fam, r) in groups else "-"
                for r in renderers) + " |")
        out.append("")
    out += _margin_table(rows)
    out += ["## Per scene", "",
            "| family | renderer | seed | bldgs found | phantom | min IoU | max height err (m) "
            "| UEs found/true/reported | LoS agreement | regret (served ex/true) | extract (s) "
            "| scale err without gsd_m |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s = r["score"]["summary"]
        ns = f"{r['noscale']['error'] * 100:+.1f} %" if "noscale" in r else "-"
        los = _fmt(s.get("los_agreement"), "%")
        reg = (f"{s['regret_ratio']:.3f} ({s['served_extracted']}/{s['served_true']})"
               if "regret_ratio" in s else "-")
        out.append(f"| {r['family']} | {r['renderer']} | {r['seed']} "
                   f"| {s['buildings_found']}/{s['buildings_truth']} | {s['phantom_buildings']} "
                   f"| {_fmt(s['min_iou'], '.3f')} | {_fmt(s['max_height_error_m'], '.2f')} "
                   f"| {r['score']['ue_matched']}/{r['score']['ue_truth']}/{r['score']['ue_extracted']} "
                   f"| {los} | {reg} | {r['extract_s']:.2f} | {ns} |")
    return "\n".join(out) + "\n"


def plot(groups: dict, path: Path) -> None:
    """LoS agreement and placement regret per family, one bar per renderer."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    renderers = sorted({r for _, r in groups}, key=["raster", "mitsuba"].index)
    families = [f for f in FAMILIES if any(g[0] == f for g in groups)]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    x = np.arange(len(families))
    wdt = 0.8 / max(len(renderers), 1)
    for k, r in enumerate(renderers):
        for ax, key, scale in ((axes[0], "los_agreement_min", 100), (axes[1], "regret_min", 1)):
            vals = [groups.get((f, r), {}).get(key, np.nan) * scale for f in families]
            ax.bar(x + (k - (len(renderers) - 1) / 2) * wdt, vals, wdt, label=r)
    axes[0].axhline(99, color="k", lw=0.8, ls="--")
    axes[1].axhline(0.99, color="k", lw=0.8, ls="--")
    axes[0].set_ylabel("LoS agreement, worst scene (%)")
    axes[1].set_ylabel("placement regret ratio, worst scene")
    lows = [g.get("los_agreement_min", 1.0) for g in groups.values()]
    axes[0].set_ylim(max(0.0, np.floor(min(lows) * 20) * 5 - 5), 100.5)
    axes[1].set_ylim(0, 1.05)
    for ax in axes:
        ax.set_xticks(x, families, rotation=20)
        ax.legend(fontsize=8, loc="lower left", framealpha=0.9)
    fig.suptitle("Vision end to end, per scene family and renderer (dashed: the target)")
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(prefix=path.stem + ".", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        Path(tmp).unlink(missing_ok=True)


def _margin_list(text: str) -> list[float | str]:
    """--los-margins: comma-separated metres (0-10) or auto."""
    out = [los_margin_arg(t) for t in text.split(",") if t.strip()]
    if not out:
        raise argparse.ArgumentTypeError("give at least one margin, e.g. 0,1,2,3,auto")
    return list(dict.fromkeys(out))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=3, help="scenes per family (default 3)")
    ap.add_argument("--mitsuba-scenes", type=int, default=None,
                    help="scenes per family for the mitsuba renderer (default: --scenes; its "
                         "renders take about a minute each)")
    ap.add_argument("--seed0", type=int, default=100, help="first scene seed (default 100)")
    ap.add_argument("--families", default=",".join(FAMILIES),
                    help=f"comma-separated families (default all: {','.join(FAMILIES)})")
    ap.add_argument("--renderers", default="raster,mitsuba",
                    help="comma-separated: raster, mitsuba (default both; mitsuba needs "
                         "./setup.sh --with-mitsuba)")
    ap.add_argument("--height-method", default="edges", choices=["edges", "stereo"])
    ap.add_argument("--los-samples", type=int, default=3000,
                    help="UAV positions per scene for the LoS agreement (0: no end-to-end)")
    ap.add_argument("--no-regret", action="store_true", help="skip the placement regret")
    ap.add_argument("--los-margins", type=_margin_list, default=None, metavar="M,M,...",
                    help="also place the extracted scene with each of these LoS margins (metres "
                         "or auto, e.g. 0,1,2,3,auto) and compare their regrets in a table")
    ap.add_argument("--out", default="bench/results/vision.md")
    ap.add_argument("--keep", help="keep the rendered image sets in this folder; a set already "
                                   "there from the same scene, options and renderer sources is "
                                   "reused, not rendered again")
    ap.add_argument("--no-scale", action="store_true",
                    help="skip the second extraction (without gsd_m) of the random family")
    args = ap.parse_args(argv)
    families = [f.strip() for f in args.families.split(",") if f.strip()]
    renderers = [r.strip() for r in args.renderers.split(",") if r.strip()]
    for f in families:
        if f not in FAMILIES:
            ap.error(f"--families: unknown family {f!r}; choose from {', '.join(FAMILIES)}")
    for r in renderers:
        if r not in ("raster", "mitsuba"):
            ap.error(f"--renderers: unknown renderer {r!r}; choose raster and/or mitsuba")
    if "mitsuba" in renderers:
        try:
            import mitsuba  # noqa: F401
        except ImportError:
            ap.error("--renderers mitsuba: Mitsuba 3 is not installed (fix: ./setup.sh "
                     "--with-mitsuba, or --renderers raster)")
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="vision-bench-"))
    rows = []
    try:
        for fam in families:
            for ren in renderers:
                n = args.scenes if ren == "raster" or args.mitsuba_scenes is None \
                    else args.mitsuba_scenes
                for seed in range(args.seed0, args.seed0 + n):
                    r = run_one(fam, seed, ren, work, args.height_method,
                                scale=not args.no_scale and fam == "random" and ren == "raster",
                                los_samples=args.los_samples, regret=not args.no_regret,
                                los_margins=args.los_margins)
                    s = r["score"]["summary"]
                    print(f"{fam} {ren} seed {seed}: phantom {s['phantom_buildings']}, IoU min "
                          f"{s['min_iou']:.3f}, UEs {r['score']['ue_matched']}/"
                          f"{r['score']['ue_truth']}/{r['score']['ue_extracted']}, LoS "
                          f"{_fmt(s.get('los_agreement'), '%')}, regret "
                          f"{_fmt(s.get('regret_ratio'), '.3f')}, render {r['render_s']:.1f} s, "
                          f"extract {r['extract_s']:.2f} s", flush=True)
                    rows.append(r)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    groups = {(f, r): summarise([x for x in rows if x["family"] == f and x["renderer"] == r])
              for f in families for r in renderers}
    cmd = "./vtopa bench vision " + " ".join(argv if argv is not None else sys.argv[1:])
    out = Path(args.out)
    write_text_atomic(out, markdown(rows, groups, cmd.strip(), args.height_method))
    write_text_atomic(out.with_suffix(".json"), json.dumps(
        {"groups": [{"family": f, "renderer": r, **g} for (f, r), g in groups.items()],
         "los_margins": {ren: margin_summary([r for r in rows if r["renderer"] == ren])
                         for ren in renderers},
         "runs": rows}, indent=1, default=float))
    plot(groups, out.with_suffix(".png"))
    print(out.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Command line of the vision stage.

    ./vtopa vision render SCENE -o DIR [--seed N] [--no-gsd] ...
    ./vtopa vision extract DIR -o scene.json [--annotated out.png] ...
    ./vtopa vision score EXTRACTED TRUTH [-o score.json]

Each prints a short summary and writes machine-readable files.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import VisionError


def _render(args: argparse.Namespace) -> int:
    from .render import RenderOptions, render_scene
    if args.renderer == "mitsuba":
        from .render_mitsuba import render_scene_mitsuba as render_scene
    opt = RenderOptions(seed=args.seed, gsd_m=args.gsd, elevation_deg=args.elevation,
                        azimuths_deg=tuple(args.azimuths), trees=args.trees,
                        roof_equipment=not args.no_equipment, noise_sigma=args.noise,
                        write_gsd=not args.no_gsd,
                        street_coloured=tuple(args.street_coloured or ()),
                        sun_azimuth_deg=args.sun_azimuth, sun_elevation_deg=args.sun_elevation,
                        roof_palette=args.roof_palette, tree_placement=args.tree_placement)
    path = render_scene(args.scene, args.out, opt)
    views = json.loads(path.read_text())["views"]
    print(f"rendered {len(views)} views of {args.scene} into {args.out} (seed {args.seed})")
    for v in views:
        c = v["camera"]
        print(f"  {v['file']:<18} {v['kind']:<8} azimuth {c['azimuth_deg']:7.1f}  "
              f"elevation {c['elevation_deg']:5.1f}")
    print(f"wrote {path}")
    return 0


def _output_file(path: str, what: str) -> Path:
    """An output file path that is not a directory (checked before the work)."""
    out = Path(path)
    if out.is_dir():
        raise VisionError(out, "is a directory", f"give a file name for the {what}, e.g. "
                          f"{out / ('scene.json' if what == 'scene' else 'score.json')}")
    return out


def _write(out: Path, text: str) -> None:
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    except OSError as exc:
        raise VisionError(out, f"cannot be written ({exc.strerror or exc})",
                          "check the path and its permissions") from None


def _extract(args: argparse.Namespace) -> int:
    from .extract import extract
    out = _output_file(args.out, "scene")
    ex = extract(args.dir, backend=args.detector, weights=args.weights,
                 confidence=args.confidence, height_method=args.height_method,
                 ue_height_m=args.ue_height)
    _write(out, json.dumps(ex.scene, indent=2) + "\n")
    sc = ex.scene
    print(f"{args.dir}: {len(sc['buildings'])} buildings, {len(sc['ues'])} UEs "
          f"(scale {ex.scale.gsd_m:.4f} m/px from {ex.scale.source}; "
          f"{ex.seconds['total']:.2f} s)")
    for b, he in zip(sc["buildings"], ex.heights):
        std = "-" if b["height_std_m"] is None else f"{b['height_std_m']:.2f}"
        print(f"  {b['id']}: {len(b['bottom_corners'])} vertices, height "
              f"{b['top_corners'][0][2]:.1f} m (std {std} m over "
              f"{sum(v is not None for v in he.per_view_m)} views, {b['height_method']})")
    for u in sc["ues"]:
        x, y, z = u["position"]
        print(f"  {u['id']}: ({x:.1f}, {y:.1f}, {z:.1f}) confidence {u['confidence']:.2f}")
    print(f"wrote {out}")
    if args.annotated:
        from .annotate import write_figures
        for p in write_figures(ex, args.annotated, args.map):
            print(f"wrote {p}")
    return 0


def _margin(text: str) -> float | str:
    """--los-margin: a distance from 0 to 10 m, or auto (imported when asked:
    ``optimizer.margin.los_margin_arg``)."""
    from optimizer.margin import los_margin_arg
    return los_margin_arg(text)


def _score(args: argparse.Namespace) -> int:
    from .score import format_score, score
    s = score(args.extracted, args.truth, ue_tol_m=args.ue_tol,
              end_to_end=not args.no_end_to_end, los_samples=args.los_samples,
              regret=not args.no_regret, seed=args.seed, los_margin_m=args.los_margin)
    print(format_score(s))
    out = _output_file(args.out, "score") if args.out else Path(args.extracted).with_suffix(".score.json")
    _write(out, json.dumps(s.to_dict(), indent=2) + "\n")
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="./vtopa vision",
                                 description="Aerial images to a vtopa-scene/1 scene, and back.")
    sub = ap.add_subparsers(dest="cmd", required=True)

    r = sub.add_parser("render", help="render a scene into an image set (images + views.json)",
                       description="Render SCENE into DIR: a top view, oblique views and "
                                   "views.json (vtopa-views/1). Seeded: the same seed gives "
                                   "identical images.")
    r.add_argument("scene", help="vtopa-scene/1 file")
    r.add_argument("-o", "--out", required=True, help="output folder")
    r.add_argument("--seed", type=int, default=0,
                   help="the seed of every random choice of the rendering (default 0); the same "
                        "seed gives identical images")
    r.add_argument("--gsd", type=float, default=0.2, help="metres per pixel (default 0.2)")
    r.add_argument("--elevation", type=float, default=45.0,
                   help="oblique views' elevation in degrees (default 45)")
    r.add_argument("--azimuths", type=float, nargs="+", default=[45, 135, 225, 315],
                   help="oblique views' azimuths in degrees (default 45 135 225 315)")
    r.add_argument("--trees", type=int, default=3, help="number of trees (distractors)")
    r.add_argument("--no-equipment", action="store_true", help="no roof equipment")
    r.add_argument("--noise", type=float, default=3.0, help="sensor noise, grey levels")
    r.add_argument("--no-gsd", action="store_true",
                   help="leave gsd_m and look_at out of views.json (scale from vehicle sizes)")
    r.add_argument("--street-coloured", nargs="*", metavar="ID",
                   help="buildings whose roof gets the street's colour")
    r.add_argument("--sun-azimuth", type=float, help="degrees; default drawn from the seed")
    r.add_argument("--sun-elevation", type=float, help="degrees; default drawn from the seed")
    r.add_argument("--renderer", choices=["raster", "mitsuba"], default="raster",
                   help="raster: the built-in z-buffer renderer (default); mitsuba: Mitsuba 3's "
                        "path tracer on the CPU, another look (JPEG; ./setup.sh --with-mitsuba)")
    r.add_argument("--roof-palette", choices=["any", "dark"], default="any",
                   help="dark: roofs as dark as shaded asphalt")
    r.add_argument("--tree-placement", choices=["open", "street"], default="open",
                   help="street: tree crowns over the streets, near the walls")
    r.set_defaults(func=_render)

    e = sub.add_parser("extract", help="extract a vtopa-scene/1 scene from an image set",
                       description="Read DIR/views.json and its images; write the scene "
                                   "(footprints, heights, UEs) and optional figures.")
    e.add_argument("dir", help="folder with views.json")
    e.add_argument("-o", "--out", required=True, help="scene file to write")
    e.add_argument("--annotated", help="annotated top view (PNG); the 2-D map and the "
                                       "heights figure are written beside it")
    e.add_argument("--map", help="2-D map file (default: <annotated>_map.png)")
    e.add_argument("--detector", default="classical", choices=["classical", "yolo", "roboflow"],
                   help="vehicle detector (default classical, offline)")
    e.add_argument("--weights", help="YOLO weights file (yolo detector)")
    e.add_argument("--confidence", type=float,
                   help="detector confidence threshold (roboflow default 0.05, yolo 0.25)")
    e.add_argument("--height-method", default="edges", choices=["edges", "stereo"],
                   help="edges: Sobel + Hough vertical edges, median over views (the "
                        "paper's); stereo: plane-sweep roof height")
    e.add_argument("--ue-height", type=float, default=1.5, help="UE antenna height (m)")
    e.set_defaults(func=_extract)

    s = sub.add_parser("score", help="accuracy of an extracted scene against the truth",
                       description="Per-building footprint IoU, vertex and height errors; "
                                   "phantom and missed buildings; UE precision, recall and "
                                   "position error; end to end: LoS agreement over seeded UAV "
                                   "positions and the placement regret (docs/vision.md).")
    s.add_argument("extracted", help="the extracted scene (vtopa-scene/1, from vision extract)")
    s.add_argument("truth", help="the true scene (vtopa-scene/1) it is compared with")
    s.add_argument("-o", "--out", help="score file (default: EXTRACTED.score.json)")
    s.add_argument("--ue-tol", type=float, default=1.0,
                   help="a UE counts as found within this distance (m)")
    s.add_argument("--los-samples", type=int, default=3000,
                   help="UAV positions sampled for the LoS agreement (default 3000)")
    s.add_argument("--seed", type=int, default=0,
                   help="seed of the sampled UAV positions and of the placement (default 0)")
    s.add_argument("--no-regret", action="store_true",
                   help="skip the placement regret (two optimiser runs, a few seconds)")
    s.add_argument("--los-margin", type=_margin, default=None, metavar="M|auto",
                   help="LoS margin (m) of the placement on the extracted scene (default auto: "
                        "the widest of 3, 2, 1, 0 m that costs no extracted UE; 0: the plain "
                        "search; see ./vtopa optimize --los-margin)")
    s.add_argument("--no-end-to-end", action="store_true",
                   help="skip LoS agreement and placement regret (needs the optimizer package)")
    s.set_defaults(func=_score)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except VisionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())

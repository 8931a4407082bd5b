"""End-to-end accuracy: what an extracted scene does to the decisions made on it.

Footprint IoU hides the errors that matter downstream (a thin phantom
building in a street keeps IoU high and blocks every link through it), so
the extracted scene is judged by the optimiser's own tests:

* **LoS agreement**: over a seeded sample of UAV positions in the true
  scene's search space (optimiser's box: the UEs' bounding box plus margin,
  from the tallest roof up), the share of UAV-UE links (true UE positions)
  whose LoS decision (``optimizer.los.line_of_sight``) is the same with the
  extracted buildings as with the true ones.
* **Placement regret**: place the UAV on the extracted scene (its UEs, the
  same demand each), score that position on the true scene, and compare
  with the position placed on the true scene: the ratio of the aggregate
  throughputs and the served-UE counts (airtime model where its
  calibration loads, else the ITU model).  The extracted scene's placement
  keeps a LoS margin (``PLACEMENT_LOS_MARGIN_M``): extracted edges lie
  tenths of a metre off the true ones, so a position where one metre decides
  a link's LoS is one the true scene may not grant.  The reference is the
  true scene's plain optimum (no margin), the best the optimiser knows.
  By default the margin is chosen per scene ("auto",
  ``optimizer.api.place_widest_margin``): the widest of 3, 2, 1 and 0 m whose
  position serves as many extracted UEs as the best of them, at 99 % of the
  best throughput.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

#: UAV positions sampled for the LoS agreement
LOS_SAMPLES = 3000
#: demand of every UE (Mbit/s) for the placement regret
DEMAND_MBPS = 20.0
#: LoS margin of the placement on the extracted scene (optimizer.problem): "auto"
#: (the widest of optimizer.api.AUTO_LOS_MARGINS_M that costs no extracted UE)
#: or metres.  On 92 extracted image sets auto served as many true UEs as the
#: true optimum on 70, a fixed 1 m on 64, 1.5 m on 66, none on 55 (docs/vision.md)
PLACEMENT_LOS_MARGIN_M: float | str = "auto"


def _scene(doc: Mapping | str):
    """The scene as the optimiser loads it; its errors as VisionError (file, field, fix)."""
    from .errors import VisionError
    try:
        from scenes import SceneError, load_scene
    except ImportError:
        raise VisionError(doc if isinstance(doc, str) else "<scene>",
                          "the end-to-end score needs the project's scenes and optimizer "
                          "packages", "run it from the project, or score with "
                          "--no-end-to-end") from None
    try:
        return load_scene(doc)
    except SceneError as exc:
        raise VisionError(doc if isinstance(doc, str) else "<scene>",
                          f"the optimiser cannot load it for the end-to-end score ({exc})",
                          "fix the scene, or score with --no-end-to-end") from None


def los_agreement(truth: Mapping | str, extracted: Mapping | str, n: int = LOS_SAMPLES,
                  seed: int = 0) -> dict:
    """Share of UAV-UE links whose LoS decision the extracted buildings get right.

    Returns agreement, links, false_nlos (blocked by the extraction only:
    phantom or too-large buildings) and false_los (a building missed or too
    small), and the sampled box.
    """
    from optimizer.geometry import inside_buildings, scene_triangles
    from optimizer.grid import search_bounds
    from optimizer.los import line_of_sight
    tr, ex = _scene(truth), _scene(extracted)
    ue = np.array([u.position for u in tr.ues], float).reshape(-1, 3)
    if len(ue) == 0:
        return {"agreement": 1.0, "links": 0, "false_nlos": 0, "false_los": 0, "samples": 0}
    box = search_bounds(tr, ue)
    rng = np.random.default_rng(seed)
    lo = np.array([box[k][0] for k in "xyz"])
    hi = np.array([box[k][1] for k in "xyz"])
    uav = lo + rng.random((n, 3)) * (hi - lo)
    uav = uav[~inside_buildings(uav, tr)]          # the search space holds no true roof
    a = line_of_sight(uav, ue, scene_triangles(tr))
    b = line_of_sight(uav, ue, scene_triangles(ex))
    links = a.size
    i, j = np.nonzero(a != b)
    return {"agreement": float((a == b).mean()) if links else 1.0, "links": int(links),
            "false_nlos": int((a & ~b).sum()), "false_los": int((~a & b).sum()),
            "samples": int(len(uav)), "seed": seed,
            "box": {k: [round(float(v), 3) for v in box[k]] for k in "xyz"},
            "by_building": disagreement_sources(tr, ex, ue[j], uav[i])}


#: steps along a disagreeing link when its first crossing of the difference is sought
SOURCE_STEPS = 400


def _inside(pts: np.ndarray, buildings) -> np.ndarray:
    """(n,) index of the building each 3-D point is inside of (-1: none)."""
    from .geometry import points_in_polygon
    out = np.full(len(pts), -1)
    for k, b in enumerate(buildings):
        m = (out < 0) & (pts[:, 2] <= b.height)
        if m.any():
            m[m] = points_in_polygon(pts[m, :2], b.footprint)
            out[m] = k
    return out


def disagreement_sources(truth, extracted, ue: np.ndarray, uav: np.ndarray) -> list[dict]:
    """Where the disagreeing links go wrong, per true building, most links first.

    A link's decision differs because, going up from the UE, it first
    enters space that only one of the two scenes calls building: a part of
    a true building the extraction lacks ("short") or extracted building
    where there is none ("beyond"), or, over the other scene's footprint,
    a roof of another height ("height"); the link is put down to the true
    building nearest that point ("none": no true building), and for the
    footprint errors the other outline's distance there (how far off the
    extraction is: ``median_off_m``).  A link that grazes a difference
    finer than even the second, finer pass's steps is left out.  truth,
    extracted: loaded scenes; ue, uav: (n, 3) ends of the disagreeing links.
    """
    rows: dict[str, dict] = {}
    missed = _put_down(truth, extracted, ue, uav, SOURCE_STEPS, rows)
    # a link that only grazes the difference: once more, ten times finer
    _put_down(truth, extracted, ue[missed], uav[missed], 10 * SOURCE_STEPS, rows)
    total = len(ue)
    out = []
    for r in sorted(rows.values(), key=lambda r: -r["links"]):
        off = np.array(r.pop("off"))
        r["share"] = round(r["links"] / total, 4)
        r["median_off_m"] = (round(float(np.median(off)), 2)
                             if len(off) and np.isfinite(off).all() else None)
        out.append(r)
    return out


def _put_down(truth, extracted, ue: np.ndarray, uav: np.ndarray, steps: int,
              rows: dict) -> np.ndarray:
    """``disagreement_sources``' count for the links it can place with this many
    steps, into rows; returns the mask of the links it could not."""
    from .geometry import nearest_outline_distance, point_polygon_distance
    t = np.linspace(0.0, 1.0, steps)
    batch = max(1, 100_000 // steps)
    unplaced = np.zeros(len(ue), bool)
    for lo in range(0, len(ue), batch):
        u, v = ue[lo:lo + batch], uav[lo:lo + batch]
        pts = (u[:, None, :] + t[None, :, None] * (v - u)[:, None, :]).reshape(-1, 3)
        it = _inside(pts, truth.buildings).reshape(len(u), -1)
        ie = _inside(pts, extracted.buildings).reshape(len(u), -1)
        differ = (it >= 0) != (ie >= 0)
        has = differ.any(axis=1)
        unplaced[lo:lo + batch] = ~has
        first = np.argmax(differ, axis=1)
        at = pts.reshape(len(u), -1, 3)[np.arange(len(u)), first]   # the first differing point
        for n in np.nonzero(has)[0]:
            p, k = at[n], first[n]
            short = it[n, k] >= 0
            other = extracted.buildings if short else truth.buildings
            # over the other scene's footprint (above its roof): the heights differ
            height = _inside(np.array([[p[0], p[1], 0.0]]), other)[0] >= 0
            if short:
                b = truth.buildings[it[n, k]].id
            else:                             # the true outlines' distances, reused below
                near = [point_polygon_distance(p[None, :2], b.footprint)[0]
                        for b in truth.buildings]
                b = truth.buildings[int(np.argmin(near))].id if near else "none"
            r = rows.setdefault(b, {"truth_id": b, "links": 0, "short": 0, "beyond": 0,
                                    "height": 0, "off": []})
            r["links"] += 1
            if height:
                r["height"] += 1
            else:
                r["short" if short else "beyond"] += 1
                r["off"].append(float(nearest_outline_distance(
                    p[None, :2], [o.footprint for o in other])[0] if short
                    else min(near, default=np.inf)))
    return unplaced


def _model(scene) -> str:
    """The airtime model where its calibration loads, else ITU."""
    try:
        from optimizer.airtime import load_calibration
        load_calibration()
        return "airtime"
    except Exception:                      # no calibration shipped: the ITU model
        return "itu"


def placement_regret(truth: Mapping | str, extracted: Mapping | str,
                     demand_mbps: float = DEMAND_MBPS, model: str | None = None,
                     method: str = "pso", seed: int = 0,
                     los_margin_m: float | str = PLACEMENT_LOS_MARGIN_M) -> dict:
    """Place on the extracted scene, score on the true one; compare with the true placement.

    ratio = aggregate throughput (true scene) at the extracted scene's
    position (placed with ``los_margin_m``, metres or "auto") / at the true scene's plain
    optimum; served counts at both.  A position inside a true building (a
    missed building) serves nobody.
    """
    return placement_regrets(truth, extracted, [los_margin_m], demand_mbps, model, method,
                             seed)[0]


def placement_regrets(truth: Mapping | str, extracted: Mapping | str,
                      los_margins_m: list[float | str], demand_mbps: float = DEMAND_MBPS,
                      model: str | None = None, method: str = "pso", seed: int = 0
                      ) -> list[dict]:
    """``placement_regret`` at each of several LoS margins, the true optimum placed once
    (which margin to trust is itself measured: ``bench vision --los-margins``)."""
    from optimizer.api import evaluate_at, place
    tr, ex = _scene(truth), _scene(extracted)
    model = model or _model(tr)
    objective = "served-throughput" if model == "airtime" else "paper"
    d_tr = {u.id: demand_mbps for u in tr.ues}
    d_ex = {u.id: demand_mbps for u in ex.ues}
    if not d_tr:
        return [{"ratio": 1.0, "served_true": 0, "served_extracted": 0, "model": model,
                 "los_margin_m": _margin(m)} for m in los_margins_m]
    best = place(tr, d_tr, method=method, model=model, seed=seed, objective=objective)
    base = {"model": model, "objective": objective, "method": method, "demand_mbps": demand_mbps,
            "true_position": [float(v) for v in best.position],
            "true_mbps": best.aggregate_mbps, "served_true": best.extra["served_count"]}
    out = []
    for margin in los_margins_m:
        row = {**base, "los_margin_m": _margin(margin)}
        out.append(row)
        if not d_ex:
            row.update(ratio=0.0, extracted_position=None, extracted_mbps=0.0,
                       served_extracted=0)
            continue
        mine = place(ex, d_ex, method=method, model=model, seed=seed, objective=objective,
                     los_margin_m=margin)
        if margin == "auto":
            row["los_margin_chosen_m"] = mine.extra["los_margin_m"]
        pos = [float(v) for v in mine.position]
        try:
            at = evaluate_at(tr, d_tr, pos, model=model, objective=objective)
            mbps, served = at.aggregate_mbps, at.extra["served_count"]
        except ValueError:                 # inside a true building, or outside the venue
            mbps, served = 0.0, 0
        ratio = mbps / best.aggregate_mbps if best.aggregate_mbps > 0 else 1.0
        row.update(ratio=float(ratio), extracted_position=pos, extracted_mbps=float(mbps),
                   served_extracted=int(served))
    return out


def _margin(m: float | str) -> float | str:
    return m if m == "auto" else float(m)


def end_to_end(truth: Mapping | str, extracted: Mapping | str, samples: int = LOS_SAMPLES,
               seed: int = 0, regret: bool = True, los_margin_m: float | str | None = None
               ) -> dict:
    """Both measures, as ``score.json``'s ``end_to_end`` field."""
    out = {"los": los_agreement(truth, extracted, samples, seed)}
    if regret:
        margin = PLACEMENT_LOS_MARGIN_M if los_margin_m is None else los_margin_m
        out["regret"] = placement_regret(truth, extracted, seed=seed, los_margin_m=margin)
    return out

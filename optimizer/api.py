"""The optimiser's Python API: ``place`` searches, ``evaluate_at`` scores a given position."""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from scenes import Scene, load_scene

from . import mcs
from .geometry import inside_buildings
from .airtime import hidden_ue_pairs
from .links import LinkModel, Radio, make_model
from .methods import METHODS, MethodResult
from .placement import Placement
from .problem import TIE_COLUMNS, Problem

#: Tied positions listed in the output (the counts cover all of them).
MAX_LISTED_TIES = 20


def _scene(scene: Scene | str | Mapping) -> Scene:
    return scene if isinstance(scene, Scene) else load_scene(scene)


def _placement(problem: Problem, point: np.ndarray, method: str, res: MethodResult | None,
               seconds: float, seed: int | None, count_ties: bool) -> Placement:
    ev = problem.evaluate(point[None, :])
    in_pa = problem.in_pa
    z = float(point[2])
    dmax = problem.model.dmax_m(problem.snr_req_db, problem.ue_pos, z)
    covered = problem.model.covered(point[None, :], problem.ue_pos, problem.snr_req_db)[0]
    ues = []
    for j, uid in enumerate(problem.ue_ids):
        ues.append({
            "id": uid,
            "demand_mbps": float(problem.demands[j]),
            "mcs": int(problem.mcs_idx[j]),
            "snr_req_db": round(float(problem.snr_req_db[j]), 4),
            "d_max_m": round(float(dmax[j]), 4),
            "in_pa": bool(in_pa[j]),
            "covered": bool(covered[j]),
            "los": bool(ev.los[0, j]),
            "distance_m": round(float(ev.distance_m[0, j]), 4),
            "snr_db": round(float(ev.snr_db[0, j]), 4),
            "capacity_mbps": round(float(ev.capacity_mbps[0, j]), 4),
            "rate_mbps": round(float(ev.rate_mbps[0, j]), 6),
            "served": bool(ev.served[0, j]),
        })
        if ev.airtime is not None:
            a = ev.airtime
            dl = float(a.delay_ms[0, j])
            ues[-1].update({
                "link_mcs": int(a.link_mcs[0, j]) if a.link_mcs[0, j] >= 0 else None,
                "saturated": bool(a.saturated[0, j]),
                "predicted_delay_ms": round(dl, 4) if np.isfinite(dl) else None,
            })
    names = problem.ue_ids
    inter = [{"ues": [names[j] for j in i.ues], "points": i.points}
             for i in problem.intersections]
    tied_total = r_tied = None
    if res is not None:
        keys = res.all_keys
        if keys is None and count_ties:
            keys, _ = problem.evaluate_all()
        if keys is not None:
            best = ev.keys()[0]
            tied_total = int(np.all(keys[:, :TIE_COLUMNS] == best[None, :TIE_COLUMNS], axis=1).sum())
            r_tied = int((keys[:, 0] == best[0]).sum())
    ties = problem.grid.points(res.ties[:MAX_LISTED_TIES]) if res is not None else point[None, :]
    g = problem.grid
    extra = {"mcs_table": mcs.SOURCE, "demand_total_mbps": float(problem.demands.sum()),
             "objective": problem.objective, "served_count": int(ev.served_count[0]),
             "jain_index": round(float(ev.jain[0]), 6)}
    if problem.los_margin_m > 0:
        extra["los_margin_m"] = problem.los_margin_m
    if ev.airtime is not None:
        a = ev.airtime
        rate = float(a.access_rate_hz[0])
        extra["airtime"] = {
            "load": round(float(a.load[0]), 6),
            "headroom": round(float(1.0 - a.load[0]), 6),
            "saturated_ues": [problem.ue_ids[j] for j in np.flatnonzero(a.saturated[0])],
            "contenders": int(a.contenders[0]),
            "access_rate_hz": round(rate, 3) if np.isfinite(rate) else None,
            "calibration": problem.model.calibration.describe(),
            "hidden_pairs": [[problem.ue_ids[i], problem.ue_ids[j]] for i, j in hidden_ue_pairs(
                problem.model, problem.ue_pos, problem.triangles, a.served[0])],
        }
    if res is not None and res.info:
        extra[method] = dict(res.info)
    return Placement(
        method=method, position=point, aggregate_mbps=float(ev.R[0]),
        optimal_positions=ties, pa_ues=[names[j] for j in problem.pa.ues],
        candidates=int(len(problem.valid_idx)),
        evaluations=res.evaluations if res is not None else 1, seconds=seconds,
        model=problem.model.describe(), ues=ues,
        scene=problem.scene.name, seed=seed,
        tied_visited=int(len(res.ties)) if res is not None else None,
        tied_total=tied_total, r_tied_total=r_tied, intersections=inter,
        search_space={"bounds": {k: [round(float(x), 6) for x in v] for k, v in g.bounds.items()},
                      "step_m": g.step, "grid_points": g.size,
                      "shape": list(g.shape)},
        extra=extra)


def build_problem(scene: Scene | str | Mapping, demands_mbps: Mapping[str, float],
                  model: str | LinkModel = "paper", radio: Radio | None = None,
                  nlos_loss_db: float = 20.0, objective: str = "paper",
                  calibration: object = None, los_margin_m: float = 0.0) -> Problem:
    """Algorithm 1's set-up (spheres, P_a, valid positions) for a scene and demands."""
    sc = _scene(scene)
    lm = model if isinstance(model, LinkModel) else make_model(model, sc, radio, nlos_loss_db,
                                                               calibration)
    return Problem.build(sc, dict(demands_mbps), lm, objective=objective,
                         los_margin_m=los_margin_m)


def place(scene: Scene | str | Mapping, demands_mbps: Mapping[str, float],
          method: str = "pso", model: str | LinkModel = "paper", seed: int = 0,
          count_ties: bool = False, radio: Radio | None = None, nlos_loss_db: float = 20.0,
          objective: str = "paper", calibration: object = None, uavs: int | str = 1,
          los_margin_m: float | str = 0.0, **options: object) -> Placement:
    """Where VTOPA puts the UAV for ``demands_mbps`` (UE id -> Mbit/s).

    method : one of :data:`optimizer.methods.METHODS`; model : "paper", "itu" or
    "airtime" (or a LinkModel); objective : one of
    :data:`optimizer.problem.OBJECTIVES`; calibration : the airtime model's table
    (a path or a :class:`~optimizer.airtime.Calibration`; default the shipped one);
    seed seeds the method's numpy Generator; count_ties also counts the whole tied
    set for methods that do not score every position (costs one exhaustive
    evaluation); options go to the method (e.g. PSO's particles, iterations, w,
    c1, c2, patience).  uavs : K > 1 or "auto" places several UAVs
    (:func:`optimizer.multi.place_many`, which also takes min_separation_m, max_uavs,
    co_channel); 1 (the default) is the single-UAV search, unchanged.
    los_margin_m > 0 keeps the search off LoS knife edges (``optimizer.problem``;
    one UAV only); "auto" takes the widest that costs no served UE
    (:func:`place_widest_margin`).
    """
    if uavs != 1 and los_margin_m:
        raise ValueError("los_margin_m is for one UAV; place several UAVs without it")
    if los_margin_m == "auto":
        return place_widest_margin(scene, demands_mbps, method=method, model=model, seed=seed,
                                   count_ties=count_ties, radio=radio,
                                   nlos_loss_db=nlos_loss_db, objective=objective,
                                   calibration=calibration, **options)
    if uavs != 1:
        from .multi import place_many
        return place_many(scene, demands_mbps, uavs=uavs, method=method, model=model,
                          seed=seed, count_ties=count_ties, radio=radio,
                          nlos_loss_db=nlos_loss_db, objective=objective,
                          calibration=calibration, **options)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    t0 = time.perf_counter()
    problem = build_problem(scene, demands_mbps, model, radio, nlos_loss_db, objective,
                            calibration, los_margin_m)
    res = METHODS[method](problem, seed=seed, **options)
    point = problem.grid.points(np.array([res.best]))[0]
    seconds = time.perf_counter() - t0
    return _placement(problem, point, method, res, seconds, seed, count_ties)


#: margins (m) tried by the widest-margin placement (``los_margin_m="auto"``), widest first
AUTO_LOS_MARGINS_M = (3.0, 2.0, 1.0, 0.0)
#: ... whose position's throughput (no margin) is within this share of the best
AUTO_MARGIN_MBPS_TOL = 0.01


def place_widest_margin(scene: Scene | str | Mapping, demands_mbps: Mapping[str, float],
                        margins: tuple[float, ...] = AUTO_LOS_MARGINS_M,
                        **options: object) -> Placement:
    """The placement with the widest LoS margin that costs no served UE.

    One placement per margin (``place`` with ``los_margin_m``); each position is
    scored on the scene as it is (no margin), and the widest margin wins whose
    position serves as many UEs as the best of them, with an aggregate
    throughput within AUTO_MARGIN_MBPS_TOL of the best at that count (a wide
    margin can keep every UE only from farther away, at a lower MCS).  On an
    uncertain scene (one extracted from images) a fixed margin either stays on
    a knife edge wider than it or, where the region that serves everyone is
    thinner than it, gives up a UE that a narrower one keeps.  ``extra``
    records the margin chosen and, per margin tried, the served count and
    throughput.
    """
    if not margins or any(not 0.0 <= float(m) < np.inf for m in margins):
        raise ValueError(f"margins {margins!r}: expected distances >= 0 m")
    if options.get("uavs", 1) != 1:
        raise ValueError("the widest-margin placement is for one UAV")
    keep = {k: options[k] for k in ("model", "radio", "nlos_loss_db", "objective",
                                    "calibration") if k in options}
    tried, placed = [], []
    for m in sorted({float(m) for m in margins}, reverse=True):
        pl = place(scene, demands_mbps, los_margin_m=m, **options)
        at = evaluate_at(scene, demands_mbps, pl.position, **keep)
        tried.append({"los_margin_m": m, "served_count": int(at.extra["served_count"]),
                      "aggregate_mbps": round(float(at.aggregate_mbps), 3)})
        placed.append(pl)
    most = max(t["served_count"] for t in tried)
    fastest = max(t["aggregate_mbps"] for t in tried if t["served_count"] == most)
    k = next(i for i, t in enumerate(tried) if t["served_count"] == most
             and t["aggregate_mbps"] >= (1.0 - AUTO_MARGIN_MBPS_TOL) * fastest)
    pl = placed[k]
    pl.extra.update(los_margin_m=tried[k]["los_margin_m"], los_margin_auto=tried,
                    served_count_plain=most)
    return pl


def evaluate_at(scene: Scene | str | Mapping, demands_mbps: Mapping[str, float],
                position: np.ndarray | list[float], model: str | LinkModel = "paper",
                radio: Radio | None = None, nlos_loss_db: float = 20.0,
                objective: str = "paper", calibration: object = None) -> Placement:
    """Score a given UAV position (anywhere in the venue, outside buildings); method "at"."""
    t0 = time.perf_counter()
    problem = build_problem(scene, demands_mbps, model, radio, nlos_loss_db, objective,
                            calibration)
    p = np.asarray(position, float).reshape(3)
    v = problem.scene.venue
    for k, axis in enumerate("xyz"):
        if not v[axis][0] <= p[k] <= v[axis][1]:
            raise ValueError(f"position {axis} = {p[k]:g} lies outside the venue {list(v[axis])}")
    if p[2] <= 0 or inside_buildings(p[None, :], problem.scene)[0]:
        raise ValueError(f"position ({p[0]:g}, {p[1]:g}, {p[2]:g}) is inside a building or "
                         "not above the ground")
    return _placement(problem, p, "at", None, time.perf_counter() - t0, None, False)

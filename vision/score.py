"""Accuracy of an extracted scene against the true one (``vtopa-vision-score/1``).

Buildings are paired by footprint IoU (Hungarian assignment, pairs with
IoU 0 left unpaired); per pair: IoU, vertex error (each true vertex to the
nearest extracted vertex, mean and max, metres), height error.  UEs are
paired by distance (Hungarian, within ``ue_tol_m``): precision, recall and
horizontal position error; the unpaired ones are listed (``false_ues``,
``missed_ues``) with where they stand against the true buildings.

Phantom buildings are extracted footprints of more than ``PHANTOM_MIN_M2``
that overlap no true building by IoU ``PHANTOM_IOU`` or more (a shadow or
a tree taken for a roof); missed buildings are true ones that no extracted
footprint overlaps that much.  ``vision.endtoend`` adds the measures the
optimiser sees (LoS agreement, placement regret) when asked.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from .geometry import area, iou, nearest_outline_distance, points_in_polygon
from .scene_io import SimpleScene, load_truth

FORMAT = "vtopa-vision-score/1"
UE_TOL_M = 1.0
PHANTOM_IOU = 0.3
PHANTOM_MIN_M2 = 2.0


@dataclass
class BuildingScore:
    truth_id: str
    extracted_id: str | None
    iou: float
    vertex_mean_m: float | None
    vertex_max_m: float | None
    vertices_truth: int
    vertices_extracted: int | None
    height_truth_m: float
    height_extracted_m: float | None
    height_error_m: float | None


@dataclass
class Score:
    buildings: list[BuildingScore]
    false_buildings: list[str]
    ue_precision: float
    ue_recall: float
    ue_matched: int
    ue_truth: int
    ue_extracted: int
    ue_error_mean_m: float | None
    ue_error_max_m: float | None
    ue_pairs: list[dict] = field(default_factory=list)
    phantom_buildings: list[dict] = field(default_factory=list)
    missed_buildings: list[str] = field(default_factory=list)
    end_to_end: dict | None = None
    false_ues: list[dict] = field(default_factory=list)
    missed_ues: list[dict] = field(default_factory=list)

    @property
    def min_iou(self) -> float:
        return min((b.iou for b in self.buildings), default=1.0)

    @property
    def max_height_error(self) -> float:
        errs = [abs(b.height_error_m) for b in self.buildings if b.height_error_m is not None]
        return max(errs, default=float("nan")) if len(errs) == len(self.buildings) else float("inf")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["format"] = FORMAT
        d["summary"] = {"buildings_truth": len(self.buildings),
                        "buildings_found": sum(b.extracted_id is not None for b in self.buildings),
                        "false_buildings": len(self.false_buildings),
                        "mean_iou": float(np.mean([b.iou for b in self.buildings])) if self.buildings else None,
                        "min_iou": self.min_iou,
                        "max_height_error_m": self.max_height_error,
                        "ue_precision": self.ue_precision, "ue_recall": self.ue_recall,
                        "ue_error_max_m": self.ue_error_max_m,
                        "phantom_buildings": len(self.phantom_buildings),
                        "missed_buildings": len(self.missed_buildings)}
        if self.end_to_end:
            d["summary"]["los_agreement"] = self.end_to_end["los"]["agreement"]
            if "regret" in self.end_to_end:
                r = self.end_to_end["regret"]
                d["summary"].update(regret_ratio=r["ratio"], served_true=r["served_true"],
                                    served_extracted=r["served_extracted"])
        return d


def score(extracted: str | dict | SimpleScene, truth: str | dict | SimpleScene,
          ue_tol_m: float = UE_TOL_M, end_to_end: bool = False, los_samples: int = 3000,
          regret: bool = True, seed: int = 0, los_margin_m: float | str | None = None
          ) -> Score:
    """Compare two scenes (paths, dicts or loaded); see the module docstring.

    end_to_end adds LoS agreement over ``los_samples`` seeded UAV positions
    and (``regret``) the placement regret, its extracted placement with a LoS
    margin of ``los_margin_m`` (default ``endtoend.PLACEMENT_LOS_MARGIN_M``);
    both need paths or dicts.
    """
    ex = extracted if isinstance(extracted, SimpleScene) else load_truth(extracted, validate=False)
    tr = truth if isinstance(truth, SimpleScene) else load_truth(truth)
    nb, ne = len(tr.buildings), len(ex.buildings)
    m = np.zeros((nb, ne))
    for i, b in enumerate(tr.buildings):
        for j, e in enumerate(ex.buildings):
            m[i, j] = iou(b.footprint, e.footprint)
    pairs = {}
    if nb and ne:
        rows, cols = linear_sum_assignment(-m)
        pairs = {int(r): int(c) for r, c in zip(rows, cols) if m[r, c] > 0}
    out = []
    for i, b in enumerate(tr.buildings):
        if i not in pairs:
            out.append(BuildingScore(b.id, None, 0.0, None, None, len(b.footprint), None,
                                     b.height, None, None))
            continue
        e = ex.buildings[pairs[i]]
        d = np.linalg.norm(b.footprint[:, None, :] - e.footprint[None, :, :], axis=2).min(axis=1)
        out.append(BuildingScore(b.id, e.id, float(m[i, pairs[i]]), float(d.mean()), float(d.max()),
                                 len(b.footprint), len(e.footprint), b.height, e.height,
                                 float(e.height - b.height)))
    false_b = [ex.buildings[j].id for j in range(ne) if j not in pairs.values()]
    tp = np.array([u.position[:2] for u in tr.ues], float).reshape(-1, 2)
    ep = np.array([u.position[:2] for u in ex.ues], float).reshape(-1, 2)
    ue_pairs = []
    if len(tp) and len(ep):
        dist = np.linalg.norm(tp[:, None] - ep[None], axis=2)
        rows, cols = linear_sum_assignment(dist)
        ue_pairs = [{"truth": tr.ues[r].id, "extracted": ex.ues[c].id, "error_m": float(dist[r, c])}
                    for r, c in zip(rows, cols) if dist[r, c] <= ue_tol_m]
    k = len(ue_pairs)
    errs = [p["error_m"] for p in ue_pairs]
    false_ues, missed_ues = _unpaired_ues(tr, ex, tp, ep, ue_pairs)
    phantom = [{"id": e.id, "area_m2": round(float(abs(area(e.footprint))), 2),
                "height_m": e.height, "best_iou": round(float(m[:, j].max()) if nb else 0.0, 3)}
               for j, e in enumerate(ex.buildings)
               if (m[:, j].max() if nb else 0.0) < PHANTOM_IOU
               and abs(area(e.footprint)) > PHANTOM_MIN_M2]
    missed = [b.id for i, b in enumerate(tr.buildings) if (m[i].max() if ne else 0.0) < PHANTOM_IOU]
    e2e = None
    if end_to_end:
        if isinstance(extracted, SimpleScene) or isinstance(truth, SimpleScene):
            raise TypeError("end_to_end needs the scenes as paths or dicts")
        from .endtoend import end_to_end as measure
        e2e = measure(truth, extracted, los_samples, seed, regret, los_margin_m)
    return Score(out, false_b, k / len(ep) if len(ep) else 1.0, k / len(tp) if len(tp) else 1.0,
                 k, len(tp), len(ep), float(np.mean(errs)) if errs else None,
                 float(np.max(errs)) if errs else None, ue_pairs, phantom, missed, e2e,
                 false_ues, missed_ues)


def _unpaired_ues(tr: SimpleScene, ex: SimpleScene, tp: np.ndarray, ep: np.ndarray,
                  pairs: list[dict]) -> tuple[list[dict], list[dict]]:
    """The false UEs and the missed ones (tp, ep: the true and reported UEs'
    positions), each with where it stands against the true buildings (a false UE
    on a true roof is a roof part the footprints missed; a missed one 1.3-1.7 m
    from a wall is a car parked against it), and, for a missed UE, the nearest
    reported one (within a few metres: found, but placed too far)."""
    fps = [b.footprint for b in tr.buildings]
    wall = lambda p: round(float(nearest_outline_distance(p[None], fps)[0]), 2) if fps else None
    got = {p["extracted"] for p in pairs}
    found = {p["truth"] for p in pairs}
    false = [{"id": u.id, "position": [round(float(v), 2) for v in p],
              "on_true_roof": any(bool(points_in_polygon(p[None], f)[0]) for f in fps),
              "nearest_true_wall_m": wall(p)}
             for u, p in zip(ex.ues, ep) if u.id not in got]
    missed = [{"id": u.id, "position": [round(float(v), 2) for v in p],
               "nearest_true_wall_m": wall(p),
               "nearest_reported_m": (round(float(np.linalg.norm(ep - p, axis=1).min()), 2)
                                      if len(ep) else None)}
              for u, p in zip(tr.ues, tp) if u.id not in found]
    return false, missed


def _margin_text(regret: dict) -> str:
    """How the extracted scene's placement kept off knife edges, for the score's text."""
    m = regret.get("los_margin_m", 0)
    if m == "auto":
        return f"the widest LoS margin that costs no UE ({regret.get('los_margin_chosen_m', 0):g} m)"
    return f"a {m:g} m LoS margin"


def _m(v: float | None) -> str:
    return "-" if v is None else f"{v:.1f} m"


def format_score(s: Score) -> str:
    """A short table a person can read."""
    lines = ["building  matched  IoU    vertex mean/max (m)  height true/found/error (m)"]
    for b in s.buildings:
        if b.extracted_id is None:
            lines.append(f"{b.truth_id:<9} -        0.000  -                    {b.height_truth_m:.1f} / - / -")
            continue
        lines.append(f"{b.truth_id:<9} {b.extracted_id:<8} {b.iou:.3f}  "
                     f"{b.vertex_mean_m:.2f} / {b.vertex_max_m:.2f}          "
                     f"{b.height_truth_m:.1f} / {b.height_extracted_m:.1f} / {b.height_error_m:+.2f}")
    if s.false_buildings:
        lines.append(f"false buildings: {', '.join(s.false_buildings)}")
    lines.append("phantom buildings (IoU < 0.3 with every true one): "
                 + (", ".join(f"{p['id']} ({p['area_m2']:.0f} m2, {p['height_m']:.1f} m)"
                              for p in s.phantom_buildings) or "none")
                 + "; missed buildings: " + (", ".join(s.missed_buildings) or "none"))
    err = "-" if s.ue_error_mean_m is None else f"{s.ue_error_mean_m:.2f} / {s.ue_error_max_m:.2f}"
    lines.append(f"UEs: {s.ue_matched} of {s.ue_truth} found, {s.ue_extracted} reported; "
                 f"precision {s.ue_precision:.2f}, recall {s.ue_recall:.2f}, "
                 f"error mean/max {err} m")
    for u in s.false_ues:
        where = "on a true roof" if u["on_true_roof"] else "on the ground"
        lines.append(f"  false {u['id']} at ({u['position'][0]:.1f}, {u['position'][1]:.1f}): "
                     f"{where}, {_m(u['nearest_true_wall_m'])} from the nearest true wall")
    for u in s.missed_ues:
        lines.append(f"  missed {u['id']} at ({u['position'][0]:.1f}, {u['position'][1]:.1f}): "
                     f"{_m(u['nearest_true_wall_m'])} from the nearest wall, the nearest "
                     f"reported UE {_m(u['nearest_reported_m'])} away")
    if s.end_to_end:
        lo = s.end_to_end["los"]
        lines.append(f"LoS agreement: {lo['agreement'] * 100:.2f} % of {lo['links']} UAV-UE links "
                     f"({lo['samples']} UAV positions; {lo['false_nlos']} blocked only by the "
                     f"extraction, {lo['false_los']} clear only in it)")
        for r in lo.get("by_building", [])[:3]:
            off = "-" if r["median_off_m"] is None else f"{r['median_off_m']:.2f} m"
            lines.append(f"  {r['links']} of them ({r['share'] * 100:.0f} %) at {r['truth_id']}: "
                         f"extraction short of it on {r['short']}, beyond it on {r['beyond']} "
                         f"(the other outline a median {off} off), its height on {r['height']}")
        r = s.end_to_end.get("regret")
        if r:
            lines.append(f"placement regret ({r['model']} model, {r['demand_mbps']:g} Mbit/s per "
                         f"UE, placed with {_margin_text(r)}): "
                         f"{r['ratio']:.3f} of the true optimum; served UEs "
                         f"{r['served_extracted']} vs {r['served_true']}")
    return "\n".join(lines)

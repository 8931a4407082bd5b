"""One placement problem: a scene, the UEs' demands, a link model; and its fitness.

:class:`Problem` does Algorithm 1's set-up once (SNR_req, spheres, P_a, the
valid positions) so that every method (PSO, exhaustive, centroid, ...) works
on the same candidates and scores them the same way:

* fitness R = sum_i min(T_i, C_i) over all UEs with a demand (Eq. 5-6), or,
  with the airtime model, the sum of the throughputs it predicts;
* objectives (:data:`OBJECTIVES`), each a lexicographic key, smaller is better,
  ending in (x, y, z) so that every method is deterministic:

  - ``paper`` (paper-notes' tie rule): max R (to ``R_TIE_MBPS``), then more LoS
    links (to all UEs with a demand), then the smaller mean distance to the
    UEs of P_a;
  - ``served-throughput``: the most UEs served (at least 10 % of the demand),
    then max R, then Jain's index of the demand-normalised throughputs, then
    the airtime headroom (1 - load);
  - ``proportional-fair``: max sum of log throughput over the UEs of P_a
    (-inf, the worst, when one of them gets nothing), then the most served,
    then max R.

  Two positions *tie* when the first two key columns are equal.

``los_margin_m`` (default 0, the paper): a link counts as LoS only when it is
LoS from the position and from the six points ``los_margin_m`` away along
the axes, so a search keeps off LoS knife edges.  For scenes whose geometry
is uncertain (extracted from images, a UAV's hover error): a position where
one metre decides LoS is a position the real scene may not grant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from scenes import Scene

from . import mcs
from .geometry import scene_triangles
from .grid import Grid, Snapper, make_grid, outside_buildings_mask
from .airtime import AirtimeModel
from .service import jain_index, served_mask
from .links import LinkModel, capacity_mbps, distances
from .los import line_of_sight
from .spheres import Intersection, grid_coverage_masks, intersections

#: R values closer than this (Mbit/s) are equal for the tie rule.
R_TIE_MBPS = 1e-6
#: Mean distances closer than this (m) are equal for the tie rule.
DIST_TIE_M = 1e-9
#: Positions evaluated per chunk in a full evaluation.
EVAL_CHUNK = 50_000
#: The objectives a search can maximise (see the module docstring).
OBJECTIVES = ("paper", "served-throughput", "proportional-fair")
#: Key columns that define a tie (the rest break it).
TIE_COLUMNS = 2


@dataclass
class Evaluation:
    """Links and fitness at m positions.

    points (m, 3); los, snr_db, capacity_mbps, rate_mbps, distance_m : (m, n);
    R (m,) Mbit/s; n_los (m,) int; mean_dist (m,) m; perfect (m,) bool: every
    UE of P_a gets its demand and every link is LoS, so neither R nor the LoS
    count can improve (the PSO's early-stop condition).  served (m, n): the UE
    gets at least 10 % of its demand; jain (m,): Jain's index of rate / demand;
    airtime: the airtime model's prediction (None for the other models).
    """

    points: np.ndarray
    los: np.ndarray
    distance_m: np.ndarray
    snr_db: np.ndarray
    capacity_mbps: np.ndarray
    rate_mbps: np.ndarray
    R: np.ndarray
    n_los: np.ndarray
    mean_dist: np.ndarray
    perfect: np.ndarray
    served: np.ndarray
    jain: np.ndarray
    pf: np.ndarray
    headroom: np.ndarray
    objective: str = "paper"
    airtime: Any = None

    @property
    def served_count(self) -> np.ndarray:
        return self.served.sum(axis=1)

    def keys(self) -> np.ndarray:
        """(m, K) float: sort keys of the objective, smaller is better (module docstring)."""
        r = -np.round(self.R / R_TIE_MBPS)
        served = -self.served_count.astype(float)
        if self.objective == "paper":
            cols = [r, -self.n_los.astype(float), np.round(self.mean_dist / DIST_TIE_M)]
        elif self.objective == "served-throughput":
            cols = [served, r, -np.round(self.jain / 1e-9), -np.round(self.headroom / 1e-9)]
        elif self.objective == "proportional-fair":
            cols = [np.where(np.isfinite(self.pf), -np.round(self.pf / 1e-9), np.inf),
                    served, r]
        else:
            raise ValueError(f"unknown objective {self.objective!r}; choose one of "
                             f"{', '.join(OBJECTIVES)}")
        return np.column_stack(cols + [self.points[:, 0], self.points[:, 1], self.points[:, 2]])


def order(keys: np.ndarray) -> np.ndarray:
    """Indices that sort rows of ``keys`` (m, 6), best first."""
    return np.lexsort(keys.T[::-1])


@dataclass
class Problem:
    """Algorithm 1's set-up for one scene, demand vector and link model."""

    scene: Scene
    model: LinkModel
    ue_ids: list[str]
    ue_pos: np.ndarray
    demands: np.ndarray
    mcs_idx: np.ndarray
    snr_req_db: np.ndarray
    triangles: np.ndarray
    grid: Grid
    masks: np.ndarray
    intersections: list[Intersection]
    pa: Intersection
    valid: np.ndarray
    valid_idx: np.ndarray
    objective: str = "paper"
    los_margin_m: float = 0.0
    _snapper: Snapper | None = field(default=None, repr=False)

    @classmethod
    def build(cls, scene: Scene, demands_mbps: dict[str, float], model: LinkModel,
              step: float = 1.0, margin: float = 2.0, z_max: float = 100.0,
              objective: str = "paper", los_margin_m: float = 0.0) -> "Problem":
        """Set up the problem; UEs absent from ``demands_mbps`` (or with 0) are ignored."""
        if objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {objective!r}; choose one of "
                             f"{', '.join(OBJECTIVES)}")
        if not 0.0 <= float(los_margin_m) < np.inf:
            raise ValueError(f"los_margin_m = {los_margin_m}: expected a distance >= 0 m")
        unknown = set(demands_mbps) - set(scene.ue_ids)
        if unknown:
            raise ValueError(f"demands name UEs not in scene {scene.name!r}: "
                             f"{', '.join(sorted(unknown))}")
        ues = [u for u in scene.ues if demands_mbps.get(u.id, 0) > 0]
        if not ues:
            raise ValueError("no UE has a positive demand")
        ue_pos = np.array([u.position for u in ues])
        demands = np.array([float(demands_mbps[u.id]) for u in ues])
        mcs_idx = np.array([mcs.mcs_for_demand(d) for d in demands])
        snr_req = np.array([mcs.SNR_REQ_DB[m] for m in mcs_idx])
        grid = make_grid(scene, ue_pos, step=step, margin=margin, z_max=z_max)
        if grid.size == 0:
            raise ValueError(f"the search space is empty: bounds {grid.bounds}")
        outside = outside_buildings_mask(grid, scene)
        masks = grid_coverage_masks(model, grid, ue_pos, snr_req)
        masks = np.where(outside, masks, -1)
        inter = intersections(masks[outside], demands)
        pa = inter[0]
        valid = outside & ((masks & pa.mask) == pa.mask)
        return cls(scene=scene, model=model, ue_ids=[u.id for u in ues], ue_pos=ue_pos,
                   demands=demands, mcs_idx=mcs_idx, snr_req_db=snr_req,
                   triangles=scene_triangles(scene), grid=grid, masks=masks,
                   intersections=inter, pa=pa, valid=valid, valid_idx=np.flatnonzero(valid),
                   objective=objective, los_margin_m=float(los_margin_m))

    @property
    def in_pa(self) -> np.ndarray:
        """(n,) bool: UE j belongs to P_a."""
        return np.array([(self.pa.mask >> j) & 1 == 1 for j in range(len(self.ue_ids))])

    @property
    def snapper(self) -> Snapper:
        if self._snapper is None:
            self._snapper = Snapper(self.grid, self.valid)
        return self._snapper

    def line_of_sight(self, pts: np.ndarray) -> np.ndarray:
        """(m, n) LoS; with a margin, LoS only if it holds from every point at the margin."""
        los = line_of_sight(pts, self.ue_pos, self.triangles)
        if self.los_margin_m > 0:
            for d in np.vstack([np.eye(3), -np.eye(3)]) * self.los_margin_m:
                los &= line_of_sight(pts + d, self.ue_pos, self.triangles)
        return los

    def evaluate(self, points: np.ndarray) -> Evaluation:
        """Links and fitness at positions (m, 3) (Algorithm 1, lines 21-33)."""
        pts = np.asarray(points, float).reshape(-1, 3)
        los = self.line_of_sight(pts)
        dist = distances(pts, self.ue_pos)
        snr = self.model.snr_db(pts, self.ue_pos, los)
        air = None
        if isinstance(self.model, AirtimeModel):
            air = self.model.predict(snr, self.demands)
            cap = np.where(air.served, self.model.mac.rates_mbps()[np.maximum(air.link_mcs, 0)],
                           0.0)
            rate = air.throughput_mbps
            headroom = 1.0 - air.load
        else:
            cap = capacity_mbps(snr, self.model.radio.bandwidth_hz)
            rate = np.minimum(self.demands[None, :], cap)
            headroom = np.zeros(len(pts))
        pa = self.in_pa
        near = pa if pa.any() else np.ones_like(pa)
        share = rate / self.demands[None, :]
        with np.errstate(divide="ignore"):
            pf = np.log(rate[:, near]).sum(axis=1)
        return Evaluation(
            points=pts, los=los, distance_m=dist, snr_db=snr, capacity_mbps=cap,
            rate_mbps=rate, R=rate.sum(axis=1), n_los=los.sum(axis=1),
            mean_dist=dist[:, near].mean(axis=1),
            perfect=(np.all(rate[:, pa] >= self.demands[None, pa] - R_TIE_MBPS, axis=1)
                     & los.all(axis=1)),
            served=served_mask(rate, self.demands[None, :]), jain=jain_index(share, axis=1),
            pf=np.where(np.isfinite(pf), pf, -np.inf), headroom=headroom,
            objective=self.objective, airtime=air)

    def evaluate_indices(self, idx: np.ndarray) -> Evaluation:
        return self.evaluate(self.grid.points(idx))

    def evaluate_all(self) -> tuple[np.ndarray, np.ndarray]:
        """Keys (V, K) and perfect flags (V,) of every valid position, chunked."""
        keys, perf = [], []
        for s in range(0, len(self.valid_idx), EVAL_CHUNK):
            ev = self.evaluate_indices(self.valid_idx[s:s + EVAL_CHUNK])
            keys.append(ev.keys())
            perf.append(ev.perfect)
        return np.concatenate(keys), np.concatenate(perf)

"""Several UAVs: assign the UEs to K UAVs and place each one (``place_many``).

One UAV cannot always serve every UE (porto case C: no position of P_a sees
UE4, 3 m behind B2's east wall).  K UAVs, each an access point on its own
channel (:mod:`optimizer.channels`), are placed by alternating two steps:

1. **Groups** to start from: Algorithm 1's intersections (P_a first, then the
   intersection with the most UEs not yet in a group, a greedy set cover).
   When they give fewer than K groups, the UEs the UAVs so far leave
   unsatisfied form the next group; when every UE is satisfied, the largest
   group is split in two (2-means on the ground plane).
2. **Per-UAV placement**: the existing single-UAV search (``method``, PSO by
   default) on the UAV's own UEs (their spheres, P_a and Table 1's search
   space), with the positions closer than ``min_separation_m`` to the other
   UAVs removed from its candidates.  Its key puts the UEs it satisfies first,
   then the objective's key.
3. **Assignment**: each UE to the UAV that serves it best, then steepest
   descent on the joint key (move one UE to another UAV while that improves it).
   With the airtime model each UAV is its own channel, so a UE shares only its
   UAV's airtime with that UAV's other UEs.

Steps 2 and 3 repeat until the assignment is stable; the best configuration
seen is kept.  The whole alternation runs twice, from the intersection groups
and from k-means groups of the UEs' ground positions, and the better is kept
(:func:`best_search`): one start alone can end in a local optimum.
``polished=True`` (``--polish``) then tries single-UE moves with the two UAVs
concerned placed again (:func:`polish`).  With K UAVs asked for, every UAV
keeps at least one UE.  A UE is **satisfied** (the service rule that ``--uavs auto``
asks of every UE) when its link is LoS and meets its demand (paper and itu
models), or when the airtime model serves it (at least 10 % of its demand).
The joint key, smaller first: satisfied UEs, then the objective's columns
summed over the UAVs (paper: R, LoS links, mean distance of each UE to its UAV).

``uavs="auto"`` tries K = 1, 2, ... up to ``max_uavs`` (and the channel count)
and returns the first K that satisfies every UE, or raises
:class:`MultiUavError` saying why not.  K = 1 is exactly :func:`optimizer.place`.
:func:`exhaustive_assignments` is the reference: every partition of the UEs
into at most K groups, each placed by the exhaustive method.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from scenes import Scene

from . import channels as chplan
from . import mcs
from .airtime import AirtimeModel, hidden_ue_pairs
from .service import SERVED_SHARE, jain_index, served_in_cells, served_mask
from .api import _scene, build_problem, place
from .links import LinkModel, Radio, capacity_mbps, distances
from .los import line_of_sight
from .methods import METHODS
from .placement import Placement
from .problem import DIST_TIE_M, R_TIE_MBPS, Evaluation, Problem

#: Default minimum distance between two UAVs (m).
MIN_SEPARATION_M = 5.0
#: Default largest K that ``uavs="auto"`` tries.
MAX_UAVS = 4
#: Alternations of placement and assignment at most.
MAX_ROUNDS = 8
#: SNR given to a UE on a UAV it is not assigned to (no frame gets through).
_OFF_SNR_DB = -1000.0


class MultiUavError(ValueError):
    """The multi-UAV search cannot do what was asked (and says why, and the fix)."""


def service_rule(model: LinkModel) -> str:
    """The rule that decides whether a UE is satisfied, in words."""
    if isinstance(model, AirtimeModel):
        return (f"served by the airtime model (at least {SERVED_SHARE:.0%} of its demand, "
                "or of its fair share of its UAV's channel when that is smaller)")
    return "LoS link to its UAV and the demand met (rate >= demand)"


def _satisfied(model: LinkModel, los: np.ndarray, rate: np.ndarray, served: np.ndarray,
               demands: np.ndarray) -> np.ndarray:
    if isinstance(model, AirtimeModel):
        return served
    return los & (rate >= demands - R_TIE_MBPS)


# --- the per-UAV search: the single-UAV problem with a satisfied-first key -----------

@dataclass
class _RuleEvaluation(Evaluation):
    satisfied: np.ndarray = field(default=None)  # type: ignore[assignment]

    def keys(self) -> np.ndarray:
        return np.column_stack([-self.satisfied.sum(axis=1).astype(float), super().keys()])


class _SubProblem(Problem):
    """One UAV's problem; its key counts the UEs it satisfies first."""

    def evaluate(self, points: np.ndarray) -> Evaluation:
        ev = super().evaluate(points)
        sat = _satisfied(self.model, ev.los, ev.rate_mbps, ev.served, self.demands[None, :])
        return _RuleEvaluation(**{f.name: getattr(ev, f.name) for f in fields(Evaluation)},
                               satisfied=sat)


def _excluding(base: Problem, others: np.ndarray, min_sep: float) -> _SubProblem:
    """``base`` as a :class:`_SubProblem` without the positions closer than min_sep to
    ``others`` (k, 3); falls back to the whole search space (outside buildings) when
    P_a has no position left."""
    kw = {f.name: getattr(base, f.name) for f in fields(Problem)}
    kw["_snapper"] = None
    valid = base.valid
    if len(others) and min_sep > 0:
        def far(mask: np.ndarray) -> np.ndarray:
            idx = np.flatnonzero(mask)
            pts = base.grid.points(idx)
            d = distances(pts, np.asarray(others, float))
            ok = np.zeros_like(mask)
            ok[idx[np.all(d >= min_sep - 1e-9, axis=1)]] = True
            return ok
        valid = far(base.valid)
        if not valid.any():
            valid = far(base.masks >= 0)
        if not valid.any():
            raise MultiUavError(f"no position of the search space of UEs "
                                f"{', '.join(base.ue_ids)} keeps {min_sep:g} m from the other "
                                "UAVs; lower --min-separation or use fewer UAVs")
    kw["valid"], kw["valid_idx"] = valid, np.flatnonzero(valid)
    return _SubProblem(**kw)


# --- joint evaluation of (positions, assignment) ------------------------------------

@dataclass
class Links:
    """Every UE's link to every UAV: los, snr_db, distance_m (K, n); covered (K, n)."""

    positions: np.ndarray
    los: np.ndarray
    snr_db: np.ndarray
    distance_m: np.ndarray
    covered: np.ndarray


@dataclass
class Joint:
    """m assignments (m, n) of the UEs to K fixed UAVs, scored."""

    assign: np.ndarray
    los: np.ndarray
    snr_db: np.ndarray
    distance_m: np.ndarray
    capacity_mbps: np.ndarray
    rate_mbps: np.ndarray
    served: np.ndarray
    satisfied: np.ndarray
    keys: np.ndarray
    airtime: list[Any] | None = None     # per UAV: AirtimePrediction (m rows)

    @property
    def R(self) -> np.ndarray:
        return self.rate_mbps.sum(axis=1)


class Context:
    """The whole problem (all UEs) and the caches of one multi-UAV search."""

    def __init__(self, scene: Scene, demands_mbps: Mapping[str, float], model: str | LinkModel,
                 radio: Radio | None, nlos_loss_db: float, objective: str, calibration: object,
                 method: str, seed: int, min_separation_m: float,
                 options: Mapping[str, object]) -> None:
        self.full = build_problem(scene, demands_mbps, model, radio, nlos_loss_db, objective,
                                  calibration)
        self.scene, self.model, self.objective = self.full.scene, self.full.model, objective
        self.demands_in = dict(demands_mbps)
        self.method, self.seed, self.options = method, seed, dict(options)
        self.min_sep = float(min_separation_m)
        self.n = len(self.full.ue_ids)
        self._bases: dict[tuple[int, ...], Problem] = {}
        self._placed: dict[tuple, tuple[np.ndarray, int]] = {}
        self.position_evaluations = 0
        self.assignment_evaluations = 0
        self.searches = 0
        self.polished = False

    # per-UAV ------------------------------------------------------------------
    def base(self, group: tuple[int, ...]) -> Problem:
        if group not in self._bases:
            f = self.full
            dem = {f.ue_ids[j]: float(f.demands[j]) for j in group}
            self._bases[group] = Problem.build(f.scene, dem, f.model, objective=self.objective)
        return self._bases[group]

    def place_one(self, group: tuple[int, ...], others: np.ndarray,
                  method: str | None = None) -> np.ndarray:
        """Best position for one UAV serving ``group`` (UE indices), away from ``others``."""
        method = method or self.method
        others = np.asarray(others, float).reshape(-1, 3)
        key = (group, method, tuple(map(tuple, np.round(others, 6))))
        if key not in self._placed:
            sub = _excluding(self.base(group), others, self.min_sep)
            opts = self.options if method == self.method else {}
            res = METHODS[method](sub, seed=self.seed, **opts)
            self._placed[key] = (sub.grid.points(np.array([res.best]))[0], res.evaluations)
            self.position_evaluations += res.evaluations
            self.searches += 1
        return self._placed[key][0].copy()

    # joint ----------------------------------------------------------------------
    def links(self, positions: np.ndarray) -> Links:
        f = self.full
        p = np.asarray(positions, float).reshape(-1, 3)
        los = line_of_sight(p, f.ue_pos, f.triangles)
        return Links(positions=p, los=los, snr_db=f.model.snr_db(p, f.ue_pos, los),
                     distance_m=distances(p, f.ue_pos),
                     covered=f.model.covered(p, f.ue_pos, f.snr_req_db))

    def joint(self, lk: Links, assign: np.ndarray) -> Joint:
        """Score assignments (m, n) of the UEs to the UAVs of ``lk`` (vectorised over m)."""
        f = self.full
        a = np.atleast_2d(np.asarray(assign, np.int64))
        m, n = a.shape
        cols = np.arange(n)[None, :]
        los, snr, dist = lk.los[a, cols], lk.snr_db[a, cols], lk.distance_m[a, cols]
        d = f.demands
        air = None
        if isinstance(f.model, AirtimeModel):
            air, rate = [], np.zeros((m, n))
            cap = np.zeros((m, n))
            rates = f.model.mac.rates_mbps()
            for k in range(len(lk.positions)):
                mine = a == k
                pred = f.model.predict(np.where(mine, lk.snr_db[k][None, :], _OFF_SNR_DB), d)
                air.append(pred)
                rate = np.where(mine, pred.throughput_mbps, rate)
                cap = np.where(mine & pred.served, rates[np.maximum(pred.link_mcs, 0)], cap)
        else:
            cap = capacity_mbps(snr, f.model.radio.bandwidth_hz)
            rate = np.minimum(d[None, :], cap)
        share = rate / d[None, :]
        served = served_in_cells(rate, d[None, :], a)
        sat = _satisfied(f.model, los, rate, served, d[None, :])
        self.assignment_evaluations += m
        return Joint(assign=a, los=los, snr_db=snr, distance_m=dist, capacity_mbps=cap,
                     rate_mbps=rate, served=served, satisfied=sat,
                     keys=self._keys(a, los, dist, rate, served, sat, share, air), airtime=air)

    def _keys(self, a, los, dist, rate, served, sat, share, air) -> np.ndarray:
        r = -np.round(rate.sum(axis=1) / R_TIE_MBPS)
        n_served = -served.sum(axis=1).astype(float)
        cols = [-sat.sum(axis=1).astype(float)]
        if self.objective == "paper":
            cols += [r, -los.sum(axis=1).astype(float),
                     np.round(dist.mean(axis=1) / DIST_TIE_M)]
        elif self.objective == "served-throughput":
            head = (np.min(np.stack([1.0 - p.load for p in air]), axis=0) if air
                    else np.zeros(len(a)))
            cols += [n_served, r, -np.round(jain_index(share, axis=1) / 1e-9),
                     -np.round(head / 1e-9)]
        else:  # proportional-fair
            with np.errstate(divide="ignore"):
                pf = np.log(rate).sum(axis=1)
            cols += [np.where(np.isfinite(pf), -np.round(pf / 1e-9), np.inf), n_served, r]
        return np.column_stack(cols)

    def best_assignment(self, lk: Links, start: np.ndarray | None) -> Joint:
        """Each UE to the UAV that serves it best alone, then one-UE moves while the
        joint key improves (steepest descent; deterministic)."""
        k_uavs, n = lk.los.shape
        # alone: satisfied, then LoS, then SNR (the UAV that serves this UE best)
        ok = self.alone(lk)
        alone = np.lexsort((-np.arange(k_uavs)[:, None] * np.ones((1, n)), lk.snr_db,
                            lk.los, ok), axis=0)[-1]
        cand = [c for c in [alone] + ([np.asarray(start, np.int64)] if start is not None else [])
                if _every_uav_used(c[None, :], k_uavs)[0]]
        if not cand:
            raise MultiUavError(f"{k_uavs} UAVs: no assignment gives every UAV a UE")
        ev = self.joint(lk, np.array(cand))
        cur = np.asarray(cand[_argbest(ev.keys)]).copy()
        cur_key = tuple(self.joint(lk, cur).keys[0])
        for _ in range(n * k_uavs * 4):
            moves = [(j, k) for j in range(n) for k in range(k_uavs) if k != cur[j]]
            if not moves:
                break
            rows = np.repeat(cur[None, :], len(moves), axis=0)
            for i, (j, k) in enumerate(moves):
                rows[i, j] = k
            rows = rows[_every_uav_used(rows, k_uavs)]     # a UAV keeps at least one UE
            if not len(rows):
                break
            mv = self.joint(lk, rows)
            b = _argbest(mv.keys)
            if tuple(mv.keys[b]) < cur_key:
                cur, cur_key = rows[b].copy(), tuple(mv.keys[b])
            else:
                break
        return self.joint(lk, cur)

    def alone(self, lk: Links) -> np.ndarray:
        """(K, n) bool: UAV k would satisfy UE j if j were its only UE."""
        f = self.full
        if not isinstance(f.model, AirtimeModel):
            cap = capacity_mbps(lk.snr_db, f.model.radio.bandwidth_hz)
            return lk.los & (cap >= f.demands[None, :] - R_TIE_MBPS)
        out = np.zeros(lk.los.shape, bool)
        for k in range(len(lk.positions)):
            snr = np.full((self.n, self.n), _OFF_SNR_DB)
            np.fill_diagonal(snr, lk.snr_db[k])
            thr = np.diag(f.model.predict(snr, f.demands).throughput_mbps)
            out[k] = served_mask(thr[:, None], f.demands[:, None])[:, 0]  # each UE alone
        return out


def _every_uav_used(rows: np.ndarray, k: int) -> np.ndarray:
    """(m,) bool: assignment row gives each of the k UAVs at least one UE."""
    return np.all(np.stack([(rows == q).any(axis=1) for q in range(k)]), axis=0)


def _argbest(keys: np.ndarray) -> int:
    return int(np.lexsort(keys.T[::-1])[0])


# --- groups ---------------------------------------------------------------------------

def intersection_groups(ctx: Context, k: int) -> list[tuple[int, ...]]:
    """Up to k groups from Algorithm 1's intersections: P_a, then greedily the one with
    the most UEs not yet in a group; UEs in no chosen intersection join the group whose
    centroid is nearest (ground plane)."""
    left = set(range(ctx.n))
    groups: list[list[int]] = []
    for _ in range(k):
        best = max(ctx.full.intersections, key=lambda i: len(left & set(i.ues)), default=None)
        if best is None or not left & set(best.ues):
            break
        groups.append(sorted(left & set(best.ues)))
        left -= set(best.ues)
    if not groups:
        groups = [sorted(left)]
        left = set()
    xy = ctx.full.ue_pos[:, :2]
    for j in sorted(left):
        c = [np.linalg.norm(xy[g].mean(axis=0) - xy[j]) for g in groups]
        groups[int(np.argmin(c))].append(j)
    return [tuple(sorted(g)) for g in groups]


def split_two(xy: np.ndarray, group: tuple[int, ...]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """2-means of a group on the ground plane, seeded by its two farthest UEs."""
    g = np.array(group)
    p = xy[g]
    d = np.linalg.norm(p[:, None] - p[None, :], axis=2)
    i, j = np.unravel_index(int(np.argmax(d)), d.shape)
    c = np.stack([p[i], p[j]])
    lab = np.zeros(len(g), int)
    for _ in range(20):
        lab = np.argmin(np.linalg.norm(p[:, None] - c[None], axis=2), axis=1)
        if lab.min() == lab.max():
            lab[int(np.argmax(np.linalg.norm(p - c[0], axis=1)))] = 1
        new = np.stack([p[lab == q].mean(axis=0) for q in (0, 1)])
        if np.allclose(new, c):
            break
        c = new
    return tuple(sorted(g[lab == 0].tolist())), tuple(sorted(g[lab == 1].tolist()))


def kmeans_groups(ctx: Context, k: int) -> list[tuple[int, ...]]:
    """k groups by k-means on the ground plane (farthest-point seeds, deterministic): a
    second start that does not depend on the spheres, for when the intersections' greedy
    groups lead the alternation to a local optimum."""
    xy = ctx.full.ue_pos[:, :2]
    seeds = [int(np.argmax(np.linalg.norm(xy - xy.mean(axis=0), axis=1)))]
    while len(seeds) < min(k, ctx.n):
        d = np.min(np.linalg.norm(xy[:, None] - xy[seeds][None], axis=2), axis=1)
        seeds.append(int(np.argmax(d)))
    c = xy[seeds].copy()
    lab = np.zeros(ctx.n, int)
    for _ in range(50):
        lab = np.argmin(np.linalg.norm(xy[:, None] - c[None], axis=2), axis=1)
        for q in range(len(c)):            # an empty cluster takes the farthest UE
            if not (lab == q).any():
                far = np.linalg.norm(xy - c[lab], axis=1)
                lab[int(np.argmax(far))] = q
        new = np.stack([xy[lab == q].mean(axis=0) for q in range(len(c))])
        if np.allclose(new, c):
            break
        c = new
    return [tuple(np.flatnonzero(lab == q).tolist()) for q in range(len(c))]


def polish(ctx: Context, cfg: Config, max_moves: int = 50) -> Config:
    """Single-UE moves with the two UAVs concerned placed again (cached per group): the
    best improving move while one improves.  Reaches assignments that moves at fixed
    positions cannot, at two single-UAV searches per new move."""
    k = len(cfg.positions)
    best = cfg
    for _ in range(max_moves):
        a0 = best.assign
        cands = []
        for j in range(ctx.n):
            for q in range(k):
                if q == a0[j] or (a0 == a0[j]).sum() == 1:
                    continue                  # a UAV keeps at least one UE
                a = a0.copy()
                a[j] = q
                groups = _groups_of(a, k)
                pos = best.positions.copy()
                for r in (int(a0[j]), q):
                    others = np.delete(pos, r, axis=0)
                    pos[r] = ctx.place_one(groups[r], others)
                if min_pairwise(pos) is not None and min_pairwise(pos) < ctx.min_sep - 1e-9:
                    continue
                ev = ctx.joint(ctx.links(pos), a)
                cands.append(Config(positions=pos, joint=ev))
        better = [c for c in cands if c.key < best.key]
        if not better:
            break
        nxt = min(better, key=lambda c: c.key)
        nxt.rounds, nxt.stable, nxt.history = best.rounds, best.stable, best.history
        nxt.history = best.history + [{"polish": True,
                                       "satisfied": int(nxt.joint.satisfied[0].sum()),
                                       "aggregate_mbps": round(float(nxt.joint.R[0]), 6),
                                       "los": int(nxt.joint.los[0].sum())}]
        best = nxt
    return best


def best_search(ctx: Context, k: int, start: list[tuple[int, ...]] | None = None,
                polished: bool = False) -> Config:
    """:func:`search` from the intersection groups (or ``start``) and from k-means groups;
    the better result (the two starts are listed in its ``starts``)."""
    runs = [("intersections" if start is None else "previous K", search(ctx, k, start))]
    km = kmeans_groups(ctx, k)
    runs.append(("k-means", search(ctx, k, km)))
    if polished:
        runs = [(n, polish(ctx, c)) for n, c in runs]
    name, best = min(runs, key=lambda r: r[1].key)
    best.starts = [{"start": n, "satisfied": int(c.joint.satisfied[0].sum()),
                    "aggregate_mbps": round(float(c.joint.R[0]), 6), "chosen": n == name}
                   for n, c in runs]
    return best


def _groups_of(assign: np.ndarray, k: int) -> list[tuple[int, ...]]:
    return [tuple(np.flatnonzero(assign == q).tolist()) for q in range(k)]


def _place_groups(ctx: Context, groups: list[tuple[int, ...]],
                  prev: list[np.ndarray | None] | None = None,
                  method: str | None = None) -> np.ndarray:
    """Place each group's UAV in order, each away from the others placed (or, for the
    later ones, where they were in the previous round)."""
    pos: list[np.ndarray | None] = list(prev) if prev is not None else [None] * len(groups)
    pos += [None] * (len(groups) - len(pos))
    for q, g in enumerate(groups):
        others = np.array([p for i, p in enumerate(pos) if i != q and p is not None]
                          ).reshape(-1, 3)
        if not g:      # an idle UAV (fixed K): its UEs moved away; keep it where it was
            if pos[q] is None:
                raise MultiUavError("a UAV has no UE to serve; ask for fewer UAVs")
            continue
        pos[q] = ctx.place_one(g, others, method)
    return np.array(pos, float)


def grow_groups(ctx: Context, groups: list[tuple[int, ...]], k: int
                ) -> list[tuple[int, ...]]:
    """Add groups until there are k: the UEs left unsatisfied, else split the largest."""
    groups = [g for g in groups if g]
    xy = ctx.full.ue_pos[:, :2]
    while len(groups) < k:
        pos = _place_groups(ctx, groups)
        assign = np.zeros(ctx.n, np.int64)
        for q, g in enumerate(groups):
            assign[list(g)] = q
        ev = ctx.joint(ctx.links(pos), assign)
        lost = tuple(np.flatnonzero(~ev.satisfied[0]).tolist())
        if lost:
            groups = [tuple(j for j in g if j not in lost) for g in groups]
            groups = [g for g in groups if g] + [lost]
        else:
            big = max(range(len(groups)), key=lambda q: (len(groups[q]), -q))
            if len(groups[big]) < 2:
                raise MultiUavError(f"{k} UAVs for {ctx.n} UEs: every UAV needs a UE; ask "
                                    f"for at most {ctx.n} UAVs")
            a, b = split_two(xy, groups[big])
            groups = groups[:big] + [a, b] + groups[big + 1:]
    return groups


@dataclass
class Config:
    """A K-UAV configuration found by the search, with its score."""

    positions: np.ndarray
    joint: Joint
    rounds: int = 0
    stable: bool = False
    history: list[dict] = field(default_factory=list)
    starts: list[dict] = field(default_factory=list)

    @property
    def key(self) -> tuple:
        return tuple(self.joint.keys[0])

    @property
    def assign(self) -> np.ndarray:
        return self.joint.assign[0]


def search(ctx: Context, k: int, start: list[tuple[int, ...]] | None = None,
           max_rounds: int = MAX_ROUNDS) -> Config:
    """K UAVs by alternating per-UAV placement and assignment (module docstring)."""
    groups = grow_groups(ctx, start if start else intersection_groups(ctx, k), k)
    groups = groups[:k]
    best: Config | None = None
    pos_prev: list[np.ndarray | None] | None = None
    assign_prev = None
    history = []
    seen = set()
    for rnd in range(1, max_rounds + 1):
        pos = _place_groups(ctx, groups, pos_prev)
        lk = ctx.links(pos)
        of_groups = np.zeros(ctx.n, np.int64)
        for q, g in enumerate(groups):
            of_groups[list(g)] = q
        ev = ctx.best_assignment(lk, of_groups)
        cfg = Config(positions=pos, joint=ev, rounds=rnd)
        history.append({"round": rnd, "satisfied": int(ev.satisfied[0].sum()),
                        "aggregate_mbps": round(float(ev.R[0]), 6),
                        "los": int(ev.los[0].sum())})
        if best is None or cfg.key < best.key:
            best = cfg
        a = ev.assign[0]
        state = (tuple(a.tolist()), tuple(map(tuple, np.round(pos, 6))))
        if (assign_prev is not None and np.array_equal(a, assign_prev)) or state in seen:
            best.stable = True
            break
        seen.add(state)
        assign_prev = a.copy()
        groups, pos_prev = _groups_of(a, k), list(pos)
    assert best is not None
    best.history = history
    best.rounds = len(history)
    return best


def min_pairwise(positions: np.ndarray) -> float | None:
    p = np.asarray(positions, float)
    if len(p) < 2:
        return None
    d = distances(p, p)
    return float(d[np.triu_indices(len(p), 1)].min())


# --- the reference: every assignment -------------------------------------------------

def partitions(n: int, k: int):
    """Set partitions of range(n) into at most k blocks (restricted growth strings)."""
    a = [0] * n

    def rec(i: int, used: int):
        if i == n:
            yield a.copy()
            return
        for b in range(min(used + 1, k)):
            a[i] = b
            yield from rec(i + 1, max(used, b + 1))
    if n:
        yield from rec(1, 1)


def exhaustive_assignments(ctx: Context, k: int) -> tuple[Config, int]:
    """The best configuration over every partition of the UEs into at most k groups,
    each group's UAV placed by the exhaustive method (separation by excluding the
    earlier UAVs), and the number of partitions scored."""
    best, count = None, 0
    for a in partitions(ctx.n, k):
        arr = np.array(a, np.int64)
        groups = _groups_of(arr, int(arr.max()) + 1)
        pos = _place_groups(ctx, groups, method="exhaustive")
        ev = ctx.joint(ctx.links(pos), arr)
        cfg = Config(positions=pos, joint=ev)
        count += 1
        if best is None or cfg.key < best.key:
            best = cfg
    assert best is not None
    return best, count


# --- the placement --------------------------------------------------------------------

def _uav_entries(ctx: Context, cfg: Config, chans: list[int]) -> list[dict[str, Any]]:
    f, ev = ctx.full, cfg.joint
    out = []
    for q, p in enumerate(cfg.positions):
        mine = np.flatnonzero(cfg.assign == q)
        e = {"position": [float(v) for v in p], "channel": int(chans[q]),
             "frequency_mhz": chplan.frequency_mhz(chans[q]),
             "ues": [f.ue_ids[j] for j in mine],
             "aggregate_mbps": round(float(ev.rate_mbps[0, mine].sum()), 6),
             "demand_mbps": float(f.demands[mine].sum()),
             "los_count": int(ev.los[0, mine].sum()),
             "satisfied_count": int(ev.satisfied[0, mine].sum())}
        if ev.airtime is not None:
            a = ev.airtime[q]
            rate = float(a.access_rate_hz[0])
            e["airtime"] = {"load": round(float(a.load[0]), 6),
                            "headroom": round(float(1.0 - a.load[0]), 6),
                            "saturated_ues": [f.ue_ids[j] for j in mine if a.saturated[0, j]],
                            "contenders": int(a.contenders[0]),
                            "access_rate_hz": round(rate, 3) if np.isfinite(rate) else None,
                            "hidden_pairs": [[f.ue_ids[i], f.ue_ids[j]] for i, j in
                                             hidden_ue_pairs(f.model, f.ue_pos, f.triangles,
                                                             (cfg.assign == q) & a.served[0])]}
        out.append(e)
    return out


def _ue_entries(ctx: Context, cfg: Config, lk: Links) -> list[dict[str, Any]]:
    f, ev = ctx.full, cfg.joint
    in_pa = f.in_pa
    out = []
    for j, uid in enumerate(f.ue_ids):
        q = int(cfg.assign[j])
        z = float(cfg.positions[q, 2])
        dmax = float(f.model.dmax_m(f.snr_req_db[j:j + 1], f.ue_pos[j:j + 1], z)[0])
        u = {"id": uid, "demand_mbps": float(f.demands[j]), "mcs": int(f.mcs_idx[j]),
             "snr_req_db": round(float(f.snr_req_db[j]), 4), "d_max_m": round(dmax, 4),
             "in_pa": bool(in_pa[j]), "covered": bool(lk.covered[q, j]),
             "los": bool(ev.los[0, j]), "distance_m": round(float(ev.distance_m[0, j]), 4),
             "snr_db": round(float(ev.snr_db[0, j]), 4),
             "capacity_mbps": round(float(ev.capacity_mbps[0, j]), 4),
             "rate_mbps": round(float(ev.rate_mbps[0, j]), 6),
             "served": bool(ev.served[0, j])}
        if ev.airtime is not None:
            a = ev.airtime[q]
            dl = float(a.delay_ms[0, j])
            u.update({"link_mcs": int(a.link_mcs[0, j]) if a.link_mcs[0, j] >= 0 else None,
                      "saturated": bool(a.saturated[0, j]),
                      "predicted_delay_ms": round(dl, 4) if np.isfinite(dl) else None})
        u["uav"] = q
        u["satisfied"] = bool(ev.satisfied[0, j])
        out.append(u)
    return out


def _multi_info(ctx: Context, cfg: Config, requested: int | str, width: int, co: bool,
                seconds: float, tried: list[dict] | None, max_uavs: int) -> dict[str, Any]:
    polished = ctx.polished
    info = {"uavs_requested": requested, "uavs": int(len(cfg.positions)),
            "service_rule": service_rule(ctx.model),
            "satisfied_count": int(cfg.joint.satisfied[0].sum()),
            "all_satisfied": bool(cfg.joint.satisfied[0].all()),
            "min_separation_m": ctx.min_sep, "separation_m": min_pairwise(cfg.positions),
            "association": "optimiser",
            "per_uav_method": ctx.method, "polished": bool(polished), "rounds": cfg.rounds, "stable": cfg.stable,
            "history": cfg.history, "starts": cfg.starts,
            "cost": {"position_evaluations": ctx.position_evaluations,
                     "assignment_evaluations": ctx.assignment_evaluations,
                     "single_uav_searches": ctx.searches, "seconds": round(seconds, 4)}}
    if requested == "auto":
        info["max_uavs"] = max_uavs
        info["tried"] = tried or []
    return info


def _from_single(p: Placement, ctx: Context, chans: list[int], width: int, co: bool,
                 requested: int | str, seconds: float, tried, max_uavs: int) -> Placement:
    """The K = 1 placement of :func:`place`, with the multi-UAV fields added."""
    lk = ctx.links(np.array([p.position]))
    ev = ctx.joint(lk, np.zeros((1, ctx.n), np.int64))
    cfg = Config(positions=np.array([p.position], float), joint=ev, rounds=1, stable=True)
    for j, u in enumerate(p.ues):
        u["uav"] = 0
        u["satisfied"] = bool(ev.satisfied[0, j])
    p.extra["uavs"] = _uav_entries(ctx, cfg, chans)
    p.extra["channel_plan"] = chplan.describe(chans, width, co)
    p.extra["multi_uav"] = _multi_info(ctx, cfg, requested, width, co, seconds, tried, max_uavs)
    p.extra["multi_uav"]["cost"]["position_evaluations"] = p.evaluations
    return p


def _placement(ctx: Context, cfg: Config, chans: list[int], width: int, co: bool,
               requested: int | str, seconds: float, tried, max_uavs: int) -> Placement:
    f = ctx.full
    lk = ctx.links(cfg.positions)
    ev = cfg.joint
    ues = _ue_entries(ctx, cfg, lk)
    g = f.grid
    extra: dict[str, Any] = {
        "mcs_table": mcs.SOURCE, "demand_total_mbps": float(f.demands.sum()),
        "objective": f.objective, "served_count": int(ev.served[0].sum()),
        "jain_index": round(float(jain_index(ev.rate_mbps[0] / f.demands)), 6)}
    if ev.airtime is not None:
        loads = [float(a.load[0]) for a in ev.airtime]
        extra["airtime"] = {
            "load": round(max(loads), 6), "headroom": round(1.0 - max(loads), 6),
            "saturated_ues": [u["id"] for u in ues if u.get("saturated")],
            "contenders": int(sum(int(a.contenders[0]) for a in ev.airtime)),
            "access_rate_hz": None, "calibration": f.model.calibration.describe(),
            "per_uav": "load and headroom of the busiest UAV; each UAV's in uavs[].airtime"}
    extra["uavs"] = _uav_entries(ctx, cfg, chans)
    if "airtime" in extra:    # only UEs of one UAV share a channel and can collide
        extra["airtime"]["hidden_pairs"] = sum((u["airtime"]["hidden_pairs"]
                                                for u in extra["uavs"]), [])
    extra["channel_plan"] = chplan.describe(chans, width, co)
    extra["multi_uav"] = _multi_info(ctx, cfg, requested, width, co, seconds, tried, max_uavs)
    names = f.ue_ids
    return Placement(
        method=ctx.method, position=cfg.positions[0], aggregate_mbps=float(ev.R[0]),
        optimal_positions=cfg.positions[:1], pa_ues=[names[j] for j in f.pa.ues],
        candidates=int(len(f.valid_idx)), evaluations=ctx.position_evaluations,
        seconds=seconds, model=f.model.describe(), ues=ues, scene=f.scene.name,
        seed=ctx.seed, intersections=[{"ues": [names[j] for j in i.ues], "points": i.points}
                                      for i in f.intersections],
        search_space={"bounds": {k: [round(float(x), 6) for x in v] for k, v in g.bounds.items()},
                      "step_m": g.step, "grid_points": g.size, "shape": list(g.shape)},
        extra=extra)


def channel_width_mhz(model: LinkModel) -> int:
    """The width every UAV's channel has: the model's radio bandwidth."""
    return int(round(model.radio.bandwidth_hz / 1e6))


def _why_not(ctx: Context, cfg: Config, limit: int, width: int, co: bool) -> str:
    """The auto search failed at ``limit`` UAVs: name the UEs and whether any position
    of the search space serves each alone."""
    f = ctx.full
    lost = np.flatnonzero(~cfg.joint.satisfied[0])
    outside = np.flatnonzero(f.masks >= 0)
    parts, servable = [], 0
    for j in lost:
        ok_any = False
        for s in range(0, len(outside), 50_000):
            pts = f.grid.points(outside[s:s + 50_000])
            los = line_of_sight(pts, f.ue_pos[j:j + 1], f.triangles)
            lk = Links(pts, los, f.model.snr_db(pts, f.ue_pos[j:j + 1], los),
                       distances(pts, f.ue_pos[j:j + 1]), los)
            if isinstance(f.model, AirtimeModel):
                thr = f.model.predict(lk.snr_db, f.demands[j:j + 1]).throughput_mbps[:, 0]
                ok = served_mask(thr[:, None], f.demands[j:j + 1])[:, 0]
            else:
                cap = capacity_mbps(lk.snr_db, f.model.radio.bandwidth_hz)[:, 0]
                ok = los[:, 0] & (cap >= f.demands[j] - R_TIE_MBPS)
            if ok.any():
                ok_any = True
                break
        servable += ok_any
        parts.append(f"{f.ue_ids[j]} (" + ("servable alone, not with the others"
                                             if ok_any else "no position of the search space "
                                             "serves it, even alone") + ")")
    chans = chplan.channel_count(width)
    hint = (f"raise --max-uavs (at most {chans} at {width} MHz"
            + ("" if co else "; more with a narrower --channel-width or --co-channel") + "); "
            if servable else "")
    return (f"--uavs auto: {limit} UAV{'s' if limit > 1 else ''} satisfy "
            f"{int(cfg.joint.satisfied[0].sum())} of {ctx.n} UEs (rule: "
            f"{service_rule(ctx.model)}); not satisfied: {', '.join(parts)}. {hint}"
            f"--uavs {limit} gives the best placement with {limit} UAV{'s' if limit > 1 else ''}")


def place_many(scene: Scene | str | Mapping, demands_mbps: Mapping[str, float],
               uavs: int | str = "auto", method: str = "pso", model: str | LinkModel = "paper",
               seed: int = 0, radio: Radio | None = None, nlos_loss_db: float = 20.0,
               objective: str = "paper", calibration: object = None,
               min_separation_m: float = MIN_SEPARATION_M, max_uavs: int = MAX_UAVS,
               co_channel: bool = False, count_ties: bool = False, polished: bool = False,
               **options: object) -> Placement:
    """K UAVs for ``demands_mbps``: ``uavs`` an int K >= 1 or ``"auto"`` (the fewest up to
    ``max_uavs`` that satisfy every UE).  Each UAV gets its own channel of the model's
    width (:mod:`optimizer.channels`).  The result is ``vtopa-placement/1`` with
    ``uavs``, ``channel_plan``, ``multi_uav`` and per UE ``uav``; for K = 1 it is
    :func:`optimizer.place`'s result with those fields added.  ``polished`` adds
    :func:`polish` (moves with re-placement: slower, closer to the optimum).  Other
    arguments as :func:`optimizer.place`; options go to the per-UAV method."""
    t0 = time.perf_counter()
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if not (isinstance(min_separation_m, (int, float)) and np.isfinite(min_separation_m)
            and min_separation_m >= 0):
        raise ValueError(f"min_separation_m {min_separation_m!r}: expected a distance >= 0 m "
                         "(--min-separation)")
    auto = uavs == "auto"
    if not auto and (isinstance(uavs, bool) or not isinstance(uavs, (int, np.integer))
                     or uavs < 1):
        raise ValueError(f"uavs {uavs!r}: expected a number of UAVs >= 1 or 'auto' (--uavs)")
    if isinstance(max_uavs, bool) or not isinstance(max_uavs, (int, np.integer)) or max_uavs < 1:
        raise ValueError(f"max_uavs {max_uavs!r}: expected an integer >= 1 (--max-uavs)")
    sc = _scene(scene)
    ctx = Context(sc, demands_mbps, model, radio, nlos_loss_db, objective, calibration,
                  method, seed, min_separation_m, options)
    ctx.polished = bool(polished)
    width = channel_width_mhz(ctx.model)
    if auto:
        limit = int(max_uavs) if co_channel else min(int(max_uavs), chplan.channel_count(width))
        limit = min(limit, ctx.n)
    else:
        limit = int(uavs)
        chplan.assign_channels(limit, width, co_channel)       # refuse before searching
        if limit > ctx.n:
            raise MultiUavError(f"--uavs {limit}: only {ctx.n} UEs have a demand; every UAV "
                                f"needs a UE, so ask for at most {ctx.n}")
    requested: int | str = "auto" if auto else int(uavs)

    def single() -> Placement:
        return place(sc, demands_mbps, method=method, model=ctx.model, seed=seed,
                     count_ties=count_ties, objective=objective, **options)

    tried: list[dict] = []
    if auto:
        p1 = single()
        lk = ctx.links(np.array([p1.position]))
        ev = ctx.joint(lk, np.zeros((1, ctx.n), np.int64))
        tried.append({"uavs": 1, "satisfied": int(ev.satisfied[0].sum())})
        if ev.satisfied[0].all() or limit == 1:
            if not ev.satisfied[0].all():
                cfg1 = Config(positions=np.array([p1.position]), joint=ev)
                raise MultiUavError(_why_not(ctx, cfg1, 1, width, co_channel))
            chans = chplan.assign_channels(1, width, co_channel)
            return _from_single(p1, ctx, chans, width, co_channel, requested,
                                time.perf_counter() - t0, tried, int(max_uavs))
        start = [tuple(range(ctx.n))]
        cfg = None
        for k in range(2, limit + 1):
            cfg = best_search(ctx, k, start, polished)
            tried.append({"uavs": k, "satisfied": int(cfg.joint.satisfied[0].sum())})
            if cfg.joint.satisfied[0].all():
                break
            start = _groups_of(cfg.assign, k)
        assert cfg is not None
        if not cfg.joint.satisfied[0].all():
            raise MultiUavError(_why_not(ctx, cfg, limit, width, co_channel))
    elif limit == 1:
        chans = chplan.assign_channels(1, width, co_channel)
        return _from_single(single(), ctx, chans, width, co_channel, requested,
                            time.perf_counter() - t0, None, int(max_uavs))
    else:
        cfg = best_search(ctx, limit, polished=polished)
    k = len(cfg.positions)
    chans = chplan.assign_channels(k, width, co_channel)
    return _placement(ctx, cfg, chans, width, co_channel, requested,
                      time.perf_counter() - t0, tried, int(max_uavs))

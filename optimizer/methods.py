"""Placement methods behind one interface: ``METHODS[name](problem, seed, **options)``.

Each takes a :class:`~optimizer.problem.Problem` and returns a
:class:`MethodResult` naming grid positions; scoring, ties and output are
shared, so a new method is one function added to :data:`METHODS`.

* ``pso``: the paper's PSO (Table 1) over the valid positions of P_a.
* ``exhaustive``: every valid position; the true optimum over the grid.
* ``centroid``: the UEs' centroid at the lowest valid height (a baseline).
* ``rltopa``: the paper's RL baseline, Q-learning on RLTOPA's MDP
  (:mod:`optimizer.rltopa`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import pso as pso_mod
from . import rltopa as rltopa_mod
from .problem import EVAL_CHUNK, TIE_COLUMNS, Problem, order


@dataclass
class MethodResult:
    """What a method found.

    best : flat grid index of the chosen position; ties : (k,) int grid indices the
    method scored that tie with best on the first two key columns (paper: R and LoS
    count), best first; evaluations :
    distinct positions scored; all_keys : (V, K) keys of every valid position when
    the method scored them all (lets the caller count the whole tied set).
    """

    best: int
    ties: np.ndarray
    evaluations: int
    info: dict = field(default_factory=dict)
    all_keys: np.ndarray | None = None


def _tied(keys: np.ndarray, idx: np.ndarray, best_key: np.ndarray) -> np.ndarray:
    same = np.all(keys[:, :TIE_COLUMNS] == best_key[None, :TIE_COLUMNS], axis=1)
    k, ix = keys[same], idx[same]
    return ix[order(k)]


def exhaustive(problem: Problem, seed: int = 0, **_: object) -> MethodResult:
    """Score every valid position (vectorised, chunked)."""
    keys, _perf = problem.evaluate_all()
    o = order(keys)
    best = int(problem.valid_idx[o[0]])
    ties = _tied(keys, problem.valid_idx, keys[o[0]])
    return MethodResult(best=best, ties=ties, evaluations=len(keys), all_keys=keys)


#: PSO's start rule per link model: "random" (Table 1: stratified random valid positions)
#: or "coarse" (the best of a scan of every COARSE_STRIDE-th valid position per axis).
PSO_INIT = {"paper": "random", "itu": "random", "airtime": "coarse"}
#: Stop after this many iterations without a better global best, even when the best
#: is not perfect (Table 1 stops early only on a perfect one), per link model.  The
#: airtime fitness is a step function whose plateaus the coarse start already finds:
#: on porto A-C and 12 random scene-loads the longest run of iterations without an
#: improvement that was followed by one was 22 (``info["improved_at"]`` lists them).
PSO_STALL = {"airtime": 30}
COARSE_STRIDE = 4


def coarse_starts(problem: Problem, n: int, stride: int = COARSE_STRIDE
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The n best valid positions of a scan of every ``stride``-th grid point along each
    axis, and every position scanned: a start for searches on plateau-shaped fitness
    (the airtime model's is a step function of the MCS vector)."""
    nx, ny, nz = problem.grid.shape
    ix, iy, iz = np.unravel_index(problem.valid_idx, (nx, ny, nz))
    cand = problem.valid_idx[(ix % stride == 0) & (iy % stride == 0) & (iz % stride == 0)]
    if cand.size == 0:
        return cand, cand
    keys = np.concatenate([problem.evaluate_indices(cand[s:s + EVAL_CHUNK]).keys()
                           for s in range(0, len(cand), EVAL_CHUNK)])
    return cand[order(keys)[:n]], cand


def pso(problem: Problem, seed: int = 0, **options: object) -> MethodResult:
    """Table 1's PSO; ``options`` override :data:`optimizer.pso.TABLE1`, and ``init``
    ("random" or "coarse", default by link model: :data:`PSO_INIT`) picks the starts."""
    opts = dict(pso_mod.TABLE1)
    opts.update({k: v for k, v in options.items() if k in opts})
    init = str(options.get("init") or PSO_INIT.get(problem.model.name, "random"))
    if init not in ("random", "coarse"):
        raise ValueError(f"pso: init {init!r}: choose random or coarse")
    rng = np.random.default_rng(seed)

    def score(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ev = problem.evaluate_indices(idx)
        return ev.keys(), ev.perfect

    starts, scanned = (coarse_starts(problem, int(opts["particles"])) if init == "coarse"
                       else (None, np.zeros(0, np.int64)))
    stall = options.get("stall", PSO_STALL.get(problem.model.name))
    res = pso_mod.optimise(problem.valid_idx, problem.grid.points, score,
                           problem.snapper.snap, rng, starts=starts,
                           stall=int(stall) if stall else None, **opts)
    vidx = np.array(sorted(res.visited), dtype=np.int64)
    vkeys = np.array([res.visited[i] for i in vidx.tolist()])
    ties = _tied(vkeys, vidx, res.best_key)
    return MethodResult(best=res.best_idx, ties=ties,
                        evaluations=len(set(res.visited) | set(scanned.tolist())),
                        info={"iterations": res.iterations, "stopped_early": res.stopped_early,
                              "init": init, "stall": stall, "improved_at": res.improved_at,
                              "options": opts})


def centroid(problem: Problem, seed: int = 0, **_: object) -> MethodResult:
    """The UEs' centroid (x, y) at the lowest valid height; the closest valid position if
    that column holds none.  Looks at that one column only (no array over all positions)."""
    c = problem.ue_pos[:, :2].mean(axis=0)
    g = problem.grid
    target = np.array([[c[0], c[1], g.axes[2][0]]])
    idx, inside = g.nearest_index(target)
    best = -1
    if inside[0]:
        nz = g.shape[2]
        base = int(idx[0]) - int(idx[0]) % nz          # the column's z = axes[2][0]
        col = np.flatnonzero(problem.valid[base:base + nz])
        if col.size:
            best = base + int(col[0])
    if best < 0:
        best = int(problem.snapper.snap(target)[0])
    return MethodResult(best=best, ties=np.array([best]), evaluations=1)


def rltopa(problem: Problem, seed: int = 0, **options: object) -> MethodResult:
    """RLTOPA's agent; ``options`` override :data:`optimizer.rltopa.DEFAULTS`.

    ``evaluations`` counts the distinct positions whose reward the agent used.
    """
    res = rltopa_mod.train(problem, np.random.default_rng(seed), **options)
    pts = problem.grid.points
    info = {
        "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in res.options.items()},
        "start": [float(v) for v in pts(np.array([res.start_idx]))[0]],
        "final_reward": round(res.final_reward, 6),
        "best_seen": [float(v) for v in pts(np.array([res.best_seen_idx]))[0]],
        "best_seen_reward": round(res.best_seen_reward, 6),
        "steps_total": res.steps_total, "states_visited": res.states_visited,
        "positions_scored": res.scored, "converged_episode": res.converged_episode,
        "curve": res.curve.to_dict(),
    }
    return MethodResult(best=res.final_idx, ties=np.array([res.final_idx]),
                        evaluations=res.queried, info=info)


METHODS: dict[str, Callable[..., MethodResult]] = {
    "pso": pso,
    "exhaustive": exhaustive,
    "centroid": centroid,
    "rltopa": rltopa,
}
#: The options each method takes, with their defaults (none for exhaustive and centroid).
METHOD_OPTIONS: dict[str, dict[str, object]] = {
    "pso": {**pso_mod.TABLE1, "init": None},
    "exhaustive": {},
    "centroid": {},
    "rltopa": rltopa_mod.DEFAULTS,
}

"""Particle swarm optimisation on a discrete set of valid positions (Table 1).

A global-best PSO in the style of PySwarms: the options (w, c1, c2), the
swarm size, the iteration budget and the random generator are explicit
arguments, the swarm state is a plain data object, and the problem is two
callables, so the same loop serves any fitness:

* ``score(idx) -> keys`` gives each position's sort key (m, K), smaller is
  better (lexicographic), and whether it is a "perfect" solution;
* ``snap(targets) -> idx`` maps continuous targets (m, 3) to the closest
  valid position (the paper's "select closest position in ValidPositions").

Early stop (Table 1, "after 10 iterations if perfect solution"; reading of
paper-notes): once the global best is perfect, stop when it has not changed
for ``patience`` iterations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

#: Table 1 of the paper.
TABLE1 = {"particles": 30, "iterations": 100, "w": 0.7, "c1": 1.5, "c2": 1.5, "patience": 10}


@dataclass
class Swarm:
    """State of the swarm: positions (p, 3), grid indices (p,), velocities (p, 3), bests."""

    idx: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    pbest_idx: np.ndarray
    pbest_pos: np.ndarray
    pbest_key: np.ndarray
    gbest_idx: int = -1
    gbest_key: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gbest_perfect: bool = False


@dataclass
class PsoResult:
    """Best grid index, every position scored (grid index -> key), iterations run."""

    best_idx: int
    best_key: np.ndarray
    visited: dict[int, np.ndarray]
    perfect: dict[int, bool]
    iterations: int
    stopped_early: bool
    improved_at: list[int] = field(default_factory=list)


def _lex_less(a: np.ndarray, b: np.ndarray) -> bool:
    for x, y in zip(a, b):
        if x != y:
            return bool(x < y)
    return False


def _rows_less(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    diff = a != b
    first = np.argmax(diff, axis=1)
    r = np.arange(len(a))
    return diff.any(axis=1) & (a[r, first] < b[r, first])


def bounds_of(valid_idx: np.ndarray, points_of: Callable[[np.ndarray], np.ndarray],
              chunk: int = 200_000) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo (3,), hi (3,)) of the valid positions."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for s in range(0, len(valid_idx), chunk):
        pts = points_of(valid_idx[s:s + chunk])
        lo = np.minimum(lo, pts.min(axis=0))
        hi = np.maximum(hi, pts.max(axis=0))
    return lo, hi


def optimise(valid_idx: np.ndarray, points_of: Callable[[np.ndarray], np.ndarray],
             score: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
             snap: Callable[[np.ndarray], np.ndarray], rng: np.random.Generator,
             particles: int = 30, iterations: int = 100, w: float = 0.7, c1: float = 1.5,
             c2: float = 1.5, patience: int = 10, starts: np.ndarray | None = None,
             stall: int | None = None) -> PsoResult:
    """Run the PSO of Algorithm 1 (lines 10-37) over the valid grid indices ``valid_idx``.

    points_of(idx) -> (m, 3) positions.  Particles start on distinct valid
    positions drawn by ``rng`` (or on ``starts``, distinct valid indices); initial velocities follow SPSO 2011: a
    random point of the valid set's bounding box minus the start, so the
    first moves explore the whole space.  Positions are scored once:
    ``visited`` caches every key.
    """
    n_p = min(particles, len(valid_idx))
    if starts is not None and len(starts):
        # given starts (e.g. the best of a coarse scan): the swarm begins there
        idx = np.asarray(starts, np.int64)[:n_p]
        n_p = len(idx)
    else:
        # One start in each of n_p equal strata of the valid positions (x-major
        # order), so the swarm begins spread over the whole search space.
        edges = np.linspace(0, len(valid_idx), n_p + 1).astype(np.int64)
        start = rng.integers(edges[:-1], np.maximum(edges[1:], edges[:-1] + 1))
        idx = valid_idx[start]
    pos = points_of(idx)
    lo, hi = bounds_of(valid_idx, points_of)
    vel = rng.uniform(lo, hi, size=(n_p, 3)) - pos
    visited: dict[int, np.ndarray] = {}
    perfect: dict[int, bool] = {}

    def keys_of(ix: np.ndarray) -> np.ndarray:
        new = np.array(sorted({int(i) for i in ix if int(i) not in visited}), dtype=np.int64)
        if new.size:
            k, perf = score(new)
            for i, kk, pp in zip(new.tolist(), k, perf):
                visited[i] = kk
                perfect[i] = bool(pp)
        return np.array([visited[int(i)] for i in ix])

    keys = keys_of(idx)
    sw = Swarm(idx=idx, pos=pos, vel=vel, pbest_idx=idx.copy(), pbest_pos=pos.copy(),
               pbest_key=keys.copy())
    g = min(range(n_p), key=lambda i: tuple(keys[i]))
    sw.gbest_idx, sw.gbest_key = int(idx[g]), keys[g].copy()
    sw.gbest_perfect = perfect[sw.gbest_idx]
    unchanged = 0
    it = 1
    stopped = False
    improved: list[int] = []
    while it < iterations:
        if (sw.gbest_perfect and unchanged >= patience) or (stall and unchanged >= stall):
            stopped = True
            break
        gpos = points_of(np.array([sw.gbest_idx]))[0]
        r1 = rng.random((n_p, 3))
        r2 = rng.random((n_p, 3))
        sw.vel = w * sw.vel + c1 * r1 * (sw.pbest_pos - sw.pos) + c2 * r2 * (gpos - sw.pos)
        sw.idx = snap(sw.pos + sw.vel)
        sw.pos = points_of(sw.idx)
        keys = keys_of(sw.idx)
        imp = _rows_less(keys, sw.pbest_key)
        sw.pbest_idx[imp] = sw.idx[imp]
        sw.pbest_pos[imp] = sw.pos[imp]
        sw.pbest_key[imp] = keys[imp]
        g = min(range(n_p), key=lambda i: tuple(sw.pbest_key[i]))
        if _lex_less(sw.pbest_key[g], sw.gbest_key):
            sw.gbest_idx, sw.gbest_key = int(sw.pbest_idx[g]), sw.pbest_key[g].copy()
            sw.gbest_perfect = perfect[sw.gbest_idx]
            unchanged = 0
            improved.append(it)
        else:
            unchanged += 1
        it += 1
    return PsoResult(best_idx=sw.gbest_idx, best_key=sw.gbest_key, visited=visited,
                     perfect=perfect, iterations=it, stopped_early=stopped,
                     improved_at=improved)

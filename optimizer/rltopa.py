"""RLTOPA, the paper's baseline: a Q-learning UAV that walks the 1 m grid.

The MDP is the one of the authors' public RLTOPA code (paper-notes):

* state: the UAV position (x, y, z), the number of LoS UEs and the
  throughput / total demand;
* 7 actions: one 1 m step along -x, +x, -y, +y, -z, +z, or stay;
* a move that leaves the intersection of the UE spheres (the valid positions
  of P_a, outside buildings) is rejected: the UAV stays where it is;
* reward 0.8 * nLoS / N + 0.2 * throughput / total demand, from the same link
  model and LoS test as VTOPA's PSO (:meth:`optimizer.problem.Problem.evaluate`).

The learner is tabular Q-learning, not the original DQN.  The last two state
components are deterministic functions of the position on a finite grid, so
a table indexed by grid position represents Q exactly: there is no
approximation error to tune away, no deep-learning dependency, and the same
seed gives bit-identical results.  The table holds only visited states.

Every episode starts at the same position (default: the centroid method's
answer) and runs ``steps`` moves with epsilon-greedy exploration (epsilon
falls linearly from ``epsilon_start`` to ``epsilon_end`` over the first
``explore_fraction`` of the episodes).  The answer is where the greedy policy
leads from the start: it stops when it chooses to stay or is rejected, and on
a cycle takes the cycle's best state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .problem import Problem

#: The 7 actions as grid steps, in the original's order; "stay" last.
ACTIONS: tuple[tuple[int, int, int], ...] = (
    (-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1), (0, 0, 0))
ACTION_NAMES = ("-x", "+x", "-y", "+y", "-z", "+z", "stay")
STAY = 6

#: Defaults of the learner (all are options of ``--method rltopa``).
DEFAULTS: dict[str, object] = {
    "episodes": 400,          # training episodes
    "steps": 120,             # moves per episode
    "learning_rate": 0.5,     # Q-learning step size alpha (the environment is deterministic)
    "gamma": 0.95,            # discount
    "epsilon_start": 1.0,     # exploration at the first episode
    "epsilon_end": 0.05,      # ... and from explore_fraction of the episodes on
    "explore_fraction": 0.8,
    "q_init": 0.0,            # initial Q values (1 / (1 - gamma) is optimistic)
    "planning_sweeps": 20,    # Dyna-Q replays of all transitions seen, after each episode
    "w_los": 0.8,             # reward weights (the original's 0.8 and 0.2)
    "w_throughput": 0.2,
    "eval_every": 10,         # episodes between greedy evaluations in the curve
    "start": None,            # [x, y, z]; None: the centroid method's position
}

#: Rewards are computed in blocks of BLOCK^3 grid points, one vectorised call each.
BLOCK = 4


class StartError(ValueError):
    """The start position is not one the UAV may occupy (names the reason and the fix)."""


@dataclass
class Curve:
    """The training curve: per episode, and greedy evaluations every ``eval_every``."""

    episode_mean_reward: list[float] = field(default_factory=list)
    episode_last_reward: list[float] = field(default_factory=list)
    epsilon: list[float] = field(default_factory=list)
    greedy_episode: list[int] = field(default_factory=list)
    greedy_reward: list[float] = field(default_factory=list)

    def to_dict(self, nd: int = 5) -> dict[str, list]:
        r = lambda xs: [round(float(x), nd) for x in xs]  # noqa: E731
        return {"episode_mean_reward": r(self.episode_mean_reward),
                "episode_last_reward": r(self.episode_last_reward),
                "epsilon": r(self.epsilon), "greedy_episode": list(self.greedy_episode),
                "greedy_reward": r(self.greedy_reward)}


@dataclass
class RltopaResult:
    """Final grid index, its reward, the curve, what the agent cost, the options used."""

    final_idx: int
    final_reward: float
    start_idx: int
    curve: Curve
    queried: int           # distinct positions whose reward the agent used
    scored: int            # positions scored (including the rest of each block)
    steps_total: int
    states_visited: int
    best_seen_idx: int
    best_seen_reward: float
    converged_episode: int | None
    options: dict[str, object] = field(default_factory=dict)


class GridWorld:
    """The environment: valid grid positions, 1 m moves, rewards scored in blocks."""

    def __init__(self, problem: Problem, w_los: float, w_throughput: float) -> None:
        self.problem = problem
        self.shape = problem.grid.shape
        self.valid = problem.valid
        self.w_los = float(w_los)
        self.w_thr = float(w_throughput)
        self.n = len(problem.ue_ids)
        self.total_demand = float(problem.demands.sum())
        self._reward: dict[int, float] = {}
        self._queried: set[int] = set()
        self._blocks: set[tuple[int, int, int]] = set()

    def ijk(self, s: int) -> tuple[int, int, int]:
        _, ny, nz = self.shape
        ix, rem = divmod(s, ny * nz)
        iy, iz = divmod(rem, nz)
        return ix, iy, iz

    def move(self, s: int, a: int) -> int:
        """Next state; the same state when the move leaves the grid or the valid set."""
        if a == STAY:
            return s
        nx, ny, nz = self.shape
        ix, iy, iz = self.ijk(s)
        dx, dy, dz = ACTIONS[a]
        jx, jy, jz = ix + dx, iy + dy, iz + dz
        if not (0 <= jx < nx and 0 <= jy < ny and 0 <= jz < nz):
            return s
        t = (jx * ny + jy) * nz + jz
        return t if self.valid[t] else s

    def reward(self, s: int) -> float:
        self._queried.add(s)
        r = self._reward.get(s)
        if r is None:
            self._score_block(s)
            r = self._reward[s]
        return r

    def _score_block(self, s: int) -> None:
        nx, ny, nz = self.shape
        b = tuple(c // BLOCK for c in self.ijk(s))
        self._blocks.add(b)
        rng = [np.arange(c * BLOCK, min((c + 1) * BLOCK, n)) for c, n in zip(b, (nx, ny, nz))]
        IX, IY, IZ = np.meshgrid(*rng, indexing="ij")
        idx = ((IX * ny + IY) * nz + IZ).ravel()
        idx = idx[self.valid[idx]]
        ev = self.problem.evaluate_indices(idx)
        r = (self.w_los * ev.n_los / self.n + self.w_thr * ev.R / self.total_demand)
        self._reward.update(zip(idx.tolist(), r.tolist()))

    @property
    def queried(self) -> int:
        return len(self._queried)

    @property
    def scored(self) -> int:
        return len(self._reward)


def start_index(problem: Problem, start: Sequence[float] | None) -> int:
    """Grid index of the start; a clear :class:`StartError` when the UAV may not be there."""
    if start is None:
        from .methods import centroid
        return centroid(problem).best
    p = np.asarray(start, float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise StartError(f"rltopa start: expected [x, y, z], got {list(start)!r}")
    g = problem.grid
    idx, inside = g.nearest_index(p[None, :])
    where = f"({p[0]:g}, {p[1]:g}, {p[2]:g})"
    if not inside[0]:
        b = {k: [round(float(x), 3) for x in v] for k, v in g.bounds.items()}
        raise StartError(f"rltopa start {where} lies outside the search space {b}; choose a "
                         "start inside it (or leave start unset for the UEs' centroid)")
    i = int(idx[0])
    mask = int(problem.masks[i])
    pa = [problem.ue_ids[j] for j in problem.pa.ues]
    if mask < 0:
        raise StartError(f"rltopa start {where} is on or inside a building; move it into the "
                         "open air above the roofs")
    if mask == 0:
        raise StartError(f"rltopa start {where} lies outside every UE's sphere of maximum "
                         f"distance, so no UE can reach the UAV there; RLTOPA moves only inside "
                         f"the intersection of the spheres of {', '.join(pa)} (P_a); choose a "
                         "start inside it, or leave start unset for the UEs' centroid")
    if not problem.valid[i]:
        cover = [problem.ue_ids[j] for j in range(len(problem.ue_ids)) if (mask >> j) & 1]
        raise StartError(f"rltopa start {where} is inside the spheres of {', '.join(cover)} "
                         f"only, not inside the intersection P_a of {', '.join(pa)}; choose a "
                         "start inside P_a, or leave start unset for the UEs' centroid")
    return i


class QTable:
    """Q values of the visited states (rows grow on demand) and the transitions seen."""

    def __init__(self, n_actions: int, q_init: float) -> None:
        self.q0 = q_init
        self.ids: dict[int, int] = {}
        self.states: list[int] = []
        self.Q = np.full((n_actions, 1024), q_init)  # (action, state): fast max over actions
        self._seen: set[tuple[int, int]] = set()
        self.S: list[int] = []
        self.A: list[int] = []
        self.T: list[int] = []
        self.R: list[float] = []

    def row(self, s: int) -> int:
        o = self.ids.get(s)
        if o is None:
            o = self.ids[s] = len(self.states)
            self.states.append(s)
            if o >= self.Q.shape[1]:
                self.Q = np.hstack([self.Q, np.full_like(self.Q, self.q0)])
        return o

    def record(self, o: int, a: int, ot: int, r: float) -> None:
        if (o, a) not in self._seen:
            self._seen.add((o, a))
            self.S.append(o)
            self.A.append(a)
            self.T.append(ot)
            self.R.append(r)

    def plan(self, sweeps: int, gamma: float) -> None:
        """Dyna-Q planning: ``sweeps`` rounds of value iteration over every transition seen.

        The environment is deterministic, so a seen transition is exact and
        each round sets Q(s, a) = r + gamma * max Q(s', .) for all of them at once.
        """
        if not sweeps or not self.S:
            return
        S, A, T = np.array(self.S), np.array(self.A), np.array(self.T)
        R = np.array(self.R)
        Q = self.Q[:, :len(self.states)]
        for _ in range(sweeps):
            Q[A, S] = R + gamma * Q.max(axis=0)[T]

    def greedy(self, s: int) -> int | None:
        """Greedy action at grid index s (ties: stay, then the action order); None if unvisited."""
        o = self.ids.get(s)
        if o is None:
            return None
        q = self.Q[:, o]
        m = q.max()
        return STAY if q[STAY] == m else int(np.argmax(q))


def greedy_path(env: GridWorld, table: QTable, s0: int,
                limit: int) -> tuple[int, float, list[int]]:
    """Follow the greedy policy from s0 until it stays, is rejected or cycles; the end state."""
    path, seen = [s0], {s0: 0}
    s = s0
    for _ in range(limit):
        a = table.greedy(s)
        if a is None:
            break
        t = env.move(s, a)
        if t == s:
            break
        if t in seen:       # a cycle: take its best state
            cyc = path[seen[t]:]
            best = max(cyc, key=lambda x: (env.reward(x), -x))
            return best, env.reward(best), path
        seen[t] = len(path)
        path.append(t)
        s = t
    return s, env.reward(s), path


def train(problem: Problem, rng: np.random.Generator, **options: object) -> RltopaResult:
    """Train the agent on ``problem`` and return where its greedy policy leads."""
    opts = dict(DEFAULTS)
    unknown = set(options) - set(opts)
    if unknown:
        raise ValueError(f"unknown rltopa option(s) {', '.join(sorted(unknown))}; "
                         f"known: {', '.join(DEFAULTS)}")
    opts.update(options)
    episodes, steps = int(opts["episodes"]), int(opts["steps"])
    lr, gamma = float(opts["learning_rate"]), float(opts["gamma"])
    e0, e1 = float(opts["epsilon_start"]), float(opts["epsilon_end"])
    frac, q0 = float(opts["explore_fraction"]), float(opts["q_init"])
    sweeps = int(opts["planning_sweeps"])
    every = max(1, int(opts["eval_every"]))
    for name, ok in (("episodes", episodes >= 1), ("steps", steps >= 1),
                     ("learning_rate", 0 < lr <= 1), ("gamma", 0 <= gamma < 1),
                     ("epsilon_start", 0 <= e0 <= 1), ("epsilon_end", 0 <= e1 <= 1),
                     ("explore_fraction", 0 < frac <= 1), ("planning_sweeps", sweeps >= 0)):
        if not ok:
            raise ValueError(f"rltopa option {name} = {opts[name]!r} is out of range "
                             "(episodes, steps >= 1; 0 < learning_rate <= 1; 0 <= gamma < 1; "
                             "epsilons in [0, 1]; 0 < explore_fraction <= 1; "
                             "planning_sweeps >= 0)")
    env = GridWorld(problem, float(opts["w_los"]), float(opts["w_throughput"]))
    s0 = start_index(problem, opts["start"])  # type: ignore[arg-type]
    table = QTable(len(ACTIONS), q0)
    curve = Curve()
    decay_eps = max(1, int(round(frac * episodes)))
    best_s, best_r = s0, env.reward(s0)
    converged = None
    for ep in range(episodes):
        eps = e0 + (e1 - e0) * min(1.0, ep / max(1, decay_eps - 1))
        explore = (rng.random(steps) < eps).tolist()
        rand_a = rng.integers(0, len(ACTIONS), steps).tolist()
        ties = rng.random(steps).tolist()
        s, total, r = s0, 0.0, 0.0
        o = table.row(s)
        for k in range(steps):
            if explore[k]:
                a = rand_a[k]
            else:
                q = table.Q[:, o]
                tied = np.flatnonzero(q == q.max())
                a = int(tied[int(ties[k] * len(tied))])
            t = env.move(s, a)
            r = env.reward(t)
            ot = table.row(t)
            Q = table.Q
            Q[a, o] += lr * (r + gamma * Q[:, ot].max() - Q[a, o])
            table.record(o, a, ot, r)
            total += r
            if r > best_r or (r == best_r and t < best_s):
                best_s, best_r = t, r
            s, o = t, ot
        table.plan(sweeps, gamma)
        curve.episode_mean_reward.append(total / steps)
        curve.episode_last_reward.append(r)
        curve.epsilon.append(eps)
        if (ep + 1) % every == 0 or ep == episodes - 1:
            _, gr, _ = greedy_path(env, table, s0, limit=4 * steps)
            curve.greedy_episode.append(ep + 1)
            curve.greedy_reward.append(gr)
    final, final_r, _ = greedy_path(env, table, s0, limit=4 * steps)
    # Converged: the first greedy evaluation from which on all stay within 1 % of the end.
    for e, v in zip(reversed(curve.greedy_episode), reversed(curve.greedy_reward)):
        if abs(v - final_r) > 0.01 * max(abs(final_r), 1e-12):
            break
        converged = e
    return RltopaResult(final_idx=final, final_reward=final_r, start_idx=s0, curve=curve,
                        queried=env.queried, scored=env.scored, steps_total=episodes * steps,
                        states_visited=len(table.states), best_seen_idx=best_s,
                        best_seen_reward=best_r, converged_episode=converged, options=opts)

"""Who decides where the UAV flies: the controller interface and the built-in policies.

A controller is any class with two methods (docs/cosim.md):

* ``reset(context)`` once, before the first slot, with a :class:`CosimContext`
  (the scene, the slot length, the UAV's start and maximum speed, the
  optimiser settings; ``context.hindsight`` gives the UE positions and demands
  at any time, for an oracle only);
* ``decide(observation)`` at the start of every slot, with an
  :class:`Observation` (the slot, the UAV's and the UEs' positions, the
  demands, and what was measured in the previous slot): it returns the target
  position (x, y, z) or None to keep flying to the previous target.

The UAV then flies towards the target at its maximum speed (harness/cosim/
flight.py) while the slot is simulated.  ``static`` plans once at t = 0,
``replan`` runs the optimiser every slot, ``oracle-static`` picks the best fixed
position over the whole run with hindsight, ``python`` loads the spec's
``controller.class`` (e.g. an online RL agent).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np

from optimizer.airtime import AirtimeModel
from optimizer.service import served_mask
from optimizer.geometry import scene_triangles
from optimizer.grid import make_grid, outside_buildings_mask
from optimizer.links import LinkModel, capacity_mbps, make_model
from optimizer.los import line_of_sight
from scenes import UE, Scene

from .errors import CosimError


@dataclass(frozen=True)
class Measurement:
    """What the network did in one slot, per UE with a demand at some time (n,)."""

    throughput_mbps: np.ndarray
    served: np.ndarray
    los: np.ndarray
    snr_db: np.ndarray
    delay_ms: np.ndarray          #: NaN for a UE that received nothing
    mcs: np.ndarray               #: -1 for none


@dataclass(frozen=True)
class Observation:
    """The state a controller sees at the start of slot ``slot`` (time ``t``)."""

    slot: int
    t: float
    ue_ids: list[str]
    uav_position: np.ndarray      #: (3,)
    ue_positions: np.ndarray      #: (n, 3), the UEs of ue_ids
    demands_mbps: np.ndarray      #: (n,) in force during this slot
    last: Measurement | None      #: the previous slot's measurement (None in slot 0)


@dataclass(frozen=True)
class CosimContext:
    """What a controller may know before the run starts."""

    scene: Scene
    ue_ids: list[str]
    slot_s: float
    n_slots: int
    uav_start: np.ndarray
    uav_max_speed_mps: float
    optimizer: Mapping[str, Any]
    options: Mapping[str, Any]
    #: hindsight(t) -> (ue_positions (n, 3), demands (n,)) at any time: for oracles only
    hindsight: Callable[[float], tuple[np.ndarray, np.ndarray]]
    #: how long after a slot's start its decision takes effect (s; the spec's controller_delay_s)
    controller_delay_s: float = 0.0


class Controller(Protocol):
    """The interface of a controller (see the module docstring)."""

    def reset(self, context: CosimContext) -> None: ...

    def decide(self, observation: Observation) -> Sequence[float] | None: ...


def scene_at(scene: Scene, ue_ids: list[str], positions: np.ndarray) -> Scene:
    """``scene`` with the UEs of ``ue_ids`` moved to ``positions``."""
    moved = dict(zip(ue_ids, positions))
    ues = [UE(u.id, np.asarray(moved.get(u.id, u.position), float)) for u in scene.ues]
    return dataclasses.replace(scene, ues=ues)


class _Optimising:
    """Shared by the policies that call the optimiser (optimizer.api.place)."""

    def reset(self, context: CosimContext) -> None:
        self.ctx = context
        o = context.optimizer
        self.model: LinkModel = make_model(o["model"], context.scene)
        self.last_placement = None

    def plan(self, obs: Observation) -> np.ndarray | None:
        from optimizer.api import place

        o = self.ctx.optimizer
        demands = {u: float(d) for u, d in zip(obs.ue_ids, obs.demands_mbps) if d > 0}
        if not demands:
            return None
        p = place(scene_at(self.ctx.scene, obs.ue_ids, obs.ue_positions), demands, method=o["method"],
                  model=self.model, seed=int(o["seed"]), objective=o["objective"])
        self.last_placement = p
        return np.asarray(p.position, float)


class StaticPolicy(_Optimising):
    """Plan once, on the state at t = 0; then hold that position."""

    def decide(self, obs: Observation) -> np.ndarray | None:
        return self.plan(obs) if obs.slot == 0 else None


class ReplanPolicy(_Optimising):
    """The optimiser every slot, on the current UE positions and demands, weighed
    against the flight it costs.

    Each slot three targets compete: the optimiser's new position, the current
    target, and the best position within one slot's flight of the UAV (a 2 m
    grid).  Each is scored by flying there from the UAV's position for
    ``optimizer.replan_horizon_s`` (the UAV's position at every slot start on the
    way, the current UEs and demands held, the optimiser's model and objective:
    served-throughput sums served UE-slots then Mbit/s, paper sums Mbit/s,
    proportional-fair sums log throughputs).  The UAV turns away from its
    current target only for a gain above ``optimizer.replan_hysteresis``.
    Without this it chases the optimiser's near-ties across the venue and serves
    less while it flies (measured on the shipped example, docs/cosim.md)."""

    def reset(self, context: CosimContext) -> None:
        from .flight import FlightPlanner

        super().reset(context)
        self.triangles = scene_triangles(context.scene)
        self.planner = FlightPlanner(context.scene, context.uav_max_speed_mps)
        self.target: np.ndarray | None = None

    def _flown(self, start: np.ndarray, target: np.ndarray, slots: int) -> np.ndarray:
        """(slots, 3): the UAV's position at each slot start flying from start to target."""
        path, out, dt = self.planner.path(start, target), [], self.ctx.slot_s
        for h in range(slots):
            out.append(path[0])
            _, path = self.planner.legs(path, h * dt, (h + 1) * dt)
        return np.array(out)

    def _local(self, obs: Observation, on: np.ndarray) -> np.ndarray:
        """The best position (by this slot's score) within one slot's flight of the UAV."""
        from optimizer.geometry import inside_buildings

        r = self.ctx.uav_max_speed_mps * self.ctx.slot_s
        ax = np.arange(-r, r + 1e-9, max(2.0, r / 5))
        pts = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3) + obs.uav_position
        pts = pts[np.linalg.norm(pts - obs.uav_position, axis=1) <= r + 1e-9]
        pts = pts[np.all((pts >= self.planner.lo) & (pts <= self.planner.hi), axis=1) & (pts[:, 2] > 0)]
        pts = pts[~inside_buildings(pts, self.ctx.scene)]
        pts = np.vstack([obs.uav_position[None, :], pts])
        return pts[int(np.argmax(self._value(pts, obs, on)))]

    def _value(self, pts: np.ndarray, obs: Observation, on: np.ndarray) -> np.ndarray:
        """A scalar per position, larger is better, ordering as the objective does."""
        pr = predict(self.model, self.triangles, pts, obs.ue_positions[on], obs.demands_mbps[on])
        rate = pr["rate"].sum(axis=1)
        objective = self.ctx.optimizer["objective"]
        if objective == "served-throughput":
            return pr["served"].sum(axis=1) * 1e6 + rate
        if objective == "proportional-fair":
            with np.errstate(divide="ignore"):
                return np.log(np.maximum(pr["rate"], 1e-3)).sum(axis=1)
        return rate

    def decide(self, obs: Observation) -> np.ndarray | None:
        new = self.plan(obs)
        if new is None:
            return None
        on = obs.demands_mbps > 0
        slots = max(1, int(round(float(self.ctx.optimizer["replan_horizon_s"]) / self.ctx.slot_s)))
        options = [new, self._local(obs, on)] + ([self.target] if self.target is not None else [])
        values = [float(self._value(self._flown(obs.uav_position, c, slots), obs, on).sum()) for c in options]
        best = int(np.argmax(values))
        if self.target is not None:
            h = float(self.ctx.optimizer["replan_hysteresis"])
            keep = values[-1]
            if values[best] <= keep + abs(keep) * h:
                return None
        self.target = np.asarray(options[best], float)
        return self.target


def predict(model: LinkModel, triangles: np.ndarray, points: np.ndarray, ue_pos: np.ndarray,
            demands: np.ndarray) -> dict[str, np.ndarray]:
    """What ``model`` predicts at UAV positions (m, 3) for UEs (n, 3) with demands (n,) > 0:
    rate (m, n), served, los, snr_db, mcs (-1: none), delay_ms (NaN: none)."""
    los = line_of_sight(points, ue_pos, triangles)
    snr = model.snr_db(points, ue_pos, los)
    if isinstance(model, AirtimeModel):
        air = model.predict(snr, demands)
        rate, mcs, delay = air.throughput_mbps, air.link_mcs, air.delay_ms
    else:
        cap = capacity_mbps(snr, model.radio.bandwidth_hz)
        rate = np.minimum(demands[None, :], cap)
        mcs, delay = np.full(rate.shape, -1), np.full(rate.shape, np.nan)
    served = served_mask(rate, demands[None, :])
    return {"rate": rate, "served": served, "los": los, "snr_db": snr, "mcs": mcs, "delay_ms": delay}


class OracleStaticPolicy:
    """The best fixed position over the whole run, with hindsight: every point of a
    grid (``optimizer.oracle_step_m``) outside buildings scored on every slot's UE
    positions and demands with the optimiser's model, then refined on the 1 m grid
    around the best.  The score sums the objective over slots: ``served-throughput``
    most served UE-slots then most Mbit/s; ``paper`` most Mbit/s then most LoS
    links; ``proportional-fair`` the largest sum of log throughputs."""

    def reset(self, context: CosimContext) -> None:
        o = context.optimizer
        self.model = make_model(o["model"], context.scene)
        self.triangles = scene_triangles(context.scene)
        states = [context.hindsight(k * context.slot_s) for k in range(context.n_slots)]
        allpos = np.concatenate([p for p, _ in states])
        step = float(o["oracle_step_m"])
        grid = make_grid(context.scene, allpos, step=step)
        pts = grid.points()[outside_buildings_mask(grid, context.scene)]
        best = self._best(pts, states, o["objective"])
        fine = np.stack(np.meshgrid(*[np.arange(-step, step + 1e-9, 1.0)] * 3, indexing="ij"),
                        -1).reshape(-1, 3) + best
        v = context.scene.venue
        lo = np.array([v["x"][0], v["y"][0], max(v["z"][0], 1.0)])
        hi = np.array([v["x"][1], v["y"][1], v["z"][1]])
        fine = fine[np.all((fine >= lo) & (fine <= hi), axis=1)]
        from optimizer.geometry import inside_buildings
        fine = fine[~inside_buildings(fine, context.scene)]
        self.position = self._best(np.vstack([best[None, :], fine]), states, o["objective"])

    def _best(self, pts: np.ndarray, states, objective: str) -> np.ndarray:
        served = np.zeros(len(pts))
        rate = np.zeros(len(pts))
        los = np.zeros(len(pts))
        pf = np.zeros(len(pts))
        for pos, dem in states:
            on = dem > 0
            if not on.any():
                continue
            pr = predict(self.model, self.triangles, pts, pos[on], dem[on])
            served += pr["served"].sum(axis=1)
            rate += pr["rate"].sum(axis=1)
            los += pr["los"].sum(axis=1)
            with np.errstate(divide="ignore"):
                pf += np.log(pr["rate"]).sum(axis=1)
        r = np.round(rate, 6)
        if objective == "paper":
            keys = [-r, -los]
        elif objective == "proportional-fair":
            keys = [np.where(np.isfinite(pf), -np.round(pf, 9), np.inf), -served, -r]
        else:
            keys = [-served, -r]
        order = np.lexsort([pts[:, 2], pts[:, 1], pts[:, 0]] + keys[::-1])
        return pts[order[0]].astype(float)

    def decide(self, obs: Observation) -> np.ndarray | None:
        return self.position if obs.slot == 0 else None


class Hold:
    """A controller that never moves the UAV from its start (``controller.class``:
    ``harness.cosim.policies:Hold``): a fixed position, e.g. to compare with one
    ns-3 run of ``./vtopa simulate``; also the smallest example of the interface."""

    def reset(self, context: CosimContext) -> None:
        pass

    def decide(self, observation: Observation) -> None:
        return None


def load_controller_class(ref: str, base: Path, label: str) -> type:
    """The class a spec's ``controller.class`` names: 'package.module:Class' or
    'file.py:Class' (a file relative to the spec)."""
    if not isinstance(ref, str) or ref.count(":") != 1:
        raise CosimError(f"{label}: controller.class: {ref!r} must be 'package.module:Class' or "
                         "'file.py:Class'")
    mod_name, cls_name = ref.split(":")
    try:
        if mod_name.endswith(".py"):
            path = Path(mod_name) if Path(mod_name).is_absolute() else base / mod_name
            if not path.is_file():
                raise CosimError(f"{label}: controller.class: no file {path}; give a path relative to "
                                 "the spec")
            spec = importlib.util.spec_from_file_location(f"vtopa_controller_{path.stem}", path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = module
            spec.loader.exec_module(module)
        else:
            module = importlib.import_module(mod_name)
    except CosimError:
        raise
    except Exception as exc:  # the user's module failed to import: say where
        raise CosimError(f"{label}: controller.class: importing {mod_name!r} failed: "
                         f"{type(exc).__name__}: {exc}") from None
    cls = getattr(module, cls_name, None)
    if cls is None or not callable(getattr(cls, "decide", None)):
        raise CosimError(f"{label}: controller.class: {mod_name!r} has no class {cls_name!r} with a "
                         "decide(observation) method (docs/cosim.md)")
    return cls


def python_controller_class(controller: Mapping[str, Any] | None, base: Path, label: str) -> type:
    """The class of policy ``python``, or a CosimError: checked before any simulation
    starts, so that a missing or broken controller costs no ns-3 run."""
    if not controller:
        raise CosimError(f"{label}: controller: missing; policy \"python\" needs "
                         "{\"class\": \"module:Class\"}")
    return load_controller_class(controller["class"], base, label)


BUILTIN: dict[str, type] = {"static": StaticPolicy, "replan": ReplanPolicy,
                            "oracle-static": OracleStaticPolicy}


def make_controller(name: str, controller: Mapping[str, Any] | None, base: Path, label: str) -> Any:
    """A fresh controller for policy ``name`` (``python``: the spec's controller class)."""
    if name in BUILTIN:
        return BUILTIN[name]()
    if name == "python":
        cls = python_controller_class(controller, base, label)
        options = controller.get("options") or {}
        try:
            return cls(**options) if isinstance(options, Mapping) else cls()
        except TypeError as exc:
            raise CosimError(f"{label}: controller.options: {controller['class']} does not take "
                             f"them: {exc}") from None
    raise CosimError(f"{label}: policy: unknown policy {name!r}; choose one of static, replan, "
                     "oracle-static, python")

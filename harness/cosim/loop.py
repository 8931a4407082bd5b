"""The co-simulation loop of one policy: slot by slot, observe, decide, fly, simulate.

At the start of slot k (time t_k = k x slot_s) the controller sees the UE
positions and demands at t_k and the previous slot's measurement, and names a
target; the UAV flies towards it at its maximum speed (harness/cosim/
flight.py) while the backend simulates [t_k, t_k + slot_s) with the UEs on
their tracks.  One row per slot and UE records the state at t_k (positions,
links) and the traffic of the slot.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any, Callable, TextIO

import numpy as np

from .backends import ModelBackend, Ns3Backend, Segment
from .errors import CosimError
from .flight import FlightPlanner, Leg, fly
from .policies import CosimContext, Observation, make_controller
from .spec import CosimSpec

#: The time series' columns, in this order (docs/cosim.md).
COLUMNS = ("policy", "slot", "t", "uav_x", "uav_y", "uav_z", "ue", "ue_x", "ue_y", "ue_z", "demand_mbps",
           "los", "snr_db", "mcs", "throughput_mbps", "delay_ms", "served")


def _segments(cs: CosimSpec, legs: list[Leg], t0: float, t1: float, ue_rows: np.ndarray) -> list[Segment]:
    """Cut [t0, t1] where the UAV or a UE turns; straight motion inside each piece."""
    cuts = sorted({t0, t1, *[leg.t0 for leg in legs], *cs.mobility.breaks(t0, t1).tolist()})
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        if b - a < 1e-9:
            continue
        mid = 0.5 * (a + b)
        leg = next(lg for lg in legs if lg.t0 - 1e-12 <= mid <= lg.t1 + 1e-12)
        pa = cs.mobility.positions(a)[ue_rows]
        pb = cs.mobility.positions(b)[ue_rows]
        out.append(Segment(a, b, leg.at(a), leg.velocity.copy(), pa, (pb - pa) / (b - a)))
    return out


def _progress_line(policy: str, k: int, n: int, start: float, stream: TextIO) -> None:
    el = time.monotonic() - start
    left = el / k * (n - k)
    print(f"cosim {policy}: slot {k}/{n}, {el:.0f} s elapsed, about {left:.0f} s left",
          file=stream, flush=True)


def run_policy(cs: CosimSpec, policy: str, backend: str | None = None, workdir: Path | None = None,
               progress: TextIO | None = sys.stderr, every_s: float = 5.0) -> dict[str, Any]:
    """Co-simulate ``policy`` on ``cs``: {"rows": [...], "uav_track": [...], "summary": {...}}."""
    backend = backend or cs.backend
    peak = cs.demands.peak()
    rows_of = np.flatnonzero(peak > 0)              # the UEs that ever send (ns-3's stations)
    ue_ids = [cs.scene.ue_ids[j] for j in rows_of]
    idle = [u for j, u in enumerate(cs.scene.ue_ids) if peak[j] <= 0]
    label = f"policy {policy}"

    def hindsight(t: float) -> tuple[np.ndarray, np.ndarray]:
        return cs.mobility.positions(t)[rows_of], cs.demands.at(t)[rows_of]

    ctrl = make_controller(policy, cs.controller, cs.base, cs.label)
    ctx = CosimContext(scene=cs.scene, ue_ids=ue_ids, slot_s=cs.slot_s, n_slots=cs.n_slots,
                       uav_start=cs.uav_start.copy(), uav_max_speed_mps=cs.uav_max_speed_mps,
                       optimizer=dict(cs.optimizer),
                       options=dict((cs.controller or {}).get("options") or {}), hindsight=hindsight,
                       controller_delay_s=cs.controller_delay_s)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    c0 = time.perf_counter()
    if hasattr(ctrl, "reset"):
        ctrl.reset(ctx)
    reset_s = time.perf_counter() - c0
    if backend == "ns3":
        if workdir is None:
            raise CosimError("the ns3 backend needs a work directory")
        sim = Ns3Backend(cs, ue_ids, workdir)
    else:
        sim = ModelBackend(cs, rows_of)
    planner = FlightPlanner(cs.scene, cs.uav_max_speed_mps)
    uav = cs.uav_start.astype(float).copy()
    path = [uav]
    pending: list[tuple[float, np.ndarray]] = []     # decisions not yet in effect (controller_delay_s)
    rows: list[dict[str, Any]] = []
    track: list[list[float]] = [[0.0, *uav.tolist()]]
    decide_s: list[float] = []
    last = None
    flown = 0.0
    top_speed = 0.0
    start, shown = time.monotonic(), time.monotonic()
    try:
        for k, t0 in enumerate(cs.slot_times()):
            t0 = float(t0)
            t1 = t0 + cs.slot_s
            ue_pos = cs.mobility.positions(t0)[rows_of]
            demands = cs.demands.at(t0)[rows_of]
            obs = Observation(k, t0, ue_ids, uav.copy(), ue_pos.copy(), demands.copy(), last)
            c0 = time.perf_counter()
            target = ctrl.decide(obs)
            decide_s.append(time.perf_counter() - c0)
            if target is not None:
                pending.append((t0 + cs.controller_delay_s,
                                planner.check_target(target, f"{cs.label}: {label}, slot {k}")))
            legs, path, pending = fly(planner, path, pending, t0, t1)
            segs = _segments(cs, legs, t0, t1, rows_of)
            m = sim.run_slot(segs, demands)
            for leg in legs:
                flown += float(np.linalg.norm(leg.velocity)) * (leg.t1 - leg.t0)
                top_speed = max(top_speed, float(np.linalg.norm(leg.velocity)))
                track.append([leg.t1, *leg.at(leg.t1).tolist()])
            for i, uid in enumerate(ue_ids):
                rows.append({
                    "policy": policy, "slot": k, "t": round(t0, 9),
                    "uav_x": uav[0], "uav_y": uav[1], "uav_z": uav[2], "ue": uid,
                    "ue_x": ue_pos[i, 0], "ue_y": ue_pos[i, 1], "ue_z": ue_pos[i, 2],
                    "demand_mbps": float(demands[i]), "los": bool(m.los[i]),
                    "snr_db": None if math.isnan(m.snr_db[i]) else float(m.snr_db[i]),
                    "mcs": None if m.mcs[i] < 0 else int(m.mcs[i]),
                    "throughput_mbps": float(m.throughput_mbps[i]),
                    "delay_ms": None if math.isnan(m.delay_ms[i]) else float(m.delay_ms[i]),
                    "served": bool(m.served[i])})
            uav = legs[-1].at(t1)
            last = m
            if progress is not None and (time.monotonic() - shown >= every_s or k + 1 == cs.n_slots):
                shown = time.monotonic()
                _progress_line(policy, k + 1, cs.n_slots, start, progress)
    finally:
        sim.close()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    summary = summarise(rows, cs.slot_s, ue_ids)
    summary.update({
        "policy": policy, "backend": sim.name, "idle_ues": idle,
        "flight_distance_m": round(flown, 6), "max_speed_mps": round(top_speed, 9),
        "controller_s_per_slot": {"mean": float(np.mean(decide_s)), "max": float(np.max(decide_s)),
                                  "total": float(np.sum(decide_s))},
        "controller_reset_s": reset_s, "controller_delay_s": cs.controller_delay_s, "simulation_s": sim.run_seconds,
        "simulation_cpu_s": getattr(sim, "run_cpu_seconds", sim.run_seconds), "wall_s": wall, "cpu_s": cpu,
        "simulated_s": cs.duration_s, "slots": cs.n_slots, "slot_s": cs.slot_s,
    })
    result = {"rows": rows, "uav_track": track, "summary": summary}
    if getattr(sim, "uav_readback", None) is not None:
        result["uav_track_ns3"] = sim.uav_readback
    return result


def jain(x: np.ndarray) -> float:
    """Jain's index of ``x`` (1 when all are equal; 1 for an all-zero vector by convention: nothing to share)."""
    s2 = float((x ** 2).sum())
    return 1.0 if s2 == 0 else float(x.sum() ** 2 / (len(x) * s2))


def summarise(rows: list[dict[str, Any]], slot_s: float, ue_ids: list[str]) -> dict[str, Any]:
    """Served-UE-seconds, mean aggregate throughput, Jain's index of throughput / demand per
    slot (mean and min over slots), and per UE its served seconds and mean throughput."""
    slots: dict[int, list[dict[str, Any]]] = {}
    for r in rows:
        slots.setdefault(r["slot"], []).append(r)
    agg, served_n, jains = [], [], []
    for k in sorted(slots):
        rs = slots[k]
        agg.append(sum(r["throughput_mbps"] for r in rs))
        served_n.append(sum(r["served"] for r in rs))
        share = np.array([min(r["throughput_mbps"] / r["demand_mbps"], 1.0) for r in rs if r["demand_mbps"] > 0])
        if share.size:
            jains.append(jain(share))
    per_ue = {}
    for u in ue_ids:
        rs = [r for r in rows if r["ue"] == u]
        per_ue[u] = {"served_s": round(sum(r["served"] for r in rs) * slot_s, 9),
                     "mean_throughput_mbps": float(np.mean([r["throughput_mbps"] for r in rs])) if rs else 0.0}
    return {
        "served_ue_seconds": round(float(np.sum(served_n)) * slot_s, 9),
        "demanding_ue_seconds": round(sum(r["demand_mbps"] > 0 for r in rows) * slot_s, 9),
        "mean_aggregate_throughput_mbps": float(np.mean(agg)) if agg else 0.0,
        "mean_served_ues": float(np.mean(served_n)) if served_n else 0.0,
        "jain_index_mean": float(np.mean(jains)) if jains else None,
        "jain_index_min": float(np.min(jains)) if jains else None,
        "aggregate_throughput_mbps": [round(a, 6) for a in agg],
        "served_ues": [int(s) for s in served_n],
        "per_ue": per_ue,
    }

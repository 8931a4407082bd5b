"""The optimiser's answer, ``vtopa-placement/1``, and its short human-readable table."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

FORMAT = "vtopa-placement/1"
TIE_RULE = ("max R (to 1e-6 Mbit/s); then most LoS links; then smallest mean distance to the "
            "UEs of P_a; then smallest (x, y, z)")


def _r(x: float, nd: int = 4) -> float:
    return float(round(float(x), nd))


@dataclass
class Placement:
    """Everything ``vtopa-placement/1`` carries; ``to_dict()`` is the file."""

    method: str
    position: np.ndarray
    aggregate_mbps: float
    optimal_positions: np.ndarray
    pa_ues: list[str]
    candidates: int
    evaluations: int
    seconds: float
    model: dict[str, Any]
    ues: list[dict[str, Any]]
    scene: str = ""
    seed: int | None = None
    tied_visited: int | None = None
    tied_total: int | None = None
    r_tied_total: int | None = None
    intersections: list[dict[str, Any]] = field(default_factory=list)
    search_space: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def los_count(self) -> int:
        return sum(1 for u in self.ues if u["los"])

    def to_dict(self) -> dict[str, Any]:
        d = {
            "format": FORMAT,
            "method": self.method,
            "position": [float(v) for v in self.position],
            "aggregate_mbps": _r(self.aggregate_mbps, 6),
            "optimal_positions": [[float(v) for v in p] for p in self.optimal_positions],
            "pa_ues": list(self.pa_ues),
            "candidates": int(self.candidates),
            "evaluations": int(self.evaluations),
            "seconds": _r(self.seconds, 4),
            "model": self.model,
            "ues": self.ues,
            "scene": self.scene,
            "seed": self.seed,
            "tie_rule": TIE_RULE,
            "los_count": self.los_count,
            "tied_visited": self.tied_visited,
            "tied_total": self.tied_total,
            "r_tied_total": self.r_tied_total,
            "intersections": self.intersections,
            "search_space": self.search_space,
        }
        d.update(self.extra)
        return d

    def to_table(self) -> str:
        """A short summary a person reads: position, throughput, the links, ties, time."""
        p = self.position
        demand = sum(u["demand_mbps"] for u in self.ues)
        lines = [
            f"scene {self.scene}  method {self.method}  model {self.model['name']}"
            + (f"  seed {self.seed}" if self.seed is not None else ""),
            f"position      ({p[0]:g}, {p[1]:g}, {p[2]:g}) m",
            f"aggregate     {self.aggregate_mbps:.1f} of {demand:.1f} Mbit/s demanded",
            f"P_a           {len(self.pa_ues)} of {len(self.ues)} UEs: {', '.join(self.pa_ues)}",
        ]
        others = [i for i in self.intersections[1:]]
        if others:
            lines.append("other intersections: " + "; ".join(
                f"{{{', '.join(i['ues'])}}} ({i['points']} pts)" for i in others[:4])
                + (" ..." if len(others) > 4 else ""))
        uavs = self.extra.get("uavs") or []
        for k, u in enumerate(uavs):      # several UAVs (optimizer.multi): one line each
            q = u["position"]
            lines.append(f"UAV {k:<9} ({q[0]:g}, {q[1]:g}, {q[2]:g}) m, channel {u['channel']}, "
                         f"{u['aggregate_mbps']:.1f} Mbit/s to {', '.join(u['ues'])}")
        if "multi_uav" in self.extra:
            mu = self.extra["multi_uav"]
            lines.append(f"satisfied     {mu['satisfied_count']} of {len(self.ues)} UEs: "
                         f"{mu['service_rule']}")
        lines.append(f"LoS           {self.los_count} of {len(self.ues)} links")
        if self.extra.get("los_margin_m") or self.extra.get("los_margin_auto"):
            tried = self.extra.get("los_margin_auto")
            why = ("" if not tried else ", the widest that serves as many UEs as any, at "
                   "99 % of the best throughput: " + ", ".join(
                       f"{t['los_margin_m']:g} m {t['served_count']} UEs "
                       f"{t['aggregate_mbps']:.1f} Mbit/s" for t in tried))
            lines.append(f"LoS margin    {self.extra['los_margin_m']:g} m{why}")
        if "served_count" in self.extra:
            lines.append(f"served        {self.extra['served_count']} of {len(self.ues)} UEs "
                         f"(>= 10 % of demand), Jain's index {self.extra['jain_index']:.3f}, "
                         f"objective {self.extra.get('objective', 'paper')}")
        air = self.extra.get("airtime")
        if air:
            sat = ", ".join(air["saturated_ues"]) or "none"
            lines.append(f"airtime       load {air['load']:.2f} of the channel (full A-MPDUs), "
                         f"saturated UEs: {sat}")
            if air.get("hidden_pairs"):
                lines.append("warning       UEs hidden from each other (the airtime model assumes "
                             "every UE hears every other; ns-3 will collide more): "
                             + ", ".join("-".join(p) for p in air["hidden_pairs"]))
        lines.append("")
        head = (f"{'UE':<6} {'demand':>7} {'MCS':>3} {'in P_a':>6} {'LoS':>4} {'dist m':>7} "
                f"{'SNR dB':>7} {'cap Mb/s':>9} {'rate':>7}")
        lines.append(head + (f" {'link MCS':>8} {'delay ms':>9}" if air else "")
                     + (f" {'UAV':>3}" if uavs else ""))
        for u in self.ues:
            row = (f"{u['id']:<6} {u['demand_mbps']:>7.1f} {u['mcs']:>3d} "
                   f"{'yes' if u['in_pa'] else 'no':>6} {'yes' if u['los'] else 'NO':>4} "
                   f"{u['distance_m']:>7.1f} {u['snr_db']:>7.1f} "
                   f"{u['capacity_mbps']:>9.1f} {u['rate_mbps']:>7.1f}")
            if air:
                lm = "-" if u.get("link_mcs") is None else str(u["link_mcs"])
                dl = u.get("predicted_delay_ms")
                row += f" {lm:>8} {('-' if dl is None else f'{dl:.2f}'):>9}"
            if uavs:
                row += f" {u['uav']:>3}"
            lines.append(row)
        lines.append("")
        if len(uavs) > 1:
            c = self.extra["multi_uav"]["cost"]
            lines.append(f"{len(uavs)} UAVs: {c['single_uav_searches']} single-UAV searches, "
                         f"{c['assignment_evaluations']} assignments scored")
        tv = "-" if self.tied_visited is None else str(self.tied_visited)
        tt = "not counted (--count-ties)" if self.tied_total is None else str(self.tied_total)
        if len(uavs) < 2:
            lines.append(f"tied optimal positions: {tv} found by the method, {tt} in the whole "
                         f"search space (same first two criteria of the objective: for paper, R and LoS count)")
        for q in self.optimal_positions[:5 if len(uavs) < 2 else 0]:
            lines.append(f"  ({q[0]:g}, {q[1]:g}, {q[2]:g})")
        rl = self.extra.get("rltopa")
        if rl:
            o = rl["options"]
            st = rl["start"]
            lines.append(f"RLTOPA: {o['episodes']} episodes x {o['steps']} steps from "
                         f"({st[0]:g}, {st[1]:g}, {st[2]:g}); final reward "
                         f"{rl['final_reward']:.4f}, converged at episode "
                         f"{rl['converged_episode']}; {rl['states_visited']} states visited")
        lines.append(f"candidates {self.candidates}, evaluated {self.evaluations}, "
                     f"{self.seconds * 1000:.0f} ms")
        return "\n".join(lines)

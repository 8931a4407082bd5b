"""Each UE's demand at any time: a constant per UE, or a step schedule from a CSV
``t,id,demand_mbps`` (a row sets the UE's demand from ``t`` until its next row;
before its first row the constant, or 0, holds).  The co-simulation samples it
at each slot's start: a demand holds for a whole slot."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from scenes import Scene

from .errors import CosimError
from .mobility import read_csv

DEMAND_COLUMNS = ("t", "id", "demand_mbps")
#: Highest demand of one UE (Mbit/s), as the run spec's demands_mbps.
MAX_DEMAND_MBPS = 10000.0


class DemandSchedule:
    """Demands of the scene's UEs over time, in the scene's order."""

    def __init__(self, ue_ids: list[str], base: Mapping[str, float],
                 steps: Mapping[str, list[tuple[float, float]]] | None = None):
        self.ue_ids = list(ue_ids)
        self.base = np.array([float(base.get(u, 0.0)) for u in self.ue_ids])
        self.steps = {u: sorted(s) for u, s in (steps or {}).items()}

    def at(self, t: float) -> np.ndarray:
        """(n,) demands (Mbit/s) in force at ``t``."""
        out = self.base.copy()
        for j, u in enumerate(self.ue_ids):
            for ts, d in self.steps.get(u, ()):
                if ts <= t + 1e-9:
                    out[j] = d
                else:
                    break
        return out

    def peak(self) -> np.ndarray:
        """(n,) each UE's highest demand over the run: the UEs ns-3 gives a station."""
        out = self.base.copy()
        for j, u in enumerate(self.ue_ids):
            for _, d in self.steps.get(u, ()):
                out[j] = max(out[j], d)
        return out

    def change_times(self) -> list[float]:
        return sorted({t for s in self.steps.values() for t, _ in s})


def load_schedule(path: Path, scene: Scene, base: Mapping[str, float], label: str) -> DemandSchedule:
    """A demand CSV, checked: known UEs, times >= 0 and increasing per UE, demands in
    [0, 10000] Mbit/s."""
    steps: dict[str, list[tuple[float, float]]] = {}
    for where, r in read_csv(path, DEMAND_COLUMNS, label):
        uid = r["id"]
        if uid not in scene.ue_ids:
            raise CosimError(f"{where}: id: unknown UE {uid!r}; the scene's UEs are: "
                             f"{', '.join(scene.ue_ids[:20])}")
        try:
            t, d = float(r["t"]), float(r["demand_mbps"])
        except ValueError:
            raise CosimError(f"{where}: t and demand_mbps must be numbers") from None
        if not (math.isfinite(t) and t >= 0):
            raise CosimError(f"{where}: t = {r['t']} must be a finite time >= 0 s")
        if not (math.isfinite(d) and 0 <= d <= MAX_DEMAND_MBPS):
            raise CosimError(f"{where}: demand_mbps = {r['demand_mbps']} must be in [0, "
                             f"{MAX_DEMAND_MBPS:g}] Mbit/s")
        if steps.get(uid) and t <= steps[uid][-1][0]:
            raise CosimError(f"{where}: t = {t:g} is not after the previous row of {uid}; a UE's rows "
                             "go forward in time")
        steps.setdefault(uid, []).append((t, d))
    return DemandSchedule(scene.ue_ids, base, steps)

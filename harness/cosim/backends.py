"""What simulates the network slot by slot: ns-3 in this process, or the airtime model.

Both take the same per-slot input, a list of :class:`Segment` s that cover
the slot (within a segment every node moves in a straight line at constant
velocity; segments end where the UAV or a UE turns), and the demands of the
slot, and return a :class:`~harness.cosim.policies.Measurement`.

* :class:`Ns3Backend`: one ns-3 simulation for the whole co-simulation, built
  by the scenario library that vtopa-scenario runs (``ns3::vtopa::
  ScenarioNetwork``, loaded through cppyy): per segment the UAV's and UEs'
  ConstantVelocityMobilityModel get their position and velocity and ns-3 runs
  to the segment's end (Simulator::Stop / Run); per slot the demands are set
  first (UdpClient Interval) and the traffic ledger's counters are read after.
* :class:`ModelBackend`: the airtime model's prediction (docs/airtime.md),
  time-averaged over the segments; no ns-3, milliseconds per slot.

The links (LoS, SNR) are reported at the slot's start, the traffic over the slot.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from optimizer.geometry import scene_triangles
from optimizer.links import make_model
from optimizer.service import served_mask

from .errors import CosimError
from .policies import Measurement, predict
from .spec import CosimSpec


@dataclass(frozen=True)
class Segment:
    """[t0, t1] of a slot with straight motion: the UAV from ``uav`` at ``uav_v``, the
    UEs from ``ues`` (n, 3) at ``ues_v`` (n, 3)."""

    t0: float
    t1: float
    uav: np.ndarray
    uav_v: np.ndarray
    ues: np.ndarray
    ues_v: np.ndarray


class ModelBackend:
    """The airtime model instead of ns-3 (the spec's or the CLI's ``backend: model``)."""

    name = "model"

    def __init__(self, cs: CosimSpec, ue_index: np.ndarray):
        self.model = make_model("airtime", cs.scene)
        self.triangles = scene_triangles(cs.scene)
        self.ue_index = ue_index
        self.run_seconds = 0.0

    def run_slot(self, segments: list[Segment], demands: np.ndarray) -> Measurement:
        t = time.perf_counter()
        n = len(demands)
        on = demands > 0
        total = sum(s.t1 - s.t0 for s in segments)
        thr = np.zeros(n)
        first = None
        for s in segments:
            if not on.any():
                break
            mid = 0.5 * (s.t1 - s.t0)
            ue = (s.ues + s.ues_v * mid)[on]
            pr = predict(self.model, self.triangles, (s.uav + s.uav_v * mid)[None, :], ue, demands[on])
            thr[on] += pr["rate"][0] * (s.t1 - s.t0) / total
        s0 = segments[0]
        los, snr = np.ones(n, bool), np.full(n, np.nan)
        mcs, delay = np.full(n, -1), np.full(n, np.nan)
        if on.any():
            first = predict(self.model, self.triangles, s0.uav[None, :], s0.ues[on], demands[on])
            los[on], snr[on] = first["los"][0], first["snr_db"][0]
            mcs[on] = np.where(thr[on] > 0, first["mcs"][0], -1)
            delay[on] = np.where(thr[on] > 0, first["delay_ms"][0], np.nan)
        if (~on).any():   # links of UEs without a demand this slot: geometry only
            pr = predict(self.model, self.triangles, s0.uav[None, :], s0.ues[~on], np.ones((~on).sum()))
            los[~on], snr[~on] = pr["los"][0], pr["snr_db"][0]
        self.run_seconds += time.perf_counter() - t
        return Measurement(thr, served_mask(thr, demands), los, snr, delay, mcs)

    def close(self) -> None:
        pass


class Ns3Backend:
    """ns-3 in the loop, in this process (see the module docstring)."""

    name = "ns3"

    def __init__(self, cs: CosimSpec, ue_ids: list[str], workdir: Path):
        from harness.ns3_bindings import load_vtopa_scenario

        try:
            load_vtopa_scenario()
        except RuntimeError as exc:
            raise CosimError(f"ns-3 in the loop: {exc}") from None
        import cppyy

        self.cppyy = cppyy
        self.Vector = cppyy.gbl.ns3.Vector
        spec_path = Path(workdir) / "run-spec.json"
        spec_path.write_text(json.dumps(cs.run_spec(), indent=1))
        self.net = cppyy.gbl.vtopa_cosim.NewScenarioNetwork(True)
        try:
            self.net.BuildFromFile(str(spec_path))
        except Exception as exc:  # SpecError from the C++ reader: the same rules as harness/runspec.py
            raise CosimError(f"{cs.label}: ns-3 refused the run spec built from it: {exc}") from None
        stations = [str(self.net.GetUeId(i)) for i in range(self.net.GetNUes())]
        if stations != list(ue_ids):
            raise CosimError(f"ns-3's stations {stations} are not the co-simulation's UEs {ue_ids}")
        self.n = len(stations)
        self.run_seconds = 0.0
        self.run_cpu_seconds = 0.0
        #: ns-3's own UAV position at each slot's end (the mobility model, read back)
        self.uav_readback: list[list[float]] = []

    def run_slot(self, segments: list[Segment], demands: np.ndarray) -> Measurement:
        net, V = self.net, self.Vector
        for i in range(self.n):
            net.SetDemand(i, float(demands[i]))
        los = np.zeros(self.n, bool)
        snr = np.zeros(self.n)
        for k, s in enumerate(segments):
            net.SetUavMotion(0, V(*map(float, s.uav)), V(*map(float, s.uav_v)))
            for i in range(self.n):
                net.SetUeMotion(i, V(*map(float, s.ues[i])), V(*map(float, s.ues_v[i])))
            if k == 0:
                for i in range(self.n):
                    link = net.GetLink(i)
                    los[i], snr[i] = bool(link.los), float(link.snrDb)
            t, c = time.perf_counter(), time.process_time()
            net.RunUntil(float(s.t1))
            self.run_seconds += time.perf_counter() - t
            self.run_cpu_seconds += time.process_time() - c
        stats = net.EndSlot()
        p = net.GetUavPosition(0)
        self.uav_readback.append([float(segments[-1].t1), float(p.x), float(p.y), float(p.z)])
        length = segments[-1].t1 - segments[0].t0
        thr = np.array([stats[i].rxBytes * 8.0 / length / 1e6 for i in range(self.n)])
        delay = np.array([stats[i].meanDelayMs if stats[i].meanDelayMs >= 0 else np.nan
                          for i in range(self.n)])
        mcs = np.array([int(stats[i].mcs) for i in range(self.n)])
        return Measurement(thr, served_mask(thr, demands), los, snr, delay, mcs)

    def close(self) -> None:
        self.net.Dispose()
        self.cppyy.gbl.ns3.Simulator.Destroy()

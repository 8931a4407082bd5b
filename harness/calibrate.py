"""``./vtopa calibrate``: measure the airtime model's constants on ns-3 itself.

The airtime model (:mod:`optimizer.airtime`) computes every frame duration
from the standard; three things it takes from the simulator:

* the **contention overhead** per access (AIFS, backoff, collisions) for N
  contending stations: N identical saturated stations per MCS, side by side
  in a scene with no buildings, each at the distance where its SNR lies in
  the middle of that MCS's band; x_N = bits per full A-MPDU / measured
  aggregate throughput - the access's airtime T, then x_N = a_N + b_N T by
  least squares over the MCS (collisions waste about one PPDU each); and
  the three scales of Bianchi's contention model fitted to the same runs
  (:mod:`optimizer.dcf`), which the model uses because it holds for any N
  and for stations at different MCS;
* when the saturated stations' **queues start** to fill (association,
  ARP): from the mean delay of those runs and the queue build-up formula;
* the **served threshold**: one UE whose received power steps across the
  expected preamble-detection floor (ns-3 detects no preamble below -82 dBm
  or below 4 dB of SNR over the PPDU's width: -80.935 dBm at 160 MHz) by the
  transmit power, down to 0.005 dB on either side.  When the weakest served
  and the strongest unserved power bracket the expected floor, the table
  keeps the expected (exact) value; otherwise their midpoint, and says so
  (``fit.served_threshold``).

* the **capture scale**: two groups of saturated stations at MCS 9 whose
  SNRs differ by ``CAPTURE_DELTAS_DB`` (below, at and above ns-3's 4 dB
  preamble rule), alternating on the arc; the share of its collisions with a
  weaker station that a station survives is 1 - exp(-margin / scale), the
  margin being its SINR over the preamble threshold, and the scale is the
  value at which the model's strong / weak throughput ratios match the
  measured ones best (least squares of the log ratios).  ``--capture TABLE``
  runs only these and adds them to a table.

Nothing here uses an evaluation scene: the table is made once per simulator
build and radio, stored as data with the simulator's identity, and the
model warns or refuses when used with another (``check_calibration``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from optimizer import itu
from optimizer import mcs as mcs_table
from optimizer.dcf import access_overlap, fit_dcf, ramp
from optimizer.airtime import (CALIBRATION_FORMAT, DEFAULT_CALIBRATION, Calibration, Queues,
                               calibration_from_dict, ns3_noise_dbm, radio_signature,
                               window_mean_delay_s)
from optimizer.mac80211ac import AccessTable, MacConfig

from .executors import LocalExecutor
from .ns3_install import POINTER_FILE, installed_prefix
from .plan import simulator_id
from .store import write_json_atomic

#: Station counts and MCS of the saturation runs.
STATIONS = (1, 2, 4, 8, 16)
MCS = tuple(range(10))
#: UAV height and UE antenna height of the calibration geometry (m).
UAV_Z, UE_Z = 30.0, 1.5
#: Received powers tried for the served threshold, relative to the expected one (dB).
RX_PROBE_OFFSETS_DB = (1.0, 0.5, 0.2, 0.05, 0.005, -0.005, -0.05, -0.2, -0.5, -1.0)
VENUE_M = 2000.0
#: The carrier of channel 50 (the links' default frequency), Hz.
CHANNEL_HZ = 5.25e9
#: Capture runs: station counts, SNR gaps (dB) between the groups, the weak group's
#: SNR (MCS 9 for both groups), their length (s) and the seeds.
CAPTURE_STATIONS = (4, 8, 16)
CAPTURE_DELTAS_DB = (2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0)
CAPTURE_WEAK_SNR_DB = 27.0
CAPTURE_DURATION_S = 4.0
#: UAV height of the capture runs (m): low enough for SNRs of 27 + 6 dB (at 30 m the
#: closest UE gets 30 dB).
CAPTURE_UAV_Z = 10.0
CAPTURE_RUNS = (1, 2)
#: ns-3's default ThresholdPreambleDetectionModel: MinimumRssi (dBm) and Threshold
#: (SNR, dB, over the PPDU's width): a frame below either is never received.
PREAMBLE_MIN_RSSI_DBM = -82.0
PREAMBLE_MIN_SNR_DB = 4.0


def expected_threshold_dbm(noise_dbm: float) -> float:
    """The received power below which ns-3 detects no preamble (the binding one of the
    two rules: at 160 MHz the 4 dB SNR, -80.935 dBm; at 20 MHz the -82 dBm RSSI)."""
    return max(PREAMBLE_MIN_RSSI_DBM, noise_dbm + PREAMBLE_MIN_SNR_DB)


def simulator_identity() -> dict[str, Any]:
    """The ns-3 version and the simulator id that results (and calibrations) belong to."""
    prefix = installed_prefix()
    info = json.loads(POINTER_FILE.read_text()) if POINTER_FILE.is_file() else {}
    return {"ns3_version": info.get("version"),
            "simulator_id": simulator_id(str(prefix) if prefix else None)}


def distance_for_snr(snr_db: float, tx_dbm: float, noise_dbm: float, f_hz: float,
                     uav_z: float = UAV_Z) -> float:
    """The LoS distance (m) from a UAV at ``uav_z`` at which a ground UE has ``snr_db``:
    how the synthetic rings place a station at a chosen SNR."""
    return float(itu.los_dmax_m(np.array(tx_dbm - noise_dbm - snr_db), np.array(UE_Z),
                                np.array(uav_z), f_hz))


def target_snr(m: int, noise_dbm: float) -> float:
    """Mid-band SNR of MCS m, above ns-3's preamble-detection floor (MCS 0's band,
    1.5-4.5 dB, lies mostly below it at 160 MHz: only 4.0-4.5 dB is served)."""
    thr = mcs_table.SNR_REQ_DB
    low = max(thr[m], expected_threshold_dbm(noise_dbm) + 0.1 - noise_dbm)
    return thr[m] + 3.0 if m == len(thr) - 1 else (low + thr[m + 1]) / 2.0


def ring_scene(distances: list[float], name: str, uav_z: float = UAV_Z) -> dict[str, Any]:
    """UEs at the given distances from the UAV, side by side 2 m apart on an arc, so
    that they all hear each other (no hidden stations: DCF as the model assumes)."""
    c = VENUE_M / 2.0
    ues = []
    for i, d in enumerate(distances):
        horiz = math.sqrt(max(d * d - (uav_z - UE_Z) ** 2, 1.0))
        a = 2.0 * i / horiz
        ues.append({"id": f"S{i + 1}", "position": [round(c + horiz * math.cos(a), 6),
                                                    round(c + horiz * math.sin(a), 6), UE_Z]})
    return {"format": "vtopa-scene/1", "name": name,
            "venue": {"x": [0, VENUE_M], "y": [0, VENUE_M], "z": [0, 100]},
            "buildings": [], "ues": ues}


def ring_spec(scene: dict, demands: dict[str, float], duration: float, warmup: float,
              radio: dict[str, Any], run: int = 1, uav_z: float = UAV_Z) -> dict[str, Any]:
    spec = {"format": "vtopa-run/1", "scene": scene, "uav": [VENUE_M / 2, VENUE_M / 2, uav_z],
            "demands_mbps": demands, "run": run, "duration_s": duration, "warmup_s": warmup}
    if radio:
        spec["radio"] = radio
    return spec


def noise_and_radio(mac: MacConfig) -> tuple[float, dict[str, Any]]:
    """ns-3's noise floor at the MAC's width, and the run spec's radio override (none
    for the spec's defaults, 160 MHz and 800 ns)."""
    radio = {} if mac.channel_width_mhz == 160 and mac.guard_interval_ns == 800 else {
        "channel_width_mhz": mac.channel_width_mhz, "guard_interval_ns": mac.guard_interval_ns}
    return ns3_noise_dbm(mac.channel_width_mhz * 1e6), radio


def plan_runs(mac: MacConfig, duration: float, warmup: float, stations=STATIONS, mcs=MCS
              ) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """(key, spec, labels) of every calibration run."""
    noise, radio = noise_and_radio(mac)
    rates = mac.rates_mbps()
    f = CHANNEL_HZ
    out = []
    for m in mcs:
        d = distance_for_snr(target_snr(m, noise), 20.0, noise, f)
        for n in stations:
            scene = ring_scene([d] * n, f"calibration-mcs{m}-n{n}")
            demands = {u["id"]: round(1.2 * float(rates[m]), 3) for u in scene["ues"]}
            out.append((f"sat-m{m}-n{n}", ring_spec(scene, demands, duration, warmup, radio),
                        {"kind": "saturation", "mcs": m, "stations": n, "distance_m": d}))
    d = distance_for_snr(10.0, 20.0, noise, f)
    loss = 20.0 - noise - 10.0
    for off in RX_PROBE_OFFSETS_DB:
        rx = round(expected_threshold_dbm(noise) + off, 4)
        scene = ring_scene([d], f"calibration-rx{rx:g}")
        r = dict(radio, tx_power_dbm=round(rx + loss, 4))
        out.append((f"rx{rx:g}", ring_spec(scene, {"S1": 5.0}, min(duration, 1.5), 0.5, r),
                    {"kind": "threshold", "rx_dbm": rx}))
    return out


def _queue_start(offered_mbps: float, carried_mbps: float, mean_delay_s: float,
                 mac: MacConfig, queues: Queues) -> float | None:
    """The queue start that makes the build-up formula give the measured mean delay
    (bisection), or None when the delay hardly depends on it (queues full early)."""
    bits = mac.packet_bytes * 8.0
    a, mu = np.array([offered_mbps * 1e6 / bits]), np.array([carried_mbps * 1e6 / bits])
    f = lambda t0: float(window_mean_delay_s(a, mu, queues, t0)[0])  # noqa: E731
    lo, hi = 0.0, queues.warmup_s
    if f(lo) - f(hi) < 0.1 * max(mean_delay_s, 1e-9):
        return None
    for _ in range(60):
        mid = (lo + hi) / 2.0
        lo, hi = (mid, hi) if f(mid) > mean_delay_s else (lo, mid)
    return (lo + hi) / 2.0


def plan_capture_runs(mac: MacConfig, warmup: float = 1.0, stations=CAPTURE_STATIONS,
                      deltas=CAPTURE_DELTAS_DB, runs=CAPTURE_RUNS,
                      duration: float = CAPTURE_DURATION_S
                      ) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """(key, spec, labels) of the capture runs: n saturated stations, every other one
    ``delta`` dB stronger (all at MCS 9), side by side on the arc."""
    noise, radio = noise_and_radio(mac)
    f = CHANNEL_HZ
    weak = distance_for_snr(CAPTURE_WEAK_SNR_DB, 20.0, noise, f, CAPTURE_UAV_Z)
    rate = float(mac.rates_mbps()[-1])
    out = []
    for delta in deltas:
        strong = distance_for_snr(CAPTURE_WEAK_SNR_DB + delta, 20.0, noise, f, CAPTURE_UAV_Z)
        for n in stations:
            dists = [strong if i % 2 == 0 else weak for i in range(n)]
            scene = ring_scene(dists, f"calibration-capture-d{delta:g}-n{n}", CAPTURE_UAV_Z)
            demands = {u["id"]: round(1.2 * rate, 3) for u in scene["ues"]}
            ids = [u["id"] for u in scene["ues"]]
            for r in runs:
                out.append((f"cap-d{delta:g}-n{n}-r{r}",
                            ring_spec(scene, demands, duration, warmup, radio, r, CAPTURE_UAV_Z),
                            {"kind": "capture", "stations": n, "delta_db": delta, "run": r,
                             "strong": ids[0::2], "weak": ids[1::2]}))
    return out


#: Mix runs: saturated stations at different MCS (each at its MCS's mid-band SNR, so
#: the SNR gaps are those that come with the MCS gaps), side by side at the UAV of the
#: saturation runs.  Two groups alternating at N = 4 and 8, one slow station among
#: fast ones, and a spread of four MCS: the collisions between PPDUs of very
#: different lengths that the one-MCS rings never measure.  MCS 1 is left out: at
#: its SNR the slow stations lie so far out that the fast ones do not hear them
#: (hidden stations, which the model does not cover).
MIX_SETS = ((9, 7) * 2, (9, 7) * 4, (9, 5) * 2, (9, 5) * 4, (9, 4) * 2, (9, 4) * 4,
            (9, 3) * 2, (9, 3) * 4, (8, 3) * 2, (8, 3) * 4, (7, 2) * 2, (7, 2) * 4,
            (6, 2) * 4, (9, 9, 9, 3), (9,) * 7 + (3,), (9, 8, 7, 6) * 2, (7, 7, 7, 2))
MIX_RUNS = (1, 2)


def plan_mix_runs(mac: MacConfig, warmup: float = 1.0, sets=MIX_SETS, runs=MIX_RUNS,
                  duration: float = CAPTURE_DURATION_S
                  ) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """(key, spec, labels) of the mix runs: one saturated station per entry of each
    set, at that MCS's mid-band SNR, side by side on the arc."""
    noise, radio = noise_and_radio(mac)
    rates = mac.rates_mbps()
    out = []
    for mcs_set in sets:
        dists = [distance_for_snr(target_snr(m, noise), 20.0, noise, CHANNEL_HZ)
                 for m in mcs_set]
        tag = "".join(str(m) for m in mcs_set)
        scene = ring_scene(dists, f"calibration-mix-{tag}")
        demands = {u["id"]: round(1.2 * float(rates[max(mcs_set)]), 3) for u in scene["ues"]}
        for r in runs:
            out.append((f"mix-{tag}-r{r}", ring_spec(scene, demands, duration, warmup, radio, r),
                        {"kind": "mix", "stations": len(mcs_set), "mcs_set": list(mcs_set),
                         "run": r, "uav_z_m": UAV_Z}))
    return out


def capture_rows(results: list[tuple[dict[str, Any], dict[str, Any]]]) -> list[dict[str, Any]]:
    """The stored form of capture runs: labels, each station's throughput, and the
    scene (so that ``--refit`` can recompute the model's ratio without ns-3)."""
    rows = []
    for labels, res, scene in results:
        thr = {u["id"]: round(float(u["throughput_mbps"]), 4) for u in res["ues"]}
        rows.append({**labels, "per_station_mbps": thr, "scene": scene})
    return rows


def _group_ratio(thr: dict[str, float], strong: list[str], weak: list[str]) -> float:
    s = np.mean([thr[k] for k in strong])
    w = np.mean([thr[k] for k in weak])
    return float(s / w) if w > 0 and s > 0 else float("nan")


def _ring_case(row: dict[str, Any], cal: Calibration, mac: MacConfig) -> tuple:
    """(model, station ids, SNRs (1, n), demands) of a stored ring run: its links by
    the model, every station saturated (the optimiser takes no demand above the
    fastest MCS); the UAV at the row's ``uav_z_m`` (capture runs: CAPTURE_UAV_Z)."""
    from optimizer import evaluate_at
    from optimizer.airtime import AirtimeModel
    from scenes import load_scene
    sc = load_scene(row["scene"])
    ids = list(row["per_station_mbps"])
    demands = {k: float(mac.rates_mbps()[-1]) for k in ids}
    model = AirtimeModel.for_scene(sc, calibration=cal, mac=mac)
    z = float(row.get("uav_z_m", CAPTURE_UAV_Z))
    ev = evaluate_at(sc, demands, [VENUE_M / 2, VENUE_M / 2, z], model=model)
    snr = {u["id"]: u["snr_db"] for u in ev.ues}
    return model, ids, np.array([[snr[k] for k in ids]]), np.array([demands[k] for k in ids])


def fit_capture(rows: list[dict[str, Any]], cal: Calibration, mac: MacConfig
                ) -> dict[str, Any]:
    """The capture scale (dB, to 0.1 dB between 0.5 and 30) whose predicted strong /
    weak throughput ratios match the measured ones of ``rows`` best (log least
    squares), and the capture cost fitted on the same runs' totals
    (:func:`fit_capture_cost`)."""
    import dataclasses

    mix = [r for r in rows if r.get("kind") == "mix"]
    rows = [r for r in rows if r.get("kind") == "capture"]
    for i, r in enumerate(rows):
        thr = r.get("per_station_mbps")
        if (not isinstance(r.get("scene"), dict) or not isinstance(thr, dict)
                or not all(isinstance(r.get(k), list) and r[k] and set(r[k]) <= set(thr)
                           for k in ("strong", "weak"))):
            raise RuntimeError(f"calibration: capture run {i + 1} of {len(rows)} needs a "
                               "scene, per_station_mbps and strong/weak station lists "
                               "naming its stations; re-make it with ./vtopa calibrate --capture")
    for i, r in enumerate(mix):
        if not isinstance(r.get("scene"), dict) or not isinstance(r.get("per_station_mbps"), dict):
            raise RuntimeError(f"calibration: mix run {i + 1} of {len(mix)} needs a scene and "
                               "per_station_mbps; re-make it with ./vtopa calibrate --capture")
    measured = np.array([_group_ratio(r["per_station_mbps"], r["strong"], r["weak"])
                         for r in rows])
    ok = np.isfinite(measured)
    if ok.sum() < 2:
        raise RuntimeError(f"calibration: {int(ok.sum())} capture runs carried traffic in both "
                           "groups; at least 2 are needed")
    cases = [_ring_case(r, cal, mac) for r in rows]
    # the seeds of one ring share its scene, so its prediction
    same = [json.dumps([r["scene"], r["strong"], r["weak"]], sort_keys=True) for r in rows]

    def ratios(scale: float) -> np.ndarray:
        c = dataclasses.replace(cal, capture_scale_db=scale)
        memo: dict[str, float] = {}
        for r, (model, ids, snr, dem), key in zip(rows, cases, same):
            if key not in memo:
                thr = dataclasses.replace(model, calibration=c).predict(snr, dem).throughput_mbps[0]
                memo[key] = _group_ratio(dict(zip(ids, thr)), r["strong"], r["weak"])
        return np.array([memo[k] for k in same])

    def error(scale: float) -> float:
        return float(((np.log(ratios(scale)[ok]) - np.log(measured[ok])) ** 2).sum())

    scale, least = _scale_on_grid(error)
    best_ratios = ratios(scale)
    scaled = dataclasses.replace(cal, capture_scale_db=scale,
                                 capture_mixed_scale_db=None, capture_cost={})
    mix_cases = [_ring_case(r, cal, mac) for r in mix]
    out = {"model": "1 - exp(-margin_db / scale_db)", "scale_db": scale,
           "threshold_db": round(cal.min_rx_dbm - ns3_noise_dbm(mac.channel_width_mhz * 1e6), 4),
           "fit": {"measured_ratio": [round(float(v), 4) for v in measured],
                   "predicted_ratio": [round(float(v), 4) for v in best_ratios],
                   "delta_db": [r["delta_db"] for r in rows],
                   "stations": [r["stations"] for r in rows],
                   "rms_log_error": round(float(np.sqrt(least / ok.sum())), 4)}}
    if mix:
        mixed, mix_fit = fit_mixed_scale(mix, mix_cases, scaled)
        scaled = dataclasses.replace(scaled, capture_mixed_scale_db=mixed)
        out["mixed_scale_db"] = mixed
        out["fit"]["mix"] = mix_fit
    out["cost"] = fit_capture_cost(rows + mix, cases + mix_cases, scaled)
    return out


def _mix_group_errors(rows: list[dict[str, Any]], cases: list[tuple], cal: Calibration
                      ) -> np.ndarray:
    """Per group of stations at one SNR (one MCS) of every mix run: log of the
    predicted over the measured share (the group's mean throughput over the run's)."""
    import dataclasses

    out = []
    for r, (model, ids, snr, dem) in zip(rows, cases):
        thr = dataclasses.replace(model, calibration=cal).predict(snr, dem).throughput_mbps[0]
        meas = np.array([float(r["per_station_mbps"][k]) for k in ids])
        if not (meas.mean() > 0 and thr.mean() > 0):
            continue
        key = np.round(np.asarray(snr, float)[0], 3)
        for q in np.unique(key):
            sel = key == q
            if meas[sel].mean() > 0 and thr[sel].mean() > 0:
                out.append(np.log(thr[sel].mean() / thr.mean())
                           - np.log(meas[sel].mean() / meas.mean()))
    return np.array(out)


def fit_mixed_scale(rows: list[dict[str, Any]], cases: list[tuple], cal: Calibration
                    ) -> tuple[float, dict[str, Any]]:
    """The capture scale (dB, 0.5-30 to 0.1 dB) between stations at different MCS,
    from the mix runs: the one whose predicted share of each MCS group (its mean
    throughput over the run's) matches the measured one best (log least squares),
    with ``cal``'s one-MCS scale for pairs at the same MCS.  ns-3's stronger, faster
    stations win more of their collisions with slower ones than the one-MCS rings'
    scale predicts."""
    import dataclasses

    def error(scale: float) -> float:
        e = _mix_group_errors(rows, cases, dataclasses.replace(cal, capture_mixed_scale_db=scale))
        return float((e ** 2).mean()) if len(e) else float("inf")

    best, least = _scale_on_grid(error)
    one = _mix_group_errors(rows, cases, dataclasses.replace(cal, capture_mixed_scale_db=None))
    return best, {"groups": int(len(one)),
                  "rms_log_error": round(float(np.sqrt(least)), 4),
                  "rms_log_error_at_scale_db": round(float(np.sqrt((one ** 2).mean())), 4)}


def _scale_on_grid(error: Callable[[float], float]) -> tuple[float, float]:
    """The capture scale (dB) of least ``error`` between 0.5 and 30 dB, and that
    error: every 1 dB, then every 0.1 dB within 1 dB of the best (the error is
    smooth in the scale; a full 0.1 dB grid gives the same on the shipped runs)."""
    coarse = min(np.round(np.arange(5, 301, 10) / 10.0, 1), key=error)
    grid = np.round(np.arange(max(5, round(coarse * 10) - 10),
                              min(300, round(coarse * 10) + 10) + 1) / 10.0, 1)
    err = np.array([error(float(q)) for q in grid])
    best = int(np.argmin(err))
    return float(grid[best]), float(err[best])


#: The grid of the capture cost's ramp: where it starts (dB of SNR gap) and its width;
#: and the overlap of a pair's two accesses (the shorter over the longer) from which
#: the cost sets in and where it is full, or no such condition (the first entry).
COST_FROM_DB = np.round(np.arange(2.0, 12.01, 0.5), 2)
COST_WIDTH_DB = np.round(np.arange(0.5, 10.01, 0.5), 2)
COST_OVERLAP = list(dict.fromkeys([(0.0, 0.0)] + [(round(a, 2), round(min(a + w, 1.0), 2))
                                                  for a in np.arange(0.2, 0.91, 0.05)
                                                  for w in np.arange(0.05, 0.61, 0.05)]))


def _pairs(cases: list[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every station pair of every case: its SNR gap, its overlap (the shorter full
    access over the longer), the case it belongs to; and each case's N / pairs
    (large_gap_load's normalisation)."""
    from optimizer.airtime import link_mcs
    gaps, overlap, owner, norm = [], [], [], []
    for i, (model, _, snr, _) in enumerate(cases):
        s = np.asarray(snr, float)[0]
        t = model.table.full_us[np.maximum(link_mcs(s), 0)]
        iu = np.triu_indices(len(s), 1)
        gaps.append(np.abs(s[iu[0]] - s[iu[1]]))
        overlap.append(access_overlap(t[iu[0]], t[iu[1]]))
        owner.append(np.full(len(iu[0]), i))
        norm.append(len(s) / max(len(iu[0]), 1))
    return (np.concatenate(gaps), np.concatenate(overlap), np.concatenate(owner),
            np.array(norm))


def fit_capture_cost(rows: list[dict[str, Any]], cases: list[tuple], cal: Calibration
                     ) -> dict[str, Any]:
    """The ring runs' totals: ns-3 carries less in all where stations at one MCS lie
    8-14 dB apart in SNR (the capture runs), though the model's capture (scale
    already fitted) predicts about the same total at every gap, and loses nothing
    of the kind where one station's A-MPDU lasts three times the other's (the mix
    runs: MCS 9 with 3, 8 with 3, 7 with 2, 6 with 2).  Fitted: the gap ramp of
    :func:`optimizer.dcf.large_gap_load` (start and width on a 0.5 dB grid), its
    overlap ramp (or none), and the loss per unit of that load (least squares of
    log measured / predicted totals; closed form per shape, >= 0).  ``cases``:
    (model, station ids, SNRs (1, n), demands) per row, as in fit_capture."""
    import dataclasses

    measured = np.array([sum(r["per_station_mbps"].values()) for r in rows], float)
    base = np.array([dataclasses.replace(m, calibration=cal).predict(snr, dem)
                     .throughput_mbps[0].sum() for m, _, snr, dem in cases])
    ok = (measured > 0) & (base > 0)
    y = np.log(measured[ok] / base[ok])                  # = -rate x load where the model holds
    gaps, overlap, owner, norm = _pairs([c for c, good in zip(cases, ok) if good])
    ramps = [(lo, lo + w) for lo in COST_FROM_DB for w in COST_WIDTH_DB]
    lo, hi = (np.array(v)[:, None] for v in zip(*ramps))
    of, ofull = (np.array(v)[:, None] for v in zip(*COST_OVERLAP))
    up = ramp(gaps[None, :], lo, hi)                                       # (R, P)
    same = np.where(ofull > of, ramp(overlap[None, :], of, ofull), 1.0)    # (O, P)
    # load[r, o, case] = norm[case] x sum over the case's pairs of up[r] x same[o]
    load = np.stack([up[:, owner == i] @ same[:, owner == i].T for i in range(len(y))],
                    axis=-1) * norm[None, None, :]
    ll = (load * load).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(ll > 0, np.maximum(0.0, -(load @ y) / ll), 0.0)
    err = ((y[None, None, :] + rate[..., None] * load) ** 2).mean(axis=-1)
    # the first best in grid order (no overlap condition first, the earliest ramp first)
    r_best, o_best = np.unravel_index(int(np.argmin(err + 1e-12 * np.arange(err.size)
                                                    .reshape(err.shape))), err.shape)
    e = float(err[r_best, o_best])
    cost = {"per_load": round(float(rate[r_best, o_best]), 5),
            "from_db": float(ramps[r_best][0]), "full_db": float(ramps[r_best][1])}
    if o_best > 0:
        cost.update(overlap_from=float(COST_OVERLAP[o_best][0]),
                    overlap_full=float(COST_OVERLAP[o_best][1]))
    with_cost = dataclasses.replace(cal, capture_cost=cost)
    pred = np.array([dataclasses.replace(m, calibration=with_cost).predict(snr, dem)
                     .throughput_mbps[0].sum() for m, _, snr, dem in cases])
    kinds = [r.get("kind", "capture") for r in rows]
    return {"model": "each access costs exp(per_load x N x share of pairs far apart) times "
                     "its airtime (a pair weighs 0 below a gap of from_db, 1 from full_db, "
                     "times 0 below an overlap of its accesses of overlap_from, 1 from "
                     "overlap_full, where given)",
            **cost,
            "fit": {"kind": kinds,
                    "measured_mbps": [round(float(v), 2) for v in measured],
                    "predicted_mbps": [round(float(v), 2) for v in pred],
                    "without_cost_mbps": [round(float(v), 2) for v in base],
                    "rms_log_error": round(float(np.sqrt(e)), 4),
                    "rms_log_error_without": round(float(np.sqrt((y ** 2).mean())), 4)}}


def _run_all(planned, jobs, log, what: str) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    labels = {k: lab for k, _, lab in planned}
    ex = LocalExecutor(jobs)
    log(f"calibrate: {len(planned)} ns-3 {what} runs on {ex.jobs} cores")
    results = []
    for done, (key, result, error, seconds) in enumerate(
            ex.run([(k, s) for k, s, _ in planned], timeout=900), start=1):
        if error is not None:
            raise RuntimeError(f"calibration run {key} failed: {error['message']}")
        results.append((labels[key], result))
        log(f"  [{done}/{len(planned)}] {key}: "
            f"{result['aggregate']['throughput_mbps']:.1f} Mbit/s in {seconds:.1f} s")
    results.sort(key=lambda r: json.dumps(r[0], sort_keys=True))
    return results


def _open_table(path: Path) -> tuple[dict[str, Any], Calibration, MacConfig]:
    """An existing table: its document, validated, and the MAC it was made for."""
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    cal = calibration_from_dict(doc, str(path))
    mac = MacConfig(**{k: v for k, v in (doc.get("mac") or {}).items()
                       if k in MacConfig.__dataclass_fields__})
    return doc, cal, mac


def add_capture(path: Path, out: Path | None = None, jobs: int | None = None,
                warmup: float = 1.0, log: Callable[[str], None] = print) -> Calibration:
    """Run the capture and mix runs on ns-3 and add them and their fit to an existing
    table (written to ``out``, default ``path``, atomically)."""
    doc, cal, mac = _open_table(path)
    rows = _measure_capture(mac, warmup, jobs, log)
    capture = fit_capture(rows, cal, mac)
    doc["runs"] = [r for r in doc.get("runs") or [] if r.get("kind") not in ("capture", "mix")
                   ] + rows
    doc["capture"] = capture
    return _write_table(doc, Path(out or path), log,
                        f"{_scale_text(capture)}, cost {_cost_text(capture)} "
                        f"(measured strong/weak "
                        f"ratios {capture['fit']['measured_ratio']}, predicted "
                        f"{capture['fit']['predicted_ratio']})")


def _measure_capture(mac: MacConfig, warmup: float, jobs: int | None,
                     log: Callable[[str], None]) -> list[dict[str, Any]]:
    """Run the capture and mix runs on ns-3; their stored rows (with their scenes)."""
    return measure_rings(plan_capture_runs(mac, warmup) + plan_mix_runs(mac, warmup), jobs, log,
                         f"capture and mix ({CAPTURE_DURATION_S:g} s)")


def measure_rings(planned, jobs: int | None, log: Callable[[str], None], what: str
                  ) -> list[dict[str, Any]]:
    """Run planned ring runs (capture or mix) on ns-3; their stored rows, each with its
    scene and per-station throughputs (:func:`capture_rows`), so that a re-fit needs
    no simulator."""
    scenes = {json.dumps(lab, sort_keys=True): s["scene"] for _, s, lab in planned}
    results = _run_all(planned, jobs, log, what)
    return capture_rows([(lab, res, scenes[json.dumps(lab, sort_keys=True)])
                         for lab, res in results])


def _write_table(doc: dict[str, Any], target: Path, log: Callable[[str], None],
                 what: str) -> Calibration:
    """Write a table atomically, say what changed, and return it validated."""
    write_json_atomic(target, doc)
    log(f"{target}: {what}")
    return calibration_from_dict(doc, str(target))


def fit(results: list[tuple[dict[str, Any], dict[str, Any]]], mac: MacConfig,
        queues: Queues) -> dict[str, Any]:
    """The calibration constants from (labels, result) pairs; see the module docstring."""
    tab = AccessTable.build(mac)
    per_n: dict[int, list[float]] = {}
    access: dict[int, list[float]] = {}
    starts: list[float] = []
    served_rx, unserved_rx = [], []
    rows = []
    for labels, res in results:
        if labels["kind"] == "threshold":
            got = res["ues"][0]["throughput_mbps"] > 0.5 * 5.0
            (served_rx if got else unserved_rx).append(labels["rx_dbm"])
            rows.append({**labels, "served": got,
                         "rx_power_dbm": res["ues"][0].get("rx_power_dbm")})
            continue
        m, n = labels["mcs"], labels["stations"]
        thr = np.array([u["throughput_mbps"] for u in res["ues"]], float)
        used = [u.get("mcs") for u in res["ues"]]
        per_station = float(thr.mean())
        # a round of n accesses, each (full A-MPDU + x), carries n * bits_full:
        # the total is bits_full / (full + x) whatever n
        x = float(tab.bits_full[m] / max(float(thr.sum()), 1e-9) - tab.full_us[m])
        per_n.setdefault(n, []).append(x)
        access.setdefault(n, []).append(float(tab.full_us[m]))
        delays = [u.get("mean_delay_ms") for u in res["ues"]]
        offered = float(res["ues"][0]["offered_mbps"])
        if all(dl is not None for dl in delays) and per_station > 0:
            t0 = _queue_start(offered, per_station, float(np.mean(delays)) / 1e3, mac, queues)
            if t0 is not None:
                starts.append(t0)
        rows.append({**labels, "throughput_mbps": round(float(thr.sum()), 4),
                     "per_station_mbps": [round(float(v), 4) for v in thr],
                     "mcs_used": used, "overhead_us": round(x, 3),
                     "mean_delay_ms": delays})
    if not served_rx or not unserved_rx:
        raise RuntimeError("calibration: the served-threshold probes were all served or all "
                           f"unserved (served at {served_rx}, not at {unserved_rx})")
    expected = expected_threshold_dbm(ns3_noise_dbm(mac.channel_width_mhz * 1e6))
    if max(unserved_rx) < expected <= min(served_rx):
        threshold, how = expected, "expected floor, bracketed by the probes"
    else:
        threshold, how = (min(served_rx) + max(unserved_rx)) / 2.0, (
            f"midpoint of the probes: the expected floor {expected:.4f} dBm is outside them")
    dcf = dcf_fit_of_runs(rows, mac)
    contention = {}
    for n, xs in sorted(per_n.items()):
        t = np.array(access[n], float)
        slope, base = np.polyfit(t, np.array(xs, float), 1) if len(xs) >= 2 else (0.0, xs[0])
        contention[n] = (float(base), float(slope))
    return {"contention": contention, "dcf": dcf,
            "queue_start_s": float(np.median(starts)) if starts else 0.15,
            "min_rx_dbm": threshold, "runs": rows,
            "fit": {"overhead_us_per_mcs": {str(n): [round(v, 3) for v in xs]
                                            for n, xs in sorted(per_n.items())},
                    "access_us_per_mcs": {str(n): [round(v, 3) for v in xs]
                                          for n, xs in sorted(access.items())},
                    "queue_start_estimates_s": [round(s, 4) for s in starts],
                    "served_rx_dbm": sorted(served_rx), "unserved_rx_dbm": sorted(unserved_rx),
                    "served_threshold": how}}


def dcf_fit_of_runs(rows: list[dict[str, Any]], mac: MacConfig):
    """Bianchi's contention scales fitted to the saturation rows of a calibration
    (each with ``stations``, ``mcs`` and the aggregate ``throughput_mbps``)."""
    tab = AccessTable.build(mac)
    sat = [r for r in rows if r.get("kind") == "saturation" and r.get("throughput_mbps", 0) > 0]
    if len(sat) < 3:
        raise RuntimeError(f"calibration: {len(sat)} saturation runs carried traffic; "
                           "at least 3 are needed to fit the contention model")
    n = np.array([r["stations"] for r in sat], float)
    m = np.array([r["mcs"] for r in sat], int)
    t = tab.full_us[m]
    x = tab.bits_full[m] / np.array([r["throughput_mbps"] for r in sat], float) - t
    return fit_dcf(n, t, x, mac.cw_min, mac.cw_max, mac.aifs_us, mac.slot_us)


def _scale_text(capture: dict[str, Any]) -> str:
    mixed = capture.get("mixed_scale_db")
    return (f"capture scale {capture['scale_db']:.1f} dB"
            + (f" ({mixed:.1f} dB between MCS)" if mixed is not None else ""))


def _cost_text(capture: dict[str, Any]) -> str:
    c = capture.get("cost") or {}
    return (f"{c.get('per_load', 0):.4f} per unit of load, pairs {c.get('from_db', 0):g}-"
            f"{c.get('full_db', 0):g} dB apart")


def refit(path: Path, out: Path | None = None, log: Callable[[str], None] = print) -> Calibration:
    """Re-fit the contention model of an existing table from the runs it stores (no
    ns-3 run): for a table made before the model had a ``dcf`` fit, or after a
    change of the fit.  Writes ``out`` (default: ``path``) atomically."""
    doc, _, mac = _open_table(path)
    dcf = dcf_fit_of_runs(doc.get("runs") or [], mac)
    doc["dcf"] = dcf.to_dict()
    of = ["dcf"]
    if any(r.get("kind") == "capture" for r in doc.get("runs") or []):
        cal = calibration_from_dict(doc, str(path))
        doc["capture"] = fit_capture(doc["runs"], cal, mac)
        of.append("capture")
    doc["refit"] = {"made": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
                    "of": "+".join(of), "source": "./vtopa calibrate --refit"}
    extra = (f"; {_scale_text(doc['capture'])}, cost "
             f"{_cost_text(doc['capture'])}" if "capture" in of else "")
    return _write_table(doc, Path(out or path), log,
                        f"contention re-fitted from {len(doc.get('runs') or [])} stored runs: "
                        f"idle x{dcf.idle_scale:.3f}, collisions x{dcf.collision_scale:.3f} "
                        f"{dcf.collision_extra_us:+.1f} us{extra}")


def calibrate(out: Path, mac: MacConfig | None = None, duration: float = 2.0,
              warmup: float = 1.0, jobs: int | None = None,
              log: Callable[[str], None] = print) -> Calibration:
    """Run the calibration on ns-3 and write the table to ``out``."""
    mac = mac or MacConfig()
    planned = plan_runs(mac, duration, warmup)
    results = _run_all(planned, jobs, log, f"saturation and threshold ({duration:g} s)")
    rows = _measure_capture(mac, warmup, jobs, log)
    queues = Queues(warmup_s=warmup, duration_s=duration)
    constants = fit(results, mac, queues)
    doc = {"format": CALIBRATION_FORMAT,
           "source": "./vtopa calibrate",
           "made": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
           "simulator": simulator_identity(),
           "radio": radio_signature(mac),
           "mac": mac.describe(),
           "settings": {"duration_s": duration, "warmup_s": warmup, "stations": list(STATIONS),
                        "mcs": list(MCS), "uav_z_m": UAV_Z, "ue_z_m": UE_Z},
           "contention": {str(n): {"base_us": round(a, 3), "per_ppdu": round(b, 5)}
                          for n, (a, b) in constants["contention"].items()},
           "dcf": constants["dcf"].to_dict(),
           "queue_start_s": round(constants["queue_start_s"], 4),
           "min_rx_dbm": round(constants["min_rx_dbm"], 4),
           "fit": constants["fit"], "runs": constants["runs"]}
    doc["capture"] = fit_capture(rows, calibration_from_dict(doc, str(out)), mac)
    doc["runs"] += rows
    write_json_atomic(out, doc)
    cal = calibration_from_dict(doc, str(out))
    log(f"calibration written to {out}: contention overhead per access "
        + ", ".join(f"N={n}: {a:.0f} us + {b:.3f} x PPDU"
                    for n, (a, b) in sorted(cal.contention.items()))
        + f"; queues start at {cal.queue_start_s:.3f} s; served above {cal.min_rx_dbm:.2f} dBm"
        + f"; {_scale_text(cal.capture)}, cost {_cost_text(cal.capture)}")
    return cal


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="./vtopa calibrate",
        description="Measure the airtime model's constants (contention overhead per number of "
                    "stations, queue start, served threshold, capture scale) on ns-3 with "
                    "synthetic saturation runs, and write them as a calibration table.")
    ap.add_argument("-o", "--out", type=Path, default=None,
                    help=f"where to write the table (default {DEFAULT_CALIBRATION})")
    ap.add_argument("--width", type=int, choices=(20, 40, 80, 160), default=160,
                    help="channel width in MHz (default 160)")
    ap.add_argument("--gi", type=int, choices=(400, 800), default=800,
                    help="guard interval in ns (default 800)")
    ap.add_argument("--duration", type=float, default=2.0,
                    help="simulated seconds per run, warm-up included (default 2)")
    ap.add_argument("--warmup", type=float, default=1.0, help="warm-up seconds (default 1)")
    ap.add_argument("-j", "--jobs", type=int, default=None, help="parallel runs (default: all cores)")
    ap.add_argument("--refit", type=Path, default=None, metavar="TABLE",
                    help="re-fit the contention model of an existing table from its stored "
                         "runs, without running ns-3 (writes --out if given, else TABLE)")
    ap.add_argument("--capture", type=Path, default=None, metavar="TABLE",
                    help="run only the capture and mix runs ("
                         f"{len(CAPTURE_STATIONS) * len(CAPTURE_DELTAS_DB) * len(CAPTURE_RUNS)}"
                         f" + {len(MIX_SETS) * len(MIX_RUNS)} ns-3 runs of "
                         f"{CAPTURE_DURATION_S:g} s) and add them and the fitted capture "
                         "scale and cost to an existing table (writes --out if given, else "
                         "TABLE)")
    args = ap.parse_args(argv)
    if args.capture is not None:
        try:
            add_capture(args.capture, args.out, args.jobs)
        except (OSError, ValueError, RuntimeError) as exc:
            print(f"error: {args.capture}: {exc}", file=sys.stderr)
            return 2
        return 0
    if args.refit is not None:
        try:
            refit(args.refit, args.out)
        except (OSError, ValueError, RuntimeError) as exc:
            print(f"error: {args.refit}: {exc}", file=sys.stderr)
            return 2
        return 0
    if not 0 <= args.warmup < args.duration <= 60:
        print("error: --warmup and --duration: need 0 <= warmup < duration <= 60", file=sys.stderr)
        return 2
    try:
        calibrate(args.out or DEFAULT_CALIBRATION, MacConfig(channel_width_mhz=args.width, guard_interval_ns=args.gi),
                  args.duration, args.warmup, args.jobs)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

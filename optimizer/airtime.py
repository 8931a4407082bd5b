"""The airtime model: what ns-3 delivers when the UEs share one 802.11ac channel.

The paper's fitness gives every link its own Shannon capacity.  In ns-3 the
UEs contend for one channel under DCF, each at the MCS its SNR allows, so
the model that predicts the simulator is an airtime model:

1. **Links** as ns-3 computes them: ITU-R P.1411 loss (:class:`ItuModel`),
   the UE transmitting, noise k T W times the noise figure with ns-3's own
   constants (k = 1.3803e-23 J/K, T = 290 K, RxNoiseFigure 7 dB):
   -84.935 dBm at 160 MHz (the textbook -174 dBm/Hz is 0.024 dB lower, enough
   to put a link on the wrong side of an MCS threshold).
2. **Served**: ns-3's ``ThresholdPreambleDetectionModel`` drops every frame
   below -82 dBm or below 4 dB of SNR over the PPDU's width (at 160 MHz the
   SNR rule binds: -80.935 dBm).  A UE below it never gets an ARP reply or a
   BlockAck through, so it sends nothing; the calibration measures this
   threshold.
3. **MCS**: the fastest whose IdealWifiManager threshold the SNR meets
   (:data:`optimizer.mcs.SNR_REQ_DB`); below MCS 0's threshold, MCS 0.  At
   160 MHz only SNRs of 4.0-4.5 dB are served at MCS 0.
4. **One access** of a station: AIFS, backoff and collisions (the
   contention overhead ``x_N = a_N + b_N T`` for N contending stations whose
   accesses last T, calibrated on ns-3: a collision wastes about one PPDU),
   then an A-MPDU (:mod:`optimizer.mac80211ac`), SIFS and the BlockAck.
5. **DCF sharing** (water-filling): every backlogged station wins the same
   number of accesses per second, lambda.  A saturated station sends a
   full A-MPDU per access and gets lambda * bits_full; an unsaturated one
   gets its demand, in A-MPDUs as large as the packets that arrived since
   its last access.  lambda fills the channel's airtime.  Stations with
   more bits per access (a higher MCS) get more throughput only up to the
   A-MPDU limit: beyond it, every saturated station gets the same bytes per
   access, and a slow station slows all the others (the 802.11
   performance anomaly).  Equal only among stations at similar SNRs: ns-3
   locks onto the stronger of two colliding preambles, so a station whose
   SINR over a contender clears the 4 dB preamble rule survives a share of
   those collisions that grows with the margin (calibrated), keeps its
   contention window and wins more accesses
   (:meth:`AirtimeModel.access_weights`).
6. **Delay**: an unsaturated station waits for its turn (an M/G/1 queue of
   single-packet accesses while the channel is lightly used, half a DCF
   cycle once it is busy).  A saturated station's queues (traffic-control
   FqCoDel 10 240 packets, Wi-Fi MAC queue 500 packets / 500 ms) grow by
   (offered - carried) for the whole run, so its delay over the
   measurement window is the mean of that build-up: it depends on the
   queue sizes and the run length, not on the position.

The constants that are not in the standard (the contention overhead per
number of stations, when the queues start, the served threshold) come from
ns-3 itself: ``./vtopa calibrate`` runs single- and multi-station saturation
runs and writes :data:`DEFAULT_CALIBRATION`; no constant is fitted to an
evaluation campaign.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from . import mcs as mcs_table
from .dcf import (DcfFit, capture_access_weights, capture_margin_db, dcf_from_dict,
                  large_gap_load, mean_pairwise_max, survival_share)
from .links import ItuModel, Radio
from .mac80211ac import AccessTable, MacConfig
from .service import SERVED_SHARE, jain_index  # noqa: F401  (re-exported: older imports)

CALIBRATION_FORMAT = "vtopa-airtime-calibration/1"
#: The calibration shipped with the project (made by ``./vtopa calibrate``).
DEFAULT_CALIBRATION = Path(__file__).resolve().parent / "data" / "airtime-calibration.json"
#: ns-3's default receiver noise figure (dB).
NS3_NOISE_FIGURE_DB = 7.0
#: Boltzmann's constant as ns-3.37 writes it (``InterferenceHelper::CalculateSnr``), J/K.
NS3_BOLTZMANN = 1.3803e-23
#: The noise temperature ns-3 uses (K).
NS3_NOISE_TEMPERATURE_K = 290.0


class CalibrationError(ValueError):
    """The calibration table is missing, malformed, or made for another radio."""


def ns3_noise_dbm(bandwidth_hz: float, noise_figure_db: float = NS3_NOISE_FIGURE_DB) -> float:
    """ns-3's noise floor (dBm): k T W times the noise figure, with ns-3's own constants.

    ``InterferenceHelper::CalculateSnr`` uses k = 1.3803e-23 and T = 290 K: -173.976
    dBm/Hz, not the textbook -174.  The 0.024 dB matters: optimised positions sit on
    MCS thresholds, and with -174 the model put 1.3 % of UE-positions one MCS too high.
    """
    kt_mw_per_hz = NS3_BOLTZMANN * NS3_NOISE_TEMPERATURE_K * 1e3
    return 10.0 * math.log10(kt_mw_per_hz * bandwidth_hz) + noise_figure_db


@dataclass(frozen=True)
class Queues:
    """The queue sizes of the run and its measurement window (the run spec's defaults)."""

    tc_queue_max_packets: int = 10240
    mac_queue_max_packets: int = 500
    mac_queue_max_delay_ms: float = 500.0
    warmup_s: float = 1.0
    duration_s: float = 5.0


@dataclass(frozen=True)
class Calibration:
    """Constants measured on ns-3 by ``./vtopa calibrate``, and what they were made for.

    contention : {N: (base_us, per_ppdu)}: the contention overhead of one access with
    N contending stations is base_us + per_ppdu x (the PPDU + SIFS + BlockAck airtime),
    idle backoff plus collisions, which waste about one PPDU each.
    dcf : Bianchi's contention with three scales fitted to the same runs
    (:class:`optimizer.dcf.DcfFit`); when present the model uses it, because it
    holds for every N and for stations at different MCS (a collision lasts as long
    as the longer transmission), where the per-N table is measured only for N
    identical stations and extrapolated beyond its largest N.
    capture_scale_db : how fast a station's survival of collisions with a weaker
    contender grows with the margin of its SINR over the preamble threshold
    (:func:`optimizer.dcf.survival_share`: 1 - exp(-margin / scale)), measured by the
    calibration's capture runs (two groups of stations 2-14 dB apart, all at MCS 9);
    0 (no capture) for a table made without them.
    capture_mixed_scale_db : the same for a pair of stations at different MCS, whose
    PPDUs differ in length (measured by the mix runs, where the stronger, faster
    station wins more than the one-MCS rings predict: 1.65 against 1.31 for four
    MCS 9 among four MCS 7 at scale_db); None: ``capture_scale_db`` for every pair
    (a table made before the mix runs set it).
    capture_cost : {per_load, from_db, full_db}: the airtime ns-3 loses where contenders
    lie far apart in SNR (the capture runs' totals fall by 8-26 % at a 10 dB gap
    while capture alone predicts none); :meth:`AirtimeModel.capture_cost_us`.  {}
    (no cost) for a table made without it.
    """

    contention: dict[int, tuple[float, float]]
    queue_start_s: float
    min_rx_dbm: float
    radio: dict[str, Any]
    simulator: dict[str, Any]
    source: str = ""
    runs: list[dict[str, Any]] = field(default_factory=list)
    fit: dict[str, Any] = field(default_factory=dict)
    dcf: DcfFit | None = None
    capture_scale_db: float = 0.0
    capture_mixed_scale_db: float | None = None
    capture: dict[str, Any] = field(default_factory=dict)
    capture_cost: dict[str, float] = field(default_factory=dict)

    def overhead(self, n: np.ndarray, access_us: np.ndarray,
                 collision_us: np.ndarray | None = None) -> np.ndarray:
        """Contention overhead per access (us) for n contending stations whose accesses
        last ``access_us`` on average and whose collisions last ``collision_us``
        (default: access_us).  With a ``dcf`` fit: Bianchi's model; without: the
        per-N coefficients, linear between station counts and continued along the
        last two beyond the largest (broadcast n and access_us)."""
        if self.dcf is not None:
            return self.dcf.overhead_us(n, access_us if collision_us is None else collision_us)
        ns = np.array(sorted(self.contention), float)
        coef = np.array([self.contention[int(k)] for k in ns])          # (K, 2)
        n = np.maximum(np.asarray(n, float), ns[0])
        out = []
        for c in (coef[:, 0], coef[:, 1]):
            v = np.interp(n, ns, c)
            if len(ns) >= 2:
                slope = (c[-1] - c[-2]) / (ns[-1] - ns[-2])
                v = np.where(n > ns[-1], c[-1] + slope * (n - ns[-1]), v)
            out.append(v)
        return np.maximum(out[0] + np.maximum(out[1], 0.0) * np.asarray(access_us, float), 0.0)

    def describe(self) -> dict[str, Any]:
        d = {"source": self.source, "simulator": self.simulator, "radio": self.radio,
             "contention": {str(k): {"base_us": round(a, 3), "per_ppdu": round(b, 5)}
                            for k, (a, b) in sorted(self.contention.items())},
             "queue_start_s": self.queue_start_s, "min_rx_dbm": self.min_rx_dbm}
        if self.dcf is not None:
            d["dcf"] = self.dcf.to_dict()
        if self.capture:
            d["capture"] = self.capture
        return d

    def to_dict(self) -> dict[str, Any]:
        d = {"format": CALIBRATION_FORMAT}
        d.update(self.describe())
        d["fit"] = self.fit
        d["runs"] = self.runs
        return d


#: The radio fields a calibration must share with the model that uses it.
RADIO_KEYS = ("standard", "channel_width_mhz", "guard_interval_ns", "packet_size_bytes",
              "station_manager")


def calibration_from_dict(doc: Any, source: str = "<calibration>") -> Calibration:
    """Validate a ``vtopa-airtime-calibration/1`` document."""
    def bad(field_name: str, problem: str) -> CalibrationError:
        return CalibrationError(f"{source}: {field_name}: {problem}; re-make it with "
                                "./vtopa calibrate")

    if not isinstance(doc, dict) or doc.get("format") != CALIBRATION_FORMAT:
        raise bad("format", f"expected {CALIBRATION_FORMAT!r}")
    try:
        contention = {int(k): (float(v["base_us"]), float(v["per_ppdu"]))
                      for k, v in doc["contention"].items()}
    except (KeyError, AttributeError, TypeError, ValueError):
        raise bad("contention", "expected {stations: {base_us, per_ppdu}}") from None
    if not contention or any(k < 1 or not all(math.isfinite(x) for x in v)
                             for k, v in contention.items()):
        raise bad("contention", "expected station counts >= 1 and finite coefficients")
    for key in ("queue_start_s", "min_rx_dbm"):
        v = doc.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise bad(key, "expected a finite number")
    radio = doc.get("radio")
    if not isinstance(radio, dict) or any(k not in radio for k in RADIO_KEYS):
        raise bad("radio", f"expected an object with {', '.join(RADIO_KEYS)}")
    dcf = None
    if doc.get("dcf") is not None:
        try:
            dcf = dcf_from_dict(doc["dcf"])
        except (KeyError, AttributeError, TypeError, ValueError) as exc:
            raise bad("dcf", f"expected {{model: bianchi, idle_scale, collision_scale, "
                             f"collision_extra_us}} ({exc})") from None
    capture = doc.get("capture")
    scale = 0.0
    if capture is not None:
        v = capture.get("scale_db") if isinstance(capture, dict) else None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v < math.inf:
            raise bad("capture", "expected {scale_db: a positive number of dB, ...}")
        scale = float(v)
    mixed = None
    if isinstance(capture, dict) and capture.get("mixed_scale_db") is not None:
        v = capture["mixed_scale_db"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < v < math.inf:
            raise bad("capture.mixed_scale_db", "expected a positive number of dB (or leave "
                                                "it out: scale_db for every pair)")
        mixed = float(v)
    cost = _capture_cost_of(capture, bad)
    return Calibration(dcf=dcf, capture_scale_db=scale, capture_mixed_scale_db=mixed,
                       capture=dict(capture or {}),
                       capture_cost=cost,
                       contention=contention, queue_start_s=float(doc["queue_start_s"]),
                       min_rx_dbm=float(doc["min_rx_dbm"]), radio=dict(radio),
                       simulator=dict(doc.get("simulator") or {}), source=str(source),
                       runs=list(doc.get("runs") or []), fit=dict(doc.get("fit") or {}))


def _capture_cost_of(capture: Any, bad: Callable[[str, str], Exception]) -> dict[str, float]:
    """``capture.cost`` validated ({} for a table made before it): per_load >= 0,
    0 <= from_db < full_db, and optionally 0 <= overlap_from < overlap_full <= 1 (the
    two accesses' overlap from which the cost sets in), all finite."""
    if not isinstance(capture, dict) or capture.get("cost") is None:
        return {}
    c = capture["cost"]
    keys = ("per_load", "from_db", "full_db")
    overlap = ("overlap_from", "overlap_full")
    has_overlap = isinstance(c, dict) and any(c.get(k) is not None for k in overlap)
    keys += overlap if has_overlap else ()
    vals = [c.get(k) if isinstance(c, dict) else None for k in keys]
    if (any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
            for v in vals) or vals[0] < 0 or not 0 <= vals[1] < vals[2]
            or (has_overlap and not 0 <= vals[3] < vals[4] <= 1)):
        raise bad("capture.cost", "expected {per_load >= 0, from_db, full_db > from_db >= 0, "
                                  "optionally overlap_from and overlap_full with 0 <= "
                                  "overlap_from < overlap_full <= 1} (numbers)")
    return dict(zip(keys, (float(v) for v in vals)))


def load_calibration(path: str | Path | None = None) -> Calibration:
    """Read a calibration table (default: the shipped one)."""
    p = Path(path) if path is not None else DEFAULT_CALIBRATION
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CalibrationError(f"{p}: no airtime calibration; make it with ./vtopa calibrate "
                               "(a few minutes of ns-3 runs)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CalibrationError(f"{p}: unreadable airtime calibration ({exc}); re-make it with "
                               "./vtopa calibrate") from None
    return calibration_from_dict(doc, str(p))


def radio_signature(mac: MacConfig) -> dict[str, Any]:
    """The radio a model (or a calibration run) uses, in the calibration's terms."""
    return {"standard": "802.11ac", "channel_width_mhz": mac.channel_width_mhz,
            "guard_interval_ns": mac.guard_interval_ns, "packet_size_bytes": mac.packet_bytes,
            "station_manager": "ns3::IdealWifiManager"}


def check_calibration(cal: Calibration, mac: MacConfig,
                      simulator: dict[str, Any] | None = None) -> list[str]:
    """Refuse a table made for another radio; warnings (returned) for another simulator.

    ``simulator``: the current simulator's identity ({"ns3_version", "simulator_id"}),
    when known.  A different ns-3 version is refused; a different build of the
    project's ns-3 code only warns, because most changes (output fields, validation)
    leave the MAC's timing as it was: re-calibrate when in doubt.
    """
    want = radio_signature(mac)
    diff = [k for k in RADIO_KEYS if cal.radio.get(k) != want[k]]
    if diff:
        k = diff[0]
        raise CalibrationError(f"{cal.source}: radio.{k}: the calibration was made for "
                               f"{cal.radio.get(k)!r}, the model uses {want[k]!r}; run "
                               "./vtopa calibrate for this radio (--width, --gi) and pass "
                               "its file with --calibration")
    warnings = []
    if simulator:
        made = cal.simulator
        if made.get("ns3_version") and simulator.get("ns3_version") and \
                made["ns3_version"] != simulator["ns3_version"]:
            raise CalibrationError(f"{cal.source}: simulator.ns3_version: made with ns-3 "
                                   f"{made['ns3_version']}, this simulator is ns-3 "
                                   f"{simulator['ns3_version']}; run ./vtopa calibrate")
        if made.get("simulator_id") and simulator.get("simulator_id") and \
                made["simulator_id"] != simulator["simulator_id"]:
            warnings.append(f"{cal.source} was made with simulator build "
                            f"{made['simulator_id']}, this one is {simulator['simulator_id']}: "
                            "re-run ./vtopa calibrate if the MAC or PHY changed")
    return warnings


@dataclass
class AirtimePrediction:
    """What the airtime model predicts at m positions for n UEs.

    served, saturated : (m, n) bool; link_mcs : (m, n) int (-1 when not served);
    throughput_mbps, delay_ms : (m, n) (delay NaN when not served);
    access_rate_hz (m,): DCF accesses per second of each backlogged station;
    load (m,): the airtime the demands need with full A-MPDUs (> 1: saturated);
    contenders (m,) int: the stations contending (served, with a demand).
    """

    served: np.ndarray
    saturated: np.ndarray
    link_mcs: np.ndarray
    throughput_mbps: np.ndarray
    delay_ms: np.ndarray
    access_rate_hz: np.ndarray
    load: np.ndarray
    contenders: np.ndarray


def link_mcs(snr_db: np.ndarray) -> np.ndarray:
    """(..) int: the MCS IdealWifiManager picks for each SNR (MCS 0 below its threshold)."""
    thr = np.array(mcs_table.SNR_REQ_DB)
    return np.maximum(np.searchsorted(thr, np.asarray(snr_db, float) + 1e-9, side="right") - 1, 0)


def share_airtime(demand_mbps: np.ndarray, participate: np.ndarray, full_us: np.ndarray,
                  fixed_us: np.ndarray, bits_full: np.ndarray, us_per_bit: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """DCF water-filling at m positions for n stations (all arguments (m, n)).

    full_us : airtime of a full access (contention included); fixed_us : the part of
    an access that does not grow with its MPDUs (contention included); bits_full :
    payload bits of a full access; us_per_bit : airtime per payload bit.

    Returns throughput (m, n) Mbit/s, saturated (m, n) bool and lambda (m,) accesses
    per microsecond (the fill level: NaN where no station is saturated).
    Stations are made unsaturated in the order of demand / bits_full (the lambda at
    which each saturates); lambda grows with every one moved, so one pass suffices.
    """
    d = np.where(participate, demand_mbps, 0.0)
    ratio = np.where(participate, d / np.where(bits_full > 0, bits_full, 1.0), np.inf)
    order = np.argsort(ratio, axis=1, kind="stable")
    take = lambda a: np.take_along_axis(a, order, axis=1)  # noqa: E731
    part_s = take(participate)
    full_s = np.where(part_s, take(full_us), 0.0)
    fixed_s = np.where(part_s, take(fixed_us), 0.0)
    load_s = np.where(part_s, take(d) * take(us_per_bit), 0.0)
    ratio_s = take(ratio)
    m, n = d.shape
    zeros = np.zeros((m, 1))
    c_full = np.hstack([zeros, np.cumsum(full_s, axis=1)])
    c_fixed = np.hstack([zeros, np.cumsum(fixed_s, axis=1)])
    c_load = np.hstack([zeros, np.cumsum(load_s, axis=1)])
    denom = c_full[:, -1:] - c_full + c_fixed                       # (m, n + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.maximum(1.0 - c_load, 0.0) / denom
    n_part = part_s.sum(axis=1)
    # the first k whose k-th station (sorted) stays saturated at lambda_k
    ks = np.arange(n + 1)[None, :]
    stop = np.hstack([ratio_s >= lam[:, :n], np.ones((m, 1), bool)]) | (ks >= n_part[:, None])
    k_star = np.argmax(stop, axis=1)
    lam_star = lam[np.arange(m), k_star]
    sat_sorted = part_s & (np.arange(n)[None, :] >= k_star[:, None])
    any_sat = sat_sorted.any(axis=1)
    lam_star = np.where(any_sat, lam_star, np.nan)
    inv = np.argsort(order, axis=1)
    saturated = np.take_along_axis(sat_sorted, inv, axis=1)
    thr = np.where(saturated, lam_star[:, None] * bits_full, d)
    return np.where(participate, thr, 0.0), saturated, lam_star


def window_mean_delay_s(a_pps: np.ndarray, mu_pps: np.ndarray, q: Queues, start_s: float
                        ) -> np.ndarray:
    """Mean delay of the packets received in the window, for saturated stations.

    The backlog grows at a - mu from ``start_s`` (when the UEs' queues start to
    fill) until the queues are full; a packet received at t waited
    min((1 - mu/a) (t - start), cap) with FIFO service at mu, cap = the tc queue
    at mu plus the MAC queue at mu (at most its MaxDelay).  Averaged over
    t in [warm-up, end].
    """
    a = np.asarray(a_pps, float)
    mu = np.maximum(np.asarray(mu_pps, float), 1e-9)
    slope = np.clip(1.0 - mu / np.maximum(a, 1e-9), 0.0, 1.0)
    cap = q.tc_queue_max_packets / mu + np.minimum(q.mac_queue_max_packets / mu,
                                                   q.mac_queue_max_delay_ms / 1e3)
    t1, t2 = max(q.warmup_s, start_s), q.duration_s
    if t2 <= t1:
        return np.zeros_like(a)
    # integral of min(slope (t - s), cap) over [t1, t2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cap = np.where(slope > 0, start_s + cap / slope, np.inf)
    tc = np.clip(t_cap, t1, t2)
    lin = slope * ((tc - start_s) ** 2 - (t1 - start_s) ** 2) / 2.0
    flat = cap * (t2 - tc)
    return (lin + flat) / (t2 - q.warmup_s)


@dataclass(frozen=True)
class AirtimeModel(ItuModel):
    """ITU-R P.1411 links + ns-3's MAC: throughput and delay as ns-3 measures them."""

    name: str = "airtime"
    calibration: Calibration | None = None
    mac: MacConfig = field(default_factory=MacConfig)
    queues: Queues = field(default_factory=Queues)

    @classmethod
    def for_scene(cls, scene, radio: Radio | None = None, calibration: Calibration | None = None,
                  mac: MacConfig | None = None, queues: Queues | None = None) -> "AirtimeModel":
        mac = mac or MacConfig()
        if radio is None:
            radio = Radio(bandwidth_hz=mac.channel_width_mhz * 1e6,
                          noise_dbm=ns3_noise_dbm(mac.channel_width_mhz * 1e6))
        cal = calibration or load_calibration()
        check_calibration(cal, mac)
        base = ItuModel.for_scene(scene, radio)
        return cls(radio=radio, params=base.params, calibration=cal, mac=mac,
                   queues=queues or Queues())

    def __post_init__(self) -> None:
        object.__setattr__(self, "_table", AccessTable.build(self.mac))

    @property
    def table(self) -> AccessTable:
        """Per-MCS access airtimes of this radio (built once)."""
        return self._table

    def predict(self, snr_db: np.ndarray, demands_mbps: np.ndarray) -> AirtimePrediction:
        """Served set, MCS, throughput and delay at m positions; snr_db (m, n), demands (n,)."""
        cal = self.calibration
        snr = np.asarray(snr_db, float)
        d = np.broadcast_to(np.asarray(demands_mbps, float)[None, :], snr.shape)
        rx = snr + self.radio.noise_dbm
        served = (rx >= cal.min_rx_dbm - 1e-9) & (d > 0)
        mcs = np.where(served, link_mcs(snr), -1)
        mc = np.maximum(mcs, 0)
        tab = self.table
        n_cont = served.sum(axis=1)
        # collisions cost about the PPDUs on the channel: the contenders' mean full access
        # (per-N table), or the mean longer access of two contenders (Bianchi fit)
        mean_access = (np.where(served, tab.full_us[mc], 0.0).sum(axis=1)
                       / np.maximum(n_cont, 1))
        collision = mean_pairwise_max(tab.full_us[mc], served)
        x = cal.overhead(np.maximum(n_cont, 1), mean_access, collision)[:, None]
        x = x + self.capture_cost_us(snr, served, mean_access[:, None] + x, tab.full_us[mc])
        w = self.access_weights(snr, served, mcs)
        full = tab.full_us[mc] + x
        fixed = tab.fixed_us[mc] + x
        bits = tab.bits_full[mc]
        upb = tab.us_per_bit[mc]
        # a backlogged station wins w_i accesses for every one of the mean station
        thr, sat, lam = share_airtime(d, served, full * w, fixed * w, bits * w, upb)
        load = np.where(served, d * full / bits, 0.0).sum(axis=1)
        delay_ms = self._delay_ms(d, served, sat, thr, lam, mc, x, fixed, upb, tab)
        access_hz = np.where(np.isfinite(lam), lam * 1e6, np.nan)
        return AirtimePrediction(served=served, saturated=sat, link_mcs=mcs,
                                 throughput_mbps=thr, delay_ms=delay_ms,
                                 access_rate_hz=access_hz, load=load, contenders=n_cont)

    def access_weights(self, snr_db: np.ndarray, served: np.ndarray,
                       mcs: np.ndarray | None = None) -> np.ndarray:
        """(m, n) accesses each served station wins relative to the mean (1 without
        capture): stronger stations survive collisions with weaker ones (ns-3 locks onto
        the strongest preamble), keep their contention window and access more often.
        ``mcs`` (m, n): the stations' link MCS where the caller has them (``predict``;
        any value for stations outside ``served``), else looked up from the SNRs."""
        cal = self.calibration
        if cal.capture_scale_db <= 0:
            return np.ones(np.shape(served))
        threshold_db = cal.min_rx_dbm - self.radio.noise_dbm   # ns-3's preamble SNR rule
        scale = cal.capture_scale_db
        if cal.capture_mixed_scale_db is not None:
            mcs = link_mcs(snr_db) if mcs is None else np.asarray(mcs)
            scale = np.where(mcs[:, :, None] == mcs[:, None, :], scale,
                             cal.capture_mixed_scale_db)
        survive = survival_share(capture_margin_db(snr_db, served, threshold_db), scale)
        w = capture_access_weights(survive, served, self.mac.cw_min, self.mac.cw_max)
        return np.where(served, np.maximum(w, 1e-6), 1.0)

    def capture_cost_us(self, snr_db: np.ndarray, served: np.ndarray, access_us: np.ndarray,
                        full_us: np.ndarray) -> np.ndarray:
        """(m, 1) airtime (us) added to every access where the contenders (the served
        UEs) lie far apart in SNR with accesses of similar length: an access of mean
        length ``access_us`` (overhead included) takes exp(per_load x load) times as
        long, load from :func:`optimizer.dcf.large_gap_load` over the stations' SNRs
        and full accesses ``full_us`` (m, n) (calibrated: ``capture.cost``, from the
        capture and mix runs).  ns-3's
        mechanism is not modelled: the calibration's capture runs measure the loss
        (their weak stations' MPDUs expire, the BlockAck windows stall, and the
        accesses grow longer, ``./vtopa bench airtime_diagnose``)."""
        cost = self.calibration.capture_cost
        if not cost or cost.get("per_load", 0.0) <= 0:
            return np.zeros_like(access_us)
        load = large_gap_load(snr_db, served, cost["from_db"], cost["full_db"], full_us,
                              cost.get("overlap_from", 0.0),
                              cost.get("overlap_full", 0.0))[:, None]
        return access_us * np.expm1(cost["per_load"] * load)

    def _delay_ms(self, d, served, sat, thr, lam, mc, x, fixed, upb, tab) -> np.ndarray:
        bits_pkt = self.mac.packet_bytes * 8.0
        a_pus = d / bits_pkt                                   # packets per microsecond
        single = tab.single_us[mc] + x                         # one packet per access (us)
        rho1 = np.where(served & ~sat, a_pus * single, 0.0).sum(axis=1, keepdims=True)
        w_pk = (np.where(served & ~sat, a_pus * single ** 2, 0.0).sum(axis=1, keepdims=True)
                / (2.0 * np.maximum(1.0 - rho1, 1e-9)))
        light = single + w_pk
        # busy channel: the fill level lambda of the water-filling, or (no station
        # saturated) the access rate at which the unsaturated ones fill the channel
        lam_busy = np.where(np.isfinite(lam), lam,
                            np.maximum(1.0 - np.where(served, d * upb, 0.0).sum(axis=1), 1e-9)
                            / np.maximum(np.where(served, fixed, 0.0).sum(axis=1), 1e-9))
        lb = lam_busy[:, None]
        busy = 0.5 / lb + fixed + d * upb / lb
        use_light = (rho1 < 0.9) & ~np.isfinite(lam)[:, None]
        unsat = np.where(use_light, light, busy) / 1e3
        mu_pps = thr * 1e6 / bits_pkt
        a_pps = d * 1e6 / bits_pkt
        sat_ms = window_mean_delay_s(a_pps, mu_pps, self.queues,
                                     self.calibration.queue_start_s) * 1e3
        out = np.where(sat, np.maximum(sat_ms, unsat), unsat)
        return np.where(served, out, np.nan)

    def describe(self) -> dict:
        d = super().describe()
        d["mac"] = self.mac.describe()
        d["queues"] = self.queues.__dict__.copy()
        d["calibration"] = self.calibration.describe() if self.calibration else None
        return d


def hidden_ue_pairs(model: AirtimeModel, ue_pos: np.ndarray, triangles: np.ndarray,
                    active: np.ndarray) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, of active UEs that do not hear each other: the received
    power of one at the other (ITU loss, LoS by the buildings, as ns-3 computes every
    link) is below the preamble floor.  The model assumes every contender senses
    every other (DCF without hidden stations); such pairs collide more in ns-3 than
    it predicts, so the placement reports them."""
    from .los import line_of_sight
    p = np.asarray(ue_pos, float).reshape(-1, 3)
    idx = np.flatnonzero(np.asarray(active, bool))
    if len(idx) < 2:
        return []
    q = p[idx]
    los = line_of_sight(q, q, triangles)
    # a tiny shift keeps the distance of a UE to itself away from 0 (the diagonal is unused)
    rx = model.radio.tx_power_dbm - model.path_loss_db(q, q + np.array([1e-3, 0.0, 0.0]), los)
    hidden = rx < model.calibration.min_rx_dbm
    return [(int(idx[a]), int(idx[b])) for a, b in zip(*np.nonzero(np.triu(hidden | hidden.T, 1)))]

"""DCF contention: Bianchi's fixed point, and what a collision costs.

Why a structural model: the contention overhead per access depends on the
number of backlogged stations N and on how long their transmissions last.
Measuring it per N (``./vtopa calibrate``) is noisy, and says nothing for N
beyond the largest count measured.  Bianchi's saturation model (IEEE JSAC
2000) gives the shape for every N from the standard's CWmin/CWmax: the
probability tau that a station transmits in a slot, solved from

    tau = 2 (1 - 2p) / ((1 - 2p)(W + 1) + p W (1 - (2p)^m)),
    p = 1 - (1 - tau)^(N - 1),        W = CWmin + 1, CWmax + 1 = 2^m W,

and from it, per successful access, the idle backoff slots and the number
of collisions.  ns-3's numbers differ from the textbook by factors (its
slot accounting, retransmissions), so the calibration fits three scales to
ns-3 runs; see :class:`DcfFit`.

A collision lasts as long as the longest of the colliding transmissions.
With stations at different MCS that is longer than their mean access:
:func:`mean_pairwise_max` gives the mean over the pairs of contenders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=4096)
def bianchi_tau(n: int, cw_min: int = 15, cw_max: int = 1023) -> tuple[float, float]:
    """(tau, p) of Bianchi's fixed point for n saturated stations (bisection)."""
    if n <= 1:
        return 2.0 / (cw_min + 2.0), 0.0
    w = cw_min + 1.0

    def excess(tau: float) -> float:
        p = 1.0 - (1.0 - tau) ** (n - 1)
        return tau - float(_tau_of_p(np.array(p), cw_min, cw_max))

    lo, hi = 1e-12, 2.0 / (w + 1.0)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) < 0 else (lo, mid)
    tau = 0.5 * (lo + hi)
    return tau, 1.0 - (1.0 - tau) ** (n - 1)


@lru_cache(maxsize=4096)
def _terms(n: int, cw_min: int, cw_max: int) -> tuple[float, float]:
    if n <= 1:
        return cw_min / 2.0, 0.0
    tau, _ = bianchi_tau(n, cw_min, cw_max)
    p_tr = 1.0 - (1.0 - tau) ** n
    p_s = n * tau * (1.0 - tau) ** (n - 1) / p_tr
    return (1.0 - p_tr) / (p_tr * p_s), (1.0 - p_s) / p_s


def contention_terms(n: np.ndarray, cw_min: int = 15, cw_max: int = 1023
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Per successful access with n backlogged stations: (idle backoff slots,
    collisions), elementwise over the integer array n (n <= 1: no collisions,
    a mean backoff of CWmin / 2 slots)."""
    n = np.asarray(n)
    flat = np.maximum(np.rint(n).astype(int), 1).ravel()
    uniq, inv = np.unique(flat, return_inverse=True)
    vals = np.array([_terms(int(k), cw_min, cw_max) for k in uniq]).reshape(-1, 2)
    return vals[inv, 0].reshape(n.shape), vals[inv, 1].reshape(n.shape)


def mean_pairwise_max(t: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(m,) mean over the unordered pairs of the masked entries of each row of t (m, n)
    of max(t_i, t_j): the mean length of a two-station collision.  Rows with fewer
    than two entries give their single value (or 0)."""
    t = np.where(mask, np.asarray(t, float), -np.inf)
    s = np.sort(t, axis=1)
    k = mask.sum(axis=1)
    n = t.shape[1]
    # in ascending order, the entry at sorted position p (0-based) is the larger of
    # the pair with every masked entry before it: p - (n - k) of them
    below = np.arange(n)[None, :] - (n - k)[:, None]
    w = np.where(below > 0, below, 0)
    total = np.where(np.isfinite(s), s, 0.0) * w
    pairs = k * (k - 1) / 2.0
    single = np.where(k >= 1, np.where(np.isfinite(s[:, -1]), s[:, -1], 0.0), 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(k >= 2, total.sum(axis=1) / np.maximum(pairs, 1.0), single)


@dataclass(frozen=True)
class DcfFit:
    """Contention overhead per successful access (us), fitted to ns-3:

        x = AIFS + idle_scale * slot * idle(N) + collision_scale * coll(N) * (Tc + AIFS)
            + collision_extra_us * coll(N)

    idle(N), coll(N): Bianchi's idle slots and collisions per success; Tc: the mean
    length of a collision (the longer of two contenders' full accesses).
    """

    idle_scale: float
    collision_scale: float
    collision_extra_us: float
    cw_min: int = 15
    cw_max: int = 1023
    aifs_us: float = 43.0
    slot_us: float = 9.0

    def overhead_us(self, n: np.ndarray, collision_us: np.ndarray) -> np.ndarray:
        idle, coll = contention_terms(n, self.cw_min, self.cw_max)
        x = (self.aifs_us + self.idle_scale * self.slot_us * idle
             + coll * (self.collision_scale * (np.asarray(collision_us, float) + self.aifs_us)
                       + self.collision_extra_us))
        return np.maximum(x, 0.0)

    def to_dict(self) -> dict:
        return {"model": "bianchi", "idle_scale": round(self.idle_scale, 5),
                "collision_scale": round(self.collision_scale, 5),
                "collision_extra_us": round(self.collision_extra_us, 3),
                "cw_min": self.cw_min, "cw_max": self.cw_max,
                "aifs_us": self.aifs_us, "slot_us": self.slot_us}


def fit_dcf(stations: np.ndarray, access_us: np.ndarray, overhead_us: np.ndarray,
            cw_min: int = 15, cw_max: int = 1023, aifs_us: float = 43.0,
            slot_us: float = 9.0) -> DcfFit:
    """Least squares of the measured overheads (homogeneous runs: Tc = the access),
    weighted by 1 / (access + overhead) so that the fit minimises the relative error
    of the predicted throughput, not of the overhead (long low-MCS accesses would
    dominate otherwise)."""
    n = np.asarray(stations, float)
    t = np.asarray(access_us, float)
    x = np.asarray(overhead_us, float)
    idle, coll = contention_terms(n, cw_min, cw_max)
    a = np.column_stack([slot_us * idle, coll * (t + aifs_us), coll])
    y = x - aifs_us
    w = 1.0 / np.maximum(t + x, 1.0)
    sol, *_ = np.linalg.lstsq(a * w[:, None], y * w, rcond=None)
    return DcfFit(float(sol[0]), float(sol[1]), float(sol[2]), cw_min, cw_max, aifs_us, slot_us)


def dcf_from_dict(doc: dict) -> DcfFit:
    """A :class:`DcfFit` from its ``to_dict`` form (KeyError/TypeError/ValueError if malformed)."""
    if doc.get("model") != "bianchi":
        raise ValueError(f"unknown model {doc.get('model')!r}")
    f = DcfFit(float(doc["idle_scale"]), float(doc["collision_scale"]),
               float(doc["collision_extra_us"]), int(doc.get("cw_min", 15)),
               int(doc.get("cw_max", 1023)), float(doc.get("aifs_us", 43.0)),
               float(doc.get("slot_us", 9.0)))
    vals = (f.idle_scale, f.collision_scale, f.collision_extra_us, f.aifs_us, f.slot_us)
    if not all(math.isfinite(v) for v in vals) or not 0 <= f.cw_min < f.cw_max <= 65535:
        raise ValueError("expected finite scales and 0 <= cw_min < cw_max")
    return f


def capture_margin_db(snr_db: np.ndarray, mask: np.ndarray, threshold_db: float) -> np.ndarray:
    """(m, n, n) dB by which station i's SINR over noise plus station j clears the
    preamble-detection threshold when the two collide (-inf for pairs outside the
    mask and on the diagonal).

    ns-3's PHY locks onto the strongest preamble that starts within the detection
    window (``PhyEntity::EndPreambleDetectionPeriod``) and keeps it when its SINR
    clears ``ThresholdPreambleDetectionModel``'s threshold (4 dB); the weaker frame
    is lost.  So in a collision at the UAV the stronger station can still get part of
    its A-MPDU through and a BlockAck, and keep its contention window, while the
    weaker doubles its own.  SNRs in dB, (m, n); mask: the contenders.
    """
    s = np.asarray(snr_db, float)
    sinr = s[:, :, None] - 10.0 * np.log10(1.0 + 10.0 ** (s[:, None, :] / 10.0))
    both = np.asarray(mask, bool)[:, :, None] & np.asarray(mask, bool)[:, None, :]
    out = np.where(both, sinr - threshold_db, -np.inf)
    idx = np.arange(s.shape[1])
    out[:, idx, idx] = -np.inf
    return out


def survival_share(margin_db: np.ndarray, scale_db) -> np.ndarray:
    """The share of its collisions with a contender that a station survives, from the
    margin of its SINR over the preamble threshold: 1 - exp(-margin / scale) from 0 at
    the threshold (the preamble barely detected, the PHY header and the A-MPDU's
    tail often lost) towards 1 far above it; 0 below.  ``scale_db`` (a number, or one
    per pair, broadcast with the margins; none where not positive) is calibrated
    (``./vtopa calibrate``: the capture runs for pairs at one MCS, the mix runs for
    pairs at different MCS)."""
    m = np.asarray(margin_db, float)
    ok = np.asarray(scale_db, float) > 0
    if not ok.any():
        return np.zeros_like(m)
    scale = np.where(ok, scale_db, 1.0)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        return np.where((m >= 0.0) & ok, -np.expm1(-np.maximum(m, 0.0) / scale), 0.0)


def _tau_of_p(p: np.ndarray, cw_min: int, cw_max: int) -> np.ndarray:
    """Bianchi's transmission probability for a conditional collision probability p:
    2 / (1 + W + p W sum_{k<m} (2p)^k), the geometric sum by Horner's rule (finite at
    p = 1/2, where the textbook closed form is 0/0; cheap for the few stages m)."""
    w = cw_min + 1.0
    m = max(0, int(round(math.log2((cw_max + 1.0) / w))))
    q = 2.0 * p
    total = np.ones_like(q) if m else np.zeros_like(q)
    for _ in range(m - 1):
        total *= q
        total += 1.0
    return 2.0 / (1.0 + w + p * w * total)


def capture_access_weights(survive: np.ndarray, mask: np.ndarray, cw_min: int = 15,
                           cw_max: int = 1023, iterations: int = 400) -> np.ndarray:
    """(m, n) successful accesses of each contender relative to the mean (1 for all
    when nobody captures): the heterogeneous Bianchi fixed point

        p_i = 1 - prod_j (1 - tau_j)^(1 - survive_ij),  tau_i = tau(p_i),

    where survive_ij (m, n, n) in [0, 1] (:func:`survival_share`) is the share of its
    collisions with station j that station i survives, solved by damped iteration;
    a station's success rate is tau_i (1 - p_i).  A station that survives its
    collisions keeps a small contention window and wins more accesses than the
    equal share of homogeneous DCF; one that loses them backs off further.
    """
    mask = np.asarray(mask, bool)
    m, n = mask.shape
    out = np.where(mask, 1.0, 0.0)
    survive = np.asarray(survive, float)
    rows = np.flatnonzero((survive > 0).any(axis=(1, 2))) if n >= 2 else []
    if len(rows) == 0:
        return out                                   # nobody captures: equal shares
    mk = mask[rows]
    pair = mk[:, :, None] & mk[:, None, :]
    lose = np.where(pair, 1.0 - survive[rows], 0.0)
    idx = np.arange(n)
    lose[:, idx, idx] = 0.0
    # start from the homogeneous fixed point of each row's station count
    k = mk.sum(axis=1)
    tau = np.repeat(np.array([bianchi_tau(int(c), cw_min, cw_max)[0] for c in k])[:, None],
                    n, axis=1)
    p = np.zeros_like(tau)
    # stations outside the mask neither lose nor make others lose (lose = 0 there)
    for _ in range(iterations):
        p = 1.0 - np.exp(np.einsum("mij,mj->mi", lose, np.log1p(-tau)))
        new = _tau_of_p(p, cw_min, cw_max)
        step = np.max(np.abs(new - tau))
        tau = 0.3 * tau + 0.7 * new                  # damped: the plain iteration oscillates
        if step < 1e-7:                              # weights to ~1e-6
            break
    succ = np.where(mk, tau * (1.0 - p), 0.0)
    mean = succ.sum(axis=1, keepdims=True) / np.maximum(k, 1)[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        out[rows] = np.where(mk & (mean > 0), succ / np.where(mean > 0, mean, 1.0), 0.0)
    return out


def ramp(x: np.ndarray, lo, hi) -> np.ndarray:
    """0 up to ``lo``, 1 from ``hi``, linear between (elementwise, broadcast): the
    shape of every weight of the capture cost, in the model and in its fit."""
    return np.clip((np.asarray(x, float) - lo) / np.maximum(np.subtract(hi, lo), 1e-9),
                   0.0, 1.0)


def access_overlap(t_a: np.ndarray, t_b: np.ndarray) -> np.ndarray:
    """The overlap of two accesses: the shorter over the longer (elementwise)."""
    return np.minimum(t_a, t_b) / np.maximum(t_a, t_b)


def large_gap_load(snr_db: np.ndarray, mask: np.ndarray, from_db: float, full_db: float,
                   access_us: np.ndarray | None = None, overlap_from: float = 0.0,
                   overlap_full: float = 0.0) -> np.ndarray:
    """(m,) N times the share of contender pairs whose SNRs lie far apart: each pair
    weighs 0 up to a gap of ``from_db``, 1 from ``full_db``, linearly between; with
    ``access_us`` (m, n), each station's full access, and ``overlap_full`` >
    ``overlap_from``, a pair's weight is also scaled by the overlap of its two
    accesses (the shorter over the longer: 0 up to ``overlap_from``, 1 from
    ``overlap_full``).

    ns-3 carries less in all when saturated stations are far apart in SNR (the
    calibration's capture runs at one MCS: nothing at 2-6 dB, 8-30 % at 10-14 dB,
    growing with N), although capture alone would waste fewer collisions; its mix
    runs show no such loss where one station's A-MPDU lasts three times the
    other's (MCS 9 with MCS 3, MCS 7 with MCS 2), whatever the gap.  The loss per
    access grows with this load (:meth:`optimizer.airtime.AirtimeModel.capture_cost_us`)."""
    s = np.where(mask, np.asarray(snr_db, float), np.nan)
    gap = np.abs(s[:, :, None] - s[:, None, :])
    w = ramp(gap, from_db, full_db)
    if access_us is not None and overlap_full > overlap_from:
        t = np.where(mask, np.asarray(access_us, float), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            w = w * ramp(access_overlap(t[:, :, None], t[:, None, :]), overlap_from,
                         overlap_full)
    w = np.where(np.isfinite(w), w, 0.0)
    k = np.asarray(mask, bool).sum(axis=1)
    pairs = k * (k - 1) / 2.0
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(k >= 2, k * (w.sum(axis=(1, 2)) / 2.0) / np.maximum(pairs, 1.0), 0.0)

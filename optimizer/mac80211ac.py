"""802.11ac frame timing as ns-3.37 builds it, per MCS: what one channel access costs.

One uplink access of a station is an A-MPDU of ``k`` MPDUs in a VHT SU PPDU,
then SIFS and a BlockAck from the AP, preceded by AIFS and a backoff
(the contention part, :mod:`optimizer.airtime` calibrates it on ns-3).

Sizes and limits, from ns-3.37's sources (``src/wifi/model``):

* an MPDU carries one UDP datagram: payload + UDP 8 + IPv4 20 + LLC/SNAP 8 +
  QoS data header 26 + FCS 4 bytes; in an A-MPDU each MPDU gets a 4-byte
  delimiter and is padded to a multiple of 4 bytes (not the last one);
* an A-MPDU holds at most ``BE_MaxAmpduSize`` = 65 535 bytes
  (``wifi-mac.cc``), lasts at most aPPDUMaxTime = 5 484 us for VHT
  (``wifi-phy-common.cc``), and at most 64 MPDUs (the VHT BlockAck window);
* VHT SU preamble: L-STF 8 + L-LTF 8 + L-SIG 4 + VHT-SIG-A 8 + VHT-STF 4 +
  VHT-LTF 4 (1 stream) + VHT-SIG-B 4 = 40 us; OFDM symbols of 4 us with the
  800 ns guard interval (3.6 us with 400 ns); 16 service and 6 tail bits per
  BCC encoder;
* the BlockAck (32 bytes) goes in non-HT OFDM at the highest basic rate
  (6, 12 or 24 Mbit/s, the mandatory ones) not above the data rate's non-HT
  reference rate (``WifiRemoteStationManager::GetControlAnswerMode``), with
  a 20 us legacy preamble;
* AC_BE: AIFSN 3, CWmin 15; slot 9 us, SIFS 16 us.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from . import mcs as mcs_table

#: Non-HT reference rate (Mbit/s) of VHT MCS 0-9 (ns-3 ``VhtPhy::GetNonHtReferenceRate``).
NON_HT_REFERENCE_MBPS = (6.0, 12.0, 18.0, 24.0, 36.0, 48.0, 54.0, 54.0, 54.0, 54.0)
#: The basic (mandatory OFDM) rates a BlockAck may use (Mbit/s).
BASIC_RATES_MBPS = (6.0, 12.0, 24.0)
#: VHT data rate (Mbit/s) of MCS 0-9 for 1 spatial stream and 800 ns GI, per channel width.
VHT_RATES_MBPS = {
    20: (6.5, 13.0, 19.5, 26.0, 39.0, 52.0, 58.5, 65.0, 78.0, math.nan),
    40: (13.5, 27.0, 40.5, 54.0, 81.0, 108.0, 121.5, 135.0, 162.0, 180.0),
    80: (29.25, 58.5, 87.75, 117.0, 175.5, 234.0, 263.25, 292.5, 351.0, 390.0),
    160: mcs_table.RATES_MBPS,
}


@dataclass(frozen=True)
class MacConfig:
    """The MAC and PHY constants of one radio configuration (defaults: the paper's)."""

    channel_width_mhz: int = 160
    guard_interval_ns: int = 800
    packet_bytes: int = 1400
    header_bytes: int = 66
    delimiter_bytes: int = 4
    max_ampdu_bytes: int = 65535
    max_ppdu_us: float = 5484.0
    ba_window: int = 64
    slot_us: float = 9.0
    sifs_us: float = 16.0
    aifsn: int = 3
    cw_min: int = 15
    cw_max: int = 1023
    vht_preamble_us: float = 40.0
    legacy_preamble_us: float = 20.0
    block_ack_bytes: int = 32

    def describe(self) -> dict:
        return asdict(self)

    @property
    def symbol_us(self) -> float:
        return 4.0 if self.guard_interval_ns == 800 else 3.6

    def rates_mbps(self) -> np.ndarray:
        """(10,) VHT data rate of MCS 0-9 at this width and guard interval."""
        base = np.array(VHT_RATES_MBPS[self.channel_width_mhz], float)
        return base * (10.0 / 9.0 if self.guard_interval_ns == 400 else 1.0)

    @property
    def aifs_us(self) -> float:
        return self.sifs_us + self.aifsn * self.slot_us

    @property
    def mpdu_bytes(self) -> int:
        return self.packet_bytes + self.header_bytes

    @property
    def subframe_bytes(self) -> int:
        """One A-MPDU subframe: delimiter + MPDU, padded to 4 bytes."""
        raw = self.delimiter_bytes + self.mpdu_bytes
        return raw + (-raw) % 4

    def ampdu_bytes(self, k: np.ndarray) -> np.ndarray:
        """Bytes of an A-MPDU of k MPDUs (the last subframe is not padded)."""
        k = np.asarray(k, float)
        return np.where(k > 0, (k - 1) * self.subframe_bytes + self.delimiter_bytes
                        + self.mpdu_bytes, 0.0)


def _encoders(rate_mbps: np.ndarray) -> np.ndarray:
    """BCC encoders N_ES (one per 600 Mbit/s, IEEE 802.11-2016 Table 21-30 for 1 stream)."""
    return np.maximum(1.0, np.ceil(np.asarray(rate_mbps, float) / 600.0 - 1e-9))


def ppdu_us(cfg: MacConfig, mcs: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Duration (us) of a VHT PPDU carrying an A-MPDU of k MPDUs at MCS ``mcs``."""
    rate = cfg.rates_mbps()[np.asarray(mcs, int)]
    dbps = rate * cfg.symbol_us
    bits = 16.0 + 8.0 * cfg.ampdu_bytes(k) + 6.0 * _encoders(rate)
    return cfg.vht_preamble_us + cfg.symbol_us * np.ceil(bits / dbps - 1e-9)


def block_ack_us(cfg: MacConfig, mcs: np.ndarray) -> np.ndarray:
    """Duration (us) of the BlockAck answering data at MCS ``mcs``."""
    ref = np.array(NON_HT_REFERENCE_MBPS)[np.asarray(mcs, int)]
    basic = np.array(BASIC_RATES_MBPS)
    rate = basic[np.searchsorted(basic, ref + 1e-9) - 1]
    bits = 16.0 + 8.0 * cfg.block_ack_bytes + 6.0
    return cfg.legacy_preamble_us + 4.0 * np.ceil(bits / (rate * 4.0) - 1e-9)


def max_mpdus(cfg: MacConfig, mcs: np.ndarray) -> np.ndarray:
    """Most MPDUs per A-MPDU at MCS ``mcs``: the byte, duration and BlockAck-window limits."""
    mcs = np.atleast_1d(np.asarray(mcs, int))
    by_bytes = int((cfg.max_ampdu_bytes - cfg.delimiter_bytes - cfg.mpdu_bytes)
                   // cfg.subframe_bytes + 1)
    kmax = min(by_bytes, cfg.ba_window)
    ks = np.arange(1, kmax + 1)
    fits = ppdu_us(cfg, mcs[:, None], ks[None, :]) <= cfg.max_ppdu_us + 1e-9
    return np.maximum(1, fits.sum(axis=1))


@dataclass(frozen=True)
class AccessTable:
    """Per MCS 0-9: the airtime of one access without contention, and what it carries.

    full_us : (10,) PPDU of a full A-MPDU + SIFS + BlockAck; k_max : (10,) its MPDUs;
    bits_full : (10,) payload bits it delivers; fixed_us : (10,) the part of an access
    that does not grow with its MPDUs (preamble, SIFS, BlockAck); us_per_bit : (10,)
    the airtime per payload bit of a subframe.
    """

    full_us: np.ndarray
    k_max: np.ndarray
    bits_full: np.ndarray
    fixed_us: np.ndarray
    us_per_bit: np.ndarray
    single_us: np.ndarray

    @classmethod
    def build(cls, cfg: MacConfig) -> "AccessTable":
        m = np.arange(10)
        k = max_mpdus(cfg, m)
        ba = block_ack_us(cfg, m)
        rates = cfg.rates_mbps()
        return cls(
            full_us=ppdu_us(cfg, m, k) + cfg.sifs_us + ba,
            k_max=k,
            bits_full=k * cfg.packet_bytes * 8.0,
            fixed_us=cfg.vht_preamble_us + cfg.sifs_us + ba,
            us_per_bit=(cfg.subframe_bytes / cfg.packet_bytes) / rates,
            single_us=ppdu_us(cfg, m, np.ones(10)) + cfg.sifs_us + ba)

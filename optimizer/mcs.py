"""The MCS table: 802.11ac (VHT), 160 MHz, 1 spatial stream, 800 ns GI.

Data rates are the standard's (IEEE 802.11-2016 Table 21-61).  The required
SNR per MCS is the simulator's own: ns-3's ``IdealWifiManager`` picks, for a
link, the fastest MCS whose SNR threshold the link's SNR meets, and builds
each threshold as ``WifiPhy::CalculateSnr(txVector, BerThreshold = 1e-6)``,
a bisection on the error-rate model's chunk success rate for one bit
(``ErrorRateModel::CalculateSnr``, ns-3.37 ``src/wifi/model/error-rate-model.cc``).
With the default ``TableBasedErrorRateModel`` (BCC, frames under 400 bytes:
the 32-byte AWGN table of ``src/wifi/model/reference/error-rate-tables.h``)
the threshold does not depend on the channel width.

``SNR_REQ_LINEAR`` below was derived by :mod:`optimizer.mcs_derive`, which
reads that table and re-runs ns-3's bisection in Python; the test
``tests/test_optimizer_ns3.py`` recomputes it through ns-3's own bindings.
"""

from __future__ import annotations

import math

#: Data rate per MCS 0-9 (Mbit/s), VHT, 160 MHz, 1 SS, 800 ns GI.
RATES_MBPS: tuple[float, ...] = (58.5, 117.0, 175.5, 234.0, 351.0,
                                 468.0, 526.5, 585.0, 702.0, 780.0)

#: Required SNR (linear) per MCS 0-9: ns-3.37 IdealWifiManager thresholds at
#: BER 1e-6 with TableBasedErrorRateModel (see the module docstring).
SNR_REQ_LINEAR: tuple[float, ...] = (
    1.4011995849385315,   # MCS0  1.465 dB
    2.802205621666511,    # MCS1  4.475 dB
    4.994591802081829,    # MCS2  6.985 dB
    10.901844923850303,   # MCS3 10.375 dB
    22.207516834505867,   # MCS4 13.465 dB
    61.16458029546576,    # MCS5 17.865 dB
    81.75230379436437,    # MCS6 19.125 dB
    119.53635256737051,   # MCS7 20.775 dB
    283.4653633489649,    # MCS8 24.525 dB
    389.4933077036537,    # MCS9 25.905 dB
)
#: The largest demand (Mbit/s) any reader accepts for one UE.
MAX_DEMAND_MBPS = 10_000.0
#: The same thresholds in dB.
SNR_REQ_DB: tuple[float, ...] = tuple(10.0 * math.log10(s) for s in SNR_REQ_LINEAR)
#: Where the numbers come from, for output files.
SOURCE = ("ns-3.37 IdealWifiManager SNR thresholds (BER 1e-6, TableBasedErrorRateModel, "
          "VHT 160 MHz 1 SS 800 ns GI)")


def mcs_for_demand(demand_mbps: float) -> int:
    """Lowest MCS whose data rate meets ``demand_mbps``; ValueError if none does."""
    for m, rate in enumerate(RATES_MBPS):
        if demand_mbps <= rate + 1e-9:
            return m
    raise ValueError(f"demand {demand_mbps:g} Mbit/s exceeds the fastest MCS "
                     f"({RATES_MBPS[-1]:g} Mbit/s at MCS 9); no single link can carry it")


def snr_req_db(demand_mbps: float) -> float:
    """Required SNR (dB) to carry ``demand_mbps``: the threshold of :func:`mcs_for_demand`."""
    return SNR_REQ_DB[mcs_for_demand(demand_mbps)]


def rate_for_mcs(mcs: int) -> float:
    """Data rate (Mbit/s) of MCS index ``mcs`` (0-9)."""
    if not 0 <= mcs < len(RATES_MBPS):
        raise ValueError(f"MCS index {mcs} is outside 0-{len(RATES_MBPS) - 1}")
    return RATES_MBPS[mcs]

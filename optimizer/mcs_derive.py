"""Re-derive the MCS SNR thresholds of :mod:`optimizer.mcs` from ns-3's source.

Reads ``AwgnErrorTableBcc32`` from ns-3's ``error-rate-tables.h`` and re-runs,
in Python, ``TableBasedErrorRateModel::DoGetChunkSuccessRate`` (SNR rounded to
0.01 dB, linear PER interpolation, size scaling 1 byte vs the 32-byte table,
PER below 1e-5 counted as 0) inside ``ErrorRateModel::CalculateSnr``'s
bisection (low 1e-25, high 1e25, precision 2e-12, BER 1e-6, one bit).

    python -m optimizer.mcs_derive PATH/TO/ns-3.37/src/wifi/model/reference/error-rate-tables.h
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

SNR_PRECISION = 2
PER_PRECISION = 1e-5
TABLE_SIZE = 32


def parse_bcc32(header_text: str) -> list[list[tuple[float, float]]]:
    """The (SNR dB, PER) pairs of each MCS in ``AwgnErrorTableBcc32``."""
    start = header_text.index("AwgnErrorTableBcc32")
    end = header_text.index("AwgnErrorTableBcc1458")
    block = header_text[start:end]
    tables = []
    for part in re.split(r"// MCS-\d+", block)[1:]:
        pairs = re.findall(r"\{\s*(-?[\d.]+)\s*,\s*(-?[\d.eE+-]+)\s*\}", part)
        tables.append([(float(a), float(b)) for a, b in pairs])
    return tables


def chunk_success_rate(table: list[tuple[float, float]], snr: float, nbits: int = 1) -> float:
    size = max(1, nbits // 8)
    mult = round(10.0 ** SNR_PRECISION)
    r = math.floor(10.0 * math.log10(snr) * mult + 0.5) / mult
    exact = {s: p for s, p in table}
    if r in exact:
        per = exact[r]
    elif r < table[0][0]:
        per = 1.0
    elif r > table[-1][0]:
        per = 0.0
    else:
        a = b = prev = nxt = 0.0
        for s, p in table:
            if s < r:
                prev, a = s, p
            else:
                nxt, b = s, p
                break
        per = a + (r - prev) * (b - a) / (nxt - prev)
    if size != TABLE_SIZE:
        per = 1.0 - (1.0 - per) ** (size / TABLE_SIZE)
    if per < PER_PRECISION:
        per = 0.0
    return 1.0 - per


def calculate_snr(table: list[tuple[float, float]], ber: float = 1e-6) -> float:
    low, high, precision = 1e-25, 1e25, 2e-12
    while high - low > precision:
        middle = low + (high - low) / 2
        if 1 - chunk_success_rate(table, middle, 1) > ber:
            low = middle
        else:
            high = middle
    return low


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("header", type=Path, help="ns-3's error-rate-tables.h")
    args = ap.parse_args(argv)
    for m, table in enumerate(parse_bcc32(args.header.read_text())):
        s = calculate_snr(table)
        print(f"MCS{m}: {s!r}  ({10 * math.log10(s):.3f} dB)")


if __name__ == "__main__":
    main()

"""Airtime model vs ns-3 on synthetic rings below saturation: are unsaturated misses the MAC or the mix?

    ./vtopa bench airtime_rings [--stations 4,8,16] [--mcs 9,4] [--loads 0.6,0.85] [-j 2]

The bench's largest unsaturated errors are positions the model calls
unsaturated (load 0.7) where ns-3 falls short, with mixed MCS and unequal
demands.  This isolates the MAC: N identical stations side by side on an
empty block (the calibration's geometry, every station at the same
mid-band SNR of one MCS), each offered a fraction of the per-station
throughput the model predicts at saturation.  If ns-3 carries the offer
here, the misses come from the mixes, not from small A-MPDUs as such.
Not a test: nothing asserts.  Synthetic scenes only (nothing held out is
used).
"""

from __future__ import annotations

import _onecore  # noqa: F401 - puts the repository on sys.path

import argparse  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from _report import RESULTS, write_report  # noqa: E402
from harness import calibrate as cal_runs  # noqa: E402
from harness.aggregate import to_markdown  # noqa: E402
from harness.executors import LocalExecutor  # noqa: E402
from optimizer import evaluate_at  # noqa: E402
from optimizer.airtime import AirtimeModel  # noqa: E402
from optimizer.mac80211ac import MacConfig  # noqa: E402
from scenes import load_scene  # noqa: E402


def _ints(text: str) -> tuple[int, ...]:
    return tuple(int(v) for v in text.split(","))


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(","))


def plan(stations, mcs, loads, duration: float, warmup: float):
    """(key, spec, labels) per ring and offered fraction of the model's saturated share."""
    mac = MacConfig()
    noise, _ = cal_runs.noise_and_radio(mac)
    uav = [cal_runs.VENUE_M / 2, cal_runs.VENUE_M / 2, cal_runs.UAV_Z]
    out = []
    for m in mcs:
        d = cal_runs.distance_for_snr(cal_runs.target_snr(m, noise), 20.0, noise,
                                       cal_runs.CHANNEL_HZ)
        for n in stations:
            scene = cal_runs.ring_scene([d] * n, f"ring-mcs{m}-n{n}")
            sc = load_scene(scene)
            full = {u["id"]: float(mac.rates_mbps()[m]) for u in scene["ues"]}
            share = min(u["rate_mbps"] for u in
                        evaluate_at(sc, full, uav, model=AirtimeModel.for_scene(sc)).ues)
            for f in loads:
                dem = {u["id"]: round(share * f, 3) for u in scene["ues"]}
                out.append((f"m{m}-n{n}-f{f:g}",
                            cal_runs.ring_spec(scene, dem, duration, warmup, {}),
                            {"mcs": m, "stations": n, "offered_fraction": f,
                             "offered_mbps": share * f, "model_saturated_share_mbps": share}))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="./vtopa bench airtime_rings",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--stations", type=_ints, default=(4, 8, 16), help="default 4,8,16")
    ap.add_argument("--mcs", type=_ints, default=(9, 4), help="default 9,4")
    ap.add_argument("--loads", type=_floats, default=(0.6, 0.85),
                    help="offered fraction of the model's saturated per-station share "
                         "(default 0.6,0.85)")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated s (default 3)")
    ap.add_argument("--warmup", type=float, default=1.0, help="warm-up s (default 1)")
    ap.add_argument("-j", "--jobs", type=int, default=None)
    ap.add_argument("-o", "--out", default=str(RESULTS / "airtime-rings.md"))
    args = ap.parse_args(argv)
    planned = plan(args.stations, args.mcs, args.loads, args.duration, args.warmup)
    labels = {k: lab for k, _, lab in planned}
    ex = LocalExecutor(args.jobs)
    print(f"{len(planned)} ns-3 runs of {args.duration:g} s on {ex.jobs} cores", flush=True)
    rows = []
    for done, (key, res, err, secs) in enumerate(ex.run([(k, s) for k, s, _ in planned],
                                                        timeout=1800), 1):
        if err is not None:
            raise SystemExit(f"run {key} failed: {err['message']}")
        thr = np.array([u["throughput_mbps"] for u in res["ues"]], float)
        delay = [u.get("mean_delay_ms") for u in res["ues"]]
        lab = labels[key]
        rows.append({**lab, "carried_mean_mbps": thr.mean(), "carried_min_mbps": thr.min(),
                     "carried / offered": thr.mean() / lab["offered_mbps"],
                     "worst station / offered": thr.min() / lab["offered_mbps"],
                     "mean delay ms": float(np.mean([v for v in delay if v is not None]))})
        print(f"  [{done}/{len(planned)}] {key}: {thr.mean():.2f} of {lab['offered_mbps']:.2f} "
              f"Mbit/s per station ({secs:.0f} s)", flush=True)
    df = pd.DataFrame(rows).sort_values(["mcs", "stations", "offered_fraction"])
    lines = ["# Airtime model vs ns-3: identical stations below saturation", "",
             f"{len(df)} ns-3 runs of {args.duration:g} s ({args.warmup:g} s warm-up); N "
             "identical stations side by side on an empty block at the mid-band SNR of one "
             "MCS, each offered a fraction of the model's saturated per-station share. The "
             "model predicts that every station gets its offer (carried / offered = 1).", "",
             to_markdown(df, ".3g"), ""]
    write_report("airtime-rings", lines, "./vtopa bench airtime_rings " +
                 " ".join(argv if argv is not None else sys.argv[1:]), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

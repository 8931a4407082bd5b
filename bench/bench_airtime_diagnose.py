"""Take one bench position apart: where ns-3 carries less than the airtime model, is it the scene, the mix or the MAC queue?

    ./vtopa bench airtime_diagnose random-4/saturated/vtopa-paper [POSITION ...] [-j 2]

A POSITION is ``scene/load/position`` of a row of the airtime bench's data
(``--csv``, default ``bench/results/airtime-ues.csv``).  For each, ns-3 runs
the position itself and synthetic variants that remove one cause at a time:

* ``scene``: the stored position, as the bench ran it;
* ``scene-maxdelay``: the same with the Wi-Fi MAC queue's MaxDelay at 20 s
  (no MPDU expires);
* ``ring``: the UEs the model serves, side by side on an empty block (no
  building, no hidden station, 2 m apart), each at the SNR it has in the
  scene and with its demand;
* ``ring-maxdelay``: the ring with MaxDelay 20 s;
* ``ring-saturating``: the ring with every demand at the top MCS rate;
* ``ring-mcs9``: the ring with every UE at MCS 9's mid-band SNR (scene demands).

Each variant reports the model's and ns-3's aggregate and, from the same
spec simulated in process (:mod:`harness.mac_counters`, statistically the
same run), the UEs' data A-MPDUs, their MPDUs per A-MPDU, BlockAckRequests,
unanswered accesses and MAC drops by reason, and the model's count of UE
pairs that do not hear each other (a ring of UEs at very different
distances can have some; ns-3 then collides more, and the ring does not
isolate the MAC).  The specs and results are kept (``--keep DIR``): any row
can be re-run alone, and a second invocation with the same DIR reuses what
is there.  Not a test: nothing asserts.
"""

from __future__ import annotations

import _onecore  # noqa: F401 - puts the repository on sys.path

import argparse  # noqa: E402
import concurrent.futures as cf  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from _report import RESULTS, write_report  # noqa: E402
from bench_airtime import scene_docs  # noqa: E402
from harness import calibrate as cal_runs  # noqa: E402
from harness.aggregate import to_markdown  # noqa: E402
from harness.atomic import write_text_atomic  # noqa: E402
from harness.executors import execute_spec  # noqa: E402
from optimizer import evaluate_at  # noqa: E402
from optimizer.airtime import AirtimeModel, Queues  # noqa: E402
from optimizer.mac80211ac import MacConfig  # noqa: E402
from scenes import load_scene  # noqa: E402

ROOT = _onecore.ROOT
VARIANTS = ("scene", "scene-maxdelay", "ring", "ring-maxdelay", "ring-saturating", "ring-mcs9")
#: MaxDelay of the "no expiry" variants (ms): longer than any run.
NO_EXPIRY_MS = 20000.0
#: UAV height of the rings (m): low enough for the scenes' highest SNRs.
RING_UAV_Z = cal_runs.CAPTURE_UAV_Z


def _position_rows(df: pd.DataFrame, key: str) -> pd.DataFrame:
    try:
        scene, load, position = key.split("/")
    except ValueError:
        raise SystemExit(f"{key!r}: a position is scene/load/position, "
                         "e.g. random-4/saturated/vtopa-paper") from None
    g = df[(df.scene == scene) & (df.load == load) & (df.position == position) & (df.run == 1)]
    if g.empty:
        known = ", ".join(sorted({f"{a}/{b}/{c}" for a, b, c in
                                  df[["scene", "load", "position"]].itertuples(index=False)})[:6])
        raise SystemExit(f"{key}: no such position in the bench data (e.g. {known}, ...)")
    return g


def _ring(snrs: dict[str, float], demands: dict[str, float], name: str) -> tuple[dict, dict]:
    """A ring scene with each UE at its SNR (LoS, UAV at RING_UAV_Z), and its demands."""
    mac = MacConfig()
    noise, _ = cal_runs.noise_and_radio(mac)
    ids = list(snrs)
    d = [cal_runs.distance_for_snr(snrs[u], 20.0, noise, cal_runs.CHANNEL_HZ, RING_UAV_Z)
         for u in ids]
    scene = cal_runs.ring_scene(d, name, RING_UAV_Z)
    rename = {f"S{i + 1}": u for i, u in enumerate(ids)}
    for ue in scene["ues"]:
        ue["id"] = rename[ue["id"]]
    return scene, {u: demands[u] for u in ids}


def plan(df: pd.DataFrame, keys: list[str], variants: tuple[str, ...]
         ) -> list[tuple[str, dict, dict]]:
    """(name, spec, labels) per position and variant."""
    docs = scene_docs(1 + max([int(s.split("-")[1]) for s in df.scene.unique()
                               if s.startswith("random-")], default=-1))
    mac = MacConfig()
    top_rate = float(mac.rates_mbps()[-1])
    noise, _ = cal_runs.noise_and_radio(mac)
    mcs9 = cal_runs.target_snr(len(mac.rates_mbps()) - 1, noise)
    out = []
    for key in keys:
        g = _position_rows(df, key)
        scene = g.scene.iloc[0]
        doc = docs["porto" if scene.startswith("porto") else scene]
        demands = dict(zip(g.ue, g.demand_mbps.astype(float)))
        xyz = [float(g.x.iloc[0]), float(g.y.iloc[0]), float(g.z.iloc[0])]
        dur, wup = float(g.duration_s.iloc[0]), float(g.warmup_s.iloc[0])
        loaded = load_scene(doc)
        air = evaluate_at(loaded, demands, xyz, model=AirtimeModel.for_scene(
            loaded, queues=Queues(warmup_s=wup, duration_s=dur)))
        snrs = {u["id"]: float(u["snr_db"]) for u in air.ues if u["served"]}
        ring_uav = [cal_runs.VENUE_M / 2, cal_runs.VENUE_M / 2, RING_UAV_Z]
        base = {"format": "vtopa-run/1", "run": 1, "duration_s": dur, "warmup_s": wup}
        built = {
            "scene": (doc, demands, xyz),
            "ring": (*_ring(snrs, demands, f"ring-{scene}"), ring_uav),
            "ring-saturating": (*_ring(snrs, {u: top_rate for u in snrs},
                                       f"ring-{scene}"), ring_uav),
            "ring-mcs9": (*_ring({u: mcs9 for u in snrs}, demands, f"ring-{scene}"), ring_uav),
        }
        for v in variants:
            sc, dem, uav = built[v.removesuffix("-maxdelay")]
            spec = {**base, "scene": sc, "uav": [float(a) for a in uav], "demands_mbps": dem}
            if v.endswith("-maxdelay"):
                spec["radio"] = {"mac_queue_max_delay_ms": NO_EXPIRY_MS}
            # predicted before any ns-3 run, so that a spec the model refuses fails fast
            mbps, hidden = _predicted(spec)
            out.append((f"{key}|{v}", spec, {"position": key, "variant": v,
                                             "model Mbit/s": mbps, "hidden pairs": hidden}))
    return out


def _predicted(spec: dict) -> tuple[float, int]:
    """The model's aggregate (Mbit/s) and its count of UE pairs that do not hear each
    other (a ring of UEs at very different distances can have some: ns-3 then
    collides more, and the variant does not isolate the MAC)."""
    sc = load_scene(spec["scene"])
    q = Queues(warmup_s=spec["warmup_s"], duration_s=spec["duration_s"])
    res = evaluate_at(sc, spec["demands_mbps"], spec["uav"],
                      model=AirtimeModel.for_scene(sc, queues=q))
    return (float(sum(u["rate_mbps"] for u in res.ues)),
            len(res.extra["airtime"].get("hidden_pairs") or []))


def _cached(path: Path, spec: dict, make):
    """``make()``, kept in ``path`` beside the spec it was made from: a re-run with
    the same spec (``--keep`` the same directory) reuses it."""
    if path.is_file():
        doc = json.loads(path.read_text())
        if doc.get("spec") == spec:
            return doc["value"]
    value = make()
    write_text_atomic(path, json.dumps({"spec": spec, "value": value}))
    return value


def _simulated(key: str, spec: dict) -> dict:
    _, res, err, _ = execute_spec(key, spec, 3600)
    if err is not None:
        raise SystemExit(f"{key}: ns-3 failed: {err['message']}")
    return res


def _counters(spec_path: Path) -> dict:
    proc = subprocess.run([sys.executable, "-m", "harness.mac_counters", str(spec_path), "--json"],
                          cwd=ROOT, capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        raise SystemExit(f"mac_counters failed on {spec_path}: {proc.stderr.strip()[-400:]}")
    return json.loads(proc.stdout)


def _row(labels: dict, spec: dict, result: dict, counters: dict) -> dict:
    st = pd.DataFrame(counters["stations"])
    ue = st[st.role == "ue"]
    data, bar = int(ue.data_psdus.sum()), int(ue.bar_psdus.sum())
    window = spec["duration_s"] - spec["warmup_s"]
    thr = [float(u["throughput_mbps"]) for u in result["ues"]]
    return {**labels, "UEs": len(spec["demands_mbps"]),
            "ns-3 Mbit/s": float(sum(thr)),
            "min UE Mbit/s": min(thr) if thr else np.nan,
            "data A-MPDUs /s": data / window,
            "MPDUs per A-MPDU": float((ue.data_psdus * ue.mpdus_per_psdu).sum() / max(data, 1)),
            "BARs /s": bar / window,
            "unanswered %": 100.0 * ue.response_timeouts.sum() / max(data + bar, 1),
            "expired /s": ue.dropped_lifetime.sum() / window,
            "outside window /s": ue.dropped_old.sum() / window}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="./vtopa bench airtime_diagnose",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("positions", nargs="+", metavar="POSITION",
                    help="scene/load/position of the bench data, e.g. random-4/saturated/vtopa-paper")
    ap.add_argument("--csv", type=Path, default=RESULTS / "airtime-ues.csv",
                    help="the airtime bench's stored runs (default bench/results/airtime-ues.csv)")
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help=f"comma-separated, of {', '.join(VARIANTS)} (default: all)")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="parallel ns-3 processes (default 2)")
    ap.add_argument("--keep", type=Path, default=None, metavar="DIR",
                    help="keep every variant's run spec and results here, and reuse the results "
                         "a call with the same specs left there (default: a temporary "
                         "directory)")
    ap.add_argument("-o", "--out", type=Path, default=RESULTS / "airtime-diagnose.md")
    args = ap.parse_args(argv)
    variants = tuple(v for v in args.variants.split(",") if v)
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        raise SystemExit(f"--variants: unknown {', '.join(bad)}; choose from {', '.join(VARIANTS)}")
    if not args.csv.is_file():
        raise SystemExit(f"{args.csv}: no bench data; run ./vtopa bench airtime first")
    df = pd.read_csv(args.csv)
    tasks = plan(df, args.positions, variants)
    import tempfile
    keep = args.keep or Path(tempfile.mkdtemp(prefix="vtopa-diagnose-"))
    keep.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, spec, _ in tasks:
        p = keep / (name.replace("/", "_").replace("|", "__") + ".json")
        p.write_text(json.dumps(spec, indent=1))
        paths[name] = p
    print(f"{len(tasks)} variants, each run twice (vtopa-scenario and mac_counters), "
          f"{args.jobs} at a time; specs and results in {keep} (kept results are reused)",
          flush=True)
    t0 = time.perf_counter()
    results, counters = {}, {}
    with cf.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futs = {pool.submit(_cached, paths[name].with_suffix(".result.json"), spec,
                            lambda n=name, sp=spec: _simulated(paths[n].stem, sp)): ("run", name)
                for name, spec, _ in tasks}
        futs.update({pool.submit(_cached, paths[name].with_suffix(".counters.json"), spec,
                                 lambda n=name: _counters(paths[n])): ("counters", name)
                     for name, spec, _ in tasks})
        for done, f in enumerate(cf.as_completed(futs), 1):
            kind, name = futs[f]
            (results if kind == "run" else counters)[name] = f.result()
            print(f"  [{done}/{len(futs)}] {name} ({kind}), {time.perf_counter() - t0:.0f} s",
                  flush=True)
    rows = [_row(labels, spec, results[name], counters[name]) for name, spec, labels in tasks]
    table = pd.DataFrame(rows)
    table["ns-3 / model"] = table["ns-3 Mbit/s"] / table["model Mbit/s"]
    lines = ["# Airtime bench positions taken apart (scene, ring, MAC queue)", "",
             __doc__.split("\n\n", 2)[2].split("Each variant")[0].strip(), "",
             to_markdown(table, ".2f"), "",
             f"Data: `{args.csv.name}`; specs kept in `{keep}`; wall time "
             f"{(time.perf_counter() - t0) / 60:.1f} min on {args.jobs} processes."]
    write_report(args.out.stem, lines,
                 "./vtopa bench airtime_diagnose " + " ".join(argv or sys.argv[1:]), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

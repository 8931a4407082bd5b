"""Accuracy of the airtime model: its predictions against ns-3, on scenes it was not calibrated on.

    ./vtopa bench airtime [--scenes 20] [--duration 3] [--jobs 2] [-o bench/results/airtime.md]

Data: porto use cases A, B and C at every position of the default campaign
(VTOPA with the paper's model, VTOPA with the airtime model and
served-throughput, RLTOPA, the five 10 m offsets), and ``--scenes`` random
scenes (the generator of bench_optimizer.py: 2-4 buildings, 5-20 UEs) x 3
positions (VTOPA paper, VTOPA airtime, centroid) x 2 loads: the scene's MCS
mix (saturated) and the same mix scaled to half the channel's airtime
(unsaturated).  One ns-3 run each.  The calibration (``./vtopa calibrate``)
uses only synthetic scenes without buildings, so every scene here is held out.

With ``--long S``, every porto position and the first ``--long-positions``
random saturated ones run again, ``--long-runs`` seeds each with an S-s window:
a saturated station's throughput in one 1-s window is +-30 % of its long-run
value by itself, in one 10-s window still about 7 %, so the per-UE error at
saturation is judged against the mean of those runs.

Reported: aggregate and per-UE throughput errors, the served set and the MCS
(exact or not), the paper model's aggregate error beside, and the
optimiser's time per porto case with the airtime model (PSO and exhaustive,
one core).  Writes the Markdown report, a CSV of every UE-position and a
predicted-vs-measured figure.  Not a test: nothing asserts.
"""

from __future__ import annotations

import _onecore  # noqa: F401 - pins BLAS threads to one before numpy loads

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

ROOT = _onecore.ROOT

from _report import RESULTS, write_report  # noqa: E402
from bench_optimizer import random_scene  # noqa: E402
from harness.calibrate import simulator_identity  # noqa: E402
from harness.executors import LocalExecutor  # noqa: E402
from optimizer import evaluate_at, place  # noqa: E402
from optimizer.airtime import AirtimeModel, Queues, check_calibration, load_calibration  # noqa: E402
from optimizer.service import served_mask  # noqa: E402
from scenes import SCENES_DIR, load_cases, load_scene  # noqa: E402

OFFSETS = {"left": (0, -10, 0), "right": (0, 10, 0), "front": (10, 0, 0), "back": (-10, 0, 0),
           "up": (0, 0, 10)}


def _spec(scene: dict, uav, demands: dict, duration: float, warmup: float) -> dict:
    return {"format": "vtopa-run/1", "scene": scene, "uav": [float(v) for v in uav],
            "demands_mbps": demands, "run": 1, "duration_s": duration, "warmup_s": warmup}


def _inside(scene, xyz) -> bool:
    from optimizer.geometry import inside_buildings
    v = scene.venue
    return (all(v[a][0] <= xyz[k] <= v[a][1] for k, a in enumerate("xyz")) and xyz[2] > 0
            and not inside_buildings(np.array([xyz], float), scene)[0])


def porto_cases() -> list[dict]:
    """(label, scene dict, demands, positions) of porto A-C at the campaign's positions."""
    import json
    doc = json.loads((SCENES_DIR / "porto.json").read_text())
    sc = load_scene(doc)
    cases = load_cases(SCENES_DIR / "cases.json", sc)
    out = []
    for name in ("A", "B", "C"):
        d = dict(cases[name].demands_mbps)
        opt = place(sc, d, method="pso").position
        pos = {"vtopa-paper": list(opt),
               "vtopa-airtime": list(place(sc, d, method="pso", model="airtime",
                                           objective="served-throughput").position),
               "rltopa": list(place(sc, d, method="rltopa").position)}
        for k, off in OFFSETS.items():
            xyz = [a + b for a, b in zip(opt, off)]
            if _inside(sc, xyz):
                pos[k] = xyz
        out.append({"set": "porto", "scene": f"porto-{name}", "doc": doc, "load": "case",
                    "demands": d, "positions": pos})
    return out


def random_cases(n: int) -> list[dict]:
    """n random scenes x 2 loads x 3 positions."""
    rng = np.random.default_rng(7)
    out = []
    for i in range(n):
        doc, mix = random_scene(rng, i)
        sc = load_scene(doc)
        model = AirtimeModel.for_scene(sc)
        pos = {"vtopa-paper": list(place(sc, mix, method="pso").position),
               "vtopa-airtime": list(place(sc, mix, method="pso", model=model,
                                           objective="served-throughput").position),
               "centroid": list(place(sc, mix, method="centroid").position)}
        load = evaluate_at(sc, mix, pos["vtopa-airtime"], model=model).extra["airtime"]["load"]
        light = {k: round(v * 0.5 / max(load, 1e-9), 3) for k, v in mix.items()}
        for label, d in (("saturated", mix), ("unsaturated", light)):
            out.append({"set": "random", "scene": doc["name"], "doc": doc, "load": label,
                        "demands": d, "positions": pos})
    return out


def _case_key(c: dict) -> str:
    return f"{c['scene']}|{c['load']}"


FAILURE_COLUMNS = ["set", "scene", "load", "position", "run", "x", "y", "z", "duration_s",
                   "warmup_s", "error"]


def run_all(cases: list[dict], duration: float, warmup: float, jobs: int | None,
            repeats: int = 0, partial: Path | None = None, runs: tuple[int, ...] = (1,)
            ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run ns-3 at every position of every case; one row per UE-position and run,
    and one row per run that ns-3 did not finish.

    ``repeats``: the first that many random saturated positions are run a second
    time (run 2), to measure ns-3's own run-to-run spread (the floor of any
    per-UE error against a single run); ``runs``: the run numbers of every position.  ``partial``: the rows so far are kept
    there after every run, so that an interrupted bench still gives a report
    (``--from-csv``).  A run that ns-3 aborts (ns-3.37 has rare fatal errors,
    e.g. "Invalid WifiPhy state" when its MAC starts a transmission during
    another, and ns-3 is deterministic, so a retry aborts again) is left out
    of the errors and listed in the report, and the other runs go on."""
    tasks, meta = [], {}
    extra = 0
    for ci, c in enumerate(cases):
        for pname, xyz in c["positions"].items():
            these = list(runs)
            if (c["set"] == "random" and c["load"] == "saturated" and extra < repeats
                    and 2 not in these):
                these.append(2)
                extra += 1
            for r in these:
                key = f"{ci}-{pname}-r{r}"
                tasks.append((key, {**_spec(c["doc"], xyz, c["demands"], duration, warmup),
                                    "run": r}))
                meta[key] = (c, pname, xyz, r)
    # longest first: more UEs and more offered traffic take longer to simulate
    tasks.sort(key=lambda t: -(len(t[1]["demands_mbps"]) * (1.0 + sum(t[1]["demands_mbps"].values()) / 1e3)))
    ex = LocalExecutor(jobs)
    print(f"{len(tasks)} ns-3 runs of {duration:g} s on {ex.jobs} cores", flush=True)
    rows, failed = [], []
    t0 = time.perf_counter()
    for done, (key, result, error, secs) in enumerate(ex.run(tasks, timeout=3600), 1):
        c, pname, xyz, r = meta[key]
        where = {"set": c["set"], "scene": c["scene"], "load": c["load"], "position": pname,
                 "run": r, "x": xyz[0], "y": xyz[1], "z": xyz[2],
                 "duration_s": duration, "warmup_s": warmup}
        label = f"  [{done}/{len(tasks)}] {c['scene']} {c['load']} {pname} run {r}:"
        if error is not None:
            message = " ".join(str(error.get("message", "")).split())[:300]
            failed.append({**where, "error": message})
            print(f"{label} ns-3 failed, left out ({message})", flush=True)
            continue
        for u in result["ues"]:
            dmd = float(u["offered_mbps"])
            rows.append({
                **where,
                "ue": u["id"], "demand_mbps": dmd, "los": u["los"],
                "measured_mbps": float(u["throughput_mbps"]),
                "measured_mcs": u.get("mcs"), "measured_delay_ms": u.get("mean_delay_ms"),
            })
        if partial is not None:
            pd.DataFrame(rows).to_csv(partial, index=False)
        left = (time.perf_counter() - t0) / done * (len(tasks) - done)
        print(f"{label} {result['aggregate']['throughput_mbps']:.1f} Mbit/s ({secs:.1f} s; "
              f"about {left / 60:.0f} min left)", flush=True)
    return pd.DataFrame(rows), pd.DataFrame(failed, columns=FAILURE_COLUMNS)


def scene_docs(n_random: int) -> dict[str, dict]:
    """The scene documents of the bench by name (porto and the random scenes)."""
    import json
    docs = {"porto": json.loads((SCENES_DIR / "porto.json").read_text())}
    rng = np.random.default_rng(7)
    for i in range(n_random):
        doc, _ = random_scene(rng, i)
        docs[doc["name"]] = doc
    return docs


def predict(df: pd.DataFrame, docs: dict[str, dict], duration: float, warmup: float,
            calibration=None, suffix: str = "") -> pd.DataFrame:
    """Add the airtime model's (and the paper model's) predictions to measured rows,
    at the stored positions and demands: no ns-3 run, so a model change is measured
    against the same simulations."""
    queues = Queues(warmup_s=warmup, duration_s=duration)
    out = df.copy()
    cols = {k: [] for k in ("predicted_mbps", "predicted_served", "predicted_mcs",
                            "predicted_delay_ms", "saturated", "paper_mbps")}
    index = []
    for (scene, load, pos, run), g in out.groupby(["scene", "load", "position", "run"], sort=False):
        doc = docs["porto" if scene.startswith("porto") else scene]
        sc = load_scene(doc)
        demands = dict(zip(g.ue, g.demand_mbps))
        xyz = [float(g.x.iloc[0]), float(g.y.iloc[0]), float(g.z.iloc[0])]
        air = evaluate_at(sc, demands, xyz, model=AirtimeModel.for_scene(
            sc, queues=queues, calibration=calibration))
        paper = evaluate_at(sc, demands, xyz)
        pred = {u["id"]: u for u in air.ues}
        pap = {u["id"]: u for u in paper.ues}
        for i, ue in zip(g.index, g.ue):
            p = pred[ue]
            index.append(i)
            cols["predicted_mbps"].append(p["rate_mbps"])
            cols["predicted_served"].append(bool(p["served"]))
            cols["predicted_mcs"].append(p.get("link_mcs"))
            cols["predicted_delay_ms"].append(p.get("predicted_delay_ms"))
            cols["saturated"].append(bool(p.get("saturated")))
            cols["paper_mbps"].append(pap[ue]["rate_mbps"])
    pred = pd.DataFrame(cols, index=index)
    for k in pred:
        if not (suffix and k == "paper_mbps"):
            out[k + suffix] = pred[k]
    if not suffix:
        # the service rule of the code, not of the CSV (optimizer.service)
        out["measured_served"] = served_mask_of(out)
    return out


def failure_lines(failures: pd.DataFrame, csv_name: str) -> list[str]:
    """The report's account of the runs ns-3 did not finish (left out of every error)."""
    if failures.empty:
        return ["ns-3 finished every run.", ""]
    out = [f"ns-3 did not finish {len(failures)} run(s); they are left out of every error "
           f"above (`{csv_name}`):", ""]
    for f in failures.itertuples():
        out.append(f"* {f.scene} {f.load} `{f.position}` run {f.run} "
                   f"({f.duration_s - f.warmup_s:g} s window): {f.error}")
    return out + [""]


#: The bench's positions per case, in its order (random_cases).
POSITION_ORDER = ("vtopa-paper", "vtopa-airtime", "centroid")


def long_positions(df: pd.DataFrame, n: int) -> pd.DataFrame:
    """The positions that get long runs: every porto position (all saturated), then
    the first ``n`` random saturated positions in the bench's order (scene, then
    POSITION_ORDER: the ones ``--repeats`` runs twice come first)."""
    cols = ["set", "scene", "load", "position"]
    porto = df[df.set == "porto"][cols].drop_duplicates().sort_values(["scene", "position"])
    keys = df[(df.set == "random") & (df.load == "saturated")][cols].drop_duplicates()
    rank = keys.scene.str.split("-").str[1].astype(int) * len(POSITION_ORDER) + keys.position.map(
        {p: i for i, p in enumerate(POSITION_ORDER)}).fillna(len(POSITION_ORDER))
    random = keys.assign(rank=rank).sort_values("rank").head(n).drop(columns="rank")
    return pd.concat([porto, random], ignore_index=True)


def run_long(df: pd.DataFrame, docs: dict[str, dict], seconds: float, warmup: float,
             jobs: int | None, positions: int, runs: int = 3) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The porto positions and the first ``positions`` random saturated ones
    (:func:`long_positions`), each run ``runs`` times (runs 1..runs, other seeds) with a long window (``seconds`` of
    measurement after ``warmup``): what a station gets over many DCF cycles, against
    which a per-UE model is judged.  One 1-s window of a saturated position is itself
    +-30 % per UE, and one 10-s window still about 7 % (two of them differ by 10 %),
    so the truth is the mean of the runs."""
    cases = []
    for _, k in long_positions(df, positions).iterrows():
        g = df[(df.run == 1) & (df.scene == k.scene) & (df.load == k.load)
               & (df.position == k.position)]
        cases.append({"set": k.set, "scene": k.scene, "load": k.load,
                      "doc": docs["porto" if k.scene.startswith("porto") else k.scene],
                      "demands": dict(zip(g.ue, g.demand_mbps)),
                      "positions": {k.position: [float(g.x.iloc[0]), float(g.y.iloc[0]),
                                                 float(g.z.iloc[0])]}})
    return run_all(cases, warmup + seconds, warmup, jobs, runs=tuple(range(1, runs + 1)))


def long_window(df: pd.DataFrame, long: pd.DataFrame) -> pd.DataFrame:
    """Per UE and aggregate, against the mean of each position's long runs: the model,
    one short run, and (where a position has two long runs or more) one long run
    against the mean of the others (ns-3's own spread at that window, the floor of
    the model's error).  Per UE over the UEs served in every long run of their
    position; a position keeps the runs ns-3 finished."""
    pos = ["scene", "load", "position"]
    keys = pos + ["ue"]
    n_runs = long.groupby(pos).run.nunique().rename("k")
    per_ue = long.groupby(keys).agg(mean=("measured_mbps", "mean"), n=("run", "nunique"),
                                    served=("measured_served", "all")).join(n_runs, on=pos)
    per_ue = per_ue[per_ue.n == per_ue.k]
    a = df[df.run == 1].merge(per_ue.reset_index(), on=keys)
    if a.empty:
        return pd.DataFrame()
    ref = a["mean"]
    ok = a.served & (ref > 0)
    agg = a.groupby(pos).agg(p=("predicted_mbps", "sum"), m=("measured_mbps", "sum"),
                             lg=("mean", "sum"))
    ks = sorted(set(n_runs.reindex(agg.index).astype(int)))
    row = {"positions": len(agg), "UE-positions": int(ok.sum()),
           "long window s": float((long.duration_s - long.warmup_s).iloc[0]),
           "long runs": f"{ks[0]}" if len(ks) == 1 else f"{ks[0]}-{ks[-1]}",
           "per-UE, model vs mean of long runs, MAE %":
               100 * ((a.predicted_mbps - ref).abs() / ref)[ok].mean()}
    if ks[-1] >= 2:
        mine = a[ok & (a.k >= 2)].set_index(keys)
        wide = long.pivot_table(index=keys, columns="run", values="measured_mbps").reindex(
            mine.index)
        total, k = wide.sum(axis=1), wide.notna().sum(axis=1)
        dev = [((wide[r] - (total - wide[r]) / (k - 1)).abs() / ((total - wide[r]) / (k - 1)))
               for r in wide.columns]
        row["per-UE, one long run vs mean of the others, MAE %"] = 100 * float(
            pd.concat(dev).dropna().mean())
        # E[(p - mean)^2] = (p - truth)^2 + var / k: the model's own rms error, the
        # mean's sampling noise (from the runs' spread) taken out
        var, m = wide.var(axis=1, ddof=1) / k, mine["mean"]
        row["per-UE, model rms %, the long runs' noise removed"] = 100 * math.sqrt(max(
            0.0, float((((mine.predicted_mbps - m) / m) ** 2).mean() - (var / m ** 2).mean())))
    row.update({
        "per-UE, short run vs mean of long runs, MAE %":
            100 * ((a.measured_mbps - ref).abs() / ref)[ok].mean(),
        "aggregate, model vs mean of long runs, MAE %": 100 * ((agg.p - agg.lg).abs() / agg.lg).mean(),
        "aggregate, short run vs mean of long runs, MAE %":
            100 * ((agg.m - agg.lg).abs() / agg.lg).mean()})
    return pd.DataFrame([row])


def long_table(df: pd.DataFrame, long: pd.DataFrame) -> pd.DataFrame:
    """:func:`long_window` per data set (porto, random saturated) and over both."""
    parts = [(f"{st} / {ld}", long[(long.set == st) & (long.load == ld)])
             for st, ld in long[["set", "load"]].drop_duplicates().sort_values(["set", "load"])
             .itertuples(index=False)]
    if len(parts) > 1:
        parts.append(("all", long))
    rows = [long_window(df, part).assign(data=name) for name, part in parts]
    rows = [r for r in rows if len(r)]
    if not rows:
        return pd.DataFrame()
    out = pd.concat(rows, ignore_index=True)
    return out[["data"] + [c for c in out.columns if c != "data"]]


def served_mask_of(rows: pd.DataFrame) -> pd.Series:
    """The service rule of the code (optimizer.service) per position of measured rows."""
    out = pd.Series(False, index=rows.index)
    for _, g in rows.groupby(["scene", "load", "position", "run"], sort=False):
        out[g.index] = served_mask(g.measured_mbps.to_numpy(float), g.demand_mbps.to_numpy(float))
    return out


def noise_floor(df: pd.DataFrame) -> pd.DataFrame:
    """ns-3 against itself: run 1 vs run 2 at the repeated positions (aggregate and per UE,
    over the UEs served in both), and the model against the mean of the two runs."""
    rep = df[df.run == 2]
    if rep.empty:
        return pd.DataFrame()
    keys = ["scene", "load", "position", "ue"]
    a = df[df.run == 1].merge(rep[keys + ["measured_mbps", "measured_served"]], on=keys,
                              suffixes=("", "_2"))
    both = a[a.measured_served & a.measured_served_2].copy()
    mean = (both.measured_mbps + both.measured_mbps_2) / 2.0
    per_ue_runs = ((both.measured_mbps - both.measured_mbps_2).abs() / mean)
    per_ue_model = ((both.predicted_mbps - mean).abs() / mean)
    agg = a.groupby(["scene", "load", "position"]).agg(
        m1=("measured_mbps", "sum"), m2=("measured_mbps_2", "sum"), p=("predicted_mbps", "sum"))
    agg = agg[(agg.m1 > 0) & (agg.m2 > 0)]
    mean_agg = (agg.m1 + agg.m2) / 2.0
    return pd.DataFrame([{
        "positions": len(agg), "UE-positions": len(both),
        "aggregate, run 1 vs run 2, mean %": 100 * ((agg.m1 - agg.m2).abs() / mean_agg).mean(),
        "aggregate, model vs mean of runs, MAE %": 100 * ((agg.p - mean_agg).abs() / mean_agg).mean(),
        "per-UE, run 1 vs run 2, mean %": 100 * per_ue_runs.mean(),
        "per-UE, model vs mean of runs, MAE %": 100 * per_ue_model.mean(),
    }])


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    """Errors per data set and load (and over everything held out), against run 1."""
    if "run" in df:
        df = df[df.run == 1]
    pos = (df.groupby(["set", "scene", "load", "position"], sort=False)
           .agg(measured=("measured_mbps", "sum"), predicted=("predicted_mbps", "sum"),
                paper=("paper_mbps", "sum")).reset_index())
    # relative errors where ns-3 carried something (a position where nothing arrives,
    # predicted as such, is counted by the served columns)
    pos = pos[pos.measured > 0].copy()
    pos["agg_err"] = (pos.predicted - pos.measured).abs() / pos.measured
    pos["paper_err"] = (pos.paper - pos.measured).abs() / pos.measured
    served = df[df.measured_served]
    served = served.assign(ue_err=(served.predicted_mbps - served.measured_mbps).abs()
                           / served.measured_mbps)
    both = df[df.measured_served & df.predicted_served & df.measured_mcs.notna()]
    rows = []
    groups = [("all", df, pos, served, both)]
    for (s, ld), g in df.groupby(["set", "load"], sort=False):
        groups.append((f"{s} / {ld}", g, pos[(pos.set == s) & (pos.load == ld)],
                       served[(served.set == s) & (served.load == ld)],
                       both[(both.set == s) & (both.load == ld)]))
    for name, g, p, sv, b in groups:
        rows.append({
            "data": name, "positions": len(p), "UE-positions": len(g),
            "aggregate MAE %": 100 * p.agg_err.mean(), "aggregate max %": 100 * p.agg_err.max(),
            "per-UE MAE %": 100 * sv.ue_err.mean() if len(sv) else np.nan,
            # the UEs the model gives their demand, and those it saturates (DCF shares,
            # where one run's 1-s window is itself noisy: see the run-twice table)
            "per-UE MAE %, demand met": 100 * sv.ue_err[~sv.saturated.astype(bool)].mean()
            if (~sv.saturated.astype(bool)).any() else np.nan,
            "per-UE MAE %, saturated": 100 * sv.ue_err[sv.saturated.astype(bool)].mean()
            if sv.saturated.astype(bool).any() else np.nan,
            "served exact %": 100 * (g.measured_served == g.predicted_served).mean(),
            "MCS exact %": 100 * (b.measured_mcs.astype(int) == b.predicted_mcs.astype(int)).mean()
            if len(b) else np.nan,
            "paper model aggregate MAE %": 100 * p.paper_err.mean(),
        })
    return pd.DataFrame(rows)


def _cpu_seconds(call, repeats: int = 3) -> tuple[float, object]:
    """Median CPU seconds of ``call()`` in this process (one core: the search is
    single-threaded numpy), and its last result; CPU time, not wall, so that other
    work on the machine does not inflate it."""
    times, out = [], None
    for _ in range(repeats):
        t = time.process_time()
        out = call()
        times.append(time.process_time() - t)
    return float(np.median(times)), out


def timing() -> list[str]:
    """PSO and exhaustive with the airtime model per porto case, one core (CPU time)."""
    sc = load_scene(SCENES_DIR / "porto.json")
    cases = load_cases(SCENES_DIR / "cases.json", sc)
    rows = ["| case | PSO (airtime, served-throughput) CPU s | exhaustive CPU s | same position | "
            "R_pso / R_exh |", "|---|---|---|---|---|"]
    for name in ("A", "B", "C"):
        d = cases[name].demands_mbps
        place(sc, d, method="pso", model="airtime", objective="served-throughput")  # warm
        tp, p = _cpu_seconds(lambda: place(sc, d, method="pso", model="airtime",
                                           objective="served-throughput"))
        te, e = _cpu_seconds(lambda: place(sc, d, method="exhaustive", model="airtime",
                                           objective="served-throughput"), repeats=1)
        rows.append(f"| {name} | {tp:.2f} | {te:.2f} | {list(p.position) == list(e.position)} | "
                    f"{p.aggregate_mbps / e.aggregate_mbps:.4f} |")
    return rows


def figure(df: pd.DataFrame, out: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if "run" in df:
        df = df[df.run == 1]
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.2))
    pos = (df.groupby(["set", "scene", "load", "position"], sort=False)
           .agg(measured=("measured_mbps", "sum"), predicted=("predicted_mbps", "sum"),
                paper=("paper_mbps", "sum")).reset_index())
    hi = float(max(pos.measured.max(), pos.predicted.max()) * 1.05)
    ax = axes[0]
    ax.plot([0, hi], [0, hi], color="0.6", linestyle=":", linewidth=1)
    for (s, ld), g in pos.groupby(["set", "load"]):
        ax.scatter(g.measured, g.predicted, s=18, marker={"porto": "s"}.get(s, "o"),
                   label=f"{s}, {ld}", alpha=0.8)
    ax.set_xlabel("aggregate throughput, ns-3 (Mbit/s)")
    ax.set_ylabel("aggregate throughput, airtime model (Mbit/s)")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("airtime model vs ns-3, per position", fontsize=10)
    ax = axes[1]
    hi2 = float(max(df.measured_mbps.max(), df.predicted_mbps.max()) * 1.05)
    ax.plot([0, hi2], [0, hi2], color="0.6", linestyle=":", linewidth=1)
    ax.scatter(df.measured_mbps, df.predicted_mbps, s=8, alpha=0.5, marker=".")
    ax.set_xlabel("per-UE throughput, ns-3 (Mbit/s)")
    ax.set_ylabel("per-UE throughput, airtime model (Mbit/s)")
    ax.set_title(f"per UE ({len(df)} UE-positions)", fontsize=10)
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def _shown(path: str | Path) -> Path:
    """A path as a report shows it: relative to the clone when inside it (no
    machine-specific prefix in a committed report)."""
    p = Path(path).resolve()
    return p.relative_to(ROOT) if p.is_relative_to(ROOT) else Path(path)


def _beside(ues_csv: Path, suffix: str) -> Path:
    """The file an earlier invocation wrote beside its ``<out>-ues.csv``, e.g. the
    ``-long-ues.csv`` or ``-failures.csv`` of the same out."""
    return ues_csv.with_name(ues_csv.stem.replace("-ues", "") + suffix)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="./vtopa bench airtime", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=20, help="random scenes (default 20)")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated s per run (default 3)")
    ap.add_argument("--warmup", type=float, default=1.0, help="warm-up s per run (default 1)")
    ap.add_argument("-j", "--jobs", type=int, default=None, help="parallel runs (default: all cores)")
    ap.add_argument("-o", "--out", type=Path, default=RESULTS / "airtime.md")
    ap.add_argument("--repeats", type=int, default=20,
                    help="random saturated positions run a second time, for ns-3's own "
                         "run-to-run spread (default 20)")
    ap.add_argument("--from-csv", type=Path, default=None,
                    help="re-make the report from the measurements of an earlier run "
                         "(<out>-ues.csv) instead of running ns-3 again: the model's "
                         "predictions and the optimiser timing are computed anew")
    ap.add_argument("--calibration", type=Path, default=None, metavar="TABLE",
                    help="the calibration table to predict with (default: the shipped one), "
                         "e.g. a re-fit to compare with the shipped table on the same runs")
    ap.add_argument("--long", type=float, default=0.0, metavar="S",
                    help="run the porto positions and random saturated ones again with S s "
                         "of measurement "
                         "(written to <out>-long-ues.csv) and compare the model and the "
                         "short runs with the mean of those runs (default 0: off; with "
                         "--from-csv, a <csv stem>-long-ues.csv beside the CSV is read "
                         "instead of running ns-3)")
    ap.add_argument("--long-runs", type=int, default=3, metavar="K",
                    help="runs (seeds) per long position (default 3)")
    ap.add_argument("--long-positions", type=int, default=None, metavar="N",
                    help="the first N random saturated positions get long runs, beside "
                         "every porto position (default: --repeats)")
    ap.add_argument("--no-timing", action="store_true",
                    help="skip the optimiser timing (PSO and exhaustive per porto case)")
    args = ap.parse_args(argv)
    if args.long_runs < 1 or (args.long_positions is not None and args.long_positions < 1):
        ap.error("--long-runs and --long-positions: expected a whole number >= 1")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cal = load_calibration(args.calibration)
    warnings = check_calibration(cal, AirtimeModel().mac, simulator_identity())
    for w in warnings:
        print(f"warning: {w}")
    t0 = time.perf_counter()
    stem = args.out.with_suffix("")
    failures_csv = stem.with_name(stem.name + "-failures.csv")
    if args.from_csv is not None:
        df = pd.read_csv(args.from_csv)
        stored_failures = _beside(args.from_csv, "-failures.csv")
        failures = (pd.read_csv(stored_failures) if stored_failures.is_file()
                    else pd.DataFrame(columns=FAILURE_COLUMNS))
        wall = float("nan")
    else:
        cases = porto_cases() + random_cases(args.scenes)
        partial = stem.with_name(stem.name + "-ues.partial.csv")
        df, failures = run_all(cases, args.duration, args.warmup, args.jobs, args.repeats,
                               partial=partial)
        partial.unlink(missing_ok=True)   # the full table is written below
        wall = time.perf_counter() - t0
    measured = [c for c in df.columns if not c.startswith(("predicted_", "paper_", "saturated"))]
    df = df[measured]
    if "x" not in df:
        raise SystemExit(f"{args.from_csv}: no positions (x, y, z) stored; re-run the bench")
    n_random = 1 + max([int(s.split("-")[1]) for s in df.scene.unique() if s.startswith("random-")],
                       default=-1)
    docs = scene_docs(n_random)
    dur, wup = float(df.duration_s.iloc[0]), float(df.warmup_s.iloc[0])
    df = predict(df, docs, dur, wup, cal)
    import dataclasses
    per_n = predict(df, docs, dur, wup, dataclasses.replace(cal, dcf=None), suffix="_pern")
    df.to_csv(stem.with_name(stem.name + "-ues.csv"), index=False)
    png = figure(df, stem.with_name(stem.name + "-scatter.png"))
    from harness.aggregate import to_markdown
    table = summarise(df)
    if cal.dcf is not None:
        alt = per_n.drop(columns=[c for c in per_n if c.startswith("predicted_") and
                                  not c.endswith("_pern")] + ["saturated"])
        alt = alt.rename(columns={c: c[:-5] for c in alt if c.endswith("_pern")})
        prev = summarise(alt)
        prev["data"] = prev["data"] + " (per-N contention table)"
        table = pd.concat([table, prev[prev.data.str.startswith(("all", "random"))]],
                          ignore_index=True)
    noise = noise_floor(df)
    long_csv = stem.with_name(stem.name + "-long-ues.csv")
    long_note = ""
    stored = _beside(args.from_csv, "-long-ues.csv") if args.from_csv is not None else None
    if args.long > 0:
        long, long_failed = run_long(df, docs, args.long, wup, args.jobs,
                                     args.long_positions or args.repeats, args.long_runs)
        long.to_csv(long_csv, index=False)
        failures = pd.concat([failures, long_failed], ignore_index=True)
    elif stored is not None and stored.is_file():
        long = pd.read_csv(stored)
        long_note = f"; long runs read from `{stored.name}` (made by `--long` earlier)"
        if stored.resolve() != long_csv.resolve():
            long.to_csv(long_csv, index=False)
    else:
        long = pd.DataFrame()
    if len(long):
        long = long.assign(measured_served=served_mask_of(long))
    against_long = long_table(df, long) if len(long) else pd.DataFrame()
    failures.to_csv(failures_csv, index=False)
    lines = ["# Airtime model vs ns-3 (held-out scenes)", "",
             f"{df.groupby(['scene', 'load', 'position']).ngroups} positions, {len(df)} UE-positions; "
             f"one ns-3 run of {dur:g} s ({wup:g} s warm-up) each; "
             f"calibration `{_shown(cal.source)}` ({cal.simulator.get('simulator_id')}).",
             "Errors: aggregate |sum pred - sum meas| / sum meas per position; per-UE "
             "|pred - meas| / meas over the UEs ns-3 serves (optimizer.service: >= 10 % of "
             "min(demand, the best-off UE's throughput)); served and "
             "MCS exact per UE-position (MCS where both serve the UE).", "",
             to_markdown(table, ".1f"), "",
             "Contention: Bianchi's model with three scales fitted by `./vtopa calibrate` "
             "(the rows without a suffix); the per-N table of the same calibration runs "
             "beside it.", "",
             *(["ns-3 against itself (the floor of any per-UE error against one run): "
                "random saturated positions run twice, and the model against the mean of "
                "the two runs:", "", to_markdown(noise, ".1f"), ""] if len(noise) else []),
             *(["Saturated positions against the mean of their long runs (the model's "
                "per-UE error against what a station gets over many DCF cycles, the "
                "truth the per-UE target is judged by; one long run's and one short "
                "run's error beside it, ns-3's own spread at each window):", "",
                to_markdown(against_long, ".1f"), ""] if len(against_long) else []),
             *([] if args.no_timing else
               ["Optimiser time with the airtime model: CPU seconds in one process (single-threaded), the median of 3 PSO runs after a warm-up, one exhaustive run:", "", *timing(), ""]),
             f"Targets (issue 10): aggregate MAE <= 3 %, max <= 10 %; per-UE MAE <= 8 %; served "
             f"and MCS exact >= 99 %.", "",
             *failure_lines(failures, failures_csv.name),
             f"Figure: `{_shown(png)}`; "
             f"data: `{stem.name}-ues.csv`.",
             (f"Wall time {wall / 60:.1f} min" if wall == wall else
              f"Report re-made from `{args.from_csv}` (the ns-3 runs of an earlier invocation)")
             + long_note + f"; warnings: {'; '.join(warnings) or 'none'}."]
    write_report(args.out.stem, lines, "./vtopa bench airtime " + " ".join(argv or sys.argv[1:]),
                 args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

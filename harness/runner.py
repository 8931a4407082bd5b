"""Run a campaign: plan, execute what the store lacks, retry failures once,
then write the tables, figures and manifest.

Stopping it (Ctrl-C, a kill, a crash) loses at most the runs in flight: every
finished run is already in the store, and the next invocation runs only the
missing ones.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from scenes.names import slug

from . import aggregate
from .campaign import Campaign, CampaignError, campaign_identity, scene_digests
from .executors import LocalExecutor, DaskExecutor, Outcome
from .simulate import expected_cost
from .ns3_install import POINTER_FILE, REPO_ROOT, installed_prefix
from .plan import Plan, PlannedRun, canonical, make_plan, simulator_id
from .report import after_campaign
from .store import ResultStore, StoreError, inside, result_problem, write_json_atomic

MANIFEST = "manifest.json"


class OtherCampaignError(CampaignError):
    """The output directory holds another campaign's results (exit status 2)."""


@dataclass
class Report:
    out_dir: Path
    runs_total: int = 0
    runs_reused: int = 0
    runs_executed: int = 0
    runs_failed: int = 0
    failures: list[dict[str, Any]] = field(default_factory=list)
    interrupted: bool = False
    summary: pd.DataFrame | None = None
    headline: pd.DataFrame | None = None
    figures: list[Path] = field(default_factory=list)


def git_commit(out_dir: Path | None = None) -> dict[str, Any]:
    """The commit the results come from, and whether tracked files differ from it.
    The output directory itself is left out: re-running into committed results
    changes those files, not the code that made them."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=REPO_ROOT, capture_output=True, text=True).stdout

    commit = git("rev-parse", "HEAD").strip()
    spec = ["--", "."]
    if out_dir is not None:
        try:
            spec.append(f":(exclude){Path(out_dir).resolve().relative_to(REPO_ROOT.resolve()).as_posix()}")
        except ValueError:
            pass  # outside the clone: nothing to leave out
    changed = [ln for ln in git("status", "--porcelain", "--untracked-files=no", *spec).splitlines() if ln]
    return {"commit": commit or None, "dirty": bool(changed),
            "changed": [line[3:] for line in changed[:10]]}


def _ns3_info() -> dict[str, Any]:
    if POINTER_FILE.is_file():
        info = json.loads(POINTER_FILE.read_text())
        return {"version": info.get("version"), "prefix": info.get("prefix"), "key": info.get("key")}
    return {"version": None}


class _Progress:
    """A tqdm bar with ETA over the runs to execute (plain lines without a TTY)."""

    def __init__(self, total: int, enabled: bool):
        self.bar = None
        if enabled and total:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="run", desc="simulating", dynamic_ncols=True,
                            mininterval=0.5, file=sys.stderr)

    def update(self, failed: int) -> None:
        if self.bar is not None:
            self.bar.set_postfix(failed=failed, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _failure_record(run: PlannedRun, errors: list[dict[str, Any]]) -> dict[str, Any]:
    return {"key": run.key, "scene": run.scene, "workload": run.workload, "radio": run.radio,
            "position": run.position, "run": run.run, "attempts": len(errors),
            "message": errors[-1]["message"], "stderr": errors[-1].get("stderr", ""),
            "bad_spec": errors[-1].get("bad_spec", False), "errors": errors,
            "when": dt.datetime.now().isoformat(timespec="seconds")}


def _rate(pairs: list[tuple[dict[str, Any], dict[str, Any]]]) -> float | None:
    """Median wall seconds per unit of :func:`expected_cost` over (spec, result) pairs."""
    rates = [float(res["wall_seconds"]) / expected_cost(spec) for spec, res in pairs
             if isinstance(res.get("wall_seconds"), (int, float)) and expected_cost(spec) > 0]
    return float(pd.Series(rates).median()) if rates else None


def stored_rate(store: ResultStore, done: list[PlannedRun], most: int = 200) -> float | None:
    """The rate of the runs already stored (their own wall times), or None: this
    campaign's reused runs, else any run in the store (an older simulator build's
    runs still time this machine)."""
    pairs = [(r.spec, store.load_result(r.key)) for r in done[:most]]
    if not pairs and store.runs.is_dir():
        for path in sorted(store.runs.glob("*.json"))[:most]:
            spec_path = store.specs / path.name
            if spec_path.is_file() and result_problem(path.stem, path) is None:
                try:
                    pairs.append((json.loads(spec_path.read_text()), json.loads(path.read_text())))
                except (OSError, ValueError):
                    continue
    return _rate(pairs)


def _workers(executor: LocalExecutor | DaskExecutor) -> int:
    info = executor.describe()
    return max(1, int(info.get("workers") or info.get("jobs") or getattr(executor, "jobs", 1) or 1))


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def estimate_message(runs: list[PlannedRun], rate: float | None, workers: int,
                     source: str = "stored run times") -> str:
    """The time the runs will take on ``workers``, or what the estimate will come from."""
    if rate is None:
        return (f"{len(runs)} runs to execute on {workers} workers; time estimate after the first "
                "run (no stored run times)")
    total = rate * sum(expected_cost(r.spec) for r in runs)
    longest = rate * max(expected_cost(r.spec) for r in runs)
    return (f"{len(runs)} runs to execute on {workers} workers: about "
            f"{_duration(max(total / workers, longest))} (from {source})")


def execute(plan: Plan, store: ResultStore, executor: LocalExecutor | DaskExecutor, timeout: float | None,
            report: Report, show_progress: bool = True, log: Callable[[str], None] = print) -> None:
    """Run every planned run without a result, longest first; retry each failure once."""
    unique: dict[str, PlannedRun] = {}
    for run in plan.runs:
        unique.setdefault(run.key, run)
    report.runs_total = len(unique)
    missing = [run for run in unique.values() if not store.has_result(run.key)]
    report.runs_reused = report.runs_total - len(missing)
    # Longest first: the last runs to finish are short ones, so no worker idles for long.
    missing.sort(key=lambda r: expected_cost(r.spec), reverse=True)
    for run in missing:
        store.save_spec(run.key, run.spec)
    workers = _workers(executor)
    todo = {r.key for r in missing}
    rate = stored_rate(store, [r for r in unique.values() if r.key not in todo])
    if missing:
        log(estimate_message(missing, rate, workers))
    progress = _Progress(len(missing), show_progress)
    errors: dict[str, list[dict[str, Any]]] = {}
    try:
        pending = missing
        for attempt in (1, 2):
            retry = []
            outcomes = executor.run(((r.key, r.spec) for r in pending), timeout)
            for key, result, error, _seconds in outcomes:
                run = unique[key]
                if result is not None:
                    store.save_result(key, result)
                    report.runs_executed += 1
                    progress.update(report.runs_failed)
                    if rate is None and len(missing) > workers:
                        rate = _rate([(run.spec, result)])
                        left = [r for r in missing if not store.has_result(r.key)]
                        if rate is not None and left:
                            log(estimate_message(left, rate, workers, "the first run"))
                    continue
                errors.setdefault(key, []).append(error)
                if attempt == 1:
                    retry.append(run)
                else:
                    record = _failure_record(run, errors[key])
                    store.save_failure(key, record)
                    report.failures.append(record)
                    report.runs_failed += 1
                    report.runs_executed += 1
                    progress.update(report.runs_failed)
            if not retry:
                break
            pending = retry
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        progress.close()


def _offsets_of(plan: Plan) -> dict[str, list[str]]:
    """Method position -> the positions its "up to" compares it with: its own offsets,
    or (a method without any, like RLTOPA) every fixed and offset position."""
    others = [p.name for p in plan.positions if p.kind != "method"]
    out = {}
    for ref in (p.name for p in plan.positions if p.kind == "method"):
        out[ref] = [p.name for p in plan.positions if p.kind == "offset" and p.base == ref] or others
    return out


def _headline(plan: Plan, improvement: pd.DataFrame) -> pd.DataFrame:
    """The "up to" table: each optimiser's position against its own offsets (the paper's
    comparison), or, for a method without offsets of its own (RLTOPA), all fixed and
    offset positions."""
    compared = _offsets_of(plan)
    parts = [aggregate.headline_table(improvement[improvement["reference"] == ref],
                                      compared.get(ref) or None)
             for ref in improvement["reference"].unique()]
    parts = [p for p in parts if not p.empty]
    if not parts:
        return pd.DataFrame()
    # A column that is all-NA in one part (no paper number for RLTOPA in A) would set the
    # dtype differently in future pandas: leave such columns out, then restore the order.
    columns = list(dict.fromkeys(c for p in parts for c in p.columns))
    return (pd.concat([p.dropna(axis=1, how="all") for p in parts], ignore_index=True)
            .reindex(columns=columns))


def write_outputs(plan: Plan, store: ResultStore, out_dir: Path, report: Report,
                  draw_figures: bool = True) -> None:
    """Consolidated tables, figures (unless not ``draw_figures``) and the optimiser's placements."""
    labelled = [(run, store.load_result(run.key)) for run in plan.runs if store.has_result(run.key)]
    runs, ues = aggregate.run_rows(labelled)
    tables = inside(out_dir, out_dir / "tables")  # not a link that leads out of --out
    tables.mkdir(parents=True, exist_ok=True)
    runs.to_csv(tables / "runs.csv", index=False)
    ues.to_csv(tables / "ues.csv", index=False)
    report.summary = aggregate.summary_table(runs)
    report.summary.to_csv(tables / "summary.csv", index=False)
    # Each optimiser's position is compared with every other; the headline
    # ("up to") compares it with the fixed and offset positions only, as the paper does.
    methods = [p.name for p in plan.positions if p.kind == "method"]
    improvement = aggregate.improvement_tables(runs, methods or ["optimal"])
    improvement.to_csv(tables / "improvement.csv", index=False)
    report.headline = (_headline(plan, improvement) if not improvement.empty else pd.DataFrame())
    report.headline.to_csv(tables / "headline.csv", index=False)
    prediction = aggregate.prediction_table(plan.groups, ues)
    prediction.to_csv(tables / "prediction.csv", index=False)
    prediction_by_position = aggregate.prediction_summary(prediction)
    prediction_by_position.to_csv(tables / "prediction-summary.csv", index=False)
    md = ["# Results", "", "## Per position", "", aggregate.to_markdown(report.summary),
          "## Improvement of each optimiser's position over the others (%, 95 % bootstrap CI "
          "over runs)", "",
          aggregate.to_markdown(_compact_improvement(improvement)),
          "## Largest gains beside the paper's headline numbers", "",
          "The `*_same_service*` columns compare only with positions that serve at least as many "
          "UEs (>= 10 % of their demand) as the reference; `served_ues_*` say how many each side "
          "serves (median over runs).", "", aggregate.to_markdown(report.headline),
          "## The airtime model's prediction vs ns-3, per position", "",
          aggregate.to_markdown(prediction_by_position, ".1f"),
          "## The prediction vs ns-3, per UE", "", aggregate.to_markdown(prediction, ".2f")]
    (tables / "results.md").write_text("\n".join(md))
    (tables / "improvement.md").write_text(aggregate.to_markdown(_compact_improvement(improvement)))
    (tables / "prediction.md").write_text(aggregate.to_markdown(prediction, ".2f"))
    if draw_figures:
        _draw_figures(plan, out_dir, report, runs, ues)
    for g in plan.groups:
        name = f"{g.scene}-{g.workload}" + (f"-radio{g.radio}" if len({x.radio for x in plan.groups}) > 1 else "")
        write_json_atomic(out_dir / "placements" / f"{slug(name)}.json",
                          {"positions": g.positions, "uavs": g.uavs, "placements": g.placements,
                           "predictions": g.predictions},
                          root=out_dir)


def _draw_figures(plan: Plan, out_dir: Path, report: Report, runs: pd.DataFrame, ues: pd.DataFrame) -> None:
    """The campaign's figures in out_dir/figures/, drawn again only when their tables changed.
    (matplotlib is imported here: a campaign run without figures does not load it.)"""
    from . import figures

    fig_dir = inside(out_dir, out_dir / "figures")
    offsets = _offsets_of(plan)

    def draw() -> list[Path]:
        paths = figures.campaign_figures(runs, fig_dir, ues) if not runs.empty else []
        return paths + figures.load_sweep_figures(runs, offsets, fig_dir)

    report.figures = figures.drawn_once(
        fig_dir, [runs.to_csv(index=False), ues.to_csv(index=False),
                  canonical(offsets)], draw)


def _compact_improvement(improvement: pd.DataFrame) -> pd.DataFrame:
    if improvement.empty:
        return improvement
    out = improvement[["scene", "workload", "radio", "reference", "position", "runs_optimal",
                       "runs_other"]].copy()
    # Service beside the gains: a gain over a position that drops UEs is not like for like.
    out["served UEs ref/other"] = [f"{a:g} / {b:g}" if pd.notna(a) and pd.notna(b) else "-"
                                   for a, b in zip(improvement["served_ues_reference"],
                                                   improvement["served_ues_other"])]
    out["Jain ref/other"] = [f"{a:.2f} / {b:.2f}" if pd.notna(a) and pd.notna(b) else "-"
                             for a, b in zip(improvement["jain_index_reference"],
                                             improvement["jain_index_other"])]
    for col, label in (("median_throughput_gain", "thr gain median"), ("mean_throughput_gain", "thr gain mean"),
                       ("median_delay_reduction", "delay red. median"), ("mean_delay_reduction", "delay red. mean")):
        out[label] = [f"{v:+.1f} [{lo:+.1f}, {hi:+.1f}]" if pd.notna(v) else "n/a"
                      for v, lo, hi in zip(improvement[f"{col}_pct"], improvement[f"{col}_ci_low"],
                                           improvement[f"{col}_ci_high"])]
    return out


def _previous_manifest(path: Path) -> dict[str, Any]:
    """The manifest so far; an unreadable one starts a new history (kept aside)."""
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
        if isinstance(data, dict) and isinstance(data.get("invocations", []), list):
            return data
    except (ValueError, RecursionError):
        pass
    path.replace(path.with_name(path.name + ".corrupt"))
    return {}


def _invocation_id(started: float) -> str:
    return f"{os.getpid()}@{started:.6f}"


def record_start(out_dir: Path, started: float, command: list[str]) -> None:
    """Enter this invocation in the manifest's history as running: a runner
    killed with SIGKILL cannot write its entry at the end.  Entries still
    running from earlier invocations were killed (this process holds the lock)."""
    path = out_dir / MANIFEST
    manifest = _previous_manifest(path) or {"format": "vtopa-manifest/1"}
    history = [dict(i, status="killed") if i.get("status") == "running" else i
               for i in manifest.get("invocations", [])]
    history.append({"id": _invocation_id(started), "status": "running",
                    "started": dt.datetime.fromtimestamp(started).isoformat(timespec="seconds"),
                    "command": command})
    write_json_atomic(path, {**manifest, "invocations": history})


def write_manifest(campaign: Campaign, plan: Plan | None, out_dir: Path, report: Report,
                   executor_info: dict[str, Any], started: float, command: list[str]) -> None:
    path = out_dir / MANIFEST
    previous = _previous_manifest(path)
    invocation = {
        "id": _invocation_id(started),
        "status": "interrupted" if report.interrupted else "finished",
        "started": dt.datetime.fromtimestamp(started).isoformat(timespec="seconds"),
        "seconds": round(time.time() - started, 2),
        "command": command,
        "executor": executor_info,
        "runs_total": report.runs_total,
        "runs_executed": report.runs_executed,
        "runs_reused": report.runs_reused,
        "runs_failed": report.runs_failed,
        "interrupted": report.interrupted,
    }
    manifest = {
        "format": "vtopa-manifest/1",
        "campaign": campaign.resolved(),
        "scene_digests": scene_digests(campaign),
        "git": git_commit(out_dir),
        "ns3": _ns3_info(),
        "simulator_id": plan.simulator_id if plan else None,
        "optimiser": ({f"{g.scene}/{g.workload}/radio{g.radio}": {"positions": g.positions,
                                                                  "uavs": g.uavs,
                                                                  "placements": g.placements}
                       for g in plan.groups} if plan else {}),
        "runs_total": report.runs_total,
        "runs_executed": report.runs_executed,
        "runs_reused": report.runs_reused,
        "runs_failed": report.runs_failed,
        "failures": [{k: v for k, v in f.items() if k != "errors"} for f in report.failures],
        "interrupted": report.interrupted,
        "invocations": [i for i in previous.get("invocations", []) if i.get("id") != invocation["id"]]
                       + [invocation],
    }
    write_json_atomic(path, manifest)


def stored_campaign(out_dir: Path) -> tuple[dict[str, Any], list[str] | None]:
    """The campaign whose results ``out_dir`` holds (the manifest's, else campaign.json)
    and its scene digests if the manifest has them; ({}, None) for a new directory."""
    def read(path: Path) -> dict[str, Any]:  # only reads: a corrupt file is record_start's to move
        try:
            data = json.loads(path.read_bytes().decode("utf-8")) if path.is_file() else {}
        except (OSError, ValueError, RecursionError):
            return {}
        return data if isinstance(data, dict) else {}

    manifest = read(out_dir / MANIFEST)
    stored = manifest.get("campaign")
    if not isinstance(stored, dict):
        stored = read(out_dir / "campaign.json")
    digests = manifest.get("scene_digests")
    return stored, digests if isinstance(digests, list) else None


def check_same_campaign(campaign: Campaign, out_dir: Path) -> None:
    """An OtherCampaignError if ``out_dir`` holds another campaign's results: running
    into it would mix two campaigns' runs and rewrite the other's tables and figures."""
    stored, digests = stored_campaign(out_dir)
    if not stored:
        return
    mine, theirs = campaign_identity(campaign.resolved()), campaign_identity(stored)
    differ = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
    if digests is not None and digests != scene_digests(campaign):
        differ.append("scene contents")
    if differ:
        raise OtherCampaignError(
            f"{out_dir}: holds the results of another campaign ({stored.get('name', '?')!r}; this one, "
            f"{campaign.name!r}, differs in {', '.join(differ)}). Running here would mix the two "
            "and rewrite its tables and figures: choose another directory with --out DIR, or "
            "pass --force to run into it anyway")


def run_campaign(campaign: Campaign, out_dir: Path, executor: LocalExecutor | DaskExecutor,
                 show_progress: bool = True, log: Callable[[str], None] = print,
                 command: list[str] | None = None, prune: bool = False, force: bool = False,
                 figures: bool = True) -> Report:
    """Plan, run what is missing, write the outputs and the manifest.

    prune: once every run is done, delete stored runs the plan does not name
    (an older simulator's or dropped parameters'); otherwise they are counted.
    force: run even into a directory that holds another campaign's results.
    figures: draw the figures (False: the tables, manifest and report only, figures/ is
    left as it was; drawing is most of a small campaign's time).
    """
    started = time.time()
    report = Report(out_dir)
    store = ResultStore(out_dir, log=log)
    if not force:  # before the lock: refusing must not create the directory
        check_same_campaign(campaign, out_dir)
    store.lock()  # a clear error if the directory is read-only or another runner uses it
    try:
        if not force:  # again under the lock: another runner may have written it meanwhile
            check_same_campaign(campaign, out_dir)
        _run_locked(campaign, out_dir, executor, store, report, started, show_progress, log, command, prune,
                    figures)
        after_campaign(out_dir, report, log)  # the HTML report; a failure there only warns
    finally:
        store.unlock()
    return report


def _run_locked(campaign: Campaign, out_dir: Path, executor: LocalExecutor | DaskExecutor,
                store: ResultStore, report: Report, started: float, show_progress: bool,
                log: Callable[[str], None], command: list[str] | None, prune: bool,
                figures: bool = True) -> None:
    """run_campaign's work, while this process holds the output directory's lock."""
    prefix = installed_prefix()
    plan = make_plan(campaign, simulator_id(str(prefix) if prefix else None), progress=log)
    write_json_atomic(out_dir / "campaign.json", json.loads(canonical(campaign.resolved())))
    record_start(out_dir, started, command or sys.argv)
    try:
        log(f"{campaign.name}: {len(plan.runs)} runs planned "
            f"({len(plan.groups)} scene/workload groups x {len(campaign.positions)} positions x {campaign.runs} runs)")
        execute(plan, store, executor, campaign.timeout_s, report, show_progress, log)
        if not report.interrupted:
            write_outputs(plan, store, out_dir, report, draw_figures=figures)
            if not figures:
                log(f"figures not drawn (--no-figures): {out_dir / 'figures'} is left as it was")
            keep = {r.key for r in plan.runs}
            if prune and not report.runs_failed:
                removed = store.prune(keep)
                if removed:
                    log(f"pruned {removed} stored runs that this campaign does not name")
            else:
                stale = len(store.stale_keys(keep))
                if stale:
                    log(f"{stale} stored runs in {out_dir} are not part of this campaign "
                        "(another simulator build or other parameters); --prune removes them")
    finally:
        try:
            write_manifest(campaign, plan, out_dir, report, executor.describe(), started, command or sys.argv)
        except StoreError as exc:
            log(f"error: {out_dir / MANIFEST} was not written: {exc}")
            raise

"""The Python API over a campaign's result store: :func:`load` its runs into a
pandas DataFrame with the sweep's parameters as columns, :func:`to_xarray`
for a Dataset indexed by the sweep's dimensions, and :func:`run` a campaign
in one call.

The loader reads what the runner wrote (``specs/``, ``runs/``,
``campaign.json``, ``manifest.json``) and computes the metrics with
:func:`harness.aggregate.run_rows`, the code that writes ``tables/``, so
``load(DIR, per="run")`` carries the numbers of ``DIR/tables/runs.csv``.
It only reads: a damaged result is skipped with a warning, never moved.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
import pandas as pd

from . import aggregate
from .campaign import CampaignError
from .plan import PlannedRun
from .store import CHECKSUM_FIELD, result_problem

#: The sweep's dimensions, in the order of a Dataset's index.
RUN_DIMS = ["scene", "workload", "radio", "position", "run"]
UE_DIMS = [*RUN_DIMS, "ue"]
#: Run-level metrics copied onto each UE's row (the UE keeps its own throughput etc.).
RUN_METRICS = ["demand_ues", "served_ues", "jain_index", "min_satisfaction", "los_ues"]
#: Aggregate result fields copied onto each UE's row, prefixed "aggregate_".
AGGREGATE_FIELDS = ["throughput_mbps", "offered_mbps", "mean_delay_ms", "p50_delay_ms",
                    "p95_delay_ms"]


class ResultsError(CampaignError):
    """A results directory that cannot be loaded; the message names the path and the fix."""


def _read(path: Path) -> Any:
    return json.loads(path.read_bytes().decode("utf-8"))


def _optional(path: Path) -> dict[str, Any]:
    """A JSON object, or {} if the file is absent or unreadable (a killed campaign)."""
    try:
        data = _read(path)
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _labels(spec: Mapping[str, Any], positions: Mapping[str, Mapping[str, list]]) -> list[dict[str, Any]]:
    """Every (scene, workload, radio, position) a stored run stands for.  Where two
    positions of a group coincide the runner made one run for both, and its spec
    names only the first; the manifest's positions name the others."""
    meta = spec.get("metadata") or {}
    base = {"scene": meta.get("scene", "?"), "workload": meta.get("workload", "?"),
            "radio": int(meta.get("radio", 0))}
    group = positions.get(f"{base['scene']}/{base['workload']}/radio{base['radio']}", {})
    if "uav" not in spec:  # several UAVs: the run is its own position's alone
        return [dict(base, position=meta.get("position", "?"))]
    names = [name for name, xyz in group.items() if list(map(float, xyz)) == list(map(float, spec["uav"]))]
    return [dict(base, position=name) for name in (names or [meta.get("position", "?")])]


def _order(frame: pd.DataFrame, campaign: Mapping[str, Any]) -> pd.DataFrame:
    """Rows in the campaign's order (workloads and positions as listed), then run and UE."""
    rank = {"workload": [w.get("name") for w in campaign.get("workloads", [])],
            "position": [p.get("name") for p in campaign.get("positions", [])]}
    keys = {col: frame[col].map({v: i for i, v in enumerate(order)}).fillna(len(order))
            for col, order in rank.items()}
    sort = pd.DataFrame({"scene": frame["scene"], "workload": keys["workload"],
                         "radio": frame["radio"], "position": keys["position"], "run": frame["run"],
                         **({"ue": frame["ue"]} if "ue" in frame else {})})
    return frame.loc[sort.sort_values(list(sort.columns), kind="stable").index].reset_index(drop=True)


def _stored(root: Path) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """(key, spec, result) for every stored run with a valid result and its spec."""
    out = []
    for path in sorted((root / "runs").glob("*.json")):
        key = path.stem
        problem = result_problem(key, path)
        spec_path = root / "specs" / f"{key}.json"
        if problem is not None or not spec_path.is_file():
            warnings.warn(f"{path}: skipped: {problem or 'its spec ' + str(spec_path) + ' is missing'}; "
                          "run the campaign again to re-make it", stacklevel=3)
            continue
        result = _read(path)
        result.pop(CHECKSUM_FIELD, None)
        out.append((key, _read(spec_path), result))
    return out


def _flat(prefix: str, obj: Mapping[str, Any]) -> dict[str, Any]:
    """Scalar fields of a mapping as ``prefix.field`` columns (lists and objects left out)."""
    return {f"{prefix}.{k}": v for k, v in obj.items() if v is None or isinstance(v, (str, int, float, bool))}


def load(results_dir: str | Path, per: str = "ue") -> pd.DataFrame:
    """A campaign's results as a DataFrame: one row per run and UE (``per="ue"``)
    or per run (``per="run"``).

    Columns: the sweep's parameters (scene, workload, its kind and case,
    load_scale, radio and its overrides ``radio.*``, position, uav_x/y/z, run,
    seed, duration_s, warmup_s; per UE its demand_mbps and ue_x/y/z), every
    result field (per UE:
    throughput, delays, packets, drops, los, path loss, SNR, MCS; ``phy.*``:
    the radio as the simulator set it) and the metrics (per UE: satisfaction,
    served; per run: demand_ues, served_ues, jain_index, min_satisfaction).
    ``key`` names the stored ns-3 run; one that serves two coinciding positions
    appears under both, as in ``tables/runs.csv``.
    """
    if per not in ("ue", "run"):
        raise ValueError(f"per={per!r}: choose 'ue' (one row per run and UE) or 'run'")
    root = Path(results_dir)
    if not (root / "runs").is_dir():
        raise ResultsError(f"{root}: no runs/ folder, so not a campaign's results directory; "
                           "give the directory a campaign wrote (./vtopa run --out DIR)")
    manifest = _optional(root / "manifest.json")
    campaign = _optional(root / "campaign.json") or manifest.get("campaign", {})
    positions = {k: v.get("positions", {}) for k, v in (manifest.get("optimiser") or {}).items()}
    workloads = {w.get("name"): w for w in campaign.get("workloads", [])}
    scales = {name: w.get("scale", 1.0) for name, w in workloads.items()}
    labelled, params, ue_params = [], [], []
    for key, spec, result in _stored(root):
        for lab in _labels(spec, positions):
            planned = PlannedRun(key, spec, lab["scene"], lab["workload"], lab["radio"], lab["position"],
                                 int(spec.get("run", result.get("run", 1))),
                                 float(scales.get(lab["workload"], 1.0)))
            labelled.append((planned, result))
            kind = workloads.get(lab["workload"], {}).get("kind")
            params.append({"workload_kind": kind,
                           "case": workloads[lab["workload"]].get("value") if kind == "case" else None,
                           "seed": spec.get("seed", result.get("seed")),
                           "duration_s": spec.get("duration_s"), "warmup_s": spec.get("warmup_s"),
                           **_flat("radio", spec.get("radio") or {}),
                           **_flat("phy", result.get("phy") or {}),
                           "simulation_seconds": result.get("simulation_seconds")})
            demands = spec.get("demands_mbps", {})
            for ue in result["ues"]:
                xyz = ue.get("position") or [np.nan] * 3
                ue_params.append({"demand_mbps": float(demands.get(ue["id"], 0.0)),
                                  "ue_x": xyz[0], "ue_y": xyz[1], "ue_z": xyz[2],
                                  "rx_power_dbm": ue.get("rx_power_dbm")})
    runs, ues = aggregate.run_rows(labelled)
    run_params = pd.DataFrame(params, index=runs.index)
    runs = pd.concat([runs, run_params], axis=1)
    if per == "run":
        return _order(runs, campaign)
    ues = pd.concat([ues, pd.DataFrame(ue_params, index=ues.index)], axis=1)
    run_cols = ["key", "scene", "workload", "radio", "position", "run"]
    extra = runs[[*run_cols, "uav_x", "uav_y", "uav_z", *RUN_METRICS, *run_params.columns]]
    agg = runs[run_cols + AGGREGATE_FIELDS].rename(columns={f: f"aggregate_{f}" for f in AGGREGATE_FIELDS})
    ues = ues.merge(extra, on=run_cols, how="left").merge(agg, on=run_cols, how="left")
    return _order(ues, campaign)


def to_xarray(df: pd.DataFrame):
    """An xarray Dataset indexed by the sweep's dimensions (scene, workload, radio,
    position, run, and ue for per-UE frames); the other columns become variables.
    Needs xarray (``pip install xarray``)."""
    try:
        import xarray  # noqa: F401  (pandas' to_xarray needs it)
    except ImportError:
        raise ImportError("harness.to_xarray needs xarray: pip install xarray "
                          "(it is in requirements.txt; ./setup.sh installs it)") from None
    dims = [d for d in (UE_DIMS if "ue" in df else RUN_DIMS) if d in df]
    dup = df.duplicated(dims)
    if dup.any():
        first = df.loc[dup, dims].iloc[0].to_dict()
        raise ValueError(f"{int(dup.sum())} rows share their {', '.join(dims)} (e.g. {first}): "
                         "stored runs of another simulator build? Prune them (./vtopa run ... "
                         "--prune) or filter the frame first")
    frame = df.set_index(dims)
    # Object columns of mixed types (None beside numbers) as numbers where they are numbers.
    for col in frame.columns[frame.dtypes == object]:
        converted = pd.to_numeric(frame[col], errors="coerce")
        if converted.notna().sum() == frame[col].notna().sum():
            frame[col] = converted
    return frame.to_xarray()


def run(campaign: str | Path | Mapping[str, Any], out: str | Path | None = None, jobs: int | None = None,
        force: bool = False, progress: bool = False,
        log: Callable[[str], None] | None = None, figures: bool = True) -> pd.DataFrame:
    """Run a campaign (a file path or a ``vtopa-campaign/1`` dict) and return its
    summary table (``tables/summary.csv``).  ``out`` defaults to
    ``results/<name>/``; what is already stored there is reused.  A directory
    holding another campaign's results is refused unless ``force``; ``figures=False``
    writes no figures (``--no-figures``).
    Raises CampaignError for an invalid campaign and RuntimeError when runs failed."""
    from .campaign import REPO_ROOT, load_campaign, parse_campaign
    from .executors import LocalExecutor
    from .runner import run_campaign

    if isinstance(campaign, Mapping):
        camp = parse_campaign(campaign, "<campaign dict>", Path.cwd())
    else:
        camp = load_campaign(campaign)
    results = os.environ.get("VTOPA_RESULTS") or REPO_ROOT / "results"
    out_dir = Path(out) if out is not None else Path(results) / camp.name
    executor = LocalExecutor(jobs)
    try:
        report = run_campaign(camp, out_dir, executor, show_progress=progress,
                              log=log or (lambda message: None),
                              command=["harness.run", "<campaign dict>" if isinstance(campaign, Mapping)
                                       else str(campaign), "--out", str(out_dir)],
                              force=force, figures=figures)
    finally:
        executor.close()
    if report.interrupted:
        raise KeyboardInterrupt(f"{out_dir}: interrupted; the finished runs are stored")
    if report.runs_failed:
        raise RuntimeError(f"{out_dir}: {report.runs_failed} runs failed (see {out_dir / 'failures'})")
    return report.summary if report.summary is not None else pd.DataFrame()

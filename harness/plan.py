"""From a campaign to the list of runs: demands, the optimiser's positions,
offsets, and one self-contained run spec per run, keyed by a hash of what
determines its numbers.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from .campaign import Campaign, CampaignError, Position, Workload
from .project_build import SCRIPTS_SOURCE

SPEC_FORMAT = "vtopa-run/1"

#: The schemas the scenario program is built with (defaults and ranges of its inputs).
INPUT_SCHEMAS = (SCRIPTS_SOURCE.parent / "harness" / "run-schema.json",
                 SCRIPTS_SOURCE.parent / "scenes" / "scene-schema.json")


@dataclass(frozen=True)
class PlannedRun:
    """One simulation: its key, its spec and the labels it is reported under."""

    key: str
    spec: dict[str, Any]
    scene: str
    workload: str
    radio: int
    position: str
    run: int
    load_scale: float = 1.0


@dataclass
class Group:
    """The runs that share a scene, a workload and a radio variant."""

    scene: str
    workload: str
    radio: int
    demands: dict[str, float]
    positions: dict[str, list[float]]
    placements: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: position -> its UAVs ({"position", "channel", "ues"}), for multi-UAV positions only;
    #: positions[name] is then the first UAV's position
    uavs: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    predictions: dict[str, dict[str, Any]] = field(default_factory=dict)
    load_scale: float = 1.0


@dataclass
class Plan:
    runs: list[PlannedRun]
    groups: list[Group]
    simulator_id: str
    positions: list[Position] = field(default_factory=list)


def canonical(obj: Any) -> str:
    """JSON with sorted keys and shortest round-trip floats: equal specs, equal text."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def simulator_id(ns3_prefix: str | None = None) -> str:
    """Identity of the simulator that produces results: the ns-3 install and
    the project's ns-3 sources.  A change to either is a change of results."""
    digest = hashlib.sha256()
    digest.update((ns3_prefix or "").encode())
    for path in sorted(SCRIPTS_SOURCE.rglob("*")):
        if path.is_file() and path.suffix in {".cc", ".h", ".txt"}:
            digest.update(path.relative_to(SCRIPTS_SOURCE).as_posix().encode())
            digest.update(path.read_bytes())
    # the input schemas are compiled into the program and hold the radio's defaults
    for path in INPUT_SCHEMAS:
        digest.update(path.name.encode())
        digest.update(path.read_bytes() if path.is_file() else b"")
    return digest.hexdigest()[:16]


def run_key(spec: dict[str, Any], sim_id: str) -> str:
    """The hash a run is stored under: the spec minus its metadata, and the simulator."""
    core = {k: v for k, v in spec.items() if k not in ("metadata", "note", "name")}
    return hashlib.sha256(canonical({"spec": core, "simulator": sim_id}).encode()).hexdigest()[:20]


def _demands(workload: Workload, scene_path: Path, scene_obj, cases_file: Path | None) -> dict[str, float]:
    """Demands in Mbit/s per UE: a case of the scene's cases file, or an MCS
    mix or explicit demands read by the same cases reader."""
    from scenes import CASES_FORMAT, SceneError, cases_path_for, load_cases

    if workload.kind == "case":
        path = cases_file or cases_path_for(scene_path)
        try:
            cases = load_cases(path, scene_obj)
        except SceneError as exc:
            raise CampaignError(str(exc)) from exc
        if workload.value not in cases:
            raise CampaignError(f"{path}: cases: no case {workload.value!r} (it has {', '.join(cases)}); "
                                "add it there or choose another")
        return dict(cases[workload.value].demands_mbps)
    key = "mcs" if workload.kind == "mcs" else "demands_mbps"
    inline = {"format": CASES_FORMAT, "cases": {workload.name: {key: workload.value}}}
    try:
        return dict(load_cases(inline, scene_obj)[workload.name].demands_mbps)
    except SceneError as exc:
        raise CampaignError(f"{workload.kind} {workload.name} on {scene_path}: {exc}") from exc


def _scaled_demands(campaign: Campaign, workload: Workload, demands: dict[str, float],
                    scene_path: Path, scene_obj) -> dict[str, float]:
    """The workload's demands times its load scale, checked like explicit demands."""
    scaled = {uid: round(v * workload.scale, 9) for uid, v in demands.items()}
    try:
        return _demands(Workload(workload.name, "demands", scaled), scene_path, scene_obj, None)
    except CampaignError as exc:
        raise CampaignError(f"{campaign.source}: load_scales: {workload.scale:g} makes {exc}; "
                            "choose a smaller factor") from None


def _placement_key(pos: Position, opt: dict[str, Any]) -> str:
    """Placements are shared by positions with the same method, options, model and objective."""
    method = pos.method or opt["method"]
    key = method if not pos.options else f"{method}:{canonical(pos.options)}"
    if pos.uavs is not None:
        key += f"|uavs={pos.uavs}"
    if pos.los_margin_m:
        m = pos.los_margin_m
        key += f"|los_margin_m={m if isinstance(m, str) else format(m, 'g')}"
    for name in ("model", "objective"):
        value = getattr(pos, name)
        if value is not None and value != opt[name]:
            key += f"|{name}={value}"
    return key


def applies(pos: Position, workload: Workload) -> bool:
    """Is ``pos`` simulated for ``workload`` (its ``workloads``, a load-scaled one by its base name)?"""
    if not pos.workloads:
        return True
    base = workload.name.rsplit("-x", 1)[0] if workload.scale != 1.0 else workload.name
    return workload.name in pos.workloads or base in pos.workloads


def _methods_needed(campaign: Campaign, workload: Workload
                    ) -> dict[str, tuple[str, dict[str, Any], str, str, int | str, float | str]]:
    """Placement key -> (method, options, model, objective, uavs, LoS margin: m or "auto")
    for every method position of the workload."""
    opt = campaign.optimizer
    out = {_placement_key(p, opt): (p.method or opt["method"], dict(p.options),
                                    p.model or opt["model"], p.objective or opt["objective"],
                                    p.uavs if p.uavs is not None else 1,
                                    p.los_margin_m or 0.0)
           for p in campaign.positions if p.kind == "method" and applies(p, workload)}
    return dict(sorted(out.items()))


def _uav_entries(placement: dict[str, Any], radio: dict[str, Any]) -> tuple[list[dict[str, Any]], bool]:
    """The run spec's ``uavs`` of a multi-UAV placement, and whether they share channels.
    Each UAV keeps the placement's channel when the run has the placement's channel
    width, else gets the k-th channel of the run's width (optimizer/channels.py)."""
    from optimizer.channels import ChannelError, assign_channels

    from .runspec import placement_uavs

    plan = placement.get("channel_plan") or {}
    co = bool(plan.get("co_channel"))
    if len(placement["uavs"]) > 1 and "channel_number" in radio:
        raise CampaignError("radio: channel_number: a multi-UAV position gives each UAV its own channel; "
                            "drop channel_number from the radio variant (channel_width_mhz picks the plan)")
    width = int(radio.get("channel_width_mhz", 160))
    entries = placement_uavs(placement)
    if plan.get("width_mhz") != width:
        try:
            chans = assign_channels(len(entries), width, co)
        except ChannelError as exc:
            raise CampaignError(f"radio channel_width_mhz {width}: {exc}") from None
        for e, ch in zip(entries, chans):
            e["channel"] = ch
    return entries, co


def _check_uavs(scene_obj, entries: list[dict[str, Any]], where: str) -> None:
    """Every UAV of a multi-UAV position inside the venue and outside the buildings."""
    from .runspec import SpecError, _check_uav

    def fail(field: str, problem: str) -> SpecError:
        return SpecError(f"{where}: {field}: {problem}")

    for k, e in enumerate(entries):
        try:
            _check_uav(fail, scene_obj, e["position"], f"uavs[{k}].position")
        except SpecError as exc:
            raise CampaignError(f"{exc} (an offset moves every UAV of the position)") from None


def _predictor(campaign: Campaign, scene_obj, radio: dict[str, Any],
               progress: Callable[[str], None]):
    """The model that predicts what each run measures: the airtime model with the
    campaign's window and queues, or (no calibration) the campaign's own model."""
    from optimizer.airtime import AirtimeModel, CalibrationError, Queues, load_calibration

    opt = campaign.optimizer
    try:
        cal = load_calibration(opt.get("calibration"))
        queues = Queues(warmup_s=campaign.warmup_s, duration_s=campaign.duration_s,
                        **{k: radio[k] for k in ("tc_queue_max_packets", "mac_queue_max_packets",
                                                 "mac_queue_max_delay_ms") if k in radio})
        return AirtimeModel.for_scene(scene_obj, calibration=cal, queues=queues)
    except CalibrationError as exc:
        progress(f"predictions with the {opt['model']} model: {exc}")
        return opt["model"]


def _predict_uavs(scene_obj, demands: dict[str, float], entries: list[dict[str, Any]], predictor,
                  nlos_loss_db: float, plan: dict[str, Any] | None) -> dict[str, Any]:
    """The prediction of a multi-UAV position: each UAV on its own channel is its own
    cell, so each is predicted alone (the campaign's model, e.g. airtime) with its
    assigned UEs, and the UEs' predictions are put together.  UAVs that share a
    channel interfere, which no model here represents: then the optimiser's own
    placement is kept (the prediction table shows which model made each row).
    The cells use the model's frequency (channel 50's); the others differ by < 1 dB."""
    from optimizer import evaluate_at

    if len({e["channel"] for e in entries}) < len(entries):
        return {}
    ues, model = [], None
    for k, e in enumerate(entries):
        cell = evaluate_at(scene_obj, {u: demands[u] for u in e["ues"] if u in demands},
                           e["position"], model=predictor, nlos_loss_db=nlos_loss_db).to_dict()
        model = model or cell.get("model")
        ues += [dict(u, uav=k) for u in cell["ues"] if u["id"] in e["ues"]]
    return {"format": "vtopa-placement/1", "method": "at", "position": entries[0]["position"],
            "uavs": entries, "model": model, "ues": ues,
            "aggregate_mbps": round(sum(u["rate_mbps"] for u in ues), 6),
            **({"channel_plan": plan} if plan else {})}


def _where(group: Group, name: str, xyz: list[float], radio: dict[str, Any]) -> dict[str, Any]:
    """The spec's UAV fields of a position: ``uav``, or ``uavs`` (and ``co_channel``)."""
    if name not in group.uavs:
        return {"uav": xyz}
    plan = (group.predictions.get(name) or {}).get("channel_plan") or {}
    entries = group.uavs[name]
    co = len({e["channel"] for e in entries}) < len(entries) or bool(plan.get("co_channel"))
    return {"uavs": entries, **({"co_channel": True} if co else {})}


def make_plan(campaign: Campaign, sim_id: str,
              progress: Callable[[str], None] = lambda message: None) -> Plan:
    """Resolve every scene x workload x radio variant x position x run."""
    from optimizer import evaluate_at, place
    from scenes import SceneError, load_scene
    from scenes.names import slug

    opt = campaign.optimizer
    runs: list[PlannedRun] = []
    groups: list[Group] = []
    for scene_path in campaign.scenes:
        try:
            scene_obj = load_scene(scene_path)
        except SceneError as exc:
            raise CampaignError(str(exc)) from exc
        scene_dict = json.loads(scene_path.read_text())
        scene_label = slug(scene_obj.name or scene_path.stem)  # it names files (placements, figures)
        for workload in campaign.workloads:
            demands = _demands(workload, scene_path, scene_obj, campaign.cases_file)
            if workload.scale != 1.0:  # load_scales: the same mix, lighter or heavier
                demands = _scaled_demands(campaign, workload, demands, scene_path, scene_obj)
            for radio_index, radio in enumerate(campaign.radio):
                group = Group(scene_label, workload.name, radio_index, demands, {},
                              load_scale=workload.scale)
                # one airtime model per scene and radio, with the campaign's window and
                # queues: the placements' predicted delays are those of these runs
                predictor = _predictor(campaign, scene_obj, radio, progress)
                needed = _methods_needed(campaign, workload)
                for key, (method, options, model, objective, uavs, margin) in needed.items():
                    progress(f"optimising {scene_label} {workload.name} with {key}")
                    if model == "airtime" and not isinstance(predictor, str):
                        model = predictor
                    try:
                        placement = place(scene_obj, demands, method=method, model=model,
                                          objective=objective, seed=int(opt.get("seed", 0)),
                                          nlos_loss_db=float(opt.get("nlos_loss_db", 20.0)),
                                          calibration=opt.get("calibration"), uavs=uavs,
                                          los_margin_m=margin, **options)
                    except ValueError as exc:
                        raise CampaignError(f"{campaign.source}: {scene_label} {workload.name}: "
                                            f"method {key}: {exc}") from exc
                    group.placements[key] = placement.to_dict()
                for pos in campaign.positions:
                    if not applies(pos, workload):
                        continue
                    if pos.kind == "method":
                        placement = group.placements[_placement_key(pos, opt)]
                        xyz = placement["position"]
                        if pos.uavs is not None:
                            group.uavs[pos.name], _ = _uav_entries(placement, radio)
                            group.predictions[pos.name] = placement
                    elif pos.kind == "at":
                        xyz = list(pos.at)
                    else:
                        base = group.positions.get(pos.base)
                        if base is None:
                            raise CampaignError(f"{campaign.source}: positions: {pos.name!r} is an offset "
                                                f"from {pos.base!r}, which must come before it in the list")
                        xyz = [b + o for b, o in zip(base, pos.offset)]
                        if pos.base in group.uavs:  # an offset moves every UAV of the position
                            moved = [dict(e, position=[float(b + o) for b, o in zip(e["position"], pos.offset)])
                                     for e in group.uavs[pos.base]]
                            _check_uavs(scene_obj, moved, f"{campaign.source}: positions: {pos.name} "
                                                          f"({scene_label} {workload.name})")
                            group.uavs[pos.name] = moved
                    group.positions[pos.name] = [float(v) for v in xyz]
                for name, xyz in group.positions.items():
                    if name in group.uavs:  # every UAV's cell predicted alone, as one UAV is
                        own = group.predictions.get(name) or {}
                        try:
                            cells = _predict_uavs(scene_obj, demands, group.uavs[name], predictor,
                                                  float(opt.get("nlos_loss_db", 20.0)),
                                                  own.get("channel_plan"))
                        except ValueError as exc:
                            raise CampaignError(f"{scene_path}: {workload.name}: position {name}: "
                                                f"{exc}") from exc
                        if cells:
                            group.predictions[name] = cells
                        continue
                    try:
                        group.predictions[name] = evaluate_at(scene_obj, demands, xyz, model=predictor,
                                                              nlos_loss_db=float(opt.get("nlos_loss_db", 20.0))).to_dict()
                    except ValueError as exc:
                        raise CampaignError(f"{scene_path}: {workload.name}: position {name} {xyz}: {exc}") from exc
                groups.append(group)
                for name, xyz in group.positions.items():
                    for run in range(campaign.first_run, campaign.first_run + campaign.runs):
                        spec = {
                            "format": SPEC_FORMAT,
                            "scene": scene_dict,
                            **_where(group, name, xyz, radio),
                            "demands_mbps": demands,
                            "run": run,
                            "seed": campaign.seed,
                            "duration_s": campaign.duration_s,
                            "warmup_s": campaign.warmup_s,
                            "metadata": {"campaign": campaign.name, "scene": scene_label,
                                         "workload": workload.name, "radio": radio_index,
                                         "position": name},
                        }
                        if radio:
                            spec["radio"] = radio
                        runs.append(PlannedRun(run_key(spec, sim_id), spec, scene_label, workload.name,
                                               radio_index, name, run, workload.scale))
    return Plan(runs, groups, sim_id, list(campaign.positions))

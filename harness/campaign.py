"""Campaign files (``vtopa-campaign/1``): what to simulate, validated and resolved.

A campaign names scenes, use cases (or MCS mixes, or demands), UAV positions,
runs, durations and radio overrides.  Every list expands to a product, so a
sweep is one file.  ``load_campaign`` validates a file (YAML or JSON) and
returns a :class:`Campaign`; errors name the file, the field and the fix.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from optimizer.links import MODELS
from optimizer.margin import parse_los_margin
from optimizer.methods import METHOD_OPTIONS, METHODS as METHOD_REGISTRY
from optimizer.problem import OBJECTIVES
from scenes.jsonfile import MAX_NESTING, nesting_depth
from scenes.names import NameError_, check_name

FORMAT = "vtopa-campaign/1"
REPO_ROOT = Path(__file__).resolve().parent.parent

#: Offset directions (as in the authors' earlier public code): left = -y,
#: right = +y, back = -x, front = +x, up = +z (down = -z for sweeps).
OFFSETS = {
    "left": (0.0, -1.0, 0.0),
    "right": (0.0, 1.0, 0.0),
    "front": (1.0, 0.0, 0.0),
    "back": (-1.0, 0.0, 0.0),
    "up": (0.0, 0.0, 1.0),
    "down": (0.0, 0.0, -1.0),
}
#: The keys of a campaign's ``optimizer`` section.
OPTIMIZER_KEYS = ("method", "model", "objective", "seed", "nlos_loss_db", "calibration")
#: The optimiser's methods a position may name (its registry).
METHODS = tuple(METHOD_REGISTRY)

#: The paper's evaluation (Section 5.2): the default of run_experiments.py.
DEFAULT_CAMPAIGN: dict[str, Any] = {
    "format": FORMAT,
    "name": "paper-porto",
    "description": "The paper's evaluation on the shipped Porto-like block, extended: use cases "
                   "A, B and C with VTOPA's position under the paper's model, VTOPA with the "
                   "airtime model (served-throughput), RLTOPA's, and 10 m left, right, front, "
                   "back and up of each VTOPA position; case A also at 0.1-0.75 of its load; case C "
                   "also with several UAVs (the fewest that serve every UE).",
    "scenes": ["scenes/porto.json"],
    "cases": ["A", "B", "C"],
    "load_scales": {"A": [0.1, 0.25, 0.5, 0.75, 1.0]},
    "positions": ["optimal",
                  {"name": "vtopa-airtime", "method": "pso", "model": "airtime",
                   "objective": "served-throughput"},
                  "rltopa", "left", "right", "front", "back", "up",
                  *({"name": f"airtime-{d}", "from": "vtopa-airtime",
                     "offset": [10.0 * c for c in v]}
                    for d, v in (("left", (0, -1, 0)), ("right", (0, 1, 0)), ("front", (1, 0, 0)),
                                 ("back", (-1, 0, 0)), ("up", (0, 0, 1)))),
                  # issue 11: in case C no single position serves UE4; the fewest UAVs that
                  # serve every UE, each on its own channel
                  {"name": "vtopa-multi", "method": "pso", "uavs": "auto", "workloads": ["C"]}],
    "offset_m": 10.0,
    "optimizer": {"method": "pso", "model": "paper", "objective": "paper", "seed": 0},
    "runs": 2,
    "duration_s": 3.0,
    "warmup_s": 1.0,
    "radio": [{}],
    "timeout_s": 600.0,
}
#: What --quick changes: every case and position, 2 runs, short runs.
QUICK = {"runs": 2, "duration_s": 1.5, "warmup_s": 1.0, "name_suffix": "-quick"}

KNOWN_FIELDS = {"format", "name", "description", "scenes", "cases", "mcs", "demands", "cases_file",
                "positions", "offset_m", "optimizer", "runs", "first_run", "seed", "duration_s",
                "warmup_s", "radio", "timeout_s", "load_scales"}


#: Most UAVs a multi-UAV position may ask for (optimizer.multi's --max-uavs default is lower).
MAX_UAVS = 25

#: Size limits (docs/limits.md): runs per position, and runs of a campaign in all.
MAX_RUNS = 10000
MAX_TOTAL_RUNS = 1_000_000


class CampaignError(ValueError):
    """An invalid campaign; the message names the file and the field."""


@dataclass(frozen=True)
class Position:
    """A UAV position of the campaign, resolved per scene and case later.

    kind: "method" (an optimiser method's answer), "offset" (another
    position plus a vector) or "at" (fixed coordinates).
    """

    name: str
    kind: str
    method: str | None = None
    base: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    at: tuple[float, float, float] | None = None
    options: tuple[tuple[str, Any], ...] = ()
    model: str | None = None       # a method position's own link model (default: optimizer.model)
    objective: str | None = None   # and objective (default: optimizer.objective)
    uavs: int | str | None = None  # a method position's number of UAVs (K or "auto"; None: one)
    los_margin_m: float | str | None = None  # its LoS margin (m or "auto"; optimizer --los-margin; None: 0)
    workloads: tuple[str, ...] = ()  # the workloads it is simulated for (empty: all)


@dataclass(frozen=True)
class Workload:
    """One traffic mix: a use case of the scene, an MCS mix or explicit demands."""

    name: str
    kind: str  # "case", "mcs" or "demands"
    value: Any
    scale: float = 1.0  # load_scales: every demand of the workload times this


@dataclass
class Campaign:
    name: str
    description: str
    source: str
    base_dir: Path
    scenes: list[Path]
    workloads: list[Workload]
    cases_file: Path | None
    positions: list[Position]
    optimizer: dict[str, Any]
    runs: int
    first_run: int
    seed: int
    duration_s: float
    warmup_s: float
    radio: list[dict[str, Any]]
    timeout_s: float
    load_scales: list[float] | dict[str, list[float]] = field(default_factory=lambda: [1.0])
    raw: dict[str, Any] = field(default_factory=dict)

    def resolved(self) -> dict[str, Any]:
        """The campaign as it will run, for the manifest."""
        return {
            "format": FORMAT,
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "scenes": [str(p) for p in self.scenes],
            "workloads": [{"name": w.name, "kind": w.kind, "value": w.value, "scale": w.scale}
                          for w in self.workloads],
            "load_scales": self.load_scales,
            "cases_file": str(self.cases_file) if self.cases_file else None,
            "positions": [p.__dict__ for p in self.positions],
            "optimizer": self.optimizer,
            "runs": self.runs,
            "first_run": self.first_run,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "warmup_s": self.warmup_s,
            "radio": self.radio,
            "timeout_s": self.timeout_s,
        }


def _fail(source: str, field_name: str, problem: str) -> CampaignError:
    return CampaignError(f"{source}: {field_name}: {problem}")


def _as_list(v: Any) -> list:
    return list(v) if isinstance(v, (list, tuple)) else [v]


def _number(source: str, name: str, v: Any, low: float | None = None, integer: bool = False,
            strict_low: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise _fail(source, name, f"expected a finite number, got {v!r}")
    if integer and float(v) != int(v):
        raise _fail(source, name, f"expected an integer, got {v!r}")
    if low is not None and (float(v) < low or (strict_low and float(v) <= low)):
        raise _fail(source, name, f"must be {'>' if strict_low else '>='} {low:g}, got {v!r}")
    return int(v) if integer else float(v)


def _position(source: str, i: int, entry: Any, offset_m: float) -> Position:
    where = f"positions[{i}]"
    if isinstance(entry, str):
        if entry == "optimal":
            return Position("optimal", "method", method=None)
        if entry in OFFSETS:
            d = OFFSETS[entry]
            return Position(entry, "offset", base="optimal", offset=tuple(offset_m * c for c in d))
        if entry in METHODS:
            return Position(entry, "method", method=entry)
        raise _fail(source, where, f"unknown position {entry!r}; use optimal, one of "
                    f"{', '.join(OFFSETS)}, a method ({', '.join(METHODS)}), or an object "
                    '{"name": ..., "at": [x, y, z]} / {"name": ..., "method": ...} / '
                    '{"name": ..., "from": ..., "offset": [dx, dy, dz]}')
    if not isinstance(entry, Mapping):
        raise _fail(source, where, f"expected a name or an object, got {entry!r}")
    name = entry.get("name")
    _check_name(source, f"{where}.name", name)
    keys = set(entry) - {"name", "workloads"}
    only = _position_workloads(source, f"{where}.workloads", entry.get("workloads"))
    if only:
        import dataclasses

        return dataclasses.replace(_position(source, i, {k: v for k, v in entry.items() if k != "workloads"},
                                             offset_m), workloads=only)
    if keys == {"at"}:
        at = entry["at"]
        if not isinstance(at, (list, tuple)) or len(at) != 3:
            raise _fail(source, f"{where}.at", "expected [x, y, z]")
        return Position(name, "at", at=tuple(_number(source, f"{where}.at", v) for v in at))
    if "method" in keys and keys <= {"method", "options", "model", "objective", "uavs",
                                      "los_margin_m"}:
        if entry["method"] not in METHODS:
            raise _fail(source, f"{where}.method", f"unknown method {entry['method']!r}; choose one of {', '.join(METHODS)}")
        for k, allowed in (("model", MODELS), ("objective", OBJECTIVES)):
            if k in entry and entry[k] not in allowed:
                raise _fail(source, f"{where}.{k}", f"unknown {k} {entry[k]!r}; choose one of "
                            f"{', '.join(allowed)}")
        options = entry.get("options") or {}
        if not isinstance(options, Mapping) or not all(isinstance(k, str) for k in options):
            raise _fail(source, f"{where}.options", "expected a mapping of method options, e.g. "
                        "{episodes: 400} for rltopa (see python -m optimizer --help)")
        _check_method_options(source, f"{where}.options", entry["method"], options)
        uavs = entry.get("uavs")
        if uavs is not None and uavs != "auto" and (isinstance(uavs, bool) or not isinstance(uavs, int)
                                                    or not 1 <= uavs <= MAX_UAVS):
            raise _fail(source, f"{where}.uavs", f"expected a number of UAVs in [1, {MAX_UAVS}] or 'auto' "
                        f"(the fewest that serve every UE), got {uavs!r}")
        margin = entry.get("los_margin_m")
        if margin is not None:
            try:                  # "auto": optimizer.place_widest_margin
                margin = parse_los_margin(margin)
            except ValueError as exc:
                raise _fail(source, f"{where}.los_margin_m", str(exc)) from None
        if margin and uavs not in (None, 1):
            raise _fail(source, f"{where}.los_margin_m", "a LoS margin is for one UAV; drop "
                        "it or uavs")
        return Position(name, "method", method=entry["method"],
                        options=tuple(sorted((str(k), _freeze(v)) for k, v in options.items())),
                        model=entry.get("model"), objective=entry.get("objective"),
                        uavs=None if uavs == 1 else uavs, los_margin_m=margin or None)
    if keys <= {"from", "offset"} and "offset" in keys:
        off = entry["offset"]
        if not isinstance(off, (list, tuple)) or len(off) != 3:
            raise _fail(source, f"{where}.offset", "expected [dx, dy, dz] in metres")
        base = entry.get("from", "optimal")
        return Position(name, "offset", base=str(base),
                        offset=tuple(_number(source, f"{where}.offset", v) for v in off))
    raise _fail(source, where, "expected exactly one of: at, method (with optional options), "
                "or offset (with optional from)")


def _position_workloads(source: str, where: str, given: Any) -> tuple[str, ...]:
    """A position's ``workloads``: the names of the workloads it is simulated for."""
    if given is None:
        return ()
    if not isinstance(given, (list, tuple)) or not given or not all(isinstance(w, str) for w in given):
        raise _fail(source, where, f"expected a non-empty list of workload names (cases such as C), "
                    f"got {given!r}")
    return tuple(given)


def _is_file(path: Path) -> bool:
    """Path.is_file, False for a path the OS refuses (too long, say) instead of an OSError."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def _check_name(source: str, where: str, name: Any) -> str:
    """Names that become file names go through scenes.names (no '/', '..', absolute paths)."""
    try:
        return check_name(name, f"{source}: {where}")
    except NameError_ as exc:
        raise CampaignError(str(exc)) from None


def _freeze(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _check_method_options(source: str, where: str, method: str, options: Mapping[str, Any]) -> None:
    """Unknown option names fail here, before any simulation, not in the planner."""
    known = METHOD_OPTIONS.get(method, {})
    bad = sorted(set(options) - set(known))
    if bad:
        raise _fail(source, f"{where}.{bad[0]}", f"unknown option for {method}; known: "
                    f"{', '.join(known) if known else 'none'}")


def _scene_ue_ids(path: Path) -> list[str]:
    ues = json.loads(path.read_text()).get("ues", [])
    return [str(u.get("id")) for u in ues if isinstance(u, Mapping)]


def _demand_list(source: str, where: str, values: list | tuple, scenes: list[Path]) -> Workload:
    """A demands list (Mbit/s per UE in the scene's order; 0, - or null: the UE
    sends nothing) as the {UE id: Mbit/s} the planner reads.  The list names
    UEs by position, so every scene must have the same UE ids."""
    out: list[float] = []
    for j, v in enumerate(values):
        if v is None or v == "-":
            out.append(0.0)
            continue
        out.append(_number(source, f"{where}[{j}]", v, 0.0))
    if not any(out):
        raise _fail(source, where, "every demand is 0: give at least one UE a demand in Mbit/s")
    ids = [_scene_ue_ids(p) for p in scenes]
    if any(i != ids[0] for i in ids[1:]):
        raise _fail(source, where, "a list gives demands by UE order, but the scenes have different "
                    "UEs; give {UE id: Mbit/s} or one scene")
    if len(out) != len(ids[0]):
        raise _fail(source, where, f"{len(out)} values for {len(ids[0])} UEs ({', '.join(ids[0])}); "
                    "give one demand per UE in the scene's order")
    label = "demands-" + "-".join(f"{v:g}" for v in out)
    return Workload(label, "demands", {uid: v for uid, v in zip(ids[0], out) if v > 0})


def _scale_list(source: str, where: str, given: Any) -> list[float]:
    """A list of load factors: finite, > 0, no repeats (each names its workloads)."""
    if not isinstance(given, (list, tuple)) or not given:
        raise _fail(source, where, f"expected a non-empty list of factors > 0, e.g. "
                    f"[0.25, 0.5, 1.0], got {given!r}")
    scales = [_number(source, f"{where}[{i}]", v, 0.0, strict_low=True) for i, v in enumerate(given)]
    if len(set(scales)) != len(scales):
        raise _fail(source, where, f"repeated factor in {scales}; give each once")
    return scales


def _load_scales(source: str, given: Any, names: list[str]) -> list[float] | dict[str, list[float]]:
    """load_scales: one list for every workload, or {workload name: list} for some of them
    (a sweep of one use case beside the others at their own load)."""
    if isinstance(given, Mapping):
        if not given:
            raise _fail(source, "load_scales", "expected {workload: [factors]} with at least one entry")
        unknown = [k for k in given if k not in names]
        if unknown:
            raise _fail(source, f"load_scales.{unknown[0]}", f"no such workload; the campaign has "
                        f"{', '.join(names)}")
        return {str(k): _scale_list(source, f"load_scales.{k}", v) for k, v in given.items()}
    return _scale_list(source, "load_scales", given)


def _scaled(workloads: list[Workload], scales: list[float] | dict[str, list[float]]) -> list[Workload]:
    """Each workload at each load scale.  A list applies to every workload ([1.0], the
    default, keeps the names); a mapping sweeps only the workloads it names, and their
    factor 1 keeps the plain name (so case A stays "A" beside "A-x0.5")."""
    if isinstance(scales, dict):
        plain = [w for w in workloads if 1.0 in scales.get(w.name, [1.0])]
        swept = [Workload(f"{w.name}-x{s:g}", w.kind, w.value, s) for w in workloads
                 for s in scales.get(w.name, []) if s != 1.0]
        return plain + swept        # the plain workloads first, as without a sweep
    if scales == [1.0]:
        return workloads
    return [Workload(f"{w.name}-x{s:g}", w.kind, w.value, s) for w in workloads for s in scales]


def parse_campaign(data: Mapping[str, Any], source: str = "<campaign>", base_dir: Path | None = None) -> Campaign:
    """Validate a campaign mapping; relative paths are relative to ``base_dir``."""
    base_dir = base_dir or REPO_ROOT
    if not isinstance(data, Mapping):
        raise _fail(source, "(top level)", "expected a mapping of campaign fields")
    if nesting_depth(data) > MAX_NESTING:  # before any message repr()s a value
        raise _fail(source, "(top level)", f"nested more than {MAX_NESTING} levels deep; a campaign needs a few")
    unknown = set(data) - KNOWN_FIELDS
    if unknown:
        raise _fail(source, sorted(str(k)[:60] for k in unknown)[0],
                    f"unknown field; known fields: {', '.join(sorted(KNOWN_FIELDS))}")
    if data.get("format") != FORMAT:
        raise _fail(source, "format", f"unknown format {data.get('format')!r}; expected {FORMAT!r}")
    d = dict(data)
    name = d.get("name", "campaign")
    _check_name(source, "name", name)  # it names the results folder

    scenes = []
    # Without "scenes", the shipped default (relative to the project, not the file).
    scene_dir = base_dir if "scenes" in d else REPO_ROOT
    for i, s in enumerate(_as_list(d.get("scenes", DEFAULT_CAMPAIGN["scenes"]))):
        if not isinstance(s, str) or "\x00" in s:
            raise _fail(source, f"scenes[{i}]", "expected a path to a vtopa-scene/1 file")
        p = (scene_dir / s).resolve() if not Path(s).is_absolute() else Path(s)
        if not _is_file(p):
            raise _fail(source, f"scenes[{i}]", f"{str(p)[:200]} does not exist")
        scenes.append(p)

    workloads: list[Workload] = []
    for key in ("mcs", "demands"):  # a number or true here is not a list of workloads
        if not isinstance(d.get(key) or [], list):
            raise _fail(source, key, f"expected a list of {'MCS mixes' if key == 'mcs' else 'demands'}, "
                        f"got {repr(d.get(key))[:60]}")
    for i, c in enumerate(_as_list(d.get("cases", [])) if "cases" in d else []):
        if not isinstance(c, str):
            raise _fail(source, f"cases[{i}]", "expected a case name of the scene's cases file")
        _check_name(source, f"cases[{i}]", c)  # it names placements and figures
        workloads.append(Workload(c, "case", c))
    for i, m in enumerate(d.get("mcs", []) or []):
        where = f"mcs[{i}]"
        if not isinstance(m, (list, tuple, Mapping)) or not m:
            raise _fail(source, where, "expected a list of MCS indices (one per UE in the scene's order) or {UE id: MCS}")
        vals = m.values() if isinstance(m, Mapping) else m
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 9:
                raise _fail(source, where, f"{v!r} is not an MCS index 0-9")
        label = "mcs-" + "".join(str(v) for v in vals)
        workloads.append(Workload(label, "mcs", copy.deepcopy(m)))
    for i, dm in enumerate(d.get("demands", []) or []):
        if isinstance(dm, (list, tuple)):
            workloads.append(_demand_list(source, f"demands[{i}]", dm, scenes))
            continue
        if not isinstance(dm, Mapping) or not dm:
            raise _fail(source, f"demands[{i}]", "expected {UE id: Mbit/s} or a list of Mbit/s, "
                        "one per UE in the scene's order (0 or - for a UE that sends nothing)")
        for uid, v in dm.items():
            _number(source, f"demands[{i}].{uid}", v, 0.0, strict_low=True)
        workloads.append(Workload(f"demands-{i + 1}", "demands", dict(dm)))
    if not workloads:
        raise _fail(source, "cases", "no traffic: give cases, mcs or demands")
    names = [w.name for w in workloads]
    if len(set(names)) != len(names):
        raise _fail(source, "cases", "the same workload appears twice")
    load_scales = _load_scales(source, d.get("load_scales", [1.0]), [w.name for w in workloads])
    workloads = _scaled(workloads, load_scales)

    cases_file = d.get("cases_file")
    if cases_file is not None:
        if not isinstance(cases_file, str) or "\x00" in cases_file:
            raise _fail(source, "cases_file", "expected the path of a vtopa-cases/1 file")
        cases_file = (base_dir / cases_file).resolve()
        if not _is_file(cases_file):
            raise _fail(source, "cases_file", f"{cases_file} does not exist")

    offset_m = _number(source, "offset_m", d.get("offset_m", DEFAULT_CAMPAIGN["offset_m"]), 0.0)
    positions = [_position(source, i, e, offset_m)
                 for i, e in enumerate(_as_list(d.get("positions", DEFAULT_CAMPAIGN["positions"])))]
    if not positions:
        raise _fail(source, "positions", "is empty: no position, no run; list at least one, e.g. [optimal]")
    pnames = [p.name for p in positions]
    if len(set(pnames)) != len(pnames):
        raise _fail(source, "positions", f"duplicated position names: {pnames}")
    if "positions" not in d:  # the default positions: those for workloads the campaign lacks go
        dropped: set[str] = set()
        for p in list(positions):
            if (p.workloads and not set(p.workloads) & set(names)) or p.base in dropped:
                dropped.add(p.name)
                positions.remove(p)
        pnames = [p.name for p in positions]
    for i, p in enumerate(positions):  # an offset is simulated where its base is, unless it says
        base = next((b for b in positions if b.name == p.base), None) if p.kind == "offset" else None
        if base is not None and base.workloads and not p.workloads:
            import dataclasses

            positions[i] = dataclasses.replace(p, workloads=base.workloads)
    for p in positions:
        if p.kind == "offset" and p.base not in pnames:
            raise _fail(source, "positions", f"position {p.name!r} is an offset from {p.base!r}, "
                        "which is not in the list (add it)")
        unknown = [w for w in p.workloads if w not in names]
        if unknown:
            raise _fail(source, "positions", f"position {p.name!r}: workloads: unknown workload "
                        f"{unknown[0]!r}; the campaign's are: {', '.join(names)}")
        base = next((b for b in positions if b.name == p.base), None) if p.kind == "offset" else None
        if base is not None and base.workloads and not set(p.workloads or names) <= set(base.workloads):
            raise _fail(source, "positions", f"position {p.name!r} is an offset from {p.base!r}, which is "
                        f"simulated only for {', '.join(base.workloads)}; give it the same workloads")

    opt = dict(DEFAULT_CAMPAIGN["optimizer"])
    given = d.get("optimizer", {}) or {}
    if not isinstance(given, Mapping):
        raise _fail(source, "optimizer", "expected {method, model, seed}")
    for k in given:
        if k not in OPTIMIZER_KEYS:
            raise _fail(source, f"optimizer.{k}", f"unknown key; known: {', '.join(OPTIMIZER_KEYS)}")
    opt.update(given)
    if opt["method"] not in METHODS:
        raise _fail(source, "optimizer.method", f"choose one of {', '.join(METHODS)}")
    if opt["model"] not in MODELS:
        raise _fail(source, "optimizer.model", f"choose one of {', '.join(MODELS)}")
    if opt["objective"] not in OBJECTIVES:
        raise _fail(source, "optimizer.objective", f"choose one of {', '.join(OBJECTIVES)}")
    if opt.get("calibration") is not None:
        if not isinstance(opt["calibration"], str):
            raise _fail(source, "optimizer.calibration", "expected a path to a calibration table")
        cal = Path(opt["calibration"])
        cal = cal if cal.is_absolute() else (base_dir / cal).resolve()
        if not cal.is_file():
            raise _fail(source, "optimizer.calibration", f"{cal} does not exist (make one with "
                        "./vtopa calibrate)")
        opt["calibration"] = str(cal)

    runs = _number(source, "runs", d.get("runs", DEFAULT_CAMPAIGN["runs"]), 1, integer=True)
    if runs > MAX_RUNS:  # docs/limits.md
        raise _fail(source, "runs", f"must be <= {MAX_RUNS} per position, got {runs!r} (docs/limits.md)")
    first_run = _number(source, "first_run", d.get("first_run", 1), 1, integer=True)
    if first_run + runs - 1 > 4294967295:  # run numbers are unsigned 32-bit in the simulator
        raise _fail(source, "first_run", f"first_run + runs - 1 = {first_run + runs - 1:g} exceeds "
                    "4294967295, the largest run number")
    seed = _number(source, "seed", d.get("seed", 1), 1, integer=True)
    duration = _number(source, "duration_s", d.get("duration_s", DEFAULT_CAMPAIGN["duration_s"]), 0.0, strict_low=True)
    warmup = _number(source, "warmup_s", d.get("warmup_s", DEFAULT_CAMPAIGN["warmup_s"]), 0.0)
    if duration <= warmup:
        raise _fail(source, "duration_s", f"must exceed warmup_s ({warmup:g}): it includes the warm-up")
    timeout = _number(source, "timeout_s", d.get("timeout_s", DEFAULT_CAMPAIGN["timeout_s"]), 0.0, strict_low=True)
    radio = _as_list(d.get("radio", [{}]))
    for i, r in enumerate(radio):
        if not isinstance(r, Mapping):
            raise _fail(source, f"radio[{i}]", "expected an object of radio overrides (see docs/simulator.md)")
    from .runspec import check_campaign_fields, timeout_problem  # the run schema (harness/run-schema.json)

    check_campaign_fields(duration, warmup, radio, lambda f, p: _fail(source, f, p))
    if timeout_problem(timeout):
        raise _fail(source, "timeout_s", timeout_problem(timeout))

    total = len(scenes) * len(workloads) * len(radio) * len(positions) * int(runs)
    if total > MAX_TOTAL_RUNS:  # docs/limits.md
        raise _fail(source, "runs", f"{len(scenes)} scenes x {len(workloads)} workloads x {len(radio)} radio "
                    f"variants x {len(positions)} positions x {runs} runs = {total} runs in all; at most "
                    f"{MAX_TOTAL_RUNS} (docs/limits.md): split the campaign")
    return Campaign(name=name, description=str(d.get("description", "")), source=source, base_dir=base_dir,
                    scenes=scenes, workloads=workloads, cases_file=cases_file, positions=positions,
                    optimizer=opt, runs=int(runs), first_run=int(first_run), seed=int(seed),
                    duration_s=duration, warmup_s=warmup, radio=[dict(r) for r in radio],
                    timeout_s=timeout, load_scales=load_scales, raw=dict(data))


#: Fields of a resolved campaign that do not change what it runs: two campaigns that
#: differ only in these write the same runs (a name, a description, a time limit).
NOT_IDENTITY = ("name", "description", "source", "timeout_s")


def campaign_identity(resolved: Mapping[str, Any]) -> dict[str, Any]:
    """What makes a resolved campaign (``Campaign.resolved()``, as stored in
    ``campaign.json``) the campaign it is: everything that changes its runs.  Scenes
    count by file name here (a clone elsewhere has other paths); their contents are
    compared through :func:`scene_digests`."""
    out = {k: v for k, v in resolved.items() if k not in NOT_IDENTITY}
    out["scenes"] = [Path(str(p)).name for p in resolved.get("scenes", [])]
    for key in ("cases_file", "optimizer"):  # paths inside: by file name too
        if key == "cases_file" and out.get(key):
            out[key] = Path(str(out[key])).name
        if key == "optimizer" and isinstance(out.get(key), Mapping) and out[key].get("calibration"):
            out[key] = dict(out[key], calibration=Path(str(out[key]["calibration"])).name)
    return json.loads(json.dumps(out, sort_keys=True, default=str))


def scene_digests(campaign: Campaign) -> list[str]:
    """sha256 of each scene file's content: a scene edited in place is another campaign."""
    return ["sha256:" + hashlib.sha256(p.read_bytes()).hexdigest() for p in campaign.scenes]


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file (``.yaml``, ``.yml`` or ``.json``)."""
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except OSError as exc:
        raise CampaignError(f"{p}: cannot read the campaign file: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise CampaignError(f"{p}: byte {exc.start}: not UTF-8 text ({exc.reason}); save the file as UTF-8") from None
    try:
        data = json.loads(text) if p.suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise CampaignError(f"{p}: not valid {'JSON' if p.suffix == '.json' else 'YAML'}: {exc}") from exc
    except RecursionError:
        raise CampaignError(f"{p}: nested too deeply to read; a campaign nests a few levels") from None
    return parse_campaign(data, str(p), p.resolve().parent)


def default_campaign() -> Campaign:
    return parse_campaign(DEFAULT_CAMPAIGN, "<default campaign>", REPO_ROOT)

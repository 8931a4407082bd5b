"""Use cases (traffic demands per UE) as data: the ``vtopa-cases/1`` format.

A cases file lives beside its scene so that a user adds a case or an MCS mix
without touching Python.  Each case gives, per UE id, either an 802.11ac MCS
index (``mcs``; the demand is that MCS's data rate at 160 MHz, 1 spatial
stream, 800 ns GI) or a demand in Mbit/s (``demands_mbps``).  UEs a case
does not name send nothing.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .jsonfile import MAX_NESTING, nesting_depth, read_json
from .loader import SceneError
from .model import Scene
from .names import name_problem

CASES_FORMAT = "vtopa-cases/1"

#: Demands are in [MIN_DEMAND_MBPS, MAX_DEMAND_MBPS] Mbit/s: the top is more than any
#: 802.11ac link carries, the bottom one packet in seconds; 1e12 or 1e-300 Mbit/s
#: made the simulator's traffic model hang (docs/limits.md).
MIN_DEMAND_MBPS = 0.001
MAX_DEMAND_MBPS = 10000.0
#: Fields of a case (a typo such as "demand_mbps" is refused, not ignored).
CASE_FIELDS = ("description", "note", "mcs", "demands_mbps")

#: 802.11ac (VHT) data rates, 1 spatial stream, 800 ns GI, 160 MHz (Mbit/s), MCS 0-9.
VHT160_RATES_MBPS = (58.5, 117.0, 175.5, 234.0, 351.0, 468.0, 526.5, 585.0, 702.0, 780.0)


@dataclass(frozen=True)
class Case:
    """One use case: a demand in Mbit/s per UE id (only the UEs that send)."""

    name: str
    description: str
    demands_mbps: dict[str, float]


def cases_path_for(scene_path: str | Path) -> Path:
    """The default cases file of a scene: ``<stem>.cases.json`` beside it, else ``cases.json``."""
    p = Path(scene_path)
    specific = p.with_name(f"{p.stem}.cases.json")
    return specific if specific.exists() else p.with_name("cases.json")


def _demands(label: str, name: str, spec: Mapping[str, Any],
             scene: Scene | None) -> dict[str, float]:
    where = f"{label}: cases.{name}"
    has_mcs, has_dem = "mcs" in spec, "demands_mbps" in spec
    if has_mcs == has_dem:
        raise SceneError(f'{where}: give exactly one of "mcs" (UE id -> MCS index) or '
                         '"demands_mbps" (UE id -> Mbit/s)')
    raw = spec["mcs" if has_mcs else "demands_mbps"]
    if isinstance(raw, list) and has_mcs:
        if scene is None:
            raise SceneError(f"{where}.mcs: a list needs the scene to name the UEs; use an object")
        if len(raw) != len(scene.ues):
            raise SceneError(f"{where}.mcs: {len(raw)} values for {len(scene.ues)} UEs; give one "
                             "MCS index per UE in the scene's order")
        raw = dict(zip(scene.ue_ids, raw))
    if not isinstance(raw, Mapping) or not raw:
        raise SceneError(f"{where}: expected a non-empty object UE id -> value")
    out = {}
    for uid, v in raw.items():
        if scene is not None and uid not in scene.ue_ids:
            raise SceneError(f"{where}: UE {_short(uid)} is not in scene {scene.name!r} "
                             f"(its UEs: {', '.join(scene.ue_ids[:20])}"
                             f"{', ...' if len(scene.ue_ids) > 20 else ''})")
        if has_mcs:
            if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < len(VHT160_RATES_MBPS):
                raise SceneError(f"{where}.mcs.{uid}: {_short(v)} is not an MCS index 0-9")
            out[uid] = VHT160_RATES_MBPS[v]
        else:
            if not isinstance(v, (int, float)) or isinstance(v, bool) \
                    or not MIN_DEMAND_MBPS <= float(v) <= MAX_DEMAND_MBPS:
                raise SceneError(f"{where}.demands_mbps.{uid}: {_short(v)} is not a rate in "
                                 f"[{MIN_DEMAND_MBPS:g}, {MAX_DEMAND_MBPS:g}] Mbit/s; give a "
                                 "positive demand in that range (docs/limits.md)")
            out[uid] = float(v)
    return out


def _short(v: Any) -> str:
    """A value in a message, cut short."""
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _check_case(label: str, name: Any, spec: Any, from_file: bool) -> None:
    """A case name (it may name result files) and the case's fields."""
    problem = name_problem(name) if from_file else (None if isinstance(name, str) else "not a string")
    if problem is not None:
        raise SceneError(f"{label}: cases: case name {problem}; a case name becomes part of file "
                         "names, so use letters, digits, . _ + - (not starting with a dot)")
    if not isinstance(spec, Mapping):
        raise SceneError(f"{label}: cases.{name}: expected an object")
    for key in spec:
        if key not in CASE_FIELDS:
            raise SceneError(f"{label}: cases.{name}.{_short(key)}: unknown field; known: "
                             f"{', '.join(CASE_FIELDS)}; fix the name or remove it")
    if "description" in spec and not isinstance(spec["description"], str):
        raise SceneError(f"{label}: cases.{name}.description: expected a string")


def load_cases(path_or_dict: str | Path | Mapping[str, Any],
               scene: Scene | None = None) -> dict[str, Case]:
    """Read a ``vtopa-cases/1`` file; with ``scene``, check its UE ids.  Raises SceneError."""
    if isinstance(path_or_dict, Mapping):
        data, label = path_or_dict, "<cases>"
        if nesting_depth(data) > MAX_NESTING:
            raise SceneError(f"{label}: nested more than {MAX_NESTING} levels deep")
    else:
        label = str(path_or_dict)
        data = read_json(path_or_dict, "cases", SceneError)
    if not isinstance(data, Mapping) or data.get("format") != CASES_FORMAT:
        got = data.get("format") if isinstance(data, Mapping) else None
        raise SceneError(f"{label}: format: unknown format {_short(got)}; expected "
                         f"{CASES_FORMAT!r}")
    for key in data:
        if key not in ("format", "note", "description", "cases"):
            raise SceneError(f"{label}: {_short(key)}: unknown field; known: format, cases, "
                             "note, description; fix the name or remove it")
    cases = data.get("cases")
    if not isinstance(cases, Mapping) or not cases:
        raise SceneError(f"{label}: cases: expected an object case name -> case")
    out = {}
    for name, spec in cases.items():
        _check_case(label, name, spec, not isinstance(path_or_dict, Mapping))
        out[name] = Case(name=name, description=str(spec.get("description", "")),
                         demands_mbps=_demands(label, name, spec, scene))
    return out

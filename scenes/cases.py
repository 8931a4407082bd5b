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

from .loader import SceneError
from .model import Scene

CASES_FORMAT = "vtopa-cases/1"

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
            raise SceneError(f"{where}: UE {uid!r} is not in scene {scene.name!r} "
                             f"(its UEs: {', '.join(scene.ue_ids)})")
        if has_mcs:
            if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < len(VHT160_RATES_MBPS):
                raise SceneError(f"{where}.mcs.{uid}: {v!r} is not an MCS index 0-9")
            out[uid] = VHT160_RATES_MBPS[v]
        else:
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not 0 < float(v) < 1e6:
                raise SceneError(f"{where}.demands_mbps.{uid}: {v!r} is not a positive rate "
                                 "in Mbit/s")
            out[uid] = float(v)
    return out


def load_cases(path_or_dict: str | Path | Mapping[str, Any],
               scene: Scene | None = None) -> dict[str, Case]:
    """Read a ``vtopa-cases/1`` file; with ``scene``, check its UE ids.  Raises SceneError."""
    if isinstance(path_or_dict, Mapping):
        data, label = path_or_dict, "<cases>"
    else:
        label = str(path_or_dict)
        try:
            data = json.loads(Path(path_or_dict).read_text())
        except OSError as exc:
            raise SceneError(f"{label}: cannot read the cases file: {exc.strerror}") from exc
        except json.JSONDecodeError as exc:
            raise SceneError(f"{label}: line {exc.lineno}: not valid JSON ({exc.msg})") from exc
    if not isinstance(data, Mapping) or data.get("format") != CASES_FORMAT:
        got = data.get("format") if isinstance(data, Mapping) else None
        raise SceneError(f"{label}: format: unknown format {got!r}; expected {CASES_FORMAT!r}")
    cases = data.get("cases")
    if not isinstance(cases, Mapping) or not cases:
        raise SceneError(f"{label}: cases: expected an object case name -> case")
    out = {}
    for name, spec in cases.items():
        if not isinstance(spec, Mapping):
            raise SceneError(f"{label}: cases.{name}: expected an object")
        out[name] = Case(name=name, description=str(spec.get("description", "")),
                         demands_mbps=_demands(label, name, spec, scene))
    return out

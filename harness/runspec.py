"""Python-side validation of run specs (``vtopa-run/1``) before ns-3 starts.

The scenario program validates every spec itself (``run-spec.cc``); this
check runs first so that a spec the Python readers would refuse (a scene
with a typo, a demand of 1e12 Mbit/s, a non-UTF-8 file) fails with the same
messages as a scene or cases file, in milliseconds, before a process starts.
The top-level fields are those the C++ reader knows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from scenes import SceneError, load_scene
from scenes.cases import MAX_DEMAND_MBPS, MIN_DEMAND_MBPS
from scenes.jsonfile import read_json

SPEC_FORMAT = "vtopa-run/1"
#: The top-level fields of run-spec.cc's LoadRunSpec.
SPEC_FIELDS = ("format", "scene", "uav", "demands_mbps", "run", "seed", "duration_s",
               "warmup_s", "radio", "metadata", "name", "note")
#: run and seed are unsigned 32-bit in the scenario program.
MAX_UINT32 = 4294967295
#: Longest simulated time accepted (s), as run-spec.cc's kMaxDurationS.
MAX_DURATION_S = 3600.0


class SpecError(SceneError):
    """A run spec that cannot be simulated; the message names the file and field."""


def _fail(label: str, field: str, problem: str) -> SpecError:
    return SpecError(f"{label}: {field}: {problem}")


def _finite(label: str, field: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise _fail(label, field, f"expected a finite number, got {repr(v)[:60]}")
    return float(v)


def _integer(label: str, field: str, v: Any, lo: int, hi: int) -> int:
    x = _finite(label, field, v)
    if x != int(x) or not lo <= x <= hi:
        raise _fail(label, field, f"expected an integer in [{lo}, {hi}], got {repr(v)[:60]}")
    return int(x)


def _scene(label: str, doc: Mapping[str, Any], base: Path | None):
    raw = doc.get("scene")
    if isinstance(raw, Mapping):
        return load_scene(raw, source=f"{label}: scene")
    if isinstance(raw, str) and raw:
        path = Path(raw)
        if not path.is_absolute() and base is not None:
            path = base / path
        try:
            return load_scene(path)
        except SceneError as exc:
            raise SpecError(f"{label}: scene: {exc}") from None
    raise _fail(label, "scene", "expected an inline vtopa-scene/1 object or the path of a scene file")


def check_spec(spec: str | Path | Mapping[str, Any], label: str | None = None) -> dict[str, Any]:
    """The spec as a dict if Python's readers accept it, else a SpecError
    (scene problems as the scene loader words them)."""
    base = None
    if isinstance(spec, Mapping):
        doc, label = spec, label or "<spec>"
    else:
        label = label or str(spec)
        base = Path(spec).resolve().parent
        doc = read_json(spec, "run spec", SpecError, label=label)
    if not isinstance(doc, Mapping):
        raise _fail(label, "(top level)", f"expected a JSON object, got {type(doc).__name__}")
    for key in doc:
        if key not in SPEC_FIELDS:
            raise _fail(label, str(key)[:60], f"unknown field (a typo?); known fields: {', '.join(SPEC_FIELDS)}")
    if doc.get("format") != SPEC_FORMAT:
        raise _fail(label, "format", f"unknown format {repr(doc.get('format'))[:60]}; expected {SPEC_FORMAT!r}")
    for key in ("scene", "uav", "demands_mbps"):
        if key not in doc:
            raise _fail(label, key, "missing; add this field")
    scene = _scene(label, doc, base)
    uav = doc["uav"]
    if not isinstance(uav, list) or len(uav) != 3:
        raise _fail(label, "uav", f"expected [x, y, z], got {repr(uav)[:60]}")
    for k, v in enumerate(uav):
        _finite(label, f"uav[{k}]", v)
    demands = doc["demands_mbps"]
    if not isinstance(demands, Mapping):
        raise _fail(label, "demands_mbps", 'expected an object {"UE id": Mbit/s}')
    for uid, v in demands.items():
        if uid not in scene.ue_ids:
            raise _fail(label, f"demands_mbps.{str(uid)[:60]}", "unknown UE; the scene's UEs are "
                        f"{', '.join(scene.ue_ids[:20])}")
        d = _finite(label, f"demands_mbps.{uid}", v)
        if d != 0 and not MIN_DEMAND_MBPS <= d <= MAX_DEMAND_MBPS:
            raise _fail(label, f"demands_mbps.{uid}", f"{d:g} is not 0 (idle) or a rate in "
                        f"[{MIN_DEMAND_MBPS:g}, {MAX_DEMAND_MBPS:g}] Mbit/s (docs/limits.md)")
    for key in ("run", "seed"):
        if key in doc:
            _integer(label, key, doc[key], 1, MAX_UINT32)
    duration = _finite(label, "duration_s", doc.get("duration_s", 10.0))  # run-spec.h's defaults
    warmup = _finite(label, "warmup_s", doc.get("warmup_s", 1.0))
    if not 0 <= warmup < duration <= MAX_DURATION_S:
        raise _fail(label, "duration_s", f"need 0 <= warmup_s ({warmup:g}) < duration_s ({duration:g}) "
                    f"<= {MAX_DURATION_S:g} s")
    if "radio" in doc and not isinstance(doc["radio"], Mapping):
        raise _fail(label, "radio", "expected an object of radio overrides (docs/simulator.md)")
    return dict(doc)

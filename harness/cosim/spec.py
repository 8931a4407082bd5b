"""The co-simulation spec ``vtopa-cosim/1``: read, validated, resolved.

Fields, types, ranges and defaults come from harness/cosim-schema.json (the
conventions of harness/run-schema.json); what spans fields is checked here:
the UAV's start in the venue and outside buildings, the duration a whole
number of slots, the demands and the radio object against the run schema (the
co-simulation hands ns-3 a vtopa-run/1 spec built from this one, so a radio
value ns-3 would refuse is refused now).  Every message names the file, the
field and the fix (docs/cosim.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from scenes import Scene, SceneError, load_scene
from scenes.jsonfile import read_object
from scenes.schema import check_object, default, load_schema, printable

from .demand import DemandSchedule, load_schedule
from .errors import CosimError
from .mobility import Mobility, make_mobility

SCHEMA_PATH = Path(__file__).resolve().parent.parent / "cosim-schema.json"
SCHEMA: dict[str, Any] = load_schema(SCHEMA_PATH)
FORMAT = SCHEMA["describes"]
POLICIES = tuple(SCHEMA["values"]["spec"]["policy"]["enum"])
#: Most slots in one co-simulation: its rows and controller calls grow with them.
MAX_SLOTS = 36_000


@dataclass
class CosimSpec:
    """A validated co-simulation: everything a policy's run needs."""

    label: str
    base: Path
    doc: dict[str, Any]
    scene: Scene
    scene_ref: Any                 #: the spec's "scene" (a path made absolute, or the inline object)
    demands: DemandSchedule
    mobility: Mobility
    slot_s: float
    duration_s: float
    uav_start: np.ndarray
    uav_max_speed_mps: float
    policy: str
    optimizer: dict[str, Any]
    controller: dict[str, Any] | None
    backend: str
    run: int
    seed: int
    radio: dict[str, Any] = field(default_factory=dict)
    controller_delay_s: float = 0.0   #: a decision takes effect this long after its slot's start

    @property
    def n_slots(self) -> int:
        return int(round(self.duration_s / self.slot_s))

    def slot_times(self) -> np.ndarray:
        """(K,) each slot's start time."""
        return np.arange(self.n_slots) * self.slot_s

    def run_spec(self, uav: np.ndarray | None = None, duration_s: float | None = None) -> dict[str, Any]:
        """The vtopa-run/1 spec ns-3 is built from: the scene, the UAV's start, every UE
        that sends at some time at its peak demand (ns-3 gives it a station), no warm-up
        (each slot is measured), the spec's run, seed and radio."""
        peak = self.demands.peak()
        doc = {"format": "vtopa-run/1", "scene": self.scene_ref,
               "uav": [float(v) for v in (self.uav_start if uav is None else uav)],
               "demands_mbps": {u: float(d) for u, d in zip(self.demands.ue_ids, peak) if d > 0},
               "run": self.run, "seed": self.seed,
               "duration_s": float(self.duration_s if duration_s is None else duration_s),
               "warmup_s": 0.0}
        if self.radio:
            doc["radio"] = dict(self.radio)
        return doc


def _scene(label: str, raw: Any, base: Path) -> tuple[Scene, Any]:
    if isinstance(raw, Mapping):
        try:
            return load_scene(raw, source=f"{label}: scene"), dict(raw)
        except SceneError as exc:
            raise CosimError(str(exc)) from None
    path = Path(raw)
    path = path if path.is_absolute() else base / path
    try:
        return load_scene(path), str(path.resolve())
    except SceneError as exc:
        raise CosimError(f"{label}: scene: {exc}") from None


def _inside_building(scene: Scene, p: np.ndarray) -> str | None:
    from harness.runspec import _inside
    return _inside(scene, p)


def _check_uav(fail, scene: Scene, p: np.ndarray) -> None:
    if p[2] <= 0:
        raise fail("uav_start[2]", "the UAV's height must be > 0")
    v = scene.venue
    if any(not v[a][0] <= p[k] <= v[a][1] for k, a in enumerate("xyz")):
        ranges = ", ".join(f"{a} [{v[a][0]:g}, {v[a][1]:g}]" for a in "xyz")
        raise fail("uav_start", f"the UAV starts outside the scene's venue ({ranges}); move it inside")
    bid = _inside_building(scene, p)
    if bid is not None:
        raise fail("uav_start", f"the UAV starts inside building '{printable(bid)}'; move it outside or "
                                "above the roof")


def load_spec(spec: str | Path | Mapping[str, Any], label: str | None = None,
              base: Path | None = None) -> CosimSpec:
    """A validated :class:`CosimSpec` from a file or dict, else a CosimError."""
    doc, label, folder, fail = read_object(spec, "co-simulation spec", CosimError,
                                           "<cosim spec>", label)
    doc = dict(doc)
    base = folder or base or Path.cwd()
    if doc.get("format") != FORMAT and isinstance(doc.get("format"), str):
        raise fail("format", f"unknown format {printable(doc['format'][:60])!r}; this program reads {FORMAT!r}")
    check_object(SCHEMA, "spec", doc, "", fail)
    scene, scene_ref = _scene(label, doc["scene"], base)
    slot = float(doc.get("slot_s", default(SCHEMA, "spec", "slot_s")))
    duration = float(doc["duration_s"])
    n = duration / slot
    if abs(n - round(n)) > 1e-9 * max(1.0, n) or round(n) < 1:
        raise fail("duration_s", f"{duration:g} s is not a whole number of slots of {slot:g} s; make it a "
                                 f"multiple of slot_s (e.g. {max(1, math.ceil(n)) * slot:g})")
    if round(n) > MAX_SLOTS:
        raise fail("duration_s", f"{round(n)} slots is more than {MAX_SLOTS}; shorten the run or lengthen slot_s")
    uav = np.array(doc["uav_start"], float)
    _check_uav(fail, scene, uav)

    base_demands = dict(doc.get("demands_mbps") or {})
    for uid in base_demands:
        if uid not in scene.ue_ids:
            name = printable(str(uid)[:60])
            raise fail(f"demands_mbps.{name}", f"unknown UE '{name}'; the scene's UEs are: "
                                               f"{printable(', '.join(scene.ue_ids[:20]))}")
    if "demand_schedule" in doc:
        path = Path(doc["demand_schedule"])
        demands = load_schedule(path if path.is_absolute() else base / path, scene, base_demands, label)
    elif "demands_mbps" in doc:
        demands = DemandSchedule(scene.ue_ids, base_demands)
    else:
        raise fail("demands_mbps", "missing; give demands_mbps (constant demands) or demand_schedule "
                                   "(a CSV t,id,demand_mbps), or both")
    if not (demands.peak() > 0).any():
        raise fail("demands_mbps", "no UE ever has a demand > 0; give at least one UE a demand")

    mobility = make_mobility(doc.get("mobility"), scene, duration, base, label, SCHEMA, fail)

    opt = {k: doc.get("optimizer", {}).get(k, default(SCHEMA, "optimizer", k))
           for k in SCHEMA["fields"]["optimizer"]["optional"]}
    policy = doc.get("policy", default(SCHEMA, "spec", "policy"))
    controller = doc.get("controller")
    if policy == "python" and controller is None:
        raise fail("controller", "missing; policy \"python\" needs {\"class\": \"module:Class\"} "
                                 "(docs/cosim.md, the controller interface)")
    delay = float(doc.get("controller_delay_s", default(SCHEMA, "spec", "controller_delay_s")))
    if delay >= duration:
        raise fail("controller_delay_s", f"{delay:g} s is not less than duration_s ({duration:g} s): no "
                                         "decision would take effect; shorten the delay")
    radio = doc.get("radio") or {}
    if not isinstance(radio, Mapping):
        raise fail("radio", f"expected an object, got {type(radio).__name__}")
    cs = CosimSpec(label=label, base=base, doc=dict(doc), scene=scene, scene_ref=scene_ref,
                   demands=demands, mobility=mobility, slot_s=slot, duration_s=duration,
                   uav_start=uav,
                   uav_max_speed_mps=float(doc.get("uav_max_speed_mps",
                                                   default(SCHEMA, "spec", "uav_max_speed_mps"))),
                   policy=policy, optimizer=opt, controller=dict(controller) if controller else None,
                   backend=doc.get("backend", default(SCHEMA, "spec", "backend")),
                   run=int(doc.get("run", default(SCHEMA, "spec", "run"))),
                   seed=int(doc.get("seed", default(SCHEMA, "spec", "seed"))), radio=dict(radio),
                   controller_delay_s=delay)
    _check_run_spec(cs, fail)
    return cs


def _check_run_spec(cs: CosimSpec, fail) -> None:
    """The vtopa-run/1 spec ns-3 will get, against the run schema: radio values, the
    packet-rate and load limits (docs/limits.md), named as this spec's fields."""
    from harness.runspec import SpecError, check_spec

    try:
        check_spec(cs.run_spec(), label=cs.label)
    except SpecError as exc:
        text = str(exc)
        raise CosimError(text.replace(f"{cs.label}: duration_s:", f"{cs.label}: duration_s (with the peak "
                                                                  "demands):")) from None

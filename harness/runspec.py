"""Python-side validation of run specs (``vtopa-run/1``) before ns-3 starts.

The fields, types, ranges and defaults come from harness/run-schema.json,
the file the scenario program (run-spec.cc) compiles in and checks every
spec against again; the scene is read by scenes.load_scene, whose schema
the program shares too.  So a bad spec fails here, in milliseconds and
before a process starts, with the message the program would give (file,
field, fix).  Only ns-3's channel table (channel number for a width, and
frequency_hz as its centre) is left to the program.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from scenes import SceneError, load_scene
from scenes.jsonfile import read_object
from scenes.model import Scene
from scenes.polygon import points_in_polygon, points_on_boundary
from scenes.schema import check_object, check_value, default, load_schema, printable

SCHEMA_PATH = Path(__file__).with_name("run-schema.json")
SCHEMA: dict[str, Any] = load_schema(SCHEMA_PATH)
SPEC_FORMAT = SCHEMA["describes"]
#: The top-level fields of a run spec.
SPEC_FIELDS = tuple(SCHEMA["fields"]["spec"]["required"] + SCHEMA["fields"]["spec"]["optional"])
#: run and seed are unsigned 32-bit in the scenario program.
MAX_UINT32 = int(SCHEMA["values"]["spec"]["run"]["max"])
#: Longest simulated time accepted (s).
MAX_DURATION_S = float(SCHEMA["values"]["spec"]["duration_s"]["max"])
#: Highest packet rate of one UE (demand / packet size), packets per second.
MAX_PACKET_RATE = float(SCHEMA["limits"]["packets_per_second_per_ue"])
#: Most packets all UEs offer in one run: a run's time grows with them.
MAX_PACKETS = float(SCHEMA["limits"]["packets_per_run"])
#: Most bytes the sending UEs' queues can hold: a saturated run's memory.
MAX_QUEUED_BYTES = float(SCHEMA["limits"]["queued_bytes_per_run"])
#: BuildingPrism's tolerance (m): a point this close to a wall or the roof is outside.
EPSILON = 1e-9


#: Longest wall-time limit of one run (s): a week; beyond it (1e308) the OS timers overflow.
MAX_TIMEOUT_S = 7 * 86400.0


def timeout_problem(timeout: Any) -> str | None:
    """Why ``timeout`` (seconds, or None for no limit) is not a usable wall-time limit."""
    if timeout is None:
        return None
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not 0 < timeout <= MAX_TIMEOUT_S:
        return f"{timeout!r} s is not a wall-time limit in (0, {MAX_TIMEOUT_S:g}] s (a week)"
    return None


def check_campaign_fields(duration: float, warmup: float, radios: list, fail) -> None:
    """What a campaign puts into every spec (duration_s, warmup_s, each radio
    variant) against the run schema, so that a bad value fails once, when the
    campaign is read, not in every run."""
    for key, v in (("duration_s", duration), ("warmup_s", warmup)):
        check_value(SCHEMA, SCHEMA["values"]["spec"][key], v, key, fail)
    for i, radio in enumerate(radios):
        check_object(SCHEMA, "radio", radio, f"radio[{i}].", fail)


class SpecError(SceneError):
    """A run spec that cannot be simulated; the message names the file and field."""


def _scene(label: str, raw: Any, base: Path | None) -> Scene:
    if isinstance(raw, Mapping):
        try:
            return load_scene(raw, source=f"{label}: scene")
        except SpecError:
            raise
        except SceneError as exc:
            raise SpecError(str(exc)) from None
    path = Path(raw)
    if not path.is_absolute() and base is not None:
        path = base / path
    try:
        return load_scene(path)
    except SceneError as exc:
        raise SpecError(f"{label}: scene: {exc}") from None


def _inside(scene: Scene, p: np.ndarray) -> str | None:
    """The id of the building whose inside (not its walls or roof) holds ``p``, as
    BuildingPrism::IsInside decides."""
    for b in scene.buildings:
        if EPSILON < p[2] < b.height - EPSILON and points_in_polygon(p[None, :2], b.footprint)[0] \
                and not points_on_boundary(p[None, :2], b.footprint, EPSILON)[0]:
            return b.id
    return None


def _check_uav(fail, scene: Scene, uav: list, field: str = "uav") -> None:
    p = np.array(uav, float)
    if p[2] <= 0:
        raise fail(f"{field}[2]", "the UAV's height must be > 0")
    if any(not lo <= p[k] <= hi for k, (lo, hi) in enumerate(scene.venue[a] for a in "xyz")):
        ranges = ", ".join(f"{a} [{scene.venue[a][0]:g}, {scene.venue[a][1]:g}]" for a in "xyz")
        raise fail(field, f"the UAV lies outside the scene's venue ({ranges}); move it inside")
    bid = _inside(scene, p)
    if bid is not None:
        raise fail(field, f"the UAV is inside building '{printable(bid)}'; move it outside or above the roof")


def _check_uavs(fail, scene: Scene, doc: Mapping[str, Any], radio: Mapping[str, Any]) -> None:
    """The UAVs of ``uavs`` (positions, channels) and the association, as run-spec.cc
    checks them (docs/simulator.md, "Several UAVs"); only whether a channel number is in
    ns-3's table is left to the scenario program."""
    from optimizer.channels import CHANNELS

    uavs = doc["uavs"]
    k = len(uavs)
    association = doc.get("association", default(SCHEMA, "spec", "association"))
    co_channel = doc.get("co_channel", default(SCHEMA, "spec", "co_channel"))
    for i, u in enumerate(uavs):
        _check_uav(fail, scene, u["position"], f"uavs[{i}].position")
        if association == "strongest" and "ues" in u:
            raise fail(f"uavs[{i}].ues", 'given with association "strongest", which picks each UE\'s UAV '
                                         'itself; drop the lists or set association "assigned"')
    width = int(radio.get("channel_width_mhz", default(SCHEMA, "radio", "channel_width_mhz")))
    plan = CHANNELS[width]
    for key, problem in (("channel_number", "each has its own channel: give uavs[k].channel instead and drop "
                                            "radio.channel_number"),
                         ("frequency_hz", "the propagation frequency follows each UAV's channel; drop this "
                                          "field")):
        if k > 1 and key in radio:
            raise fail(f"radio.{key}", f"with {k} UAVs {problem}")
    if k > len(plan) and not co_channel:
        narrower = [w for w in (80, 40, 20) if w < width and len(CHANNELS[w]) >= k]
        fix = (f"a narrower radio.channel_width_mhz ({narrower[0]}: {len(CHANNELS[narrower[0]])} channels), "
               if narrower else "")
        raise fail("uavs", f"has {k} UAVs; at {width} MHz there are only {len(plan)} non-overlapping 5 GHz "
                           f"channels ({', '.join(map(str, plan))}), one per UAV; use {fix}fewer UAVs, or "
                           "co_channel true to let UAVs share channels")
    first: dict[int, int] = {}
    for i, u in enumerate(uavs):
        if "channel" in u:
            ch = int(u["channel"])
            if k == 1 and "channel_number" in radio and ch != radio["channel_number"]:
                raise fail(f"uavs[{i}].channel", f"channel {ch} differs from radio.channel_number "
                                                 f"{radio['channel_number']}; give one of them")
        else:
            ch = int(radio.get("channel_number", default(SCHEMA, "radio", "channel_number"))) if k == 1 \
                else plan[i % len(plan)]
        if ch in first and not co_channel:
            raise fail(f"uavs[{i}].channel", f"channel {ch} is also uavs[{first[ch]}]'s; give each UAV its own "
                       f"channel (at {width} MHz: {', '.join(map(str, plan))}), or set co_channel true to "
                       "simulate co-channel interference")
        first.setdefault(ch, i)
    if association == "assigned":
        _check_assignment(fail, scene, uavs, doc["demands_mbps"])


def _check_assignment(fail, scene: Scene, uavs: list, demands: Mapping[str, float]) -> None:
    """Association "assigned": each listed UE is the scene's and listed once, and every
    sending UE is listed (a lone UAV without a list serves every UE)."""
    owner: dict[str, int] = {}
    for i, u in enumerate(uavs):
        for j, uid in enumerate(u.get("ues", [])):
            name = printable(str(uid)[:60])
            if uid not in scene.ue_ids:
                raise fail(f"uavs[{i}].ues[{j}]", f"unknown UE '{name}'; name a UE of the scene")
            if uid in owner:
                raise fail(f"uavs[{i}].ues[{j}]", f"UE '{name}' is also listed by uavs[{owner[uid]}]; give "
                                                  "each UE one UAV")
            owner[uid] = i
    if len(uavs) == 1 and not any("ues" in u for u in uavs):
        return
    for uid in scene.ue_ids:
        if demands.get(uid, 0) > 0 and uid not in owner:
            raise fail("uavs", f"UE '{printable(uid[:60])}' sends (demands_mbps) but no uavs[k].ues lists it; "
                               'add it to its UAV\'s list, or set association "strongest"')


def check_spec(spec: str | Path | Mapping[str, Any], label: str | None = None) -> dict[str, Any]:
    """The spec as a dict if it can be simulated, else a SpecError (scene
    problems as the scene loader words them)."""
    doc, label, base, fail = read_object(spec, "run spec", SpecError, "<spec>", label)
    check_object(SCHEMA, "spec", doc, "", fail)
    scene = _scene(label, doc["scene"], base)
    radio = doc.get("radio", {})
    if "uav" in doc:
        _check_uav(fail, scene, doc["uav"])
    packet_bits = 8 * radio.get("packet_size_bytes", default(SCHEMA, "radio", "packet_size_bytes"))
    for uid, d in doc["demands_mbps"].items():
        if uid not in scene.ue_ids:
            name = printable(str(uid)[:60])
            raise fail(f"demands_mbps.{name}", f"unknown UE '{name}'; the scene's UEs are: "
                       f"{printable(', '.join(scene.ue_ids[:20]))}")
        if d * 1e6 / packet_bits > MAX_PACKET_RATE:
            raise fail(f"demands_mbps.{printable(uid[:60])}", f"{d:g} Mbit/s in packets of {packet_bits // 8} bytes is more "
                       f"than {MAX_PACKET_RATE:g} packets per second; lower the demand or raise "
                       "radio.packet_size_bytes (docs/limits.md)")
    duration = float(doc.get("duration_s", default(SCHEMA, "spec", "duration_s")))
    warmup = float(doc.get("warmup_s", default(SCHEMA, "spec", "warmup_s")))
    if duration <= warmup:
        raise fail("duration_s", f"must be greater than warmup_s ({warmup:g}): it is the total simulated "
                                 "time, warm-up included")
    if "uavs" in doc:
        _check_uavs(fail, scene, doc, radio)
    _check_load(fail, doc["demands_mbps"], radio, duration)
    _check_street_width(fail, scene, radio)
    return dict(doc)


def _check_street_width(fail, scene: Scene, radio: Mapping[str, Any]) -> None:
    """The street width the simulator derives from the scene (when the spec sets none)
    must lie in ns-3's range, else setting it aborts the run.  No gap between
    footprints exceeds the venue's diagonal, so small venues skip the derivation."""
    hi = float(SCHEMA["values"]["radio"]["street_width_m"]["max"])
    if "street_width_m" in radio or len(scene.buildings) < 2 \
            or np.hypot(*(scene.venue[a][1] - scene.venue[a][0] for a in "xy")) <= hi:
        return
    from optimizer.itu import derive_itu_params

    derived = derive_itu_params(scene)["street_width_m"]
    if derived > hi:
        raise fail("radio.street_width_m", f"not set, and the scene's buildings give {derived:g} m (the mean "
                   f"gap from each building to the nearest other one), beyond the {hi:g} m of ns-3's ITU-R "
                   "P.1411 model; set radio.street_width_m")


def _check_load(fail, demands: Mapping[str, float], radio: Mapping[str, Any], duration: float) -> None:
    """Bounded time and memory (docs/limits.md): the packets a run offers, and the
    bytes its sending UEs' queues can hold when saturated."""
    size = radio.get("packet_size_bytes", default(SCHEMA, "radio", "packet_size_bytes"))
    rate = sum(float(d) for d in demands.values()) * 1e6 / (8 * size)
    if rate * duration > MAX_PACKETS:
        raise fail("duration_s", f"{duration:g} s at {rate:g} packets per second (all UEs) is more than "
                                 f"{MAX_PACKETS:g} packets in a run; shorten the run, lower the demands or raise "
                                 "radio.packet_size_bytes (docs/limits.md)")
    queues = (radio.get("tc_queue_max_packets", default(SCHEMA, "radio", "tc_queue_max_packets"))
              + radio.get("mac_queue_max_packets", default(SCHEMA, "radio", "mac_queue_max_packets")))
    held = queues * size * sum(1 for d in demands.values() if d > 0)
    if held > MAX_QUEUED_BYTES:
        raise fail("radio.tc_queue_max_packets", f"the sending UEs' queues can hold {held:g} bytes "
                   f"((tc_queue_max_packets + mac_queue_max_packets) x packet_size_bytes x sending UEs), more "
                   f"than {MAX_QUEUED_BYTES:g}; lower the queue sizes or the packet size (docs/limits.md)")


def placement_uavs(placement: Mapping[str, Any]) -> list[dict[str, Any]]:
    """A placement's ``uavs`` as the run spec takes them: position, channel, UEs."""
    return [{"position": [float(v) for v in u["position"]], "channel": int(u["channel"]),
             "ues": list(u["ues"])} for u in placement["uavs"]]


def spec_from_placement(scene_doc: Mapping[str, Any], placement: Mapping[str, Any],
                        demands_mbps: Mapping[str, float], duration_s: float = 10.0,
                        warmup_s: float = 1.0, channel_width_mhz: int | None = None,
                        run: int = 1, seed: int = 1) -> dict[str, Any]:
    """A run spec (vtopa-run/1) that simulates a placement (vtopa-placement/1): its
    UAV, or its UAVs with their channels and UEs, the scene inline, the demands.
    Checked as ``./vtopa simulate`` would check it, so a spec written is a spec
    that runs."""
    spec: dict[str, Any] = {"format": SPEC_FORMAT, "scene": dict(scene_doc)}
    uavs = placement.get("uavs") or []
    if len(uavs) > 1:
        spec["uavs"] = placement_uavs(placement)
        if (placement.get("channel_plan") or {}).get("co_channel"):
            spec["co_channel"] = True
    else:
        spec["uav"] = [float(v) for v in placement["position"]]
    spec.update({"demands_mbps": {str(k): float(v) for k, v in demands_mbps.items()},
                 "run": int(run), "seed": int(seed), "duration_s": float(duration_s),
                 "warmup_s": float(warmup_s)})
    if channel_width_mhz is not None and int(channel_width_mhz) != 160:
        spec["radio"] = {"channel_width_mhz": int(channel_width_mhz)}
        if "uav" in spec and uavs and "channel" in uavs[0]:
            spec["radio"]["channel_number"] = int(uavs[0]["channel"])
    spec["metadata"] = {"from": "./vtopa optimize --spec-out", "method": placement.get("method"),
                        "model": (placement.get("model") or {}).get("name"),
                        "objective": placement.get("objective")}
    return check_spec(spec, "--spec-out")

"""Read and write ``vtopa-scene/1`` for the vision stage.

The renderer and the scorer read truth scenes; the extractor writes one.
Reading goes through ``scenes.load_scene`` (the project's validator) when
that package is importable, else through a small reader of the documented
fields, so the vision stage can be used and tested on its own.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import VisionError

FORMAT = "vtopa-scene/1"


@dataclass
class TruthBuilding:
    id: str
    footprint: np.ndarray    # (k, 2) float
    height: float


@dataclass
class TruthUE:
    id: str
    position: np.ndarray     # (3,) float


@dataclass
class SimpleScene:
    """The fields of a scene the vision stage needs."""

    name: str
    venue: dict[str, tuple[float, float]]
    buildings: list[TruthBuilding]
    ues: list[TruthUE]


def _fallback(doc: dict, label: str) -> SimpleScene:
    if doc.get("format") != FORMAT:
        raise VisionError(label, f"unknown format {doc.get('format')!r}",
                          f"set \"format\": \"{FORMAT}\"", field="format")
    try:
        venue = {k: (float(v[0]), float(v[1])) for k, v in doc["venue"].items()}
        blds = []
        for b in doc.get("buildings", []):
            bc = np.asarray(b["bottom_corners"], float)
            tc = np.asarray(b["top_corners"], float)
            blds.append(TruthBuilding(str(b["id"]), bc[:, :2].copy(), float(tc[0, 2])))
        ues = [TruthUE(str(u["id"]), np.asarray(u["position"], float))
               for u in doc.get("ues", [])]
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise VisionError(label, f"malformed scene ({exc!r})",
                          "see the vtopa-scene/1 format in formats.md") from exc
    return SimpleScene(str(doc.get("name", "scene")), venue, blds, ues)


def load_truth(path_or_dict: str | Path | dict, validate: bool = True) -> SimpleScene:
    """Load a scene file or dict; validated by ``scenes`` when available.

    validate=False reads the documented fields only (for extracted scenes
    that may, say, hold no UE at all).
    """
    label = "<scene>" if isinstance(path_or_dict, dict) else str(path_or_dict)
    load_scene = None
    if validate:
        try:
            from scenes import SceneError, load_scene  # type: ignore
        except ImportError:
            load_scene = None
    if load_scene is not None:
        try:
            sc = load_scene(path_or_dict)
        except SceneError as exc:
            raise VisionError(label, str(exc), "fix the scene file") from exc
        return SimpleScene(sc.name, {k: tuple(v) for k, v in sc.venue.items()},
                           [TruthBuilding(b.id, np.asarray(b.footprint, float), float(b.height))
                            for b in sc.buildings],
                           [TruthUE(u.id, np.asarray(u.position, float)) for u in sc.ues])
    if isinstance(path_or_dict, dict):
        return _fallback(path_or_dict, label)
    p = Path(path_or_dict)
    try:
        doc = json.loads(p.read_text())
    except OSError as exc:
        raise VisionError(p, f"cannot read ({exc.strerror})", "check the path") from exc
    except json.JSONDecodeError as exc:
        raise VisionError(p, f"not valid JSON ({exc})") from exc
    return _fallback(doc, label)


def scene_dict(name: str, venue: dict, buildings: list[dict], ues: list[dict],
               **extra: Any) -> dict:
    """Assemble a vtopa-scene/1 dict.

    buildings: dicts with id, footprint (k, 2), height, and optional extra
    keys copied as-is; ues: dicts with id, position (3,) and extras.
    """
    out_b = []
    for b in buildings:
        fp = np.asarray(b["footprint"], float)
        h = float(b["height"])
        entry = {"id": b["id"],
                 "bottom_corners": [[round(float(x), 3), round(float(y), 3), 0.0] for x, y in fp],
                 "top_corners": [[round(float(x), 3), round(float(y), 3), round(h, 3)]
                                 for x, y in fp]}
        entry.update({k: v for k, v in b.items() if k not in ("id", "footprint", "height")})
        out_b.append(entry)
    out_u = []
    for u in ues:
        entry = {"id": u["id"], "position": [round(float(c), 3) for c in u["position"]]}
        entry.update({k: v for k, v in u.items() if k not in ("id", "position")})
        out_u.append(entry)
    doc = {"format": FORMAT, "name": name,
           "venue": {k: [float(v[0]), float(v[1])] for k, v in venue.items()},
           "buildings": out_b, "ues": out_u}
    doc.update(extra)
    return doc

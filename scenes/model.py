"""The scene objects: buildings as vertical prisms, UEs as antenna points.

A :class:`Scene` is the validated, immutable form of a ``vtopa-scene/1`` file
(see ``docs/scene-format.md``); build one with :func:`scenes.load_scene`,
never by hand, so that every scene the optimiser sees has passed validation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

FORMAT = "vtopa-scene/1"


@dataclass(frozen=True)
class Building:
    """A vertical prism: a simple polygon footprint on the ground, a flat roof.

    footprint : (k, 2) float, vertices in the file's order (either winding),
        the first not repeated at the end.
    height : roof height above the ground (z = 0), metres, > 0.
    """

    id: str
    footprint: np.ndarray
    height: float

    def to_dict(self) -> dict[str, Any]:
        xy = self.footprint.tolist()
        return {
            "id": self.id,
            "bottom_corners": [[x, y, 0.0] for x, y in xy],
            "top_corners": [[x, y, float(self.height)] for x, y in xy],
        }


@dataclass(frozen=True)
class UE:
    """A ground user; ``position`` is (3,) float, z the antenna height (> 0)."""

    id: str
    position: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "position": self.position.tolist()}


@dataclass(frozen=True)
class Scene:
    """A validated scene.

    venue : {"x": (lo, hi), "y": (lo, hi), "z": (lo, hi)} in metres.
    source : the file it was read from, or None for an in-memory dict.
    """

    name: str
    venue: dict[str, tuple[float, float]]
    buildings: list[Building]
    ues: list[UE]
    source: str | None = None
    note: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ue_ids(self) -> list[str]:
        return [u.id for u in self.ues]

    def ue_positions(self) -> np.ndarray:
        """(n, 3) float: the UEs' antenna positions in the scene's order."""
        if not self.ues:
            return np.zeros((0, 3))
        return np.array([u.position for u in self.ues], dtype=float)

    @property
    def max_height(self) -> float:
        """Height of the tallest roof (0 with no buildings)."""
        return max((b.height for b in self.buildings), default=0.0)

    def to_dict(self) -> dict[str, Any]:
        """The ``vtopa-scene/1`` dict; ``load_scene(scene.to_dict())`` round-trips."""
        out: dict[str, Any] = {"format": FORMAT, "name": self.name}
        if self.note is not None:
            out["note"] = self.note
        out["venue"] = {k: [float(lo), float(hi)] for k, (lo, hi) in self.venue.items()}
        out["buildings"] = [b.to_dict() for b in self.buildings]
        out["ues"] = [u.to_dict() for u in self.ues]
        out.update(self.extra)
        return out

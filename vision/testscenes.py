"""Hand-made scenes for the vision tests and demos: each exercises a hard case."""
from __future__ import annotations

import numpy as np

from .scene_io import scene_dict


def _rotated_rect(c, w, d, deg):
    t = np.radians(deg)
    r = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    p = np.array([[-w / 2, -d / 2], [w / 2, -d / 2], [w / 2, d / 2], [-w / 2, d / 2]])
    return np.round(p @ r.T + c, 3)


def hard_scene() -> dict:
    """Non-convex footprints, a roof of the street's colour (B2), cars against
    walls (UE1, UE3), a car in a courtyard notch hidden from some views (UE2)."""
    b1 = [(10, 10), (40, 10), (40, 35), (32, 35), (32, 20), (18, 20), (18, 35), (10, 35)]  # U
    b2 = [(55, 12), (88, 12), (88, 24), (68, 24), (68, 42), (55, 42)]                     # L
    b3 = _rotated_rect(np.array([30.0, 70.0]), 22, 14, 30)
    ues = [(25.0, 8.3), (25.0, 28.0), (89.7, 18.0), (50.0, 84.0), (62.0, 60.0),
           (78.0, 31.0), (86.0, 86.0), (10.0, 50.0)]
    return scene_dict(
        "vision-hard", {"x": [0, 100], "y": [0, 100], "z": [0, 100]},
        [{"id": "B1", "footprint": np.array(b1, float), "height": 16.0},
         {"id": "B2", "footprint": np.array(b2, float), "height": 9.5},
         {"id": "B3", "footprint": b3, "height": 27.0}],
        [{"id": f"UE{i + 1}", "position": [x, y, 1.5]} for i, (x, y) in enumerate(ues)])


def small_scene() -> dict:
    """A 40 m venue with one building and two cars: quick to render."""
    return scene_dict(
        "vision-small", {"x": [0, 40], "y": [0, 40], "z": [0, 60]},
        [{"id": "B1", "footprint": np.array([(8, 8), (24, 8), (24, 16), (16, 16), (16, 26), (8, 26)],
                                            float), "height": 12.0}],
        [{"id": "UE1", "position": [32.0, 10.0, 1.5]}, {"id": "UE2", "position": [30.0, 32.0, 1.5]}])

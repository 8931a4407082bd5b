"""Cast shadows of prisms and spheres onto horizontal planes, for one sun.

Geometry only: the renderer rasterises the returned polygons.  A point at
height z casts its shadow onto the plane z = zp at ``p + (z - zp) * d``
with ``d = -(cos az, sin az) / tan(el)`` (sun azimuth az, elevation el).
"""
from __future__ import annotations

import numpy as np


def shadow_step(sun_az_deg: float, sun_el_deg: float) -> np.ndarray:
    """(2,) ground displacement of a shadow per metre of height."""
    a, e = np.radians(sun_az_deg), np.radians(sun_el_deg)
    return -np.array([np.cos(a), np.sin(a)]) / np.tan(e)


def prism_shadow(footprint: np.ndarray, z0: float, z1: float, zp: float,
                 step: np.ndarray) -> list[np.ndarray]:
    """Polygons whose union is the shadow of a prism [z0, z1] on plane zp.

    The union of the footprint moved to both ends of the sweep and the
    parallelogram swept by every edge: exact for non-convex footprints.
    """
    a = footprint + max(z0 - zp, 0.0) * step
    b = footprint + max(z1 - zp, 0.0) * step
    out = [a, b]
    an, bn = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
    out += [np.array([a[i], an[i], bn[i], b[i]]) for i in range(len(a))]
    return out


def sphere_shadow(centre_xy: np.ndarray, zc: float, radius: float, zp: float,
                  step: np.ndarray, n: int = 32) -> np.ndarray:
    """(n, 2) polygon: the ellipse a sphere casts on plane zp."""
    c = centre_xy + (zc - zp) * step
    s = np.linalg.norm(step)
    along = step / s if s > 0 else np.array([1.0, 0.0])
    perp = np.array([-along[1], along[0]])
    stretch = np.sqrt(1 + s * s)          # 1 / sin(el)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return c + radius * (np.cos(t)[:, None] * along * stretch + np.sin(t)[:, None] * perp)

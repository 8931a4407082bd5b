"""Parallel (orthographic) camera: the one projection the renderer and the
extractor share.

World frame: x, y span the ground, z is up, ground at z = 0 (as in
vtopa-scene/1).  A camera is given by

* ``azimuth_deg``: direction of the horizontal part of the viewing ray,
  measured in the ground plane from +x towards +y.  For the nadir (top)
  view it is the ground direction that points to the top of the image; the
  default top view uses -90 deg, so image right is +x and image down is +y
  and the image's top-left corner is the origin, as in the paper's Fig. 3.
* ``elevation_deg``: angle of the viewing ray below the horizon, 90 = nadir.
* ``gsd_m``: metres per pixel in the image plane (ground sampling distance
  of the nadir view; for an oblique view, the size of a pixel measured
  perpendicular to the ray).
* ``look_at``: the world point imaged at the image centre.

Pixel coordinates are continuous, pixel (i, j) covering [i, i+1) x [j, j+1),
so the image centre is (W/2, H/2).  With ray f, image right r and image up
``up``::

    f  = (cos e cos a, cos e sin a, -sin e)
    r  = (-sin a, cos a, 0)
    up = sin e (cos a, sin a, 0) + cos e (0, 0, 1)
    u  = W/2 + (P - look_at) . r  / gsd
    v  = H/2 - (P - look_at) . up / gsd

Consequences the extractor relies on: a vertical edge of height h is an
image column of length h cos(e) / gsd; u does not depend on z; every plane
z = const maps affinely to the image.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class OrthoCamera:
    """Parallel projection camera; see the module docstring for the model."""

    azimuth_deg: float
    elevation_deg: float
    gsd_m: float
    look_at: tuple[float, float, float]
    width: int
    height: int
    _axes: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        a = np.radians(self.azimuth_deg)
        e = np.radians(self.elevation_deg)
        f = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), -np.sin(e)])
        r = np.array([-np.sin(a), np.cos(a), 0.0])
        up = np.array([np.sin(e) * np.cos(a), np.sin(e) * np.sin(a), np.cos(e)])
        object.__setattr__(self, "_axes", (f, r, up))

    @property
    def forward(self) -> np.ndarray:
        """(3,) unit viewing direction."""
        return self._axes[0]

    @property
    def right(self) -> np.ndarray:
        return self._axes[1]

    @property
    def up(self) -> np.ndarray:
        return self._axes[2]

    @property
    def horizontal(self) -> np.ndarray:
        """(2,) unit ground direction the camera looks towards."""
        a = np.radians(self.azimuth_deg)
        return np.array([np.cos(a), np.sin(a)])

    def scaled(self, factor: float) -> "OrthoCamera":
        """The same view rendered with ``factor`` times more pixels per side."""
        return OrthoCamera(self.azimuth_deg, self.elevation_deg,
                           self.gsd_m / factor, self.look_at,
                           int(round(self.width * factor)),
                           int(round(self.height * factor)))

    def project(self, points: np.ndarray) -> np.ndarray:
        """points (n, 3) world -> (n, 2) pixel (u, v)."""
        d = np.asarray(points, float) - np.asarray(self.look_at, float)
        u = self.width / 2 + d @ self.right / self.gsd_m
        v = self.height / 2 - d @ self.up / self.gsd_m
        return np.stack([u, v], axis=-1)

    def depth(self, points: np.ndarray) -> np.ndarray:
        """points (n, 3) -> (n,) distance along the ray (larger is farther)."""
        return (np.asarray(points, float) - np.asarray(self.look_at, float)) @ self.forward

    def unproject(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """uv (n, 2) pixels and (n,) depth -> (n, 3) world points."""
        uv = np.asarray(uv, float)
        du = (uv[..., 0] - self.width / 2) * self.gsd_m
        dv = -(uv[..., 1] - self.height / 2) * self.gsd_m
        return (np.asarray(self.look_at, float) + du[..., None] * self.right
                + dv[..., None] * self.up + np.asarray(depth)[..., None] * self.forward)

    def to_plane(self, uv: np.ndarray, z: float) -> np.ndarray:
        """uv (n, 2) pixels -> (n, 3) world points on the plane at height z."""
        base = self.unproject(uv, np.zeros(len(np.atleast_2d(uv))))
        fz = self.forward[2]
        if abs(fz) < 1e-9:
            raise ValueError("a horizontal camera does not see horizontal planes")
        t = (z - base[..., 2]) / fz
        return base + t[..., None] * self.forward

    def plane_to_image(self, z: float) -> np.ndarray:
        """2x3 affine map from world (x, y) on the plane at height z to pixels."""
        xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        uv = self.project(np.column_stack([xy, np.full(3, z)]))
        return np.column_stack([uv[1] - uv[0], uv[2] - uv[0], uv[0]])

    def image_to_plane(self, z: float) -> np.ndarray:
        """2x3 affine map from pixels to world (x, y) on the plane at height z."""
        import cv2
        return cv2.invertAffineTransform(self.plane_to_image(z))

    def to_dict(self) -> dict:
        return {"azimuth_deg": float(self.azimuth_deg),
                "elevation_deg": float(self.elevation_deg),
                "gsd_m": float(self.gsd_m),
                "look_at": [float(c) for c in self.look_at]}


def view_to_view(src: OrthoCamera, dst: OrthoCamera, z: float) -> np.ndarray:
    """2x3 affine map taking src pixels to dst pixels for points at height z."""
    a = np.vstack([src.image_to_plane(z), [0, 0, 1]])
    b = np.vstack([dst.plane_to_image(z), [0, 0, 1]])
    return (b @ a)[:2]

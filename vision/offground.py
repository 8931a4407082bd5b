"""Where the top view and each oblique view agree about the ground.

Everything painted on the ground plane (asphalt, markings, grass, and every
shadow, since a Lambertian ground has the same radiance in every view) maps
affinely from the top view into each oblique view.  So the top view and an
oblique view re-projected onto the plane z = 0 agree wherever both see the
same piece of ground, and disagree where something stands on it: on the
object itself, and on the ground it hides from that view (a band behind it,
h / tan(e) deep, away from the camera).  Re-projected onto the plane of a
car's roof instead, the two agree on the roof.  These per-view maps are
what ``carfit`` tests a vehicle box against; the *minimum* disagreement
over the views that see a ground point (an object hides the ground from
one or two views, never from all) marks the objects standing on it, not
their shadows: a cue that does not care about illumination.

The views that see a ground point come from the extracted buildings: a
prism hides the ground beyond it, up to h / tan(e) away from the camera.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera import OrthoCamera, view_to_view
from .shadows import prism_shadow

#: both images are smoothed this much (pixels) before they are compared: the
#: obliques sample the ground more coarsely along their azimuth
SMOOTH_PX = 1.0
#: a hiding building's footprint is grown by this much (m): extracted walls
#: are only good to a few decimetres
HIDE_MARGIN_M = 0.3
#: height of a car's roof (m) for the second re-projection
CAR_TOP_M = 1.5


@dataclass
class ViewMaps:
    """Per oblique view, on the top view's pixel grid.

    ``ground[k]`` and ``car_top[k]``: colour distance (CIE Lab, Delta E)
    between the top view and view k re-projected onto the plane z = 0 and
    z = ``car_top_m``; ``visible[k]``: ground that no extracted building hides
    from view k (and that the view covers); ``sweep_px[k]``: how far (top
    pixels, (2,)) the ground a point hides from view k lies per metre of the
    point's height.
    """

    ground: list[np.ndarray]
    car_top: list[np.ndarray]
    visible: list[np.ndarray]
    sweep_px: list[np.ndarray]
    car_top_m: float

    @property
    def seen(self) -> np.ndarray:
        """(H, W) int: how many views see each ground point."""
        return np.sum(self.visible, axis=0)

    def off_ground(self) -> np.ndarray:
        """(H, W): least disagreement with the ground over the views that see
        the point (0 where none does): large only where something stands."""
        best = np.full(self.ground[0].shape, np.inf, np.float32)
        for d, v in zip(self.ground, self.visible):
            best = np.where(v, np.minimum(best, d), best)
        return np.where(np.isfinite(best), best, 0.0).astype(np.float32)


def _lab(img: np.ndarray) -> np.ndarray:
    smooth = cv2.GaussianBlur(img.astype(np.float32) / 255.0, (0, 0), SMOOTH_PX)
    return cv2.cvtColor(smooth, cv2.COLOR_RGB2Lab)


def _to_top(img: np.ndarray, top_cam: OrthoCamera, cam: OrthoCamera, z: float) -> np.ndarray:
    """The view resampled into the top view's pixels as if the scene were the plane z
    (NaN where the view does not reach)."""
    a = np.vstack([view_to_view(top_cam, cam, z), [0, 0, 1]])
    # OpenCV's pixel indices are continuous coordinates minus one half
    shift = lambda d: np.array([[1, 0, d], [0, 1, d], [0, 0, 1]], float)
    m = (shift(-0.5) @ a @ shift(0.5))[:2]
    return cv2.warpAffine(img.astype(np.float32), m, (top_cam.width, top_cam.height),
                          flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=(np.nan,) * 3)


def sweep_px(top_cam: OrthoCamera, cam: OrthoCamera) -> np.ndarray:
    """(2,) top-view pixels per metre of height by which a point's hidden ground lies
    beyond it, seen from ``cam`` (h / tan(e) along the camera's horizontal direction)."""
    step = cam.horizontal / np.tan(np.radians(cam.elevation_deg))
    return top_cam.plane_to_image(0.0)[:, :2] @ step


def hidden_ground(top_cam: OrthoCamera, cam: OrthoCamera,
                  prisms: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """(H, W) bool: ground the buildings hide from ``cam``.

    The ground behind a prism, seen from a parallel camera, is the prism's
    "shadow" for a sun where the camera is: footprint swept by h / tan(e)
    along the camera's horizontal direction.
    """
    step = cam.horizontal / np.tan(np.radians(cam.elevation_deg))
    a = top_cam.plane_to_image(0.0)
    out = np.zeros((top_cam.height, top_cam.width), np.uint8)
    for fp, h in prisms:
        fp = np.asarray(fp, float)
        if not np.isfinite(h) or h <= 0 or len(fp) < 3:
            continue
        for poly in prism_shadow(fp, 0.0, float(h), 0.0, step):
            uv = poly @ a[:, :2].T + a[:, 2]
            cv2.fillPoly(out, [np.round((uv - 0.5) * 16).astype(np.int32)], 1, shift=4)
    k = max(int(round(2 * HIDE_MARGIN_M / top_cam.gsd_m)) | 1, 1)
    return cv2.dilate(out, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))) > 0


def crown_prisms(top: np.ndarray, top_cam: OrthoCamera, elevation: np.ndarray,
                 min_height_m: float = 2.5) -> list[tuple[np.ndarray, float]]:
    """Tree crowns as prisms that hide the ground behind them: (footprint m, height).

    A green area (``detect.green_areas``) standing higher than min_height_m
    in the elevation map (metres, top-view pixels) is a crown; its footprint
    is the area's convex hull, its height the 90th percentile over it.
    Lawns lie flat and are left out.
    """
    from .detect import green_areas
    green = green_areas(top, top_cam.gsd_m)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(green, connectivity=8)
    out = []
    for i in range(1, n):
        m = lab == i
        h = float(np.percentile(elevation[m], 90))
        if h < min_height_m:
            continue
        ys, xs = np.nonzero(m)
        hull = cv2.convexHull(np.column_stack([xs, ys]).astype(np.float32))[:, 0] + 0.5
        out.append((top_cam.to_plane(hull, 0.0)[:, :2], h))
    return out


def view_maps(top: np.ndarray, top_cam: OrthoCamera, views: list[np.ndarray],
              cams: list[OrthoCamera], prisms: list[tuple[np.ndarray, float]] = (),
              car_top_m: float = CAR_TOP_M) -> ViewMaps:
    """The per-view maps of the module docstring (at least one oblique view)."""
    if not views or len(views) != len(cams):
        raise ValueError("view_maps needs one camera per oblique view and at least one view")
    t = _lab(top)
    out = ViewMaps([], [], [], [], float(car_top_m))
    for img, cam in zip(views, cams):
        for z, maps in ((0.0, out.ground), (car_top_m, out.car_top)):
            w = _to_top(img, top_cam, cam, z)
            d = np.linalg.norm(t - _lab(np.nan_to_num(w)), axis=2)
            # the smoothing spreads the border's NaNs a little: stay clear of it
            inside = cv2.erode(np.isfinite(w[..., 0]).astype(np.uint8), np.ones((5, 5), np.uint8))
            maps.append(np.where(inside > 0, d, np.inf).astype(np.float32))
        out.visible.append(np.isfinite(out.ground[-1]) & ~hidden_ground(top_cam, cam, list(prisms)))
        out.sweep_px.append(sweep_px(top_cam, cam))
    return out

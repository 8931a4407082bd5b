"""Render a scene into an image set (a nadir view and oblique views).

Test data with exact ground truth, and a way to try the pipeline without a
camera.  The renderer is a small z-buffer rasteriser over the parallel
camera of ``vision.camera``: ground and roofs are textured planes, walls and
cars are shaded planar polygons, tree crowns are spheres.  Shadows for one
sun are cast onto the ground and the roofs (not onto walls).  Everything
random comes from one seed; the same seed gives identical images.

The renderer knows the truth; the extractor never sees anything but the
images and ``views.json``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from . import textures as tx
from .camera import OrthoCamera
from .geometry import ccw, outward_normals, point_polygon_distance, points_in_polygon, rasterize
from .scene_io import SimpleScene, load_truth
from .shadows import prism_shadow, shadow_step, sphere_shadow
from .views import write_views

AMBIENT = 0.42          # sky light, reaches shadowed surfaces
DIRECT = 0.78           # sun light on a surface facing it
CAR_HEIGHT_M = 1.45
MARGIN_M = 30.0         # ground modelled beyond the venue, seen by obliques

CAR_COLOURS = {
    "white": (0.86, 0.86, 0.85), "silver": (0.66, 0.67, 0.69), "black": (0.06, 0.06, 0.07),
    "red": (0.62, 0.08, 0.07), "blue": (0.10, 0.24, 0.58), "navy": (0.09, 0.11, 0.30),
    "yellow": (0.82, 0.66, 0.10), "green": (0.10, 0.36, 0.18),
}
WALL_COLOURS = [(0.78, 0.74, 0.66), (0.70, 0.62, 0.52), (0.85, 0.84, 0.80),
                (0.62, 0.55, 0.50), (0.74, 0.70, 0.62)]


@dataclass
class RenderOptions:
    """What to render; every field has a default that gives a usable set."""

    seed: int = 0
    gsd_m: float = 0.2
    elevation_deg: float = 45.0
    azimuths_deg: tuple[float, ...] = (45.0, 135.0, 225.0, 315.0)
    sun_azimuth_deg: float | None = None      # None: drawn from the seed
    sun_elevation_deg: float | None = None    # None: drawn from the seed in [40, 65]
    trees: int = 3
    roof_equipment: bool = True
    noise_sigma: float = 3.0                   # sensor noise, grey levels
    write_gsd: bool = True                     # False: extractor must use vehicle sizes
    street_coloured: tuple[str, ...] = ()      # building ids with a roof of the street's colour
    supersample: int = 2
    roof_palette: str = "any"                  # "dark": roofs as dark as shaded asphalt
    tree_placement: str = "open"               # "street": crowns reach over streets and walls


@dataclass
class Grid:
    """A raster over the ground: pixel (i, j) covers x0 + res*[j, j+1), y0 + res*[i, i+1)."""

    x0: float
    y0: float
    res: float
    shape: tuple[int, int]

    def idx(self, xy: np.ndarray) -> np.ndarray:
        """(n, 2) world -> (n, 2) float (col, row) with integer = pixel centre."""
        return (np.asarray(xy)[..., :2] - [self.x0, self.y0]) / self.res - 0.5

    def mask(self, polys: list[np.ndarray]) -> np.ndarray:
        return rasterize(polys, np.array([self.x0, self.y0]), self.res, self.shape)

    def sample(self, layer: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Bilinear lookup of a (H, W[, C]) layer at world points (n, 2)."""
        ij = self.idx(xy).astype(np.float32)
        n = len(ij)
        cols = 4096
        rows = -(-n // cols)
        pad = np.zeros((rows * cols, 2), np.float32)
        pad[:n] = ij
        out = cv2.remap(layer, pad[:, 0].reshape(rows, cols), pad[:, 1].reshape(rows, cols),
                        cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        return out.reshape((rows * cols,) + layer.shape[2:])[:n]


@dataclass
class Box:
    """An oriented box on a horizontal plane: a car or a piece of roof equipment."""

    corners: np.ndarray          # (4, 2) ccw
    z0: float
    z1: float
    colour: tuple[float, float, float]
    kind: str = "equipment"      # or "car"
    centre: np.ndarray = field(default_factory=lambda: np.zeros(2))
    axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0]))
    length: float = 0.0
    width: float = 0.0


def _oriented_rect(c: np.ndarray, axis: np.ndarray, length: float, width: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    b = np.array([-a[1], a[0]])
    l2, w2 = length / 2, width / 2
    return ccw(np.array([c - a * l2 - b * w2, c + a * l2 - b * w2,
                         c + a * l2 + b * w2, c - a * l2 + b * w2]))


@dataclass
class World:
    """The dressed scene: truth plus everything the renderer adds."""

    scene: SimpleScene
    grid: Grid
    sun_az: float
    sun_el: float
    ground_rad: np.ndarray       # (H, W, 3) radiance of the ground
    ground_lit: np.ndarray       # (H, W) fraction of direct sun on the ground
    car_lit: np.ndarray          # (H, W) fraction of direct sun at car height (no car shadows)
    roof_rad: np.ndarray         # (H, W, 3) radiance of the roofs
    footprints: list[np.ndarray]
    heights: list[float]
    wall_colours: list[tuple]
    boxes: list[Box]
    trees: list[tuple[np.ndarray, float, float]]   # centre xy, radius, centre z
    max_z: float

    @property
    def sun_vector(self) -> np.ndarray:
        a, e = np.radians(self.sun_az), np.radians(self.sun_el)
        return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _place_cars(scene: SimpleScene, rng, fps) -> list[Box]:
    """A box per UE: several colours, sizes and headings; parallel to a wall when close."""
    names = list(CAR_COLOURS)
    boxes = []
    for ue in scene.ues:
        c = ue.position[:2].astype(float)
        length, width = rng.uniform(3.9, 5.0), rng.uniform(1.70, 1.95)
        axis = np.array([np.cos(t := rng.uniform(0, np.pi)), np.sin(t)])
        near = [(point_polygon_distance(c[None], f)[0], f) for f in fps]
        near = [n for n in near if n[0] < 3.2]
        if near:
            f = min(near, key=lambda n: n[0])[1]
            a, d = f, np.roll(f, -1, axis=0) - f
            tt = np.clip(np.sum((c - a) * d, 1) / np.sum(d * d, 1), 0, 1)
            k = int(np.argmin(np.linalg.norm(c - (a + tt[:, None] * d), axis=1)))
            axis = d[k] / np.linalg.norm(d[k])
            width = min(width, 2 * (point_polygon_distance(c[None], f)[0] - 0.25))
        if rng.random() < 0.5:
            axis = -axis
        colour = CAR_COLOURS[names[int(rng.integers(len(names)))]]
        boxes.append(Box(_oriented_rect(c, axis, length, width), 0.0, CAR_HEIGHT_M,
                         colour, "car", c, axis, length, width))
    return boxes


def _place_equipment(rng, fp: np.ndarray, h: float) -> list[Box]:
    out = []
    edges = np.roll(fp, -1, axis=0) - fp
    for _ in range(int(rng.integers(0, 4))):
        for _try in range(30):
            c = rng.uniform(fp.min(0), fp.max(0))
            e = edges[int(rng.integers(len(edges)))]
            r = _oriented_rect(c, e, rng.uniform(1.0, 2.6), rng.uniform(1.0, 2.2))
            if points_in_polygon(r, fp).all() and point_polygon_distance(r, fp).min() > 1.0:
                grey = rng.uniform(0.55, 0.8)
                out.append(Box(r, h, h + rng.uniform(0.6, 1.5), (grey, grey, grey * 1.02)))
                break
    return out


def _place_trees(rng, n: int, scene: SimpleScene, fps, cars: list[Box], street: bool = False):
    """Tree crowns 2 m or more clear of buildings, or (street) crowns over the
    street 0.3-1.5 m from a wall, where they touch the walls in the views."""
    out = []
    vx, vy = scene.venue["x"], scene.venue["y"]
    for _ in range(n * 40):
        if len(out) == n:
            break
        r = rng.uniform(2.0, 3.4)
        c = rng.uniform([vx[0] + 4, vy[0] + 4], [vx[1] - 4, vy[1] - 4])
        clear = [point_polygon_distance(c[None], f)[0] for f in fps]
        if any(points_in_polygon(c[None], f)[0] for f in fps):
            continue
        if street:
            if not fps or not r + 0.3 < min(clear) < r + 1.5:
                continue
        elif any(d < r + 2 for d in clear):
            continue
        if any(np.linalg.norm(c - b.centre) < r + (2.5 if street else 4.0) for b in cars):
            continue
        if any(np.linalg.norm(c - t[0]) < r + t[1] + 1 for t in out):
            continue
        out.append((c, r, 2.2 + r))
    return out


def build_world(scene: SimpleScene, opt: RenderOptions) -> World:
    """Dress the scene (materials, cars, trees, markings) and light it."""
    rng = np.random.default_rng(opt.seed)
    sun_az = opt.sun_azimuth_deg if opt.sun_azimuth_deg is not None else rng.uniform(0, 360)
    sun_el = opt.sun_elevation_deg if opt.sun_elevation_deg is not None else rng.uniform(40, 65)
    vx, vy = scene.venue["x"], scene.venue["y"]
    res = opt.gsd_m / opt.supersample
    x0, y0 = vx[0] - MARGIN_M, vy[0] - MARGIN_M
    shape = (int(np.ceil((vy[1] - vy[0] + 2 * MARGIN_M) / res)),
             int(np.ceil((vx[1] - vx[0] + 2 * MARGIN_M) / res)))
    grid = Grid(x0, y0, res, shape)
    fps = [ccw(b.footprint) for b in scene.buildings]
    heights = [b.height for b in scene.buildings]
    cars = _place_cars(scene, rng, fps)
    equipment = []
    if opt.roof_equipment:
        for f, h in zip(fps, heights):
            equipment += _place_equipment(rng, f, h)
    trees = _place_trees(rng, opt.trees, scene, fps, cars, opt.tree_placement == "street")

    # ground albedo: asphalt, paved plazas, sidewalks, grass, markings
    g = tx.asphalt(rng, shape, res)
    is_asphalt = np.ones(shape, bool)
    pave = tx.paving(rng, shape, res)
    for _ in range(int(rng.integers(1, 4))):
        c = rng.uniform([vx[0], vy[0]], [vx[1], vy[1]])
        half = rng.uniform(5, 15, size=2)
        m = grid.mask([np.array([c - half, [c[0] + half[0], c[1] - half[1]], c + half,
                                 [c[0] - half[0], c[1] + half[1]]])]).astype(bool)
        g[m] = pave[m]
        is_asphalt &= ~m
    street = set(opt.street_coloured)
    for b, f in zip(scene.buildings, fps):
        if b.id in street or rng.random() < 0.5:
            continue
        m = grid.mask([f]).astype(bool)
        k = int(round(2.0 / res)) * 2 + 1
        ring = cv2.dilate(m.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))) > 0
        g[ring] = pave[ring]
        is_asphalt &= ~ring
    grass = tx.grass(rng, shape, res)
    for _ in range(int(rng.integers(0, 3))):
        c = rng.uniform([vx[0], vy[0]], [vx[1], vy[1]])
        r = rng.uniform(3, 7)
        if any(point_polygon_distance(c[None], f)[0] < r + 2 for f in fps) or \
                any(np.linalg.norm(c - b.centre) < r + 3 for b in cars):
            continue
        t = np.linspace(0, 2 * np.pi, 48, endpoint=False)
        rr = r * (1 + 0.15 * np.sin(3 * t + rng.uniform(0, 6)))
        m = grid.mask([c + np.column_stack([rr * np.cos(t), rr * np.sin(t)])]).astype(bool)
        g[m] = grass[m]
        is_asphalt &= ~m
    marks = np.zeros(shape, np.uint8)
    for _ in range(int(rng.integers(2, 5))):
        along_x = rng.random() < 0.5
        c = rng.uniform(vy[0] if along_x else vx[0], vy[1] if along_x else vx[1])
        lo, hi = (vx if along_x else vy)
        for s in np.arange(lo - MARGIN_M, hi + MARGIN_M, 6.0):
            seg = np.array([[s, c - 0.075], [s + 3, c - 0.075], [s + 3, c + 0.075], [s, c + 0.075]])
            marks |= grid.mask([seg if along_x else seg[:, ::-1]])
        if rng.random() < 0.6:                          # a zebra crossing
            s0 = rng.uniform(lo + 10, hi - 10)
            for k in range(6):
                st = np.array([[s0 + k, c - 1.5], [s0 + k + 0.5, c - 1.5], [s0 + k + 0.5, c + 1.5],
                               [s0 + k, c + 1.5]])
                marks |= grid.mask([st if along_x else st[:, ::-1]])
    near_bld = grid.mask(fps)
    k = int(round(1.5 / res)) * 2 + 1
    near_bld = cv2.dilate(near_bld, np.ones((k, k), np.uint8)) > 0
    mk = (marks > 0) & is_asphalt & ~near_bld
    g[mk] = np.array([0.86, 0.86, 0.82], np.float32) * (0.95 + 0.05 * rng.random((mk.sum(), 1)))

    # shadows
    step = shadow_step(sun_az, sun_el)
    casters = [(f, 0.0, h) for f, h in zip(fps, heights)]
    casters += [(b.corners, b.z0, b.z1) for b in cars + equipment]

    def shadow_mask(zp: float, casters=casters) -> np.ndarray:
        polys = []
        for f, z0, z1 in casters:
            if z1 > zp + 1e-3:
                polys += prism_shadow(f, max(z0, zp), z1, zp, step)
        for c, r, zc in trees:
            if zc > zp:
                polys.append(sphere_shadow(c, zc, r, zp, step))
        m = grid.mask(polys).astype(np.float32) if polys else np.zeros(shape, np.float32)
        return cv2.GaussianBlur(m, (0, 0), 0.08 / res)   # penumbra

    sin_e = np.sin(np.radians(sun_el))
    ground_lit = 1.0 - shadow_mask(0.0)
    # what lights a car body: buildings and trees may shade it, its own shadow does not
    car_lit = 1.0 - shadow_mask(CAR_HEIGHT_M, [(f, 0.0, h) for f, h in zip(fps, heights)])
    ground_rad = g * (AMBIENT + DIRECT * sin_e * ground_lit)[..., None]

    roof_rad = np.zeros(shape + (3,), np.float32)
    colours = list(tx.ROOF_COLOURS.values())
    wall_colours = []
    for b, f, h in zip(scene.buildings, fps, heights):
        m = grid.mask([f]).astype(bool)
        rows, cols = np.nonzero(m)
        r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
        sub = (r1 - r0, c1 - c0)
        palette = tx.DARK_ROOFS if opt.roof_palette == "dark" else colours
        colour = tx.STREET_ROOF if b.id in street else palette[int(rng.integers(len(palette)))]
        colour = np.clip(np.asarray(colour) * rng.uniform(0.93, 1.07), 0, 1)
        pattern = ["tiles", "gravel", "membrane"][int(rng.integers(3))]
        if b.id in street:
            pattern = "gravel"
        e = np.roll(f, -1, axis=0) - f
        ang = float(np.arctan2(e[0, 1], e[0, 0]))
        alb = tx.roof(rng, sub, res, colour, pattern, ang)
        if rng.random() < 0.8:                          # parapet
            mm = m[r0:r1, c0:c1].astype(np.uint8)
            kk = int(round(0.3 / res)) * 2 + 1
            rim = (mm > 0) & (cv2.erode(mm, np.ones((kk, kk), np.uint8)) == 0)
            shade = 1.18 if np.mean(colour) < 0.6 else 0.85
            alb[rim] = np.clip(np.asarray(colour) * shade, 0, 1)
        lit = 1.0 - shadow_mask(h)[r0:r1, c0:c1]
        rad = alb * (AMBIENT + DIRECT * sin_e * lit)[..., None]
        sel = m[r0:r1, c0:c1]
        roof_rad[r0:r1, c0:c1][sel] = rad[sel]
        wall_colours.append(WALL_COLOURS[int(rng.integers(len(WALL_COLOURS)))])
    max_z = max(heights + [t[2] + t[1] for t in trees] + [2.0]) + 2.0
    return World(scene, grid, sun_az, sun_el, ground_rad.astype(np.float32), ground_lit,
                 car_lit, roof_rad, fps, heights, wall_colours, cars + equipment, trees, max_z)


class Raster:
    """A colour buffer with a depth buffer for one camera."""

    def __init__(self, cam: OrthoCamera) -> None:
        self.cam = cam
        self.rgb = np.zeros((cam.height, cam.width, 3), np.float32)
        self.z = np.full((cam.height, cam.width), np.inf, np.float32)

    def plane(self, world: World, layer: np.ndarray, z: float) -> None:
        """Fill the whole image with a textured horizontal plane (the ground)."""
        cam, grid = self.cam, world.grid
        img2w = cam.image_to_plane(z)                      # continuous pixel -> world
        w2i = np.array([[1 / grid.res, 0, -grid.x0 / grid.res - 0.5],
                        [0, 1 / grid.res, -grid.y0 / grid.res - 0.5]])
        half = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1]])   # index -> continuous
        m = w2i @ np.vstack([img2w, [0, 0, 1]]) @ half
        self.rgb[:] = cv2.warpAffine(layer, m, (cam.width, cam.height),
                                     flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                     borderMode=cv2.BORDER_REFLECT)
        jj, ii = np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5)
        pts = cam.to_plane(np.stack([jj.ravel(), ii.ravel()], 1), z)
        self.z[:] = cam.depth(pts).reshape(self.z.shape)

    def polygon(self, verts: np.ndarray, shade: Callable[[np.ndarray], np.ndarray]) -> None:
        """Draw a planar polygon (k, 3); shade maps (n, 3) world points to (n, 3) colour."""
        cam = self.cam
        uv = cam.project(verts)
        d = cam.depth(verts)
        x, y = uv.T
        a2 = np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))
        if abs(a2) < 1.0:
            return
        u0, v0 = np.floor(uv.min(0)).astype(int)
        u1, v1 = np.ceil(uv.max(0)).astype(int) + 1
        u0, v0 = max(u0, 0), max(v0, 0)
        u1, v1 = min(u1, cam.width), min(v1, cam.height)
        if u1 <= u0 or v1 <= v0:
            return
        mask = np.zeros((v1 - v0, u1 - u0), np.uint8)
        pts = np.round((uv - [u0, v0] - 0.5) * 16).astype(np.int32)
        cv2.fillPoly(mask, [pts], 1, lineType=cv2.LINE_8, shift=4)
        ii, jj = np.nonzero(mask)
        if ii.size == 0:
            return
        pu, pv = jj + u0 + 0.5, ii + v0 + 0.5
        coef = np.linalg.lstsq(np.column_stack([uv, np.ones(len(uv))]), d, rcond=None)[0]
        pd = coef[0] * pu + coef[1] * pv + coef[2]
        gi, gj = ii + v0, jj + u0
        sel = pd < self.z[gi, gj] - 1e-3
        if not sel.any():
            return
        pu, pv, pd, gi, gj = pu[sel], pv[sel], pd[sel], gi[sel], gj[sel]
        pts3 = cam.unproject(np.column_stack([pu, pv]), pd)
        self.rgb[gi, gj] = shade(pts3)
        self.z[gi, gj] = pd

    def sphere(self, centre: np.ndarray, radius: float,
               shade: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> None:
        """Draw a sphere; shade maps (points, normals) to colour."""
        cam = self.cam
        c = cam.project(centre[None])[0]
        rp = radius / cam.gsd_m
        u0, v0 = max(int(c[0] - rp) - 1, 0), max(int(c[1] - rp) - 1, 0)
        u1, v1 = min(int(c[0] + rp) + 2, cam.width), min(int(c[1] + rp) + 2, cam.height)
        if u1 <= u0 or v1 <= v0:
            return
        jj, ii = np.meshgrid(np.arange(u0, u1) + 0.5, np.arange(v0, v1) + 0.5)
        rho2 = ((jj - c[0]) ** 2 + (ii - c[1]) ** 2) * cam.gsd_m ** 2
        inside = rho2 < radius ** 2
        pu, pv = jj[inside], ii[inside]
        pd = cam.depth(centre[None])[0] - np.sqrt(radius ** 2 - rho2[inside])
        gi, gj = (pv - 0.5).astype(int), (pu - 0.5).astype(int)
        sel = pd < self.z[gi, gj] - 1e-3
        pu, pv, pd, gi, gj = pu[sel], pv[sel], pd[sel], gi[sel], gj[sel]
        pts = cam.unproject(np.column_stack([pu, pv]), pd)
        self.rgb[gi, gj] = shade(pts, (pts - centre) / radius)
        self.z[gi, gj] = pd


def _lambert(normal: np.ndarray, sun: np.ndarray) -> float:
    return AMBIENT + DIRECT * max(0.0, float(np.dot(normal, sun)))


def _wall_shader(a: np.ndarray, b: np.ndarray, colour, light: float, rng_phase: float):
    """Plaster with rows of windows, one floor every 3 m, none near the corners."""
    along = b - a
    length = np.linalg.norm(along)
    unit = along / max(length, 1e-9)
    col = np.asarray(colour, np.float32) * light
    glass = np.array([0.12, 0.14, 0.17], np.float32) * light

    def shade(p: np.ndarray) -> np.ndarray:
        s = (p[:, :2] - a) @ unit
        z = p[:, 2]
        n_win = max(int((length - 2.0) // 2.6), 0)
        out = np.tile(col, (len(p), 1))
        if n_win:
            pitch = (length - 2.0) / n_win
            k = np.floor((s - 1.0) / pitch)
            ins = s - 1.0 - k * pitch
            win = (k >= 0) & (k < n_win) & (np.abs(ins - pitch / 2) < 0.6) \
                & ((z % 3.0) > 1.0) & ((z % 3.0) < 2.4) & (z > 2.5)
            out[win] = glass
        return out
    return shade


def _car_top_shader(box: Box, world: World):
    a = box.axis / np.linalg.norm(box.axis)
    b = np.array([-a[1], a[0]])
    body = np.asarray(box.colour, np.float32)
    glass = np.array([0.07, 0.08, 0.10], np.float32)

    def shade(p: np.ndarray) -> np.ndarray:
        d = p[:, :2] - box.centre
        sa, sb = d @ a / box.length, np.abs(d @ b) / box.width
        alb = np.tile(body, (len(p), 1))
        win = ((sa > 0.06) & (sa < 0.26)) | ((sa < -0.24) & (sa > -0.38))
        alb[win & (sb < 0.44)] = glass
        alb[sb > 0.44] *= 0.8
        lit = world.grid.sample(world.car_lit, p[:, :2])
        irr = AMBIENT + DIRECT * np.sin(np.radians(world.sun_el)) * lit
        return alb * irr[:, None]
    return shade


def _box_side_shader(box: Box, normal3: np.ndarray, world: World):
    body = np.asarray(box.colour, np.float32)
    dark = np.array([0.05, 0.05, 0.06], np.float32)
    glass = np.array([0.07, 0.08, 0.10], np.float32)
    cos_i = max(0.0, float(np.dot(normal3, world.sun_vector)))

    def shade(p: np.ndarray) -> np.ndarray:
        alb = np.tile(body, (len(p), 1))
        if box.kind == "car":
            h = p[:, 2] - box.z0
            alb[h < 0.35] = dark
            alb[(h > 0.85) & (h < 1.3)] = glass
        lit = world.grid.sample(world.car_lit, p[:, :2]) if box.z0 == 0 else 1.0
        return alb * (AMBIENT + DIRECT * cos_i * lit)[..., None] if np.ndim(lit) else \
            alb * (AMBIENT + DIRECT * cos_i)
    return shade


def render_view(world: World, cam: OrthoCamera, supersample: int, noise_sigma: float,
                rng: np.random.Generator) -> np.ndarray:
    """(H, W, 3) uint8 RGB image of the world seen by cam."""
    big = cam.scaled(supersample)
    r = Raster(big)
    r.plane(world, world.ground_rad, 0.0)
    sun = world.sun_vector
    for i, (f, h) in enumerate(zip(world.footprints, world.heights)):
        normals = outward_normals(f)
        for k in range(len(f)):
            n3 = np.array([normals[k, 0], normals[k, 1], 0.0])
            if np.dot(n3, big.forward) >= -1e-6:
                continue                                  # back face or edge-on
            a, b = f[k], f[(k + 1) % len(f)]
            quad = np.array([[*a, 0], [*b, 0], [*b, h], [*a, h]], float)
            r.polygon(quad, _wall_shader(a, b, world.wall_colours[i], _lambert(n3, sun), 0.0))
        roof = np.column_stack([f, np.full(len(f), h)])
        r.polygon(roof, lambda p: world.grid.sample(world.roof_rad, p[:, :2]))
    for box in world.boxes:
        c = box.corners
        normals = outward_normals(c)
        for k in range(4):
            n3 = np.array([normals[k, 0], normals[k, 1], 0.0])
            if np.dot(n3, big.forward) >= -1e-6:
                continue
            a, b = c[k], c[(k + 1) % 4]
            quad = np.array([[*a, box.z0], [*b, box.z0], [*b, box.z1], [*a, box.z1]])
            r.polygon(quad, _box_side_shader(box, n3, world))
        top = np.column_stack([c, np.full(4, box.z1)])
        if box.kind == "car":
            r.polygon(top, _car_top_shader(box, world))
        else:
            col = np.asarray(box.colour, np.float32) * _lambert(np.array([0, 0, 1.0]), sun)
            r.polygon(top, lambda p, col=col: np.tile(col, (len(p), 1)))
    leaf = tx.value_noise(np.random.default_rng(7), (256, 256), 3.0, 3)
    for c, rad, zc in world.trees:
        trunk_dir = big.right[:2] * 0.18
        quad = np.array([[*(c - trunk_dir), 0], [*(c + trunk_dir), 0],
                         [*(c + trunk_dir), zc], [*(c - trunk_dir), zc]])
        r.polygon(quad, lambda p: np.tile(np.array([0.25, 0.18, 0.12], np.float32), (len(p), 1)))

        def crown(p, n, c=c):
            q = ((p[:, :2] - c + 4) * 30 + p[:, 2:3] * 11).astype(int) % 256
            tex = 1 + 0.25 * leaf[q[:, 1], q[:, 0]]
            light = AMBIENT + DIRECT * np.clip(n @ sun, 0, None)
            return np.array([0.17, 0.33, 0.12], np.float32) * (tex * light)[:, None]
        r.sphere(np.array([*c, zc]), rad, crown)
    img = cv2.resize(r.rgb, (cam.width, cam.height), interpolation=cv2.INTER_AREA)
    img = cv2.GaussianBlur(img, (0, 0), 0.5)
    img = img * rng.uniform(0.96, 1.04) + rng.normal(0, noise_sigma / 255, img.shape)
    return np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)


def view_cameras(world: World, opt: RenderOptions) -> tuple[OrthoCamera, list[OrthoCamera]]:
    """The nadir camera over the venue and one oblique camera per azimuth."""
    vx, vy = world.scene.venue["x"], world.scene.venue["y"]
    look = ((vx[0] + vx[1]) / 2, (vy[0] + vy[1]) / 2, 0.0)
    w = int(round((vx[1] - vx[0]) / opt.gsd_m))
    h = int(round((vy[1] - vy[0]) / opt.gsd_m))
    top = OrthoCamera(-90.0, 90.0, opt.gsd_m, look, w, h)
    corners = np.array([[x, y, z] for x in vx for y in vy for z in (0.0, world.max_z)])
    obl = []
    for az in opt.azimuths_deg:
        probe = OrthoCamera(az, opt.elevation_deg, opt.gsd_m, look, 0, 0)
        uv = probe.project(corners)
        half = np.abs(uv).max(axis=0) + 8
        obl.append(OrthoCamera(az, opt.elevation_deg, opt.gsd_m, look,
                               int(2 * np.ceil(half[0])), int(2 * np.ceil(half[1]))))
    return top, obl


def view_names(top, obliques, ext: str) -> list[tuple[str, object]]:
    """(file name, camera) of every view: ``top.<ext>``, then ``oblique_<azimuth>.<ext>``."""
    return [(f"top.{ext}", top)] + [(f"oblique_{int(round(c.azimuth_deg)) % 360:03d}.{ext}", c)
                                    for c in obliques]


def view_entry(name: str, index: int, cam, opt: RenderOptions) -> dict:
    """The views.json entry of one rendered image; without ``write_gsd`` the camera
    omits its scale (the extractor then takes it from the cars)."""
    camd = cam.to_dict()
    if not opt.write_gsd:
        camd.pop("gsd_m")
        camd.pop("look_at")
    return {"file": name, "kind": "top" if index == 0 else "oblique", "camera": camd}


def finish_views(out: Path, entries: list[dict], scene, opt: RenderOptions) -> Path:
    """views.json of an image set, the same for every renderer (the extractor must
    not know which one made it)."""
    venue = {k: [float(v[0]), float(v[1])] for k, v in scene.venue.items()}
    return write_views(out, entries, venue if opt.write_gsd else None,
                       generator={"tool": "python -m vision render", "seed": opt.seed,
                                  "scene": scene.name})


def render_scene(scene_src: str | Path | dict, out_dir: str | Path,
                 opt: RenderOptions | None = None) -> Path:
    """Render a scene into out_dir (images + views.json); returns views.json's path."""
    opt = opt or RenderOptions()
    scene = load_truth(scene_src)
    world = build_world(scene, opt)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    top, obliques = view_cameras(world, opt)
    entries = []
    for i, (name, cam) in enumerate(view_names(top, obliques, "png")):
        rng = np.random.default_rng([opt.seed, 1000 + i])
        img = render_view(world, cam, opt.supersample, opt.noise_sigma, rng)
        cv2.imwrite(str(out / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        entries.append(view_entry(name, i, cam, opt))
    return finish_views(out, entries, scene, opt)

"""A second, independent renderer: Mitsuba 3's path tracer (CPU, no GPU).

The first renderer (``vision.render``) is a z-buffer rasteriser with
Lambertian shading, hard-coded ambient light, Gaussian optics blur and
additive Gaussian noise into PNG.  This one shares nothing of the image
formation with it, so an extractor tuned to one look is caught on the
other:

* light: a sun (directional emitter, warm) and a blue sky dome (constant
  emitter), global illumination (two bounces): shadows are lit by the sky
  and by light bounced off walls, walls by the street;
* materials: textured diffuse ground (concrete and asphalt of other
  textures, solid lane lines, kerbed sidewalks), rough-plastic roofs and
  car paint (glossy highlights), walls with window grids, tree crowns as
  spheres on cylinder trunks;
* camera: Monte Carlo noise (6 samples per pixel), a tent reconstruction
  filter, a defocus disc PSF, vignetting, lateral chromatic aberration,
  signal-dependent shot noise, a gamma tone curve, JPEG files.

What is shared is only the truth: the scene, the UEs' cars (where they
stand, their size and heading, from ``vision.render``'s placement) and the
camera plan, written in the same ``views.json`` (vtopa-views/1), so the
extractor cannot tell which renderer made an image set.  Needs
``pip install mitsuba`` (``./setup.sh --with-mitsuba``); the scalar CPU
variant is used, which needs no LLVM and no GPU.
"""
from __future__ import annotations

import tempfile
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np

from .errors import VisionError
from .geometry import ccw, outward_normals
from .render import (CAR_COLOURS, MARGIN_M, RenderOptions, _place_cars, _place_equipment,
                     _place_trees, finish_views, view_cameras, view_entry, view_names)
from .scene_io import load_truth
from .textures import DARK_ROOFS, STREET_ROOF, value_noise

SPP = 6
OUTER_M = 400.0            # plain ground beyond the textured part, so no view sees the sky
TEX_RES_M = 0.1            # ground and roof texture resolution
SUN_RGB = np.array([1.0, 0.94, 0.84])
SKY_RGB = np.array([0.55, 0.68, 0.95])
ROOFS = [(0.55, 0.28, 0.20), (0.58, 0.57, 0.55), (0.30, 0.31, 0.35), (0.70, 0.62, 0.48),
         (0.78, 0.78, 0.76), (0.38, 0.46, 0.42), (0.45, 0.33, 0.27), (0.66, 0.50, 0.40)]
WALLS = [(0.72, 0.68, 0.60), (0.64, 0.58, 0.50), (0.80, 0.80, 0.76), (0.58, 0.52, 0.49)]


def _mitsuba():
    try:
        import mitsuba as mi
    except ImportError:
        raise VisionError("--renderer mitsuba", "Mitsuba 3 is not installed",
                          "run ./setup.sh --with-mitsuba (or .venv/bin/pip install mitsuba)") from None
    if mi.variant() is None:
        mi.set_variant("scalar_rgb")
    return mi


def _triangulate(poly: np.ndarray) -> np.ndarray:
    from optimizer.geometry import triangulate_polygon
    return triangulate_polygon(poly)


class _Obj:
    """Writes Wavefront OBJ meshes (positions, texture coordinates, triangles)."""

    def __init__(self, folder: Path) -> None:
        self.folder, self.n = folder, 0

    def write(self, v: np.ndarray, uv: np.ndarray, faces: np.ndarray) -> str:
        self.n += 1
        path = self.folder / f"m{self.n}.obj"
        lines = [f"v {a:.4f} {b:.4f} {c:.4f}" for a, b, c in v]
        lines += [f"vt {a:.5f} {b:.5f}" for a, b in uv]
        lines += [f"f {i + 1}/{i + 1} {j + 1}/{j + 1} {k + 1}/{k + 1}" for i, j, k in faces]
        path.write_text("\n".join(lines) + "\n")
        return str(path)


def _prism(f: np.ndarray, z0: float, z1: float, top: bool = True, wall_uv_m=(4.0, 3.2)):
    """(walls (v, uv, faces), roof (v, uv, faces)) of a vertical prism; walls' uv in tiles."""
    f = ccw(f)
    v, uv, faces = [], [], []
    along = 0.0
    for k in range(len(f)):
        a, b = f[k], f[(k + 1) % len(f)]
        ln = float(np.linalg.norm(b - a))
        base = len(v)
        v += [[*a, z0], [*b, z0], [*b, z1], [*a, z1]]
        uv += [[along / wall_uv_m[0], z0 / wall_uv_m[1]], [(along + ln) / wall_uv_m[0], z0 / wall_uv_m[1]],
               [(along + ln) / wall_uv_m[0], z1 / wall_uv_m[1]], [along / wall_uv_m[0], z1 / wall_uv_m[1]]]
        faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
        along += ln
    walls = (np.array(v), np.array(uv), np.array(faces))
    if not top:
        return walls, None
    lo, hi = f.min(0), f.max(0)
    ruv = (f - lo) / np.maximum(hi - lo, 1e-6)
    roof = (np.column_stack([f, np.full(len(f), z1)]), ruv, _triangulate(f))
    return walls, roof


def _bitmap(mi, img: np.ndarray, raw: bool = False) -> dict:
    return {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(img, np.float32)),
            "raw": raw, "filter_type": "bilinear"}


def _ground_texture(rng, scene, fps, shape, x0, y0) -> np.ndarray:
    """Concrete, asphalt lanes, sidewalks round buildings, solid lane lines, lawns."""
    h, w = shape
    yy, xx = (np.mgrid[0:h, 0:w] + 0.5) * TEX_RES_M
    xx, yy = xx + x0, yy + y0
    fine = value_noise(rng, shape, 0.25 / TEX_RES_M, 2)
    coarse = value_noise(rng, shape, 12 / TEX_RES_M, 2)
    asphalt = np.array([0.22, 0.22, 0.24]) * (1 + 0.10 * fine + 0.08 * coarse)[..., None]
    concrete = np.array([0.52, 0.50, 0.47]) * (1 + 0.06 * fine + 0.05 * coarse)[..., None]
    alb = asphalt.copy()
    vx, vy = scene.venue["x"], scene.venue["y"]
    for _ in range(int(rng.integers(1, 4))):              # concrete plazas
        c = rng.uniform([vx[0], vy[0]], [vx[1], vy[1]])
        half = rng.uniform(6, 16, size=2)
        m = (np.abs(xx - c[0]) < half[0]) & (np.abs(yy - c[1]) < half[1])
        alb[m] = concrete[m]
    mask = np.zeros(shape, np.uint8)
    for f in fps:
        cv2.fillPoly(mask, [np.round(((f - [x0, y0]) / TEX_RES_M) * 8).astype(np.int32)], 1, shift=3)
    k = int(2.5 / TEX_RES_M) | 1
    side = cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))) > 0
    kerb = side & ~(cv2.erode(side.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    alb[side] = concrete[side] * 1.1
    alb[kerb] = 0.75
    for _ in range(int(rng.integers(1, 4))):              # solid lane lines
        along_x = rng.random() < 0.5
        c = rng.uniform(*(vy if along_x else vx))
        m = (np.abs((yy if along_x else xx) - c) < 0.08) & ~side
        alb[m] = (0.88, 0.86, 0.70)
    for _ in range(int(rng.integers(0, 3))):              # lawns
        c = rng.uniform([vx[0], vy[0]], [vx[1], vy[1]])
        r = rng.uniform(3, 6)
        m = (np.hypot(xx - c[0], yy - c[1]) < r) & ~side
        alb[m] = np.array([0.20, 0.34, 0.13]) * (1 + 0.2 * fine[m])[:, None]
    return np.clip(alb, 0, 1)


def _roof_texture(rng, colour, n_px: int = 256) -> np.ndarray:
    """Gravel or seamed membrane in the roof's colour, stretched over its bounding box."""
    n = value_noise(rng, (n_px, n_px), 3.0, 2)
    t = np.clip(np.asarray(colour) * (1 + 0.08 * n)[..., None], 0, 1)
    if rng.random() < 0.5:
        t[::32] *= 0.85
    return t


def _wall_texture(colour) -> np.ndarray:
    """One window tile (4 m x 3.2 m): wall with a dark glass window, bottom row first."""
    t = np.tile(np.asarray(colour, float), (64, 80, 1))
    t[16:52, 18:62] = (0.16, 0.18, 0.22)
    return t[::-1]


def build_scene_dict(scene, opt: RenderOptions, folder: Path) -> tuple[dict, float]:
    """The Mitsuba scene dict (and the tallest point, for the camera plan)."""
    mi = _mitsuba()
    rng = np.random.default_rng([opt.seed, 31])
    sun_az = opt.sun_azimuth_deg if opt.sun_azimuth_deg is not None else rng.uniform(0, 360)
    sun_el = opt.sun_elevation_deg if opt.sun_elevation_deg is not None else rng.uniform(40, 65)
    fps = [ccw(b.footprint) for b in scene.buildings]
    heights = [b.height for b in scene.buildings]
    cars = _place_cars(scene, rng, fps)
    equipment = [e for f, h in zip(fps, heights) for e in _place_equipment(rng, f, h)] \
        if opt.roof_equipment else []
    trees = _place_trees(rng, opt.trees, scene, fps, cars, opt.tree_placement == "street")
    obj = _Obj(folder)
    a, e = np.radians(sun_az), np.radians(sun_el)
    sun = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    d: dict = {"type": "scene", "integrator": {"type": "path", "max_depth": 3},
               "sun": {"type": "directional", "direction": (-sun).tolist(),
                       "irradiance": {"type": "rgb", "value": (SUN_RGB * 2.9).tolist()}},
               "sky": {"type": "constant",
                       "radiance": {"type": "rgb", "value": (SKY_RGB * 0.36).tolist()}}}
    vx, vy = scene.venue["x"], scene.venue["y"]
    x0, y0 = vx[0] - MARGIN_M, vy[0] - MARGIN_M
    x1, y1 = vx[1] + MARGIN_M, vy[1] + MARGIN_M
    shape = (int(np.ceil((y1 - y0) / TEX_RES_M)), int(np.ceil((x1 - x0) / TEX_RES_M)))
    g = _ground_texture(rng, scene, fps, shape, x0, y0)
    gv = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float)
    d["ground"] = {"type": "obj", "filename": obj.write(gv, [[0, 0], [1, 0], [1, 1], [0, 1]],
                                                       np.array([[0, 1, 2], [0, 2, 3]])),
                   "bsdf": {"type": "diffuse", "reflectance": _bitmap(mi, g[::-1])}}
    ov = np.array([[x0 - OUTER_M, y0 - OUTER_M, -0.02], [x1 + OUTER_M, y0 - OUTER_M, -0.02],
                   [x1 + OUTER_M, y1 + OUTER_M, -0.02], [x0 - OUTER_M, y1 + OUTER_M, -0.02]])
    d["outer"] = {"type": "obj", "filename": obj.write(ov, [[0, 0], [1, 0], [1, 1], [0, 1]],
                                                      np.array([[0, 1, 2], [0, 2, 3]])),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb",
                                                             "value": [0.24, 0.24, 0.25]}}}
    dark = opt.roof_palette == "dark"
    street = set(opt.street_coloured)
    for i, (b, f, h) in enumerate(zip(scene.buildings, fps, heights)):
        walls, roof = _prism(f, 0.0, h)
        wall_col = WALLS[int(rng.integers(len(WALLS)))]
        d[f"walls{i}"] = {"type": "obj", "filename": obj.write(*walls), "face_normals": True,
                          "bsdf": {"type": "diffuse", "reflectance": _bitmap(mi, _wall_texture(wall_col))}}
        pal = DARK_ROOFS if dark else ROOFS
        col = STREET_ROOF if b.id in street else pal[int(rng.integers(len(pal)))]
        col = np.clip(np.asarray(col) * rng.uniform(0.92, 1.08), 0, 1)
        d[f"roof{i}"] = {"type": "obj", "filename": obj.write(*roof), "face_normals": True,
                         "bsdf": {"type": "roughplastic", "alpha": 0.35, "int_ior": 1.45,
                                  "diffuse_reflectance": _bitmap(mi, _roof_texture(rng, col))}}
    names = list(CAR_COLOURS)
    for i, box in enumerate(cars + equipment):
        walls, top = _prism(box.corners, box.z0, box.z1)
        v = np.vstack([walls[0], top[0]])
        faces = np.vstack([walls[2], top[2] + len(walls[0])])
        uv = np.zeros((len(v), 2))
        if box.kind == "car":
            col = CAR_COLOURS[names[int(rng.integers(len(names)))]]
            bsdf = {"type": "roughplastic", "alpha": 0.12, "int_ior": 1.5,
                    "diffuse_reflectance": {"type": "rgb", "value": list(col)}}
        else:
            grey = float(rng.uniform(0.5, 0.75))
            bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [grey] * 3}}
        d[f"box{i}"] = {"type": "obj", "filename": obj.write(v, uv, faces), "face_normals": True,
                        "bsdf": bsdf}
    for i, (c, r, zc) in enumerate(trees):
        green = np.array([0.12, 0.30, 0.09]) * rng.uniform(0.85, 1.15)
        d[f"crown{i}"] = {"type": "sphere", "center": [float(c[0]), float(c[1]), float(zc)],
                          "radius": float(r),
                          "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb",
                                                                     "value": green.tolist()}}}
        d[f"trunk{i}"] = {"type": "cylinder", "p0": [float(c[0]), float(c[1]), 0.0],
                          "p1": [float(c[0]), float(c[1]), float(zc)], "radius": 0.2,
                          "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb",
                                                                     "value": [0.22, 0.16, 0.1]}}}
    max_z = max(heights + [t[2] + t[1] for t in trees] + [2.0]) + 2.0
    return d, max_z


def _sensor(mi, cam, spp: int, seed: int) -> dict:
    T = mi.ScalarTransform4f
    look = np.asarray(cam.look_at, float)
    origin = look - cam.forward * 800.0
    half_w = cam.width * cam.gsd_m / 2
    return {"type": "orthographic", "near_clip": 1.0, "far_clip": 5000.0,
            "to_world": T().look_at(origin=origin.tolist(), target=look.tolist(),
                                    up=cam.up.tolist()) @ T().scale([half_w, half_w, 1.0]),
            "film": {"type": "hdrfilm", "width": cam.width, "height": cam.height,
                     "rfilter": {"type": "tent"}, "pixel_format": "rgb"},
            "sampler": {"type": "multijitter", "sample_count": spp, "seed": seed}}


def _camera_effects(hdr: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Lens (defocus disc, vignetting, lateral colour) and sensor (shot noise, gamma)."""
    img = hdr.astype(np.float32) * rng.uniform(0.95, 1.05)
    h, w = img.shape[:2]
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3)).astype(np.float32)
    disc[1, 1] += 1.0
    img = cv2.filter2D(img, -1, disc / disc.sum())
    yy, xx = np.mgrid[0:h, 0:w]
    r2 = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / (0.25 * (w * w + h * h))
    img *= (1 - 0.12 * r2)[..., None]
    for ch, s in ((0, 1.0006), (2, 0.9994)):          # lateral chromatic aberration
        m = np.array([[s, 0, (1 - s) * w / 2], [0, s, (1 - s) * h / 2]], np.float32)
        img[..., ch] = cv2.warpAffine(img[..., ch], m, (w, h), flags=cv2.INTER_LINEAR,
                                      borderMode=cv2.BORDER_REFLECT)
    x = np.clip(img, 0, None)
    x = x + rng.normal(0, 1, x.shape) * np.sqrt(x * 0.0004 + 0.00001)   # shot + read noise
    x = np.clip(x, 0, 1) ** (1 / 2.2)
    return np.clip(x * 255 + 0.5, 0, 255).astype(np.uint8)


def render_scene_mitsuba(scene_src, out_dir: str | Path, opt: RenderOptions | None = None,
                         spp: int = SPP, jpeg_quality: int = 93) -> Path:
    """Render a scene with Mitsuba into out_dir (JPEG images + views.json); returns views.json."""
    opt = opt or RenderOptions()
    mi = _mitsuba()
    scene = load_truth(scene_src)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="vtopa-mitsuba-") as tmp:
        d, max_z = build_scene_dict(scene, opt, Path(tmp))
        top, obliques = view_cameras(SimpleNamespace(scene=scene, max_z=max_z), opt)
        entries = []
        for i, (name, cam) in enumerate(view_names(top, obliques, "jpg")):
            sc = mi.load_dict({**d, "sensor": _sensor(mi, cam, spp, opt.seed * 97 + i)})
            hdr = np.array(mi.render(sc))[:, ::-1, :3]      # Mitsuba's image x runs along -right
            img = _camera_effects(hdr, np.random.default_rng([opt.seed, 2000 + i]))
            cv2.imwrite(str(out / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR),
                        [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality])
            entries.append(view_entry(name, i, cam, opt))
    return finish_views(out, entries, scene, opt)

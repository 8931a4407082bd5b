"""Procedural textures (albedo in [0, 1]) for the renderer.

All functions take the seeded generator and the raster shape, and return
float32 arrays, so a scene renders identically for a given seed.
"""
from __future__ import annotations

import cv2
import numpy as np


def value_noise(rng: np.random.Generator, shape: tuple[int, int], cell_px: float,
                octaves: int = 3) -> np.ndarray:
    """Smooth multi-octave noise, zero mean, about unit std, (H, W) float32."""
    h, w = shape
    out = np.zeros(shape, np.float32)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        c = max(cell_px / 2 ** o, 1.0)
        gh, gw = int(np.ceil(h / c)) + 2, int(np.ceil(w / c)) + 2
        grid = rng.standard_normal((gh, gw)).astype(np.float32)
        up = cv2.resize(grid, (int(gw * c), int(gh * c)), interpolation=cv2.INTER_CUBIC)
        out += amp * up[:h, :w]
        total += amp ** 2
        amp *= 0.5
    return out / np.sqrt(total)


def asphalt(rng, shape, res_m: float) -> np.ndarray:
    """Dark grey, grainy, with large faint stains. (H, W, 3)."""
    base = np.array([0.30, 0.30, 0.31], np.float32)
    n = 0.06 * value_noise(rng, shape, 0.4 / res_m, 2) + 0.05 * value_noise(rng, shape, 8 / res_m, 2)
    grain = 0.035 * rng.standard_normal(shape).astype(np.float32)
    return np.clip(base * (1 + n + grain)[..., None], 0, 1)


def paving(rng, shape, res_m: float, colour=(0.60, 0.58, 0.54), tile_m: float = 0.6) -> np.ndarray:
    """Light paving slabs with joints. (H, W, 3)."""
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]].astype(np.float32) * res_m
    joint = ((xx % tile_m) < 0.04) | ((yy % tile_m) < 0.04)
    n = 0.05 * value_noise(rng, shape, 1.5 / res_m, 2)
    alb = np.array(colour, np.float32) * (1 + n - 0.25 * joint)[..., None]
    return np.clip(alb, 0, 1)


def grass(rng, shape, res_m: float) -> np.ndarray:
    n = 0.15 * value_noise(rng, shape, 0.5 / res_m, 3)
    return np.clip(np.array([0.22, 0.38, 0.15], np.float32) * (1 + n)[..., None], 0, 1)


ROOF_COLOURS = {
    "terracotta": (0.62, 0.32, 0.22),
    "concrete": (0.62, 0.61, 0.58),
    "slate": (0.26, 0.27, 0.30),
    "beige": (0.72, 0.65, 0.52),
    "membrane": (0.80, 0.80, 0.78),
    "copper": (0.42, 0.50, 0.46),
    "brown": (0.42, 0.30, 0.24),
}
#: roofs as dark as asphalt in shadow (tar, black membrane, dark slate): the
#: "dark roofs" family, where darkness says nothing about shadow
DARK_ROOFS = [(0.10, 0.10, 0.11), (0.14, 0.13, 0.13), (0.17, 0.18, 0.20), (0.12, 0.11, 0.10)]
#: a roof in the street's own colour: the hard case for segmentation
STREET_ROOF = (0.31, 0.31, 0.32)


def roof(rng, shape, res_m: float, colour, pattern: str, angle_rad: float) -> np.ndarray:
    """Roof albedo: tiles (ridged stripes), gravel (grain) or membrane (seams)."""
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]].astype(np.float32) * res_m
    along = xx * np.cos(angle_rad) + yy * np.sin(angle_rad)
    across = -xx * np.sin(angle_rad) + yy * np.cos(angle_rad)
    n = 0.05 * value_noise(rng, shape, 2.0 / res_m, 2)
    if pattern == "tiles":
        period = rng.uniform(0.35, 0.5)
        t = 0.10 * np.sin(2 * np.pi * across / period) + 0.05 * np.sign(np.sin(2 * np.pi * along / 0.9))
    elif pattern == "gravel":
        t = 0.09 * rng.standard_normal(shape).astype(np.float32) + 0.06 * value_noise(rng, shape, 0.3 / res_m, 2)
    else:
        seam = rng.uniform(1.0, 2.0)
        t = -0.12 * ((across % seam) < 0.06) + 0.04 * value_noise(rng, shape, 0.5 / res_m, 2)
    return np.clip(np.asarray(colour, np.float32) * (1 + n + t)[..., None], 0, 1)

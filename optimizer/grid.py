"""The search space: Table 1's bounds on a 1 m grid, and snapping to valid positions.

Bounds (Table 1 and paper-notes): x and y within the UEs' bounding box plus a
2 m margin, z from the tallest roof (but at least ``Z_MIN_M`` above the
ground, for scenes without buildings) to 100 m, all clipped to the venue.  Grid
points sit on multiples of the step (whole metres by default), so that the
same scene always gives the same candidates.  Points on or inside a building
are never candidates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from scenes import Scene

from .geometry import inside_buildings

MARGIN_M = 2.0
STEP_M = 1.0
Z_MAX_M = 100.0
#: The UAV never sits lower than this (m), even with no building to clear.
Z_MIN_M = 1.0


@dataclass(frozen=True)
class Grid:
    """A regular grid of candidate positions.

    axes : three 1-D float arrays (x, y, z values); points : (N, 3) float in
    C order (index = (ix * ny + iy) * nz + iz); bounds : the box before
    snapping to the grid, {"x": (lo, hi), ...}.
    """

    axes: tuple[np.ndarray, np.ndarray, np.ndarray]
    bounds: dict[str, tuple[float, float]]
    step: float

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(len(a) for a in self.axes)  # type: ignore[return-value]

    @property
    def size(self) -> int:
        nx, ny, nz = self.shape
        return nx * ny * nz

    def points(self, idx: np.ndarray | None = None) -> np.ndarray:
        """(N, 3) float: grid points, all or those with flat indices ``idx``."""
        nx, ny, nz = self.shape
        flat = np.arange(self.size) if idx is None else np.asarray(idx)
        ix, rem = np.divmod(flat, ny * nz)
        iy, iz = np.divmod(rem, nz)
        return np.column_stack([self.axes[0][ix], self.axes[1][iy], self.axes[2][iz]])

    def nearest_index(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat index of the grid point nearest each p (m, 3), and whether it is in the grid."""
        shape = np.array(self.shape)
        q = (np.asarray(p, float) - self.origin) / self.step
        # far-away or non-finite points: clip before the cast (no overflow), and out
        q = np.clip(np.nan_to_num(q, nan=-1.0, posinf=shape.max() + 1.0, neginf=-1.0),
                    -1.0, shape.max() + 1.0)
        ijk = np.rint(q).astype(np.int64)
        ok = np.all((ijk >= 0) & (ijk < shape), axis=1)
        ijk = np.clip(ijk, 0, shape - 1)
        return (ijk[:, 0] * shape[1] + ijk[:, 1]) * shape[2] + ijk[:, 2], ok

    @property
    def origin(self) -> np.ndarray:
        return np.array([a[0] if len(a) else 0.0 for a in self.axes])


def _axis(lo: float, hi: float, step: float) -> np.ndarray:
    start = math.ceil(lo / step - 1e-9) * step
    stop = math.floor(hi / step + 1e-9) * step
    n = int(round((stop - start) / step)) + 1
    return start + step * np.arange(max(n, 0))


def search_bounds(scene: Scene, ue_positions: np.ndarray, margin: float = MARGIN_M,
                  z_max: float = Z_MAX_M) -> dict[str, tuple[float, float]]:
    """Table 1's box: UE bounding box + margin in x, y; tallest roof to z_max; inside the venue."""
    lo = ue_positions.min(axis=0)
    hi = ue_positions.max(axis=0)
    v = scene.venue
    return {
        "x": (max(lo[0] - margin, v["x"][0]), min(hi[0] + margin, v["x"][1])),
        "y": (max(lo[1] - margin, v["y"][0]), min(hi[1] + margin, v["y"][1])),
        "z": (max(scene.max_height, Z_MIN_M, v["z"][0]), min(z_max, v["z"][1])),
    }


def make_grid(scene: Scene, ue_positions: np.ndarray, step: float = STEP_M,
              margin: float = MARGIN_M, z_max: float = Z_MAX_M) -> Grid:
    """The candidate grid of Table 1 for the given UEs (n, 3)."""
    b = search_bounds(scene, ue_positions, margin, z_max)
    axes = tuple(_axis(*b[k], step) for k in "xyz")
    return Grid(axes=axes, bounds=b, step=step)  # type: ignore[arg-type]


def outside_buildings_mask(grid: Grid, scene: Scene) -> np.ndarray:
    """(N,) bool: grid points not on or inside a building."""
    pts = grid.points()
    low = pts[:, 2] <= scene.max_height
    ok = np.ones(len(pts), bool)
    if low.any():
        ok[low] = ~inside_buildings(pts[low], scene)
    return ok


class Snapper:
    """Closest valid position to any target, as the paper's "closest valid position".

    The grid point nearest a target is the closest valid one whenever it is
    valid; otherwise the closest valid position lies on the boundary of the
    valid set (a valid point with an invalid or missing 6-neighbour), so a
    cKDTree over the boundary points answers exactly, and small to build.
    """

    def __init__(self, grid: Grid, valid: np.ndarray) -> None:
        """valid : (N,) bool over the grid's flat indices."""
        self.grid = grid
        self.valid = valid
        v3 = valid.reshape(grid.shape)
        pad = np.pad(v3, 1, constant_values=False)
        interior = v3.copy()
        for ax in range(3):
            for sh in (-1, 1):
                interior &= np.roll(pad, sh, axis=ax)[1:-1, 1:-1, 1:-1]
        self.boundary_idx = np.flatnonzero((v3 & ~interior).ravel())
        self.tree = cKDTree(grid.points(self.boundary_idx)) if self.boundary_idx.size else None

    def snap(self, targets: np.ndarray) -> np.ndarray:
        """(m,) int flat grid indices of the closest valid position to each target (m, 3)."""
        idx, in_grid = self.grid.nearest_index(targets)
        ok = in_grid & self.valid[idx]
        if not ok.all():
            if self.tree is None:
                raise ValueError("no valid position to snap to")
            _, j = self.tree.query(np.asarray(targets, float)[~ok])
            idx = idx.copy()
            idx[~ok] = self.boundary_idx[j]
        return idx

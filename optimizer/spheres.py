"""Algorithm 1 lines 1-5: each UE's coverage sphere, their intersections, and P_a.

UE j's sphere holds the positions where its LoS SNR meets the SNR its
demand's MCS needs (for the paper model a ball of radius d_max, Eq. 9).
Intersections are found on the search grid: each grid point gets the set of
spheres that contain it (a bit mask); the distinct maximal sets are "all the
intersections", and P_a is the one with the most UEs (ties: larger total
demand, then more grid points, then the lower UE indices).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import Grid
from .links import LinkModel, PaperModel

#: Grid points per chunk when computing coverage.
CHUNK = 200_000


@dataclass(frozen=True)
class Intersection:
    """A maximal set of UEs whose spheres overlap inside the search space."""

    ues: tuple[int, ...]
    mask: int
    points: int

    def __len__(self) -> int:
        return len(self.ues)


def coverage_masks(model: LinkModel, points: np.ndarray, ues: np.ndarray,
                   snr_req_db: np.ndarray) -> np.ndarray:
    """(N,) int64: bit j set iff point i lies in UE j's sphere.  points (N, 3), ues (n, 3)."""
    n = len(ues)
    if n > 62:
        raise ValueError("at most 62 UEs per problem")
    weights = (np.int64(1) << np.arange(n, dtype=np.int64))
    out = np.empty(len(points), dtype=np.int64)
    for s in range(0, len(points), CHUNK):
        cov = model.covered(points[s:s + CHUNK], ues, snr_req_db)
        out[s:s + CHUNK] = cov.astype(np.int64) @ weights
    return out


def grid_coverage_masks(model: LinkModel, grid: Grid, ues: np.ndarray,
                        snr_req_db: np.ndarray) -> np.ndarray:
    """(N,) int64 as :func:`coverage_masks` over all points of ``grid``.

    Both models' coverage regions are balls whose radius depends at most on
    the UAV's height (``model.dmax_m``), and the squared distance on a
    regular grid is a sum of three per-axis terms, so each UE costs one
    broadcast over the grid instead of a pass over (N, 3) points.
    """
    x, y, z = grid.axes
    ues = np.asarray(ues, float)
    if isinstance(model, PaperModel):
        r = np.repeat(model.dmax_m(snr_req_db, ues, 0.0)[:, None], len(z), axis=1)
    else:
        r = np.column_stack([model.dmax_m(snr_req_db, ues, float(zz)) for zz in z]) \
            if len(z) else np.zeros((len(ues), 0))
    r2 = (r * (1.0 + 1e-12)) ** 2                       # (n, nz)
    out = np.zeros(grid.shape, dtype=np.int64)
    for j, p in enumerate(ues):
        d2 = ((x - p[0]) ** 2)[:, None, None] + ((y - p[1]) ** 2)[None, :, None] \
            + ((z - p[2]) ** 2)[None, None, :]
        out |= (d2 <= r2[j][None, None, :]).astype(np.int64) << j
    return out.ravel()


def intersections(masks: np.ndarray, demands: np.ndarray) -> list[Intersection]:
    """All maximal intersections present in ``masks``, best (P_a) first."""
    uniq, counts = np.unique(masks, return_counts=True)
    uniq_l = [int(u) for u in uniq]
    maximal = []
    for u, c in zip(uniq_l, counts):
        if any((u & v) == u and v != u for v in uniq_l):
            continue
        members = tuple(j for j in range(len(demands)) if u >> j & 1)
        maximal.append(Intersection(ues=members, mask=u, points=int(c)))
    maximal.sort(key=lambda s: (-len(s.ues), -float(sum(demands[list(s.ues)])), -s.points,
                                s.ues))
    return maximal

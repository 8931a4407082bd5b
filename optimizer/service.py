"""Who is served, and how fairly: one definition for the model, the runs and the co-simulation.

A UE is **served** when it carries at least :data:`SERVED_SHARE` (10 %) of its
demand, or of what the best-off *other* UE on its channel (its UAV) carries,
whichever is smaller: thr_i >= 0.1 x min(d_i, max_{j != i} thr_j).  A UE alone
on its channel is held to its demand.

Why not simply 10 % of the demand: at saturation DCF gives every associated UE
about the same throughput, C / N, so with large demands (18 UEs asking
350 Mbit/s each of a 600 Mbit/s channel) every UE sits below 10 % of its
demand, and a count of "10 % of demand" then rewards a position that
*abandons* some UEs, because the others' shares rise above the line.  With
the best-off UE as the other reference, a UE that associates and gets its
DCF turn is served whatever the load, and one that never associates, or
gets a tenth of what another UE on the same channel gets, is not.  When
nobody is short of demand, nothing changes: a UE at 9 % of a light demand
beside a UE that gets all of its own is not served.  (A fair share computed
from the carried total would not do: on a lightly loaded channel that total
is small because the demands are, and a UE at 9 % of its demand would pass.)
"""

from __future__ import annotations

import numpy as np

#: A UE is served when it gets at least this share of min(demand, best UE's throughput).
SERVED_SHARE = 0.1


def served_mask(throughput: np.ndarray, demands: np.ndarray,
                share: float = SERVED_SHARE) -> np.ndarray:
    """(..., n) bool along the last axis (one channel): UE i is served (module docstring).

    Over the UEs with a demand.  A relative tolerance keeps 5.85 of 58.5 Mbit/s
    served whatever the rounding."""
    thr = np.asarray(throughput, float)
    d = np.broadcast_to(np.asarray(demands, float), thr.shape)
    has = d > 0
    n = thr.shape[-1]
    if n == 0:
        return np.zeros(thr.shape, bool)
    t = np.where(has, thr, -np.inf)
    # the best-off other UE: the largest, or for the largest itself the second largest
    # (a padding column of -inf makes "no other UE" the second largest of one)
    padded = np.concatenate([t, np.full(t.shape[:-1] + (1,), -np.inf)], axis=-1)
    top2 = -np.sort(-padded, axis=-1)[..., :2]
    first = np.argmax(t, axis=-1)[..., None]
    is_first = np.arange(n) == first
    other = np.where(is_first, top2[..., 1:2], top2[..., 0:1])
    ref = np.where(np.isfinite(other), np.minimum(d, np.maximum(other, 0.0)), d)
    return has & (thr > 0) & (thr >= share * ref * (1 - 1e-9))


def jain_index(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Jain's index (sum x)^2 / (n sum x^2) along ``axis``; 0 where every x is 0."""
    x = np.asarray(x, float)
    n = x.shape[axis]
    s2 = (x ** 2).sum(axis=axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        j = x.sum(axis=axis) ** 2 / (n * s2)
    return np.where(s2 > 0, j, 0.0)


def served_in_cells(throughput: np.ndarray, demands: np.ndarray, cells: np.ndarray,
                    share: float = SERVED_SHARE) -> np.ndarray:
    """:func:`served_mask` with one fair share per cell (UAV): a UE's fair share is
    that of the channel it is on.  ``cells`` (..., n) int, -1 for a UE on no UAV
    (never served)."""
    thr = np.asarray(throughput, float)
    d = np.broadcast_to(np.asarray(demands, float), thr.shape)
    c = np.broadcast_to(np.asarray(cells), thr.shape)
    out = np.zeros(thr.shape, bool)
    for k in np.unique(c[c >= 0]):
        mine = c == k
        out |= mine & served_mask(np.where(mine, thr, 0.0), np.where(mine, d, 0.0), share)
    return out

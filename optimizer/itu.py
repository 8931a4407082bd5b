"""ITU-R P.1411 path loss exactly as ns-3.37 computes it, and its parameters from a scene.

``los_loss_db`` is ``ItuR1411LosPropagationLossModel::GetLoss`` and
``nlos_over_rooftop_loss_db`` is ``ItuR1411NlosOverRooftopPropagationLossModel::GetLoss``
(``src/propagation/model/itu-r-1411-*.cc``), branch for branch, vectorised,
including their quirks: ``kd`` uses the height of the first node ``a`` (the
transmitter), and when the lower node is at or above the rooftop level the
street term is NaN or -inf, ``Lrts + Lmsd > 0`` is false, and the loss falls
back to free space ``Lbf``.  A test compares both against ns-3 itself.

:func:`derive_itu_params` is the one rule, shared with the ns-3 simulator,
that turns a scene into the NLoS model's attributes (docs/optimizer.md).
"""

from __future__ import annotations

import math

import numpy as np

from scenes import Scene

#: Speed of light as ns-3 uses it (m/s).
C_NS3 = 299792458.0


def los_loss_db(dist: np.ndarray, z_a: np.ndarray, z_b: np.ndarray,
                frequency_hz: float) -> np.ndarray:
    """ItuR1411Los loss (dB) for broadcastable arrays of 3D distance and node heights."""
    lam = C_NS3 / frequency_hz
    dist, z_a, z_b = np.broadcast_arrays(np.asarray(dist, float), np.asarray(z_a, float),
                                         np.asarray(z_b, float))
    lbp = np.abs(20.0 * np.log10((lam * lam) / (8.0 * math.pi * z_a * z_b)))
    rbp = (4.0 * z_a * z_b) / lam
    r = np.log10(dist / rbp)
    near = dist <= rbp
    low = np.where(near, lbp + 20.0 * r, lbp + 40.0 * r)
    up = np.where(near, lbp + 20.0 + 25.0 * r, lbp + 20.0 + 40.0 * r)
    return (up + low) / 2.0


def los_dmax_m(max_loss_db: np.ndarray, z_a: np.ndarray, z_b: np.ndarray,
               frequency_hz: float) -> np.ndarray:
    """Largest distance at which :func:`los_loss_db` stays <= ``max_loss_db`` (inverse)."""
    lam = C_NS3 / frequency_hz
    lbp = np.abs(20.0 * np.log10((lam * lam) / (8.0 * math.pi * z_a * z_b)))
    rbp = (4.0 * z_a * z_b) / lam
    x = np.asarray(max_loss_db, float) - lbp - 10.0
    return rbp * np.where(x <= 0.0, 10.0 ** (x / 22.5), 10.0 ** (x / 40.0))


def nlos_over_rooftop_loss_db(a: np.ndarray, b: np.ndarray, frequency_hz: float,
                              rooftop_level_m: float, street_width_m: float,
                              building_separation_m: float, street_orientation_deg: float,
                              buildings_extend_m: float, environment: str = "Urban",
                              city_size: str = "Large") -> np.ndarray:
    """ItuR1411NlosOverRooftop loss (dB) from node ``a`` (transmitter) to ``b``.

    a, b : (..., 3) float, broadcastable.  Returns (...) float.
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    fmhz = frequency_hz / 1e6
    lam = C_NS3 / frequency_hz
    phi = street_orientation_deg
    if not 0.0 <= phi <= 90.0:
        raise ValueError("street orientation must be in [0, 90] degrees")
    if phi < 35:
        lori = -10.0 + 0.354 * phi
    elif phi < 55:
        lori = 2.5 + 0.075 * (phi - 35)
    else:
        lori = 2.5 + 0.075 * (phi - 55)
    roof, w, bsep, ext = rooftop_level_m, street_width_m, building_separation_m, buildings_extend_m
    distance = np.sqrt(np.sum((a - b) ** 2, axis=-1))
    za, zb = a[..., 2], b[..., 2]
    hb = np.maximum(za, zb)
    hm = np.minimum(za, zb)
    dhb = hb - roof
    with np.errstate(divide="ignore", invalid="ignore"):
        ds = (lam * distance * distance) / (dhb * dhb)
        # --- ds < BuildingsExtend branch
        above = hb > roof
        lbsh = np.where(above, -18.0 * np.log10(1.0 + dhb), 0.0)
        ka_above = 71.4 if fmhz > 2000 else 54.0
        ka = np.where(above, ka_above,
                      np.where(distance < 500, 54.0 - 1.6 * dhb * distance / 1000.0,
                               54.0 - 0.8 * dhb))
        kd = np.where(above, 18.0, 18.0 - 15.0 * dhb / za)
        if fmhz > 2000:
            kf = -8.0
        elif environment == "Urban" and city_size == "Large":
            kf = -4.0 + 0.7 * (fmhz / 925.0 - 1.0)
        else:
            kf = -4.0 + 1.5 * (fmhz / 925.0 - 1.0)
        lmsd_near = (lbsh + ka + kd * np.log10(distance / 1000.0) + kf * math.log10(fmhz)
                     - 9.0 * math.log10(bsep))
        # --- ds >= BuildingsExtend branch
        theta = np.arctan(dhb / bsep)
        rho = np.sqrt(dhb * dhb + bsep * bsep)
        qm_level = bsep / distance
        qm_above = 2.35 * np.power(dhb / distance * math.sqrt(bsep / lam), 0.9)
        qm_below = (bsep / (2.0 * math.pi * distance) * np.sqrt(lam / rho)
                    * (1.0 / theta - (1.0 / (2.0 * math.pi + theta))))
        near_roof = (hb > roof - 1.0) & (hb < roof + 1.0)
        qm = np.where(near_roof, qm_level, np.where(hb > roof, qm_above, qm_below))
        lmsd_far = -10.0 * np.log10(qm * qm)
        lmsd = np.where(ds < ext, lmsd_near, lmsd_far)
        lbf = 32.4 + 20.0 * np.log10(distance / 1000.0) + 20.0 * math.log10(fmhz)
        dhm = roof - hm
        lrts = (-8.2 - 10.0 * math.log10(w) + 10.0 * math.log10(fmhz)
                + 20.0 * np.log10(dhm) + lori)
        total = lrts + lmsd
        return np.where(total > 0, lbf + lrts + lmsd, lbf)


def _centroid(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2.0
    return np.array([((x + xn) * cross).sum() / (6 * a), ((y + yn) * cross).sum() / (6 * a)])


#: ns-3's defaults, used where a scene says nothing (no buildings; b and w with one).
_NS3_DEFAULTS = {"rooftop_level_m": 20.0, "street_width_m": 20.0, "building_separation_m": 50.0,
                 "buildings_extend_m": 80.0}
#: ns-3's RooftopLevel attribute accepts [0, 90] m.
MAX_ROOFTOP_M = 90.0


def _point_segment_distances(points: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Distances from every point to every segment. points (k, 2), starts/ends (m, 2) -> (k, m)."""
    d = ends - starts
    len2 = np.maximum((d ** 2).sum(-1), 1e-300)
    t = np.clip(((points[:, None, :] - starts[None]) * d[None]).sum(-1) / len2, 0.0, 1.0)
    closest = starts[None] + t[..., None] * d[None]
    return np.sqrt(((closest - points[:, None, :]) ** 2).sum(-1))


def footprint_gap(f: np.ndarray, g: np.ndarray) -> float:
    """Shortest distance between two footprints' boundaries (vertex to edge, both ways)."""
    return float(min(_point_segment_distances(f, g, np.roll(g, -1, axis=0)).min(),
                     _point_segment_distances(g, f, np.roll(f, -1, axis=0)).min()))


def derive_itu_params(scene: Scene) -> dict:
    """The NLoS-over-rooftop attributes of ``scene``: the simulator's rule
    (ns3-scripts/scenario/itu-parameters.cc, docs/simulator.md), so that the
    optimiser's ITU model and ns-3 see the same street.

    rooftop level = mean roof height (capped at 90 m); with two or more
    buildings, building separation b = mean over buildings of the distance
    from its footprint centroid to the nearest other centroid, and street
    width w = mean over buildings of the gap to the nearest other footprint
    (at least 1 m); buildings extend l = the larger side of the bounding box
    of all footprints (at least 1 m); street orientation 45 deg; Urban, Large.
    ns-3's defaults where the scene says nothing (no buildings; b and w with one).
    """
    out = {"street_orientation_deg": 45.0, "environment": "Urban", "city_size": "Large", **_NS3_DEFAULTS}
    if not scene.buildings:
        return out
    heights = np.array([b.height for b in scene.buildings])
    allxy = np.vstack([b.footprint for b in scene.buildings])
    span = allxy.max(axis=0) - allxy.min(axis=0)
    out["rooftop_level_m"] = float(min(heights.mean(), MAX_ROOFTOP_M))
    out["buildings_extend_m"] = float(max(1.0, span.max()))
    n = len(scene.buildings)
    if n >= 2:
        cents = np.array([_centroid(b.footprint) for b in scene.buildings])
        d = np.sqrt(((cents[:, None, :] - cents[None, :, :]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        gaps = np.full((n, n), np.inf)
        for i in range(n):
            for j in range(i + 1, n):
                gaps[i, j] = gaps[j, i] = footprint_gap(scene.buildings[i].footprint, scene.buildings[j].footprint)
        out["building_separation_m"] = float(d.min(axis=1).mean())
        out["street_width_m"] = float(max(1.0, gaps.min(axis=1).mean()))
    return out
    heights = np.array([b.height for b in scene.buildings])
    widths = np.array([math.sqrt(abs(signed_area(b.footprint))) for b in scene.buildings])
    cents = np.array([_centroid(b.footprint) for b in scene.buildings])
    a = float(widths.mean())
    if len(cents) >= 2:
        d = np.sqrt(((cents[:, None, :] - cents[None, :, :]) ** 2).sum(-1))
        np.fill_diagonal(d, np.inf)
        bsep = float(d.min(axis=1).mean())
    else:
        bsep = 2.0 * a
    allxy = np.vstack([b.footprint for b in scene.buildings])
    ext = float(np.hypot(*(allxy.max(axis=0) - allxy.min(axis=0))))
    out.update({
        "rooftop_level_m": float(min(heights.mean(), MAX_ROOFTOP_M)),
        "street_width_m": float(max(bsep - a, bsep / 4.0)),
        "building_separation_m": bsep,
        "buildings_extend_m": float(max(ext, bsep)),
    })
    return out

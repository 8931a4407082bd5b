"""A car parked against a wall pulled the wall's footprint edge out to the car's side
(0.5-0.7 m): the error that matters most downstream, since that car's links graze the
edge.  Once the cars are known, such an edge is snapped again without them, inwards
only (``vision.footprints.resnap_beside_vehicles``).  A rendered family scene where
the first snap put the edge 0.70 m out."""
from __future__ import annotations

import numpy as np

from visionkit import extracted_family


def _outward_offset(poly: np.ndarray, a: np.ndarray, b: np.ndarray, n: np.ndarray) -> float:
    """Mean distance (m) by which polygon poly's outline lies outside the edge a->b
    (outward normal n), over the edge's middle."""
    out = []
    for f in np.linspace(0.25, 0.75, 5):
        p = a + f * (b - a)
        hits = []
        for c, d in zip(poly, np.roll(poly, -1, axis=0)):
            m = np.column_stack([n, c - d])
            if abs(np.linalg.det(m)) > 1e-9:
                t, s = np.linalg.solve(m, c - p)
                if 0 <= s <= 1 and abs(t) < 2.5:
                    hits.append(t)
        assert hits, "the extracted outline does not run along the true wall"
        out.append(min(hits, key=abs))
    return float(np.mean(out))


def test_the_wall_beside_a_parked_car_is_not_pulled_out(tmp_path):
    scene, extracted, _ = extracted_family(tmp_path / "set", "low_sun", 702)
    car = np.array([u["position"][:2] for u in scene["ues"] if u["id"] == "UE3"][0])
    # the true wall the car is parked against, and the extracted roof it belongs to
    best = None
    for b in scene["buildings"]:
        poly = np.array(b["bottom_corners"], float)[:, :2]
        ccw = np.sign(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1)
                             - poly[:, 1] * np.roll(poly[:, 0], -1)))
        for a, c in zip(poly, np.roll(poly, -1, axis=0)):
            t = (c - a) / np.linalg.norm(c - a)
            n = np.array([t[1], -t[0]]) * ccw
            gap = float((car - a) @ n)
            if 0 < gap < 2.5 and 0 < (car - a) @ t < np.linalg.norm(c - a) and (
                    best is None or gap < best[0]):
                best = (gap, a, c, n)
    assert best is not None
    gap, a, c, n = best
    assert gap < 2.0                                   # parked against the wall
    mid = (a + c) / 2 - 0.5 * n
    roof = [np.array(b["bottom_corners"], float)[:, :2] for b in extracted["buildings"]]
    poly = min(roof, key=lambda p: np.linalg.norm(p.mean(axis=0) - mid))
    assert abs(_outward_offset(poly, a, c, n)) < 0.35   # the first snap: +0.70 m
    assert any(np.linalg.norm(np.array(u["position"][:2]) - car) < 1.0
               for u in extracted["ues"])               # and the car is still found


def test_a_black_car_at_a_wall_is_found(tmp_path):
    """Canyon 805: a black car against a wall, in the street's shadow. Two oblique
    views see it and agree at car height, none sees the wall's foot behind it,
    and the object map does not call black paint in a shadow an object (it looks
    like one): the rule for a car no view sees past wanted that appearance, and
    the car was dropped (``verify.stands``, its ``black_paint``)."""
    scene, extracted, sc = extracted_family(tmp_path / "set", "canyon", 805)
    car = np.array([u["position"][:2] for u in scene["ues"] if u["id"] == "UE2"][0])
    found = np.array([u["position"][:2] for u in extracted["ues"]])
    assert np.linalg.norm(found - car, axis=1).min() < 1.0
    assert sc.ue_precision == 1.0 and sc.ue_recall == 1.0


def test_black_paint_stands_only_where_no_view_sees_past_the_box():
    """The canyon 805 car's shares: without black paint it does not stand; with it,
    it does; black paint excuses neither a hidden band nor ground hidden past it."""
    from vision.verify import stands
    car = {"top": 0.67, "side": 0.97, "ground": 0.99, "raised": 0.02}
    asked = []
    black = lambda: asked.append(1) or True
    assert not stands(car, 0.42) and not stands(car, 0.42, lambda: False)
    assert stands(car, 0.42, black) and asked
    asked.clear()
    # asked only where it decides: not for a box the top view calls object
    # that the views see raised; flat as the ground (this car: black paint
    # has no texture), the object share alone does not make it stand
    assert stands(car | {"raised": 0.3}, 0.6, black) and not asked
    assert stands(car, 0.6, black) and asked
    assert not stands(car | {"beyond": 0.2}, 0.42, black)
    assert not stands(car | {"top": 0.6}, 0.42, black)
    assert not stands(car | {"hidden": 0.2}, 0.42, black)

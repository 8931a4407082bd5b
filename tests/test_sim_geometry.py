"""LoS decisions of the simulator's ObstacleAwarePropagationLossModel (C++),
called through cppyy, against hand-made cases and an independent check."""

from __future__ import annotations

import numpy as np
import pytest

from simkit import building, sampled_los, scene, simulate, spec

pytestmark = pytest.mark.ns3

BOX = building("B1", [(10, 10), (30, 10), (30, 25), (10, 25)], 18.0)
# A U-shaped footprint whose notch [47, 53] x [50, 60] opens towards +y.
U_SHAPE = building("U", [(40, 40), (60, 40), (60, 60), (53, 60), (53, 50), (47, 50), (47, 60), (40, 60)], 25.0)
CANYON = [building("W", [(10, 10), (30, 10), (30, 40), (10, 40)], 20.0),
          building("E", [(40, 10), (60, 10), (60, 40), (40, 40)], 20.0)]


def make_model(ns, buildings: list[dict]):
    import cppyy

    model = ns.CreateObject("ObstacleAwarePropagationLossModel")
    for bld in buildings:
        footprint = cppyy.gbl.std.vector[ns.Vector2D]()
        for x, y, _ in bld["bottom_corners"]:
            footprint.push_back(ns.Vector2D(x, y))
        model.AddBuilding(ns.BuildingPrism(bld["id"], footprint, bld["top_corners"][0][2]))
    return model


def cpp_los(ns, model, a, b) -> bool:
    return bool(model.IsLineOfSight(ns.Vector(*map(float, a)), ns.Vector(*map(float, b))))


@pytest.mark.parametrize(
    ("buildings", "ue", "uav", "expected"),
    [
        pytest.param([BOX], (5, 17, 1.5), (40, 17, 10), False, id="through-a-wall"),
        pytest.param([BOX], (5, 17, 1.5), (20, 17, 100), True, id="over-the-roof"),
        pytest.param([BOX], (5, 17, 1.5), (15, 17, 1.5 + 2 * 16.55), True, id="5cm-over-the-roof-edge"),
        pytest.param([BOX], (5, 17, 1.5), (15, 17, 1.5 + 2 * 16.45), False, id="5cm-under-the-roof-edge"),
        pytest.param([BOX], (5, 17, 1.5), (5, 17, 60), True, id="uav-exactly-above-the-ue"),
        pytest.param([U_SHAPE], (50, 55, 1.5), (50, 58, 40), True, id="up-out-of-the-concave-notch"),
        pytest.param([U_SHAPE], (50, 55, 1.5), (50, 75, 8), True, id="out-through-the-notch-opening"),
        pytest.param([U_SHAPE], (50, 55, 1.5), (50, 30, 30), False, id="notch-to-behind-the-building"),
        pytest.param([U_SHAPE], (44, 70, 1.5), (56, 70, 1.5), True, id="past-the-notch-outside"),
        pytest.param(CANYON, (35, 25, 1.5), (35, 25, 50), True, id="canyon-straight-up"),
        pytest.param(CANYON, (35, 25, 1.5), (35, 70, 30), True, id="canyon-along-the-street"),
        pytest.param(CANYON, (35, 25, 1.5), (80, 25, 30), False, id="canyon-across-a-building"),
        pytest.param(CANYON, (35, 25, 1.5), (50, 25, 60), True, id="canyon-steep-over-the-roof"),
    ],
)
def test_los_cases(vtopa_ns, buildings, ue, uav, expected):
    model = make_model(vtopa_ns, buildings)
    assert cpp_los(vtopa_ns, model, ue, uav) is expected
    assert cpp_los(vtopa_ns, model, uav, ue) is expected, "LoS must be symmetric"
    assert sampled_los(ue, uav, buildings)[0] is expected, "the independent check disagrees with the case"


def random_star_polygon(rng: np.random.Generator, centre, radius: float, k: int) -> list[tuple]:
    """A simple, usually non-convex polygon: vertices at sorted angles with random radii."""
    angles = np.sort(rng.uniform(0, 2 * np.pi, k))
    radii = rng.uniform(0.35, 1.0, k) * radius
    return [(centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)) for a, r in zip(angles, radii)]


def test_cpp_los_equals_independent_check_on_random_segments(vtopa_ns):
    rng = np.random.default_rng(7)
    buildings = [
        building("S1", random_star_polygon(rng, (30, 30), 15, 9), 22.0),
        building("S2", random_star_polygon(rng, (70, 65), 14, 11), 15.0),
        building("S3", random_star_polygon(rng, (30, 75), 10, 7), 30.0),
    ]
    model = make_model(vtopa_ns, buildings)
    compared = blocked = 0
    for _ in range(400):
        a = np.array([rng.uniform(0, 100), rng.uniform(0, 100), 1.5])
        b = np.array([rng.uniform(0, 100), rng.uniform(0, 100), rng.uniform(5, 60)])
        los_sampled, inside = sampled_los(a, b, buildings, step=0.01)
        if 0 < inside < 5:  # clips a prism by centimetres: too close to call by sampling
            continue
        if any(sampled_los(p, p, buildings)[1] for p in (a, b)):
            continue  # an end inside a building is not a valid link
        assert cpp_los(vtopa_ns, model, a, b) == los_sampled, (a, b)
        compared += 1
        blocked += not los_sampled
    assert compared > 300 and 30 < blocked < compared - 30, "the sample must mix LoS and NLoS links"


def test_decision_cache_follows_a_moving_node(vtopa_ns):
    ns = vtopa_ns
    model = make_model(ns, [BOX])
    ue = ns.CreateObject("ConstantPositionMobilityModel")
    uav = ns.CreateObject("ConstantPositionMobilityModel")
    ue.SetPosition(ns.Vector(5, 17, 1.5))
    uav.SetPosition(ns.Vector(40, 17, 10))
    assert not model.IsLineOfSight(ue, uav)
    assert not model.IsLineOfSight(uav, ue)
    assert model.GetDecisionCount() == 1, "the second query must come from the cache"
    uav.SetPosition(ns.Vector(20, 17, 100))
    assert model.IsLineOfSight(ue, uav), "a node that moved must be decided again"
    assert model.GetDecisionCount() == 2


def test_scenario_los_flags_match_the_geometry(tmp_path):
    ues = {"in-notch": (50, 55, 1.5), "behind": (50, 30, 1.5), "open": (80, 80, 1.5), "west": (30, 50, 1.5)}
    sc = scene([U_SHAPE, BOX], ues)
    uav = (50, 62, 20)
    result = simulate(tmp_path, spec(sc, uav, {uid: 5.0 for uid in ues}, duration=1.2, warmup=1.0))
    flags = {u["id"]: u["los"] for u in result["ues"]}
    for uid, pos in ues.items():
        assert flags[uid] == sampled_los(pos, uav, sc["buildings"])[0], uid
    assert set(flags.values()) == {True, False}

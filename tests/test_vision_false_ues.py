"""No false UE (issue 15): a shadow's corner on a kerb, a sunlit patch in a
building's notch or an unextracted dark roof part must not become a car,
and no true car may be lost for it.

Two rendered scenes of the benchmark's families (raster renderer), each of
which reported false UEs before the fix: canyon 304 (a street in deep
shadow, no oblique view sees it: the top view alone decides) and
dark_roofs 306 (a notch of a U-shaped dark block, and a roof part the
footprints missed, where the obliques saw the ground hidden but no car's
roof).  Every reported UE must be a true one and every true one reported.
"""
from __future__ import annotations

import numpy as np
import pytest

from vision.detect import Detection
from vision.extract import extract
from vision.randomscene import family_case
from vision.render import RenderOptions, render_scene
from vision.score import UE_TOL_M
from vision.verify import heading, stands


def _ue_errors(family: str, seed: int, folder) -> tuple[list[float], list[float]]:
    """(distance of each reported UE to the nearest true one, and of each true
    UE to the nearest reported one), metres."""
    scene, opts = family_case(family, seed)
    render_scene(scene, folder, RenderOptions(**opts))
    ex = extract(folder)
    true = np.array([u["position"][:2] for u in scene["ues"]])
    got = np.array([u["position"][:2] for u in ex.scene["ues"]]).reshape(-1, 2)
    d = np.linalg.norm(got[:, None] - true[None], axis=2)
    return d.min(axis=1).tolist(), d.min(axis=0).tolist()


@pytest.mark.parametrize("family,seed", [("canyon", 304), ("dark_roofs", 306)])
def test_no_false_ue_and_no_car_lost(tmp_path, family, seed):
    false_d, miss_d = _ue_errors(family, seed, tmp_path / "set")
    assert all(e <= UE_TOL_M for e in false_d), f"false UEs: {false_d}"
    assert all(e <= UE_TOL_M for e in miss_d), f"missed UEs: {miss_d}"


def test_hidden_ground_without_a_roof_at_car_height_is_no_car():
    # the obliques see the ground behind it hidden and its side, but not a
    # roof at 1.5 m: something taller (dark_roofs 306's missed roof part)
    tall = {"top": 0.0, "hidden": 1.0, "side": 1.0, "ground": 0.73, "raised": 0.99}
    assert not stands(tall, appearance=0.95)
    # a true car's shares from the same scenes
    car = {"top": 0.7, "hidden": 0.96, "side": 0.96, "ground": 0.91, "beyond": 0.89,
           "raised": 0.87}
    assert stands(car, appearance=0.99)
    # ... but not where the top view sees no object on it (a shadow's edge)
    # and the obliques see a car's roof on little more than half of it
    assert not stands(car | {"top": 0.57, "hidden": 0.52}, appearance=0.32)
    # a grey car (second renderer) the top view hardly sees, whose roof the
    # obliques see at car height, stands
    assert stands({"top": 0.95, "hidden": 0.86, "side": 0.40, "ground": 0.94,
                   "raised": 0.27}, appearance=0.37)


def test_heading_follows_the_long_side_whichever_corner_comes_first():
    long_first = np.array([[0, 0], [22, 0], [22, 9], [0, 9]], float)
    short_first = np.roll(long_first, 1, axis=0)          # (0,9), (0,0), (22,0), (22,9)
    for corners in (long_first, short_first):
        d = Detection(corners.mean(axis=0), corners, 22.0, 9.0, 1.0)
        assert abs(np.sin(heading(d))) < 1e-9             # along x either way


def test_a_box_on_uniform_ground_that_hides_nothing_does_not_stand():
    # the second renderer's false boxes on shaded asphalt (development sets
    # mitsuba dark_roofs 100, low_sun 800/803): the ground is uniform, so the
    # obliques agree with the top view at car height as well as at the ground
    # (top ~ 1), but they see nothing hidden behind the box: half the
    # evidence, which is no car
    flat = {"top": 0.95, "hidden": 0.06, "side": 0.94, "ground": 0.74, "beyond": 1.0,
            "raised": 0.33}
    assert not stands(flat, appearance=0.34)
    assert not stands(flat | {"top": 0.83, "hidden": 0.18}, appearance=0.0)
    # a grey car the top view does not see, hiding a third of the band behind it
    assert stands({"top": 0.96, "hidden": 0.33, "side": 0.67, "ground": 0.99, "beyond": 0.99,
                   "raised": 0.35}, appearance=0.0)


def _roof_scene(car_lab, gap_lab=None):
    """A 200 x 200 px Lab image (0.2 m/px): a roof (mask) left of x = 100 in one colour,
    ground elsewhere, and a car box centred 1.6 m right of the roof's edge."""
    from vision.detect import _corners
    roof_lab, ground_lab = np.array([70.0, 8.0, 12.0]), np.array([40.0, 0.0, 0.0])
    lab = np.tile(ground_lab, (200, 200, 1)).astype(np.float32)
    buildings = np.zeros((200, 200), np.uint8)
    buildings[:, :100] = 1
    lab[:, :100] = roof_lab
    c = np.array([100 + 1.6 / 0.2, 100.0])
    corners = _corners(c, np.pi / 2, 4.4 / 0.2, 1.8 / 0.2)
    x0 = int(corners[:, 0].min())
    lab[:, 100:x0] = roof_lab if gap_lab is None else gap_lab
    lab[int(corners[:, 1].min()):int(corners[:, 1].max()), x0:int(corners[:, 0].max())] = car_lab
    return lab, buildings, Detection(c, corners, 4.4 / 0.2, 1.8 / 0.2, 0.9)


def test_a_roof_part_outside_the_outline_is_no_car():
    from vision.detect import _roof_continues
    roof = np.array([70.0, 8.0, 12.0])
    # the roof's colour from the outline to the box and on it: a roof part
    lab, b, d = _roof_scene(roof + 1.0)
    assert _roof_continues(lab, b, d, 0.2)
    # a car of another colour beside the roof (the strip between is roof-coloured
    # paving): a car
    lab, b, d = _roof_scene(np.array([30.0, 20.0, -20.0]))
    assert not _roof_continues(lab, b, d, 0.2)
    # a car of the roof's colour with the street between them: a car
    lab, b, d = _roof_scene(roof, gap_lab=np.array([40.0, 0.0, 0.0]))
    assert not _roof_continues(lab, b, d, 0.2)
    # far from any roof: not asked
    lab, b, d = _roof_scene(roof)
    b[:] = 0
    assert not _roof_continues(lab, b, d, 0.2)


def test_a_box_on_the_sidewalk_strip_along_a_wall_does_not_stand():
    # the second renderer's false boxes on the light sidewalk strip along a
    # wall or at a roof's corner (development sets Mitsuba low sun 902, 903):
    # the wall hides the ground past the band behind them, or the views see
    # the roof at car height on little more than half of them and the top
    # view sees an object on under half
    strip = {"top": 0.59, "hidden": 0.59, "side": 0.93, "ground": 1.0, "beyond": 0.45,
             "raised": 0.25}
    assert not stands(strip, appearance=0.67)                    # beyond 0.45 < 0.55
    assert stands(strip | {"top": 0.75, "beyond": 0.66}, appearance=0.67)
    corner = {"top": 0.54, "hidden": 1.0, "side": 0.33, "ground": 0.83, "raised": 0.39}
    assert not stands(corner, appearance=0.42)                   # appearance < 0.5
    assert stands(corner, appearance=0.58)
    shaded = {"top": 0.68, "hidden": 0.78, "side": 0.53, "ground": 1.0, "raised": 0.22}
    assert not stands(shaded, appearance=0.26)                   # top < 0.73
    # the grey cars the top view hardly sees have their roof seen on 0.75 and up
    assert stands(shaded | {"top": 0.75}, appearance=0.05)


def test_canyon_paving_strip_at_a_wall_is_no_car(tmp_path):
    """Raster canyon 504: the sunlit paving strip at a block's wall gave two
    false UEs, one no view sees (a thin blob of the strip's edge, 1.2 m
    wide) and one that a single view judged flat (raised share 0.0).  The
    two cars still missed there are black cars at walls, as before."""
    false_d, miss_d = _ue_errors("canyon", 504, tmp_path / "set")
    assert all(e <= UE_TOL_M for e in false_d), f"false UEs: {false_d}"
    assert sum(e > UE_TOL_M for e in miss_d) <= 2, f"missed UEs: {miss_d}"


def test_a_box_the_views_see_as_flat_as_the_ground_is_no_car():
    # raster canyon 504's box on the paving strip: one view, its top agrees
    # at car height on 0.74 and the top view calls 0.65 of it object, but
    # nothing about it is raised (the strip matches at every height)
    flat = {"top": 0.74, "side": 0.94, "ground": 1.0, "raised": 0.0}
    assert not stands(flat, appearance=0.65)
    # true cars with the least lift on 55 development sets stand
    for top, raised, app in ((0.852, 0.079, 0.818), (0.918, 0.028, 0.783),
                             (0.944, 0.004, 0.801), (0.841, 0.113, 0.824)):
        assert stands({"top": top, "side": 0.9, "ground": 0.95, "raised": raised},
                      appearance=app)


def test_a_blob_narrower_than_any_car_fills_nothing():
    """``detect._refine``: a car-long blob narrower than any car (a kerb, the
    edge of a wall's paving strip, with gaps or not) has fill 0, so a box no
    view judges cannot stand on it; a car-shaped blob, and a short piece of
    a car, keep theirs."""
    from vision.detect import _corners, _refine
    gsd = 0.2
    L, W = 4.4 / gsd, 1.8 / gsd

    def fill_of(length_m, width_m, gap_at=None):
        e = np.zeros((100, 100), np.uint8)
        x0, y0 = 50 - int(length_m / gsd / 2), 50 - int(width_m / gsd / 2)
        e[y0:y0 + int(width_m / gsd), x0:x0 + int(length_m / gsd)] = 1
        if gap_at is not None:            # a break gap_at metres in from one end
            e[:, x0 + int(gap_at / gsd)] = 0
        c = np.array([50.0, 50.0])
        d = Detection(c, _corners(c, 0.0, L, W), L, W, 1.0)
        return _refine(d, e, gsd).fill

    # the strip through the box and past it, and broken 1 m from its end
    # (its largest piece 5 m long: the old test, longer than any car, missed it)
    assert fill_of(8.0, 1.2) == 0.0 and fill_of(6.0, 1.2, gap_at=1.0) == 0.0
    assert fill_of(4.4, 1.8) > 0.58 and fill_of(1.8, 1.6) > 0.58

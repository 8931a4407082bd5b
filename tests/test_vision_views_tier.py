"""Cars that only the oblique views see: a car against a wall in its shade.

Beside a wall in a building's shadow, a grey car's colour can match the
shaded asphalt once the shadow is divided out, and a black car's patch
joins the wall's shadow, so neither object map of the top view holds it
(on 61 Mitsuba development sets, 32 of the 58 missed UEs).  The views that
see it still see it stand, so the detector also offers the peaks of the
views-only car model on the ground (``VehicleCheck.views_candidates``),
judged like dark patches and kept only if the views see the box off the
ground (``VIEWS_RAISED_MIN``).
"""
from __future__ import annotations

import numpy as np
import pytest

from vision.verify import stands, stands_by_views
from visionkit import extracted_family


def _found(ex: dict, xy, within_m: float = 1.0) -> bool:
    return any(np.hypot(u["position"][0] - xy[0], u["position"][1] - xy[1]) < within_m
               for u in ex["ues"])


@pytest.mark.parametrize("family, seed", [("shadow_cars", 500), ("street_trees", 611)])
def test_a_paving_strip_in_a_walls_shade_is_no_car(tmp_path, monkeypatch, family, seed):
    """Raster: along a wall in the shade, the views-only model peaks on the
    paving strip (its edge passes for the band a car hides); the views-only
    tier must add no false UE there.  Cars in shadow 500: the views see
    nothing there off the ground (raised share 0.02-0.04; without that gate
    two false UEs here, two on seed 501).  Trees over streets 611: boxes on
    the strip stood on "black paint", the strip being as dark as the wall's
    shadow, or on its edge passing for the band (hidden share 0.39); black
    paint is no evidence where the top view saw no object, and the band of
    a box the views alone found must be hidden on VIEWS_HIDDEN_MIN."""
    from vision import verify
    from vision.extract import extract
    from vision.randomscene import family_case
    from vision.render import RenderOptions, render_scene
    from vision.score import score
    scene, opts = family_case(family, seed)
    render_scene(scene, tmp_path / "views", RenderOptions(**opts))
    with_tier = score(extract(tmp_path / "views").scene, scene)
    monkeypatch.setattr(verify, "VIEWS_PEAK_MIN", float("inf"))      # no views-only candidates
    without = score(extract(tmp_path / "views").scene, scene)
    before = [u["position"] for u in without.false_ues]
    added = [u["position"] for u in with_tier.false_ues
             if not any(np.hypot(p[0] - u["position"][0], p[1] - u["position"][1]) < 1.0
                        for p in before)]
    assert added == [], (added, before)
    assert with_tier.ue_recall >= without.ue_recall


@pytest.mark.parametrize("family, seed, ue", [
    ("shadow_cars", 604, "UE8"),   # black, 1.4 m from the wall: its patch joins the shadow
    ("shadow_cars", 600, "UE5"),   # seen only from the street: no view sees its band
])
def test_mitsuba_car_in_a_walls_shadow_is_found(tmp_path, family, seed, ue):
    """Mitsuba cars in shadow: cars against a wall inside the building's
    shadow, which neither object map of the top view holds; two oblique
    views see each.  The second stands on its lift alone (``stands_by_views``):
    the views see its top at car height and its box off the ground."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 not installed (./setup.sh --with-mitsuba)")
    scene, ex, s = extracted_family(tmp_path / "views", family, seed, "mitsuba")
    car = next(u["position"][:2] for u in scene["ues"] if u["id"] == ue)
    assert _found(ex, car), car
    assert s.ue_precision == 1.0


def test_a_views_only_box_stands_on_its_lift_only_where_no_view_sees_its_band():
    car = {"top": 0.97, "side": 0.5, "ground": 0.99, "raised": 0.21}     # lift 0.18
    assert stands_by_views(car) and not stands(car, appearance=0.0)
    assert not stands_by_views({**car, "raised": 0.1})                     # a flat strip: 0.07
    assert not stands_by_views({**car, "hidden": 0.2})                     # the band decides
    assert not stands_by_views({**car, "beyond": 0.3})                     # a wall hides more
    assert not stands_by_views({**car, "top": 0.6, "raised": 0.6})         # not a car's top

"""Multi-view evidence for vehicles: per-view agreement maps, the box fit, the scale.

One small rendered scene (an L-shaped building casting a long shadow, two
cars) with the renderer's exact car boxes as the truth.
"""
from __future__ import annotations

import numpy as np
import pytest

from vision.camera import OrthoCamera
from vision.carfit import CarFitter
from vision.detect import Detection, _corners
from vision.offground import crown_prisms, hidden_ground, view_maps
from vision.render import RenderOptions, build_world, render_scene
from vision.scale import Scale, scale_from_fits
from vision.scene_io import load_truth
from vision.shadows import prism_shadow, shadow_step
from vision.testscenes import small_scene
from vision.verify import stands
from vision.views import read_views

SUN = (200.0, 40.0)          # azimuth, elevation (deg): the shadow falls towards +x, +y


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """(images, top camera, oblique cameras, ViewMaps, truth scene, world)."""
    truth = small_scene()
    opt = RenderOptions(seed=5, trees=0, sun_azimuth_deg=SUN[0], sun_elevation_deg=SUN[1])
    folder = tmp_path_factory.mktemp("carfit") / "set"
    render_scene(truth, folder, opt)
    images = read_views(folder)
    top = images.top
    h, w = top.image.shape[:2]
    cam = OrthoCamera(top.azimuth_deg, 90.0, top.gsd_m, top.look_at, w, h)
    cams = [v.camera(top.gsd_m, top.look_at) for v in images.obliques]
    prisms = [(np.array(b["bottom_corners"])[:, :2], b["top_corners"][0][2])
              for b in truth["buildings"]]
    maps = view_maps(top.image, cam, [v.image for v in images.obliques], cams, prisms)
    world = build_world(load_truth(truth), opt)
    return images, cam, cams, maps, truth, world


def _mask(cam, polys):
    a = cam.plane_to_image(0.0)
    import cv2
    m = np.zeros((cam.height, cam.width), np.uint8)
    for p in polys:
        uv = np.asarray(p) @ a[:, :2].T + a[:, 2]
        cv2.fillPoly(m, [np.round((uv - 0.5) * 16).astype(np.int32)], 1, shift=4)
    return m > 0


def _cars(world):
    return [b for b in world.boxes if b.kind == "car"]


def _car_px(cam, car):
    """(centre px, heading rad, length px, width px) of a rendered car."""
    a = cam.plane_to_image(0.0)
    c = car.centre @ a[:, :2].T + a[:, 2]
    ax = car.axis @ a[:, :2].T
    return c, float(np.arctan2(ax[1], ax[0])), car.length / cam.gsd_m, car.width / cam.gsd_m


def test_views_agree_on_sunlit_and_shaded_ground_and_not_on_cars(scene):
    import cv2
    images, cam, cams, maps, truth, world = scene
    fp = np.array(truth["buildings"][0]["bottom_corners"])[:, :2]
    height = truth["buildings"][0]["top_corners"][0][2]
    cars = _mask(cam, [c.corners for c in _cars(world)])
    near = cv2.dilate(cars.astype(np.uint8), np.ones((31, 31), np.uint8)) > 0
    shadow = _mask(cam, prism_shadow(fp, 0.0, height, 0.0, shadow_step(*SUN))) & ~_mask(cam, [fp])
    shadow = cv2.erode(shadow.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    off = maps.off_ground()
    seen = maps.seen > 0
    open_ground = seen & ~near & ~shadow & ~_mask(cam, [fp])
    assert shadow[seen].sum() > 200                       # the test sees a real shadow
    assert np.median(off[seen & shadow & ~near]) < 3.0    # a shadow is on the ground
    assert np.median(off[open_ground]) < 3.0
    inner = cv2.erode(cars.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    assert np.percentile(off[inner & seen], 75) > 6.0     # a car is not


def test_ground_hidden_by_a_prism_lies_behind_it_from_the_camera():
    cam_top = OrthoCamera(-90.0, 90.0, 0.2, (20.0, 20.0, 0.0), 200, 200)
    obl = OrthoCamera(0.0, 45.0, 0.2, (20.0, 20.0, 0.0), 400, 400)      # looks towards +x
    fp = np.array([[10.0, 10.0], [16.0, 10.0], [16.0, 30.0], [10.0, 30.0]])
    hidden = hidden_ground(cam_top, obl, [(fp, 8.0)])
    at = lambda x, y: hidden[int(y / 0.2), int(x / 0.2)]
    assert at(13.0, 20.0)                 # the footprint itself
    assert at(16.0 + 7.0, 20.0)           # up to h / tan(e) = 8 m beyond the far wall
    assert not at(16.0 + 9.5, 20.0)
    assert not at(8.0, 20.0)              # the near side is seen


def test_the_fit_puts_the_box_on_the_car_from_a_poor_start(scene):
    images, cam, cams, maps, truth, world = scene
    fitter = CarFitter(maps, cam.gsd_m)
    for car in _cars(world):
        c, t, L, W = _car_px(cam, car)
        f = fitter.fit(c + np.array([4.0, -3.0]), t + np.radians(40))
        assert f.views >= 1
        assert np.linalg.norm(f.centre - c) * cam.gsd_m < 0.35
        turn = (f.angle - t + np.pi / 2) % np.pi - np.pi / 2
        assert abs(np.degrees(turn)) < 8
        assert abs(f.length_px - L) * cam.gsd_m < 0.6
        shares = fitter.shares(f.centre, f.angle, f.length_px, f.width_px, f.used)
        assert stands(shares, appearance=1.0), shares



def _deep_shadow_pixel(cam, truth, world, maps) -> tuple[int, int]:
    """(x, y) of the point deepest inside the first building's ground shadow and
    farthest from every car, among pixels two views or more see."""
    import cv2
    fp = np.array(truth["buildings"][0]["bottom_corners"])[:, :2]
    height = truth["buildings"][0]["top_corners"][0][2]
    shadow = _mask(cam, prism_shadow(fp, 0.0, height, 0.0, shadow_step(*SUN))) & ~_mask(cam, [fp])
    far = cv2.distanceTransform((~_mask(cam, [c.corners for c in _cars(world)])).astype(np.uint8),
                                cv2.DIST_L2, 5)
    deep = cv2.distanceTransform(shadow.astype(np.uint8), cv2.DIST_L2, 5)
    y, x = np.unravel_index(np.argmax(np.minimum(far, deep) * (maps.seen > 1)), shadow.shape)
    return x, y


def test_open_ground_and_a_shadow_do_not_stand_like_a_car(scene):
    images, cam, cams, maps, truth, world = scene
    fitter = CarFitter(maps, cam.gsd_m)
    x, y = _deep_shadow_pixel(cam, truth, world, maps)
    a = cam.plane_to_image(0.0)
    street = np.array([5.0, 35.0]) @ a[:, :2].T + a[:, 2]
    for c in (street, np.array([x + 0.5, y + 0.5])):     # open street; deep in the shadow
        for t in (0.0, 0.8, 1.6):
            shares = fitter.shares(c, t, 22.0, 9.0)
            assert shares and not stands(shares, appearance=1.0), (c, t, shares)


def test_a_flat_lawn_is_no_crown_but_a_raised_green_blob_is():
    cam = OrthoCamera(-90.0, 90.0, 0.2, (10.0, 10.0, 0.0), 100, 100)
    img = np.full((100, 100, 3), 90, np.uint8)
    img[10:40, 10:40] = (40, 120, 30)                     # lawn
    img[60:90, 60:90] = (40, 120, 30)                     # crown
    elev = np.zeros((100, 100), np.float32)
    elev[60:90, 60:90] = 6.0
    prisms = crown_prisms(img, cam, elev)
    assert len(prisms) == 1
    poly, h = prisms[0]
    assert h == pytest.approx(6.0) and poly[:, 0].min() > 11.0


def test_scale_from_fitted_lengths_is_a_median_and_needs_three_cars():
    first = Scale(0.21, "vehicles", 5, 0.05, "blob sizes")
    det = lambda L, views=2: Detection(np.zeros(2), np.zeros((4, 2)), L, 9.0, 0.9, views=views)
    fitted = scale_from_fits([det(23.0), det(22.0), det(23.0), det(60.0), det(10.0, 0)], first)
    assert fitted.method == "fitted lengths" and fitted.vehicles_used == 4
    assert fitted.gsd_m == pytest.approx(4.4 / 22.0)      # median 23 px, less the 1 px of blur
    assert scale_from_fits([det(23.0), det(22.0), det(30.0, 0)], first) is first


def test_a_highlight_in_one_view_leaves_the_roof_agreeing(scene):
    """Glossy paint mirrors the sun into one oblique view (the second
    renderer's cars): that view's roof turns white where the top view's does
    not.  The ``top`` share leaves the worst view out, so it hardly moves and
    the car still stands; painted into every view, it is no car's roof."""
    import cv2
    images, cam, cams, maps, truth, world = scene
    obl = [v.image for v in images.obliques]
    prisms = [(np.array(b["bottom_corners"])[:, :2], b["top_corners"][0][2])
              for b in truth["buildings"]]
    for car in _cars(world):
        c, t, L, W = _car_px(cam, car)
        judged = list(CarFitter(maps, cam.gsd_m).terms(c, t, L, W, None, 0.1))
        assert len(judged) >= 2
        roof = np.column_stack([car.corners, np.full(4, car.z1)])

        def painted(views):
            imgs = [o.copy() for o in obl]
            for k in views:
                uv = cams[k].project(roof)
                cv2.fillPoly(imgs[k], [np.round((uv - 0.5) * 16).astype(np.int32)],
                             (250, 250, 250), shift=4)
            m = view_maps(images.top.image, cam, imgs, cams, prisms)
            return CarFitter(m, cam.gsd_m).shares(c, t, L, W)

        clean, one = painted([]), painted(judged[:1])
        assert one["top"] > clean["top"] - 0.1, (clean, one)
        assert stands(one, appearance=1.0), one
        assert painted(judged)["top"] < 0.5


def test_a_blurred_green_car_is_no_crown_but_a_crown_is():
    """A green car, widened in the top view by blur and the green light its
    paint bounces onto the asphalt (2.6 m), is no vegetation; a 4 m crown is."""
    import cv2
    from vision.detect import green_areas
    img = np.full((120, 120, 3), 110, np.uint8)
    img[20:33, 20:44] = (70, 110, 70)                     # the halo: 2.6 m x 4.8 m
    img[22:31, 21:43] = (25, 90, 45)                      # the car: 1.8 m x 4.4 m
    cv2.circle(img, (85, 85), 10, (40, 110, 30), -1)      # a crown, 4.2 m across
    green = green_areas(img, 0.2)
    assert not green[15:40, 15:50].any()
    assert green[85, 85] and green[80:90, 80:90].mean() > 0.9


def test_a_strip_along_a_wall_fills_no_car_box():
    """A sunlit strip 1 m wide at a wall's foot, running on past both ends of
    the box, is not a solid car-shaped blob; a car-sized blob is."""
    from vision.detect import TOP_ALONE_FILL, _corners, _refine
    e = np.zeros((100, 100), np.float32)
    e[10:90, 40:45] = 1.0                                 # 16 m x 1 m strip
    e[40:49, 70:92] = 1.0                                 # 4.4 m x 1.8 m car
    box = lambda c: Detection(np.array(c, float), _corners(np.array(c, float), np.pi / 2, 22, 9),
                              22.0, 9.0, 0.5)
    assert _refine(box([42.5, 50.0]), e, 0.2).fill < TOP_ALONE_FILL
    car = Detection(np.array([81.0, 44.5]), _corners(np.array([81.0, 44.5]), 0.0, 22, 9),
                    22.0, 9.0, 0.5)
    assert _refine(car, e, 0.2).fill > 0.9


def test_the_dark_patch_screen_passes_cars_and_not_a_shadow(scene):
    """``VehicleCheck.screened``: the cheap look before a dark patch is fitted."""
    from vision.verify import VehicleCheck
    images, cam, cams, maps, truth, world = scene
    prisms = [(np.array(b["bottom_corners"])[:, :2], b["top_corners"][0][2])
              for b in truth["buildings"]]
    check = VehicleCheck(images.top.image, cam, [v.image for v in images.obliques], cams,
                         prisms, maps)
    box = lambda c, t, L, W: Detection(np.asarray(c, float), _corners(np.asarray(c, float), t, L, W),
                                       L, W, 0.5)
    for car in _cars(world):
        assert check.screened(box(*_car_px(cam, car)))
    x, y = _deep_shadow_pixel(cam, truth, world, maps)
    for t in (0.0, 0.8, 1.6):
        assert not check.screened(box((x + 0.5, y + 0.5), t, 22.0, 9.0))


def test_in_shade_a_dark_cars_small_contrast_hides_the_ground():
    """A black car in a shadow: the obliques see its body where the top view
    sees the shaded asphalt behind it, two dark things 5 Delta E apart (the
    ground agrees to 1.5).  Judged with the top view's shade
    (``carfit.shade_scale``), that band is hidden ground; in the sun, or
    without the top view, the same 5 Delta E is hardly a disagreement, and
    the agreeing ground around the box stays agreeing either way."""
    import cv2
    from vision.carfit import box_corners
    from vision.offground import ViewMaps
    g, h = 0.2, 1.5
    size = (120, 120)
    c, t, L, W = np.array([60.0, 60.0]), 0.0, 22.0, 9.0
    sweep = np.array([5.3, 5.3]) / h                      # 45 deg, away from the camera
    ground = np.full(size, 1.5, np.float32)
    corners = box_corners(c, t, L, W)
    band = np.zeros(size, np.uint8)
    cv2.fillConvexPoly(band, cv2.convexHull(np.round(
        np.vstack([corners, corners + sweep * h]) - 0.5).astype(np.int32)), 1)
    ground[band > 0] = 5.0
    maps = ViewMaps([ground], [np.full(size, 1.5, np.float32)], [np.ones(size, bool)],
                    [sweep], h)
    shaded = np.full(size + (3,), 50, np.uint8)            # L* about 21: in shadow
    sunlit = np.full(size + (3,), 130, np.uint8)           # L* about 54
    plain = CarFitter(maps, g).shares(c, t, L, W)
    dark = CarFitter(maps, g, shaded).shares(c, t, L, W)
    lit = CarFitter(maps, g, sunlit).shares(c, t, L, W)
    assert plain["hidden"] < 0.2 and lit["hidden"] == pytest.approx(plain["hidden"])
    assert dark["hidden"] > 0.4
    assert min(dark["ground"], plain["ground"]) > 0.95


def test_the_views_only_score_map_peaks_on_the_cars(scene):
    """``CarFitter.score_map``: the matched-filter form of the fit's model (as
    its local starts use it) for a typical box centred on each pixel, from
    the views alone: on a car it is the fit's score there, and it peaks on
    the cars, not deep in the shadow."""
    images, cam, cams, maps, truth, world = scene
    fitter = CarFitter(maps, cam.gsd_m)
    heads = np.radians(np.arange(0.0, 180.0, 22.5))
    best, arg = fitter.score_map(heads)
    assert best.shape == maps.seen.shape and arg.shape == best.shape
    L, W = fitter.typical
    x, y = _deep_shadow_pixel(cam, truth, world, maps)
    r = int(1.0 / cam.gsd_m)
    for car in _cars(world):
        c, t, *_ = _car_px(cam, car)
        k = int(np.argmin(np.abs((heads - t + np.pi / 2) % np.pi - np.pi / 2)))
        dense = fitter.score_map(heads[k:k + 1])[0][int(c[1]), int(c[0])]
        assert abs(dense - fitter.score(c, heads[k], L, W)[0]) < 0.06
        iy, ix = int(c[1]), int(c[0])
        assert best[iy - r:iy + r + 1, ix - r:ix + r + 1].max() > best[y, x] + 0.15

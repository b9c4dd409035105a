"""Rendering: the runway paint lands where the geometry says, disturbances do what they say."""

import numpy as np

from specmon.sim.camera import Camera, Disturbances, Pose
from specmon.sim.camera import markings as mk

from vision_fixtures import karb, scene

POSE = Pose(x=120.0, y=0.0, h=11.0, theta=1.0)


def _at(img, cam, pts):
    px, _ = cam.project(POSE, np.asarray(pts, float))
    return np.array([img[int(round(v)), int(round(u))] for u, v in px], float)


def test_markings_to_scale_and_in_place():
    geom = mk.RunwayGeometry.of(karb())
    assert (geom.length_m, geom.width_m) == (karb().length_m, karb().width_m)
    stripes = mk._threshold_stripes(geom.width_m)
    assert len(stripes) == 6  # 75 ft runway: six threshold stripes (ICAO Annex 14, 23 m)
    assert max(e for _, e in stripes) <= geom.width_m / 2 - 3.0 + 1e-9
    assert mk.aiming_point(geom.length_m)[0] == 250.0  # LDA 800-1200 m
    cam = Camera()
    img = scene().render(cam, POSE)
    centres = [[21.0, (e0 + e1) / 2, 0] for e0, e1 in stripes]  # middle of each threshold stripe
    gaps = [[21.0, (stripes[i][1] + stripes[i + 1][0]) / 2, 0] for i in range(len(stripes) - 1)
            if stripes[i + 1][0] - stripes[i][1] > 1.0]
    assert _at(img, cam, centres).min() > 170
    assert _at(img, cam, gaps).max() < 130
    ap_start, ap_len, ap_w, ap_gap = mk.aiming_point(geom.length_m)
    aim = [[ap_start + ap_len / 2, s * (ap_gap / 2 + ap_w / 2), 0] for s in (-1, 1)]
    assert _at(img, cam, aim).min() > 150
    grass = [[200.0, 40.0, 0], [200.0, -40.0, 0]]
    assert np.all(np.abs(_at(img, cam, grass) - 105) < 40)


def test_runway_out_of_view_renders_no_runway():
    cam = Camera()
    away = Pose(x=300.0, y=0.0, h=20.0, psi=120.0)
    assert scene().runway_polygon(cam, away) is None or \
        not _in_image(scene().runway_polygon(cam, away), cam)


def _in_image(poly, cam):
    w, h = cam.size
    return np.any((poly[:, 0] >= 0) & (poly[:, 0] < w) & (poly[:, 1] >= 0) & (poly[:, 1] < h))


def test_disturbances():
    cam, sc = Camera(), scene()
    clean = sc.render(cam, POSE).astype(float)
    bright = sc.render(cam, POSE, Disturbances(brightness=30)).astype(float)
    assert 25 < (bright - clean).mean() < 31
    low = sc.render(cam, POSE, Disturbances(contrast=0.5)).astype(float)
    assert low.std() < 0.6 * clean.std()
    noisy = sc.render(cam, POSE, Disturbances(noise_std=8), np.random.default_rng(3)).astype(float)
    assert 6.5 < (noisy - clean).std() < 9.5
    blurred = sc.render(cam, POSE, Disturbances(blur_px=2)).astype(float)
    assert np.abs(np.diff(blurred, axis=1)).mean() < 0.7 * np.abs(np.diff(clean, axis=1)).mean()
    glare = sc.render(cam, POSE, Disturbances(glare=80, glare_xy=(0.5, 0.5))).astype(float)
    assert glare[240, 320] - clean[240, 320] > 60
    # fog: paint and asphalt converge towards the fog's grey
    geom = mk.RunwayGeometry.of(karb())
    e0, e1 = mk._threshold_stripes(geom.width_m)[0]
    pts = [[21.0, (e0 + e1) / 2, 0], [21.0, e0 - 2.5, 0]]
    foggy = sc.render(cam, POSE, Disturbances(visibility_m=300)).astype(float)
    c_clean = np.ptp(_at(clean, cam, pts))
    c_fog = np.ptp(_at(foggy, cam, pts))
    assert c_fog < 0.75 * c_clean


def test_rendering_is_deterministic():
    cam, sc = Camera(), scene()
    d = Disturbances(noise_std=5)
    a = sc.render(cam, POSE, d, np.random.default_rng(7))
    b = sc.render(cam, POSE, d, np.random.default_rng(7))
    c = sc.render(cam, POSE, d, np.random.default_rng(8))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_a_region_is_the_same_crop_of_the_whole_frame():
    # a view renders only what is read; each pixel depends on the frame and its position alone
    # (warpPerspective's fixed-point sampling of a shifted map may move a pixel by one grey level)
    cam, sc = Camera(), scene()
    d = Disturbances(noise_std=6, blur_px=1.5, glare=60, contrast=0.8, brightness=5, visibility_m=4000)
    for pose, dist in ((POSE, Disturbances()), (Pose(x=650.0, y=4.0, h=38.0, phi=3.0, theta=2.0, psi=-2.0), d)):
        view = sc.view(cam, pose, dist, np.random.default_rng(1))
        full = view.full().astype(int)
        for x0, y0, x1, y1 in ((250, 150, 400, 260), (0, 0, 640, 90), (600, 420, 640, 480), (3, 200, 9, 480)):
            crop = view.region((x0, y0, x1, y1)).astype(int)
            assert crop.shape == (y1 - y0, x1 - x0)
            diff = np.abs(crop - full[y0:y1, x0:x1])
            assert diff.max() <= 1 and (diff > 0).mean() < 0.005
        assert np.array_equal(view.region((250, 150, 400, 260)), view.region((250, 150, 400, 260)))


def test_a_region_resampled_is_the_crop_resized():
    import cv2

    cam, sc = Camera(), scene()
    view = sc.view(cam, POSE)
    full = view.full()
    for scale, interp in ((0.5, cv2.INTER_AREA), (2.0, cv2.INTER_LINEAR)):
        want = cv2.resize(full[150:260, 250:400], None, fx=scale, fy=scale, interpolation=interp).astype(int)
        got = view.region((250, 150, 400, 260), scale).astype(int)
        assert got.shape == want.shape and np.abs(got - want).max() <= 1


def test_sensor_noise_is_new_in_every_frame():
    cam, sc = Camera(), scene()
    rng = np.random.default_rng(4)
    d = Disturbances(noise_std=8)
    clean = sc.render(cam, POSE).astype(float)
    a = sc.view(cam, POSE, d, rng).full() - clean
    b = sc.view(cam, POSE, d, rng).full() - clean
    assert 6.5 < a.std() < 9.5 and 6.5 < b.std() < 9.5
    assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < 0.05  # uncorrelated from frame to frame

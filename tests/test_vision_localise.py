"""Rough localisation: where the estimator looks for the runway without a warm start."""

import numpy as np

from specmon.sim.camera import Camera
from specmon.sim.camera.scene import visible_polygon
from specmon.sim.vision.estimator import EstimatorConfig, VisionEstimator
from specmon.sim.vision.localise import PredictedLocaliser

from vision_fixtures import perturbed, scene, small_stack


def _area(roi):
    return (roi[2] - roi[0]) * (roi[3] - roi[1])


def _contains(roi, poly):
    return bool(np.all(poly.min(axis=0) >= roi[:2]) and np.all(poly.max(axis=0) <= roi[2:]))


def _overlaps(roi, poly):
    return bool(np.all(poly.max(axis=0) > roi[:2]) and np.all(poly.min(axis=0) < roi[2:]))


def test_the_region_from_a_prior_pose_holds_the_runway_and_is_smaller_than_the_cold_one():
    stack, cam, sc = small_stack(), Camera(), scene()
    for x, t in ((300.0, 3.0), (250.0, 9.0), (120.0, 5.0)):
        pose = perturbed(x, t)
        view = sc.view(cam, pose)
        ref = stack[max(0, stack.nearest(x) - 1)]
        # a hand-over prior as the instruments give it: the AHRS 1° off in yaw, 0.5° in pitch
        # and roll, the GNSS 2 m off, the barometer 1.5 m
        prior = pose.with_(x=x + 2.0, y=pose.y - 2.0, h=pose.h + 1.5, phi=pose.phi + 0.5,
                           theta=pose.theta - 0.5, psi=pose.psi + 1.0)
        loc = PredictedLocaliser()
        cold = loc.locate(view, ref, None)
        predicted = loc.locate(view, ref, None, (cam.ground_homography(prior), 30.0))
        truth = visible_polygon(cam, pose, ref.region_w)
        assert _contains(predicted, truth), (x, predicted, truth)
        assert _area(predicted) < 0.6 * _area(cold), (x, predicted, cold)


def test_the_region_from_a_pose_expected_is_never_larger_than_the_cold_one():
    # the estimator searches where a track of refused poses puts the runway; a false pose
    # can put it at any size: bench_vision's fixed frames had cold frames searched over the
    # whole image at the far enlargement of 3 (1.4-2.3 s a frame)
    stack, cam, sc = small_stack(), Camera(), scene()
    pose = perturbed(300.0, 3.0)
    ref = stack[max(0, stack.nearest(pose.x) - 1)]
    view = sc.view(cam, pose)
    loc = PredictedLocaliser()
    cold = loc.locate(view, ref, None)
    cw, ch = cold[2] - cold[0], cold[3] - cold[1]
    # a false pose 20 m from the threshold: its runway spans the image
    close = pose.with_(x=20.0, h=2.0)
    unbounded = visible_polygon(cam, close, ref.region_w)
    assert np.ptp(unbounded, axis=0)[0] > 1.5 * cw
    near = loc.locate(view, ref, None, (cam.ground_homography(close), 10.0))
    assert near is not None
    assert near[2] - near[0] <= cw and near[3] - near[1] <= ch, (near, cold)
    # ... about the centre of the region that pose gives (within the image)
    def uncut(poly, px):
        m = max(loc.margin_px, ref.margin_px) + px
        lo = np.maximum(np.floor(poly.min(axis=0) - m), 0)
        hi = np.minimum(np.ceil(poly.max(axis=0) + m), cam.size)
        return lo, hi
    lo, hi = uncut(unbounded, 10.0)
    got_centre = np.array([near[0] + near[2], near[1] + near[3]]) / 2.0
    assert np.all(np.abs(got_centre - (lo + hi) / 2.0) <= 1.0), (near, lo, hi)
    # a region the size of the runway expected is left as it is
    prior = pose.with_(x=pose.x + 2.0, psi=pose.psi + 1.0)
    lo, hi = uncut(visible_polygon(cam, prior, ref.region_w), 30.0)
    got = loc.locate(view, ref, None, (cam.ground_homography(prior), 30.0))
    assert got == (*lo.astype(int), *hi.astype(int)), (got, lo, hi)


def test_the_first_frame_after_the_hand_over_gives_a_pose_from_an_instruments_prior():
    stack, cam, sc = small_stack(), Camera(), scene()
    pose = perturbed(300.0, 3.0)
    prior = pose.with_(x=302.0, y=pose.y - 2.0, h=pose.h + 1.5, theta=pose.theta - 0.5, psi=pose.psi + 1.0)
    est = VisionEstimator(stack, cam)
    est.reset(prior=prior)
    e = est.process(sc.view(cam, pose), 0.0, None, x_hint=prior.x)
    assert e.valid, e.reason
    assert abs(e.pose.x - pose.x) < 5.0 and abs(e.pose.y - pose.y) < 0.5 and abs(e.pose.psi - pose.psi) < 0.2


def test_a_wrong_prior_is_given_up_for_the_widened_search():
    # Table 3's nominal run with seed 3: a false registration drifted the last good pose
    # 39 m low, the runway was never where that pose put it, and the estimate never came back
    stack, cam, sc = small_stack(), Camera(), scene()
    truth = [perturbed(300.0 - 1.7 * i, 3.0 + i / 30.0) for i in range(40)]
    # a prior as wrong (here 12° in yaw): the region it predicts misses the runway
    wrong = truth[0].with_(psi=truth[0].psi + 12.0)
    ref = stack[max(0, stack.nearest(truth[0].x) - 1)]
    missed = PredictedLocaliser().locate(sc.view(cam, truth[0]), ref, None, (cam.ground_homography(wrong), EstimatorConfig().prior_px[0]))
    runway = visible_polygon(cam, truth[0], ref.region_w)
    assert missed is None or not _overlaps(missed, runway), (missed, runway)

    def first_good(est):
        est.reset(prior=wrong)
        for i, pose in enumerate(truth):
            e = est.process(sc.view(cam, pose), i / 30.0, None, x_hint=pose.x)
            if e.valid:
                return i, e.pose, pose
        return None

    found = first_good(VisionEstimator(stack, cam))
    assert found is not None
    i, got, want = found
    assert i < 12, i
    assert abs(got.x - want.x) < 5.0 and abs(got.y - want.y) < 0.5 and abs(got.h - want.h) < 1.0
    # searched from the wrong prior alone, it is not found at all
    assert first_good(VisionEstimator(stack, cam, EstimatorConfig(prior_tries=10**6))) is None


def test_the_widened_search_backs_off_while_nothing_registers():
    # a stretch without the runway (here the camera looks 40° away from it): the widened
    # region (130-160 ms a frame far out) after 5 cold frames, then after 4, 8, 16, 16 more
    stack, cam, sc = small_stack(), Camera(), scene()
    searched = []

    class Spy(PredictedLocaliser):
        def locate(self, image, ref, h_ground_prev, prior=None):
            searched.append(prior is None)
            return super().locate(image, ref, h_ground_prev, prior)

    est = VisionEstimator(stack, cam, localiser=Spy())
    away = [perturbed(300.0 - 1.7 * i, 3.0).with_(psi=40.0) for i in range(60)]
    est.reset(prior=away[0].with_(psi=0.0))
    assert not any(est.process(sc.view(cam, p), i / 30.0, None, x_hint=p.x).valid for i, p in enumerate(away))
    assert [i for i, wide in enumerate(searched) if wide] == [5, 9, 17, 33, 49]

"""The whole pipeline on rendered frames along a perturbed approach."""

import numpy as np
import pytest

from specmon.sim.camera import Camera, Pose
from specmon.sim.vision.estimator import VisionEstimator

from vision_fixtures import perturbed, scene, small_stack


def _fly(x0=300.0, x1=-30.0, step=4.0, dt=0.08, baro=False):
    est, sc, cam = VisionEstimator(small_stack(), Camera()), scene(), Camera()
    est.reset(x_hint=x0)
    out, x, t = [], x0, 0.0
    while x > x1:
        truth = perturbed(x, t)
        e = est.process(sc.render(cam, truth), t, truth.h if baro else None, x_hint=x)
        out.append((truth, e))
        x, t = x - step, t + dt
    return out


@pytest.fixture(scope="module")
def flight():
    return _fly()


def test_pose_errors_within_bounds(flight):
    valid = [(tr, e) for tr, e in flight if e.valid]
    assert len(valid) >= 0.95 * len(flight)
    err = np.array([np.abs(np.subtract(e.pose.as_tuple(), tr.as_tuple())) for tr, e in valid])
    mean = dict(zip(("x", "y", "h", "phi", "theta", "psi"), err.mean(axis=0)))
    # stated bounds for this perturbed approach from 300 m (measured: x 0.49 m, y 0.033 m,
    # h 0.058 m, theta 0.014°, phi 0.070°, psi 0.005°); the paper's Table 3 means are
    # x 4.44 m, y 0.28 m, h 0.69 m, theta 0.058°, phi 0.069°, psi 0.043°
    assert mean["x"] < 1.5 and mean["y"] < 0.1 and mean["h"] < 0.2
    assert mean["theta"] < 0.04 and mean["phi"] < 0.12 and mean["psi"] < 0.02


def test_landmarks_switch_from_corners_to_aiming_point_at_20_m(flight):
    for tr, e in flight:
        if e.valid:
            assert e.landmark_set == ("corners" if tr.x >= 20.0 + 4.0 else e.landmark_set)
            if tr.x < 20.0:
                assert e.landmark_set == "aiming"
    assert {e.landmark_set for _, e in flight if e.valid} == {"corners", "aiming"}


def test_no_runway_in_view():
    est, sc, cam = VisionEstimator(small_stack(), Camera()), scene(), Camera()
    est.reset(x_hint=200.0)
    good = perturbed(200.0, 0.0)
    assert est.process(sc.render(cam, good), 0.0, x_hint=200.0).valid
    away = good.with_(psi=100.0)  # looking across the field
    e = est.process(sc.render(cam, away), 0.05, x_hint=196.0)
    assert not e.valid and e.pose is None and e.confidence == 0.0
    assert e.reason in ("runway not in view", "runway not found", "pose jump")
    sky = Pose(x=195.0, y=0.0, h=15.0, theta=40.0)  # nose high: only sky
    assert not est.process(sc.render(cam, sky), 0.1, x_hint=195.0).valid


def test_deterministic():
    a = _fly(120.0, 90.0)
    b = _fly(120.0, 90.0)
    for (_, ea), (_, eb) in zip(a, b):
        assert ea.valid == eb.valid and ea.pose == eb.pose


def test_frames_between_sift_registrations_are_tracked_by_intensities(flight):
    # SIFT on one frame in five (EstimatorConfig.sift_every); the others aligned from where
    # the landmark tracker predicts them, no worse than the SIFT frames
    est = VisionEstimator(small_stack(), Camera())
    assert est.cfg.sift_every == 5
    valid = [(tr, e) for tr, e in flight if e.valid]
    tracked = [(tr, e) for tr, e in valid if e.inliers == 0]
    sifted = [(tr, e) for tr, e in valid if e.inliers > 0]
    assert 0.5 * len(valid) < len(tracked) < 0.85 * len(valid) and len(sifted) >= 0.15 * len(valid)

    def mean_err(pairs):
        return np.mean([np.abs(np.subtract(e.pose.as_tuple(), tr.as_tuple())) for tr, e in pairs], axis=0)

    t, s = mean_err(tracked), mean_err(sifted)
    assert np.all(t <= 1.5 * s + np.array([0.3, 0.03, 0.05, 0.03, 0.01, 0.01]))


def test_a_wrong_hand_over_pose_is_given_up_for_the_camera_track():
    # handed over 60 m too far out: the first frames are refused as jumps, but they agree
    # with each other, so after EstimatorConfig.reacquire_frames the estimator follows them
    est, sc, cam = VisionEstimator(small_stack(), Camera()), scene(), Camera()
    x, t = 300.0, 0.0
    est.reset(prior=perturbed(x, 0.0).with_(x=x + 60.0))
    known, known_t, out = x + 60.0, t, []  # the distance predicted, as the vision source does it
    while x > 200.0:
        truth = perturbed(x, t)
        e = est.process(sc.render(cam, truth), t, None, x_hint=known - 50.0 * (t - known_t))
        if e.valid:
            known, known_t = e.pose.x, t
        out.append((truth, e))
        x, t = x - 2.5, t + 0.05
    assert all(e.reason in ("pose jump", "runway not found") for _, e in out[:4])
    first = next(i for i, (_, e) in enumerate(out) if e.valid)
    assert first <= 2 * est.cfg.reacquire_frames
    after = [abs(e.pose.x - tr.x) for tr, e in out[first:] if e.valid]
    assert len(after) >= 0.9 * (len(out) - first) and max(after) < 5.0


def test_before_the_first_pose_the_jump_gate_does_not_open_with_frames_lost():
    # the hand-over prior's height 9 m off (a barometer 3 sigma out): at 300 m the gate is 6 m.
    # Ten frames without the runway would open a gate on a vision pose to 18 m; the
    # instruments' pose does not age with them, so the first poses are refused, and
    # accepted only as a track of their own (EstimatorConfig.reacquire_frames)
    est, sc, cam = VisionEstimator(small_stack(), Camera()), scene(), Camera()
    poses = [perturbed(300.0 - 1.7 * i, i / 30.0) for i in range(30)]
    est.reset(prior=poses[0].with_(h=poses[0].h + 9.0))
    away = [p.with_(psi=40.0) for p in poses[:10]]
    assert not any(est.process(sc.view(cam, p), i / 30.0, None, x_hint=p.x).valid for i, p in enumerate(away))
    assert est.lost == 10
    out = [est.process(sc.view(cam, p), (10 + i) / 30.0, None, x_hint=p.x) for i, p in enumerate(poses[10:])]
    first = next(i for i, e in enumerate(out) if e.valid)
    assert out[0].reason == "pose jump"
    assert first >= est.cfg.reacquire_frames - 1
    good = out[first]
    assert abs(good.pose.h - poses[10 + first].h) < 1.0 and abs(good.pose.x - poses[10 + first].x) < 5.0


def test_cold_frames_are_fitted_by_ransac_only_before_the_first_pose(monkeypatch):
    # before the first pose after the hand-over the pose expected is the instruments' (up to
    # 30 px off): no guide, RANSAC; after a loss it is the last vision pose (10 px): the
    # guided fit, started from that pose's ground homography
    import specmon.sim.vision.estimator as estimator

    guides = []
    real = estimator.register

    def recording(stack, best, pts, desc, h_ground_prev, cfg):
        guides.append(h_ground_prev)
        return real(stack, best, pts, desc, h_ground_prev, cfg)

    monkeypatch.setattr(estimator, "register", recording)
    est, sc, cam = VisionEstimator(small_stack(), Camera()), scene(), Camera()
    poses = [perturbed(300.0 - 1.7 * i, i / 30.0) for i in range(12)]
    est.reset(prior=poses[0])
    first = est.process(sc.view(cam, poses[0]), 0.0, None, x_hint=poses[0].x)
    assert first.valid and guides == [None]
    for i, p in enumerate(poses[1:5], 1):  # looking away: lost, then cold
        assert not est.process(sc.view(cam, p.with_(psi=40.0)), i / 30.0, None, x_hint=p.x).valid
    assert est.h_ground is None and est.ref_index >= 0
    guides.clear()
    back = est.process(sc.view(cam, poses[5]), 5 / 30.0, None, x_hint=poses[5].x)
    assert back.valid and len(guides) == 1 and guides[0] is not None
    assert np.allclose(guides[0], cam.ground_homography(first.pose_vision.with_(x=poses[5].x)))


def test_a_refused_pose_not_continued_is_forgotten():
    # a refused pose is where the next cold frames look for the runway; when no refused pose
    # continues it for EstimatorConfig.reacquire_frames frames it is stale and the prior is
    # used again (kept, a false pose refused once moved every later cold search to its region)
    est, sc, cam = VisionEstimator(small_stack(), Camera()), scene(), Camera()
    x = 300.0
    est.reset(prior=perturbed(x, 0.0).with_(x=x + 60.0))  # 60 m off: the first pose is refused
    e = est.process(sc.view(cam, perturbed(x, 0.0)), 0.0, None, x_hint=x + 60.0)
    assert e.reason == "pose jump" and est.candidate is not None
    away = perturbed(x, 0.0).with_(psi=40.0)
    for i in range(1, est.cfg.reacquire_frames):
        assert not est.process(sc.view(cam, away), i / 30.0, None, x_hint=x + 60.0).valid
        assert est.candidate is not None
    assert not est.process(sc.view(cam, away), 1.0, None, x_hint=x + 60.0).valid
    assert est.candidate is None

"""The landmark Kalman filter: follows smooth motion, replaces a detection that jumps."""

import numpy as np

from specmon.sim.vision.tracker import LandmarkTracker, TrackerConfig


def _track(n=30, dt=0.05):
    t = np.arange(n) * dt
    base = np.array([[300.0, 250.0], [340.0, 250.0], [330.0, 210.0], [310.0, 210.0]])
    return t, [base + np.array([20.0 * ti, 5.0 * ti]) for ti in t]


def test_follows_a_smooth_track():
    tr = LandmarkTracker()
    t, dets = _track()
    rng = np.random.default_rng(0)
    for ti, d in zip(t, dets):
        out, replaced = tr.update(ti, "corners", d + rng.normal(0, 0.2, d.shape))
        assert not replaced.any()
    assert np.abs(out - dets[-1]).max() < 0.5


def test_a_jump_is_replaced_by_the_prediction():
    tr = LandmarkTracker()
    t, dets = _track()
    for ti, d in zip(t[:-1], dets[:-1]):
        tr.update(ti, "corners", d)
    bad = dets[-1].copy()
    bad[2] += [25.0, -18.0]  # one landmark jumps 31 px
    out, replaced = tr.update(t[-1], "corners", bad)
    assert replaced.tolist() == [False, False, True, False]
    assert np.abs(out[2] - dets[-1][2]).max() < 1.0  # the prediction, not the detection
    assert np.abs(out[[0, 1, 3]] - dets[-1][[0, 1, 3]]).max() < 0.5


def test_persistent_jump_reinitialises_and_set_change_resets():
    cfg = TrackerConfig(max_coasts=3)
    tr = LandmarkTracker(cfg)
    t, dets = _track(20)
    for ti, d in zip(t[:10], dets[:10]):
        tr.update(ti, "corners", d)
    shifted = [d + 40.0 for d in dets[10:]]
    flags = [tr.update(ti, "corners", d)[1].any() for ti, d in zip(t[10:], shifted)]
    assert flags[:3] == [True, True, True] and not flags[3]  # re-initialised on the 4th
    out, replaced = tr.update(t[-1] + 0.05, "aiming", np.zeros((8, 2)))
    assert out.shape == (8, 2) and not replaced.any()


def test_the_filters_are_opencvs_kalman_filter():
    # the landmarks' filters, advanced together in numpy, against one cv2.KalmanFilter per
    # landmark set up with the same model (float32 inside OpenCV: agreement to 1e-3 px)
    import cv2

    cfg = TrackerConfig()
    tr = LandmarkTracker(cfg)
    t, dets = _track(40)
    rng = np.random.default_rng(5)
    dets = [d + rng.normal(0, 0.3, d.shape) for d in dets]
    kfs = []
    for p in dets[0]:
        kf = cv2.KalmanFilter(4, 2)
        kf.measurementMatrix = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], np.float32)
        kf.measurementNoiseCov = np.eye(2, dtype=np.float32) * cfg.meas_std_px**2
        kf.statePost = np.array([[p[0]], [p[1]], [0], [0]], np.float32)
        kf.errorCovPost = np.diag([cfg.meas_std_px**2] * 2 + [100.0**2] * 2).astype(np.float32)
        kfs.append(kf)
    tr.update(t[0], "corners", dets[0])
    for i in range(1, len(t)):
        dt = t[i] - t[i - 1]
        q = max(cfg.accel_min_px, cfg.accel_frac * float(np.ptp(dets[i], axis=0).max())) ** 2
        g = np.array([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]], np.float32)
        want = []
        for kf, z in zip(kfs, dets[i]):
            kf.transitionMatrix = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], np.float32)
            kf.processNoiseCov = (g @ g.T * q).astype(np.float32)
            kf.predict()
            want.append(kf.correct(z.astype(np.float32).reshape(2, 1))[:2, 0])
        got, replaced = tr.update(t[i], "corners", dets[i])
        assert not replaced.any()
        np.testing.assert_allclose(got, np.array(want), atol=1e-3)

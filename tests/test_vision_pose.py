"""Pose from landmarks: exact recovery, bounded errors, the barometer feedback."""

import numpy as np

from specmon.sim.camera import Camera, Pose
from specmon.sim.camera import markings as mk
from specmon.sim.vision.pose import PoseConfig, refine_with_height, solve_pose

from vision_fixtures import karb

GEOM = mk.RunwayGeometry.of(karb())


def test_exact_pixels_give_the_exact_pose():
    cam = Camera()
    for pose, which in [(Pose(400.0, 3.0, 25.0, 2.0, 1.0, -1.5), "corners"),
                        (Pose(8.0, -1.0, 5.0, -1.0, 2.0, 1.0), "aiming")]:
        world = mk.landmarks(GEOM, which)
        px, _ = cam.project(pose, world)
        for cfg in (PoseConfig(), PoseConfig(position="ippe"), PoseConfig(orientation="sqpnp")):
            est = solve_pose(cam, world, px, cfg)
            np.testing.assert_allclose(est.as_tuple(), pose.as_tuple(), atol=1e-5)


def test_noisy_pixels_bounded_errors_and_barometer_feedback():
    cam = Camera()
    rng = np.random.default_rng(4)
    pose = Pose(200.0, 2.0, 15.0, 1.0, 1.0, 0.5)
    world = mk.landmarks(GEOM, "corners")
    px, _ = cam.project(pose, world)
    plain, fused = [], []
    for _ in range(40):
        noisy = px + rng.normal(0, 0.2, px.shape)
        # the previous estimate picks between IPPE's two planar solutions, as in the estimator
        est = solve_pose(cam, world, noisy, prior=pose.with_(phi=pose.phi + 0.5, x=pose.x + 5))
        plain.append(np.abs(np.array(est.as_tuple()) - pose.as_tuple()))
        ref = refine_with_height(cam, world, noisy, est, pose.h + rng.normal(0, 0.05))
        fused.append(np.abs(np.array(ref.as_tuple()) - pose.as_tuple()))
    plain, fused = np.mean(plain, axis=0), np.mean(fused, axis=0)
    # independent 0.2 px noise on four corners at 200 m: metres in x, decimetres in y and h,
    # hundredths of a degree in pitch and yaw; roll rests on the near corners' 60 px baseline
    # alone and is off by about a degree (the estimator's landmarks, all from one homography,
    # have correlated errors and do far better: tests/test_vision_estimator.py)
    assert plain[0] < 4.0 and plain[1] < 0.3 and plain[2] < 0.3 and plain[4:].max() < 0.05 and plain[3] < 1.5
    assert fused[2] < 0.1 < plain[2]  # the barometer fixes the height ...
    assert fused[1] < 0.5  # ... the re-fit keeps the lateral deviation bounded (not better: see specmon.sim.vision.pose)


def test_landmarks_collapsed_to_a_point_give_no_pose_not_an_error():
    # a registration gone wrong can put every landmark on one pixel; SQPnP asserts on that
    world = mk.landmarks(GEOM, "corners")
    assert solve_pose(Camera(), world, np.full((len(world), 2), 320.0)) is None

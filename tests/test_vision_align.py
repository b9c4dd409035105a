"""The intensity alignment (inverse-compositional ECC ended by forward steps) against known
warps and against OpenCV's forward-additive ECC on the same rendered frames."""

import numpy as np
import pytest

from specmon.sim.camera import Camera, Pose
from specmon.sim.camera import markings as mk
from specmon.sim.camera.scene import resample
from specmon.sim.vision.align import Template, align

from vision_fixtures import perturbed, scene, small_stack


def _warp_points(h, pts):
    p = np.c_[pts, np.ones(len(pts))] @ h.T
    return p[:, :2] / p[:, 2:3]


def test_recovers_a_known_homography_through_brightness_and_contrast():
    import cv2

    img = scene().render(Camera(), Pose(x=150.0, y=1.0, h=12.0, theta=1.0)).astype(np.float32)
    tpl = img[150:300, 200:440].copy()
    # the frame: the scene moved so that template pixel p lands at true(p), darker and flatter
    true = np.array([[1.02, 0.01, 203.5], [-0.008, 0.99, 148.2], [2e-5, -1e-5, 1.0]])
    crop_at = np.array([[1.0, 0, 200.0], [0, 1.0, 150.0], [0, 0, 1.0]])
    frame = cv2.warpPerspective(img, crop_at @ np.linalg.inv(true), (640, 480),
                                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
    frame = 0.7 * frame + 20.0
    start = true.copy()
    start[0, 2] += 2.5
    start[1, 2] -= 1.5
    frame = frame.astype(np.float32)
    found = align(Template.of(tpl), frame, start)
    _, theirs = cv2.findTransformECC(tpl, frame, start.astype(np.float32), cv2.MOTION_HOMOGRAPHY,
                                     (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-6), None, 1)
    corners = np.array([[0, 0], [239, 0], [239, 149], [0, 149]], float)
    assert found is not None and found.correlation > 0.99
    # the corners are where a homography's error is largest; both are held back by the
    # interpolation that made the frame (measured: 0.12 px here, OpenCV's ECC 0.09 px)
    err = np.abs(_warp_points(found.warp, corners) - _warp_points(true, corners)).max()
    err_cv = np.abs(_warp_points(theirs.astype(float), corners) - _warp_points(true, corners)).max()
    assert err < 0.15 and err < err_cv + 0.05


@pytest.mark.parametrize("x,t", [(300.0, 3.0), (120.0, 8.0), (40.0, 11.0)])
def test_as_precise_as_opencvs_ecc_on_rendered_frames(x, t):
    import cv2

    stack, cam, sc = small_stack(), Camera(), scene()
    pose = perturbed(x, t)
    ref = stack[stack.nearest(x)]
    frame = sc.view(cam, pose).full().astype(np.float32)
    x0, y0 = ref.roi[:2]
    s = ref.template_scale
    c = np.array([[1 / s, 0, 0.5 / s - 0.5 + x0], [0, 1 / s, 0.5 / s - 0.5 + y0], [0, 0, 1]])
    exact = cam.ground_homography(pose) @ np.linalg.inv(ref.ground_h)  # reference pixel -> frame pixel
    truth = _warp_points(exact, ref.landmarks_px)
    start = exact @ c
    start = start / start[2, 2]
    start[:2, 2] += [1.5, -1.0]  # a feature homography is off by about a pixel
    mine = align(ref.template, frame, start)
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-5)
    _, theirs = cv2.findTransformECC(ref.template.image, frame, start.astype(np.float32), cv2.MOTION_HOMOGRAPHY,
                                     crit, None, 1)
    err_mine = np.abs(_warp_points(mine.warp @ np.linalg.inv(c), ref.landmarks_px) - truth).max()
    err_cv = np.abs(_warp_points(theirs.astype(float) @ np.linalg.inv(c), ref.landmarks_px) - truth).max()
    assert err_mine < 0.5 and err_mine < err_cv + 0.1, (err_mine, err_cv)
    assert mine.iterations < 30


def test_a_template_that_lands_mostly_outside_the_frame_is_refused():
    tpl = Template.of(np.random.default_rng(0).uniform(0, 255, (40, 60)).astype(np.float32))
    frame = np.random.default_rng(1).uniform(0, 255, (100, 100)).astype(np.float32)
    off = np.array([[1.0, 0, 80.0], [0, 1.0, 70.0], [0, 0, 1.0]])  # three quarters outside
    assert align(tpl, frame, off) is None


@pytest.mark.parametrize("x,t,frac", [(300.0, 3.0, 0.4), (250.0, 4.0, 0.4), (200.0, 5.0, 0.5)])
def test_ends_where_the_correlation_with_the_frame_is_largest_between_references(x, t, frac):
    """A frame between two references is not the template warped (another distance, another
    blur): the inverse-compositional iteration alone stops where moving the template no longer
    helps, a different warp from OpenCV's (the maximum over the frame warped; on the far
    references a roll bias of about -0.1 deg).  The alignment ends on OpenCV's maximum
    (measured: its landmarks 0.006-0.029 px from OpenCV's; the inverse-compositional end
    alone 0.057-0.070 px)."""
    import cv2

    stack, cam, sc = small_stack(), Camera(), scene()
    i = stack.nearest(x)
    ref = stack[i]
    pose = perturbed((1 - frac) * ref.pose.x + frac * stack[i + 1].pose.x, t)  # part of the way to the next
    frame = sc.view(cam, pose).full().astype(np.float32)
    x0, y0 = ref.template_roi[:2]
    s = ref.template_scale
    c = np.array([[1 / s, 0, 0.5 / s - 0.5 + x0], [0, 1 / s, 0.5 / s - 0.5 + y0], [0, 0, 1]])
    exact = cam.ground_homography(pose) @ np.linalg.inv(ref.ground_h) @ c
    start = exact / exact[2, 2]
    start[:2, 2] += [1.0, -0.7]
    mine = align(ref.template, frame, start, eps_px=0.05)
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 300, 1e-9)
    rho, theirs = cv2.findTransformECC(ref.template.image, frame, start.astype(np.float32), cv2.MOTION_HOMOGRAPHY,
                                       crit, None, 1)
    assert rho < 0.99  # the frame is not the template warped
    lm = ref.landmarks_px
    apart = np.abs(_warp_points(mine.warp @ np.linalg.inv(c), lm)
                   - _warp_points(theirs.astype(float) @ np.linalg.inv(c), lm)).max()
    assert apart < 0.04, apart

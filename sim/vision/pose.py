"""Pose from the landmarks (paper §II.A, step 3).

The paper solves the PnP problem twice and keeps ASPnP's position and IPPE's orientation.
OpenCV has no ASPnP; its SQPnP is the closest kin (a globally optimal solver of an
algebraic error, like ASPnP), so the default combination takes the camera position from
SQPnP and the orientation from IPPE (``cv2.SOLVEPNP_IPPE`` for planar points; of its two
solutions the lower reprojection error, the other only when nearly as good and closer to
the previous pose).  Either choice is a parameter, to compare them.

The barometer feedback: with a height ``h_baro`` (delay-compensated, :mod:`.baro`), the
height replaces the vision height.  The paper also feeds it back into the attitude and the
lateral deviation; :func:`refine_with_height` re-fits x and y to the landmark pixels at the
barometric height (``PoseConfig(baro_refit=True)``).  Measured on the nominal JSBSim
approach it made the distance worse (mean |x error| 6.2 m against 3.3 m: with the height
fixed, the range comes from the depression angle, where a 0.05° pitch error is 8 m at
600 m), and freeing the attitude as well made roll worse (0.14° against 0.06°), so the
default takes the height alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..camera import Camera, Pose
from ..camera.geometry import euler_to_matrix


@dataclass(frozen=True)
class PoseConfig:
    position: str = "sqpnp"  # sqpnp | ippe | iterative
    orientation: str = "ippe"
    # feed the barometer's height back into x and y by re-fitting them at that height
    # (refine_with_height); off by default: it made x worse in our runs (see below)
    baro_refit: bool = False


_FLAGS = {"sqpnp": "SOLVEPNP_SQPNP", "ippe": "SOLVEPNP_IPPE", "iterative": "SOLVEPNP_ITERATIVE"}


def _solve(method: str, obj: np.ndarray, img: np.ndarray, k: np.ndarray, prior_rvec: np.ndarray | None):
    import cv2

    flag = getattr(cv2, _FLAGS[method])
    try:
        n, rvecs, tvecs, errs = cv2.solvePnPGeneric(obj, img, k, None, flags=flag)
    except cv2.error:  # degenerate pixels (SQPnP asserts on landmarks collapsed to a point): no pose
        return None
    if n == 0:
        return None
    errs = np.asarray(errs).ravel() if errs is not None and len(errs) else np.zeros(n)
    best = int(np.argmin(errs))
    if n > 1 and prior_rvec is not None:
        other = 1 - best
        if errs[other] < 1.5 * errs[best] + 0.05:
            d = [np.linalg.norm(cv2.Rodrigues(r)[0] - cv2.Rodrigues(prior_rvec)[0]) for r in rvecs[:2]]
            best = int(np.argmin(d))
    return np.asarray(rvecs[best], float).reshape(3), np.asarray(tvecs[best], float).reshape(3)


def solve_pose(camera: Camera, landmarks_w: np.ndarray, pixels: np.ndarray, cfg: PoseConfig = PoseConfig(),
               prior: Pose | None = None) -> Pose | None:
    """Aircraft pose from landmark pixels, by the two-solver combination."""
    import cv2

    obj = np.ascontiguousarray(landmarks_w, np.float64)
    img = np.ascontiguousarray(pixels, np.float64).reshape(-1, 1, 2)
    k = camera.k
    prior_rvec = None
    if prior is not None:
        prior_rvec = cv2.Rodrigues(camera.extrinsics(prior)[0])[0]
    pos = _solve(cfg.position, obj, img, k, prior_rvec)
    ori = pos if cfg.orientation == cfg.position else _solve(cfg.orientation, obj, img, k, prior_rvec)
    if pos is None or ori is None:
        return None
    r_pos = cv2.Rodrigues(pos[0])[0]
    centre = -r_pos.T @ pos[1]  # camera centre from the position solver
    r_cw = cv2.Rodrigues(ori[0])[0]  # orientation from the other
    return camera.aircraft_pose(r_cw, -r_cw @ centre)


def _residuals(xy: np.ndarray, camera: Camera, obj: np.ndarray, px: np.ndarray, start: Pose,
               h_baro: float) -> np.ndarray:
    pose = start.with_(x=float(xy[0]), y=float(xy[1]), h=h_baro)
    proj, _ = camera.project(pose, obj)
    return (proj - px).ravel()


def refine_with_height(camera: Camera, landmarks_w: np.ndarray, pixels: np.ndarray, start: Pose, h_baro: float,
                       cfg: PoseConfig = PoseConfig(), iterations: int = 4) -> Pose:
    """Height from the barometer, then the distance and lateral deviation that best reproject
    the landmarks at that height (Gauss-Newton, numerical Jacobian), orientation kept.

    The barometer fixes the one coordinate the landmarks give worst, and the fixed height
    pins the range along the line of sight.  Freeing the attitude too (all six states, the
    height as a weighted residual) made roll worse in our runs (mean |error| 0.14° against
    0.06° without the barometer), so the attitude stays the PnP one.  Hand-written rather
    than scipy.optimize.least_squares, whose overhead (~25 ms a call, measured) alone would
    break the 30 frames-per-second budget."""
    obj = np.asarray(landmarks_w, float)
    px = np.asarray(pixels, float)
    p = np.array([start.x, start.y], float)
    steps = np.array([1e-3 * max(abs(p[0]), 1.0), 1e-3])
    for _ in range(iterations):
        r0 = _residuals(p, camera, obj, px, start, h_baro)
        jac = np.empty((len(r0), 2))
        for j in range(2):
            q = p.copy()
            q[j] += steps[j]
            jac[:, j] = (_residuals(q, camera, obj, px, start, h_baro) - r0) / steps[j]
        delta, *_ = np.linalg.lstsq(jac, -r0, rcond=None)
        p = p + delta
        if np.all(np.abs(delta) < steps):
            break
    return start.with_(x=float(p[0]), y=float(p[1]), h=float(h_baro))


__all__ = ["PoseConfig", "solve_pose", "refine_with_height", "euler_to_matrix"]

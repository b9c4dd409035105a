"""Pose from the landmarks (paper §II.A, step 3).

The paper solves the PnP problem twice and keeps ASPnP's position and IPPE's orientation.
OpenCV has no ASPnP; its SQPnP is the closest kin (a globally optimal solver of an
algebraic error, like ASPnP), so the default combination takes the camera position from
SQPnP and the orientation from IPPE (``cv2.SOLVEPNP_IPPE`` for planar points; of its two
solutions the lower reprojection error, the other only when nearly as good and closer to
the previous pose).  Either choice is a parameter, to compare them.

The barometer feedback: with a height ``h_baro`` (delay-compensated, :mod:`.baro`), the
pose is refined by least squares over the six aircraft states with the reprojection
errors and the height as residuals (height weighted by its standard deviation), so that
the height it knows well corrects the attitude, height and lateral deviation that the
landmarks alone give poorly, as the paper feeds the barometer back.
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
    pixel_std: float = 0.3
    baro_std_m: float = 0.1


_FLAGS = {"sqpnp": "SOLVEPNP_SQPNP", "ippe": "SOLVEPNP_IPPE", "iterative": "SOLVEPNP_ITERATIVE"}


def _solve(method: str, obj: np.ndarray, img: np.ndarray, k: np.ndarray, prior_rvec: np.ndarray | None):
    import cv2

    flag = getattr(cv2, _FLAGS[method])
    n, rvecs, tvecs, errs = cv2.solvePnPGeneric(obj, img, k, None, flags=flag)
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


def _residuals(params: np.ndarray, camera: Camera, obj: np.ndarray, px: np.ndarray, h_baro: float,
               cfg: PoseConfig) -> np.ndarray:
    x, y, h, phi, theta, psi = params
    pose = Pose(x, y, h, phi, theta, psi)
    proj, _ = camera.project(pose, obj)
    return np.concatenate([((proj - px) / cfg.pixel_std).ravel(), [(h - h_baro) / cfg.baro_std_m]])


def refine_with_height(camera: Camera, landmarks_w: np.ndarray, pixels: np.ndarray, start: Pose, h_baro: float,
                       cfg: PoseConfig = PoseConfig(), iterations: int = 4) -> Pose:
    """Gauss-Newton on the six states (numerical Jacobian).  Hand-written rather than
    scipy.optimize.least_squares: six unknowns and a dozen residuals, and scipy's overhead
    (about 25 ms a call, measured) alone would break the 30 frames-per-second budget."""
    obj = np.asarray(landmarks_w, float)
    px = np.asarray(pixels, float)
    p = np.array(start.as_tuple(), float)
    p[2] = h_baro
    steps = np.array([1e-3 * max(abs(p[0]), 1.0), 1e-3, 1e-3, 1e-4, 1e-4, 1e-4])
    for _ in range(iterations):
        r0 = _residuals(p, camera, obj, px, h_baro, cfg)
        jac = np.empty((len(r0), 6))
        for j in range(6):
            q = p.copy()
            q[j] += steps[j]
            jac[:, j] = (_residuals(q, camera, obj, px, h_baro, cfg) - r0) / steps[j]
        delta, *_ = np.linalg.lstsq(jac, -r0, rcond=None)
        p = p + delta
        if np.all(np.abs(delta) < steps):
            break
    return Pose(*map(float, p))


__all__ = ["PoseConfig", "solve_pose", "refine_with_height", "euler_to_matrix"]

"""Camera geometry: intrinsics, the mounting on the aircraft, and the projections.

Frames (all right-handed):

* runway world frame ``W`` (a local north-east-down aligned with the runway): origin at the
  centre of the threshold, ``N`` along the landing direction (``N = -x`` of
  :mod:`specmon.signals`), ``E`` to the right looking in the landing direction (``E = -y``),
  ``D`` down (``D = -h``).  The runway surface is the plane ``D = 0``.
* aircraft body frame ``B``: forward, right wing, down.  ``R_WB = Rz(psi) Ry(theta) Rx(phi)``
  with psi relative to the runway heading (the seam's convention).
* camera frame ``C`` (OpenCV): x right, y down, z along the optical axis.

The camera is mounted on the tail, as in the paper (§II.A: "a single camera attached to the
tail"): 4.6 m behind and 1.4 m above the aircraft's reference point (a Baron 58 / C310 sized
aircraft, fin tip), looking forward over the fuselage and pitched 5° down so that the runway
sits in the upper half of the image on a 3° approach and the threshold stays in view down to
about 20 m before it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def euler_to_matrix(phi_deg: float, theta_deg: float, psi_deg: float) -> np.ndarray:
    """Body -> world rotation (aerospace z-y-x sequence)."""
    return rot_z(math.radians(psi_deg)) @ rot_y(math.radians(theta_deg)) @ rot_x(math.radians(phi_deg))


def matrix_to_euler(r: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`euler_to_matrix`: (phi, theta, psi) in degrees."""
    theta = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    phi = math.atan2(r[2, 1], r[2, 2])
    psi = math.atan2(r[1, 0], r[0, 0])
    return math.degrees(phi), math.degrees(theta), math.degrees(psi)


@dataclass(frozen=True)
class Pose:
    """Aircraft pose in the runway threshold frame of :mod:`specmon.signals` (m, deg)."""

    x: float
    y: float
    h: float
    phi: float = 0.0
    theta: float = 0.0
    psi: float = 0.0

    @classmethod
    def from_state(cls, s) -> "Pose":
        return cls(s.x, s.y, s.h, s.phi, s.theta, s.psi)

    def as_tuple(self) -> tuple[float, ...]:
        return (self.x, self.y, self.h, self.phi, self.theta, self.psi)

    def with_(self, **changes) -> "Pose":
        return replace(self, **changes)

    @property
    def position_w(self) -> np.ndarray:
        return np.array([-self.x, -self.y, -self.h])

    @property
    def r_wb(self) -> np.ndarray:
        return euler_to_matrix(self.phi, self.theta, self.psi)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics, square pixels, principal point at the image centre."""

    width: int = 640
    height: int = 480
    hfov_deg: float = 60.0

    @cached_property  # cached: the renderer and the estimator ask for these several times a frame
    def f(self) -> float:
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def cx(self) -> float:
        # pixel centres at integer coordinates, as cv2.warpPerspective samples them
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    @cached_property
    def matrix(self) -> np.ndarray:
        m = np.array([[self.f, 0.0, self.cx], [0.0, self.f, self.cy], [0.0, 0.0, 1.0]])
        m.flags.writeable = False  # shared by every caller
        return m


# camera axes (x right, y down, z forward) expressed in body axes (forward, right, down)
_R_BODY_CAM0 = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True)
class Mount:
    """Where the camera sits on the aircraft and where it looks (body frame, m and deg)."""

    position_m: tuple[float, float, float] = (-4.6, 0.0, -1.4)
    roll_deg: float = 0.0
    pitch_deg: float = -5.0  # negative: looking down
    yaw_deg: float = 0.0

    @cached_property
    def r_bc(self) -> np.ndarray:
        m = euler_to_matrix(self.roll_deg, self.pitch_deg, self.yaw_deg) @ _R_BODY_CAM0
        m.flags.writeable = False  # shared by every caller
        return m

    def misaligned(self, roll_deg: float = 0.0, pitch_deg: float = 0.0, yaw_deg: float = 0.0) -> "Mount":
        """The mount as actually installed: the nominal one plus a misalignment the estimator does not know."""
        return replace(self, roll_deg=self.roll_deg + roll_deg, pitch_deg=self.pitch_deg + pitch_deg,
                       yaw_deg=self.yaw_deg + yaw_deg)


@dataclass(frozen=True)
class Camera:
    intrinsics: Intrinsics = field(default_factory=Intrinsics)
    mount: Mount = field(default_factory=Mount)

    @property
    def k(self) -> np.ndarray:
        return self.intrinsics.matrix

    @property
    def size(self) -> tuple[int, int]:
        return self.intrinsics.width, self.intrinsics.height

    def camera_in_world(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """(R_WC, camera centre in W) for an aircraft pose."""
        r_wb = pose.r_wb
        return r_wb @ self.mount.r_bc, pose.position_w + r_wb @ np.asarray(self.mount.position_m)

    def extrinsics(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """(R_CW, t) with X_C = R_CW X_W + t, the form cv2.solvePnP returns."""
        r_wc, c = self.camera_in_world(pose)
        r_cw = r_wc.T
        return r_cw, -r_cw @ c

    def project(self, pose: Pose, points_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels of world points (N, 3) and their depth along the optical axis."""
        r_cw, t = self.extrinsics(pose)
        pc = np.asarray(points_w, float) @ r_cw.T + t
        uvw = pc @ self.k.T
        return uvw[:, :2] / uvw[:, 2:3], pc[:, 2]

    def ground_homography(self, pose: Pose) -> np.ndarray:
        """3x3 map from ground-plane points (N, E, 1) to homogeneous pixels: exact, the ground is a plane."""
        r_cw, t = self.extrinsics(pose)
        return self.k @ np.column_stack([r_cw[:, 0], r_cw[:, 1], t])

    def aircraft_pose(self, r_cw: np.ndarray, t: np.ndarray) -> Pose:
        """Invert :meth:`extrinsics`: the aircraft pose whose camera has these extrinsics (nominal mount)."""
        r_wc = r_cw.T
        c = -r_wc @ t
        r_wb = r_wc @ self.mount.r_bc.T
        p = c - r_wb @ np.asarray(self.mount.position_m)
        phi, theta, psi = matrix_to_euler(r_wb)
        return Pose(x=-p[0], y=-p[1], h=-p[2], phi=phi, theta=theta, psi=psi)

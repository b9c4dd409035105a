"""Kalman filtering of the landmark pixels (paper §II.A, step 2).

One constant-velocity filter per landmark (state u, v, du/dt, dv/dt).
Each frame the filter predicts; a detection close to the prediction corrects it, and a
detection that jumps too far (innovation above ``gate_px`` or the chi-square gate of its
covariance, whichever is larger) is replaced by the prediction, as the paper describes.
After ``max_coasts`` consecutive replacements the filter re-initialises on the detection,
so that one bad prediction cannot hold the landmarks forever.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrackerConfig:
    meas_std_px: float = 0.3
    # image accelerations of the landmarks grow with the runway's size in the image: the
    # process noise is this fraction of the landmarks' spread per s^2 (at least accel_min_px)
    accel_frac: float = 0.5
    accel_min_px: float = 10.0
    gate_px: float = 6.0
    gate_chi2: float = 13.8  # 99.9 % for two degrees of freedom
    max_coasts: int = 5


class LandmarkTracker:
    """The filters of all landmarks advanced together: they share the motion model, so one
    set of array operations serves them all.  Written out in numpy rather than one
    ``cv2.KalmanFilter`` per landmark (the same equations): setting the matrices of, and
    calling, four to eight filter objects cost 0.6 ms a frame, this about 0.1 ms."""

    def __init__(self, cfg: TrackerConfig = TrackerConfig()):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.x: np.ndarray | None = None  # (k, 4) u, v, du/dt, dv/dt
        self.p: np.ndarray | None = None  # (k, 4, 4) covariances
        self.key: str | None = None
        self.coasts = 0
        self.t: float | None = None

    def _start(self, detected: np.ndarray) -> None:
        k = len(detected)
        self.x = np.zeros((k, 4))
        self.x[:, :2] = detected
        self.p = np.zeros((k, 4, 4))
        self.p[:] = np.diag([self.cfg.meas_std_px**2] * 2 + [100.0**2] * 2)

    def predict(self, t: float, key: str) -> np.ndarray | None:
        """Where the landmarks of ``key`` are expected at ``t`` (the filters unchanged), or None."""
        if key != self.key or self.x is None or self.t is None:
            return None
        dt = max(t - self.t, 1e-3)
        return self.x[:, :2] + dt * self.x[:, 2:]

    def update(self, t: float, key: str, detected: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filtered landmark pixels and a mask of the detections replaced by the prediction."""
        cfg = self.cfg
        detected = np.asarray(detected, float)
        if key != self.key or self.x is None or len(self.x) != len(detected) or self.t is None:
            self._start(detected)
            self.key, self.coasts, self.t = key, 0, t
            return detected.copy(), np.zeros(len(detected), bool)
        dt = max(t - self.t, 1e-3)
        self.t = t
        spread = float(np.ptp(detected, axis=0).max()) if len(detected) > 1 else 0.0
        q = max(cfg.accel_min_px, cfg.accel_frac * spread) ** 2
        f = np.array([[1.0, 0, dt, 0], [0, 1.0, 0, dt], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
        g = np.array([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]])
        x = self.x @ f.T  # predict
        p = f @ self.p @ f.T + (g @ g.T) * q
        s = p[:, :2, :2] + np.eye(2) * cfg.meas_std_px**2  # innovation covariance
        a, b, c = s[:, 0, 0], s[:, 0, 1], s[:, 1, 1]
        largest = (a + c) / 2 + np.sqrt(((a - c) / 2) ** 2 + b * b)
        gates = np.maximum(cfg.gate_px, np.sqrt(cfg.gate_chi2 * largest))
        nu = detected - x[:, :2]
        jumped = np.hypot(nu[:, 0], nu[:, 1]) > gates
        if jumped.any():
            self.coasts += 1
            if self.coasts > cfg.max_coasts:
                self._start(detected)
                self.coasts = 0
                return detected.copy(), np.zeros(len(detected), bool)
        else:
            self.coasts = 0
        s_inv = np.empty_like(s)
        s_inv[:, 0, 0], s_inv[:, 0, 1], s_inv[:, 1, 0], s_inv[:, 1, 1] = c, -b, -b, a
        s_inv /= (a * c - b * b)[:, None, None]
        gain = p[:, :, :2] @ s_inv  # (k, 4, 2)
        gain[jumped] = 0.0  # a replaced detection is not a measurement: the prediction stands
        x += (gain @ nu[:, :, None])[:, :, 0]
        p -= gain @ p[:, :2, :]
        self.x, self.p = x, p
        return x[:, :2].copy(), jumped

"""Kalman filtering of the landmark pixels (paper §II.A, step 2).

One constant-velocity filter per landmark (``cv2.KalmanFilter``, state u, v, du/dt, dv/dt).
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
    def __init__(self, cfg: TrackerConfig = TrackerConfig()):
        self.cfg = cfg
        self.filters: list = []
        self.key: str | None = None
        self.coasts = 0
        self.t: float | None = None

    def reset(self) -> None:
        self.filters, self.key, self.coasts, self.t = [], None, 0, None

    def _new(self, p: np.ndarray):
        import cv2

        kf = cv2.KalmanFilter(4, 2)
        kf.measurementMatrix = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], np.float32)
        kf.measurementNoiseCov = np.eye(2, dtype=np.float32) * self.cfg.meas_std_px**2
        kf.statePost = np.array([[p[0]], [p[1]], [0], [0]], np.float32)
        kf.errorCovPost = np.diag([self.cfg.meas_std_px**2] * 2 + [100.0**2] * 2).astype(np.float32)
        return kf

    def _set_dt(self, kf, dt: float, spread: float) -> None:
        q = max(self.cfg.accel_min_px, self.cfg.accel_frac * spread) ** 2
        kf.transitionMatrix = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], np.float32)
        g = np.array([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]], np.float32)
        kf.processNoiseCov = (g @ g.T * q).astype(np.float32)

    def update(self, t: float, key: str, detected: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filtered landmark pixels and a mask of the detections replaced by the prediction."""
        detected = np.asarray(detected, float)
        if key != self.key or len(self.filters) != len(detected) or self.t is None:
            self.filters = [self._new(p) for p in detected]
            self.key, self.coasts, self.t = key, 0, t
            return detected.copy(), np.zeros(len(detected), bool)
        dt = max(t - self.t, 1e-3)
        self.t = t
        preds, innov, gates = [], [], []
        spread = float(np.ptp(detected, axis=0).max()) if len(detected) > 1 else 0.0
        for kf, z in zip(self.filters, detected):
            self._set_dt(kf, dt, spread)
            pred = kf.predict()[:2, 0].astype(float)
            s = kf.errorCovPre[:2, :2] + kf.measurementNoiseCov
            nu = z - pred
            preds.append(pred)
            innov.append(float(np.hypot(*nu)))
            gates.append(max(self.cfg.gate_px, float(np.sqrt(self.cfg.gate_chi2 * np.linalg.eigvalsh(s).max()))))
        jumped = np.array(innov) > np.array(gates)
        if jumped.any():
            self.coasts += 1
            if self.coasts > self.cfg.max_coasts:
                self.filters = [self._new(p) for p in detected]
                self.coasts = 0
                return detected.copy(), np.zeros(len(detected), bool)
        else:
            self.coasts = 0
        out = np.empty_like(detected)
        for i, (kf, z) in enumerate(zip(self.filters, detected)):
            if jumped[i]:
                out[i] = preds[i]  # predict() already copied the prediction into the posterior
            else:
                out[i] = kf.correct(z.astype(np.float32).reshape(2, 1))[:2, 0]
        return out, jumped

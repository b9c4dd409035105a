"""Barometric height with its delay, and the Kalman filter that compensates the delay.

The barometer (static port, pneumatic line, sensor filtering) reports the height of
``delay_s`` ago plus white noise.  The compensator is a constant-velocity Kalman filter on
the delayed samples (state: height and its rate at ``t - delay``) whose estimate is
predicted forward by the delay: h(t) ~ h(t-d) + d * dh/dt.  The paper uses "a Kalman filter
to reduce the delay of the barometer" without giving its form; this is the textbook one.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BaroConfig:
    delay_s: float = 0.3
    noise_std_m: float = 0.05
    accel_std: float = 0.5  # m/s^2, vertical accelerations on an approach


class Barometer:
    """Delayed, noisy height (m above the threshold, QNH set: the offset is known)."""

    def __init__(self, cfg: BaroConfig, rng: np.random.Generator):
        self.cfg, self.rng = cfg, rng
        self.history: deque = deque()

    def read(self, t: float, h_true: float) -> tuple[float, float]:
        """(time of the sample, reading) at time ``t``."""
        self.history.append((t, h_true))
        while len(self.history) > 1 and self.history[1][0] <= t - self.cfg.delay_s:
            self.history.popleft()
        t0, h0 = self.history[0]
        return t0, h0 + self.cfg.noise_std_m * float(self.rng.standard_normal())


class DelayCompensator:
    def __init__(self, cfg: BaroConfig):
        self.cfg = cfg
        self.x: np.ndarray | None = None
        self.p = np.eye(2)
        self.t: float | None = None

    def update(self, t_sample: float, z: float) -> None:
        r = self.cfg.noise_std_m**2
        if self.x is None:
            self.x, self.p, self.t = np.array([z, 0.0]), np.diag([r, 4.0]), t_sample
            return
        dt = t_sample - self.t
        if dt <= 0:
            return
        f = np.array([[1, dt], [0, 1]])
        g = np.array([dt * dt / 2, dt])
        self.x = f @ self.x
        self.p = f @ self.p @ f.T + np.outer(g, g) * self.cfg.accel_std**2
        s = self.p[0, 0] + r
        k = self.p[:, 0] / s
        self.x = self.x + k * (z - self.x[0])
        self.p = self.p - np.outer(k, self.p[0])
        self.t = t_sample

    def height(self, t: float) -> float:
        if self.x is None:
            return float("nan")
        return float(self.x[0] + self.x[1] * (t - self.t))

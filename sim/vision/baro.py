"""Height from the barometer: its delay compensated, its bias learnt from the camera.

The barometer (:class:`specmon.sim.instruments.InstrumentSet`) reports the height of
``delay`` ago plus white noise plus a constant bias (the altimeter's scale error and the
setting's rounding: metres, not centimetres).  :class:`HeightFilter` is a Kalman filter
whose state is the height, its rate and the barometer's bias at the time of the newest
barometer sample (``t - delay``):

* every barometer sample ``z = h + b + noise`` updates it;
* every valid camera frame gives a height of its own (the vision pose before the barometer
  feedback, so the two are independent), ``z = h(t_frame) + noise``, whose noise grows with
  the distance (:attr:`HeightConfig.vision_std_m`); it is what makes the bias observable;
* :meth:`height` predicts the bias-free height forward to any time: h + ḣ·(t − t_sample).

Before the first frame the bias is unknown (its prior, the error model's standard
deviation): the approach segment is flown on the biased barometer, as a real one is.  The
paper uses "a Kalman filter to reduce the delay of the barometer" without giving its form;
this is the textbook constant-velocity one, with the bias state added because the
barometer here is not exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HeightConfig:
    delay_s: float = 0.3  # what the filter assumes of the barometer (its error model's)
    noise_std_m: float = 0.10
    bias_std_m: float = 3.1  # prior of the bias (its error model's); 0: no bias state
    accel_std: float = 0.5  # m/s^2, vertical accelerations on an approach
    # noise of a frame's height: m, plus m per km of distance, inflated for the frame-to-frame
    # correlation of the vision errors (measured: see VisionConfig's docstring)
    vision_std_m: tuple[float, float] = (0.3, 3.0)


class HeightFilter:
    """Call :meth:`update` with each barometer sample, :meth:`update_reference` with each
    frame's height, :meth:`height` for the estimate at any time."""

    def __init__(self, cfg: HeightConfig):
        self.cfg = cfg
        self.x: np.ndarray | None = None  # h, h', bias at self.t
        self.p = np.eye(3)
        self.t: float | None = None

    @property
    def bias(self) -> float:
        return float("nan") if self.x is None else float(self.x[2])

    def _predict(self, dt: float) -> None:
        f = np.array([[1.0, dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        g = np.array([dt * dt / 2.0, dt, 0.0])
        self.x = f @ self.x
        self.p = f @ self.p @ f.T + np.outer(g, g) * self.cfg.accel_std**2

    def _update(self, h_row: np.ndarray, z: float, r: float) -> None:
        s = float(h_row @ self.p @ h_row) + r
        k = self.p @ h_row / s
        self.x = self.x + k * (z - float(h_row @ self.x))
        self.p = self.p - np.outer(k, h_row @ self.p)

    def update(self, t_sample: float, z: float) -> None:
        r = max(self.cfg.noise_std_m, 1e-3) ** 2
        if self.x is None:
            # the first sample: the height is the reading less the bias's mean (zero)
            self.x = np.array([z, 0.0, 0.0])
            self.p = np.diag([r + self.cfg.bias_std_m**2, 4.0, self.cfg.bias_std_m**2])
            if self.cfg.bias_std_m > 0:
                self.p[0, 2] = self.p[2, 0] = -self.cfg.bias_std_m**2  # h = z − b: the two move together
            self.t = t_sample
            return
        dt = t_sample - self.t
        if dt <= 0:
            return
        self._predict(dt)
        self.t = t_sample
        self._update(np.array([1.0, 0.0, 1.0]), z, r)

    def vision_std(self, distance_m: float) -> float:
        a, b = self.cfg.vision_std_m
        d = max(float(distance_m), 0.0) if math.isfinite(distance_m) else 0.0
        return a + b * d / 1000.0

    def update_reference(self, t_meas: float, h: float, distance_m: float) -> None:
        """A height measured by other means (a camera frame exposed at ``t_meas``)."""
        if self.x is None or not math.isfinite(h) or self.cfg.bias_std_m <= 0:
            return
        self._update(np.array([1.0, t_meas - self.t, 0.0]), h, self.vision_std(distance_m) ** 2)

    def height_std(self) -> float:
        """The standard deviation of the height estimate (its bias's uncertainty included)."""
        return float("inf") if self.x is None else math.sqrt(max(float(self.p[0, 0]), 0.0))

    def height(self, t: float) -> float:
        if self.x is None:
            return float("nan")
        return float(self.x[0] + self.x[1] * (t - self.t))


__all__ = ["HeightConfig", "HeightFilter"]

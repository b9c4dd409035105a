"""Attitude from the rate gyros and the camera: a small Kalman filter per Euler angle.

Far from the runway the attitude from PnP on four distant corners is poorly conditioned
(roll most of all: the corners subtend a few degrees), and each frame's error is nearly
independent of the last.  Every aircraft also has rate gyros; the paper already takes u and
q from the instruments.  The filter integrates the Euler-angle kinematics driven by the
body rates p, q, r

    phi'   = p + tan(theta) (q sin(phi) + r cos(phi))
    theta' = q cos(phi) - r sin(phi)
    psi'   = (q sin(phi) + r cos(phi)) / cos(theta)

and corrects each angle with the vision angle when a valid frame arrives; between frames,
and through dropped or invalid ones, it predicts on the gyros alone.  Per angle the state is
the angle and the bias of its rate (a gyro's bias seen through the kinematics), so a biased
gyro does not leave a standing offset.  The vision noise grows with the distance to the
runway (``vision_std_deg`` + ``vision_std_per_km_deg`` per km of the estimated distance):
far out the gyros carry the attitude, close in the camera does.

A frame taken ``latency`` before it is processed is compared with the filter's own estimate
at the exposure time (kept in a short history), and the correction shifts the estimate now
and the history after it.

The gyros are instruments (:class:`specmon.sim.instruments.GyroModel`: a turn-on bias of
0.2 °/s per axis and 0.03 °/s/√Hz of noise, the MTi-30's), so the filter's rate noise and
its bias prior are the gyro's datasheet figures.

Alignment and hand-over: while the aircraft flies on the instruments (above 800 m) the
AHRS attitude (its own error: 0.5° in roll and pitch, 1° in heading) corrects the filter,
so the rate biases are learnt before vision engages; at engagement the angles keep what
the filter has, with the AHRS's uncertainty, and from then on only vision corrects them.

The tuning (``vision_std_per_km_deg`` = 1 deg/km) reflects the PnP roll measured open loop
on the nominal trajectory: about 0.03° per frame inside 200 m, 0.08° at 200-600 m and
0.2-0.4° at 600-800 m, correlated over about 0.2 s (so worth about three times that in a
filter at 20 Hz).  What the fusion does in the closed loop, with the instruments' errors,
is measured in docs/falsify.md (Table 3).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

ANGLES = ("phi", "theta", "psi")


@dataclass(frozen=True)
class AttitudeConfig:
    # which angles take the gyros; the others are the vision angle as it comes
    angles: tuple[str, ...] = ANGLES
    # the vision angle's noise the filter assumes: deg, plus deg per km of distance
    vision_std_deg: float = 0.05
    vision_std_per_km_deg: float = 1.0
    # angle random walk the filter allows for (the gyro's noise density), deg/sqrt(s)
    rate_noise_deg_sqrt_s: float = 0.03
    # rate bias: its prior (the gyro's bias repeatability, deg/s) and random walk (deg/s/sqrt(s));
    # 0 prior: no bias state
    bias_std_dps: float = 0.2
    bias_walk_dps_sqrt_s: float = 0.0005
    history_s: float = 1.0  # how far back a late frame may be compared


def euler_rates(angles_deg: np.ndarray, pqr_dps: np.ndarray) -> np.ndarray:
    """phi', theta', psi' (deg/s) from the body rates (deg/s) at the attitude (deg)."""
    phi, theta = math.radians(angles_deg[0]), math.radians(angles_deg[1])
    p, q, r = pqr_dps
    sp, cp = math.sin(phi), math.cos(phi)
    ct = max(math.cos(theta), 1e-3)
    qr = q * sp + r * cp
    return np.array([p + math.tan(theta) * qr, q * cp - r * sp, qr / ct])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a, float) + 180.0) % 360.0 - 180.0


class AttitudeFilter:
    """Call :meth:`reset` with the attitude at hand-over, :meth:`predict` every step with the
    gyro rates, :meth:`correct` with each valid vision attitude."""

    def __init__(self, cfg: AttitudeConfig = AttitudeConfig()):
        self.cfg = cfg
        self.fused = np.array([a in cfg.angles for a in ANGLES])
        self.t: float | None = None

    def reset(self, t: float, angles_deg, pqr_dps, angle_std_deg=0.05) -> None:
        cfg = self.cfg
        self.t = t
        self.a = np.asarray(angles_deg, float).copy()  # the angles
        self.b = np.zeros(3)  # the rate biases (deg/s)
        self.w = np.asarray(pqr_dps, float).copy()  # last gyro rates
        # per angle, the 2 x 2 covariance of (angle, bias): p[i] = [[aa, ab], [ab, bb]]
        self.p = np.zeros((3, 2, 2))
        self.p[:, 0, 0] = np.broadcast_to(np.asarray(angle_std_deg, float), (3,)) ** 2
        self.p[:, 1, 1] = cfg.bias_std_dps**2
        self.history: deque = deque([(t, self.a.copy())])

    def handover(self, angle_std_deg) -> None:
        """Vision takes over: the angles stay what the filter has, with ``angle_std_deg`` (per
        angle, or one for all) of uncertainty, and the rate biases learnt so far are kept."""
        self.p[:, 0, 0] = np.broadcast_to(np.asarray(angle_std_deg, float), (3,)) ** 2
        self.p[:, 0, 1] = self.p[:, 1, 0] = 0.0
        self.history = deque([(self.t, self.a.copy())])

    @property
    def angles(self) -> np.ndarray:
        return self.a.copy()

    def predict(self, t: float, pqr_dps) -> np.ndarray:
        """Advance to ``t`` on the gyros (trapezoidal in the rates)."""
        w = np.asarray(pqr_dps, float)
        dt = t - self.t
        if dt > 0:
            cfg = self.cfg
            mid = self.a + 0.5 * dt * (euler_rates(self.a, self.w) - self.b)
            rate = 0.5 * (euler_rates(self.a, self.w) + euler_rates(mid, w)) - self.b
            self.a = self.a + dt * rate
            f = np.array([[1.0, -dt], [0.0, 1.0]])
            q = np.diag([cfg.rate_noise_deg_sqrt_s**2 * dt, cfg.bias_walk_dps_sqrt_s**2 * dt])
            if cfg.bias_std_dps <= 0:
                f[0, 1], q[1, 1] = 0.0, 0.0
            self.p = f @ self.p @ f.T + q
            self.t = t
            self.history.append((t, self.a.copy()))
            while len(self.history) > 1 and self.history[1][0] < t - cfg.history_s:
                self.history.popleft()
        self.w = w
        return self.angles

    def _at(self, t: float) -> np.ndarray:
        """The filter's estimate at ``t`` (the newest kept not younger than ``t``)."""
        best = self.history[0][1]
        for ti, ai in self.history:
            if ti > t + 1e-9:
                break
            best = ai
        return best

    def vision_std(self, distance_m: float) -> float:
        d = max(float(distance_m), 0.0) if math.isfinite(distance_m) else 0.0
        return self.cfg.vision_std_deg + self.cfg.vision_std_per_km_deg * d / 1000.0

    def correct(self, t_meas: float, angles_deg, distance_m: float = 0.0, std_deg=None) -> np.ndarray:
        """Take the vision attitude of an image exposed at ``t_meas`` (noise from the distance),
        or another instrument's attitude with ``std_deg`` (per angle, or one for all);
        returns the innovation."""
        z = np.asarray(angles_deg, float)
        nu = _wrap(z - self._at(t_meas))
        std = self.vision_std(distance_m) if std_deg is None else np.asarray(std_deg, float)
        r = np.maximum(np.broadcast_to(std, (3,)), 1e-3) ** 2
        s = self.p[:, 0, 0] + r
        k = self.p[:, :, 0] / s[:, None]  # (3, 2): gains on angle and bias
        da = np.where(self.fused, k[:, 0] * nu, _wrap(z - self.a))  # unfused: the vision angle
        self.a = self.a + da
        if self.cfg.bias_std_dps > 0:
            self.b = self.b + np.where(self.fused, k[:, 1] * nu, 0.0)
        self.p = self.p - k[:, :, None] * self.p[:, 0, None, :]
        for i in np.flatnonzero(~self.fused):
            self.p[i] = np.diag([r[i], self.cfg.bias_std_dps**2])
        # the history after the exposure moves with the estimate
        for i, (ti, ai) in enumerate(self.history):
            if ti >= t_meas - 1e-9:
                self.history[i] = (ti, ai + da)
        return nu


__all__ = ["ANGLES", "AttitudeConfig", "AttitudeFilter", "euler_rates"]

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

:class:`Gyro` is the instrument: the true body rates plus, as configured, a constant bias and
white noise (off by default: the instruments of the paper's loop are exact, as u and q are).

Alignment and hand-over: while the aircraft flies on the instruments (above 800 m) their
attitude (an AHRS, ``instrument_std_deg``) corrects the filter, so the rate biases are learnt
before vision engages; at engagement the angles are the instruments' with
``handover_std_deg`` of uncertainty, and from then on only vision corrects them.

Why it is on by default (``VisionConfig(fuse_gyros=True)``), measured on the nominal JSBSim
approach (KARB 06, ``bench/bench_vision.py --only table3``), mean / std of |error| over
x < 800 m, deg; the paper's Table 3 in brackets:

============  ==================  ==================  ==================
row           theta               phi                 psi
============  ==================  ==================  ==================
vision, PnP   0.050 / 0.079       0.071 / 0.078       0.007 / 0.006
+ gyros       0.007 / 0.005       0.010 / 0.008       0.002 / 0.001
(paper)       (0.058 / 0.089)     (0.069 / 0.016)     (0.043 / 0.065)
baro, PnP     0.039 / 0.039       0.073 / 0.068       0.007 / 0.008
+ gyros       0.005 / 0.005       0.015 / 0.010       0.003 / 0.003
(paper)       (0.071 / 0.106)     (0.104 / 0.153)     (0.038 / 0.056)
============  ==================  ==================  ==================

Roll alone (``angles=("phi",)``) gave phi 0.016 / 0.013 and 0.018 / 0.011 and left theta as
it was; theta gains most from the gyros during the frames lost just after engagement.  With a
biased, noisy gyro (``gyro_bias_dps=(0.03, -0.03, 0.02)``, ``gyro_noise_dps=0.02``) phi was
0.018 / 0.013 and 0.015 / 0.011, theta 0.007 / 0.005 and 0.006 / 0.006: the bias states take
the bias out.  x, y, h are not filtered; they move with the trajectory (the controllers act on
a steadier attitude) by as much as any change of the loop moves them, and stay within the
paper's.  The tuning (``vision_std_per_km_deg`` = 1 deg/km) reflects the PnP roll measured
open loop on the same trajectory: about 0.03° per frame inside 200 m, 0.08° at 200-600 m and
0.2-0.4° at 600-800 m, correlated over about 0.2 s (so worth about three times that in a
filter at 20 Hz).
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
    # angle random walk the filter allows for (gyro noise, integration between samples), deg/sqrt(s)
    rate_noise_deg_sqrt_s: float = 0.02
    # rate bias: its prior (deg/s) and random walk (deg/s/sqrt(s)); 0 prior: no bias state
    bias_std_dps: float = 0.05
    bias_walk_dps_sqrt_s: float = 0.0005
    # before vision engages the instruments' attitude (an AHRS) corrects the filter, with this noise
    instrument_std_deg: float = 0.1
    handover_std_deg: float = 0.05  # the attitude's uncertainty when vision takes over
    history_s: float = 1.0  # how far back a late frame may be compared
    # the instrument (simulation): gyro bias per axis p, q, r (deg/s) and white noise (deg/s a sample)
    gyro_bias_dps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyro_noise_dps: float = 0.0


class Gyro:
    """Rate gyros: the true p, q, r plus bias and white noise (deg/s)."""

    def __init__(self, cfg: AttitudeConfig, rng: np.random.Generator | None = None):
        self.bias = np.asarray(cfg.gyro_bias_dps, float)
        self.noise = float(cfg.gyro_noise_dps)
        self.rng = rng if rng is not None else np.random.default_rng(0)

    def read(self, p: float, q: float, r: float) -> np.ndarray:
        out = np.array([p, q, r], float) + self.bias
        if self.noise > 0:
            out = out + self.noise * self.rng.standard_normal(3)
        return out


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

    def reset(self, t: float, angles_deg, pqr_dps, angle_std_deg: float = 0.05) -> None:
        cfg = self.cfg
        self.t = t
        self.a = np.asarray(angles_deg, float).copy()  # the angles
        self.b = np.zeros(3)  # the rate biases (deg/s)
        self.w = np.asarray(pqr_dps, float).copy()  # last gyro rates
        # per angle, the 2 x 2 covariance of (angle, bias): p[i] = [[aa, ab], [ab, bb]]
        self.p = np.zeros((3, 2, 2))
        self.p[:, 0, 0] = angle_std_deg**2
        self.p[:, 1, 1] = cfg.bias_std_dps**2
        self.history: deque = deque([(t, self.a.copy())])

    def handover(self, angles_deg, angle_std_deg: float = 0.05) -> None:
        """Take the attitude at hand-over (and its uncertainty) as the angles, keeping the
        rate biases learnt so far."""
        self.a = np.asarray(angles_deg, float).copy()
        self.p[:, 0, 0] = angle_std_deg**2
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

    def correct(self, t_meas: float, angles_deg, distance_m: float = 0.0, std_deg: float | None = None
                ) -> np.ndarray:
        """Take the vision attitude of an image exposed at ``t_meas`` (noise from the distance,
        or ``std_deg``); returns the innovation."""
        z = np.asarray(angles_deg, float)
        nu = _wrap(z - self._at(t_meas))
        r = (self.vision_std(distance_m) if std_deg is None else float(std_deg)) ** 2
        s = self.p[:, 0, 0] + r
        k = self.p[:, :, 0] / s[:, None]  # (3, 2): gains on angle and bias
        da = np.where(self.fused, k[:, 0] * nu, _wrap(z - self.a))  # unfused: the vision angle
        self.a = self.a + da
        if self.cfg.bias_std_dps > 0:
            self.b = self.b + np.where(self.fused, k[:, 1] * nu, 0.0)
        self.p = self.p - k[:, :, None] * self.p[:, 0, None, :]
        self.p[~self.fused] = np.diag([r, self.cfg.bias_std_dps**2])
        # the history after the exposure moves with the estimate
        for i, (ti, ai) in enumerate(self.history):
            if ti >= t_meas - 1e-9:
                self.history[i] = (ti, ai + da)
        return nu


__all__ = ["ANGLES", "AttitudeConfig", "AttitudeFilter", "Gyro", "euler_rates"]

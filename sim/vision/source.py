"""The vision estimator behind the seam: :class:`VisionStateSource` (a ``StateSource``).

At each control step it reads the instruments (the true state: u, q and the other rates,
and the barometer's delayed height), and at the camera's frame rate it renders the image
the tail camera sees from the true pose (as it was ``latency_s`` ago; frames may be lost)
and runs the estimator on it.  The controllers get x, y, h, theta, phi, psi from vision
(h from the delay-compensated barometer when ``use_baro``), u and q from the instruments,
as in the paper.  The attitude is the vision attitude fused with the rate gyros
(:mod:`.attitude`; ``fuse_gyros``, on by default: roll error over the final 800 m 0.071 ±
0.078° → 0.010 ± 0.008°), predicted on the gyros between frames and through lost ones.

Engagement: the paper's landmarks are defined below 800 m (§II.A), so above
``engage_x_m`` the source passes the instruments through (a GPS/ILS-coupled phase;
``extra['mode'] == 'instruments'``) and engages vision once the aircraft is inside it,
seeding the best reference from the instruments' distance at that moment.

When the runway is not in view (or not found), the estimate is ``valid=False``: the last
good estimate is held, with x carried forward by the measured speed (the attitude by the
gyros when ``fuse_gyros``), and the confidence decays with its age (time constant
``hold_tau_s``).  What to do then is the controllers' choice; the paper's system had no
fallback (its failures with vision follow oscillations that take the runway out of view).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from ..camera import Camera, Disturbances, Pose
from ..seam import AircraftState
from .attitude import ANGLES, AttitudeConfig, AttitudeFilter, Gyro
from .baro import BaroConfig, Barometer, DelayCompensator
from .estimator import EstimatorConfig, VisionEstimator
from .references import StackConfig, cached_scene, cached_stack


@dataclass(frozen=True)
class VisionConfig:
    camera: Camera = field(default_factory=Camera)
    disturbances: Disturbances = field(default_factory=Disturbances)
    use_baro: bool = True
    frame_rate_hz: float = 30.0
    engage_x_m: float = 800.0
    hold_tau_s: float = 1.0
    scene_seed: int = 0
    stack: StackConfig = field(default_factory=StackConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    baro: BaroConfig = field(default_factory=BaroConfig)
    # attitude: the vision angles fused with the rate gyros (:mod:`.attitude`), or as they come
    fuse_gyros: bool = True
    attitude: AttitudeConfig = field(default_factory=AttitudeConfig)


class VisionStateSource:
    """Camera + vision estimator in the loop."""

    name = "vision"

    def __init__(self, config: VisionConfig | None = None, **overrides):
        cfg = config or VisionConfig()
        self.config = replace(cfg, **overrides) if overrides else cfg
        self.runway = None

    def reset(self, runway, seed: int) -> None:
        cfg = self.config
        self.runway = runway
        self.scene = cached_scene(runway, cfg.scene_seed)
        self.stack = cached_stack(runway, cfg.camera, cfg.scene_seed, cfg.stack)
        m = cfg.disturbances.misalignment_deg
        # the camera as installed; the estimator only knows the nominal one
        self.true_camera = replace(cfg.camera, mount=cfg.camera.mount.misaligned(*m))
        self.estimator = VisionEstimator(self.stack, cfg.camera, cfg.estimator)
        rng = np.random.default_rng(seed)
        self.rng_noise, self.rng_drop, rng_baro = (np.random.default_rng(s) for s in rng.integers(0, 2**32, 3))
        self.barometer = Barometer(cfg.baro, rng_baro)
        self.baro_kf = DelayCompensator(cfg.baro)
        # drawn after the three above, so that adding it left their streams as they were
        self.gyro = Gyro(cfg.attitude, np.random.default_rng(rng.integers(0, 2**32)))
        self.attitude = AttitudeFilter(cfg.attitude)
        self.history: deque = deque()
        self.engaged = False
        self.next_frame_t = -math.inf
        self.last: Pose | None = None
        self.last_t = 0.0
        self.last_good_t = 0.0
        self.valid = False
        self.last_est = None
        self.frames = self.dropped = self.invalid = 0

    def describe(self) -> dict:
        """What the trace's metadata records about this source."""
        cfg = self.config
        k, m = cfg.camera.intrinsics, cfg.camera.mount
        out = {"camera": {"width": k.width, "height": k.height, "hfov_deg": k.hfov_deg,
                          "mount_position_m": list(m.position_m), "mount_pitch_deg": m.pitch_deg},
               "disturbances": {f: getattr(cfg.disturbances, f) for f in cfg.disturbances.__dataclass_fields__},
               "use_baro": cfg.use_baro, "frame_rate_hz": cfg.frame_rate_hz, "engage_x_m": cfg.engage_x_m,
               "fuse_gyros": cfg.fuse_gyros and list(cfg.attitude.angles)}
        if self.runway is not None:
            out |= {"frames": self.frames, "frames_dropped": self.dropped, "frames_invalid": self.invalid,
                    "references": len(self.stack)}
        return out

    def _state_at(self, t: float) -> AircraftState:
        """The newest recorded true state not younger than ``t`` (the image's exposure time)."""
        while len(self.history) > 1 and self.history[1].t <= t:
            self.history.popleft()
        return self.history[0]

    def observe(self, truth: AircraftState) -> AircraftState:
        if self.runway is None:
            raise RuntimeError("VisionStateSource.observe called before reset(runway, seed)")
        cfg, t = self.config, truth.t
        self.history.append(truth)
        t_sample, z = self.barometer.read(t, truth.h)
        self.baro_kf.update(t_sample, z)
        att, angles = self.attitude, (truth.phi, truth.theta, truth.psi)
        gyro = self.gyro.read(truth.p, truth.q, truth.r)
        if att.t is None:
            att.reset(t, angles, gyro, cfg.attitude.instrument_std_deg)
        else:
            att.predict(t, gyro)
        if not self.engaged:
            if truth.x > cfg.engage_x_m:
                # the instruments' attitude aligns the gyros (their biases) until vision engages
                att.correct(t, angles, std_deg=cfg.attitude.instrument_std_deg)
                return truth.with_(extra={"mode": "instruments"})
            self.engaged = True
            self.estimator.reset(x_hint=truth.x, prior=Pose.from_state(truth))
            self.last, self.last_t, self.last_good_t = Pose.from_state(truth), t, t
            self.next_frame_t = t
            att.handover(angles, cfg.attitude.handover_std_deg)
        frame = False
        if t >= self.next_frame_t - 1e-9:
            # a camera slower than the control loop skips steps; a faster one is read once a step
            self.next_frame_t = max(self.next_frame_t + 1.0 / cfg.frame_rate_hz, t)
            if self.rng_drop.random() < cfg.disturbances.drop_prob:
                self.dropped += 1
            else:
                frame = True
                self._process(t, truth)
        return self._output(truth, frame)

    def _process(self, t: float, truth: AircraftState) -> None:
        cfg = self.config
        t_img = t - cfg.disturbances.latency_s
        seen = self._state_at(t_img)
        image = self.scene.view(self.true_camera, Pose.from_state(seen), cfg.disturbances, self.rng_noise)
        h_baro = self.baro_kf.height(t_img) if cfg.use_baro else None
        x_dr = self.last.x - truth.u * (t - self.last_t) if self.last is not None else None
        est = self.estimator.process(image, t, h_baro, x_hint=x_dr)
        self.frames += 1
        self.last_est = est
        self.valid = est.valid
        if est.valid:
            self.last, self.last_t, self.last_good_t = est.pose, t, t
            v = est.pose
            self.attitude.correct(t_img, (v.phi, v.theta, v.psi), v.x)
        else:
            self.invalid += 1

    def _output(self, truth: AircraftState, frame: bool) -> AircraftState:
        cfg, t = self.config, truth.t
        p = self.last
        x = p.x - truth.u * math.cos(math.radians(truth.theta)) * (t - self.last_t)
        h = p.h
        if cfg.use_baro:
            hb = self.baro_kf.height(t)
            h = hb if math.isfinite(hb) else h
        age = t - self.last_good_t
        est = self.last_est
        conf = (est.confidence if est is not None and est.valid else 1.0) * math.exp(-age / cfg.hold_tau_s)
        extra = {"mode": "vision" if self.valid else "hold", "frame": frame,
                 "ref_index": -1 if est is None else est.ref_index,
                 "landmark_set": "" if est is None else est.landmark_set,
                 "inliers": 0 if est is None else est.inliers,
                 "reason": "" if est is None else est.reason}
        att = {a: getattr(p, a) for a in ANGLES}
        if cfg.fuse_gyros:
            att |= {a: float(v) for a, v, f in zip(ANGLES, self.attitude.angles, self.attitude.fused) if f}
        return truth.with_(x=x, y=p.y, h=h, **att,
                           valid=self.valid or est is None, confidence=float(conf), extra=extra)

"""The vision estimator behind the seam: :class:`VisionStateSource` (a ``StateSource``).

Nothing of the simulator's truth reaches the controllers except through an instrument of
:mod:`specmon.sim.instruments` (each with its error model) or a camera frame.  At each
control step the source reads the instruments; the camera takes frames at its own rate
(``frame_rate_hz``, 30 by default: 1 or 2 frames fall in each 50 ms control step, each
rendered from the true pose at its exposure time) and the estimator processes them in
order.  What the controllers get:

* **before the hand-over** (the GNSS x above ``engage_x_m``: the paper's approach segment,
  flown on "GPS and other aircraft instrument data"): x, y from the GNSS, h from the
  barometer, the attitude from the gyros corrected by the AHRS, u from the GNSS velocity,
  q from the gyro.  ``extra['mode'] == 'instruments'``; the estimate is valid.
* **at the hand-over**: the estimator is seeded with that instrument pose (the GNSS
  position, metres off, not the truth) as its prior and reference index.
* **after it**: x, y, θ, φ, ψ from the frames (the attitude fused with the gyros,
  :mod:`.attitude`), h from the barometer with its delay compensated and its bias learnt
  from the frames' heights (:mod:`.baro`; or the vision h with ``use_baro=False``), u and q
  from the instruments (as the paper takes them).  Between frames, and through frames that
  are lost or give no pose, x and y are dead-reckoned from the last pose with the measured
  u and the *estimated* attitude: x' = -u cos θ, y' = -u cos θ sin ψ (ψ positive nose
  right, y positive left).

Each frame's pose is checked against the source's own prediction (the last fix dead-reckoned,
its uncertainty grown by the GNSS velocity's and the AHRS heading's errors since): one further
than ``gate_sigma`` standard deviations is a false registration and is refused; after
``gate_patience`` refusals in a row the camera is believed (the prediction is then what is
wrong: an instrument error beyond its model).  (Measured: 0.6 s after a hand-over with the AHRS heading
1.5° off, the estimator's own gate, widened by the frames lost since, let a pose 26 m off
in y through and Φ2 failed; the source's gate refuses it.)

The estimate is valid (``valid`` and the trace's ``est_valid``) only when the newest frame
gave a pose: from the hand-over to the first good frame it is not (``mode == 'prior'``,
the hand-over prior dead-reckoned), nor after a frame that was dropped or gave no pose
(``mode == 'hold'``); the trace's metadata lists every such stretch.  What to do then is
the controllers' choice; the paper's system had no fallback (its failures with vision
follow oscillations that take the runway out of view).

``VisionConfig(instruments=Instruments.ideal())`` gives exact instruments (truth for the
hand-over prior, the AHRS, u, q and an exact barometer): an option for comparison,
labelled ``ideal`` in the trace, never the default.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from ..camera import Camera, Disturbances, Pose
from ..instruments import InstrumentSet, Instruments, Readings
from ..seam import AircraftState
from .attitude import ANGLES, AttitudeConfig, AttitudeFilter
from .baro import HeightConfig, HeightFilter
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
    # the frames' heights that calibrate the barometer's bias: their noise (m, m per km)
    vision_height_std_m: tuple[float, float] = (0.3, 3.0)
    baro_feedback_std_m: float = 1.0  # the barometer feeds the pose once its height is known to this
    # a frame's pose further from the source's own prediction than this many standard deviations
    # is refused (a false registration the estimator's looser gates let through)
    gate_sigma: float = 4.0
    # ... unless that many poses in a row were refused: then the prediction is what is wrong
    # (an instrument error beyond its model) and the camera is believed
    gate_patience: int = 15
    # the noise of a frame's x and y: m plus a fraction of the distance (Table 3 by distance)
    pose_std_x: tuple[float, float] = (2.0, 0.015)
    pose_std_y: tuple[float, float] = (0.3, 0.002)
    # attitude: the vision angles fused with the rate gyros (:mod:`.attitude`), or as they come
    fuse_gyros: bool = True
    attitude: AttitudeConfig = field(default_factory=AttitudeConfig)
    instruments: Instruments = field(default_factory=Instruments)


class VisionStateSource:
    """Camera + vision estimator + instruments in the loop."""

    name = "vision"

    def __init__(self, config: VisionConfig | None = None, **overrides):
        cfg = config or VisionConfig()
        self.config = replace(cfg, **overrides) if overrides else cfg
        self.runway = None

    @property
    def label(self) -> str:
        return "vision (ideal instruments)" if self.config.instruments.is_ideal else "vision"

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
        self.rng_noise, self.rng_drop, rng_instruments = (np.random.default_rng(s) for s in rng.integers(0, 2**32, 3))
        spec = cfg.instruments
        self.instruments = InstrumentSet(spec, rng_instruments)
        # the filters assume what the instruments' error models say
        b = spec.baro
        self.height = HeightFilter(HeightConfig(delay_s=b.delay_s, noise_std_m=b.noise_std_m,
                                                bias_std_m=b.bias_std_m, vision_std_m=cfg.vision_height_std_m))
        g = spec.gyro
        att_cfg = replace(cfg.attitude, bias_std_dps=g.bias_repeatability_dps if g.bias_dps is None else 0.0,
                          rate_noise_deg_sqrt_s=max(g.noise_density_dps_rthz, 0.005))
        self.attitude = AttitudeFilter(att_cfg)
        self.ahrs_std = np.maximum(spec.ahrs.std_deg, 0.01)
        self.history: deque = deque()
        self.engaged = False
        self.t_engaged: float | None = None
        self.next_frame_t = math.inf
        self.last: Pose | None = None  # the last pose (prior, then each good frame's)
        self.last_t = 0.0
        self.dr: list[float] | None = None  # dead reckoning: x, y, t
        self.frame_ok = False  # the newest frame gave a pose
        self.had_pose = False  # some frame has given a pose since the hand-over
        self.last_good_t = 0.0
        self.last_est = None
        self.last_readings: Readings | None = None
        self.prior: Pose | None = None
        self.handover_errors: dict | None = None  # the instruments' errors when vision took over
        self.frames = self.dropped = self.invalid = self.refused = 0
        self.refused_in_row = 0
        self.t_last = None
        self.fix_std = (0.0, 0.0)  # std of x, y at the last fix (the prior, then each accepted pose)

    def describe(self) -> dict:
        """What the trace's metadata records about this source."""
        cfg = self.config
        k, m = cfg.camera.intrinsics, cfg.camera.mount
        out = {"label": self.label,
               "camera": {"width": k.width, "height": k.height, "hfov_deg": k.hfov_deg,
                          "mount_position_m": list(m.position_m), "mount_pitch_deg": m.pitch_deg},
               "disturbances": {f: getattr(cfg.disturbances, f) for f in cfg.disturbances.__dataclass_fields__},
               "use_baro": cfg.use_baro, "frame_rate_hz": cfg.frame_rate_hz, "engage_x_m": cfg.engage_x_m,
               "fuse_gyros": cfg.fuse_gyros and list(cfg.attitude.angles),
               "instruments": cfg.instruments.describe()}
        if self.runway is not None:
            taken = self.frames + self.dropped
            span = (self.t_last - self.t_engaged) if self.t_engaged is not None and self.t_last is not None else 0.0
            out |= {"frames": self.frames, "frames_dropped": self.dropped, "frames_invalid": self.invalid,
                    "frames_refused": self.refused,
                    "frames_with_pose": self.frames - self.invalid,
                    "camera_rate_hz": taken / span if span > 0 else None,
                    "references": len(self.stack),
                    "instrument_errors": self.handover_errors or self.instruments.errors(),
                    "baro_bias_estimate_m": self.height.bias,
                    "handover": None if self.prior is None else
                    {"t": self.t_engaged, "prior": dict(zip(("x", "y", "h", "phi", "theta", "psi"),
                                                            map(float, self.prior.as_tuple())))}}
        return out

    # --- the truth the camera films: only for rendering -----------------------------------
    def _pose_at(self, t: float) -> Pose:
        """The true pose at ``t`` (an exposure time between two control steps: interpolated)."""
        h = self.history
        while len(h) > 2 and h[1].t <= t:
            h.popleft()
        a = h[0]
        b = next((s for s in h if s.t >= t), h[-1])
        if b.t <= a.t or t <= a.t:
            return Pose.from_state(a if t <= a.t else b)
        w = (t - a.t) / (b.t - a.t)
        pa, pb = Pose.from_state(a).as_tuple(), Pose.from_state(b).as_tuple()
        mix = [x + w * (y - x) for x, y in zip(pa, pb)]
        mix[5] = pa[5] + w * ((pb[5] - pa[5] + 180.0) % 360.0 - 180.0)  # heading across ±180
        return Pose(*mix)

    # --- one control step -----------------------------------------------------------------
    def observe(self, truth: AircraftState) -> AircraftState:
        if self.runway is None:
            raise RuntimeError("VisionStateSource.observe called before reset(runway, seed)")
        cfg, t = self.config, truth.t
        dt = 0.0 if self.t_last is None else t - self.t_last
        self.t_last = t
        self.history.append(truth)
        while len(self.history) > 2 and self.history[1].t < t - 2.0:  # frames look back by their latency
            self.history.popleft()
        r = self.instruments.read(truth, dt)  # everything below sees the aircraft through r or a frame
        self.last_readings = r
        self.height.update(r.baro_t, r.baro_h)
        att = self.attitude
        if att.t is None:
            att.reset(t, r.ahrs_deg, r.pqr_dps, self.ahrs_std)
        else:
            att.predict(t, r.pqr_dps)
        if not self.engaged:
            if r.gnss_xy[0] > cfg.engage_x_m:
                # the AHRS attitude aligns the gyros (their biases) until vision engages
                att.correct(t, r.ahrs_deg, std_deg=self.ahrs_std)
                return self._state(t, r, r.gnss_xy[0], r.gnss_xy[1], self._height(t, None), att.angles,
                                   True, 1.0, {"mode": "instruments"})
            self._hand_over(t, r)
        while self.next_frame_t <= t + 1e-9:
            tk = self.next_frame_t
            self.next_frame_t += 1.0 / cfg.frame_rate_hz
            if self.rng_drop.random() < cfg.disturbances.drop_prob:
                self.dropped += 1
                self.frame_ok = False
            else:
                self._process(tk, r)
        return self._output(t, r)

    def _height(self, t: float, vision_h: float | None) -> float:
        if self.config.use_baro or vision_h is None:
            return self.height.height(t)
        return vision_h

    def _hand_over(self, t: float, r: Readings) -> None:
        """Vision takes over, seeded with the instruments' pose (GNSS, barometer, AHRS)."""
        self.engaged, self.t_engaged = True, t
        self.handover_errors = self.instruments.errors()
        a = self.attitude.angles
        x, y = r.gnss_xy
        self.prior = Pose(x, y, self.height.height(t), *a)
        self.estimator.reset(x_hint=x, prior=self.prior)
        self.last, self.last_t, self.last_good_t = self.prior, t, t
        self.dr = [x, y, t]
        sigma = self.config.instruments.gnss.position_std_m
        self.fix_std = (sigma, sigma)
        self.attitude.handover(self.ahrs_std)
        self.next_frame_t = t  # the first frame at the hand-over

    def _dead_reckon(self, t: float, u: float) -> tuple[float, float]:
        """x, y carried from the last pose to ``t`` on the measured u and the estimated attitude."""
        x, y, t0 = self.dr
        if t > t0:
            phi, theta, psi = (math.radians(v) for v in self.attitude.angles)
            ground = u * math.cos(theta) * (t - t0)
            x, y = x - ground * math.cos(psi), y - ground * math.sin(psi)
            self.dr = [x, y, t]
        return x, y

    def _process(self, tk: float, r: Readings) -> None:
        """One frame exposed at ``tk`` (the image is ``latency_s`` older than the system believes)."""
        cfg = self.config
        seen = self._pose_at(tk - cfg.disturbances.latency_s)
        image = self.scene.view(self.true_camera, seen, cfg.disturbances, self.rng_noise)
        # the barometer's height goes into the pose once its bias is known well enough (before
        # that a bias of metres would pull the pose, and the jump gates would throw it out)
        h_baro = self.height.height(tk) if cfg.use_baro and self.height.height_std() < cfg.baro_feedback_std_m else None
        x_dr, _ = self._dead_reckon(tk, r.u)
        est = self.estimator.process(image, tk, h_baro, x_hint=x_dr)
        self.frames += 1
        self.last_est = est
        self.frame_ok = est.valid
        if est.valid and self.refused_in_row < cfg.gate_patience and not self._plausible(est.pose, tk, r.u):
            # refused (the estimator keeps its own state: if it was right, it says so again)
            self.refused += 1
            self.refused_in_row += 1
            self.frame_ok = False
            self.last_est = replace(est, valid=False, reason="off the prediction")
        elif est.valid:
            self.refused_in_row = 0
        if not self.frame_ok:
            self.invalid += 1
            return
        self.had_pose = True
        self.last, self.last_t, self.last_good_t = est.pose, tk, tk
        self.dr = [est.pose.x, est.pose.y, tk]
        self.fix_std = (self._std(cfg.pose_std_x, est.pose.x), self._std(cfg.pose_std_y, est.pose.x))
        v = est.pose_vision or est.pose
        self.attitude.correct(tk, (v.phi, v.theta, v.psi), v.x)
        if cfg.use_baro:
            self.height.update_reference(tk, v.h, v.x)

    @staticmethod
    def _std(model: tuple[float, float], distance: float) -> float:
        return model[0] + model[1] * max(float(distance), 0.0)

    def _plausible(self, pose: Pose, t: float, u: float) -> bool:
        """Whether ``pose`` is within ``gate_sigma`` of the dead-reckoned prediction: the last
        fix's uncertainty, grown by the speed's (x) and the heading's (y) since, and the frame's."""
        cfg = self.config
        x_dr, y_dr = self._dead_reckon(t, u)
        age = max(t - self.last_t, 0.0)
        yaw = math.radians(float(cfg.instruments.ahrs.yaw_std_deg))
        sx = math.hypot(math.hypot(self.fix_std[0], cfg.instruments.gnss.velocity_std_ms * age),
                        self._std(cfg.pose_std_x, x_dr))
        sy = math.hypot(math.hypot(self.fix_std[1], u * yaw * age), self._std(cfg.pose_std_y, x_dr))
        k = cfg.gate_sigma
        return abs(pose.x - x_dr) <= k * sx and abs(pose.y - y_dr) <= k * sy

    def _output(self, t: float, r: Readings) -> AircraftState:
        cfg = self.config
        p = self.last
        x, y = self._dead_reckon(t, r.u)
        h = self._height(t, p.h)
        if not math.isfinite(h):
            h = p.h
        age = t - self.last_good_t
        est = self.last_est
        mode = "vision" if self.frame_ok else ("hold" if self.had_pose else "prior")
        conf = (est.confidence if est is not None and est.valid else 1.0) * math.exp(-age / cfg.hold_tau_s)
        if not self.had_pose:
            conf = 0.0
        extra = {"mode": mode, "ref_index": -1 if est is None else est.ref_index,
                 "landmark_set": "" if est is None else est.landmark_set,
                 "inliers": 0 if est is None else est.inliers,
                 "reason": "" if est is None else est.reason}
        angles = np.array([getattr(p, a) for a in ANGLES], float)
        if cfg.fuse_gyros:
            angles = np.where(self.attitude.fused, self.attitude.angles, angles)
        return self._state(t, r, x, y, h, angles, mode == "vision", float(conf), extra)

    @staticmethod
    def _state(t: float, r: Readings, x: float, y: float, h: float, angles, valid: bool, confidence: float,
               extra: dict) -> AircraftState:
        """What the controllers see, built from estimates and readings only (v, w and the
        geodetic position are not estimated: NaN)."""
        p, q, rr = (float(v) for v in r.pqr_dps)
        phi, theta, psi = (float(v) for v in angles)
        nan = float("nan")
        return AircraftState(t=t, x=float(x), y=float(y), h=float(h), u=float(r.u), v=nan, w=nan,
                             phi=phi, theta=theta, psi=psi, p=p, q=q, r=rr, valid=valid,
                             confidence=confidence, extra=extra)


__all__ = ["VisionConfig", "VisionStateSource"]

"""The vision pipeline: frame -> landmarks -> pose (paper §II.A), one frame at a time.

Each frame: the runway's region (:mod:`.localise`), SIFT registration against the stack
(:mod:`.register`), refined on the intensities (:mod:`.align`), the landmarks filtered
(:mod:`.tracker`), the pose (:mod:`.pose`), gated against the last one.  Two departures
from the paper, each measured in bench/bench_vision.py:

* between SIFT registrations (one frame in ``sift_every``), while the landmarks are
  tracked and the runway is large in the image, a frame is registered by the intensity
  alignment alone, started where the tracker predicts the landmarks, and falls back to
  SIFT when that does not hold.  A frame then costs a third of a SIFT one; the estimates are
  as accurate (on the frames both give a pose) and more frames have one.  Far out, where
  the runway is small, SIFT registers every frame (``sift_every_far``, 1): tracked for longer
  the scale drifts (x twice as far off at 600-800 m with one in five), and one in two, which
  halves the far frames' SIFT (1.2x less CPU a run), widened Table 3's spread beyond the
  accuracy guard's limits on twenty seeds (x std +21 %, h std +34 % against fff0a7d, where
  every frame's SIFT gives -1 % and -5 %);
* without a warm start (the hand-over, three frames lost) the runway is looked for where the
  estimator's prior pose puts it, with a margin for that pose's error (before the first pose
  after the hand-over the features are then fitted by RANSAC, after it guided from that
  pose: see ``process``): far out the region the paper's cold start needs (the reference's,
  widened) was four to ten times larger, and SIFT on it, at the far references' enlargement
  of 3, cost 110-120 ms a frame against 10-30 ms; a run that starts deviated loses the
  runway for a hundred frames far out and paid it on each. The prior can be wrong (a false
  registration the jump gate let through, drifting: on Table 3's nominal run with seed 3 the
  last good pose was 39 m low, the runway never where it put it, and the estimate never came
  back), so after ``prior_tries`` cold frames in a row without a pose the reference's
  widened region is searched again, then again after 4, 8, 16, 16, ... more (``wide_gap``):
  it costs 130-160 ms a frame far out and, where the far runway is too small to register, it
  finds no more than the prior's region;
* poses refused as jumps that agree with each other for ``reacquire_frames`` frames replace
  the pose they were gated against: one false registration accepted far out (11 inliers, x
  21 m short) otherwise made every later frame a "jump" and the estimate never recovered.
  Until then the cold frames look for the runway where the track of refused poses puts it
  (in a region no larger than the cold one: a false pose can put the runway anywhere, at any
  size), and a refused pose that none continues for as many frames is forgotten.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..camera import Camera, Pose
from .features import detect
from .frame import Frame, as_frame
from .localise import Localiser, PredictedLocaliser
from .pose import PoseConfig, refine_with_height, solve_pose
from .references import ReferenceStack
from .register import RegisterConfig, Registration, align_from, landmarks_in_frame, refine_ecc, register, track_ecc
from .tracker import LandmarkTracker, TrackerConfig


@dataclass(frozen=True)
class EstimatorConfig:
    register: RegisterConfig = field(default_factory=RegisterConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    pose: PoseConfig = field(default_factory=PoseConfig)
    lost_frames_cold: int = 3  # after this many frames without the runway, drop the warm start
    # a pose that moves further than this from the previous one in one frame is a false
    # registration (the aircraft cannot): deg, and m plus a fraction of the distance
    jump_deg: float = 3.0
    jump_x: tuple[float, float] = (8.0, 0.02)
    jump_yh: tuple[float, float] = (3.0, 0.01)
    # poses refused as jumps that agree with each other for this many frames in a row are a
    # track of their own: the gate's reference (the last good pose, or the hand-over prior)
    # was the wrong one, and the estimator takes the new track; a track not continued for
    # this many frames is forgotten
    reacquire_frames: int = 5
    # SIFT registration on one frame in this many; on the others, while the landmarks are
    # tracked, the intensity alignment alone from where the tracker predicts them (1: SIFT
    # on every frame, as the paper); a tracked frame that correlates less than
    # track_min_correlation or moves the landmarks by more than track_px falls back to SIFT
    sift_every: int = 5
    track_min_correlation: float = 0.9
    track_px: float = 6.0
    # ... and only where the runway region is at least this large in the image: smaller (on
    # KARB 06, beyond about 400 m) the alignment alone left x twice as far off (10 m against
    # 5 m at 600-800 m), its scale barely constrained, each tracked frame inheriting the last
    track_min_side_px: int = 64
    # ... there SIFT on one frame in this many (1: on every frame; 2 is 1.2x faster a run and
    # fails the Table 3 guard on x and h spread, see the module docstring)
    sift_every_far: int = 1
    # without a warm start the runway is looked for where the pose
    # expected puts it (the prior carried to the predicted distance), this many pixels off
    # at most beyond the localiser's margin: the instruments' pose at the hand-over (AHRS yaw
    # 1° RMS, roll and pitch 0.5°, sim/instruments.py: 3° is 29 px at the default camera's
    # 554 px focal length), then the last good pose (measured within 8 px after 30 lost frames)
    prior_px: tuple[float, float] = (30.0, 10.0)
    # ... for this many cold frames in a row; then the reference's widened region on one
    # cold frame, again after wide_gap[0] more, the gap doubling up to wide_gap[1] (the
    # prior's region on the others): from a wrong prior the runway is back at the first
    # widened search; where neither region registers (far out at the hand-over, a run off
    # the path: a hundred frames) the widened search is paid on a few of them
    prior_tries: int = 5
    wide_gap: tuple[int, int] = (4, 16)


@dataclass(frozen=True)
class Estimate:
    t: float
    valid: bool
    pose: Pose | None
    confidence: float
    reason: str = ""  # why not valid
    ref_index: int = -1
    landmark_set: str = ""
    landmarks_px: np.ndarray | None = None
    replaced: int = 0  # landmarks replaced by the Kalman prediction
    inliers: int = 0
    pose_vision: Pose | None = None  # before the barometer feedback


class VisionEstimator:
    """Stateful: call :meth:`reset` before a run, then :meth:`process` for each frame in order."""

    def __init__(self, stack: ReferenceStack, camera: Camera, config: EstimatorConfig = EstimatorConfig(),
                 localiser: Localiser | None = None):
        self.stack, self.camera, self.cfg = stack, camera, config
        self.localiser = localiser or PredictedLocaliser()
        self.tracker = LandmarkTracker(config.tracker)
        self.reset()

    def reset(self, x_hint: float | None = None, prior: Pose | None = None) -> None:
        """``x_hint``: the distance to the threshold at engagement, ``prior`` the pose then
        (from the instruments that hand over to vision); the first frames are gated against it."""
        if prior is not None and x_hint is None:
            x_hint = prior.x
        start = 0 if x_hint is None else max(0, self.stack.nearest(x_hint) - 1)
        self.best = start
        self.h_ground: np.ndarray | None = None
        self.prior: Pose | None = prior
        self.lost = 0
        self.tracker.reset()
        self.candidate: tuple[Pose, float, int] | None = None  # refused pose, its x_hint, frames agreeing
        self.candidate_age = 0  # frames since the last refused pose
        self.ref_index = -1  # of the last good frame
        self.since_sift = 0  # frames tracked since the last SIFT registration
        self.cold_misses = 0  # cold frames in a row without a pose
        self.wide_at, self.wide_gap = self.cfg.prior_tries, self.cfg.wide_gap[0]  # the next widened search

    def _tracked(self, image: Frame, t: float, x_hint: float | None) -> Registration | None:
        """The frame registered by intensities alone from the tracker's prediction, when the
        last frame was good and SIFT is not due; None otherwise or when it does not hold."""
        import cv2

        cfg = self.cfg
        if self.lost or self.h_ground is None or self.ref_index < 0:
            return None
        ref = self.stack[max(self.ref_index, self.best)]
        small = max(ref.roi[2] - ref.roi[0], ref.roi[3] - ref.roi[1]) < cfg.track_min_side_px
        every = cfg.sift_every_far if small else cfg.sift_every
        if every <= 1 or self.since_sift >= every - 1:
            return None
        predicted = self.tracker.predict(t, ref.landmark_set)
        if predicted is None or len(predicted) != len(ref.landmarks_px):
            return None
        h0, _ = cv2.findHomography(ref.landmarks_px, predicted, 0)
        if h0 is None:
            return None
        reg = align_from(ref, h0, image, cfg.register)
        if reg is None or not reg.correlation >= cfg.track_min_correlation:
            return None
        if np.abs(landmarks_in_frame(reg, ref) - predicted).max() > cfg.track_px:
            return None
        return reg

    def _expected(self, x_hint: float | None) -> tuple[np.ndarray, float] | None:
        """Without a warm start: the ground homography of the pose expected and how many
        pixels it may be off; None with a warm start, no prior, or when the widened region is due.

        The pose expected is the track of refused poses when there is one (the runway was
        seen there: a wrong prior is left for it; forgotten after ``reacquire_frames`` frames
        without a refused pose), else the prior, carried to ``x_hint``."""
        if self.h_ground is not None or self.prior is None or self.cold_misses >= self.wide_at:
            return None
        hint = x_hint if x_hint is not None and math.isfinite(x_hint) else None
        if self.candidate is not None:
            seen, seen_hint, _ = self.candidate
            expected = seen if hint is None else seen.with_(x=seen.x + hint - seen_hint)
            px = self.cfg.prior_px[1]
        else:
            expected = self.prior if hint is None else self.prior.with_(x=hint)
            px = self.cfg.prior_px[0 if self.ref_index < 0 else 1]
        # K [r1 r2 t]: its third coordinate is the depth, as the localiser's clipping needs
        return self.camera.ground_homography(expected), px

    def _widen(self) -> float:
        """How far the jump gate opens: by a quarter for each frame lost since the last good
        pose (the aircraft has moved since it, by an x only predicted), up to 3 times.  Not
        before the first pose after the hand-over: its reference is then the instruments' pose
        carried to the predicted distance, whose error the frames lost do not grow.  (Opened
        there, it let false registrations through at the hand-over, the first frames to give
        a pose after 20-25 without: on Table 3's run with seed 17 and the barometer, 10
        inliers at 760 m, h 11 m low, which made the barometer's bias estimate 6 m wrong.)"""
        return min(1.0 + 0.25 * self.lost, 3.0) if self.ref_index >= 0 else 1.0

    def _another_track(self, pose: Pose, x_hint: float | None) -> bool:
        """Whether ``pose``, refused as a jump, continues the refused poses before it (carried
        forward by the change of the predicted distance) for ``reacquire_frames`` frames."""
        hint = x_hint if x_hint is not None and math.isfinite(x_hint) else pose.x
        n = 1
        if self.candidate is not None:
            last, last_hint, count = self.candidate
            if not _jumped(pose, last.with_(x=last.x + hint - last_hint), self.cfg):
                n = count + 1
        self.candidate, self.candidate_age = (pose, hint, n), 0
        return n >= self.cfg.reacquire_frames

    def _fail(self, t: float, reason: str, cold: bool = False, refused: bool = False) -> Estimate:
        """A frame without a pose; ``refused``: its pose was refused as a jump (and has just
        renewed the track of refused poses, which therefore does not age)."""
        self.lost += 1
        self.cold_misses += cold
        if not refused:
            self.candidate_age += 1
            if self.candidate_age >= self.cfg.reacquire_frames:
                # not continued for as many frames as it takes to replace the gate's reference:
                # stale.  Kept, a false pose refused once sent every later cold frame's search
                # where it put the runway: on bench_vision's ideal fixed frames a 329 x 216 px
                # region (SIFT at the far enlargement of 3: 400 ms a frame) for 30 frames
                self.candidate = None
        if self.lost >= self.cfg.lost_frames_cold:
            # drop the warm start, keep the last good pose: it still gates (more loosely) what comes next
            self.h_ground = None
            self.tracker.reset()
        return Estimate(t, False, None, 0.0, reason, self.best)

    def process(self, image: np.ndarray | Frame, t: float, h_baro: float | None = None,
                x_hint: float | None = None) -> Estimate:
        """``image``: the camera frame, an image or a view that renders what is read of it
        (:mod:`.frame`); ``x_hint``: the distance predicted from the last estimate and the
        measured speed.

        The paper advances the best index every frame; here it is advanced to the reference
        before the predicted distance, so that the search over it and the two after it
        brackets the aircraft at any frame rate."""
        if x_hint is not None and math.isfinite(x_hint):
            self.best = max(self.best, self.stack.nearest(x_hint) - 1)
            # the landmark switch (paper: corners down to 20 m) on the predicted distance
            if x_hint < self.stack.config.switch_x_m:
                while self.best + 1 < len(self.stack) and self.stack[self.best].landmark_set == "corners":
                    self.best += 1
        image = as_frame(image)
        rcfg = self.cfg.register
        reg = self._tracked(image, t, x_hint)
        tracked = reg is not None
        cold = False  # searched without a warm start
        if reg is None:
            self.since_sift = 0
            ref = self.stack[self.best]
            cold = self.h_ground is None
            expected = self._expected(x_hint)
            if cold and expected is None and self.prior is not None:  # the widened search: when next
                self.wide_at, self.wide_gap = self.cold_misses + self.wide_gap, min(2 * self.wide_gap,
                                                                                    self.cfg.wide_gap[1])
            roi = self.localiser.locate(image, ref, self.h_ground, expected)
            if roi is None:
                return self._fail(t, "runway not in view", cold)
            pts, desc = detect(image, roi, self.stack.config.features, ref.scale)
            # before the first pose after the hand-over a cold frame's features are fitted by
            # RANSAC, not guided from the pose expected: the guided fit keeps the matches within
            # guide_px (12 px, a warm start's error) of where that pose puts them, and the
            # instruments' pose may be prior_px[0] (30 px) off.  Guided, Table 3's run with seed
            # 17 and the barometer had its first pose at 760 m, not 796 m, and that one false.
            # After a first pose the pose expected is the last vision pose (prior_px[1], 10 px
            # off, within guide_px) and the guided fit is kept: RANSAC there is paid on every
            # cold frame of a long loss, and the guard did not need it (Table 3 seeds 0-19:
            # every verdict fff0a7d's, each entry within its limit)
            guide = self.h_ground
            if guide is None and expected is not None and self.ref_index >= 0:
                guide = expected[0]
            reg = register(self.stack, self.best, pts, desc, guide, rcfg)
            if reg is None and rcfg.ecc_fallback and self.h_ground is not None:
                strict = replace(rcfg, ecc_min_correlation=rcfg.ecc_fallback_min_correlation)
                reg = track_ecc(self.stack, self.best, image, self.h_ground, strict)
                tracked = reg is not None
            if reg is None:
                return self._fail(t, "runway not found", cold)
            if rcfg.refine and not tracked:
                reg = refine_ecc(reg, self.stack[reg.ref_index], image, rcfg)
        else:
            self.since_sift += 1
        ref = self.stack[reg.ref_index]
        detected = landmarks_in_frame(reg, ref)
        pixels, replaced = self.tracker.update(t, ref.landmark_set, detected)
        world = self.stack.landmarks_w[ref.landmark_set]
        pose = solve_pose(self.camera, world, pixels, self.cfg.pose, self.prior)
        if pose is None or not _plausible(pose):
            return self._fail(t, "no plausible pose", cold)
        expected = self.prior
        if expected is not None and x_hint is not None and math.isfinite(x_hint):
            expected = expected.with_(x=x_hint)
        if expected is not None and _jumped(pose, expected, self.cfg, self._widen()):
            if not self._another_track(pose, x_hint):
                return self._fail(t, "pose jump", cold, refused=True)
            # the new track: the reference index may have to go back to it
            self.best = max(0, self.stack.nearest(pose.x) - 1)
        self.candidate = None
        vision_pose = pose
        if h_baro is not None and math.isfinite(h_baro):
            if self.cfg.pose.baro_refit:
                pose = refine_with_height(self.camera, world, pixels, pose, h_baro, self.cfg.pose)
            else:
                pose = pose.with_(h=float(h_baro))
        # the most-matches rule alone lets the index run ahead of the aircraft (closer
        # references have more features); never keep an index past the reference nearest
        # to the estimated distance
        self.best = max(self.best, min(reg.ref_index, self.stack.nearest(pose.x)))
        self.h_ground, self.prior, self.lost, self.cold_misses = reg.h_frame_ground, vision_pose, 0, 0
        self.wide_at, self.wide_gap = self.cfg.prior_tries, self.cfg.wide_gap[0]
        self.ref_index = reg.ref_index
        # a frame registered by intensities alone counts its correlation, a SIFT one its inliers
        support = reg.correlation if tracked else min(1.0, reg.inliers / 30.0)
        confidence = support * (1.0 - replaced.mean())
        return Estimate(t, True, pose, float(confidence), "", reg.ref_index, ref.landmark_set, pixels,
                        int(replaced.sum()), reg.inliers, vision_pose)


def _jumped(p: Pose, prior: Pose, cfg: EstimatorConfig, widen: float = 1.0) -> bool:
    """Whether ``p`` is further from the expected pose than the aircraft can move (the
    bounds widen with the number of frames since the last good one)."""
    d = max(abs(prior.x), 1.0)
    return (abs(p.x - prior.x) > widen * (cfg.jump_x[0] + cfg.jump_x[1] * d)
            or abs(p.y - prior.y) > widen * (cfg.jump_yh[0] + cfg.jump_yh[1] * d)
            or abs(p.h - prior.h) > widen * (cfg.jump_yh[0] + cfg.jump_yh[1] * d)
            or max(abs(p.phi - prior.phi), abs(p.theta - prior.theta), abs(p.psi - prior.psi)) > widen * cfg.jump_deg)


def _plausible(p: Pose) -> bool:
    return p.h > -2.0 and abs(p.phi) < 60 and abs(p.theta) < 45 and abs(p.psi) < 60 and abs(p.y) < 500

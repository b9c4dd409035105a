"""The estimator's accuracy kept through the speed work (long: run with -m long).

The fixed frames of :func:`specmon.sim.vision.synthetic.fixed_frames` (800 m to -30 m at 20
frames per second: the ideal path once, perturbed and off-path four times each), the
estimator alone with the true distance as its prediction, as bench/bench_vision.py runs it.
``fixtures/vision/frames_fff0a7d.npz`` holds the per-frame errors of the code before the
speed work (commit fff0a7d), written by ``python bench/bench_vision.py --only frames
--save-frames FILE``; they do not depend on the loop, so the comparison holds however the
instruments and controllers change."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from specmon.sim.camera import Camera
from specmon.sim.runner import Scenario, resolve_runway
from specmon.sim.vision.estimator import VisionEstimator
from specmon.sim.vision.references import cached_scene, cached_stack
from specmon.sim.vision.synthetic import fixed_frames

pytestmark = pytest.mark.long

REFERENCE = Path(__file__).parent / "fixtures" / "vision" / "frames_fff0a7d.npz"
STATES = ("x", "y", "h", "phi", "theta", "psi")


def _errors() -> dict[str, np.ndarray]:
    sc = Scenario()
    runway = replace(resolve_runway(sc.runway), tch_m=sc.tch_m, glidepath_deg=sc.gamma_deg)
    cam = Camera()
    stack, scene = cached_stack(runway, cam, 0), cached_scene(runway, 0)
    out = {}
    for name, seq in fixed_frames(runway, phases=4).items():
        est = VisionEstimator(stack, cam)
        est.reset(prior=seq[0][1])
        rows = []
        for t, p in seq:
            e = est.process(scene.view(cam, p), t, None, x_hint=p.x)
            rows.append(np.abs(np.subtract(e.pose.as_tuple(), p.as_tuple())) if e.valid else np.full(6, np.nan))
        out[name] = np.array(rows)
    return out


def test_per_frame_errors_within_10_percent_of_the_code_before_the_speed_work():
    with np.load(REFERENCE) as f:
        ref = {k[4:]: f[k].astype(float) for k in f.files if k.startswith("ref/")}
    new = _errors()
    assert set(new) == set(ref)
    a = np.concatenate([ref[k] for k in sorted(ref)])
    b = np.concatenate([new[k] for k in sorted(ref)])
    assert a.shape == b.shape
    # as many frames with a pose (measured: 90.1 % before, 90.6 % after)
    assert np.isfinite(b[:, 0]).mean() >= np.isfinite(a[:, 0]).mean() - 0.01
    # on the frames both give a pose, the mean error of every state within 10 % or better
    # (a frame one side gives up on is often a hard one: counted on one side only it would
    # make the side with more poses look worse)
    both = np.isfinite(a[:, 0]) & np.isfinite(b[:, 0])
    before, after = a[both].mean(axis=0), b[both].mean(axis=0)
    worse = {s: f"{x:.4f} -> {y:.4f}" for s, x, y in zip(STATES, before, after) if y > 1.10 * x}
    assert not worse, worse

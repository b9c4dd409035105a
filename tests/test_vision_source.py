"""VisionStateSource behind the seam: no truth reaches the controllers except through an
instrument or a frame; the hand-over prior, the camera rate, latency, drops, the hold; and a
short approach with vision in the loop (JSBSim autoland)."""

import math

import numpy as np
import pytest

from specmon.sim.camera import Disturbances
from specmon.sim.instruments import Instruments
from specmon.sim.seam import CONTROL_STATES, AircraftState
from specmon.sim.vision.diagnostics import perception_monitor, table3, without_estimate
from specmon.sim.vision.source import VisionConfig, VisionStateSource
from specmon.sim.vision.synthetic import fly, glidepath_states

from vision_fixtures import SMALL, karb


def _source(**kw):
    return VisionStateSource(VisionConfig(stack=SMALL, engage_x_m=300.0, **kw))


def _inputs(src, states, seed=0):
    """What the controllers read at each step (the seam's CONTROL_STATES), and the modes."""
    src.reset(karb(), seed)
    seen = [src.observe(s) for s in states]
    return np.array([[getattr(e, k) for k in CONTROL_STATES] for e in seen]), [e.extra["mode"] for e in seen], seen


def test_a_true_pose_no_instrument_or_frame_reports_leaves_the_controllers_inputs_unchanged():
    """Done when of issue 11: after the hand-over the pose (x, y, φ, θ, ψ) is seen by the camera
    only; with every frame lost, changing it changes nothing the controllers read."""
    states = list(glidepath_states(karb(), x0=330.0, x1=240.0, rate_hz=20.0))
    moved = [s.with_(x=s.x + 25.0, y=s.y - 12.0, phi=s.phi + 4.0, theta=s.theta - 3.0, psi=s.psi + 6.0)
             if s.x < 290.0 else s for s in states]  # well after the hand-over at 300 m
    blind = dict(disturbances=Disturbances(drop_prob=1.0))
    a, modes, seen = _inputs(_source(**blind), states)
    b, _, _ = _inputs(_source(**blind), moved)
    assert np.array_equal(a, b)
    after = [m for s, m in zip(states, modes) if s.x < 295.0]  # the GNSS x says when: metres off 300 m
    assert after and set(after) == {"prior"} and not any(e.valid for s, e in zip(states, seen) if s.x < 295.0)
    # not vacuous: with the camera filming, the same change reaches the controllers ...
    a, _, _ = _inputs(_source(), states)
    b, _, _ = _inputs(_source(), moved)
    assert not np.array_equal(a, b)
    # ... and before the hand-over the GNSS and the AHRS report it
    early = [s.with_(y=s.y + 5.0, psi=s.psi + 2.0) if s.x > 310.0 else s for s in states]
    a, _, _ = _inputs(_source(**blind), states)
    b, _, _ = _inputs(_source(**blind), early)
    k = CONTROL_STATES.index("y")
    assert abs(b[0, k] - a[0, k] - 5.0) < 1e-9


def test_before_the_hand_over_the_controllers_fly_on_the_instruments():
    d = fly(_source(), karb(), x0=330.0, x1=280.0, rate_hz=20.0)
    before = d[d["mode"] == "instruments"]
    assert len(before) >= 10 and (before.true_x > 290.0).all()  # the GNSS x decides: metres off
    # GNSS: metres off, not the truth; AHRS: its own error; u: the GNSS velocity's
    assert 0.01 < (before.est_x - before.true_x).abs().max() < 10.0
    assert (before.est_y != before.true_y).all() and (before.est_psi != before.true_psi).all()
    assert 0.0 < (before.est_u - before.true_u).abs().max() < 0.5
    assert (before.est_q != before.true_q).all()
    ideal = fly(_source(instruments=Instruments.ideal()), karb(), x0=330.0, x1=280.0, rate_hz=20.0)
    b = ideal[ideal["mode"] == "instruments"]
    assert np.allclose(b.est_x, b.true_x) and np.allclose(b.est_psi, b.true_psi, atol=0.01)
    assert np.array_equal(b.est_u, b.true_u) and np.array_equal(b.est_q, b.true_q)


def test_after_the_hand_over_u_and_q_come_from_the_instruments():
    d = fly(_source(), karb(), x0=320.0, x1=230.0, rate_hz=20.0)
    after = d[d.true_x <= 295]
    assert (after["mode"] == "vision").mean() > 0.9
    assert 0.0 < (after.est_u - after.true_u).abs().max() < 0.5  # GNSS velocity, 0.1 m/s
    assert 0.0 < (after.est_q - after.true_q).abs().mean() < 1.0  # a biased, noisy gyro
    assert (after.est_x - after.true_x).abs().mean() < 3.0
    assert (after.est_h - after.true_h).abs().mean() < 2.0  # barometer: its bias not yet learnt


def test_the_camera_runs_at_its_configured_rate():
    for rate in (30.0, 12.0):
        src = _source(frame_rate_hz=rate)
        d = fly(src, karb(), x0=305.0, x1=255.0, rate_hz=20.0)  # 20 Hz control, ~1 s after the hand-over
        span = src.t_last - src.t_engaged
        assert src.frames + src.dropped == int(span * rate + 1e-9) + 1
        assert src.describe()["camera_rate_hz"] == pytest.approx(rate, rel=0.1)
        steps = int((d["mode"] != "instruments").sum())
        assert (src.frames > steps) == (rate > 20.0)  # faster than the control loop: more frames than steps


def test_latency_and_dropped_frames():
    base = fly(_source(use_baro=False), karb(), x0=300.0, x1=240.0, rate_hz=20.0)
    late = fly(_source(use_baro=False, disturbances=Disturbances(latency_s=0.2)), karb(), x0=300.0,
               x1=240.0, rate_hz=20.0)
    e0 = (base.est_x - base.true_x)[base.true_x < 290].mean()
    e1 = (late.est_x - late.true_x)[late.true_x < 290].mean()
    assert e1 - e0 == pytest.approx(50.0 * 0.2, abs=2.5)  # the image is 0.2 s old: 10 m behind
    src = _source(disturbances=Disturbances(drop_prob=0.5))
    d = fly(src, karb(), x0=300.0, x1=260.0, rate_hz=20.0)
    assert 0.3 < src.dropped / (src.dropped + src.frames) < 0.7
    assert (d.est_x - d.true_x).abs().max() < 10.0  # dead-reckoned between frames
    assert not d[d.true_x < 295].valid.all()  # a lost frame is a sample without an estimate


def test_runway_out_of_view_holds_and_says_so():
    src = _source(use_baro=False)
    src.reset(karb(), 0)
    s = AircraftState(t=0.0, x=250.0, y=0.0, h=4.57 + 250 * math.tan(math.radians(3)), u=50.0, v=0.0, w=2.6,
                      phi=0.0, theta=1.0, psi=0.0)
    seen = [src.observe(s.with_(t=0.05 * i, x=250.0 - 2.5 * i)) for i in range(5)]
    assert sum(e.valid for e in seen) >= 4
    away = [src.observe(s.with_(t=0.25 + 0.05 * i, x=237.5 - 2.5 * i, psi=110.0)) for i in range(10)]
    assert not any(e.valid for e in away)
    assert away[-1].confidence < away[0].confidence < 1.0
    assert abs(away[-1].psi) < 5.0  # the hold: the last good estimate, not the truth
    assert away[-1].extra["mode"] == "hold"


def test_the_estimate_is_invalid_until_the_first_good_frame():
    # exact instruments, so that the hand-over is at x = 300 m exactly (step 8); from it the
    # camera looks away (the truth's heading, which no instrument reads after the hand-over)
    src = _source(use_baro=False, instruments=Instruments.ideal())
    src.reset(karb(), 0)
    s = AircraftState(t=0.0, x=320.0, y=0.0, h=4.57 + 320 * math.tan(math.radians(3)), u=50.0, v=0.0, w=2.6,
                      phi=0.0, theta=1.0, psi=0.0)
    out = [src.observe(s.with_(t=0.05 * i, x=320.0 - 2.5 * i, psi=110.0 if 8 <= i < 14 else 0.0)) for i in range(24)]
    modes = [e.extra["mode"] for e in out]
    assert modes[:8] == ["instruments"] * 8 and all(e.valid for e in out[:8])
    assert modes[8:14] == ["prior"] * 6 and not any(e.valid for e in out[8:14])
    assert all(e.confidence == 0.0 for e in out[8:14])
    assert "vision" in modes[14:] and out[-1].valid


@pytest.fixture(scope="module")
def short_run():
    from specmon.sim.runner import Scenario, run_approach

    src = VisionStateSource(VisionConfig(stack=SMALL, engage_x_m=300.0))
    return src, run_approach(Scenario(x_far=320.0, x0=300.0), source=src)


def test_short_vision_in_the_loop_approach(short_run):
    src, result = short_run
    assert result.stop_reason == "h<=h_f"
    d = result.trace.data
    vis = d[d.true_x < 295]
    assert vis.est_valid.mean() > 0.8 and src.frames >= 1.4 * len(vis)  # 30 Hz frames, 20 Hz control
    t3 = table3(d, x_max=295.0)
    assert t3.loc["mean", "x"] < 4.44 and t3.loc["mean", "y"] < 1.0 and t3.loc["mean", "h"] < 2.0
    verdicts = {v.state: v.status for v in perception_monitor(d, x_max=295.0)}
    assert verdicts["psi"] == verdicts["phi"] == "satisfied"
    meta = result.trace.meta["state_source"]
    assert meta["instruments"]["grade"] == "nominal" and meta["label"] == "vision"
    assert set(meta["instrument_errors"]) == {"gyro_bias_dps", "baro_bias_m", "ahrs_error_deg", "gnss_error_m"}
    # every stretch without an estimate is in the trace's metadata
    gaps = result.trace.meta["without_estimate"]
    assert gaps == without_estimate(d, 300.0)
    assert sum(g["duration_s"] for g in gaps) == pytest.approx(0.05 * (~d[d.true_x < 300].est_valid).sum())


@pytest.mark.long
def test_nominal_approach_with_vision_satisfies_the_five_specifications():
    from specmon.sim.judge import judge
    from specmon.sim.runner import Scenario, run_approach

    result = run_approach(Scenario(), source=VisionStateSource())
    verdicts = judge(result.trace)
    assert all(v.status == "satisfied" for v in verdicts), [(v.id, v.status) for v in verdicts]
    t3 = table3(result.trace)
    assert t3.loc["mean", "x"] < 6.0 and t3.loc["mean", "h"] < 1.0


def test_a_pose_off_the_prediction_is_refused_unless_the_camera_insists():
    from specmon.sim.camera import Pose

    src = _source()
    fly(src, karb(), x0=320.0, x1=280.0, rate_hz=20.0)
    t, u = src.t_last, 50.0
    x, y = src._dead_reckon(t, u)
    assert src._plausible(Pose(x + 3.0, y + 1.0, 20.0), t, u)  # a frame's noise
    assert not src._plausible(Pose(x, y + 26.0, 20.0), t, u)  # a false registration (measured, see the docstring)
    # a GNSS error far beyond its model (12 m at the hand-over): the camera wins within a second
    from specmon.sim.instruments import GnssModel

    ins = Instruments().with_(gnss=GnssModel(position_error_m=(0.0, 12.0)))
    d = fly(_source(instruments=ins), karb(), x0=320.0, x1=220.0, rate_hz=20.0)
    late = d[d.true_x < 250.0]
    assert (late.est_y - late.true_y).abs().max() < 2.0

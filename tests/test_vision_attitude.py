"""The attitude filter (gyros + vision) on synthetic inputs, and in the vision source."""

import math

import numpy as np
import pytest

from specmon.sim.instruments import GyroModel, InstrumentSet, Instruments
from specmon.sim.seam import AircraftState
from specmon.sim.vision.attitude import AttitudeConfig, AttitudeFilter, euler_rates

DT = 0.05  # the control step


def _run(f, n, t0=0.0, rates=(0.0, 0.0, 0.0), vision=None, every=1):
    """``n`` steps; ``vision(t)`` gives the vision angles (None: no frame) every ``every`` steps."""
    out = []
    for i in range(1, n + 1):
        t = t0 + i * DT
        f.predict(t, rates)
        if vision is not None and i % every == 0:
            z = vision(t)
            if z is not None:
                f.correct(t, z, 300.0)
        out.append(f.angles)
    return np.array(out)


def test_euler_rates_level_and_banked():
    assert euler_rates(np.zeros(3), np.array([1.0, 2.0, 3.0])) == pytest.approx([1.0, 2.0, 3.0])
    # banked 90°: a pitch-rate gyro turns the heading, not the pitch
    r = euler_rates(np.array([90.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    assert r == pytest.approx([0.0, 0.0, 1.0], abs=1e-12)


def test_converges_to_the_vision_angle():
    f = AttitudeFilter(AttitudeConfig(bias_std_dps=0.0))
    f.reset(0.0, (1.0, 2.0, -1.0), (0.0, 0.0, 0.0), angle_std_deg=0.5)
    a = _run(f, 200, vision=lambda t: (0.0, 1.0, 0.5))
    assert a[-1] == pytest.approx([0.0, 1.0, 0.5], abs=0.01)
    assert abs(a[0][0] - 1.0) > 0.01  # it moves from the start


def test_follows_a_rate_with_no_vision():
    f = AttitudeFilter()
    f.reset(0.0, (0.0, 0.0, 0.0), (2.0, 0.0, 0.0))
    a = _run(f, 100, rates=(2.0, 0.0, 0.0))  # 5 s of roll at 2 deg/s
    assert a[-1][0] == pytest.approx(10.0, abs=1e-6)
    assert abs(a[-1][1]) < 1e-9 and abs(a[-1][2]) < 1e-9


def test_a_pitch_rate_in_a_bank_turns_the_heading():
    f = AttitudeFilter()
    f.reset(0.0, (30.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    a = _run(f, 20, rates=(0.0, 1.0, 0.0))  # 1 s
    assert a[-1][1] == pytest.approx(math.cos(math.radians(30)), rel=1e-3)
    assert a[-1][2] == pytest.approx(math.sin(math.radians(30)), rel=1e-3)


def test_rejects_vision_noise_by_a_measurable_factor():
    rng = np.random.default_rng(3)
    sigma = 0.1
    f = AttitudeFilter()
    f.reset(0.0, (0.0, 1.0, 0.0), (0.0, 0.0, 0.0))
    truth = lambda t: np.array([0.5 * math.sin(t), 1.0, 0.0])  # noqa: E731
    rate = lambda t: (0.5 * math.cos(t), 0.0, 0.0)  # noqa: E731  (theta=psi'=0: p = phi')
    err, raw = [], []
    for i in range(1, 401):
        t = i * DT
        f.predict(t, rate(t))
        z = truth(t) + sigma * rng.standard_normal(3)
        f.correct(t, z, 300.0)
        err.append(f.angles[0] - truth(t)[0])
        raw.append(z[0] - truth(t)[0])
    assert np.std(err[100:]) < np.std(raw[100:]) / 3.0


def test_holds_through_dropped_frames_and_corrects_a_late_frame():
    f = AttitudeFilter()
    f.reset(0.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    # a steady roll rate, frames only on the first 40 steps, then 2 s without any
    a = _run(f, 40, rates=(1.0, 0.0, 0.0), vision=lambda t: (t, 0.0, 0.0))
    held = _run(f, 40, t0=40 * DT, rates=(1.0, 0.0, 0.0))
    assert a[-1][0] == pytest.approx(2.0, abs=0.01)
    assert held[-1][0] == pytest.approx(4.0, abs=0.02)  # carried by the gyro, not frozen
    # a frame exposed 0.2 s ago is compared with the estimate then: no error, no change
    before = f.angles
    f.correct(f.t - 0.2, (before[0] - 0.2, 0.0, 0.0), 0.0)
    assert f.angles == pytest.approx(before, abs=1e-3)


def _gyro(bias=(0.0, 0.0, 0.0), noise=0.0, seed=0):
    ins = Instruments().with_(gyro=GyroModel(bias_dps=bias, noise_density_dps_rthz=noise))
    sensors = InstrumentSet(ins, np.random.default_rng(seed))
    level = AircraftState(t=0.0, x=1000.0, y=0.0, h=50.0, u=50.0, v=0.0, w=2.6, phi=0.0, theta=0.0, psi=0.0)
    return lambda t: sensors.read(level.with_(t=t), DT).pqr_dps


def test_a_gyro_bias_is_learnt_and_leaves_no_offset():
    cfg = AttitudeConfig()
    gyro = _gyro(bias=(0.2, 0.0, 0.0))
    f = AttitudeFilter(cfg)
    f.reset(0.0, (0.0, 0.0, 0.0), gyro(0.0))
    for i in range(1, 601):  # 30 s on a level attitude
        f.predict(i * DT, gyro(i * DT))
        f.correct(i * DT, (0.0, 0.0, 0.0), 500.0)
    assert f.b[0] == pytest.approx(0.2, abs=0.02)
    assert abs(f.angles[0]) < 0.02
    plain = AttitudeFilter(AttitudeConfig(bias_std_dps=0.0))  # no bias state: a standing offset
    plain.reset(0.0, (0.0, 0.0, 0.0), (0.2, 0.0, 0.0))
    for i in range(1, 601):
        plain.predict(i * DT, (0.2, 0.0, 0.0))
        plain.correct(i * DT, (0.0, 0.0, 0.0), 500.0)
    assert abs(plain.angles[0]) > 3 * abs(f.angles[0]) + 0.05


def test_unfused_angles_are_the_vision_angles():
    f = AttitudeFilter(AttitudeConfig(angles=("phi",)))
    f.reset(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    f.predict(DT, (0.0, 0.0, 0.0))
    f.correct(DT, (1.0, 2.0, 3.0), 300.0)
    assert f.angles[1:] == pytest.approx([2.0, 3.0])
    assert 0.0 < f.angles[0] < 1.0


def test_gyro_noise_is_seeded_and_its_density_the_datasheet_s():
    a, b = (np.array([g(i * DT) for i in range(1, 2001)]) for g in (_gyro(noise=0.03, seed=5) for _ in range(2)))
    assert np.array_equal(a, b) and not np.allclose(a, 0.0)
    # 0.03 deg/s/sqrt(Hz) read every 50 ms: 0.134 deg/s per reading
    assert a.std() == pytest.approx(0.03 / math.sqrt(DT), rel=0.05)


def test_the_vision_source_with_the_gyros_has_smaller_attitude_errors():
    from specmon.sim.vision.source import VisionConfig, VisionStateSource
    from specmon.sim.vision.synthetic import fly

    from vision_fixtures import SMALL, karb

    from specmon.sim.instruments import Instruments

    # exact instruments: the filter against PnP alone, not the instruments' errors at the hand-over
    runs = {fuse: fly(VisionStateSource(VisionConfig(stack=SMALL, engage_x_m=300.0, use_baro=False,
                                                     fuse_gyros=fuse, instruments=Instruments.ideal())),
                      karb(), x0=320.0, x1=240.0, rate_hz=20.0)
            for fuse in (False, True)}
    err = {fuse: (d[d.true_x < 300].est_phi - d[d.true_x < 300].true_phi).abs() for fuse, d in runs.items()}
    assert err[True].mean() < 0.7 * err[False].mean()
    assert err[True].std() < 0.7 * err[False].std()
    # the synthetic approach's gyros agree with its attitude: integrating them follows the truth
    d = runs[True]
    assert (d.est_theta - d.true_theta)[d.true_x < 300].abs().max() < 0.1

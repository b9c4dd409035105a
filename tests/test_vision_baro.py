"""The barometer (an instrument with delay, noise and bias) and the height filter that
compensates the delay and learns the bias from other heights (the camera's)."""

import numpy as np
import pytest

from specmon.sim.instruments import BaroModel, InstrumentSet, Instruments
from specmon.sim.seam import AircraftState
from specmon.sim.vision.baro import HeightConfig, HeightFilter


def _descent(bias_m, seed=0):
    ins = Instruments().with_(baro=BaroModel(bias_m=bias_m))
    sensors = InstrumentSet(ins, np.random.default_rng(seed))
    s = AircraftState(t=0.0, x=800.0, y=0.0, h=40.0, u=50.0, v=0.0, w=2.6, phi=0.0, theta=0.0, psi=0.0)
    for i in range(400):
        t = i * 0.05
        h = 40.0 - 2.6 * t  # 3° at 50 m/s
        yield t, h, sensors.read(s.with_(t=t, h=h), 0.05)


def test_delay_is_compensated_on_a_descent():
    kf = HeightFilter(HeightConfig(bias_std_m=0.0))
    raw, comp = [], []
    for t, h, r in _descent(0.0):
        kf.update(r.baro_t, r.baro_h)
        if t > 5:
            raw.append(r.baro_h - h)
            comp.append(kf.height(t) - h)
    assert abs(np.mean(raw) - 0.78) < 0.1  # the delayed reading is 0.3 s · 2.6 m/s high
    assert abs(np.mean(comp)) < 0.05 and np.std(comp) < 0.06


def test_the_bias_stays_without_another_height_and_is_learnt_with_one():
    model = BaroModel()
    blind, seen = (HeightFilter(HeightConfig(bias_std_m=model.bias_std_m)) for _ in range(2))
    rng = np.random.default_rng(1)
    for t, h, r in _descent(8.5):  # a setting 1 hPa too high: the altimeter reads 8.5 m high
        for kf in (blind, seen):
            kf.update(r.baro_t, r.baro_h)
        if t > 1.0:  # a camera frame's height every step, 1 m of noise
            seen.update_reference(t, h + rng.normal(0.0, 1.0), 233.0)
    t = 399 * 0.05
    h = 40.0 - 2.6 * t
    assert blind.height(t) - h == pytest.approx(8.5, abs=0.3)  # the barometer alone: the bias stays
    assert seen.bias == pytest.approx(8.5, abs=0.5) and abs(seen.height(t) - h) < 0.5
    assert seen.height_std() < 0.5 < blind.height_std()


def test_the_barometer_error_model_names_its_numbers():
    b = BaroModel()
    assert b.noise_std_m == pytest.approx(0.10, abs=0.005)  # 0.012 mbar at 8.5 m/hPa
    assert b.bias_std_m == pytest.approx(3.16, abs=0.05)  # ±20 ft as 2σ, and the setting's rounding
    assert "Part 43" in b.source and "MS5611" in b.source
    biases = [InstrumentSet(Instruments(), np.random.default_rng(k)).baro_bias for k in range(400)]
    assert np.std(biases) == pytest.approx(b.bias_std_m, rel=0.12)
    assert Instruments.ideal().baro.bias_std_m == 0.0

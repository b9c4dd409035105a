import numpy as np
import pytest

from specmon import frame
from specmon.runways import Runway, destination

RW = Runway("TEST", "09", lat=45.0, lon=7.0, elevation_m=100.0, heading_deg=90.0, length_m=3000.0)


def test_points_on_the_extended_centreline():
    # 2 km before the threshold of a runway heading east = 2 km west of it
    lat, lon = destination(RW.lat, RW.lon, 270.0, 2000.0)
    x, y, h = frame.position([lat], [lon], [300.0], RW)
    assert x[0] == pytest.approx(2000.0, abs=0.5)
    assert y[0] == pytest.approx(0.0, abs=0.5)
    assert h[0] == pytest.approx(200.0)


def test_left_of_the_centreline_is_positive_y():
    # landing east, left is north
    lat, lon = destination(RW.lat, RW.lon, 0.0, 100.0)
    x, y, _ = frame.position([lat], [lon], [100.0], RW)
    assert y[0] == pytest.approx(100.0, abs=0.1)
    assert abs(x[0]) < 0.1


def test_ground_velocity_components():
    u, v, w = frame.ground_velocity(np.array([50.0, 50.0]), np.array([90.0, 100.0]), np.array([-3.0, 0.0]), RW)
    assert u[0] == pytest.approx(50.0) and v[0] == pytest.approx(0.0, abs=1e-12) and w[0] == 3.0
    # tracking 10° right of the runway heading drifts right: v negative
    assert v[1] == pytest.approx(-50.0 * np.sin(np.radians(10.0)))
    assert u[1] == pytest.approx(50.0 * np.cos(np.radians(10.0)))


def test_velocity_agrees_with_position_derivative():
    # fly along a straight line crossing the centreline: dy/dt from positions equals v
    t = np.arange(0.0, 20.0)
    pts = [destination(*destination(RW.lat, RW.lon, 270.0, 3000.0 - 60.0 * k), 0.0, -50.0 + 2.0 * k) for k in t]
    lat, lon = np.array(pts).T
    x, y, _ = frame.position(lat, lon, np.full(len(t), 400.0), RW)
    assert np.diff(y).mean() == pytest.approx(2.0, abs=0.05)
    assert -np.diff(x).mean() == pytest.approx(60.0, abs=0.1)

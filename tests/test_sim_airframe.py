"""JSBSim airframe: trim on the KARB/06 glideslope, silence, bad aircraft."""

import math

import numpy as np

import pytest

from specmon.errors import InputError
from specmon.runways import RunwayDatabase

pytest.importorskip("jsbsim")

from specmon.sim.airframe import Airframe, Configuration, TrimError, Wind  # noqa: E402
from specmon.sim.glideslope import Glidepath, to_geodetic, waypoints  # noqa: E402
from specmon.sim.runner import KARB_TCH_M  # noqa: E402
from specmon import frame  # noqa: E402


@pytest.fixture(scope="module")
def karb():
    return RunwayDatabase.bundled().get("KARB/06")


@pytest.fixture(scope="module")
def airframe():
    return Airframe("c310")


def test_trim_on_the_glideslope(airframe, karb):
    path = Glidepath(KARB_TCH_M, 3.0)
    trim = airframe.start(karb, 2000.0, 0.0, path.height(2000.0), 50.0, -3.0, Configuration(), Wind(), 0)
    fdm = airframe.fdm
    assert 0.2 < trim.throttle < 1.0
    assert fdm["flight-path/gamma-deg"] == pytest.approx(-3.0, abs=0.05)
    assert fdm["velocities/vt-fps"] * 0.3048 == pytest.approx(50.0, abs=0.1)
    assert fdm["fcs/flap-pos-deg"] == pytest.approx(15.0, abs=0.5)  # approach flaps
    assert trim.thrust_n > 1000.0
    s = airframe.state(karb, 0.0)
    assert s.x == pytest.approx(2000.0, abs=0.05)
    assert s.y == pytest.approx(0.0, abs=0.05)
    assert s.h == pytest.approx(path.height(2000.0), abs=0.05)
    assert abs(s.psi) < 0.05
    # trimmed: a second of free flight keeps the flight path
    airframe.step(120)
    assert fdm["flight-path/gamma-deg"] == pytest.approx(-3.0, abs=0.3)


def test_trim_failure_is_a_clear_error(airframe, karb):
    with pytest.raises(TrimError, match="could not trim c310 at 12.0 m/s"):
        airframe.start(karb, 2000.0, 0.0, 110.0, 12.0, -3.0, Configuration(), Wind(), 0)


def test_jsbsim_is_silent(capfd, karb):
    air = Airframe("c310")
    air.start(karb, 2000.0, 0.0, 110.0, 50.0, -3.0, Configuration(), Wind(), 0)
    air.step(10)
    with pytest.raises(TrimError):
        air.start(karb, 2000.0, 0.0, 110.0, 12.0, -3.0, Configuration(), Wind(), 0)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_unknown_aircraft_is_an_input_error():
    with pytest.raises(InputError, match="unknown aircraft 'baron58'.*c310"):
        Airframe("baron58")


def test_steady_wind_blows_from_its_direction(airframe, karb):
    airframe.start(karb, 2000.0, 0.0, 110.0, 50.0, -3.0, Configuration(), Wind(270.0, 10.0), 0)
    fdm = airframe.fdm
    assert fdm["atmosphere/wind-east-fps"] * 0.3048 == pytest.approx(10.0, abs=1e-6)  # from the west
    assert fdm["atmosphere/wind-north-fps"] == pytest.approx(0.0, abs=1e-6)


def test_waypoints_follow_the_glidepath(karb):
    path = Glidepath(KARB_TCH_M, 3.0)
    wp = waypoints(karb, path, 2000.0, spacing_m=100.0)
    assert wp.x[0] == 2000.0 and wp.x[-1] == 0.0 and len(wp.x) == 21
    assert wp.h[-1] == pytest.approx(KARB_TCH_M)
    assert wp.h[0] == pytest.approx(KARB_TCH_M + 2000.0 * math.tan(math.radians(3.0)))
    x, y, _ = frame.position(wp.lat, wp.lon, wp.alt, karb)
    assert abs(x - wp.x).max() < 0.01 and abs(y).max() < 0.01
    lat, lon = to_geodetic(karb, 500.0, 7.0)
    x, y, _ = frame.position(lat, lon, 0.0, karb)
    assert float(x) == pytest.approx(500.0, abs=1e-3) and float(y) == pytest.approx(7.0, abs=1e-3)
    # the paper's h_threshold (259.51 m MSL at KARB) is elevation + TCH
    assert karb.elevation_m + path.height(0.0) == pytest.approx(259.51, abs=0.2)


def test_the_c310_thrust_curve_at_the_approach_speed():
    """The measurement the thrust map rests on (specmon.sim.airframe.thrust_curve): the c310's
    total thrust against its throttle at 50 m/s, the aircraft held there while the engines settle."""
    from specmon.sim.airframe import thrust_curve
    from specmon.sim.glideslope import Glidepath
    from specmon.sim.runner import KARB_TCH_M, resolve_runway

    rw = resolve_runway("KARB/06")
    curve = thrust_curve("c310", 50.0, 300.0)
    t = np.asarray(curve.thrust_n)
    assert np.all(np.diff(t) > 0) and t[0] < 0.0  # idle: a windmilling propeller drags
    assert 4000.0 < t[-1] < 4500.0  # full throttle at 50 m/s, not the paper's 10000 N
    # JSBSim's own trim at the start of the approach: its thrust is the curve's at its throttle
    air = Airframe("c310")
    trim = air.start(rw, 2000.0, 0.0, Glidepath(KARB_TCH_M).height(2000.0), 50.0, -3.0, Configuration(), Wind(), 0)
    assert curve.thrust(trim.throttle) == pytest.approx(trim.thrust_n, rel=0.02)
    # the linear 0..10000 N map would have called that thrust 6930 N: each newton was 0.67 N
    assert trim.throttle * 10000.0 == pytest.approx(6930.0, rel=0.01)
    slope = (curve.thrust(trim.throttle + 0.05) - curve.thrust(trim.throttle - 0.05)) / (0.1 * 10000.0)
    assert slope == pytest.approx(0.75, abs=0.1)
    # settled: a longer wait changes nothing
    longer = thrust_curve("c310", 50.0, 300.0, settle_s=15.0)
    assert np.allclose(longer.thrust_n, curve.thrust_n, rtol=1e-3, atol=1.0)

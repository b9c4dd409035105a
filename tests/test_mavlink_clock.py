"""The MAVLink time axis: the vehicle's own clock anchored to UTC, reboots, unstamped messages."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from specmon.adapters.mavlink_clock import VehicleClock

T0 = 1_700_000_000.0  # the receive time of the first stamped message


def gpi(boot_ms):
    return mav.MAVLink_global_position_int_message(boot_ms, 0, 0, 0, 0, 0, 0, 0, 0)


def gps(time_usec):
    return mav.MAVLink_gps_raw_int_message(time_usec, 3, 0, 0, 0, 0, 0, 0, 0, 10)


def vfr():
    return mav.MAVLink_vfr_hud_message(20.0, 20.0, 0, 0, 0.0, 1.0)


def test_stamped_messages_keep_the_vehicle_spacing_whatever_the_arrival():
    clock = VehicleClock()
    # sent at 30x: 100 ms of the vehicle's time arrive every 3.3 ms
    times = [clock.time(gpi(5000 + 100 * k), T0 + k * 0.1 / 30) for k in range(10)]
    assert times[0] == T0
    assert times[-1] - times[0] == pytest.approx(0.9)
    assert clock.resets == 0


def test_a_reboot_anchors_the_clock_again():
    clock = VehicleClock()
    clock.time(gpi(600_000), T0)
    clock.time(gpi(600_100), T0 + 0.1)
    after = clock.time(gpi(1_000), T0 + 30.0)  # boot time back from 600 s to 1 s: a reboot
    assert clock.resets == 1 and after == pytest.approx(T0 + 30.0)
    assert clock.time(gpi(1_500), T0 + 30.5) == pytest.approx(T0 + 30.5)
    # reordering by a few packets is not a reboot
    assert clock.time(gpi(1_400), T0 + 30.51) == pytest.approx(T0 + 30.4) and clock.resets == 1


def test_unstamped_messages_follow_the_last_stamped_one():
    clock = VehicleClock()
    assert clock.time(vfr(), T0 - 1.0) == T0 - 1.0  # nothing stamped yet: the receive time
    t = clock.time(gpi(10_000), T0)
    assert clock.time(vfr(), T0 + 0.002) == pytest.approx(t + 0.002)
    assert clock.now(T0 + 1.0) == pytest.approx(t + 1.0)


def test_gps_time_usec_since_boot_is_the_same_clock_and_epoch_time_is_not():
    clock = VehicleClock()
    clock.time(gpi(10_000), T0)
    assert clock.time(gps(10_200_000), T0 + 0.5) == pytest.approx(T0 + 0.2)  # boot µs: the vehicle's clock
    epoch = clock.time(gps(int(1_691_585_359.4e6)), T0 + 0.6)  # UNIX epoch µs: not this clock
    assert epoch == pytest.approx(T0 + 0.3)  # carried on from the last stamped message

"""The time axis of a MAVLink stream: the vehicle's own clock, anchored to UTC.

A sample is stamped with the time the vehicle measured it, not with the time it reached the
ground: a stream replayed or simulated faster than real time (ArduPilot/PX4 SITL with a
speed-up, a tlog played back at 30x) keeps its samples where they were flown, and a burst
after a radio stall is not a string of impossible jumps.

* Stamped messages carry the autopilot's time since boot: ``time_boot_ms`` (GLOBAL_POSITION_INT,
  ATTITUDE) or ``time_usec`` (GPS_RAW_INT, when it is boot time: below ``BOOT_USEC_MAX``; a
  UNIX-epoch ``time_usec`` is a different clock and is treated as unstamped).
* Anchor: the receive time of a system's first stamped message, minus its time since boot,
  is the UTC of the boot; every later stamp is that anchor plus its time since boot.
* A reboot (time since boot jumping back by more than ``RESET_S``) re-anchors the clock on
  the receive time again, and is counted.
* Unstamped messages (VFR_HUD, HEARTBEAT) get the vehicle time of the last stamped message
  plus the receive time elapsed since it.

The live link (:mod:`specmon.adapters.live_mavlink`) and the tlog reader
(:mod:`specmon.adapters.mavlink_log`) feed each system's messages of the same types, in the
same order, with the same receive times (the recording's), so `specmon check` of a recording
puts every sample where the live monitor put it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

BOOT_USEC_MAX = 10**12  # µs: 11.6 days since boot; larger time_usec values are UNIX epoch
RESET_S = 2.0  # time since boot going back further than this (not reordering): a reboot
STAMPED = ("GLOBAL_POSITION_INT", "ATTITUDE", "GPS_RAW_INT")


def boot_time_s(msg) -> float | None:
    """The message's time since boot, s, or None when it carries none."""
    mtype = msg.get_type()
    if mtype in ("GLOBAL_POSITION_INT", "ATTITUDE"):
        return msg.time_boot_ms * 1e-3
    if mtype == "GPS_RAW_INT" and 0 < msg.time_usec < BOOT_USEC_MAX:
        return msg.time_usec * 1e-6
    return None


@dataclass
class VehicleClock:
    """One system's clock; :meth:`time` for each of its messages, in arrival order."""

    anchor: float | None = None  # UTC of the boot, s
    last_boot: float | None = None
    last_vehicle: float | None = None  # the vehicle time of the last message
    last_arrival: float | None = None
    resets: int = 0

    def time(self, msg, arrival: float) -> float:
        """The vehicle time (POSIX s) of ``msg``, received at ``arrival`` (POSIX s)."""
        boot = boot_time_s(msg)
        if boot is None:
            t = arrival if self.last_vehicle is None else self.last_vehicle + (arrival - self.last_arrival)
        else:
            if self.anchor is None or (self.last_boot is not None and boot < self.last_boot - RESET_S):
                if self.anchor is not None:
                    self.resets += 1
                self.anchor = arrival - boot
            self.last_boot = boot
            t = self.anchor + boot
        self.last_vehicle, self.last_arrival = t, arrival
        return t

    def now(self, wall: float) -> float:
        """The vehicle time now: the last message's plus the wall time since it arrived."""
        if self.last_vehicle is None:
            return -math.inf
        return self.last_vehicle + (wall - self.last_arrival)

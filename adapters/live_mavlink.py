"""A live MAVLink link (UDP, TCP, serial: every pymavlink connection string), recorded as it
arrives to a ``.tlog`` and turned into samples for :class:`specmon.live.LiveSession`.

* Connection strings are pymavlink's, with two conveniences: ``udp:HOST:PORT`` listens
  (``udpin``), as a ground station does; ``serial:DEVICE[:BAUD]`` opens a serial port.  A
  listening address without a host binds to 127.0.0.1, never to every interface, unless
  the user writes ``0.0.0.0``.
* Recording: each packet that decodes (CRC good) is written as it arrives, in the tlog layout
  QGroundControl and MAVProxy write (8-byte big-endian µs receive time, then the packet's own
  bytes), and the file is flushed and fsync'ed at least every second, so a crash of the
  monitor, the link or the machine loses at most a second.
* Time: a sample is stamped with the vehicle's own clock (time_boot_ms, time_usec) anchored to
  UTC on the receive time of its first stamped message (:mod:`specmon.adapters.mavlink_clock`),
  so a stream faster than real time (SITL with a speed-up, a tlog played at 30x) or a burst
  after a stall keeps its samples where they were flown.  The recording keeps the receive
  times; the tlog reader puts the recording on the same vehicle clock, so ``specmon check`` of
  it sees what the live monitor saw.
* Faults: bytes that do not decode (garbage, CRC errors) come back from pymavlink as
  BAD_DATA and are counted and skipped; sequence numbers give lost, duplicated and
  reordered packets and a sender that restarted (counted; the samples go on in arrival
  order, as the recording holds them).
* Samples: GLOBAL_POSITION_INT as :mod:`specmon.adapters.mavlink_log` reads it (lat/lon 1e-7°, alt
  mm MSL, NED velocity -> ground speed, track, climb), GPS_RAW_INT (3D fix) for a system
  that sends no GLOBAL_POSITION_INT; the latest ATTITUDE and VFR_HUD airspeed go with it.
"""

from __future__ import annotations

import math
from collections import deque
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from specmon import signals as S
from specmon.errors import InputError

from . import _logs
from .mavlink_clock import VehicleClock
from .mavlink_log import AIR_DATA_MAX_GAP_S, ATTITUDE_MAX_GAP_S, WANTED

LOOPBACK = "127.0.0.1"
FLUSH_EVERY_S = 1.0
REORDER_WINDOW = 16
RETRY_S = 0.5  # a failed link is opened again after this  # a sequence number this far behind the last is a late packet, not a restart


def connection_device(text: str) -> tuple[str, dict]:
    """A user's connection string -> (pymavlink device, extra mavlink_connection kwargs)."""
    if text.startswith("serial:"):
        rest = text[len("serial:"):]
        dev, _, baud = rest.rpartition(":") if rest.rsplit(":", 1)[-1].isdigit() else (rest, "", "")
        if not dev:
            raise InputError("expected serial:DEVICE[:BAUD], e.g. serial:/dev/ttyUSB0:57600", text)
        return dev, {"baud": int(baud) if baud else 57600}
    for scheme, listen in (("udp:", True), ("udpin:", True), ("tcpin:", True), ("udpout:", False),
                           ("tcp:", False), ("udpbcast:", False)):
        if text.startswith(scheme):
            addr = text[len(scheme):]
            host, _, port = addr.rpartition(":")
            if not port.isdigit():
                raise InputError(f"expected {scheme}HOST:PORT, e.g. {scheme}127.0.0.1:14550", text)
            if not host:
                host = LOOPBACK if listen or scheme == "tcp:" else host
            base = "udpin:" if scheme == "udp:" else scheme
            kwargs = {"autoreconnect": True} if scheme == "tcp:" else {}
            return f"{base}{host}:{port}", kwargs
    if text.startswith("/dev/") or text.upper().startswith("COM"):
        return text, {"baud": 57600}
    raise InputError("not a MAVLink connection string: use udp:HOST:PORT, udpout:, tcp:, tcpin:, "
                     "serial:DEVICE[:BAUD] or a device path", text)


class TlogRecorder:
    """Packets to a .tlog as they arrive; flushed (and fsync'ed) at least every second."""

    def __init__(self, path: str | Path, flush_every_s: float = FLUSH_EVERY_S):
        self.path = Path(path)
        try:
            self._fh = open(self.path, "ab")
        except OSError as exc:
            raise InputError(f"cannot write the recording: {exc.strerror or exc}", str(path)) from None
        self.flush_every_s = flush_every_s
        self._last_flush = time.monotonic()
        self.packets = 0
        self.bytes = 0

    def write(self, t_us: int, packet: bytes) -> None:
        self._fh.write(t_us.to_bytes(8, "big") + packet)
        self.packets += 1
        self.bytes += 8 + len(packet)
        self.maybe_flush()

    def maybe_flush(self) -> None:
        if time.monotonic() - self._last_flush >= self.flush_every_s:
            self.flush()

    def flush(self) -> None:
        if self._fh.closed:
            return
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if not self._fh.closed:
            self.flush()
            self._fh.close()


@dataclass
class LinkStats:
    packets: int = 0  # decoded packets
    bad_data: int = 0  # malformed (garbage, CRC error) counted and skipped
    bad_bytes: int = 0
    lost: int = 0  # from sequence gaps
    duplicates: int = 0
    reordered: int = 0
    restarts: int = 0
    positions: int = 0
    link_errors: int = 0  # the link failed and was opened again
    reopened: int = 0
    last_error: str = ""
    last_packet_t: float | None = None
    by_type: dict[str, int] = field(default_factory=dict)


@dataclass
class _SeqState:
    last: int
    recent: dict  # seq -> bytes of the last packets (duplicate test)
    missing: set = field(default_factory=set)  # skipped sequence numbers that may still come


@dataclass
class SystemState:
    """What one system last said that a position sample carries along."""

    has_gpi: bool = False
    # the latest ATTITUDE messages, (t, phi, theta, psi, p, q, r) deg, deg/s, in arrival order
    attitudes: deque = field(default_factory=lambda: deque(maxlen=64))
    waiting: list = field(default_factory=list)  # positions waiting for the next ATTITUDE
    airspeed: tuple | None = None  # (t, m/s)
    climb: tuple | None = None  # (t, m/s) VFR_HUD climb, for GPS_RAW_INT positions
    heartbeat: dict = field(default_factory=dict)
    clock: VehicleClock = field(default_factory=VehicleClock)  # the vehicle's time axis


def position_sample(msg, t: float, state: SystemState) -> dict | None:
    """One position message -> a geodetic sample (``None`` if it carries no position)."""
    mtype = msg.get_type()
    if mtype == "GLOBAL_POSITION_INT":
        state.has_gpi = True
        if msg.lat == 0 and msg.lon == 0:  # autopilots send zeros before the first fix
            return None
        gs, trk, climb = _logs.ground_from_ned(msg.vx * 0.01, msg.vy * 0.01, msg.vz * 0.01)
        sample = {S.TIME: t, S.LAT: msg.lat * 1e-7, S.LON: msg.lon * 1e-7, S.ALT: msg.alt * 1e-3,
                  S.GROUNDSPEED: float(gs), S.TRACK: float(trk), S.VERTICAL_RATE: float(climb)}
        vned = (msg.vx * 0.01, msg.vy * 0.01, msg.vz * 0.01)
    elif mtype == "GPS_RAW_INT" and not state.has_gpi:
        if msg.fix_type < 3:
            return None
        gs = math.nan if msg.vel == 65535 else msg.vel * 0.01
        trk = math.nan if msg.cog == 65535 else msg.cog * 0.01
        climb = state.climb[1] if state.climb and t - state.climb[0] <= AIR_DATA_MAX_GAP_S else math.nan
        sample = {S.TIME: t, S.LAT: msg.lat * 1e-7, S.LON: msg.lon * 1e-7, S.ALT: msg.alt * 1e-3,
                  S.GROUNDSPEED: gs, S.TRACK: trk, S.VERTICAL_RATE: climb}
        r = math.radians(trk)
        vned = (gs * math.cos(r), gs * math.sin(r), -climb)
    else:
        return None
    if state.airspeed and t - state.airspeed[0] <= AIR_DATA_MAX_GAP_S:
        sample[S.AIRSPEED] = state.airspeed[1]
    sample["_vned"] = vned
    return sample


ATTITUDE_KEYS = (S.PHI, S.THETA, S.PSI, S.P, S.Q, S.R)


def with_attitude(sample: dict, before: tuple | None, after: tuple | None) -> dict:
    """The attitude at the sample's time, as the log reader's ``onto`` gives it, and the
    body-frame velocity from it: linear between the ATTITUDE messages around it (ψ on the
    circle), held past the ends, unknown farther than ATTITUDE_MAX_GAP_S from both."""
    t = sample[S.TIME]
    out = {k: v for k, v in sample.items() if k != "_vned"}
    near = min(abs(t - a[0]) for a in (before, after) if a is not None)
    if near > ATTITUDE_MAX_GAP_S:
        vals = [math.nan] * 6
    elif before is None or after is None or after[0] == before[0]:
        vals = list((before or after)[1:])
    else:
        frac_t = t - before[0]
        span = after[0] - before[0]
        vals = []
        for i, (a, b) in enumerate(zip(before[1:], after[1:])):
            if i == 2:  # ψ: the short way round, as numpy's unwrap
                b = a + ((b - a + 180.0) % 360.0 - 180.0)
            vals.append(((b - a) / span * frac_t + a) % 360.0 if i == 2 else (b - a) / span * frac_t + a)
    out.update(dict(zip(ATTITUDE_KEYS, vals)))
    u, v, w = _logs.body_velocity(vals[0], vals[1], vals[2], *sample["_vned"])
    out.update({S.BODY_U: float(u), S.BODY_V: float(v), S.BODY_W: float(w)})
    return out


def _bracket(attitudes, t: float) -> tuple[tuple | None, tuple | None]:
    """The latest attitude at or before ``t`` and the earliest at or after it (vehicle time)."""
    before = max((a for a in attitudes if a[0] <= t), key=lambda a: a[0], default=None)
    after = min((a for a in attitudes if a[0] >= t), key=lambda a: a[0], default=None)
    return before, after


def remember(msg, t: float, state: SystemState) -> None:
    """Keep what later position samples carry along (attitude, air data, heartbeat)."""
    mtype = msg.get_type()
    if mtype == "ATTITUDE":
        d = math.degrees
        state.attitudes.append((t, d(msg.roll), d(msg.pitch), d(msg.yaw) % 360.0,
                                d(msg.rollspeed), d(msg.pitchspeed), d(msg.yawspeed)))
    elif mtype == "VFR_HUD":
        state.airspeed = (t, float(msg.airspeed))
        state.climb = (t, float(msg.climb))
    elif mtype == "HEARTBEAT" and not state.heartbeat and msg.autopilot != 8:
        state.heartbeat = {"type": int(msg.type), "autopilot": int(msg.autopilot)}


class MavlinkLink:
    """A pymavlink connection with recording, fault counting and samples per system."""

    def __init__(self, connection: str, record: str | Path | None = None, dialect: str = "ardupilotmega",
                 source_system: int = 255, source_component: int = 190):
        self.connection = connection
        device, kwargs = connection_device(connection)
        self.device = device
        self._open_args = (device, dict(kwargs, dialect=dialect, source_system=source_system,
                                        source_component=source_component))
        try:
            self.conn = self._open()
        except Exception as exc:  # pymavlink raises OSError, SerialException, socket errors …
            raise InputError(f"cannot open the MAVLink link: {exc}", connection) from None
        self._retry_at = 0.0
        self.recorder = TlogRecorder(record) if record else None
        self.stats = LinkStats()
        self.systems: dict[int, SystemState] = {}
        self._seq: dict[tuple[int, int], _SeqState] = {}
        self._clients = 0

    def _open(self):
        from pymavlink import mavutil

        device, kwargs = self._open_args
        with _logs.quiet():
            conn = mavutil.mavlink_connection(device, **kwargs)
        conn.robust_parsing = True
        conn.mav.robust_parsing = True
        return conn

    def _lost(self, exc: Exception) -> None:
        """The link failed (TCP server gone, serial port unplugged): retry, don't end the session."""
        self.stats.link_errors += 1
        self.stats.last_error = str(exc)
        try:
            self.conn.close()
        except Exception:  # already dead
            pass
        self.conn = None
        self._retry_at = time.monotonic() + RETRY_S

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
        if self.conn is None:
            return
        try:
            self.conn.close()
        except Exception:  # closing a dead socket or port must not hide the session's result
            pass

    def _sequence(self, msg, buf: bytes) -> str:
        """'new' | 'duplicate' | 'reordered' | 'restart', from the packet's sequence number."""
        key = (msg.get_srcSystem(), msg.get_srcComponent())
        seq = msg.get_seq()
        st = self._seq.get(key)
        if st is None:
            self._seq[key] = _SeqState(seq, {seq: buf})
            return "new"
        ahead = (seq - st.last) % 256
        if ahead == 0 or (seq in st.recent and st.recent[seq] == buf):
            self.stats.duplicates += 1
            return "duplicate"
        if ahead > 256 - REORDER_WINDOW:
            self.stats.reordered += 1
            if seq in st.missing:  # counted as lost when it was skipped: it was only late
                st.missing.discard(seq)
                self.stats.lost -= 1
            st.recent[seq] = buf
            return "reordered"
        if ahead > 128:
            self.stats.restarts += 1
            st.recent.clear()
            st.missing.clear()
        else:
            self.stats.lost += ahead - 1
            st.missing = {m for m in st.missing if (seq - m) % 256 < REORDER_WINDOW}
            st.missing.update((st.last + k) % 256 for k in range(1, ahead))
        st.last = seq
        st.recent[seq] = buf
        if len(st.recent) > 2 * REORDER_WINDOW:
            for old in list(st.recent)[:-REORDER_WINDOW]:
                del st.recent[old]
        return "new"

    def messages(self, timeout: float = 0.2) -> Iterator[tuple[float, object, str] | None]:
        """``(receive time, message, sequence verdict)`` per decoded packet; ``None`` when idle."""
        while True:
            if self.conn is None:
                if time.monotonic() >= self._retry_at:
                    try:
                        self.conn = self._open()
                        self.stats.reopened += 1
                        if self.stats.packets:
                            self.stats.restarts += 1  # the far end went away and came back
                        self._seq.clear()
                    except Exception as exc:  # still down
                        self._lost(exc)
                if self.conn is None:
                    if self.recorder is not None:
                        self.recorder.maybe_flush()
                    yield None
                    time.sleep(timeout)
                    continue
            conn = self.conn
            try:
                msg = conn.recv_msg()
            except (OSError, ValueError) as exc:  # a dead serial port or socket
                self._lost(exc)
                continue
            if msg is None:
                if self.recorder is not None:
                    self.recorder.maybe_flush()
                yield None
                try:
                    conn.select(timeout)
                except (OSError, ValueError) as exc:
                    self._lost(exc)
                continue
            t_us = time.time_ns() // 1000
            if msg.get_type() == "BAD_DATA":
                self.stats.bad_data += 1
                self.stats.bad_bytes += len(getattr(msg, "data", b"") or b"")
                continue
            buf = bytes(msg.get_msgbuf())
            clients = len(getattr(conn, "clients", ()) or ())
            if clients > self._clients > 0:
                # a UDP sender that came back from another port: it restarted, its sequence with it
                self.stats.restarts += 1
                self._seq.clear()
            self._clients = max(self._clients, clients)
            if self.recorder is not None:
                self.recorder.write(t_us, buf)
            self.stats.packets += 1
            mtype = msg.get_type()
            self.stats.by_type[mtype] = self.stats.by_type.get(mtype, 0) + 1
            t = t_us * 1.0e-6  # exactly as pymavlink reads the tlog's timestamp back
            self.stats.last_packet_t = t
            yield t, msg, self._sequence(msg, buf)

    def samples(self, timeout: float = 0.2) -> Iterator[tuple[int, dict] | float | None]:
        """``(sysid, sample)`` for each position, the receive time of other packets, None idle.

        A system that sends ATTITUDE has each position wait for an ATTITUDE at or after its
        time (a few tens of ms), so that its attitude is interpolated between the two around it
        on the vehicle's clock, as the log reader interpolates it.
        """
        for item in self.messages(timeout):
            if item is None:
                yield from self._expire(time.time())
                yield None
                continue
            arrival, msg, _ = item
            sid = msg.get_srcSystem()
            state = self.systems.setdefault(sid, SystemState())
            if msg.get_type() not in WANTED:  # the clock sees what the tlog reader sees
                yield arrival
                continue
            t = state.clock.time(msg, arrival)
            remember(msg, t, state)
            if msg.get_type() == "ATTITUDE":
                ready = [p for p in state.waiting if p[S.TIME] <= t]
                state.waiting = [p for p in state.waiting if p[S.TIME] > t]
                for p in ready:
                    yield sid, with_attitude(p, *_bracket(state.attitudes, p[S.TIME]))
            sample = position_sample(msg, t, state)
            if sample is None:
                yield from self._expire(arrival)
                yield arrival
                continue
            self.stats.positions += 1
            if not state.attitudes:
                sample.pop("_vned")
                yield sid, sample
                continue
            before, after = _bracket(state.attitudes, t)
            if after is not None and not state.waiting:  # an attitude at or after it came first
                yield sid, with_attitude(sample, before, after)
            else:
                state.waiting.append(sample)
                yield from self._expire(arrival)

    def _expire(self, wall: float):
        """Positions that waited longer than an attitude may be away (on the vehicle's clock,
        now): the latest attitude holds for them."""
        for sid, state in self.systems.items():
            now = state.clock.now(wall)
            while state.waiting and now - state.waiting[0][S.TIME] > ATTITUDE_MAX_GAP_S:
                p = state.waiting.pop(0)
                yield sid, with_attitude(p, *_bracket(state.attitudes, p[S.TIME]))

    def now(self, wall: float | None = None) -> float:
        """The stream's time now: the latest vehicle time heard, plus the wall time since."""
        wall = time.time() if wall is None else wall
        return max((s.clock.now(wall) for s in self.systems.values()), default=wall)

    def send_statustext(self, text: str, severity: int = 4) -> None:
        """STATUSTEXT to the ground station (severity 4 = MAV_SEVERITY_WARNING)."""
        data = text.encode("ascii", errors="replace")[:50]
        if self.conn is None:
            return
        try:
            self.conn.mav.statustext_send(severity, data)
        except OSError:  # no peer yet (udpin before the first packet): nothing to tell
            pass

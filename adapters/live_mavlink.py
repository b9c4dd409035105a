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
* Faults: bytes that do not make a packet (garbage, truncated packets, CRC errors) are
  counted and skipped; packets of message ids the dialect does not know (their CRC cannot be
  checked) are counted, not recorded; sequence numbers give lost,
  duplicated and reordered packets and a sender that restarted (counted; the samples go on
  in arrival order, as the recording holds them).
* Framing (:class:`PacketFramer`): every packet is checked (whole, CRC good) before it is
  taken, and bytes that are not a packet are skipped one at a time, so junk never swallows
  the valid packets after it; over UDP a datagram is a frame of its own, so a truncated or
  junk datagram costs only its own bytes (pymavlink's parser carries them over into the
  next datagram and takes declared lengths on trust).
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


class PacketFramer:
    """MAVLink packets out of bytes as they arrive, checked one by one.

    At each packet marker (0xFD, 0xFE) a whole packet of the length its header declares is
    decoded with its CRC (pymavlink's ``decode``); bytes that are not such a packet (a
    truncated packet, junk, a bad CRC) are skipped one at a time, so a junk header cannot
    swallow the packets after it (pymavlink's stream parser takes the declared length on
    trust).  A packet of an id the dialect lacks cannot be checked: it is taken only where a
    checked packet follows it, or at the end of a datagram.  ``feed`` keeps an incomplete
    packet for the next bytes (a serial or TCP stream); ``end`` closes a frame (a UDP
    datagram): what is left is junk.  ``junk`` counts the bytes skipped."""

    def __init__(self, dialect: str = "ardupilotmega"):
        import importlib

        self._decoder = importlib.import_module(f"pymavlink.dialects.v20.{dialect}").MAVLink(None)
        self._buf = bytearray()
        self.junk = 0

    def feed(self, data: bytes) -> list:
        self._buf += data
        return self._take(final=False)

    def end(self) -> list:
        """The end of a frame: every packet in it, the rest counted as junk."""
        out = self._take(final=True)
        self.junk += len(self._buf)
        self._buf.clear()
        return out

    def _take(self, final: bool) -> list:
        buf, out, i = self._buf, [], 0
        n = len(buf)
        while i < n:
            if buf[i] not in (0xFD, 0xFE):
                i += 1
                self.junk += 1
                continue
            length = _declared_length(buf, i)
            if length is None or i + length > n:
                if final:  # cannot be whole: a truncated packet
                    i += 1
                    self.junk += 1
                    continue
                break  # wait for the rest
            msg = self._decode(buf, i, length)
            if msg is not None and msg.get_type().startswith("UNKNOWN_"):
                nxt = i + length
                if nxt < n or not final:
                    after_len = _declared_length(buf, nxt) if nxt < n else None
                    if after_len is None or nxt + after_len > n:
                        if not final:
                            break  # the next packet will say whether this one is real
                        msg = None
                    else:
                        after = self._decode(buf, nxt, after_len)
                        if after is None or after.get_type().startswith("UNKNOWN_"):
                            msg = None  # nothing vouches for the length it declares
            if msg is None:
                i += 1
                self.junk += 1
                continue
            out.append(msg)
            i += length
        del buf[:i]
        return out

    def _decode(self, buf: bytearray, i: int, length: int):
        try:
            return self._decoder.decode(bytearray(buf[i:i + length]))
        except Exception:  # pymavlink's MAVError: a bad CRC or length, an unpackable header
            return None


def _declared_length(buf, i: int) -> int | None:
    """The length of the packet whose header starts at ``i``, or None if the header is cut."""
    if buf[i] == 0xFE:
        return 8 + buf[i + 1] if i + 1 < len(buf) else None
    if i + 2 >= len(buf):
        return None
    return 12 + buf[i + 1] + (13 if buf[i + 2] & 0x01 else 0)


def parse_datagram(data: bytes, dialect: str = "ardupilotmega") -> tuple[list, int]:
    """Every MAVLink packet of one datagram, parsed on its own, and the bytes that are not."""
    framer = PacketFramer(dialect)
    messages = framer.feed(data) + framer.end()
    return messages, framer.junk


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
    unknown: int = 0  # packets of message ids the dialect does not know (not recorded)
    datagrams: int = 0  # UDP datagrams received
    junk_datagrams: int = 0  # UDP datagrams with bytes that are not whole packets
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
        self._framer = PacketFramer(dialect)
        self._received: deque = deque()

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

    @property
    def _udp(self) -> bool:
        from pymavlink import mavutil

        return isinstance(self.conn, mavutil.mavudp)

    def _next_message(self, conn):
        """The next packet off the link, None when idle.  Over UDP each datagram is a frame of
        its own; a stream (serial, TCP) is framed as its bytes come (:class:`PacketFramer`)."""
        while not self._received:
            udp = self._udp
            with _logs.quiet():  # pymavlink prints on TCP reconnects
                data = conn.recv() if udp else conn.recv(4096)
            if not data:
                return None
            junk = self._framer.junk
            self._received.extend(self._framer.feed(bytes(data)))
            if udp:
                self.stats.datagrams += 1
                self._received.extend(self._framer.end())
            if self._framer.junk > junk:  # a truncated packet, junk, a bad CRC: skipped, counted
                self.stats.bad_data += 1
                self.stats.bad_bytes += self._framer.junk - junk
                if udp:
                    self.stats.junk_datagrams += 1
        return self._received.popleft()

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
                msg = self._next_message(conn)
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
            if msg.get_type().startswith("UNKNOWN_"):  # an id the dialect lacks: no CRC to check
                self.stats.unknown += 1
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


class MavlinkSource:
    """A MAVLink link as a source of the live loop (:class:`specmon.live_run.SampleSource`):
    positions per system (key ``"sysid N"``) on the vehicle's clock, the recording read back
    by the tlog reader for each system on its own."""

    alt_datum = "msl"  # GLOBAL_POSITION_INT / GPS_RAW_INT altitudes are MSL
    judge_recording_at_end = True

    def __init__(self, connection: str, record: str | Path | None = None, dialect: str = "ardupilotmega",
                 sysid: int | None = None):
        self.link = MavlinkLink(connection, record=record, dialect=dialect)
        self.name = self.link.device
        self.recording = Path(record) if record else None
        self.dialect, self.sysid = dialect, sysid

    def arrivals(self, timeout: float):
        from specmon.live_run import Arrival

        for item in self.link.samples(timeout):
            if isinstance(item, tuple):
                sid, sample = item
                if self.sysid is None or sid == self.sysid:
                    yield Arrival(f"sysid {sid}", sample, {"sysid": sid, **self.link.systems[sid].heartbeat})
                    continue
            yield None  # idle, or a packet that is not a position: time for the loop's checks

    def now(self) -> float:
        return self.link.now()

    def recorded_trace(self, key: str):
        from . import mavlink_log

        if self.recording is None:
            raise InputError("the stream is not recorded (--no-record)", self.name)
        self.link.recorder.flush()
        return mavlink_log.read(self.recording, sysid=int(key.split()[-1]), dialect=self.dialect)[0]

    def recorded_traces(self) -> list:
        from . import mavlink_log

        if self.recording is None or not self.link.stats.positions:
            return []
        self.link.recorder.flush()
        traces = mavlink_log.read(self.recording, dialect=self.dialect)
        return [t for t in traces if self.sysid is None or t.aircraft.get("sysid") == self.sysid]

    def alert(self, text: str) -> None:
        self.link.send_statustext(text)

    def status(self) -> str:
        st = self.link.stats
        return f"{st.packets} packets, {st.bad_data} malformed, {st.lost} lost"

    def summary(self) -> str:
        st = self.link.stats
        udp = f" ({st.datagrams} datagrams, {st.junk_datagrams} with junk)" if st.datagrams else ""
        return (f"link: {st.packets} packets ({st.positions} positions){udp}, {st.bad_data} malformed skipped "
                f"({st.bad_bytes} bytes), {st.unknown} of unknown message ids, {st.lost} lost, {st.duplicates} "
                f"duplicated, {st.reordered} reordered, {st.restarts} sender restarts"
                + (f"; recorded to {self.recording}" if self.recording else ""))

    def close(self) -> None:
        self.link.close()

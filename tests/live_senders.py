"""Senders for the live tests: a real pymavlink sender and an SBS-1 TCP server on 127.0.0.1,
each in a thread that the test starts and stops (helpers, not tests)."""

from __future__ import annotations

import math
import os
import socket
import threading
import time

import pandas as pd


def free_port(kind=socket.SOCK_DGRAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def wait_bound_udp(port: int, timeout: float = 10.0) -> None:
    """Until someone listens on 127.0.0.1:port.

    Read from the kernel's socket table, not by trying to bind the port ourselves: a probe that
    holds the port for a moment makes the monitor's own bind fail when the two coincide (exit 2,
    "cannot open the MAVLink link"), more often the busier the machine."""
    wanted = f":{port:04X}"  # on 127.0.0.1 or every address
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with open("/proc/net/udp") as table:
            next(table)  # the header
            if any(line.split()[1].endswith(wanted) for line in table):
                return
        time.sleep(0.02)
    raise TimeoutError(f"nobody listens on udp 127.0.0.1:{port}")


# --- MAVLink -------------------------------------------------------------------------------------
def _mav(sysid: int = 1):
    from pymavlink.dialects.v20 import ardupilotmega as mav2

    return mav2, mav2.MAVLink(None, srcSystem=sysid, srcComponent=1)


def synthetic_approach(runway, vso: float = 24.7, rate_hz: float = 5.0, x0: float = 600.0,
                       x_end: float = -150.0, dy=lambda x: 0.0, dh=lambda x: 0.0, dw=lambda x: 0.0,
                       sysid: int = 1, seq_start: int = 0, attitude: bool = False) -> list[bytes]:
    """A steady 3° approach to ``runway`` as MAVLink 2 packets (HEARTBEAT 1 Hz, GLOBAL_POSITION_INT)."""
    from specmon.runways import destination

    mav2, m = _mav(sysid)
    m.seq = seq_start % 256
    u = 1.3 * vso
    packets = []
    n = int((x0 - x_end) / u * rate_hz)
    hdg = math.radians(runway.heading_deg)
    for i in range(n + 1):
        t = i / rate_hz
        x = x0 - u * t
        h = (x + 150.0) * math.tan(math.radians(3.0)) + dh(x)
        # x before the threshold = back along the landing direction; y to the left
        lat, lon = destination(runway.lat, runway.lon, (runway.heading_deg + 180.0) % 360.0, x)
        if dy(x):
            lat, lon = destination(lat, lon, (runway.heading_deg - 90.0) % 360.0, dy(x))
        w = u * math.tan(math.radians(3.0)) + dw(x)
        vn, ve = u * math.cos(hdg), u * math.sin(hdg)
        if i % int(rate_hz) == 0:
            packets.append(_packed(m, m.heartbeat_encode(1, 3, 193, 0, 4)))
        if attitude:  # ATTITUDE at twice the position rate, between the positions
            for half in (0.0, 0.5):
                ta = t + half / rate_hz
                roll = math.radians(5.0 * math.sin(0.7 * ta))
                pitch = math.radians(-1.0 + 0.5 * math.sin(0.3 * ta))
                yaw = math.radians(((runway.heading_deg + 2.0 * math.sin(0.2 * ta) + 180.0) % 360.0) - 180.0)
                packets.append(_packed(m, m.attitude_encode(int(ta * 1000) + 100_000, roll, pitch, yaw,
                                                            0.01, 0.0, 0.0)))
        packets.append(_packed(m, m.global_position_int_encode(
            int(t * 1000) + 100_000, int(round(lat * 1e7)), int(round(lon * 1e7)),
            int(round((runway.elevation_m + h) * 1000)), int(round(h * 1000)),
            int(round(vn * 100)), int(round(ve * 100)), int(round(w * 100)), int(runway.heading_deg * 100))))
    return packets


def _packed(m, msg) -> bytes:
    buf = msg.pack(m)
    m.seq = (m.seq + 1) % 256  # as MAVLink.send() counts
    return buf


def tlog_packets(path: str, t_from: float, t_to: float) -> list[tuple[float, bytes]]:
    """(tlog time, raw packet) between two times after the first record of a real tlog."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(path)
    out, t0 = [], None
    while True:
        msg = conn.recv_match()
        if msg is None:
            break
        if msg.get_type() == "BAD_DATA":
            continue
        t = msg._timestamp
        t0 = t if t0 is None else t0
        if t_from <= t - t0 <= t_to:
            out.append((t - t0, bytes(msg.get_msgbuf())))
    conn.close()
    return out


def timed(records: list[tuple[float, bytes]], speed: float) -> list:
    """A sender schedule that plays (time, packet) records at ``speed`` times their own pace."""
    out: list = [("pace", 0.0)]
    prev = records[0][0]
    for t, pkt in records:
        if t > prev:
            out.append(("sleep", (t - prev) / speed))
        out.append(pkt)
        prev = t
    return out


class MavlinkSender(threading.Thread):
    """Sends a schedule through a pymavlink ``udpout`` connection to 127.0.0.1:port.

    Schedule items: ``bytes`` (a packet), ``("sleep", s)``, ``("pace", s)`` (seconds between
    the packets from now on), ``("raw", bytes)`` (garbage on the
    link) and ``("restart",)`` (close the connection and open a new one: a new source port
    and, as a restarted router does, sequence numbers from 0 again when the packets say so).
    """

    def __init__(self, port: int, schedule: list, pace_s: float = 0.002, transport: str = "udp"):
        super().__init__(daemon=True)
        self.port, self.schedule, self.pace_s = port, schedule, pace_s
        self.transport = transport
        # TCP: the sender is the server (as SITL and mavlink-routerd are): listening before the
        # monitor connects
        self._tcp = self._open() if transport == "tcp" else None
        self.sent = 0
        self.received: list = []  # what the monitor sent back (STATUSTEXT alerts)
        self.done = threading.Event()
        self._halt = threading.Event()

    def _listen(self, conn) -> None:
        while True:
            msg = conn.recv_msg()
            if msg is None:
                return
            if msg.get_type() != "BAD_DATA":
                self.received.append(msg)

    def _open(self):
        from pymavlink import mavutil

        if self.transport == "tcp":
            return mavutil.mavlink_connection(f"tcpin:127.0.0.1:{self.port}", source_system=1)
        return mavutil.mavlink_connection(f"udpout:127.0.0.1:{self.port}", source_system=1)

    def _connected(self, conn) -> None:
        if self.transport != "tcp":
            return
        end = time.monotonic() + 10.0
        while conn.port is None and time.monotonic() < end:
            conn.recv()  # accepts the monitor's connection
            time.sleep(0.01)

    def run(self):
        if self.transport == "tcp":
            conn = self._tcp
        else:
            wait_bound_udp(self.port)
            conn = self._open()
        self._connected(conn)
        try:
            for item in self.schedule:
                if self._halt.is_set():
                    break
                if isinstance(item, bytes):
                    conn.write(item)
                    self.sent += 1
                    self._listen(conn)
                    time.sleep(self.pace_s)
                elif item[0] == "sleep":
                    self._halt.wait(item[1])  # a stall that stop() cuts short
                elif item[0] == "pace":
                    self.pace_s = item[1]
                elif item[0] == "raw":
                    conn.write(item[1])
                elif item[0] == "restart":
                    conn.close()
                    conn = self._open()
                    self._connected(conn)
            end = time.monotonic() + 0.5  # answers still on their way
            while time.monotonic() < end:
                self._listen(conn)
                time.sleep(0.02)
        finally:
            conn.close()
            self.done.set()

    def stop(self):
        self._halt.set()
        self.join(5)


# --- SBS-1 ---------------------------------------------------------------------------------------
def opensky_messages(path: str, dt: float = 0.0, dlat: float = 0.0, dlon: float = 0.0,
                     icao24: str | None = None, callsign: str | None = None):
    """(time, SbsMessage) of a real OpenSky flight, optionally shifted in time and position."""
    from specmon.adapters.sbs import state_vector_messages

    d = pd.read_csv(path, dtype={"icao24": str, "callsign": str})
    stamps = pd.to_datetime(d["timestamp"], utc=True)
    t = (stamps - pd.Timestamp(0, tz="UTC")).dt.total_seconds().to_numpy() + dt
    out = []
    for i, row in enumerate(d.itertuples(index=False)):
        def val(v):
            return None if pd.isna(v) else float(v)
        sq = None if pd.isna(row.squawk) else f"{int(row.squawk):04d}"
        for m in state_vector_messages(
                float(t[i]), icao24 or row.icao24, callsign=callsign or row.callsign,
                lat=None if pd.isna(row.latitude) else row.latitude + dlat,
                lon=None if pd.isna(row.longitude) else row.longitude + dlon,
                altitude_ft=val(row.altitude), groundspeed_kt=val(row.groundspeed), track_deg=val(row.track),
                vertical_rate_fpm=val(row.vertical_rate), onground=bool(row.onground), squawk=sq,
                identify=i % 10 == 0):
            out.append((float(t[i]), m))
    return out


def interleave(*flights) -> list[tuple[float, object]]:
    merged = [item for f in flights for item in f]
    merged.sort(key=lambda tm: tm[0])  # stable: each flight keeps its velocity-then-position order
    return merged


class SbsServer(threading.Thread):
    """An SBS-1 feed on 127.0.0.1: serves the messages at ``speed`` times real time."""

    def __init__(self, messages, speed: float = 200.0, garbage_every: int = 0):
        super().__init__(daemon=True)
        self.messages, self.speed, self.garbage_every = messages, speed, garbage_every
        self.srv = socket.socket()
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.srv.bind(("127.0.0.1", 0))
        self.srv.listen(1)
        self.srv.settimeout(10)
        self.port = self.srv.getsockname()[1]
        self.sent = 0
        self._halt = threading.Event()

    def run(self):
        from specmon.adapters.sbs import format_msg

        try:
            conn, _ = self.srv.accept()
        except OSError:
            return
        with conn:
            t_feed0, t_wall0 = self.messages[0][0], time.monotonic()
            batch = []
            for i, (t, m) in enumerate(self.messages):
                if self._halt.is_set():
                    break
                batch.append(format_msg(m) + "\r\n")
                if self.garbage_every and i % self.garbage_every == self.garbage_every - 1:
                    batch.append("MSG,3,1,1,ZZZZZZ,1,garbage\r\n\x00\xff\r\n")
                wait = (t - t_feed0) / self.speed - (time.monotonic() - t_wall0)
                if wait > 0.002 or i == len(self.messages) - 1:
                    try:
                        conn.sendall("".join(batch).encode("latin-1"))
                    except OSError:
                        return
                    self.sent += len(batch)
                    batch = []
                    if wait > 0:
                        time.sleep(wait)
        self.srv.close()

    def stop(self):
        self._halt.set()
        try:
            self.srv.close()
        except OSError:
            pass
        self.join(5)


def interrupt_mid_approach(proc, sender, k: int, signum, timeout: float) -> str:
    """Start ``sender``, wait until it has sent ``k`` packets (at most 20 s), send ``signum`` to
    the live process ``proc`` half a second later and return what it printed until it ended."""
    sender.start()
    try:
        end = time.monotonic() + 20
        while sender.sent < k and time.monotonic() < end:
            time.sleep(0.05)
        time.sleep(0.5)
        proc.send_signal(signum)
        out, _ = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
        sender.stop()
    return out

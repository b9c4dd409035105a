"""SBS-1 BaseStation text feed ("port 30003"), as dump1090, readsb and most receivers serve.

One CSV line per message, 22 fields::

    MSG,3,1,1,4CA2D6,1,2008/11/28,14:53:50.594,2008/11/28,14:53:50.594,,37000,,,51.45735,-1.02826,,,0,0,0,0
    type,transmission,session,aircraft,hex_ident,flight,date_gen,time_gen,date_log,time_log,
    callsign,altitude(ft, 1013.25 hPa),ground_speed(kt),track(deg),lat,lon,vertical_rate(ft/min),
    squawk,alert,emergency,spi,is_on_ground

Transmission types (BaseStation's own numbering, not DF/TC): 1 ES identification (callsign),
2 ES surface position, 3 ES airborne position, 4 ES airborne velocity, 5 surveillance
altitude, 6 surveillance identity (squawk), 7 air-to-air, 8 all-call reply.  Flags are
``-1``/``1`` for true and ``0`` for false (receivers differ); an empty field means "not in
this message".  Field list: the BaseStation socket-data note (woodair.net, "Barebones42")
and node-sbs1's documentation.

Like pyModeS: pure functions from a line to values (:func:`parse_line`), the inverse
(:func:`format_msg`) for replaying recorded flights as a feed, and at the edge a reader
of a TCP feed (:class:`SbsFeed`).
"""

from __future__ import annotations

import calendar
import math
import socket
import time
from dataclasses import dataclass, field
from typing import Iterator
from urllib.parse import urlparse

from specmon.errors import InputError

NFIELDS = 22
MESSAGE_TYPES = ("MSG", "SEL", "ID", "AIR", "STA", "CLK")
DEFAULT_PORT = 30003
MAX_LINE = 4096  # bytes; real lines are under 200


class SbsError(ValueError):
    """A line that is not a well-formed SBS-1 message (counted and skipped by readers)."""


@dataclass(frozen=True, slots=True)
class SbsMessage:
    """One MSG line; ``None`` where the line leaves a field empty.  Units as on the wire."""

    transmission: int
    icao24: str  # lower-case hex, as OpenSky and traffic write it
    time: float | None  # POSIX s of the generated date/time (read as UTC)
    callsign: str | None = None
    altitude_ft: float | None = None  # barometric, 1013.25 hPa
    groundspeed_kt: float | None = None
    track_deg: float | None = None
    lat: float | None = None
    lon: float | None = None
    vertical_rate_fpm: float | None = None
    squawk: str | None = None
    alert: bool | None = None
    emergency: bool | None = None
    spi: bool | None = None
    onground: bool | None = None
    # POSIX s of the logged date/time (the receiver's), read only where the generated time is
    # missing, for which it stands in; not part of what the message says (equality ignores it)
    logged: float | None = field(default=None, compare=False)

    @property
    def has_position(self) -> bool:
        return self.lat is not None and self.lon is not None

    @property
    def has_velocity(self) -> bool:
        return self.groundspeed_kt is not None and self.track_deg is not None


def parse_flag(text: str) -> bool | None:
    if text == "":
        return None
    if text in ("-1", "1"):
        return True
    if text == "0":
        return False
    raise SbsError(f"flag {text!r} is not -1, 1 or 0")


def parse_time(date: str, clock: str) -> float | None:
    """``'2008/11/28', '14:53:50.594'`` -> POSIX seconds (UTC); None if either is empty."""
    if not date or not clock:
        return None
    try:
        y, mo, d = (int(p) for p in date.split("/"))
        hh, mm, ss = clock.split(":")
        sec = float(ss)
        whole = calendar.timegm((y, mo, d, int(hh), int(mm), 0, 0, 0, 0))
    except (ValueError, OverflowError):
        raise SbsError(f"bad date/time {date!r} {clock!r}") from None
    if not (1 <= mo <= 12 and 1 <= d <= 31 and 0 <= int(hh) < 24 and 0 <= int(mm) < 60 and 0 <= sec < 61):
        raise SbsError(f"date/time out of range {date!r} {clock!r}")
    return whole + sec


def _num(text: str, name: str) -> float | None:
    if text == "":
        return None
    try:
        v = float(text)
    except ValueError:
        raise SbsError(f"{name} {text!r} is not a number") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise SbsError(f"{name} {text!r} is not finite")
    return v


def parse_line(line: str) -> SbsMessage | None:
    """A MSG line -> :class:`SbsMessage`; other known types (SEL, ID, AIR, STA, CLK) -> None.

    Raises :class:`SbsError` for anything malformed: wrong type, field count, hex ident,
    numbers, flags, coordinates out of range.
    """
    line = line.strip()
    if not line:
        raise SbsError("empty line")
    fields = line.split(",")
    kind = fields[0]
    if kind != "MSG":
        if kind in MESSAGE_TYPES:
            return None
        raise SbsError(f"unknown message type {kind[:10]!r}")
    # dump1090 always writes 22 fields; some feeders drop trailing empty ones
    if len(fields) < 11 or len(fields) > NFIELDS:
        raise SbsError(f"{len(fields)} fields, expected {NFIELDS}")
    fields += [""] * (NFIELDS - len(fields))
    try:
        tx = int(fields[1])
    except ValueError:
        raise SbsError(f"transmission type {fields[1]!r} is not a number") from None
    if not 1 <= tx <= 8:
        raise SbsError(f"transmission type {tx} is not 1..8")
    hex_ident = fields[4].strip().lower()
    # TIS-B/MLAT feeds mark non-ICAO addresses with a leading '~'
    bare = hex_ident.lstrip("~")
    if len(bare) != 6 or any(c not in "0123456789abcdef" for c in bare):
        raise SbsError(f"hex ident {fields[4]!r} is not a 24-bit hex address")
    lat, lon = _num(fields[14], "latitude"), _num(fields[15], "longitude")
    if lat is not None and not -90 <= lat <= 90:
        raise SbsError(f"latitude {lat} out of range")
    if lon is not None and not -180 <= lon <= 180:
        raise SbsError(f"longitude {lon} out of range")
    if (lat is None) != (lon is None):
        raise SbsError("latitude without longitude")
    track = _num(fields[13], "track")
    if track is not None and not -360 <= track <= 360:
        raise SbsError(f"track {track} out of range")
    callsign = fields[10].strip() or None
    squawk = fields[17].strip() or None
    generated = parse_time(fields[6], fields[7])
    return SbsMessage(
        transmission=tx, icao24=hex_ident, time=generated,
        callsign=callsign, altitude_ft=_num(fields[11], "altitude"),
        groundspeed_kt=_num(fields[12], "ground speed"), track_deg=None if track is None else track % 360.0,
        lat=lat, lon=lon, vertical_rate_fpm=_num(fields[16], "vertical rate"), squawk=squawk,
        alert=parse_flag(fields[18]), emergency=parse_flag(fields[19]), spi=parse_flag(fields[20]),
        onground=parse_flag(fields[21]), logged=None if generated is not None else _logged_time(fields[8], fields[9]),
    )


def _logged_time(date: str, clock: str) -> float | None:
    """The logged time, when it reads (it only stands in for a missing generated time)."""
    try:
        return parse_time(date, clock)
    except SbsError:
        return None


def _fmt(v) -> str:
    """Shortest text that reads back the same float; integers without a decimal point."""
    if v is None or v != v:  # None or NaN
        return ""
    v = float(v)
    return str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)


def _flag(v: bool | None) -> str:
    return "" if v is None else ("-1" if v else "0")


def format_msg(msg: SbsMessage, logged: float | None = None) -> str:
    """The SBS-1 line of ``msg`` (no newline), as dump1090 writes it: the inverse of parse_line.

    Floats are written with enough digits to read back the same value.
    """
    def stamp(t: float | None) -> tuple[str, str]:
        if t is None:
            return "", ""
        whole = int(t // 1)
        ms = int(round((t - whole) * 1000))
        if ms == 1000:
            whole, ms = whole + 1, 0
        tm = time.gmtime(whole)
        return (f"{tm.tm_year:04d}/{tm.tm_mon:02d}/{tm.tm_mday:02d}",
                f"{tm.tm_hour:02d}:{tm.tm_min:02d}:{tm.tm_sec:02d}.{ms:03d}")

    gd, gt = stamp(msg.time)
    ld, lt = stamp(logged if logged is not None else msg.logged if msg.logged is not None else msg.time)
    fields = [
        "MSG", str(msg.transmission), "1", "1", msg.icao24.upper(), "1", gd, gt, ld, lt,
        msg.callsign or "", _fmt(msg.altitude_ft), _fmt(msg.groundspeed_kt),
        _fmt(msg.track_deg), _fmt(msg.lat), _fmt(msg.lon),
        _fmt(msg.vertical_rate_fpm), msg.squawk or "", _flag(msg.alert), _flag(msg.emergency),
        _flag(msg.spi), _flag(msg.onground),
    ]
    return ",".join(fields)


def state_vector_messages(t: float, icao24: str, *, callsign: str | None = None, lat=None, lon=None,
                          altitude_ft=None, groundspeed_kt=None, track_deg=None, vertical_rate_fpm=None,
                          onground: bool | None = None, squawk: str | None = None,
                          identify: bool = False) -> list[SbsMessage]:
    """The messages a receiver would emit for one state vector (an OpenSky row).

    Velocity (MSG,4) comes before position (MSG,3 airborne, MSG,2 on the ground), so a
    reader that forms a sample on each position gets that row's velocity with it.
    """
    out: list[SbsMessage] = []
    if identify and callsign:
        out.append(SbsMessage(1, icao24, t, callsign=callsign))
    if groundspeed_kt is not None and track_deg is not None and not onground:
        out.append(SbsMessage(4, icao24, t, groundspeed_kt=groundspeed_kt, track_deg=track_deg,
                              vertical_rate_fpm=vertical_rate_fpm))
    if lat is not None and lon is not None:
        if onground:
            out.append(SbsMessage(2, icao24, t, altitude_ft=altitude_ft, groundspeed_kt=groundspeed_kt,
                                  track_deg=track_deg, lat=lat, lon=lon, onground=True))
        else:
            out.append(SbsMessage(3, icao24, t, altitude_ft=altitude_ft, lat=lat, lon=lon,
                                  alert=False, emergency=False, spi=False, onground=False))
    if identify and squawk:
        out.append(SbsMessage(6, icao24, t, altitude_ft=altitude_ft, squawk=squawk, alert=False,
                              emergency=False, spi=False, onground=bool(onground)))
    return out


# --- the feed (I/O at the edge) ------------------------------------------------------------

def parse_address(url: str) -> tuple[str, int]:
    """``sbs://host:port`` (or ``sbs:host:port``) -> (host, port); port defaults to 30003."""
    text = url if "//" in url else url.replace("sbs:", "sbs://", 1)
    parsed = urlparse(text)
    if parsed.scheme != "sbs" or not parsed.hostname:
        raise InputError("expected sbs://HOST[:PORT], e.g. sbs://127.0.0.1:30003", url)
    try:
        port = parsed.port or DEFAULT_PORT
    except ValueError:
        raise InputError("port is not a number", url) from None
    return parsed.hostname, port


@dataclass
class FeedStats:
    lines: int = 0
    messages: int = 0  # MSG lines parsed
    other: int = 0  # SEL/ID/AIR/STA/CLK
    malformed: int = 0
    reconnects: int = 0
    last_error: str = ""


class SbsFeed:
    """Lines of an SBS-1 TCP feed, reconnecting when the receiver drops the connection.

    ``lines(timeout)`` yields ``(receive_time, line)`` and ``None`` every ``timeout``
    seconds of silence, so that the caller can run its staleness checks.
    """

    def __init__(self, url: str, reconnect_delay: float = 1.0, connect_timeout: float = 5.0):
        self.url = url
        self.host, self.port = parse_address(url)
        self.reconnect_delay = reconnect_delay
        self.connect_timeout = connect_timeout
        self.stats = FeedStats()
        self._sock: socket.socket | None = None
        self._buf = b""
        self._closed = False

    def _connect(self) -> None:
        sock = socket.create_connection((self.host, self.port), timeout=self.connect_timeout)
        self._sock = sock
        self._buf = b""

    def close(self) -> None:
        self._closed = True
        if self._sock is not None:
            try:
                self._sock.close()
            finally:
                self._sock = None

    def lines(self, timeout: float = 0.5) -> Iterator[tuple[float, str] | None]:
        first = True
        while not self._closed:
            if self._sock is None:
                try:
                    self._connect()
                    if not first:
                        self.stats.reconnects += 1
                    first = False
                except OSError as exc:
                    if first:
                        raise InputError(f"cannot connect: {exc.strerror or exc}", self.url) from None
                    self.stats.last_error = str(exc)
                    yield None
                    time.sleep(self.reconnect_delay)
                    continue
            assert self._sock is not None
            self._sock.settimeout(timeout)
            try:
                chunk = self._sock.recv(65536)
            except socket.timeout:
                yield None
                continue
            except OSError as exc:
                self.stats.last_error = str(exc)
                chunk = b""
            if not chunk:  # the receiver closed the connection: try again
                if self._sock is not None:
                    self._sock.close()
                self._sock = None
                yield None
                if not self._closed:
                    time.sleep(self.reconnect_delay)
                continue
            now = time.time()
            self._buf += chunk
            *complete, self._buf = self._buf.split(b"\n")
            if len(self._buf) > MAX_LINE:  # a stream with no line ends is not SBS: drop it
                self.stats.malformed += 1
                self._buf = b""
            for raw in complete:
                self.stats.lines += 1
                yield now, raw.decode("ascii", errors="replace").rstrip("\r")


# --- messages -> samples (pure state, no I/O) ------------------------------------------------

VELOCITY_MAX_AGE_S = 5.0  # a velocity older than this is not the aircraft's velocity now


@dataclass
class _Aircraft:
    icao24: str
    callsign: str | None = None
    squawk: str | None = None
    velocity: tuple | None = None  # (t, gs m/s, track deg, vertical rate m/s)
    altitude: tuple | None = None  # (t, m) from MSG 5/6/7, for positions without one
    last_t: float = 0.0


class SampleAssembler:
    """SBS messages -> one geodetic sample per position message, as OpenSky's state vectors.

    Position (MSG,2/3) and velocity (MSG,4) arrive in separate messages: a sample takes the
    latest velocity if it is at most ``VELOCITY_MAX_AGE_S`` old, else its velocity is unknown.
    Units become SI with the same factors the OpenSky reader uses.  Aircraft not heard for
    ``forget_after_s`` are forgotten (``forget``), so the state stays bounded.
    """

    def __init__(self, forget_after_s: float = 300.0):
        from specmon.units import FPM, FT, KT

        self._ft, self._kt, self._fpm = FT, KT, FPM
        self.forget_after_s = forget_after_s
        self.aircraft: dict[str, _Aircraft] = {}

    def add(self, msg: SbsMessage, now: float | None = None) -> tuple[str, dict, dict] | None:
        """``(icao24, sample, aircraft info)`` when ``msg`` is a position, else None.  Its time is
        the generated time, else the logged one, else ``now``."""
        from specmon import signals as S

        t = msg.time if msg.time is not None else msg.logged if msg.logged is not None else now
        if t is None:
            return None
        ac = self.aircraft.get(msg.icao24)
        if ac is None:
            ac = self.aircraft[msg.icao24] = _Aircraft(msg.icao24)
        ac.last_t = max(ac.last_t, t)
        if msg.callsign:
            ac.callsign = msg.callsign
        if msg.squawk:
            ac.squawk = msg.squawk
        if msg.transmission == 4 and msg.has_velocity:
            vr = msg.vertical_rate_fpm
            ac.velocity = (t, msg.groundspeed_kt * self._kt, msg.track_deg,
                           math.nan if vr is None else vr * self._fpm)
        if msg.altitude_ft is not None and not msg.has_position:
            ac.altitude = (t, msg.altitude_ft * self._ft)
        if not msg.has_position or msg.transmission not in (2, 3):
            return None
        alt = msg.altitude_ft * self._ft if msg.altitude_ft is not None else math.nan
        if math.isnan(alt) and ac.altitude is not None and t - ac.altitude[0] <= VELOCITY_MAX_AGE_S:
            alt = ac.altitude[1]
        gs = trk = vr = math.nan
        if msg.transmission == 2:  # a surface position carries its own movement
            gs = msg.groundspeed_kt * self._kt if msg.groundspeed_kt is not None else math.nan
            trk = msg.track_deg if msg.track_deg is not None else math.nan
        elif ac.velocity is not None and t - ac.velocity[0] <= VELOCITY_MAX_AGE_S:
            _, gs, trk, vr = ac.velocity
        onground = msg.onground if msg.onground is not None else (msg.transmission == 2)
        sample = {S.TIME: t, S.LAT: msg.lat, S.LON: msg.lon, S.ALT: alt, S.GROUNDSPEED: gs, S.TRACK: trk,
                  S.VERTICAL_RATE: vr, S.ONGROUND: bool(onground)}
        info = {"icao24": ac.icao24, "callsign": ac.callsign, "squawk": ac.squawk}
        return ac.icao24, sample, info

    def forget(self, now: float) -> list[str]:
        gone = [k for k, ac in self.aircraft.items() if now - ac.last_t > self.forget_after_s]
        for k in gone:
            del self.aircraft[k]
        return gone


# --- recordings: the offline reader (`specmon check rec.sbs`) ----------------------------------------

DESCRIPTION = "SBS-1 BaseStation messages (.sbs: what `specmon live sbs://…` records from a feed)"
TELLTALE = "lines 'MSG,3,1,1,4CA2D6,1,…' of up to 22 comma-separated fields"
FORMAT = "sbs"


def sniff(head) -> bool:
    """The first non-blank lines are SBS-1 messages, most of them well formed."""
    text = getattr(head, "text", None)
    if not text:
        return False
    lines = [ln for ln in text.splitlines()[:20] if ln.strip()][:8]
    if not lines or lines[0].split(",", 1)[0] not in MESSAGE_TYPES:
        return False
    good = 0
    for ln in lines[:-1] or lines:  # the last of a 64-KiB head may be cut
        try:
            parse_line(ln)
            good += 1
        except SbsError:
            pass
    return good * 2 >= len(lines[:-1] or lines)


def traces_from_lines(numbered, source: str) -> list:
    """One Trace per aircraft from ``(line number, text)`` pairs of an SBS-1 recording, the
    samples assembled as the live session assembles them (:class:`SampleAssembler`: the same
    messages in the same order give the same samples); malformed lines are counted."""
    import pandas as pd

    from specmon import signals as S
    from specmon.trace import Finding, Trace

    asm = SampleAssembler(forget_after_s=math.inf)
    rows: dict[str, list[dict]] = {}
    info: dict[str, dict] = {}
    malformed: list[int] = []
    for number, line in numbered:
        if not line.strip():
            continue
        try:
            msg = parse_line(line)
        except SbsError:
            malformed.append(number)
            continue
        if msg is None:
            continue
        got = asm.add(msg)
        if got is None:
            continue
        key, sample, ac = got
        sample[S.LINE] = number
        rows.setdefault(key, []).append(sample)
        info[key] = {k: v for k, v in ac.items() if v} | {k: v for k, v in info.get(key, {}).items() if v}
    quality = []
    if malformed:
        shown = ", ".join(str(n) for n in malformed[:6]) + (" …" if len(malformed) > 6 else "")
        quality.append(Finding("malformed", f"{len(malformed)} malformed SBS lines skipped (lines {shown})",
                               severity="warning"))
    traces = []
    for key, samples in rows.items():
        d = pd.DataFrame(samples)
        traces.append(Trace(d, source=source, format=FORMAT, aircraft=dict(info.get(key, {"icao24": key})),
                            alt_datum="pressure", quality=list(quality),
                            meta={"time_basis": "POSIX s (SBS generated date/time, UTC)",
                                  "adsb": True}))  # velocity apart from position: specmon.crosscheck
    return traces


def read(path, **_options) -> list:
    """One Trace per aircraft of an SBS-1 recording."""
    source = str(path)
    try:
        with open(source, encoding="ascii", errors="replace") as fh:
            traces = traces_from_lines(enumerate((ln.rstrip("\r\n") for ln in fh), 1), source)
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror or exc}", source) from None
    if not traces:
        raise InputError("no SBS-1 position messages (MSG,2 or MSG,3 with a time) in the file", source)
    return traces


# --- the live source -----------------------------------------------------------------------------------

class SbsSource:
    """An SBS-1 feed as a source of the live loop (:class:`specmon.live_run.SampleSource`):
    one key per aircraft (its icao24), every line recorded as it arrives, and where each
    aircraft's lines are in the recording, so that its report is the offline reader's on them."""

    alt_datum = "pressure"  # SBS altitudes are barometric, on 1013.25 hPa
    judge_recording_at_end = False
    FORGET_EVERY = 200  # messages between forgetting aircraft no longer heard

    def __init__(self, url: str, record: str | None = None, forget_after_s: float = 120.0,
                 reconnect_delay: float = 1.0):
        from array import array

        self.feed = SbsFeed(url, reconnect_delay=reconnect_delay)
        self.name = url
        self.assembler = SampleAssembler(forget_after_s=forget_after_s)
        self.recording = record
        self._rec = None
        self._pos = self._line = 0
        self._where: dict[str, array] = {}  # icao24 -> (byte offset, line number) of its lines
        self._array = array
        if record:
            try:
                self._rec = open(record, "ab")
            except OSError as exc:
                raise InputError(f"cannot write the recording: {exc.strerror or exc}", record) from None
            self._pos = self._rec.tell()
            if self._pos:  # appending: the line numbers go on from the lines already there
                with open(record, "rb") as fh:
                    self._line = sum(1 for _ in fh)
        self._last_flush = time.monotonic()
        self._clock, self._clock_wall = -math.inf, time.monotonic()

    def arrivals(self, timeout: float):
        from specmon.live_run import Arrival

        stats = self.feed.stats
        for item in self.feed.lines(timeout=timeout):
            if self._rec is not None and time.monotonic() - self._last_flush >= 1.0:
                self._rec.flush()
                self._last_flush = time.monotonic()
            if item is None:
                yield None
                continue
            at = self._record(item[1])
            try:
                msg = parse_line(item[1])
            except SbsError:
                stats.malformed += 1
                continue
            if msg is None:
                if item[1].strip():
                    stats.other += 1
                continue
            stats.messages += 1
            if at is not None:
                self._where.setdefault(msg.icao24, self._array("q")).extend(at)
            if stats.messages % self.FORGET_EVERY == 0:
                # not heard for longer than the session keeps an aircraft (forget_after_s is at least
                # twice its vanish time): its approach, if any, has been judged; memory stays bounded
                for gone in self.assembler.forget(self._clock):
                    self._where.pop(gone, None)
            got = self.assembler.add(msg)
            if got is None:
                continue
            key, sample, info = got
            self._clock, self._clock_wall = max(self._clock, sample["time"]), time.monotonic()
            yield Arrival(key, sample, info)

    def _record(self, line: str) -> tuple[int, int] | None:
        """Append the line as received; its (byte offset, line number) in the recording."""
        if self._rec is None:
            return None
        data = line.encode("ascii", errors="replace") + b"\n"
        at = (self._pos, self._line + 1)
        self._rec.write(data)
        self._pos += len(data)
        self._line += 1
        return at

    def now(self) -> float:
        """The feed's clock: the latest sample time, plus the wall time since it arrived."""
        if not math.isfinite(self._clock):
            return -math.inf
        return self._clock + (time.monotonic() - self._clock_wall)

    def recorded_trace(self, key: str):
        if self._rec is None:
            raise InputError("the feed is not recorded (--no-record)", self.name)
        self._rec.flush()
        where = self._where.get(key)
        numbered = []
        if where is not None:
            with open(self.recording, "rb") as fh:
                for k in range(0, len(where), 2):
                    fh.seek(where[k])
                    numbered.append((int(where[k + 1]), fh.readline().decode("ascii", "replace").rstrip("\n")))
        traces = [t for t in traces_from_lines(numbered, str(self.recording)) if t.aircraft.get("icao24") == key]
        if not traces:
            raise InputError(f"no positions of {key} in the recording", str(self.recording))
        return traces[0]

    def recorded_traces(self) -> list:
        if self._rec is None:
            return []
        self._rec.flush()
        return read(self.recording)

    def alert(self, text: str) -> None:
        """An SBS feed is read-only: nothing to tell."""

    def status(self) -> str:
        st = self.feed.stats
        return f"{st.messages} messages, {st.malformed} malformed"

    def summary(self) -> str:
        st = self.feed.stats
        return (f"feed: {st.lines} lines, {st.messages} messages, {st.malformed} malformed skipped, "
                f"{st.reconnects} reconnects" + (f"; recorded to {self.recording}" if self.recording else ""))

    def close(self) -> None:
        self.feed.close()
        if self._rec is not None:
            self._rec.close()

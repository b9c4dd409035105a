"""MAVLink telemetry logs (``.tlog``, as QGroundControl and MAVProxy write them), via pymavlink.

A tlog is a sequence of records: an 8-byte big-endian timestamp (µs since the Unix epoch,
when the ground station received the packet) followed by one MAVLink 1 (0xFE) or MAVLink 2
(0xFD) packet.  pymavlink's ``mavmmaplog`` opens it as an mmap-indexed log; we ask it only
for the message types we use (``recv_match(type=[...])`` skips the rest through its index,
which is what makes a large tlog quick to read).  Blocks of the file that hold no tlog
records (padding, random bytes: pymavlink's indexer would walk them byte by byte in Python)
are left out by a pre-scan before pymavlink sees the file, as for DataFlash logs.

Signals, one Trace per system id that sent positions:

* position: GLOBAL_POSITION_INT (lat/lon 1e-7 deg, ``alt`` mm MSL — the autopilot's fused
  altitude, vx/vy/vz cm/s NED), falling back to GPS_RAW_INT (GNSS, fix ≥ 3D) when a system
  sends no GLOBAL_POSITION_INT;
* attitude: ATTITUDE (rad -> deg, rates rad/s -> deg/s), interpolated onto the position clock;
* air data: VFR_HUD airspeed (m/s), and its climb where GPS_RAW_INT is the position source;
* ``alt_geometric``: GPS_RAW_INT altitude (GNSS MSL) beside the fused one.
"""

from __future__ import annotations

import importlib
import mmap
import os
import pkgutil
import tempfile
from collections import Counter, defaultdict
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.trace import Finding, Trace

from . import _logs
from ._common import BLOCK, content_end
from .mavlink_clock import VehicleClock

FORMAT = "tlog"
TIME_BASIS = ("POSIX s: the vehicle's time since boot (time_boot_ms / time_usec) anchored to the receive time "
              "of its first time-stamped message, as the live link has it")
WANTED = ["HEARTBEAT", "GLOBAL_POSITION_INT", "GPS_RAW_INT", "ATTITUDE", "VFR_HUD", "BAD_DATA"]
POSITION_TYPES = ("GLOBAL_POSITION_INT", "GPS_RAW_INT")
MAX_RECORD = 8 + 12 + 255 + 13  # timestamp + MAVLink 2 header/CRC + payload + signature
MAV_AUTOPILOT_INVALID = 8  # a ground station's or a peripheral's heartbeat
ATTITUDE_MAX_GAP_S = 0.5
AIR_DATA_MAX_GAP_S = 1.5
GNSS_MAX_GAP_S = 1.0
_EPOCH_2000_US = 946_684_800 * 10**6
_EPOCH_2100_US = 4_102_444_800 * 10**6


def sniff(head) -> bool:
    """Two consecutive tlog records: a plausible µs timestamp, then a MAVLink packet."""
    head = bytes(getattr(head, "raw", head))  # adapters.Head or plain bytes
    ofs = 0
    for _ in range(2):
        if len(head) < ofs + 10:
            return ofs > 0  # one good record, then the end of a short (or truncated) file
        tusec = int.from_bytes(head[ofs:ofs + 8], "big")
        marker, plen = head[ofs + 8], head[ofs + 9]
        if marker not in (0xFD, 0xFE) or not _EPOCH_2000_US <= tusec <= _EPOCH_2100_US:
            return False
        ofs += _record_length(marker, plen, head[ofs + 10] if marker == 0xFD else 0)
    return True


def _record_length(marker: int, payload_len: int, incompat_flags: int) -> int:
    if marker == 0xFE:
        return 8 + 8 + payload_len
    return 8 + 12 + payload_len + (13 if incompat_flags & 0x01 else 0)


def known_dialects() -> list[str]:
    from pymavlink.dialects import v20
    return sorted(m.name for m in pkgutil.iter_modules(v20.__path__) if not m.name.startswith("_"))


def _check_dialect(dialect: str, source: str) -> None:
    try:
        importlib.import_module(f"pymavlink.dialects.v20.{dialect}")
    except ModuleNotFoundError:
        raise InputError(f"unknown MAVLink dialect {dialect!r}; pymavlink knows "
                         f"{', '.join(known_dialects())}", source, "--dialect") from None


def read(path, sysid: int | None = None, dialect: str = "ardupilotmega", **_options) -> list[Trace]:
    """One Trace per system that sent positions (or only ``sysid``)."""
    source = str(path)
    size = _logs.file_size(source)
    _check_dialect(dialect, source)
    extent = _tlog_extent(source, size)

    rows: dict[tuple[int, str], list[tuple]] = defaultdict(list)
    heartbeats: dict[int, dict] = {}
    bad_data: list[tuple[float, str]] = []
    clocks: dict[int, VehicleClock] = {}
    with _logs.quiet(), tempfile.TemporaryDirectory() as tmp:
        # pymavlink reads a copy without the blocks that hold no tlog records
        readable = source if extent.whole else extent.copy(source, tmp, ".tlog")
        valid = None
        try:
            conn = _open(readable, dialect)
        except Exception as exc:  # pymavlink raises anything from OSError to struct.error
            # Its indexer stops on bytes that look like the first record of a message type but do
            # not decode (pymavlink 2.4.50: AttributeError '_instance_field' after 2 KB of
            # garbage): the records that are valid are read from a copy without the rest.
            valid = _valid_copy(readable, dialect, tmp)
            if valid is None:
                raise InputError(f"no valid tlog record: pymavlink cannot open it as a MAVLink log "
                                 f"({type(exc).__name__}: {exc})", source) from None
            try:
                conn = _open(valid.path, dialect)
            except Exception as exc2:
                raise InputError(f"pymavlink cannot open it as a MAVLink log: {exc2}", source) from None

        def to_source(offsets) -> np.ndarray:  # offsets in the file pymavlink read -> in ``source``
            return extent.original(valid.records.original(offsets) if valid else offsets)

        try:
            _collect(conn, rows, heartbeats, bad_data, clocks)
            index = _packet_index(conn, os.path.getsize(valid.path if valid else readable), to_source)
        finally:
            conn.close()
    quality = _file_findings(index, source, extent, valid, bad_data)
    systems = sorted({sid for (sid, mtype) in rows if mtype in POSITION_TYPES})
    if not systems:
        counts = Counter({mtype: len(v) for (sid, mtype), v in rows.items()})
        seen = ", ".join(f"{k} ×{n}" for k, n in counts.most_common()) or "no decodable MAVLink message"
        damage = "".join(f"; {f.message}" for f in quality if f.kind in ("truncated", "corrupt"))
        raise InputError(f"no position messages (GLOBAL_POSITION_INT or GPS_RAW_INT) in the log; "
                         f"it has {seen}{damage}", source)
    if sysid is not None:
        if sysid not in systems:
            raise InputError(f"no positions from system {sysid} in the log; systems with positions: "
                             f"{', '.join(map(str, systems))}", source, "--sysid")
        systems = [sysid]
    # each system on its own: one whose positions are all impossible does not hide the others
    traces, failed = [], []
    for sid in systems:
        try:
            traces.append(_trace_for(sid, rows, heartbeats.get(sid, {}), index, quality, source, dialect, systems,
                                     clocks[sid]))
        except InputError as exc:
            failed.append(exc)
    if not traces:
        raise failed[0]
    for exc in failed:
        for tr in traces:
            tr.quality.append(Finding("system", f"not read: {exc.problem}", severity="warning"))
    return traces


def _open(path: str, dialect: str):
    """pymavlink's mmap-indexed tlog reader, whatever the file's name: ``mavlink_connection``
    picks a reader by the name (a ``.bin`` is read as DataFlash, a ``.log`` as DataFlash text,
    a path with ``:`` is a network address, one with ``/bin/`` is executed)."""
    from pymavlink import mavutil

    mavutil.set_dialect(dialect)
    return mavutil.mavmmaplog(path)


# --- garbage: what pymavlink is not given --------------------------------------------------

# The pre-scan counts tlog record starts per 64 KiB block.  Every record starts with its
# receive time, 8 bytes big-endian µs since the epoch, whose first three bytes change once in
# 2^40 µs (12.7 days): they are the marker, taken from the log's first record (and the values
# either side, for a log that crosses a boundary).  The F3A tlog's blocks hold 1421-1452 of
# them; 64 MiB of random bytes 6, of NUL bytes none (measured); a block of records holds at
# least 65536 / MAX_RECORD = 227.  Records more than a day from the log's median are dropped
# anyway (``_Index.plausible``).
RECORDS = "tlog records"
_TOP_2000, _TOP_2100 = _EPOCH_2000_US >> 48, _EPOCH_2100_US >> 48  # the second byte of a receive time


def _tlog_extent(source: str, size: int) -> _logs.Extent:
    """The byte ranges of ``source`` pymavlink is given (:func:`_logs.log_extent`); an
    InputError when the first 64 MiB hold no two consecutive tlog records."""
    with open(source, "rb") as fh:
        content, _, pad = content_end(fh)
        limit = min(content, _logs.GIVE_UP_BYTES)
        first = _first_record(fh, limit)
    if first is None:
        if size <= 2 * BLOCK:  # too short to tell: the record-by-record scan decides
            return _logs.Extent(((0, size),), size)
        if content == 0:
            raise InputError(f"holds only padding ({size} bytes of 0x{pad:02x}), no tlog record", source)
        raise InputError(f"not a MAVLink tlog: no two consecutive tlog records (receive time and MAVLink "
                         f"packet) in its first {limit} bytes (random data or padding); not read", source)
    start, first = first
    top = first >> 40
    markers = tuple((top + d).to_bytes(3, "big") for d in (-1, 0, 1))
    extent = _logs.log_extent(source, size, markers, RECORDS, "a MAVLink tlog", "its first records", content)
    kept = list(extent.kept)
    if extent.padded:  # no padding at all for pymavlink (its reader reports a 'Bad prefix' in it)
        kept[-1] = (kept[-1][0], max(kept[-1][0] + 1, content))
    if start > 0:
        # Nor the garbage before the first records: pymavlink's indexer decodes the first record
        # of each message type it meets, and a phantom one in garbage before the real ones stops
        # it reading that type at all (1 MiB of random bytes before the F3A tlog: nothing read).
        kept = [(max(a, start), b) for a, b in kept if b > start]
    return replace(extent, kept=tuple(kept))


def _first_record(fh, limit: int) -> tuple[int, int] | None:
    """Offset and receive time (µs) of the first of two consecutive plausible records (a receive time
    between 2000 and 2100, then a MAVLink packet; the second within a day of the first) in
    the first ``limit`` bytes; candidates found with numpy, 1 MiB at a time."""
    step = 1 << 20
    for start in range(0, limit, step):
        fh.seek(start)
        chunk = fh.read(min(step, limit - start) + 2 * MAX_RECORD + 10)
        buf = np.frombuffer(chunk, dtype=np.uint8)
        n = min(step, len(buf) - 10)
        if n <= 0:
            break
        second = buf[1:n + 1]
        marker = buf[8:n + 8]
        for i in np.flatnonzero((buf[:n] == 0) & (second >= _TOP_2000) & (second <= _TOP_2100)
                                & ((marker == 0xFD) | (marker == 0xFE))):
            t0 = _plausible_record(chunk, int(i))
            if t0 is None:
                continue
            nxt = int(i) + _record_length(chunk[i + 8], chunk[i + 9], chunk[i + 10])
            t1 = _plausible_record(chunk, nxt)
            if t1 is not None and abs(t1 - t0) <= 86_400 * 10**6:
                return start + int(i), t0
    return None


def _plausible_record(chunk: bytes, ofs: int) -> int | None:
    """The receive time (µs) of a record at ``ofs`` whose header looks like one, else None."""
    if ofs + 11 > len(chunk) or chunk[ofs + 8] not in (0xFD, 0xFE):
        return None
    tusec = int.from_bytes(chunk[ofs:ofs + 8], "big")
    return tusec if _EPOCH_2000_US <= tusec <= _EPOCH_2100_US else None


# --- a damaged log -----------------------------------------------------------------------------
@dataclass(frozen=True)
class _ValidCopy:
    """The valid records of a file pymavlink rejected, copied: ``path``; where they are in the
    file (``records``, an extent of it); the damaged stretches between them (file offsets) with
    the receive times of the records around each."""

    path: str
    records: _logs.Extent
    damaged: list[tuple[_logs.Stretch, float | None, float | None]]


def _valid_copy(path: str, dialect: str, folder: str) -> _ValidCopy | None:
    """A copy of the valid tlog records of ``path`` in ``folder`` (None if there is none).

    A Python scan, record by record and byte by byte through damage: only ever given what the
    pre-scan kept (the log and a block of slack around it), and the file is mapped, not read."""
    mav = importlib.import_module(f"pymavlink.dialects.v20.{dialect}").MAVLink(None)
    size = os.path.getsize(path)
    with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
        records: list[tuple[int, int, float]] = []  # (start, end, receive time)
        ofs = 0
        while ofs + 10 <= size:
            rec = _record_at(data, ofs, mav, records[-1][2] if records else None)
            if rec is None:
                ofs += 1  # not a record: look for the next one byte by byte
                continue
            records.append((ofs, ofs + rec[0], rec[1]))
            ofs += rec[0]
        if not records:
            return None
        runs: list[list[int]] = []  # consecutive records: one range of the copy
        for a, b, _ in records:
            if runs and runs[-1][1] == a:
                runs[-1][1] = b
            else:
                runs.append([a, b])
        copy = os.path.join(folder, "valid.tlog")
        with open(copy, "wb") as out:
            for a, b in runs:
                out.write(data[a:b])
    starts = np.array([r[0] for r in records], dtype=np.int64)
    lengths = np.array([r[1] - r[0] for r in records], dtype=np.int64)
    times = np.array([r[2] for r in records])

    def time_before(o):
        i = int(np.searchsorted(starts, o)) - 1
        return float(times[i]) if i >= 0 else None

    def time_after(o):
        i = int(np.searchsorted(starts, o))
        return float(times[i]) if i < len(times) else None

    damaged = [(s, time_before(s.start), time_after(s.end)) for s in _logs.uncovered(starts, lengths, size)]
    return _ValidCopy(copy, _logs.Extent(tuple((a, b) for a, b in runs), size), damaged)


def _record_at(data: bytes, ofs: int, mav, t_prev: float | None) -> tuple[int, float] | None:
    """(length, receive time) of a valid tlog record at ``ofs``: a plausible timestamp (within a
    day of the previous record's), a whole MAVLink packet, a good CRC where the dialect knows
    the message (an unknown id cannot be checked and is kept, as pymavlink's indexer keeps it)."""
    marker = data[ofs + 8]
    if marker not in (0xFD, 0xFE):
        return None
    tusec = int.from_bytes(data[ofs:ofs + 8], "big")
    if not _EPOCH_2000_US <= tusec <= _EPOCH_2100_US:
        return None
    t = tusec * 1e-6
    if t_prev is not None and abs(t - t_prev) > 86400.0:
        return None
    length = _record_length(marker, data[ofs + 9], data[ofs + 10] if marker == 0xFD else 0)
    if ofs + length > len(data):
        return None
    try:
        mav.decode(bytearray(data[ofs + 8:ofs + length]))
    except Exception:  # pymavlink's MAVError (CRC, length), struct.error on a short header
        return None
    return length, t


# --- reading -----------------------------------------------------------------------------

def _collect(conn, rows, heartbeats, bad_data, clocks: dict[int, VehicleClock]) -> None:
    """Pull the wanted messages out; field access stays in this one loop for speed.  Each
    system's messages are put on its own clock (:mod:`specmon.adapters.mavlink_clock`), and a
    position takes the last VFR_HUD before it in the file (its time, airspeed and climb), as
    the live link puts and pairs them as they arrive."""
    air: dict[int, tuple[float, float, float]] = {}
    no_air = (np.nan, np.nan, np.nan)
    while True:
        msg = conn.recv_match(type=WANTED)
        if msg is None:
            return
        mtype = msg.get_type()
        arrival = msg._timestamp  # the tlog record's receive time
        ofs = getattr(conn, "offset", -1)  # mavmmaplog: byte offset of this record
        if mtype == "BAD_DATA":
            bad_data.append((arrival, str(getattr(msg, "reason", ""))))
            continue
        sid = msg.get_srcSystem()
        clock = clocks.get(sid)
        if clock is None:
            clock = clocks[sid] = VehicleClock()
        t = clock.time(msg, arrival)
        if mtype == "GLOBAL_POSITION_INT":
            rows[sid, mtype].append((t, msg.lat, msg.lon, msg.alt, msg.relative_alt,
                                     msg.vx, msg.vy, msg.vz, ofs, *air.get(sid, no_air)))
        elif mtype == "GPS_RAW_INT":
            rows[sid, mtype].append((t, msg.lat, msg.lon, msg.alt, msg.vel, msg.cog, msg.fix_type, ofs,
                                     *air.get(sid, no_air)))
        elif mtype == "ATTITUDE":
            rows[sid, mtype].append((t, msg.roll, msg.pitch, msg.yaw,
                                     msg.rollspeed, msg.pitchspeed, msg.yawspeed))
        elif mtype == "VFR_HUD":
            rows[sid, mtype].append((t, msg.airspeed, msg.groundspeed, msg.climb, msg.alt))
            air[sid] = (t, float(msg.airspeed), float(msg.climb))
        elif mtype == "HEARTBEAT":
            rows[sid, mtype].append((t,))
            if msg.autopilot != MAV_AUTOPILOT_INVALID and sid not in heartbeats:
                heartbeats[sid] = {"type": _enum("MAV_TYPE", msg.type),
                                   "autopilot": _enum("MAV_AUTOPILOT", msg.autopilot),
                                   "compid": msg.get_srcComponent()}


def _enum(name: str, value: int) -> str:
    from pymavlink import mavutil
    entry = mavutil.mavlink.enums.get(name, {}).get(value)
    return entry.name.removeprefix(f"{name}_") if entry is not None else str(value)


class _Index:
    """Every record pymavlink's indexer recognised: offset in the file, length, receive time,
    and offset in the file pymavlink read (a copy without the garbage, or the file itself)."""

    def __init__(self, offsets: np.ndarray, lengths: np.ndarray, times: np.ndarray, read_offsets: np.ndarray):
        order = np.argsort(read_offsets, kind="stable")
        self.offsets, self.lengths, self.times = offsets[order], lengths[order], times[order]
        self.read_offsets = read_offsets[order]

    def message_number(self, read_offsets) -> np.ndarray:
        """The record numbers (0-based) of records at these offsets in the file pymavlink read."""
        return np.searchsorted(self.read_offsets, np.asarray(read_offsets, dtype=np.int64))

    def time_before(self, ofs: int) -> float | None:
        """Receive time of the last record that starts before ``ofs``."""
        i = int(np.searchsorted(self.offsets, ofs)) - 1
        return float(self.times[i]) if 0 <= i < len(self.times) else None

    def time_after(self, ofs: int) -> float | None:
        i = int(np.searchsorted(self.offsets, ofs))
        return float(self.times[i]) if i < len(self.times) else None

    def plausible(self) -> "_Index":
        """Drop records whose timestamp is more than a day from the log's median.

        pymavlink's indexer takes any 0xFD/0xFE byte with a known id as a record start, so
        corrupted bytes yield phantom records; their 8-byte 'timestamps' give them away.
        """
        if len(self.times) == 0:
            return self
        keep = np.abs(self.times - np.median(self.times)) < 86400.0
        return _Index(self.offsets[keep], self.lengths[keep], self.times[keep], self.read_offsets[keep])


def _packet_index(conn, size: int, to_source) -> _Index | None:
    """The records pymavlink indexed (mavmmaplog only), with their lengths; ``size``: of the file
    it read, ``to_source``: its offsets -> the original file's."""
    offsets_by_type = getattr(conn, "offsets", None)
    data = getattr(conn, "data_map", None)
    if not isinstance(offsets_by_type, dict) or data is None:
        return None
    offsets = np.fromiter((o for lst in offsets_by_type.values() for o in lst), dtype=np.int64)
    buf = np.frombuffer(data, dtype=np.uint8)
    ok = offsets + 10 < size
    offsets = offsets[ok]
    marker = buf[offsets + 8].astype(np.int64)
    plen = buf[offsets + 9].astype(np.int64)
    flags = buf[np.minimum(offsets + 10, size - 1)].astype(np.int64)
    lengths = np.where(marker == 0xFE, 16 + plen, 20 + plen + np.where(flags & 1, 13, 0))
    stamp = np.zeros(len(offsets), dtype=np.float64)
    for k in range(8):  # big-endian µs, assembled byte by byte (vectorised)
        stamp = stamp * 256.0 + buf[offsets + k]
    return _Index(to_source(offsets), lengths, stamp * 1e-6, offsets).plausible()


def _file_findings(index: _Index | None, source: str, extent: _logs.Extent, valid: _ValidCopy | None,
                   bad_data) -> list[Finding]:
    """Findings on the file as a whole, every byte range in the original file's offsets: what
    the pre-scan left out at the end, what the valid-record copy left out, stretches pymavlink
    skipped (packets of ids unknown to the dialect counted, the rest corrupt), a truncated end,
    packets that failed to decode."""
    size, end = extent.size, extent.end
    out: list[Finding] = []
    damaged = []  # the valid-record scan's stretches, in the file's offsets
    for s, t0, t1 in valid.damaged if valid else []:
        a, b = (int(o) for o in extent.original([s.start, s.end - 1]))
        damaged.append((_logs.Stretch(a, b + 1), t0, t1))
    tail = None  # where the part of the file that was not read begins
    if end < size:
        tail = end
    if index is not None:
        unknown: Counter = Counter()
        corrupt = []
        with open(source, "rb") as fh:
            for s in _logs.uncovered(index.offsets, index.lengths, end):
                if any(d.start <= s.start and s.end <= d.end for d, _, _ in damaged):
                    continue  # reported by the scan
                if tail is not None and s.end >= end:
                    tail = s.start  # the undecoded end of what was read belongs to what was not
                    continue
                fh.seek(s.start)
                head = fh.read(min(s.size, 10))  # garbage fails here, before a 64 MiB read
                known = (_unknown_frames(head + fh.read(min(s.size, 64 * 2**20) - 10))
                         if len(head) == 10 and head[8] in (0xFD, 0xFE) else None)
                if known:
                    unknown.update(known)
                else:
                    corrupt.append(s)
        if unknown:
            ids = ", ".join(str(i) for i in sorted(unknown))
            out.append(Finding("dialect", f"{sum(unknown.values())} packets with message ids {ids} "
                                          f"unknown to the dialect; skipped", severity="info"))
    if tail is not None and damaged and damaged[-1][0].end >= end:
        tail = min(tail, damaged.pop()[0].start)
    for s, t0, t1 in reversed(damaged):  # first, as they are the reason the file was read from a copy
        where = "at the end of the file" if s.end >= size else "inside the file"
        out.insert(0, Finding("corrupt", f"bytes {s.start}-{s.end - 1} ({s.size} bytes, {where}) are not valid "
                                      "tlog records: skipped; the valid records around them are read",
                           t0, t1, "warning"))
    if index is not None:
        cut = None
        if tail is None:
            corrupt, cut = _logs.split_tail(corrupt, size, MAX_RECORD)
        out.extend(_logs.stretch_findings(corrupt, index.time_before, index.time_after, "tlog record"))
        over = _logs.overrun(index.offsets, index.lengths, end)
        cut = cut if over is None else over
        if cut is not None:
            out.append(_logs.truncation_finding(cut, size, "tlog record", index.time_before(cut)))
    if tail is not None:
        t_last = index.time_before(tail) if index is not None else None
        out.append(_logs.garbage_finding(tail, size, extent.padded, t_last, RECORDS))
    if bad_data:
        reasons = Counter(r.split(" in msgID")[0] for _, r in bad_data)
        text = "; ".join(f"{n} × {r}" for r, n in reasons.most_common(3))
        out.append(Finding("corrupt", f"{len(bad_data)} packets failed to decode ({text}); skipped",
                           bad_data[0][0], bad_data[-1][0], "warning"))
    return out


def _unknown_frames(chunk: bytes) -> Counter | None:
    """If ``chunk`` is whole tlog records (of ids the dialect lacks), their ids; else None."""
    ids: Counter = Counter()
    ofs = 0
    while ofs < len(chunk):
        if ofs + 10 > len(chunk) or chunk[ofs + 8] not in (0xFD, 0xFE):
            return None
        marker, plen = chunk[ofs + 8], chunk[ofs + 9]
        if marker == 0xFE:
            mid = chunk[ofs + 13] if ofs + 14 <= len(chunk) else None
        else:
            mid = int.from_bytes(chunk[ofs + 15:ofs + 18], "little") if ofs + 18 <= len(chunk) else None
        ofs += _record_length(marker, plen, chunk[ofs + 10] if marker == 0xFD else 0)
        if mid is None or ofs > len(chunk):
            return None
        ids[mid] += 1
    return ids or None


# --- one system -> one Trace ---------------------------------------------------------------

def _air(t: np.ndarray, positions: pd.DataFrame, column: str) -> np.ndarray:
    """The air data paired with each position (the last VFR_HUD before it), NaN when older than
    AIR_DATA_MAX_GAP_S or when none came before."""
    age = t - positions["t_air"].to_numpy(dtype=float)
    return np.where(age <= AIR_DATA_MAX_GAP_S, positions[column].to_numpy(dtype=float), np.nan)


def _frame(rows: list[tuple], columns: list[str]) -> pd.DataFrame:
    return pd.DataFrame.from_records(rows, columns=columns) if rows else pd.DataFrame(columns=columns)


def _trace_for(sid: int, rows, heartbeat: dict, index: _Index | None, file_quality: list[Finding],
               source: str, dialect: str, systems: list[int], clock: VehicleClock) -> Trace:
    air = ["t_air", "air_airspeed", "air_climb"]  # the last VFR_HUD before each position
    gpi = _frame(rows.get((sid, "GLOBAL_POSITION_INT"), []),
                 ["t", "lat", "lon", "alt", "relative_alt", "vx", "vy", "vz", "ofs", *air])
    gps = _frame(rows.get((sid, "GPS_RAW_INT"), []),
                 ["t", "lat", "lon", "alt", "vel", "cog", "fix_type", "ofs", *air])
    att = _frame(rows.get((sid, "ATTITUDE"), []), ["t", "roll", "pitch", "yaw", "p", "q", "r"])
    vfr = _frame(rows.get((sid, "VFR_HUD"), []), ["t", "airspeed", "groundspeed", "climb", "alt"])
    gpi = gpi[(gpi["lat"] != 0) | (gpi["lon"] != 0)]  # autopilots send zeros before the first fix
    gps_fix = gps[gps["fix_type"] >= 3]
    quality: list[Finding] = list(file_quality)
    if clock.resets:
        quality.append(Finding("clock", f"the vehicle's clock restarted {clock.resets} time(s) (time since boot "
                                        "went back: a reboot); its times were anchored again on the receive time",
                               severity="info"))
    notes: dict[str, str] = {}
    vned = None

    if len(gpi):
        pos = gpi
        t = gpi["t"].to_numpy(dtype=float)
        d = pd.DataFrame({S.TIME: t, S.LAT: gpi["lat"] * 1e-7, S.LON: gpi["lon"] * 1e-7,
                          S.ALT: gpi["alt"] * 1e-3})
        vn, ve, vd = (gpi[c].to_numpy(dtype=float) * 0.01 for c in ("vx", "vy", "vz"))
        d[S.GROUNDSPEED], d[S.TRACK], d[S.VERTICAL_RATE] = _logs.ground_from_ned(vn, ve, vd)
        vned, vsource = (vn, ve, vd), "GLOBAL_POSITION_INT vx/vy/vz"
        ofs = gpi["ofs"].to_numpy()
        notes["altitude_note"] = "alt = GLOBAL_POSITION_INT.alt (autopilot's fused altitude, m MSL)"
        if len(gps_fix):
            d[S.ALT_GEOMETRIC] = _logs.onto(t, gps_fix["t"], gps_fix["alt"] * 1e-3, GNSS_MAX_GAP_S)
            notes["altitude_note"] += "; alt_geometric = GPS_RAW_INT.alt (GNSS, m MSL)"
        position_source = "GLOBAL_POSITION_INT"
    elif len(gps_fix):
        pos = gps_fix
        t = gps_fix["t"].to_numpy(dtype=float)
        d = pd.DataFrame({S.TIME: t, S.LAT: gps_fix["lat"] * 1e-7, S.LON: gps_fix["lon"] * 1e-7,
                          S.ALT: gps_fix["alt"] * 1e-3})
        d[S.ALT_GEOMETRIC] = d[S.ALT]
        vel = gps_fix["vel"].to_numpy(dtype=float)
        cog = gps_fix["cog"].to_numpy(dtype=float)
        d[S.GROUNDSPEED] = np.where(vel == 65535, np.nan, vel * 0.01)  # UINT16_MAX: unknown
        d[S.TRACK] = np.where(cog == 65535, np.nan, cog * 0.01)
        d[S.VERTICAL_RATE] = _air(t, pos, "air_climb") if len(vfr) else np.nan
        trk = np.radians(d[S.TRACK].to_numpy(dtype=float))
        gs = d[S.GROUNDSPEED].to_numpy(dtype=float)
        vned, vsource = (gs * np.cos(trk), gs * np.sin(trk), -d[S.VERTICAL_RATE].to_numpy(dtype=float)), \
            "GPS_RAW_INT vel/cog with VFR_HUD climb"
        ofs = gps_fix["ofs"].to_numpy()
        notes["altitude_note"] = "alt = GPS_RAW_INT.alt (GNSS, m MSL); no GLOBAL_POSITION_INT in the log"
        quality.append(Finding("source", "no GLOBAL_POSITION_INT from this system: positions from "
                                         "GPS_RAW_INT (5 Hz GNSS, fix ≥ 3D)", severity="info"))
        position_source = "GPS_RAW_INT"
    else:
        raise InputError(f"system {sid} sent GPS_RAW_INT without a 3D fix and no GLOBAL_POSITION_INT: "
                         "no usable position", source)

    if len(att):
        at = att["t"].to_numpy(dtype=float)
        d[S.PHI] = _logs.onto(t, at, np.degrees(att["roll"]), ATTITUDE_MAX_GAP_S)
        d[S.THETA] = _logs.onto(t, at, np.degrees(att["pitch"]), ATTITUDE_MAX_GAP_S)
        d[S.PSI] = _logs.onto(t, at, np.degrees(att["yaw"]) % 360.0, ATTITUDE_MAX_GAP_S, angle=True)
        for col, src in ((S.P, "p"), (S.Q, "q"), (S.R, "r")):
            d[col] = _logs.onto(t, at, np.degrees(att[src]), ATTITUDE_MAX_GAP_S)
    if len(vfr):
        # the last VFR_HUD before the position, as a live link has it when the position arrives
        d[S.AIRSPEED] = _air(t, pos, "air_airspeed")
    d[S.LINE] = (1 + index.message_number(ofs)) if index is not None and (ofs >= 0).all() \
        else np.arange(1, len(d) + 1)
    notes["velocity_note"] = _logs.add_body_velocity(d, *vned, source=vsource)
    d, dropped = _logs.clean_positions(d)
    quality.extend(dropped)
    if len(d) == 0:
        raise InputError(f"system {sid}: no valid position left after dropping impossible samples", source)

    counts = {mtype: len(rows.get((sid, mtype), [])) for mtype in WANTED if mtype != "BAD_DATA"}
    aircraft = {"sysid": sid, **{k: heartbeat[k] for k in ("type", "autopilot") if k in heartbeat}}
    meta = {"position_source": position_source, "dialect": dialect, "message_counts": counts,
            "systems": systems, "time_basis": TIME_BASIS, "clock_resets": clock.resets,
            "line_basis": "number of the record in the tlog (1-based)", **notes}
    return _logs.make_trace(d, source, FORMAT, aircraft, meta, quality)



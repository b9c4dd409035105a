"""PX4 ULog (``.ulg``) via pyulog.

Topics (instance 0):

* ``vehicle_global_position`` — lat, lon (deg), alt (m AMSL): the position;
  without it, ``vehicle_gps_position`` / ``sensor_gps`` (GNSS, 1e-7 deg, mm);
* ``vehicle_attitude`` — q (w, x, y, z, body to NED) -> φ, θ, ψ (deg);
* ``vehicle_angular_velocity`` — xyz (rad/s) -> p, q, r (deg/s);
* ``vehicle_local_position`` — vx, vy, vz (m/s NED): ground velocity and, with the attitude,
  the body-frame u, v, w;
* ``airspeed_validated`` (else ``airspeed``) — true airspeed (m/s).

Time: ULog timestamps are µs since boot.  Where the GNSS topic carries ``time_utc_usec``
the trace is shifted to POSIX seconds; otherwise it stays in seconds since boot and
``meta["time_basis"]`` says so.
"""

from __future__ import annotations

import mmap
import os
import tempfile
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.trace import Finding, Trace

from . import _logs
from ._common import content_end, padding_finding

MAGIC = b"ULog\x01\x12\x35"
SYNC_MAGIC = b"\x2f\x73\x13\x20\x25\x0c\xbb\x12"
_MESSAGE_TYPES = frozenset(b"BFIMPQARDLCSO")  # the ULog message types of the format spec
_DATA = ord("D")
POSITION_TOPICS = ("vehicle_global_position", "vehicle_gps_position", "sensor_gps")
AIRSPEED_TOPICS = ("airspeed_validated", "airspeed")
TOPICS = [*POSITION_TOPICS, "vehicle_attitude", "vehicle_angular_velocity", "vehicle_local_position",
          *AIRSPEED_TOPICS]
ATTITUDE_MAX_GAP_S = 0.5
VELOCITY_MAX_GAP_S = 1.0
AIR_DATA_MAX_GAP_S = 1.5


def sniff(head) -> bool:
    raw = getattr(head, "raw", head)
    return bytes(raw[:7]) == MAGIC


def read(path, **_options) -> list[Trace]:
    source = str(path)
    _logs.file_size(source)
    with open(source, "rb") as fh:
        head = fh.read(16)
    if len(head) < 16 or head[:7] != MAGIC:
        raise InputError("not a ULog file (no 'ULog' header)", source, "byte 0")
    with open(source, "rb") as fh:
        end, size, pad = content_end(fh)
        # mapped, not read: a log followed by gigabytes of garbage costs no memory of its own,
        # and padding at the end (zeros, erased flash) is not even looked at
        data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    try:
        return _read(source, data, end, size, pad)
    finally:
        data.close()


def _read(source: str, data, end: int, size: int, pad: int) -> list[Trace]:
    """The log in ``data`` (the file mapped), read up to ``end`` (padding after it)."""
    from pyulog import ULog

    walk = _walk(data, end)
    read_from, tmp = source, None
    if end < size and not walk.bad:
        walk.bad.append(_logs.Stretch(end, end))  # a copy without the padding (the walker's cut below)
    if walk.bad:
        # pyulog gives up at some damage (random bytes that look like a huge message); hand it
        # the file without the damaged stretches, cut at message boundaries, so that it still
        # parses everything after them
        fd, tmp = tempfile.mkstemp(suffix=".ulg")
        with os.fdopen(fd, "wb") as fh:
            pos = 0
            for st in walk.bad:
                fh.write(data[pos:st.start])
                pos = st.end
            fh.write(data[pos:end])
        read_from = tmp
        walk.bad = [st for st in walk.bad if st.size]
    try:
        with _logs.quiet(), open(read_from, "rb") as raw:
            try:
                log = ULog(_ReadBudget(raw, READ_BUDGET * os.path.getsize(read_from) + (1 << 20)),
                           message_name_filter_list=TOPICS)
            except _Stuck as exc:
                raise InputError(str(exc), source) from None
            except Exception as exc:  # pyulog raises ULogException, struct.error, IndexError...
                raise InputError(f"pyulog cannot read it: {type(exc).__name__}: {exc}", source) from None
    finally:
        if tmp:
            os.unlink(tmp)
    topics = {d.name: d.data for d in log.data_list if d.multi_id == 0}
    quality = _file_findings(log, walk, end)
    if end < size:
        quality.append(padding_finding(end, size, pad))
    return [_trace(topics, log, quality, source)]


READ_BUDGET = 8  # times the file's size: pyulog reads a log once, resynchronising costs a little more


class _Stuck(Exception):
    """pyulog went round in circles (on damaged definitions near the end of a file it seeks back
    further than it read, for ever): the read budget ran out."""


class _ReadBudget:
    """The file object pyulog reads through, allowed ``budget`` bytes in all (each call counts
    one more, so that a loop of empty reads ends too)."""

    def __init__(self, fh, budget: int):
        self._fh, self._left = fh, budget

    def read(self, n: int = -1) -> bytes:
        data = self._fh.read(n)
        self._left -= len(data) + 1
        if self._left < 0:
            raise _Stuck(f"pyulog does not get through the damaged log (it read it {READ_BUDGET} times over "
                         "without reaching its end)")
        return data

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._fh.seek(offset, whence)

    def tell(self) -> int:
        return self._fh.tell()

    def close(self) -> None:
        self._fh.close()


@dataclass
class _Walk:
    bad: list[_logs.Stretch] = field(default_factory=list)
    around: list[tuple[float | None, float | None]] = field(default_factory=list)  # times, s since boot
    cut: int | None = None
    last_time: float | None = None


def _walk(data, n: int | None = None) -> _Walk:
    """Follow the message framing (uint16 size, uint8 type) from the header to the end.

    A byte that cannot start a message begins a damaged stretch, which ends where the next
    sync message begins (PX4 writes one every so often for this); a message that runs past
    the end of the file means a truncated log.
    """
    out = _Walk()
    n, ofs = (len(data) if n is None else n), 16
    last_t: float | None = None
    while ofs < n:
        if ofs + 3 > n:
            out.cut = ofs
            break
        size = data[ofs] | (data[ofs + 1] << 8)
        kind = data[ofs + 2]
        if kind not in _MESSAGE_TYPES or (kind == _DATA and size < 10):
            sync = _find(data, SYNC_MAGIC, ofs + 1, n)
            resume = sync - 3 if sync >= 3 else n
            out.bad.append(_logs.Stretch(ofs, resume))
            out.around.append((last_t, _data_time(data, resume, n)))
            ofs = resume
            continue
        if ofs + 3 + size > n:
            out.cut = ofs
            break
        if kind == _DATA:
            last_t = int.from_bytes(data[ofs + 5:ofs + 13], "little") * 1e-6
        ofs += 3 + size
    out.last_time = last_t
    return out


_FIND_WINDOW = 1 << 26


def _find(data, needle: bytes, start: int, end: int) -> int:
    """``data.find`` in 64 MiB windows; on the mapped file each window's pages are given back
    once searched, so that a log followed by gigabytes of garbage is scanned in bounded memory."""
    pos = start
    while pos < end:
        stop = min(end, pos + _FIND_WINDOW)
        hit = data.find(needle, pos, min(end, stop + len(needle) - 1))
        if isinstance(data, mmap.mmap):
            page = pos - pos % mmap.PAGESIZE
            data.madvise(mmap.MADV_DONTNEED, page, stop - page)
        if hit >= 0:
            return hit
        pos = stop
    return -1


def _data_time(data: bytes, ofs: int, n: int) -> float | None:
    """Time of the first data message at or after ``ofs`` (framing assumed sound there)."""
    for _ in range(64):
        if ofs + 13 > n:
            return None
        size, kind = data[ofs] | (data[ofs + 1] << 8), data[ofs + 2]
        if kind == _DATA:
            return int.from_bytes(data[ofs + 5:ofs + 13], "little") * 1e-6
        ofs += 3 + size
    return None


def _file_findings(log, walk: _Walk, size: int) -> list[Finding]:
    out = []
    for st, (t0, t1) in zip(walk.bad, walk.around):
        out.append(Finding("corrupt", f"corrupted bytes {st.start}-{st.end - 1}: {st.size} bytes that are "
                                      "not ULog messages skipped (read again from the next sync message)",
                           t0, t1, "warning"))
    if log.file_corruption and not walk.bad:
        out.append(Finding("corrupt", "pyulog found corrupted data in the log and resynchronised; "
                                      "messages in the damaged part are lost", severity="warning"))
    if walk.cut is not None:
        out.append(_logs.truncation_finding(walk.cut, size, "ULog message", walk.last_time))
    drops = log.dropouts
    if drops:
        total = sum(d.duration for d in drops)
        out.append(Finding("dropout", f"{len(drops)} logger dropouts ({total} ms lost in total)",
                           drops[0].timestamp * 1e-6, drops[-1].timestamp * 1e-6, "warning"))
    return out


def _array(data: dict, name: str) -> np.ndarray:
    return np.asarray(data[name], dtype=float)


def _trace(topics: dict, log, quality: list[Finding], source: str) -> Trace:
    present = sorted(topics)
    notes: dict[str, str] = {}
    gpos = topics.get("vehicle_global_position")
    gnss_name = next((n for n in ("vehicle_gps_position", "sensor_gps") if n in topics), None)
    gnss = topics.get(gnss_name) if gnss_name else None
    if gpos is not None and len(gpos["timestamp"]):
        t = gpos["timestamp"].astype(np.int64)
        d = pd.DataFrame({S.TIME: t * 1e-6, S.LAT: _array(gpos, "lat"), S.LON: _array(gpos, "lon"),
                          S.ALT: _array(gpos, "alt")})
        position_source = "vehicle_global_position"
        notes["altitude_note"] = "alt = vehicle_global_position.alt (estimator, m AMSL)"
    elif gnss is not None and len(gnss["timestamp"]):
        t = gnss["timestamp"].astype(np.int64)
        # PX4 up to v1.13: lat/lon 1e-7 deg, alt mm; from v1.14: latitude_deg, altitude_msl_m
        lat = _array(gnss, "lat") if "lat" in gnss else _array(gnss, "latitude_deg") * 1e7
        lon = _array(gnss, "lon") if "lon" in gnss else _array(gnss, "longitude_deg") * 1e7
        alt = _array(gnss, "alt") * 1e-3 if "alt" in gnss else _array(gnss, "altitude_msl_m")
        d = pd.DataFrame({S.TIME: t * 1e-6, S.LAT: lat * 1e-7, S.LON: lon * 1e-7, S.ALT: alt})
        position_source = gnss_name
        notes["altitude_note"] = f"alt = {gnss_name}.alt (GNSS, m MSL)"
        quality.append(Finding("source", f"no vehicle_global_position: positions from {gnss_name}",
                               severity="info"))
    else:
        raise InputError("no position topic (vehicle_global_position, vehicle_gps_position or "
                         f"sensor_gps) in the log; it has {', '.join(present) or 'none of the topics read'}",
                         source)
    tb = d[S.TIME].to_numpy(dtype=float)
    missing = [n for n in ("vehicle_attitude", "vehicle_local_position") if n not in topics]
    if not any(n in topics for n in AIRSPEED_TOPICS):
        missing.append("airspeed_validated/airspeed")
    if missing:
        quality.append(Finding("missing", f"topics not in the log: {', '.join(missing)}; the trace "
                                          "lacks what they carry", severity="info"))

    att = topics.get("vehicle_attitude")
    if att is not None:
        phi, theta, psi = _logs.euler_from_quaternion(*(_array(att, f"q[{i}]") for i in range(4)))
        at = att["timestamp"] * 1e-6
        d[S.PHI] = _logs.onto(tb, at, phi, ATTITUDE_MAX_GAP_S)
        d[S.THETA] = _logs.onto(tb, at, theta, ATTITUDE_MAX_GAP_S)
        d[S.PSI] = _logs.onto(tb, at, psi, ATTITUDE_MAX_GAP_S, angle=True)
    rates = topics.get("vehicle_angular_velocity")
    if rates is not None:
        rt = rates["timestamp"] * 1e-6
        for col, i in ((S.P, 0), (S.Q, 1), (S.R, 2)):
            d[col] = _logs.onto(tb, rt, np.degrees(_array(rates, f"xyz[{i}]")), ATTITUDE_MAX_GAP_S)
    vned = None
    lpos = topics.get("vehicle_local_position")
    if lpos is not None:
        lt = lpos["timestamp"] * 1e-6
        vned = tuple(_logs.onto(tb, lt, _array(lpos, c), VELOCITY_MAX_GAP_S) for c in ("vx", "vy", "vz"))
        d[S.GROUNDSPEED], d[S.TRACK], d[S.VERTICAL_RATE] = _logs.ground_from_ned(*vned)
    air_name = next((n for n in AIRSPEED_TOPICS if n in topics), None)
    if air_name:
        air = topics[air_name]
        # V_so is an indicated (calibrated) speed: that field where the log has it
        field = next(f for f in ("calibrated_airspeed_m_s", "indicated_airspeed_m_s", "true_airspeed_m_s")
                     if f in air or f == "true_airspeed_m_s")
        d[S.AIRSPEED] = _logs.onto(tb, air["timestamp"] * 1e-6, _array(air, field), AIR_DATA_MAX_GAP_S)
        notes["airspeed_note"] = f"airspeed = {air_name}.{field}"
    if gnss is not None and position_source == "vehicle_global_position" and (
            "alt" in gnss or "altitude_msl_m" in gnss):
        # PX4 up to v1.13: alt (mm); from v1.14 sensor_gps: altitude_msl_m (m)
        galt = _array(gnss, "alt") * 1e-3 if "alt" in gnss else _array(gnss, "altitude_msl_m")
        d[S.ALT_GEOMETRIC] = _logs.onto(tb, gnss["timestamp"] * 1e-6, galt, 1.0)
        notes["altitude_note"] += f"; alt_geometric = {gnss_name}.alt (GNSS, m MSL)"
    d[S.LINE] = np.arange(1, len(d) + 1)
    notes["velocity_note"] = (_logs.add_body_velocity(d, *vned, source="vehicle_local_position vx/vy/vz")
                              if vned is not None else _logs.VELOCITY_NOTE_GROUND)

    offset, basis = _utc_offset(gnss)
    d[S.TIME] = d[S.TIME] + offset
    for i, f in enumerate(quality):  # file findings are dated in boot time, like the samples
        if offset and f.kind in ("dropout", "corrupt", "truncated"):
            quality[i] = Finding(f.kind, f.message, None if f.t_start is None else f.t_start + offset,
                                 None if f.t_end is None else f.t_end + offset, f.severity)
    d, dropped = _logs.clean_positions(d)
    quality.extend(dropped)
    if len(d) == 0:
        raise InputError("no valid position left after dropping impossible samples", source)
    info = log.msg_info_dict
    aircraft = {k: v for k, v in (("type", info.get("sys_name")), ("autopilot", "PX4"),
                                  ("hardware", info.get("ver_hw"))) if v}
    meta = {"position_source": position_source, "topics": present, "time_basis": basis,
            "line_basis": f"sample number of {position_source} (1-based)", **notes}
    return _logs.make_trace(d, source, "ulg", aircraft, meta, quality)


def _utc_offset(gnss) -> tuple[float, str]:
    """Seconds to add to boot time to get POSIX time, from the GNSS UTC stamps."""
    if gnss is not None and "time_utc_usec" in gnss:
        utc = gnss["time_utc_usec"].astype(np.int64)
        ok = utc > 0
        if ok.any():
            off = np.median((utc[ok] - gnss["timestamp"].astype(np.int64)[ok]) * 1e-6)
            return float(off), "POSIX s (boot time + GNSS time_utc_usec offset)"
    return 0.0, "s since boot (no GNSS UTC time in the log)"

"""ArduPilot DataFlash logs: binary ``.bin`` and text ``.log``, via pymavlink's DFReader.

Messages used (ArduPilot's names; the FMT records of the log say how each is packed, so the
ids of a firmware build do not matter):

* POS  — the EKF position (Lat, Lng, Alt m MSL): the position source when present;
* GPS  — instance 0 (``I == 0``; ``gps_instance=`` picks another): Lat, Lng, Alt (GNSS MSL),
  Spd, GCrs, VZ (m/s, down): ground velocity, and the position when there is no POS;
* ATT  — Roll, Pitch, Yaw (deg);  IMU instance 0 GyrX/Y/Z (rad/s) for the body rates;
* BARO — instance 0 Alt (m above the barometer's calibration point, not MSL): column
  ``baro_alt``;
* ARSP — instance 0 Airspeed (m/s), else CTUN ``As``/``Aspd`` (ArduPlane's airspeed estimate).

Time: pymavlink's DFReader rebuilds POSIX time from the GPS week/ms of the GPS records
(``msg._timestamp``); without GPS it counts from boot and the trace says so.
"""

from __future__ import annotations

import os
import tempfile
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.trace import Finding, Trace

from . import _logs
from ._common import read_bytes

WANTED = ["POS", "GPS", "ATT", "BARO", "ARSP", "CTUN", "IMU", "MSG"]
BINARY_MAGIC = b"\xa3\x95"
BARO_ALT = S.BARO_ALT  # extra column: m above the barometer's calibration point
ATTITUDE_MAX_GAP_S = 0.5
AIR_DATA_MAX_GAP_S = 1.5
GNSS_MAX_GAP_S = 1.0


def sniff_bin(head) -> bool:
    """Binary DataFlash: starts with a message header whose type is FMT (0x80)."""
    raw = getattr(head, "raw", head)
    return len(raw) >= 3 and raw[:2] == BINARY_MAGIC and raw[2] == 0x80


def sniff_log(head) -> bool:
    """Text DataFlash: the first line is the FMT of FMT (``FMT, 128, 89, FMT, BBnNZ, ...``)."""
    text = getattr(head, "text", None)
    if text is None:
        raw = getattr(head, "raw", head)
        text = bytes(raw[:256]).decode("ascii", "replace")
    first = next((ln for ln in text.splitlines() if ln.strip()), "")
    fields = [f.strip() for f in first.split(",")]
    return len(fields) >= 5 and fields[0] == "FMT" and fields[3] == "FMT"


def read_bin(path, **options) -> list[Trace]:
    return read(path, **options)


def read_log(path, **options) -> list[Trace]:
    return read(path, **options)


def read(path, gps_instance: int = 0, **_options) -> list[Trace]:
    source = str(path)
    size = _logs.file_size(source)
    with open(source, "rb") as fh:
        head = fh.read(256)
    if head[:2] == BINARY_MAGIC:
        return [_read_binary(source, size, gps_instance)]
    if sniff_log(head):
        return [_read_text(source, gps_instance)]
    raise InputError("not a DataFlash log: it starts neither with the binary header 0xA3 0x95 "
                     "nor with a text FMT line", source, "byte 0")


# --- binary --------------------------------------------------------------------------------

# The pre-scan that keeps garbage blocks from pymavlink (a 64 KiB block of a DataFlash log
# holds a thousand message headers 0xA3 0x95, random bytes about one, padding none):
# :func:`specmon.adapters._logs.log_extent`.
RECORDS = "DataFlash messages"


def _read_binary(source: str, size: int, gps_instance: int) -> Trace:
    from pymavlink import DFReader

    extent = _logs.log_extent(source, size, BINARY_MAGIC, RECORDS, "a DataFlash log", "its header")
    end = extent.end
    read_path, tmp = source, None
    if not extent.whole:  # pymavlink reads a copy without the stretches that hold no log
        read_path = tmp = extent.copy(source, suffix=".bin")
    try:
        with _logs.quiet(fd_level=True):
            try:
                conn = DFReader.DFReader_binary(read_path, zero_time_base=False)
            except Exception as exc:  # struct.error, IndexError, KeyError on a broken header
                raise InputError(f"pymavlink cannot read it as a DataFlash log: {type(exc).__name__}: {exc}",
                                 source) from None
            rows, counts = _collect(conn, gps_instance, offset_of=lambda m: conn.offset - m.fmt.len)
            index = _binary_index(conn)
            clock = type(getattr(conn, "clock", None)).__name__
            conn.close() if hasattr(conn, "close") else None
    finally:
        if tmp:
            os.unlink(tmp)
    quality: list[Finding] = []
    if index is not None:
        starts, lengths, numbers = index
        starts = extent.original(starts)
        for table in rows.values():
            table["line"] = extent.original(table["line"].to_numpy())
        times = _times_of(rows, starts)
        t_before = lambda ofs: _nearest_time(times, starts, ofs, before=True)  # noqa: E731
        t_after = lambda ofs: _nearest_time(times, starts, ofs, before=False)  # noqa: E731
        stretches = _logs.uncovered(starts, lengths, end)
        tail = None
        if end < size:  # the undecoded end of what was read belongs to what was not
            if stretches and stretches[-1].end >= end:
                end = stretches.pop().start
            quality.append(_logs.garbage_finding(end, size, extent.padded, t_before(end), RECORDS))
        else:
            stretches, tail = _logs.split_tail(stretches, size, int(lengths.max()) if len(lengths) else 256)
        quality += _logs.stretch_findings(stretches, t_before, t_after, "DataFlash message")
        cut = _logs.overrun(starts, lengths, end)
        cut = tail if cut is None else cut
        if cut is not None:
            quality.append(_logs.truncation_finding(cut, size, "DataFlash message", t_before(cut)))
    for table in rows.values():
            table["line"] = np.searchsorted(starts, table["line"].to_numpy()) + 1
    return _trace(rows, counts, quality, source, "bin", clock, "number of the message in the log (1-based)")


def _binary_index(conn):
    """(starts, lengths) of every message DFReader indexed, lengths from the FMT records."""
    offsets = getattr(conn, "offsets", None)
    formats = getattr(conn, "formats", None)
    if offsets is None or formats is None:
        return None
    items = offsets.items() if isinstance(offsets, dict) else enumerate(offsets)
    starts, lengths = [], []
    for mtype, lst in items:
        if len(lst) and mtype in formats:
            starts.append(np.asarray(lst, dtype=np.int64))
            lengths.append(np.full(len(lst), formats[mtype].len, dtype=np.int64))
    if not starts:
        return None
    starts, lengths = np.concatenate(starts), np.concatenate(lengths)
    order = np.argsort(starts, kind="stable")
    return starts[order], lengths[order], None


def _times_of(rows: dict[str, pd.DataFrame], starts) -> tuple[np.ndarray, np.ndarray]:
    """(offset, time) of the decoded messages, sorted, to date a damaged stretch."""
    if not rows:
        return np.array([], dtype=np.int64), np.array([])
    ofs = np.concatenate([tb["line"].to_numpy() for tb in rows.values()])
    t = np.concatenate([tb["t"].to_numpy(dtype=float) for tb in rows.values()])
    order = np.argsort(ofs, kind="stable")
    ofs, t = ofs[order], t[order]
    ok = np.abs(t - np.median(t)) < 86400.0  # a corrupted record decodes to any time at all
    return ofs[ok].astype(np.int64), t[ok].astype(float)


def _nearest_time(times, starts, ofs: int, before: bool) -> float | None:
    offsets, t = times
    if len(offsets) == 0:
        return None
    i = int(np.searchsorted(offsets, ofs)) - (1 if before else 0)
    return float(t[i]) if 0 <= i < len(t) else None


# --- text ----------------------------------------------------------------------------------

def _read_text(source: str, gps_instance: int) -> Trace:
    """Text logs: pymavlink's DFReader_text stops at the first byte that is not UTF-8, so a
    damaged file is first copied without its unreadable lines (each counted and reported)."""
    from pymavlink import DFReader

    quality: list[Finding] = []
    data = read_bytes(source, quality)  # padding at the end is not read (a finding says so)
    raw_lines = data.split(b"\n")
    kept, bad = _screen_text(raw_lines)
    line_of = np.asarray(kept, dtype=np.int64) + 1  # cleaned line -> source line (1-based)
    read_path, tmp = source, None
    if bad or len(data) < _logs.file_size(source):
        fd, tmp = tempfile.mkstemp(suffix=".log")
        with os.fdopen(fd, "wb") as fh:
            fh.write(b"\n".join(raw_lines[i] for i in kept) + b"\n")
        read_path = tmp
    try:
        with _logs.quiet():
            try:
                conn = DFReader.DFReader_text(read_path, zero_time_base=False)
            except Exception as exc:
                raise InputError(f"pymavlink cannot read it as a DataFlash text log: "
                                 f"{type(exc).__name__}: {exc}", source) from None
            newlines = None
            data = Path(read_path).read_bytes()
            newlines = np.flatnonzero(np.frombuffer(data, dtype=np.uint8) == 10)
            # DFReader_text leaves ``offset`` just past the line it parsed
            rows, counts = _collect(conn, gps_instance, offset_of=lambda m: conn.offset - 1)
            clock = type(getattr(conn, "clock", None)).__name__
    finally:
        if tmp:
            os.unlink(tmp)
    for table in rows.values():
        cleaned = np.searchsorted(newlines, table["line"].to_numpy())
        table["line"] = line_of[np.minimum(cleaned, len(line_of) - 1)]
    if bad:
        t = sorted(np.concatenate([tb["t"].to_numpy() for tb in rows.values()])) if rows else []
        groups = _line_groups(bad)
        where = ", ".join(f"{a}-{b}" if a != b else f"{a}" for a, b in groups[:5])
        more = f" and {len(groups) - 5} more stretches" if len(groups) > 5 else ""
        quality.append(Finding("corrupt", f"{len(bad)} lines that are not DataFlash text messages "
                                          f"skipped (lines {where}{more})",
                               t[0] if t else None, t[-1] if t else None, "warning"))
    return _trace(rows, counts, quality, source, "log", clock, "line of the text log (1-based)")


def _screen_text(lines: list[bytes]) -> tuple[list[int], list[int]]:
    """Indices of the lines to keep and the line numbers (1-based) of the damaged ones.

    A line is kept when it is ASCII text, its name has been declared by an FMT line, and it
    has at least as many fields as the FMT declares; a cut-off last line counts as damaged.
    """
    declared: dict[str, int] = {"FMT": 5}
    kept, bad = [], []
    for i, raw in enumerate(lines):
        if not raw.strip():
            continue
        try:
            text = raw.decode("ascii")
        except UnicodeDecodeError:
            bad.append(i + 1)
            continue
        fields = [f.strip() for f in text.split(",")]
        name = fields[0]
        if name not in declared or len(fields) < declared[name] + 1:
            bad.append(i + 1)
            continue
        if name == "FMT" and len(fields) >= 5:
            declared[fields[3]] = len(fields[4])  # the type letters: one per column
        kept.append(i)
    return kept, bad


def _line_groups(numbers: list[int]) -> list[tuple[int, int]]:
    out: list[list[int]] = []
    for n in numbers:
        if out and n - out[-1][1] <= 1:
            out[-1][1] = n
        else:
            out.append([n, n])
    return [(a, b) for a, b in out]


# --- shared --------------------------------------------------------------------------------

# (message, trace column, DataFlash field names in order of preference)
_FIELDS = {
    "POS": [("lat", "Lat"), ("lon", "Lng"), ("alt", "Alt")],
    "GPS": [("lat", "Lat"), ("lon", "Lng"), ("alt", "Alt"), ("spd", "Spd"), ("crs", "GCrs"), ("vz", "VZ"),
            ("status", "Status")],
    "ATT": [("roll", "Roll"), ("pitch", "Pitch"), ("yaw", "Yaw")],
    "IMU": [("p", "GyrX"), ("q", "GyrY"), ("r", "GyrZ")],
    "BARO": [("alt", "Alt")],
    "ARSP": [("aspd", "Airspeed")],
    "CTUN": [("aspd", "As", "Aspd")],
}
_INSTANCED = ("GPS", "BARO", "ARSP", "IMU")


def _collect(conn, gps_instance: int, offset_of) -> tuple[dict[str, pd.DataFrame], Counter]:
    """The wanted messages as one table per type: t, line (byte offset or line end), fields.

    Field values are taken from the message's raw elements and scaled per column afterwards,
    the way DFMessage.__getattr__ scales them one by one: that per-field call was 60 % of the
    reading time (measured with cProfile on the F3A .bin), vectorised it is negligible.
    """
    raw: dict[str, list] = defaultdict(list)
    fmts: dict[str, object] = {}
    banner = None
    counts: Counter = Counter()
    while True:
        try:
            msg = conn.recv_match(type=WANTED)
        except Exception:  # DFReader raises on a record that unpacks to nonsense: stop there
            break
        if msg is None:
            break
        mtype = msg.get_type()
        if mtype == "MSG":  # the firmware banner, e.g. "ArduPlane V4.3.5 (...)", names the vehicle
            text = str(getattr(msg, "Message", ""))
            if banner is None and text.startswith("Ardu"):
                banner = (msg._timestamp, offset_of(msg), text)
            continue
        counts[mtype] += 1
        fmts.setdefault(mtype, msg)
        raw[mtype].append((msg._timestamp, offset_of(msg), msg._elements))
    tables = {}
    for mtype, items in raw.items():
        table = _table(fmts[mtype], items, _FIELDS[mtype])
        if table is None:
            continue
        if mtype in _INSTANCED and "I" in table:
            table = table[table["I"] == (gps_instance if mtype == "GPS" else 0)].drop(columns="I")
        tables[mtype] = table.reset_index(drop=True)
    if banner is not None:
        tables["MSG"] = pd.DataFrame([banner], columns=["t", "line", "text"])
    return tables, counts


def _table(first, items, fields) -> pd.DataFrame | None:
    fmt = first.fmt
    scale = getattr(first, "_apply_multiplier", False)
    out = {"t": np.fromiter((it[0] for it in items), dtype=float, count=len(items)),
           "line": np.fromiter((it[1] for it in items), dtype=np.int64, count=len(items))}
    wanted = [("I", "I")] + list(fields)
    for column, *names in wanted:
        name = next((n for n in names if n in fmt.colhash), None)
        if name is None:
            if column in ("I", "vz", "status"):
                continue  # optional: single-instance logs, old GPS formats
            if column == "aspd":
                return None  # a CTUN without an airspeed column
            return None
        i = fmt.colhash[name]
        values = np.array([float(it[2][i]) for it in items], dtype=float)
        mult = fmt.msg_mults[i]
        if mult is not None and scale:
            values = values / (1 / mult) if 0.0 < mult < 1.0 else values * mult  # as DFMessage does
        out[column] = values
    return pd.DataFrame(out)


def _trace(rows, counts: Counter, quality: list[Finding], source: str, fmt: str, clock: str,
           line_basis: str) -> Trace:
    frames = {k: v for k, v in rows.items() if len(v)}
    pos, gps = frames.get("POS"), frames.get("GPS")
    if gps is not None and "status" in gps:
        gps = gps[gps["status"] >= 3]  # 3D fix or better
    notes: dict[str, str] = {}
    if pos is not None and len(pos):
        base, position_source = pos, "POS"
        notes["altitude_note"] = "alt = POS.Alt (EKF altitude, m MSL)"
    elif gps is not None and len(gps):
        base, position_source = gps, "GPS"
        notes["altitude_note"] = "alt = GPS.Alt (GNSS, m MSL); no POS messages in the log"
        quality.append(Finding("source", "no POS messages: positions from GPS (GNSS)", severity="info"))
    else:
        seen = ", ".join(f"{k} ×{n}" for k, n in counts.most_common()) or "none of POS, GPS, ATT, BARO"
        damage = "".join(f"; {f.message}" for f in quality if f.kind in ("truncated", "corrupt"))
        raise InputError(f"no position messages (POS, or GPS with a 3D fix) in the log; it has {seen}{damage}",
                         source)
    t = base["t"].to_numpy(dtype=float)
    d = pd.DataFrame({S.TIME: t, S.LAT: base["lat"].to_numpy(float), S.LON: base["lon"].to_numpy(float),
                      S.ALT: base["alt"].to_numpy(float)})
    vned = None
    if gps is not None and len(gps):
        gt = gps["t"].to_numpy(dtype=float)
        crs = np.radians(gps["crs"].to_numpy(dtype=float))
        spd = gps["spd"].to_numpy(dtype=float)
        vn = _logs.onto(t, gt, spd * np.cos(crs), GNSS_MAX_GAP_S)
        ve = _logs.onto(t, gt, spd * np.sin(crs), GNSS_MAX_GAP_S)
        vz = gps["vz"].to_numpy(dtype=float) if "vz" in gps else np.full(len(gps), np.nan)  # old logs
        vd = _logs.onto(t, gt, vz, GNSS_MAX_GAP_S)
        d[S.GROUNDSPEED], d[S.TRACK], d[S.VERTICAL_RATE] = _logs.ground_from_ned(vn, ve, vd)
        vned = (vn, ve, vd)
        if position_source == "POS":
            d[S.ALT_GEOMETRIC] = _logs.onto(t, gt, gps["alt"].to_numpy(dtype=float), GNSS_MAX_GAP_S)
            notes["altitude_note"] += "; alt_geometric = GPS.Alt (GNSS, m MSL)"
    att = frames.get("ATT")
    if att is not None:
        at = att["t"].to_numpy(dtype=float)
        d[S.PHI] = _logs.onto(t, at, att["roll"], ATTITUDE_MAX_GAP_S)
        d[S.THETA] = _logs.onto(t, at, att["pitch"], ATTITUDE_MAX_GAP_S)
        d[S.PSI] = _logs.onto(t, at, att["yaw"] % 360.0, ATTITUDE_MAX_GAP_S, angle=True)
    imu = frames.get("IMU")
    if imu is not None:
        for col in (S.P, S.Q, S.R):
            d[col] = _logs.onto(t, imu["t"], np.degrees(imu[col].to_numpy(dtype=float)), ATTITUDE_MAX_GAP_S)
    air = frames.get("ARSP")
    air_source = "ARSP.Airspeed"
    if air is None:
        air, air_source = frames.get("CTUN"), "CTUN airspeed estimate"
    if air is not None:
        d[S.AIRSPEED] = _logs.onto(t, air["t"], air["aspd"], AIR_DATA_MAX_GAP_S)
        notes["airspeed_note"] = f"airspeed = {air_source} (m/s)"
    baro = frames.get("BARO")
    if baro is not None:
        d[BARO_ALT] = _logs.onto(t, baro["t"], baro["alt"], AIR_DATA_MAX_GAP_S)
    d[S.LINE] = base["line"].to_numpy()
    notes["velocity_note"] = (_logs.add_body_velocity(d, *vned, source="GPS Spd/GCrs/VZ")
                              if vned is not None else _logs.VELOCITY_NOTE_GROUND)
    d, dropped = _logs.clean_positions(d)
    quality.extend(dropped)
    if len(d) == 0:
        raise InputError("no valid position left after dropping impossible samples", source)
    posix = bool(np.nanmedian(d[S.TIME]) > 1e9)  # DFReader found a GPS week/ms clock
    meta = {"position_source": position_source, "message_counts": dict(counts),
            "time_basis": "POSIX s (GPS week/ms clock)" if posix else f"s since boot ({clock})",
            "line_basis": line_basis, **notes}
    aircraft = {}
    if frames.get("MSG") is not None:
        banner = str(frames["MSG"]["text"].iloc[0])
        aircraft = {"type": banner.split()[0], "autopilot": "ARDUPILOTMEGA", "firmware": banner}
    return _logs.make_trace(d, source, fmt, aircraft, meta, quality)

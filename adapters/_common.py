"""Helpers the file readers share: reading text (plain or gzip), CSV tables with their source
line numbers, numeric and time columns with errors that name the line and the column, and
cheap unit checks.

Everything here parses faithfully: no sample is dropped, sorted or cleaned (time going
backwards, duplicates and stale positions are the data-quality module's business).  The one
exception is a CSV's last line cut short by a truncated file, which cannot be parsed; it is
left out and reported as a :class:`~specmon.trace.Finding`.
"""

from __future__ import annotations

import csv
import io
import re
import zlib
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.median import median
from specmon.runways import haversine_m
from specmon.trace import Finding, Trace

GZIP_MAGIC = b"\x1f\x8b"


# --- raw bytes and text ----------------------------------------------------------------------
PADDING_BYTES = b"\x00\xff"  # what loggers and preallocated files leave after the data (erased flash, zeros)
_SCAN = 1 << 20


def read_bytes(path: str, findings: list[Finding] | None = None) -> bytes:
    """The file's bytes, gunzipped when it is gzip (by content, not by suffix).

    A gzip stream cut short yields what could be decompressed; the caller sees truncated
    text and reports it (zlib's streaming decoder, because ``gzip.decompress`` gives nothing
    at all for an incomplete stream).  Padding at the end (a run of 0x00 or 0xFF bytes) is
    not read at all: a 2 GB run costs a backwards scan, not 2 GB of memory; it is reported in
    ``findings``, and a file that is nothing but padding is an error.
    """
    try:
        with open(path, "rb") as fh:
            end, size, pad = content_end(fh)
            if end == 0:
                raise InputError(f"holds only padding ({size} bytes of 0x{pad:02x}), no data", source=path)
            fh.seek(0)
            raw = fh.read(end)
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror or exc}", source=path) from None
    if end < size and findings is not None:
        findings.append(padding_finding(end, size, pad))
    if not raw.startswith(GZIP_MAGIC):
        return raw
    decoder = zlib.decompressobj(wbits=31)
    try:
        return decoder.decompress(raw)
    except zlib.error as exc:
        raise InputError(f"corrupt gzip data: {exc}", source=path) from None


def content_end(fh) -> tuple[int, int, int]:
    """(end of the content, size, padding byte) of a binary file object: where the run of one
    padding byte (0x00 or 0xFF) that ends the file begins, found by reading backwards."""
    size = fh.seek(0, 2)
    if size == 0:
        return 0, 0, 0
    fh.seek(size - 1)
    pad = fh.read(1)[0]
    if pad not in PADDING_BYTES:
        return size, size, pad
    end = size
    full = bytes([pad]) * _SCAN  # a whole block of padding is told by one comparison (memcmp):
    while end > 0:                # rstrip, a byte at a time, took 5 s of CPU for 2 GB, this 0.3 s
        start = max(0, end - _SCAN)
        fh.seek(start)
        block = fh.read(end - start)
        if block != full[: len(block)]:
            return start + len(block.rstrip(bytes([pad]))), size, pad
        end = start
    return 0, size, pad


BLOCK = 1 << 16


def marker_counts(fh, marker: bytes | tuple[bytes, ...], block: int = BLOCK, end: int | None = None) -> np.ndarray:
    """How often ``marker`` (a record's first bytes; or any of several) occurs in each
    ``block``-byte block of a binary file object: a log's blocks hold hundreds of record
    starts, random bytes or padding about none, so the count tells data from garbage without
    decoding anything (a 2 GB file is read once, in a few seconds, in bounded memory).
    ``end``: count only the bytes before it."""
    markers = (marker,) if isinstance(marker, bytes) else tuple(marker)
    counts = []
    chunk_size = block * 256
    left = fh.seek(0, 2) if end is None else end
    fh.seek(0)
    while left > 0:
        chunk = fh.read(min(chunk_size, left))
        if not chunk:
            break
        left -= len(chunk)
        counts.extend(sum(chunk.count(m, i, i + block + len(m) - 1) for m in markers)
                      for i in range(0, len(chunk), block))
    return np.asarray(counts, dtype=np.int64)


def padding_finding(end: int, size: int, pad: int) -> Finding:
    return Finding("padding", f"{size - end} bytes of 0x{pad:02x} padding at the end (bytes {end}-{size - 1}) "
                              "hold no data: not read", severity="info")


def decode_text(data: bytes, path: str) -> str:
    """UTF-8 text (a BOM dropped); classic-Mac CR line ends read as line ends."""
    nul = data.find(b"\x00")
    if nul >= 0:
        what = "binary file, not text" if nul < 65536 and data[:nul].count(b"\n") < 2 else "binary data (a NUL byte)"
        line = data[:nul].count(b"\n") + 1
        raise InputError(f"{what} at byte {nul}", source=path, where=f"line {line}")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text (byte {exc.start})", source=path, where=f"line {line}") from None
    if "\r" in text:  # CR LF (Windows) and CR alone (classic Mac OS): both end a line
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text


# --- CSV tables ------------------------------------------------------------------------------
@dataclass
class Table:
    """A CSV read as a DataFrame, with the 1-based file line of each row."""

    frame: pd.DataFrame
    lines: np.ndarray  # int, one per row
    findings: list[Finding] = field(default_factory=list)
    header_line: int = 1


def read_csv_text(text: str, path: str, delimiter: str | None = None) -> Table:
    """Parse CSV text (header on line 1); rows keep their file line numbers.

    A last line cut short (no end of line and fewer fields than the header, or an open
    quote) is left out with a finding; blank lines are skipped but counted.
    """
    stripped = text.lstrip("\r\n\t ")
    if not stripped:
        raise InputError("empty file: no header line", source=path, where="line 1")
    if len(stripped) != len(text):
        raise InputError("no header line (the file starts with a blank line)", source=path, where="line 1")
    header_end = text.find("\n")
    header_line = text if header_end < 0 else text[:header_end]
    sep = delimiter or _sniff_delimiter(header_line)
    header = next(csv.reader([header_line], delimiter=sep))
    findings: list[Finding] = []
    if header_end >= 0 and not text.endswith(("\n", "\r")):
        last_start = text.rfind("\n") + 1
        if last_start > header_end and _is_cut(text[last_start:], len(header), sep):
            n = text.count("\n", 0, last_start) + 1
            findings.append(Finding(
                "truncated", f"line {n} is cut short (the file ends inside it); it was not read",
                severity="warning"))
            text = text[:last_start]
    if header_end < 0 or not text[header_end:].strip():
        raise InputError("no samples: the file has a header but no data rows", source=path, where="line 2")
    try:
        frame = pd.read_csv(io.StringIO(text), sep=sep, skip_blank_lines=False,
                            # text, not numbers ("440185" is an address); object is faster than
                            # pandas 3's arrow strings for these small tables
                            dtype={c: object for c in ("icao24", "callsign", "squawk", "Callsign")
                                   if c in header})
    except pd.errors.ParserError as exc:
        problem, line = _parser_message(exc)
        raise InputError(f"not a well-formed CSV table: {problem}", source=path,
                         where=f"line {line}" if line else None) from None
    lines = np.arange(len(frame), dtype=np.int64) + 2
    blank = frame.isna().all(axis=1).to_numpy()
    if blank.any():  # blank lines read as all-missing rows: they keep the count right, then go
        frame, lines = frame[~blank].reset_index(drop=True), lines[~blank]
    frame.columns = [str(c).strip() for c in frame.columns]
    return Table(frame, lines, findings, header_line=1)


def read_csv_file(path: str, delimiter: str | None = None) -> Table:
    """A CSV file (plain or gzip) as a :class:`Table`, with what reading found (padding at
    the end, a cut last line) among its findings."""
    found: list[Finding] = []
    table = read_csv_text(decode_text(read_bytes(path, found), path), path, delimiter=delimiter)
    table.findings[:0] = found
    return table


def _sniff_delimiter(header: str) -> str:
    counts = {sep: header.count(sep) for sep in (",", ";", "\t", "|")}
    best = max(counts, key=counts.get)
    return best if counts[best] else ","


def _is_cut(line: str, n_fields: int, sep: str) -> bool:
    if line.count('"') % 2:
        return True
    try:
        row = next(csv.reader([line], delimiter=sep))
    except (csv.Error, StopIteration):
        return True
    return 0 < len(row) < n_fields


def _parser_message(exc: Exception) -> tuple[str, int | None]:
    """pandas' tokenizer message without its prefix, and the file line it names."""
    text = " ".join(str(exc).split()).replace("Error tokenizing data. C error: ", "")
    match = re.search(r"\bline (\d+)", text)
    if not match:
        return text, None
    line = int(match.group(1))
    return re.sub(r" in line \d+", "", text), line


def require_columns(table: Table, names: list[str], path: str, what: str) -> None:
    missing = [n for n in names if n not in table.frame.columns]
    if missing:
        found = ", ".join(map(str, table.frame.columns[:20]))
        raise InputError(f"missing column{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(repr(m) for m in missing)} for {what} (found: {found})",
                         source=path, where=f"line {table.header_line}" if table.header_line else "schema")


# --- typed columns -----------------------------------------------------------------------------
def numeric(values: pd.Series, lines: np.ndarray, column: str, path: str,
            unit: str = "", row_word: str = "line") -> np.ndarray:
    """A column as float64; a value that is not a number is an error naming line and column."""
    if pd.api.types.is_bool_dtype(values.dtype):
        return values.to_numpy(dtype=float)
    if pd.api.types.is_numeric_dtype(values.dtype):
        return values.to_numpy(dtype=float, na_value=np.nan)
    stripped = values.astype("string").str.strip()
    out = pd.to_numeric(stripped, errors="coerce")
    bad = out.isna() & stripped.notna() & (stripped != "")
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise InputError(f"not a number: {values.iloc[i]!r} in {column}"
                         + (f" (expected {unit})" if unit else ""),
                         source=path, where=f"{row_word} {lines[i]}")
    return out.to_numpy(dtype=float, na_value=np.nan)


def posix_time(values: pd.Series, lines: np.ndarray, column: str, path: str) -> np.ndarray:
    """POSIX seconds from ISO 8601 text, datetimes, or numbers (s, or ms/µs when that large)."""
    if pd.api.types.is_datetime64_any_dtype(values.dtype):
        return _stamps_to_seconds(pd.to_datetime(values, utc=True))
    if pd.api.types.is_numeric_dtype(values.dtype):
        return scale_epoch(values.to_numpy(dtype=float, na_value=np.nan))
    first = first_text(values)
    if first is not None and _NUMBER.fullmatch(first):  # numbers with a stray text among them
        return scale_epoch(numeric(values, lines, f"column {column!r}", path, "POSIX seconds"))
    try:  # the fast path: every value a well-formed ISO 8601 time
        return _stamps_to_seconds(pd.to_datetime(values, utc=True, format="ISO8601"))
    except (ValueError, TypeError):
        pass
    text = values.astype("string").str.strip()
    stamps = pd.to_datetime(text, utc=True, format="ISO8601", errors="coerce")
    bad = stamps.isna() & text.notna() & (text != "")
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise InputError(f"not a time: {values.iloc[i]!r} in column {column!r} "
                         "(expected ISO 8601 or POSIX seconds)", source=path, where=f"line {lines[i]}")
    return _stamps_to_seconds(stamps)


_NUMBER = re.compile(r"[-+]?\d+(\.\d*)?([eE][-+]?\d+)?")


def _stamps_to_seconds(stamps: pd.Series) -> np.ndarray:
    ns = stamps.dt.tz_convert(None).to_numpy(dtype="datetime64[ns]")
    out = ns.view("int64").astype(float) / 1e9
    out[np.isnat(ns)] = np.nan
    return out


def scale_epoch(t: np.ndarray) -> np.ndarray:
    """Epoch numbers to seconds: milliseconds (> 1e11) and microseconds (> 1e14) are scaled."""
    finite = t[np.isfinite(t)]
    if finite.size and np.nanmedian(np.abs(finite)) > 1e14:
        return t / 1e6
    if finite.size and np.nanmedian(np.abs(finite)) > 1e11:
        return t / 1e3
    return t


_TRUE = {"true", "t", "1", "yes", "y", "ground", "on"}
_FALSE = {"false", "f", "0", "no", "n", "air", "airborne", "off"}


def boolean(values: pd.Series, lines: np.ndarray, column: str, path: str) -> np.ndarray | pd.Series:
    """True/False/1/0/yes/no (any case): a numpy bool array, or pandas' nullable boolean
    when some values are missing (missing stays missing)."""
    if pd.api.types.is_bool_dtype(values.dtype) and not values.isna().any():
        return values.to_numpy(dtype=bool)
    out = _boolean(values, lines, column, path)
    return out.to_numpy(dtype=bool) if not out.isna().any() else out


def _boolean(values: pd.Series, lines: np.ndarray, column: str, path: str) -> pd.Series:
    if pd.api.types.is_bool_dtype(values.dtype):
        return values.astype("boolean").reset_index(drop=True)
    if pd.api.types.is_numeric_dtype(values.dtype):
        nums = values.astype(float)
        bad = nums.notna() & ~nums.isin([0.0, 1.0])
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise InputError(f"not a true/false value: {values.iloc[i]!r} in column {column!r}",
                             source=path, where=f"line {lines[i]}")
        return (nums == 1.0).astype("boolean").where(nums.notna()).reset_index(drop=True)
    text = values.astype("string").str.strip().str.lower()
    out = pd.Series(pd.NA, index=values.index, dtype="boolean")
    out[text.isin(_TRUE).fillna(False).to_numpy(dtype=bool)] = True
    out[text.isin(_FALSE).fillna(False).to_numpy(dtype=bool)] = False
    bad = out.isna() & text.notna() & (text != "")
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise InputError(f"not a true/false value: {values.iloc[i]!r} in column {column!r}",
                         source=path, where=f"line {lines[i]}")
    return out.reset_index(drop=True)


def first_text(values: pd.Series | None) -> str | None:
    """The first non-empty value of a text column, stripped (callsigns are space-padded)."""
    if values is None:
        return None
    for value in values.to_numpy(dtype=object):
        if isinstance(value, str) and value.strip():
            return value.strip()
        if value is not None and not isinstance(value, str) and pd.notna(value):
            return str(value)
    return None


# --- cheap unit checks -------------------------------------------------------------------------
def _pairs(t: np.ndarray, span_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) with j the first sample at least ``span_s`` after i (time order
    assumed only locally; pairs going backwards or spanning long gaps are left out)."""
    order_ok = np.isfinite(t)
    idx = np.flatnonzero(order_ok)
    if idx.size < 2:
        return np.empty(0, int), np.empty(0, int)
    tt = t[idx]
    if np.any(np.diff(tt) < 0):  # not monotonic: fall back to neighbours
        i, j = idx[:-1], idx[1:]
    else:
        k = np.searchsorted(tt, tt + span_s)
        keep = k < idx.size
        i, j = idx[keep], idx[k[keep]]
    dt = t[j] - t[i]
    keep = (dt > 0) & (dt <= max(4 * span_s, 120.0))
    return i[keep], j[keep]


def speed_ratio(t, lat, lon, speed, airborne=None) -> float | None:
    """Median of (reported speed) / (speed between positions) over ~10 s baselines, or None
    when too few moving pairs to say (stale repeated positions make a few ratios too high;
    the median is robust to those and to spikes).  With ``airborne`` (bool per sample), only
    pairs airborne at both ends count: on the ground a roll-out's or a taxi's positions and
    a frozen on-ground speed say nothing about the unit."""
    i, j = _pairs(t, 10.0)
    if airborne is not None:
        keep = airborne[i] & airborne[j]
        i, j = i[keep], j[keep]
    if i.size < 5:
        return None
    dist = haversine_m(lat[i], lon[i], lat[j], lon[j])
    from_pos = dist / (t[j] - t[i])
    reported = 0.5 * (speed[i] + speed[j])
    ok = np.isfinite(from_pos) & np.isfinite(reported) & (from_pos > 15.0)  # moving, not taxiing
    if ok.sum() < 5:
        return None
    return median(reported[ok] / from_pos[ok])  # finite: ok


def airborne_samples(data) -> np.ndarray:
    """Samples not flagged on the ground (an unknown flag counts as airborne); ``data``: a
    DataFrame or a mapping of signal arrays (:func:`check_units`)."""
    if S.ONGROUND not in data:
        return np.ones(len(data[S.TIME]), bool)
    flag = data[S.ONGROUND]
    if flag.dtype == bool:  # every flag known: numpy's not, without pandas' boolean (0.15 ms a flight)
        return ~np.asarray(flag)
    flag = flag if isinstance(flag, pd.Series) else pd.Series(flag, copy=False)
    return ~flag.astype("boolean").fillna(False).to_numpy(dtype=bool)


def climb_ratio(t, alt, vertical_rate) -> float | None:
    """Median of (altitude change) / (integral of reported vertical rate) over ~30 s windows
    with at least 30 m of reported climb or descent, or None when the track is too level."""
    ok = np.isfinite(t) & np.isfinite(alt) & np.isfinite(vertical_rate)
    if ok.sum() < 5:
        return None
    t, alt, vr = t[ok], alt[ok], vertical_rate[ok]
    if np.any(np.diff(t) < 0):
        return None
    # A frozen state vector (the same altitude and rate repeated, as at the end of several real
    # OpenSky tracks) says nothing about units: keep only samples where something changed.
    moved = np.concatenate([[True], (np.diff(alt) != 0) | (np.diff(vr) != 0)])
    t, alt, vr = t[moved], alt[moved], vr[moved]
    if t.size < 5:
        return None
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (vr[1:] + vr[:-1]) * np.diff(t))])
    i, j = _pairs(t, 30.0)
    integral = cum[j] - cum[i]
    big = np.abs(integral) > 30.0
    if big.sum() < 3:
        return None
    return median((alt[j] - alt[i])[big] / integral[big])  # finite: ok, big


SPEED_UNITS = {"m/s": 1.0, "kt": 1852.0 / 3600.0, "km/h": 1000.0 / 3600.0, "mph": 0.44704,
               "ft/s": 0.3048}


MAX_GROUNDSPEED = 350.0  # m/s (680 kt): beyond any airliner's ground speed, even at cruise


def _floats(data, name: str) -> np.ndarray:
    """A signal as floats, NaN where missing, from a DataFrame or a mapping of arrays."""
    column = data[name]
    if isinstance(column, np.ndarray) and column.dtype == np.float64:
        return column
    return column.to_numpy(float, na_value=np.nan) if isinstance(column, pd.Series) else \
        pd.array(column).to_numpy(float, na_value=np.nan)


def check_speed_units(d, column: str, unit: str, path: str) -> None:
    """Ground speed that disagrees with the distance between positions by more than ±40 %
    cannot be in ``unit``; name the unit it matches.  Only airborne samples decide.  ``d``: a
    trace's DataFrame or a mapping of signal arrays (a fleet's flight before its DataFrame is
    built: each DataFrame column looked up costs 15-25 µs)."""
    if S.GROUNDSPEED not in d:
        return
    speed = _floats(d, S.GROUNDSPEED)
    # decided on the airborne samples: a ground-only track (taxiing, parked) has no unit problem
    ratio = speed_ratio(_floats(d, S.TIME), _floats(d, S.LAT), _floats(d, S.LON), speed, airborne_samples(d))
    if ratio is None:  # too few moving positions to compare: at least the values must be plausible
        finite = speed[np.isfinite(speed)]
        if finite.size and np.median(finite) > MAX_GROUNDSPEED:
            raise InputError(f"wrong unit: column {column!r} read as {unit} gives a median ground speed of "
                             f"{np.median(finite):.0f} m/s, more than any aircraft on approach flies",
                             source=path, where=f"column {column!r}")
        return
    if 0.7 <= ratio <= 1.4:
        return
    true_factor = SPEED_UNITS[unit] / ratio
    guess = min(SPEED_UNITS, key=lambda u: abs(np.log(SPEED_UNITS[u] / true_factor)))
    hint = f"; it looks like {guess}" if abs(np.log(SPEED_UNITS[guess] / true_factor)) < 0.2 else ""
    raise InputError(
        f"wrong unit: column {column!r} read as {unit} gives speeds {ratio:.2f} times the "
        f"speed between the positions, so it is not in {unit}{hint}",
        source=path, where=f"column {column!r}")


LENGTH_UNITS = {"m": 1.0, "ft": 0.3048}


def check_altitude_units(d, alt_column: str, alt_unit: str, rate_column: str, path: str) -> None:
    """Altitude change against the integrated vertical rate: a ratio near 0.3 or 3.3 means
    one of them is in metres where feet were expected (or the reverse).  ``d``: a trace's
    DataFrame or a mapping of signal arrays."""
    if S.VERTICAL_RATE not in d or S.ALT not in d:
        return
    ratio = climb_ratio(_floats(d, S.TIME), _floats(d, S.ALT), _floats(d, S.VERTICAL_RATE))
    if ratio is None or 0.6 <= ratio <= 1.6:
        return
    other = "m" if alt_unit == "ft" else "ft"
    # metres read as feet make the altitude change 0.3048 times the rate's: ratio = ft/m
    near_other = ratio > 0 and abs(np.log(ratio * LENGTH_UNITS[other] / LENGTH_UNITS[alt_unit])) < 0.3
    looks = f"; the altitudes look like {other}" if near_other else ""
    raise InputError(
        f"wrong unit: altitude column {alt_column!r} read as {alt_unit} changes {ratio:.2f} "
        f"times as fast as the vertical rate in {rate_column!r} says{looks}",
        source=path, where=f"column {alt_column!r}")


def check_altitude_range(alt_m: np.ndarray, column: str, unit: str, path: str) -> None:
    """Median altitude above 20 km is not an aircraft's (robust to the odd spike, e.g. the
    real 105000 ft sample in VLG8030); read as metres it is likely feet."""
    finite = alt_m[np.isfinite(alt_m)]
    if finite.size and median(finite) > 20000.0:
        hint = "; it looks like feet" if unit == "m" and np.median(finite) * 0.3048 < 20000 else ""
        raise InputError(f"wrong unit: column {column!r} read as {unit} gives a median altitude of "
                         f"{np.median(finite):.0f} m{hint}", source=path, where=f"column {column!r}")


# --- building traces ---------------------------------------------------------------------------
def split_by(frame_index_groups: pd.Series | None, n: int) -> list[np.ndarray]:
    """Row indices per aircraft (by the given key column), in order of first appearance."""
    if frame_index_groups is None:
        return [np.arange(n)]
    raw = frame_index_groups.to_numpy(dtype=object)
    if n == 0 or (raw == raw[0]).all():  # the common case, one aircraft: no string work
        return [np.arange(n)]
    codes, _ = pd.factorize(frame_index_groups.fillna("").astype(str).str.strip().str.lower(),
                            sort=False)
    if codes.max(initial=0) == 0:
        return [np.arange(n)]
    order = np.argsort(codes, kind="stable")
    bounds = np.flatnonzero(np.diff(codes[order])) + 1
    return np.split(order, bounds)


def finish(trace: Trace, path: str, findings: list[Finding]) -> Trace:
    """Attach the reader's findings; a single sample gets one too (it cannot be judged).
    A sample without a time cannot be placed in the track: an error naming its line."""
    require_times(trace, path)
    quality = list(findings)
    if len(trace) == 1:
        quality.append(Finding("samples", "only one sample for this aircraft", severity="error"))
    trace.quality = quality + list(trace.quality)
    return trace


def require_times(trace: Trace, path: str) -> None:
    t = trace.data[S.TIME].to_numpy(dtype=float, na_value=np.nan)
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        line = int(trace.data[S.LINE].iloc[i]) if S.LINE in trace.data else i + 1
        raise InputError(f"a sample without a time ({int(bad.sum())} of {len(t)} samples have none): every "
                         "sample needs one", source=path, where=f"line {line}")


def check_range(values, limit: float, lines: np.ndarray, column: str, path: str) -> None:
    if values is None:
        return
    out = np.abs(np.asarray(values, dtype=float)) > limit
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise InputError(f"out of range: {float(values[i]):g} in column {column!r} (at most ±{limit:g}°)",
                         source=path, where=f"line {lines[i]}")


def require_samples(n: int, path: str, where: str) -> None:
    if n == 0:
        raise InputError("no samples", source=path, where=where)
    if n == 1:
        raise InputError("only one sample: a track needs at least two", source=path, where=where)


# --- a table of state vectors to traces ----------------------------------------------------------
@dataclass(frozen=True)
class Column:
    """Where a signal is in a table, and the factor that brings it to SI."""

    name: str
    unit: str = ""  # as written, for messages: ft, kt, ft/min, m, m/s, deg
    factor: float = 1.0


def si_columns(frame: pd.DataFrame, lines: np.ndarray, path: str, time_column: str,
               signals: dict[str, Column]) -> dict[str, np.ndarray]:
    """The signals of ``frame`` in SI units (time as POSIX seconds), with ``line`` per row;
    a value that is not a number, a time or a true/false is an error naming line and column."""
    columns: dict[str, object] = {S.TIME: posix_time(frame[time_column], lines, time_column, path)}
    for name, col in signals.items():
        if col.name not in frame:
            continue
        if name == S.ONGROUND:
            columns[name] = boolean(frame[col.name], lines, col.name, path)
        else:
            columns[name] = numeric(frame[col.name], lines, f"column {col.name!r}", path, col.unit) * col.factor
    columns[S.LINE] = lines
    for name, limit in ((S.LAT, 90.0), (S.LON, 180.0)):
        if name in signals:
            check_range(columns.get(name), limit, lines, signals[name].name, path)
    return columns


def check_units(part, signals: dict[str, Column], path: str) -> None:
    """The cheap unit checks of one aircraft's samples: speed against positions, altitude
    against the vertical rate, and the altitude's range.  ``part``: a trace's DataFrame or a
    mapping of signal arrays (SI units, floats or the on-ground flag): a fleet's flight is
    checked on the cutter's arrays."""
    speed = signals.get(S.GROUNDSPEED)
    if speed and speed.unit in SPEED_UNITS:
        check_speed_units(part, speed.name, speed.unit, path)
    if S.ALT in signals and S.VERTICAL_RATE in signals and signals[S.ALT].unit in LENGTH_UNITS:
        check_altitude_units(part, signals[S.ALT].name, signals[S.ALT].unit, signals[S.VERTICAL_RATE].name, path)
    if S.ALT in part and signals.get(S.ALT) and signals[S.ALT].unit in LENGTH_UNITS:
        check_altitude_range(_floats(part, S.ALT), signals[S.ALT].name, signals[S.ALT].unit, path)


def traces_from_table(table: Table, path: str, fmt: str, time_column: str,
                      signals: dict[str, Column], text: dict[str, str],
                      alt_datum: str = "pressure", meta: dict | None = None,
                      split_column: str | None = "icao24") -> list[Trace]:
    """The rows of ``table`` as one Trace per aircraft (``split_column``), SI units.

    ``signals`` maps signal names to columns (numeric; ``onground`` boolean); ``text`` maps
    aircraft keys (callsign, icao24, registration, type) to columns.
    """
    frame, lines = table.frame, table.lines
    require_samples(len(frame), path, f"line {table.header_line + 1}")
    data = pd.DataFrame(si_columns(frame, lines, path, time_column, signals))
    key = text.get("icao24") if split_column == "icao24" else split_column
    groups = split_by(frame[key] if key and key in frame else None, len(frame))
    traces = []
    for idx in groups:
        part = data.iloc[idx].reset_index(drop=True) if len(groups) > 1 else data
        if S.ONGROUND in part and part[S.ONGROUND].dtype != bool and not part[S.ONGROUND].isna().any():
            part[S.ONGROUND] = part[S.ONGROUND].astype(bool)  # this aircraft's flags are all known
        rows = frame.iloc[idx]
        aircraft = {k: v for k, v in ((k, first_text(rows[c]) if c in rows else None)
                                      for k, c in text.items()) if v is not None}
        trace = Trace(part, source=path, format=fmt, aircraft=aircraft, alt_datum=alt_datum,
                      meta=dict(meta or {}))
        try:
            check_units(trace.data, signals, path)
        except InputError as exc:
            if len(groups) == 1:
                raise
            # one aircraft must not sink the file: its trace carries the reason, the checker
            # makes it a row naming the aircraft, and the others are judged
            trace.meta["error"] = InputError(exc.problem, path, ", ".join(
                p for p in (f"aircraft {aircraft_name(aircraft)}", exc.where) if p)).one_line()
        traces.append(finish(trace, path, table.findings))
    return traces


def aircraft_name(aircraft: dict) -> str:
    """``4ca7b3 (RYR1AB)``: the address and the callsign, whichever the source has."""
    icao, callsign = aircraft.get("icao24"), aircraft.get("callsign")
    if icao and callsign:
        return f"{icao} ({callsign})"
    return str(icao or callsign or "without address")

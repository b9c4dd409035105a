"""readsb / tar1090 trace JSON (``trace_full_<hex>.json``, ``trace_recent_<hex>.json``).

Layout (readsb's README-json.md, "trace jsons"): a top-level object with ``icao`` (hex
address), ``timestamp`` (POSIX s, float), optional ``r`` (registration), ``t`` (type),
``desc``, and ``trace``: an array of entries

    [ seconds after timestamp, lat, lon, altitude ft | "ground" | null, ground speed kt,
      track deg (true heading instead when on ground), flags, vertical rate ft/min,
      aircraft details object | null, source type, geometric altitude ft,
      geometric vertical rate ft/min, indicated airspeed kt, roll deg ]

(older readsb versions stop after the details object).  Flags: 1 stale position, 2 start of
a new leg, 4 vertical rate is geometric, 8 altitude is geometric.  A trace file holds an
aircraft's whole day: it is cut into flights as the fleet reader cuts a stream (:func:`flights`),
one Trace each, labelled by the callsign of its own entries.  tar1090 serves these
files gzip-compressed, so gzip is read by content whatever the file is called.  ``line`` is
the 1-based index of the trace entry.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.fleet import flight_pieces
from specmon.trace import Finding, Trace
from specmon.units import FPM, FT, KT

from ._common import (check_altitude_units, check_range, check_speed_units, finish, numeric, read_bytes,
                      require_samples)

DESCRIPTION = "readsb / tar1090 trace JSON (trace_full_*.json, plain or gzip)"
TELLTALE = 'a JSON object with "icao", "timestamp" and a "trace" array'

FLAG_STALE, FLAG_NEW_LEG, FLAG_GEOM_RATE, FLAG_GEOM_ALT = 1, 2, 4, 8
_TRACE_KEY = re.compile(r'"trace"\s*:\s*\[')


def sniff(head) -> bool:
    text = (head.text or "").lstrip()
    return text.startswith("{") and bool(_TRACE_KEY.search(text)) and '"timestamp"' in text


def read(path: str) -> list[Trace]:
    """One Trace per flight in the file: a trace file holds an aircraft's day (or more)."""
    found: list[Finding] = []  # padding at the end, not read
    data = read_bytes(path, found)
    doc, findings = parse_document(data, path)
    return flights(trace_from_document(doc, path, found + findings), doc)


# --- JSON, whole or cut short --------------------------------------------------------------------
def parse_document(data: bytes, path: str) -> tuple[dict, list[Finding]]:
    try:
        return _parse_document(data, path)
    except RecursionError:  # json nests by recursion: a document deeper than Python's stack
        raise InputError("JSON nested too deeply to be a readsb trace", source=path) from None


def _parse_document(data: bytes, path: str) -> tuple[dict, list[Finding]]:
    text = _decode(data, path)
    if not text.strip():
        raise InputError("empty file", source=path)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        if text.rstrip().endswith("}"):  # complete but malformed: not something to salvage
            raise InputError(f"malformed JSON: {exc.msg} (column {exc.colno})", source=path,
                             where=f"line {exc.lineno}") from None
        doc, n = _salvage(text, exc, path)
        return doc, [Finding("truncated", f"the JSON is cut short (line {exc.lineno}, column {exc.colno}: "
                             f"{exc.msg}); the {n} complete trace entries before it were read")]
    if not isinstance(doc, dict) or not isinstance(doc.get("trace"), list):
        raise InputError('not a readsb trace: expected a JSON object with a "trace" array', source=path)
    return doc, []


def _decode(data: bytes, path: str) -> str:
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data[:nul].count(b"\n") + 1
        raise InputError(f"binary data (a NUL byte) at byte {nul}, not JSON", source=path, where=f"line {line}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start >= len(data) - 3:  # a file cut inside a multi-byte character
            return data[: exc.start].decode("utf-8")
        raise InputError(f"not UTF-8 text (byte {exc.start})", source=path) from None


def _salvage(text: str, error: json.JSONDecodeError, path: str) -> tuple[dict, int]:
    """The top-level fields and the complete trace entries of a JSON document cut short.

    readsb writes the top-level fields before ``trace``, so the text before the array,
    closed with an empty array, gives them; then the entries are decoded one by one until
    the first incomplete one.
    """
    match = _TRACE_KEY.search(text)
    where = f"line {error.lineno}"
    if match is None:
        raise InputError(f"malformed JSON ({error.msg}) and no \"trace\" array", source=path, where=where)
    try:
        doc = json.loads(text[: match.start()] + '"trace": []}')
    except json.JSONDecodeError:
        raise InputError(f"malformed JSON ({error.msg})", source=path, where=where) from None
    decoder = json.JSONDecoder()
    entries, pos, n = [], match.end(), len(text)
    while True:
        while pos < n and text[pos] in " \t\r\n,":
            pos += 1
        if pos >= n or text[pos] == "]":
            break
        try:
            entry, pos = decoder.raw_decode(text, pos)
        except json.JSONDecodeError:
            break
        entries.append(entry)
    if not entries:
        raise InputError(f"truncated JSON ({error.msg}) with no complete trace entry", source=path, where=where)
    doc["trace"] = entries
    return doc, len(entries)


# --- the document to a Trace ---------------------------------------------------------------------
def trace_from_document(doc: dict, path: str, findings: list[Finding]) -> Trace:
    base = doc.get("timestamp")
    if not isinstance(base, (int, float)) or isinstance(base, bool):
        raise InputError(f'missing or non-numeric top-level "timestamp" ({base!r})', source=path,
                         where="key 'timestamp'")
    entries = doc["trace"]
    require_samples(len(entries), path, "key 'trace'")
    for i, entry in enumerate(entries):
        if not isinstance(entry, list) or len(entry) < 6:
            raise InputError(f"not a trace entry (expected an array of at least 6 fields): {str(entry)[:60]}",
                             source=path, where=f"trace entry {i + 1}")
    width = max(len(e) for e in entries)  # older readsb writes 9 fields, newer 14: pad
    rows = pd.DataFrame([e + [None] * (width - len(e)) if len(e) < width else e for e in entries])
    lines = np.arange(1, len(rows) + 1, dtype=np.int64)

    def field(index: int, name: str, unit: str = "") -> np.ndarray:
        if index not in rows:
            return np.full(len(rows), np.nan)
        return numeric(rows[index], lines, f"field {index + 1} ({name})", path, unit, row_word="trace entry")

    altitude = rows[3]
    ground = (altitude == "ground").to_numpy(dtype=bool)
    alt_ft = numeric(altitude.where(~ground), lines, "field 4 (altitude)", path, "ft", row_word="trace entry")
    flags = field(6, "flags").astype(float)
    flags_int = np.where(np.isfinite(flags), flags, 0).astype(np.int64)
    geom_flag = (flags_int & FLAG_GEOM_ALT) > 0
    alt_geom_ft = field(10, "geometric altitude", "ft")
    if 8 in rows:  # the 9-field layout has no geometric altitude field; the details object may
        from_details = [d.get("alt_geom") if isinstance(d, dict) else None for d in rows[8]]
        from_details = pd.to_numeric(pd.Series(from_details, dtype=object), errors="coerce").to_numpy(float)
        alt_geom_ft = np.where(np.isnan(alt_geom_ft), from_details, alt_geom_ft)
    # An altitude flagged geometric is not a pressure altitude: it goes to alt_geometric
    # (where the entry has no separate geometric altitude) and leaves alt unknown.
    alt_geom_ft = np.where(geom_flag & np.isnan(alt_geom_ft), alt_ft, alt_geom_ft)
    alt_ft = np.where(geom_flag, np.nan, alt_ft)

    onground = pd.Series(ground, dtype="boolean")
    onground[(~ground) & altitude.isna().to_numpy(dtype=bool)] = pd.NA
    columns = {
        S.TIME: float(base) + field(0, "seconds after timestamp", "s"),
        S.LAT: field(1, "lat", "deg"), S.LON: field(2, "lon", "deg"),
        S.ALT: alt_ft * FT,
        S.ALT_GEOMETRIC: alt_geom_ft * FT,
        S.GROUNDSPEED: field(4, "ground speed", "kt") * KT,
        # on ground readsb gives the true heading here, not the track; on a runway the two agree
        S.TRACK: field(5, "track", "deg"),
        # barometric or geometric rate (flag 4) share this column; meta counts the geometric ones
        S.VERTICAL_RATE: field(7, "vertical rate", "ft/min") * FPM,
        S.ONGROUND: onground if onground.isna().any() else onground.astype(bool),
    }
    if 12 in rows and rows[12].notna().any():  # from Comm-B (BDS 6,0): V_so is an indicated speed too
        columns[S.AIRSPEED] = field(12, "indicated airspeed", "kt") * KT
    if 13 in rows and rows[13].notna().any():
        columns[S.PHI] = field(13, "roll", "deg")
    columns[S.LINE] = lines
    check_range(columns[S.LAT], 90.0, lines, "lat", path)
    check_range(columns[S.LON], 180.0, lines, "lon", path)
    data = pd.DataFrame(columns)
    if np.isnan(data[S.ALT_GEOMETRIC]).all():
        data = data.drop(columns=S.ALT_GEOMETRIC)

    trace = Trace(data, source=path, format="readsb", aircraft=_aircraft(doc, rows), alt_datum="pressure",
                  meta=_meta(doc, rows, flags_int, lines))
    check_speed_units(trace.data, "field 5 (ground speed)", "kt", path)
    check_altitude_units(trace.data, "field 4 (altitude)", "ft", "field 8 (vertical rate)", path)
    return finish(trace, path, findings)


# --- one aircraft's day: the flights in it ---------------------------------------------------------
def flights(trace: Trace, doc: dict) -> list[Trace]:
    """The trace cut into its flights by the fleet reader's rule (:func:`specmon.fleet.flight_pieces`:
    15 min unseen, or 10 min into a stay on the ground), each labelled by its own callsign
    (readsb writes it in the details objects of the entries) and numbered
    (``aircraft["flight"]``, 1-based) when there are several."""
    d = trace.data
    ground = d[S.ONGROUND].astype("boolean").fillna(False).to_numpy(dtype=bool)
    pieces = flight_pieces(d[S.TIME].to_numpy(float), ground)
    if len(pieces) < 2:
        return [trace]
    details = [e[8] if len(e) > 8 else None for e in doc["trace"]]
    out = []
    for k, (a, b) in enumerate(pieces):
        aircraft = {key: v for key, v in trace.aircraft.items() if key != "callsign"}
        callsign = _callsign(details[a:b])
        if callsign:
            aircraft["callsign"] = callsign
        aircraft["flight"] = k + 1
        meta = dict(trace.meta, flight_of=len(pieces))
        out.append(trace.with_(data=d.iloc[a:b].reset_index(drop=True), aircraft=aircraft, meta=meta,
                               quality=list(trace.quality)))
    return out


def _callsign(details) -> str | None:
    for item in details:
        if isinstance(item, dict) and str(item.get("flight") or "").strip():
            return str(item["flight"]).strip()
    return None


def _aircraft(doc: dict, rows: pd.DataFrame) -> dict:
    aircraft = {}
    callsign = _callsign(rows[8]) if 8 in rows else None
    if callsign:
        aircraft["callsign"] = callsign
    for key, name in (("icao", "icao24"), ("r", "registration"), ("t", "type"), ("desc", "description")):
        if doc.get(key):
            aircraft[name] = str(doc[key]).strip()
    return aircraft


def _meta(doc: dict, rows: pd.DataFrame, flags: np.ndarray, lines: np.ndarray) -> dict:
    meta = {"timestamp": float(doc["timestamp"]), "adsb": True,  # velocity apart from position (crosscheck)
            "leg_starts": [int(x) for x in lines[(flags & FLAG_NEW_LEG) > 0]],
            "stale_positions": int(((flags & FLAG_STALE) > 0).sum()),
            "geometric_vertical_rates": int(((flags & FLAG_GEOM_RATE) > 0).sum()),
            # ADS-B's GNSS height is above the WGS84 ellipsoid (readsb: alt_geom), not MSL
            "alt_geometric_reference": "WGS84 ellipsoid"}
    if 9 in rows:
        counts = rows[9].dropna().astype(str).value_counts()
        meta["position_sources"] = {str(k): int(v) for k, v in counts.items()}
    return meta

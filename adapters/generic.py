"""Any CSV of state vectors, with a column mapping from the command line or a TOML file.

Command line (``--columns``)::

    time=ts,lat=latitude,lon=longitude,alt=alt_ft:ft,groundspeed=gs:kt,vertical_rate=vs:fpm

``SIGNAL=COLUMN[:UNIT]``, comma-separated.  Signals: time, lat, lon, alt, alt_geometric,
groundspeed, track, vertical_rate, onground, airspeed, and the aircraft's callsign, icao24,
registration, type (text columns; several icao24 give one Trace each).  Options:
``alt_datum=pressure|geometric|msl`` (what ``alt`` is; default pressure) and
``delimiter=;`` (or ``tab``; default: sniffed from the header).  Units are required where a signal
has a choice (alt, alt_geometric: a length, ft or m; groundspeed, airspeed, vertical_rate: a
speed, kt, m/s, km/h, mph, ft/min (fpm) ...; time: iso, s, ms, us, or auto), from the units
table of :mod:`specmon.units`; lat, lon and track are degrees unless written ``:rad``.

TOML file (``--columns mapping.toml``)::

    alt_datum = "pressure"
    [columns]
    time = "ts"
    lat = "latitude"
    lon = "longitude"
    alt = "alt_ft:ft"                     # or { column = "alt_ft", unit = "ft" }
    groundspeed = { column = "gs", unit = "kt" }
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from specmon import signals as S
from specmon.errors import InputError
from specmon.files import load_toml
from specmon.trace import Trace
from specmon.units import UNITS, units_of

from ._common import Column, numeric, read_csv_file, require_columns, traces_from_table

DESCRIPTION = "any CSV, with a column mapping (--columns time=COL,lat=COL,lon=COL,alt=COL:ft,... or a TOML file)"
TELLTALE = "any CSV with --columns time=COL,lat=COL,lon=COL,alt=COL:ft"

# the units of each dimension, from the one table (specmon.units): name -> factor to SI
LENGTH, SPEED, ANGLE = ({name: UNITS[name].factor for name in units_of(dim)} for dim in ("length", "speed", "angle"))
RATE = SPEED
TIME_UNITS = ("auto", "iso", "s", "ms", "us")
SIGNALS = {  # target -> (units allowed, default unit or None when the unit must be given)
    S.TIME: (TIME_UNITS, "auto"), S.LAT: (ANGLE, "deg"), S.LON: (ANGLE, "deg"),
    S.ALT: (LENGTH, None), S.ALT_GEOMETRIC: (LENGTH, None), S.GROUNDSPEED: (SPEED, None),
    S.AIRSPEED: (SPEED, None), S.TRACK: (ANGLE, "deg"), S.VERTICAL_RATE: (RATE, None),
    S.ONGROUND: ((), ""),
}
TEXT = ("callsign", "icao24", "registration", "type")
OPTIONS = {"alt_datum": ("pressure", "geometric", "msl"), "delimiter": None}
REQUIRED = (S.TIME, S.LAT, S.LON)


def sniff(head) -> bool:
    return False  # never guessed: the mapping says it is this format


# --- the mapping ---------------------------------------------------------------------------------
def parse_mapping(text: str) -> dict[str, str]:
    """``--columns`` text (or the path of a TOML mapping file) to ``{signal: "COLUMN[:UNIT]",
    option: value}``, checked: unknown signals, missing or wrong units are InputErrors."""
    text = text.strip()
    if text.lower().endswith(".toml") or (Path(text).is_file() and "=" not in text):
        return _mapping_from_toml(text)
    mapping: dict[str, str] = {}
    for item in filter(None, (p.strip() for p in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not value.strip():
            raise InputError(f"expected SIGNAL=COLUMN[:UNIT], got {item!r}", source="--columns")
        mapping[key.strip().lower()] = value.strip()
    return validate_mapping(mapping, "--columns")


def _mapping_from_toml(path: str) -> dict[str, str]:
    doc = load_toml(path, "column mapping file")
    mapping = {k: str(v) for k, v in doc.items() if not isinstance(v, dict)}
    columns = doc.get("columns") or {}
    if not isinstance(columns, dict):
        raise InputError("columns must be a table ([columns])", source=path)
    for key, value in columns.items():
        if isinstance(value, dict):
            if "column" not in value:
                raise InputError(f"columns.{key} needs a 'column' (and a 'unit')", source=path)
            value = f"{value['column']}:{value['unit']}" if value.get("unit") else str(value["column"])
        mapping[key.lower()] = str(value)
    return validate_mapping(mapping, path)


def validate_mapping(mapping: dict[str, str], source: str) -> dict[str, str]:
    for key, value in mapping.items():
        if key in OPTIONS:
            allowed = OPTIONS[key]
            if allowed and value not in allowed:
                raise InputError(f"{key} must be one of {', '.join(allowed)}, not {value!r}", source=source)
            continue
        if key in TEXT:
            continue
        if key not in SIGNALS:
            raise InputError(f"unknown signal {key!r}; known: {', '.join([*SIGNALS, *TEXT, *OPTIONS])}",
                             source=source)
        _column(key, value, source)
    missing = [k for k in REQUIRED if k not in mapping]
    if missing:
        raise InputError(f"the mapping needs {', '.join(missing)} (e.g. time=ts,lat=latitude,lon=longitude)",
                         source=source)
    return mapping


def _column(key: str, value: str, source: str) -> tuple[str, str]:
    """``COLUMN[:UNIT]`` checked against the signal's units; the unit defaults where it may."""
    column, sep, unit = value.rpartition(":")
    if not sep:
        column, unit = value, ""
    column, unit = column.strip(), unit.strip().lower()
    allowed, default = SIGNALS[key]
    if not unit:
        if default is None:
            raise InputError(f"{key}={column} needs a unit: {key}={column}:UNIT with UNIT one of "
                             f"{', '.join(allowed)}", source=source)
        unit = default
    if allowed and unit not in allowed:
        raise InputError(f"unit {unit!r} for {key}; expected one of {', '.join(allowed)}", source=source)
    return column, unit


# --- reading -------------------------------------------------------------------------------------
def read(path: str, mapping: dict[str, str]) -> list[Trace]:
    mapping = validate_mapping({k.lower(): str(v) for k, v in mapping.items()}, "--columns")
    delimiter = {"tab": "\t", "\\t": "\t"}.get(mapping.get("delimiter", ""), mapping.get("delimiter"))
    table = read_csv_file(path, delimiter=delimiter)
    signals: dict[str, Column] = {}
    time_column, time_unit = _column(S.TIME, mapping[S.TIME], "--columns")
    for key in SIGNALS:
        if key == S.TIME or key not in mapping:
            continue
        column, unit = _column(key, mapping[key], "--columns")
        units = SIGNALS[key][0]
        factor = units[unit] if isinstance(units, dict) else 1.0
        signals[key] = Column(column, _canonical(unit), factor)
    text = {k: mapping[k] for k in TEXT if k in mapping}
    require_columns(table, [time_column, *(c.name for c in signals.values()), *text.values()], path,
                    "the column mapping")
    if time_unit in ("s", "ms", "us"):
        per_second = {"s": 1.0, "ms": 1e3, "us": 1e6}[time_unit]  # divide: correctly rounded
        table.frame[time_column] = _seconds(table, time_column, per_second, path)
    return traces_from_table(table, path, "generic", time_column, signals, text,
                             alt_datum=mapping.get("alt_datum", "pressure"),
                             meta={"mapping": dict(mapping)}, split_column="icao24")


def _canonical(unit: str) -> str:
    return {"kts": "kt", "kn": "kt", "knots": "kt", "mps": "m/s", "kmh": "km/h", "fpm": "ft/min"}.get(unit, unit)


def _seconds(table, column: str, per_second: float, path: str) -> np.ndarray:
    """POSIX time in the unit the mapping names, as seconds (posix_time() then takes them
    as they are: seconds since 1970 are far below its millisecond guess)."""
    return numeric(table.frame[column], table.lines, f"column {column!r}", path, "POSIX time") / per_second

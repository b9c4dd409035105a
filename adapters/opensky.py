"""OpenSky Network state vectors, CSV or Parquet, in either of their two conventions.

- ``traffic``: the tables of the ``traffic`` package and of ``../shared/flights/opensky/``:
  ``timestamp`` (ISO 8601 or datetime), ``latitude``, ``longitude``, ``altitude`` (ft,
  barometric), ``geoaltitude`` (ft, when present), ``groundspeed`` (kt), ``track`` (deg),
  ``vertical_rate`` (ft/min), ``onground``, ``callsign``, ``icao24``, ``squawk``.
- ``history``: the OpenSky historical database (Impala ``state_vectors_data4``): ``time``
  (POSIX s), ``lat``, ``lon``, ``baroaltitude`` and ``geoaltitude`` (m), ``velocity`` (m/s),
  ``heading`` (deg; despite the name the direction of motion over ground, OpenSky's
  "true track"), ``vertrate`` (m/s), ``onground``, ``callsign``, ``icao24`` … in SI units.

Several aircraft (``icao24``) in one table give one Trace each, in file order.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.trace import Trace
from specmon.units import FPM, FT, KT

from ._common import Column, Table, read_csv_file, require_columns, traces_from_table

DESCRIPTION = "OpenSky Network / traffic state vectors, CSV or Parquet (ft, kt, ft/min; or the historical database's SI units)"
TELLTALE = ("columns timestamp,latitude,longitude,altitude (traffic: ft, kt, ft/min) or "
            "time,lat,lon,baroaltitude (OpenSky history: SI)")

TRAFFIC = {
    S.LAT: Column("latitude", "deg"), S.LON: Column("longitude", "deg"),
    S.ALT: Column("altitude", "ft", FT), S.ALT_GEOMETRIC: Column("geoaltitude", "ft", FT),
    S.GROUNDSPEED: Column("groundspeed", "kt", KT), S.TRACK: Column("track", "deg"),
    S.VERTICAL_RATE: Column("vertical_rate", "ft/min", FPM), S.ONGROUND: Column("onground"),
}
HISTORY = {
    S.LAT: Column("lat", "deg"), S.LON: Column("lon", "deg"),
    S.ALT: Column("baroaltitude", "m"), S.ALT_GEOMETRIC: Column("geoaltitude", "m"),
    S.GROUNDSPEED: Column("velocity", "m/s"), S.TRACK: Column("heading", "deg"),
    S.VERTICAL_RATE: Column("vertrate", "m/s"), S.ONGROUND: Column("onground"),
}
TEXT = {"callsign": "callsign", "icao24": "icao24"}
CONVENTIONS = {"traffic": ("timestamp", TRAFFIC), "history": ("time", HISTORY)}
PARQUET_MAGIC = b"PAR1"


def convention(columns) -> str | None:
    """Which convention a set of column names follows, or None."""
    names = {str(c).strip() for c in columns}
    if {"timestamp", "latitude", "longitude", "altitude"} <= names:
        return "traffic"
    if {"time", "lat", "lon", "baroaltitude"} <= names:
        return "history"
    return None


def sniff(head) -> bool:
    if head.raw.startswith(PARQUET_MAGIC):
        # a Parquet file whose footer cannot be read (cut short) is still claimed, so that
        # reading says what is wrong with it instead of "not a recognised flight file"
        return _parquet_convention(head.path) not in (None, "")
    if head.text is None:
        return False
    return convention(_header_fields(head.first_line)) is not None


def _header_fields(line: str) -> list[str]:
    sep = max((",", ";", "\t"), key=line.count)
    return [f.strip().strip('"') for f in line.split(sep)]


def _parquet_convention(path: str) -> str | None:
    import pyarrow.parquet as pq

    try:
        names = pq.read_schema(path).names
    except Exception:  # pyarrow raises several types for a damaged footer; read() says why
        return "unreadable"
    return convention(names)


def read(path: str) -> list[Trace]:
    table = _read_parquet(path) if _is_parquet(path) else read_csv_file(path)
    conv = convention(table.frame.columns)
    if conv is None:
        require_columns(table, ["timestamp", "latitude", "longitude", "altitude"], path,
                        "OpenSky/traffic state vectors (or time, lat, lon, baroaltitude)")
    time_column, signals = CONVENTIONS[conv]
    meta = {"convention": conv, "adsb": True}  # velocity and position in separate messages (specmon.crosscheck)
    if signals[S.ALT_GEOMETRIC].name in table.frame:
        # ADS-B's GNSS height is height above the WGS84 ellipsoid, not above mean sea level
        meta["alt_geometric_reference"] = "WGS84 ellipsoid"
    return traces_from_table(table, path, "opensky", time_column, signals, TEXT,
                             alt_datum="pressure", meta=meta)


def _is_parquet(path: str) -> bool:
    with open(path, "rb") as fh:
        return fh.read(4) == PARQUET_MAGIC


def _read_parquet(path: str) -> Table:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        frame = pq.read_table(path).to_pandas()
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(f"unreadable Parquet file (truncated or damaged?): {exc}", source=path) from None
    frame = frame.reset_index(drop=not isinstance(frame.index, pd.MultiIndex))
    # Parquet has no lines: ``line`` is the 1-based record index
    return Table(frame, np.arange(1, len(frame) + 1, dtype=np.int64), header_line=0)
